#!/usr/bin/env python3
"""Python client throughput and latency on the figure-eight.

    python client-py/bench/bench_client.py [--steps N] [--target ADDR] [--batch 64]

Without --target it starts target/release/pmtg-server (or $PMTG_SERVER_BIN) on
127.0.0.1:0. Prints steps/s and per-step p50/p99 for one env through
`pmtg_client.make` (the gymnasium.Env, info dict included) and per-env steps/s
for a batched `make_vec` session.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import pmtg_client


def measure(step, actions, n):
    for a in actions[:200]:
        step(a)
    lat = np.empty(n)
    t0 = time.perf_counter()
    for k in range(n):
        t = time.perf_counter()
        step(actions[k % len(actions)])
        lat[k] = time.perf_counter() - t
    total = time.perf_counter() - t0
    return n / total, np.percentile(lat, 50) * 1e6, np.percentile(lat, 99) * 1e6


def run(target: str, steps: int, batch: int) -> None:
    rng = np.random.default_rng(0)
    env = pmtg_client.make("figure-eight", target=target, seed=0, episode_steps=1_000_000)
    env.reset()
    acts = rng.uniform(-1, 1, size=(1024, 4)).astype(np.float32)
    sps, p50, p99 = measure(env.step, acts, steps)
    print(f"python make() 1 env            {sps:>10.0f} steps/s   p50 {p50:7.1f} us   p99 {p99:7.1f} us")
    env.close()

    venv = pmtg_client.make_vec("figure-eight", batch, target=target, seed=0, episode_steps=1_000_000)
    venv.reset()
    bacts = rng.uniform(-1, 1, size=(64, batch, 4)).astype(np.float32)
    n = max(steps // 8, 100)
    sps, p50, p99 = measure(venv.step, bacts, n)
    print(f"python make_vec() {batch:>3} envs      {sps * batch:>10.0f} env-steps/s ({sps:.0f} calls/s)"
          f"   p50 {p50:7.1f} us   p99 {p99:7.1f} us")
    venv.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--target")
    ap.add_argument("--batch", type=int, default=64)
    args = ap.parse_args()
    if args.target:
        run(args.target, args.steps, args.batch)
    else:
        with pmtg_client.LocalServer() as srv:
            run(srv.address, args.steps, args.batch)


if __name__ == "__main__":
    main()
