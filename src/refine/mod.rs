//! Refinement: Nelder-Mead polishing of a sweep's best candidates to the constrained optimum
//! of every material and placement, with a built-in local proof of optimality.
//!
//! The fastest trains sit on corners of the feasible set where several constraints bind at once
//! (the track end, wheel slip, the tunnel height, Table 2 bounds). The method is built so that
//! Nelder-Mead never has to balance on such a corner by itself:
//!
//! 1. **Pressure by closed form and root find** (`pressure`). For fixed other variables a
//!    higher P0_gauge always finishes earlier, so the best pressure is the largest admissible
//!    one: the Table 2 upper bound, the wheel-slip limit (closed form, confirmed by the
//!    kernel's largest traction), or the pressure at which the train stops exactly at the track
//!    end (a Brent root find of `12.5 - x_stop(P0)` on the kernel), whichever is lowest.
//! 2. **Geometry by retraction** (`objective::retract`). Height, width, length and gear are
//!    closed-form in the variables; every design is evaluated at its image on them, so the
//!    tunnel roof is reached exactly.
//! 3. **Nelder-Mead on the other five variables** (`nelder_mead`): argmin's `NelderMead`
//!    in unit-box coordinates, bounds by clamping (as scipy does), finite costs only, explicit
//!    iteration and tolerance limits, restarted from its result until a restart no longer
//!    improves it. The cost is the finish time plus a continuous penalty `W V` on the
//!    normalised constraint violations (`objective`): zero on the feasible set, a slope back
//!    to it elsewhere (it matters where no pressure is admissible).
//! 4. **Active-set polish** (`polish`). Where two or three constraints meet, the reduced
//!    cost is a maximum of smooth functions and the simplex stops short along the ridge. The
//!    best result of each distinct corner is polished: the active constraints are held as
//!    equations (Newton on one basic variable each) and Nelder-Mead searches only the
//!    directions they leave free, where the cost is smooth.
//! 5. **Several distinct starts** (`candidates`, [`exploration_starts`], cross-seeding): the
//!    K fastest feasible sweep samples of each material and placement, filled up with the least
//!    infeasible ones; the ends of short runs from the corners of the box (a fast basin that
//!    the sweep barely samples is still found); and, after a first round, every other group's
//!    optimum moved to this material and placement.
//! 6. **Proof** (`check`): at least 10^5 designs in a box of ±1 % of each range around the
//!    optimum, evaluated with the sweep kernel; the optimum is accepted only when none of them
//!    is feasible and faster by more than 1e-6 s. If one is, the refinement restarts from it.
//!
//! [`Method::Penalty`] keeps the plain alternative for comparison: Nelder-Mead on all six
//! variables with the same bounds handling and the same continuous penalty, stepped back inside
//! at the end (tunnel geometry retracted, pressure lowered to the largest admissible one at or
//! below its own). `handout` runs the handout's recipe (flat 100 s penalty, plain Nelder-Mead
//! from the Table 4 guess) beside it.
//!
//! Everything is deterministic: work runs in parallel with rayon but is collected in order and
//! ties are broken by index, so the answer is the same for any number of threads.
//!
//! ```no_run
//! use trainsweep::{Params, refine::{self, RefineOptions}};
//! let p = Params::default();
//! let dir = std::path::Path::new("out/default");
//! let files = trainsweep::store::dataset_files(dir).unwrap();
//! let set = refine::read_candidates(&p, dir, &files, 20, &trainsweep::Quiet).unwrap();
//! let report = refine::refine(&p, &set, &RefineOptions::default(), &trainsweep::Quiet).unwrap();
//! let winner = report.winner().unwrap();
//! println!("{:.6} s", winner.outcome.t_finish_s.unwrap());
//! ```

pub(crate) mod candidates;
pub(crate) mod check;
pub(crate) mod fiber;
pub(crate) mod handout;
pub(crate) mod model;
pub(crate) mod nelder_mead;
pub(crate) mod objective;
pub(crate) mod output;
pub(crate) mod polish;
pub(crate) mod pressure;

use std::cell::Cell;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use fiber::lockstep;

use crate::error::{Error, Result};
use crate::model::{Constraint, Design, Material, Params, Placement, Range, Var};
use crate::observe::{self, Observer};
use crate::sim::{Evaluation, SimOptions};

pub use candidates::read_candidates;
pub use candidates::CandidateSet;
pub(crate) use candidates::{Candidate, GroupCandidates, Source};
pub use check::CheckOptions;
pub(crate) use check::LocalCheck;
pub(crate) use handout::{handout_recipe, HandoutRun};
pub use model::Ideal;
pub use model::Nominal;
pub(crate) use model::{Build, Model};
pub(crate) use nelder_mead::{minimize_unit_box, NmOptions};
pub use pressure::best_pressure;
pub(crate) use pressure::PressureChoice;
pub use pressure::PressureLimit;

use objective::{base_time, penalised, retract, violation, Space};

/// The variables Nelder-Mead searches in the default method (all but the pressure).
pub(crate) const REDUCED_VARS: [Var; 5] = [
    Var::TankLength,
    Var::TankRadius,
    Var::GearRadius,
    Var::Stroke,
    Var::PistonRadius,
];

/// A margin within this fraction of its scale of zero counts as an active constraint; a
/// variable within this fraction of its range of a bound sits on that bound.
pub(crate) const ACTIVE_TOLERANCE: f64 = 1e-6;

