//! The optimiser core: argmin's Nelder-Mead on the unit box `[0, 1]^n`, with bounds handled by
//! clamping and restarts until the result stops improving.
//!
//! Bounds, as scipy's bounded Nelder-Mead does them, by clamping: a vertex `u` outside the box
//! is evaluated at its clamped image `c(u)`, optionally plus a penalty proportional to how far
//! it is outside,
//!
//! ```text
//! cost(u) = f(c(u)) + w_box * sum_i |u_i - c(u)_i|,     c(u)_i = min(1, max(0, u_i))
//! ```
//!
//! so the cost is continuous and equals `f` on the box, and an optimum on a bound is reached
//! exactly (the clamped image of every vertex beyond it is the bound itself). The default
//! `w_box = 0` is scipy's pure clamping, and the best choice when the optimum sits on bounds:
//! any `w_box > 0` turns each active bound into a lopsided V that the simplex crawls into
//! slowly (tested: on a bowl whose minimum is beyond a bound, `w_box = 1000` stops 1e-3 short
//! where pure clamping reaches the answer to rounding). Every cost handed to argmin is
//! finite: a non-finite `f` becomes [`NON_FINITE_COST`].
//!
//! Each run starts from a right-angled simplex of edge `initial_step` at the start point (an
//! edge that would leave the box points the other way), stops when the standard deviation of
//! the simplex's costs falls below `sd_tolerance` or after `max_iters` iterations, and the next
//! run starts afresh from the best point found. Restarts continue until a run improves the cost
//! by no more than `improvement_tolerance` (or `max_restarts` is reached): a collapsed simplex
//! gets a fresh, full-size one, which is what un-sticks Nelder-Mead on the corners of the
//! feasible set.

use std::cell::Cell;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;

use crate::error::{Error, Result};

/// What a non-finite cost is replaced with, so argmin only ever sorts finite numbers.
pub const NON_FINITE_COST: f64 = 1e30;

/// Limits and tolerances of the bounded, restarted Nelder-Mead.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NmOptions {
    /// Edge of the initial simplex, in unit-box coordinates (fraction of each range).
    pub initial_step: f64,
    /// Iteration limit of one run.
    pub max_iters: u64,
    /// A run stops when the standard deviation of its simplex's costs is below this.
    pub sd_tolerance: f64,
    /// Most restarts after the first run.
    pub max_restarts: usize,
    /// A restart counts as an improvement only when it lowers the cost by more than this.
    pub improvement_tolerance: f64,
    /// Cost per unit of distance outside the box (`w_box` above; 0 = pure clamping).
    pub box_penalty: f64,
}

impl Default for NmOptions {
    fn default() -> Self {
        NmOptions {
            initial_step: 0.05,
            max_iters: 2000,
            sd_tolerance: 1e-8,
            max_restarts: 4,
            improvement_tolerance: 1e-6,
            box_penalty: 0.0,
        }
    }
}

impl NmOptions {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: &str, value: f64, reason: &str| {
            Err(Error::InvalidValue {
                what: format!("Nelder-Mead {what}"),
                value: value.to_string(),
                reason: reason.into(),
            })
        };
        if !(self.initial_step > 0.0 && self.initial_step <= 0.5) {
            return bad(
                "initial_step",
                self.initial_step,
                "must be in (0, 0.5] (a fraction of each range)",
            );
        }
        if self.max_iters == 0 {
            return bad("max_iters", 0.0, "must be at least 1");
        }
        if !(self.sd_tolerance >= 0.0 && self.sd_tolerance.is_finite()) {
            return bad("sd_tolerance", self.sd_tolerance, "must be finite and >= 0");
        }
        if !(self.improvement_tolerance >= 0.0 && self.improvement_tolerance.is_finite()) {
            return bad(
                "improvement_tolerance",
                self.improvement_tolerance,
                "must be finite and >= 0",
            );
        }
        if !(self.box_penalty >= 0.0 && self.box_penalty.is_finite()) {
            return bad("box_penalty", self.box_penalty, "must be finite and >= 0");
        }
        Ok(())
    }
}

/// The result of [`minimize_unit_box`].
#[derive(Debug, Clone, PartialEq)]
pub struct NmResult {
    /// The best point, inside the box.
    pub x: Vec<f64>,
    /// Its cost `f(x)`.
    pub cost: f64,
    /// Calls of `f`.
    pub evals: u64,
    /// Nelder-Mead iterations over all runs.
    pub iters: u64,
    /// Runs after the first.
    pub restarts: usize,
}

