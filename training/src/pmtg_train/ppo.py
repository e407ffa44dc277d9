"""Stable-Baselines3 PPO against a pmtg-server: the paper's figure-eight and
Minitaur experiments, a plot of the learning curves and a client benchmark.

    python -m pmtg_train figure-eight --steps 600000 --seeds 0,1,2 --out runs/ppo-figure-eight
    python -m pmtg_train minitaur --steps 300000 --seeds 0 --out runs/ppo-minitaur
    python -m pmtg_train plot runs/ppo-figure-eight --out curves.png
    python -m pmtg_train bench --steps 8192

Without `--target` a pmtg-server is started on 127.0.0.1:0 for the run (see
`pmtg_client.LocalServer`) and stopped at the end. Every run folder gets
`curve.csv` (env_steps, wall_seconds, mean_episode_return, episodes: one row
per PPO rollout, the mean over the episodes that ended in it), `summary.json`
(the deterministic evaluation) and `model.zip`; `--tensorboard DIR` adds
SB3's TensorBoard logs. Installed apart from the client library
(`pip install ./client-py ./training`: stable-baselines3, torch).
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import pathlib
import statistics
import sys
import time
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

import pmtg_client
from pmtg_client import LocalServer

#: PPO settings per env (SB3 defaults otherwise). Two ReLU layers as the paper.
#: The runs act in physical units (`normalize_actions=False`, the action
#: std below is in radians), as the committed results were made.
PPO_DEFAULTS: dict[str, dict[str, Any]] = {
    # Tuned on the pmtg controller at 400k steps (seed 0, eval return): SB3's
    # defaults with 256 steps per env per update and lr 3e-4 reached -47;
    # 64 steps per update, lr 1e-3 and an initial action std of e^-1 reached -27.
    "figure-eight": {"n_steps": 64, "batch_size": 256, "n_epochs": 10, "learning_rate": 1e-3, "gamma": 0.99,
                     "gae_lambda": 0.95, "ent_coef": 0.0, "hidden": 64, "log_std_init": -1.0},
    # Session 11's tuning on the pmtg controller (docs/python-client.md): with
    # observations and rewards normalised (VecNormalize), the learning rate
    # decayed linearly to 0, and state-dependent exploration (gSDE, a new noise
    # matrix every 4 steps, initial log std -3.5: smooth, small perturbations
    # instead of independent per-step noise), the deterministic policy met the
    # bar from 516k env steps in seed 0. Session 10's settings (512 samples per
    # update, per-step noise of std e^-1.5, nothing normalised) reached 0.146 m/s
    # in 1M steps. The runs also set the env's sigma_ratio=0.25 (a sharper
    # speed reward) and the optimised walk TG: docs/results/reproduce.sh.
    "minitaur": {"n_steps": 512, "batch_size": 2048, "n_epochs": 10, "learning_rate": 3e-4, "gamma": 0.995,
                 "gae_lambda": 0.95, "ent_coef": 0.0, "hidden": 64, "log_std_init": -3.5, "use_sde": True,
                 "sde_sample_freq": 4, "normalize_obs": True, "normalize_reward": True, "lr_schedule": "linear"},
}
#: Settings this module handles itself (the rest go to SB3's PPO): the hidden
#: layers' width (an int, or "W1xW2" / a list), their activation, the initial
#: log std, VecNormalize's observation and reward normalisation, and the
#: learning-rate schedule ("constant" or "linear": decayed to 0 over the run).
OWN_KEYS = ("hidden", "activation", "log_std_init", "normalize_obs", "normalize_reward", "lr_schedule")
OWN_DEFAULTS: dict[str, Any] = {"activation": "relu", "normalize_obs": False, "normalize_reward": False,
                                "lr_schedule": "constant"}
#: The paper's success bar for the slow walk: no fall and a mean absolute speed
#: error of at most 0.2 v_max.
BAR_FRACTION = 0.2
#: pmtg-ars's evaluation seed: PPO's learning curve is drawn on the same episode.
ARS_EVAL_SEED = 1_000_003
#: Env keys that shape only the reward, never the dynamics or the observation.
#: The learning-curve episode runs without them, so its return is in the
#: env's default reward, the one pmtg-ars's curves report (a run trained on a
#: sharper reward still draws a comparable return curve; the trajectory, and so
#: its speed error, is the same either way).
REWARD_ONLY_KEYS = ("sigma_ratio",)
#: The first of the seeds the best evaluation's policy is confirmed on (seen by
#: no evaluation and no training episode).
CONFIRM_SEED = 20_000
CONTROLLERS = {"figure-eight": ("pmtg", "reactive", "reactive_time"), "minitaur": ("pmtg", "reactive")}
LABELS = {"pmtg": "PMTG + PPO", "reactive": "Vanilla PPO", "reactive_time": "PPO + time signal"}


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


@contextlib.contextmanager
def server_target(target: str | None) -> Iterator[str]:
    """`target`, or a LocalServer's address for the duration."""
    if target:
        yield target
        return
    with LocalServer() as srv:
        say(f"started pmtg-server at {srv.address} (pass --target to use a running one)")
        yield srv.address


