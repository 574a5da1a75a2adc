//! SIGINT and SIGTERM: the first asks the sweep to stop cleanly, the second exits at once.
//!
//! The first signal sets `stop` to its number; the sweep sees it, abandons the chunk being
//! written and returns, and the command exits with 128 + the signal (130, 143). A second
//! signal exits at once with that code from the signal handler, saying so and how to resume;
//! what it leaves behind is at most a hidden temporary file, which `--resume` removes. Once
//! the stoppable stage is over, [`Signals::exit_on_next`] makes the very next signal exit at
//! once.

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
    /// Installs the handlers. `after` is what the message of an immediate exit says after
    /// `error: stopped at once by a signal: `, what is kept and what to run next. The handler
    /// writes it with one `write(2)`, all it may do.
    pub fn install(after: &str) -> anyhow::Result<Self> {
        let stop = Arc::new(AtomicUsize::new(0));
        let armed = Arc::new(AtomicBool::new(false));
        let message: &'static [u8] = format!("\nerror: stopped at once by a signal: {after}\n")
            .into_bytes()
            .leak();
        for sig in [SIGINT, SIGTERM] {
            // Order matters: the exit checks `armed` before the next action sets it.
            let armed_now = Arc::clone(&armed);
            // SAFETY: the action is async-signal-safe: an atomic load, write(2) of a buffer
            // made before, and _exit(2).
            unsafe {
                signal_hook::low_level::register(sig, move || {
                    if armed_now.load(Ordering::SeqCst) {
                        libc::write(2, message.as_ptr().cast(), message.len());
                        libc::_exit(128 + sig);
                    }
                })?;
            }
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
