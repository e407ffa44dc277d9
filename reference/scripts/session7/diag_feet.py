# Session 7 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session7/THIS.py
import numpy as np
from pmtg_reference import ours, experiments as X
from pmtg_reference.loader import make_reference as base_make
def _reference_variant(feet=None):
    def make(**kw):
        env = base_make(**kw)
        if feet:
            m = env.minitaur; p = m._pybullet_client
            for j in range(p.getNumJoints(m.quadruped)):
                if "lower_leg" in p.getJointInfo(m.quadruped, j)[12].decode():
                    p.changeDynamics(m.quadruped, j, contactStiffness=feet[0], contactDamping=feet[1])
        return env
    return make
def _replay_with(make, targets):
    orig = X.make_reference; X.make_reference = make
    try: return X.reference_replay(targets)
    finally: X.make_reference = orig
from pmtg_reference.suite import TG_FILES
def zstd(rows): z = np.array([r["z"] for r in rows[100:]]); return z.std()
for amp in [None, 0.72]:
    cfg = {"pushes": False, "episode_seconds": 10.0}
    if amp: cfg["tg_nominal_amplitude"] = amp
    t = ours.trace(config_file=TG_FILES["walk"], config=cfg)
    a = ours.trace_metrics(t)
    zh = np.std([r["body_height"] for r in t["rows"][100:]])
    print(f"amp {amp} here: d={a['distance']:.2f} pitch={a['pitch_std']:.4f} roll={a['roll_std']:.4f} z={zh:.4f}", flush=True)
    targets = [r["targets"] for r in t["rows"]]
    for feet in [None, (1e4, 100), (1e4, 300), (1e5, 30), (1e5, 300), (1e6, 1e3)]:
        rows = _replay_with(_reference_variant(feet=feet), targets)
        b = X.replay_metrics(rows)
        print(f"   ref feet {feet}: d={b['distance']:.2f} fell={b['fell']} pitch={b['pitch_std']:.4f} roll={b['roll_std']:.4f} z={zstd(rows):.4f}", flush=True)
