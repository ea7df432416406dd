//! Fuzz target: see `harness::eth_ucy`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::eth_ucy(data));
