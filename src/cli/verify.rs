//! `trainsweep verify DIR` and `trainsweep summary DIR`: what a dataset directory holds.
//!
//! `verify` checks every chunk of the sweep the directory holds (the spec and model come from
//! the files' footers, or from `--spec`): present and valid (footer, identity, counts, row
//! count and the CRC-32 of the data), missing, or corrupt. Exit 0 only when every chunk is
//! valid, 1 when some are missing or corrupt, 2 when the directory cannot be read or holds a
//! different sweep.
//!
//! `summary` rebuilds the per-material summary from the footers alone (they carry each
//! chunk's counts, whatever rows the files keep), writes `DIR.summary.json` when the dataset
//! is complete, and exits 1 when it is not.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use serde_json::json;
use trainsweep::sweep::{self, survey, ChunkState, Plan, Spec};
use trainsweep::{store, Params};

/// The dataset and, optionally, the spec it should hold.
#[derive(Debug, clap::Args)]
pub struct Dataset {
    /// The dataset directory (the union of shards, or one shard's share of it).
    pub dir: PathBuf,

    /// Use this spec instead of the one in the files' footers (needed when no file is
    /// readable).
    #[arg(long, value_name = "SPEC")]
    pub spec: Option<PathBuf>,

    /// Model file that goes with --spec.
    #[arg(long, value_name = "FILE", requires = "spec")]
    pub model: Option<PathBuf>,
}

/// Flags of `trainsweep verify`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Exit codes: 0 every chunk is present and valid, 1 some are missing or corrupt, 2 the directory \
cannot be read or holds a different sweep.")]
pub struct VerifyArgs {
    #[command(flatten)]
    pub dataset: Dataset,

    /// Check footers only, not the data checksums (does not read the files whole).
    #[arg(long)]
    pub quick: bool,

    /// Print the canonical spec the dataset was made with (to resume it) and exit.
    #[arg(long, conflicts_with = "print_model")]
    pub print_spec: bool,

