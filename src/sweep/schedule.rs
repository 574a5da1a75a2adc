//! What a run writes and in which order: the [`Schedule`] of its chunks and their batches, and
//! the [`Gate`] that keeps the workers at most a window of batches ahead of the writer, so
//! memory stays bounded however long the sweep is.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use super::claim::{self, Attempt, Claim};
use super::plan::{Batch, Plan};
use super::survey;
use crate::error::{Error, Result};
use crate::store;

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

/// The chunks a run writes and their batches, numbered from 0 in the order the writer writes
/// them.
///
/// The workers take the batches in order, and a chunk is claimed (`sweep::claim`) when the
/// first of its batches is taken. A chunk that another live run holds is put off and tried
/// again once every other chunk is handed out (then the run waits for its holder); a chunk
/// that is valid on disk by the time it is claimed (another run wrote it) is left as it is. So
/// two runs of the same chunks share them, and a run alone claims every chunk in order and
/// numbers their batches as one list.
///
/// When the plan [shares its points](Plan::shares_points), the chunks of one part (the same
/// rows of every material) are claimed together and handed out as one task a batch: the same
/// rows of each of those chunks, which sample the same design points.
#[derive(Debug)]
pub struct Schedule {
    /// The chunks to write: ascending, or by part and then material when points are shared.
    chunks: Vec<u64>,
    state: Mutex<State>,
    /// The first error, which stops the run.
    error: Mutex<Option<Error>>,
}

#[derive(Debug, Default)]
struct State {
    /// Index into `chunks` of the next chunk to try.
    next_chunk: usize,
    /// The claimed chunks being handed out, their next batch and their number of batches.
    current: Option<(Vec<u64>, u64, u64)>,
    /// Chunks another run held when they were tried.
    put_off: VecDeque<u64>,
    /// The claims held, by chunk, until their file has its final name.
    claims: BTreeMap<u64, Claim>,
    /// Batches handed out.
    issued: u64,
    /// Rows of the chunks claimed.
    rows: u64,
    /// Chunks, and their rows, that another run wrote while this one ran.
    by_others: u64,
    rows_by_others: u64,
    /// Chunks this run has said it waits for.
    told: BTreeSet<u64>,
}

/// What trying to claim a chunk gave.
enum Took {
    /// This run writes it.
    Claimed,
    /// Another run wrote it.
    Written,
    /// Another live run holds it.
    Held(String),
}

/// How long a run that has nothing else to do waits between two looks at a chunk another run
/// holds.
const POLL: Duration = Duration::from_millis(50);

impl Schedule {
    /// The run of `chunks` (ascending chunk ids) of `plan`, claimed in its output directory
    /// (whose partition directories must exist when the batches are taken).
    pub fn new(plan: &Plan, mut chunks: Vec<u64>) -> Self {
        if plan.shares_points() {
            chunks.sort_by_key(|&c| (plan.chunk(c).part, c));
        }
        Schedule {
            chunks,
            state: Mutex::new(State::default()),
            error: Mutex::new(None),
        }
    }

