//! Refine a dataset's best candidates to the fastest feasible train of every material and
//! placement, and the files `trainsweep refine` writes: `report.txt` (every table),
//! `optima.json`, `refine.json`, `candidates.csv`, and the winner's `winner.png`, `.svg`,
//! `winner_trajectory.csv` and `winner.toml`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::inputs::{Dataset, DatasetInput, Incomplete, Threads};
use super::simulate::write_design;
use crate::error::{Error, Result};
use crate::model::Params;
use crate::observe::Observer;
use crate::refine::{self, output, CandidateSet, Ideal, Nominal, RefineOptions, RefineReport};
use crate::sim::record;
use crate::{io, report};

/// Everything `trainsweep refine` is told, and `trainsweep.refine()` and `run`'s refine stage:
/// the dataset, how many candidates, the worker threads and the method's options (the command
/// line flattens it into its flags; Python fills it through serde).
#[derive(Debug, Clone, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct RefineConfig {
    /// Candidates per material and placement: the fastest feasible samples, filled up with
    /// the least infeasible ones.
    #[arg(long, value_name = "K", default_value_t = DEFAULT_TOP,
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub top: u32,

    /// Worker threads (`--threads`).
    #[command(flatten)]
    #[serde(flatten)]
    pub threads: Threads,

    /// Method, tolerances and checks of the optimiser.
    #[command(flatten)]
    #[serde(flatten)]
    pub options: RefineOptions,

    /// Run the handout's recipe beside the optima, for comparison (`--no-handout` skips it).
    #[arg(long = "no-handout", action = clap::ArgAction::SetFalse,
          help = "Skip the handout's recipe.")]
    pub handout: bool,

    /// The sweep's dataset to read the candidates from.
    #[command(flatten)]
    #[serde(flatten)]
    pub input: DatasetInput,
}

/// Candidates refined per material and placement unless told otherwise.
pub const DEFAULT_TOP: u32 = 20;

/// The check of a `top` (`--top`): 1 ..= 10000 candidates per material and placement.
pub(crate) fn check_top(top: u32) -> Result<()> {
    if (1..=10_000).contains(&top) {
        return Ok(());
    }
    Err(Error::InvalidValue {
        what: "top".into(),
        value: top.to_string(),
        reason: "give 1 ..= 10000 candidates per material and placement (--top)".into(),
    })
}

impl Default for RefineConfig {
    fn default() -> Self {
        RefineConfig {
            input: DatasetInput::default(),
            top: DEFAULT_TOP,
            threads: Threads::default(),
            options: RefineOptions::default(),
            handout: true,
        }
    }
}

impl RefineConfig {
    /// The default refinement of `dataset`.
    pub fn of(dataset: &Path) -> Self {
        RefineConfig {
            input: DatasetInput::of(dataset),
            ..RefineConfig::default()
        }
    }

    /// Checks every setting, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        check_top(self.top)?;
        self.options.validate()
    }
}

/// The refined optima with the model they were refined under and the candidates they started
/// from.
#[derive(Debug, Clone)]
pub struct RefineResult {
    /// The model the optima were refined under.
    pub params: Params,
    /// The candidates read from the dataset, per material and placement.
    pub candidates: CandidateSet,
    /// The refined optima.
    pub report: RefineReport,
    /// What the dataset lacked, when it was read incomplete (`--allow-incomplete`).
    pub incomplete: Option<Incomplete>,
}

