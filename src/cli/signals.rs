//! SIGINT and SIGTERM: the first asks the sweep to stop cleanly, the second exits at once.
//!
//! The first signal sets `stop` to its number; the sweep sees it, abandons the chunk being
//! written and returns, and the command exits with 128 + the signal (130, 143). A second
//! signal exits at once with that code from the signal handler; what it leaves behind is at
//! most a hidden temporary file, which `--resume` removes. Once the stoppable stage is over,
//! [`Signals::exit_on_next`] makes the very next signal exit at once.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use signal_hook::consts::{SIGINT, SIGTERM};

/// Installed signal handlers and the flags they set.
pub struct Signals {
    /// The signal asking to stop (0: none yet).
    pub stop: Arc<AtomicUsize>,
    armed: Arc<AtomicBool>,
}

impl Signals {
    /// Installs the handlers.
    pub fn install() -> anyhow::Result<Self> {
        let stop = Arc::new(AtomicUsize::new(0));
        let armed = Arc::new(AtomicBool::new(false));
        for sig in [SIGINT, SIGTERM] {
            // Order matters: the exit checks `armed` before the next action sets it.
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&armed))?;
            signal_hook::flag::register_usize(sig, Arc::clone(&stop), sig as usize)?;
            signal_hook::flag::register(sig, Arc::clone(&armed))?;
        }
        Ok(Signals { stop, armed })
    }

    /// From now on, a signal exits at once (the stage that can stop cleanly is over).
    pub fn exit_on_next(&self) {
        self.armed.store(true, Ordering::SeqCst);
    }
}
