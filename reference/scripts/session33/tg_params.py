# Session 33 diagnostic (docs/fidelity.md): what a slow-walk policy does with the TG when the reference walks slower
# than it learnt. Per file (its randomisation dropped) and episode seed, with pushes, over the hold (seconds 9-16): the
# mean TG frequency, amplitude and height the policy applies, here (`pmtg-ars eval`) and there (the mirror), and there
# the speed-error integral it observes (`speed_integral_limit`: the share of the hold at the clamp) and its speed
# estimate, beside the episode's mean speed error in both.
#   cd reference && PYTHONPATH=. PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python \
#       scripts/session33/tg_params.py [--seed 1000003] [--jobs 2] FILE...
from __future__ import annotations

import concurrent.futures as cf
import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import mirror, transfer

from gain import opt  # this folder's option helper (the script's folder is on sys.path)

REPO = Path(__file__).resolve().parents[3]
HOLD = slice(900, 1600)


def one(job):
    path, seed = job
    with tempfile.TemporaryDirectory() as d:
        nom = transfer.nominal(REPO / path, Path(d))
        subprocess.run([transfer.ars_binary(), "eval", "--policy", str(nom), "--seed", str(seed), "--pushes", "true",
                        "--out", d], check=True, capture_output=True)
        rows = list(csv.DictReader(open(Path(d) / "trace.csv")))
        here = np.array([[float(r[k]) for k in ("tg_frequency", "tg_amplitude", "tg_height")] for r in rows[HOLD]])
        here_err = float(np.mean([abs(float(r["forward_speed"]) - float(r["target_speed"])) for r in rows]))
        limit = float(mirror.resolve(json.loads(nom.read_text())["config"])["speed_integral_limit"])
        rec = []

        def on_step(env, info):
            if info is not None:
                rec.append(list(env.ctl.tg.applied) + [env.speed_integral, env.speed_estimate])

        r = mirror.run_policy(str(nom), seed, pushes=True, on_step=on_step)
    there = np.array(rec[HOLD])
    at_clamp = float(np.mean(np.abs(there[:, 3]) >= 0.999 * limit)) if limit > 0 and len(there) else float("nan")
    return {"path": path, "here": here.mean(axis=0).tolist(), "here_error": here_err,
            "there": there[:, :3].mean(axis=0).tolist() if len(there) else None, "there_error": r["speed_error"],
            "there_fell": r["fell"], "integral": float(there[:, 3].mean()) if len(there) else None, "at_clamp": at_clamp,
            "speed_estimate": float(there[:, 4].mean()) if len(there) else None}


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    seed, jobs = int(opt(args, "--seed", "1000003")), int(opt(args, "--jobs", "2"))
    if not args:
        raise SystemExit("give one or more repo-relative policy files")
    with cf.ProcessPoolExecutor(jobs) as ex:
        res = list(ex.map(one, [(p, seed) for p in args]))
    print(f"episode seed {seed}, pushes on; means over the hold (seconds 9-16, target 0.40 m/s)")
    print("file | error here / there | frequency here / there (Hz) | amplitude here / there | height here / there | "
          "there: speed-error integral, share at the clamp, speed estimate")
    for x in res:
        if x["there"] is None:
            print(f"{Path(x['path']).name} | {x['here_error']:.3f} / {x['there_error']:.3f} (fell before the hold)")
            continue
        h, t = x["here"], x["there"]
        print(f"{Path(x['path']).name} | {x['here_error']:.3f} / {x['there_error']:.3f}{' fell' if x['there_fell'] else ''} | "
              f"{h[0]:.2f} / {t[0]:.2f} | {h[1]:.3f} / {t[1]:.3f} | {h[2]:+.3f} / {t[2]:+.3f} | "
              f"{x['integral']:+.3f}, {x['at_clamp']:.2f}, {x['speed_estimate']:.3f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
