//! The active-set polish: Nelder-Mead on the few directions the binding constraints leave
//! free, Newton on the rest.
//!
//! Nelder-Mead finds the corner of the feasible set where the optimum lives, but on a corner
//! where two or three constraints meet (wheel slip and the track end, say) the reduced cost is
//! the maximum of smooth functions, and a simplex crawls along such a ridge slowly and stops
//! short of its end. The polish turns the corner into a smooth problem (a generalised reduced
//! gradient scheme, with Nelder-Mead as the search):
//!
//! 1. From the Nelder-Mead result take the active set: the constraints whose normalised margin
//!    is within [`ACTIVE_TOLERANCE`](super::ACTIVE_TOLERANCE) of zero (wheel slip, track end,
//!    height, ...) and the variables on a bound. Variables on a bound stay there.
//! 2. Pick one *basic* variable per active constraint by Gaussian elimination with complete
//!    pivoting on the finite-difference Jacobian of the normalised margins in unit coordinates;
//!    the remaining free variables are *superbasic*.
//! 3. Minimise the finish time over the superbasic variables with the same bounded Nelder-Mead
//!    ([`minimize_unit_box`]), where every cost evaluation first solves the active constraints
//!    as equations for the basic variables (Newton with a finite-difference Jacobian, warm
//!    started). On this manifold the cost is smooth, so the simplex converges to the end of
//!    the ridge. Inactive constraints stay in the continuous penalty, so they cannot be crossed
//!    unnoticed.
//! 4. Step back inside ([`step_inside`]: tunnel geometry retracted, then
//!    the pressure lowered to the largest admissible one at or below its own) so every margin
//!    is non-negative, and keep the polished design only if it is feasible and faster.

use std::cell::{Cell, RefCell};

use crate::model::{Constraint, Design, Params, Var};
use crate::sim::Evaluation;

use super::model::Model;
use super::nelder_mead::{minimize_unit_box, NmOptions};
use super::objective::{base_time, margin_scale, Space};
use super::{active_constraints, step_inside, Active, RefineOptions};

/// Newton iterations per solve.
const NEWTON_ITERS: usize = 12;
/// Finite-difference step in unit coordinates.
const FD_STEP: f64 = 1e-7;
/// The equations are solved when every normalised residual is below this.
const RESIDUAL_TOL: f64 = 1e-13;
/// Cost tolerance of the polish's Nelder-Mead (s): far below the reported six decimals.
const POLISH_SD_TOLERANCE: f64 = 1e-12;
/// Smallest usable pivot of the normalised Jacobian.
const MIN_PIVOT: f64 = 1e-6;

/// What the polish did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Polished {
    /// The polished design, evaluated (feasible).
    pub eval: Evaluation,
    /// What limits its pressure after stepping inside.
    pub limit: super::PressureLimit,
    /// Kernel evaluations used.
    pub kernel_evals: u64,
}

/// The constraints the polish can hold as equations.
const EQUATIONS: [Constraint; 6] = [
    Constraint::Height,
    Constraint::Width,
    Constraint::Length,
    Constraint::WheelSlip,
    Constraint::Finish,
    Constraint::TrackEnd,
];

fn normalised(p: &Params, e: &Evaluation, c: Constraint) -> f64 {
    e.margins.get(c) / margin_scale(p, c, e.derived.traction_limit_n)
}

/// Solves `a x = b` in place by Gaussian elimination with partial pivoting; false when singular.
fn solve(a: &mut [Vec<f64>], b: &mut [f64]) -> bool {
    let n = b.len();
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .expect("n > 0");
        if !(a[piv][col].abs() > 1e-300) {
            return false;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let pivot = a[col].clone();
        for row in col + 1..n {
            let f = a[row][col] / pivot[col];
            for (x, pv) in a[row][col..].iter_mut().zip(&pivot[col..]) {
                *x -= f * pv;
            }
            b[row] -= f * b[col];
        }
    }
    for col in (0..n).rev() {
        let s: f64 = b[col]
            - a[col][col + 1..]
                .iter()
                .zip(&b[col + 1..])
                .map(|(x, y)| x * y)
                .sum::<f64>();
        b[col] = s / a[col][col];
    }
    b.iter().all(|v| v.is_finite())
}

/// The manifold problem: fixed, basic and superbasic variables in unit coordinates.
struct Manifold<'a, M: Model + ?Sized> {
    model: &'a M,
    p: &'a Params,
    opts: &'a RefineOptions,
    space: Space,
    /// The full unit point (fixed variables keep their values).
    base: [f64; 6],
    equations: Vec<Constraint>,
    basic: Vec<usize>,
    superbasic: Vec<usize>,
    /// Warm start for the basic variables.
    warm: RefCell<Vec<f64>>,
    evals: Cell<u64>,
}

