"""pmtg_train: Stable-Baselines3 PPO experiments against a pmtg-server
(`python -m pmtg_train --help`). The library API is `pmtg_train.ppo`."""
from __future__ import annotations

from .ppo import PPO_DEFAULTS, evaluate, plot, run_ppo

__all__ = ["PPO_DEFAULTS", "evaluate", "plot", "run_ppo"]
