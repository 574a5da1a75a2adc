//! Refine a dataset's best candidates to the fastest feasible train of every material and
//! placement, and the files `trainsweep refine` writes: `report.txt` (every table),
//! `optima.json`, `refine.json`, `candidates.csv`, and the winner's `winner.png`, `.svg`,
//! `winner_trajectory.csv` and `winner.toml`.

use std::path::{Path, PathBuf};

use super::observe::Observer;
use super::simulate::write_design;
use crate::error::Result;
use crate::model::Params;
use crate::refine::{self, output, CandidateSet, RefineOptions, RefineReport};
use crate::sim::{record, SimOptions};
use crate::{io, report};

/// The model and step a stage reading `dataset` runs with: the dataset's own (from its files'
/// footers) unless `params` or `dt_s` override them. The step is checked against the model;
/// `dt_field` names the step in the message of a bad one (`--dt`, `dt_s`), and `model_file`
/// the model file it was checked with.
pub fn dataset_inputs(
    dataset: &Path,
    params: Option<Params>,
    model_file: Option<&Path>,
    dt_s: Option<f64>,
    dt_field: &str,
) -> Result<(Params, SimOptions)> {
    let info = refine::candidates::dataset_model(dataset)?;
    let params = params.unwrap_or(info.params);
    let sim = SimOptions::with_dt(dt_s.unwrap_or(info.dt_s));
    let field = match (dt_s, model_file) {
        (Some(_), None) => dt_field.to_string(),
        (Some(_), Some(m)) => format!("{dt_field} (with --model {})", m.display()),
        (None, _) => format!("{}: the sweep's dt_s", info.file.display()),
    };
    sim.check(&params, &field)?;
    Ok((params, sim))
}

/// What to refine: a dataset's top candidates under a model, with validated options.
#[derive(Debug, Clone)]
pub struct RefineJob {
    /// The sweep's dataset directory.
    pub dataset: PathBuf,
    /// Candidates per material and placement (the fastest feasible, filled up with the least
    /// infeasible).
    pub top: usize,
    pub params: Params,
    pub options: RefineOptions,
    /// Worker threads (`None`: every core); the results do not depend on it.
    pub threads: Option<usize>,
}

/// The refined optima with the model they were refined under.
#[derive(Debug, Clone)]
pub struct RefineResult {
    pub params: Params,
    pub options: RefineOptions,
    pub report: RefineReport,
}

/// Reads the candidates and refines them (nominal model).
///
/// ```no_run
/// use std::path::Path;
/// use trainsweep::pipeline::{self, Log, RefineJob};
/// use trainsweep::refine::RefineOptions;
/// let dataset = Path::new("out/default");
/// let (params, sim) = pipeline::dataset_inputs(dataset, None, None, None, "dt_s").unwrap();
/// let job = RefineJob {
///     dataset: dataset.to_path_buf(),
///     top: 20,
///     params,
///     options: RefineOptions { sim, ..RefineOptions::default() },
///     threads: None,
/// };
/// let result = pipeline::refine(&job, &Log::new("refine")).unwrap();
/// result.write(Path::new("out/refine")).unwrap();
/// println!("{}", result.text(false));
/// ```
pub fn refine(job: &RefineJob, obs: &dyn Observer) -> Result<RefineResult> {
    job.options.validate()?;
    let pool = super::thread_pool(job.threads)?;
    let set = read_candidates(&pool, &job.params, &job.dataset, job.top, obs)?;
    let report = pool.install(|| refine::refine(&job.params, &set, &job.options))?;
    obs.say(&format!(
        "{} kernel evaluations, {} in local checks",
        report.kernel_evals(),
        report.check_evals()
    ));
    Ok(RefineResult {
        params: job.params.clone(),
        options: job.options.clone(),
        report,
    })
}

/// The `top` candidates per material and placement of `dataset`, read on `pool`, with a
/// progress line.
pub(crate) fn read_candidates(
    pool: &rayon::ThreadPool,
    params: &Params,
    dataset: &Path,
    top: usize,
    obs: &dyn Observer,
) -> Result<CandidateSet> {
    let set = pool.install(|| refine::read_candidates(params, dataset, top))?;
    obs.say(&format!(
        "{} candidates for {} material/placement groups from {}",
        set.len(),
        set.groups.len(),
        dataset.display()
    ));
    Ok(set)
}

impl RefineResult {
    /// Whether a winner was found and every optimum passed its local check.
    pub fn success(&self) -> bool {
        self.report.winner.is_some() && self.report.checks_passed()
    }

    /// Every table as text (`all_groups`: every group's item-5 table and margins too).
    pub fn text(&self, all_groups: bool) -> String {
        output::text_report(&self.report, &self.params, all_groups)
    }

    /// The optima as a JSON array (the `--json` output, `optima.json`).
    pub fn json(&self) -> serde_json::Value {
        output::json_array(&self.report)
    }

    /// Creates `dir` and writes every file of `trainsweep refine` into it, each atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_optima(dir, &self.report)?;
        io::write_atomic(&dir.join("report.txt"), self.text(true).as_bytes())?;
        io::write_json(&dir.join("refine.json"), &output::report_json(&self.report))?;
        let Some(w) = self.report.winner() else {
            return Ok(());
        };
        let (eval, traj) = record(&self.params, &w.design, &self.options.sim);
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
