//! SIGINT and SIGTERM for the front ends that step a simulation (`run`, `resume`, `node`): the
//! first signal sets a flag that the stepping loop reads between steps, so that the run stops
//! after the current step with its outputs finished (recording, checkpoint, the shared-memory
//! end event); a second one ends the process at once.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};

/// Installs the handlers; the flag is 0 until a signal comes, then that signal's number.
pub fn stop_on_signals() -> Arc<AtomicUsize> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let flag = Arc::new(AtomicUsize::new(0));
    let armed = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        // the first signal arms this, and a second one then ends the process at once
        // (the conditional default is registered first, so it sees the flag as it was)
        let _ = signal_hook::flag::register_conditional_default(sig, Arc::clone(&armed));
        let _ = signal_hook::flag::register(sig, Arc::clone(&armed));
        let _ = signal_hook::flag::register_usize(sig, Arc::clone(&flag), sig as usize);
    }
    flag
}
