//! Command-line interface: subcommands, flags with units and defaults in their help.

mod flags;
mod parts;
mod refine;
mod robust;
mod run;
mod signals;
mod simulate;
mod sweep;
mod verify;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Every command's exit codes (each command's `--help` says what "no" means for it).
pub(crate) const EXIT_CODES: &str = "\
Exit codes:
  0         success
  1         the job ran, but its answer is \"no\": no feasible design, an incomplete dataset, a failed check
  2         bad input or an I/O error: the message names the file, the field, the value and the fix
  70        an internal error, a bug in trainsweep: the message says what to report
  130, 143  stopped by SIGINT (Ctrl-C) or SIGTERM: every finished result is on disk; run the same command again to resume
A closed stdout (| head) ends the program quietly.

Environment:
  TRAINSWEEP_KERNEL  force the kernel's instruction set: portable, sse2, avx2 or avx512 (default: the widest this CPU has; the results are the same bits on every one)";

/// Finds the fastest buildable compressed-air model train.
#[derive(Debug, Parser)]
#[command(name = "trainsweep", version, about, long_about = None, after_help = EXIT_CODES)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The main job: sweep (built-in default spec), refine, build from real parts, robust
    /// design, and write the report (report.md with tables, plots and the parts list).
    Run(run::Args),
    /// Simulate one design: results table, constraint report, x(t)/v(t) plot and CSV.
    Simulate(simulate::Args),
    /// Sweep every design variable, material and placement (grid, Latin hypercube, Sobol
    /// points or a design table) into a Parquet dataset.
    Sweep(sweep::Args),
    /// Check a dataset directory: which chunks of its sweep are valid, missing or corrupt
    /// (exit 0 only when complete).
    Verify(verify::VerifyArgs),
    /// Rebuild a dataset's per-material summary from its files' footers alone.
    Summary(verify::SummaryArgs),
    /// Find the fastest realistic train per material from a catalogue of real parts, with
    /// its parts list, pressure window and sensitivity.
    Parts(parts::Args),
    /// Polish a sweep's best candidates with Nelder-Mead to the fastest feasible train of
    /// every material and placement, and prove each optimum locally.
    Refine(refine::Args),
    /// The fastest train of every material and placement that survives a gauge error and
    /// uncertain C_r, C_d and mu_s: robust optima, trade-off, Monte Carlo validation.
    Robust(robust::Args),
}

/// Writes `text` to stdout. A closed pipe (`| head`) is not an error: whatever the command
/// wrote to disk is there already.
pub(crate) fn print_stdout(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(anyhow::Error::new(e).context("writing to stdout"))
        }
        _ => Ok(()),
    }
}

/// The exit code of a job whose answer is `yes` (0) or "no" (1).
pub(crate) fn answer(yes: bool) -> ExitCode {
    if yes {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// Runs the chosen subcommand.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    // A forced kernel path this CPU lacks is bad input, told before any work starts.
    trainsweep::KernelPath::from_env()?;
    match cli.command {
        Command::Run(args) => run::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Verify(args) => verify::verify(args),
        Command::Summary(args) => verify::summary(args),
        Command::Parts(args) => parts::run(args),
        Command::Refine(args) => refine::run(args),
        Command::Robust(args) => robust::run(args),
    }
}
