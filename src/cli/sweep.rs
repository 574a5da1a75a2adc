//! `trainsweep sweep SPEC`: run a sweep spec into a Parquet dataset and print its summary.
//!
//! Exit codes: 0 the sweep ran (whatever share of its designs is feasible), 2 bad input or a
//! write error (the message says what and how to fix it), 130 / 143 stopped by SIGINT /
//! SIGTERM (every finished chunk is kept; `--resume` continues).

use std::path::PathBuf;
use std::process::ExitCode;

use trainsweep::pipeline::{self, SweepJob};
use trainsweep::store;
use trainsweep::sweep::{self, RunOptions, Shard, Spec};

use super::flags::{self, ModelFile, Out, Quiet, Threads};
use super::signals::Watch;

/// Flags of `trainsweep sweep`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Exit codes: 0 the sweep ran (whatever share of its designs is feasible), 2 bad input or a write \
error, 130 / 143 stopped by SIGINT / SIGTERM (every finished chunk is kept; --resume \
continues).")]
pub struct Args {
    /// The sweep spec (TOML), e.g. sweeps/smoke.toml; docs/sweeps.md lists its keys.
    pub spec: PathBuf,

    #[command(flatten)]
    pub out: Out,

    #[command(flatten)]
    pub threads: Threads,

    /// Continue an interrupted sweep: keep the chunk files that validate, write the missing
    /// and corrupt ones. Where nothing was written yet it simply starts, so job scripts can
    /// always pass it.
    #[arg(long)]
    pub resume: bool,

    /// Write only shard I of N (0-based): the chunks whose number is I modulo N [default:
    /// from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT inside a Slurm job array, else
    /// the whole sweep].
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,

    /// Start even when the expected output is larger than the free space.
    #[arg(long)]
    pub force: bool,

    #[command(flatten)]
    pub quiet: Quiet,

    /// When stderr is not a terminal (a log), print a progress line with the rate and ETA
    /// every SECONDS.
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub log_every: f64,

    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,

    /// Run sweeps of more than 10^10 designs (same as confirm_large = true in the spec).
    #[arg(long, short = 'y')]
    pub yes: bool,

    /// sampler = "table": evaluate rows outside the sweep's bounds instead of refusing them
    /// (the `bounds` constraint then flags them as infeasible)
    #[arg(long)]
    pub allow_out_of_bounds: bool,

    #[command(flatten)]
    pub model: ModelFile,
}

/// The shard from `--shard`, else from a Slurm job array's environment.
fn shard(flag: Option<&str>, quiet: bool) -> anyhow::Result<Option<Shard>> {
    let s = match flag {
        Some(text) => Some(Shard::parse(text)?),
        None => {
            let s = Shard::from_env(|k| std::env::var(k).ok())?;
            if s.is_some_and(|s| s.count == 1) && !quiet {
                eprintln!(
                    "note: SLURM_ARRAY_TASK_COUNT = 1, so this task runs the whole sweep; to run \
                     one shard of N (say, to resubmit one failed task), pass --shard I/N"
                );
            }
            s
        }
    };
    // `--shard 0/1` is the whole sweep.
    Ok(s.filter(|s| s.count > 1))
}

/// The command that continues this run.
fn resume_command(args: &Args, shard: Option<Shard>, dir: &std::path::Path) -> String {
    use trainsweep::error::shell_quote as quote;
    let mut c = format!(
        "trainsweep sweep {} --out {} --resume",
        quote(&args.spec.to_string_lossy()),
        quote(&dir.to_string_lossy())
    );
    if let Some(s) = shard {
        c.push_str(&format!(" --shard {s}"));
    }
    if let Some(m) = &args.model.model {
        c.push_str(&format!(" --model {}", quote(&m.to_string_lossy())));
    }
    if args.yes {
        c.push_str(" --yes");
    }
    if args.force {
        c.push_str(" --force");
    }
    if args.allow_out_of_bounds {
        c.push_str(" --allow-out-of-bounds");
    }
    c
}

impl Args {
    /// Flags -> the sweep's job (its run options without the stop flag).
    fn job(&self) -> anyhow::Result<SweepJob> {
        let params = self.model.load_or_default()?;
        let mut spec = flags::given(
            Spec::from_file(&self.spec),
            "SPEC (the sweep spec, e.g. sweeps/smoke.toml)",
        )?;
        if let Some(dir) = &self.out.out {
            spec.output.dir = dir.clone();
        }
        spec.allow_out_of_bounds = self.allow_out_of_bounds;
        spec.model_file = self.model.model.clone();
        Ok(SweepJob {
            confirmed: self.yes,
            options: RunOptions {
                threads: self.threads.get(),
                progress: flags::progress(self.quiet.quiet, self.log_every)?,
                resume: self.resume,
                shard: shard(self.shard.as_deref(), self.quiet.quiet)?,
                force: self.force,
                stop: None,
            },
            ..SweepJob::new(spec, params)
        })
    }
}

/// Runs `trainsweep sweep`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let job = args.job()?;
    let plan = job.plan(&pipeline::Log::new("sweep"))?;
    let dir = plan.spec.output.dir.clone();
    let shard = job.options.shard;
    // The sweep shows its own progress (a bar or lines); the observer only stops it.
    let obs = Watch::install(
        true,
        "sweep",
        &format!(
            "every finished chunk file is kept (the one being written is left as a temporary \
             file, which --resume removes)\nresume with: {}",
            resume_command(&args, shard, &dir)
        ),
    )?;
    let result = pipeline::sweep(&plan, &job.options, &obs);
    let summary = match result {
        Ok(s) => s,
        Err(e @ trainsweep::Error::Interrupted { .. }) => {
            eprintln!(
                "error: {e}\nresume with: {}",
                resume_command(&args, shard, &dir)
            );
            return Ok(ExitCode::from(e.exit_code()));
        }
        Err(e) => {
            return Err(anyhow::Error::new(e).context(format!("sweep {}", args.spec.display())))
        }
    };
    super::print_stdout(&summary_text(&args, &summary, shard, &dir))?;
    Ok(ExitCode::SUCCESS)
}

/// The summary table (or JSON) and where the summary file is.
fn summary_text(
    args: &Args,
    summary: &sweep::Summary,
    shard: Option<Shard>,
    dir: &std::path::Path,
) -> String {
    if args.json {
        return format!("{}\n", summary.to_json());
    }
    let summary_file = match shard {
        Some(s) => sweep::shard_summary_path(dir, s),
        None => store::summary_path(dir),
    };
    let mut t = format!("{}\nsummary: {}\n", summary.table(), summary_file.display());
    if summary.completed_dataset {
        t.push_str(&format!(
            "this shard completed the dataset: every chunk of the sweep is there, and the \
             whole sweep's summary is {}\n",
            store::summary_path(dir).display()
        ));
    }
    t
}
