//! The fastest train of every material and placement that still obeys every rule when the
//! gauge reads up to E off and C_r, C_d and mu_s are off by their relative errors; the
//! trade-off of the winner's group; Monte Carlo validation; and the robust catalogue train.
//!
//! The dataset's top candidates are read (the same rows refinement reads), refined nominally
//! (the nominal optima seed the robust search and are reported beside it), and the robust
//! study runs ([`crate::robust::study`]). [`RobustResult::write`] writes `report.txt`,
//! `robust.json`, `study.json`, `tradeoff.csv`/`.png`/`.svg`, `winner.toml` and
//! `winner.png`/`.svg` (the robust winner's slow corner).

use std::path::{Path, PathBuf};

use super::observe::Observer;
use super::simulate::write_design;
use crate::error::Result;
use crate::model::{Design, Material, Params, Placement};
use crate::parts::{Catalogue, RealisticTrain, SearchOptions, SearchReport};
use crate::refine::{self, CandidateSet, Nominal, RefineOptions, RefineReport};
use crate::robust::{self, output, RobustModel, Study, StudyOptions, Uncertainty, PSI_PA};
use crate::sim::{record, SimOptions};
use crate::{io, report};

/// What to study: a dataset's candidates, the uncertainty box, the options.
#[derive(Debug, Clone)]
pub struct RobustJob {
    /// The sweep's dataset directory.
    pub dataset: PathBuf,
    /// Candidates per material and placement read from the dataset.
    pub top: usize,
    pub params: Params,
    pub uncertainty: Uncertainty,
    /// Refinement options of the nominal and the robust search ([`robust::default_options`]).
    pub options: RefineOptions,
    pub study: StudyOptions,
    /// The catalogue of the robust realistic train (`None`: no parts search).
    pub catalogue: Option<Catalogue>,
    /// Worker threads (`None`: every core); the results do not depend on it.
    pub threads: Option<usize>,
}

/// The study with the nominal optima it started from and the robust catalogue searches.
#[derive(Debug, Clone)]
pub struct RobustResult {
    pub params: Params,
    pub sim: SimOptions,
    pub nominal: RefineReport,
    pub study: Study,
    /// The parts search with the robust objective, per material and placement (empty when
    /// skipped).
    pub searches: Vec<SearchReport>,
    /// Whether the parts search was skipped.
    pub parts_skipped: bool,
}

/// Refines nominally, runs the robust study and searches the catalogue with the robust
/// objective.
///
/// ```no_run
/// use std::path::Path;
/// use trainsweep::parts::Catalogue;
/// use trainsweep::pipeline::{self, Quiet, RobustJob};
/// use trainsweep::robust::{self, StudyOptions, Uncertainty, PSI_PA};
/// let dataset = Path::new("out/default");
/// let (params, sim) = pipeline::dataset_inputs(dataset, None, None, None, "dt_s").unwrap();
/// let job = RobustJob {
///     dataset: dataset.to_path_buf(),
///     top: 20,
///     params,
///     uncertainty: Uncertainty { gauge_error_pa: 0.5 * PSI_PA, ..Uncertainty::default() },
///     options: robust::default_options(sim),
///     study: StudyOptions::default(),
///     catalogue: Some(Catalogue::embedded()),
///     threads: None,
/// };
/// let result = pipeline::robust(&job, &Quiet).unwrap();
/// result.write(Path::new("out/robust")).unwrap();
/// assert!(result.success());
/// ```
pub fn robust(job: &RobustJob, obs: &dyn Observer) -> Result<RobustResult> {
    job.uncertainty.validate(&job.params)?;
    job.options.validate()?;
    let pool = super::thread_pool(job.threads)?;
    let set = super::refine::read_candidates(&pool, &job.params, &job.dataset, job.top, obs)?;
    let nominal =
        pool.install(|| refine::refine_with(&Nominal(&job.params), &set, &job.options))?;
    obs.say(&format!(
        "nominal optima refined (winner {})",
        nominal
            .winner()
            .and_then(|e| e.outcome.t_finish_s)
            .map_or("none".into(), |t| format!("{t:.6} s"))
    ));
    let unc = job.uncertainty;
    let (st, searches) = study_and_parts(
        &job.params,
        &set,
        unc,
        &job.options,
        &nominal,
        &job.study,
        job.catalogue.as_ref(),
        &pool,
    )?;
    obs.say(&format!(
        "robust optima ({}): {} kernel runs, {} in local checks; winner {}",
        unc.describe(),
        st.robust.kernel_evals,
        st.robust.check_evals,
        st.robust
            .winner()
            .and_then(|g| g.worst_t_finish_s())
            .map_or("none".into(), |t| format!("{t:.6} s worst case"))
    ));
    let result = RobustResult {
        params: job.params.clone(),
        sim: job.options.sim,
        nominal,
        study: st,
        searches,
        parts_skipped: job.catalogue.is_none(),
    };
    obs.say(&format!(
        "robust realistic train: {}",
        result.train().map_or("none".into(), |t| format!(
            "{} piston {} at {:.6} s worst case",
            t.material,
            t.placement,
            t.objective_t_finish_s()
        ))
    ));
    Ok(result)
}

