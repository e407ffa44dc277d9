"""The Gymnasium VectorEnv adapter: one RPC per step, autoreset semantics."""
from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import pmtg_client
from pmtg_client.connection import Connection


def test_shapes_metadata_and_seed_plus_i(target):
    venv = pmtg_client.make_vec("figure-eight", 4, target=target, seed=100)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, infos = venv.reset()
    assert obs.shape == (4, 4) and obs.dtype == np.float32
    assert infos["distance"].shape == (4,) and infos["_distance"].all()
    single = pmtg_client.make("figure-eight", target=target, seed=102)
    assert single.reset()[0].tobytes() == obs[2].tobytes()
    venv.close()
    single.close()


def test_one_rpc_per_step(target, monkeypatch):
    venv = pmtg_client.make_vec("figure-eight", 8, target=target, seed=0)
    venv.reset()
    calls = []
    original = Connection.call
    monkeypatch.setattr(Connection, "call", lambda self, m, r: calls.append(m) or original(self, m, r))
    for _ in range(5):
        venv.step(venv.action_space.sample())
    assert calls == ["Step"] * 5
    venv.close()


def test_next_step_autoreset(target):
    venv = pmtg_client.make_vec("figure-eight", 2, target=target, seed=0, episode_steps=3)
    venv.reset()
    a = np.zeros((2, 4), np.float32)
    for _ in range(2):
        _, _, term, trunc, _ = venv.step(a)
        assert not trunc.any()
    _, _, term, trunc, _ = venv.step(a)
    assert trunc.all() and not term.any()
    obs, rewards, term, trunc, infos = venv.step(a)  # the reset step
    assert (rewards == 0).all() and not (term | trunc).any()
    # The reset step returns the start of a new episode: the target back at tau = 0.
    np.testing.assert_allclose(infos["target_x"], 0.15, atol=1e-6)
    venv.close()


def test_same_step_autoreset_reports_final_obs(target):
    venv = pmtg_client.make_vec("figure-eight", 3, target=target, seed=0, episode_steps=2, autoreset_mode="same_step")
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    venv.reset()
    a = np.zeros((3, 4), np.float32)
    _, _, _, _, infos = venv.step(a)
    assert "final_obs" not in infos
    obs, _, _, trunc, infos = venv.step(a)
    assert trunc.all() and infos["_final_obs"].all()
    final = np.stack(infos["final_obs"])
    np.testing.assert_allclose(final[:, :2], 0.0, atol=0.3)  # moving towards the origin
    assert not np.array_equal(final, obs)
    np.testing.assert_allclose(infos["target_x"], 0.15, atol=1e-6)  # obs/info are the new episode's
    assert infos["final_info"]["distance"].shape == (3,)


def test_bad_autoreset_mode_is_refused(target):
    with pytest.raises(ValueError, match="autoreset_mode"):
        pmtg_client.make_vec("figure-eight", 2, target=target, autoreset_mode="sometimes")
