"""Does a gap between the side rails' inner plates and the inboard upper links
(`rail_clearance`) make this model's open-loop TG replays look like the
reference's?  Per clearance and TG (the suite's six, 25 s, no pushes): forward
distance, roll and pitch std, and the link-link contact force per control step
(median, p95, mean, share of steps above 100 N), beside the reference's figures
from the committed suite (docs/fidelity/suite.json).

    cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session21/rail_clearance.py 0,0.0002,0.0005,0.001
"""

from __future__ import annotations

import json
import sys

import numpy as np

from pmtg_reference import ours, suite


def reference_figures() -> dict:
    rows = json.loads((suite.REPO / "docs/fidelity/suite.json").read_text())
    out: dict = {}
    for r in rows:
        if r["group"] != "TG replay":
            continue
        name = r["case"].split(" TG")[0]
        out.setdefault(name, {})[r["metric"]] = r["reference"]
    return out


def main(argv: list[str]) -> int:
    clearances = [float(v) for v in (argv[0] if argv else "0,0.0005").split(",")]
    ref = reference_figures()
    print("| TG | rail_clearance (mm) | distance (m) here / there | roll std | pitch std | link force median / p95 / mean (N) | steps > 100 N |")
    print("|---|---|---|---|---|---|---|")
    for name, path in suite.TG_FILES.items():
        r = ref[name]
        for c in clearances:
            t = ours.trace(config_file=path, config={"pushes": False, "rail_clearance": c})
            m = ours.trace_metrics(t)
            f = np.array([row["self_contact_force"] for row in t["rows"]])
            fell = " (fell)" if m["fell"] else ""
            print(f"| {name} | {c * 1000:g} | {m['distance']:.2f}{fell} / {r['forward distance (m)']:.2f} "
                  f"| {m['roll_std']:.3f} / {r['roll std (rad)']:.3f} | {m['pitch_std']:.3f} / {r['pitch std (rad)']:.3f} "
                  f"| {np.median(f):.0f} / {np.percentile(f, 95):.0f} / {f.mean():.0f} | {(f > 100).mean():.2f} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
