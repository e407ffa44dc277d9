"""The connection layer: one gRPC channel, every call with a deadline, RPC
errors turned into typed exceptions, arrays decoded with one np.frombuffer."""
from __future__ import annotations

import dataclasses
import os
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import grpc
import numpy as np

from . import errors
from ._proto.pmtg.v1 import env_pb2 as pb
from ._proto.pmtg.v1 import env_pb2_grpc as pb_grpc

PROTOCOL_VERSION = "1.4"
DEFAULT_TARGET = "127.0.0.1:50051"

_AUTORESET = {
    "next_step": pb.AUTORESET_MODE_NEXT_STEP,
    "same_step": pb.AUTORESET_MODE_SAME_STEP,
    "disabled": pb.AUTORESET_MODE_DISABLED,
}


def _config_value(key: str, value: Any) -> pb.ConfigValue:
    # bool before int: bool is an int subclass.
    if isinstance(value, (bool, np.bool_)):
        return pb.ConfigValue(flag=bool(value))
    if isinstance(value, (int, np.integer)):
        return pb.ConfigValue(integer=int(value))
    if isinstance(value, (float, np.floating)):
        return pb.ConfigValue(number=float(value))
    if isinstance(value, str):
        return pb.ConfigValue(text=value)
    raise TypeError(f"config.{key}: unsupported value {value!r} of type {type(value).__name__}; "
                    "use bool, int, float or str")


def _from_config_value(v: pb.ConfigValue) -> Any:
    kind = v.WhichOneof("kind")
    return getattr(v, kind) if kind else None


def _f32(data: bytes, rows: int, cols: int | None = None) -> np.ndarray:
    arr = np.frombuffer(data, dtype="<f4")
    if cols is None:
        if arr.size != rows:
            raise errors.ProtocolError(f"expected {rows} float32 values, got {arr.size}")
        return arr.astype(np.float32)
    if arr.size != rows * cols:
        raise errors.ProtocolError(f"expected float32 [{rows}, {cols}], got {arr.size} values")
    return arr.reshape(rows, cols).astype(np.float32)


def _flags(data: bytes, rows: int) -> np.ndarray:
    arr = np.frombuffer(data, dtype=np.uint8)
    if arr.size != rows:
        raise errors.ProtocolError(f"expected {rows} flags, got {arr.size}")
    return arr.astype(bool)


def check_seed(name: str, seed: Any) -> int:
    """A seed as the wire carries it (uint64), or InvalidArgumentError naming it."""
    if isinstance(seed, (bool, float)) or not isinstance(seed, (int, np.integer)):
        raise errors.InvalidArgumentError(f"{name}: {seed!r} is not an integer seed")
    if not 0 <= int(seed) < 2**64:
        raise errors.InvalidArgumentError(f"{name}: {seed} is outside [0, 2**64 - 1]")
    return int(seed)


