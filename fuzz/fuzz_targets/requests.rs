//! Fuzz request decoding and validation: `cargo fuzz run requests`.
#![no_main]

#[path = "../src/harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    harness::one_input(data);
});
