# Session 7 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session7/THIS.py
"""Reference walk: knee-closure error, and pitch std under stiffened closure / no damping."""
import sys, numpy as np
from pmtg_reference import ours, experiments as X
from pmtg_reference.loader import make_reference
from pmtg_reference.suite import TG_FILES

def replay(targets, variant, seconds):
    env = make_reference()
    m = env.minitaur; p = env._pybullet_client; q = m.quadruped
    names = {p.getJointInfo(q, j)[12].decode(): j for j in range(p.getNumJoints(q))}
    legs = ["front_left", "back_left", "front_right", "back_right"]
    pairs = [(names[f"lower_leg_{l}R_link"], names[f"lower_leg_{l}L_link"]) for l in legs]
    if variant == "stiff":
        for c in range(p.getNumConstraints()):
            cid = p.getConstraintUniqueId(c)
            p.changeConstraint(cid, maxForce=1e5, erp=0.95)
    if variant == "nodamp":
        for j in range(-1, p.getNumJoints(q)):
            p.changeDynamics(q, j, linearDamping=0, angularDamping=0)
    for _ in range(250):
        X._physics_step(m, [X.HALF_PI] * 8)
    errs, pitch = [], []
    for k, t in enumerate(targets):
        for _ in range(5):
            X._physics_step(m, t)
        e = []
        for a, b in pairs:
            sa = p.getLinkState(q, a, computeForwardKinematics=1); sb = p.getLinkState(q, b, computeForwardKinematics=1)
            pa = np.array(p.multiplyTransforms(sa[4], sa[5], [0, 0.005, 0.2], [0, 0, 0, 1])[0])
            pb = np.array(p.multiplyTransforms(sb[4], sb[5], [0, 0.01, 0.2], [0, 0, 0, 1])[0])
            e.append(np.linalg.norm(pa - pb))
        errs.append(e)
        pitch.append(X.roll_pitch(m.GetTrueBaseOrientation())[1])
        if k + 1 >= seconds * 100: break
    pos = m.GetBasePosition()
    env.close()
    errs = np.array(errs) * 1000
    print(f"{variant}: closure error mm mean {errs.mean():.2f} p95 {np.percentile(errs,95):.2f} max {errs.max():.2f}; "
          f"pitch std {np.std(pitch):.4f} distance {pos[0]:.2f}", flush=True)

for amp in [None, 0.72]:
    c = {"pushes": False, "episode_seconds": 10.0}
    if amp: c.update(tg_nominal_amplitude=amp)
    t = ours.trace(config_file=TG_FILES["walk"], config=c)
    a = ours.trace_metrics(t)
    print(f"amp {amp}: here pitch std {a['pitch_std']:.4f} distance {a['distance']:.2f}", flush=True)
    for v in ["as-shipped", "stiff", "nodamp"]:
        replay([r["targets"] for r in t["rows"]], v, 10)