    /// Print the model the dataset was made with (a model file for --model) and exit.
    #[arg(long)]
    pub print_model: bool,

    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `trainsweep summary`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR.summary.json when the dataset is complete.

Exit codes: 0 the dataset is complete, 1 it is not (the counts so far are printed), 2 the \
directory cannot be read or holds a different sweep.")]
pub struct SummaryArgs {
    #[command(flatten)]
    pub dataset: Dataset,

    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The plan of the sweep `d` should hold, after checking that its directory exists.
fn plan(command: &str, d: &Dataset) -> anyhow::Result<Plan> {
    if !d.dir.is_dir() {
        anyhow::bail!(
            "no such directory; give the dataset directory a sweep wrote (its --out or \
             output.dir)"
        );
    }
    let sweep_of_run = d.dir.join("sweep");
    if sweep_of_run.is_dir() && d.dir.join("report.md").is_file() {
        anyhow::bail!(
            "this is the output of `trainsweep run`, not a dataset: its sweep's dataset is \
             {} (`trainsweep {command} {}`)",
            sweep_of_run.display(),
            sweep_of_run.display()
        );
    }
    let (dir, spec, model) = (&d.dir, d.spec.as_deref(), d.model.as_deref());
    let plan = match spec {
        Some(path) => {
            let params = match model {
                Some(m) => super::given(Params::from_file(m), "--model")?,
                None => Params::default(),
            };
            let mut spec = super::given(Spec::from_file(path), "--spec")?;
            spec.output.dir = dir.to_path_buf();
            let mut plan = Plan::new(spec, params, true)?;
            // The file settings do not change the data: check it against the dataset's.
            sweep::adopt_file_settings(&mut plan)?;
            plan
        }
        None => sweep::plan_of_dataset(dir)?,
    };
    Ok(plan)
}

/// `material=pvc/part-00003.parquet`, relative to the dataset.
fn chunk_name(plan: &Plan, id: u64) -> String {
    let c = plan.chunk(id);
    format!("material={}/part-{:05}.parquet", c.material.name(), c.part)
}

pub fn verify(args: VerifyArgs) -> anyhow::Result<ExitCode> {
    let dir = &args.dataset.dir;
    let plan =
        plan("verify", &args.dataset).with_context(|| format!("verify {}", dir.display()))?;
    if args.print_spec {
        let mut text = String::new();
        if plan.params != Params::default() {
            // The spec alone would resume it against the built-in model, and be refused.
            let d = trainsweep::error::shell_quote(&dir.to_string_lossy());
            text.push_str(&format!(
                "# This dataset was made with a model file, not the built-in model: resume it\n\
                 # with that model too, for example\n\
                 #   trainsweep verify {d} --print-model > model.toml\n\
                 #   trainsweep sweep spec.toml --out {d} --resume --model model.toml\n"
            ));
        }
        text.push_str(&plan.spec.to_toml(&plan.params.bounds));
        super::print_stdout(&text)?;
        return Ok(ExitCode::SUCCESS);
    }
    if args.print_model {
        super::print_stdout(&plan.params.to_toml())?;
        return Ok(ExitCode::SUCCESS);
    }
    let deep = !args.quick;
    let s = survey(&plan, dir, &|_| deep, &|| false)
        .with_context(|| format!("verify {}", dir.display()))?;
    let (valid, missing, corrupt) = s.counts();
    let mut missing_ids = Vec::new();
    let mut corrupt_list = Vec::new();
    for (id, st) in s.states.iter().enumerate() {
        match st {
            ChunkState::Missing => missing_ids.push(id as u64),
            ChunkState::Corrupt { path, reason } => corrupt_list.push((path.clone(), reason)),
            ChunkState::Valid(_) => {}
        }
    }
    let complete = s.complete();
    let hash = plan.identity().hash();
    if args.json {
        let v = json!({
            "dir": dir,
            "sweep": plan.spec.name,
            "spec_hash": hash,
            "chunks": plan.chunks(),
            "valid": valid,
            "missing": missing_ids.iter().map(|&c| chunk_name(&plan, c)).collect::<Vec<_>>(),
            "corrupt": corrupt_list.iter().map(|(p, r)| json!({"path": p, "reason": r})).collect::<Vec<_>>(),
            "unfinished_temporary_files": s.stale.iter().map(|(_, p)| p).collect::<Vec<_>>(),
            "data_checked": deep,
            "complete": complete,
        });
        super::print_stdout(&format!("{}\n", serde_json::to_string_pretty(&v)?))?;
    } else {
        let mut t = format!(
            "dataset {}: sweep {:?} (spec hash {hash}), {} chunk files\n  valid    {valid}{}\n  \
             missing  {missing}\n  corrupt  {corrupt}\n",
            dir.display(),
            plan.spec.name,
            plan.chunks(),
            if deep { "" } else { " (footers only, --quick)" }
        );
        if !missing_ids.is_empty() {
            t.push_str(&format!(
                "missing chunk files (chunks {} of the sweep, numbered material after \
                 material):\n",
                survey::ranges(&missing_ids)
            ));
            for &c in missing_ids.iter().take(20) {
                t.push_str(&format!("  {}\n", chunk_name(&plan, c)));
            }
            if missing_ids.len() > 20 {
                t.push_str(&format!("  ... and {} more\n", missing_ids.len() - 20));
            }
        }
        for (p, r) in &corrupt_list {
            t.push_str(&format!("corrupt: {}: {r}\n", p.display()));
        }
        if !s.stale.is_empty() {
            t.push_str(&format!(
                "unfinished temporary files: {} (a stopped run's; --resume removes them)\n",
                s.stale.len()
            ));
        }
        t.push_str(if complete {
            "complete: every chunk is present and valid\n"
        } else {
            "incomplete: run the sweep again with --resume to write the missing and corrupt \
             chunks (`trainsweep verify DIR --print-spec > spec.toml` gives its spec, and \
             --print-model its model)\n"
        });
        super::print_stdout(&t)?;
    }
    Ok(if complete {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

pub fn summary(args: SummaryArgs) -> anyhow::Result<ExitCode> {
    let dir = &args.dataset.dir;
    let ctx = || format!("summary {}", dir.display());
    let plan = plan("summary", &args.dataset).with_context(ctx)?;
    let s = survey(&plan, dir, &|_| false, &|| false).with_context(ctx)?;
    let all: Vec<u64> = (0..plan.chunks()).collect();
    let summary = sweep::summarize(&plan, &s, &all);
    let complete = s.complete();
    if complete {
        sweep::write_atomically(&store::summary_path(dir), &summary.to_json()).with_context(ctx)?;
    }
    let text = if args.json {
        format!("{}\n", summary.to_json())
    } else {
        let mut t = summary.table();
        if complete {
            t.push_str(&format!(
                "\nsummary: {}\n",
                store::summary_path(dir).display()
            ));
        }
        t
    };
    super::print_stdout(&text)?;
    if !complete {
        let (valid, missing, corrupt) = s.counts();
        eprintln!(
            "incomplete: the summary covers the {valid} valid chunk files of {} (missing: \
             {missing}, corrupt: {corrupt}; `trainsweep verify {}` lists them)",
            plan.chunks(),
            dir.display()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
