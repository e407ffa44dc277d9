# Session 20 calibration (docs/fidelity.md, session 20): cd reference && PYTHONPATH=. PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python scripts/session20/surge_noise.py walk,fast 0,5,7,10,14
"""Per-control-step forward speed noise of this project's open-loop TG replays (zero action, no pushes, 25 s)
under a `surge_force` of each RMS, three episode seeds each: the figure session 15 compared with the reference's
(walk TG 0.057 m/s here against 0.140 there, as shipped)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "session15"))
import numpy as np

from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES
from speed_stats import noise, peak_hz

for name in sys.argv[1].split(","):
    for f in [float(x) for x in sys.argv[2].split(",")]:
        cells = []
        # Without the surge the seed changes nothing (no pushes): one episode.
        for seed in (1, 2, 3) if f > 0 else (1,):
            config = {"pushes": False, "surge_force": f}
            t = ours.trace(config_file=TG_FILES[name], config=config, seed=seed)
            v = [r["forward_speed"] for r in t["rows"]]
            if len(v) < 300:  # the noise needs the episode's second and last second trimmed off
                cells.append(f"seed {seed}: fell at {len(v) / 100:.2f} s")
                continue
            h = noise(v)
            cells.append(f"seed {seed}: noise std {h.std():.3f}, mean |noise| {np.abs(h).mean():.3f}, peak {peak_hz(h):.2f} Hz, "
                         f"mean speed {np.mean(v):.3f}, fell {bool(t['rows'][-1]['fell'])}")
        print(f"{name} surge_force={f:g}: " + "; ".join(cells), flush=True)
