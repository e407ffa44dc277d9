"""How much the reference adds to the slow walk's speed error, per attempt.

For each attempt (a name and its committed transfer JSON files), over the
slow-walk episodes that fall in neither simulator: the median speed error
here and there, the median of the per-episode excess (there minus here), and
the median final |yaw| there. Reads committed files only; runs nothing.

    cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session31/excess.py
"""

from __future__ import annotations

import numpy as np

from pmtg_reference.attempts import ATTEMPTS
from pmtg_reference.transfer import slow_walk_results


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
