"""Transport selection: native (Rust extension, session stream) and grpcio."""
from __future__ import annotations

import os

import numpy as np
import pytest

import pmtg_client
from pmtg_client import NotFoundError
from pmtg_client.connection import Connection, _native_module


def test_requested_transport_is_the_one_used(target):
    want = os.environ.get("PMTG_TRANSPORT", "auto")
    conn = Connection(target)
    if want == "auto":
        assert conn.transport == ("native" if _native_module() else "grpcio")
    else:
        assert conn.transport == want
    conn.close()


def test_unknown_transport_is_refused(target):
    with pytest.raises(ValueError, match="transport"):
        Connection(target, transport="carrier-pigeon")


@pytest.mark.skipif(_native_module() is None, reason="native extension not built")
def test_native_sessions_close_with_their_connection(target):
    owner = Connection(target, transport="native")
    s = owner.create_session("figure-eight", seed=0)
    s.reset()
    other = Connection(target, transport="grpcio")
    step = other._transport  # a second client addressing the same session id
    from pmtg_client._proto.pmtg.v1 import env_pb2 as pb
    req = pb.StepRequest(session_id=s.id, actions=np.zeros(4, np.float32).tobytes())
    step.call("Step", req)
    owner.close()
    with pytest.raises(NotFoundError):
        for _ in range(100):
            step.call("Step", req)
    other.close()


@pytest.mark.skipif(_native_module() is None, reason="native extension not built")
def test_both_transports_give_identical_trajectories(target):
    traces = []
    for transport in ("native", "grpcio"):
        conn = Connection(target, transport=transport)
        env = pmtg_client.PmtgEnv("figure-eight", connection=conn, seed=4)
        obs, _ = env.reset()
        trace = [obs]
        for k in range(50):
            trace.append(env.step(np.full(4, np.sin(k), np.float32))[0])
        traces.append(np.concatenate(trace))
        env.close()
        conn.close()
    assert traces[0].tobytes() == traces[1].tobytes()


def test_importing_the_client_leaves_the_environment_alone():
    import subprocess
    import sys
    code = ("import os; before = dict(os.environ); import pmtg_client; "
            "assert dict(os.environ) == before, set(os.environ.items()) ^ set(before.items())")
    env = {k: v for k, v in os.environ.items() if k != "GRPC_EXPERIMENTS"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr


def test_a_unix_socket_target_gives_the_same_trajectory(target, tmp_path):
    """`pmtg-server --listen unix:PATH`: the transport in use reaches it by
    the address the server prints, and the episode equals the TCP one."""
    def run(t: str) -> list[np.ndarray]:
        env = pmtg_client.make("minitaur", target=t, seed=4, episode_seconds=0.1)
        out = [env.reset()[0]]
        for k in range(8):
            out.append(env.step(np.full(env.action_space.shape, 0.1 * (k % 3), np.float32))[0])
        env.close()
        return out

    sock = tmp_path / "pmtg.sock"
    with pmtg_client.LocalServer(listen=f"unix:{sock}") as srv:
        assert srv.address == f"unix:{sock}" and sock.exists()
        np.testing.assert_array_equal(np.array(run(srv.address)), np.array(run(target)))
    assert not sock.exists(), "the server removes its socket when it stops"
