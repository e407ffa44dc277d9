//! The one domain error type. The server maps each variant to a gRPC status
//! in one exhaustive `From<EnvError> for tonic::Status`.

use thiserror::Error;

/// Everything that can go wrong in a domain call. Every message names the
/// field, the offending value and the bound it broke.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EnvError {
    /// The env id is not hosted.
    #[error("env_id: unknown environment {id:?}; known ids: {known:?}")]
    UnknownEnv { id: String, known: Vec<String> },

    /// A config key the environment does not have.
    #[error("config: unknown key {key:?} for env {env:?}; known keys: {known:?}")]
    UnknownConfigKey { env: String, key: String, known: Vec<String> },

    /// A config value of the wrong type.
    #[error("config.{key}: expected {expected}, got {got}")]
    ConfigType { key: String, expected: &'static str, got: String },

    /// A numeric config value outside its bounds.
    #[error("config.{key}: value {value} is outside the allowed range [{min}, {max}]")]
    ConfigRange { key: String, value: f64, min: f64, max: f64 },

    /// A choice config value that is not one of the choices.
    #[error("config.{key}: {value:?} is not one of {choices:?}")]
    ConfigChoice { key: String, value: String, choices: Vec<String> },

    /// A config that is invalid as a whole (a constraint across keys).
    #[error("config.{key}: {reason}")]
    ConfigInvalid { key: String, reason: String },

    /// A request field with an invalid value (a size, a count, a mask).
    #[error("{field}: {reason}")]
    InvalidArgument { field: String, reason: String },

    /// The action buffer does not have the session's shape.
    #[error("actions: expected float32 [{num_envs}, {action_dim}] = {expected_bytes} bytes, got {got_bytes} bytes")]
    ActionShape { num_envs: usize, action_dim: usize, expected_bytes: usize, got_bytes: usize },

    /// An action element that is NaN or infinite.
    #[error("actions[{env}][{index}] ({name}): value {value} is not finite")]
    NonFiniteAction { env: usize, index: usize, name: String, value: f32 },

    /// An action element outside the spec's bounds.
    #[error("actions[{env}][{index}] ({name}): value {value} is outside the bounds [{low}, {high}]")]
    ActionOutOfBounds { env: usize, index: usize, name: String, value: f32, low: f32, high: f32 },

    /// Step before the first reset.
    #[error("session {session}: step called before reset; call Reset first")]
    NotReset { session: String },

    /// With autoreset DISABLED, a step on a copy whose episode has ended.
    #[error(
        "session {session}: env {env} has ended its episode and autoreset is DISABLED; reset it (reset_mask) before stepping"
    )]
    EpisodeEnded { session: String, env: usize },

    /// Client and server protocol majors differ.
    #[error(
        "client_protocol_version: {client:?} is not compatible with server protocol {server:?} (major versions differ)"
    )]
    ProtocolMismatch { client: String, server: String },

    /// The session id is unknown or the session was closed.
    #[error("session_id: no open session {id:?} (unknown, closed or reaped after idling)")]
    SessionNotFound { id: String },

    /// The server's session limit is reached.
    #[error("sessions: the server holds {open} open sessions, the limit is max_sessions = {limit}")]
    TooManySessions { open: usize, limit: usize },

    /// A batch larger than the server allows.
    #[error("num_envs: {requested} exceeds max_envs_per_session = {limit}")]
    TooManyEnvs { requested: usize, limit: usize },

    /// The server is shutting down and takes no new work.
    /// A call ran past the server's call timeout; it may still have been applied.
    #[error(
        "session {session}: the call ran longer than the server's call timeout of {limit_seconds} s and may still have been applied; reset the session before stepping it again"
    )]
    CallTimeout { session: String, limit_seconds: f64 },

    /// An earlier call on this session was cut off (deadline or cancellation)
    /// after it had started: its effect is unknown.
    #[error(
        "session {session}: an earlier call was cut off by its deadline or cancelled while running, so the state is unknown; reset all envs (a Reset without reset_mask) first"
    )]
    StateUnknown { session: String },

    #[error("server is shutting down")]
    ShuttingDown,

    /// A bug: an env step panicked or an invariant broke. The session is closed.
    #[error("internal error in session {session}: {message}")]
    Internal { session: String, message: String },
}