impl<M: Model + ?Sized> Manifold<'_, M> {
    fn eval(&self, u: &[f64; 6]) -> Evaluation {
        self.evals
            .set(self.evals.get() + u64::from(self.model.runs_per_eval()));
        self.model.evaluate(&self.space.design(u), &self.opts.sim)
    }

    fn residuals(&self, e: &Evaluation) -> Vec<f64> {
        self.equations
            .iter()
            .map(|&c| normalised(self.p, e, c))
            .collect()
    }

    /// Solves the equations for the basic variables from the warm start, with the superbasic
    /// ones at `us`. Returns the full point, its evaluation and how far the basic variables
    /// had to be clamped into their bounds.
    fn solve(&self, us: &[f64]) -> ([f64; 6], Evaluation, f64) {
        let mut u = self.base;
        for (k, &i) in self.superbasic.iter().enumerate() {
            u[i] = us[k];
        }
        let mut ub = self.warm.borrow().clone();
        let mut out = 0.0;
        let set = |u: &mut [f64; 6], ub: &[f64]| {
            let mut out = 0.0;
            for (k, &i) in self.basic.iter().enumerate() {
                let c = ub[k].clamp(0.0, 1.0);
                out += (ub[k] - c).abs();
                u[i] = c;
            }
            out
        };
        out += set(&mut u, &ub);
        let mut e = self.eval(&u);
        for _ in 0..NEWTON_ITERS {
            let g = self.residuals(&e);
            if g.iter().all(|v| v.abs() <= RESIDUAL_TOL) {
                break;
            }
            let n = self.basic.len();
            let mut jac = vec![vec![0.0; n]; n];
            for (k, &i) in self.basic.iter().enumerate() {
                let h = if u[i] + FD_STEP <= 1.0 {
                    FD_STEP
                } else {
                    -FD_STEP
                };
                let mut uh = u;
                uh[i] += h;
                let gh = self.residuals(&self.eval(&uh));
                for r in 0..n {
                    jac[r][k] = (gh[r] - g[r]) / h;
                }
            }
            let mut step: Vec<f64> = g.iter().map(|v| -v).collect();
            if !solve(&mut jac, &mut step) {
                break;
            }
            for k in 0..n {
                ub[k] = u[self.basic[k]] + step[k];
            }
            out = set(&mut u, &ub);
            e = self.eval(&u);
            if out > 0.0 {
                break;
            }
        }
        if out == 0.0 {
            *self.warm.borrow_mut() = self.basic.iter().map(|&i| u[i]).collect();
        }
        (u, e, out)
    }

    /// The cost on the manifold: finish time plus the penalty of every constraint that is not
    /// held as an equation, and of basic variables pushed past their bounds.
    fn cost(&self, us: &[f64]) -> f64 {
        let (_, e, out) = self.solve(us);
        let w = self.opts.penalty_weight;
        let mut v = 0.0;
        for c in Constraint::ALL {
            if self.equations.contains(&c) {
                continue;
            }
            let x = normalised(self.p, &e, c);
            v += if x.is_nan() { 1.0 } else { (-x).max(0.0) };
        }
        if e.outcome.status != crate::sim::Status::Ok {
            v += 1.0;
        }
        base_time(&e) + w * (v + out)
    }
}

/// Picks one basic variable per equation (complete pivoting on `jac`, rows = equations,
/// columns = free variables); equations without a usable pivot are dropped.
fn pick_basic(jac: &[Vec<f64>], rows: usize, cols: usize) -> Vec<(usize, usize)> {
    let mut a: Vec<Vec<f64>> = jac.to_vec();
    let (mut used_r, mut used_c) = (vec![false; rows], vec![false; cols]);
    let mut pairs = Vec::new();
    loop {
        let mut best: Option<(usize, usize, f64)> = None;
        for (r, row) in a.iter().enumerate() {
            if used_r[r] {
                continue;
            }
            for (c, &v) in row.iter().enumerate() {
                if !used_c[c] && best.is_none_or(|b| v.abs() > b.2) {
                    best = Some((r, c, v.abs()));
                }
            }
        }
        let Some((r, c, v)) = best else { break };
        if v < MIN_PIVOT {
            break;
        }
        used_r[r] = true;
        used_c[c] = true;
        pairs.push((r, c));
        let pivot_row = a[r].clone();
        for (rr, row) in a.iter_mut().enumerate() {
            if used_r[rr] {
                continue;
            }
            let f = row[c] / pivot_row[c];
            for (k, x) in row.iter_mut().enumerate() {
                *x -= f * pivot_row[k];
            }
        }
    }
    pairs
}

