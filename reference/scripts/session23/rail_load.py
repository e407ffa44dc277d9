# Session 23 diagnostic (docs/fidelity.md): does the reference's rail force follow the leg's ground load? Per 2 ms
# physics step of a TG's replay on the ground: the rail normal force on each back inboard upper link, the ground
# normal force on that leg's two lower links, and the hip's speed; the rail force binned by the ground load.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session23/rail_load.py [TG ...]
import sys

import numpy as np

from pmtg_reference import experiments as X
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

names = sys.argv[1:] or ["walk-s2", "walk"]
LEGS = {3: ("upper_leg_back_leftR_link", "back_left"), 6: ("upper_leg_back_rightL_link", "back_right")}
for name in names:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": 10.0})
    env, m, p, q, idx = X.settled_reference()
    chassis = X.chassis_links(idx)
    rows = {k: [] for k in LEGS}
    for r in t["rows"]:
        for _ in range(5):
            X._physics_step(m, list(r["targets"]))
            own = p.getContactPoints(q, q)
            ground = [c for c in p.getContactPoints(bodyA=q) if c[2] != q]
            vel = m.GetTrueMotorVelocities()
            for motor, (link, leg) in LEGS.items():
                lowers = {j for n, j in idx.items() if n.startswith("lower_leg_" + leg)}
                rail = sum(c[9] for c in own if {c[3], c[4]} & {idx[link]} and {c[3], c[4]} & chassis)
                load = sum(c[9] for c in ground if c[3] in lowers)
                rows[motor].append((rail, load, vel[motor]))
    env.close()
    for motor, rs in rows.items():
        a = np.array(rs[500:])
        rail, load, v = a[:, 0], a[:, 1], a[:, 2]
        print(f"{name}, motor {motor}: corr(rail, ground load) {np.corrcoef(rail, load)[0, 1]:.2f}; "
              f"rail > 1 N in {np.mean(rail[load < 1] > 1):.2f} of steps with the leg in the air, {np.mean(rail[load >= 1] > 1):.2f} with it loaded")
        for lo, hi in [(0, 1), (1, 20), (20, 40), (40, 60), (60, 1e9)]:
            s = (load >= lo) & (load < hi)
            if s.any():
                print(f"  leg load {lo}-{hi if hi < 1e9 else 'up'} N: {s.sum()} steps, rail force > 1 N in {np.mean(rail[s] > 1):.2f}, mean {rail[s].mean():.0f} N; |hip speed| {np.abs(v[s]).mean():.1f} rad/s")
