//! `trainsweep sweep SPEC`: run a sweep spec into a Parquet dataset and print its summary.
//!
//! Exit codes: 0 the sweep ran (whatever share of its designs is feasible), 2 bad input or a
//! write error (the message says what and how to fix it), 130 / 143 stopped by SIGINT /
//! SIGTERM (every finished chunk is kept; `--resume` continues).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use trainsweep::sweep::{self, Plan, Progress, RunOptions, Shard, Spec};
use trainsweep::{store, Params};

use super::signals::Signals;

/// Flags of `trainsweep sweep`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Exit codes: 0 the sweep ran (whatever share of its designs is feasible), 2 bad input or a write \
error, 130 / 143 stopped by SIGINT / SIGTERM (every finished chunk is kept; --resume \
continues).")]
pub struct Args {
    /// The sweep spec (TOML), e.g. sweeps/smoke.toml; docs/sweeps.md lists its keys.
    pub spec: PathBuf,

    /// Dataset directory [default: the spec's output.dir, or out/<name>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Worker threads [default: every core].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,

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

    /// No progress bar or progress lines.
    #[arg(long, short)]
    pub quiet: bool,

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

    /// Model file (TOML) overriding the fixed parameters, bounds and densities.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
}

/// The progress display for `quiet` and `log_every`: a bar on a terminal, lines in a log.
pub fn progress(quiet: bool, log_every: f64) -> anyhow::Result<Progress> {
    if !(log_every.is_finite() && log_every > 0.0) {
        anyhow::bail!(
            "--log-every {log_every}: give a positive number of seconds between progress lines"
        );
    }
    Ok(if quiet {
        Progress::Hidden
    } else if std::io::stderr().is_terminal() {
        Progress::Bar
    } else {
        Progress::Log(Duration::from_secs_f64(log_every))
    })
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
    if let Some(m) = &args.model {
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

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let params = match &args.model {
        Some(path) => super::given(Params::from_file(path), "--model")?,
        None => Params::default(),
    };
    let mut spec = super::given(
        Spec::from_file(&args.spec),
        "SPEC (the sweep spec, e.g. sweeps/smoke.toml)",
    )?;
    if let Some(dir) = &args.out {
        spec.output.dir = dir.clone();
    }
    spec.allow_out_of_bounds = args.allow_out_of_bounds;
    spec.model_file = args.model.clone();
    let mut plan = Plan::new(spec, params, args.yes)?;
    if args.resume {
        if let Some(note) = sweep::adopt_file_settings(&mut plan)? {
            eprintln!("{note}");
        }
    }
    let shard = shard(args.shard.as_deref(), args.quiet)?;
    let signals = Signals::install(&format!(
        "every finished chunk file is kept (the one being written is left as a temporary \
         file, which --resume removes)\nresume with: {}",
        resume_command(&args, shard, &plan.spec.output.dir)
    ))?;
    let opts = RunOptions {
        threads: args.threads,
        progress: progress(args.quiet, args.log_every)?,
        resume: args.resume,
        shard,
        force: args.force,
        stop: Some(signals.stop.clone()),
    };
    let dir = plan.spec.output.dir.clone();
    let result = sweep::prepare(&plan, &opts).and_then(|prepared| {
        if args.quiet {
            eprint!("{}", prepared.warnings());
        } else {
            eprint!("{}", prepared.describe(&plan, &opts));
        }
        sweep::execute(&plan, &prepared, &opts)
    });
    signals.exit_on_next();
    let summary = match result {
        Ok(s) => s,
        Err(trainsweep::Error::Interrupted {
            signal,
            done,
            total,
        }) => {
            eprintln!(
                "error: {}\nresume with: {}",
                trainsweep::Error::Interrupted {
                    signal,
                    done,
                    total
                },
                resume_command(&args, shard, &dir)
            );
            return Ok(ExitCode::from((128 + signal) as u8));
        }
        Err(e) => {
            return Err(anyhow::Error::new(e).context(format!("sweep {}", args.spec.display())))
        }
    };
    let summary_file = match shard {
        Some(s) => sweep::shard_summary_path(&dir, s),
        None => store::summary_path(&dir),
    };
    let text = if args.json {
        format!("{}\n", summary.to_json())
    } else {
        let mut t = format!("{}\nsummary: {}\n", summary.table(), summary_file.display());
        if summary.completed_dataset {
            t.push_str(&format!(
                "this shard completed the dataset: every chunk of the sweep is there, and the \
                 whole sweep's summary is {}\n",
                store::summary_path(&dir).display()
            ));
        }
        t
    };
    super::print_stdout(&text)?;
    Ok(ExitCode::SUCCESS)
}
