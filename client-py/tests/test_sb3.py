"""The Stable-Baselines3 VecEnv adapter (runs only where stable-baselines3 is
installed: the `sb3` extra; the client's own tests stay torch-free)."""
from __future__ import annotations

import numpy as np
import pytest

sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv  # noqa: E402

import pmtg_client  # noqa: E402


def test_adapter_matches_dummy_vec_env_over_single_clients(target):
    """Same seeds and actions: the one-RPC adapter equals SB3's DummyVecEnv of
    remote single envs, terminal observations and truncation flags included."""
    n, cfg = 3, {"episode_steps": 7, "controller": "pmtg"}
    ours = pmtg_client.make_sb3_vec_env("figure-eight", n, target=target, **cfg)
    ref = DummyVecEnv([lambda: pmtg_client.make("figure-eight", target=target, **cfg) for _ in range(n)])
    assert isinstance(ours, VecEnv)
    ours.seed(5)
    ref.seed(5)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(20):
        a = rng.uniform(-1, 1, size=(n, 4)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = ref.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_allclose(r1, r2, rtol=0, atol=0)
        np.testing.assert_array_equal(d1, d2)
        for a_info, b_info, done in zip(i1, i2, d1):
            if done:
                ended += 1
                np.testing.assert_array_equal(a_info["terminal_observation"], b_info["terminal_observation"])
                assert a_info["TimeLimit.truncated"] is True
                assert b_info["TimeLimit.truncated"] is True
            assert a_info["distance"] == pytest.approx(b_info["distance"])
    assert ended == 2 * n
    ours.close()
    ref.close()


def test_ppo_trains_on_the_adapter(target):
    venv = pmtg_client.make_sb3_vec_env("figure-eight", 4, target=target, seed=0, episode_steps=50)
    model = sb3.PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    venv.close()


def test_get_images_gives_server_frames_and_vec_video_recorder_writes_them(target, tmp_path):
    """render_mode="rgb_array": get_images() equals DummyVecEnv's over single
    remote envs (the same frames), and SB3's VecVideoRecorder writes a video."""
    from stable_baselines3.common.vec_env import VecVideoRecorder

    kw = {"target": target, "render_mode": "rgb_array", "render_width": 64, "render_height": 48}
    ours = pmtg_client.make_sb3_vec_env("figure-eight", 2, **kw)
    ref = DummyVecEnv([lambda: pmtg_client.make("figure-eight", **kw) for _ in range(2)])
    ours.seed(3)
    ref.seed(3)
    ours.reset()
    ref.reset()
    for a, b in zip(ours.get_images(), ref.get_images()):
        assert a.shape == (48, 64, 3)
        np.testing.assert_array_equal(a, b)
    assert ours.render().shape[2] == 3  # SB3 tiles the frames
    pytest.importorskip("moviepy")
    rec = VecVideoRecorder(ours, str(tmp_path / "v"), record_video_trigger=lambda step: step == 0, video_length=30)
    rec.reset()
    for _ in range(31):
        rec.step(np.zeros((2, 4), np.float32))
    rec.close()
    videos = list((tmp_path / "v").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 500
    ref.close()


def test_the_adapter_spreads_over_several_servers(target):
    """make_sb3_vec_env with a list of servers: the same copies, the same trajectory."""
    from pmtg_client import LocalServer

    with LocalServer() as other:
        one = pmtg_client.make_sb3_vec_env("figure-eight", 4, target=target, seed=5)
        two = pmtg_client.make_sb3_vec_env("figure-eight", 4, target=[target, other.address], seed=5)
        np.testing.assert_array_equal(one.reset(), two.reset())
        rng = np.random.default_rng(1)
        ends = 0
        for _ in range(600):   # across the episode end: SB3's terminal_observation
            a = rng.uniform(-1, 1, (4, 4)).astype(np.float32)
            o1, r1, d1, i1 = one.step(a)
            o2, r2, d2, i2 = two.step(a)
            np.testing.assert_array_equal(o1, o2)
            np.testing.assert_array_equal(r1, r2)
            np.testing.assert_array_equal(d1, d2)
            ends += int(d1.sum())
            for x, y in zip(i1, i2):
                if "terminal_observation" in x:
                    np.testing.assert_array_equal(x["terminal_observation"], y["terminal_observation"])
        assert ends >= 4, "the run must cross the episode ends"
        one.close()
        two.close()
