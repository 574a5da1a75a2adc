//! The main job, from nothing to the report: [`run`] composes the stages.
//!
//! 1. **sweep** the spec (default: the embedded `sweeps/default.toml`) into `OUT/sweep`,
//!    keeping by default only what the later stages read (`keep = "top"`); rerunning
//!    resumes it;
//! 2. **refine** the best `top` candidates of every material and placement (`OUT/refine`);
//! 3. **parts**: the fastest train buildable from the catalogue, per material and placement;
//! 4. **robust** (when asked): the robust optimum of every material and placement under the
//!    uncertainty box, the trade-off of the winner's group, the Monte Carlo check, and the
//!    robust realistic train (`OUT/robust`, `OUT/tradeoff.*`);
//! 5. **report**: `OUT/report.md` with the optimum table, the plots of the optimum and of the
//!    realistic train, the design maps, the parts list, its finish time and robustness, and
//!    the section "A train that survives race day"; `OUT/report.json` holds the same numbers.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::builder::TypedValueParser as _;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::inputs::{ModelFile, Threads};
use super::refine::{write_optima, RefineConfig, RefineResult, DEFAULT_TOP};
use super::robust::{fastest, study_json, text_report, write_tradeoff, UncertaintyInput};
use crate::error::Result;
use crate::io;
use crate::model::{Design, Material, Params, Placement};
use crate::observe::Observer;
use crate::parts::{
    Catalogue, PartsList, RealisticTrain, Robustness, RobustnessOptions, SearchOptions,
    SearchReport,
};
use crate::refine::{output, RefineOptions, RefineReport};
use crate::report::{self, run::RealisticSection, run::RunReport};
use crate::robust::{RobustModel, Study, StudyOptions, Uncertainty};
use crate::sim::{record, Evaluation, SimOptions, Trajectory};
use crate::sweep::{self, Plan, Progress, RunOptions, Spec, Summary};

/// The main job's sweep, built in (`sweeps/default.toml`).
pub const DEFAULT_SPEC: &str = include_str!("../../sweeps/default.toml");
/// Where [`DEFAULT_SPEC`] says it comes from in messages and the report.
pub const DEFAULT_SPEC_LABEL: &str = "sweeps/default.toml (built in)";

/// Everything `trainsweep run` is told: the sweep, what it keeps, the later stages' settings
/// and where the report goes (the command line flattens it into its flags; Python and code
/// fill it through serde). The refinement's options are those of refine and of the robust
/// stage's searches.
#[derive(Debug, Clone, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct RunConfig {
    /// Sweep spec (TOML); default: the built-in sweeps/default.toml.
    #[arg(value_name = "SPEC")]
    pub spec: Option<PathBuf>,

    /// Output directory, created.
    #[arg(long, value_name = "DIR", default_value = "out/run")]
    pub out: PathBuf,

    /// Sweep rows to keep: all (the full dataset: 3.0 GB for the default spec), feasible, or
    /// top (per chunk file, material and placement, the max(100, --top) fastest feasible and
    /// as many least infeasible designs: everything refinement reads) [default: top for the
    /// built-in spec, the spec's own `output.keep` for a spec file].
    #[arg(long, value_name = "MODE", value_parser = clap::builder::PossibleValuesParser::new(["all", "feasible", "top"])
          .try_map(|s| s.parse::<sweep::Keep>()))]
    pub keep: Option<sweep::Keep>,

    /// Candidates refined per material and placement.
    #[arg(long, value_name = "K", default_value_t = DEFAULT_TOP,
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub top: u32,

    /// Parts catalogue (TOML or CSV); default: the built-in one.
    #[arg(long, value_name = "FILE")]
    pub catalogue: Option<PathBuf>,

    /// The model file (`--model`).
    #[command(flatten)]
    #[serde(flatten)]
    pub model: ModelFile,

    /// Worker threads (`--threads`).
    #[command(flatten)]
    #[serde(flatten)]
    pub threads: Threads,

    /// Run a sweep of more than 10^10 rows.
    #[arg(long, short = 'y')]
    pub yes: bool,

    /// Start the sweep even when its expected output is larger than the free space.
    #[arg(long)]
    pub force: bool,

    /// The robust-design stage's uncertainty box (docs/robust.md).
    #[command(flatten)]
    #[serde(flatten)]
    pub uncertainty: UncertaintyInput,

    /// Run the robust-design stage and its report section.
    #[arg(long = "no-robust", action = clap::ArgAction::SetFalse,
          help = "Skip the robust-design stage and its report section.")]
    pub robust: bool,

    /// Method, tolerances and checks of the refine stage's optimiser.
    #[command(flatten)]
    #[serde(flatten)]
    pub options: RefineOptions,

    /// How the sweep shows its progress on stderr (the command line picks a bar on a
    /// terminal, lines in a log).
    #[arg(skip)]
    #[serde(skip)]
    pub progress: Progress,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            spec: None,
            out: PathBuf::from("out/run"),
            keep: None,
            top: DEFAULT_TOP,
            catalogue: None,
            model: ModelFile::default(),
            threads: Threads::default(),
            yes: false,
            force: false,
            uncertainty: UncertaintyInput::default(),
            robust: true,
            options: RefineOptions::default(),
            progress: Progress::Hidden,
        }
    }
}

