//! `trainsweep run [SPEC]`: the main job, from nothing to the report in one command.
//!
//! Stages, each reporting progress on stderr:
//! 1. **sweep** the spec (default: the embedded `sweeps/default.toml`) into `OUT/sweep`,
//!    keeping by default only what the later stages read (`--keep top`: per chunk the fastest
//!    feasible and the least infeasible designs of each placement); `--keep all` keeps every
//!    row;
//! 2. **refine** the best `--top` candidates of every material and placement (`OUT/refine`);
//! 3. **parts**: the fastest train buildable from the catalogue, per material and placement;
//! 4. **robust**: the robust optimum of every material and placement under the default
//!    uncertainty box (gauge ±1 psi), the trade-off of the winner's group, the Monte Carlo
//!    check, and the robust realistic train (`OUT/robust`);
//! 5. **report**: `OUT/report.md` with the optimum table, the plots of the optimum and of the
//!    realistic train, the parts list, its finish time and its robustness, and the section "A
//!    train that survives race day" (`OUT/report.json` holds the same numbers).
//!
//! The stages are [`trainsweep::pipeline::run`]; the flags are its [`RunConfig`].
//!
//! Exit codes: 0 a feasible realistic train was found, 1 the job ran but found none (the report
//! says why), 2 bad input or an I/O error.

use std::process::ExitCode;

use trainsweep::pipeline::{self, RunConfig};

use super::flags::{self, Quiet};
use super::signals::Watch;

/// Flags of `trainsweep run`: the job's config, and the progress display.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes OUT/report.md (the memo: optimum table, plots, design maps, parts list, realistic finish \
time, robustness), OUT/report.json, the plots OUT/optimum.{png,svg} and OUT/realistic.{png,svg} \
with their trajectories as CSV, the trade-off OUT/tradeoff.{png,svg,csv}, and the stages' own \
files in OUT/sweep (the dataset), OUT/refine and OUT/robust.

Exit codes: 0 a feasible realistic train was found, 1 none was (the report says why), 2 bad input.")]
pub struct Args {
    #[command(flatten)]
    pub config: RunConfig,
    #[command(flatten)]
    pub quiet: Quiet,
}

/// Runs `trainsweep run`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut config = args.config;
    config.progress = flags::progress(args.quiet.quiet, 60.0)?;
    let obs = Watch::install(
        args.quiet.quiet,
        "run",
        "run the same `trainsweep run` command again: every finished chunk of the sweep is \
         reused (checked, and a sweep stopped midway continues), and the stages after it run \
         again",
    )?;
    match pipeline::run(&config, &obs) {
        Ok(result) => {
            super::print_stdout(&format!("{}\n", result.report.display()))?;
            Ok(super::answer(result.success()))
        }
        Err(e @ trainsweep::Error::Interrupted { .. }) => {
            eprintln!(
                "error: {e}\nresume with the same `trainsweep run` command: every finished chunk \
                 of the sweep is reused and a stopped sweep continues where it stopped"
            );
            Ok(ExitCode::from(e.exit_code()))
        }
        Err(e) => Err(e.into()),
    }
}
