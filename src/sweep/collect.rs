//! The writer thread: takes the workers' evaluated batches, puts them back in batch order,
//! merges each chunk's counts and `keep = "top"` rows, and streams the rows into the chunk's
//! file through [`store::ChunkWriter`] (which encodes columns in parallel and owns the file:
//! temporary name, footer, checksums, sync, rename). It lives here rather than in `store/`
//! because what it aggregates (groups, top rows, footer counts) is the sweep's; `store/`
//! stays free of sweep types.

use std::collections::{BTreeMap, VecDeque};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

use arrow_array::RecordBatch;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use super::group::{self, Group};
use super::options::RunOptions;
use super::plan::{Chunk, Plan};
use super::progress::Reporter;
use super::schedule::{Gate, Schedule};
use super::spec::Keep;
use super::worker::{top_limit, Best, Done, Ranked};
use crate::error::{Error, Result};
use crate::sim::Evaluation;
use crate::store::{self, dataset, ChunkWriter, Encoders, PendingFile};

fn chunk_metadata(plan: &Plan, chunk: &Chunk) -> Vec<KeyValue> {
    vec![
        KeyValue::new(
            dataset::META_MATERIAL.into(),
            chunk.material.name().to_string(),
        ),
        KeyValue::new(dataset::META_CHUNK.into(), chunk.part.to_string()),
        KeyValue::new(
            dataset::META_INDEX_RANGE.into(),
            format!("{}..{}", chunk.index.start, chunk.index.end),
        ),
        KeyValue::new(
            "trainsweep.rows_evaluated".into(),
            (chunk.index.end - chunk.index.start).to_string(),
        ),
        KeyValue::new(
            "trainsweep.block_points".into(),
            plan.block_points().to_string(),
        ),
        KeyValue::new(
            "trainsweep.placements".into(),
            plan.spec
                .placements
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(","),
        ),
    ]
}

/// The rows a chunk keeps with `keep = "top"` (its best per placement, and its least
/// infeasible ones when `infeasible_k` is set), in row order.
fn top_rows(plan: &Plan, top: Vec<Best>) -> Option<RecordBatch> {
    let mut all: Vec<Ranked> = top.into_iter().flat_map(Best::into_rows).collect();
    all.sort_unstable_by_key(|r| r.r);
    let evals: Vec<Evaluation> = all.iter().map(|r| r.e).collect();
    let ids: Vec<u64> = all.iter().map(|r| r.j).collect();
    (!evals.is_empty()).then(|| super::worker::rows_of(plan, &evals, &ids))
}

/// How long the writer waits for a batch before it looks whether the files it finished have
/// their final names, to release their claims.
const IDLE: Duration = Duration::from_millis(20);

/// A chunk whose file is open: the file, and its counts and `keep = "top"` lists so far.
struct Open<'e> {
    file: ChunkWriter<'e>,
    groups: Vec<Group>,
    top: Vec<Best>,
}

/// The files being written. One at a time, or when the plan shares its points one for each
/// material, each with its own encoders (a file's row group is encoded while it is open).
struct Files<'e> {
    encoders: &'e [Encoders],
    open: BTreeMap<u64, Open<'e>>,
    /// Finished files whose footer, sync and rename go on in the background, oldest first;
    /// at most one a slot.
    pending: VecDeque<(u64, PendingFile)>,
}

impl<'e> Files<'e> {
    /// The open file of `chunk`, opened with its counts and lists when it is not yet.
    fn of(
        &mut self,
        plan: &Plan,
        chunk: u64,
        props: &Arc<WriterProperties>,
    ) -> Result<&mut Open<'e>> {
        if !self.open.contains_key(&chunk) {
            let c = plan.chunk(chunk);
            // Open files hold distinct materials (at most one file a material is open).
            let slot = (chunk / plan.chunks_per_material()) as usize % plan.task_chunks();
            let path = store::chunk_path(&plan.spec.output.dir, c.material, c.part);
            let file = ChunkWriter::create(
                &path,
                props.clone(),
                chunk_metadata(plan, &c),
                plan.spec.output.writer_config().row_group_rows,
                &self.encoders[slot],
            )?;
            let placements = &plan.spec.placements;
            let groups = placements
                .iter()
                .map(|&p| Group::new(c.material, p))
                .collect();
            self.open.insert(
                chunk,
                Open {
                    file,
                    groups,
                    top: new_top(plan),
                },
            );
        }
        Ok(self.open.get_mut(&chunk).expect("opened above"))
    }

    /// Finishes the file of `chunk`: it goes on in the background, and the oldest pending
    /// file beyond one a slot is waited for, and its claim released.
    fn finish(&mut self, chunk: u64, schedule: &Schedule) -> Result<()> {
        let open = self.open.remove(&chunk).expect("written to");
        let counts = KeyValue::new(
            dataset::META_GROUPS.into(),
            group::groups_to_footer(&open.groups),
        );
        self.pending
            .push_back((chunk, open.file.finish(vec![counts])?));
        while self.pending.len() > self.encoders.len() {
            self.release_oldest(schedule)?;
        }
        Ok(())
    }

    /// Waits for the oldest pending file; once it has its final name, another run may take
    /// its claim.
    fn release_oldest(&mut self, schedule: &Schedule) -> Result<()> {
        let (chunk, f) = self.pending.pop_front().expect("pending");
        f.wait()?;
        schedule.release(chunk);
        Ok(())
    }

    /// Releases the claims of the pending files that have their final names.
    fn release_finished(&mut self, schedule: &Schedule) -> Result<()> {
        while self.pending.front().is_some_and(|(_, f)| f.is_finished()) {
            self.release_oldest(schedule)?;
        }
        Ok(())
    }
}

