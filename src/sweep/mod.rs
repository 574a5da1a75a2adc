//! The sweep driver: every core evaluates batches; they are written strictly in index order.
//!
//! ```text
//!               next batch (atomic counter, claimed in order, at most a window ahead)
//!                     │
//!  workers 1..N ──────┴─ sample -> evaluate_many -> other placement -> count -> Arrow ─┐
//!  (rayon pool; each keeps its own design and evaluation buffers)                       │
//!                                                             bounded sync_channel ────┘
//!                                                                       v
//!  writer thread: reorder by batch number -> summary, progress -> chunk file ──> encoders 1..N
//!                                                     (each owns some columns: encode, zstd)
//!  file thread, one per chunk file: splice row groups, footer, fsync, rename
//! ```
//!
//! - **Work.** The index space is cut into fixed chunks (one file each) and the chunks into
//!   batches ([`plan`]). A [`Schedule`] lists the chunks a run writes (all of them here) and
//!   numbers their batches. Workers claim batch numbers from an atomic counter, so the
//!   batches finish roughly in order.
//! - **Bounded memory.** A worker may start batch `b` only when it is less than a window of
//!   batches ahead of the next one the writer needs ([`Gate`]). So what sits in flight, in the
//!   channel and in the reorder buffer is bounded, and memory does not grow with the sweep.
//! - **Determinism.** The writer handles batches strictly in number order, so the files are
//!   the same, byte for byte, for any number of threads.
//! - **One run per design point.** The placement changes only the train's height and length.
//!   Each design point is simulated once, and its other placement only redoes the geometry and
//!   the constraints ([`with_placement`]).
//! - **Write errors.** A write error stops the workers and removes the unfinished file. Every
//!   file that already has its final name is complete.

//! - **Durability.** Each chunk is its own file, written under a temporary name, synced and
//!   renamed; a finished file is never rewritten. Its footer records the spec hash, its index
//!   range, its counts per placement and a CRC-32 of its data, so a directory can be checked
//!   chunk by chunk ([`survey`]) and a summary rebuilt from the files alone.
//! - **Resume, shards, signals.** A run writes the chunks of its [`Shard`] (all of them
//!   without one) that are not already valid on disk; `--resume` keeps the valid ones. A stop
//!   request (SIGINT, SIGTERM) stops the workers, abandons the chunk being written (its
//!   temporary file is removed) and waits for the last finished one to reach its final name.

pub mod budget;
pub mod plan;
pub mod shard;
pub mod spec;
pub mod summary;
pub mod survey;

pub use budget::Estimate;
pub use plan::{Batch, Chunk, Plan, BATCH_ROWS};
pub use shard::Shard;
pub use spec::{Compression, Keep, SamplerSpec, Spec};
pub use summary::{Fastest, Group, Summary};
pub use survey::{survey, ChunkState, Survey};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use arrow_array::RecordBatch;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use crate::error::{Error, Result};
use crate::model::{Derived, Design, Margins, Params, Placement};
use crate::sim::{evaluate, evaluate_many, Evaluation, Status};
use crate::store::{self, dataset, ChunkWriter, Encoders, PendingFile};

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
    fn stop_signal(&self) -> Option<i32> {
        let s = self.stop.as_ref()?.load(Ordering::SeqCst);
        (s != 0).then_some(s as i32)
    }
}

/// Lets workers run at most `window` batches ahead of the writer, and stops them on an error.
#[derive(Debug)]
struct Gate {
    written: Mutex<u64>,
    cv: Condvar,
    abort: AtomicBool,
    window: u64,
}

impl Gate {
    fn new(window: u64) -> Self {
        Gate {
            written: Mutex::new(0),
            cv: Condvar::new(),
            abort: AtomicBool::new(false),
            window,
        }
    }

    /// Waits until batch `b` is inside the window; false when the sweep is aborted.
    fn enter(&self, b: u64) -> bool {
        let mut w = self.written.lock().unwrap_or_else(|e| e.into_inner());
        while b >= *w + self.window {
            if self.aborted() {
                return false;
            }
            w = self.cv.wait(w).unwrap_or_else(|e| e.into_inner());
        }
        !self.aborted()
    }

