//! Robust design: the fastest train that still works when the gauge, friction and drag are off.
//!
//! The nominal optimum of [`refine`](crate::refine) sits exactly on the wheel-slip limit and
//! stops exactly at the end of the track: a gauge that reads 1 psi high makes it slip or run
//! off, one that reads low leaves it short. This stage optimises the *worst case* instead:
//!
//! 1. **The uncertainty box** (`uncertainty`): the gauge error `E` (the true pressure is
//!    anywhere in `[P_set - E, P_set + E]`, the band inside Table 2) and relative errors on
//!    C_r, C_d and mu_s.
//! 2. **Worst corners** (`corners`): a design with setting `P_set` is *robust* when every
//!    constraint holds everywhere in the box. Each constraint is monotone in each uncertain
//!    quantity (docs/robust.md proves it), so three corner runs decide it: the slow corner
//!    (lowest pressure, highest C_r and C_d: the finish line and the worst finish time), the far
//!    corner (highest pressure, lowest C_r and C_d: the end of the track) and the slip corner
//!    (highest pressure, highest C_r and C_d, lowest mu_s). The worst-case finish time, the
//!    largest over the box, is the slow corner's.
//! 3. **The robust optimum** ([`robust_refine`]): refine's machinery unchanged
//!    ([`refine_with`] on a [`RobustModel`]): the setting by root
//!    find (the largest setting whose band top neither slips nor runs off at its corners),
//!    Nelder-Mead on the other five variables, active-set polish, several starts (the sweep's
//!    best, exploration corners, cross-seeds and each group's nominal optimum), and both local
//!    checks in the uncertainty-aware sense (10^5 designs, each evaluated at its corners).
//! 4. **The trade-off** (`tradeoff`): the winner's material and placement re-optimised as the
//!    gauge error goes from 0 to 3 psi and the C_r error from 0 to 20 %.
//! 5. **Monte Carlo** (`montecarlo`): 10^5 uniform draws in the box, each a run of the sweep
//!    kernel, for the robust winner and for the nominal optimum.
//!
//! The parts search takes the same objective (`parts::SearchOptions::uncertainty`).
//!
//! Everything is deterministic for any number of threads (refine's guarantees; the draws are a
//! pure function of seed and index).

pub(crate) mod corners;
pub(crate) mod montecarlo;
pub(crate) mod output;
pub(crate) mod study;
pub(crate) mod tradeoff;
pub(crate) mod uncertainty;

pub use corners::{Corners, RobustModel};
pub use montecarlo::{monte_carlo, MonteCarlo};
pub use study::{study, Study, StudyOptions};
pub use tradeoff::{trade_off, TradeOff, TradeOffAxis, TradeOffPoint};
pub use uncertainty::{Corner, Uncertainty, PSI_PA};

use crate::error::Result;
use crate::model::{Design, Material, Params, Placement, Range};
use crate::observe::Observer;
use crate::refine::{
    active_constraints, refine_with, Active, Candidate, CandidateSet, GroupResult, RefineOptions,
    RefineReport, Source,
};
use crate::sim::{Evaluation, SimOptions};

/// A design with its gauge setting, evaluated robustly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustDesign {
    /// The merged worst-case evaluation (design at its setting; see `corners`).
    pub eval: Evaluation,
    /// The three corner runs.
    pub corners: Corners,
    /// The design at its setting with the nominal coefficients.
    pub nominal: Evaluation,
    /// The band of true pressures, `[P_set - E, P_set + E]` (Pa).
    pub band: Range,
}

impl RobustDesign {
    /// Evaluates `d` (its `p0_gauge_pa` is the setting) under `model`.
    pub fn new(model: &RobustModel, d: &Design, sim: &SimOptions) -> Self {
        let corners = model.corners(d, sim);
        RobustDesign {
            eval: model.merge(d, &corners),
            corners,
            nominal: model.nominal_eval(d, sim),
            band: model.uncertainty().band(d.p0_gauge_pa),
        }
    }

    /// Whether every constraint holds at every corner, i.e. in the whole box.
    pub fn robust(&self) -> bool {
        self.eval.feasible()
    }

    /// The gauge setting (Pa).
    pub fn setting_pa(&self) -> f64 {
        self.eval.design.p0_gauge_pa
    }

    /// The worst-case finish time (s), if the slow corner finishes.
    pub fn worst_t_finish_s(&self) -> Option<f64> {
        self.eval.outcome.t_finish_s
    }

    /// The finish time at the setting with the nominal coefficients (s).
    pub fn nominal_t_finish_s(&self) -> Option<f64> {
        self.nominal.outcome.t_finish_s
    }
}

/// The robust result of one material and placement.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustGroup {
    /// Tube material of this group.
    pub material: Material,
    /// Piston placement of this group.
    pub placement: Placement,
    /// The refinement's own record (every start, the checks), with merged evaluations.
    pub refine: GroupResult,
    /// The robust optimum, if any design is robust.
    pub optimum: Option<RobustDesign>,
    /// The least non-robust design, when none is robust.
    pub closest_miss: Option<RobustDesign>,
    /// Constraints and bounds active at the robust optimum (worst-case margins).
    pub active: Vec<Active>,
    /// The nominal optimum of the same group, when a nominal refinement was given.
    pub nominal_optimum: Option<Evaluation>,
}

