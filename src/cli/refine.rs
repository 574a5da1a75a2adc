//! `trainsweep refine DATASET`: polish a sweep's best candidates to the fastest feasible train
//! of every material and placement, prove each optimum locally, and compare with the sweep and
//! with the handout's recipe.
//!
//! The flags are the stage's [`RefineConfig`]; the candidates are streamed from the dataset,
//! refined ([`trainsweep::pipeline::refine`]), and every file is written to `--out` before
//! anything is printed. The model and the RK4 step are the sweep's own (from the
//! dataset's footer) unless `--model` or `--dt` say otherwise.
//!
//! Exit codes: 0 a winner was found and every optimum passed its local check, 1 the job ran but
//! no material has a feasible design or a local check failed (report and files still
//! written), 2 bad input.

use std::process::ExitCode;

use trainsweep::pipeline::{self, RefineConfig};

use super::flags::{Out, Quiet};

/// Flags of `trainsweep refine`: the stage's config, and how to show its report.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/report.txt (every table), DIR/optima.json (the --json array), DIR/refine.json \
(everything, with the comparisons), DIR/candidates.csv (every refined candidate), \
DIR/winner.png, DIR/winner.svg, DIR/winner_trajectory.csv and DIR/winner.toml (usable with \
`trainsweep simulate --design`). docs/refine.md describes the method and the files.

Exit codes: 0 a winner was found and every optimum passed its local check, 1 no feasible design \
at all or a failed local check (report and files still written), 2 bad input (a dataset with \
missing chunk files too, unless --allow-incomplete), 130/143 stopped by SIGINT/SIGTERM (nothing \
written).")]
pub struct Args {
    #[command(flatten)]
    pub config: RefineConfig,

    #[command(flatten)]
    pub out: Out,

    /// Print the optima as a JSON array instead of the tables.
    #[arg(long)]
    pub json: bool,

    /// Print every material's item-5 table and margins (they are always in DIR/report.txt).
    #[arg(long)]
    pub all_tables: bool,

    #[command(flatten)]
    pub quiet: Quiet,
}

/// Runs `trainsweep refine`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let obs = args.quiet.observer("refine")?;
    let result = pipeline::refine(&args.config, &obs)?;
    obs.signals.exit_on_next();
    let out = args.out.dir("refine");
    result.write(&out)?;
    let text = if args.json {
        format!("{}\n", serde_json::to_string_pretty(&result.json())?)
    } else {
        format!(
            "{}\nwrote {} (all tables), optima.json, refine.json, candidates.csv, winner.png, \
             winner.svg, winner_trajectory.csv, winner.toml\n",
            result.text(args.all_tables),
            out.join("report.txt").display()
        )
    };
    super::print_stdout(&text)?;
    Ok(super::answer(result.success()))
}
