"""Per-episode configs: `reset(options={"config": ...})` sets the keys that may
change between episodes, exactly as creating the env with them would, and keeps
them for the episodes after (autoresets included) until changed."""
from __future__ import annotations

import numpy as np
import pytest

import pmtg_client
from pmtg_client import InvalidArgumentError


def first_obs(env, seed, **options):
    return env.reset(seed=seed, **options)[0]


def rollout(env, seed, steps=30, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(3)
    out = [obs]
    for _ in range(steps):
        obs, reward, *_ = env.step(rng.uniform(env.action_space.low, env.action_space.high))
        out.append(np.append(obs, reward))
    return np.concatenate(out).tobytes()


def test_the_keys_say_which_may_change_between_episodes(target):
    with pmtg_client.Connection(target) as conn:
        envs = {e.id: {k.name: k.per_episode for k in e.config_keys} for e in conn.list_envs()}
    assert envs["figure-eight"]["init_noise"] and envs["figure-eight"]["max_step"]
    assert not envs["figure-eight"]["controller"] and not envs["figure-eight"]["episode_steps"]
    for key in ["friction", "mass_scale", "motor_strength", "latency", "imu_noise", "v_max"]:
        assert envs["minitaur"][key], key
    assert not envs["minitaur"]["gait"] and not envs["minitaur"]["randomize_friction"]


def test_an_episode_config_runs_as_the_env_created_with_it_and_stays(target):
    env = pmtg_client.make("figure-eight", target=target)
    made = pmtg_client.make("figure-eight", target=target, max_step=0.05, init_noise=0.2)
    want = rollout(made, 5)
    assert rollout(env, 5, options={"config": {"max_step": 0.05, "init_noise": 0.2}}) == want
    assert rollout(env, 5) == want  # kept by a reset without options
    plain = pmtg_client.make("figure-eight", target=target)
    assert rollout(env, 5, options={"config": {}}) == rollout(plain, 5) != want  # {} restores the session's
    # init_noise 0: every seed starts at the same point.
    a = first_obs(env, 1, options={"config": {"init_noise": 0.0}})
    assert first_obs(env, 2).tobytes() == a.tobytes()
    for e in (env, made, plain):
        e.close()


def test_bad_episode_configs_name_the_key_and_change_nothing(target):
    env = pmtg_client.make("figure-eight", target=target)
    env.reset(seed=0)
    obs = env.step(np.zeros(env.action_space.shape, np.float32))[0]
    cases = {
        "controller": {"config": {"controller": "reactive"}},
        "init_noise": {"config": {"init_noise": 5.0}},
        "nope": {"config": {"nope": 1.0}},
        "options must be a dict": {"config": 3},
        "unknown option": {"configs": {}},
    }
    for name, options in cases.items():
        with pytest.raises(InvalidArgumentError, match=name.split()[0]) as e:
            env.reset(options=options)
        if name == "controller":
            assert "fixed when the session is created" in str(e.value)
        if name == "init_noise":
            assert "[0, 0.5]" in str(e.value)
    # The episode went on untouched: the same step again from a fresh env matches.
    again = pmtg_client.make("figure-eight", target=target)
    again.reset(seed=0)
    want = again.step(np.zeros(env.action_space.shape, np.float32))[0]
    assert obs.tobytes() == want.tobytes()
    a = np.full(env.action_space.shape, 0.1, np.float32)
    assert env.step(a)[0].tobytes() == again.step(a)[0].tobytes()
    env.close()
    again.close()


def test_vector_env_configs_per_copy_survive_autoreset(target):
    venv = pmtg_client.make_vec("figure-eight", 2, target=target, episode_steps=3)
    start, _ = venv.reset(seed=[10, 11], options={"config": [{"init_noise": 0.0}, None]})
    assert venv._session.episode_configs == [{"init_noise": 0.0}, {}]
    zero = np.zeros(venv.action_space.shape, np.float32)
    for _ in range(3):
        venv.step(zero)
    obs = venv.step(zero)[0]  # the autoreset step (next_step mode)
    # Copy 0 starts at the noiseless point again; copy 1 drew a new noisy start.
    assert obs[0].tobytes() == start[0].tobytes()
    assert obs[1].tobytes() != start[1].tobytes()
    with pytest.raises(InvalidArgumentError, match="list of 2"):
        venv.reset(options={"config": [{}]})
    venv.close()


def test_minitaur_v_max_may_not_exceed_the_sessions(target):
    env = pmtg_client.make("minitaur", target=target, episode_seconds=0.05)
    with pytest.raises(InvalidArgumentError, match=r"v_max: 0.9 exceeds the session's v_max = 0.4"):
        env.reset(seed=0, options={"config": {"v_max": 0.9}})
    obs, _ = env.reset(seed=0, options={"config": {"friction": 0.6, "v_max": 0.2, "imu_noise": 0.01}})
    assert env.observation_space.contains(obs)
    env.close()
