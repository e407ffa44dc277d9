# Session 25 diagnostic (docs/fidelity.md): which of the reference's rail points carry force? Per 2 ms physics step of
# a TG's replay on the ground, for the back inboard upper links against their rail plates: each manifold point's
# relative velocity along its stored normal before the step (the link's point against the plate's, from the
# pre-step link velocities; negative: approaching), its distance, and its normal force after the step. Split by
# force (> 1 N or not), the distributions of approach speed and distance show which of the two the solve follows;
# the share of points carrying force by depth shows where the force begins.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session25/rail_approach.py [TG ...]
import sys

import numpy as np

from pmtg_reference import experiments as X
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

names = sys.argv[1:] or ["walk-s2", "walk", "fast"]
SKIP = 500
PAIRS = {3: ("upper_leg_back_leftR_link", "chassis_left"), 6: ("upper_leg_back_rightL_link", "chassis_right")}


for name in names:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": 10.0})
    targets = [r["targets"] for r in t["rows"]]
    env, m, p, q, idx = X.settled_reference(False)
    rows = {k: [] for k in PAIRS}
    k = 0
    for tg in targets:
        for _ in range(5):
            before = {}
            for link in {l for pr in PAIRS.values() for l in pr}:
                s = p.getLinkState(q, idx[link], computeLinkVelocity=1)
                before[link] = (np.array(s[6]), np.array(s[7]), np.array(s[0]))
            X._physics_step(m, list(tg))
            k += 1
            if k <= SKIP:
                continue
            for motor, (link, plate) in PAIRS.items():
                a, b = idx[link], idx[plate]
                for c in list(p.getContactPoints(q, q, a, b)) + list(p.getContactPoints(q, q, b, a)):
                    # normal on B points toward A; make it point from the plate toward the link
                    n = np.array(c[7]) * (1 if c[3] == a else -1)
                    pa, pb = (c[5], c[6]) if c[3] == a else (c[6], c[5])
                    va = before[link][0] + np.cross(before[link][1], np.array(pa) - before[link][2])
                    vb = before[plate][0] + np.cross(before[plate][1], np.array(pb) - before[plate][2])
                    rows[motor].append((float(np.dot(va - vb, n)), c[8], c[9]))
    print(f"{name}, on the ground: rail manifold points after {SKIP} physics steps")
    for motor, r in rows.items():
        r = np.array(r)
        forced = r[:, 2] > 1.0
        for label, sel in (("forced", forced), ("no force", ~forced)):
            if not sel.any():
                continue
            v, d = r[sel, 0], r[sel, 1] * 1e3
            print(f"  motor {motor}, {label} ({sel.sum()} points): normal velocity p5/p50/p95 {np.percentile(v, 5):+.4f} /"
                  f" {np.median(v):+.4f} / {np.percentile(v, 95):+.4f} m/s; approaching {np.mean(v < 0):.2f};"
                  f" distance p5/p50 {np.percentile(d, 5):.3f} / {np.median(d):.3f} mm")
        d = -r[:, 1] * 1e3
        bins = [0, 0.005, 0.01, 0.02, 0.05, 0.1, np.inf]
        share = [f"{lo:g}-{hi:g} mm {forced[(d >= lo) & (d < hi)].mean():.2f} of {((d >= lo) & (d < hi)).sum()}"
                 for lo, hi in zip(bins, bins[1:]) if ((d >= lo) & (d < hi)).any()]
        print(f"  motor {motor}: share carrying force by depth: {'; '.join(share)}")
        app = r[:, 0] < -0.001
        print(f"  motor {motor}: points approaching faster than 1 mm/s carry force in {forced[app].mean() if app.any() else 0:.2f};"
              f" the others in {forced[~app].mean() if (~app).any() else 0:.2f}")
