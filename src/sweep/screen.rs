//! Exact screening: designs whose infeasibility is known before their run are not integrated
//! when their rows would not be written anyway (`keep = "feasible"` and `keep = "top"`; with
//! `infeasible_k`, a screened design that may be among the least infeasible rows is integrated
//! after all, by the bound of [`least_violation`]).
//!
//! A design point is screened out when, on every placement the sweep covers, a check that
//! needs no integration fails:
//! - the geometry and the ranges: `height`, `width`, `length`, `gear`, `bounds` (closed form);
//! - no start: the net force at rest, A_p G P0_gauge - C_r m g, is not positive, so the run
//!   never finishes;
//! - wheel slip at the start line: the run's traction maximum is at least the traction there
//!   (the kernel starts its maximum from that very number), so a design that slips at the
//!   start slips in its run.
//!
//! The last two do not depend on the placement. Every screened design is infeasible, so the
//! kept rows are exactly those of an unscreened run. What a screened design's counts can say
//! is what is known without its run: the geometry and range checks exactly, `wheel_slip` when
//! it slips at the start line (or, without a start, from its static drive, exactly as the
//! kernel reports it), and nothing of `finish` or `track_end`, which are counted among the
//! integrated designs only ([`super::Group::screened`]), and among the designs that pass these
//! checks and are then decided by their stopping point (`super::reach`).

use crate::model::{violation_of, Derived, Design, Margins, Material, Params, Placement};
#[cfg(test)]
use crate::model::{Constraint, Var, Violations};
use crate::sim::start_line;

/// The constraints a screened design's counts report.
#[cfg(test)]
const KNOWN: [Constraint; 6] = [
    Constraint::Height,
    Constraint::Width,
    Constraint::Length,
    Constraint::Gear,
    Constraint::Bounds,
    Constraint::WheelSlip,
];

/// Most placements a sweep covers.
pub const MAX_PLACEMENTS: usize = Placement::ALL.len();

/// What is known, without a run, of a design point's rows, one per placement of `placements`
/// (same order): `Some` when the point is screened out, with the violations known for each
/// placement; `None` when it must be integrated (some placement passes every check). The
/// readable reference that the sweep's block screen (`super::screen_block`) is tested against.
#[cfg(test)]
pub fn screen(
    p: &Params,
    x: [f64; 6],
    material: Material,
    placements: &[Placement],
    dt: f64,
) -> Option<[Violations; MAX_PLACEMENTS]> {
    let mut known = [Violations::NONE; MAX_PLACEMENTS];
    // The same comparisons as `Margins::violations` makes of `Margins::new`'s margins (a
    // unit test checks they agree with full runs), without the divisions of the bounds margin:
    // its sign is that of the worst variable's distance to its range.
    let out_of_bounds = Var::ALL.into_iter().zip(x).any(|(var, xv)| {
        let r = p.bounds.get(var);
        xv < r.lo || xv > r.hi
    });
    let mut geometry_passes = false;
    let mut start: Option<(bool, f64)> = None;
    let mut first: Option<Derived> = None;
    for (k, &placement) in placements.iter().enumerate() {
        let d = Design::from_array(x, material, placement);
        let derived = match &first {
            None => *first.insert(Derived::new(p, &d)),
            Some(f) => f.placed(p, &d),
        };
        // The start line does not depend on the placement: mass, areas and volume are the same.
        let (_, traction) = *start.get_or_insert_with(|| start_line(p, &d, &derived, dt));
        let v = &mut known[k];
        let checks = [
            (
                Constraint::Height,
                p.tunnel_height_m - derived.height_m >= 0.0,
            ),
            (Constraint::Width, p.tunnel_width_m - derived.width_m >= 0.0),
            (
                Constraint::Length,
                p.setup_track_m - derived.length_m >= 0.0,
            ),
            (Constraint::Gear, p.wheel_radius_m - d.gear_radius_m > 0.0),
            (Constraint::Bounds, !out_of_bounds),
        ];
        let mut fits = true;
        for (c, ok) in checks {
            if !ok {
                v.insert(c);
                fits = false;
            }
        }
        geometry_passes |= fits;
        if !(derived.traction_limit_n - traction >= 0.0) {
            v.insert(Constraint::WheelSlip);
        }
    }
    let (starts, _) = start.unwrap_or((true, 0.0));
    let slips = known[0].contains(Constraint::WheelSlip);
    let integrate = geometry_passes && starts && !slips;
    (!integrate).then_some(known)
}

