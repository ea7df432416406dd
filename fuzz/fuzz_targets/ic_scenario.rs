//! Fuzz target: see `harness::ic_scenario`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::ic_scenario(data));