/// Most active-set polishes after Nelder-Mead, per candidate.
const MAX_POLISHES: usize = 4;

/// Two starts closer than this in every unit coordinate count as the same start.
pub(crate) const SEED_DISTANCE: f64 = 0.02;

/// A polish is repeated only when the previous one gained more than this (s).
const REPOLISH_GAIN_S: f64 = 1e-10;

/// How the optimiser treats the pressure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The largest admissible pressure by root find; Nelder-Mead on the other five variables
    /// with the tunnel geometry retracted.
    #[default]
    Reduced,
    /// Nelder-Mead on all six variables with a continuous penalty on every constraint.
    Penalty,
}

impl Method {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Reduced => "reduced",
            Method::Penalty => "penalty",
        }
    }
}

/// Everything [`refine`] can be told: the one config of the method. The command line
/// (`trainsweep refine`, flattened into its flags), Python (keyword arguments through serde)
/// and code fill this struct; its defaults, the presets of the two methods and
/// [`validate`](Self::validate) are here. The fields without a flag are the method's
/// internal settings.
///
/// The presets: `polish`, `cross_seeds` and `explore` left `None` follow the method (on, 3
/// and 4 for reduced; off, 0 and 0 for penalty, which stays the plain method).
#[derive(Debug, Clone, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct RefineOptions {
    /// How the optimiser treats the pressure.
    #[arg(long, value_enum, default_value_t = Method::Reduced)]
    pub method: Method,
    /// Integration options of every evaluation (the dataset's step unless `--dt` is given).
    #[arg(skip)]
    #[serde(skip_deserializing)]
    pub sim: SimOptions,
    /// Nelder-Mead limits and tolerances.
    #[arg(skip)]
    #[serde(skip_deserializing)]
    pub nm: NmOptions,
    /// Penalty weight `W` (s per unit of normalised violation).
    #[arg(skip = objective::DEFAULT_PENALTY_WEIGHT)]
    #[serde(skip_deserializing)]
    pub penalty_weight: f64,
    /// The local check.
    #[command(flatten)]
    #[serde(flatten)]
    pub check: CheckOptions,
    /// Most refinements restarted from a check's faster design, per group.
    #[arg(skip = 3usize)]
    #[serde(skip_deserializing)]
    pub max_check_restarts: usize,
    /// Active-set polish of the best result of each corner (docs/refine.md) [default: on
    /// for reduced, off for penalty, which stays the plain method].
    #[arg(long, value_name = "ON|OFF", value_parser = parse_on_off)]
    pub polish: Option<bool>,
    /// Most corners (distinct active sets) polished per group.
    #[arg(skip = 3usize)]
    #[serde(skip_deserializing)]
    pub polish_corners: usize,
    /// Extra starts per material and placement from the other groups' optima
    /// (cross-seeding) [default: 3 for reduced, 0 for penalty].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=100))]
    pub cross_seeds: Option<u32>,
    /// Exploration starts per group, from the corners of the box independently of the sweep
    /// ([`exploration_starts`], reduced method only) [default: 4 for reduced, 0 for penalty].
    #[arg(skip)]
    #[serde(skip_deserializing)]
    pub explore: Option<usize>,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            method: Method::Reduced,
            sim: SimOptions::default(),
            nm: NmOptions::default(),
            penalty_weight: objective::DEFAULT_PENALTY_WEIGHT,
            check: CheckOptions::default(),
            max_check_restarts: 3,
            polish: None,
            polish_corners: 3,
            cross_seeds: None,
            explore: None,
        }
    }
}

/// An `ON|OFF` flag value.
fn parse_on_off(s: &str) -> std::result::Result<bool, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "on" | "true" | "yes" => Ok(true),
        "off" | "false" | "no" => Ok(false),
        _ => Err("pass on or off".into()),
    }
}

impl RefineOptions {
    /// The plain six-variable penalty method for comparison: no polish, no extra starts (the
    /// local checks and their restarts still apply).
    ///
    /// ```
    /// let o = trainsweep::refine::RefineOptions::penalty();
    /// assert_eq!(o.method, trainsweep::refine::Method::Penalty);
    /// assert!(!o.polish() && o.cross_seeds() == 0 && o.explore() == 0);
    /// ```
    pub fn penalty() -> Self {
        RefineOptions {
            method: Method::Penalty,
            ..RefineOptions::default()
        }
    }

    /// Whether the method is the plain penalty one (the presets' switch).
    fn plain(&self) -> bool {
        self.method == Method::Penalty
    }

    /// Whether to polish: as given, or the method's preset.
    pub fn polish(&self) -> bool {
        self.polish.unwrap_or(!self.plain())
    }

    /// Cross-seeded starts per group: as given, or the method's preset.
    pub fn cross_seeds(&self) -> usize {
        self.cross_seeds
            .map_or(if self.plain() { 0 } else { 3 }, |n| n as usize)
    }

    /// Exploration starts per group: as given, or the method's preset.
    pub fn explore(&self) -> usize {
        self.explore.unwrap_or(if self.plain() { 0 } else { 4 })
    }

    /// These options with the presets filled in: what a report says was used.
    pub fn resolved(&self) -> Self {
        RefineOptions {
            polish: Some(self.polish()),
            cross_seeds: Some(self.cross_seeds() as u32),
            explore: Some(self.explore()),
            ..self.clone()
        }
    }

