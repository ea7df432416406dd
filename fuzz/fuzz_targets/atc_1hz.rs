//! Fuzz target: see `harness::atc_1hz`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::atc_1hz(data));
