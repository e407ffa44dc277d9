# Session 29 diagnostic (docs/fidelity.md): how the two simulators turn under the same open-loop commands. A TG's own
# 25 s trace here (no pushes) gives the motor targets; each leg's swing (half the difference of its two motor angles)
# is scaled by (1 + k) on the left legs and (1 - k) on the right, and the targets are replayed on the ground here
# (`pmtg-fidelity replay`) and there (`reference_replay`). Printed: the direction of travel over seconds 5-25
# (atan2 of the chassis' y and x displacement) and the distance covered, per k; the slope of the heading against k
# is each simulator's steering gain.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session29/steer.py [TG ...] [--set KEY=VALUE ...]
import json
import math
import subprocess
import sys

import numpy as np

from pmtg_reference import experiments as X
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

KS = (-0.2, -0.1, 0.0, 0.1, 0.2)


def steer(targets, k):
    out = []
    for t in targets:
        t = list(t)
        for leg in range(4):
            a, b = t[2 * leg], t[2 * leg + 1]
            c, d = (a + b) / 2, (a - b) / 2
            d *= 1 + k if leg < 2 else 1 - k
            t[2 * leg], t[2 * leg + 1] = c + d, c - d
        out.append(t)
    return out


def course(xy):
    xy = np.asarray(xy)
    a = xy[min(500, len(xy) - 1)]
    b = xy[-1]
    return math.atan2(b[1] - a[1], b[0] - a[0]), float(np.hypot(*(b - a)))


def here(targets, sets):
    cmd = [ours.binary(), "replay"]
    for k, v in {**ours.MODEL_OVERRIDES, **sets}.items():
        cmd += ["--set", f"{k}={v}"]
    out = subprocess.run(cmd, input=json.dumps(targets), check=True, capture_output=True, text=True)
    rows = json.loads(out.stdout)["rows"]  # one per control step
    return course([r["base"][:2] for r in rows]), min(r["base"][2] for r in rows)


def there(targets):
    rows = X.reference_replay(targets)
    return course([(r["distance"], r["y"]) for r in rows]), min(r["z"] for r in rows)


def main():
    args = sys.argv[1:]
    sets = dict(a.split("=", 1) for a in args[args.index("--set") + 1:: 2]) if "--set" in args else {}
    names = [a for a in args if "=" not in a and a != "--set"] or ["walk", "walk-s2"]
    for name in names:
        t = ours.trace(config_file=TG_FILES[name], config={"pushes": False})
        targets = [r["targets"] for r in t["rows"]]
        print(f"{name}: k | here heading (rad), distance (m), lowest chassis z | there")
        hs, ts = [], []
        for k in KS:
            s = steer(targets, k)
            (hh, hd), hz = here(s, sets)
            (th, td), tz = there(s)
            hs.append(hh)
            ts.append(th)
            print(f"  {k:+.1f} | {hh:+.2f} {hd:5.2f} {hz:.3f} | {th:+.2f} {td:5.2f} {tz:.3f}")
        print(f"  steering gain (rad per unit k, least squares): here {np.polyfit(KS, hs, 1)[0]:+.2f}, there {np.polyfit(KS, ts, 1)[0]:+.2f}")


if __name__ == "__main__":
    main()
