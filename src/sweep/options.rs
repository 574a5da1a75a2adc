//! How to run a sweep ([`RunOptions`]) and how its progress is shown ([`Progress`]): what the
//! caller gives the driver, and what the workers, the writer and the progress display read.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use super::shard::Shard;

/// How progress is shown on stderr.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Progress {
    /// Nothing.
    #[default]
    Hidden,
    /// A live progress bar (for a terminal).
    Bar,
    /// A line every so often (for logs: Slurm, nohup, CI).
    Log(Duration),
}

/// How to run a sweep (the spec says what to run).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Worker threads (default: every core).
    pub threads: Option<usize>,
    /// Progress on stderr.
    pub progress: Progress,
    /// Keep the valid chunk files already in the directory and write only the rest. Without
    /// it, a directory that already holds any of the run's chunks is refused.
    pub resume: bool,
    /// Write only this shard's chunks.
    pub shard: Option<Shard>,
    /// Start even when the expected output exceeds the free space.
    pub force: bool,
    /// Set to a signal number (non-zero) to stop the run cleanly.
    pub stop: Option<Arc<AtomicUsize>>,
}

impl RunOptions {
    pub(crate) fn stop_signal(&self) -> Option<i32> {
        let s = self.stop.as_ref()?.load(Ordering::SeqCst);
        (s != 0).then_some(s as i32)
    }
}
