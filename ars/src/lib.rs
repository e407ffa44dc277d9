//! `pmtg-ars`: Augmented Random Search for linear PMTG policies.
//!
//! * [`trainer`]: ARS V2-t, resumable.
//! * [`backend`]: rollouts in-process (all cores) or on pmtg-servers.
//! * [`policy`]: the linear policy and its language-neutral JSON file.
//! * [`normalizer`]: running observation statistics.

pub mod animate;
pub mod backend;
pub mod commands;
pub mod normalizer;
pub mod plot;
pub mod policy;
pub mod tgopt;
pub mod trainer;
