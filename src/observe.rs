//! Where a stage reports progress and learns that it should stop: one small trait, so the
//! command line prints lines on stderr and watches the signals, a notebook calls back or stays
//! quiet, and a test can record what was said or stop a stage halfway.
//!
//! Every stage asks [`Observer::stop`] between batches of work (the sweep between chunks'
//! batches, refine, robust and parts between the lockstep scheduler's kernel batches). Once
//! it answers, the stage unwinds its work, writes nothing half-done and returns
//! [`Error::Interrupted`] with the signal it was given.
//!
//! Its work is counted through [`Observer::work`]: the sweep's rows, and the tasks of the
//! lockstep scheduler (each a search or a check) that refine, robust and parts run.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

use crate::error::{Error, Result};

/// Receives a stage's progress and answers whether to stop.
pub trait Observer: Sync {
    /// One progress line (`sweep: done, 23598 feasible rows of 28000000`).
    fn say(&self, msg: &str);
    /// A block of text the user must see even when progress is off (a warning, a note on
    /// settings adopted from a dataset). Printed on stderr as is.
    fn note(&self, text: &str) {
        eprint!("{text}");
    }
    /// The signal asking the stage to stop (2 for SIGINT, 15 for SIGTERM), once one came;
    /// `None` while the stage should go on. Asked often: it must be cheap.
    fn stop(&self) -> Option<i32> {
        None
    }
    /// The flag behind [`stop`](Self::stop), for a stage whose workers poll an atomic (the
    /// sweep's): 0 while running, the signal's number once a stop was asked for. `None`: no
    /// flag (the stage is then stopped only between its batches, by `stop`).
    fn stop_flag(&self) -> Option<Arc<AtomicUsize>> {
        None
    }
    /// How much work there is and how much is done: `added` more units became known, `done`
    /// more finished (the sweep's rows, the lockstep scheduler's tasks). The sums only grow;
    /// a stage that starts another phase adds its work when it starts. Called from worker
    /// threads, often: it must be cheap. Ignored by default.
    fn work(&self, added: u64, done: u64) {
        let _ = (added, done);
    }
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

/// Another observer's lines, stopped by a flag: 0 while running, the signal's number once a
/// stop was asked for (what `signal_hook::flag::register_usize` and Python's Ctrl-C set).
pub struct Stoppable<'a> {
    /// Where the lines go.
    pub inner: &'a dyn Observer,
    /// The flag.
    pub stop: &'a Arc<AtomicUsize>,
}

impl Observer for Stoppable<'_> {
    fn say(&self, msg: &str) {
        self.inner.say(msg);
    }
    fn note(&self, text: &str) {
        self.inner.note(text);
    }
    fn stop(&self) -> Option<i32> {
        match self.stop.load(Ordering::Relaxed) {
            0 => None,
            s => Some(s as i32),
        }
    }
    fn stop_flag(&self) -> Option<Arc<AtomicUsize>> {
        Some(Arc::clone(self.stop))
    }
    fn work(&self, added: u64, done: u64) {
        self.inner.work(added, done);
    }
}

/// [`Error::Interrupted`] when `obs` asks to stop (no counts: the stage that stopped was not
/// one of chunks).
pub(crate) fn check(obs: &dyn Observer) -> Result<()> {
    match obs.stop() {
        None => Ok(()),
        Some(signal) => Err(Error::Interrupted {
            signal,
            done: 0,
            total: 0,
        }),
    }
}
