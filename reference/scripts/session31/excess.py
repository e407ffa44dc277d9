"""How much the reference adds to the slow walk's speed error, per attempt.

For each attempt (a name and its committed transfer JSON files), over the
slow-walk episodes that fall in neither simulator: the median speed error
here and there, the median of the per-episode excess (there minus here), and
the median final |yaw| there. Reads committed files only; runs nothing.

    cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session31/excess.py
"""

from __future__ import annotations

import numpy as np

from pmtg_reference.transfer import slow_walk_results

# name -> (the run folders' stem, the transfer JSON files that hold its rows)
ATTEMPTS = {
    "attempt 24 (session 27)": ("walk-lead", ["docs/fidelity/session27/transfer-attempt24-25.json", "docs/fidelity/session27/transfer-attempt24-more.json"]),
    "attempt 28 (session 29, heading paid)": ("walk-head", ["docs/fidelity/session29/transfer-attempt28.json", "docs/fidelity/session29/transfer-attempt28-more.json",
                                                            "docs/fidelity/session30/transfer-chooser.json"]),
    "attempt 29 (session 30, yaw_torque -1:1)": ("walk-yawtq", ["docs/fidelity/session30/transfer-attempt29.json", "docs/fidelity/session30/transfer-attempt29-more.json"]),
    "attempt 30 (session 31, yaw_torque -0.5:0.5)": ("walk-yawtq05", ["docs/fidelity/session31/transfer-attempt30.json", "docs/fidelity/session31/transfer-attempt30-more.json"]),
    "attempt 31 (session 31, heading_cost 0.15)": ("walk-head15", ["docs/fidelity/session31/transfer-attempt31.json"]),
    "attempt 32 (session 32, heading_cost 0.02)": ("walk-head02", ["docs/fidelity/session32/transfer-attempt32.json", "docs/fidelity/session32/transfer-attempt32-more.json"]),
    "attempt 33 (session 32, stride_asymmetry -0.2:0.2)": ("walk-stride", ["docs/fidelity/session32/transfer-attempt33.json", "docs/fidelity/session32/transfer-attempt33-more.json"]),
}


def main() -> None:
    print("attempt | files | episodes up in both | median error here | there | median excess there | median |yaw| there")
    for name, (stem, files) in ATTEMPTS.items():
        rows = [r for r in slow_walk_results(files) if f"/{stem}-seed" in r["path"]]
        pairs = [(h, t) for r in rows for h, t in zip(r["here"], r["there"]) if not h["fell"] and not t["fell"]]
        here = np.array([h["speed_error"] for h, _ in pairs])
        there = np.array([t["speed_error"] for _, t in pairs])
        yaw = [abs(t["yaw"]) for _, t in pairs if "yaw" in t]
        print(f"{name} | {len(rows)} | {len(pairs)} | {np.median(here):.3f} | {np.median(there):.3f} | "
              f"{np.median(there - here):+.3f} | {np.median(yaw) if yaw else float('nan'):.2f}")


if __name__ == "__main__":
    main()
