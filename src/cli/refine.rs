//! `trainsweep refine DATASET`: polish a sweep's best candidates to the fastest feasible train
//! of every material and placement, prove each optimum locally, and compare with the sweep and
//! with the handout's recipe.
//!
//! Flags become validated [`RefineOptions`] first; then the candidates are streamed from the
//! dataset, refined ([`trainsweep::refine::refine`]), and every file is written to `--out`
//! before anything is printed. The model and the RK4 step are the sweep's own (from the
//! dataset's footer) unless `--model` or `--dt` say otherwise.
//!
//! Exit codes: 0 a winner was found and every optimum passed its local check, 1 the job ran but
//! no material has a feasible design or a local check failed (report and files still
//! written), 2 bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use trainsweep::pipeline::{self, RefineJob};
use trainsweep::refine::{CheckOptions, Method as LibMethod, RefineOptions};

use super::flags::{self, ModelFile, Out, Quiet, Step, Threads};

/// The optimiser's treatment of the pressure, as spelled on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Largest admissible pressure by root find; Nelder-Mead on the other five variables.
    Reduced,
    /// Nelder-Mead on all six variables with a continuous penalty on every constraint.
    Penalty,
}

/// Flags of `trainsweep refine`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/report.txt (every table), DIR/optima.json (the --json array), DIR/refine.json \
(everything, with the comparisons), DIR/candidates.csv (every refined candidate), \
DIR/winner.png, DIR/winner.svg, DIR/winner_trajectory.csv and DIR/winner.toml (usable with \
`trainsweep simulate --design`). docs/refine.md describes the method and the files.

Exit codes: 0 a winner was found and every optimum passed its local check, 1 no feasible design \
at all or a failed local check (report and files still written), 2 bad input.")]
pub struct Args {
    /// The sweep's dataset directory (its --out), e.g. out/default from
    /// `trainsweep sweep sweeps/default.toml`.
    pub dataset: PathBuf,

    /// Candidates per material and placement: the fastest feasible samples, filled up with
    /// the least infeasible ones.
    #[arg(long, value_name = "K", default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub top: u32,

    /// How the optimiser treats the pressure.
    #[arg(long, value_enum, default_value = "reduced")]
    pub method: Method,

    #[command(flatten)]
    pub out: Out,

    /// Print the optima as a JSON array instead of the tables.
    #[arg(long)]
    pub json: bool,

    /// Print every material's item-5 table and margins (they are always in DIR/report.txt).
    #[arg(long)]
    pub all_tables: bool,

    #[command(flatten)]
    pub threads: Threads,

    /// Designs evaluated by each optimum's local check.
    #[arg(long, value_name = "N", default_value_t = 100_000,
          value_parser = clap::value_parser!(u32).range(77..))]
    pub check_samples: u32,

    /// Designs of each optimum's reduced local check (each set to its best pressure).
    #[arg(long, value_name = "N", default_value_t = 4096,
          value_parser = clap::value_parser!(u32).range(77..))]
    pub reduced_check_samples: u32,

    /// Half-width of the local check's box, as a fraction of each variable's range.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.01, value_parser = parse_fraction)]
    pub check_box: f64,

    /// Seed of the local check's sample (results are the same for the same seed).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,

    /// Active-set polish of the best result of each corner [default: on for reduced, off for
    /// penalty, which stays the plain method].
    #[arg(long, value_name = "ON|OFF", value_parser = parse_on_off)]
    pub polish: Option<bool>,

    /// Extra starts per material and placement from the other groups' optima [default: 3 for
    /// reduced, 0 for penalty].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=100))]
    pub cross_seeds: Option<u32>,

    /// Skip the handout's recipe.
    #[arg(long)]
    pub no_handout: bool,

    #[command(flatten)]
    pub model: ModelFile,

    #[command(flatten)]
    pub step: Step,

    #[command(flatten)]
    pub quiet: Quiet,
}

fn parse_fraction(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 0.5 => Ok(v),
        Ok(v) => Err(format!(
            "{v} is outside 0 < FRACTION <= 0.5; pass e.g. 0.01 for ±1 % of each range"
        )),
        Err(_) => Err("not a number; pass e.g. 0.01 for ±1 % of each range".into()),
    }
}

fn parse_on_off(s: &str) -> Result<bool, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "on" | "true" | "yes" => Ok(true),
        "off" | "false" | "no" => Ok(false),
        _ => Err("pass on or off".into()),
    }
}

impl Args {
    /// Refinement options of the flags, with the step `sim`.
    fn options(&self, sim: trainsweep::SimOptions) -> RefineOptions {
        let method = match self.method {
            Method::Reduced => LibMethod::Reduced,
            Method::Penalty => LibMethod::Penalty,
        };
        let plain = method == LibMethod::Penalty;
        RefineOptions {
            method,
            polish: self.polish.unwrap_or(!plain),
            cross_seeds: self
                .cross_seeds
                .map_or(if plain { 0 } else { 3 }, |n| n as usize),
            sim,
            check: CheckOptions {
                samples: self.check_samples as usize,
                reduced_samples: self.reduced_check_samples as usize,
                half_width: self.check_box,
                seed: self.seed,
                ..CheckOptions::default()
            },
            handout: !self.no_handout,
            ..RefineOptions::default()
        }
    }
}

/// Runs `trainsweep refine`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let (params, sim) = flags::dataset_inputs(&args.dataset, &args.model, &args.step)?;
    let job = RefineJob {
        dataset: args.dataset.clone(),
        top: args.top as usize,
        params,
        options: args.options(sim),
        threads: args.threads.get(),
    };
    let result = pipeline::refine(&job, &*args.quiet.observer("refine"))?;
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
