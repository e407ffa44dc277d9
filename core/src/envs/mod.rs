//! The environments pmtg hosts.

pub mod figure_eight;
