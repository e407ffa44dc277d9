"""The PPO experiments' module against a real server (needs torch: runs in
CI's SB3 venv, not with the client's own tests)."""
from __future__ import annotations

import pytest

from pmtg_train.ppo import main, randomize_config, run_ppo


def test_ppo_improves_on_the_figure_eight(target, tmp_path):
    """The CI smoke run of the training module: PPO through a batched session
    for a small budget beats the same network untrained (deterministic
    evaluation on fixed seeds)."""
    r = run_ppo("figure-eight", "pmtg", 0, 24_576, target, tmp_path / "run", num_envs=16, eval_episodes=2, quiet=True)
    before = r["eval"]["untrained_policy"]["mean_return"]
    after = r["eval"]["policy"]["mean_return"]
    assert after > before + 50, (before, after)
    assert (tmp_path / "run" / "curve.csv").read_text().startswith("env_steps,wall_seconds,mean_episode_return")
    assert r["env_wait_share"] < 1.0


def test_command_line_errors_name_the_option():
    with pytest.raises(SystemExit, match="--randomize"):
        randomize_config("friction=2:1")
    with pytest.raises(SystemExit, match="--controllers"):
        main(["figure-eight", "--controllers", "nope", "--target", "127.0.0.1:1"])


def test_minitaur_run_with_normalisation_saves_what_ppo_load_needs(target, tmp_path):
    """VecNormalize's statistics are saved beside the model (and in best/),
    eval.csv gets one row per evaluation with the bar column, and the saved
    pair reproduces the run's deterministic evaluation."""
    import numpy as np
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    import pmtg_client
    from pmtg_train.ppo import run_episodes

    cfg = {"episode_seconds": 1.0}
    out = tmp_path / "m"
    r = run_ppo("minitaur", "pmtg", 0, 2048, target, out, num_envs=4, eval_episodes=1, quiet=True,
                config=cfg, eval_every=1024,
                ppo={"n_steps": 256, "batch_size": 256, "normalize_obs": True, "normalize_reward": True,
                     "lr_schedule": "linear", "hidden": "32x16"})
    assert (out / "vecnormalize.pkl").exists() and (out / "model.zip").exists()
    assert (out / "best" / "vecnormalize.pkl").exists() and (out / "best" / "model.zip").exists()
    rows = (out / "eval.csv").read_text().splitlines()
    assert rows[0].startswith("env_steps,wall_seconds,eval_return,eval_speed_error")
    assert [int(x.split(",")[0]) for x in rows[1:]] == [0, 1024, 2048]
    assert r["evaluations"] == 3 and r["ppo"]["hidden"] == [32, 16]
    assert r["best_confirm"]["seeds"] == [20_000] and len(r["best_confirm"]["speed_errors"]) == 1
    # Loaded the documented way, the pair gives the summary's evaluation.
    venv = pmtg_client.make_sb3_vec_env("minitaur", 1, target=target, normalize_actions=False,
                                        controller="pmtg", **cfg)
    try:
        stats = VecNormalize.load(str(out / "vecnormalize.pkl"), venv)
        stats.training, stats.norm_reward = False, False
        model = PPO.load(out / "model.zip", device="cpu")
        again = run_episodes(lambda o: model.predict(stats.normalize_obs(o), deterministic=True)[0], "minitaur",
                             target, {"controller": "pmtg", **cfg}, [10_000])
    finally:
        venv.close()
    assert np.isclose(again["mean_return"], r["eval"]["policy"]["mean_return"], rtol=0, atol=1e-9)
    assert again["speed_errors"] == r["eval"]["policy"]["speed_errors"]


def test_ppo_settings_and_config_files_are_checked(tmp_path):
    from pmtg_train.ppo import ppo_settings, read_config_file

    hp, own = ppo_settings("minitaur", {"hidden": "200x200", "activation": "tanh", "use_sde": True})
    assert own["hidden"] == [200, 200] and own["activation"] == "tanh" and hp["use_sde"] is True
    assert "hidden" not in hp and "log_std_init" not in hp
    for bad, field in (({"hidden": "0x4"}, "hidden"), ({"hidden": "wide"}, "hidden"),
                       ({"activation": "gelu"}, "activation"), ({"lr_schedule": "cosine"}, "lr_schedule")):
        with pytest.raises(ValueError, match=field):
            ppo_settings("minitaur", bad)
    with pytest.raises(SystemExit, match="--ppo: activation"):
        main(["minitaur", "--ppo", "activation=gelu", "--target", "127.0.0.1:1"])
    f = tmp_path / "tg.toml"
    f.write_text("# a TG\n[env]\ntg_nominal_frequency = 3.2\n[hyper]\nstep_size = 0.02\n")
    assert read_config_file(str(f)) == {"tg_nominal_frequency": 3.2}
    with pytest.raises(SystemExit, match="--config-file .*missing.toml"):
        read_config_file(str(tmp_path / "missing.toml"))
    f.write_text("[env\n")
    with pytest.raises(SystemExit, match="--config-file"):
        read_config_file(str(f))


