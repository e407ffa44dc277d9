"""RPC errors surface as typed exceptions carrying the server's message."""
from __future__ import annotations

import socket
import time

import numpy as np
import pytest

import pmtg_client
from pmtg_client import (FailedPreconditionError, InvalidArgumentError, LocalServer, NotFoundError,
                         ResourceExhaustedError, ServerUnavailableError)
from pmtg_client.connection import Connection


def test_unknown_env_lists_known_ids(target):
    with pytest.raises(NotFoundError, match=r"no-such-env.*figure-eight"):
        pmtg_client.make("no-such-env", target=target)


@pytest.mark.parametrize("config, needles", [
    ({"colour": "red"}, ["colour", "controller"]),
    ({"episode_steps": "long"}, ["episode_steps", "integer"]),
    ({"episode_steps": 0}, ["episode_steps", "[1, 1000000]"]),
    ({"max_step": 99.0}, ["max_step", "99", "[0.001, 3]"]),
    ({"controller": "lqr"}, ["controller", "lqr"]),
])
def test_bad_config_is_invalid_argument(target, config, needles):
    with pytest.raises(InvalidArgumentError) as e:
        pmtg_client.make("figure-eight", target=target, **config)
    for n in needles:
        assert n in str(e.value)


def test_unsupported_config_type_is_refused_client_side(target):
    with pytest.raises(TypeError, match="config.episode_steps"):
        pmtg_client.make("figure-eight", target=target, episode_steps=[1])


def test_action_errors_name_shape_index_and_bound(target):
    env = pmtg_client.make("figure-eight", target=target, seed=0)
    with pytest.raises(FailedPreconditionError, match="before reset"):
        env.step(np.zeros(4))
    env.reset()
    with pytest.raises(InvalidArgumentError, match=r"env.step\(action\): shape \(3,\), expected \(4,\)"):
        env.step(np.zeros(3))
    with pytest.raises(InvalidArgumentError, match="not finite"):
        env.step(np.array([0, np.nan, 0, 0]))
    with pytest.raises(InvalidArgumentError, match=r"tg_amplitude_x.*\[-1, 1\]"):
        env.step(np.array([0, 0, 2, 0]))
    env.step(np.zeros(4))  # the session still works
    env.close()


def test_closed_session_is_not_found(target):
    conn = Connection(target)
    s = conn.create_session("figure-eight")
    s.reset()
    s.close()
    with pytest.raises(NotFoundError, match="no open session"):
        s.reset()
    conn.close()


def test_session_limit_is_resource_exhausted():
    with LocalServer(args=["--max-sessions", "1"]) as srv:
        a = pmtg_client.make("figure-eight", target=srv.address)
        with pytest.raises(ResourceExhaustedError, match="max_sessions = 1"):
            pmtg_client.make("figure-eight", target=srv.address)
        a.close()
        pmtg_client.make("figure-eight", target=srv.address).close()


def test_no_server_is_a_quick_clear_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.monotonic()
    with pytest.raises(ServerUnavailableError, match=f"127.0.0.1:{port}"):
        Connection(f"127.0.0.1:{port}", connect_timeout=1.0)
    assert time.monotonic() - start < 5


def test_server_gone_mid_session_raises_instead_of_hanging():
    srv = LocalServer()
    env = pmtg_client.make("figure-eight", target=srv.address, seed=0)
    env.reset()
    srv.stop()
    start = time.monotonic()
    with pytest.raises(ServerUnavailableError):
        env.step(np.zeros(4))
    assert time.monotonic() - start < 10
    env.close()


def test_mistakes_a_new_user_makes_get_errors_in_gymnasium_terms(target):
    """Each is refused before the server sees it, the same on both transports,
    naming the call and the shape or bound (no numpy reshape or protobuf
    range error leaks out)."""
    with pytest.raises(InvalidArgumentError, match="num_envs: 0"):
        pmtg_client.make_vec("figure-eight", 0, target=target)
    env = pmtg_client.make("figure-eight", target=target, seed=0, episode_steps=2)
    with pytest.raises(FailedPreconditionError, match=r"env.step\(\) before the first env.reset\(\)"):
        env.step(np.zeros(4))
    with pytest.raises(InvalidArgumentError, match=r"env.reset\(seed=...\): 18446744073709551616 is outside"):
        env.reset(seed=2**64)
    with pytest.raises(InvalidArgumentError, match="is not an integer seed"):
        env.reset(seed=1.5)
    env.reset(seed=2**64 - 1)
    with pytest.raises(InvalidArgumentError, match=r"shape \(2, 2\), expected \(4,\)"):
        env.step(np.zeros((2, 2)))
    with pytest.raises(InvalidArgumentError, match=r"None, expected float32 \(4,\)"):
        env.step(None)
    with pytest.raises(InvalidArgumentError, match=r"shape \(\), expected \(4,\)"):
        env.step(0.0)
    with pytest.raises(InvalidArgumentError, match="cannot be read as float32"):
        env.step("left")
    env.step(np.zeros(4))
    env.step(np.zeros(4))
    with pytest.raises(FailedPreconditionError, match=r"after the episode ended .* call env.reset\(\) first"):
        env.step(np.zeros(4))
    env.close()
    with pytest.raises(pmtg_client.SessionClosedError, match=r"env.step\(\): this env is closed"):
        env.step(np.zeros(4))
    with pytest.raises(NotFoundError):  # SessionClosedError is a NotFoundError
        env.reset()
    venv = pmtg_client.make_vec("figure-eight", 2, target=target, seed=0)
    venv.reset(seed=[1, 2])
    with pytest.raises(InvalidArgumentError, match=r"envs.step\(actions\): shape \(4,\), expected \(2, 4\)"):
        venv.step(np.zeros(4))
    with pytest.raises(InvalidArgumentError, match="3 seeds for 2 envs"):
        venv.reset(seed=[1, 2, 3])
    venv.close()
    with pytest.raises(pmtg_client.SessionClosedError):
        venv.step(np.zeros((2, 4)))
