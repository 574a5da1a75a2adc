//! `trainsweep robust DATASET`: the fastest train of every material and placement that still
//! obeys every rule when the gauge reads up to E off and C_r, C_d and mu_s are off by their
//! relative errors; the trade-off of the winner's material and placement; Monte Carlo
//! validation of the robust winner and of the nominal optimum.
//!
//! Flags become a validated [`Uncertainty`] and [`RefineOptions`] first; then the dataset's top
//! candidates are read (only those: the same rows `refine` reads), refined nominally (the
//! nominal optima seed the robust search and are reported beside it), and the robust study
//! runs ([`trainsweep::robust::study`]). Every file is written to `--out` before anything is
//! printed. The model and the RK4 step are the sweep's own unless `--model` or `--dt` say
//! otherwise.
//!
//! Exit codes: 0 a robust winner was found, every robust optimum passed its local checks and
//! every Monte Carlo draw of the winner is a legal run; 1 the job ran but one of those failed
//! (report and files still written); 2 bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use trainsweep::parts::Catalogue;
use trainsweep::pipeline::{self, RobustJob};
use trainsweep::refine::{CheckOptions, RefineOptions};
use trainsweep::robust::{self, StudyOptions, Uncertainty, PSI_PA};

use super::flags::{self, ModelFile, Out, Quiet, Step, Threads};

/// Flags of `trainsweep robust`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/report.txt (every table), DIR/robust.json (the --json array), DIR/study.json \
(everything: the array, the nominal optima, the trade-off, the Monte Carlo shares), \
DIR/tradeoff.csv, DIR/tradeoff.png, DIR/tradeoff.svg, DIR/winner.toml (the robust winner at its \
gauge setting, usable with `trainsweep simulate --design`) and DIR/winner.png/.svg (its slow \
corner). docs/robust.md describes the uncertainty model, the worst corners and the method.

Exit codes: 0 a robust winner was found, every robust optimum passed its local checks and every \
Monte Carlo draw of the winner is a legal run, 1 one of those failed (report and files still \
written), 2 bad input.")]
pub struct Args {
    /// The sweep's dataset directory (its --out), e.g. out/default from
    /// `trainsweep sweep sweeps/default.toml`.
    pub dataset: PathBuf,

    /// Gauge reading error E, psi: the true initial pressure is anywhere in
    /// [setting - E, setting + E], and that band must lie inside Table 2's pressure range.
    #[arg(
        long,
        value_name = "E",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub gauge_psi: f64,

    /// Relative error of the rolling resistance C_r (0.2 = ±20 %).
    #[arg(
        long,
        value_name = "F",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub cr_rel: f64,

    /// Relative error of the drag coefficient C_d.
    #[arg(
        long,
        value_name = "F",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub cd_rel: f64,

    /// Relative error of the static friction coefficient mu_s.
    #[arg(
        long,
        value_name = "F",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub mu_rel: f64,

    /// Candidates per material and placement read from the dataset: the fastest feasible
    /// samples, filled up with the least infeasible ones.
    #[arg(long, value_name = "K", default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub top: u32,

    /// Print the robust optima as a JSON array instead of the tables.
    #[arg(long)]
    pub json: bool,

    #[command(flatten)]
    pub out: Out,

    /// Monte Carlo draws per design (0 skips the validation).
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    pub draws: u64,

    /// Seed of the Monte Carlo draws and of the local checks' samples.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,

    /// Skip the trade-off (gauge error 0..3 psi, C_r error 0..20 %).
    #[arg(long)]
    pub no_trade_off: bool,

    /// Parts catalogue (TOML or CSV) for the robust realistic train [default: the built-in
    /// one].
    #[arg(long, value_name = "FILE")]
    pub catalogue: Option<PathBuf>,

    /// Skip the parts search with the robust objective.
    #[arg(long)]
    pub no_parts: bool,

    /// Designs evaluated by each robust optimum's local check (each at its corners).
    #[arg(long, value_name = "N", default_value_t = 100_000,
          value_parser = clap::value_parser!(u32).range(77..))]
    pub check_samples: u32,

    #[command(flatten)]
    pub threads: Threads,

    #[command(flatten)]
    pub model: ModelFile,

    #[command(flatten)]
    pub step: Step,

    #[command(flatten)]
    pub quiet: Quiet,
}

impl Args {
    /// The uncertainty box of the flags (not yet validated).
    fn uncertainty(&self) -> Uncertainty {
        Uncertainty {
            gauge_error_pa: self.gauge_psi * PSI_PA,
            rolling_resistance_rel: self.cr_rel,
            drag_rel: self.cd_rel,
            friction_rel: self.mu_rel,
        }
    }
}

impl Args {
    /// Flags -> the study's job. Reads the files, runs nothing.
    fn job(&self) -> anyhow::Result<RobustJob> {
        let (params, sim) = flags::dataset_inputs(&self.dataset, &self.model, &self.step)?;
        let uncertainty = self.uncertainty();
        uncertainty.validate(&params)?;
        let catalogue = match (&self.catalogue, self.no_parts) {
            (_, true) => None,
            (Some(path), false) => Some(flags::given(Catalogue::from_file(path), "--catalogue")?),
            (None, false) => Some(Catalogue::embedded()),
        };
        let options = RefineOptions {
            check: CheckOptions {
                samples: self.check_samples as usize,
                seed: self.seed,
                ..CheckOptions::default()
            },
            ..robust::default_options(sim)
        };
        let study = StudyOptions {
            trade_off: !self.no_trade_off,
            draws: usize::try_from(self.draws).context("--draws is too large for this machine")?,
            seed: self.seed,
        };
        Ok(RobustJob {
            dataset: self.dataset.clone(),
            top: self.top as usize,
            params,
            uncertainty,
            options,
            study,
            catalogue,
            threads: self.threads.get(),
        })
    }
}

/// Runs `trainsweep robust`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let job = args.job()?;
    let result = pipeline::robust(&job, &*args.quiet.observer("robust"))?;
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
