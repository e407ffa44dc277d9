"""Snapshots from Python: save an env's state, go on, come back, and the same
actions give the same trajectory bit for bit; bad bytes are refused."""
from __future__ import annotations

import numpy as np
import pytest

import pmtg_client
from pmtg_client import InvalidArgumentError


def run(env, actions):
    return np.concatenate([np.append(env.step(a)[0], env.step(a)[1]) for a in actions]).tobytes()


@pytest.mark.parametrize("env_id,config", [("figure-eight", {}), ("minitaur", {"episode_seconds": 5.0})])
def test_a_snapshot_branches_an_episode_bit_for_bit(target, env_id, config):
    env = pmtg_client.make(env_id, target=target, seed=4, **config)
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(20):
        env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    snap = env.save_snapshot()
    actions = [rng.uniform(-1, 1, env.action_space.shape).astype(np.float32) for _ in range(100)]
    first = run(env, actions)
    obs, info = env.load_snapshot(snap)
    assert env.observation_space.contains(obs)
    assert run(env, actions) == first
    # Another env, on the same server, continues it too.
    other = pmtg_client.make(env_id, target=target, **config)
    other.load_snapshot(snap)
    assert run(other, actions) == first
    env.close()
    other.close()


def test_bad_snapshots_say_what_is_wrong(target):
    env = pmtg_client.make("figure-eight", target=target, seed=1)
    env.reset()
    snap = env.save_snapshot()
    mid = len(snap) // 2
    with pytest.raises(InvalidArgumentError, match="corrupted"):
        env.load_snapshot(snap[:mid] + bytes([snap[mid] ^ 1]) + snap[mid + 1:])
    with pytest.raises(InvalidArgumentError, match="written by pmtg"):
        env.load_snapshot(snap[:20] + b"9" + snap[21:])
    with pytest.raises(InvalidArgumentError, match="not a pmtg snapshot"):
        env.load_snapshot(b"hello")
    with pytest.raises(InvalidArgumentError, match="expected bytes"):
        env.load_snapshot("a string")
    minitaur = pmtg_client.make("minitaur", target=target, episode_seconds=1.0)
    with pytest.raises(InvalidArgumentError, match="shape differs"):
        minitaur.load_snapshot(snap)
    # The env still works after the refusals.
    env.step(np.zeros(env.action_space.shape, np.float32))
    env.close()
    minitaur.close()
