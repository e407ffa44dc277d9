"""Evaluation suites run by the server (issue 16; docs/evaluation.md).

    import pmtg_client
    report = pmtg_client.evaluate(lambda obs: policy(obs), "minitaur-walk-v1", target="127.0.0.1:50051")
    report.summary["mean_speed_error"], report.results_digest, report.verify()
    report.save("walk.report.json")        # the server's exact bytes, so the digest still verifies

The server holds each suite's config and seeds; the client only turns
observations into actions. The report's `results_digest` covers the suite,
the per-episode metrics and the summary (equal actions give equal digests in
every language); its `digest`, the last member, covers the whole text
(SHA-256, or HMAC-SHA-256 under the server's `--report-key-file`).
"""
from __future__ import annotations

import dataclasses
import hashlib
import hmac
import json
import pathlib
from collections.abc import Callable
from typing import Any

import numpy as np

from . import errors
from ._proto.pmtg.v1 import env_pb2 as pb

_DIGEST_MEMBER = ',"digest":"'


@dataclasses.dataclass(frozen=True)
class SuiteInfo:
    """One suite the server runs (its seeds stay on the server)."""

    id: str
    name: str
    version: int
    description: str
    env_id: str
    config: dict[str, Any]
    episodes: int
    metrics: tuple[str, ...]
    speed_error_bar: float | None

    @classmethod
    def from_proto(cls, s: pb.SuiteInfo) -> SuiteInfo:
        from .connection import _from_config_value

        return cls(s.id, s.name, int(s.version), s.description, s.env_id,
                   {k: _from_config_value(v) for k, v in sorted(s.config.items())}, int(s.episodes),
                   tuple(s.metrics), s.speed_error_bar if s.HasField("speed_error_bar") else None)


@dataclasses.dataclass(frozen=True)
class EpisodeMetrics:
    """One finished episode of an evaluation."""

    index: int
    seed: int
    episode_return: float
    steps: int
    fell: bool
    mean_speed_error: float | None
    distance: float | None
    mean_target_distance: float | None
    success: bool | None

    @classmethod
    def from_proto(cls, m: pb.EpisodeMetrics) -> EpisodeMetrics:
        opt = lambda f: getattr(m, f) if m.HasField(f) else None  # noqa: E731
        return cls(int(m.index), int(m.seed), float(m.episode_return), int(m.steps), bool(m.fell),
                   opt("mean_speed_error"), opt("distance"), opt("mean_target_distance"), opt("success"))


def verify_report(text: str | bytes, key: bytes | None = None) -> bool:
    """True if the report's `digest` matches its text (exactly as the server
    wrote it). An HMAC digest needs the server's report key (ValueError without)."""
    if isinstance(text, bytes):
        text = text.decode()
    text = text.rstrip()
    at = text.rfind(_DIGEST_MEMBER)
    if at < 0 or not text.endswith('"}'):
        raise ValueError("no \"digest\" member at the end of the report")
    digest = text[at + len(_DIGEST_MEMBER):-2]
    body = (text[:at] + "}").encode()
    if digest.startswith("hmac-sha256:"):
        if key is None:
            raise ValueError("the digest is an HMAC: verifying it needs the server's report key")
        want = "hmac-sha256:" + hmac.new(key, body, hashlib.sha256).hexdigest()
    elif digest.startswith("sha256:"):
        want = "sha256:" + hashlib.sha256(body).hexdigest()
    else:
        raise ValueError(f"digest {digest!r}: not sha256:HEX or hmac-sha256:HEX")
    return hmac.compare_digest(want, digest)


class EvaluationReport:
    """A finished evaluation's report: `text` exactly as the server wrote it,
    and its parsed parts."""

    def __init__(self, text: str):
        self.text = text
        self.data: dict[str, Any] = json.loads(text)

    @property
    def suite(self) -> dict[str, Any]:
        return self.data["suite"]

    @property
    def episodes(self) -> list[dict[str, Any]]:
        return self.data["episodes"]

    @property
    def summary(self) -> dict[str, Any]:
        return self.data["summary"]

    @property
    def results_digest(self) -> str:
        return self.data["results_digest"]

    @property
    def digest(self) -> str:
        return self.data["digest"]

    def verify(self, key: bytes | None = None) -> bool:
        """`verify_report` on this report's text."""
        return verify_report(self.text, key)

    def save(self, path: str | pathlib.Path) -> pathlib.Path:
        """Writes the text unchanged (re-serialised JSON would not verify)."""
        p = pathlib.Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(self.text)
        return p

    def __repr__(self) -> str:
        return f"EvaluationReport(suite={self.suite['id']!r}, summary={self.summary!r})"


@dataclasses.dataclass
class EvaluationStep:
    """One step of an evaluation."""

    observation: np.ndarray | None
    reward: float
    episode_index: int
    ended: EpisodeMetrics | None
    finished: bool
    report: EvaluationReport | None