impl RobustResult {
    /// The fastest robust realistic train (worst case).
    pub fn train(&self) -> Option<&RealisticTrain> {
        fastest(&self.searches)
    }

    /// Whether a robust winner was found, every robust optimum passed its local checks and
    /// every Monte Carlo draw of the winner is a legal run.
    pub fn success(&self) -> bool {
        let st = &self.study;
        let mc_ok = st.mc_robust.as_ref().is_none_or(|m| m.legal == m.draws);
        st.robust.winner.is_some() && st.robust.checks_passed() && mc_ok
    }

    /// Every table and the robust realistic train as text (`report.txt`).
    pub fn text(&self) -> String {
        text_report(&self.study, &self.params) + &parts_text(self.train(), self.parts_skipped)
    }

    /// The robust optima as a JSON array (the `--json` output, `robust.json`).
    pub fn json(&self) -> serde_json::Value {
        output::json_array(&self.study.robust)
    }

    /// Everything as one JSON document (`study.json`).
    pub fn study_json(&self) -> serde_json::Value {
        let mut doc = study_json(&self.study, &self.nominal);
        doc["robust_realistic"] = self
            .train()
            .map_or(serde_json::Value::Null, |t| t.to_json());
        doc
    }

    /// Creates `dir` and writes every file into it, each atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        io::create_dir(dir)?;
        io::write_atomic(&dir.join("report.txt"), self.text().as_bytes())?;
        io::write_json(&dir.join("robust.json"), &self.json())?;
        io::write_json(&dir.join("study.json"), &self.study_json())?;
        write_tradeoff(dir, &self.study)?;
        match self.study.robust.winner().and_then(|w| w.optimum) {
            Some(o) => self.write_winner(dir, &o),
            None => Ok(()),
        }
    }

    /// The robust winner at its gauge setting (`winner.toml`) and its slow corner's plot.
    fn write_winner(&self, dir: &Path, o: &robust::RobustDesign) -> Result<()> {
        write_design(&dir.join("winner.toml"), &o.eval.design)?;
        let model = RobustModel::new(&self.params, self.study.robust.uncertainty)?;
        let slow = &o.corners.slow.design;
        let corner = model.corner_params(robust::Corner::Slow);
        let (eval, traj) = record(corner, slow, &self.sim);
        let title = format!(
            "Robust winner, slow corner: {}, piston {}, P0 {:.2} kPa, t_finish {:.6} s",
            slow.material,
            slow.placement,
            slow.p0_gauge_pa / 1e3,
            eval.outcome.t_finish_s.unwrap_or(f64::NAN)
        );
        report::plot_trajectory(
            &traj,
            &eval,
            corner,
            &title,
            &dir.join("winner.png"),
            &dir.join("winner.svg"),
        )
    }
}

/// Every table of the study as text.
pub(crate) fn text_report(st: &Study, params: &Params) -> String {
    let mut s = String::new();
    let unc = &st.robust.uncertainty;
    s.push_str(&format!(
        "Robust optima ({}); worst case = slowest corner of the box, * = winner\n\n",
        unc.describe()
    ));
    s.push_str(&output::summary_table(&st.robust).render());
    if let Some(w) = st.robust.winner() {
        if let (Some(o), Ok(model)) = (w.optimum, RobustModel::new(params, *unc)) {
            s.push_str(&format!(
                "\nWinner: {} piston {}: set the gauge to {} (band {:.2} .. {:.2} kPa); worst \
                 case {:.6} s, nominal {:.6} s. Its corners:\n\n",
                w.material,
                w.placement,
                output::kpa_psi(o.setting_pa()),
                o.band.lo / 1e3,
                o.band.hi / 1e3,
                o.worst_t_finish_s().unwrap_or(f64::NAN),
                o.nominal_t_finish_s().unwrap_or(f64::NAN),
            ));
            s.push_str(&output::corner_table(&o, &model).render());
        }
    }
    if let Some(tr) = &st.trade_off {
        s.push_str(&format!(
            "\nTrade-off ({} piston {}; the other errors as above)\n\n",
            tr.material, tr.placement
        ));
        s.push_str(&output::tradeoff_table(tr).render());
    }
    let mut rows = Vec::new();
    if let Some(m) = &st.mc_robust {
        rows.push(("robust winner", m));
    }
    if let Some(m) = &st.mc_nominal {
        rows.push(("nominal optimum", m));
    }
    if !rows.is_empty() {
        s.push_str(&format!(
            "\nMonte Carlo: uniform draws in the box ({}), seed {}\n\n",
            unc.describe(),
            rows[0].1.seed
        ));
        s.push_str(&output::montecarlo_table(&rows).render());
    }
    s
}