    /// Checks every option, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        self.nm.validate()?;
        let bad = |what: &str, value: f64, reason: &str| {
            Err(Error::InvalidValue {
                what: what.into(),
                value: value.to_string(),
                reason: reason.into(),
            })
        };
        if !(self.penalty_weight > 0.0 && self.penalty_weight.is_finite()) {
            return bad(
                "penalty weight",
                self.penalty_weight,
                "must be finite and > 0",
            );
        }
        if !(self.check.half_width > 0.0 && self.check.half_width <= 0.5) {
            return bad(
                "--check-box",
                self.check.half_width,
                "must be in (0, 0.5] (a fraction of each range)",
            );
        }
        for (what, n) in [
            ("--check-samples", self.check.samples),
            ("--reduced-check-samples", self.check.reduced_samples),
        ] {
            if n < 77 {
                return bad(
                    what,
                    n as f64,
                    "must be at least 77 (the local check samples every corner and axis point)",
                );
            }
        }
        if self.cross_seeds.is_some_and(|n| n > 100) {
            return bad(
                "--cross-seeds",
                self.cross_seeds.unwrap_or(0) as f64,
                "must be 0 ..= 100 extra starts per group",
            );
        }
        if !(self.check.tolerance_s >= 0.0 && self.check.tolerance_s.is_finite()) {
            return bad(
                "local check tolerance",
                self.check.tolerance_s,
                "must be finite and >= 0 (s)",
            );
        }
        Ok(())
    }
}

/// One polished candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// Where it started.
    pub start: Candidate,
    /// The start, evaluated.
    pub start_eval: Evaluation,
    /// Where Nelder-Mead ended, evaluated (before any polish).
    pub search_eval: Evaluation,
    /// The constraints and bounds active where Nelder-Mead ended: its corner.
    pub corner: Vec<Active>,
    /// Where it ended, evaluated: feasible whenever any admissible design was found.
    pub eval: Evaluation,
    /// What limits the final pressure.
    pub pressure_limit: PressureLimit,
    /// Kernel evaluations used.
    pub kernel_evals: u64,
    /// Cost evaluations of Nelder-Mead.
    pub nm_evals: u64,
    /// Nelder-Mead iterations over all runs.
    pub iters: u64,
    /// Nelder-Mead restarts after the first run.
    pub restarts: usize,
    /// Whether the active-set polish ran on it (the fastest result of each corner).
    pub polished: bool,
    /// How much the active-set polish gained after Nelder-Mead (s; 0 when it found nothing
    /// faster).
    pub polish_gain_s: f64,
}

impl Refined {
    /// The final finish time, if feasible.
    pub fn t_feasible(&self) -> Option<f64> {
        self.eval
            .feasible()
            .then_some(self.eval.outcome.t_finish_s)
            .flatten()
    }
}

/// A constraint that binds at an optimum; serialized as its [`label`](Active::label).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Active {
    /// A constraint whose margin is (within `ACTIVE_TOLERANCE`) zero.
    Constraint(Constraint),
    /// A variable on its lower bound.
    Lower(Var),
    /// A variable on its upper bound.
    Upper(Var),
}

impl Active {
    /// `track_end`, `wheel_slip`, `p0_gauge_pa=max`, `stroke_m=min`, ...
    pub fn label(&self) -> String {
        match self {
            Active::Constraint(c) => c.name().to_string(),
            Active::Lower(v) => format!("{}=min", v.name()),
            Active::Upper(v) => format!("{}=max", v.name()),
        }
    }

    /// The same with the handout's symbols for bounds: `L_t=min`, `r_g=max`, ...
    pub fn short_label(&self) -> String {
        match self {
            Active::Constraint(c) => c.name().to_string(),
            Active::Lower(v) => format!("{}=min", v.symbol()),
            Active::Upper(v) => format!("{}=max", v.symbol()),
        }
    }
}

impl Serialize for Active {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.label())
    }
}

/// The constraints and bounds that bind at `e`.
pub(crate) fn active_constraints(p: &Params, e: &Evaluation) -> Vec<Active> {
    let mut out = Vec::new();
    for c in Constraint::ALL {
        if c == Constraint::Bounds {
            continue;
        }
        let s = objective::margin_scale(p, c, e.derived.traction_limit_n);
        if (e.margins.get(c) / s).abs() <= ACTIVE_TOLERANCE {
            out.push(Active::Constraint(c));
        }
    }
    for var in Var::ALL {
        let r = p.bounds.get(var);
        let x = e.design.get(var);
        let tol = ACTIVE_TOLERANCE * r.width();
        if (x - r.lo).abs() <= tol {
            out.push(Active::Lower(var));
        } else if (r.hi - x).abs() <= tol {
            out.push(Active::Upper(var));
        }
    }
    out
}

/// The result of one material and placement.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupResult {
    /// Tube material of this group.
    pub material: Material,
    /// Piston placement of this group.
    pub placement: Placement,
    /// Rows of this group read from the dataset and how many were feasible (every row of the
    /// sweep only with `keep = "all"`; the summary counts the whole sweep).
    pub rows: u64,
    /// Of those rows, the feasible ones.
    pub feasible_rows: u64,
    /// The fastest feasible sweep sample.
    pub best_sample: Option<Candidate>,
    /// Every polished candidate, in start order (check restarts last).
    pub refined: Vec<Refined>,
    /// Index in `refined` of the optimum (fastest feasible), if any.
    pub best: Option<usize>,
    /// Index in `refined` of the least infeasible result, when none is feasible.
    pub closest_miss: Option<usize>,
    /// The local check of the optimum.
    pub check: Option<LocalCheck>,
    /// The reduced local check of the optimum (every sample at its best pressure).
    pub reduced_check: Option<LocalCheck>,
    /// Refinements restarted from a check's faster design.
    pub check_restarts: usize,
    /// Constraints and bounds active at the optimum.
    pub active: Vec<Active>,
    /// Kernel evaluations spent choosing extra starts (screening the exploration corners,
    /// scoring cross-seeds).
    pub setup_evals: u64,
}

