# Session 24 diagnostic (docs/fidelity.md): this project's rail force on the ground, per control step's last physics
# step, over a TG's 10 s replay (`pmtg-fidelity replay`), for comparison with the reference's per-physics-step figures
# (scripts/session23/rail_brake.py): the share of steps in which the back inboard upper links push on the chassis with
# over 1 N, the force then (median, p95), and the back inboard hips' speed in those steps and the others.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session24/rail_force.py [TG ...] [--set k=v ...]
import json
import subprocess
import sys

import numpy as np

from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

args = sys.argv[1:]
sets = [a for i, a in enumerate(args) if i > 0 and args[i - 1] == "--set"]
names = [a for i, a in enumerate(args) if a != "--set" and (i == 0 or args[i - 1] != "--set")] or ["walk", "walk-s2"]
LINKS = {3: "upper_back_left_R", 6: "upper_back_right_L"}
for name in names:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": 10.0})
    targets = [r["targets"] for r in t["rows"]]
    cmd = [ours.binary(), "replay", "--settle", "0.5"]
    for s in sets:
        cmd += ["--set", s]
    rows = json.loads(subprocess.run(cmd, input=json.dumps(targets), check=True, capture_output=True, text=True).stdout)["rows"][100:]
    print(f"{name}, on the ground, {' '.join(sets) or 'defaults'}: {len(rows)} control steps")
    for motor, link in LINKS.items():
        f = np.array([sum(c[2] for c in r["self_contacts"] if link in (c[0], c[1]) and "chassis" in (c[0], c[1])) for r in rows])
        v = np.abs(np.array([r["motor_velocities"][motor] for r in rows]))
        forced = f > 1.0
        print(f"  motor {motor}: force > 1 N in {forced.mean():.2f} of steps; then median {np.median(f[forced]) if forced.any() else 0:.0f} N,"
              f" p95 {np.percentile(f[forced], 95) if forced.any() else 0:.0f}; mean over all {f.mean():.1f} N;"
              f" |hip speed| forced {v[forced].mean() if forced.any() else 0:.1f} rad/s, otherwise {v[~forced].mean():.1f}")