/// The robust realistic train as text: parts, cut length, gauge setting, band, times.
fn parts_text(train: Option<&crate::parts::RealisticTrain>, skipped: bool) -> String {
    match train {
        Some(t) => {
            format!(
                "\nRobust realistic train: {} piston {}, tube cut to {:.1} mm; set the gauge to \
                 {:.1} kPa ({:.2} psi){}; worst case {:.6} s, nominal {:.6} s\n\n{}",
                t.material,
                t.placement,
                t.tank_length_m * 1e3,
                t.p0_gauge_pa / 1e3,
                t.p0_gauge_pa / PSI_PA,
                t.true_pressure_note(),
                t.objective_t_finish_s(),
                t.t_finish_s(),
                crate::parts::PartsList::from_train(t).to_markdown()
            )
        }
        None if skipped => String::new(),
        None => "\nNo catalogue train is robust for this box.\n".into(),
    }
}

/// The study as one JSON document.
pub(crate) fn study_json(st: &Study, nominal: &refine::RefineReport) -> serde_json::Value {
    /// `study.json` (its keys end up in alphabetical order, as in every document).
    #[derive(serde::Serialize)]
    struct Doc<'a> {
        uncertainty: serde_json::Value,
        robust: serde_json::Value,
        nominal: serde_json::Value,
        trade_off: Option<serde_json::Value>,
        monte_carlo: MonteCarloDoc<'a>,
        kernel_evals: u64,
        check_evals: u64,
    }
    #[derive(serde::Serialize)]
    struct MonteCarloDoc<'a> {
        robust_winner: Option<&'a robust::MonteCarlo>,
        nominal_optimum: Option<&'a robust::MonteCarlo>,
    }
    serde_json::to_value(Doc {
        uncertainty: st.robust.uncertainty.to_json(),
        robust: output::json_array(&st.robust),
        nominal: refine::output::json_array(nominal),
        trade_off: st.trade_off.as_ref().map(output::tradeoff_json),
        monte_carlo: MonteCarloDoc {
            robust_winner: st.mc_robust.as_ref(),
            nominal_optimum: st.mc_nominal.as_ref(),
        },
        kernel_evals: st.robust.kernel_evals,
        check_evals: st.robust.check_evals,
    })
    .unwrap_or_default()
}

/// The trade-off's CSV and plot, when there is one.
pub(crate) fn write_tradeoff(dir: &Path, st: &Study) -> Result<()> {
    let Some(tr) = &st.trade_off else {
        return Ok(());
    };
    io::write_atomic(
        &dir.join("tradeoff.csv"),
        output::tradeoff_csv(tr).as_bytes(),
    )?;
    let nominal_t = st
        .robust
        .group(tr.material, tr.placement)
        .and_then(|g| g.nominal_optimum)
        .and_then(|e| e.outcome.t_finish_s);
    let title = format!(
        "Price of robustness: {}, piston {} ({})",
        tr.material,
        tr.placement,
        tr.base.describe()
    );
    report::plot_tradeoff(
        tr,
        nominal_t,
        &title,
        &dir.join("tradeoff.png"),
        &dir.join("tradeoff.svg"),
    )?;
    Ok(())
}

/// The robust study and, with a catalogue, the robust catalogue search ([`robust_parts`])
/// beside it on `pool` (it does not depend on the study).
#[allow(clippy::too_many_arguments)]
pub(crate) fn study_and_parts(
    params: &Params,
    set: &CandidateSet,
    unc: Uncertainty,
    opts: &RefineOptions,
    nominal: &RefineReport,
    so: &StudyOptions,
    catalogue: Option<&Catalogue>,
    pool: &rayon::ThreadPool,
) -> Result<(Study, Vec<SearchReport>)> {
    let (study, searches) = pool.install(|| {
        rayon::join(
            || robust::study(params, set, unc, opts, nominal, so),
            || match catalogue {
                Some(c) => robust_parts(params, c, unc, opts.sim, pool),
                None => Ok(Vec::new()),
            },
        )
    });
    Ok((study?, searches?))
}

/// The robust realistic train of every material and placement: the parts search with the
/// robust objective for `unc`.
pub(crate) fn robust_parts(
    params: &Params,
    catalogue: &Catalogue,
    unc: Uncertainty,
    sim: SimOptions,
    pool: &rayon::ThreadPool,
) -> Result<Vec<SearchReport>> {
    let sopts = SearchOptions {
        sim,
        uncertainty: Some(unc),
        ..SearchOptions::default()
    };
    let groups: Vec<(Material, Placement, Option<Design>)> = Material::ALL
        .into_iter()
        .flat_map(|m| Placement::ALL.map(|pl| (m, pl, None)))
        .collect();
    pool.install(|| {
        crate::parts::search_groups(
            params,
            catalogue,
            &groups,
            &sopts,
            "robust search of the catalogue for",
        )
    })
}

/// The fastest robust realistic train (worst case) of the searches.
pub(crate) fn fastest(reports: &[SearchReport]) -> Option<&RealisticTrain> {
    reports
        .iter()
        .filter_map(|r| r.best.as_ref())
        .min_by(|a, b| {
            a.objective_t_finish_s()
                .total_cmp(&b.objective_t_finish_s())
        })
}
