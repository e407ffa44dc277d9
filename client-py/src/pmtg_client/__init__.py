"""pmtg_client: Python client of the pmtg gRPC environment server.

    import pmtg_client
    env = pmtg_client.make("figure-eight", target="127.0.0.1:50051", seed=0, controller="pmtg")
    venv = pmtg_client.make_vec("figure-eight", 16, target="127.0.0.1:50051", seed=0)
    sb3_env = pmtg_client.make_sb3_vec_env("figure-eight", 16, target=...)   # needs stable-baselines3
"""
from __future__ import annotations

from typing import Any

from . import errors, replay
from .config import config_pairs, randomize_config
from .connection import DEFAULT_TARGET, PROTOCOL_VERSION, Connection, EnvInfo, EnvSpec, Session, StepResult
from .evaluation import Evaluation, EvaluationReport, SuiteInfo, evaluate, evaluate_model, example_policy, verify_report
from .env import GYM_IDS, PmtgEnv, PmtgVectorEnv, register_envs
from .errors import (DeadlineExceededError, FailedPreconditionError, InternalServerError, InvalidArgumentError,
                     NotFoundError, PmtgError, ProtocolError, ReplicaLostError, ResourceExhaustedError,
                     ServerUnavailableError, SessionClosedError, UnauthenticatedError)
from .server import LocalServer, find_server_binary

__all__ = [
    "DEFAULT_TARGET", "GYM_IDS", "PROTOCOL_VERSION", "Connection", "DeadlineExceededError", "EnvInfo", "EnvSpec",
    "FailedPreconditionError", "InternalServerError", "InvalidArgumentError", "LocalServer", "NotFoundError",
    "PmtgEnv", "PmtgError", "PmtgVectorEnv", "ProtocolError", "ReplicaLostError", "ResourceExhaustedError", "ServerUnavailableError",
    "Evaluation", "EvaluationReport", "Session", "SessionClosedError", "SuiteInfo", "evaluate", "evaluate_model", "example_policy", "verify_report", "StepResult", "UnauthenticatedError", "errors", "find_server_binary", "make", "make_sb3_vec_env", "make_vec", "config_pairs", "randomize_config", "register_envs",
]


register_envs()


def make(env_id: str, target: str = DEFAULT_TARGET, seed: int | None = None, **config: Any) -> PmtgEnv:
    """A `gymnasium.Env` for one remote copy of `env_id`; `config` are the env's config keys."""
    return PmtgEnv(env_id, target=target, seed=seed, **config)


def make_vec(env_id: str, num_envs: int, target: str | list[str] = DEFAULT_TARGET, seed: int | None = None,
             **config: Any) -> PmtgVectorEnv:
    """A `gymnasium.vector.VectorEnv` of `num_envs` copies stepped in one RPC; `target` may
    be a list of servers or `dns:///NAME:PORT`, over which the copies are spread."""
    return PmtgVectorEnv(env_id, num_envs, target=target, seed=seed, **config)


def make_sb3_vec_env(env_id: str, num_envs: int, target: str | list[str] = DEFAULT_TARGET, seed: int | None = None,
                     **config: Any):
    """A Stable-Baselines3 `VecEnv` of `num_envs` copies (imports stable_baselines3); `target`
    may be a list of servers or `dns:///NAME:PORT`, over which the copies are spread."""
    from .sb3 import PmtgSB3VecEnv

    return PmtgSB3VecEnv(env_id, num_envs, target=target, seed=seed, **config)
