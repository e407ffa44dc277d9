//! The domain's error type. The server wraps it in its own `ServerError`
//! (with the registry's and the transport's errors) and maps that to gRPC
//! statuses in one exhaustive `From<ServerError> for tonic::Status`.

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

    /// A reset's episode config names a key that is fixed per session.
    #[error(
        "config.{key}: fixed when the session is created and cannot change between episodes; create a new session to change it (per-episode keys of env {env:?}: {per_episode:?})"
    )]
    NotPerEpisode { env: String, key: String, per_episode: Vec<String> },

    /// A reset's episode config for env copy `index` is invalid.
    #[error("episode_configs[{index}].{source}")]
    EpisodeConfig { index: usize, source: Box<EnvError> },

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

    /// A step, a snapshot or a frame before the first reset.
    #[error("session {session}: {call} called before reset; call Reset first")]
    NotReset { session: String, call: &'static str },

    /// With autoreset DISABLED, a step on a copy whose episode has ended.
    #[error(
        "session {session}: env {env} has ended its episode and autoreset is DISABLED; reset it (reset_mask) before stepping"
    )]
    EpisodeEnded { session: String, env: usize },

    /// A snapshot that cannot be restored (not one, corrupted, truncated,
    /// another format or software version, another env's state).
    #[error("snapshot: {reason}")]
    Snapshot { reason: String },

    /// An evaluation suite the server does not run.
    #[error("suite: unknown evaluation suite {id:?}; this server runs: {known:?}")]
    UnknownSuite { id: String, known: Vec<String> },

    /// An action sent to an evaluation whose episodes have all ended.
    #[error(
        "evaluation {evaluation}: suite {suite} has finished all {episodes} episodes, so no episode is running; its report came with the last step (start a new evaluation to run the suite again)"
    )]
    EvaluationFinished { evaluation: String, suite: String, episodes: usize },

    /// A report asked for (or a second evaluation started on the same
    /// stream) while an evaluation is still running.
    #[error(
        "evaluation {evaluation}: suite {suite} is still running (episode {episode} of {episodes}, counting from 0)"
    )]
    EvaluationRunning { evaluation: String, suite: String, episode: usize, episodes: usize },

    /// A bug: an env step panicked or an invariant broke. The session is closed.
    #[error("internal error in session {session}: {message}")]
    Internal { session: String, message: String },
}
