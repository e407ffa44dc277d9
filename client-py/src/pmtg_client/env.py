"""Gymnasium adapters: a single `gymnasium.Env` and a batched
`gymnasium.vector.VectorEnv`, both backed by one server session."""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import errors
from .connection import DEFAULT_TARGET, Connection, EnvSpec, Session, as_actions, check_seed
from .fanout import FanoutSession, resolve_targets


def box(spec_low: np.ndarray, spec_high: np.ndarray) -> gym.spaces.Box:
    """A float32 Box with the server's per-element bounds."""
    return gym.spaces.Box(low=spec_low.astype(np.float32), high=spec_high.astype(np.float32), dtype=np.float32)


#: Gymnasium ids of the hosted envs (`gymnasium.make("pmtg/Minitaur-v0", target=..., **config)`).
GYM_IDS = {"figure-eight": "pmtg/FigureEight-v0", "minitaur": "pmtg/Minitaur-v0"}


def register_envs() -> None:
    """Registers `GYM_IDS` with Gymnasium (done on `import pmtg_client`; idempotent)."""
    for env_id, gym_id in GYM_IDS.items():
        if gym_id not in gym.registry:
            gym.register(id=gym_id, entry_point="pmtg_client.env:PmtgEnv", kwargs={"env_id": env_id})


class ActionMap:
    """The action space a Gymnasium user sees and its map to the server's
    physical bounds. Normalised (the default): every element in [-1, 1], mapped
    linearly onto `[low, high]` (the physical bounds stay in
    `physical_action_space`); the identity where the bounds are [-1, 1] already
    or with `normalize_actions=False`."""

    def __init__(self, low: np.ndarray, high: np.ndarray, normalize: bool):
        self.physical = box(low, high)
        self.low, self.high = low.astype(np.float64), high.astype(np.float64)
        # 0.5 * (high - low) once: multiplying by 0.5 is exact, so the map
        # below gives the same bits as low + (a + 1) * 0.5 * (high - low).
        self._half = 0.5 * (self.high - self.low)
        self.identity = not normalize or bool(np.all(low == -1.0) and np.all(high == 1.0))
        ones = np.ones_like(low, dtype=np.float32)
        self.space = self.physical if self.identity else box(-ones, ones)

    def to_physical(self, a: np.ndarray, name: str) -> np.ndarray:
        """`a` (float32, last axis the action) in physical units; an element
        outside [-1, 1] is refused by index (NaN and inf go on to the server,
        which names them)."""
        if self.identity:
            return a
        if np.abs(a).max(initial=0.0) > 1.0:  # NaN passes, as documented
            idx = tuple(int(i) for i in np.argwhere(np.abs(a) > 1.0)[0])
            raise errors.InvalidArgumentError(
                f"{name}: element {idx} = {float(a[idx])} is outside the normalised action space [-1, 1] "
                "(mapped onto the physical bounds in physical_action_space; make(..., normalize_actions=False) "
                "takes physical units)")
        # In place, in this order: the same bits as
        # clip(low + (a + 1) * 0.5 * (high - low), low, high), in fewer
        # temporaries (a one-env step is latency-bound; issue 12).
        p = a.astype(np.float64)
        p += 1.0
        p *= self._half
        p += self.low
        np.minimum(p, self.high, out=p)
        np.maximum(p, self.low, out=p)
        return p.astype("<f4")


def info_dict(keys: tuple[str, ...], row: np.ndarray) -> dict[str, float]:
    """One env copy's info row as a dict of named floats."""
    return {k: float(v) for k, v in zip(keys, row)}


def episode_configs(options: Mapping[str, Any] | None, num_envs: int, call: str) -> list[Any] | None:
    """The per-copy episode configs a reset's `options` ask for: `{"config":
    {...}}` (every copy) or, for a vector env, `{"config": [{...}, ...]}` (one
    dict or None per copy); `None` when the options set none."""
    if not options:
        return None
    if not isinstance(options, Mapping):
        raise errors.InvalidArgumentError(f"{call}: options must be a dict, got {options!r}")
    unknown = sorted(set(options) - {"config"})
    if unknown:
        raise errors.InvalidArgumentError(f"{call}: unknown option(s) {unknown}; known: ['config'] "
                                          "(per-episode config keys, e.g. options={'config': {'friction': 0.8}})")
    c = options["config"]
    if isinstance(c, Mapping):
        return [dict(c)] * num_envs
    if isinstance(c, (list, tuple)) and len(c) == num_envs:
        return list(c)
    raise errors.InvalidArgumentError(
        f"{call}: options['config'] must be a dict of per-episode keys"
        + (f" or a list of {num_envs} such dicts (None keeps a copy's)" if num_envs > 1 else "") + f", got {c!r}")


