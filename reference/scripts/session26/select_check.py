# Session 26 diagnostic (docs/fidelity.md): can this project's hardest model (Bullet's rail points with the stale brake
# at a fixed torque), used only to choose between a run's two files, pick the one that transfers? Every slow-walk file
# of attempts 14-21 whose reference results are committed is evaluated here on that model, on the transfer's episode
# seeds and on five held-out ones (11-15, never run in the reference), and each training run's choice (the file with
# fewer falls, then the lower mean error) is set beside always taking the best or the final file.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session26/select_check.py [--jobs 2] [--brake 8]
import concurrent.futures as cf
import sys
import tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import transfer as T

REPO = Path(__file__).resolve().parents[3]
FILES = [f"docs/fidelity/session{s}/transfer-attempt{a}.json"
         for s, a in ((21, 14), (22, 15), (23, 16), (23, 17), (24, 18), (24, 19), (25, "19-more"), (25, 21))]
BULLET = ("contact_recycling=false", "rail_clearance=0.000038", "rail_manifold=bullet", "rail_stick_trigger=stale")
TRANSFER_SEEDS = [1000003, 1, 2]
HELD_OUT = [11, 12, 13, 14, 15]


def main():
    jobs = int(sys.argv[sys.argv.index("--jobs") + 1]) if "--jobs" in sys.argv else 1
    brake = sys.argv[sys.argv.index("--brake") + 1] if "--brake" in sys.argv else "8"
    config = BULLET + (f"rail_brake_torque={brake}",)
    tmp = tempfile.TemporaryDirectory()
    rows, nominal = T.slow_walk_rows(FILES, Path(tmp.name))
    seeds = TRANSFER_SEEDS + HELD_OUT
    todo = [("here", str(nominal[r["path"]]), s, config) for r in rows for s in seeds]
    with cf.ProcessPoolExecutor(jobs) as ex:
        flat = list(ex.map(T._run, todo))
    k = len(seeds)
    here = {r["path"]: flat[k * i:k * i + k] for i, r in enumerate(rows)}
    there_err = np.array([np.mean([e["speed_error"] for e in r["there"]]) for r in rows])
    print(f"{len(rows)} slow-walk files, model: Bullet's points, stale brake {brake} N m, randomisation dropped")
    for name, sl in (("transfer seeds", slice(0, 3)), ("held-out seeds 11-15", slice(3, k))):
        err = np.array([np.mean([e["speed_error"] for e in here[r["path"]][sl]]) for r in rows])
        rho = T.spearman(err, there_err)
        print(f"  {name}: Spearman(mean error here, there) {rho:+.2f}")
    # One training run = the best and the final file of one out directory.
    runs = {}
    for r in rows:
        stem = Path(r["path"]).name.split(".")[0]
        runs.setdefault((Path(r["path"]).parent.name, stem), {})["best" if ".best-" in r["path"] else "final"] = r
    print(f"{len(runs)} training runs; a run transfers when its chosen file meets the bar there in 3 of 3 episodes")
    counts = {"always best": 0, "always final": 0, "either (an oracle)": 0, "chosen on held-out seeds": 0, "chosen on transfer seeds": 0}
    lines = []
    for (sess, stem), pair in sorted(runs.items()):
        if set(pair) != {"best", "final"}:
            continue
        ok = {w: T.all_meet(pair[w]["there"]) for w in pair}

        def score(w, sl):
            eps = here[pair[w]["path"]][sl]
            return (sum(e["fell"] for e in eps), float(np.mean([e["speed_error"] for e in eps])))

        pick_h = min(pair, key=lambda w: score(w, slice(3, k)))
        pick_t = min(pair, key=lambda w: score(w, slice(0, 3)))
        counts["always best"] += ok["best"]
        counts["always final"] += ok["final"]
        counts["either (an oracle)"] += ok["best"] or ok["final"]
        counts["chosen on held-out seeds"] += ok[pick_h]
        counts["chosen on transfer seeds"] += ok[pick_t]
        sb, sf = score("best", slice(3, k)), score("final", slice(3, k))
        lines.append(f"  {sess}/{stem}: there best {'meets' if ok['best'] else 'misses'}, final {'meets' if ok['final'] else 'misses'};"
                     f" held-out here best {sb[1]:.3f} m/s ({sb[0]} falls), final {sf[1]:.3f} ({sf[0]}) -> {pick_h}")
    print("\n".join(lines))
    n = sum(1 for p in runs.values() if set(p) == {"best", "final"})
    for name, c in counts.items():
        print(f"  {name}: {c} of {n} runs transfer")


if __name__ == "__main__":
    main()
