//! The window of a slice: found on a coarse grid over the whole Table 2 range of the pair, the
//! box around the feasible points and the optimum, three times as wide (at least
//! [`MIN_WINDOW`] of each range), moved inside Table 2.

use std::ops::Range as Span;

use super::MIN_WINDOW;
use crate::model::{Design, Params, Var};
use crate::sim::batch::evaluate_all;
use crate::sim::SimOptions;

/// Points per axis of the coarse grid that finds the feasible region.
const COARSE: usize = 81;

/// A window of width `w` (at least [`MIN_WINDOW`] of the range, at most all of it) centred on
/// `c` where possible, moved inside the range of `var`.
fn window(params: &Params, var: Var, c: f64, w: f64) -> Span<f64> {
    let r = params.bounds.get(var);
    let w = w.clamp(MIN_WINDOW * (r.hi - r.lo), r.hi - r.lo);
    let lo = (c - w / 2.0).min(r.hi - w).max(r.lo);
    // 4 % of room on each side, so an optimum on a bound of the range (often: it is where
    // the limits bind) is drawn whole, not cut by the frame. Beyond the range the designs
    // break `bounds` and are not shaded feasible.
    let pad = 0.04 * w;
    lo - pad..lo + w + pad
}

/// The windows of the pair `(x, y)`: three times the box of the feasible points (found on a
/// coarse grid over the whole range) and the optimum.
pub(super) fn windows(
    params: &Params,
    sim: &SimOptions,
    best: &Design,
    x: Var,
    y: Var,
) -> (Span<f64>, Span<f64>) {
    let (rx, ry) = (params.bounds.get(x), params.bounds.get(y));
    let at =
        |r: crate::model::Range, i: usize| r.lo + (r.hi - r.lo) * i as f64 / (COARSE - 1) as f64;
    let designs: Vec<Design> = (0..COARSE * COARSE)
        .map(|k| {
            let mut d = *best;
            d.set(x, at(rx, k % COARSE));
            d.set(y, at(ry, k / COARSE));
            d
        })
        .collect();
    let feasible = evaluate_all(params, &designs, sim)
        .into_iter()
        .filter(|e| e.feasible())
        .map(|e| (e.design.get(x), e.design.get(y)));
    let (mut x0, mut x1, mut y0, mut y1) = (best.get(x), best.get(x), best.get(y), best.get(y));
    for (px, py) in feasible {
        x0 = x0.min(px);
        x1 = x1.max(px);
        y0 = y0.min(py);
        y1 = y1.max(py);
    }
    (
        window(params, x, (x0 + x1) / 2.0, 3.0 * (x1 - x0)),
        window(params, y, (y0 + y1) / 2.0, 3.0 * (y1 - y0)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_lies_inside_table_2_with_a_margin_of_4_percent_each_side() {
        let p = Params::default();
        // The window without its margins: width / 1.08, 4 % of it on each side.
        let inner = |w: std::ops::Range<f64>| {
            let pad = (w.end - w.start) / 1.08 * 0.04;
            (w.start + pad, w.end - pad)
        };
        let (lo, hi) = inner(window(&p, Var::Stroke, 0.5, 0.2));
        assert!(
            (hi - 0.5).abs() < 1e-12 && (lo - 0.3).abs() < 1e-12,
            "{lo} {hi}"
        );
        let (lo, _) = inner(window(&p, Var::Stroke, 0.3, 0.2));
        assert!((lo - 0.2).abs() < 1e-12, "{lo}");
        let (lo, hi) = inner(window(&p, Var::Stroke, 0.3, 0.0)); // at least a tenth of the range
        assert!((hi - lo - 0.04).abs() < 1e-12, "{lo} {hi}");
        let (lo, hi) = inner(window(&p, Var::Stroke, 0.3, 9.0)); // at most all of it
        assert!(
            (lo - 0.1).abs() < 1e-12 && (hi - 0.5).abs() < 1e-12,
            "{lo} {hi}"
        );
    }
}
