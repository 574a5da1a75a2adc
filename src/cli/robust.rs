//! `trainsweep robust DATASET`: the fastest train of every material and placement that still
//! obeys every rule when the gauge reads up to E off and C_r, C_d and mu_s are off by their
//! relative errors; the trade-off of the winner's material and placement; Monte Carlo
//! validation of the robust winner and of the nominal optimum.
//!
//! The flags are the stage's [`RobustConfig`]; the dataset's top candidates are read (only those: the same rows `refine` reads), refined nominally (the
//! nominal optima seed the robust search and are reported beside it), and the robust study
//! runs ([`trainsweep::pipeline::robust`]). Every file is written to `--out` before anything is
//! printed. The model and the RK4 step are the sweep's own unless `--model` or `--dt` say
//! otherwise.
//!
//! Exit codes: 0 a robust winner was found, every robust optimum passed its local checks and
//! every Monte Carlo draw of the winner is a legal run; 1 the job ran but one of those failed
//! (report and files still written); 2 bad input.

use std::process::ExitCode;

use trainsweep::pipeline::{self, RobustConfig};

use super::flags::{Out, Quiet};

/// Flags of `trainsweep robust`: the stage's config, and how to show its report.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/report.txt (every table), DIR/robust.json (the --json array), DIR/study.json \
(everything: the array, the nominal optima, the trade-off, the Monte Carlo shares), \
DIR/tradeoff.csv, DIR/tradeoff.png, DIR/tradeoff.svg, DIR/winner.toml (the robust winner at its \
gauge setting, usable with `trainsweep simulate --design`) and DIR/winner.png/.svg (its slow \
corner). docs/robust.md describes the uncertainty model, the worst corners and the method.

Exit codes: 0 a robust winner was found, every robust optimum passed its local checks and every \
Monte Carlo draw of the winner is a legal run, 1 one of those failed (report and files still \
written), 2 bad input (a dataset with missing chunk files too, unless --allow-incomplete), \
130/143 stopped by SIGINT/SIGTERM (nothing written).")]
pub struct Args {
    #[command(flatten)]
    pub config: RobustConfig,

    /// Print the robust optima as a JSON array instead of the tables.
    #[arg(long)]
    pub json: bool,

    #[command(flatten)]
    pub out: Out,

    #[command(flatten)]
    pub quiet: Quiet,
}

/// Runs `trainsweep robust`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let obs = args.quiet.observer("robust")?;
    let result = pipeline::robust(&args.config, &obs)?;
    obs.signals.exit_on_next();
    let out = args.out.dir("robust");
    result.write(&out)?;
    let text = if args.json {
        format!("{}\n", serde_json::to_string_pretty(&result.json())?)
    } else {
        format!(
            "{}\nwrote {} (all tables), robust.json, study.json, tradeoff.csv, tradeoff.png, \
             tradeoff.svg, winner.toml, winner.png, winner.svg\n",
            result.text(),
            out.join("report.txt").display()
        )
    };
    super::print_stdout(&text)?;
    Ok(super::answer(result.success()))
}
