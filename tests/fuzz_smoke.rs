//! The fuzz target's entry point on the stable toolchain, with seeded inputs
//! (the harness's own test module): the same source file as
//! `fuzz/fuzz_targets/requests.rs` compiles.

#[path = "../fuzz/src/harness.rs"]
mod harness;
