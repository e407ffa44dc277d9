# Session 8 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session8/contact_softness_sweep.py
"""Open-loop TG replays here at softer rapier ground contacts (static_contact_softness) against the reference."""
import numpy as np
from pmtg_reference import ours, experiments as X
from pmtg_reference.suite import TG_FILES
ref = {}
for name in TG_FILES:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False})
    ref[name] = X.replay_metrics(X.reference_replay([r["targets"] for r in t["rows"]]))
    print(name, "ref", {k: round(v, 4) if isinstance(v, float) else v for k, v in ref[name].items() if k in ("fell","distance","roll_std","pitch_std")}, flush=True)
for f, z in [(60,10),(30,10),(20,10),(15,10),(20,3),(20,1)]:
    for name in TG_FILES:
        t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "ground_contact_frequency": f, "ground_contact_damping_ratio": z})
        a = ours.trace_metrics(t)
        b = ref[name]
        print(f"f={f} z={z} {name}: fell {a['fell']}/{b['fell']} dist {a['distance']:.2f}/{b['distance']:.2f} roll {a['roll_std']:.4f}/{b['roll_std']:.4f} pitch {a['pitch_std']:.4f}/{b['pitch_std']:.4f}", flush=True)
