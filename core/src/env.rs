//! The environment trait and the catalog of hosted environments.

use std::sync::Arc;

use crate::config::{Config, ConfigSchema, Overrides};
use crate::error::EnvError;
use crate::rng::Rng;
use crate::spec::EnvSpec;

/// What one step of one env copy produced besides its observation and info.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Reward of the step.
    pub reward: f32,
    /// The episode reached a terminal state.
    pub terminated: bool,
    /// The episode was cut off (time limit).
    pub truncated: bool,
}

/// One copy of an environment. Actions passed to [`Env::step`] have already
/// been checked against the spec (right length, finite, within bounds).
pub trait Env: Send + std::fmt::Debug {
    /// The specs of this copy.
    fn spec(&self) -> &EnvSpec;
    /// Starts a new episode, drawing any randomness from `rng`, and writes
    /// the first observation and info.
    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32], info: &mut [f32]);
    /// Advances one control step.
    fn step(&mut self, action: &[f32], rng: &mut Rng, obs: &mut [f32], info: &mut [f32]) -> Transition;
    /// Takes the config of the episodes from the next reset on: the
    /// session's config with its kind's per-episode keys
    /// ([`crate::config::ConfigKey::per_episode`]) possibly changed, each
    /// already within its bounds. Refuses (and changes nothing) what a
    /// cross-key check rejects. The spec never changes: a per-episode key
    /// that would change it must be refused here.
    fn set_episode_config(&mut self, config: &Config) -> Result<(), EnvError>;
    /// Writes everything a step or reset changes (physics, TG, episode
    /// values, buffers, counters) for a snapshot; the config is the
    /// session's business. `None`: this env has no snapshots.
    fn save_state(&self) -> Option<Vec<u8>> {
        None
    }
    /// Restores what [`Env::save_state`] wrote into a copy built from the
    /// same config (and episode config). Refuses bytes that are not such a
    /// state, never panics on them.
    fn load_state(&mut self, bytes: &[u8]) -> Result<(), EnvError> {
        let _ = bytes;
        Err(crate::snapshot::bad("this environment has no snapshots"))
    }
    /// What a frame of the current state shows (the Render rpc; drawn by
    /// [`crate::render::rasterize`]). A function of the state only: it never
    /// changes the copy. `None`: this env cannot render.
    fn scene(&self) -> Option<crate::render::Scene> {
        None
    }
}

/// An environment family: its id, config schema and a constructor.
pub trait EnvKind: Send + Sync + std::fmt::Debug {
    /// The env id, e.g. "figure-eight".
    fn id(&self) -> &'static str;
    /// One paragraph on what it is.
    fn description(&self) -> &'static str;
    /// The config keys it accepts.
    fn schema(&self) -> &ConfigSchema;
    /// Builds one copy for a resolved config.
    fn make(&self, config: &Config) -> Result<Box<dyn Env>, EnvError>;
    /// The specs of a copy for a resolved config, a pure function of it:
    /// kinds whose copies are costly to build (a physics world) compute it
    /// without building one. The default builds a copy.
    fn spec(&self, config: &Config) -> Result<EnvSpec, EnvError> {
        self.make(config).map(|e| e.spec().clone())
    }
    /// A rough upper bound on the wall time of one control step of one copy.
    /// The server runs a call on the async runtime's worker only when
    /// `num_envs x` this is a few microseconds (cheaper than handing it to the
    /// blocking pool); anything heavier (physics) goes to the blocking pool.
    /// The default is conservative: always the blocking pool.
    fn step_cost_hint(&self) -> std::time::Duration {
        std::time::Duration::from_millis(1)
    }
}

/// Validates overrides against a kind and returns the config and its specs.
pub fn describe(kind: &dyn EnvKind, overrides: &Overrides) -> Result<(Config, EnvSpec), EnvError> {
    let config = kind.schema().resolve(overrides)?;
    let spec = kind.spec(&config)?;
    Ok((config, spec))
}

/// The set of hosted environments, sorted by id.
#[derive(Debug, Clone)]
pub struct Catalog {
    kinds: Vec<Arc<dyn EnvKind>>,
}

impl Catalog {
    /// A catalog of the given kinds.
    pub fn new(mut kinds: Vec<Arc<dyn EnvKind>>) -> Self {
        kinds.sort_by_key(|k| k.id());
        Self { kinds }
    }

    /// All kinds, sorted by id.
    pub fn kinds(&self) -> &[Arc<dyn EnvKind>] {
        &self.kinds
    }

    /// The kind with `id`, or NOT_FOUND listing the known ids.
    pub fn get(&self, id: &str) -> Result<&Arc<dyn EnvKind>, EnvError> {
        self.kinds.iter().find(|k| k.id() == id).ok_or_else(|| EnvError::UnknownEnv {
            id: id.to_owned(),
            known: self.kinds.iter().map(|k| k.id().to_owned()).collect(),
        })
    }
}
