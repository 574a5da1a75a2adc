//! SIGINT and SIGTERM: the first asks the stage to stop cleanly, the second exits at once.
//!
//! The first signal sets `stop` to its number; the stage sees it between batches (the sweep
//! abandons the chunk being written, the others their searches), returns, and the command
//! exits with 128 + the signal (130, 143). A second signal exits at once with that code from
//! the signal handler, saying so and how to resume; what it leaves behind is at most a hidden
//! temporary file, which `--resume` removes. [`Watch`] is a command's observer: its progress
//! lines, stopped by these signals. Once a stage has computed its result, the command arms
//! [`Signals::exit_on_next`] while it writes the files: a signal then exits at once.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use signal_hook::consts::{SIGINT, SIGTERM};
use trainsweep::Observer;

/// Installed signal handlers and the flags they set.
pub struct Signals {
    /// The signal asking to stop (0: none yet).
    pub stop: Arc<AtomicUsize>,
    armed: Arc<AtomicBool>,
}

/// A command's observer: progress lines on stderr (none with `--quiet`), stopped by the first
/// SIGINT or SIGTERM.
pub struct Watch {
    log: Box<dyn Observer>,
    /// The installed handlers.
    pub signals: Signals,
}

impl Watch {
    /// Progress lines prefixed `command` unless `quiet`; the signal handlers installed with
    /// `after` as [`Signals::install`]'s message.
    pub fn install(quiet: bool, command: &str, after: &str) -> anyhow::Result<Self> {
        Ok(Watch {
            log: trainsweep::observe::observer(quiet, command),
            signals: Signals::install(after)?,
        })
    }
}

impl Observer for Watch {
    fn say(&self, msg: &str) {
        self.log.say(msg);
    }
    fn note(&self, text: &str) {
        self.log.note(text);
    }
    fn stop(&self) -> Option<i32> {
        match self.signals.stop.load(Ordering::Relaxed) {
            0 => None,
            s => Some(s as i32),
        }
    }
    fn stop_flag(&self) -> Option<Arc<AtomicUsize>> {
        Some(Arc::clone(&self.signals.stop))
    }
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

    /// From now on, a signal exits at once (what is left, writing a finished result's files,
    /// cannot stop cleanly halfway).
    pub fn exit_on_next(&self) {
        self.armed.store(true, Ordering::SeqCst);
    }
}