impl RunConfig {
    /// The built-in job into `out`: the embedded default spec, model and catalogue, with the
    /// robust stage at ±1 psi.
    pub fn default_in(out: &Path) -> Self {
        RunConfig {
            out: out.to_path_buf(),
            ..RunConfig::default()
        }
    }

    /// The job: every file read and every setting checked, before any work starts.
    fn job(&self) -> Result<RunJob> {
        let params = self.model.load_or_default()?;
        let (mut spec, spec_label) = match &self.spec {
            Some(path) => (
                Spec::from_file(path)
                    .map_err(|e| e.naming_flag("SPEC (the sweep spec, e.g. sweeps/smoke.toml)"))?,
                path.display().to_string(),
            ),
            None => (
                Spec::from_toml(Path::new(DEFAULT_SPEC_LABEL), DEFAULT_SPEC)?,
                DEFAULT_SPEC_LABEL.to_string(),
            ),
        };
        spec.model_file = self.model.model.clone();
        let catalogue = match &self.catalogue {
            Some(path) => Catalogue::from_file(path).map_err(|e| e.naming_flag("--catalogue"))?,
            None => Catalogue::embedded(),
        };
        super::refine::check_top(self.top)?;
        self.options.validate()?;
        let uncertainty = match self.robust {
            true => Some(self.uncertainty.get(&params)?),
            false => None,
        };
        Ok(RunJob {
            spec,
            spec_label,
            params,
            catalogue,
            out: self.out.clone(),
            // The built-in spec keeps what the later stages read; a spec file its own. The
            // `k` of `top` is set by `plan` from `--top`, whatever it is here.
            keep: self
                .keep
                .or(self.spec.is_none().then_some(sweep::Keep::Top(0))),
            top: self.top as usize,
            uncertainty,
            options: self.options.clone(),
            confirmed: self.yes,
            force: self.force,
            threads: self.threads.get(),
            progress: self.progress,
        })
    }
}

/// The main job's inputs, read and checked ([`RunConfig::job`]).
#[derive(Debug, Clone)]
struct RunJob {
    /// The sweep spec; its `output.dir` is set to `OUT/sweep`.
    spec: Spec,
    /// Where the spec came from, for messages and the report.
    spec_label: String,
    params: Params,
    catalogue: Catalogue,
    /// The output directory.
    out: PathBuf,
    /// Sweep rows to keep (`None`: the spec's own `output.keep`).
    keep: Option<sweep::Keep>,
    /// Candidates refined per material and placement.
    top: usize,
    /// The robust stage's uncertainty box (`None`: no robust stage).
    uncertainty: Option<Uncertainty>,
    /// The refinement's options (refine and robust).
    options: RefineOptions,
    /// Run a sweep of more than 10^10 rows.
    confirmed: bool,
    /// Start the sweep even when its output may not fit on the disk.
    force: bool,
    /// Worker threads (`None`: every core); the results do not depend on it.
    threads: Option<usize>,
    /// The sweep's progress display.
    progress: Progress,
}

