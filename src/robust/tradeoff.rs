//! The price of robustness: the robust optimum of one material and placement re-optimised as
//! one error of the box grows.
//!
//! Two axes, each from zero to a realistic worst:
//! - the gauge error `E` at [`GAUGE_PSI`] (0 to 3 psi), the coefficient errors as given;
//! - the C_r error `f_r` at [`ROLLING_REL`] (0 to 20 %), the other errors as given.
//!
//! Each point is a full [`robust_refine`] of the one group, started from
//! the group's sweep candidates, the seeds given (the robust optimum at the chosen box, the
//! nominal optimum) and the previous point's optimum. A larger box holds every smaller one, so
//! the robust set only shrinks along an axis: once no design survives, none survives at any
//! larger error, and those points are not run.

use serde::Serialize;

use crate::error::Result;
use crate::model::{Material, Params, Placement};
use crate::observe::Observer;
use crate::refine::{CandidateSet, GroupCandidates, RefineOptions};
use crate::sim::Evaluation;

use super::{robust_refine, RobustDesign, Uncertainty, PSI_PA};

/// Gauge errors of the trade-off (psi).
pub const GAUGE_PSI: [f64; 7] = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0];

/// C_r errors of the trade-off (fractions).
pub const ROLLING_REL: [f64; 5] = [0.0, 0.05, 0.1, 0.15, 0.2];

/// Which error a trade-off point varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TradeOffAxis {
    /// The gauge error, psi.
    Gauge,
    /// The relative error of C_r.
    RollingResistance,
}

impl TradeOffAxis {
    /// The name in files.
    pub const fn name(self) -> &'static str {
        match self {
            TradeOffAxis::Gauge => "gauge_psi",
            TradeOffAxis::RollingResistance => "cr_rel",
        }
    }
}

/// One point of the trade-off.
#[derive(Debug, Clone, PartialEq)]
pub struct TradeOffPoint {
    /// The error this point varies: the gauge's or C_r's.
    pub axis: TradeOffAxis,
    /// The error on that axis (psi for the gauge, a fraction for C_r).
    pub value: f64,
    /// The whole box of this point.
    pub uncertainty: Uncertainty,
    /// The robust optimum, if a robust design was found.
    pub optimum: Option<RobustDesign>,
    /// False when the point was not run because a smaller error had no robust design.
    pub ran: bool,
    /// Whether the optimum passed both local checks.
    pub check_passed: bool,
}

impl TradeOffPoint {
    /// The worst-case finish time (s).
    pub fn worst_t_finish_s(&self) -> Option<f64> {
        self.optimum
            .as_ref()
            .and_then(RobustDesign::worst_t_finish_s)
    }
}

/// The trade-off of one material and placement.
#[derive(Debug, Clone, PartialEq)]
pub struct TradeOff {
    /// Tube material of this group.
    pub material: Material,
    /// Piston placement of this group.
    pub placement: Placement,
    /// The box the other errors come from.
    pub base: Uncertainty,
    /// The gauge axis, then the C_r axis.
    pub points: Vec<TradeOffPoint>,
}

impl TradeOff {
    /// The points of one axis.
    pub fn axis(&self, a: TradeOffAxis) -> impl Iterator<Item = &TradeOffPoint> {
        self.points.iter().filter(move |p| p.axis == a)
    }
}

/// Runs the trade-off for `group` (see the module docs). `seeds` are extra starts (designs of
/// the same material and placement).
pub fn trade_off(
    p: &Params,
    group: &GroupCandidates,
    base: Uncertainty,
    opts: &RefineOptions,
    seeds: &[Evaluation],
    obs: &dyn Observer,
) -> Result<TradeOff> {
    let set = CandidateSet {
        top_k: group.candidates.len(),
        groups: vec![group.clone()],
        dataset: None,
    };
    // The two axes are independent chains (each point seeded by the one before it): side by
    // side on the pool.
    let chain = |axis| axis_points(p, &set, base, opts, seeds, axis, obs);
    let (gauge, rolling) = rayon::join(
        || chain(TradeOffAxis::Gauge),
        || chain(TradeOffAxis::RollingResistance),
    );
    let mut points = gauge?;
    points.extend(rolling?);
    Ok(TradeOff {
        material: group.material,
        placement: group.placement,
        base,
        points,
    })
}

/// The points of one axis in order, each seeded by the optimum before it; once one has no
/// robust design, the larger errors are not run.
fn axis_points(
    p: &Params,
    set: &CandidateSet,
    base: Uncertainty,
    opts: &RefineOptions,
    seeds: &[Evaluation],
    axis: TradeOffAxis,
    obs: &dyn Observer,
) -> Result<Vec<TradeOffPoint>> {
    let values: &[f64] = match axis {
        TradeOffAxis::Gauge => &GAUGE_PSI,
        TradeOffAxis::RollingResistance => &ROLLING_REL,
    };
    let mut points = Vec::new();
    let mut previous: Option<Evaluation> = None;
    let mut dead = false;
    for &value in values {
        let unc = match axis {
            TradeOffAxis::Gauge => Uncertainty {
                gauge_error_pa: value * PSI_PA,
                ..base
            },
            TradeOffAxis::RollingResistance => Uncertainty {
                rolling_resistance_rel: value,
                ..base
            },
        };
        if dead {
            points.push(TradeOffPoint {
                axis,
                value,
                uncertainty: unc,
                optimum: None,
                ran: false,
                check_passed: true,
            });
            continue;
        }
        let mut starts: Vec<Evaluation> = seeds.to_vec();
        starts.extend(previous);
        let s = super::with_seeds(p, set, &starts);
        let r = robust_refine(p, &s, unc, opts, None, obs)?;
        let g = &r.groups[0];
        previous = g.optimum.map(|o| o.nominal);
        dead = g.optimum.is_none();
        points.push(TradeOffPoint {
            axis,
            value,
            uncertainty: unc,
            optimum: g.optimum,
            ran: true,
            check_passed: g.check_passed(),
        });
    }
    Ok(points)
}