class Evaluation:
    """A running suite on the server: `observation` to act on, `step(action)`."""

    def __init__(self, conn: Any, resp: pb.StartEvaluationResponse):
        from .connection import EnvSpec

        self._conn = conn
        self.id: str = resp.evaluation_id
        self.suite = SuiteInfo.from_proto(resp.suite)
        self.spec = EnvSpec.from_proto(resp.spec)
        self.observation: np.ndarray | None = np.frombuffer(resp.observation, dtype="<f4").copy()
        self.report: EvaluationReport | None = None

    def step(self, action: Any) -> EvaluationStep:
        """Sends one action (float32 [action_dim], within the spec's bounds)."""
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        if a.size != self.spec.action.dim:
            raise errors.InvalidArgumentError(
                f"action: {a.size} values, the suite's env takes {self.spec.action.dim} ({self.spec.action.element_names})")
        r = self._conn.call("EvaluationStep", pb.EvaluationStepRequest(
            evaluation_id=self.id, action=a.astype("<f4").tobytes()))
        obs = np.frombuffer(r.observation, dtype="<f4").copy() if r.observation else None
        report = EvaluationReport(r.report_json) if r.finished else None
        self.observation, self.report = obs, report
        ended = EpisodeMetrics.from_proto(r.ended) if r.HasField("ended") else None
        return EvaluationStep(obs, float(r.reward), int(r.episode_index), ended, bool(r.finished), report)


def example_policy(name: str, spec: Any) -> Callable[[np.ndarray], np.ndarray]:
    """The example policies every example client (clients/typescript,
    clients/cpp) implements the same way, so that a suite gives the same
    `results_digest` in every language: `zero`, the middle of the action
    bounds; `fixed`, that plus a quarter of the half-range times observation
    element `i mod obs_dim`, clipped; in double precision, rounded to float32 once."""
    if name not in ("zero", "fixed"):
        raise ValueError(f"policy {name!r}: not 'zero' or 'fixed'")
    low = [float(x) for x in np.asarray(spec.action.low, np.float32)]
    high = [float(x) for x in np.asarray(spec.action.high, np.float32)]

    def act(obs: np.ndarray) -> np.ndarray:
        out = np.empty(len(low), np.float32)
        for i, (lo, hi) in enumerate(zip(low, high)):
            mid, half = (lo + hi) / 2, (hi - lo) / 2
            v = mid if name == "zero" else mid + 0.25 * half * float(obs[i % len(obs)])
            out[i] = np.float32(min(max(v, lo), hi))
        return out

    return act


def evaluate(policy: Callable[[np.ndarray], Any], suite: str, target: str | None = None, *,
             client: str | None = None, progress: Callable[[EpisodeMetrics], None] | None = None,
             connection: Any = None, **connection_kwargs: Any) -> EvaluationReport:
    """Runs evaluation suite `suite` on the server with `policy(observation) -> action`
    and returns its report. `progress(episode)` is called as each episode ends.
    Give `target` (and Connection options such as `token=`) or an open `connection`."""
    from .connection import DEFAULT_TARGET, Connection

    own = connection is None
    conn = Connection(target or DEFAULT_TARGET, **connection_kwargs) if own else connection
    try:
        ev = conn.start_evaluation(suite, client or f"pmtg_client (Python, {conn.transport} transport)")
        while True:
            assert ev.observation is not None
            s = ev.step(policy(ev.observation))
            if s.ended is not None and progress is not None:
                progress(s.ended)
            if s.finished:
                assert s.report is not None
                return s.report
    finally:
        if own:
            conn.close()


def evaluate_model(model: Any, suite: str, target: str | None = None, *, deterministic: bool = True,
                   normalize_actions: bool = False, client: str | None = None, **kwargs: Any) -> EvaluationReport:
    """`evaluate` with a Stable-Baselines3 model (anything with `predict(obs,
    deterministic=...)`): its action, clipped into the suite's bounds, is sent
    as is (`normalize_actions=False`, as the PPO runs in `training/` act), or
    mapped from [-1, 1] onto the bounds (`normalize_actions=True`, the
    Gymnasium env's default). No torch is imported here."""
    state: dict[str, Any] = {}

    def act(obs: np.ndarray) -> np.ndarray:
        if "low" not in state:
            raise RuntimeError("evaluate_model: the suite's bounds are not known yet")
        a, _ = model.predict(obs, deterministic=deterministic)
        a = np.asarray(a, dtype=np.float64).reshape(-1)
        low, high = state["low"], state["high"]
        if normalize_actions:
            a = low + (np.clip(a, -1.0, 1.0) + 1.0) * 0.5 * (high - low)
        return np.clip(a, low, high).astype(np.float32)

    from .connection import DEFAULT_TARGET, Connection

    conn = kwargs.pop("connection", None)
    own = conn is None
    conn = Connection(target or DEFAULT_TARGET, **kwargs) if own else conn
    try:
        info = {s.id: s for s in conn.list_suites()}
        if suite not in info:
            raise errors.NotFoundError(f"suite: unknown evaluation suite {suite!r}; the server runs {sorted(info)}")
        spec, _ = conn.describe(info[suite].env_id, **info[suite].config)
        state["low"], state["high"] = spec.action.low.astype(np.float64), spec.action.high.astype(np.float64)
        name = client or f"pmtg_client evaluate_model ({type(model).__name__}, deterministic={deterministic})"
        return evaluate(act, suite, client=name, connection=conn)
    finally:
        if own:
            conn.close()
