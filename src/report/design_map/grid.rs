//! The evaluated slice: a [`GRID`] x [`GRID`] grid over the window of a pair of variables, the
//! other four, the material and the placement held at the optimum.

use std::ops::Range as Span;

use super::window::windows;
use super::GRID;
use crate::model::{Constraint, Design, Params, Var};
use crate::sim::batch::evaluate_all;
use crate::sim::{evaluate, Evaluation, SimOptions};

/// The evaluated slice.
pub(super) struct Slice {
    /// The horizontal and vertical variables.
    pub(super) x: Var,
    pub(super) y: Var,
    /// The grid's values of `x` and `y`.
    pub(super) xs: Vec<f64>,
    pub(super) ys: Vec<f64>,
    /// Row-major (`j * GRID + i` is `xs[i], ys[j]`).
    pub(super) evals: Vec<Evaluation>,
    /// The optimum.
    pub(super) best: Evaluation,
}

impl Slice {
    /// Whether a grid point within `cells` of the optimum (on both axes) is feasible.
    pub(super) fn feasible_near_best(&self, cells: usize) -> bool {
        let nearest = |grid: &[f64], v: f64| {
            let step = (grid[GRID - 1] - grid[0]) / (GRID - 1) as f64;
            (((v - grid[0]) / step).round().max(0.0) as usize).min(GRID - 1)
        };
        let i = nearest(&self.xs, self.best.design.get(self.x));
        let j = nearest(&self.ys, self.best.design.get(self.y));
        let span = |k: usize| k.saturating_sub(cells)..=(k + cells).min(GRID - 1);
        span(j).any(|jj| span(i).any(|ii| self.evals[jj * GRID + ii].feasible()))
    }

    /// Evaluates the slice of `best` over the pair `(x, y)` on its window.
    pub(super) fn new(params: &Params, sim: &SimOptions, best: &Design, x: Var, y: Var) -> Self {
        let (wx, wy) = windows(params, sim, best, x, y);
        let lin = |w: &Span<f64>| -> Vec<f64> {
            (0..GRID)
                .map(|i| w.start + (w.end - w.start) * i as f64 / (GRID - 1) as f64)
                .collect()
        };
        let (xs, ys) = (lin(&wx), lin(&wy));
        let designs: Vec<Design> = (0..GRID * GRID)
            .map(|k| {
                let mut d = *best;
                d.set(x, xs[k % GRID]);
                d.set(y, ys[k / GRID]);
                d
            })
            .collect();
        let evals = evaluate_all(params, &designs, sim);
        Slice {
            x,
            y,
            xs,
            ys,
            evals,
            best: evaluate(params, best, sim),
        }
    }

    /// One value of every grid point, row-major.
    pub(super) fn field(&self, f: impl Fn(&Evaluation) -> f64) -> Vec<f64> {
        self.evals.iter().map(f).collect()
    }

    /// The margin's spread over the window (for a scale-free "is it zero" test).
    pub(super) fn spread(&self, c: Constraint) -> f64 {
        let v = self.field(|e| e.margins.get(c));
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        hi - lo
    }

    /// Constraints whose margin changes sign in the window (the curves drawn), `bounds` aside.
    pub(super) fn crossing(&self) -> Vec<Constraint> {
        Constraint::ALL
            .into_iter()
            .filter(|&c| c != Constraint::Bounds)
            .filter(|&c| {
                let v = self.field(|e| e.margins.get(c));
                v.iter().any(|&m| m >= 0.0) && v.iter().any(|&m| m < 0.0)
            })
            .collect()
    }

    /// Constraints that bind at the optimum in this slice.
    pub(super) fn binding(&self) -> Vec<Constraint> {
        self.crossing()
            .into_iter()
            .filter(|&c| self.best.margins.get(c).abs() <= 1e-3 * self.spread(c))
            .collect()
    }
}
