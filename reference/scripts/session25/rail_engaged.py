# Session 25 diagnostic (docs/fidelity.md): how often this project's rail braking engages, per physics step, over a
# TG's 10 s replay on the ground and held 1 m up (`pmtg-fidelity replay`, its `rail_engaged` shares), for the back
# inboard hips (motors 3 and 6), beside the share of physics steps in which the reference's rail points carry force
# (reference/scripts/session24/rail_manifold.py). Also the chassis' lowest height (a fall shows there).
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session25/rail_engaged.py [TG ...] [--set k=v ...]
import json
import subprocess
import sys

import numpy as np

from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

args = sys.argv[1:]
sets = [a for i, a in enumerate(args) if i > 0 and args[i - 1] == "--set"]
names = [a for i, a in enumerate(args) if a != "--set" and (i == 0 or args[i - 1] != "--set")] or ["walk", "walk-s2", "fast"]
for name in names:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": 10.0})
    targets = [r["targets"] for r in t["rows"]]
    for held in (True, False):
        cmd = [ours.binary(), "replay", "--settle", "0.5"] + (["--held"] if held else [])
        for s in sets:
            cmd += ["--set", s]
        rows = json.loads(subprocess.run(cmd, input=json.dumps(targets), check=True, capture_output=True, text=True).stdout)["rows"][100:]
        e = np.array([r["rail_engaged"] for r in rows])
        where = "held 1 m up" if held else "on the ground"
        z = np.array([r["base"][2] for r in rows])
        print(f"{name}, {where}, {' '.join(sets) or 'defaults'}: {len(rows)} control steps;"
              f" engaged share of physics steps: motor 3 {e[:, 3].mean():.2f}, motor 6 {e[:, 6].mean():.2f},"
              f" any hip {e.mean():.2f}; chassis height min {z.min():.3f} m")
