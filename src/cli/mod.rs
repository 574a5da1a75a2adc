//! Command-line interface: subcommands, flags with units and defaults in their help.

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

/// Finds the fastest buildable compressed-air model train.
#[derive(Debug, Parser)]
#[command(name = "trainsweep", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The main job: sweep (built-in default spec), refine, build from real parts, and write
    /// the report (report.md with tables, plots and the parts list).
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

/// A file the user named with `flag`: when it cannot be read, the message says which flag to
/// fix (the other errors already name the file, the key and the value).
pub(crate) fn given<T>(r: trainsweep::Result<T>, flag: &str) -> anyhow::Result<T> {
    r.map_err(|e| match e {
        trainsweep::Error::Io { .. } => {
            anyhow::anyhow!("{e}; pass an existing, readable file to {flag}")
        }
        other => anyhow::Error::new(other),
    })
}

/// Writes `text` to stdout. A closed pipe (`| head`) is not an error: whatever the command
/// wrote to disk is there already.
pub(crate) fn print_stdout(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(anyhow::Error::new(e).context("writing to stdout"))
        }
        _ => Ok(()),
    }
}

/// Creates an output directory, or says which and how to fix it.
pub(crate) fn create_out_dir(dir: &std::path::Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        anyhow::anyhow!(
            "cannot create the output directory {}: {e}; pass a writable --out DIR",
            dir.display()
        )
    })
}

/// A `--dt` value: any number. Its range is checked with the model by
/// [`trainsweep::SimOptions::check`], the one check of a step that every path shares.
pub(crate) fn parse_dt(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().map_err(|_| {
        format!(
            "not a number; pass a step in seconds in 1e-5 ..= 0.1, e.g. {}",
            trainsweep::DEFAULT_DT_S
        )
    })
}

/// Runs the chosen subcommand.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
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
