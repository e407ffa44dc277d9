# Session 20 diagnostic (docs/fidelity.md, session 20):
#   cd reference && PYTHONPATH=. PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python scripts/session20/surge_predicts.py \
#     --surge 7 ../docs/fidelity/session18/transfer-attempt11.json ../docs/fidelity/session19/transfer-*.json
"""Does this model under a surge predict the reference? Every policy of the given transfer tables (their
'there' already measured) is run here once more with `surge_force` added (a fixed RMS, the policy's own
randomisation dropped as transfer does), on the same episode seeds; printed beside its nominal 'here' and
its 'there', with the rank correlation of the three columns' mean errors. Nothing is trained or tuned."""
import argparse
import json
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from pmtg_reference import transfer

REPO = Path(__file__).resolve().parents[3]


def rank(x):
    return np.argsort(np.argsort(x)).astype(float)


def spearman(a, b):
    return float(np.corrcoef(rank(np.array(a)), rank(np.array(b)))[0, 1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("tables", nargs="+", type=Path)
    ap.add_argument("--surge", type=float, default=7.0, help="surge_force RMS (N) here")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    rows = {}
    for t in a.tables:
        for r in json.loads(t.read_text()):
            if r["bar"] == 0.08:  # the slow walk
                rows.setdefault(r["path"], r)
    rows = list(rows.values())
    with tempfile.TemporaryDirectory() as d:
        jobs = []
        for r in rows:
            policy = transfer.nominal(REPO / r["path"], Path(d))
            for seed in r["seeds"]:
                jobs.append((policy, seed))
        with ThreadPoolExecutor(a.jobs) as ex:
            out = list(ex.map(lambda j: transfer.here(j[0], j[1], [f"surge_force={a.surge}"]), jobs))
    k = 0
    means = {"here": [], "surged": [], "there": []}
    print(f"| policy | here | here, surge {a.surge:g} N | there |\n|---|---|---|---|")
    for r in rows:
        n = len(r["seeds"])
        surged, k = out[k:k + n], k + n
        cells = []
        for side, rs in (("here", r["here"]), ("surged", surged), ("there", r["there"])):
            errs = [x["speed_error"] for x in rs]
            means[side].append(float(np.mean(errs)))
            met = sum((not x["fell"]) and x["speed_error"] <= 0.08 for x in rs)
            cells.append(f"{min(errs):.3f}-{max(errs):.3f}, {sum(x['fell'] for x in rs)} falls, {met}/{n}")
        print(f"| `{r['path']}` | " + " | ".join(cells) + " |", flush=True)
    print(f"\nSpearman rank correlation of the mean errors over {len(rows)} files: here vs there "
          f"{spearman(means['here'], means['there']):.2f}, surged vs there {spearman(means['surged'], means['there']):.2f}")


if __name__ == "__main__":
    sys.exit(main())