impl GroupResult {
    /// The optimum, if a feasible design was found.
    pub fn optimum(&self) -> Option<&Evaluation> {
        self.best.map(|i| &self.refined[i].eval)
    }

    /// The optimum's finish time.
    pub fn t_finish_s(&self) -> Option<f64> {
        self.optimum().and_then(|e| e.outcome.t_finish_s)
    }

    /// Whether the optimum (if any) passed both local checks.
    pub fn check_passed(&self) -> bool {
        self.best.is_none()
            || (self.check.is_some_and(|c| c.passed)
                && self.reduced_check.is_some_and(|c| c.passed))
    }

    /// How much faster the optimum is than the best sweep sample (s).
    pub fn improvement_s(&self) -> Option<f64> {
        Some(self.best_sample?.t_finish_s? - self.t_finish_s()?)
    }

    /// Kernel evaluations used by the refinement of this group (not the check): choosing
    /// extra starts, every search and every polish.
    pub fn kernel_evals(&self) -> u64 {
        self.setup_evals + self.refined.iter().map(|r| r.kernel_evals).sum::<u64>()
    }
}

/// Everything [`refine`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct RefineReport {
    /// How the optimiser treated the pressure: reduced or penalty.
    pub method: Method,
    /// Candidates per group asked for (K).
    pub top_k: usize,
    /// One result per material and placement, in candidate order.
    pub groups: Vec<GroupResult>,
    /// Index in `groups` of the overall fastest feasible optimum.
    pub winner: Option<usize>,
    /// The handout's recipe, if run: from the Table 4 guess, then from the best sweep sample
    /// of stainless steel behind (when there is one).
    pub handout: Vec<HandoutRun>,
    /// The options used.
    pub options: RefineOptions,
}

impl RefineReport {
    /// The winner's evaluation.
    pub fn winner(&self) -> Option<&Evaluation> {
        self.winner.and_then(|i| self.groups[i].optimum())
    }

    /// Kernel evaluations used by all refinements.
    pub fn kernel_evals(&self) -> u64 {
        self.groups.iter().map(GroupResult::kernel_evals).sum()
    }

    /// Kernel evaluations used by all local checks.
    pub fn check_evals(&self) -> u64 {
        self.groups
            .iter()
            .flat_map(|g| [g.check, g.reduced_check])
            .flatten()
            .map(|c| c.kernel_evals)
            .sum()
    }

    /// Whether every optimum passed both local checks.
    pub fn checks_passed(&self) -> bool {
        self.groups.iter().all(GroupResult::check_passed)
    }

    /// The fastest feasible sweep sample over all groups.
    pub fn best_sample(&self) -> Option<&Candidate> {
        self.groups
            .iter()
            .filter_map(|g| g.best_sample.as_ref())
            .filter(|c| c.t_finish_s.is_some())
            .min_by(|a, b| {
                let t = |c: &Candidate| c.t_finish_s.unwrap_or(f64::INFINITY);
                t(a).total_cmp(&t(b))
            })
    }
}

/// The five reduced coordinates of a design, in [`REDUCED_VARS`] order.
fn reduced_coords(space: &Space, d: &Design) -> [f64; 5] {
    REDUCED_VARS.map(|v| space.unit(v, d.get(v)))
}

/// The design at reduced coordinates (pressure left at the lower bound), retracted onto the
/// geometry, and the distance the retraction moved it.
fn reduced_design(p: &Params, space: &Space, u5: &[f64]) -> (Design, f64) {
    let mut d = space.design(&[0.0; 6]);
    for (k, var) in REDUCED_VARS.into_iter().enumerate() {
        d.set(var, space.value(var, u5[k]));
    }
    let dist = retract(p, &mut d);
    (d, dist)
}

/// The default method's cost at reduced coordinates, with its pressure choice.
fn reduced_cost<M: Model + ?Sized>(
    m: &M,
    space: &Space,
    u5: &[f64],
    opts: &RefineOptions,
) -> (f64, PressureChoice) {
    let p = m.params();
    let (d, _) = reduced_design(p, space, u5);
    let ch = best_pressure(m, &d, &opts.sim);
    let cost = base_time(&ch.eval) + opts.penalty_weight * violation(p, &ch.eval);
    (cost, ch)
}

/// Steps a design back inside the feasible set of model `m` (nominal: [`Nominal`]): tunnel
/// geometry retracted, then the pressure lowered to the largest admissible one at or below its
/// own.
pub(crate) fn step_inside<M: Model + ?Sized>(
    m: &M,
    d: &Design,
    sim: &SimOptions,
) -> PressureChoice {
    let p = m.params();
    let mut d = *d;
    retract(p, &mut d);
    let r = p.bounds.p0_gauge_pa;
    let top = d.p0_gauge_pa.clamp(r.lo, r.hi);
    let p_slip = m.slip_limit(&d);
    let mut ch = pressure::best_pressure_in(m, &d, sim, Range::new(r.lo, top), p_slip);
    if !matches!(ch.limit, PressureLimit::Inadmissible(_)) {
        // Say what binds in the Table 2 range, not in the capped one.
        let run_out = p.track_end_m - p.finish_line_m;
        ch.limit = PressureLimit::binding(&ch.eval, r, run_out, ACTIVE_TOLERANCE);
    }
    ch
}

