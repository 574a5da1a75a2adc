//! The sentence under each map: what binds at the optimum in the slice, which variable sits on
//! a bound, and what a step down the finish-time slope would break.

use std::fmt::Write as _;

use super::grid::Slice;
use crate::model::{Constraint, Params, Var};
use crate::sim::{evaluate, Evaluation, SimOptions};

/// `a`, `a and b`, `a, b and c`.
fn list(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [a] => a.to_string(),
        [a, b] => format!("{a} and {b}"),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// The sentence of one slice: what binds at the optimum, which variable sits on a bound,
/// and where a step down the finish-time slope leads.
pub(super) fn sentence(params: &Params, sim: &SimOptions, s: &Slice) -> String {
    let mut out = format!("**{} against {}**: ", s.x.name(), s.y.name());
    binding(&mut out, s);
    at_bounds(&mut out, params, s);
    if !s.feasible_near_best(3) {
        out.push_str(
            " (no green around it: in this slice the feasible set near the optimum is \
             thinner than the grid's spacing)",
        );
    }
    downhill(&mut out, params, sim, s);
    out
}

/// The constraint curves the optimum sits on.
fn binding(out: &mut String, s: &Slice) {
    let names = |cs: &[Constraint]| cs.iter().map(|c| c.name()).collect::<Vec<_>>();
    let binding = s.binding();
    if binding.is_empty() {
        out.push_str("no constraint curve runs through the optimum in this slice");
    } else {
        let _ = write!(
            out,
            "the optimum sits on the {} curve{}",
            list(&names(&binding)),
            if binding.len() > 1 { "s" } else { "" }
        );
    }
}

/// Which of the two variables sits on a bound of its range, if any.
fn at_bounds(out: &mut String, params: &Params, s: &Slice) {
    let mut at_bound = Vec::new();
    for v in [s.x, s.y] {
        let r = params.bounds.get(v);
        let x = s.best.design.get(v);
        let tol = 1e-6 * (r.hi - r.lo);
        if x <= r.lo + tol {
            at_bound.push(format!("{} at its lower bound", v.name()));
        } else if x >= r.hi - tol {
            at_bound.push(format!("{} at its upper bound", v.name()));
        }
    }
    if !at_bound.is_empty() {
        let refs: Vec<&str> = at_bound.iter().map(String::as_str).collect();
        let _ = write!(out, ", with {}", list(&refs));
    }
}

/// A step down the finish-time slope in this plane: which constraints would it break?
fn downhill(out: &mut String, params: &Params, sim: &SimOptions, s: &Slice) {
    let h = 0.02;
    let step = |v: Var, sign: f64| {
        let r = params.bounds.get(v);
        let mut d = s.best.design;
        d.set(v, s.best.design.get(v) + sign * h * (r.hi - r.lo));
        evaluate(params, &d, sim)
    };
    let t = |e: &Evaluation| e.outcome.t_finish_s.unwrap_or(f64::INFINITY);
    let t0 = t(&s.best);
    let mut dirs = Vec::new();
    let mut d = s.best.design;
    for v in [s.x, s.y] {
        let (up, down) = (t(&step(v, 1.0)), t(&step(v, -1.0)));
        let r = params.bounds.get(v);
        if up < t0 && up <= down {
            dirs.push(format!("larger {}", v.name()));
            d.set(v, s.best.design.get(v) + h * (r.hi - r.lo));
        } else if down < t0 {
            dirs.push(format!("smaller {}", v.name()));
            d.set(v, s.best.design.get(v) - h * (r.hi - r.lo));
        }
    }
    if dirs.is_empty() {
        out.push_str("; the finish time rises in every direction of this plane.");
    } else {
        let e = evaluate(params, &d, sim);
        let broken: Vec<&str> = e.violations.iter().map(|c| c.name()).collect();
        let refs: Vec<&str> = dirs.iter().map(String::as_str).collect();
        let _ = write!(out, "; the finish time falls toward {}", list(&refs));
        if broken.is_empty() {
            out.push('.');
        } else {
            let _ = write!(out, ", where {} would be broken.", list(&broken));
        }
    }
}