    /// Rows of the chunks to write.
    pub fn rows(&self, plan: &Plan) -> u64 {
        self.chunks.iter().map(|&c| chunk_rows(plan, c)).sum()
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The next task: the same batch of one or more claimed chunks (one per material, of one
    /// part), claiming them first when it is their first; `None` when every chunk is handed
    /// out or written by another run, or when `stop()` turns true while waiting for one. `say`
    /// gets a line for the user when a dead run's claim is taken over or the run waits for
    /// another.
    pub(crate) fn next(
        &self,
        plan: &Plan,
        stop: &dyn Fn() -> bool,
        say: &dyn Fn(&str),
    ) -> Result<Option<Vec<Batch>>> {
        'next: loop {
            let mut st = self.state();
            if let Some((chunks, k, n)) = st.current.take() {
                let first = st.issued;
                st.issued += chunks.len() as u64;
                let task = (first..).zip(&chunks).map(|(id, &c)| Batch {
                    id,
                    ..plan.chunk_batch(c, k)
                });
                let task = task.collect();
                st.current = (k + 1 < n).then_some((chunks, k + 1, n));
                return Ok(Some(task));
            }
            let (group, again) = if st.next_chunk < self.chunks.len() {
                let from = st.next_chunk;
                let part = plan.chunk(self.chunks[from]).part;
                let same = |&c: &u64| plan.shares_points() && plan.chunk(c).part == part;
                let n = 1 + self.chunks[from + 1..]
                    .iter()
                    .take_while(|c| same(c))
                    .count();
                st.next_chunk += n;
                (self.chunks[from..from + n].to_vec(), false)
            } else if let Some(c) = st.put_off.pop_front() {
                (vec![c], true)
            } else {
                return Ok(None);
            };
            let mut claimed = Vec::new();
            for c in group {
                match self.take(&mut st, plan, c, say)? {
                    Took::Claimed => claimed.push(c),
                    Took::Written => {}
                    Took::Held(by) => {
                        st.put_off.push_back(c);
                        if again {
                            // Nothing else is left: wait for its holder to finish it (or die).
                            if st.told.insert(c) {
                                let chunk = plan.chunk(c);
                                let path = store::chunk_path(
                                    &plan.spec.output.dir,
                                    chunk.material,
                                    chunk.part,
                                );
                                say(&format!(
                                    "waiting for {}, which {by} is writing",
                                    path.display()
                                ));
                            }
                            drop(st);
                            if stop() {
                                return Ok(None);
                            }
                            std::thread::sleep(POLL);
                            continue 'next;
                        }
                    }
                }
            }
            if let Some(&c) = claimed.first() {
                let n = plan.batches_in_chunk(c);
                st.current = Some((claimed, 0, n));
            }
        }
    }

    /// Tries to claim chunk `c`.
    fn take(&self, st: &mut State, plan: &Plan, c: u64, say: &dyn Fn(&str)) -> Result<Took> {
        let chunk = plan.chunk(c);
        let path = store::chunk_path(&plan.spec.output.dir, chunk.material, chunk.part);
        Ok(match claim::try_claim(&claim::claim_path(&path))? {
            Attempt::Claimed { claim, left_by } => {
                if survey::chunk_state(plan, c)?.is_valid() {
                    // Another run wrote it after this one surveyed the directory.
                    st.by_others += 1;
                    st.rows_by_others += chunk_rows(plan, c);
                    return Ok(Took::Written);
                }
                if let Some(who) = left_by {
                    say(&format!(
                        "note: {} was claimed by {who}, which is gone; this run writes it",
                        path.display()
                    ));
                }
                st.claims.insert(c, claim);
                st.rows += chunk_rows(plan, c);
                Took::Claimed
            }
            Attempt::Held { by } => Took::Held(by),
        })
    }

    /// Releases the claim on `chunk`, whose file has its final name.
    pub(crate) fn release(&self, chunk: u64) {
        self.state().claims.remove(&chunk);
    }

    /// Batches handed out so far.
    pub(crate) fn issued(&self) -> u64 {
        self.state().issued
    }

    /// Rows of the chunks this run claimed (and so evaluates).
    pub(crate) fn rows_claimed(&self) -> u64 {
        self.state().rows
    }

    /// Chunks, and their rows, that another run wrote while this one ran.
    pub(crate) fn by_others(&self) -> (u64, u64) {
        let st = self.state();
        (st.by_others, st.rows_by_others)
    }

    /// Records the error that stops the run (the first one is kept).
    pub(crate) fn fail(&self, e: Error) {
        self.error
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get_or_insert(e);
    }

    /// The error that stopped the run, if one did.
    pub(crate) fn take_error(&self) -> Option<Error> {
        self.error.lock().unwrap_or_else(|e| e.into_inner()).take()
    }
}

fn chunk_rows(plan: &Plan, c: u64) -> u64 {
    let r = plan.chunk(c).rows;
    r.end - r.start
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;
    use crate::sweep::Spec;
    use std::cell::RefCell;

    fn plan(dir: &std::path::Path) -> Plan {
        plan_keeping(dir, "all")
    }

    fn plan_keeping(dir: &std::path::Path, keep: &str) -> Plan {
        let spec = Spec::from_toml(
            std::path::Path::new("s.toml"),
            &format!(
                "sampler = \"lhs\"\nsamples = 20000\nmaterials = [\"pvc\", \"copper\"]\n\
                 [output]\nchunk_rows = 15000\nkeep = \"{keep}\"\n"
            ),
        )
        .unwrap();
        let mut plan = Plan::new(spec, Params::default(), false).unwrap();
        plan.spec.output.dir = dir.to_path_buf();
        for &m in &plan.spec.materials {
            std::fs::create_dir_all(store::partition_dir(dir, m)).unwrap();
        }
        plan
    }

    /// Every batch of `chunks` in chunk order, numbered from 0.
    fn numbered(plan: &Plan, chunks: &[u64]) -> Vec<Batch> {
        let each = chunks
            .iter()
            .flat_map(|&c| (0..plan.batches_in_chunk(c)).map(move |k| (c, k)));
        number(plan, each)
    }

    fn number(plan: &Plan, batches: impl Iterator<Item = (u64, u64)>) -> Vec<Batch> {
        batches
            .enumerate()
            .map(|(i, (c, k))| Batch {
                id: i as u64,
                ..plan.chunk_batch(c, k)
            })
            .collect()
    }

    fn take_all(s: &Schedule, plan: &Plan, stop: &dyn Fn() -> bool) -> Vec<Batch> {
        std::iter::from_fn(|| s.next(plan, stop, &|_| {}).unwrap())
            .flatten()
            .collect()
    }

    #[test]
    fn a_schedule_of_some_chunks_numbers_their_batches_in_order() {
        let tmp = tempfile::tempdir().unwrap();
        let plan = plan(tmp.path());
        assert_eq!(plan.chunks(), 6);
        let s = Schedule::new(&plan, vec![1, 2, 4]);
        assert_eq!(s.rows(&plan), 15_000 + 10_000 + 15_000);
        let got = take_all(&s, &plan, &|| false);
        assert_eq!(got, numbered(&plan, &[1, 2, 4]));
        assert_eq!(s.issued(), got.len() as u64);
        assert_eq!(s.rows_claimed(), s.rows(&plan));
        assert_eq!(s.by_others(), (0, 0));
        assert_eq!(
            Schedule::new(&plan, (0..plan.chunks()).collect()).rows(&plan),
            plan.rows()
        );
    }

    #[test]
    fn a_chunk_another_run_holds_is_put_off_and_written_once_it_is_free() {
        let tmp = tempfile::tempdir().unwrap();
        let plan = plan(tmp.path());
        let claim_of = |c: u64| {
            let ch = plan.chunk(c);
            claim::claim_path(&store::chunk_path(tmp.path(), ch.material, ch.part))
        };
        // "Another run" holds chunk 2 until the schedule has nothing else and waits for it.
        let Attempt::Claimed { claim: held, .. } = claim::try_claim(&claim_of(2)).unwrap() else {
            panic!("free");
        };
        let held = RefCell::new(Some(held));
        let s = Schedule::new(&plan, vec![1, 2, 4]);
        let got = take_all(&s, &plan, &|| {
            held.borrow_mut().take();
            false
        });
        // Numbered in the order they were handed out.
        assert_eq!(got, numbered(&plan, &[1, 4, 2]));
        // The claims are held until released, then their files are gone.
        assert!(claim_of(1).exists() && claim_of(4).exists());
        for c in [1, 2, 4] {
            s.release(c);
            assert!(!claim_of(c).exists());
        }
    }

    #[test]
    fn a_screening_sweep_hands_out_each_part_of_every_material_together() {
        let tmp = tempfile::tempdir().unwrap();
        let plan = plan_keeping(tmp.path(), "feasible");
        assert!(plan.shares_points());
        // Chunks 1 and 4 are part 1 of pvc and of copper, chunk 2 is part 2 of pvc.
        let s = Schedule::new(&plan, vec![1, 2, 4]);
        let tasks: Vec<Vec<Batch>> =
            std::iter::from_fn(|| s.next(&plan, &|| false, &|_| {}).unwrap()).collect();
        let n = plan.batches_in_chunk(1);
        assert_eq!(tasks.len() as u64, n + plan.batches_in_chunk(2));
        for task in &tasks[..n as usize] {
            assert_eq!(task.len(), 2);
            assert_eq!(task[0].rows, task[1].rows);
        }
        let each = (0..n).flat_map(|k| [(1, k), (4, k)]);
        let each = each.chain((0..plan.batches_in_chunk(2)).map(|k| (2, k)));
        let got: Vec<Batch> = tasks.into_iter().flatten().collect();
        assert_eq!(got, number(&plan, each));
        assert_eq!(s.issued(), got.len() as u64);
        assert_eq!(s.rows_claimed(), s.rows(&plan));
    }
}