/// Reads the dataset's candidates and refines them (nominal model). Stops between kernel
/// batches when `obs` asks ([`Error::Interrupted`]); writes nothing (see
/// [`RefineResult::write`]).
///
/// ```no_run
/// use std::path::Path;
/// use trainsweep::pipeline::{self, Log, RefineConfig};
/// let config = RefineConfig::of(Path::new("out/default"));
/// let result = pipeline::refine(&config, &Log::new("refine")).unwrap();
/// result.write(Path::new("out/refine")).unwrap();
/// println!("{}", result.text(false));
/// ```
pub fn refine(config: &RefineConfig, obs: &dyn Observer) -> Result<RefineResult> {
    config.validate()?;
    let data = config.input.open(obs)?;
    let options = RefineOptions {
        sim: data.sim,
        ..config.options.clone()
    };
    let (candidates, report) = config.threads.scoped(|pool| {
        let candidates = read_candidates(pool, &data, config.top, obs)?;
        let report = pool.install(|| match config.handout {
            true => refine::refine(&data.params, &candidates, &options, obs),
            false => refine::refine_with(&Nominal(&data.params, Ideal), &candidates, &options, obs),
        })?;
        Ok((candidates, report))
    })?;
    obs.say(&format!(
        "{} kernel evaluations, {} in local checks",
        report.kernel_evals(),
        report.check_evals()
    ));
    Ok(RefineResult {
        params: data.params,
        candidates,
        report,
        incomplete: data.incomplete,
    })
}

/// The `top` candidates per material and placement of the dataset, read on `pool`, with a
/// progress line.
pub(crate) fn read_candidates(
    pool: &rayon::ThreadPool,
    data: &Dataset,
    top: u32,
    obs: &dyn Observer,
) -> Result<CandidateSet> {
    let set = pool.install(|| {
        refine::read_candidates(&data.params, &data.dir, &data.files, top as usize, obs)
    })?;
    obs.say(&format!(
        "{} candidates for {} material/placement groups from {}",
        set.len(),
        set.groups.len(),
        data.dir.display()
    ));
    Ok(set)
}

impl RefineResult {
    /// Whether a winner was found and every optimum passed its local check.
    pub fn success(&self) -> bool {
        self.report.winner.is_some() && self.report.checks_passed()
    }

    /// Every table as text (`all_groups`: every group's item-5 table and margins too), after
    /// a warning when the dataset was read incomplete.
    pub fn text(&self, all_groups: bool) -> String {
        let text = output::text_report(&self.report, &self.params, all_groups);
        match &self.incomplete {
            Some(inc) => format!("{}\n\n{text}", inc.warning("refined")),
            None => text,
        }
    }

    /// The optima as a JSON array (the `--json` output, `optima.json`).
    pub fn json(&self) -> serde_json::Value {
        output::json_array(&self.report)
    }

    /// Creates `dir` and writes every file of `trainsweep refine` into it, each atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_optima(dir, &self.report)?;
        io::write_atomic(&dir.join("report.txt"), self.text(true).as_bytes())?;
        let mut json = output::report_json(&self.report);
        if let Some(inc) = &self.incomplete {
            json["incomplete"] = inc.to_json();
        }
        io::write_json(&dir.join("refine.json"), &json)?;
        let Some(w) = self.report.winner() else {
            return Ok(());
        };
        let (eval, traj) = record(&self.params, &w.design, &self.report.options.sim);
        let title = format!(
            "Refined optimum: {}, piston {}, t_finish {:.6} s",
            w.design.material,
            w.design.placement,
            eval.outcome.t_finish_s.unwrap_or(f64::NAN)
        );
        report::plot_trajectory(
            &traj,
            &eval,
            &self.params,
            &title,
            &dir.join("winner.png"),
            &dir.join("winner.svg"),
        )?;
        io::write_atomic(&dir.join("winner_trajectory.csv"), traj.to_csv().as_bytes())?;
        write_design(&dir.join("winner.toml"), &w.design)
    }
}

/// `optima.json` and `candidates.csv` (what the main job keeps of a refinement) in `dir`.
pub(crate) fn write_optima(dir: &Path, r: &RefineReport) -> Result<()> {
    io::create_dir(dir)?;
    io::write_json(&dir.join("optima.json"), &output::json_array(r))?;
    io::write_atomic(
        &dir.join("candidates.csv"),
        output::candidates_csv(r).as_bytes(),
    )
}