/// Searches from one candidate of model `m` with the chosen method: Nelder-Mead with
/// restarts, the result stepped inside the feasible set, no polish yet.
pub(crate) fn search_one<M: Model + ?Sized>(
    m: &M,
    start: &Candidate,
    opts: &RefineOptions,
) -> Result<Refined> {
    let p = m.params();
    let space = Space::new(p, start.design.material, start.design.placement);
    let kernel = Cell::new(0u64);
    let start_eval = m.evaluate(&start.design, &opts.sim);
    kernel.set(u64::from(m.runs_per_eval()));
    let (nm, ch) = match opts.method {
        Method::Reduced => {
            let u0 = reduced_coords(&space, &start.design);
            let f = |u: &[f64]| {
                let (c, ch) = reduced_cost(m, &space, u, opts);
                kernel.set(kernel.get() + u64::from(ch.evals));
                c
            };
            let nm = minimize_unit_box(f, &u0, &opts.nm)?;
            let (d, _) = reduced_design(p, &space, &nm.x);
            let ch = best_pressure(m, &d, &opts.sim);
            (nm, ch)
        }
        Method::Penalty => {
            let u0 = space.coords(&start.design);
            let f = |u: &[f64]| {
                let u6: [f64; 6] = std::array::from_fn(|k| u[k]);
                kernel.set(kernel.get() + u64::from(m.runs_per_eval()));
                penalised(
                    p,
                    &m.evaluate(&space.design(&u6), &opts.sim),
                    opts.penalty_weight,
                )
            };
            let nm = minimize_unit_box(f, &u0, &opts.nm)?;
            let u6: [f64; 6] = std::array::from_fn(|k| nm.x[k]);
            let ch = step_inside(m, &space.design(&u6), &opts.sim);
            (nm, ch)
        }
    };
    kernel.set(kernel.get() + u64::from(ch.evals));
    Ok(Refined {
        start: *start,
        start_eval,
        search_eval: ch.eval,
        corner: active_constraints(p, &ch.eval),
        eval: ch.eval,
        pressure_limit: ch.limit,
        polished: false,
        polish_gain_s: 0.0,
        kernel_evals: kernel.get(),
        nm_evals: nm.evals,
        iters: nm.iters,
        restarts: nm.restarts,
    })
}

/// Polishes a search result of model `m` (nominal: [`Nominal`]) on its active set
/// (`polish`), again while each polish gains (a polish may bring a new constraint into the
/// active set).
pub(crate) fn polish_refined(m: &(impl Model + ?Sized), r: &mut Refined, opts: &RefineOptions) {
    r.polished = true;
    for _ in 0..MAX_POLISHES {
        let Some(pol) = polish::polish(m, &r.eval, opts) else {
            break;
        };
        r.kernel_evals += pol.kernel_evals;
        let gain = base_time(&r.eval) - base_time(&pol.eval);
        r.polish_gain_s += gain;
        r.eval = pol.eval;
        r.pressure_limit = pol.limit;
        if gain <= REPOLISH_GAIN_S {
            break;
        }
    }
}

/// Searches and polishes one candidate of model `m` (nominal: [`Nominal`]).
pub(crate) fn refine_one(
    m: &(impl Model + ?Sized),
    start: &Candidate,
    opts: &RefineOptions,
) -> Result<Refined> {
    let mut r = search_one(m, start, opts)?;
    if opts.polish() {
        polish_refined(m, &mut r, opts);
    }
    Ok(r)
}

/// Which search results of a group get polished: the fastest feasible one of each distinct
/// corner (active set), up to `max` corners, fastest first.
fn corners_to_polish(refined: &[Refined], max: usize) -> Vec<usize> {
    let mut order: Vec<(f64, usize)> = refined
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.t_feasible().map(|t| (t, i)))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut seen: Vec<&Vec<Active>> = Vec::new();
    let mut out = Vec::new();
    for (_, i) in order {
        if out.len() >= max {
            break;
        }
        if !seen.contains(&&refined[i].corner) {
            seen.push(&refined[i].corner);
            out.push(i);
        }
    }
    out
}

/// The fastest feasible result (ties by index), or failing that the least infeasible one.
fn pick(p: &Params, refined: &[Refined]) -> (Option<usize>, Option<usize>) {
    let best = refined
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.t_feasible().map(|t| (t, i)))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, i)| i);
    let miss = if best.is_none() {
        refined
            .iter()
            .enumerate()
            .map(|(i, r)| (violation(p, &r.eval), base_time(&r.eval), i))
            .min_by(|a, b| {
                a.0.total_cmp(&b.0)
                    .then(a.1.total_cmp(&b.1))
                    .then(a.2.cmp(&b.2))
            })
            .map(|(_, _, i)| i)
    } else {
        None
    };
    (best, miss)
}