/// `u` clamped into the unit box, and how far it was outside (sum of the distances).
pub fn clamp_unit(u: &[f64]) -> (Vec<f64>, f64) {
    let mut dist = 0.0;
    let c = u
        .iter()
        .map(|&x| {
            // NaN clamps to the lower bound.
            let y = if x >= 1.0 {
                1.0
            } else if x > 0.0 {
                x
            } else {
                0.0
            };
            dist += if x.is_finite() { (x - y).abs() } else { 1.0 };
            y
        })
        .collect();
    (c, dist)
}

/// The problem argmin sees: `f` behind the clamp, counted, finite.
struct Boxed<'a, F> {
    f: &'a F,
    penalty: f64,
    evals: &'a Cell<u64>,
}

impl<F: Fn(&[f64]) -> f64> CostFunction for Boxed<'_, F> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        let (c, dist) = clamp_unit(u);
        self.evals.set(self.evals.get() + 1);
        let v = (self.f)(&c) + self.penalty * dist;
        Ok(if v.is_finite() {
            v.min(NON_FINITE_COST)
        } else {
            NON_FINITE_COST
        })
    }
}

/// The initial simplex: `x0` and one vertex per coordinate, `step` along it (or against it when
/// that would leave the box).
fn simplex(x0: &[f64], step: f64) -> Vec<Vec<f64>> {
    let mut s = vec![x0.to_vec()];
    for i in 0..x0.len() {
        let mut v = x0.to_vec();
        v[i] = if x0[i] + step <= 1.0 {
            x0[i] + step
        } else {
            x0[i] - step
        };
        s.push(v);
    }
    s
}

/// One Nelder-Mead run from `x0` (inside the box): the best point (clamped), its cost and the
/// iterations taken.
fn run_once<F: Fn(&[f64]) -> f64>(
    f: &F,
    x0: &[f64],
    opts: &NmOptions,
    evals: &Cell<u64>,
) -> Result<(Vec<f64>, u64)> {
    let argmin_err = |e: argmin::core::Error| Error::Internal(format!("Nelder-Mead failed: {e}"));
    let solver = NelderMead::new(simplex(x0, opts.initial_step))
        .with_sd_tolerance(opts.sd_tolerance)
        .map_err(argmin_err)?;
    let problem = Boxed {
        f,
        penalty: opts.box_penalty,
        evals,
    };
    let res = Executor::new(problem, solver)
        .configure(|s| s.max_iters(opts.max_iters))
        .ctrlc(false)
        .timer(false)
        .run()
        .map_err(argmin_err)?;
    let state = res.state();
    let best = state
        .get_best_param()
        .cloned()
        .unwrap_or_else(|| x0.to_vec());
    Ok((clamp_unit(&best).0, state.get_iter()))
}

