# Session 15 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session15/speed_noise.py walk,walk-s2,fast-s2
"""Per-control-step forward speed noise of the open-loop TG replays, here and in the reference at 2 ms and refined."""
import sys
import numpy as np

from pmtg_reference import ours, experiments as X
from pmtg_reference.suite import TG_FILES
from pmtg_reference.loader import make_reference
from speed_stats import noise, peak_hz

def hf(v):
    h = noise(v)
    return f"mean {np.mean(v):.3f} hf-std {h.std():.3f} mean|hf| {np.abs(h).mean():.3f} peak {peak_hz(h):.2f} Hz"

def replay(targets, iters=None, **kw):
    env = make_reference(**kw); m = env.minitaur; pb = env._pybullet_client
    if iters is not None:
        pb.setPhysicsEngineParameter(numSolverIterations=iters)
    for _ in range(round(0.5 / env._time_step)):
        X._physics_step(m, [X.HALF_PI] * 8)
    v = []; x = m.GetBasePosition()[0]
    for t in targets:
        for _ in range(env._action_repeat):
            X._physics_step(m, t)
        nx = m.GetBasePosition()[0]; v.append((nx - x) / 0.01); x = nx
    env.close(); return v

for name in sys.argv[1].split(","):
    for dt in ("0.002", "0.0005"):
        t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "physics_dt": dt})
        print(f"{name}: ours {dt}: {hf([r['forward_speed'] for r in t['rows']])}", flush=True)
    tg = [r["targets"] for r in t["rows"]]
    print(f"{name}: ref 2 ms: {hf(replay(tg))}", flush=True)
    print(f"{name}: ref 0.5 ms: {hf(replay(tg, iters=60, control_time_step=0.01, action_repeat=20))}", flush=True)
