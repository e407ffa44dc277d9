# Session 24 diagnostic (docs/fidelity.md): does a candidate model, used only to evaluate, predict how the policies
# fare in the reference? Every slow-walk policy of attempts 14-18 (sessions 21-24, whose reference results are
# committed in their transfer-attempt*.json) is evaluated here on each candidate model (its randomisation dropped, as
# the transfer does; the same episode seeds 1000003, 1, 2, pushes on), and the per-file mean speed errors are ranked
# against the reference's (Spearman), with the files that meet the bar in 3 of 3 episodes and the falls counted.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session24/predict.py [--jobs 2]
import concurrent.futures as cf
import sys
import tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import transfer as T

REPO = Path(__file__).resolve().parents[3]
FILES = [f"docs/fidelity/session{s}/transfer-attempt{a}.json" for s, a in ((21, 14), (22, 15), (23, 16), (23, 17), (24, 18))]
# Every candidate sets every rail key, so a policy trained on another model is evaluated on this one.
DEFAULT = ("contact_recycling=true", "rail_clearance=0", "rail_manifold=fresh", "rail_stick_trigger=push")
FIXED = ("contact_recycling=false", "rail_clearance=0.000038", "rail_manifold=fresh", "rail_stick_trigger=push")
BULLET = ("contact_recycling=false", "rail_clearance=0.000038", "rail_manifold=bullet", "rail_stick_trigger=stale")
MODELS = {
    "as trained (the transfer's 'here')": None,
    "default model": DEFAULT,
    "fixed rail contact": FIXED,
    "Bullet's points": BULLET,
    "Bullet's points, stale brake 4 N m": BULLET + ("rail_brake_torque=4",),
    "Bullet's points, stale brake 8 N m": BULLET + ("rail_brake_torque=8",),
}
SEEDS = [1000003, 1, 2]


def main():
    jobs = int(sys.argv[sys.argv.index("--jobs") + 1]) if "--jobs" in sys.argv else 1
    tmp = tempfile.TemporaryDirectory()
    rows, nominal = T.slow_walk_rows(FILES, Path(tmp.name))
    there_err = np.array([np.mean([e["speed_error"] for e in r["there"]]) for r in rows])
    there_met = np.array([T.all_meet(r["there"]) for r in rows])
    there_falls = np.array([sum(e["fell"] for e in r["there"]) for r in rows])
    print(f"{len(rows)} slow-walk files; in the reference {there_met.sum()} meet the bar in 3 of 3 episodes, {there_falls.sum()} of {3 * len(rows)} episodes fall")
    for name, config in MODELS.items():
        if config is None:
            here = [r["here"] for r in rows]
        else:
            todo = [("here", str(nominal[r["path"]]), s, config) for r in rows for s in SEEDS]
            with cf.ProcessPoolExecutor(jobs) as ex:
                flat = list(ex.map(T._run, todo))
            here = [flat[3 * i:3 * i + 3] for i in range(len(rows))]
        err = np.array([np.mean([e["speed_error"] for e in h]) for h in here])
        met = np.array([T.all_meet(h) for h in here])
        falls = np.array([sum(e["fell"] for e in h) for h in here])
        rho = T.spearman(err, there_err)
        agree = (met == there_met).mean()
        print(f"{name}: Spearman(mean error here, there) {rho:+.2f}; files meeting the bar 3/3 here {met.sum()} (of them also there {(met & there_met).sum()});"
              f" met/missed agreement {agree:.2f}; falls here {falls.sum()} (episodes), files falling in both {((falls > 0) & (there_falls > 0)).sum()} of {(there_falls > 0).sum()} falling there;"
              f" mean error here {err.mean():.3f} m/s (there {there_err.mean():.3f})", flush=True)


if __name__ == "__main__":
    main()
