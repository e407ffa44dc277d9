# Session 26 diagnostic (docs/fidelity.md): is it this model's rail bookkeeping or its motion that makes its stale rail
# points engage in other steps than the reference's? Each TG is replayed on the ground in the reference
# (rail_poses.py: every physics step's box poses and Bullet's forces), and this model's Bullet-style points
# (rail_manifold=bullet) then run on exactly that motion (`pmtg-fidelity rail-replay`), with each point source and
# found-within distance given. Per back inboard hip (motors 3 and 6), after the first second: the reference's share
# of steps with force > 1 N, the replay's share of stale steps, and how often the replay is stale in the reference's
# forced steps and in its other steps.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session26/rail_replay.py [TG ...]
#       [--case SOURCE:FOUND_WITHIN ...]   (default: solver:0.00001 solver:0 bullet:0.00001 bullet:0)
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import ours

HERE = Path(__file__).resolve().parent
SKIP = 500
args = sys.argv[1:]
cases = [a for i, a in enumerate(args) if i > 0 and args[i - 1] == "--case"] or [
    "solver:0.00001", "solver:0", "bullet:0.00001", "bullet:0"]
names = [a for i, a in enumerate(args) if a != "--case" and (i == 0 or args[i - 1] != "--case")] or ["walk-s2", "walk", "fast"]
with tempfile.TemporaryDirectory() as tmp:
    for name in names:
        poses = Path(tmp) / f"{name}.json"
        subprocess.run([sys.executable, str(HERE / "rail_poses.py"), name, str(poses)], check=True, capture_output=True)
        ref = json.loads(poses.read_text())
        for case in cases:
            source, found = case.split(":")
            out = subprocess.run([ours.binary(), "rail-replay", str(poses), "--source", source, "--found-within", found],
                                 check=True, capture_output=True, text=True).stdout
            here = json.loads(out)
            cells = []
            for m in ref["pairs"]:
                forced = np.array([s["pairs"][m]["force"] > 1.0 for s in ref["steps"]])[SKIP:]
                stale = np.array(here["motors"][m]["stale"])[SKIP:]
                cells.append(f"motor {m}: reference {forced.mean():.2f}, replay {stale.mean():.2f}"
                             f" (in forced steps {stale[forced].mean():.2f}, in others {stale[~forced].mean():.2f})")
            print(f"{name}, source {source}, found within {float(found) * 1e6:g} um: " + "; ".join(cells), flush=True)
