# Session 23 diagnostic (docs/fidelity.md): the reference's back inboard upper links against their rail plates,
# statically: each hip set to 0.5-2.6 rad (1 mrad steps) with the chassis held, the closest distance from PyBullet's
# getClosestPoints. Shows the rail penetration the walk reaches under load is not the geometry's.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session23/rail_sweep.py
import numpy as np
from pmtg_reference.loader import make_reference
env = make_reference(on_rack=True); m = env.minitaur; p, q = m._pybullet_client, m.quadruped
idx = {p.getJointInfo(q, j)[12].decode(): j for j in range(p.getNumJoints(q))}
jn = {p.getJointInfo(q, j)[1].decode(): j for j in range(p.getNumJoints(q))}
for motor, link, joint, plate in [(3, "upper_leg_back_leftR_link", "motor_back_leftR_joint", "chassis_left"), (6, "upper_leg_back_rightL_link", "motor_back_rightL_joint", "chassis_right")]:
    d = m._motor_direction[motor]
    out = []
    for a in np.arange(0.5, 2.6, 0.001):
        p.resetJointState(q, jn[joint], a * d)
        cps = p.getClosestPoints(q, q, 0.001, idx[link], idx[plate])
        out.append((a, min((c[8] for c in cps), default=np.nan), len(cps)))
    o = np.array(out)
    neg = o[o[:, 1] < -1e-5]
    print(motor, "min dist %.4f mm at %.3f" % (np.nanmin(o[:, 1]) * 1e3, o[np.nanargmin(o[:, 1]), 0]), "angles with dist < -0.01 mm:", (neg[:, 0].min(), neg[:, 0].max(), len(neg)) if len(neg) else "none")
    for lo in np.arange(0.5, 2.6, 0.1):
        s = o[(o[:, 0] >= lo) & (o[:, 0] < lo + 0.1)]
        print("  %.1f: %s" % (lo, "%.4f" % (np.nanmin(s[:, 1]) * 1e3) if np.isfinite(s[:, 1]).any() else "-"), end="")
    print()