fn new_top(plan: &Plan) -> Vec<Best> {
    (0..2 * plan.spec.placements.len())
        .map(|i| Best::new(top_limit(plan, i)))
        .collect()
}

/// Adds one evaluated batch to its chunk's file, and finishes the file at its last batch.
fn write_batch(
    plan: &Plan,
    files: &mut Files<'_>,
    done: Done,
    props: &Arc<WriterProperties>,
    schedule: &Schedule,
) -> Result<()> {
    let batch = &done.batch;
    let open = files.of(plan, batch.chunk, props)?;
    if let Some(rows) = &done.rows {
        open.file.write(rows)?;
    }
    for (g, d) in open.groups.iter_mut().zip(&done.groups) {
        g.merge(d);
    }
    if let Keep::Top(_) = plan.spec.output.keep {
        for (t, d) in open.top.iter_mut().zip(done.top) {
            d.into_iter().for_each(|r| t.offer(r));
        }
        if batch.last_in_chunk {
            let lists = std::mem::replace(&mut open.top, new_top(plan));
            if let Some(rows) = top_rows(plan, lists) {
                open.file.write(&rows)?;
            }
        }
    }
    if batch.last_in_chunk {
        files.finish(batch.chunk, schedule)?;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn writer(
    plan: &Plan,
    schedule: &Schedule,
    rx: Receiver<Done>,
    gate: &Gate,
    props: &Arc<WriterProperties>,
    encoders: usize,
    reporter: &mut Reporter<'_>,
    opts: &RunOptions,
) -> Result<()> {
    let slots = plan.task_chunks();
    let schema = store::schema_for(plan.sampler.has_design_id());
    let encoders: Vec<Encoders> = (0..slots)
        .map(|_| Encoders::with_schema(encoders, schema.clone()))
        .collect::<Result<_>>()?;
    let mut files = Files {
        encoders: &encoders,
        open: BTreeMap::new(),
        pending: VecDeque::new(),
    };
    let mut pending: BTreeMap<u64, Done> = BTreeMap::new();
    let mut next = 0u64;
    let mut rows_by_others = 0;
    let mut run = || -> Result<()> {
        loop {
            let done = match rx.recv_timeout(IDLE) {
                Ok(done) => done,
                Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) => {
                    // No batch for a while (the workers may be waiting for a chunk another run
                    // holds, which may be waiting for this run's last one): release the claims
                    // of files that have their final names now, not only when the next is done.
                    files.release_finished(schedule)?;
                    continue;
                }
            };
            pending.insert(done.batch.id, done);
            while let Some(done) = pending.remove(&next) {
                if opts.stop_signal().is_some() {
                    return Ok(());
                }
                let rows = done.batch.rows.end - done.batch.rows.start;
                write_batch(plan, &mut files, done, props, schedule)?;
                // Chunks another run wrote are no longer this run's to show.
                let (_, others) = schedule.by_others();
                reporter.forgo(others - rows_by_others);
                rows_by_others = others;
                reporter.inc(rows);
                next += 1;
                gate.advance(next);
            }
        }
        Ok(())
    };
    let result = run();
    // Unfinished files remove themselves; the finished ones still get their final names.
    files.open.clear();
    let mut last = Ok(());
    while !files.pending.is_empty() {
        if let Err(e) = files.release_oldest(schedule) {
            last = last.and(Err(e));
        }
    }
    gate.abort();
    result?;
    last?;
    if let Some(e) = schedule.take_error() {
        return Err(e);
    }
    if next != schedule.issued() {
        if let Some(signal) = opts.stop_signal() {
            return Err(Error::Interrupted {
                signal,
                done: 0,
                total: 0,
            });
        }
        return Err(Error::Input(format!(
            "the sweep stopped after {next} of {} batches",
            schedule.issued()
        )));
    }
    Ok(())
}

/// The footer metadata every file of the sweep shares.
pub(crate) fn shared_metadata(plan: &Plan) -> Vec<KeyValue> {
    let id = plan.identity();
    vec![
        KeyValue::new(dataset::META_VERSION.into(), id.version.clone()),
        KeyValue::new(dataset::META_SPEC_HASH.into(), id.hash()),
        KeyValue::new(
            dataset::META_SAMPLER.into(),
            plan.sampler.name().to_string(),
        ),
        KeyValue::new(dataset::META_SEED.into(), plan.spec.seed.to_string()),
        KeyValue::new(dataset::META_SPEC.into(), id.spec),
        KeyValue::new(dataset::META_MODEL.into(), id.model),
    ]
}