/// Searches every `(group, candidate)` task side by side ([`lockstep`]); results per group, in
/// task order.
fn search_all<M: Model + Sync + ?Sized>(
    m: &M,
    tasks: &[(usize, &Candidate)],
    groups: usize,
    opts: &RefineOptions,
    obs: &dyn Observer,
) -> Result<Vec<Vec<Refined>>> {
    let done = lockstep(m, &opts.sim, tasks, obs, |f, &(g, c)| {
        search_one(f, c, opts).map(|r| (g, r))
    })?;
    let mut per_group: Vec<Vec<Refined>> = vec![Vec::new(); groups];
    for done in done {
        let (g, r) = done?;
        per_group[g].push(r);
    }
    Ok(per_group)
}

/// Polishes the `(group, index)` results side by side, in place.
fn polish_jobs<M: Model + Sync + ?Sized>(
    m: &M,
    per_group: &mut [Vec<Refined>],
    jobs: &[(usize, usize)],
    opts: &RefineOptions,
    obs: &dyn Observer,
) -> Result<()> {
    let polished = lockstep(m, &opts.sim, jobs, obs, |f, &(g, i)| {
        let mut r = per_group[g][i].clone();
        polish_refined(f, &mut r, opts);
        r
    })?;
    for (&(g, i), r) in jobs.iter().zip(polished) {
        per_group[g][i] = r;
    }
    Ok(())
}

/// Cross-seeded starts as (group, start), and the kernel runs of each group's scoring.
type Seeds = (Vec<(usize, Candidate)>, Vec<u64>);

/// Cross-seeding: the best design of every other group, moved to this group's material and
/// placement, as extra starts. A design that is fast for one material is often near a fast
/// corner of another, and one placement's optimum is often feasible for the other. Seeds
/// already within [`SEED_DISTANCE`] (unit coordinates, largest difference) of one of the
/// group's results are dropped; of the rest, the `opts.cross_seeds` with the lowest reduced
/// cost at the seed itself are searched. Returns the seeds (group, start) and each group's
/// kernel runs.
fn cross_seeds<M: Model + Sync + ?Sized>(
    m: &M,
    candidates: &CandidateSet,
    per_group: &[Vec<Refined>],
    opts: &RefineOptions,
    obs: &dyn Observer,
) -> Result<Seeds> {
    let p = m.params();
    let bests: Vec<Option<&Refined>> = per_group
        .iter()
        .map(|rs| pick(p, rs).0.map(|i| &rs[i]))
        .collect();
    let jobs: Vec<(usize, usize)> = (0..candidates.groups.len())
        .flat_map(|g| {
            (0..bests.len())
                .filter(move |&h| h != g)
                .map(move |h| (g, h))
        })
        .filter(|&(_, h)| bests[h].is_some())
        .collect();
    let scored: Vec<(usize, f64, Candidate, u64)> =
        lockstep(m, &opts.sim, &jobs, obs, |f, &(g, h)| {
            let gc = &candidates.groups[g];
            let space = Space::new(p, gc.material, gc.placement);
            let mut d = bests[h]?.eval.design;
            d.material = gc.material;
            d.placement = gc.placement;
            let u = reduced_coords(&space, &d);
            let near = per_group[g].iter().any(|r| {
                let v = reduced_coords(&space, &r.eval.design);
                u.iter().zip(&v).all(|(a, b)| (a - b).abs() < SEED_DISTANCE)
            });
            if near {
                return None;
            }
            let (cost, ch) = reduced_cost(f, &space, &u, opts);
            let source = Source::Seed {
                material: candidates.groups[h].material,
                placement: candidates.groups[h].placement,
            };
            let c = Candidate::from_evaluation(p, &ch.eval, source);
            Some((g, cost, c, u64::from(ch.evals)))
        })?
        .into_iter()
        .flatten()
        .collect();
    let mut evals = vec![0u64; candidates.groups.len()];
    for s in &scored {
        evals[s.0] += s.3;
    }
    let mut out = Vec::new();
    for g in 0..candidates.groups.len() {
        let mut mine: Vec<&(usize, f64, Candidate, u64)> =
            scored.iter().filter(|s| s.0 == g).collect();
        mine.sort_by(|a, b| a.1.total_cmp(&b.1));
        let mut kept: Vec<[f64; 5]> = Vec::new();
        let space = Space::new(
            p,
            candidates.groups[g].material,
            candidates.groups[g].placement,
        );
        for (_, _, c, _) in mine {
            if kept.len() >= opts.cross_seeds() {
                break;
            }
            let u = reduced_coords(&space, &c.design);
            if kept
                .iter()
                .any(|v| u.iter().zip(v).all(|(a, b)| (a - b).abs() < SEED_DISTANCE))
            {
                continue;
            }
            kept.push(u);
            out.push((g, *c));
        }
    }
    Ok((out, evals))
}

/// Level of the exploration corners in unit coordinates (and 1 minus it).
pub(crate) const EXPLORE_LEVEL: f64 = 0.1;

/// The exploration corners of each group: the corners of the box of the five non-pressure
/// variables.
const EXPLORE_CORNERS: u64 = 1 << REDUCED_VARS.len();

/// Iteration limit of the short Nelder-Mead run that screens each exploration corner.
pub(crate) const EXPLORE_SCREEN_ITERS: u64 = 120;

