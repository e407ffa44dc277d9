# Session 7 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session7/diag_ground.py
"""Per-leg ground normal force over the walk TG replay (10 s, no pushes), both
simulators, sampled after the last physics step of each control step."""
import numpy as np
from pmtg_reference import ours, experiments as X
from pmtg_reference.loader import make_reference
from pmtg_reference.suite import TG_FILES

LEGS = ["front_left", "back_left", "front_right", "back_right"]


def summary(F, name):
    F = np.asarray(F)[100:]
    duty = (F > 1.0).mean(0)
    print(f"  {name}: mean {np.round(F.mean(0), 1)} N, p95 {np.round(np.percentile(F, 95, axis=0), 1)}, "
          f"max {np.round(F.max(0), 0)}, stance share {np.round(duty, 2)}, total mean {F.sum(1).mean():.1f} N "
          f"(std {F.sum(1).std():.1f})", flush=True)


for amp in [None, 0.72]:
    cfg = {"pushes": False, "episode_seconds": 10.0}
    if amp:
        cfg["tg_nominal_amplitude"] = amp
    t = ours.trace(config_file=TG_FILES["walk"], config=cfg)
    print(f"amplitude {amp or 'nominal'}")
    summary([r["ground_forces"] for r in t["rows"]], "here")
    env = make_reference()
    m = env.minitaur
    p, q = m._pybullet_client, m.quadruped
    leg_of = {}
    for j in range(p.getNumJoints(q)):
        name = p.getJointInfo(q, j)[12].decode()
        for k, leg in enumerate(LEGS):
            if name.startswith(f"lower_leg_{leg}"):
                leg_of[j] = k
    for _ in range(250):
        X._physics_step(m, [X.HALF_PI] * 8)
    F = []
    for r in t["rows"]:
        for _ in range(5):
            X._physics_step(m, r["targets"])
        f = [0.0] * 4
        for c in p.getContactPoints(bodyA=q):
            if c[2] != q and c[3] in leg_of:
                f[leg_of[c[3]]] += c[9]
        F.append(f)
    env.close()
    summary(F, "ref ")
