//! Where a design stops, without a time step: the screen's last check, for the designs that
//! pass the closed-form ones.
//!
//! During thrust `(m + m_w) v dv/dx = F(x) - k v^2 - c`, so `u = v^2` obeys the linear
//! equation `du/dx = 2 q / (b + x) - 2 s - 2 kk u` (in the kernel's own terms, `Train`). From
//! rest,
//!
//! ```text
//! u(L_a) = 2 q  int_0^L_a exp(-2 kk (L_a - x)) / (b + x) dx  -  2 s (1 - exp(-2 kk L_a)) / (2 kk)
//! ```
//!
//! The integral, with `x = b (exp(t W) - 1)`, `W = ln(1 + L_a / b)`, is `W` times the integral
//! over `t` in 0..1 of `exp(-2 kk (L_a - x(t)))`, a smooth function (nearly constant where the
//! drag over the stroke is small) that 10 Gauss-Legendre nodes integrate far below the
//! kernel's own error. The drive falls with x, so `u` rises to one peak and
//! then falls: the train stalls exactly when `u(L_a) <= 0`. After the stroke the coast has its
//! closed form, so the train stops at `L_a + ln(1 + kc u / cc) / (2 kc)`.
//!
//! The kernel's stopping point differs from this by its RK4 error. A design whose stopping
//! point lies short of the finish line, or beyond the track's end, by more than [`margin`]
//! is infeasible for certain: its row is not integrated when it would not be written, and its
//! violations are those the kernel would report (the start line's traction standing for the
//! run's largest, as for every screened design). The tests below hold the margin to at least
//! ten times the largest difference from the kernel over the box and its short-thrust corner
//! (it is about 1e7 times it), at steps from 1e-5 to 0.1 s.

use super::screen::MAX_PLACEMENTS;
use crate::model::{
    violation_of, Derived, Design, Margins, Material, Params, Placement, Violations,
};
use crate::sim::{start_line, Train};

/// Gauss-Legendre nodes on -1..1 (the positive half) and their weights, 10 points.
const NODES: [(f64, f64); 5] = [
    (0.148_874_338_981_631_2, 0.295_524_224_714_752_9),
    (0.433_395_394_129_247_2, 0.269_266_719_309_996_4),
    (0.679_409_568_299_024_4, 0.219_086_362_515_982),
    (0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (0.973_906_528_517_171_7, 0.066_671_344_308_688_1),
];

/// How far from the finish line or the track's end the stopping point must lie to be
/// decided without a run of step `dt` (m): 0.1 mm plus 1e-4 of the distance at the default
/// step or finer, growing as `dt^4` (as the kernel's error does) above it. At the default step
/// that is over a million times the largest difference from the kernel seen over the box.
pub(crate) fn margin(x_stop_m: f64, dt: f64) -> f64 {
    let steps = (dt / crate::sim::DEFAULT_DT_S).max(1.0);
    (1e-4 + 1e-4 * x_stop_m.abs()) * steps.powi(4)
}

/// The square of the speed at the end of thrust, `u(L_a)` (at most 0 when the train stalls
/// before it), and the stopping point when it does not stall (`NaN` when it does).
pub(crate) fn stop(tr: &Train) -> (f64, f64) {
    let (la, b) = (tr.la, tr.b);
    let alpha = 2.0 * tr.kk;
    let w = (la / b).ln_1p();
    let f = |t: f64| (-alpha * (la - b * (t * w).exp_m1())).exp();
    let sum: f64 = NODES
        .iter()
        .map(|&(z, wt)| wt * (f(0.5 * (1.0 - z)) + f(0.5 * (1.0 + z))))
        .sum();
    let drive = 2.0 * tr.q * w * 0.5 * sum;
    let u = drive - 2.0 * tr.s * (-(-alpha * la).exp_m1()) / alpha;
    let x_stop = if u > 0.0 {
        la + (tr.kc * u / tr.cc).ln_1p() / (2.0 * tr.kc)
    } else {
        f64::NAN
    };
    (u, x_stop)
}

/// What is certain of a design point whose stopping point decides its rows.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Certain {
    /// The violations the kernel would report of each placement's row.
    pub known: [Violations; MAX_PLACEMENTS],
    /// A lower bound on each row's ranking key among the least infeasible rows (the key of
    /// `violation_of`): its margins with the stop at the most favourable end of the margin.
    pub bound: [f64; MAX_PLACEMENTS],
}