def as_actions(actions: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """`actions` as contiguous little-endian float32 of exactly `shape` (no
    silent reshape), or InvalidArgumentError naming `name` and both shapes."""
    if actions is None:
        raise errors.InvalidArgumentError(f"{name}: None, expected float32 {shape}")
    try:
        a = np.asarray(actions, dtype="<f4")
    except (TypeError, ValueError) as e:
        raise errors.InvalidArgumentError(f"{name}: {actions!r} cannot be read as float32 {shape}: {e}") from None
    if a.shape != shape:
        raise errors.InvalidArgumentError(f"{name}: shape {a.shape}, expected {shape}")
    return np.ascontiguousarray(a)


@dataclasses.dataclass(frozen=True)
class TensorSpec:
    """Bounds and element names of a flat float32 vector."""

    name: str
    low: np.ndarray
    high: np.ndarray
    element_names: tuple[str, ...]

    @property
    def dim(self) -> int:
        return int(self.low.size)

    @classmethod
    def from_proto(cls, t: pb.TensorSpec) -> TensorSpec:
        return cls(t.name, np.array(t.low, dtype=np.float32), np.array(t.high, dtype=np.float32),
                   tuple(t.element_names))


@dataclasses.dataclass(frozen=True)
class EnvSpec:
    """The specs of one env copy."""

    observation: TensorSpec
    action: TensorSpec
    info_keys: tuple[str, ...]
    max_episode_steps: int
    control_dt: float

    @classmethod
    def from_proto(cls, s: pb.EnvSpec) -> EnvSpec:
        return cls(TensorSpec.from_proto(s.observation), TensorSpec.from_proto(s.action), tuple(s.info_keys),
                   int(s.max_episode_steps), float(s.control_dt))


@dataclasses.dataclass(frozen=True)
class ConfigKey:
    """One config key of an environment."""

    name: str
    description: str
    type: str
    default: Any
    min: float | None
    max: float | None
    choices: tuple[str, ...]
    #: The key may change between episodes (`Session.reset(configs=...)`,
    #: `env.reset(options={"config": ...})`); others are fixed per session.
    per_episode: bool = False


@dataclasses.dataclass(frozen=True)
class EnvInfo:
    """One hosted environment."""

    id: str
    description: str
    config_keys: tuple[ConfigKey, ...]
    default_spec: EnvSpec


@dataclasses.dataclass
class StepResult:
    """One batched step, arrays with a leading num_envs axis."""

    observations: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    infos: np.ndarray
    final_observations: np.ndarray | None
    final_infos: np.ndarray | None


class Session:
    """A server-side batch of env copies."""

    def __init__(self, conn: Connection, resp: pb.CreateSessionResponse):
        self._conn = conn
        self.id: str = resp.session_id
        self.spec = EnvSpec.from_proto(resp.spec)
        self.num_envs: int = int(resp.num_envs)
        self.seeds: tuple[int, ...] = tuple(resp.seeds)
        self.config: dict[str, Any] = {k: _from_config_value(v) for k, v in sorted(resp.config.items())}
        self.autoreset_mode = {v: k for k, v in _AUTORESET.items()}[resp.autoreset_mode]
        self.closed = False
        #: The per-episode overrides each copy runs under (empty: the session's config).
        self.episode_configs: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]

    def _check_open(self, call: str) -> None:
        if self.closed:
            raise errors.SessionClosedError(f"{call}: no open session {self.id}: this client closed it "
                                            "(close() was called); create a new one")

    def reset(self, seed: int | None = None, seeds: Sequence[int] | None = None,
              mask: Sequence[bool] | np.ndarray | None = None,
              configs: Sequence[Mapping[str, Any] | None] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Resets (all copies, or those in `mask`); returns observations [n, obs_dim] and infos [n, info_dim].

        `configs`, one entry per copy, sets per-episode keys (see
        `ConfigKey.per_episode`) for this episode and the ones after it,
        autoresets included: a dict replaces the copy's episode overrides
        (keys it does not name return to the session's values; `{}` restores
        the session's config), `None` keeps them. A key fixed per session, or
        a value out of bounds, is an InvalidArgumentError naming it.
        """
        self._check_open("reset")
        req = pb.ResetRequest(session_id=self.id)
        if seed is not None:
            req.seed = check_seed("seed", seed)
        if seeds is not None:
            if len(seeds) != self.num_envs:
                raise errors.InvalidArgumentError(f"seeds: {len(seeds)} seeds for {self.num_envs} env copies")
            req.seeds.extend(check_seed(f"seeds[{i}]", s) for i, s in enumerate(seeds))
        if mask is not None:
            m = np.asarray(mask, dtype=bool)
            if m.shape != (self.num_envs,):
                raise errors.InvalidArgumentError(f"mask: shape {m.shape}, expected ({self.num_envs},)")
            req.reset_mask = m.astype(np.uint8).tobytes()
        wanted = None
        if configs is not None:
            if isinstance(configs, Mapping) or len(configs) != self.num_envs:
                raise errors.InvalidArgumentError(
                    f"configs: expected a sequence of {self.num_envs} dicts (one per env copy; None keeps a copy's), "
                    f"got {configs!r}")
            wanted = []
            for i, c in enumerate(configs):
                if c is not None and not isinstance(c, Mapping):
                    raise errors.InvalidArgumentError(f"configs[{i}]: {c!r} is not a dict of config values")
                c = dict(self.episode_configs[i] if c is None else c)
                entry = req.episode_configs.add()
                for k, v in c.items():
                    entry.config[k].CopyFrom(_config_value(k, v))
                wanted.append(c)
        r = self._conn.call("Reset", req)
        if wanted is not None:
            reset = np.ones(self.num_envs, bool) if mask is None else np.asarray(mask, dtype=bool)
            for i in np.flatnonzero(reset):
                self.episode_configs[i] = wanted[i]
        n = self.num_envs
        return (_f32(r.observations, n, self.spec.observation.dim), _f32(r.infos, n, len(self.spec.info_keys)))

    def step(self, actions: np.ndarray) -> StepResult:
        """Steps every copy; `actions` is float32 [num_envs, action_dim]."""
        self._check_open("step")
        a = as_actions(actions, (self.num_envs, self.spec.action.dim), "actions")
        r = self._conn.call("Step", pb.StepRequest(session_id=self.id, actions=a.tobytes()))
        n, od, ik = self.num_envs, self.spec.observation.dim, len(self.spec.info_keys)
        return StepResult(
            observations=_f32(r.observations, n, od),
            rewards=_f32(r.rewards, n),
            terminated=_flags(r.terminated, n),
            truncated=_flags(r.truncated, n),
            infos=_f32(r.infos, n, ik),
            final_observations=_f32(r.final_observations, n, od) if r.final_observations else None,
            final_infos=_f32(r.final_infos, n, ik) if r.final_infos else None,
        )

    def snapshot(self, env_index: int = 0) -> tuple[bytes, str]:
        """Copy `env_index`'s full state as bytes, and its state hash (`SaveSnapshot`).
        `Connection.restore_snapshot(bytes)` makes a session that continues from it."""
        self._check_open("snapshot")
        if isinstance(env_index, bool) or not isinstance(env_index, (int, np.integer)) \
                or not 0 <= env_index < self.num_envs:
            raise errors.InvalidArgumentError(f"env_index: {env_index!r} is not a copy index in [0, {self.num_envs})")
        r = self._conn.call("SaveSnapshot", pb.SaveSnapshotRequest(session_id=self.id, env_index=int(env_index)))
        return r.snapshot, r.state_hash

    def render(self, width: int = 480, height: int = 360,
               env_indices: Sequence[int] | None = None) -> list[np.ndarray]:
        """Frames of the copies `env_indices` (every copy when None), drawn by the
        server (`Render`): one uint8 array [height, width, 3] (RGB) per copy.
        The server bounds each side to [16, 1920] pixels and a call to 4 Mi
        pixels; a size outside them is an InvalidArgumentError naming it.
        Never changes the session."""
        self._check_open("render")
        for name, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v < 2**32:
                raise errors.InvalidArgumentError(f"{name}: {v!r} is not a frame size in pixels (an int in [16, 1920])")
        req = pb.RenderRequest(session_id=self.id, width=int(width), height=int(height))
        if env_indices is not None:
            for i, e in enumerate(env_indices):
                if isinstance(e, bool) or not isinstance(e, (int, np.integer)) or not 0 <= e < self.num_envs:
                    raise errors.InvalidArgumentError(
                        f"env_indices[{i}]: {e!r} is not a copy index in [0, {self.num_envs})")
                req.env_indices.append(int(e))
        r = self._conn.call("Render", req)
        return [np.frombuffer(f.rgb, dtype=np.uint8).reshape(f.height, f.width, 3) for f in r.frames]

    def close(self) -> None:
        """Closes the session; a second close, or a server already gone, is not an error."""
        if self.closed:
            return
        self.closed = True
        try:
            self._conn.call("CloseSession", pb.CloseSessionRequest(session_id=self.id))
        except (errors.NotFoundError, errors.ServerUnavailableError):
            pass


_RESPONSES = {
    "GetServerInfo": pb.GetServerInfoResponse,
    "ListEnvs": pb.ListEnvsResponse,
    "DescribeEnv": pb.DescribeEnvResponse,
    "CreateSession": pb.CreateSessionResponse,
    "Reset": pb.ResetResponse,
    "Step": pb.StepResponse,
    "CloseSession": pb.CloseSessionResponse,
    "SaveSnapshot": pb.SaveSnapshotResponse,
    "RestoreSnapshot": pb.RestoreSnapshotResponse,
    "ListSuites": pb.ListSuitesResponse,
    "StartEvaluation": pb.StartEvaluationResponse,
    "EvaluationStep": pb.EvaluationStepResponse,
    "Render": pb.RenderResponse,
}


def _native_module():
    """The native transport, a separate package (`pip install ./client-py/native`,
    needs a Rust toolchain), or None when it is not installed."""
    try:
        import pmtg_client_native
    except ImportError:
        return None
    return pmtg_client_native


def _prefer_classic_grpc_client() -> None:
    """Sets GRPC_EXPERIMENTS=-event_engine_client unless the user set it.

    grpcio's EventEngine client path costs this client ~70 us of CPU per call
    more than the classic one (measured with client-py/bench/bench_client.py:
    about 3,300 vs 5,000 unary calls/s). grpc reads the flag when it
    initialises, at the process's first channel (not at `import grpc`), so it
    is set here, where the grpcio transport makes its channel; importing
    pmtg_client leaves the environment alone. A process that made a grpc
    channel before keeps the engine it started with.
    """
    os.environ.setdefault("GRPC_EXPERIMENTS", "-event_engine_client")


class _GrpcioTransport:
    """Unary calls through grpcio and the generated stubs."""

    name = "grpcio"

    def __init__(self, target: str, timeout: float, connect_timeout: float, token: str | None = None,
                 tls_ca_pem: bytes | None = None, tls_domain: str | None = None):
        self.target, self.timeout = target, timeout
        self._metadata = (("authorization", f"Bearer {token}"),) if token else None
        _prefer_classic_grpc_client()
        options = [("grpc.enable_http_proxy", 0), ("grpc.max_receive_message_length", 64 * 1024 * 1024)]
        if target.startswith("unix:"):
            # grpc-core sends the socket path as :authority, which the server's
            # HTTP/2 stack refuses as malformed (RST_STREAM PROTOCOL_ERROR).
            options.append(("grpc.default_authority", "localhost"))
        if tls_ca_pem is not None:
            if tls_domain:
                options.append(("grpc.ssl_target_name_override", tls_domain))
            creds = grpc.ssl_channel_credentials(root_certificates=tls_ca_pem)
            self._channel = grpc.secure_channel(target, creds, options=options)
        else:
            self._channel = grpc.insecure_channel(target, options=options)
        try:
            grpc.channel_ready_future(self._channel).result(timeout=connect_timeout)
        except grpc.FutureTimeoutError:
            self._channel.close()
            raise errors.ServerUnavailableError(
                f"no pmtg server answered at {target} within {connect_timeout} s "
                "(start one with `pmtg-server --listen ADDR`)") from None
        self._stub = pb_grpc.EnvServiceStub(self._channel)

    def call(self, method: str, request: Any) -> Any:
        try:
            return getattr(self._stub, method)(request, timeout=self.timeout, metadata=self._metadata)
        except grpc.RpcError as e:
            raise errors.from_rpc_error(e, self.target) from None

    def close(self) -> None:
        self._channel.close()


class _NativeTransport:
    """The same messages through the Rust extension `pmtg_client_native`:
    session calls on one bidirectional stream (sessions close with it)."""

    name = "native"

    def __init__(self, target: str, timeout: float, connect_timeout: float, module: Any, token: str | None = None,
                 tls_ca_pem: bytes | None = None, tls_domain: str | None = None):
        self.target, self.timeout = target, timeout
        self._error = module.NativeRpcError
        try:
            self._channel = module.Channel(target, connect_timeout, token, tls_ca_pem, tls_domain)
        except module.NativeRpcError as e:
            raise errors.ServerUnavailableError(
                f"no pmtg server answered at {target} within {connect_timeout} s "
                f"(start one with `pmtg-server --listen ADDR`): {e.args[1]}") from None

    def call(self, method: str, request: Any) -> Any:
        try:
            data = self._channel.call(method, request.SerializeToString(), self.timeout)
        except self._error as e:
            code, message = e.args
            raise errors.from_status(_STATUS_BY_NUMBER.get(code, grpc.StatusCode.UNKNOWN), message, self.target) from None
        return _RESPONSES[method].FromString(data)

    def close(self) -> None:
        self._channel.close()


_STATUS_BY_NUMBER = {c.value[0]: c for c in grpc.StatusCode}


class Connection:
    """A channel to one pmtg server.

    Every call has a deadline (`timeout` seconds); a server that cannot be
    reached raises ServerUnavailableError within `connect_timeout` seconds.

    `transport`: "native" (the Rust extension: session calls on one stream,
    several times faster per step), "grpcio" (pure Python, unary calls), or
    "auto" (native when the extension is built, else grpcio). The default is
    $PMTG_TRANSPORT, else "auto". With "native", sessions are bound to the
    connection's stream and close when it does.

    `token`: the bearer token of a server started with authentication
    (default $PMTG_AUTH_TOKEN); a missing or wrong one raises
    UnauthenticatedError. `tls_ca`: connect with TLS, trusting this PEM
    certificate (a path, or the PEM bytes; default $PMTG_TLS_CA);
    `tls_domain`: the name to check the server certificate against (default:
    the target's host).
    """

    def __init__(self, target: str = DEFAULT_TARGET, timeout: float = 30.0, connect_timeout: float = 10.0,
                 transport: str | None = None, token: str | None = None, tls_ca: str | bytes | None = None,
                 tls_domain: str | None = None):
        self.target = target
        self.timeout = timeout
        token = token if token is not None else os.environ.get("PMTG_AUTH_TOKEN") or None
        tls_ca = tls_ca if tls_ca is not None else os.environ.get("PMTG_TLS_CA") or None
        tls_ca_pem = tls_ca if isinstance(tls_ca, bytes) or tls_ca is None else pathlib.Path(tls_ca).read_bytes()
        choice = transport or os.environ.get("PMTG_TRANSPORT", "auto")
        if choice not in ("auto", "native", "grpcio"):
            raise ValueError(f"transport: {choice!r} is not 'auto', 'native' or 'grpcio'")
        native = _native_module() if choice != "grpcio" else None
        if choice == "native" and native is None:
            raise ImportError("transport='native' needs the native transport package pmtg_client_native "
                              "(`pip install ./client-py/native` from the repository; it needs a Rust toolchain)")
        self._transport: _GrpcioTransport | _NativeTransport = (
            _NativeTransport(target, timeout, connect_timeout, native, token, tls_ca_pem, tls_domain)
            if native is not None else _GrpcioTransport(target, timeout, connect_timeout, token, tls_ca_pem, tls_domain))
        self.server_info = self.call("GetServerInfo", pb.GetServerInfoRequest())
        if self.server_info.protocol_version.split(".")[0] != PROTOCOL_VERSION.split(".")[0]:
            self.close()
            raise errors.ProtocolError(f"server at {target} speaks protocol {self.server_info.protocol_version}, "
                                       f"this client speaks {PROTOCOL_VERSION}")

    @property
    def transport(self) -> str:
        """The transport in use: "native" or "grpcio"."""
        return self._transport.name

    def call(self, method: str, request: Any) -> Any:
        """Calls one RPC with the deadline, mapping errors to typed exceptions."""
        return self._transport.call(method, request)

    def list_envs(self) -> list[EnvInfo]:
        """Every environment the server hosts."""
        resp = self.call("ListEnvs", pb.ListEnvsRequest())
        out = []
        for e in resp.envs:
            keys = tuple(
                ConfigKey(k.name, k.description, pb.ConfigType.Name(k.type).removeprefix("CONFIG_TYPE_").lower(),
                          _from_config_value(k.default_value), k.min if k.HasField("min") else None,
                          k.max if k.HasField("max") else None, tuple(k.choices), bool(k.per_episode))
                for k in e.config_keys)
            out.append(EnvInfo(e.id, e.description, keys, EnvSpec.from_proto(e.default_spec)))
        return out

    def describe(self, env_id: str, **config: Any) -> tuple[EnvSpec, dict[str, Any]]:
        """The specs and full config of `env_id` under `config`."""
        req = pb.DescribeEnvRequest(env_id=env_id)
        for k, v in config.items():
            req.config[k].CopyFrom(_config_value(k, v))
        r = self.call("DescribeEnv", req)
        return EnvSpec.from_proto(r.spec), {k: _from_config_value(v) for k, v in sorted(r.config.items())}

    def create_session(self, env_id: str, num_envs: int = 1, seed: int | None = None,
                       seeds: Sequence[int] | None = None, autoreset: str = "next_step",
                       config: Mapping[str, Any] | None = None) -> Session:
        """Creates a session of `num_envs` copies."""
        if autoreset not in _AUTORESET:
            raise ValueError(f"autoreset: {autoreset!r} is not one of {sorted(_AUTORESET)}")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise errors.InvalidArgumentError(f"num_envs: {num_envs!r}; a session needs at least 1 env copy")
        req = pb.CreateSessionRequest(env_id=env_id, num_envs=int(num_envs), autoreset_mode=_AUTORESET[autoreset],
                                      client_protocol_version=PROTOCOL_VERSION)
        if seed is not None:
            req.seed = check_seed("seed", seed)
        if seeds is not None:
            req.seeds.extend(check_seed(f"seeds[{i}]", s) for i, s in enumerate(seeds))
        for k, v in (config or {}).items():
            req.config[k].CopyFrom(_config_value(k, v))
        return Session(self, self.call("CreateSession", req))

    def restore_snapshot(self, snapshot: bytes) -> tuple[Session, np.ndarray, np.ndarray, str]:
        """A one-copy session in the state of `snapshot` (from `Session.snapshot`),
        its current observation [1, obs_dim] and info [1, info_dim], and the
        state hash. Bad bytes raise InvalidArgumentError saying what is wrong."""
        if not isinstance(snapshot, (bytes, bytearray, memoryview)):
            raise errors.InvalidArgumentError(f"snapshot: expected bytes, got {type(snapshot).__name__}")
        r = self.call("RestoreSnapshot", pb.RestoreSnapshotRequest(
            snapshot=bytes(snapshot), client_protocol_version=PROTOCOL_VERSION))
        s = Session(self, r.session)
        dims = s.spec.observation.dim, len(s.spec.info_keys)
        return s, _f32(r.observations, 1, dims[0]), _f32(r.infos, 1, dims[1]), r.state_hash

    def list_suites(self) -> list[Any]:
        """The evaluation suites the server runs (`pmtg_client.evaluation.SuiteInfo`)."""
        from .evaluation import SuiteInfo

        return [SuiteInfo.from_proto(s) for s in self.call("ListSuites", pb.ListSuitesRequest()).suites]

    def start_evaluation(self, suite: str, client: str = "pmtg_client") -> Any:
        """Starts a run of evaluation suite `suite` (`pmtg_client.evaluation.Evaluation`).
        With the native transport it runs on this connection's stream, one at a time."""
        from .evaluation import Evaluation

        r = self.call("StartEvaluation", pb.StartEvaluationRequest(
            suite=suite, client=client, client_protocol_version=PROTOCOL_VERSION))
        return Evaluation(self, r)

    def close(self) -> None:
        """Closes the channel (idempotent)."""
        self._transport.close()

    def __enter__(self) -> Connection:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
