# Session 26 diagnostic (docs/fidelity.md): the reference's rail motion, for this model's rail bookkeeping to replay.
# Per 2 ms physics step of a TG's replay on the ground, the world poses (before the step: what the step's collision
# detection sees) of the collision boxes of the back inboard upper links and their rail plates, their sizes, and what
# Bullet's manifold did in that step (its points' summed normal force and their count, after the step). `pmtg-fidelity
# rail-replay FILE` then runs this project's Bullet-style points (rail_manifold=bullet) on exactly these poses.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session26/rail_poses.py TG OUT.json [--seconds 10]
import json
import sys

import numpy as np

from pmtg_reference import experiments as X
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

name, out = sys.argv[1], sys.argv[2]
seconds = float(sys.argv[sys.argv.index("--seconds") + 1]) if "--seconds" in sys.argv else 10.0
PAIRS = {3: ("upper_leg_back_leftR_link", "chassis_left"), 6: ("upper_leg_back_rightL_link", "chassis_right")}

t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": seconds})
targets = [r["targets"] for r in t["rows"]]
env, m, p, q, idx = X.settled_reference(False)


def shape(link):
    """The link's boxes (a rail: its two plates): full extents, and each frame relative to the link's inertial frame."""
    boxes = [s for s in p.getCollisionShapeData(q, idx[link]) if s[2] == p.GEOM_BOX]
    assert boxes, link
    return [(list(s[3]), s[5], s[6]) for s in boxes]


shapes = {l: shape(l) for pr in PAIRS.values() for l in pr}


def world(link):
    """Each box's world pose: x y z, quaternion x y z w."""
    st = p.getLinkState(q, idx[link], computeForwardKinematics=1)
    return [list(pos) + list(orn) for pos, orn in
            (p.multiplyTransforms(st[0], st[1], local_pos, local_orn) for _, local_pos, local_orn in shapes[link])]


steps = []
for tg in targets:
    for _ in range(5):
        poses = {l: world(l) for l in shapes}
        X._physics_step(m, list(tg))
        row = {"poses": poses, "pairs": {}}
        for motor, (link, plate) in PAIRS.items():
            a, b = idx[link], idx[plate]
            cs = list(p.getContactPoints(q, q, a, b)) + list(p.getContactPoints(q, q, b, a))
            row["pairs"][str(motor)] = {"force": float(sum(c[9] for c in cs)), "points": len(cs),
                                        "min_distance": min((float(c[8]) for c in cs), default=None),
                                        # each point: on A (the plate) and on B (the link), world; normal on B; distance; force
                                        "detail": [list(c[5]) + list(c[6]) + list(c[7]) + [c[8], c[9]] for c in cs]}
        steps.append(row)
env.close()
json.dump({"tg": name, "pairs": {str(k): list(v) for k, v in PAIRS.items()},
           "sizes": {l: [b[0] for b in s] for l, s in shapes.items()}, "steps": steps}, open(out, "w"))
forced = {k: np.mean([s["pairs"][str(k)]["force"] > 1.0 for s in steps[500:]]) for k in PAIRS}
print(f"{name}: {len(steps)} physics steps; the reference's force > 1 N after the first second: "
      + ", ".join(f"motor {k} {v:.2f}" for k, v in forced.items()))
