# Session 7 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session7/THIS.py
import numpy as np
from pmtg_reference import ours, experiments as X
from pmtg_reference.suite import TG_FILES
t = ours.trace(config_file=TG_FILES["walk"], config={"pushes": False, "episode_seconds": 10.0})
print(sorted(t["rows"][0].keys()))
rows = X.reference_replay([r["targets"] for r in t["rows"]])
def spec(x, name):
    x = np.asarray(x[100:]); x = x - x.mean(); f = np.fft.rfftfreq(len(x), 0.01); A = np.abs(np.fft.rfft(x)) * 2 / len(x)
    top = np.argsort(A)[-4:][::-1]
    return f"{name}: std {x.std():.4f} peaks " + ", ".join(f"{f[i]:.2f}Hz {A[i]:.4f}" for i in top)
zo = [r["body_height"] for r in t["rows"]]
print("here", spec([r["obs"][1] for r in t["rows"]], "pitch"))
print("ref ", spec([r["pitch"] for r in rows], "pitch"))
print("ref ", spec([r["z"] for r in rows], "z"))
try:
    print("here", spec(zo, "z"))
except Exception as e: print(e)
print("here", spec([r["obs"][0] for r in t["rows"]], "roll"))
print("ref ", spec([r["roll"] for r in rows], "roll"))
