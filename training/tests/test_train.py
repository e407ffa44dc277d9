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