/// Exploration starts for one material and placement. The sweep's best samples crowd into the
/// basin that is easiest to sample, and a faster corner elsewhere in the box can be missed
/// (with the piston behind, a long stroke and a big piston beat a big tank for the steels, but
/// their neighbourhood is mostly infeasible, so few sweep samples land there). So the 32
/// corners of the box of the five non-pressure variables, pulled in to `EXPLORE_LEVEL` and
/// `1 - EXPLORE_LEVEL`, are each screened with a short Nelder-Mead run
/// (`EXPLORE_SCREEN_ITERS` iterations, no restart) and the `opts.explore` best ends
/// (distinct: not within 0.02 in every unit coordinate) become starts. A corner's own cost says
/// little (a fast basin is often surrounded by designs that slip); where a short run from it
/// leads says more. Returns the starts and the kernel evaluations the screening used; model
/// `m` (nominal: [`Nominal`]) makes every evaluation.
pub fn exploration_starts(
    m: &(impl Model + Sync + ?Sized),
    material: Material,
    placement: Placement,
    opts: &RefineOptions,
    obs: &dyn Observer,
) -> Result<(Vec<Candidate>, u64)> {
    let mut one = explore_groups(m, &[(material, placement)], opts, obs)?;
    Ok(one.pop().expect("one result per group"))
}

/// One screening run's end: its cost, its corner, where it ended and its kernel runs.
type ScreenEnd = (f64, u64, Vec<f64>, u64);

/// [`exploration_starts`] of every group at once: all the screening runs side by side
/// ([`lockstep`]), then each group's pick.
fn explore_groups<M: Model + Sync + ?Sized>(
    m: &M,
    groups: &[(Material, Placement)],
    opts: &RefineOptions,
    obs: &dyn Observer,
) -> Result<Vec<(Vec<Candidate>, u64)>> {
    if opts.explore() == 0 || opts.method != Method::Reduced {
        return Ok(vec![(Vec::new(), 0); groups.len()]);
    }
    let p = m.params();
    let screen = NmOptions {
        max_iters: EXPLORE_SCREEN_ITERS,
        max_restarts: 0,
        ..opts.nm
    };
    let runs: Vec<(usize, u64)> = (0..groups.len())
        .flat_map(|g| (0..EXPLORE_CORNERS).map(move |i| (g, i)))
        .collect();
    let ends: Vec<Option<ScreenEnd>> = lockstep(m, &opts.sim, &runs, obs, |f, &(g, i)| {
        let space = Space::new(p, groups[g].0, groups[g].1);
        let u0: [f64; 5] = std::array::from_fn(|k| {
            if i & (1 << k) == 0 {
                EXPLORE_LEVEL
            } else {
                1.0 - EXPLORE_LEVEL
            }
        });
        let evals = Cell::new(0u64);
        let cost = |u: &[f64]| {
            let (c, ch) = reduced_cost(f, &space, u, opts);
            evals.set(evals.get() + u64::from(ch.evals));
            c
        };
        let r = minimize_unit_box(cost, &u0, &screen).ok()?;
        Some((r.cost, i, r.x, evals.get()))
    })?;
    // Each group's ends, cheapest first (ties by corner).
    let per_group: Vec<(Space, Vec<ScreenEnd>)> = ends
        .chunks(EXPLORE_CORNERS as usize)
        .zip(groups)
        .map(|(ends, &(mat, pl))| {
            let mut ends: Vec<ScreenEnd> = ends.iter().flatten().cloned().collect();
            ends.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            (Space::new(p, mat, pl), ends)
        })
        .collect();
    lockstep(m, &opts.sim, &per_group, obs, |f, (space, ends)| {
        pick_ends(f, space, ends, opts)
    })
}

/// The `opts.explore` best distinct screening ends of one group (`ends`, cheapest first), as
/// starts, and the kernel runs used (the screening's and the starts' own).
fn pick_ends<M: Model + ?Sized>(
    m: &M,
    space: &Space,
    ends: &[ScreenEnd],
    opts: &RefineOptions,
) -> (Vec<Candidate>, u64) {
    let mut evals: u64 = ends.iter().map(|e| e.3).sum();
    let mut kept: Vec<&[f64]> = Vec::new();
    let mut out = Vec::new();
    for (_, i, u, _) in ends {
        if out.len() >= opts.explore() {
            break;
        }
        if kept.iter().any(|v| {
            u.iter()
                .zip(v.iter())
                .all(|(a, b)| (a - b).abs() < SEED_DISTANCE)
        }) {
            continue;
        }
        kept.push(u);
        let (_, ch) = reduced_cost(m, space, u, opts);
        evals += u64::from(ch.evals);
        out.push(Candidate::from_evaluation(
            m.params(),
            &ch.eval,
            Source::Explore { index: *i },
        ));
    }
    (out, evals)
}

/// Refines every group of `candidates`: polishes each candidate, picks the fastest feasible
/// result per group, proves it with the local check (restarting from anything faster the check
/// finds), and runs the handout's recipe beside it. Parallel over candidates (rayon; run it
/// inside a pool to choose the thread count), deterministic for any number of threads.
pub fn refine(
    p: &Params,
    candidates: &CandidateSet,
    opts: &RefineOptions,
    obs: &dyn Observer,
) -> Result<RefineReport> {
    let mut report = refine_with(&Nominal(p, Ideal), candidates, opts, obs)?;
    let mut handout = vec![handout_recipe(
        p,
        &Design::TABLE4,
        "Table 4 guess",
        &opts.sim,
    )?];
    let ss = report
        .groups
        .iter()
        .find(|g| g.material == Material::StainlessSteel && g.placement == Placement::Behind);
    if let Some(c) = ss.and_then(|g| g.best_sample) {
        handout.push(handout_recipe(
            p,
            &c.design,
            &format!("best sweep sample ({})", c.source.label()),
            &opts.sim,
        )?);
    }
    report.handout = handout;
    Ok(report)
}

