# Session 23 diagnostic (docs/fidelity.md): the walk TGs' motor targets replayed with the chassis held
# 1 m up (the reference's on-rack stand) and free, in both simulators, to split the reference's extra
# motor lag (session 7) into the legs' own dynamics (held: no ground) and the ground's load (free).
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session23/rack.py [TG ...] [--set k=v ...]
import json
import subprocess
import sys

import numpy as np

from pmtg_reference import experiments as X
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

args = sys.argv[1:]
sets = [a for i, a in enumerate(args) if i > 0 and args[i - 1] == "--set"]
names = [a for i, a in enumerate(args) if a != "--set" and (i == 0 or args[i - 1] != "--set")] or ["walk", "walk-s2"]
SECONDS = 10.0
SKIP = 100  # control steps (1 s) left out of every statistic


def here(targets, held):
    cmd = [ours.binary(), "replay", "--settle", "0.5"] + (["--held"] if held else [])
    for s in sets:
        cmd += ["--set", s]
    out = subprocess.run(cmd, input=json.dumps(targets), check=True, capture_output=True, text=True)
    rows = json.loads(out.stdout)["rows"]
    return {k: np.array([r[k] for r in rows]) for k in ("motor_angles", "motor_velocities", "torques")}


def there(targets, held):
    env, m, _, _, _ = X.settled_reference(held)
    A, V, T = [], [], []
    for tg in targets:
        tq = [X._physics_step(m, list(tg)) for _ in range(5)]
        A.append(list(m.GetTrueMotorAngles()))
        V.append(list(m.GetTrueMotorVelocities()))
        T.append(np.mean(tq, 0))
    env.close()
    return {"motor_angles": np.array(A), "motor_velocities": np.array(V), "torques": np.array(T)}


def rms(x):
    return np.sqrt((x[SKIP:] ** 2).mean(0))


for name in names:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": SECONDS})
    targets = [r["targets"] for r in t["rows"]]
    T = np.array(targets)
    for held in (True, False):
        h, r = here(targets, held), there(targets, held)
        label = "held 1 m up" if held else "on the ground"
        print(f"{name}, {label} ({len(targets)} control steps; statistics after {SKIP})")
        print(f"  tracking rms (rad)  here  {np.round(rms(h['motor_angles'] - T), 3)}")
        print(f"                      there {np.round(rms(r['motor_angles'] - T), 3)}")
        print(f"  torque rms (N m)    here  {np.round(rms(h['torques']), 2)}")
        print(f"                      there {np.round(rms(r['torques']), 2)}")
        print(f"  speed rms (rad/s)   here  {np.round(rms(h['motor_velocities']), 1)}")
        print(f"                      there {np.round(rms(r['motor_velocities']), 1)}")
        print(f"  angle here - there, rms (rad) {np.round(rms(h['motor_angles'] - r['motor_angles']), 3)}", flush=True)
