# Session 33 diagnostic (docs/fidelity.md): which values of this model's uncertain keys give the slow walk's TG the
# reference's open-loop speed map? The map: the TG alone (zero action plus seeded random actions at 2% of the bounds,
# three seeds per point) at 15 points of (frequency, amplitude, height), 15 s, no pushes, the speed along x over
# seconds 3-15. The reference's map depends only on the commanded motor angles, which depend only on the TG and the
# actions, so it is computed once (cached in a JSON file beside this project's outputs); each candidate model (a set
# of config overrides on the slow-walk recipe's model) then costs only this project's runs. Printed per candidate: the
# mean over the points of |here - there| (the medians over the seeds), and each point's here / there.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session33/speed_map.py [--jobs 2]
#       [--reference-cache FILE] [--candidate "key=value,key=value"] ...   ("base": the recipe's model with its
#       randomised keys at their defaults, as the transfer's "here" runs it)
# Never trains against the reference: it compares open-loop replays of the same commands, as the suite does.
from __future__ import annotations

import concurrent.futures as cf
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from pmtg_reference import experiments as X

from gain import SKIP, model_config, opt, tg_trace  # this folder's helpers (the script's folder is on sys.path)

REPO = Path(__file__).resolve().parents[3]
POLICY = "docs/fidelity/session29/walk-head-seed2.best-policy.json"  # attempt 28's model (the recipe's keys)
H0 = -0.070604
POINTS = [(f, a, H0) for f in (2.0, 2.3, 2.69) for a in (0.325, 0.45, 0.5, 0.55)] + [(2.3, 0.5, h) for h in (-0.2, 0.05, 0.15)]
SEEDS = (1, 2, 3)


def run_config(config, point, seed, overrides=None) -> dict:
    f, a, h = point
    return tg_trace(config, f, a, h, perturb=seed, overrides=overrides)


def speed(xs, dt) -> float:
    n = len(xs)
    return float((xs[n - 1] - xs[SKIP]) / ((n - 1 - SKIP) * dt)) if n > SKIP + 1 else float("nan")


def reference_job(job):
    config, point, seed = job
    t = run_config(config, point, seed)
    ref = X.reference_replay([r["targets"] for r in t["rows"]])
    return {"point": list(point), "seed": seed, "there_v": speed([r["distance"] for r in ref], t["control_dt"]),
            "there_fell": bool(ref[-1]["fell"])}


def here_job(job):
    config, point, seed, overrides = job
    t = run_config(config, point, seed, overrides)
    rows = t["rows"]
    return {"point": list(point), "seed": seed, "here_v": speed([r["distance"] for r in rows], t["control_dt"]),
            "here_fell": bool(rows[-1]["fell"])}


def parse_candidate(spec: str) -> dict:
    if spec == "base":
        return {}
    out = {}
    for kv in spec.split(","):
        if "=" not in kv:
            raise SystemExit(f"--candidate {spec!r}: {kv!r} is not key=value")
        k, v = kv.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    jobs = int(opt(args, "--jobs", "2"))
    cache = Path(opt(args, "--reference-cache", str(REPO / "docs/fidelity/session33/speed-map-reference.json")))
    candidates = []
    while "--candidate" in args:
        candidates.append(opt(args, "--candidate", None))
    candidates = candidates or ["base"]
    config = model_config(POLICY)
    with cf.ProcessPoolExecutor(jobs) as ex:
        if cache.exists():
            ref = json.loads(cache.read_text())
        else:
            ref = list(ex.map(reference_job, [(config, p, s) for p in POINTS for s in SEEDS]))
            cache.write_text(json.dumps(ref, indent=1))
        there = {tuple(p): np.median([r["there_v"] for r in ref if tuple(r["point"]) == tuple(p)]) for p in POINTS}
        print(f"# the reference's map: {cache.name}; model: {POLICY}'s (randomisation dropped) plus each candidate's "
              f"overrides; points (frequency, amplitude, height); speed along x, 3-15 s, median of seeds {SEEDS}")
        print("candidate | mean |here - there| (m/s) | mean here - there | per point here/there")
        for spec in candidates:
            over = parse_candidate(spec)
            try:
                res = list(ex.map(here_job, [(config, p, s, over) for p in POINTS for s in SEEDS]))
            except subprocess.CalledProcessError as e:
                print(f"{spec} | refused: {e.stderr.strip().splitlines()[-1] if e.stderr else e}", flush=True)
                continue
            here = {tuple(p): np.median([r["here_v"] for r in res if tuple(r["point"]) == tuple(p)]) for p in POINTS}
            falls = sum(r["here_fell"] for r in res)
            diffs = [here[tuple(p)] - there[tuple(p)] for p in POINTS]
            cells = " ".join(f"{p[0]:g}/{p[1]:g}/{p[2]:+.2f}:{here[tuple(p)]:.2f}/{there[tuple(p)]:.2f}" for p in POINTS)
            print(f"{spec} | {np.mean(np.abs(diffs)):.3f} | {np.mean(diffs):+.3f} | {cells}"
                  f"{f' | {falls} falls here' if falls else ''}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
