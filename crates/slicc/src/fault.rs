//! Fault injection for the crash tests: a process that dies where a test asks, as a power cut
//! or `kill -9` would (`abort`: no destructors, no buffered output flushed). Both hooks are read
//! from the environment and cost nothing when unset; a test proves where each death landed from
//! the line [`die`] prints.
//!
//! - `SLICC_CRASH_DURING_WRITE=NAME:N`: abort half-way through the `N`-th atomic write (counting
//!   from 1) of a file whose name contains `NAME` ([`crate::fsio::write_atomic`]).
//! - `SLICC_KILL_AT_STEP=N`: abort in the middle of training environment step `N` (counted over
//!   the whole run, resumes included): after the environment stepped, before the transition is
//!   stored and learned from ([`crate::train::Trainer`]).
//!
//! Only builds with the `fault-injection` feature read them (the CLI's tests enable it); in
//! any other build both hooks are constants that never fire, so no environment variable can
//! abort a user's run.

#[cfg(feature = "fault-injection")]
use std::sync::atomic::{AtomicU64, Ordering};

/// Prints what the fault is (on stderr, before anything else can go wrong) and aborts.
pub(crate) fn die(what: &str) -> ! {
    eprintln!("slicc: fault injection: {what}");
    std::process::abort()
}

/// Whether this atomic write of `file_name` is the one `SLICC_CRASH_DURING_WRITE` names.
#[cfg(feature = "fault-injection")]
pub(crate) fn crash_during_write(file_name: &str) -> bool {
    static WRITES: AtomicU64 = AtomicU64::new(0);
    let Ok(spec) = std::env::var("SLICC_CRASH_DURING_WRITE") else {
        return false;
    };
    let Some((pattern, n)) = spec.rsplit_once(':') else {
        return false;
    };
    if !file_name.contains(pattern) {
        return false;
    }
    let count = WRITES.fetch_add(1, Ordering::SeqCst) + 1;
    n.parse::<u64>().is_ok_and(|n| n == count)
}

/// The training environment step `SLICC_KILL_AT_STEP` names, if set (read once per trainer).
#[cfg(feature = "fault-injection")]
pub(crate) fn kill_at_step() -> Option<u64> {
    std::env::var("SLICC_KILL_AT_STEP").ok()?.parse().ok()
}

/// Without `fault-injection`: no write crashes.
#[cfg(not(feature = "fault-injection"))]
pub(crate) fn crash_during_write(_file_name: &str) -> bool {
    false
}

/// Without `fault-injection`: no step kills.
#[cfg(not(feature = "fault-injection"))]
pub(crate) fn kill_at_step() -> Option<u64> {
    None
}
