"""The single-env Gymnasium adapter against a real server."""
from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pmtg_client
from pmtg_client import FailedPreconditionError

CONTROLLERS = {"pmtg": (4, 4), "reactive": (2, 2), "reactive_time": (3, 2)}


@pytest.mark.parametrize("controller", sorted(CONTROLLERS))
def test_check_env_passes_without_warnings(target, controller):
    env = pmtg_client.make("figure-eight", target=target, seed=0, controller=controller)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert [str(w.message) for w in caught] == []
    obs_dim, act_dim = CONTROLLERS[controller]
    assert env.observation_space.shape == (obs_dim,)
    assert env.action_space.shape == (act_dim,)
    env.close()
    env.close()


def test_spaces_come_from_the_server_spec(target):
    env = pmtg_client.make("figure-eight", target=target, controller="pmtg")
    assert isinstance(env.action_space, gym.spaces.Box)
    np.testing.assert_array_equal(env.action_space.low, [-1, -1, -1, -1])
    np.testing.assert_array_equal(env.observation_space.high, [1, 1, 1, 1])
    assert env.pmtg_spec.observation.element_names == ("x", "y", "tg_phase_sin", "tg_phase_cos")
    assert env.config["controller"] == "pmtg" and env.config["episode_steps"] == 500
    env.close()


def rollout(env, seed, steps=60):
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    rng = np.random.default_rng(1)
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(rng.uniform(env.action_space.low, env.action_space.high))
        trace.append(np.append(obs, [reward, info["distance"]]))
    return np.concatenate(trace)


def test_same_seed_same_trajectory_bit_for_bit(target):
    a = pmtg_client.make("figure-eight", target=target)
    b = pmtg_client.make("figure-eight", target=target)
    ta, tb = rollout(a, 42), rollout(b, 42)
    assert ta.tobytes() == tb.tobytes()
    assert rollout(a, 43).tobytes() != ta.tobytes()
    a.close()
    b.close()


def test_seed_at_make_seeds_the_first_reset(target):
    a = pmtg_client.make("figure-eight", target=target, seed=9)
    b = pmtg_client.make("figure-eight", target=target)
    assert a.reset()[0].tobytes() == b.reset(seed=9)[0].tobytes()
    a.close()
    b.close()


def test_info_types_and_truncation_then_reset_required(target):
    env = pmtg_client.make("figure-eight", target=target, seed=0, episode_steps=3)
    obs, info = env.reset()
    assert obs.dtype == np.float32 and set(info) == {"target_x", "target_y", "distance", "tg_x", "tg_y", "tg_phase"}
    for k in range(3):
        obs, reward, term, trunc, info = env.step(np.zeros(4, np.float32))
        assert type(reward) is float and term is False and trunc is (k == 2)
        assert reward == pytest.approx(-info["distance"])
    with pytest.raises(FailedPreconditionError, match="ended its episode"):
        env.step(np.zeros(4, np.float32))
    env.reset()
    env.step(np.zeros(4, np.float32))
    env.close()


def test_a_perfect_tracker_scores_near_zero(target):
    """Reactive control that commands the documented target reaches reward ~0."""
    env = pmtg_client.make("figure-eight", target=target, seed=0, controller="reactive", episode_steps=200)
    env.reset()
    total = 0.0
    for k in range(1, 201):
        tau = 2 * np.pi * k / 100
        tx = 0.15 + 0.6 * np.sin(tau) + 0.15 * np.sin(2 * tau)
        ty = -0.1 + 0.45 * np.sin(tau) * np.cos(tau) + 0.15 * np.cos(tau)
        _, r, _, _, info = env.step(np.array([tx, ty], np.float32))
        assert info["target_x"] == pytest.approx(tx, abs=1e-6)
        total += r
    assert total > -1e-3
    env.close()


@pytest.mark.parametrize("env_id,controller", [("figure-eight", "pmtg"), ("figure-eight", "reactive"),
                                               ("figure-eight", "reactive_time"), ("minitaur", "pmtg"),
                                               ("minitaur", "reactive")])
def test_check_env_passes_with_warnings_as_errors(target, env_id, controller):
    """Gymnasium's own checker, plain, every warning an error (pytest's
    filterwarnings = error): both the direct make() and gymnasium.make()."""
    import warnings

    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    cfg = {"controller": controller, **({"episode_seconds": 0.5} if env_id == "minitaur" else {})}
    for env in (pmtg_client.make(env_id, target=target, **cfg),
                gym.make(pmtg_client.GYM_IDS[env_id], target=target, **cfg)):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped if isinstance(env, gym.Wrapper) else env)
        env.close()


def test_minitaur_actions_are_normalised_onto_the_physical_bounds(target):
    env = pmtg_client.make("minitaur", target=target, seed=3, episode_seconds=0.2)
    raw = pmtg_client.make("minitaur", target=target, seed=3, episode_seconds=0.2, normalize_actions=False)
    assert env.action_space.low.min() == -1 and env.action_space.high.max() == 1
    phys = env.physical_action_space
    assert raw.action_space == phys and phys.high[0] == pytest.approx(0.3)
    env.reset(seed=3)
    raw.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        p = (phys.low + (a.astype(np.float64) + 1) / 2 * (phys.high.astype(np.float64) - phys.low)).astype(np.float32)
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = raw.step(np.clip(p, phys.low, phys.high))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2
    with pytest.raises(pmtg_client.InvalidArgumentError, match=r"element \(8,\) = 1.5 is outside the normalised"):
        env.step(np.array([0] * 8 + [1.5, 0, 0], np.float32))
    env.close()
    raw.close()
