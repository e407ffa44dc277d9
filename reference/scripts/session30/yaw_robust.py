# Session 30 diagnostic (docs/fidelity.md): do the slow walks hold their course here against a yaw torque of either sign,
# and does that predict which files transfer? Every slow-walk file of the given transfer JSON files is run here (its
# randomisation dropped, as the transfer does) on the transfer's episode seeds with a constant chassis yaw torque
# (`yaw_torque`, N m) of each given value, and set beside its committed reference result (3 of 3 episodes meeting the
# bar there, or not).
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session30/yaw_robust.py [--jobs 2] [--torques -0.75,0.75] \
#       docs/fidelity/session29/transfer-attempt28.json ...
# With --choose BEST,FINAL [BEST,FINAL ...] (policy files, repo-relative) it runs nothing in the reference: per pair it
# prints each file's torque episodes here and chooses the one meeting the bar in more of them, ties to the lower worst
# error here (the chooser fixed in docs/results/reproduce.sh before session 30's seeds 7 and 8).
import argparse
import concurrent.futures as cf
import tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import transfer as T

SEEDS = [1000003, 1, 2]


def summary(job):
    path, seed, torque = job
    s = T.eval_summary(Path(path), seed, (f"yaw_torque={torque}",))
    return {"fell": s["fell"], "speed_error": s["mean_abs_speed_error"], "yaw": s["final_yaw"]}


def torque_episodes(policies, torques, jobs):
    """Each policy file's episodes here, one per torque and episode seed."""
    todo = [(str(p), s, t) for p in policies for t in torques for s in SEEDS]
    with cf.ProcessPoolExecutor(jobs) as ex:
        flat = list(ex.map(summary, todo))
    k = len(torques) * len(SEEDS)
    return [flat[k * i:k * i + k] for i in range(len(policies))]


def choose(pairs, torques, jobs):
    tmp = tempfile.TemporaryDirectory()
    files = [f for pair in pairs for f in pair.split(",")]
    runs = torque_episodes([T.nominal(T.REPO / f, Path(tmp.name)) for f in files], torques, jobs)
    eps = dict(zip(files, runs))
    print(f"here with yaw_torque in {torques} N m on episode seeds {SEEDS} (randomisation dropped); nothing run there")
    for pair in pairs:
        scored = []
        for f in pair.split(","):
            e = eps[f]
            n_met, worst = sum(T.meets(x) for x in e), max(x["speed_error"] for x in e)
            falls = sum(x["fell"] for x in e)
            print(f"{f}: {n_met}/{len(e)} meet the bar{f', {falls} falls' if falls else ''}, errors"
                  f" {min(x['speed_error'] for x in e):.3f}-{worst:.3f}, yaw"
                  f" {min(x['yaw'] for x in e):+.2f} to {max(x['yaw'] for x in e):+.2f}")
            scored.append((-n_met, worst, f))
        print(f"  chosen: {min(scored)[2]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="*", help="transfer JSON files (repo-relative)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--torques", default="-0.75,0.75")
    ap.add_argument("--choose", nargs="+", metavar="BEST,FINAL", help="choose between each pair of policy files")
    a = ap.parse_args()
    torques = [float(t) for t in a.torques.split(",")]
    if a.choose:
        choose(a.choose, torques, a.jobs)
        return
    tmp = tempfile.TemporaryDirectory()
    rows, nominal = T.slow_walk_rows(a.files, Path(tmp.name))
    runs = torque_episodes([nominal[r["path"]] for r in rows], torques, a.jobs)
    print(f"{len(rows)} slow-walk files; here with yaw_torque in {torques} N m on episode seeds {SEEDS} (randomisation dropped)")
    print("file | here, no torque | here, under the torques: error range, episodes meeting the bar, final yaw range | there")
    robust, transfers, worst, there_err = [], [], [], []
    for r, eps in zip(rows, runs):
        errs = [e["speed_error"] for e in eps]
        n_met = sum(T.meets(e) for e in eps)
        falls = sum(e["fell"] for e in eps)
        yaws = [e["yaw"] for e in eps]
        ok_there = T.all_meet(r["there"])
        robust.append(n_met == len(eps))
        transfers.append(ok_there)
        worst.append(max(errs))
        there_err.append(float(np.mean([e["speed_error"] for e in r["there"]])))
        h0 = [e["speed_error"] for e in r["here"]]
        print(f"{r['path']} | {min(h0):.3f}-{max(h0):.3f} | {min(errs):.3f}-{max(errs):.3f}, {n_met}/{len(eps)}"
              f"{f', {falls} falls' if falls else ''}, yaw {min(yaws):+.2f} to {max(yaws):+.2f} | "
              f"{min(e['speed_error'] for e in r['there']):.3f}-{max(e['speed_error'] for e in r['there']):.3f}"
              f" ({'3/3' if ok_there else 'misses'})")
    robust, transfers = np.array(robust), np.array(transfers)
    print(f"robust here (every torque episode meets the bar): {robust.sum()} of {len(rows)}; of those, {int((robust & transfers).sum())} transfer;"
          f" of the {int((~robust).sum())} others, {int((~robust & transfers).sum())} transfer")
    rho = T.spearman(worst, there_err)
    print(f"Spearman(worst error here under the torques, mean error there): {rho:+.2f}")


if __name__ == "__main__":
    main()
