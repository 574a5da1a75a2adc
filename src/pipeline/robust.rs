//! The fastest train of every material and placement that still obeys every rule when the
//! gauge reads up to E off and C_r, C_d and mu_s are off by their relative errors; the
//! trade-off of the winner's group; Monte Carlo validation; and the robust catalogue train.
//!
//! The dataset's top candidates are read (the same rows refinement reads), refined nominally
//! (the nominal optima seed the robust search and are reported beside it), and the robust
//! study runs ([`crate::robust::study()`]). [`RobustResult::write`] writes `report.txt`,
//! `robust.json`, `study.json`, `tradeoff.csv`/`.png`/`.svg`, `winner.toml` and
//! `winner.png`/`.svg` (the robust winner's slow corner).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::json;

use super::inputs::{DatasetInput, Incomplete, Threads};
use super::refine::DEFAULT_TOP;
use super::simulate::write_design;
use crate::error::{Error, Result};
use crate::model::{Design, Material, Params, Placement};
use crate::observe::Observer;
use crate::parts::{Catalogue, RealisticTrain, SearchOptions, SearchReport};
use crate::refine::{self, CandidateSet, Ideal, Nominal, RefineOptions, RefineReport};
use crate::robust::montecarlo::DEFAULT_DRAWS;
use crate::robust::{self, output, RobustModel, Study, StudyOptions, Uncertainty, PSI_PA};
use crate::sim::{record, SimOptions};
use crate::{io, report};

/// The uncertainty box as a user gives it (`--gauge-psi`, `--cr-rel`, `--cd-rel`, `--mu-rel`;
/// the same keys from Python).
#[derive(Debug, Clone, Copy, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct UncertaintyInput {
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
}

impl Default for UncertaintyInput {
    fn default() -> Self {
        UncertaintyInput {
            gauge_psi: 1.0,
            cr_rel: 0.0,
            cd_rel: 0.0,
            mu_rel: 0.0,
        }
    }
}

impl UncertaintyInput {
    /// The box, checked against the model's pressure range.
    pub fn get(&self, params: &Params) -> Result<Uncertainty> {
        let unc = Uncertainty {
            gauge_error_pa: self.gauge_psi * PSI_PA,
            rolling_resistance_rel: self.cr_rel,
            drag_rel: self.cd_rel,
            friction_rel: self.mu_rel,
        };
        unc.validate(params)?;
        Ok(unc)
    }
}

/// Everything `trainsweep robust` is told, and `trainsweep.robust()` and `run`'s robust stage:
/// the dataset, the uncertainty box, what the study runs and the refinement's options (whose
/// `seed` also seeds the Monte Carlo draws).
#[derive(Debug, Clone, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct RobustConfig {
    /// The uncertainty box: gauge error, C_r, C_d and mu_s errors.
    #[command(flatten)]
    #[serde(flatten)]
    pub uncertainty: UncertaintyInput,

    /// Candidates per material and placement read from the dataset: the fastest feasible
    /// samples, filled up with the least infeasible ones.
    #[arg(long, value_name = "K", default_value_t = DEFAULT_TOP,
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub top: u32,

    /// Monte Carlo draws per design (0 skips the validation).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_DRAWS as u64)]
    pub draws: u64,

    /// Run the trade-off of the winner's group (gauge error 0..3 psi, C_r error 0..20 %).
    #[arg(long = "no-trade-off", action = clap::ArgAction::SetFalse,
          help = "Skip the trade-off (gauge error 0..3 psi, C_r error 0..20 %).")]
    pub trade_off: bool,

    /// Parts catalogue (TOML or CSV) for the robust realistic train [default: the built-in
    /// one].
    #[arg(long, value_name = "FILE")]
    pub catalogue: Option<PathBuf>,

    /// Search the catalogue with the robust objective.
    #[arg(long = "no-parts", action = clap::ArgAction::SetFalse,
          help = "Skip the parts search with the robust objective.")]
    pub parts: bool,

    /// Worker threads (`--threads`).
    #[command(flatten)]
    #[serde(flatten)]
    pub threads: Threads,

    /// Method, tolerances and checks of the optimiser.
    #[command(flatten)]
    #[serde(flatten)]
    pub options: RefineOptions,

    /// The sweep's dataset to read the candidates from.
    #[command(flatten)]
    #[serde(flatten)]
    pub input: DatasetInput,
}

