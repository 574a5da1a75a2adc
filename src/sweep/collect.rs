//! The writer thread: takes the workers' evaluated batches, puts them back in batch order,
//! merges each chunk's counts and `keep = "top"` rows, and streams the rows into the chunk's
//! file through [`store::ChunkWriter`] (which encodes columns in parallel and owns the file:
//! temporary name, footer, checksums, sync, rename). It lives here rather than in `store/`
//! because what it aggregates (groups, top rows, footer counts) is the sweep's; `store/`
//! stays free of sweep types.

use std::collections::BTreeMap;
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

/// How long the writer waits for a batch before it looks whether the last file it finished
/// has its final name, to release its claim.
const IDLE: Duration = Duration::from_millis(20);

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
    let encoders =
        Encoders::with_schema(encoders, store::schema_for(plan.sampler.has_design_id()))?;
    let encoders = &encoders;
    let dir = &plan.spec.output.dir;
    let placements = &plan.spec.placements;
    let mut pending: BTreeMap<u64, Done> = BTreeMap::new();
    let mut next = 0u64;
    let mut file: Option<ChunkWriter> = None;
    // The chunk whose file is being finished, and its file.
    let mut pending_file: Option<(u64, PendingFile)> = None;
    let mut rows_by_others = 0;
    let mut chunk_groups: Vec<Group> = Vec::new();
    let new_top = || -> Vec<Best> {
        (0..2 * placements.len())
            .map(|i| Best::new(top_limit(plan, i)))
            .collect()
    };
    let mut chunk_top: Vec<Best> = new_top();
    let mut run = || -> Result<()> {
        loop {
            let done = match rx.recv_timeout(IDLE) {
                Ok(done) => done,
                Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) => {
                    // No batch for a while (the workers may be waiting for a chunk another run
                    // holds, which may be waiting for this run's last one): release the claim
                    // of a file that has its final name now, not only when the next is done.
                    if pending_file.as_ref().is_some_and(|(_, f)| f.is_finished()) {
                        let (chunk, f) = pending_file.take().expect("checked");
                        f.wait()?;
                        schedule.release(chunk);
                    }
                    continue;
                }
            };
            pending.insert(done.batch.id, done);
            while let Some(done) = pending.remove(&next) {
                if opts.stop_signal().is_some() {
                    return Ok(());
                }
                let batch = &done.batch;
                if file.is_none() {
                    let chunk = plan.chunk(batch.chunk);
                    let path = store::chunk_path(dir, chunk.material, chunk.part);
                    file = Some(ChunkWriter::create(
                        &path,
                        props.clone(),
                        chunk_metadata(plan, &chunk),
                        plan.spec.output.writer_config().row_group_rows,
                        encoders,
                    )?);
                    chunk_groups = placements
                        .iter()
                        .map(|&p| Group::new(chunk.material, p))
                        .collect();
                }
                let w = file.as_mut().expect("opened above");
                if let Some(rows) = &done.rows {
                    w.write(rows)?;
                }
                for (g, d) in chunk_groups.iter_mut().zip(&done.groups) {
                    g.merge(d);
                }
                if let Keep::Top(_) = plan.spec.output.keep {
                    for (t, d) in chunk_top.iter_mut().zip(done.top) {
                        d.into_iter().for_each(|r| t.offer(r));
                    }
                    if batch.last_in_chunk {
                        let lists = std::mem::replace(&mut chunk_top, new_top());
                        if let Some(rows) = top_rows(plan, lists) {
                            w.write(&rows)?;
                        }
                    }
                }
                if batch.last_in_chunk {
                    // Footer, sync and rename go on in the background; at most one file at
                    // a time is pending.
                    let counts = KeyValue::new(
                        dataset::META_GROUPS.into(),
                        group::groups_to_footer(&chunk_groups),
                    );
                    let finished = file.take().expect("open").finish(vec![counts])?;
                    if let Some((chunk, previous)) = pending_file.replace((batch.chunk, finished)) {
                        previous.wait()?;
                        // Its file has its final name: another run may take the claim now.
                        schedule.release(chunk);
                    }
                }
                // Chunks another run wrote are no longer this run's to show.
                let (_, others) = schedule.by_others();
                reporter.forgo(others - rows_by_others);
                rows_by_others = others;
                reporter.inc(batch.rows.end - batch.rows.start);
                next += 1;
                gate.advance(next);
            }
        }
        Ok(())
    };
    let result = run();
    // An unfinished file removes itself; the last finished one still gets its final name.
    drop(file);
    let last = pending_file
        .take()
        .map(|(chunk, f)| f.wait().map(|_| schedule.release(chunk)));
    gate.abort();
    result?;
    if let Some(last) = last {
        last?;
    }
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
