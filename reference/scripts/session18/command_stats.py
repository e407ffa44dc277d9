# Session 18 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python scripts/session18/command_stats.py POLICY...
"""What a policy does here on seed 1000003 (pushes on): its TG modulation, how much its leg
commands change from one control step to the next, and the side-rail force, from `pmtg-ars eval`'s
trace. Here only: nothing in it runs the reference."""
import csv, subprocess, sys, tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import transfer


def trace(policy, out):
    subprocess.run([transfer.ars_binary(), "eval", "--policy", policy, "--seed", "1000003", "--pushes", "true",
                    "--summary-only", "--out", out],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows = list(csv.DictReader(open(Path(out) / "trace.csv")))
    return lambda k: np.array([float(r[k]) for r in rows])


def main(policies):
    print("| policy | TG frequency (Hz) | TG amplitude (rad) | TG height (rad) | mean step change, swing / extension (rad) | rail force (N) |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for i, p in enumerate(policies):
            g = trace(p, f"{tmp}/{i}")
            sw = np.stack([g(f"swing_{j}") for j in range(4)])
            ex = np.stack([g(f"extension_{j}") for j in range(4)])
            f, a, h = g("tg_frequency"), g("tg_amplitude"), g("tg_height")
            print(f"| `{p}` | {f.mean():.2f} +- {f.std():.2f} | {a.mean():.3f} +- {a.std():.3f} | {h.mean():.3f} +- {h.std():.3f} "
                  f"| {np.abs(np.diff(sw, axis=1)).mean():.4f} / {np.abs(np.diff(ex, axis=1)).mean():.4f} | {g('self_contact_force').mean():.1f} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__ + "\nusage: command_stats.py POLICY...")
    main(sys.argv[1:])
