//! What a run writes and in which order: the [`Schedule`] of its chunks and their batches, and
//! the [`Gate`] that keeps the workers at most a window of batches ahead of the writer, so
//! memory stays bounded however long the sweep is.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};

use super::plan::{Batch, Plan};

/// Lets workers run at most `window` batches ahead of the writer, and stops them on an error.
#[derive(Debug)]
pub(crate) struct Gate {
    written: Mutex<u64>,
    cv: Condvar,
    abort: AtomicBool,
    window: u64,
}

impl Gate {
    pub(crate) fn new(window: u64) -> Self {
        Gate {
            written: Mutex::new(0),
            cv: Condvar::new(),
            abort: AtomicBool::new(false),
            window,
        }
    }

    /// Waits until batch `b` is inside the window; false when the sweep is aborted.
    pub(crate) fn enter(&self, b: u64) -> bool {
        let mut w = self.written.lock().unwrap_or_else(|e| e.into_inner());
        while b >= *w + self.window {
            if self.aborted() {
                return false;
            }
            w = self.cv.wait(w).unwrap_or_else(|e| e.into_inner());
        }
        !self.aborted()
    }

    pub(crate) fn advance(&self, written: u64) {
        *self.written.lock().unwrap_or_else(|e| e.into_inner()) = written;
        self.cv.notify_all();
    }

    pub(crate) fn abort(&self) {
        self.abort.store(true, Ordering::SeqCst);
        let _guard = self.written.lock().unwrap_or_else(|e| e.into_inner());
        self.cv.notify_all();
    }

    pub(crate) fn aborted(&self) -> bool {
        self.abort.load(Ordering::SeqCst)
    }
}

/// The chunks a run writes, in order, and their batches numbered from 0 (the order in which
/// the writer writes them). A whole sweep is every chunk; a resumed or sharded run (see the
/// next issue) is a subset, and nothing else changes.
#[derive(Debug, Clone)]
pub struct Schedule {
    chunks: Vec<u64>,
    /// First batch number of each chunk, and the total at the end.
    starts: Vec<u64>,
}

impl Schedule {
    /// The run of `chunks` (ascending chunk ids) of `plan`.
    pub fn new(plan: &Plan, chunks: Vec<u64>) -> Self {
        let mut starts = Vec::with_capacity(chunks.len() + 1);
        let mut n = 0;
        for &c in &chunks {
            starts.push(n);
            n += plan.batches_in_chunk(c);
        }
        starts.push(n);
        Schedule { chunks, starts }
    }

    /// The whole sweep.
    pub fn all(plan: &Plan) -> Self {
        Self::new(plan, (0..plan.chunks()).collect())
    }

    /// Batches to write.
    pub fn batches(&self) -> u64 {
        *self.starts.last().expect("starts ends with the total")
    }

    /// Rows to evaluate.
    pub fn rows(&self, plan: &Plan) -> u64 {
        self.chunks
            .iter()
            .map(|&c| {
                let r = plan.chunk(c).rows;
                r.end - r.start
            })
            .sum()
    }

    /// Batch number `k`, with `id = k`.
    pub fn batch(&self, plan: &Plan, k: u64) -> Batch {
        let i = self.starts.partition_point(|&s| s <= k) - 1;
        let mut b = plan.chunk_batch(self.chunks[i], k - self.starts[i]);
        b.id = k;
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;
    use crate::sweep::Spec;

    #[test]
    fn a_schedule_of_some_chunks_numbers_their_batches_in_order() {
        let spec = Spec::from_toml(
            std::path::Path::new("s.toml"),
            "sampler = \"lhs\"\nsamples = 20000\nmaterials = [\"pvc\", \"copper\"]\n\
             [output]\nchunk_rows = 15000\n",
        )
        .unwrap();
        let plan = Plan::new(spec, Params::default(), false).unwrap();
        assert_eq!(plan.chunks(), 6);
        let s = Schedule::new(&plan, vec![1, 2, 4]);
        let want: Vec<Batch> = [1u64, 2, 4]
            .iter()
            .flat_map(|&c| (0..plan.batches_in_chunk(c)).map(move |k| (c, k)))
            .enumerate()
            .map(|(i, (c, k))| Batch {
                id: i as u64,
                ..plan.chunk_batch(c, k)
            })
            .collect();
        let got: Vec<Batch> = (0..s.batches()).map(|k| s.batch(&plan, k)).collect();
        assert_eq!(got, want);
        assert_eq!(s.rows(&plan), 15_000 + 10_000 + 15_000);
        assert_eq!(Schedule::all(&plan).batches(), plan.batches());
    }
}
