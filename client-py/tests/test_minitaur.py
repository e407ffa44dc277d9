"""The minitaur env through the client: specs, info names, batched stepping."""
from __future__ import annotations

import numpy as np

import pmtg_client

INFO = {"forward_speed", "target_speed", "tg_frequency", "tg_amplitude", "tg_height", "tg_phase", "body_height",
        "push_force", "fell"} | {f"swing_{i}" for i in range(4)} | {f"extension_{i}" for i in range(4)}


def walk(n: int = 1) -> np.ndarray:
    """Physical units (the envs below are made with normalize_actions=False)."""
    a = np.zeros((n, 11), np.float32)
    a[:, 8] = 0.5  # TG-only walk: the nominal gait, 0.5 Hz faster
    return a


def test_pmtg_minitaur_specs_and_info(target):
    env = pmtg_client.make("minitaur", target=target, seed=0, episode_seconds=0.3, pushes=False,
                           tg_nominal_frequency=1.5, normalize_actions=False)
    assert env.observation_space.shape == (7,) and env.action_space.shape == (11,)
    assert env.pmtg_spec.action.element_names[8:] == ("tg_frequency_delta", "tg_amplitude_delta", "tg_height_delta")
    obs, info = env.reset()
    assert INFO <= set(info)
    assert 0.14 < info["body_height"] < 0.18
    for _ in range(30):
        obs, reward, term, trunc, info = env.step(walk()[0])
        assert env.observation_space.contains(obs) and 0.0 <= reward <= 0.4 + 1e-6 and not term
    assert trunc and info["tg_frequency"] == 2.0  # nominal + delta
    env.close()


def test_reactive_minitaur_and_a_batch(target):
    env = pmtg_client.make("minitaur", target=target, controller="reactive", episode_seconds=0.1)
    assert env.observation_space.shape == (5,) and env.action_space.shape == (8,)
    env.close()
    venv = pmtg_client.make_vec("minitaur", 2, target=target, seed=1, episode_seconds=0.05, autoreset_mode="same_step",
                                normalize_actions=False)
    venv.reset()
    for _ in range(5):
        obs, rewards, term, trunc, infos = venv.step(walk(2))
    assert trunc.all() and infos["_final_obs"].all() and obs.shape == (2, 7)
    venv.close()


def test_domain_randomisation_draws_per_episode_from_the_seed(target):
    """`--randomize` specs (the PPO scripts' and pmtg-ars's syntax) reach the
    server as typed keys; each episode's values come from its seed."""
    cfg = pmtg_client.randomize_config("friction=0.6:1.2,motor_strength=0.8:1.2")
    assert abs(cfg["friction"] - 0.9) < 1e-12 and abs(cfg["randomize_friction"] - 0.3) < 1e-12
    env = pmtg_client.make("minitaur", target=target, episode_seconds=0.05, pushes=False, **cfg)
    _, a = env.reset(seed=5)
    _, b = env.reset(seed=5)
    _, c = env.reset(seed=6)
    assert a["episode_friction"] == b["episode_friction"] != c["episode_friction"]
    for info in (a, b, c):
        assert 0.6 <= info["episode_friction"] <= 1.2 and 0.8 <= info["episode_motor_strength"] <= 1.2
    env.close()
    import pytest

    with pytest.raises(ValueError, match="KEY=LOW:HIGH"):
        pmtg_client.randomize_config("friction=1.2:0.6")
    with pytest.raises(ValueError, match="'latency'"):
        pmtg_client.randomize_config("latency")
    with pytest.raises(pmtg_client.InvalidArgumentError, match="mass"):
        pmtg_client.make("minitaur", target=target, **pmtg_client.randomize_config("mass=1:2"))
    with pytest.raises(pmtg_client.InvalidArgumentError, match="randomize_friction"):
        pmtg_client.make("minitaur", target=target, friction=0.1, randomize_friction=0.3)


def test_config_pairs_type_the_command_lines_values(target):
    """`KEY=VALUE` pairs (the bench's and the PPO scripts' `--config`) as
    typed config: bools, ints, floats, else strings, later pairs winning; a
    pair without `=` names the flag; the server takes the result as keys."""
    import pytest

    cfg = pmtg_client.config_pairs(["pushes=false", "push_count=2", "v_max=0.3", "gait=trot", "v_max=0.35"])
    assert cfg == {"pushes": False, "push_count": 2, "v_max": 0.35, "gait": "trot"}
    assert type(cfg["push_count"]) is int and type(cfg["v_max"]) is float
    with pytest.raises(ValueError, match="--ppo 'lr'"):
        pmtg_client.config_pairs(["lr"], flag="--ppo")
    env = pmtg_client.make("minitaur", target=target, episode_seconds=0.05, **cfg)
    env.reset(seed=0)
    env.close()
