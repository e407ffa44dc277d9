#!/usr/bin/env python3
"""One Minitaur env from Python through the server against the same env
in-process (Rust, one core), in one run; rounds alternate the order.

    cargo build --release -p pmtg-server
    python client-py/bench/bench_minitaur.py [--steps 3000] [--rounds 3]

In-process: `pmtg-bench --env minitaur --batch 1`'s first row (a one-env
session stepped in the benchmark's own process). Remote: `PmtgEnv("minitaur")`
(a `gymnasium.Env`, the info dict of every step included) on a release
`pmtg-server`, the zero action (the open-loop TG walk, pushes on), for each
transport installed. Prints control steps/s, p50 and p99 per step, and the
ratio remote / in-process per round (issue 12's goal: at least 0.75).

`--before` adds, each round, the native transport as it was before session 11:
a second server with `--steppers 0` (every step on tokio's blocking pool) and
the client's fixed 300 us spin (`PMTG_NATIVE_SPIN_US=300`).

`--unix` adds, each round, the native transport to a second server on a Unix
socket (`--listen unix:PATH`), beside the TCP loopback one.

`--config KEY=VALUE` (repeatable) sets a `minitaur` config key on both sides,
e.g. `--config self_collision=false` for a lighter physics step (about 25%
faster), to see the ratio at a step closer to a faster host's.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import re
import statistics
import subprocess
import tempfile

import numpy as np

import pmtg_client
from pmtg_client.connection import Connection

ROOT = pathlib.Path(__file__).resolve().parents[2]


def in_process(bench: str, steps: int, config: list[str]) -> float:
    cmd = [bench, "--env", "minitaur", "--steps", str(steps), "--batch", "1"]
    for kv in config:
        cmd += ["--config", kv]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    m = re.search(r"^in-process\s+envs\s+1\s+(\d+) env-steps/s", out, re.M)
    if not m:
        raise RuntimeError(out)
    return float(m.group(1))


def remote(address: str, transport: str, steps: int, spin_us: int | None = None,
           config: dict | None = None) -> tuple[float, float, float]:
    import time

    old = os.environ.get("PMTG_NATIVE_SPIN_US")
    if spin_us is not None:
        os.environ["PMTG_NATIVE_SPIN_US"] = str(spin_us)  # read when the channel is made
    try:
        conn = Connection(address, transport=transport)
    finally:
        if spin_us is not None:
            if old is None:
                del os.environ["PMTG_NATIVE_SPIN_US"]
            else:
                os.environ["PMTG_NATIVE_SPIN_US"] = old
    env = pmtg_client.PmtgEnv("minitaur", connection=conn, seed=0, episode_seconds=600.0, **(config or {}))
    env.reset(seed=1)
    a = np.zeros(env.action_space.shape, np.float32)
    for _ in range(200):
        env.step(a)
    lat = np.empty(steps)
    t0 = time.perf_counter()
    for k in range(steps):
        t = time.perf_counter()
        env.step(a)
        lat[k] = time.perf_counter() - t
    total = time.perf_counter() - t0
    env.close()
    conn.close()
    return steps / total, float(np.percentile(lat, 50) * 1e6), float(np.percentile(lat, 99) * 1e6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--before", action="store_true",
                    help="also measure the native transport with session 10's server and client settings")
    ap.add_argument("--unix", action="store_true",
                    help="also measure the native transport to a server on a Unix socket")
    ap.add_argument("--config", action="append", default=[], metavar="KEY=VALUE",
                    help="a minitaur config key for both sides (repeatable)")
    args = ap.parse_args()
    try:
        config = pmtg_client.config_pairs(args.config)
    except ValueError as e:
        raise SystemExit(str(e)) from None
    bins = ROOT / "target" / "release"
    server = os.environ.get("PMTG_SERVER_BIN", str(bins / "pmtg-server"))
    transports = ["grpcio"]
    try:
        import pmtg_client_native  # noqa: F401
        transports.insert(0, "native")
    except ImportError:
        pass
    ratios: dict[str, list[float]] = {t: [] for t in transports}
    import contextlib

    before = "native, before" if args.before and "native" in transports else None
    if before:
        ratios[before] = []
    unix = "native, unix" if args.unix and "native" in transports else None
    if unix:
        ratios[unix] = []
    extras = [c for c in (before, unix) if c]
    with contextlib.ExitStack() as stack:
        srv = stack.enter_context(pmtg_client.LocalServer(binary=server))
        old_srv = stack.enter_context(pmtg_client.LocalServer(binary=server, args=["--steppers", "0"])) if before else None
        sock_dir = stack.enter_context(tempfile.TemporaryDirectory()) if unix else None
        unix_srv = (stack.enter_context(pmtg_client.LocalServer(binary=server, listen=f"unix:{sock_dir}/pmtg.sock"))
                    if unix else None)
        if config:
            print(f"config: {config}", flush=True)
        for rnd in range(args.rounds):
            cases = ["in-process", *transports, *extras]
            if rnd % 2:
                cases.reverse()
            got = {}
            for c in cases:
                if c == "in-process":
                    got[c] = (in_process(str(bins / "pmtg-bench"), args.steps, args.config), float("nan"), float("nan"))
                elif c == before:
                    got[c] = remote(old_srv.address, "native", args.steps, spin_us=300, config=config)
                elif c == unix:
                    got[c] = remote(unix_srv.address, "native", args.steps, config=config)
                else:
                    got[c] = remote(srv.address, c, args.steps, config=config)
            base = got["in-process"][0]
            for c in ["in-process", *transports, *extras]:
                sps, p50, p99 = got[c]
                extra = "" if c == "in-process" else f"   p50 {p50:7.1f} us   p99 {p99:7.1f} us   {sps / base:.2f}x"
                if c != "in-process":
                    ratios[c].append(sps / base)
                print(f"round {rnd + 1}: {c:<14} {sps:8.0f} steps/s{extra}", flush=True)
    for t, r in ratios.items():
        print(f"{t}: remote / in-process, median of {len(r)}: {statistics.median(r):.2f}x")


if __name__ == "__main__":
    main()
