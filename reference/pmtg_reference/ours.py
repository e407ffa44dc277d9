"""This project's side of each experiment: the `pmtg-fidelity` binary."""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def built_binary(name: str, env_var: str) -> str:
    """`$env_var`, else this checkout's release build of `name`, else its debug build."""
    env = os.environ.get(env_var)
    if env:
        return env
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / name
        if p.exists():
            return str(p)
    raise FileNotFoundError(f"{name} not built: cargo build --release -p {name}")


def binary() -> str:
    """The `pmtg-fidelity` binary (`$PMTG_FIDELITY_BIN` overrides)."""
    return built_binary("pmtg-fidelity", "PMTG_FIDELITY_BIN")


# Model keys put on every run of this project's side (the suite's `--set`),
# after any config file and before the experiment's own keys.
MODEL_OVERRIDES: dict[str, str] = {}


def run(*args: str, config: dict | None = None, config_file: str | None = None) -> dict:
    cmd = [binary(), *args]
    if config_file:
        cmd += ["--config-file", str(config_file)]
    for k, v in {**MODEL_OVERRIDES, **(config or {})}.items():
        cmd += ["--set", f"{k}={str(v).lower() if isinstance(v, bool) else v}"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def motor_step(motors, delta=0.3, held=True, config=None):
    args = ["motor-step", "--motors", ",".join(map(str, motors)), "--delta", str(delta)]
    if held:
        args.append("--held")
    return run(*args, config=config)


def stand(extension=0.0, seconds=3.0, config=None):
    return run("stand", "--extension", str(extension), "--seconds", str(seconds), config=config)


def trace(config_file=None, config=None, seed=0, random_actions=None, action_scale=1.0):
    args = ["trace", "--seed", str(seed)]
    if random_actions is not None:
        args += ["--random-actions", str(random_actions), "--action-scale", str(action_scale)]
    return run(*args, config=config, config_file=config_file)


def trace_metrics(t) -> dict:
    rows = t["rows"]
    roll = np.array([r["obs"][0] for r in rows])
    pitch = np.array([r["obs"][1] for r in rows])
    return {"distance": float(rows[-1]["distance"] - t["x0"]), "fell": bool(rows[-1]["fell"]), "steps": len(rows),
            "roll_std": float(roll.std()), "pitch_std": float(pitch.std())}