def _in_gym_terms(e: errors.PmtgError, call: str, reset: str) -> errors.PmtgError:
    """The server's refusal of a step, said in Gymnasium's terms (`reset`
    names the call that fixes it); the server's own words follow."""
    text = str(e)
    if isinstance(e, errors.FailedPreconditionError) and "before reset" in text:
        hint = f"{call} before the first {reset}: call {reset} first"
    elif isinstance(e, errors.FailedPreconditionError) and "ended its episode" in text:
        hint = f"{call} after the episode ended (terminated or truncated): call {reset} first"
    else:
        return e
    return type(e)(f"{hint} (server: {text})", e.code)


#: Frames a second in a video of an env (its control rate: 10 ms steps).
RENDER_FPS = 100
#: The default frame size (pixels).
RENDER_SIZE = (480, 360)


def check_render_mode(render_mode: str | None, width: int, height: int) -> None:
    """Refuses a render mode the envs do not have, and a frame size that is not a pair of ints."""
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode: {render_mode!r} is not supported; the envs render server-side as "
                         "render_mode='rgb_array' (or None: no frames)")
    for name, v in (("render_width", width), ("render_height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 16 <= v <= 1920:
            raise ValueError(f"{name}: {v!r} is not a frame size in pixels (an int in [16, 1920])")


class _Remote:
    """Owns (or borrows) a connection and one session."""

    def _check_open(self, call: str) -> None:
        session = getattr(self, "_session", None)
        if session is None or session.closed:
            raise errors.SessionClosedError(f"{call}: this env is closed (env.close() was called); make a new one")

    def _open(self, env_id: str, num_envs: int, target: str | Sequence[str], seed: int | None, timeout: float,
              connection: Connection | None, autoreset: str, config: dict[str, Any]) -> Session | FanoutSession:
        tls_domain = None
        if connection is None and (not isinstance(target, str) or target.startswith("dns:")):
            # Several servers (a list, or a DNS name): one session on each (pmtg_client.fanout).
            servers = resolve_targets(target)
            if len(servers) > 1 and num_envs > 1:
                self._owns_connection, self._conn = False, None
                return FanoutSession(servers, env_id, num_envs, seed, autoreset, config, timeout)
            target, tls_domain = servers[0]
        self._owns_connection = connection is None
        self._conn = connection or Connection(target, timeout=timeout, tls_domain=tls_domain)
        try:
            return self._conn.create_session(env_id, num_envs=num_envs, seed=seed, autoreset=autoreset,
                                             config=config)
        except BaseException:
            if self._owns_connection:
                self._conn.close()
            raise

    def _close_remote(self) -> None:
        session = getattr(self, "_session", None)
        if session is not None:
            session.close()
        if getattr(self, "_owns_connection", False):
            self._conn.close()
            self._owns_connection = False


class PmtgEnv(_Remote, gym.Env):
    """One remote env copy as a `gymnasium.Env`.

    `seed` seeds the session at creation (the first unseeded reset uses it);
    `reset(seed=s)` reseeds. Info is a dict of the server's named floats.
    Stepping after an episode ended, before reset, raises FailedPreconditionError.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS}

    def __init__(self, env_id: str, target: str = DEFAULT_TARGET, seed: int | None = None, *,
                 timeout: float = 30.0, connection: Connection | None = None, normalize_actions: bool = True,
                 render_mode: str | None = None, render_width: int = RENDER_SIZE[0],
                 render_height: int = RENDER_SIZE[1], **config: Any):
        check_render_mode(render_mode, render_width, render_height)
        self._session = self._open(env_id, 1, target, seed, timeout, connection, "disabled", config)
        self.env_id = env_id
        self.pmtg_spec: EnvSpec = self._session.spec
        self.config = self._session.config
        self.observation_space = box(self.pmtg_spec.observation.low, self.pmtg_spec.observation.high)
        self._map = ActionMap(self.pmtg_spec.action.low, self.pmtg_spec.action.high, normalize_actions)
        self.action_space = self._map.space
        self.physical_action_space = self._map.physical
        self.render_mode = render_mode
        self.render_size = (int(render_width), int(render_height))
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.pmtg_spec.control_dt)}
        if env_id in GYM_IDS:
            # What gymnasium.make would record: check_env and wrappers read it.
            kwargs = {"env_id": env_id, "target": target, "seed": seed, "normalize_actions": normalize_actions,
                      "render_width": render_width, "render_height": render_height, **config}
            self.spec = dataclasses.replace(gym.spec(GYM_IDS[env_id]), kwargs=kwargs)
        self._keys = self.pmtg_spec.info_keys

    def _info(self, row: np.ndarray) -> dict[str, float]:
        return info_dict(self._keys, row)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._check_open("env.reset()")
        if seed is not None:
            check_seed("env.reset(seed=...)", seed)
        configs = episode_configs(options, 1, "env.reset()")
        super().reset(seed=seed)
        obs, infos = self._session.reset(seed=seed, configs=configs)
        return obs[0], self._info(infos[0])

    def step(self, action: Any):
        self._check_open("env.step()")
        a = self._map.to_physical(as_actions(action, self.action_space.shape, "env.step(action)"), "env.step(action)")
        try:
            r = self._session.step(a.reshape(1, -1))
        except errors.FailedPreconditionError as e:
            raise _in_gym_terms(e, "env.step()", "env.reset()") from None
        return (r.observations[0], float(r.rewards[0]), bool(r.terminated[0]), bool(r.truncated[0]),
                self._info(r.infos[0]))

    def render(self) -> np.ndarray | None:
        """With `render_mode="rgb_array"`: the current frame, drawn by the
        server, a uint8 array [height, width, 3] (`render_width` x
        `render_height`, 480 x 360 unless made otherwise). Without a render
        mode: None, with Gymnasium's warning."""
        self._check_open("env.render()")
        if self.render_mode is None:
            gym.logger.warn("env.render() without a render mode: make the env with render_mode='rgb_array'")
            return None
        try:
            return self._session.render(*self.render_size)[0]
        except errors.FailedPreconditionError as e:
            raise _in_gym_terms(e, "env.render()", "env.reset()") from None

    def save_snapshot(self) -> bytes:
        """The env's full state (physics, TG, random streams, pushes, counters)
        as bytes; `load_snapshot` returns to it, bit for bit."""
        self._check_open("env.save_snapshot()")
        return self._session.snapshot(0)[0]

    def load_snapshot(self, snapshot: bytes):
        """Continues from `snapshot` (from `save_snapshot` of an env of the same
        kind, on any server of this version): returns its observation and info,
        as `reset` does. The env's spec and config become the snapshot's."""
        self._check_open("env.load_snapshot()")
        session, obs, infos, _ = self._conn.restore_snapshot(snapshot)
        if session.spec.observation.dim != self.pmtg_spec.observation.dim or \
                session.spec.action.dim != self.pmtg_spec.action.dim:
            session.close()
            raise errors.InvalidArgumentError(
                "snapshot: its env's observation or action shape differs from this env's; load it into an env made "
                "like the one that saved it")
        self._session.close()
        self._session = session
        self.config = session.config
        return obs[0], self._info(infos[0])

    def close(self) -> None:
        self._close_remote()
        super().close()


class PmtgVectorEnv(_Remote, VectorEnv):
    """`num_envs` remote copies stepped in one RPC, as a Gymnasium 1.x VectorEnv.

    `target` may name several servers: a list of addresses, or
    `dns:///NAME:PORT` for every address the name resolves to. The copies are
    then spread over them in contiguous blocks, stepped in one call per
    server at once (`pmtg_client.fanout`); a server that goes away raises
    `errors.ReplicaLostError` naming it and its copies.

    `autoreset_mode` is "next_step" (Gymnasium's default) or "same_step"
    (final observation and info in `infos["final_obs"]` / `infos["final_info"]`).
    Infos are dicts of arrays with `_key` masks, as Gymnasium's vector envs give.
    """

    def __init__(self, env_id: str, num_envs: int, target: str = DEFAULT_TARGET, seed: int | None = None, *,
                 autoreset_mode: str = "next_step", timeout: float = 30.0, connection: Connection | None = None,
                 normalize_actions: bool = True, render_mode: str | None = None,
                 render_width: int = RENDER_SIZE[0], render_height: int = RENDER_SIZE[1], **config: Any):
        if autoreset_mode not in ("next_step", "same_step"):
            raise ValueError(f"autoreset_mode: {autoreset_mode!r} is not 'next_step' or 'same_step'")
        check_render_mode(render_mode, render_width, render_height)
        self._session = self._open(env_id, num_envs, target, seed, timeout, connection, autoreset_mode, config)
        self.env_id = env_id
        self.num_envs = num_envs
        self.pmtg_spec: EnvSpec = self._session.spec
        self.config = self._session.config
        self.metadata = {
            "render_modes": ["rgb_array"],
            "render_fps": round(1.0 / self.pmtg_spec.control_dt),
            "autoreset_mode": AutoresetMode.NEXT_STEP if autoreset_mode == "next_step" else AutoresetMode.SAME_STEP,
        }
        self.render_mode = render_mode
        self.render_size = (int(render_width), int(render_height))
        self.single_observation_space = box(self.pmtg_spec.observation.low, self.pmtg_spec.observation.high)
        self._map = ActionMap(self.pmtg_spec.action.low, self.pmtg_spec.action.high, normalize_actions)
        self.single_action_space = self._map.space
        self.single_physical_action_space = self._map.physical
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._keys = self.pmtg_spec.info_keys
        self._all = np.ones(num_envs, dtype=bool)

    def _infos(self, table: np.ndarray, mask: np.ndarray | None = None) -> dict[str, Any]:
        m = self._all if mask is None else mask
        out: dict[str, Any] = {}
        for j, k in enumerate(self._keys):
            out[k] = table[:, j].astype(np.float64)
            out[f"_{k}"] = m.copy()
        return out

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        self._check_open("envs.reset()")
        if isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != self.num_envs:
                raise errors.InvalidArgumentError(f"envs.reset(seed=[...]): {len(seed)} seeds for {self.num_envs} envs")
            for i, s in enumerate(seed):
                check_seed(f"envs.reset(seed=[...])[{i}]", s)
        elif seed is not None:
            check_seed("envs.reset(seed=...)", seed)
        configs = episode_configs(options, self.num_envs, "envs.reset()")
        # Gymnasium's own RNG takes one int: the first copy's seed.
        super().reset(seed=int(seed[0]) if isinstance(seed, (list, tuple, np.ndarray)) else seed)
        if isinstance(seed, (list, tuple, np.ndarray)):
            obs, infos = self._session.reset(seeds=[int(s) for s in seed], configs=configs)
        else:
            obs, infos = self._session.reset(seed=seed, configs=configs)
        return obs, self._infos(infos)

    def step(self, actions: Any):
        self._check_open("envs.step()")
        a = self._map.to_physical(as_actions(actions, self.action_space.shape, "envs.step(actions)"),
                                  "envs.step(actions)")
        try:
            r = self._session.step(a)
        except errors.FailedPreconditionError as e:
            raise _in_gym_terms(e, "envs.step()", "envs.reset()") from None
        infos = self._infos(r.infos)
        if r.final_observations is not None:
            ended = r.terminated | r.truncated
            if ended.any():
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in np.flatnonzero(ended):
                    final_obs[i] = r.final_observations[i]
                infos["final_obs"], infos["_final_obs"] = final_obs, ended
                infos["final_info"], infos["_final_info"] = self._infos(r.final_infos, ended), ended
        return r.observations, r.rewards.astype(np.float64), r.terminated, r.truncated, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """With `render_mode="rgb_array"`: one frame per copy (uint8 [height,
        width, 3]), all drawn by the server in one call; else None."""
        self._check_open("envs.render()")
        if self.render_mode is None:
            gym.logger.warn("envs.render() without a render mode: make the envs with render_mode='rgb_array'")
            return None
        try:
            return tuple(self._session.render(*self.render_size))
        except errors.FailedPreconditionError as e:
            raise _in_gym_terms(e, "envs.render()", "envs.reset()") from None

    def close_extras(self, **kwargs: Any) -> None:
        self._close_remote()
