# Session 15 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session15/refined_transfer.py POLICY...
"""Diagnostic only: committed policies in the reference mirror with the reference's physics step refined
to 0.5 ms (60 solver iterations), against the reference as shipped (2 ms). Nothing is trained or tuned on it."""
import json, sys, tempfile, time
from pathlib import Path
import numpy as np

from pmtg_reference import mirror, transfer
from pmtg_reference.loader import make_reference
from speed_stats import noise

def refined(**kw):
    e = make_reference(control_time_step=0.01, action_repeat=20)
    e._pybullet_client.setPhysicsEngineParameter(numSolverIterations=60)
    return e

def run(path, seed):
    p = json.load(open(path)); c = dict(p["config"]); c["pushes"] = True; c["physics_dt"] = 0.0005
    env = mirror.MirrorEnv(c)
    act = mirror.make_policy(p); lo, hi = mirror.action_bounds(env.c)
    orig = mirror.make_reference; mirror.make_reference = refined
    try:
        obs = env.reset(seed)
        errs, v = [], []
        while True:
            obs, r, term, trunc, info = env.step(act(obs, lo, hi))
            errs.append(abs(info["forward_speed"] - info["target_speed"])); v.append(info["forward_speed"])
            if term or trunc: break
    finally:
        mirror.make_reference = orig; env.close()
    return dict(err=float(np.mean(errs)), fell=bool(info["fell"]), steps=len(errs), hf=float(noise(v).std()))

for pol in sys.argv[1:]:
    with tempfile.TemporaryDirectory() as d:
        nom = transfer.nominal(Path(pol), Path(d))
        t0 = time.time(); r = run(nom, 1000003)
    print(f"{Path(pol).parent.name}/{Path(pol).name}: refined reference err {r['err']:.3f} fell {r['fell']} steps {r['steps']} hf-std {r['hf']:.3f} ({time.time()-t0:.0f} s)", flush=True)