/// A lower bound, without a run, on the ranking key of each of a screened design point's rows
/// among the least infeasible ones (`keep = "top"` with `infeasible_k`: the normalised
/// violation [`violation_of`] of its margins), one per placement of `placements`.
///
/// The key is a sum of non-negative terms, one per constraint. The bound takes the terms that
/// need no run exactly as the run's evaluation computes them (the same margins of the same
/// derived quantities), the wheel slip term from the traction at the start line (the run's
/// traction maximum starts from that very number, so its margin is no larger), and nothing for
/// `finish`, `track_end` and a run that does not end normally. Floating-point addition is
/// monotone, so the bound is at most the key, bit for bit (a unit test checks it against full
/// runs).
pub fn least_violation(
    p: &Params,
    x: [f64; 6],
    material: Material,
    placements: &[Placement],
    dt: f64,
) -> [f64; MAX_PLACEMENTS] {
    let mut bound = [0.0; MAX_PLACEMENTS];
    let mut first: Option<Derived> = None;
    let mut traction = 0.0;
    for (k, &placement) in placements.iter().enumerate() {
        let d = Design::from_array(x, material, placement);
        let derived = match &first {
            None => {
                let f = *first.insert(Derived::new(p, &d));
                traction = start_line(p, &d, &f, dt).1;
                f
            }
            Some(f) => f.placed(p, &d),
        };
        let mut m = Margins::new(p, &d, &derived, traction, f64::NAN);
        m.finish_m = f64::INFINITY;
        m.track_end_m = f64::INFINITY;
        let limit = p.traction_limit_n(derived.mass_kg);
        bound[k] = violation_of(p, &m, limit, true).max(f64::MIN_POSITIVE);
    }
    bound
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Bounds, Material};
    use crate::sample::Lhs;
    use crate::sim::{evaluate, SimOptions, Status};

    #[test]
    fn the_least_violation_of_a_screened_design_is_at_most_its_runs() {
        let p = Params::default();
        let opts = SimOptions::default();
        let lhs = Lhs::new(4000, 12, &Bounds::default());
        let mut tight = 0;
        for j in 0..4000 {
            let m = Material::ALL[j as usize % 7];
            let mut x = lhs.point(j);
            if j % 5 == 0 {
                x[j as usize % 6] *= if j % 2 == 0 { 1.3 } else { 0.7 };
            }
            let bound = least_violation(&p, x, m, &Placement::ALL, opts.dt_s);
            for (k, &pl) in Placement::ALL.iter().enumerate() {
                let e = evaluate(&p, &Design::from_array(x, m, pl), &opts);
                let limit = p.traction_limit_n(e.derived.mass_kg);
                let key = violation_of(&p, &e.margins, limit, e.outcome.status == Status::Ok)
                    .max(f64::MIN_POSITIVE);
                assert!(bound[k] <= key, "{x:?} {pl:?}: {} > {key}", bound[k]);
                tight += usize::from(bound[k] == key);
            }
        }
        // For some rows (no finish or track-end violation, no slip after the start) the bound
        // is the key itself: 508 of these 8000.
        assert!(tight > 100, "{tight}");
    }

    #[test]
    fn screened_designs_are_infeasible_and_their_known_violations_are_the_runs() {
        let p = Params::default();
        let opts = SimOptions::default();
        let lhs = Lhs::new(4000, 11, &Bounds::default());
        let (mut screened, mut integrated) = (0, 0);
        for j in 0..4000 {
            let m = Material::ALL[j as usize % 7];
            let mut x = lhs.point(j);
            if j % 5 == 0 {
                // Some beyond the Table 2 box, for the bounds check.
                x[j as usize % 6] *= if j % 2 == 0 { 1.3 } else { 0.7 };
            }
            match screen(&p, x, m, &Placement::ALL, opts.dt_s) {
                Some(known) => {
                    screened += 1;
                    for (k, &pl) in Placement::ALL.iter().enumerate() {
                        let e = evaluate(&p, &Design::from_array(x, m, pl), &opts);
                        assert!(!e.feasible(), "a screened design is infeasible: {x:?}");
                        // What the screen reports is exactly the run's, where it reports.
                        for c in KNOWN {
                            if known[k].contains(c) {
                                assert!(e.violations.contains(c), "{c} of {x:?}");
                            } else if c != Constraint::WheelSlip {
                                assert!(!e.violations.contains(c), "{c} of {x:?}");
                            }
                        }
                    }
                }
                None => integrated += 1,
            }
        }
        // The default box: most designs are screened, and some are not.
        assert!(
            screened > 2000 && integrated > 20,
            "{screened} / {integrated}"
        );
    }
}