/// [`refine`] for any `Model`, without the handout's recipe (its `handout` is empty): the
/// same starts, searches, polish, cross-seeding and local checks, every evaluation made by
/// `m`. Stops between kernel batches when `obs` asks ([`Error::Interrupted`]).
pub fn refine_with<M: Model + Sync + ?Sized>(
    m: &M,
    candidates: &CandidateSet,
    opts: &RefineOptions,
    obs: &dyn Observer,
) -> Result<RefineReport> {
    opts.validate()?;
    opts.sim.check(m.params(), "refine option sim.dt_s")?;
    let group_keys: Vec<(Material, Placement)> = candidates
        .groups
        .iter()
        .map(|g| (g.material, g.placement))
        .collect();
    let (explore, mut setup_evals): (Vec<Vec<Candidate>>, Vec<u64>) =
        explore_groups(m, &group_keys, opts, obs)?
            .into_iter()
            .unzip();
    let tasks: Vec<(usize, &Candidate)> = candidates
        .groups
        .iter()
        .zip(&explore)
        .enumerate()
        .flat_map(|(g, (group, extra))| {
            group
                .candidates
                .iter()
                .chain(extra.iter())
                .map(move |c| (g, c))
        })
        .collect();
    let mut per_group = search_all(m, &tasks, candidates.groups.len(), opts, obs)?;
    if opts.polish() {
        let jobs: Vec<(usize, usize)> = per_group
            .iter()
            .enumerate()
            .flat_map(|(g, refined)| {
                corners_to_polish(refined, opts.polish_corners)
                    .into_iter()
                    .map(move |i| (g, i))
            })
            .collect();
        polish_jobs(m, &mut per_group, &jobs, opts, obs)?;
    }
    if opts.cross_seeds() > 0 {
        let (seeds, seed_evals) = cross_seeds(m, candidates, &per_group, opts, obs)?;
        for (total, e) in setup_evals.iter_mut().zip(seed_evals) {
            *total += e;
        }
        let tasks: Vec<(usize, &Candidate)> = seeds.iter().map(|(g, c)| (*g, c)).collect();
        let extra = search_all(m, &tasks, candidates.groups.len(), opts, obs)?;
        let mut jobs = Vec::new();
        for (g, rs) in extra.into_iter().enumerate() {
            for r in rs {
                if opts.polish() && r.t_feasible().is_some() {
                    jobs.push((g, per_group[g].len()));
                }
                per_group[g].push(r);
            }
        }
        polish_jobs(m, &mut per_group, &jobs, opts, obs)?;
    }
    let groups: Vec<GroupResult> = candidates
        .groups
        .par_iter()
        .zip(per_group)
        .zip(setup_evals)
        .map(|((gc, refined), setup)| finish_group(m, gc, refined, setup, opts, obs))
        .collect::<Result<_>>()?;
    let winner = groups
        .iter()
        .enumerate()
        .filter_map(|(i, g)| g.t_finish_s().map(|t| (t, i)))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, i)| i);
    Ok(RefineReport {
        method: opts.method,
        top_k: candidates.top_k,
        groups,
        winner,
        handout: Vec::new(),
        options: opts.clone(),
    })
}

/// Picks a group's optimum and proves it, restarting from faster designs the check finds.
fn finish_group<M: Model + Sync + ?Sized>(
    m: &M,
    gc: &GroupCandidates,
    mut refined: Vec<Refined>,
    setup_evals: u64,
    opts: &RefineOptions,
    obs: &dyn Observer,
) -> Result<GroupResult> {
    let p = m.params();
    let (mut best, mut closest_miss) = pick(p, &refined);
    let mut check = None;
    let mut check_restarts = 0;
    let mut reduced = None;
    while let Some(i) = best {
        let c = check::local_check(m, &refined[i].eval, &opts.sim, &opts.check, obs)?;
        let r = check::reduced_check(m, &refined[i].eval, &opts.sim, &opts.check, obs)?;
        (check, reduced) = (Some(c), Some(r));
        if (c.passed && r.passed) || check_restarts >= opts.max_check_restarts {
            break;
        }
        // Restart from the faster of the two checks' best designs.
        let faster = match (c.passed, r.passed, c.best, r.best) {
            (false, false, Some(a), Some(b)) => {
                if b.outcome.t_finish_s < a.outcome.t_finish_s {
                    b
                } else {
                    a
                }
            }
            (false, _, Some(a), _) => a,
            (_, false, _, Some(b)) => b,
            _ => break,
        };
        check_restarts += 1;
        let start = Candidate::from_evaluation(p, &faster, Source::CheckRestart);
        observe::check(obs)?;
        refined.push(refine_one(m, &start, opts)?);
        (best, closest_miss) = pick(p, &refined);
    }
    let active = best.map_or_else(Vec::new, |i| active_constraints(p, &refined[i].eval));
    Ok(GroupResult {
        material: gc.material,
        placement: gc.placement,
        rows: gc.rows,
        feasible_rows: gc.feasible_rows,
        best_sample: gc.best_sample,
        refined,
        best,
        closest_miss,
        check,
        reduced_check: reduced,
        check_restarts,
        active,
        setup_evals,
    })
}
