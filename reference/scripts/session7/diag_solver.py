# Session 7 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session7/THIS.py
import sys, json
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES
cases = [{}, {"solver_iterations": 16}, {"solver_iterations": 32}, {"solver_pgs_iterations": 8}, {"physics_dt": 0.001, "kd": 0.02}]
for amp in [None, 0.72]:
    for c in cases:
        cfg = {"pushes": False, "episode_seconds": 10.0, **c}
        if amp: cfg["tg_nominal_amplitude"] = amp
        try:
            t = ours.trace(config_file=TG_FILES["walk"], config=cfg)
        except Exception as e:
            print(amp, c, "error", e); continue
        a = ours.trace_metrics(t)
        gaps = [r.get("foot_gaps") for r in t["rows"] if r.get("foot_gaps") is not None]
        g = max(max(x) for x in gaps) if gaps else float("nan")
        print(f"amp {amp} {c}: d={a['distance']:.2f} pitch={a['pitch_std']:.4f} roll={a['roll_std']:.4f} max foot gap={g*1000:.2f} mm", flush=True)
