# Session 29 diagnostic (docs/fidelity.md): how the slow walks' heading and their course along world x evolve over
# an episode, here (nominal: the policy's randomisation dropped, as the transfer runs it) and there (the mirror), in
# 5 s windows: mean body yaw, mean forward speed (world x, the bar's metric) against the target, the window's share
# of the episode's speed error, and there the direction of travel (atan2 of the chassis' y and x displacement).
#   cd reference && PMTG_ARS_BIN=../target/release/pmtg-ars PYTHONPATH=. ../.venv-ref/bin/python \
#       scripts/session29/heading_course.py POLICY.json [SEED ...]
import csv
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import mirror as M
from pmtg_reference import transfer as T

WINDOW = 500  # control steps (5 s)


def here_trace(policy: Path, seed: int, tmp: Path):
    out = tmp / f"h{seed}"
    subprocess.run([T.ars_binary(), "eval", "--policy", str(policy), "--seed", str(seed), "--pushes", "true",
                    "--summary-only", "--out", str(out)], check=True, capture_output=True)
    rows = list(csv.DictReader(open(out / "trace.csv")))
    return {k: np.array([float(r[k]) for r in rows]) for k in ("forward_speed", "target_speed", "yaw", "distance")}


def there_trace(policy: Path, seed: int):
    tr = {k: [] for k in ("forward_speed", "target_speed", "yaw", "x", "y")}
    start = []

    def record(env, info):
        x, y, _ = env.env.minitaur.GetBasePosition()
        if info is None:
            start[:] = [x, y]
            return
        for k, v in (("forward_speed", info["forward_speed"]), ("target_speed", info["target_speed"]),
                     ("yaw", env.heading()), ("x", x - start[0]), ("y", y - start[1])):
            tr[k].append(v)

    M.run_policy(str(policy), seed, pushes=True, on_step=record)
    return {k: np.array(v) for k, v in tr.items()}


def windows(tr, travel=False):
    err = np.abs(tr["forward_speed"] - tr["target_speed"])
    total = err.sum()
    out = []
    for a in range(0, len(err), WINDOW):
        b = min(a + WINDOW, len(err))
        s = f"{np.mean(tr['yaw'][a:b]):+.2f} {np.mean(tr['forward_speed'][a:b]):.2f}/{np.mean(tr['target_speed'][a:b]):.2f} {err[a:b].sum() / total:.2f}"
        if travel:
            x, y = tr["x"], tr["y"]
            x0, y0 = (x[a - 1], y[a - 1]) if a else (0.0, 0.0)
            s += f" t{math.atan2(y[b - 1] - y0, x[b - 1] - x0):+.2f}"
        out.append(s)
    return out, float(np.mean(err))


def main():
    policy = Path(sys.argv[1]).resolve()
    seeds = [int(s) for s in sys.argv[2:]] or [1000003, 1, 2]
    with tempfile.TemporaryDirectory() as d:
        nom = T.nominal(policy, Path(d))
        print(f"{policy.name}: per 5 s window 'mean yaw, mean v/v_T (world x), share of the episode's error'"
              " (there also 't': direction of travel, rad)")
        for seed in seeds:
            h, eh = windows(here_trace(nom, seed, Path(d)))
            t, et = windows(there_trace(nom, seed), travel=True)
            print(f"seed {seed}: here error {eh:.3f} | there error {et:.3f}")
            for k, (a, b) in enumerate(zip(h, t)):
                print(f"  {5 * k:2d}-{5 * k + 5:2d} s  here {a:24s} | there {b}")


if __name__ == "__main__":
    main()
