//! `pmtg-ars`: Augmented Random Search for linear (and MLP) PMTG policies.
//!
//! * [`trainer`]: ARS V2-t, resumable.
//! * [`backend`]: rollouts in-process (all cores) or on pmtg-servers.
//! * [`replicas`]: the servers behind `--target` (addresses, DNS names), fault-tolerant fan-out.
//! * [`policy`]: the language-neutral policy file (the policies themselves are
//!   `pmtg_core::policy`, which the server runs too).

pub mod animate;
pub mod backend;
pub mod commands;
pub mod plot;
pub mod policy;
pub mod replay;
pub mod replicas;
pub mod tgopt;
pub mod trainer;
