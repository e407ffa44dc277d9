# Session 8 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session8/sprung_feet.py [k,c ...]
"""The sprung-foot model key (foot_spring_stiffness, foot_spring_damping) here: the walk's
per-leg ground forces (stance share, peaks) and the six open-loop TG replays against the reference."""
import sys
import numpy as np
from pmtg_reference import ours, experiments as X
from pmtg_reference.suite import TG_FILES

SETTINGS = [(0, 10), (1e4, 10), (1e4, 30), (3e3, 10), (3e4, 10)]
if len(sys.argv) > 1:
    SETTINGS = [tuple(float(x) for x in a.split(",")) for a in sys.argv[1:]]


def ground(F):
    F = np.asarray(F)[100:]
    if len(F) == 0:
        return "fell within the first second"
    return f"stance {np.round((F > 1.0).mean(0), 2)}, max {np.round(F.max(0), 0)}, total {F.sum(1).mean():.1f} N"


ref = {}
for name in TG_FILES:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False})
    ref[name] = X.replay_metrics(X.reference_replay([r["targets"] for r in t["rows"]]))
for k, c in SETTINGS:
    cfg = {"foot_spring_stiffness": k, "foot_spring_damping": c}
    t = ours.trace(config_file=TG_FILES["walk"], config={"pushes": False, "episode_seconds": 10.0, **cfg})
    print(f"k={k:g} c={c:g}: walk ground forces: {ground([r['ground_forces'] for r in t['rows']])}", flush=True)
    for name in TG_FILES:
        a = ours.trace_metrics(ours.trace(config_file=TG_FILES[name], config={"pushes": False, **cfg}))
        b = ref[name]
        print(f"  {name}: fell {a['fell']}/{b['fell']} dist {a['distance']:.2f}/{b['distance']:.2f} "
              f"roll {a['roll_std']:.4f}/{b['roll_std']:.4f} pitch {a['pitch_std']:.4f}/{b['pitch_std']:.4f}", flush=True)
