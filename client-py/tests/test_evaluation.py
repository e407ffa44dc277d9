"""Evaluation suites through the Python client (issue 16)."""
from __future__ import annotations

import json

import numpy as np
import pytest

import pmtg_client
from pmtg_client import (Connection, FailedPreconditionError, InvalidArgumentError, LocalServer, NotFoundError,
                         evaluate, verify_report)

SUITE = "figure-eight-pmtg-v1"


def fixed(obs: np.ndarray) -> np.ndarray:
    return np.array([np.clip(obs[0] * 0.5, -1, 1), np.clip(-obs[1] * 0.5, -1, 1), 0.6, 0.4], dtype=np.float32)


def test_list_suites_names_the_issue_16_set(target):
    with Connection(target) as c:
        suites = {s.id: s for s in c.list_suites()}
    for want in ["figure-eight-pmtg-v1", "figure-eight-reactive-v1", "figure-eight-reactive-time-v1",
                 "minitaur-walk-v1", "minitaur-fast-v1", "minitaur-bound-v1"]:
        assert want in suites
    walk = suites["minitaur-walk-v1"]
    assert walk.env_id == "minitaur" and walk.episodes == 5 and walk.speed_error_bar == pytest.approx(0.08)
    assert "mean_speed_error" in walk.metrics and walk.config["v_max"] == pytest.approx(0.4)


def test_same_actions_same_results_and_the_report_verifies(target, tmp_path):
    ended = []
    a = evaluate(fixed, SUITE, target=target, progress=ended.append)
    b = evaluate(fixed, SUITE, target=target, client="second run")
    assert [e.index for e in ended] == list(range(10))
    assert all(e.steps == 500 and e.mean_target_distance > 0 for e in ended)
    assert a.results_digest == b.results_digest
    assert a.episodes == b.episodes and a.summary == b.summary
    assert a.data["client"].startswith("pmtg_client (Python") and b.data["client"] == "second run"
    assert a.verify() and b.verify()
    assert a.summary["episodes"] == 10 and a.suite["id"] == SUITE
    assert [e["seed"] for e in a.episodes] == [e.seed for e in ended]
    # The saved file is the server's bytes: it still verifies; an edit does not.
    p = a.save(tmp_path / "r.json")
    assert verify_report(p.read_text())
    edited = p.read_text().replace('"steps":500', '"steps":499', 1)
    assert not verify_report(edited)
    # Pretty-printed JSON has no compact digest member: refused, not "valid".
    with pytest.raises(ValueError, match="digest"):
        verify_report(json.dumps(json.loads(p.read_text()), indent=1))
    zero = evaluate(lambda o: np.zeros(4, np.float32), SUITE, target=target)
    assert zero.results_digest != a.results_digest


def test_python_and_rust_in_process_agree(target, tmp_path):
    """The server's report equals the in-process one of the same suite code
    (pmtg-ars eval --suite without --target) where the policy is the zero one."""
    import shutil
    import subprocess
    ars = shutil.which("pmtg-ars") or next(
        (str(p) for p in [__import__("pathlib").Path(__file__).resolve().parents[2] / "target" / d / "pmtg-ars"
                          for d in ("release", "debug")] if p.exists()), None)
    if ars is None:
        pytest.skip("pmtg-ars is not built")
    out = tmp_path / "ars.json"
    subprocess.run([ars, "eval", "--suite", "figure-eight-reactive-v1", "--policy", "zero", "--report", str(out)],
                   check=True, capture_output=True)
    py = evaluate(lambda o: np.zeros(2, np.float32), "figure-eight-reactive-v1", target=target)
    assert json.loads(out.read_text())["results_digest"] == py.results_digest


def test_bad_input_is_refused_precisely_and_harms_nothing(target):
    with Connection(target) as c:
        other = c.create_session("figure-eight", num_envs=2, seed=3)
        first = other.reset(seed=3)
        with pytest.raises(NotFoundError, match="minitaur-walk-v1"):
            c.start_evaluation("minitaur-walk-v7")
        ev = c.start_evaluation("figure-eight-reactive-v1", client="bad input test")
        with pytest.raises(InvalidArgumentError, match="outside the bounds"):
            ev.step([3.0, 0.0])
        with pytest.raises(InvalidArgumentError, match="takes 2"):
            ev.step([0.0, 0.0, 0.0])
        while True:
            s = ev.step([0.0, 0.0])
            if s.finished:
                break
        assert s.report is not None and s.report.verify() and s.observation is None
        with pytest.raises(FailedPreconditionError, match="finished all 10 episodes"):
            ev.step([0.0, 0.0])
        again = c.create_session("figure-eight", num_envs=2, seed=3)
        np.testing.assert_array_equal(again.reset(seed=3)[0], first[0])
        other.step(np.zeros((2, 4), np.float32))


def test_a_keyed_server_signs_with_hmac(tmp_path):
    key = b"a report key of at least sixteen bytes"
    (tmp_path / "k").write_bytes(key)
    with LocalServer(args=["--report-key-file", str(tmp_path / "k")]) as s:
        r = evaluate(lambda o: np.zeros(2, np.float32), "figure-eight-reactive-v1", target=s.address)
    assert r.digest.startswith("hmac-sha256:")
    assert r.verify(key) and not r.verify(b"another key, sixteen bytes+")
    with pytest.raises(ValueError, match="report key"):
        r.verify()


def test_a_short_report_key_is_refused_at_start(tmp_path):
    import subprocess
    (tmp_path / "k").write_bytes(b"short")
    r = subprocess.run([pmtg_client.find_server_binary(), "--listen", "127.0.0.1:0", "--report-key-file",
                        str(tmp_path / "k")], capture_output=True, text=True, timeout=30)
    assert r.returncode != 0
    assert "--report-key-file" in r.stderr and "at least 16" in r.stderr, r.stderr


class _Model:
    """Stands in for an SB3 model (predict), without torch."""

    def __init__(self, action):
        self.action, self.calls = np.asarray(action, np.float32), 0

    def predict(self, obs, deterministic=True):
        self.calls += 1
        return self.action, None


def test_evaluate_model_clips_or_maps_the_actions(target):
    m = _Model([5.0, -5.0])
    r = pmtg_client.evaluate_model(m, "figure-eight-reactive-v1", target=target)
    clipped = evaluate(lambda o: np.array([1.0, -1.0], np.float32), "figure-eight-reactive-v1", target=target)
    assert m.calls == 5000 and r.results_digest == clipped.results_digest
    half = pmtg_client.evaluate_model(_Model([0.0, 0.0]), "figure-eight-reactive-v1", target=target,
                                      normalize_actions=True)
    zero = evaluate(lambda o: np.zeros(2, np.float32), "figure-eight-reactive-v1", target=target)
    assert half.results_digest == zero.results_digest
    with pytest.raises(NotFoundError, match="figure-eight-pmtg-v1"):
        pmtg_client.evaluate_model(m, "nope-v1", target=target)


def test_exports():
    assert pmtg_client.evaluate is evaluate