/// Polishes a feasible refinement result on its active set (see the module docs). `None` when
/// there is nothing to polish or the polish does not find a faster feasible design. `model`
/// (nominal: [`Nominal`](super::Nominal)) makes every evaluation.
pub fn polish(
    model: &(impl Model + ?Sized),
    start: &Evaluation,
    opts: &RefineOptions,
) -> Option<Polished> {
    let p = model.params();
    let t0 = start.outcome.t_finish_s.filter(|_| start.feasible())?;
    let space = Space::new(p, start.design.material, start.design.placement);
    let base = space.coords(&start.design);
    let active = active_constraints(p, start);
    let on_bound = |var: Var| {
        active
            .iter()
            .any(|a| matches!(a, Active::Lower(v) | Active::Upper(v) if *v == var))
    };
    let free: Vec<usize> = (0..6).filter(|&i| !on_bound(Var::ALL[i])).collect();
    let candidates: Vec<Constraint> = EQUATIONS
        .into_iter()
        .filter(|c| active.contains(&Active::Constraint(*c)))
        .collect();
    if free.is_empty() {
        return None;
    }
    let evals = Cell::new(0u64);
    // Jacobian of the active margins with respect to the free variables.
    let eval = |u: &[f64; 6]| {
        evals.set(evals.get() + u64::from(model.runs_per_eval()));
        model.evaluate(&space.design(u), &opts.sim)
    };
    let g0: Vec<f64> = candidates
        .iter()
        .map(|&c| normalised(p, start, c))
        .collect();
    let mut jac = vec![vec![0.0; free.len()]; candidates.len()];
    for (k, &i) in free.iter().enumerate() {
        let h = if base[i] + FD_STEP <= 1.0 {
            FD_STEP
        } else {
            -FD_STEP
        };
        let mut u = base;
        u[i] += h;
        let e = eval(&u);
        for (r, &c) in candidates.iter().enumerate() {
            jac[r][k] = (normalised(p, &e, c) - g0[r]) / h;
        }
    }
    let pairs = pick_basic(&jac, candidates.len(), free.len());
    let equations: Vec<Constraint> = pairs.iter().map(|&(r, _)| candidates[r]).collect();
    let basic: Vec<usize> = pairs.iter().map(|&(_, c)| free[c]).collect();
    let superbasic: Vec<usize> = free
        .iter()
        .copied()
        .filter(|i| !basic.contains(i))
        .collect();
    let m = Manifold {
        model,
        p,
        opts,
        space,
        base,
        equations,
        warm: RefCell::new(basic.iter().map(|&i| base[i]).collect()),
        basic,
        superbasic,
        evals: Cell::new(0),
    };
    let u_final = if m.superbasic.is_empty() {
        m.solve(&[]).0
    } else {
        let us0: Vec<f64> = m.superbasic.iter().map(|&i| base[i]).collect();
        // Few variables and a smooth cost: converge tightly, whatever the main search's
        // tolerances.
        let nm = NmOptions {
            initial_step: opts.nm.initial_step.min(0.02),
            sd_tolerance: POLISH_SD_TOLERANCE,
            improvement_tolerance: POLISH_SD_TOLERANCE,
            max_restarts: opts.nm.max_restarts.max(4),
            ..opts.nm
        };
        let r = minimize_unit_box(|us: &[f64]| m.cost(us), &us0, &nm).ok()?;
        m.solve(&r.x).0
    };
    let candidate: Design = space.design(&u_final);
    let ch = step_inside(model, &candidate, &opts.sim);
    let kernel_evals = evals.get() + m.evals.get() + u64::from(ch.evals);
    let t1 = ch.eval.outcome.t_finish_s.filter(|_| ch.eval.feasible())?;
    (t1 < t0).then_some(Polished {
        eval: ch.eval,
        limit: ch.limit,
        kernel_evals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complete_pivoting_gives_each_equation_its_strongest_variable() {
        let jac = vec![vec![0.1, 5.0, 0.0], vec![2.0, 4.0, 0.0]];
        let pairs = pick_basic(&jac, 2, 3);
        assert_eq!(pairs, [(0, 1), (1, 0)]);
    }

    #[test]
    fn the_linear_solver_solves_a_small_system() {
        let mut a = vec![vec![0.0, 2.0], vec![3.0, 1.0]];
        let mut b = vec![4.0, 5.0];
        assert!(solve(&mut a, &mut b));
        assert!((b[0] - 1.0).abs() < 1e-15 && (b[1] - 2.0).abs() < 1e-15);
    }
}
