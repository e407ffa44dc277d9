# Session 23 diagnostic (docs/fidelity.md): in the reference, per 2 ms physics step of a TG's replay (held 1 m up
# and on the ground), the back inboard upper links' contact with the chassis and what it does to their hips:
# how often a contact point exists, how often it carries normal force, the force, and the hip's joint speed
# after a step with force against the step before (the share of the speed a forced step keeps).
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session23/rail_brake.py [TG ...]
import sys

import numpy as np

from pmtg_reference import experiments as X
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

names = sys.argv[1:] or ["walk", "walk-s2"]
SECONDS = 10.0
SKIP = 500  # physics steps (1 s) left out
LINKS = {3: "upper_leg_back_leftR_link", 6: "upper_leg_back_rightL_link"}

for name in names:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": SECONDS})
    targets = [r["targets"] for r in t["rows"]]
    for held in (True, False):
        env, m, p, q, idx = X.settled_reference(held)
        chassis = X.chassis_links(idx)
        rec = {k: [] for k in LINKS}
        before = np.array(m.GetTrueMotorVelocities())
        for tg in targets:
            for _ in range(5):
                X._physics_step(m, list(tg))
                after = np.array(m.GetTrueMotorVelocities())
                for motor, link in LINKS.items():
                    cs = [c for c in p.getContactPoints(q, q) if {c[3], c[4]} & {idx[link]} and {c[3], c[4]} & chassis]
                    n = sum(c[9] for c in cs)
                    fr = sum(np.hypot(c[10], c[12]) for c in cs)
                    rec[motor].append((len(cs) > 0, n, fr, before[motor], after[motor], min((c[8] for c in cs), default=np.nan)))
                before = after
        env.close()
        print(f"{name}, {'held 1 m up' if held else 'on the ground'}: {len(targets) * 5} physics steps, statistics after {SKIP}")
        for motor, rows in rec.items():
            r = rows[SKIP:]
            touch = np.array([x[0] for x in r])
            n = np.array([x[1] for x in r])
            fr = np.array([x[2] for x in r])
            b = np.array([x[3] for x in r])
            a = np.array([x[4] for x in r])
            d = np.array([x[5] for x in r])
            forced = n > 1.0
            keep = np.abs(a[forced]) / np.maximum(np.abs(b[forced]), 1e-9)
            moving = forced & (np.abs(b) > 0.5)
            print(f"  motor {motor} ({LINKS[motor]}): contact in {touch.mean():.2f} of steps, force > 1 N in {forced.mean():.2f};"
                  f" force when > 1 N: median {np.median(n[forced]) if forced.any() else 0:.0f} N, mean {n[forced].mean() if forced.any() else 0:.0f};"
                  f" friction/normal {np.median(fr[forced] / n[forced]) if forced.any() else 0:.2f};"
                  f" contact distance p5-p95 {np.nanpercentile(d, 5) * 1e3 if touch.any() else 0:.3f}..{np.nanpercentile(d, 95) * 1e3 if touch.any() else 0:.3f} mm")
            if moving.any():
                km = np.abs(a[moving]) / np.abs(b[moving])
                print(f"    steps with force and |speed| > 0.5 rad/s before: {moving.sum()}; speed kept: median {np.median(km):.2f}, p10-p90 {np.percentile(km, 10):.2f}-{np.percentile(km, 90):.2f}")
            print(f"    |hip speed| when touching without force: {np.abs(a[touch & ~forced]).mean() if (touch & ~forced).any() else 0:.1f} rad/s, with force {np.abs(a[forced]).mean() if forced.any() else 0:.1f}, no contact {np.abs(a[~touch]).mean() if (~touch).any() else 0:.1f}", flush=True)
