//! SIGINT and SIGTERM as a request to stop: the run finishes its current step, writes a
//! checkpoint and exits with 128 + the signal number (130, 143). A second signal exits at once.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;

/// The shell's convention for a process ended by signal n: exit status 128 + n.
const SIGNAL_EXIT_BASE: i32 = 128;

/// Whether a stop was asked for, and by which signal.
pub struct Stop {
    requested: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
}

impl Stop {
    /// Routes SIGINT and SIGTERM to this flag (instead of ending the process).
    pub fn install() -> std::io::Result<Self> {
        let requested = Arc::new(AtomicBool::new(false));
        let signal = Arc::new(AtomicUsize::new(0));
        for s in [SIGINT, SIGTERM] {
            // First, so that it sees the flag as the previous signal left it: armed by the
            // first signal, it ends the process on the second (no checkpoint).
            flag::register_conditional_shutdown(s, SIGNAL_EXIT_BASE + s, Arc::clone(&requested))?;
            flag::register_usize(s, Arc::clone(&signal), s as usize)?;
            flag::register(s, Arc::clone(&requested))?;
        }
        Ok(Self { requested, signal })
    }

    /// The signal received since [`install`](Self::install), if any: (name, exit code).
    pub fn received(&self) -> Option<(&'static str, u8)> {
        if !self.requested.load(Ordering::SeqCst) {
            return None;
        }
        let signal = self.signal.load(Ordering::SeqCst) as i32;
        let name = if signal == SIGTERM { "SIGTERM" } else { "SIGINT" };
        Some((name, u8::try_from(SIGNAL_EXIT_BASE + signal).unwrap_or(u8::MAX)))
    }
}
