# Session 24 diagnostic (docs/fidelity.md): are the reference's rail forces on the ground made by stale points of
# Bullet's persistent contact manifold? Per 2 ms physics step of a TG's replay on the ground, for the back inboard
# upper links against their rail plates: the fresh distance (getClosestPoints on the pre-step poses, which the
# step's collision detection sees) against the manifold's points after the step (getContactPoints: their distance
# along their stored normal, and their force), the angle between the stored and the fresh normal, and each
# manifold point's drift along the contact plane (Bullet drops a point past its contact breaking threshold).
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session24/rail_manifold.py [TG ...]
import sys

import numpy as np

from pmtg_reference import experiments as X
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

names = sys.argv[1:] or ["walk-s2", "walk"]
SKIP = 500
PAIRS = {3: ("upper_leg_back_leftR_link", "chassis_left"), 6: ("upper_leg_back_rightL_link", "chassis_right")}

for name in names:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": 10.0})
    targets = [r["targets"] for r in t["rows"]]
    for held in (True, False):
        env, m, p, q, idx = X.settled_reference(held)
        rows = {k: [] for k in PAIRS}
        drift = {True: [], False: []}
        for tg in targets:
            for _ in range(5):
                fresh = {}
                for motor, (link, plate) in PAIRS.items():
                    cps = p.getClosestPoints(q, q, 0.002, idx[link], idx[plate])
                    fresh[motor] = (min((c[8] for c in cps), default=np.nan),
                                    np.array(cps[int(np.argmin([c[8] for c in cps]))][7]) if cps else None)
                X._physics_step(m, list(tg))
                for motor, (link, plate) in PAIRS.items():
                    a, b = idx[link], idx[plate]
                    cs = [c for c in p.getContactPoints(q, q, a, b)] + [c for c in p.getContactPoints(q, q, b, a)]
                    f = sum(c[9] for c in cs)
                    dmin = min((c[8] for c in cs), default=np.nan)
                    # the angle between the manifold normal of the deepest point and the fresh closest-point normal
                    ang = np.nan
                    if cs and fresh[motor][1] is not None:
                        c = min(cs, key=lambda c: c[8])
                        n = np.array(c[7]) * (1 if c[3] == a else -1)
                        nf = fresh[motor][1]
                        ang = np.degrees(np.arccos(np.clip(abs(np.dot(n, nf)) / (np.linalg.norm(n) * np.linalg.norm(nf) + 1e-12), -1, 1)))
                    rows[motor].append((fresh[motor][0], dmin, f, len(cs), ang))
                    for c in cs:
                        # Bullet's test: posB against posA moved back along the normal by the distance.
                        drift[held].append((np.linalg.norm(np.array(c[6]) - (np.array(c[5]) - np.array(c[7]) * c[8])), c[9]))
        env.close()
        print(f"{name}, {'held 1 m up' if held else 'on the ground'}: statistics after {SKIP} physics steps")
        for motor, r in rows.items():
            r = np.array(r[SKIP:], dtype=float)
            fr, dm, f, n, ang = r.T
            forced = f > 1.0
            touch = n > 0
            print(f"  motor {motor}: manifold points in {touch.mean():.2f} of steps, force > 1 N in {forced.mean():.2f}")
            for label, sel in (("forced", forced), ("touching, no force", touch & ~forced)):
                if sel.any():
                    print(f"    {label} ({sel.sum()} steps): manifold distance p5/p50 {np.nanpercentile(dm[sel], 5) * 1e3:.3f} / {np.nanpercentile(dm[sel], 50) * 1e3:.3f} mm;"
                          f" fresh closest distance p5/p50 {np.nanpercentile(fr[sel], 5) * 1e3:.4f} / {np.nanpercentile(fr[sel], 50) * 1e3:.4f} mm"
                          f" (no fresh point within 2 mm in {np.isnan(fr[sel]).mean():.2f});"
                          f" normal angle manifold vs fresh p50/p95 {np.nanpercentile(ang[sel], 50):.2f} / {np.nanpercentile(ang[sel], 95):.2f} deg;"
                          f" points p50 {np.median(n[sel]):.0f}", flush=True)
        dr = np.array(drift[held])
        if len(dr):
            print(f"  every manifold point's drift along the contact plane: p50 {np.median(dr[:, 0]) * 1e3:.3f} mm, p95 {np.percentile(dr[:, 0], 95) * 1e3:.3f},"
                  f" max {dr[:, 0].max() * 1e3:.3f}; with force > 1 N: p50 {np.median(dr[dr[:, 1] > 1, 0]) * 1e3 if (dr[:, 1] > 1).any() else 0:.3f} mm", flush=True)