impl RobustGroup {
    /// The worst-case finish time of the robust optimum.
    pub fn worst_t_finish_s(&self) -> Option<f64> {
        self.optimum
            .as_ref()
            .and_then(RobustDesign::worst_t_finish_s)
    }

    /// Whether the optimum (if any) passed both uncertainty-aware local checks.
    pub fn check_passed(&self) -> bool {
        self.refine.check_passed()
    }
}

/// Everything [`robust_refine`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustReport {
    /// The uncertainty box every design had to be robust against.
    pub uncertainty: Uncertainty,
    /// One result per material and placement.
    pub groups: Vec<RobustGroup>,
    /// Index in `groups` of the fastest robust optimum (worst case).
    pub winner: Option<usize>,
    /// Kernel runs of the refinement.
    pub kernel_evals: u64,
    /// Kernel runs of the local checks.
    pub check_evals: u64,
    /// The options used.
    pub options: RefineOptions,
}

impl RobustReport {
    /// The winning group.
    pub fn winner(&self) -> Option<&RobustGroup> {
        self.winner.map(|i| &self.groups[i])
    }

    /// The group of a material and placement.
    pub fn group(&self, m: Material, pl: Placement) -> Option<&RobustGroup> {
        self.groups
            .iter()
            .find(|g| g.material == m && g.placement == pl)
    }

    /// Whether every robust optimum passed both local checks.
    pub fn checks_passed(&self) -> bool {
        self.groups.iter().all(RobustGroup::check_passed)
    }
}

/// `set` with extra starts: each group's designs in `seeds` (same material and placement)
/// appended as `seed:<material>/<placement>` candidates.
pub(crate) fn with_seeds(p: &Params, set: &CandidateSet, seeds: &[Evaluation]) -> CandidateSet {
    let mut out = set.clone();
    for g in &mut out.groups {
        for e in seeds
            .iter()
            .filter(|e| e.design.material == g.material && e.design.placement == g.placement)
        {
            g.candidates.push(Candidate::from_evaluation(
                p,
                e,
                Source::Seed {
                    material: g.material,
                    placement: g.placement,
                },
            ));
        }
    }
    out
}

/// The robust optimum of every group of `set` under `unc`: refine's method on the
/// [`RobustModel`] (see the module docs). `nominal`, when given, is a nominal refinement of the
/// same groups: its optima (and closest misses) become extra starts and are reported beside
/// the robust optima. Deterministic for any number of threads; stops between kernel batches
/// when `obs` asks.
pub fn robust_refine(
    p: &Params,
    set: &CandidateSet,
    unc: Uncertainty,
    opts: &RefineOptions,
    nominal: Option<&RefineReport>,
    obs: &dyn Observer,
) -> Result<RobustReport> {
    let model = RobustModel::new(p, unc)?;
    let seeds: Vec<Evaluation> = nominal
        .map(|n| {
            n.groups
                .iter()
                .filter_map(|g| g.best.or(g.closest_miss).map(|i| g.refined[i].eval))
                .collect()
        })
        .unwrap_or_default();
    let set = with_seeds(p, set, &seeds);
    let report = refine_with(&model, &set, opts, obs)?;
    Ok(assemble(&model, report, nominal, opts))
}

/// Turns the refinement's groups into robust groups: every reported design re-evaluated at its
/// corners.
fn assemble(
    model: &RobustModel,
    report: RefineReport,
    nominal: Option<&RefineReport>,
    opts: &RefineOptions,
) -> RobustReport {
    let kernel_evals = report.kernel_evals();
    let check_evals = report.check_evals();
    let groups: Vec<RobustGroup> = report
        .groups
        .into_iter()
        .map(|g| {
            let at = |i: Option<usize>| {
                i.map(|i| RobustDesign::new(model, &g.refined[i].eval.design, &opts.sim))
            };
            let optimum = at(g.best);
            let closest_miss = at(g.closest_miss);
            let active = optimum.map_or_else(Vec::new, |o| {
                active_constraints(crate::refine::Model::params(model), &o.eval)
            });
            let nominal_optimum = nominal.and_then(|n| {
                n.groups
                    .iter()
                    .find(|h| h.material == g.material && h.placement == g.placement)
                    .and_then(|h| h.optimum().copied())
            });
            RobustGroup {
                material: g.material,
                placement: g.placement,
                refine: g,
                optimum,
                closest_miss,
                active,
                nominal_optimum,
            }
        })
        .collect();
    let winner = groups
        .iter()
        .enumerate()
        .filter_map(|(i, g)| g.worst_t_finish_s().map(|t| (t, i)))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, i)| i);
    RobustReport {
        uncertainty: *model.uncertainty(),
        groups,
        winner,
        kernel_evals,
        check_evals,
        options: opts.clone(),
    }
}
