//! The gRPC status code of each domain error: one exhaustive match, so a new
//! [`EnvError`] variant cannot reach the wire without a decision here. The
//! server's `From<ServerError> for tonic::Status` calls it for the domain
//! part; the fuzz target checks with it that bad input is a client error.

use pmtg_core::EnvError;
use tonic::Code;

/// The status code a refused call carries for `e`.
pub fn code_of(e: &EnvError) -> Code {
    match e {
        EnvError::UnknownEnv { .. } | EnvError::UnknownSuite { .. } => Code::NotFound,
        EnvError::UnknownConfigKey { .. }
        | EnvError::ConfigType { .. }
        | EnvError::ConfigRange { .. }
        | EnvError::ConfigChoice { .. }
        | EnvError::ConfigInvalid { .. }
        | EnvError::NotPerEpisode { .. }
        | EnvError::Snapshot { .. }
        | EnvError::InvalidArgument { .. }
        | EnvError::ActionShape { .. }
        | EnvError::NonFiniteAction { .. }
        | EnvError::ActionOutOfBounds { .. } => Code::InvalidArgument,
        EnvError::NotReset { .. }
        | EnvError::EpisodeEnded { .. }
        | EnvError::EvaluationFinished { .. }
        | EnvError::EvaluationRunning { .. } => Code::FailedPrecondition,
        EnvError::Internal { .. } => Code::Internal,
        EnvError::EpisodeConfig { source, .. } => code_of(source),
    }
}

/// True for the codes that blame the request, not the server.
pub fn is_client_error(code: Code) -> bool {
    matches!(code, Code::InvalidArgument | Code::NotFound | Code::FailedPrecondition | Code::ResourceExhausted)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domain_errors_are_client_errors_except_internal() {
        let bad = EnvError::ConfigRange { key: "v_max".into(), value: 9.0, min: 0.0, max: 1.0 };
        assert_eq!(code_of(&bad), Code::InvalidArgument);
        assert!(is_client_error(code_of(&EnvError::NotReset { session: "s".into(), call: "step" })));
        assert!(!is_client_error(code_of(&EnvError::Internal { session: "s".into(), message: "x".into() })));
    }
}
