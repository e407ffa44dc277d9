//! Fuzz request decoding and validation: `cargo fuzz run requests`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    pmtg_server::fuzzing::one_input(data);
});
