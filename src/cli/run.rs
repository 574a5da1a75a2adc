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
//! Exit codes: 0 a feasible realistic train was found, 1 the job ran but found none (the report
//! says why), 2 bad input or an I/O error.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use serde_json::json;
use trainsweep::parts::{
    self, Catalogue, PartsList, RealisticTrain, RobustnessOptions, SearchOptions, SearchReport,
};
use trainsweep::refine::{self, output, RefineOptions};
use trainsweep::report::{self, run::RealisticSection, run::RunReport};
use trainsweep::robust::{self, RobustModel, StudyOptions, Uncertainty};
use trainsweep::sweep::{self, Plan, RunOptions, Spec};
use trainsweep::{record, Material, Params, Placement, SimOptions};

/// The main job's sweep, built in.
const DEFAULT_SPEC: &str = include_str!("../../sweeps/default.toml");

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
Writes OUT/report.md (the memo: optimum table, plots, parts list, realistic finish time, \
robustness), OUT/report.json, the plots OUT/optimum.{png,svg} and OUT/realistic.{png,svg} with \
their trajectories as CSV, and each stage's own files in OUT/sweep, OUT/refine and OUT/parts.

Exit codes: 0 a feasible realistic train was found, 1 none was (the report says why), 2 bad input.")]
pub struct Args {
    /// Sweep spec (TOML); default: the built-in sweeps/default.toml.
    pub spec: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out/run")]
    pub out: PathBuf,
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
    /// Model file (TOML) overriding fixed parameters, bounds or densities.
    #[arg(long, value_name = "FILE.toml")]
    pub model: Option<PathBuf>,
    /// Worker threads (default: every core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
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
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Progress lines on stderr, with the time since the start.
struct Progress {
    quiet: bool,
    started: Instant,
}

impl Progress {
    fn say(&self, msg: &str) {
        if !self.quiet {
            eprintln!(
                "run [{:>6.1} s] {msg}",
                self.started.elapsed().as_secs_f64()
            );
        }
    }
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    // Everything that can be wrong with the input is checked before any work starts.
    let params = match &args.model {
        Some(path) => super::given(Params::from_file(path), "--model")?,
        None => Params::default(),
    };
    let (mut spec, spec_label) = match &args.spec {
        Some(path) => (
            super::given(
                Spec::from_file(path),
                "SPEC (the sweep spec, e.g. sweeps/smoke.toml)",
            )?,
            path.display().to_string(),
        ),
        None => (
            Spec::from_toml(Path::new("sweeps/default.toml (built in)"), DEFAULT_SPEC)?,
            "sweeps/default.toml (built in)".to_string(),
        ),
    };
    spec.model_file = args.model.clone();
    let catalogue = match &args.catalogue {
        Some(path) => super::given(Catalogue::from_file(path), "--catalogue")?,
        None => Catalogue::embedded(),
    };
    let unc = Uncertainty {
        gauge_error_pa: args.gauge_psi * robust::PSI_PA,
        ..Uncertainty::default()
    };
    let robust_model = RobustModel::new(&params, unc)?;
    let sweep_dir = args.out.join("sweep");
    spec.output.dir = sweep_dir.clone();
    let keep = match (args.keep, &args.spec) {
        (Some(k), _) => Some(k),
        (None, None) => Some(KeepArg::Top),
        (None, Some(_)) => None,
    };
    if let Some(k) = keep {
        let top = sweep::spec::DEFAULT_TOP_K.max(u64::from(args.top));
        (spec.output.keep, spec.output.infeasible_k) = match k {
            KeepArg::All => (sweep::Keep::All, 0),
            KeepArg::Feasible => (sweep::Keep::Feasible, 0),
            // Refinement takes the `--top` fastest feasible rows of each group and fills up
            // with its least infeasible ones: each chunk keeps at least that many of both.
            KeepArg::Top => (sweep::Keep::Top(top), top),
        };
    }
    let sim = SimOptions::with_dt(spec.dt_s);
    let mut plan = Plan::new(spec, params.clone(), args.yes)?;
    // The sweep resumes (below), with the file settings of what is already there.
    if let Some(note) = sweep::adopt_file_settings(&mut plan)? {
        eprintln!("{note}");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.map_or(0, |n| n as usize))
        .build()
        .context("cannot start the worker threads")?;
    let progress = Progress {
        quiet: args.quiet,
        started: Instant::now(),
    };
    let mut stages: Vec<(&'static str, f64)> = Vec::new();

    // 1. Sweep.
    progress.say(&format!(
        "sweep: {} rows of {spec_label} into {}",
        plan.rows(),
        sweep_dir.display()
    ));
    let t = Instant::now();
    // The sweep resumes: rerunning `run` after a stop (or on the same inputs) keeps every
    // chunk already written.
    let signals = super::signals::Signals::install(
        "run the same `trainsweep run` command again: every finished chunk of the sweep is \
         reused (checked, and a sweep stopped midway continues), and the stages after it run \
         again",
    )?;
    let opts = RunOptions {
        threads: args.threads.map(|n| n as usize),
        progress: super::sweep::progress(args.quiet, 60.0)?,
        resume: true,
        shard: None,
        force: args.force,
        stop: Some(signals.stop.clone()),
    };
    let result = sweep::run(&plan, &opts);
    signals.exit_on_next();
    let summary = match result {
        Err(e @ trainsweep::Error::Interrupted { signal, .. }) => {
            eprintln!(
                "error: {e}\nresume with the same `trainsweep run` command: the sweep continues \
                 where it stopped"
            );
            return Ok(ExitCode::from((128 + signal) as u8));
        }
        r => r.with_context(|| format!("sweep {spec_label}"))?,
    };
    stages.push(("sweep", t.elapsed().as_secs_f64()));
    let (_, feasible, _) = summary.total();
    progress.say(&if summary.files_resumed == summary.files {
        format!(
            "sweep: {feasible} feasible rows of {}, every chunk file reused from {} (checked)",
            summary.rows,
            sweep_dir.display()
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

    // 2. Refine.
    let t = Instant::now();
    let set = pool.install(|| refine::read_candidates(&params, &sweep_dir, args.top as usize))?;
    progress.say(&format!(
        "refine: {} candidates in {} material/placement groups",
        set.len(),
        set.groups.len()
    ));
    let ropts = RefineOptions {
        sim,
        ..RefineOptions::default()
    };
    let refined = pool.install(|| refine::refine(&params, &set, &ropts))?;
    let refine_dir = args.out.join("refine");
    write_refine_files(&refine_dir, &refined)?;
    stages.push(("refine", t.elapsed().as_secs_f64()));
    match refined.winner() {
        Some(w) => progress.say(&format!(
            "refine: winner {} piston {} at {:.6} s",
            w.design.material,
            w.design.placement,
            w.outcome.t_finish_s.unwrap_or(f64::NAN)
        )),
        None => progress.say("refine: no feasible design for any material"),
    }

    // 3. Parts: per material and placement, with that group's optimum as the ideal.
    let t = Instant::now();
    let sopts = SearchOptions {
        sim,
        ..SearchOptions::default()
    };
    let mut searches: Vec<SearchReport> = Vec::new();
    for m in Material::ALL {
        for pl in Placement::ALL {
            let ideal = refined
                .groups
                .iter()
                .find(|g| g.material == m && g.placement == pl)
                .and_then(|g| g.optimum())
                .map(|e| e.design);
            let r = pool
                .install(|| parts::search(&params, &catalogue, m, pl, ideal.as_ref(), &sopts))
                .with_context(|| format!("searching the catalogue for {m}, piston {pl}"))?;
            searches.push(r);
        }
    }
    let realistic: Option<&RealisticTrain> = searches
        .iter()
        .filter_map(|r| r.best.as_ref())
        .min_by(|a, b| a.t_finish_s().total_cmp(&b.t_finish_s()));
    stages.push(("parts", t.elapsed().as_secs_f64()));
    match realistic {
        Some(r) => progress.say(&format!(
            "parts: fastest realistic train {} piston {} at {:.6} s",
            r.material,
            r.placement,
            r.t_finish_s()
        )),
        None => progress.say("parts: no feasible realistic train in the catalogue"),
    }

    // 4. Robust design: the default box, the trade-off, Monte Carlo, the robust catalogue train.
    let t = Instant::now();
    let out = &args.out;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))?;
    let study = if args.no_robust {
        None
    } else {
        Some(pool.install(|| {
            robust::study(
                &params,
                &set,
                unc,
                &robust::default_options(sim),
                &refined,
                &StudyOptions::default(),
            )
        })?)
    };
    let robust_searches = match &study {
        Some(_) => super::robust::robust_parts(&params, &catalogue, unc, sim, &pool)?,
        None => Vec::new(),
    };
    let robust_train = super::robust::fastest(&robust_searches);
    let robust_list = robust_train.map(PartsList::from_train);
    if let Some(study) = &study {
        let robust_dir = out.join("robust");
        super::create_out_dir(&robust_dir)?;
        trainsweep::io::write_atomic(
            &robust_dir.join("report.txt"),
            super::robust::text_report(study, &params).as_bytes(),
        )?;
        let mut rj = serde_json::to_string_pretty(&super::robust::study_json(study, &refined))?;
        rj.push('\n');
        trainsweep::io::write_atomic(&robust_dir.join("study.json"), rj.as_bytes())?;
        super::robust::write_tradeoff(out, study)?;
        stages.push(("robust", t.elapsed().as_secs_f64()));
    }
    match (study.as_ref().map(|s| s.robust.winner()), robust_train) {
        (None, _) => {}
        (Some(Some(w)), r) => progress.say(&format!(
            "robust: winner {} piston {} at {:.6} s worst case ({}); robust catalogue train {}",
            w.material,
            w.placement,
            w.worst_t_finish_s().unwrap_or(f64::NAN),
            unc.describe(),
            r.map_or("none".into(), |r| format!(
                "{} piston {} at {:.6} s worst case",
                r.material,
                r.placement,
                r.objective_t_finish_s()
            ))
        )),
        (Some(None), _) => progress.say("robust: no robust design for any material"),
    }

    // 5. Report: plots, data, report.md.
    let t = Instant::now();
    let optimum = refined.winner().map(|w| {
        let (eval, traj) = record(&params, &w.design, &sim);
        (eval, traj)
    });
    if let Some((eval, traj)) = &optimum {
        let title = format!(
            "Optimum: {}, piston {}, t_finish {:.6} s",
            eval.design.material,
            eval.design.placement,
            eval.outcome.t_finish_s.unwrap_or(f64::NAN)
        );
        report::plot_trajectory(
            traj,
            eval,
            &params,
            &title,
            &out.join("optimum.png"),
            &out.join("optimum.svg"),
        )?;
        trainsweep::io::write_atomic(
            &out.join("optimum_trajectory.csv"),
            traj.to_csv().as_bytes(),
        )?;
    }
    let design_maps = match &optimum {
        Some((eval, _)) => report::design_map::design_maps(&params, &sim, &eval.design, out)?,
        None => Vec::new(),
    };
    let ropt = RobustnessOptions::default();
    let realistic_parts = realistic.map(|r| {
        (
            r,
            PartsList::from_train(r),
            r.robustness(&params, &ropt),
            r.record(&params),
        )
    });
    if let Some((r, _, _, (eval, traj))) = &realistic_parts {
        let title = format!(
            "Realistic train: {}, piston {}, t_finish {:.6} s",
            r.material,
            r.placement,
            r.t_finish_s()
        );
        report::plot_trajectory(
            traj,
            eval,
            &params,
            &title,
            &out.join("realistic.png"),
            &out.join("realistic.svg"),
        )?;
        trainsweep::io::write_atomic(
            &out.join("realistic_trajectory.csv"),
            traj.to_csv().as_bytes(),
        )?;
    }
    stages.push(("report", t.elapsed().as_secs_f64()));
    let memo = RunReport {
        params: &params,
        spec_label: &spec_label,
        sweep: &summary,
        refine: &refined,
        optimum: optimum
            .as_ref()
            .map(|(e, _)| (e, "optimum.png", "optimum.svg")),
        parts: &searches,
        realistic: realistic_parts
            .as_ref()
            .map(|(train, parts, robustness, _)| RealisticSection {
                train,
                parts,
                robustness,
                plot_png: "realistic.png",
                plot_svg: "realistic.svg",
            }),
        stages: &stages,
        design_maps: &design_maps,
        robust: study
            .as_ref()
            .map(|study| report::robust_section::RobustSection {
                study,
                nominal: refined.winner(),
                model: &robust_model,
                tradeoff_png: "tradeoff.png",
                tradeoff_svg: "tradeoff.svg",
                realistic: robust_train.zip(robust_list.as_ref()),
            }),
    };
    trainsweep::io::write_atomic(&out.join("report.md"), memo.to_markdown().as_bytes())?;
    let data = json!({
        "sweep": serde_json::from_str::<serde_json::Value>(&summary.to_json())?,
        "optima": output::json_array(&refined),
        "handout": output::handout_json(&refined),
        "realistic": realistic_parts.as_ref().map(|(t, list, rob, _)| json!({
            "train": t.to_json(),
            "parts": list.to_json(),
            "robustness": serde_json::to_value(rob).unwrap_or_default(),
        })),
        "robust": study.as_ref().map(|s| super::robust::study_json(s, &refined)),
        "robust_realistic": robust_train.map(|t| t.to_json()),
        "stages_s": stages.iter().map(|(n, t)| json!({"stage": n, "seconds": t})).collect::<Vec<_>>(),
    });
    let mut text = serde_json::to_string_pretty(&data)?;
    text.push('\n');
    trainsweep::io::write_atomic(&out.join("report.json"), text.as_bytes())?;
    progress.say(&format!("report: {}", out.join("report.md").display()));

    println!("{}", out.join("report.md").display());
    Ok(if realistic.is_some() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The refinement's own files, as `trainsweep refine` writes them.
fn write_refine_files(dir: &Path, r: &refine::RefineReport) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
    let mut optima = serde_json::to_string_pretty(&output::json_array(r))?;
    optima.push('\n');
    trainsweep::io::write_atomic(&dir.join("optima.json"), optima.as_bytes())?;
    trainsweep::io::write_atomic(
        &dir.join("candidates.csv"),
        output::candidates_csv(r).as_bytes(),
    )?;
    Ok(())
}
