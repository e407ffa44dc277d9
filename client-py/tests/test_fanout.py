"""One vector env over several servers (pmtg_client.fanout): the copies are
the ones a single server would run, seeds included; a lost server is a
typed error naming it and its copies."""

from __future__ import annotations

import numpy as np
import pytest

import pmtg_client
from pmtg_client import LocalServer, errors
from pmtg_client.fanout import blocks, parse_dns, resolve_targets


@pytest.fixture(scope="module")
def three():
    servers = [LocalServer() for _ in range(3)]
    yield servers
    for s in servers:
        s.stop()


def test_blocks_and_names():
    assert blocks(5, 3) == [(0, 2), (2, 4), (4, 5)]
    assert blocks(3, 3) == [(0, 1), (1, 2), (2, 3)]
    assert parse_dns("dns:///pmtg.ns.svc.cluster.local:50051") == ("pmtg.ns.svc.cluster.local", 50051)
    assert parse_dns("dns:pmtg:7") == ("pmtg", 7)
    assert parse_dns("127.0.0.1:50051") is None
    with pytest.raises(errors.InvalidArgumentError, match="DNS server"):
        parse_dns("dns://8.8.8.8/pmtg:50051")
    with pytest.raises(errors.InvalidArgumentError, match="port"):
        parse_dns("dns:///pmtg")
    assert ("127.0.0.1:9", "localhost") in resolve_targets("dns:///localhost:9")
    assert resolve_targets(["a:1", "b:2", "a:1"]) == [("a:1", None), ("b:2", None)]
    with pytest.raises(errors.InvalidArgumentError, match="empty"):
        resolve_targets([])


@pytest.mark.parametrize("env_id", ["figure-eight", "minitaur"])
def test_spread_copies_step_as_one_server_would(three, env_id):
    n, steps = 5, 120 if env_id == "minitaur" else 700   # the figure-eight crosses an episode end
    one = pmtg_client.make_vec(env_id, n, target=three[0].address, seed=11)
    spread = pmtg_client.make_vec(env_id, n, target=[s.address for s in three], seed=11)
    assert spread.observation_space == one.observation_space and spread.action_space == one.action_space
    o1, i1 = one.reset()
    o2, i2 = spread.reset()
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(steps):
        a = rng.uniform(-1, 1, one.action_space.shape).astype(np.float32)
        r1, r2 = one.step(a), spread.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y, err_msg=f"step {t}")
        assert r1[4].keys() == r2[4].keys()
        ends += int(np.sum(r1[2] | r1[3]))
    if env_id == "figure-eight":
        assert ends >= n, "the run must cross autoresets"
    # Explicit per-copy seeds and a second reset land on the same copies.
    o1, _ = one.reset(seed=[3, 4, 5, 6, 7])
    o2, _ = spread.reset(seed=[3, 4, 5, 6, 7])
    np.testing.assert_array_equal(o1, o2)
    one.close()
    spread.close()


def test_a_lost_server_is_a_typed_error_naming_it():
    servers = [LocalServer() for _ in range(2)]
    try:
        venv = pmtg_client.make_vec("figure-eight", 4, target=[s.address for s in servers], seed=0)
        venv.reset()
        zero = np.zeros(venv.action_space.shape, np.float32)
        venv.step(zero)
        servers[1].proc.kill()
        servers[1].proc.wait()
        with pytest.raises(errors.ReplicaLostError) as e:
            for _ in range(5):
                venv.step(zero)
        assert e.value.target == servers[1].address and e.value.env_indices == [2, 3]
        assert servers[1].address in str(e.value) and "copies 2..3" in str(e.value)
        assert isinstance(e.value, errors.ServerUnavailableError)
        with pytest.raises(errors.ReplicaLostError):   # and again: the state is gone
            venv.step(zero)
        venv.close()
        with pytest.raises(errors.SessionClosedError):
            venv.step(zero)
    finally:
        for s in servers:
            s.stop()


def test_a_dns_name_with_one_address_is_a_plain_env(three):
    port = three[0].address.rsplit(":", 1)[1]
    env = pmtg_client.make_vec("figure-eight", 2, target=f"dns:///127.0.0.1:{port}", seed=1)
    obs, _ = env.reset()
    assert obs.shape == (2, 4)
    env.close()
