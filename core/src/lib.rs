//! `pmtg-core`: the tonic-free domain of pmtg.
//!
//! * [`tg`]: the [`tg::TrajectoryGenerator`] trait and the trajectory generators.
//! * [`pmtg`]: the PMTG layer (`u = u_tg + u_fb`, TG phase in the observation).
//! * [`env`]: the [`env::Env`] trait and the [`env::Catalog`] of hosted
//!   environments (the environments themselves are the `pmtg-envs` crate).
//! * [`session`]: batched sessions with seeding and Gymnasium-style autoreset.
//! * [`snapshot`]: the checksummed byte format of one env copy's state.
//! * [`render`]: frames drawn without a display or a GPU (the Render rpc).
//! * [`eval`]: evaluation suites, run by the server, and their signed reports.
//! * [`contract`]: the generic contract every environment must pass.
//! * [`policy`]: the linear and MLP policies ARS trains and the server can run;
//!   [`stats`]: the running observation statistics of their normaliser.
//!
//! Nothing here knows about gRPC (the server decodes, calls and encodes) or
//! about a physics engine (rapier3d lives in `pmtg-envs`).

pub mod config;
pub mod contract;
pub mod env;
pub mod error;
pub mod eval;
pub mod pmtg;
pub mod policy;
pub mod render;
pub mod rng;
pub mod rollout;
pub mod session;
pub mod snapshot;
pub mod spec;
pub mod stats;
pub mod tg;

pub use config::{Config, ConfigKey, ConfigSchema, Overrides, Value};
pub use env::{Catalog, Env, EnvKind, Transition};
pub use error::EnvError;
pub use session::{AutoresetMode, ResetOutput, SeedSpec, Session, StepOutput};
pub use spec::{EnvSpec, TensorSpec};