    fn advance(&self, written: u64) {
        *self.written.lock().unwrap_or_else(|e| e.into_inner()) = written;
        self.cv.notify_all();
    }

    fn abort(&self) {
        self.abort.store(true, Ordering::SeqCst);
        let _guard = self.written.lock().unwrap_or_else(|e| e.into_inner());
        self.cv.notify_all();
    }

    fn aborted(&self) -> bool {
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

/// A kept row of `keep = "top"`, ranked by (finish time, design point).
#[derive(Debug, Clone, Copy)]
struct Ranked {
    t: f64,
    j: u64,
    /// Its row in the material's index space (files list rows in this order).
    r: u64,
    e: Evaluation,
}

impl Ranked {
    fn cmp(a: &Ranked, b: &Ranked) -> std::cmp::Ordering {
        a.t.total_cmp(&b.t).then(a.j.cmp(&b.j))
    }
}

/// Keeps the `k` best of `v`.
fn keep_best(v: &mut Vec<Ranked>, k: usize) {
    if v.len() > k {
        v.select_nth_unstable_by(k, Ranked::cmp);
        v.truncate(k);
    }
}

/// One evaluated batch, on its way to the writer.
struct Done {
    batch: Batch,
    /// The kept rows (none when nothing is kept).
    rows: Option<RecordBatch>,
    /// `keep = "top"`: the batch's best feasible rows per placement.
    top: Vec<Vec<Ranked>>,
    /// Counts per placement (index into the spec's placements).
    groups: Vec<Group>,
}

/// A worker's reusable buffers.
struct Scratch {
    /// The batch's rows: (design point, placement index).
    rows: Vec<(u64, usize)>,
    /// Where each design point of the batch's range sits in `points` (`u32::MAX`: absent).
    slot: Vec<u32>,
    /// The batch's distinct design points, with the first placement of the sweep.
    points: Vec<Design>,
    /// Their evaluations.
    point_evals: Vec<Evaluation>,
    /// One evaluation per row.
    evals: Vec<Evaluation>,
    /// One design point index per row.
    ids: Vec<u64>,
    filler: Evaluation,
}

/// The evaluation of `e`'s design with another piston placement.
///
/// The placement changes the train's height and length and nothing else: mass, areas, volumes
/// and so the whole run are the same. So each design point is simulated once, and the other
/// placement only redoes the geometry and the constraints, exactly as [`evaluate`] would
/// (a test checks they agree bit for bit).
#[inline]
pub fn with_placement(params: &Params, e: &Evaluation, placement: Placement) -> Evaluation {
    if e.design.placement == placement {
        return *e;
    }
    let mut design = e.design;
    design.placement = placement;
    let derived = Derived::new(params, &design);
    let o = e.outcome;
    let margins = Margins::new(params, &design, &derived, o.max_traction_n, o.x_stop_m);
    Evaluation {
        design,
        derived,
        outcome: o,
        margins,
        violations: margins.violations(o.status == Status::Ok),
    }
}

impl Scratch {
    fn new(plan: &Plan) -> Self {
        let n = plan.batch_rows() as usize;
        Scratch {
            rows: Vec::with_capacity(n),
            slot: Vec::with_capacity(2 * n),
            points: Vec::with_capacity(n),
            point_evals: Vec::with_capacity(n),
            evals: Vec::with_capacity(n),
            ids: Vec::with_capacity(n),
            filler: evaluate(&plan.params, &Design::TABLE4, &plan.sim),
        }
    }

    fn run(&mut self, plan: &Plan, batch: Batch) -> Done {
        let placements = &plan.spec.placements;
        // The batch's rows, as (design point, placement index); their design points lie in a
        // range of at most two blocks.
        self.rows.clear();
        self.rows
            .extend(batch.rows.clone().map(|r| plan.row_index(r)));
        let jmin = self.rows.iter().map(|r| r.0).min().unwrap_or(0);
        let jmax = self.rows.iter().map(|r| r.0).max().unwrap_or(0);
        self.slot.clear();
        self.slot.resize((jmax - jmin + 1) as usize, u32::MAX);
        self.points.clear();
        for &(j, _) in &self.rows {
            let s = &mut self.slot[(j - jmin) as usize];
            if *s == u32::MAX {
                *s = self.points.len() as u32;
                self.points.push(Design::from_array(
                    plan.sampler.point(j),
                    batch.material,
                    placements[0],
                ));
            }
        }
        self.point_evals.resize(self.points.len(), self.filler);
        evaluate_many(&plan.params, &self.points, &plan.sim, &mut self.point_evals);

        let keep = plan.spec.output.keep;
        let mut groups: Vec<Group> = placements
            .iter()
            .map(|&p| Group::new(batch.material, p))
            .collect();
        let mut top: Vec<Vec<Ranked>> = Vec::new();
        if let Keep::Top(_) = keep {
            top.resize(placements.len(), Vec::new());
        }
        self.evals.clear();
        self.ids.clear();
        for (i, &(j, p)) in self.rows.iter().enumerate() {
            let point = &self.point_evals[self.slot[(j - jmin) as usize] as usize];
            let e = with_placement(&plan.params, point, placements[p]);
            groups[p].add(&e, j);
            match keep {
                Keep::All => {
                    self.evals.push(e);
                    self.ids.push(j);
                }
                Keep::Feasible if e.feasible() => {
                    self.evals.push(e);
                    self.ids.push(j);
                }
                Keep::Top(_) if e.feasible() => top[p].push(Ranked {
                    t: e.outcome.t_finish_s.unwrap_or(f64::INFINITY),
                    j,
                    r: batch.rows.start + i as u64,
                    e,
                }),
                _ => {}
            }
        }
        if let Keep::Top(k) = keep {
            for t in &mut top {
                keep_best(t, k as usize);
            }
        }
        let rows = (!self.evals.is_empty()).then(|| store::record_batch(&self.evals, &self.ids));
        Done {
            batch,
            rows,
            top,
            groups,
        }
    }
}

fn worker(
    plan: &Plan,
    schedule: &Schedule,
    next: &AtomicU64,
    gate: &Gate,
    tx: &SyncSender<Done>,
    opts: &RunOptions,
) {
    let mut scratch = Scratch::new(plan);
    let total = schedule.batches();
    loop {
        if opts.stop_signal().is_some() {
            return;
        }
        let b = next.fetch_add(1, Ordering::Relaxed);
        if b >= total || !gate.enter(b) {
            return;
        }
        let done = scratch.run(plan, schedule.batch(plan, b));
        if tx.send(done).is_err() {
            gate.abort();
            return;
        }
    }
}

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

/// Progress on stderr: a bar, or a log line every so often with the rate and the ETA of this
/// run (rows left over the mean rate so far, which is steady after the first seconds).
struct Reporter {
    bar: ProgressBar,
    log: Option<Duration>,
    total: u64,
    done: u64,
    start: Instant,
    last: Instant,
}

fn hms(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

impl Reporter {
    fn new(total: u64, progress: Progress) -> Self {
        let now = Instant::now();
        Reporter {
            bar: progress_bar(total, progress == Progress::Bar),
            log: match progress {
                Progress::Log(every) => Some(every),
                _ => None,
            },
            total,
            done: 0,
            start: now,
            last: now,
        }
    }

    fn inc(&mut self, rows: u64) {
        self.done += rows;
        self.bar.inc(rows);
        let Some(every) = self.log else { return };
        let now = Instant::now();
        if now.duration_since(self.last) < every {
            return;
        }
        self.last = now;
        let elapsed = now.duration_since(self.start).as_secs_f64();
        let rate = self.done as f64 / elapsed.max(1e-9);
        let left = (self.total - self.done.min(self.total)) as f64 / rate.max(1e-9);
        eprintln!(
            "progress: {} {:5.1}% {} of {} rows, {:.2}M rows/s, ETA {}",
            hms(elapsed),
            100.0 * self.done as f64 / self.total.max(1) as f64,
            self.done,
            self.total,
            rate / 1e6,
            hms(left)
        );
    }
}

/// The rows of chunk `chunk`'s best `k` per placement, in row order.
fn top_rows(top: &mut [Vec<Ranked>], k: u64) -> Option<RecordBatch> {
    let mut all: Vec<Ranked> = Vec::new();
    for t in top.iter_mut() {
        keep_best(t, k as usize);
        all.append(t);
    }
    all.sort_unstable_by_key(|r| r.r);
    let evals: Vec<Evaluation> = all.iter().map(|r| r.e).collect();
    let ids: Vec<u64> = all.iter().map(|r| r.j).collect();
    (!evals.is_empty()).then(|| store::record_batch(&evals, &ids))
}

#[allow(clippy::too_many_arguments)]
fn writer(
    plan: &Plan,
    schedule: &Schedule,
    rx: Receiver<Done>,
    gate: &Gate,
    props: &Arc<WriterProperties>,
    encoders: usize,
    reporter: &mut Reporter,
    opts: &RunOptions,
) -> Result<()> {
    let encoders = Encoders::new(encoders)?;
    let encoders = &encoders;
    let dir = &plan.spec.output.dir;
    let placements = &plan.spec.placements;
    let mut pending: BTreeMap<u64, Done> = BTreeMap::new();
    let mut next = 0u64;
    let mut file: Option<ChunkWriter> = None;
    let mut pending_file: Option<PendingFile> = None;
    let mut chunk_groups: Vec<Group> = Vec::new();
    let mut chunk_top: Vec<Vec<Ranked>> = vec![Vec::new(); placements.len()];
    let mut run = || -> Result<()> {
        while let Ok(done) = rx.recv() {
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
                        plan.spec.output.row_group_rows,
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
                if let Keep::Top(k) = plan.spec.output.keep {
                    for (t, d) in chunk_top.iter_mut().zip(done.top) {
                        t.extend(d);
                        if t.len() > 2 * k as usize {
                            keep_best(t, k as usize);
                        }
                    }
                    if batch.last_in_chunk {
                        if let Some(rows) = top_rows(&mut chunk_top, k) {
                            w.write(&rows)?;
                        }
                    }
                }
                if batch.last_in_chunk {
                    // Footer, sync and rename go on in the background; at most one file at
                    // a time is pending.
                    let counts = KeyValue::new(
                        dataset::META_GROUPS.into(),
                        summary::groups_to_footer(&chunk_groups),
                    );
                    let finished = file.take().expect("open").finish(vec![counts])?;
                    if let Some(previous) = pending_file.replace(finished) {
                        previous.wait()?;
                    }
                }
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
    let last = pending_file.take().map(PendingFile::wait);
    gate.abort();
    result?;
    if let Some(last) = last {
        last?;
    }
    if next != schedule.batches() {
        if let Some(signal) = opts.stop_signal() {
            return Err(Error::Interrupted {
                signal,
                done: 0,
                total: 0,
            });
        }
        return Err(Error::Input(format!(
            "the sweep stopped after {next} of {} batches",
            schedule.batches()
        )));
    }
    Ok(())
}

/// The footer metadata every file of the sweep shares.
fn shared_metadata(plan: &Plan) -> Vec<KeyValue> {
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

fn progress_bar(rows: u64, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {human_pos}/{human_len} rows, {rate}, ETA {eta}",
    )
    .expect("the template is valid")
    .with_key(
        "rate",
        |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
            let r = state.per_sec();
            let _ = if r >= 1e6 {
                write!(w, "{:.2}M rows/s", r / 1e6)
            } else {
                write!(w, "{:.0}k rows/s", r / 1e3)
            };
        },
    )
    .progress_chars("=> ");
    pb.set_style(style);
    pb
}

/// Writes `text` to `path` through a temporary file (named after this process, so that shards
/// finishing at once do not share it) and a rename.
pub fn write_atomically(path: &Path, text: &str) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, text).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// Where a shard's summary goes: `DIR.shard-I-of-N.summary.json`, beside the directory.
pub fn shard_summary_path(dir: &Path, shard: Shard) -> PathBuf {
    let whole = store::summary_path(dir);
    let name = whole
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.strip_suffix(".summary.json").unwrap_or(&name);
    whole.with_file_name(format!(
        "{stem}.shard-{}-of-{}.summary.json",
        shard.index, shard.count
    ))
}

/// The summary of `chunks` of `plan` from the footers `survey` read: counts merged in chunk
/// order. Chunks that are not valid are left out (the caller says whether that is complete).
pub fn summarize(plan: &Plan, survey: &Survey, chunks: &[u64]) -> Summary {
    let mut groups: Vec<Group> = plan
        .spec
        .materials
        .iter()
        .flat_map(|&m| plan.spec.placements.iter().map(move |&p| Group::new(m, p)))
        .collect();
    let np = plan.spec.placements.len();
    let per = plan.chunks_per_material();
    let (mut rows, mut rows_written, mut files) = (0, 0, 0);
    for &c in chunks {
        if let ChunkState::Valid(info) = &survey.states[c as usize] {
            let m = (c / per) as usize;
            for (p, g) in info.groups.iter().enumerate() {
                groups[m * np + p].merge(g);
            }
            rows += info.groups.iter().map(|g| g.designs).sum::<u64>();
            rows_written += info.rows;
            files += 1;
        }
    }
    Summary {
        name: plan.spec.name.clone(),
        sampler: plan.sampler.name(),
        seed: plan.spec.seed,
        dir: plan.spec.output.dir.clone(),
        keep: plan.spec.output.keep.name(),
        top_k: plan.spec.output.keep.top_k(),
        shard: None,
        source: "files",
        designs_per_group: plan.designs(),
        rows,
        rows_written,
        files,
        files_resumed: 0,
        rows_evaluated: 0,
        threads: 0,
        elapsed_s: 0.0,
        rows_per_s: 0.0,
        groups,
    }
}

/// A run, checked and sized, before anything is written.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Worker threads.
    pub threads: usize,
    /// The chunks of this run's share (the shard's, or all), ascending.
    pub own: Vec<u64>,
    /// Those still to write (missing or corrupt), ascending.
    pub todo: Vec<u64>,
    /// Own chunks whose file is corrupt and will be written again: id, path, why.
    pub corrupt: Vec<(u64, PathBuf, String)>,
    /// Temporary files of the run's chunks found in the directory (removed before the run when
    /// their writer is gone).
    pub stale: Vec<PathBuf>,
    /// What the run is expected to write.
    pub estimate: Estimate,
    /// Free bytes on the target's file system, and the directory measured.
    pub free: Option<(u64, PathBuf)>,
}

impl Prepared {
    /// Own chunks already valid on disk.
    pub fn resumed(&self) -> u64 {
        (self.own.len() - self.todo.len()) as u64
    }

    /// The corrupt files the run will replace, a line each (printed even when quiet).
    pub fn warnings(&self) -> String {
        self.corrupt
            .iter()
            .map(|(_, path, why)| {
                format!(
                    "warning: {} is corrupt ({why}); it will be written again\n",
                    path.display()
                )
            })
            .collect()
    }

    /// What the run is about to do, in a few lines (with [`Prepared::warnings`]).
    pub fn describe(&self, plan: &Plan, opts: &RunOptions) -> String {
        let rows: u64 = self
            .todo
            .iter()
            .map(|&c| {
                let r = plan.chunk(c).rows;
                r.end - r.start
            })
            .sum();
        let mut s = format!(
            "sweep {:?}: {} rows in {} chunk files{}; ",
            plan.spec.name,
            plan.rows(),
            plan.chunks(),
            opts.shard
                .map(|sh| format!(", shard {sh} takes {} of them", self.own.len()))
                .unwrap_or_default()
        );
        if self.resumed() > 0 {
            s.push_str(&format!(
                "{} already valid on disk, {} to write ({rows} rows)",
                self.resumed(),
                self.todo.len()
            ));
        } else {
            s.push_str(&format!("{} to write ({rows} rows)", self.todo.len()));
        }
        s.push_str(&format!(" on {} threads\n", self.threads));
        s.push_str(&self.warnings());
        let e = &self.estimate;
        s.push_str(&format!(
            "expected output: {} ({} rows x {:.0} B/row + {} files{})",
            budget::human_bytes(e.bytes),
            e.rows,
            e.bytes_per_row,
            e.files,
            if e.feasible_rate.is_nan() {
                String::new()
            } else {
                format!(
                    "; the pilot found {:.2}% of designs feasible",
                    100.0 * e.feasible_rate
                )
            }
        ));
        if let Some((free, at)) = &self.free {
            s.push_str(&format!(
                "; {} free on {}",
                budget::human_bytes(*free),
                at.display()
            ));
        }
        s.push('\n');
        s
    }
}

/// The error of a run that a stop request ended: how many of its chunks are complete on disk
/// (read from their footers).
fn interrupted(plan: &Plan, own: &[u64], opts: &RunOptions) -> Error {
    let done = survey::survey(plan, &plan.spec.output.dir, &|_| false, &|| false)
        .map(|s| {
            own.iter()
                .filter(|&&c| s.states[c as usize].is_valid())
                .count() as u64
        })
        .unwrap_or(0);
    Error::Interrupted {
        signal: opts.stop_signal().unwrap_or(2),
        done,
        total: own.len() as u64,
    }
}

fn thread_count(opts: &RunOptions) -> Result<usize> {
    match opts.threads {
        Some(0) => Err(Error::Input(
            "--threads 0: give at least 1 worker thread".into(),
        )),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// Checks the output directory against the plan and sizes the run; writes nothing.
///
/// Refused: a directory that is not a dataset or holds a different sweep (with the keys that
/// differ); without `resume`, a directory that already holds any of the run's chunks; an
/// expected output larger than the free space, unless `force`.
pub fn prepare(plan: &Plan, opts: &RunOptions) -> Result<Prepared> {
    let threads = thread_count(opts)?;
    let dir = &plan.spec.output.dir;
    let owns = |id: u64| opts.shard.map_or(true, |s| s.owns(id));
    let own: Vec<u64> = match opts.shard {
        Some(s) => s.chunks(plan),
        None => (0..plan.chunks()).collect(),
    };
    // Checking a big dataset's data takes a while: a stop request ends it.
    let survey = survey::survey(plan, dir, &|id| opts.resume && owns(id), &|| {
        opts.stop_signal().is_some()
    })
    .map_err(|e| match e {
        Error::Interrupted { .. } => interrupted(plan, &own, opts),
        e => e,
    })?;
    let present: Vec<u64> = own
        .iter()
        .copied()
        .filter(|&c| survey.states[c as usize] != ChunkState::Missing)
        .collect();
    if !opts.resume && !present.is_empty() {
        return Err(Error::File {
            path: dir.clone(),
            message: format!(
                "the output directory already holds {} of this run's {} chunk files (chunks \
                 {}); pass --resume to keep the valid ones and write only what is missing, or \
                 remove the directory, or choose another --out",
                present.len(),
                own.len(),
                survey::ranges(&present)
            ),
        });
    }
    let todo: Vec<u64> = own
        .iter()
        .copied()
        .filter(|&c| !survey.states[c as usize].is_valid())
        .collect();
    let stale = survey
        .stale
        .iter()
        .filter(|(id, _)| owns(*id))
        .map(|(_, p)| p.clone())
        .collect();
    let corrupt = todo
        .iter()
        .filter_map(|&c| match &survey.states[c as usize] {
            ChunkState::Corrupt { path, reason } => Some((c, path.clone(), reason.clone())),
            _ => None,
        })
        .collect();
    let estimate = budget::estimate(plan, &todo);
    let free = budget::free_space(dir);
    if let Some((bytes, at)) = &free {
        if estimate.bytes > *bytes && !opts.force {
            return Err(Error::File {
                path: dir.clone(),
                message: format!(
                    "the sweep is expected to write {} ({} rows x {:.0} B/row + {} files), more \
                     than the {} free on {}; free some space, keep fewer rows (output.keep = \
                     \"feasible\" or \"top\"), choose another --out, or pass --force to start \
                     anyway",
                    budget::human_bytes(estimate.bytes),
                    estimate.rows,
                    estimate.bytes_per_row,
                    estimate.files,
                    budget::human_bytes(*bytes),
                    at.display()
                ),
            });
        }
    }
    Ok(Prepared {
        threads,
        own,
        todo,
        corrupt,
        stale,
        estimate,
        free,
    })
}

/// Runs a prepared sweep: writes the missing chunks on a pool of worker threads, then the
/// summary of the run's share (`DIR.summary.json`, or `DIR.shard-I-of-N.summary.json` for a
/// shard; a shard that completes the dataset writes `DIR.summary.json` too), and returns it.
pub fn execute(plan: &Plan, prepared: &Prepared, opts: &RunOptions) -> Result<Summary> {
    let threads = prepared.threads;
    let dir = plan.spec.output.dir.clone();
    for &m in &plan.spec.materials {
        let p = store::partition_dir(&dir, m);
        std::fs::create_dir_all(&p).map_err(|e| Error::File {
            path: p.clone(),
            message: format!(
                "cannot create the dataset directory ({e}); choose another --out or output.dir"
            ),
        })?;
    }
    // Temporary files of this run's chunks whose writer is gone (a run that was stopped or
    // killed) are removed; one that a live process holds locked (another run of the same
    // chunks) is left alone.
    for path in &prepared.stale {
        store::writer::remove_if_stale(path)?;
    }

    let schedule = Schedule::new(plan, prepared.todo.clone());
    let start = Instant::now();
    if schedule.batches() > 0 {
        pipeline(plan, &schedule, threads, opts).map_err(|e| match e {
            Error::Interrupted { .. } => interrupted(plan, &prepared.own, opts),
            other => Error::File {
                path: dir.clone(),
                message: format!(
                    "the sweep stopped: {other}; every part-*.parquet file left is complete, \
                     the unfinished one was removed; fix the cause and run again with --resume"
                ),
            },
        })?;
    }
    let elapsed = start.elapsed().as_secs_f64();

    // The summary comes from the footers, as `trainsweep summary` would rebuild it.
    let after = survey::survey(plan, &dir, &|_| false, &|| false)?;
    if let Some(&bad) = prepared
        .own
        .iter()
        .find(|&&c| !after.states[c as usize].is_valid())
    {
        return Err(Error::File {
            path: dir.clone(),
            message: format!(
                "chunk {bad} does not validate after it was written ({:?}); run again with \
                 --resume",
                after.states[bad as usize]
            ),
        });
    }
    let rows_evaluated = schedule.rows(plan);
    let mut summary = summarize(plan, &after, &prepared.own);
    summary.source = "run";
    summary.shard = opts.shard.map(|s| s.to_string());
    summary.files_resumed = prepared.resumed();
    summary.rows_evaluated = rows_evaluated;
    summary.threads = threads;
    summary.elapsed_s = elapsed;
    summary.rows_per_s = if elapsed > 0.0 {
        rows_evaluated as f64 / elapsed
    } else {
        0.0
    };
    match opts.shard {
        None => write_atomically(&store::summary_path(&dir), &summary.to_json())?,
        Some(s) => {
            write_atomically(&shard_summary_path(&dir, s), &summary.to_json())?;
            if after.complete() {
                let all: Vec<u64> = (0..plan.chunks()).collect();
                let whole = summarize(plan, &after, &all);
                write_atomically(&store::summary_path(&dir), &whole.to_json())?;
            }
        }
    }
    Ok(summary)
}

/// The plan of the sweep a dataset directory holds, from the spec and model in its files'
/// footers (the first one that reads), with `dir` as its output directory.
pub fn plan_of_dataset(dir: &Path) -> Result<Plan> {
    let listing = store::list(dir)?;
    if listing.files.is_empty() {
        return Err(Error::File {
            path: dir.to_path_buf(),
            message: "holds no chunk files (material=*/part-*.parquet); check the path, or pass \
                      --spec with the sweep's spec to list what it should hold"
                .into(),
        });
    }
    for (_, _, path) in &listing.files {
        let Ok(footer) = store::read_footer(path) else {
            continue;
        };
        let (Some(spec), Some(model)) = (
            footer.get(dataset::META_SPEC),
            footer.get(dataset::META_MODEL),
        ) else {
            continue;
        };
        let mut spec = Spec::from_toml(path, spec)?;
        spec.output.dir = dir.to_path_buf();
        let params = Params::from_toml(path, model)?;
        let mut plan = Plan::new(spec, params, true)?;
        if let Some(v) = footer.get(dataset::META_VERSION) {
            plan.engine_version = v.to_string();
        }
        return Ok(plan);
    }
    Err(Error::File {
        path: dir.to_path_buf(),
        message: "no chunk file has a readable trainsweep footer, so the sweep it should hold is \
                  unknown; pass --spec with the sweep's spec"
            .into(),
    })
}

/// Checks, sizes and runs the sweep ([`prepare`], then [`execute`]).
pub fn run(plan: &Plan, opts: &RunOptions) -> Result<Summary> {
    let prepared = prepare(plan, opts)?;
    execute(plan, &prepared, opts)
}

/// Evaluates and writes `schedule`'s chunks.
fn pipeline(plan: &Plan, schedule: &Schedule, threads: usize, opts: &RunOptions) -> Result<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("trainsweep-worker-{i}"))
        .build()
        .map_err(|e| Error::Input(format!("cannot start {threads} worker threads: {e}")))?;
    let props = Arc::new(store::properties(
        plan.spec.output.compression,
        shared_metadata(plan),
    )?);
    // As many encoders as workers (encoding costs about as much as the kernel), at most one
    // per column.
    let encoders = threads.min(store::schema().fields().len());
    let mut reporter = Reporter::new(schedule.rows(plan), opts.progress);
    let window = 2 * threads as u64 + 4;
    let gate = Gate::new(window);
    let next = AtomicU64::new(0);
    let (tx, rx) = sync_channel::<Done>(window as usize);

    let written = std::thread::scope(|s| {
        let reporter = &mut reporter;
        let writer = std::thread::Builder::new()
            .name("trainsweep-writer".into())
            .spawn_scoped(s, || {
                writer(plan, schedule, rx, &gate, &props, encoders, reporter, opts)
            })
            .map_err(|e| Error::Input(format!("cannot start the writer thread: {e}")))?;
        let tx = tx; // moved in, so that it is dropped even if a worker panics
        pool.broadcast(|_| {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                worker(plan, schedule, &next, &gate, &tx, opts)
            }));
            if let Err(panic) = r {
                gate.abort();
                std::panic::resume_unwind(panic);
            }
        });
        drop(tx);
        writer
            .join()
            .unwrap_or_else(|_| Err(Error::Input("the writer thread panicked".into())))
    });
    match &written {
        Ok(_) => reporter.bar.finish_and_clear(),
        Err(_) => reporter.bar.abandon(),
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Bounds, Material};
    use crate::sample::Lhs;
    use crate::sim::SimOptions;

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

    #[test]
    fn switching_the_placement_gives_exactly_what_evaluate_gives() {
        let params = Params::default();
        let opts = SimOptions::default();
        let lhs = Lhs::new(3000, 5, &Bounds::default());
        for j in 0..3000 {
            let m = Material::ALL[j as usize % 7];
            let d = Design::from_array(lhs.point(j), m, Placement::Behind);
            let behind = evaluate(&params, &d, &opts);
            for p in Placement::ALL {
                let mut dp = d;
                dp.placement = p;
                assert_eq!(
                    with_placement(&params, &behind, p),
                    evaluate(&params, &dp, &opts)
                );
            }
        }
    }
}
