//! The best pressure of a design: the largest admissible initial gauge pressure.
//!
//! With the other five variables fixed, a higher P0_gauge pushes harder at every point of the
//! thrust stage, so the train is faster everywhere, finishes earlier and stops farther; the
//! traction at the start, `A_p G P0_gauge (1 - m_w/(m + m_w)) + m_w C_r m g / (m + m_w)`, grows
//! with it too. So the fastest admissible pressure is the largest one that respects
//!
//! - the Table 2 upper bound,
//! - wheel slip: the closed form `P0_gauge,max = g [mu_s (m + m_w)/2 - m_w C_r] / (A_p G)`
//!   from the start, confirmed with the kernel's largest traction over the whole thrust stage
//!   (a Brent root find on the kernel's slip margin if the kernel disagrees, e.g. by rounding),
//! - the track end: `x_stop(P0) <= 12.5 m`, with `x_stop` increasing in `P0`: a Brent root
//!   find of `12.5 - x_stop(P0)` on the kernel, bracketed by the Table 2 lower bound and the
//!   cap above, to [`PRESSURE_XTOL_PA`], returning the admissible end of the bracket.
//!
//! The result always satisfies the slip and track-end margins when any pressure in the range
//! does; when none does, the lowest pressure is returned (its margins say what is violated) so
//! a penalty can slope the optimiser back. Reaching the finish line is not decided here: if the
//! train stops short at the largest admissible pressure, it stops short at every admissible one.

use serde::Serialize;

use crate::model::{Constraint, Design, Range};
use crate::sim::{Evaluation, SimOptions};

use super::model::Model;

use crate::solve::largest_admissible;

/// Absolute tolerance of the pressure root finds (Pa): the answer is within this of the
/// boundary (a finish-time error around 1e-10 s).
pub const PRESSURE_XTOL_PA: f64 = 1e-6;

/// Most kernel evaluations one root find may take.
const MAX_ROOT_EVALS: u32 = 80;

/// Which limit sets the best pressure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PressureLimit {
    /// The upper end of the pressure range (Table 2's).
    UpperBound,
    /// The 30 psig competition rule, where it lies below the upper bound (a train built from
    /// parts, or the pressure window of one).
    PressureRule,
    /// Wheel slip at the start.
    WheelSlip,
    /// The train must stop before the end of the track.
    TrackEnd,
    /// No pressure in the range is admissible: this constraint is violated even at the
    /// lower bound.
    Inadmissible(Constraint),
    /// Nothing binds: a higher pressure would still be admissible (a design stepped inside
    /// from below its best pressure, e.g. the end of the plain penalty method).
    Slack,
}

impl Serialize for PressureLimit {
    /// As its [`name`](PressureLimit::name).
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl PressureLimit {
    /// A short name for tables and files.
    pub fn name(self) -> &'static str {
        match self {
            PressureLimit::UpperBound => "upper_bound",
            PressureLimit::PressureRule => "pressure_rule",
            PressureLimit::WheelSlip => "wheel_slip",
            PressureLimit::TrackEnd => "track_end",
            PressureLimit::Inadmissible(Constraint::WheelSlip) => "none_wheel_slip",
            PressureLimit::Inadmissible(_) => "none_track_end",
            PressureLimit::Slack => "slack",
        }
    }

    /// What it means, for reports.
    pub fn describe(self) -> &'static str {
        match self {
            PressureLimit::UpperBound => "Table 2 pressure range",
            PressureLimit::PressureRule => "30 psig rule",
            PressureLimit::WheelSlip => "wheel slip",
            PressureLimit::TrackEnd => "stops before the track ends",
            PressureLimit::Inadmissible(Constraint::WheelSlip) => "slips at every pressure",
            PressureLimit::Inadmissible(_) => "runs off the track at every pressure",
            PressureLimit::Slack => "nothing binds",
        }
    }

    /// What binds the pressure of an admissible evaluation in `range`: the upper bound, wheel
    /// slip or the track end (in that order when several do, each within `tol` of its scale:
    /// the range width, the traction limit, the run-out), or nothing.
    pub fn binding(e: &Evaluation, range: Range, run_out_m: f64, tol: f64) -> PressureLimit {
        let p0 = e.design.p0_gauge_pa;
        if p0 >= range.hi - tol * range.width() {
            PressureLimit::UpperBound
        } else if e.margins.wheel_slip_n <= tol * e.derived.traction_limit_n.abs() {
            PressureLimit::WheelSlip
        } else if e.margins.track_end_m <= tol * run_out_m {
            PressureLimit::TrackEnd
        } else {
            PressureLimit::Slack
        }
    }
}

/// The best pressure of a design and its evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressureChoice {
    /// The chosen P0_gauge (Pa).
    pub p0_gauge_pa: f64,
    /// The design evaluated at that pressure.
    pub eval: Evaluation,
    /// What limits it.
    pub limit: PressureLimit,
    /// Kernel evaluations used.
    pub evals: u32,
}

