//! What the optimiser minimises: a finish time plus a continuous penalty on the normalised
//! constraint margins, over unit-box coordinates of the design variables.
//!
//! **Normalised violation.** Each margin `m_c` (positive or zero = satisfied) is divided by a
//! scale that makes constraints comparable, and only the violated part counts:
//!
//! ```text
//! V = sum_c max(0, -m_c / s_c)
//! s_height = tunnel height, s_width = tunnel width, s_length = set-up track,
//! s_gear = r_w, s_wheel_slip = mu_s m g / 2 (the design's traction limit),
//! s_finish = s_track_end = track end - finish line (the run-out, 2.5 m),
//! s_bounds = 1 (the bounds margin is already a fraction of the range)
//! ```
//!
//! `V` is zero exactly on the feasible set and grows linearly with the distance from it, so the
//! simplex always sees a slope back to feasibility (unlike the handout's flat 100 s). A run that
//! never starts or stalls adds 1 on top of its finish margin. The same `V` ranks infeasible
//! sweep samples ("least infeasible first").
//!
//! **Cost.** `cost = t + W V`, with `t` the finish time, or for a train that stops short of the
//! finish line its stop time (the two agree as `x_stop` falls to the finish line, so the cost is
//! continuous there). With `W` (default [`DEFAULT_PENALTY_WEIGHT`] s) far above the largest
//! Lagrange multiplier of the normalised constraints (about a second), this L1 penalty is
//! exact: its minimum is the constrained minimum.
//!
//! **Coordinates.** Each design variable maps to `[0, 1]` over its Table 2 range,
//! `u = (x - lo) / (hi - lo)`; Nelder-Mead works in these units.
//!
//! **Geometry.** Height, width, length and gear are closed-form in the variables, so
//! [`retract`] moves a design onto them (largest admissible tank radius for the tunnel, then
//! piston radius when the piston sits underneath; largest stroke for the set-up track; pinion
//! below the wheel) and reports how far it moved, in unit coordinates. The default method
//! evaluates every design at its retracted image, the way bounds are clamped
//! ([`nelder_mead`](super::nelder_mead)): the cost is continuous, the tunnel roof is reached
//! exactly, and no lopsided penalty V slows the simplex down there.

use crate::model::{Bounds, Design, Margins, Material, Params, Placement, Var};
use crate::sim::{Evaluation, Status};

/// Default penalty weight `W`, seconds per unit of normalised violation.
pub const DEFAULT_PENALTY_WEIGHT: f64 = 100.0;

// The scales and the violation live with the constraints (the sweep's `keep = "top"` ranks
// its least infeasible rows with them too); re-exported here, where the method needs them.
pub use crate::model::{margin_scale, violation_of};

/// The normalised violation `V` of an evaluation: 0 when it is feasible.
pub fn violation(p: &Params, e: &Evaluation) -> f64 {
    let v = violation_of(
        p,
        &e.margins,
        e.derived.traction_limit_n,
        e.outcome.status == Status::Ok,
    );
    // Feasibility is decided by the violation set (gear needs a strictly positive margin).
    if v == 0.0 && !e.feasible() {
        f64::MIN_POSITIVE
    } else {
        v
    }
}

/// The time part of the cost: the finish time, or the stop time of a train that does not
/// reach the finish line.
pub fn base_time(e: &Evaluation) -> f64 {
    e.outcome.t_finish_s.unwrap_or(e.outcome.t_stop_s)
}

/// The penalised cost `t + W V` of an evaluation.
pub fn penalised(p: &Params, e: &Evaluation, weight: f64) -> f64 {
    base_time(e) + weight * violation(p, e)
}

/// Unit-box coordinates of the six design variables for one material and placement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Space {
    pub bounds: Bounds,
    pub material: Material,
    pub placement: Placement,
}

impl Space {
    /// The space of `material` and `placement` over the bounds of `p`.
    pub fn new(p: &Params, material: Material, placement: Placement) -> Self {
        Space {
            bounds: p.bounds,
            material,
            placement,
        }
    }

    /// The value of `var` at unit coordinate `u` (inside its range).
    pub fn value(&self, var: Var, u: f64) -> f64 {
        let r = self.bounds.get(var);
        (r.lo + u * r.width()).clamp(r.lo, r.hi)
    }

    /// The unit coordinate of `x` for `var` (0 for a zero-width range).
    pub fn unit(&self, var: Var, x: f64) -> f64 {
        let r = self.bounds.get(var);
        if r.width() > 0.0 {
            (x - r.lo) / r.width()
        } else {
            0.0
        }
    }

    /// The design at unit coordinates `u` (in [`Var::ALL`] order).
    pub fn design(&self, u: &[f64; 6]) -> Design {
        let x = std::array::from_fn(|k| self.value(Var::ALL[k], u[k]));
        Design::from_array(x, self.material, self.placement)
    }

    /// The unit coordinates of a design.
    pub fn coords(&self, d: &Design) -> [f64; 6] {
        std::array::from_fn(|k| self.unit(Var::ALL[k], d.get(Var::ALL[k])))
    }
}

/// The largest value below `x` (for positive finite `x`).
fn step_down(x: f64) -> f64 {
    if x > 0.0 && x.is_finite() {
        f64::from_bits(x.to_bits() - 1)
    } else {
        x
    }
}

