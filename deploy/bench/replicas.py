"""ARS rollouts/s against 1, 2 and 3 local pmtg-server replicas, beside
in-process, measured in one run (rounds alternate the order).

    cargo build --release -p pmtg-server -p pmtg-ars
    python deploy/bench/replicas.py --rounds 2 --rollouts 64

Each case is one `pmtg-ars train --env minitaur` run of --rollouts rollouts
(default episodes, 2,500 control steps each) from the same seed; the figure
is pmtg-ars's own "rollouts/s" line. Every replica is a separate process on
this machine, so all of them share its cores: on 2 cores, more replicas
cannot run more rollouts at once than in-process does (say so when quoting).
"""
from __future__ import annotations

import argparse
import pathlib
import re
import statistics
import subprocess
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]


def run_case(ars: str, targets: list[str], rollouts: int, out: pathlib.Path) -> float:
    cmd = [ars, "train", "--env", "minitaur", "--max-rollouts", str(rollouts), "--seed", "1", "--out", str(out)]
    for t in targets:
        cmd += ["--target", t]
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    m = re.search(r"\(([\d.]+) rollouts/s", r.stderr)
    if not m:
        raise RuntimeError(r.stderr)
    return float(m.group(1))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--rollouts", type=int, default=64)
    p.add_argument("--bin-dir", default=str(ROOT / "target" / "release"))
    a = p.parse_args()
    server, ars = f"{a.bin_dir}/pmtg-server", f"{a.bin_dir}/pmtg-ars"
    procs, addrs = [], []
    for _ in range(3):
        proc = subprocess.Popen([server, "--listen", "127.0.0.1:0"], stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
        procs.append(proc)
        addrs.append(proc.stdout.readline().strip())
    cases = {"in-process": [], "1 replica": addrs[:1], "2 replicas": addrs[:2], "3 replicas": addrs[:3]}
    got: dict[str, list[float]] = {k: [] for k in cases}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for rnd in range(a.rounds):
                order = list(cases) if rnd % 2 == 0 else list(reversed(cases))
                for name in order:
                    out = pathlib.Path(tmp) / f"{name.replace(' ', '-')}-{rnd}"
                    got[name].append(run_case(ars, cases[name], a.rollouts, out))
                    print(f"round {rnd + 1}: {name}: {got[name][-1]:.2f} rollouts/s", flush=True)
    finally:
        for proc in procs:
            proc.terminate()
            proc.wait()
    base = statistics.median(got["in-process"])
    print(f"\n| case | rollouts/s (median of {a.rounds}) | vs in-process |\n|---|---|---|")
    for name, v in got.items():
        m = statistics.median(v)
        print(f"| {name} | {m:.2f} | {m / base:.2f}x |")


if __name__ == "__main__":
    main()
