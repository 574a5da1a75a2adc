//! Where the stages report progress: one small trait, so the command line prints lines on
//! stderr, a notebook stays quiet, and a test can record what was said.

use std::time::Instant;

/// Receives a stage's progress.
pub trait Observer: Sync {
    /// One progress line (`sweep: done, 23598 feasible rows of 28000000`).
    fn say(&self, msg: &str);
    /// A block of text the user must see even when progress is off (a warning, a note on
    /// settings adopted from a dataset). Printed on stderr as is.
    fn note(&self, text: &str) {
        eprint!("{text}");
    }
    /// The stoppable stage of a job (the sweep) is over; what follows cannot stop cleanly
    /// halfway, so a command line makes the next signal exit at once.
    fn stoppable_stage_done(&self) {}
}

/// The observer of a command: [`Quiet`] when `quiet`, else a [`Log`] prefixed `command`.
pub fn observer(quiet: bool, command: &str) -> Box<dyn Observer> {
    if quiet {
        Box::new(Quiet)
    } else {
        Box::new(Log::new(command))
    }
}

/// Progress lines on stderr: `PREFIX [  12.3 s] message`, the time since the observer was made.
#[derive(Debug, Clone)]
pub struct Log {
    prefix: String,
    started: Instant,
}

impl Log {
    /// Lines start with `prefix` (the command's name).
    pub fn new(prefix: &str) -> Self {
        Log {
            prefix: prefix.to_string(),
            started: Instant::now(),
        }
    }
}

impl Observer for Log {
    fn say(&self, msg: &str) {
        eprintln!(
            "{} [{:>6.1} s] {msg}",
            self.prefix,
            self.started.elapsed().as_secs_f64()
        );
    }
}

/// No progress lines (notes still go to stderr).
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;

impl Observer for Quiet {
    fn say(&self, _msg: &str) {}
}
