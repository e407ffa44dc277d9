"""RLlib's PPO on a local Ray cluster whose two env-runner worker processes
step pmtg envs on a running server (client-py/examples/rllib_ppo.py). A few
iterations: every runner stepped, and the episode returns are finite. Needs
the `ray` extra; apart from client-py/tests, which never import ray."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import pathlib

import pytest

from pmtg_client import LocalServer

ray = pytest.importorskip("ray", reason="the ray extra: pip install './client-py[ray]'")

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "rllib_ppo.py"


def load_example():
    spec = importlib.util.spec_from_file_location("rllib_ppo", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_ppo_trains_with_two_env_runner_processes(tmp_path):
    example = load_example()
    logs = tmp_path / "steps"
    with LocalServer() as server:
        rows = example.main(["--target", server.address, "--env", "pmtg/FigureEight-v0", "--env-runners", "2",
                             "--iterations", "3", "--batch", "1000", "--num-cpus", "3",
                             "--step-log-dir", str(logs)])
    assert len(rows) == 3
    assert rows[-1]["env_steps"] >= 3000
    assert math.isfinite(rows[-1]["episode_return_mean"]), rows
    records = [json.loads(p.read_text()) for p in logs.glob("*.json")]
    runners = {r["tag"].split("-")[1] for r in records if r["steps"] > 0 and r["tag"].split("-")[1] != "0"}
    pids = {r["pid"] for r in records if r["steps"] > 0}
    assert runners == {"1", "2"}, records          # both remote env runners stepped
    assert len(pids) >= 2 and os.getpid() not in pids, records   # in their own processes
    returns = [x for r in records for x in r["returns"]]
    assert returns and all(math.isfinite(x) for x in returns)
