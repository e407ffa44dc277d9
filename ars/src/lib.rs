//! `pmtg-ars`: Augmented Random Search for linear (and MLP) PMTG policies.
//!
//! * [`trainer`]: ARS V2-t, resumable.
//! * [`backend`]: rollouts in-process (all cores) or on pmtg-servers.
//! * [`policy`]: the language-neutral policy file (the policies themselves are
//!   `pmtg_core::policy`, which the server runs too).

pub mod animate;
pub mod backend;
pub mod commands;
pub mod plot;
pub mod policy;
pub mod replay;
pub mod tgopt;
pub mod trainer;