/// The largest admissible pressure in `range` to `xtol` (Pa) for a model given as `eval`
/// (pressure in, evaluation out) with the closed-form slip limit `p_slip` as a first guess.
/// Reusable for any train model whose evaluations carry the usual margins (see the module
/// docs).
pub fn largest_admissible_pressure(
    range: Range,
    p_slip: f64,
    xtol: f64,
    mut eval: impl FnMut(f64) -> Evaluation,
) -> PressureChoice {
    let mut evals = 0u32;
    let mut run = |p: f64, evals: &mut u32| {
        *evals += 1;
        eval(p)
    };
    let slip =
        |e: &Evaluation| e.margins.wheel_slip_n / e.derived.traction_limit_n.abs().max(1e-300);
    let track = |e: &Evaluation| e.margins.track_end_m;
    let (lo, hi) = (range.lo, range.hi);
    let p_slip = if p_slip.is_nan() { hi } else { p_slip };

    let (mut cap, mut limit) = if p_slip < hi {
        (p_slip.max(lo), PressureLimit::WheelSlip)
    } else {
        (hi, PressureLimit::UpperBound)
    };
    let mut e_cap = run(cap, &mut evals);
    if !(slip(&e_cap) >= 0.0) {
        // The kernel's largest traction exceeds the closed form's (rounding, or a late peak).
        let e_lo = if cap == lo {
            e_cap
        } else {
            run(lo, &mut evals)
        };
        if !(slip(&e_lo) >= 0.0) {
            return PressureChoice {
                p0_gauge_pa: lo,
                eval: e_lo,
                limit: PressureLimit::Inadmissible(Constraint::WheelSlip),
                evals,
            };
        }
        let r = largest_admissible(
            (lo, slip(&e_lo), e_lo),
            (cap, slip(&e_cap), e_cap),
            xtol,
            MAX_ROOT_EVALS,
            |p| {
                let e = run(p, &mut evals);
                (slip(&e), e)
            },
        );
        (cap, e_cap, limit) = (r.x, r.payload, PressureLimit::WheelSlip);
    }
    if track(&e_cap) >= 0.0 {
        return PressureChoice {
            p0_gauge_pa: cap,
            eval: e_cap,
            limit,
            evals,
        };
    }
    let e_lo = if cap == lo {
        e_cap
    } else {
        run(lo, &mut evals)
    };
    if !(track(&e_lo) >= 0.0) {
        return PressureChoice {
            p0_gauge_pa: lo,
            eval: e_lo,
            limit: PressureLimit::Inadmissible(Constraint::TrackEnd),
            evals,
        };
    }
    // Both margins, normalised: the slip margin is non-negative on [lo, cap] already, but the
    // minimum keeps the answer admissible even if it were not monotone.
    let both = |e: &Evaluation| track(e).min(slip(e));
    let r = largest_admissible(
        (lo, both(&e_lo), e_lo),
        (cap, both(&e_cap), e_cap),
        xtol,
        MAX_ROOT_EVALS,
        |p| {
            let e = run(p, &mut evals);
            (both(&e), e)
        },
    );
    limit = PressureLimit::TrackEnd;
    PressureChoice {
        p0_gauge_pa: r.x,
        eval: r.payload,
        limit,
        evals,
    }
}

/// The best pressure of `design` (its own `p0_gauge_pa` is ignored) under `model` (nominal:
/// [`Nominal`](super::Nominal)): the largest admissible pressure inside the model's pressure bounds, with the
/// model's closed-form slip limit as the first guess.
pub fn best_pressure(
    model: &(impl Model + ?Sized),
    design: &Design,
    sim: &SimOptions,
) -> PressureChoice {
    let range = model.params().bounds.p0_gauge_pa;
    best_pressure_in(model, design, sim, range, model.slip_limit(design))
}

/// [`best_pressure`] inside `range` instead of the Table 2 range (e.g. capped at a design's
/// current pressure to step an optimum back inside the feasible set). `evals` counts kernel
/// runs.
pub fn best_pressure_in(
    model: &(impl Model + ?Sized),
    design: &Design,
    sim: &SimOptions,
    range: Range,
    p_slip: f64,
) -> PressureChoice {
    let mut d = *design;
    let mut ch = largest_admissible_pressure(range, p_slip, PRESSURE_XTOL_PA, |p0| {
        d.p0_gauge_pa = p0;
        model.evaluate(&d, sim)
    });
    ch.evals *= model.runs_per_eval();
    ch
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;
    use crate::refine::{Ideal, Nominal};

    #[test]
    fn a_short_stroke_is_limited_by_wheel_slip_and_no_pressure_fits_a_slipping_train() {
        let p = Params::default();
        let sim = SimOptions::default();
        let mut d = Design::TABLE4;
        (d.tank_radius_m, d.gear_radius_m, d.stroke_m) = (0.095, 0.003, 0.15);
        let best = best_pressure(&Nominal(&p, Ideal), &d, &sim);
        assert_eq!(best.limit, PressureLimit::WheelSlip);
        assert!(best.eval.feasible(), "{:?}", best.eval.violations.names());
        assert!(best.eval.margins.wheel_slip_n >= 0.0 && best.eval.margins.wheel_slip_n < 1e-6);
        d.gear_radius_m = 0.008;
        let none = best_pressure(&Nominal(&p, Ideal), &d, &sim);
        assert_eq!(
            none.limit,
            PressureLimit::Inadmissible(Constraint::WheelSlip)
        );
        assert_eq!(none.p0_gauge_pa, p.bounds.p0_gauge_pa.lo);
    }
    /// The module by example.
    #[test]
    fn example_module() {
        use crate::refine::pressure::{best_pressure, PressureLimit};
        use crate::{Design, Params, SimOptions};
        let p = Params::default();
        let mut d = Design::TABLE4; // stainless steel, piston behind
        (d.tank_radius_m, d.gear_radius_m) = (0.095, 0.003);
        let best = best_pressure(
            &crate::refine::Nominal(&p, crate::refine::Ideal),
            &d,
            &SimOptions::default(),
        );
        // this train would run off the track above about 75 kPa, long before its wheels slip
        assert_eq!(best.limit, PressureLimit::TrackEnd);
        assert!(best.eval.margins.track_end_m >= 0.0 && best.eval.margins.track_end_m < 1e-8);
        assert!(best.eval.margins.wheel_slip_n > 0.0);
    }
}
