//! Any bytes as a checkpoint or a weights file: an error is fine, a panic is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    slicc::fuzzing::checkpoint_bytes(data);
});
