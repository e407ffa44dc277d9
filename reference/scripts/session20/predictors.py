# Session 20 diagnostic (docs/fidelity.md, session 20):
#   cd reference && PYTHONPATH=. PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python scripts/session20/predictors.py \
#     --condition self_contact_frequency=10 --condition self_contact_frequency=300 ... \
#     ../docs/fidelity/session18/transfer-attempt11.json ../docs/fidelity/session19/transfer-attempt12.json ../docs/fidelity/session19/transfer-fresh-seeds.json
"""Is any perturbation of this model a predictor of the reference? Every slow-walk policy of the given
transfer tables (their 'there' already measured) is run here under each condition (one or more KEY=VALUE
config overrides, comma-separated; the policy's own randomisation dropped as transfer does) on the tables'
episode seeds. Printed: each file's mean speed error per condition beside its nominal 'here' and its
'there', and per condition the rank correlation with 'there' over the files and where the files that meet
the bar there rank. Nothing is trained or tuned."""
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
    ap.add_argument("--condition", action="append", required=True, help="KEY=VALUE[,KEY=VALUE...] (repeatable)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None, help="also write every episode's result here")
    ap.add_argument("--seeds", default=None, help="episode seeds under the conditions (default: the tables')")
    a = ap.parse_args()
    rows = {}
    for t in a.tables:
        for r in json.loads(t.read_text()):
            if r["bar"] == 0.08:  # the slow walk
                rows.setdefault(r["path"], r)
    rows = list(rows.values())
    conds = [c.split(",") for c in a.condition]
    # The episode seeds of each file under the conditions.
    seeds = [[int(x) for x in a.seeds.split(",")] if a.seeds else r["seeds"] for r in rows]
    with tempfile.TemporaryDirectory() as d:
        jobs = []
        for i, r in enumerate(rows):
            policy = transfer.nominal(REPO / r["path"], Path(d))
            for c, kvs in enumerate(conds):
                for seed in seeds[i]:
                    jobs.append((i, c, policy, seed, kvs))
        with ThreadPoolExecutor(a.jobs) as ex:
            out = list(ex.map(lambda j: (j[0], j[1], j[3], transfer.here(j[2], j[3], j[4])), jobs))
    if a.json:
        a.json.write_text(json.dumps([{"path": rows[i]["path"], "condition": a.condition[c], "seed": seed, **res} for i, c, seed, res in out], indent=1))
    err = np.zeros((len(rows), len(conds)))
    falls = np.zeros((len(rows), len(conds)), dtype=int)
    for i, c, _, res in out:
        err[i, c] += res["speed_error"] / len(seeds[i])
        falls[i, c] += int(res["fell"])
    here = [float(np.mean([x["speed_error"] for x in r["here"]])) for r in rows]
    there = [float(np.mean([x["speed_error"] for x in r["there"]])) for r in rows]
    passes = [i for i, r in enumerate(rows) if transfer.all_meet(r["there"])]
    head = " | ".join(a.condition)
    print(f"Mean speed error over the episode seeds (falls in brackets).\n\n| policy | there | here | {head} |\n|---|---|---|" + "---|" * len(conds))
    for i, r in enumerate(rows):
        cells = " | ".join(f"{err[i, c]:.3f}" + (f" ({falls[i, c]})" if falls[i, c] else "") for c in range(len(conds)))
        mark = " (meets the bar there)" if i in passes else ""
        print(f"| `{r['path']}`{mark} | {there[i]:.3f} | {here[i]:.3f} | {cells} |")
    print(f"\nOver {len(rows)} files; rank 1 = lowest error; the files meeting the bar there: {len(passes)}.\n")
    print("| condition | rank correlation with there | ranks of the files meeting the bar there |\n|---|---|---|")
    combined = [("the conditions' mean", list(err.mean(axis=1))), ("the conditions' worst", list(err.max(axis=1)))]
    for name, col in [("nominal (here)", here)] + [(a.condition[c], list(err[:, c])) for c in range(len(conds))] + combined:
        rk = rank(np.array(col)) + 1
        print(f"| {name} | {spearman(col, there):.2f} | {', '.join(str(int(rk[i])) for i in passes)} |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