/// Moves `d` onto the closed-form geometric constraints (height, width, length, gear) without
/// leaving its bounds where possible, and returns how far it moved in unit coordinates (0 when
/// `d` already satisfied them). Order: the pinion below the wheel; the stroke short enough for
/// the set-up track; the tank radius small enough for the tunnel (and, underneath, the piston
/// radius when the tank radius alone cannot make it fit). The result is checked against the
/// model's own margins and nudged by single ulps where rounding would leave it a hair outside.
pub fn retract(p: &Params, d: &mut Design) -> f64 {
    let space = Space::new(p, d.material, d.placement);
    let before = space.coords(d);
    let b = &p.bounds;
    let rw = p.wheel_radius_m;
    // Gear: strictly below the wheel.
    if d.gear_radius_m >= rw {
        d.gear_radius_m = step_down(rw);
    }
    // Length on the set-up track.
    let ratio = p.piston_length_ratio;
    let stroke_max = match d.placement {
        Placement::Behind => (p.setup_track_m - d.tank_length_m) / ratio,
        Placement::Underneath => p.setup_track_m / ratio,
    };
    if d.stroke_m > stroke_max {
        d.stroke_m = stroke_max.max(b.stroke_m.lo);
    }
    if d.placement == Placement::Underneath && d.tank_length_m > p.setup_track_m {
        d.tank_length_m = p.setup_track_m.max(b.tank_length_m.lo);
    }
    // Height and width in the tunnel.
    let stack = match d.placement {
        Placement::Behind => 0.0,
        Placement::Underneath => 2.0 * d.piston_radius_m,
    };
    let ro_max = ((p.tunnel_height_m - 2.0 * rw - stack) / 2.0).min(p.tunnel_width_m / 2.0);
    if d.tank_radius_m > ro_max {
        d.tank_radius_m = ro_max.max(b.tank_radius_m.lo);
        if d.placement == Placement::Underneath && ro_max < b.tank_radius_m.lo {
            let rp_max = (p.tunnel_height_m - 2.0 * rw - 2.0 * d.tank_radius_m) / 2.0;
            d.piston_radius_m = d.piston_radius_m.min(rp_max.max(b.piston_radius_m.lo));
        }
    }
    // Rounding: the model's own margins decide.
    for _ in 0..8 {
        let dv = crate::model::Derived::new(p, d);
        let m = Margins::new(p, d, &dv, 0.0, p.finish_line_m);
        let mut moved = false;
        if (m.height_m < 0.0 || m.width_m < 0.0) && d.tank_radius_m > b.tank_radius_m.lo {
            d.tank_radius_m = step_down(d.tank_radius_m).max(b.tank_radius_m.lo);
            moved = true;
        } else if m.height_m < 0.0 && d.piston_radius_m > b.piston_radius_m.lo {
            d.piston_radius_m = step_down(d.piston_radius_m).max(b.piston_radius_m.lo);
            moved = true;
        }
        if m.length_m < 0.0 && d.stroke_m > b.stroke_m.lo {
            d.stroke_m = step_down(d.stroke_m).max(b.stroke_m.lo);
            moved = true;
        }
        if !moved {
            break;
        }
    }
    let after = space.coords(d);
    before.iter().zip(&after).map(|(a, b)| (a - b).abs()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Derived;

    #[test]
    fn a_feasible_geometry_is_left_alone() {
        let p = Params::default();
        let mut d = Design::TABLE4;
        d.tank_radius_m = 0.08;
        let before = d;
        assert_eq!(retract(&p, &mut d), 0.0);
        assert_eq!(d, before);
    }

    #[test]
    fn underneath_the_tank_radius_makes_room_for_the_piston() {
        let p = Params::default();
        let mut d = Design::TABLE4;
        d.placement = Placement::Underneath;
        retract(&p, &mut d);
        let dv = Derived::new(&p, &d);
        assert!(dv.height_m <= 0.23 && dv.height_m > 0.23 - 1e-15, "{dv:?}");
        assert!((d.tank_radius_m - (0.095 - 0.032)).abs() < 1e-15);
    }

    #[test]
    fn the_violation_is_zero_exactly_when_feasible() {
        let p = Params::default();
        let mut d = Design::TABLE4;
        retract(&p, &mut d);
        d.p0_gauge_pa = 80_000.0;
        let e = crate::evaluate(&p, &d, &crate::SimOptions::default());
        assert_eq!(e.feasible(), violation(&p, &e) == 0.0, "{:?}", e.violations);
    }

    #[test]
    fn unit_coordinates_round_trip() {
        let p = Params::default();
        let s = Space::new(&p, Material::Pvc, Placement::Behind);
        let u = s.coords(&Design::TABLE4);
        let d = s.design(&u);
        for var in Var::ALL {
            assert!((d.get(var) - Design::TABLE4.get(var)).abs() < 1e-12);
        }
    }
    /// `violation` by example.
    #[test]
    fn example_violation() {
        use crate::refine::objective::violation;
        use crate::{evaluate, Design, Params, SimOptions};
        let p = Params::default();
        let e = evaluate(&p, &Design::TABLE4, &SimOptions::default());
        // height 0.04 / 0.23, width 0.03 / 0.2, wheel slip 0.76 / 76.13
        assert!((violation(&p, &e) - (0.04 / 0.23 + 0.03 / 0.2 + 0.76 / 76.1304)).abs() < 1e-4);
    }

    /// `retract` by example.
    #[test]
    fn example_retract() {
        use crate::refine::objective::retract;
        use crate::{Derived, Design, Params};
        let p = Params::default();
        let mut d = Design::TABLE4; // r_o = 0.115: 0.27 m tall, 0.23 m wide
        let moved = retract(&p, &mut d);
        assert!((d.tank_radius_m - 0.095).abs() < 1e-15);
        assert!((moved - 0.02 / 0.15).abs() < 1e-12);
        assert!(Derived::new(&p, &d).height_m <= 0.23); // now exactly on the tunnel roof
    }
}
