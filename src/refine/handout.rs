//! The handout's recipe, for comparison: plain Nelder-Mead on the finish time, with "an
//! arbitrary, high value (on the order of 100 seconds)" returned for any design that breaks a
//! constraint.
//!
//! As a student would run it with `scipy.optimize.minimize(method='Nelder-Mead')` and no
//! bounds: the six raw variables (no scaling, no clamping), scipy's initial simplex (each
//! coordinate in turn times 1.05), the cost `t_finish` for a feasible design and a flat
//! [`FLAT_PENALTY_S`] otherwise (bounds count as a constraint), scipy's default limits
//! (`fatol` 1e-4 as the cost tolerance, 200 iterations per variable), no restarts. A flat
//! penalty gives the simplex no slope back to feasibility: from an infeasible start whose
//! neighbours are infeasible too (the Table 4 guess is too tall and too wide for the tunnel),
//! every vertex costs the same and the method stops where it began.

use std::cell::Cell;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;

use crate::error::{Error, Result};
use crate::model::{Design, Params};
use crate::sim::{evaluate, Evaluation, SimOptions};
use crate::view::json::{evaluation_keys, VARS};

/// The handout's penalty (s).
pub const FLAT_PENALTY_S: f64 = 100.0;

/// One run of the handout's recipe (serialized for `refine.json` with the result in brief).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HandoutRun {
    /// What it started from, in words.
    #[serde(rename = "start")]
    pub start_label: String,
    /// The start.
    #[serde(skip)]
    pub start: Evaluation,
    /// Where it ended.
    #[serde(flatten, serialize_with = "brief")]
    pub result: Evaluation,
    /// Its cost there (the finish time, or 100 s).
    #[serde(rename = "cost_s")]
    pub cost: f64,
    /// Kernel evaluations used.
    #[serde(rename = "kernel_evals")]
    pub evals: u64,
    /// Nelder-Mead iterations.
    #[serde(rename = "iterations")]
    pub iters: u64,
}

/// The verdict, finish time and variables of a run's result.
fn brief<S: serde::Serializer>(e: &Evaluation, s: S) -> Result<S::Ok, S::Error> {
    let keys = ["feasible", "violations", "t_finish_s"].into_iter();
    serde::Serialize::serialize(&evaluation_keys(e, keys.chain(VARS)), s)
}

struct Flat<'a> {
    p: &'a Params,
    start: Design,
    sim: SimOptions,
    evals: &'a Cell<u64>,
}

impl Flat<'_> {
    fn eval(&self, x: &[f64]) -> Evaluation {
        let x: [f64; 6] = std::array::from_fn(|k| x[k]);
        let d = Design::from_array(x, self.start.material, self.start.placement);
        self.evals.set(self.evals.get() + 1);
        evaluate(self.p, &d, &self.sim)
    }
}

fn flat_cost(e: &Evaluation) -> f64 {
    match (e.feasible(), e.outcome.t_finish_s) {
        (true, Some(t)) if t.is_finite() => t,
        _ => FLAT_PENALTY_S,
    }
}

impl CostFunction for Flat<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        Ok(flat_cost(&self.eval(x)))
    }
}

/// Runs the handout's recipe from `start`.
pub fn handout_recipe(
    p: &Params,
    start: &Design,
    label: &str,
    sim: &SimOptions,
) -> Result<HandoutRun> {
    let evals = Cell::new(0u64);
    let problem = Flat {
        p,
        start: *start,
        sim: *sim,
        evals: &evals,
    };
    let start_eval = problem.eval(&start.to_array());
    let x0 = start.to_array().to_vec();
    let mut simplex = vec![x0.clone()];
    for i in 0..x0.len() {
        let mut v = x0.clone();
        v[i] = if v[i] != 0.0 { 1.05 * v[i] } else { 0.00025 };
        simplex.push(v);
    }
    let err = |e: argmin::core::Error| Error::Internal(format!("Nelder-Mead failed: {e}"));
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-4)
        .map_err(err)?;
    let res = Executor::new(problem, solver)
        .configure(|s| s.max_iters(200 * 6))
        .ctrlc(false)
        .timer(false)
        .run()
        .map_err(err)?;
    let state = res.state();
    let best = state.get_best_param().cloned().unwrap_or(x0);
    let iters = state.get_iter();
    let check = Flat {
        p,
        start: *start,
        sim: *sim,
        evals: &evals,
    };
    let result = check.eval(&best);
    Ok(HandoutRun {
        start_label: label.to_string(),
        start: start_eval,
        result,
        cost: flat_cost(&result),
        evals: evals.get(),
        iters,
    })
}

#[cfg(test)]
mod tests {
    #[allow(unused_imports)]
    use super::*;

    /// `handout_recipe` by example.
    #[test]
    fn example_handout_recipe() {
        use crate::refine::handout::handout_recipe;
        use crate::{Design, Params, SimOptions};
        let run = handout_recipe(
            &Params::default(),
            &Design::TABLE4,
            "Table 4",
            &SimOptions::default(),
        )
        .unwrap();
        // every vertex of the first simplex is too wide for the tunnel: stuck at the start
        assert!(!run.result.feasible());
        assert_eq!(run.cost, 100.0);
    }
}
