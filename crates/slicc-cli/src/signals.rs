//! Ctrl-C, SIGTERM (Slurm's `scancel`, preemption) and SIGHUP as a request to stop: the
//! training commands finish the episode in progress, checkpoint and exit 130; `--resume` (or
//! the same experiment command again) continues exactly where they stopped.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// Exit status of a run stopped by a signal (128 + SIGINT, as shells report it).
pub const INTERRUPTED: u8 = 130;

/// The flag the first signal raises (one per process: the handler is installed on the first
/// call). A second signal, while the checkpoints are being written, exits at once with
/// status 130.
pub fn stop_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let stop = Arc::new(AtomicBool::new(false));
        let raised = stop.clone();
        let _ = ctrlc::set_handler(move || {
            if raised.swap(true, Ordering::SeqCst) {
                std::process::exit(INTERRUPTED.into());
            }
        });
        stop
    })
    .clone()
}
