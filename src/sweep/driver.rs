//! The driver: [`prepare`] checks the output directory against the plan and sizes the run;
//! [`execute`] runs the pipeline (workers -> writer thread -> chunk files) and writes the
//! summary from the footers; [`run`] does both.

use std::path::{Path, PathBuf};
use std::sync::mpsc::sync_channel;
use std::sync::Arc;
use std::time::Instant;

use super::budget::{self, Estimate};
use super::claim;
use super::collect::{shared_metadata, writer};
use super::options::{Progress, RunOptions};
use super::plan::Plan;
use super::progress::Reporter;
use super::schedule::{Gate, Schedule};
use super::spec::Spec;
use super::summary::{shard_summary_path, summarize, Summary};
use super::survey::{self, ChunkState};
use super::worker::{worker, Done};
use crate::error::{Error, Result};
use crate::model::Params;
use crate::observe::{Observer, Quiet};
use crate::store::{self, dataset};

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
            "sweep {:?}: {} rows in {} chunk files ({} per material){}; ",
            plan.spec.name,
            super::summary::thousands(plan.rows()),
            plan.chunks(),
            plan.chunks_per_material(),
            opts.shard
                .map(|sh| format!(", shard {sh} takes {} of them", self.own.len()))
                .unwrap_or_default()
        );
        if self.resumed() > 0 {
            s.push_str(&format!(
                "{} already valid on disk, {} to write ({} rows)",
                self.resumed(),
                self.todo.len(),
                super::summary::thousands(rows)
            ));
        } else {
            s.push_str(&format!(
                "{} to write ({} rows)",
                self.todo.len(),
                super::summary::thousands(rows)
            ));
        }
        s.push_str(&format!(" on {} threads\n", self.threads));
        s.push_str(&self.warnings());
        let e = &self.estimate;
        s.push_str(&format!(
            "expected output: {} ({} rows x {:.0} B/row + {} files{})",
            budget::human_bytes(e.bytes),
            super::summary::thousands(e.rows),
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
    check_output_paths(dir, opts)?;
    let owns = |id: u64| opts.shard.is_none_or(|s| s.owns(plan, id));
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
                     than the {} free on {}; free some space, keep fewer rows ({}), choose \
                     another --out, or pass --force to start anyway",
                    budget::human_bytes(estimate.bytes),
                    super::summary::thousands(estimate.rows),
                    estimate.bytes_per_row,
                    estimate.files,
                    budget::human_bytes(*bytes),
                    at.display(),
                    match plan.spec.output.keep {
                        super::spec::Keep::All => "output.keep = \"feasible\" or \"top\"",
                        super::spec::Keep::Feasible => "output.keep = \"top\", or fewer samples",
                        super::spec::Keep::Top(_) => "a smaller output.top_k, or fewer samples",
                    }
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

/// The output directory can be one (it is a directory, or the nearest existing path above it
/// is), and the summary files beside it are not directories: checked before any work, so a
/// long sweep does not fail at its end.
fn check_output_paths(dir: &Path, opts: &RunOptions) -> Result<()> {
    let refuse = |path: &Path, message: String| Error::File {
        path: path.to_path_buf(),
        message,
    };
    if dir.exists() && !dir.is_dir() {
        return Err(refuse(
            dir,
            "is a file, not a directory, so the sweep cannot be written there; pass another \
             --out (or output.dir)"
                .into(),
        ));
    }
    if let Some(file) = dir.ancestors().skip(1).find(|a| a.exists() && !a.is_dir()) {
        return Err(refuse(
            dir,
            format!(
                "cannot be created: {} is a file, not a directory; pass another --out (or \
                 output.dir)",
                file.display()
            ),
        ));
    }
    let mut summaries = vec![store::summary_path(dir)];
    if let Some(s) = opts.shard {
        summaries.push(shard_summary_path(dir, s));
    }
    for path in summaries {
        if path.is_dir() {
            return Err(refuse(
                &path,
                "is a directory, where the sweep writes its summary; move it away, or pass \
                 another --out (or output.dir)"
                    .into(),
            ));
        }
    }
    Ok(())
}

/// Runs a prepared sweep: writes the missing chunks on a pool of worker threads, then the
/// summary of the run's share (`DIR.summary.json`, or `DIR.shard-I-of-N.summary.json` for a
/// shard; a shard that completes the dataset writes `DIR.summary.json` too), and returns it.
pub fn execute(plan: &Plan, prepared: &Prepared, opts: &RunOptions) -> Result<Summary> {
    execute_observed(plan, prepared, opts, &Quiet)
}

/// [`execute`], telling `obs` the rows as they are written ([`Observer::work`]).
fn execute_observed(
    plan: &Plan,
    prepared: &Prepared,
    opts: &RunOptions,
    obs: &dyn Observer,
) -> Result<Summary> {
    let threads = prepared.threads;
    let dir = plan.spec.output.dir.clone();
    std::fs::create_dir_all(&dir).map_err(|e| Error::File {
        path: dir.clone(),
        message: format!(
            "cannot create the output directory ({e}); pass a writable --out (or output.dir)"
        ),
    })?;
    for &m in &plan.spec.materials {
        let p = store::partition_dir(&dir, m);
        std::fs::create_dir_all(&p).map_err(|e| Error::File {
            path: p.clone(),
            message: format!(
                "cannot create the dataset directory ({e}); choose another --out or output.dir"
            ),
        })?;
    }
    // Temporary files and claims of this run's chunks whose writer is gone (a run that was
    // stopped or killed) are removed; one that a live process holds locked (another run of the
    // same chunks) is left alone.
    // A claim on a chunk still to write is left to the schedule, which takes it over and says
    // whose it was.
    let to_claim: std::collections::BTreeSet<PathBuf> = prepared
        .todo
        .iter()
        .map(|&c| {
            let chunk = plan.chunk(c);
            claim::claim_path(&store::chunk_path(&dir, chunk.material, chunk.part))
        })
        .collect();
    for path in prepared.stale.iter().filter(|p| !to_claim.contains(*p)) {
        store::writer::remove_if_stale(path)?;
    }

    let schedule = Schedule::new(plan, prepared.todo.clone());
    let start = Instant::now();
    if !prepared.todo.is_empty() {
        pipeline(plan, &schedule, threads, opts, obs).map_err(|e| match e {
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
        // A stop that came while the last batches were handed out can end the pipeline
        // without an error of its own: the chunks it left unwritten make it a stopped run.
        if opts.stop_signal().is_some() {
            return Err(interrupted(plan, &prepared.own, opts));
        }
        return Err(Error::File {
            path: dir.clone(),
            message: format!(
                "chunk {bad} does not validate after it was written ({:?}); run again with \
                 --resume",
                after.states[bad as usize]
            ),
        });
    }
    let rows_evaluated = schedule.rows_claimed();
    let mut summary = summarize(plan, &after, &prepared.own);
    summary.source = "run";
    summary.shard = opts.shard.map(|s| s.to_string());
    summary.files_resumed = prepared.resumed();
    summary.files_by_other_runs = schedule.by_others().0;
    summary.rows_evaluated = rows_evaluated;
    summary.threads = threads;
    summary.elapsed_s = elapsed;
    summary.rows_per_s = if elapsed > 0.0 {
        rows_evaluated as f64 / elapsed
    } else {
        0.0
    };
    match opts.shard {
        None => summary.write(&store::summary_path(&dir))?,
        Some(s) => {
            summary.write(&shard_summary_path(&dir, s))?;
            if after.complete() {
                let all: Vec<u64> = (0..plan.chunks()).collect();
                let whole = summarize(plan, &after, &all);
                whole.write(&store::summary_path(&dir))?;
                // This run finished it only if it wrote something: a rerun of a done shard
                // did not (two shards finishing together may both say so).
                summary.completed_dataset = rows_evaluated > 0;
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

/// Checks, sizes and runs the sweep (`prepare`, then `execute`).
pub fn run(plan: &Plan, opts: &RunOptions) -> Result<Summary> {
    let prepared = prepare(plan, opts)?;
    execute(plan, &prepared, opts)
}

/// Checks, sizes and runs the sweep as [`run`] does, with `obs`: what will run (or, without
/// progress, only the warnings) goes to [`Observer::note`] first, the rows written to
/// [`Observer::work`], and its [`Observer::stop_flag`] stops the run unless `opts` has a flag.
pub fn run_observed(plan: &Plan, opts: &RunOptions, obs: &dyn Observer) -> Result<Summary> {
    let opts = &RunOptions {
        stop: opts.stop.clone().or_else(|| obs.stop_flag()),
        ..opts.clone()
    };
    let prepared = prepare(plan, opts)?;
    obs.note(&if opts.progress == Progress::Hidden {
        prepared.warnings()
    } else {
        prepared.describe(plan, opts)
    });
    execute_observed(plan, &prepared, opts, obs)
}

/// Evaluates and writes `schedule`'s chunks.
fn pipeline(
    plan: &Plan,
    schedule: &Schedule,
    threads: usize,
    opts: &RunOptions,
    obs: &dyn Observer,
) -> Result<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("trainsweep-worker-{i}"))
        .build()
        .map_err(|e| Error::Input(format!("cannot start {threads} worker threads: {e}")))?;
    let props = Arc::new(store::properties(
        &plan.spec.output.writer_config(),
        shared_metadata(plan),
    )?);
    // As many encoders as workers (encoding costs about as much as the kernel), at most one
    // per column.
    let encoders = threads.min(store::schema().fields().len());
    let mut reporter = Reporter::new(schedule.rows(plan), opts.progress, obs);
    // A task is one batch of each of its chunks.
    let window = (2 * threads as u64 + 4) * plan.task_chunks() as u64;
    let gate = Gate::new(window);
    let (tx, rx) = sync_channel::<Done>(window as usize);
    let say = reporter.sayer();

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
                worker(plan, schedule, &gate, &tx, opts, &say)
            }));
            if let Err(panic) = r {
                gate.abort();
                std::panic::resume_unwind(panic);
            }
        });
        drop(tx);
        writer
            .join()
            .unwrap_or_else(|_| Err(Error::Internal("the writer thread panicked".into())))
    });
    match &written {
        Ok(_) => reporter.bar.finish_and_clear(),
        Err(_) => reporter.bar.abandon(),
    }
    written
}
