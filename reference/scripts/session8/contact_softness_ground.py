# Session 8 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session8/contact_softness_ground.py
"""Per-leg ground normal forces here over the walk TG at softer rapier ground contacts."""
import numpy as np
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES
def summary(F, name):
    F = np.asarray(F)[100:]
    if len(F) == 0:
        print(f"  {name}: fell within the first second", flush=True)
        return
    duty = (F > 1.0).mean(0)
    print(f"  {name}: max {np.round(F.max(0), 0)}, p95 {np.round(np.percentile(F,95,axis=0),0)} stance {np.round(duty, 2)}, total {F.sum(1).mean():.1f}", flush=True)
for f, z in [(60,10),(20,10),(10,10),(20,1),(10,1),(5,1)]:
    cfg = {"pushes": False, "episode_seconds": 10.0, "ground_contact_frequency": f, "ground_contact_damping_ratio": z}
    t = ours.trace(config_file=TG_FILES["walk"], config=cfg)
    summary([r["ground_forces"] for r in t["rows"]], f"f={f} z={z}")
