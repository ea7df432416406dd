//! Fuzz target: see `harness::atc_raw`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::atc_raw(data));
