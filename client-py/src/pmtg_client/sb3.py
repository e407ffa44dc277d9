"""A Stable-Baselines3 `VecEnv` backed by one batched server session.

SB3 does not take Gymnasium vector envs; this adapter implements SB3's own
VecEnv contract: same-step autoreset with `infos[i]["terminal_observation"]`
and `infos[i]["TimeLimit.truncated"]`, seeds set by `seed()` applied at the
next `reset()`, and all envs stepped in one RPC. Importing this module
imports stable_baselines3 (and so torch); the rest of pmtg_client does not.
"""
from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from .connection import DEFAULT_TARGET, Connection, as_actions
from .env import RENDER_SIZE, ActionMap, _Remote, box, check_render_mode, episode_configs, info_dict


class PmtgSB3VecEnv(_Remote, VecEnv):
    """`num_envs` remote copies as an SB3 VecEnv (one RPC per step for all)."""

    def __init__(self, env_id: str, num_envs: int, target: str = DEFAULT_TARGET, seed: int | None = None, *,
                 timeout: float = 30.0, connection: Connection | None = None, normalize_actions: bool = True,
                 render_mode: str | None = None, render_width: int = RENDER_SIZE[0],
                 render_height: int = RENDER_SIZE[1], **config: Any):
        check_render_mode(render_mode, render_width, render_height)
        self._session = self._open(env_id, num_envs, target, seed, timeout, connection, "same_step", config)
        self.env_id = env_id
        self.pmtg_spec = self._session.spec
        self.config = self._session.config
        self.render_mode = render_mode
        self.render_size = (int(render_width), int(render_height))
        self._keys = self.pmtg_spec.info_keys
        self._actions: np.ndarray | None = None
        self._map = ActionMap(self.pmtg_spec.action.low, self.pmtg_spec.action.high, normalize_actions)
        self.physical_action_space = self._map.physical
        super().__init__(num_envs, box(self.pmtg_spec.observation.low, self.pmtg_spec.observation.high),
                         self._map.space)
        # SB3's VecEnv sets metadata["render_modes"] from render_mode; videos read the rate.
        self.metadata["render_fps"] = round(1.0 / self.pmtg_spec.control_dt)

    def _info_dicts(self, table: np.ndarray) -> list[dict[str, Any]]:
        return [info_dict(self._keys, row) for row in table]

    def reset(self) -> np.ndarray:
        # set_options({"config": {...}}) (SB3's per-env reset options) sets
        # per-episode keys; envs given no options keep theirs.
        per_env = [episode_configs(o, 1, f"set_options()[{i}]") for i, o in enumerate(self._options)]
        configs = [c[0] if c else None for c in per_env] if any(per_env) else None
        seeds = self._seeds
        if any(s is not None for s in seeds):
            if any(s is None for s in seeds):
                raise ValueError("seed(): either every env gets a seed or none does")
            obs, infos = self._session.reset(seeds=[int(s) for s in seeds], configs=configs)
        else:
            obs, infos = self._session.reset(configs=configs)
        self.reset_infos = self._info_dicts(infos)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        a = as_actions(actions, (self.num_envs, *self.action_space.shape), "step_async(actions)")
        self._actions = self._map.to_physical(a, "step_async(actions)")

    def step_wait(self):
        assert self._actions is not None, "step_async must be called before step_wait"
        r = self._session.step(self._actions)
        self._actions = None
        dones = r.terminated | r.truncated
        infos = self._info_dicts(r.infos)
        for i in np.flatnonzero(dones):
            assert r.final_observations is not None and r.final_infos is not None
            infos[i] = info_dict(self._keys, r.final_infos[i])
            infos[i]["terminal_observation"] = r.final_observations[i]
            infos[i]["TimeLimit.truncated"] = bool(r.truncated[i] and not r.terminated[i])
            self.reset_infos[i] = info_dict(self._keys, r.infos[i])
        return r.observations, r.rewards, dones, infos

    def close(self) -> None:
        self._close_remote()

    def _indices(self, indices: VecEnvIndices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: VecEnvIndices = None, **kwargs: Any) -> list[Any]:
        raise NotImplementedError(f"env_method({method_name!r}): the envs live on the server; "
                                  "configure them through make_sb3_vec_env(**config)")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Iterable[np.ndarray | None]:
        """One server-drawn frame per env with `render_mode="rgb_array"` (what
        SB3's `render()` tiles and `VecVideoRecorder` records), else Nones."""
        if self.render_mode != "rgb_array":
            warnings.warn(f"get_images(): render_mode is {self.render_mode!r}; make the VecEnv with "
                          "render_mode='rgb_array' for frames", stacklevel=2)
            return [None for _ in range(self.num_envs)]
        return self._session.render(*self.render_size)