impl Default for RobustConfig {
    fn default() -> Self {
        RobustConfig {
            input: DatasetInput::default(),
            uncertainty: UncertaintyInput::default(),
            top: DEFAULT_TOP,
            draws: DEFAULT_DRAWS as u64,
            trade_off: true,
            catalogue: None,
            parts: true,
            threads: Threads::default(),
            options: RefineOptions::default(),
        }
    }
}

impl RobustConfig {
    /// The default study of `dataset` (±1 psi, the built-in catalogue).
    pub fn of(dataset: &Path) -> Self {
        RobustConfig {
            input: DatasetInput::of(dataset),
            ..RobustConfig::default()
        }
    }

    /// Checks every setting the study does not check itself, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        super::refine::check_top(self.top)?;
        self.options.validate()
    }

    /// What the study runs besides the robust optima.
    fn study(&self) -> Result<StudyOptions> {
        Ok(StudyOptions {
            trade_off: self.trade_off,
            draws: usize::try_from(self.draws).map_err(|_| Error::InvalidValue {
                what: "draws".into(),
                value: self.draws.to_string(),
                reason: "too large for this machine".into(),
            })?,
            seed: self.options.check.seed,
        })
    }

    /// The catalogue of the robust realistic train (`None`: no parts search).
    fn catalogue(&self) -> Result<Option<Catalogue>> {
        Ok(match (&self.catalogue, self.parts) {
            (_, false) => None,
            (Some(path), true) => {
                Some(Catalogue::from_file(path).map_err(|e| e.naming_flag("--catalogue"))?)
            }
            (None, true) => Some(Catalogue::embedded()),
        })
    }
}

/// The study with the nominal optima it started from and the robust catalogue searches.
#[derive(Debug, Clone)]
pub struct RobustResult {
    /// The model the study ran under.
    pub params: Params,
    /// Integration options of every evaluation.
    pub sim: SimOptions,
    /// The nominal optima the robust search started from.
    pub nominal: RefineReport,
    /// The robust optima, the trade-off and the Monte Carlo validation.
    pub study: Study,
    /// The parts search with the robust objective, per material and placement (empty when
    /// skipped).
    pub searches: Vec<SearchReport>,
    /// Whether the parts search was skipped.
    pub parts_skipped: bool,
    /// What the dataset lacked, when it was read incomplete (`--allow-incomplete`).
    pub incomplete: Option<Incomplete>,
}

