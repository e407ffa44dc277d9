"""Frames drawn by the server (the Render rpc): render_mode="rgb_array" in
make, make_vec and gymnasium.make, sizes and their bounds, determinism, and
that rendering never changes an episode."""
from __future__ import annotations

import subprocess

import gymnasium as gym
import numpy as np
import pytest

import pmtg_client
from pmtg_client import Connection, FailedPreconditionError, InvalidArgumentError
from pmtg_client._proto.pmtg.v1 import env_pb2 as pb

SHORT = {"minitaur": {"episode_seconds": 1.0}, "figure-eight": {}}


def colours(frame: np.ndarray) -> int:
    return len(np.unique(frame.reshape(-1, 3), axis=0))


@pytest.mark.parametrize("env_id", ["minitaur", "figure-eight"])
def test_frames_have_the_asked_size_are_not_blank_and_change_as_the_env_moves(target, env_id):
    env = pmtg_client.make(env_id, target=target, seed=1, render_mode="rgb_array", render_width=160,
                           render_height=120, **SHORT[env_id])
    env.reset(seed=1)
    first = env.render()
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8
    assert colours(first) > 20, "a frame of one or two colours is blank"
    a = np.zeros(env.action_space.shape, np.float32)
    if env_id == "figure-eight":
        a[2:] = [0.6, 0.9]  # the TG's amplitudes: the point moves along the eight
    for _ in range(40):
        env.step(a)
    later = env.render()
    moved = np.mean(np.any(first != later, axis=2))
    assert moved > 0.002, f"only {moved:.4f} of the pixels changed in 40 steps"
    env.close()


def test_the_same_seed_and_actions_give_the_same_frames_and_rendering_changes_nothing(target):
    def run(render: bool):
        env = pmtg_client.make("minitaur", target=target, seed=4, render_mode="rgb_array", render_width=64,
                               render_height=48, episode_seconds=1.0)
        obs, _ = env.reset(seed=4)
        rng = np.random.default_rng(0)
        trace, frames = [obs], []
        for _ in range(20):
            obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            trace.append(obs)
            if render:
                frames.append(env.render())
        env.close()
        return np.array(trace), frames

    plain, _ = run(False)
    rendered, frames = run(True)
    again, frames2 = run(True)
    np.testing.assert_array_equal(plain, rendered)
    assert all(np.array_equal(a, b) for a, b in zip(frames, frames2))


def test_vector_envs_render_one_frame_per_copy(target):
    envs = pmtg_client.make_vec("figure-eight", 3, target=target, seed=0, render_mode="rgb_array",
                                render_width=32, render_height=40)
    envs.reset(seed=0)
    frames = envs.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    assert all(f.shape == (40, 32, 3) for f in frames)
    assert envs.metadata["render_fps"] == 100 and "rgb_array" in envs.metadata["render_modes"]
    envs.close()


def test_gymnasium_make_takes_the_render_mode(target):
    env = gym.make(pmtg_client.GYM_IDS["minitaur"], target=target, render_mode="rgb_array", render_width=96,
                   render_height=64, episode_seconds=0.5)
    env.reset(seed=0)
    assert env.render().shape == (64, 96, 3)
    env.close()


def test_without_a_render_mode_render_warns_and_gives_none(target):
    env = pmtg_client.make("figure-eight", target=target)
    env.reset()
    with pytest.warns(UserWarning, match="render_mode='rgb_array'"):
        assert env.render() is None
    env.close()


def test_bad_render_arguments_are_refused_with_the_field_and_the_bound(target):
    with pytest.raises(ValueError, match="render_mode: 'human'"):
        pmtg_client.make("figure-eight", target=target, render_mode="human")
    with pytest.raises(ValueError, match=r"render_width: 8 .*\[16, 1920\]"):
        pmtg_client.make("figure-eight", target=target, render_mode="rgb_array", render_width=8)
    with Connection(target) as c:
        s = c.create_session("figure-eight", num_envs=2)
        with pytest.raises(FailedPreconditionError, match="render called before reset"):
            s.render(64, 64)
        s.reset(seed=0)
        # The server's own refusals (sent raw, past the client's checks).
        for req, words in [
            (pb.RenderRequest(session_id=s.id, width=15, height=64), ["width", "15", "[16, 1920]"]),
            (pb.RenderRequest(session_id=s.id, width=64, height=5000), ["height", "5000", "[16, 1920]"]),
            (pb.RenderRequest(session_id=s.id, width=1920, height=1920), ["width", "4194304", "env_indices"]),
            (pb.RenderRequest(session_id=s.id, width=64, height=64, env_indices=[0, 2]),
             ["env_indices[1]", "num_envs = 2"]),
        ]:
            with pytest.raises(InvalidArgumentError) as e:
                c.call("Render", req)
            assert all(w in str(e.value) for w in words), (words, str(e.value))
        with pytest.raises(InvalidArgumentError, match=r"env_indices\[0\]: 7"):
            s.render(64, 64, env_indices=[7])
        # The session still works, and one copy of a bigger frame is within the bound.
        assert s.render(1920, 1080, env_indices=[1])[0].shape == (1080, 1920, 3)
        s.step(np.zeros((2, 4), np.float32))
        s.close()


def test_render_before_reset_says_so_in_gymnasium_terms(target):
    env = pmtg_client.make("figure-eight", target=target, render_mode="rgb_array")
    with pytest.raises(FailedPreconditionError, match=r"env.render\(\) before the first env.reset\(\)"):
        env.render()
    env.close()


def test_record_video_writes_a_video_whose_frames_move(target, tmp_path):
    """gymnasium.wrappers.RecordVideo (moviepy, imageio-ffmpeg from PyPI) over a short Minitaur episode."""
    pytest.importorskip("moviepy", reason="RecordVideo needs moviepy (client-py's test extra installs it)")
    import imageio_ffmpeg

    env = gym.wrappers.RecordVideo(
        pmtg_client.make("minitaur", target=target, seed=2, render_mode="rgb_array", render_width=160,
                         render_height=128, episode_seconds=0.6),
        video_folder=str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=2)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        done = term or trunc
    env.close()
    videos = sorted((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000, videos
    # Decoded back by the ffmpeg binary imageio-ffmpeg ships (its own reader leaves pipes open).
    raw = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-loglevel", "error", "-i", str(videos[0]), "-f",
                          "rawvideo", "-pix_fmt", "rgb24", "-"], capture_output=True, check=True).stdout
    frames = np.frombuffer(raw, np.uint8).reshape(-1, 128, 160, 3)
    assert frames.shape[0] >= 55 and frames.shape[1:] == (128, 160, 3), frames.shape
    assert colours(frames[0]) > 20
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0, "the video does not move"
