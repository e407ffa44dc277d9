# Session 7 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session7/THIS.py
import numpy as np
from pmtg_reference import ours, experiments as X
from pmtg_reference.loader import make_reference
from pmtg_reference.suite import TG_FILES
for amp in [None, 0.72]:
    cfg = {"pushes": False, "episode_seconds": 10.0}
    if amp: cfg["tg_nominal_amplitude"] = amp
    t = ours.trace(config_file=TG_FILES["walk"], config=cfg)
    T = np.array([r["targets"] for r in t["rows"]]); M = np.array([r["motor_angles"] for r in t["rows"]])
    e_here = np.sqrt(((M[100:] - T[100:]) ** 2).mean(0))
    env = make_reference(); m = env.minitaur
    for _ in range(250): X._physics_step(m, [X.HALF_PI] * 8)
    MA, TQ = [], []
    for tg in T:
        tq = []
        for _ in range(5): tq.append(X._physics_step(m, list(tg)))
        MA.append(list(m.GetTrueMotorAngles())); TQ.append(np.mean(tq, 0))
    env.close()
    MA = np.array(MA)
    e_ref = np.sqrt(((MA[100:] - T[100:]) ** 2).mean(0))
    print(f"amp {amp}: tracking rms here {np.round(e_here,3)}\n            ref  {np.round(e_ref,3)}\n  ref torque rms {np.round(np.sqrt((np.array(TQ)[100:]**2).mean(0)),2)}", flush=True)
