"""One model key swept over values: per value and TG (the suite's six, 25 s,
no pushes), forward distance, roll and pitch std, the link-link contact force
per control step (median, p95, mean, share of steps above 100 N) and the
control steps per second of the trace, beside the reference's figures from the
committed suite (docs/fidelity/suite.json).

    cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session22/model_sweep.py hip_joints impulse,multibody
"""

from __future__ import annotations

import sys
import time

import numpy as np

from pmtg_reference import ours, suite

sys.path.insert(0, str(suite.REPO / "reference/scripts/session21"))
from rail_clearance import reference_figures  # noqa: E402


def parse(v: str):
    try:
        return float(v)
    except ValueError:
        return v


def main(argv: list[str]) -> int:
    key, values = argv[0], [parse(v) for v in argv[1].split(",")]
    extra = dict(kv.split("=", 1) for kv in argv[2:])
    extra = {k: parse(v) for k, v in extra.items()}
    ref = reference_figures()
    print(f"| TG | {key} | distance (m) here / there | roll std | pitch std "
          "| link force median / p95 / mean (N) | steps > 100 N | trace s |")
    print("|---|---|---|---|---|---|---|---|")
    for name, path in suite.TG_FILES.items():
        r = ref[name]
        for val in values:
            t0 = time.perf_counter()
            t = ours.trace(config_file=path, config={"pushes": False, key: val, **extra})
            took = time.perf_counter() - t0
            m = ours.trace_metrics(t)
            f = np.array([row["self_contact_force"] for row in t["rows"]])
            fell = " (fell)" if m["fell"] else ""
            print(f"| {name} | {val} | {m['distance']:.2f}{fell} / {r['forward distance (m)']:.2f} "
                  f"| {m['roll_std']:.3f} / {r['roll std (rad)']:.3f} | {m['pitch_std']:.3f} / {r['pitch std (rad)']:.3f} "
                  f"| {np.median(f):.0f} / {np.percentile(f, 95):.0f} / {f.mean():.0f} | {(f > 100).mean():.2f} "
                  f"| {took:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
