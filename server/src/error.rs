//! The server's error type: the domain's [`EnvError`] plus what only a
//! server can get wrong (the session registry, the protocol handshake,
//! timeouts, shutdown), and the one exhaustive mapping to gRPC statuses (the domain part is
//! `pmtg_proto::status::code_of`, shared with the fuzz target).
//! Handlers return `Result<_, ServerError>` and use `?`.

use pmtg_core::EnvError;
use thiserror::Error;
use tonic::{Code, Status};

/// Everything a call can be refused for. Every message names the field, the
/// offending value and the bound it broke.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ServerError {
    /// A domain error (config, spec, action, session state).
    #[error(transparent)]
    Env(#[from] EnvError),

    /// Client and server protocol majors differ.
    #[error(
        "client_protocol_version: {client:?} is not compatible with server protocol {server:?} (major versions differ)"
    )]
    ProtocolMismatch { client: String, server: String },

    /// The session id is unknown or the session was closed.
    #[error("session_id: no open session {id:?} (unknown, closed or reaped after idling)")]
    SessionNotFound { id: String },

    /// The evaluation id is unknown or the evaluation was dropped.
    #[error("evaluation_id: no evaluation {id:?} (unknown, dropped with its stream, or reaped after idling)")]
    EvaluationNotFound { id: String },

    /// The server's session limit is reached.
    #[error("sessions: the server holds {open} open sessions, the limit is max_sessions = {limit}")]
    TooManySessions { open: usize, limit: usize },

    /// A batch larger than the server allows.
    #[error("num_envs: {requested} exceeds max_envs_per_session = {limit}")]
    TooManyEnvs { requested: usize, limit: usize },

    /// A RunEpisodes call with more seeds than the server runs in one call.
    #[error(
        "seeds: {requested} episodes exceed the server's max_rollouts_per_call = {limit}; split them over several calls"
    )]
    TooManyRollouts { requested: usize, limit: usize },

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

    /// The server is shutting down and takes no new work.
    #[error("server is shutting down")]
    ShuttingDown,

    /// A bug: work off the runtime that panicked outside any session (a
    /// frame's rasterisation). Nothing was changed.
    #[error("internal error in {what}; the session is unchanged (please report it)")]
    Internal { what: String },
}

impl From<ServerError> for Status {
    /// Every error becomes one status; the message is the error's text.
    fn from(e: ServerError) -> Self {
        let code = match &e {
            ServerError::Env(env) => pmtg_proto::status::code_of(env),
            ServerError::SessionNotFound { .. } | ServerError::EvaluationNotFound { .. } => Code::NotFound,
            ServerError::TooManyEnvs { .. } => Code::InvalidArgument,
            ServerError::ProtocolMismatch { .. } | ServerError::StateUnknown { .. } => Code::FailedPrecondition,
            ServerError::CallTimeout { .. } => Code::DeadlineExceeded,
            ServerError::TooManySessions { .. } | ServerError::TooManyRollouts { .. } => Code::ResourceExhausted,
            ServerError::ShuttingDown => Code::Unavailable,
            ServerError::Internal { .. } => Code::Internal,
        };
        let message = e.to_string();
        tracing::debug!(?code, %message, "call refused");
        Status::new(code, message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_follow_the_kind_of_error() {
        let nf = Status::from(ServerError::SessionNotFound { id: "x".into() });
        assert_eq!(nf.code(), Code::NotFound);
        assert!(nf.message().contains("session_id"));
        assert_eq!(Status::from(ServerError::TooManySessions { open: 2, limit: 2 }).code(), Code::ResourceExhausted);
        let not_reset = ServerError::from(EnvError::NotReset { session: "s".into(), call: "step" });
        assert_eq!(Status::from(not_reset).code(), Code::FailedPrecondition);
        assert_eq!(Status::from(ServerError::ShuttingDown).code(), Code::Unavailable);
    }
}
