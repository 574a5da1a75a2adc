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
//! The stages are [`trainsweep::pipeline::run`]; this file turns the flags into its job.
//!
//! Exit codes: 0 a feasible realistic train was found, 1 the job ran but found none (the report
//! says why), 2 bad input or an I/O error.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use trainsweep::parts::Catalogue;
use trainsweep::pipeline::{self, run::KeepRows, RunJob, DEFAULT_SPEC, DEFAULT_SPEC_LABEL};
use trainsweep::robust::{self, Uncertainty};
use trainsweep::sweep::Spec;

use super::flags::{self, ModelFile, Out, Quiet, Threads};
use super::signals::Signals;

/// Which sweep rows the run keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum KeepArg {
    /// Every row (the full dataset: 3.0 GB for the default spec).
    All,
    /// The feasible rows.
    Feasible,
    /// Per chunk file, material and placement, the max(100, --top) fastest feasible and as
    /// many least infeasible designs: everything refinement reads.
    Top,
}

/// Flags of `trainsweep run`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes OUT/report.md (the memo: optimum table, plots, design maps, parts list, realistic finish \
time, robustness), OUT/report.json, the plots OUT/optimum.{png,svg} and OUT/realistic.{png,svg} \
with their trajectories as CSV, the trade-off OUT/tradeoff.{png,svg,csv}, and the stages' own \
files in OUT/sweep (the dataset), OUT/refine and OUT/robust.

Exit codes: 0 a feasible realistic train was found, 1 none was (the report says why), 2 bad input.")]
pub struct Args {
    /// Sweep spec (TOML); default: the built-in sweeps/default.toml.
    pub spec: Option<PathBuf>,
    #[command(flatten)]
    pub out: Out,
    /// Sweep rows to keep [default: top for the built-in spec, the spec's own `output.keep`
    /// for a spec file].
    #[arg(long, value_enum, value_name = "MODE")]
    pub keep: Option<KeepArg>,
    /// Candidates refined per material and placement.
    #[arg(long, value_name = "K", default_value_t = 20,
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub top: u32,
    /// Parts catalogue (TOML or CSV); default: the built-in one.
    #[arg(long, value_name = "FILE")]
    pub catalogue: Option<PathBuf>,
    #[command(flatten)]
    pub model: ModelFile,
    #[command(flatten)]
    pub threads: Threads,
    /// Run a sweep of more than 10^10 rows.
    #[arg(long, short = 'y')]
    pub yes: bool,
    /// Start the sweep even when its expected output is larger than the free space.
    #[arg(long)]
    pub force: bool,
    /// Gauge reading error of the robust-design stage, psi (docs/robust.md).
    #[arg(
        long,
        value_name = "E",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub gauge_psi: f64,
    /// Skip the robust-design stage and its report section.
    #[arg(long)]
    pub no_robust: bool,
    #[command(flatten)]
    pub quiet: Quiet,
}

impl Args {
    /// Flags -> the main job. Everything that can be wrong with the input is checked before
    /// any work starts.
    fn job(&self) -> anyhow::Result<RunJob> {
        let params = self.model.load_or_default()?;
        let (mut spec, spec_label) = match &self.spec {
            Some(path) => (
                flags::given(
                    Spec::from_file(path),
                    "SPEC (the sweep spec, e.g. sweeps/smoke.toml)",
                )?,
                path.display().to_string(),
            ),
            None => (
                Spec::from_toml(Path::new(DEFAULT_SPEC_LABEL), DEFAULT_SPEC)?,
                DEFAULT_SPEC_LABEL.to_string(),
            ),
        };
        spec.model_file = self.model.model.clone();
        let catalogue = match &self.catalogue {
            Some(path) => flags::given(Catalogue::from_file(path), "--catalogue")?,
            None => Catalogue::embedded(),
        };
        let keep = match (self.keep, &self.spec) {
            (Some(k), _) => Some(k),
            (None, None) => Some(KeepArg::Top),
            (None, Some(_)) => None,
        };
        Ok(RunJob {
            spec,
            spec_label,
            params,
            catalogue,
            out: self.out.dir("run"),
            keep: keep.map(|k| match k {
                KeepArg::All => KeepRows::All,
                KeepArg::Feasible => KeepRows::Feasible,
                KeepArg::Top => KeepRows::Top,
            }),
            top: self.top as usize,
            uncertainty: (!self.no_robust).then_some(Uncertainty {
                gauge_error_pa: self.gauge_psi * robust::PSI_PA,
                ..Uncertainty::default()
            }),
            confirmed: self.yes,
            force: self.force,
            threads: self.threads.get(),
            progress: flags::progress(self.quiet.quiet, 60.0)?,
            stop: None,
        })
    }
}

/// The progress lines of `run`, and the signals: after the sweep, the next signal exits at once.
struct RunObserver {
    log: Box<dyn pipeline::Observer>,
    signals: Signals,
}

impl pipeline::Observer for RunObserver {
    fn say(&self, msg: &str) {
        self.log.say(msg);
    }
    fn stoppable_stage_done(&self) {
        self.signals.exit_on_next();
    }
}

/// Runs `trainsweep run`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut job = args.job()?;
    let signals = Signals::install(
        "run the same `trainsweep run` command again: every finished chunk of the sweep is \
         reused (checked, and a sweep stopped midway continues), and the stages after it run \
         again",
    )?;
    job.stop = Some(signals.stop.clone());
    let obs = RunObserver {
        log: args.quiet.observer("run"),
        signals,
    };
    match pipeline::run(&job, &obs) {
        Ok(result) => {
            super::print_stdout(&format!("{}\n", result.report.display()))?;
            Ok(super::answer(result.success()))
        }
        Err(e @ trainsweep::Error::Interrupted { .. }) => {
            eprintln!(
                "error: {e}\nresume with the same `trainsweep run` command: the sweep continues \
                 where it stopped"
            );
            Ok(ExitCode::from(e.exit_code()))
        }
        Err(e) => Err(e.into()),
    }
}