/// Refines nominally, runs the robust study and searches the catalogue with the robust
/// objective. Stops between kernel batches when `obs` asks ([`Error::Interrupted`]); writes
/// nothing (see [`RobustResult::write`]).
///
/// ```no_run
/// use std::path::Path;
/// use trainsweep::pipeline::{self, Quiet, RobustConfig};
/// let mut config = RobustConfig::of(Path::new("out/default"));
/// config.uncertainty.gauge_psi = 0.5;
/// let result = pipeline::robust(&config, &Quiet).unwrap();
/// result.write(Path::new("out/robust")).unwrap();
/// assert!(result.success());
/// ```
pub fn robust(config: &RobustConfig, obs: &dyn Observer) -> Result<RobustResult> {
    config.validate()?;
    let data = config.input.open(obs)?;
    let unc = config.uncertainty.get(&data.params)?;
    let catalogue = config.catalogue()?;
    let study = config.study()?;
    let options = RefineOptions {
        sim: data.sim,
        ..config.options.clone()
    };
    let (nominal, st, searches) = config.threads.scoped(|pool| {
        let set = super::refine::read_candidates(pool, &data, config.top, obs)?;
        let nominal = pool
            .install(|| refine::refine_with(&Nominal(&data.params, Ideal), &set, &options, obs))?;
        obs.say(&format!(
            "nominal optima refined (winner {})",
            nominal
                .winner()
                .and_then(|e| e.outcome.t_finish_s)
                .map_or("none".into(), |t| format!("{t:.6} s"))
        ));
        let stage = Stage {
            params: &data.params,
            set: &set,
            nominal: &nominal,
            unc,
            options: &options,
            study,
            catalogue: catalogue.as_ref(),
        };
        let (st, searches) = stage.run(pool, obs)?;
        Ok((nominal, st, searches))
    })?;
    let result = RobustResult {
        params: data.params.clone(),
        sim: options.sim,
        nominal,
        study: st,
        searches,
        parts_skipped: catalogue.is_none(),
        incomplete: data.incomplete,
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

/// The robust study and, with a catalogue, the robust catalogue search beside it: what
/// `robust` and `run` share once the nominal optima are known.
pub(crate) struct Stage<'a> {
    pub params: &'a Params,
    pub set: &'a CandidateSet,
    pub nominal: &'a RefineReport,
    pub unc: Uncertainty,
    pub options: &'a RefineOptions,
    pub study: StudyOptions,
    pub catalogue: Option<&'a Catalogue>,
}

impl Stage<'_> {
    /// Runs both on `pool` (the parts search does not depend on the study).
    pub fn run(
        &self,
        pool: &rayon::ThreadPool,
        obs: &dyn Observer,
    ) -> Result<(Study, Vec<SearchReport>)> {
        let (study, searches) = pool.install(|| {
            rayon::join(
                || {
                    robust::study(
                        self.params,
                        self.set,
                        self.unc,
                        self.options,
                        self.nominal,
                        &self.study,
                        obs,
                    )
                },
                || match self.catalogue {
                    Some(c) => robust_parts(self.params, c, self.unc, self.options.sim, obs),
                    None => Ok(Vec::new()),
                },
            )
        });
        let (st, searches) = (study?, searches?);
        obs.say(&format!(
            "robust optima ({}): {} kernel runs, {} in local checks; winner {}",
            self.unc.describe(),
            st.robust.kernel_evals,
            st.robust.check_evals,
            st.robust
                .winner()
                .and_then(|g| g.worst_t_finish_s())
                .map_or("none".into(), |t| format!("{t:.6} s worst case"))
        ));
        Ok((st, searches))
    }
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

    /// Every table and the robust realistic train as text (`report.txt`), after a warning
    /// when the dataset was read incomplete.
    pub fn text(&self) -> String {
        let text =
            text_report(&self.study, &self.params) + &parts_text(self.train(), self.parts_skipped);
        match &self.incomplete {
            Some(inc) => format!("{}\n\n{text}", inc.warning("studied")),
            None => text,
        }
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
        if let Some(inc) = &self.incomplete {
            doc["incomplete"] = inc.to_json();
        }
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
    json!({
        "uncertainty": st.robust.uncertainty,
        "robust": output::json_array(&st.robust),
        "nominal": refine::output::json_array(nominal),
        "trade_off": st.trade_off.as_ref().map(output::tradeoff_json),
        "monte_carlo": {"robust_winner": st.mc_robust, "nominal_optimum": st.mc_nominal},
        "kernel_evals": st.robust.kernel_evals,
        "check_evals": st.robust.check_evals,
    })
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

/// The robust realistic train of every material and placement: the parts search with the
/// robust objective for `unc`.
pub(crate) fn robust_parts(
    params: &Params,
    catalogue: &Catalogue,
    unc: Uncertainty,
    sim: SimOptions,
    obs: &dyn Observer,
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
    crate::parts::search_groups(
        params,
        catalogue,
        &groups,
        &sopts,
        "robust search of the catalogue for",
        obs,
    )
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
