//! Any bytes as a config file, and any line as a `--set` expression: an error is fine, a panic
//! is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    slicc::fuzzing::config_bytes(data);
});
