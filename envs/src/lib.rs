//! `pmtg-envs`: the environments pmtg hosts, built on the `pmtg-core` traits.
//!
//! * [`figure_eight`]: the paper's 2D figure-eight problem (section 3).
//! * [`minitaur`]: the Minitaur quadruped in rapier3d and its speed-tracking
//!   locomotion task (section 4).
//! * [`catalog`]: both, as the server hosts them.
//! * [`suites`]: the evaluation suites the server runs (`envs/suites.toml`).
//!
//! The dependency points one way: this crate implements `pmtg_core::EnvKind`;
//! the core never names an environment.

use std::sync::Arc;

use pmtg_core::Catalog;

pub mod figure_eight;
pub mod minitaur;
pub mod suites;

/// Every environment pmtg ships.
pub fn catalog() -> Catalog {
    Catalog::new(vec![Arc::new(figure_eight::FigureEightKind::new()), Arc::new(minitaur::env::MinitaurKind::new())])
}