def _timed(venv: Any) -> Any:
    """Wraps an SB3 VecEnv so the time spent in reset/step_wait (waiting on the
    server) is summed in `.env_seconds`."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class Timed(VecEnvWrapper):
        def __init__(self, v: Any):
            super().__init__(v)
            self.env_seconds = 0.0

        def reset(self):
            t = time.perf_counter()
            out = self.venv.reset()
            self.env_seconds += time.perf_counter() - t
            return out

        def step_async(self, actions):
            t = time.perf_counter()
            self.venv.step_async(actions)
            self.env_seconds += time.perf_counter() - t

        def step_wait(self):
            t = time.perf_counter()
            out = self.venv.step_wait()
            self.env_seconds += time.perf_counter() - t
            return out

    return Timed(venv)


def make_venv(env_id: str, num_envs: int, target: str, seed: int, config: dict[str, Any], batched: bool = True):
    """One batched session of `num_envs` (one RPC per step), or SB3's
    DummyVecEnv of `num_envs` single-env clients (one RPC per env per step)."""
    if batched:
        venv = pmtg_client.make_sb3_vec_env(env_id, num_envs, target=target, normalize_actions=False, **config)
    else:
        from stable_baselines3.common.vec_env import DummyVecEnv

        venv = DummyVecEnv([lambda: pmtg_client.make(env_id, target=target, normalize_actions=False, **config)
                            for _ in range(num_envs)])
    venv.seed(seed)
    return venv


def curve_logger(path: pathlib.Path, start: float, quiet: bool) -> Any:
    """An SB3 callback: one CSV row per rollout with the mean return of the
    episodes that ended in it (from VecMonitor's `info["episode"]`). Built
    here so that importing this module does not import SB3."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _Logger(BaseCallback):
        def __init__(self, path: pathlib.Path, start: float, quiet: bool):
            super().__init__()
            self.path, self.start, self.quiet = path, start, quiet
            self.returns: list[float] = []
            self.rows: list[tuple[int, float, float, int]] = []
            self.file = path.open("w", newline="")
            self.writer = csv.writer(self.file)
            self.writer.writerow(["env_steps", "wall_seconds", "mean_episode_return", "episodes"])

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                ep = info.get("episode")
                if ep is not None:
                    self.returns.append(float(ep["r"]))
            return True

        def _on_rollout_end(self) -> None:
            if not self.returns:
                return
            row = (self.num_timesteps, time.perf_counter() - self.start, float(np.mean(self.returns)),
                   len(self.returns))
            self.rows.append(row)
            self.writer.writerow([row[0], f"{row[1]:.2f}", f"{row[2]:.6g}", row[3]])
            self.file.flush()
            if not self.quiet:
                say(f"  {row[0]:>8} steps  {row[1]:7.1f} s  mean episode return {row[2]:10.3f}  "
                    f"({row[3]} episodes)")
            self.returns = []

        def _on_training_end(self) -> None:
            self.file.close()

    return _Logger(path, start, quiet)


def speed_bar(config: dict[str, Any]) -> float:
    """The success bar's speed error for a Minitaur config (0.2 v_max)."""
    return BAR_FRACTION * float(config.get("v_max", 0.4))


def evaluate(model: Any, env_id: str, target: str, config: dict[str, Any], seeds: Sequence[int],
             vecnorm: Any = None) -> dict[str, Any]:
    """Deterministic episodes of `model`, and of a policy that does nothing
    (action 0) on the same seeds. `vecnorm` (a VecNormalize) maps the env's
    observations to the model's inputs when it normalises them."""
    out: dict[str, Any] = {"seeds": list(seeds)}
    out["policy"] = run_episodes(deterministic_policy(model, vecnorm), env_id, target, config, seeds)
    out["zero_action"] = run_episodes(None, env_id, target, config, seeds)
    if env_id == "figure-eight":
        out["return_fraction_of_zero_action"] = out["policy"]["mean_return"] / out["zero_action"]["mean_return"]
    return out


def deterministic_policy(model: Any, vecnorm: Any = None) -> Any:
    """`obs -> action`: `model`'s deterministic action, its input normalised
    by `vecnorm` (a VecNormalize, its current statistics) when that
    normalises observations."""
    if vecnorm is not None and vecnorm.norm_obs:
        return lambda o: model.predict(vecnorm.normalize_obs(o), deterministic=True)[0]
    return lambda o: model.predict(o, deterministic=True)[0]


def export_policy(run: pathlib.Path, final: bool = False) -> dict[str, Any]:
    """A run folder's PPO model (`model.zip`, the best evaluation, or with
    `final` `final-model.zip`) as a pmtg-ars policy file (format 2, an MLP;
    `docs/training-ars.md`): its deterministic action, with the observation
    normalised by the run's frozen VecNormalize statistics. Any language, the
    server's RunEpisodes and the reference mirror then run it without torch.

    The one approximation: VecNormalize clips normalised observations to
    +-clip_obs (10 std) and the policy file does not; the file records
    `obs_clip_dropped` with that bound."""
    from stable_baselines3 import PPO

    prefix = "final-" if final else ""
    summary = json.loads((run / "summary.json").read_text())
    model = PPO.load(run / f"{prefix}model.zip", device="cpu")
    pol = model.policy
    if pol.squash_output:
        raise ValueError(f"{run}: a squashed (tanh) action output has no policy-file form")
    net = [m for m in pol.mlp_extractor.policy_net if hasattr(m, "weight")] + [pol.action_net]
    acts = {type(m).__name__ for m in pol.mlp_extractor.policy_net if not hasattr(m, "weight")}
    if len(acts) > 1 or not acts <= {"ReLU", "Tanh"}:
        raise ValueError(f"{run}: activations {sorted(acts)}: a policy file has one, ReLU or Tanh")
    act = "relu" if acts == {"ReLU"} else "tanh"
    dim = int(np.prod(model.observation_space.shape))
    mean, std, clip = np.zeros(dim), np.ones(dim), None
    stats = run / f"{prefix}vecnormalize.pkl"
    if stats.is_file():
        import pickle

        with open(stats, "rb") as f:
            vn = pickle.load(f)  # what VecNormalize.load reads, without an env
        if vn.norm_obs:
            mean = np.asarray(vn.obs_rms.mean, np.float64)
            std = np.sqrt(np.asarray(vn.obs_rms.var, np.float64) + vn.epsilon)
            clip = float(vn.clip_obs)
    widths = [int(m.weight.shape[0]) for m in net[:-1]]
    out = {
        "format": 2, "env": summary["env"], "config": summary["config"],
        "architecture": f"mlp:{','.join(map(str, widths))}:{act}",
        "layers": [{"weights": m.weight.detach().double().numpy().tolist(),
                    "bias": m.bias.detach().double().numpy().tolist()} for m in net],
        "obs_mean": mean.tolist(), "obs_std": std.tolist(), "output": "clip",
        "exported_from": f"{run.name}/{prefix}model.zip (PPO, seed {summary.get('seed')})",
    }
    if clip is not None:
        out["obs_clip_dropped"] = clip
    return out


def run_episodes(act: Any, env_id: str, target: str, config: dict[str, Any], seeds: Sequence[int]) -> dict[str, Any]:
    """One whole episode per seed with `act(obs) -> action` (None: action 0):
    returns, steps and, for the Minitaur, each episode's mean absolute speed
    error, falls and whether every episode meets the success bar."""
    env = pmtg_client.make(env_id, target=target, normalize_actions=False, **config)
    try:
        zero = np.zeros(env.action_space.shape, np.float32)
        rets, steps, errs, fell = [], [], [], []
        for s in seeds:
            obs, _ = env.reset(seed=int(s))
            total, n, err = 0.0, 0, 0.0
            while True:
                obs, r, term, trunc, info = env.step(zero if act is None else act(obs))
                total += r
                n += 1
                if "forward_speed" in info:
                    err += abs(info["forward_speed"] - info["target_speed"])
                if term or trunc:
                    fell.append(bool(term))
                    break
            rets.append(float(total))
            steps.append(n)
            errs.append(err / n)
    finally:
        env.close()
    res: dict[str, Any] = {"mean_return": float(np.mean(rets)), "returns": rets, "steps": steps}
    if env_id == "figure-eight":
        res["mean_distance_per_step"] = float(np.mean([-r / n for r, n in zip(rets, steps)]))
    else:
        bar = speed_bar(config)
        res["mean_abs_speed_error"] = float(np.mean(errs))
        res["speed_errors"] = [float(e) for e in errs]
        res["falls"] = int(sum(fell))
        res["meets_bar"] = bool(not any(fell) and max(errs) <= bar)
    return res


def eval_logger(path: pathlib.Path, every: int, env_id: str, target: str, config: dict[str, Any],
                seeds: Sequence[int], curve_seed: int | None, vecnorm: Any, out: pathlib.Path, start: float,
                quiet: bool) -> Any:
    """An SB3 callback: every `every` env steps (at a rollout's end) the
    deterministic policy runs one episode per seed of `seeds` (and of
    `curve_seed`, ARS's evaluation seed, for the learning curve), written to
    `path` (eval.csv); the evaluation with the lowest mean speed error and no
    fall (the highest return on the figure-eight) is saved in `out/best/`.
    The curve episode runs without REWARD_ONLY_KEYS: its return is in the
    env's default reward, as pmtg-ars's curves are."""
    from stable_baselines3.common.callbacks import BaseCallback

    curve_config = {k: v for k, v in config.items() if k not in REWARD_ONLY_KEYS}

    class _Eval(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next_at = 0
            self.rows: list[dict[str, Any]] = []
            self.best: dict[str, Any] | None = None
            self.first_bar: int | None = None
            self.file = path.open("w", newline="")
            self.writer = csv.writer(self.file)
            self.writer.writerow(["env_steps", "wall_seconds", "eval_return", "eval_speed_error",
                                  "eval_max_speed_error", "eval_falls", "meets_bar", "curve_return",
                                  "curve_speed_error", "curve_fell"])

        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            # Runs before the first rollout too: the untrained policy's row.
            if self.num_timesteps >= self.next_at:
                self.evaluate()
                self.next_at = self.num_timesteps + every

        def _on_training_end(self) -> None:
            if not self.rows or self.rows[-1]["env_steps"] != self.num_timesteps:
                self.evaluate()
            self.file.close()

        def evaluate(self) -> None:
            act = deterministic_policy(self.model, vecnorm)
            ev = run_episodes(act, env_id, target, config, seeds)
            cv = run_episodes(act, env_id, target, curve_config, [curve_seed]) if curve_seed is not None else None
            row = {"env_steps": int(self.num_timesteps), "wall_seconds": time.perf_counter() - start,
                   "eval_return": ev["mean_return"], "eval_speed_error": ev.get("mean_abs_speed_error"),
                   "eval_max_speed_error": max(ev["speed_errors"]) if "speed_errors" in ev else None,
                   "eval_falls": ev.get("falls"), "meets_bar": ev.get("meets_bar"),
                   "curve_return": cv["mean_return"] if cv else None,
                   "curve_speed_error": cv.get("mean_abs_speed_error") if cv else None,
                   "curve_fell": cv.get("falls") if cv else None}
            self.rows.append(row)
            self.writer.writerow(["" if v is None else (f"{v:.6g}" if isinstance(v, float) else int(v))
                                  for v in row.values()])
            self.file.flush()
            if row["meets_bar"] and self.first_bar is None:
                self.first_bar = row["env_steps"]
            if env_id == "figure-eight":
                better = self.best is None or row["eval_return"] > self.best["eval_return"]
            else:
                better = not row["eval_falls"] and (self.best is None or
                                                    row["eval_speed_error"] < self.best["eval_speed_error"])
            if better:
                self.best = row
                (out / "best").mkdir(parents=True, exist_ok=True)
                self.model.save(out / "best" / "model.zip")
                if vecnorm is not None:
                    vecnorm.save(str(out / "best" / "vecnormalize.pkl"))
            if not quiet:
                err = "" if row["eval_speed_error"] is None else (
                    f", speed error {row['eval_speed_error']:.3f} (worst {row['eval_max_speed_error']:.3f}) m/s, "
                    f"{row['eval_falls']} falls{', meets the bar' if row['meets_bar'] else ''}")
                say(f"  eval at {row['env_steps']:>8} steps: return {row['eval_return']:.1f}{err}")

    return _Eval()


def ppo_settings(env_id: str, overrides: dict[str, Any] | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """(SB3 PPO keyword arguments, this module's own settings) for `env_id`
    with `overrides` (`--ppo KEY=VALUE`)."""
    hp = {**PPO_DEFAULTS[env_id], **(overrides or {})}
    own = {**OWN_DEFAULTS, **{k: hp.pop(k) for k in OWN_KEYS if k in hp}}
    hidden = own["hidden"]
    if isinstance(hidden, str):
        try:
            hidden = [int(w) for w in hidden.replace(",", "x").split("x")]
        except ValueError:
            raise ValueError(f"hidden={own['hidden']!r}: expected a width or widths like 200x200") from None
    elif isinstance(hidden, int):
        hidden = [hidden, hidden]
    if not hidden or not all(1 <= w <= 1024 for w in hidden):
        raise ValueError(f"hidden={own['hidden']!r}: widths must be 1-1024")
    own["hidden"] = list(hidden)
    if own["activation"] not in ("relu", "tanh"):
        raise ValueError(f"activation={own['activation']!r}: expected relu or tanh")
    if own["lr_schedule"] not in ("constant", "linear"):
        raise ValueError(f"lr_schedule={own['lr_schedule']!r}: expected constant or linear")
    return hp, own


def run_ppo(env_id: str, controller: str, seed: int, steps: int, target: str, out: pathlib.Path, *,
            num_envs: int = 16, config: dict[str, Any] | None = None, tensorboard: str | None = None,
            eval_episodes: int = 3, batched: bool = True, quiet: bool = False,
            ppo: dict[str, Any] | None = None, eval_every: int = 0) -> dict[str, Any]:
    """Trains PPO on `env_id` with `controller` for `steps` env steps and
    writes curve.csv, summary.json and model.zip (with vecnormalize.pkl when
    observations or rewards are normalised) into `out`; with `eval_every` also
    eval.csv (the deterministic policy every that many steps) and `best/`."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    out.mkdir(parents=True, exist_ok=True)
    cfg = {"controller": controller, **(config or {})}
    hp, own = ppo_settings(env_id, ppo)
    inner = VecMonitor(make_venv(env_id, num_envs, target, seed, cfg, batched))
    vecnorm = None
    if own["normalize_obs"] or own["normalize_reward"]:
        vecnorm = VecNormalize(inner, norm_obs=bool(own["normalize_obs"]), norm_reward=bool(own["normalize_reward"]),
                               gamma=float(hp.get("gamma", 0.99)))
    venv = _timed(vecnorm if vecnorm is not None else inner)
    lr = float(hp.pop("learning_rate"))
    start = time.perf_counter()
    eval_seeds = [10_000 + i for i in range(eval_episodes)]
    try:
        model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, tensorboard_log=tensorboard,
                    learning_rate=(lambda f: lr * f) if own["lr_schedule"] == "linear" else lr,
                    policy_kwargs={"net_arch": own["hidden"],
                                   "activation_fn": torch.nn.ReLU if own["activation"] == "relu" else torch.nn.Tanh,
                                   "log_std_init": float(own["log_std_init"])}, **hp)
        untrained = evaluate(model, env_id, target, cfg, eval_seeds, vecnorm)["policy"] if eval_episodes > 0 else None
        callbacks = [curve_logger(out / "curve.csv", start, quiet)]
        if eval_every > 0 and eval_episodes > 0:
            callbacks.append(eval_logger(out / "eval.csv", eval_every, env_id, target, cfg, eval_seeds,
                                         ARS_EVAL_SEED if env_id == "minitaur" else None, vecnorm, out, start, quiet))
        venv.env_seconds = 0.0
        learn_start = time.perf_counter()
        model.learn(total_timesteps=steps, callback=CallbackList(callbacks),
                    tb_log_name=f"{env_id}-{controller}-seed{seed}")
        learn = time.perf_counter() - learn_start
        wall = time.perf_counter() - start
        env_seconds = venv.env_seconds
    finally:
        venv.close()
    model.save(out / "model.zip")
    if vecnorm is not None:
        vecnorm.save(str(out / "vecnormalize.pkl"))
    logger = callbacks[0]
    summary = {
        "env": env_id, "controller": controller, "seed": seed, "config": cfg, "num_envs": num_envs,
        "batched_session": batched, "env_steps": int(model.num_timesteps), "wall_seconds": wall,
        "learn_seconds": learn, "env_steps_per_second": model.num_timesteps / learn, "env_wait_seconds": env_seconds,
        "env_wait_share": env_seconds / learn,
        "ppo": {**hp, "learning_rate": lr, **own},
        "torch_threads": torch.get_num_threads(),
        "final_train_return": logger.rows[-1][2] if logger.rows else None,
        "first_train_return": logger.rows[0][2] if logger.rows else None,
    }
    if len(callbacks) > 1:
        ev = callbacks[1]
        summary["eval_every"] = eval_every
        summary["first_meets_bar_env_steps"] = ev.first_bar
        summary["evaluations_meeting_bar"] = sum(1 for r in ev.rows if r["meets_bar"])
        summary["evaluations"] = len(ev.rows)
        summary["best_eval"] = ev.best
        if ev.best is not None and eval_episodes > 0:
            # The best evaluation was picked on the evaluation seeds: its
            # policy is run again on seeds no evaluation saw.
            best = PPO.load(out / "best" / "model.zip", device="cpu")
            stats = VecNormalize.load(str(out / "best" / "vecnormalize.pkl"), inner) if vecnorm is not None else None
            summary["best_confirm"] = run_episodes(deterministic_policy(best, stats), env_id, target, cfg,
                                                   [CONFIRM_SEED + i for i in range(eval_episodes)])
            summary["best_confirm"]["seeds"] = [CONFIRM_SEED + i for i in range(eval_episodes)]
    if eval_episodes > 0:
        summary["eval"] = evaluate(model, env_id, target, cfg, eval_seeds, vecnorm)
        summary["eval"]["untrained_policy"] = untrained
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _parse_config(pairs: Sequence[str]) -> dict[str, Any]:
    try:
        return pmtg_client.config_pairs(pairs)
    except ValueError as e:
        raise SystemExit(str(e)) from None


def read_config_file(path: str) -> dict[str, Any]:
    """The `[env]` table of a TOML file (`pmtg-ars optimize-tg`'s tg.toml, or
    `pmtg-ars train --config-file`'s; its `[hyper]` table is ARS's, ignored here)."""
    import tomllib

    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except OSError as e:
        raise SystemExit(f"--config-file {path}: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise SystemExit(f"--config-file {path}: {e}") from None
    env = doc.get("env", {})
    if not isinstance(env, dict):
        raise SystemExit(f"--config-file {path}: [env] must be a table")
    return dict(env)


def randomize_config(spec: str) -> dict[str, float]:
    """`--randomize KEY=LOW:HIGH,...` as config keys (`pmtg_client.randomize_config`)."""
    try:
        return pmtg_client.randomize_config(spec)
    except ValueError as e:
        raise SystemExit(f"--randomize: {e}") from None


def _experiment(args: argparse.Namespace) -> int:
    import torch

    torch.set_num_threads(args.torch_threads)
    env_id = args.command
    controllers = args.controllers.split(",") if args.controllers else list(CONTROLLERS[env_id])
    for c in controllers:
        if c not in CONTROLLERS[env_id]:
            raise SystemExit(f"--controllers: {c!r} is not one of {', '.join(CONTROLLERS[env_id])}")
    seeds = [int(s) for s in args.seeds.split(",")]
    config: dict[str, Any] = {}
    if args.config_file:
        config.update(read_config_file(args.config_file))
    config.update(_parse_config(args.config))
    ppo = _parse_config(args.ppo)
    try:
        ppo_settings(env_id, ppo)
    except ValueError as e:
        raise SystemExit(f"--ppo: {e}") from None
    if getattr(args, "randomize", None):
        config.update(randomize_config(args.randomize))
    root = pathlib.Path(args.out)
    rows = []
    with server_target(args.target) as target:
        for c in controllers:
            for s in seeds:
                run_dir = root / f"{c}-seed{s}"
                say(f"{env_id} {c} seed {s}: PPO for {args.steps} env steps, {args.num_envs} envs -> {run_dir}")
                r = run_ppo(env_id, c, s, args.steps, target, run_dir, num_envs=args.num_envs, config=config,
                            tensorboard=args.tensorboard, eval_episodes=args.eval_episodes, quiet=args.quiet,
                            ppo=ppo, eval_every=args.eval_every)
                ev = r.get("eval", {}).get("policy", {})
                say(f"  done in {r['wall_seconds']:.0f} s ({r['env_steps_per_second']:.0f} env steps/s, "
                    f"{100 * r['env_wait_share']:.0f}% waiting on the server); eval return "
                    f"{ev.get('mean_return', float('nan')):.3f}")
                rows.append(r)
    _write_table(root, env_id, rows)
    return 0


def _write_table(root: pathlib.Path, env_id: str, rows: list[dict[str, Any]]) -> None:
    """summary.md: median over seeds per controller."""
    lines = [f"# PPO on {env_id}: median (min-max) over seeds, deterministic evaluation", ""]
    if env_id == "figure-eight":
        lines += ["| controller | seeds | env steps | eval return | fraction of zero-action return | "
                  "distance per step (m) |", "|---|---|---|---|---|---|"]
    else:
        lines += ["| controller | seeds | env steps | eval return | mean abs speed error (m/s) | falls | "
                  "bar first met (env steps) | best evaluation: speed error, on unseen seeds |",
                  "|---|---|---|---|---|---|---|---|"]

    def fmt(vals: list[float], p: int = 3) -> str:
        return f"{statistics.median(vals):.{p}f} ({min(vals):.{p}f} to {max(vals):.{p}f})"

    for c in dict.fromkeys(r["controller"] for r in rows):
        rs = [r for r in rows if r["controller"] == c and "eval" in r]
        if not rs:
            continue
        ret = [r["eval"]["policy"]["mean_return"] for r in rs]
        steps = rs[0]["env_steps"]
        if env_id == "figure-eight":
            frac = [r["eval"]["return_fraction_of_zero_action"] for r in rs]
            dist = [r["eval"]["policy"]["mean_distance_per_step"] for r in rs]
            lines.append(f"| {LABELS[c]} (`{c}`) | {len(rs)} | {steps} | {fmt(ret, 1)} | {fmt(frac)} | {fmt(dist)} |")
        else:
            err = [r["eval"]["policy"]["mean_abs_speed_error"] for r in rs]
            falls = sum(r["eval"]["policy"]["falls"] for r in rs)
            bar = ", ".join("not met" if r.get("first_meets_bar_env_steps") is None else
                            str(r["first_meets_bar_env_steps"]) for r in rs) if "evaluations" in rs[0] else "-"
            best = ", ".join(
                f"{r['best_eval']['eval_speed_error']:.3f}, {r['best_confirm']['mean_abs_speed_error']:.3f} "
                f"({r['best_confirm']['falls']} falls)" for r in rs if r.get("best_confirm")) or "-"
            lines.append(f"| {LABELS[c]} (`{c}`) | {len(rs)} | {steps} | {fmt(ret, 1)} | {fmt(err)} | {falls} | {bar} | "
                         f"{best} |")
    if env_id == "figure-eight" and rows and "eval" in rows[0]:
        z = rows[0]["eval"]["zero_action"]
        lines += ["", f"A policy that does nothing (action 0) returns {z['mean_return']:.1f} "
                      f"({z['mean_distance_per_step']:.3f} m per step) on the same evaluation seeds."]
    (root / "summary.md").write_text("\n".join(lines) + "\n")
    say((root / "summary.md").read_text())


def _read_curve(path: pathlib.Path) -> tuple[np.ndarray, np.ndarray]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return (np.array([float(r["env_steps"]) for r in rows]), np.array([float(r["mean_episode_return"]) for r in rows]))


def plot(roots: Sequence[str], out: str, title: str | None = None) -> None:
    """Median and min-max band over seeds per controller, return vs env steps
    (the paper's "Learning curves for the 2D Synthetic Control Problem")."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    env_id = None
    for root in roots:
        for summary in sorted(pathlib.Path(root).glob("*/summary.json")):
            s = json.loads(summary.read_text())
            env_id = s["env"]
            runs.setdefault(s["controller"], []).append(_read_curve(summary.parent / "curve.csv"))
    if not runs:
        raise SystemExit(f"no runs (*/summary.json) under {', '.join(roots)}")
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    for c, curves in runs.items():
        grid = np.linspace(max(x[0] for x, _ in curves), min(x[-1] for x, _ in curves), 100)
        ys = np.array([np.interp(grid, x, y) for x, y in curves])
        line, = ax.plot(grid, np.median(ys, axis=0), label=f"{LABELS.get(c, c)} ({len(curves)} seeds)")
        ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), alpha=0.2, color=line.get_color())
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean episode return")
    ax.set_title(title or f"PPO learning curves: {env_id} (median, min-max band)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out)
    say(f"wrote {out}")


def _learner_curves(kind: str, paths: Sequence[str], metric: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(env steps, metric) per run: PPO run folders (their eval.csv, the
    `curve_*` columns: pmtg-ars's evaluation episode) or pmtg-ars curve.csv
    files (control_steps against eval_*)."""
    col = {"speed_error": ("curve_speed_error", "eval_speed_error"), "return": ("curve_return", "eval_return")}[metric]
    out = []
    for path in paths:
        pth = pathlib.Path(path)
        if kind == "ppo":
            files = [pth / "eval.csv"] if (pth / "eval.csv").exists() else sorted(pth.glob("*/eval.csv"))
            xcol, ycol = "env_steps", col[0]
        elif kind == "ars":
            files = [pth / "curve.csv"] if pth.is_dir() else [pth]
            xcol, ycol = "control_steps", col[1]
        else:
            raise SystemExit(f"--series: kind {kind!r} is not ppo or ars")
        if not files or not all(f.exists() for f in files):
            raise SystemExit(f"--series: no {'eval.csv' if kind == 'ppo' else 'curve.csv'} at {path}")
        for f in files:
            with f.open() as fh:
                rows = [r for r in csv.DictReader(fh) if r.get(ycol, "") != ""]
            if not rows:
                raise SystemExit(f"--series: {f} has no {ycol} values")
            out.append((np.array([float(r[xcol]) for r in rows]), np.array([float(r[ycol]) for r in rows])))
    return out


def plot_learners(series: Sequence[str], out: str, metric: str = "speed_error", title: str | None = None,
                  bar: float | None = 0.08, episode_steps: int = 2500) -> None:
    """Median and min-max band over runs per learner, against env steps:
    `LABEL=ppo:DIR,DIR` (python -m pmtg_train runs with --eval-every) or
    `LABEL=ars:CURVE.csv,...` (pmtg-ars train). Both are evaluated on the same
    fixed-seed episode (1000003), deterministically; the return is in the
    env's default reward for both (the PPO curve episode drops
    REWARD_ONLY_KEYS). With `episode_steps` > 0 a second axis on top counts
    the env steps in full episodes of that length (rollouts' worth)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=120)
    for spec in series:
        label, sep, rest = spec.partition("=")
        kind, sep2, paths = rest.partition(":")
        if not sep or not sep2 or not paths:
            raise SystemExit(f"--series {spec!r}: expected LABEL=ppo:DIR,... or LABEL=ars:FILE,...")
        curves = _learner_curves(kind, paths.split(","), metric)
        end = min(x[-1] for x, _ in curves)
        grid = np.linspace(max(x[0] for x, _ in curves), end, 200)
        ys = np.array([np.interp(grid, x, y) for x, y in curves])
        line, = ax.plot(grid, np.median(ys, axis=0), label=f"{label} ({len(curves)} runs)")
        marks = [m for m in (0, 500_000, 1_000_000, 1_500_000) if m <= end]
        at = [f"{m / 1e6:g}M {np.median([np.interp(m, x, y) for x, y in curves]):.4g}" for m in marks]
        final = [y[-1] for _, y in curves]
        say(f"{label}: {metric} (median over {len(curves)} runs) at " + ", ".join(at) +
            f"; final {np.median(final):.4g} ({min(final):.4g} to {max(final):.4g})")
        if len(curves) > 1:
            ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), alpha=0.2, color=line.get_color())
    if metric == "speed_error" and bar is not None:
        ax.axhline(bar, color="k", ls="--", lw=0.8, label=f"success bar ({bar} m/s)")
    ax.set_xlabel("environment steps (training)")
    ax.set_ylabel("mean abs speed error (m/s)" if metric == "speed_error" else "episode return (default reward)")
    if episode_steps > 0:
        top = ax.secondary_xaxis("top", functions=(lambda x: x / episode_steps, lambda r: r * episode_steps))
        top.set_xlabel(f"rollouts' worth of steps ({episode_steps:,}-step episodes)", fontsize=8)
    ax.set_title(title or "Minitaur slow walk, deterministic, episode 1000003 (median, min-max)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    say(f"wrote {out}")


def bench(args: argparse.Namespace) -> int:
    """PPO env steps/s with one batched session of N envs vs SB3's DummyVecEnv
    of N single-env clients, and the share of wall time waiting on the server."""
    import tempfile

    import torch

    torch.set_num_threads(args.torch_threads)
    results: dict[str, list[dict[str, Any]]] = {}
    with server_target(args.target) as target, tempfile.TemporaryDirectory() as tmp:
        ppo = {"n_steps": max(1, args.steps // (2 * args.num_envs)), "batch_size": max(1, args.steps // 2)}
        # Warm-up (torch's first model and update), not reported.
        run_ppo(args.env, "pmtg", 0, args.steps // 4, target, pathlib.Path(tmp) / "warm-up",
                num_envs=args.num_envs, eval_episodes=0, quiet=True, ppo=ppo)
        # Alternate the two set-ups so drift on a shared machine hits both.
        for rep in range(args.repeats):
            for batched in (True, False):
                name = f"batched session of {args.num_envs}" if batched else f"DummyVecEnv of {args.num_envs} clients"
                r = run_ppo(args.env, "pmtg", 0, args.steps, target, pathlib.Path(tmp) / f"{name}-{rep}",
                            num_envs=args.num_envs, eval_episodes=0, batched=batched, quiet=True, ppo=ppo)
                results.setdefault(name, []).append(r)
                say(f"{args.env}, {name}: {r['env_steps_per_second']:.0f} env steps/s over {r['env_steps']} steps, "
                    f"{100 * r['env_wait_share']:.1f}% of PPO's learn time waiting on the server "
                    f"({r['env_wait_seconds']:.2f} of {r['learn_seconds']:.2f} s)")
    a, b = ([r["env_steps_per_second"] for r in rs] for rs in results.values())
    say(f"ratio batched / DummyVecEnv, per repeat: {', '.join(f'{x / y:.2f}x' for x, y in zip(a, b))}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pmtg_train", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    for env_id, steps in (("figure-eight", 600_000), ("minitaur", 300_000)):
        e = sub.add_parser(env_id, help=f"PPO on {env_id} for each controller and seed")
        e.add_argument("--controllers", help=f"comma-separated (default {','.join(CONTROLLERS[env_id])})")
        e.add_argument("--seeds", default="0,1,2", help="comma-separated PPO seeds (default 0,1,2)")
        e.add_argument("--steps", type=int, default=steps, help=f"env steps per run (default {steps})")
        e.add_argument("--num-envs", type=int, default=16, help="envs in the batched session (default 16)")
        e.add_argument("--config", action="append", default=[], metavar="KEY=VALUE", help="env config (repeatable)")
        e.add_argument("--config-file", metavar="TOML", help="env config from a TOML file's [env] table (e.g. "
                       "docs/results/tg-walk/tg.toml); --config keys override it")
        e.add_argument("--ppo", action="append", default=[], metavar="KEY=VALUE",
                       help="PPO setting (repeatable): SB3 PPO's keyword arguments (n_steps, batch_size, gamma, "
                            "use_sde, sde_sample_freq, clip_range, ...) or hidden=200x200, activation=relu|tanh, "
                            "log_std_init, normalize_obs, normalize_reward, lr_schedule=constant|linear")
        e.add_argument("--eval-every", type=int, default=0, metavar="STEPS",
                       help="evaluate the deterministic policy every STEPS env steps into eval.csv and keep the "
                            "best in best/ (default 0: only at the end)")
        if env_id == "minitaur":
            e.add_argument("--randomize", metavar="SPEC",
                           help="domain randomisation KEY=LOW:HIGH,... (friction, mass_scale, motor_strength, latency, "
                                "imu_noise, ground_contact_frequency, self_contact_frequency, shake_roll_torque, shake_pitch_torque, surge_force, rail_clearance, link_friction, rail_stick, rail_brake_torque, rail_stale_depth, rail_stale_lead, yaw_torque, stride_asymmetry), drawn per episode from its seed")
        e.add_argument("--target", help="a running pmtg-server HOST:PORT (default: start one)")
        e.add_argument("--out", default=f"runs/ppo-{env_id}", help="folder for one sub-folder per run")
        e.add_argument("--tensorboard", help="write TensorBoard logs under this folder")
        e.add_argument("--eval-episodes", type=int, default=3, help="deterministic evaluation episodes (default 3)")
        e.add_argument("--torch-threads", type=int, default=1, help="torch CPU threads (default 1)")
        e.add_argument("--quiet", action="store_true", help="no per-rollout lines")
    pl = sub.add_parser("plot", help="draw learning curves of run folders")
    pl.add_argument("roots", nargs="+", help="folders written by the figure-eight / minitaur commands")
    pl.add_argument("--out", default="ppo-curves.png")
    pl.add_argument("--title")
    pla = sub.add_parser("plot-learners", help="PPO (--eval-every runs) and pmtg-ars curves on one chart")
    pla.add_argument("--series", action="append", required=True, metavar="LABEL=ppo:DIR,...|LABEL=ars:CSV,...")
    pla.add_argument("--metric", choices=("speed_error", "return"), default="speed_error")
    pla.add_argument("--out", default="learners.png")
    pla.add_argument("--title")
    pla.add_argument("--episode-steps", type=int, default=2500,
                     help="steps of a full episode, for the rollouts axis on top (0: none; default 2500)")
    ex = sub.add_parser("export-policy", help="a run's PPO model (and VecNormalize statistics) as a pmtg-ars "
                        "policy file: pmtg-ars eval, the server's RunEpisodes and the reference mirror run it")
    ex.add_argument("run", help="a run folder (model.zip, vecnormalize.pkl, summary.json)")
    ex.add_argument("--final", action="store_true", help="final-model.zip instead of model.zip (the best evaluation)")
    ex.add_argument("--out", required=True, help="the policy file to write")
    b = sub.add_parser("bench", help="batched session vs DummyVecEnv of single clients under PPO")
    b.add_argument("--env", default="figure-eight", choices=sorted(CONTROLLERS))
    b.add_argument("--steps", type=int, default=16384)
    b.add_argument("--num-envs", type=int, default=16)
    b.add_argument("--target")
    b.add_argument("--torch-threads", type=int, default=1)
    b.add_argument("--repeats", type=int, default=2, help="alternating repeats of the two set-ups (default 2)")
    b.add_argument("--json", help="also write the figures as JSON here")
    args = p.parse_args(argv)
    if args.command == "plot":
        plot(args.roots, args.out, args.title)
        return 0
    if args.command == "plot-learners":
        plot_learners(args.series, args.out, args.metric, args.title, episode_steps=args.episode_steps)
        return 0
    if args.command == "bench":
        return bench(args)
    if args.command == "export-policy":
        run = pathlib.Path(args.run)
        if not (run / "summary.json").is_file():
            p.error(f"export-policy: {run} has no summary.json (not a run folder)")
        pathlib.Path(args.out).write_text(json.dumps(export_policy(run, args.final)))
        say(f"wrote {args.out}")
        return 0
    return _experiment(args)


if __name__ == "__main__":
    sys.exit(main())