/// What the kernel would report of the rows of design point `x` of `material` (one per
/// placement, as [`super::screen::least_violation`] takes them), when its stopping point
/// decides them infeasible for certain; `None` when it needs its run.
pub(crate) fn certain(
    p: &Params,
    x: [f64; 6],
    material: Material,
    placements: &[Placement],
    dt: f64,
) -> Option<Certain> {
    let first = Design::from_array(x, material, *placements.first()?);
    let derived = Derived::new(p, &first);
    let tr = Train::new(p, &first, &derived);
    let (u, x_stop) = stop(&tr);
    // The stall or stop position standing for the run's: beyond doubt on one side of a line.
    let x = if u > 0.0 { x_stop } else { tr.la };
    let short = x + margin(x, dt) < p.finish_line_m;
    let long = u > 0.0 && x - margin(x, dt) > p.track_end_m;
    if !(x.is_finite() && tr.kc > 0.0 && tr.cc > 0.0 && (short || long)) {
        return None;
    }
    let favourable = if short {
        x + margin(x, dt)
    } else {
        x - margin(x, dt)
    };
    let (_, traction) = start_line(p, &first, &derived, dt);
    let limit = p.traction_limit_n(derived.mass_kg);
    let mut out = Certain {
        known: [Violations::NONE; MAX_PLACEMENTS],
        bound: [0.0; MAX_PLACEMENTS],
    };
    for (k, &placement) in placements.iter().enumerate() {
        let d = Design { placement, ..first };
        let placed = derived.placed(p, &d);
        out.known[k] = Margins::new(p, &d, &placed, traction, x).violations(true);
        let at_best = Margins::new(p, &d, &placed, traction, favourable);
        out.bound[k] = violation_of(p, &at_best, limit, true).max(f64::MIN_POSITIVE);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Bounds, Constraint, Material, Placement, Range, Var};
    use crate::sample::Lhs;
    use crate::sim::{evaluate, SimOptions, Status};

    /// Designs that start and do not slip at the start line: the ones this check sees.
    fn designs(n: u64, bounds: &Bounds, seed: u64) -> Vec<Design> {
        let (p, dt) = (Params::default(), SimOptions::default().dt_s);
        let lhs = Lhs::new(n, seed, bounds);
        let mut out = Vec::new();
        for j in 0..n {
            let m = Material::ALL[j as usize % Material::ALL.len()];
            let d = Design::from_array(lhs.point(j), m, Placement::Behind);
            let derived = Derived::new(&p, &d);
            let (starts, traction) = start_line(&p, &d, &derived, dt);
            if starts && traction <= derived.traction_limit_n {
                out.push(d);
            }
        }
        out
    }

    /// The box, and its corner of short strokes on large pinions (thrust of a few steps).
    fn boxes() -> [Bounds; 2] {
        let b = Bounds::default();
        let mut short = b;
        let (s, g) = (b.get(Var::Stroke), b.get(Var::GearRadius));
        short.stroke_m = Range {
            lo: s.lo,
            hi: s.lo + 0.05 * (s.hi - s.lo),
        };
        short.gear_radius_m = Range {
            lo: g.hi - 0.2 * (g.hi - g.lo),
            hi: g.hi,
        };
        [b, short]
    }

    #[test]
    fn the_stopping_point_is_the_kernels_within_a_tenth_of_the_margin() {
        let p = Params::default();
        for dt in [1e-5, crate::sim::DEFAULT_DT_S, 0.02, 0.1] {
            let opts = SimOptions::with_dt(dt);
            let mut checked = [0usize; 2];
            let mut worst = [0.0f64; 2];
            for (k, bounds) in boxes().iter().enumerate() {
                let n = if dt < 1e-3 { 4_000 } else { 60_000 };
                for d in designs(n, bounds, 2450 + k as u64) {
                    let derived = Derived::new(&p, &d);
                    let (u, x_stop) = stop(&Train::new(&p, &d, &derived));
                    let e = evaluate(&p, &d, &opts);
                    if e.outcome.status == Status::Stall {
                        assert!(u <= 1e-9 * p.finish_line_m, "{d:?}: u = {u}");
                        continue;
                    }
                    assert_eq!(e.outcome.status, Status::Ok, "{d:?}");
                    let x = e.outcome.x_stop_m;
                    let err = (x - x_stop).abs();
                    assert!(
                        10.0 * err <= margin(x, dt),
                        "dt {dt} {d:?}: {x} against {x_stop}"
                    );
                    worst[k] = worst[k].max(err / margin(x, dt));
                    checked[k] += 1;
                }
            }
            let least = if dt < 1e-3 { 300 } else { 5000 };
            assert!(checked.iter().all(|&c| c >= least), "{checked:?}");
            eprintln!("dt {dt}: designs {checked:?}, worst error / margin {worst:?}");
        }
    }

    #[test]
    fn a_certain_verdict_is_the_kernels() {
        let p = Params::default();
        let opts = SimOptions::default();
        let mut decided = 0;
        for bounds in boxes() {
            for d in designs(20_000, &bounds, 7) {
                let both = Placement::ALL.map(|pl| Design { placement: pl, ..d });
                let Some(c) = certain(&p, d.to_array(), d.material, &Placement::ALL, opts.dt_s)
                else {
                    continue;
                };
                for (k, d) in both.iter().enumerate() {
                    let e = evaluate(&p, d, &opts);
                    assert_eq!(c.known[k], e.violations, "{d:?}");
                    let limit = p.traction_limit_n(e.derived.mass_kg);
                    let key = violation_of(&p, &e.margins, limit, e.outcome.status == Status::Ok);
                    assert!(c.bound[k] <= key.max(f64::MIN_POSITIVE), "{d:?}");
                    assert!(
                        e.violations.contains(Constraint::Finish)
                            || e.violations.contains(Constraint::TrackEnd)
                    );
                }
                decided += 1;
            }
        }
        assert!(decided > 1000, "{decided}");
    }
}
