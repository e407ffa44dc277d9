"""RLlib glue (the `ray` extra: `pip install "./client-py[ray]"`).

    import pmtg_client.rllib
    from ray.rllib.algorithms.ppo import PPOConfig

    pmtg_client.rllib.register()            # the RLlib env name "pmtg"
    config = (PPOConfig()
              .environment("pmtg", env_config={"env": "pmtg/Minitaur-v0", "target": "dns:///pmtg.pmtg.svc.cluster.local:50051",
                                               "pushes": True})
              .env_runners(num_env_runners=4))

Every env runner (a Ray worker process, on any node) builds its env with
`gymnasium.make(env, target=..., **config keys)` on a running pmtg server; the
copies of one runner's vector env may be spread over several servers (a list
or a dns:/// name as `target`). `step_log_dir` (optional) makes each env write
what it stepped to `DIR/<pid>-<runner>-<copy>.json` (steps, episodes, returns),
which is how the tests check that every runner worked. Episode seeds: RLlib
seeds each copy's resets itself (`config.debugging(seed=...)`); `seed` in the
env config seeds the session (default: the runner and copy index).
"""
from __future__ import annotations

import json
import os
import pathlib
from typing import Any

import gymnasium as gym

#: The RLlib env name `register` defines.
NAME = "pmtg"


class StepLog(gym.Wrapper):
    """Counts the steps, episodes and returns of one env copy and writes them
    to `directory/<tag>.json` at every episode end and at close."""

    def __init__(self, env: gym.Env, directory: str | os.PathLike, tag: str):
        super().__init__(env)
        self.path = pathlib.Path(directory) / f"{tag}.json"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.record: dict[str, Any] = {"pid": os.getpid(), "tag": tag, "steps": 0, "episodes": 0, "returns": []}
        self._ret = 0.0

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.record["steps"] += 1
        self._ret += float(reward)
        if terminated or truncated:
            self.record["episodes"] += 1
            self.record["returns"].append(self._ret)
            self._ret = 0.0
            self._write()
        return obs, reward, terminated, truncated, info

    def reset(self, **kwargs):
        self._ret = 0.0
        return self.env.reset(**kwargs)

    def _write(self) -> None:
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.record))
        tmp.replace(self.path)

    def close(self) -> None:
        self._write()
        super().close()


def make_env(env_config: Any) -> gym.Env:
    """The env of one RLlib env-runner copy. `env_config` (RLlib's EnvContext,
    a dict with `worker_index` and `vector_index`): `env` (a Gymnasium id,
    default "pmtg/FigureEight-v0"), `target`, optional `step_log_dir` and
    `seed`, and any config keys of the env."""
    import pmtg_client  # noqa: F401  (registers the pmtg/* Gymnasium ids in this process)

    cfg = dict(env_config)
    gym_id = cfg.pop("env", "pmtg/FigureEight-v0")
    log_dir = cfg.pop("step_log_dir", None)
    runner = int(getattr(env_config, "worker_index", 0))
    copy = int(getattr(env_config, "vector_index", 0))
    cfg.setdefault("seed", 1000 * runner + copy)
    env = gym.make(gym_id, **cfg)
    if log_dir is not None:
        env = StepLog(env, log_dir, f"{os.getpid()}-{runner}-{copy}")
    return env


def register(name: str = NAME) -> str:
    """Registers `make_env` with Ray Tune's env registry under `name`."""
    from ray.tune.registry import register_env

    register_env(name, make_env)
    return name