def test_plot_learners_reads_ppo_and_ars_curves(tmp_path):
    from pmtg_train.ppo import plot_learners

    run = tmp_path / "ppo" / "pmtg-seed0"
    run.mkdir(parents=True)
    (run / "eval.csv").write_text("env_steps,wall_seconds,eval_return,eval_speed_error,eval_max_speed_error,"
                                  "eval_falls,meets_bar,curve_return,curve_speed_error,curve_fell\n"
                                  "0,1,100,0.3,0.3,0,0,90,0.31,0\n50000,2,200,0.07,0.08,0,1,210,0.06,0\n")
    ars = tmp_path / "ars.csv"
    ars.write_text("iteration,rollouts,wall_seconds,mean_return,max_return,eval_return,eval_steps,eval_fell,"
                   "eval_speed_error,control_steps\n1,16,1,1,1,800,2500,0,0.2,40000\n2,32,2,1,1,900,2500,0,0.1,80000\n")
    out = tmp_path / "chart.png"
    plot_learners([f"PPO=ppo:{tmp_path / 'ppo'}", f"ARS=ars:{ars}"], str(out))
    assert out.stat().st_size > 10_000
    ret = tmp_path / "return.png"
    plot_learners([f"PPO=ppo:{tmp_path / 'ppo'}", f"ARS=ars:{ars}"], str(ret), metric="return", episode_steps=0)
    assert ret.stat().st_size > 10_000
    for bad, msg in ((f"PPO={tmp_path}", "LABEL=ppo"), (f"X=sac:{ars}", "kind 'sac'"),
                     (f"X=ppo:{tmp_path / 'none'}", "no eval.csv")):
        with pytest.raises(SystemExit, match=msg):
            plot_learners([bad], str(out))


def test_an_exported_policy_file_acts_as_the_model(target, tmp_path):
    """export-policy writes a pmtg-ars policy file (format 2, an MLP) whose
    math, done with numpy as docs/training-ars.md writes it, gives the PPO
    model's deterministic action on its normalised observation."""
    import json

    import numpy as np
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    import pmtg_client

    cfg = {"episode_seconds": 1.0}
    out = tmp_path / "m"
    run_ppo("minitaur", "pmtg", 0, 1024, target, out, num_envs=4, eval_episodes=1, quiet=True, config=cfg,
            ppo={"n_steps": 256, "batch_size": 256, "normalize_obs": True, "hidden": "16x8", "use_sde": True})
    policy = tmp_path / "policy.json"
    assert main(["export-policy", str(out), "--out", str(policy)]) == 0
    p = json.loads(policy.read_text())
    assert (p["format"], p["env"], p["architecture"], p["output"]) == (2, "minitaur", "mlp:16,8:relu", "clip")
    assert p["config"]["controller"] == "pmtg" and p["obs_clip_dropped"] == 10.0

    venv = pmtg_client.make_sb3_vec_env("minitaur", 1, target=target, normalize_actions=False,
                                        controller="pmtg", **cfg)
    try:
        stats = VecNormalize.load(str(out / "vecnormalize.pkl"), venv)
        low, high = venv.action_space.low.astype(np.float64), venv.action_space.high.astype(np.float64)
        olow, ohigh = venv.observation_space.low, venv.observation_space.high
    finally:
        venv.close()
    model = PPO.load(out / "model.zip", device="cpu")
    rng = np.random.default_rng(0)
    mean, std = np.array(p["obs_mean"]), np.array(p["obs_std"])
    worst = 0.0
    for _ in range(200):
        # Observations the robot sees: about the statistics' spread (VecNormalize clips at 10 std).
        obs = np.clip(mean + std * rng.normal(size=mean.shape), olow, ohigh).astype(np.float32)
        want = np.clip(model.predict(stats.normalize_obs(obs), deterministic=True)[0], low, high)
        x = (obs.astype(np.float64) - mean) / std
        for i, layer in enumerate(p["layers"]):
            x = np.array(layer["weights"]) @ x + np.array(layer["bias"])
            if i < len(p["layers"]) - 1:
                x = np.maximum(x, 0.0)
        worst = max(worst, float(np.max(np.abs(np.clip(x, low, high) - want))))
    assert worst < 1e-5, worst
    with pytest.raises(SystemExit):
        main(["export-policy", str(tmp_path), "--out", str(tmp_path / "x.json")])


def test_the_reward_only_keys_change_the_return_and_not_the_trajectory(target):
    """The PPO learning curve's episode drops REWARD_ONLY_KEYS so that its
    return is in the default reward, as pmtg-ars's is; that is only sound while
    those keys leave the dynamics alone: the same policy then walks the same
    episode (same speed error, steps, falls) and earns a different return."""
    from pmtg_train.ppo import REWARD_ONLY_KEYS, run_episodes

    assert REWARD_ONLY_KEYS == ("sigma_ratio",)
    base = {"controller": "pmtg", "episode_seconds": 2.0}
    runs = [run_episodes(None, "minitaur", target, {**base, **extra}, [1000003]) for extra in ({}, {"sigma_ratio": 0.25})]
    assert runs[0]["speed_errors"] == runs[1]["speed_errors"]
    assert runs[0]["steps"] == runs[1]["steps"] and runs[0]["falls"] == runs[1]["falls"]
    assert runs[0]["mean_return"] != runs[1]["mean_return"]