/// Minimises `f` over the unit box `[0, 1]^n` from `x0` (clamped into the box first) with
/// bounded Nelder-Mead and restarts (see the module docs). `f` is only ever called inside the
/// box.
pub fn minimize_unit_box<F: Fn(&[f64]) -> f64>(
    f: F,
    x0: &[f64],
    opts: &NmOptions,
) -> Result<NmResult> {
    opts.validate()?;
    if x0.is_empty() {
        return Err(Error::Input(
            "Nelder-Mead needs at least one variable".into(),
        ));
    }
    let evals = Cell::new(0u64);
    let finite = |v: f64| if v.is_finite() { v } else { NON_FINITE_COST };
    let mut x = clamp_unit(x0).0;
    evals.set(evals.get() + 1);
    let mut cost = finite(f(&x));
    let (mut iters, mut restarts) = (0u64, 0usize);
    for run in 0..=opts.max_restarts {
        let (next, it) = run_once(&f, &x, opts, &evals)?;
        iters += it;
        evals.set(evals.get() + 1);
        let next_cost = finite(f(&next));
        let improved = next_cost < cost - opts.improvement_tolerance;
        if next_cost < cost {
            (x, cost) = (next, next_cost);
        }
        restarts = run;
        if !improved {
            break;
        }
    }
    Ok(NmResult {
        x,
        cost,
        evals: evals.get(),
        iters,
        restarts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::largest_admissible;

    /// Tight limits for the synthetic problems: they are cheap and smooth.
    fn tight() -> NmOptions {
        NmOptions {
            sd_tolerance: 1e-15,
            improvement_tolerance: 1e-15,
            max_iters: 5000,
            max_restarts: 20,
            ..NmOptions::default()
        }
    }

    /// minimise (x - 3)^2 + (y - 2)^2 + 1e4 (z - 0.3)^2 over x in [0, 1], y in [0, 1.5],
    /// z in [0, 1], subject to x^2 + y^2 <= 2. The unconstrained minimum (3, 2, 0.3) is outside;
    /// the constrained one is (1, 1, 0.3): x on its upper bound and (x, y) on the circle, with
    /// positive multipliers for both (the gradient (-4, -2) = -(2 e_x + 1 * (2, 2))).
    fn synthetic(x: f64, y: f64, z: f64) -> f64 {
        (x - 3.0).powi(2) + (y - 2.0).powi(2) + 1e4 * (z - 0.3).powi(2)
    }

    #[test]
    fn the_reduced_method_reaches_an_optimum_on_a_bound_and_a_nonlinear_constraint_to_1e_8() {
        // y plays the pressure: the cost falls as it rises, so the best y is the largest
        // admissible one, found by the same root finder the train uses; Nelder-Mead searches
        // (x, z) in the unit box with the same bounds handling.
        let best_y = |x: f64| {
            let g = |y: f64| (2.0 - x * x - y * y, ());
            let hi = 1.5;
            if g(hi).0 >= 0.0 {
                return hi;
            }
            largest_admissible((0.0, g(0.0).0, ()), (hi, g(hi).0, ()), 1e-14, 200, g).x
        };
        let f = |u: &[f64]| synthetic(u[0], best_y(u[0]), u[1]);
        let r = minimize_unit_box(f, &[0.2, 0.9], &tight()).unwrap();
        let (x, z) = (r.x[0], r.x[1]);
        let y = best_y(x);
        assert!((x - 1.0).abs() < 1e-12, "x = {x} sits on its bound");
        assert!((y - 1.0).abs() < 1e-8, "y = {y}");
        assert!((z - 0.3).abs() < 1e-8, "z = {z}");
        assert!(x * x + y * y <= 2.0, "the answer is feasible");
        assert!((r.cost - 5.0).abs() < 1e-8, "cost {}", r.cost);
    }

    #[test]
    fn the_penalty_method_reaches_the_same_corner_to_1e_8() {
        // (x, y) in the box (y in [0, 1.5] scaled to [0, 1]) and a continuous L1 penalty on the
        // circle, as the train's --method penalty does. The corner is a vertex of the feasible
        // set, where the penalised cost rises linearly in every direction.
        let f = |u: &[f64]| {
            let (x, y) = (u[0], 1.5 * u[1]);
            synthetic(x, y, 0.3) + 100.0 * (x * x + y * y - 2.0).max(0.0)
        };
        let r = minimize_unit_box(f, &[0.2, 0.1], &tight()).unwrap();
        let (x, y) = (r.x[0], 1.5 * r.x[1]);
        assert!((x - 1.0).abs() < 1e-12, "x = {x}");
        assert!((y - 1.0).abs() < 1e-8, "y = {y}");
    }

    #[test]
    fn clamping_reports_the_distance_outside_the_box() {
        let (c, d) = clamp_unit(&[-0.5, 0.25, 1.5]);
        assert_eq!(c, [0.0, 0.25, 1.0]);
        assert_eq!(d, 1.0);
    }

    #[test]
    fn rosenbrock_inside_the_box_is_solved() {
        let f = |u: &[f64]| {
            let (x, y) = (4.0 * u[0] - 2.0, 4.0 * u[1] - 2.0);
            (1.0 - x).powi(2) + 100.0 * (y - x * x).powi(2)
        };
        let opts = NmOptions {
            sd_tolerance: 1e-14,
            improvement_tolerance: 1e-14,
            ..NmOptions::default()
        };
        let r = minimize_unit_box(f, &[0.1, 0.9], &opts).unwrap();
        assert!(
            (r.x[0] - 0.75).abs() < 1e-6 && (r.x[1] - 0.75).abs() < 1e-6,
            "{r:?}"
        );
    }

    #[test]
    fn a_bad_option_names_itself() {
        let opts = NmOptions {
            initial_step: 0.0,
            ..NmOptions::default()
        };
        let msg = minimize_unit_box(|u: &[f64]| u[0], &[0.5], &opts)
            .unwrap_err()
            .to_string();
        assert_eq!(
            msg,
            "Nelder-Mead initial_step = 0: must be in (0, 0.5] (a fraction of each range)"
        );
    }
    /// The module by example.
    #[test]
    fn example_module() {
        use crate::refine::nelder_mead::{minimize_unit_box, NmOptions};
        // A bowl whose minimum (1.2, 0.3) lies outside the box: the answer is on the bound u_0 = 1.
        let f = |u: &[f64]| (u[0] - 1.2).powi(2) + (u[1] - 0.3).powi(2);
        let opts = NmOptions {
            sd_tolerance: 1e-14,
            improvement_tolerance: 1e-14,
            ..Default::default()
        };
        let r = minimize_unit_box(f, &[0.5, 0.5], &opts).unwrap();
        assert_eq!(r.x[0], 1.0);
        assert!((r.x[1] - 0.3).abs() < 1e-7, "{r:?}");
    }
}
