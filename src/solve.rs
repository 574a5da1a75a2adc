//! The one-dimensional solvers of the optimisers: the largest admissible value on a bracket
//! (Brent's method), the edge of a band by bisection, and a golden-section minimum.
//!
//! - [`largest_admissible`]: given a margin `g` (non-negative = admissible) with
//!   `g(a) >= 0 > g(b)` on a bracket, Brent's method (Brent 1973, *Algorithms for Minimization
//!   without Derivatives*, ch. 4: inverse quadratic interpolation and secant steps, safeguarded
//!   by bisection) shrinks the bracket around the sign change. Unlike a plain root finder it
//!   returns the end of the final bracket on the admissible side, so the answer always
//!   satisfies `g >= 0` and lies within `xtol + 4 eps |x|` of the boundary. When `g` decreases
//!   in `x` (the track-end and wheel-slip margins as the pressure rises), that end is the
//!   largest admissible value: the pressure root finds of refine, robust design and the parts
//!   search.
//! - [`last_holding`]: bisection between a point where a predicate holds and one where it
//!   fails, for edges that have no margin to interpolate (the pressure window of a built
//!   train).
//! - [`golden`]: golden-section minimisation on an interval (the tank length of a built train).

/// The admissible end of the final bracket.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admissible<T> {
    /// The largest admissible point found (`margin >= 0`).
    pub x: f64,
    /// Its margin.
    pub margin: f64,
    /// What the margin function returned with it (e.g. the evaluation).
    pub payload: T,
    /// Width of the final bracket.
    pub bracket: f64,
    /// Calls of the margin function.
    pub evals: u32,
}

/// Brent's method on `[a, b]` where `a = (x_a, g(x_a) >= 0, payload)` and
/// `b = (x_b, g(x_b) < 0, payload)`; `g` returns the margin and a payload. Stops when the
/// bracket is narrower than `2 (xtol + 2 eps |x|)` or after `max_evals` calls, and returns the
/// bracket's admissible end.
pub fn largest_admissible<T: Clone>(
    a: (f64, f64, T),
    b: (f64, f64, T),
    xtol: f64,
    max_evals: u32,
    mut g: impl FnMut(f64) -> (f64, T),
) -> Admissible<T> {
    let ok = |v: f64| v >= 0.0;
    // Brent's notation: b is the latest iterate, c the point across the sign change, a the
    // previous iterate.
    let (mut xa, mut fa, mut ta) = a;
    let (mut xb, mut fb, mut tb) = b;
    let (mut xc, mut fc, mut tc) = (xa, fa, ta.clone());
    let mut d = xb - xa;
    let mut e = d;
    let mut evals = 0u32;
    loop {
        if ok(fb) == ok(fc) {
            (xc, fc, tc) = (xa, fa, ta.clone());
            d = xb - xa;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (xa, fa, ta) = (xb, fb, tb.clone());
            (xb, fb, tb) = (xc, fc, tc.clone());
            (xc, fc, tc) = (xa, fa, ta.clone());
        }
        let tol1 = 2.0 * f64::EPSILON * xb.abs() + 0.5 * xtol;
        let xm = 0.5 * (xc - xb);
        if xm.abs() <= tol1 || fb == 0.0 || evals >= max_evals {
            let bracket = (xc - xb).abs();
            return if ok(fb) {
                Admissible {
                    x: xb,
                    margin: fb,
                    payload: tb,
                    bracket,
                    evals,
                }
            } else {
                Admissible {
                    x: xc,
                    margin: fc,
                    payload: tc,
                    bracket,
                    evals,
                }
            };
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if xa == xc {
                // Secant.
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                // Inverse quadratic interpolation.
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (xb - xa) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * xm * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        (xa, fa, ta) = (xb, fb, tb.clone());
        xb += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        let (v, t) = g(xb);
        evals += 1;
        // A NaN margin counts as inadmissible.
        fb = if v.is_nan() { -f64::MAX } else { v };
        tb = t;
    }
}

/// Bisection between `ok`, where `pred` holds (its evaluation `e_ok`), and `bad`, where it
/// fails, on either side: moves them together until they are `tol` apart and returns the last
/// point that holds and its evaluation (the largest `x` that holds when `ok < bad`).
pub fn last_holding<E>(
    mut ok: f64,
    mut e_ok: E,
    mut bad: f64,
    tol: f64,
    mut pred: impl FnMut(f64) -> (bool, E),
) -> (f64, E) {
    for _ in 0..200 {
        if (ok - bad).abs() <= tol {
            break;
        }
        let mid = 0.5 * (ok + bad);
        let (holds, e) = pred(mid);
        if holds {
            ok = mid;
            e_ok = e;
        } else {
            bad = mid;
        }
    }
    (ok, e_ok)
}

/// Golden-section minimisation of `f` on `[a, b]` to `tol` (the caller records the best point).
pub fn golden(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, tol: f64) {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (a, b);
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let mut fc = f(c);
    let mut fd = f(d);
    while b - a > tol {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_answer_is_on_the_admissible_side_even_for_a_step() {
        // g jumps from +1 to -1 at x = 0.3: no root, but a sign change.
        let g = |x: f64| (if x <= 0.3 { 1.0 } else { -1.0 }, ());
        let r = largest_admissible((0.0, 1.0, ()), (1.0, -1.0, ()), 1e-10, 200, g);
        assert!(r.x <= 0.3 && r.x > 0.3 - 1e-9, "{r:?}");
    }

    #[test]
    fn a_smooth_boundary_takes_few_evaluations() {
        let g = |x: f64| ((-x).exp() - 0.5, ());
        let r = largest_admissible(
            (0.0, 0.5, ()),
            (5.0, (-5f64).exp() - 0.5, ()),
            1e-12,
            100,
            g,
        );
        assert!(r.margin >= 0.0 && (r.x - 2f64.ln()).abs() < 1e-11);
        assert!(r.evals < 15, "{}", r.evals);
    }

    #[test]
    fn bisection_finds_the_last_point_that_passes_from_either_side() {
        let (x, _) = last_holding(0.0, (), 10.0, 1e-9, |x| (x <= 3.5, ()));
        assert!((x - 3.5).abs() < 1e-8 && x <= 3.5);
        let (x, _) = last_holding(10.0, (), 0.0, 1e-9, |x| (x >= 3.5, ()));
        assert!((x - 3.5).abs() < 1e-8 && x >= 3.5);
    }

    #[test]
    fn golden_section_finds_the_minimum_of_a_parabola() {
        let mut best = (f64::INFINITY, 0.0);
        golden(
            |x| {
                let f = (x - 0.27).powi(2);
                if f < best.0 {
                    best = (f, x);
                }
                f
            },
            0.2,
            0.3,
            1e-7,
        );
        assert!((best.1 - 0.27).abs() < 1e-6);
    }
    /// The module by example.
    #[test]
    fn example_module() {
        use crate::solve::largest_admissible;
        // Largest x in [0, 2] with 2 - x^2 >= 0: sqrt(2).
        let g = |x: f64| (2.0 - x * x, ());
        let r = largest_admissible((0.0, 2.0, ()), (2.0, -2.0, ()), 1e-12, 100, g);
        assert!(r.margin >= 0.0);
        assert!((r.x - 2f64.sqrt()).abs() < 1e-11);
    }
}
