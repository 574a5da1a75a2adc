//! Which variables the finish time reacts to most at the optimum: `|dt/du|`, u the variable
//! scaled to its Table 2 range, by central differences (one-sided at a bound).

use crate::model::{Design, Params, Var};
use crate::sim::{evaluate, SimOptions};

/// The variables ranked by `|dt_finish/du|` at the optimum (strongest first).
pub fn ranked_variables(params: &Params, sim: &SimOptions, best: &Design) -> Vec<(Var, f64)> {
    let t0 = evaluate(params, best, sim)
        .outcome
        .t_finish_s
        .unwrap_or(f64::NAN);
    let mut out: Vec<(Var, f64)> = Var::ALL
        .into_iter()
        .map(|v| {
            let r = params.bounds.get(v);
            let h = 1e-3 * (r.hi - r.lo);
            let at = |x: f64| {
                let mut d = *best;
                d.set(v, x);
                evaluate(params, &d, sim).outcome.t_finish_s
            };
            let x = best.get(v);
            let (lo, hi) = ((x - h).max(r.lo), (x + h).min(r.hi));
            let slope = match (at(lo), at(hi)) {
                (Some(a), Some(b)) if hi > lo => (b - a) / ((hi - lo) / (r.hi - r.lo)),
                (Some(a), None) if x > lo => (t0 - a) / ((x - lo) / (r.hi - r.lo)),
                (None, Some(b)) if hi > x => (b - t0) / ((hi - x) / (r.hi - r.lo)),
                _ => 0.0,
            };
            (v, slope.abs())
        })
        .collect();
    out.sort_by(|a, b| b.1.total_cmp(&a.1));
    out
}