impl RunJob {
    /// The sweep's directory, `OUT/sweep`.
    fn sweep_dir(&self) -> PathBuf {
        self.out.join("sweep")
    }
}

/// Everything the main job found; the report is on disk when this exists.
#[derive(Debug)]
pub struct RunResult {
    /// The sweep's summary.
    pub summary: Summary,
    /// The refined optima.
    pub refined: RefineReport,
    /// The catalogue search of every material and placement.
    pub searches: Vec<SearchReport>,
    /// The robust study, when it ran.
    pub study: Option<Study>,
    /// The robust catalogue searches, when the robust stage ran.
    pub robust_searches: Vec<SearchReport>,
    /// Wall time of each stage (name, seconds).
    pub stages: Vec<(&'static str, f64)>,
    /// `OUT/report.md`.
    pub report: PathBuf,
}

impl RunResult {
    /// The fastest realistic (catalogue) train.
    pub fn realistic(&self) -> Option<&RealisticTrain> {
        fastest_nominal(&self.searches)
    }

    /// Whether a feasible realistic train was found.
    pub fn success(&self) -> bool {
        self.realistic().is_some()
    }
}

fn fastest_nominal(searches: &[SearchReport]) -> Option<&RealisticTrain> {
    searches
        .iter()
        .filter_map(|r| r.best.as_ref())
        .min_by(|a, b| a.t_finish_s().total_cmp(&b.t_finish_s()))
}

/// Runs the main job: sweep, refine, parts, robust, report. Every input is checked before any
/// work starts. A stop request during the sweep returns [`crate::Error::Interrupted`]; running
/// the same job again continues the sweep where it stopped, and reuses it when it is complete.
///
/// ```no_run
/// use std::path::Path;
/// use trainsweep::pipeline::{self, Log, RunConfig};
/// let config = RunConfig::default_in(Path::new("out/run"));
/// let result = pipeline::run(&config, &Log::new("run")).unwrap();
/// println!("{} ({})", result.report.display(), result.success());
/// ```
pub fn run(config: &RunConfig, obs: &dyn Observer) -> Result<RunResult> {
    let job = &config.job()?;
    let robust_model = match job.uncertainty {
        Some(unc) => Some(RobustModel::new(&job.params, unc)?),
        None => None,
    };
    let plan = plan(job, obs)?;
    let sim = SimOptions::with_dt(plan.spec.dt_s);
    let pool = super::thread_pool(job.threads)?;
    let mut stages: Vec<(&'static str, f64)> = Vec::new();

    let t = Instant::now();
    let summary = sweep_stage(job, &plan, obs)?;
    stages.push(("sweep", t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let refine = refine_stage(job, obs)?;
    let refined = &refine.report;
    stages.push(("refine", t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let searches = pool.install(|| parts_stage(job, sim, refined, obs))?;
    stages.push(("parts", t.elapsed().as_secs_f64()));

    let t = Instant::now();
    io::create_dir(&job.out)?;
    let robust = match (job.uncertainty, &robust_model) {
        (Some(unc), Some(model)) => {
            let r = robust_stage(job, sim, unc, &refine, &pool, obs)?;
            stages.push(("robust", t.elapsed().as_secs_f64()));
            Some((r, model))
        }
        _ => None,
    };

    let t = Instant::now();
    let drawn = Drawn::new(job, sim, refined, &searches)?;
    stages.push(("report", t.elapsed().as_secs_f64()));
    let (study, robust_searches) = match robust {
        Some(((study, searches), _)) => (Some(study), searches),
        None => (None, Vec::new()),
    };
    let memo = Memo {
        job,
        summary: &summary,
        refined,
        searches: &searches,
        study: study.as_ref(),
        robust_searches: &robust_searches,
        robust_model: robust_model.as_ref(),
        stages: &stages,
    };
    let report = memo.write(&drawn)?;
    obs.say(&format!("report: {}", report.display()));
    Ok(RunResult {
        summary,
        refined: refine.report,
        searches,
        study,
        robust_searches,
        stages,
        report,
    })
}

/// The sweep's plan: the spec into `OUT/sweep` with the rows the job keeps, resuming with the
/// file settings of what is already there.
fn plan(job: &RunJob, obs: &dyn Observer) -> Result<Plan> {
    let mut spec = job.spec.clone();
    spec.output.dir = job.sweep_dir();
    if let Some(k) = job.keep {
        let top = sweep::spec::DEFAULT_TOP_K.max(job.top as u64);
        (spec.output.keep, spec.output.infeasible_k) = match k {
            // Refinement takes the `top` fastest feasible rows of each group and fills up
            // with its least infeasible ones: each chunk keeps at least that many of both.
            sweep::Keep::Top(_) => (sweep::Keep::Top(top), top),
            k => (k, 0),
        };
    }
    let mut plan = Plan::new(spec, job.params.clone(), job.confirmed)?;
    if let Some(note) = sweep::adopt_file_settings(&mut plan)? {
        obs.note(&format!("{note}\n"));
    }
    Ok(plan)
}

/// 1. The sweep, resumed: rerunning keeps every chunk already written.
fn sweep_stage(job: &RunJob, plan: &Plan, obs: &dyn Observer) -> Result<Summary> {
    let dir = job.sweep_dir();
    obs.say(&format!(
        "sweep: {} rows of {} into {}",
        plan.rows(),
        job.spec_label,
        dir.display()
    ));
    let opts = RunOptions {
        threads: job.threads,
        progress: job.progress,
        resume: true,
        shard: None,
        force: job.force,
        stop: obs.stop_flag(),
    };
    let result = sweep::run(plan, &opts);
    let summary = match result {
        Err(e @ crate::Error::Interrupted { .. }) => return Err(e),
        r => r.map_err(|e| e.context(format!("sweep {}", job.spec_label)))?,
    };
    let (_, feasible, _) = summary.total();
    obs.say(&if summary.files_resumed == summary.files {
        format!(
            "sweep: {feasible} feasible rows of {}, every chunk file reused from {} (checked)",
            summary.rows,
            dir.display()
        )
    } else {
        format!(
            "sweep: done, {feasible} feasible rows of {} ({:.0} rows/s{})",
            summary.rows,
            summary.rows_per_s,
            if summary.files_resumed > 0 {
                format!(", {} chunk files kept from before", summary.files_resumed)
            } else {
                String::new()
            }
        )
    });
    Ok(summary)
}

/// 2. Refinement of the sweep's candidates (the refine stage with its defaults); what the
///    main job keeps of it in `OUT/refine`.
fn refine_stage(job: &RunJob, obs: &dyn Observer) -> Result<RefineResult> {
    let config = RefineConfig {
        top: job.top as u32,
        threads: Threads {
            threads: job.threads.map(|n| n as u32),
        },
        options: job.options.clone(),
        ..RefineConfig::of(&job.sweep_dir())
    };
    let refine = super::refine::refine(&config, obs)?;
    write_optima(&job.out.join("refine"), &refine.report)?;
    match refine.report.winner() {
        Some(w) => obs.say(&format!(
            "refine: winner {} piston {} at {:.6} s",
            w.design.material,
            w.design.placement,
            w.outcome.t_finish_s.unwrap_or(f64::NAN)
        )),
        None => obs.say("refine: no feasible design for any material"),
    }
    Ok(refine)
}

/// 3. The catalogue search of every material and placement, each with its group's optimum
///    as the ideal.
fn parts_stage(
    job: &RunJob,
    sim: SimOptions,
    refined: &RefineReport,
    obs: &dyn Observer,
) -> Result<Vec<SearchReport>> {
    let sopts = SearchOptions {
        sim,
        ..SearchOptions::default()
    };
    let groups: Vec<(Material, Placement, Option<Design>)> = Material::ALL
        .into_iter()
        .flat_map(|m| Placement::ALL.map(|pl| (m, pl)))
        .map(|(m, pl)| {
            let ideal = refined
                .groups
                .iter()
                .find(|g| g.material == m && g.placement == pl)
                .and_then(|g| g.optimum())
                .map(|e| e.design);
            (m, pl, ideal)
        })
        .collect();
    let searches = super::parts::search(
        &job.params,
        &job.catalogue,
        &groups,
        &sopts,
        "searching the catalogue for",
        obs,
    )?;
    match fastest_nominal(&searches) {
        Some(r) => obs.say(&format!(
            "parts: fastest realistic train {} piston {} at {:.6} s",
            r.material,
            r.placement,
            r.t_finish_s()
        )),
        None => obs.say("parts: no feasible realistic train in the catalogue"),
    }
    Ok(searches)
}

/// 4. The robust study and the robust catalogue train (the robust stage with its defaults,
///    from the refine stage's candidates and optima); `OUT/robust` and the trade-off files.
fn robust_stage(
    job: &RunJob,
    sim: SimOptions,
    unc: Uncertainty,
    refine: &RefineResult,
    pool: &rayon::ThreadPool,
    obs: &dyn Observer,
) -> Result<(Study, Vec<SearchReport>)> {
    let options = RefineOptions {
        sim,
        ..job.options.clone()
    };
    let stage = super::robust::Stage {
        params: &job.params,
        set: &refine.candidates,
        nominal: &refine.report,
        unc,
        options: &options,
        study: StudyOptions {
            seed: job.options.check.seed,
            ..StudyOptions::default()
        },
        catalogue: Some(&job.catalogue),
    };
    let (study, searches) = stage.run(pool, obs)?;
    let dir = job.out.join("robust");
    io::create_dir(&dir)?;
    io::write_atomic(
        &dir.join("report.txt"),
        text_report(&study, &job.params).as_bytes(),
    )?;
    io::write_json(&dir.join("study.json"), &study_json(&study, &refine.report))?;
    write_tradeoff(&job.out, &study)?;
    let train = fastest(&searches);
    match study.robust.winner() {
        Some(w) => obs.say(&format!(
            "robust: winner {} piston {} at {:.6} s worst case ({}); robust catalogue train {}",
            w.material,
            w.placement,
            w.worst_t_finish_s().unwrap_or(f64::NAN),
            unc.describe(),
            train.map_or("none".into(), |r| format!(
                "{} piston {} at {:.6} s worst case",
                r.material,
                r.placement,
                r.objective_t_finish_s()
            ))
        )),
        None => obs.say("robust: no robust design for any material"),
    }
    Ok((study, searches))
}

/// 5a. The report's figures: the optimum's and the realistic train's plots and trajectories,
/// and the design maps.
struct Drawn {
    optimum: Option<(Evaluation, Trajectory)>,
    design_maps: Vec<report::design_map::DesignMap>,
    realistic: Option<(RealisticTrain, PartsList, Robustness)>,
}

impl Drawn {
    fn new(
        job: &RunJob,
        sim: SimOptions,
        refined: &RefineReport,
        searches: &[SearchReport],
    ) -> Result<Self> {
        let out = &job.out;
        let optimum = refined
            .winner()
            .map(|w| record(&job.params, &w.design, &sim));
        if let Some((eval, traj)) = &optimum {
            let title = format!(
                "Optimum: {}, piston {}, t_finish {:.6} s",
                eval.design.material,
                eval.design.placement,
                eval.outcome.t_finish_s.unwrap_or(f64::NAN)
            );
            plot(job, traj, eval, &title, "optimum")?;
        }
        let design_maps = match &optimum {
            Some((eval, _)) => {
                report::design_map::design_maps(&job.params, &sim, &eval.design, out)?
            }
            None => Vec::new(),
        };
        let realistic = fastest_nominal(searches).map(|r| {
            let robustness = r.robustness(&job.params, &RobustnessOptions::default());
            (r.clone(), PartsList::from_train(r), robustness)
        });
        if let Some((r, _, _)) = &realistic {
            let (eval, traj) = r.record(&job.params);
            let title = format!(
                "Realistic train: {}, piston {}, t_finish {:.6} s",
                r.material,
                r.placement,
                r.t_finish_s()
            );
            plot(job, &traj, &eval, &title, "realistic")?;
        }
        Ok(Drawn {
            optimum,
            design_maps,
            realistic,
        })
    }
}

/// `OUT/NAME.png`, `.svg` and `NAME_trajectory.csv`.
fn plot(job: &RunJob, traj: &Trajectory, eval: &Evaluation, title: &str, name: &str) -> Result<()> {
    let out = &job.out;
    report::plot_trajectory(
        traj,
        eval,
        &job.params,
        title,
        &out.join(format!("{name}.png")),
        &out.join(format!("{name}.svg")),
    )?;
    io::write_atomic(
        &out.join(format!("{name}_trajectory.csv")),
        traj.to_csv().as_bytes(),
    )
}

/// 5b. What `report.md` and `report.json` are made from.
struct Memo<'a> {
    job: &'a RunJob,
    summary: &'a Summary,
    refined: &'a RefineReport,
    searches: &'a [SearchReport],
    study: Option<&'a Study>,
    robust_searches: &'a [SearchReport],
    robust_model: Option<&'a RobustModel>,
    stages: &'a [(&'static str, f64)],
}

impl Memo<'_> {
    /// Writes `report.md` and `report.json`; returns the path of `report.md`.
    fn write(&self, drawn: &Drawn) -> Result<PathBuf> {
        let out = &self.job.out;
        let robust_train = fastest(self.robust_searches);
        let robust_list = robust_train.map(PartsList::from_train);
        let memo = RunReport {
            params: &self.job.params,
            spec_label: &self.job.spec_label,
            sweep: self.summary,
            refine: self.refined,
            optimum: drawn
                .optimum
                .as_ref()
                .map(|(e, _)| (e, "optimum.png", "optimum.svg")),
            parts: self.searches,
            realistic: drawn.realistic.as_ref().map(|(train, parts, robustness)| {
                RealisticSection {
                    train,
                    parts,
                    robustness,
                    plot_png: "realistic.png",
                    plot_svg: "realistic.svg",
                }
            }),
            stages: self.stages,
            design_maps: &drawn.design_maps,
            robust: self.study.zip(self.robust_model).map(|(study, model)| {
                report::robust_section::RobustSection {
                    study,
                    nominal: self.refined.winner(),
                    model,
                    tradeoff_png: "tradeoff.png",
                    tradeoff_svg: "tradeoff.svg",
                    realistic: robust_train.zip(robust_list.as_ref()),
                }
            }),
        };
        let path = out.join("report.md");
        io::write_atomic(&path, memo.to_markdown().as_bytes())?;
        io::write_json(&out.join("report.json"), &self.json(drawn))?;
        Ok(path)
    }

    /// `report.json`.
    fn json(&self, drawn: &Drawn) -> Value {
        let realistic = drawn.realistic.as_ref().map(|(t, list, rob)| {
            json!({"train": t.to_json(), "parts": list.to_json(), "robustness": rob})
        });
        let stages: Vec<Value> = self
            .stages
            .iter()
            .map(|(n, t)| json!({"stage": n, "seconds": t}))
            .collect();
        json!({
            "handout": self.refined.handout,
            "optima": output::json_array(self.refined),
            "realistic": realistic,
            "robust": self.study.map(|s| study_json(s, self.refined)),
            "robust_realistic": fastest(self.robust_searches).map(RealisticTrain::to_json),
            "stages_s": stages,
            "sweep": self.summary,
        })
    }
}
