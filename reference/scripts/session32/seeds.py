"""Which training seeds transfer, per slow-walk attempt, from the committed transfer files.

A seed transfers when its best or its final file meets the bar in all of its episodes there (3 of 3), as every
session since 25 has counted. Printed: per attempt, each seed's mark (T transfers, . does not), the rate and its cube, and, for the
pooled rate p of the attempts listed, the chance p^3 that three seeds all transfer if each did so independently with
probability p: what issue 10's item 4 (three canonical seeds) asks of one recipe. Last, whether a here-only figure, the
share of a run's evaluations that met the bar here (its committed learning curve), sorts the seeds that transfer from
the others. Reads committed files only.

    cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session32/seeds.py
"""

from __future__ import annotations

import csv
import re
from collections import defaultdict

import numpy as np

from pmtg_reference.attempts import ATTEMPTS
from pmtg_reference.transfer import REPO, all_meet, meets, slow_walk_results


def seeds_of(stem: str, files) -> dict[int, bool]:
    pattern = re.compile(rf"/{re.escape(stem)}-seed(\d+)\.(best|final)-policy\.json$")
    out: dict[int, bool] = defaultdict(bool)
    for r in slow_walk_results(files):
        m = pattern.search(r["path"])
        if m:
            out[int(m.group(1))] |= all_meet(r["there"])
    return dict(sorted(out.items()))


def share_meeting_here(stem: str, seed: int) -> float | None:
    """The share of a run's evaluations (its committed learning curve) that
    meet the bar here: no fall and a speed error at most the bar."""
    curves = sorted(REPO.glob(f"docs/fidelity/session*/{stem}-seed{seed}.csv"))
    if not curves:
        return None
    rows = list(csv.DictReader(curves[0].open()))
    return sum(meets({"fell": float(r["eval_fell"]) != 0, "speed_error": float(r["eval_speed_error"])}) for r in rows) / len(rows)


def main() -> None:
    hits = total = 0
    shares: list[tuple[float, bool]] = []
    print("attempt | seeds (T transfers) | transferring | of seeds 1-3 | its rate cubed")
    for name, (stem, files) in ATTEMPTS.items():
        s = seeds_of(stem, files)
        marks = " ".join(f"{k}:{'T' if v else '.'}" for k, v in s.items())
        canon = sum(v for k, v in s.items() if k <= 3)
        rate = sum(s.values()) / len(s)
        print(f"{name} | {marks} | {sum(s.values())} of {len(s)} | {canon} of {sum(1 for k in s if k <= 3)} | {rate ** 3:.2f}")
        hits += sum(s.values())
        total += len(s)
        shares += [(h, v) for k, v in s.items() if (h := share_meeting_here(stem, k)) is not None]
    p = hits / total
    print(f"pooled: {hits} of {total} seeds transfer, p = {p:.2f}; three independent seeds all transfer with p^3 = {p ** 3:.2f}")
    # A here-only chooser: the share of a run's evaluations that met the bar here.
    h = np.array([a for a, _ in shares])
    ok = np.array([b for _, b in shares])
    top = h >= np.median(h)
    print(f"share of a run's evaluations meeting the bar here ({len(h)} runs): median {np.median(h[ok]):.2f} for the seeds that"
          f" transfer, {np.median(h[~ok]):.2f} for the others; the upper half by it transfers {ok[top].sum()} of {top.sum()},"
          f" the lower half {ok[~top].sum()} of {(~top).sum()}")


if __name__ == "__main__":
    main()
