//! Exact screening: designs whose infeasibility is known before their run are not integrated
//! when their rows would not be written anyway (`keep = "feasible"` and `keep = "top"`).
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
//! integrated designs only ([`super::Group::screened`]).

use crate::model::{Constraint, Derived, Design, Margins, Params, Placement, Violations};
use crate::sim::start_line;

/// The constraints a screened design's counts report.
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
/// placement; `None` when it must be integrated (some placement passes every check).
pub fn screen(
    p: &Params,
    x: [f64; 6],
    material: crate::model::Material,
    placements: &[Placement],
    dt: f64,
) -> Option<[Violations; MAX_PLACEMENTS]> {
    let mut known = [Violations::NONE; MAX_PLACEMENTS];
    let mut geometry_passes = false;
    let mut start: Option<(bool, f64)> = None;
    for (k, &placement) in placements.iter().enumerate() {
        let d = Design::from_array(x, material, placement);
        let derived = Derived::new(p, &d);
        // The start line does not depend on the placement: mass, areas and volume are the same.
        let (starts, traction) = *start.get_or_insert_with(|| start_line(p, &d, &derived, dt));
        let m = Margins::new(p, &d, &derived, traction, f64::NAN);
        let all = m.violations(starts);
        for c in KNOWN {
            if all.contains(c) {
                known[k].insert(c);
            }
        }
        let geometric = [
            Constraint::Height,
            Constraint::Width,
            Constraint::Length,
            Constraint::Gear,
            Constraint::Bounds,
        ];
        geometry_passes |= !geometric.iter().any(|&c| all.contains(c));
    }
    let (starts, _) = start.unwrap_or((true, 0.0));
    let slips = known[0].contains(Constraint::WheelSlip);
    let integrate = geometry_passes && starts && !slips;
    (!integrate).then_some(known)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Bounds, Material};
    use crate::sample::Lhs;
    use crate::sim::{evaluate, SimOptions};

    #[test]
    fn screened_designs_are_infeasible_and_their_known_violations_are_the_runs() {
        let p = Params::default();
        let opts = SimOptions::default();
        let lhs = Lhs::new(4000, 11, &Bounds::default());
        let (mut screened, mut integrated) = (0, 0);
        for j in 0..4000 {
            let m = Material::ALL[j as usize % 7];
            let x = lhs.point(j);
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
            screened > 2000 && integrated > 100,
            "{screened} / {integrated}"
        );
    }
}
