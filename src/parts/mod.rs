//! A buildable train: real parts from a catalogue, the search for the fastest feasible
//! combination, its robustness and its parts list (handout item 6).
//!
//! The ideal optimum has dimensions no shop sells. A realistic train is a tube, a pneumatic
//! cylinder, a pinion and a matching rack from the [`Catalogue`], with two continuous choices
//! left: the tank length (the tube is cut to any length inside Table 2) and the gauge pressure
//! (set at the pump). Its derived quantities come from the parts, not from the model's rules:
//!
//! | quantity | model rule ([`Derived::new`]) | realistic train ([`Assembly::derived`]) |
//! |---|---|---|
//! | inner radius r_i | r_o / 1.15 | r_o - wall |
//! | piston length L_p | 1.5 L_r | stroke + dead length (retracted length), else 1.5 L_r |
//! | piston mass M_p | rho_p pi r_p^2 L_p | the catalogue's mass, else rho_p pi r_p^2 L_p (real L_p) |
//! | piston radius r_p | design variable | bore / 2 |
//! | gear radius r_g | design variable | pitch radius: m z / 2, or z / (2 P) inches |
//! | height (underneath) | 2 r_w + 2 r_p + 2 r_o | 2 r_w + body width (else bore) + 2 r_o |
//!
//! Everything else (V0 = pi r_i^2 L_t, M_t = rho_t pi (r_o^2 - r_i^2) L_t, A, A_p, G, L_a, the
//! slip limit) follows the spec with these values, and the kernel runs on them through
//! [`evaluate_derived`].
//!
//! - `catalogue`: the parts and their file formats (TOML, CSV).
//! - [`search`](search()): every combination per material, the continuous pair optimised
//!   ([`realistic_search`], [`search()`]).
//! - `robustness`: the pressure window, a gauge setting that survives a 1 psi reading error,
//!   and the sensitivity to C_r and C_d ([`RealisticTrain::robustness`]).
//! - `list`: the parts list with prices and total, as markdown and JSON ([`PartsList`]).

pub(crate) mod catalogue;
pub(crate) mod list;
pub(crate) mod robustness;
pub(crate) mod search;

use serde::Serialize;

pub use catalogue::{Catalogue, Cylinder, Listing, Pinion, Rack, ToothSize, Tube};
pub use list::{PartRow, PartsList};
pub use robustness::{PressureWindow, Robustness, RobustnessOptions, Sensitivity, Setting};
pub use search::{
    realistic_search, search, search_groups, Candidate, IdealGap, RealisticTrain, SearchOptions,
    SearchReport, SearchStats,
};

use crate::model::{Derived, Design, Material, Params, Physical, Placement, Var};
use crate::refine::Build;
use crate::sim::{evaluate_derived, record_derived, Evaluation, SimOptions, Trajectory};

pub use crate::model::PSI_PA;

/// The competition's tank pressure rule: at most 30 psig (Pa, gauge).
pub(crate) const RULE_MAX_GAUGE_PA: f64 = 30.0 * PSI_PA;

/// The parts of one realistic train.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Parts {
    /// The tube the tank is cut from.
    pub tube: Tube,
    /// The pneumatic cylinder that is the piston.
    pub cylinder: Cylinder,
    /// The pinion on the driven axle.
    pub pinion: Pinion,
    /// The rack on the piston rod.
    pub rack: Rack,
}

/// The physics of one combination of parts: every number the kernel needs that the parts fix.
/// The tank length and the pressure stay free. `Copy`, no heap, so the search can pass it
/// around its hot loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Assembly {
    /// The tube's material; sets its density.
    pub material: Material,
    /// Where the cylinder sits: behind or underneath the tank.
    pub placement: Placement,
    /// Tube outer radius r_o (m).
    pub outer_radius_m: f64,
    /// Tube inner radius r_o - wall (m).
    pub inner_radius_m: f64,
    /// Longest piece of tube sold (m).
    pub tube_max_length_m: f64,
    /// Piston radius r_p = bore / 2 (m).
    pub piston_radius_m: f64,
    /// Stroke L_r (m); the rack is cut to it.
    pub stroke_m: f64,
    /// Cylinder length L_p (m).
    pub piston_length_m: f64,
    /// Cylinder mass (kg), when the catalogue knows it.
    pub piston_mass_kg: Option<f64>,
    /// Cylinder body width (m), when known.
    pub body_width_m: Option<f64>,
    /// Pinion pitch radius r_g (m).
    pub gear_radius_m: f64,
}

/// Why a combination is dropped before any simulation (closed-form geometry and ranges).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reject {
    /// A part's size is outside its Table 2 range (r_o, r_p, L_r or r_g).
    Bounds,
    /// Wider than the tunnel.
    Width,
    /// Taller than the tunnel, even with the shortest tank.
    Height,
    /// Longer than the set-up track with the shortest tank, or the tube is sold too short.
    Length,
    /// Pinion not smaller than the wheel.
    Gear,
    /// No rack meshes with the pinion and is as long as the stroke.
    NoRack,
}

impl Reject {
    /// The name used in reports and JSON.
    pub const fn name(self) -> &'static str {
        match self {
            Reject::Bounds => "bounds",
            Reject::Width => "width",
            Reject::Height => "height",
            Reject::Length => "length",
            Reject::Gear => "gear",
            Reject::NoRack => "no_rack",
        }
    }
}

impl Assembly {
    /// The physics of a tube, a cylinder and a pinion with the piston at `placement`.
    pub fn new(
        p: &Params,
        tube: &Tube,
        cylinder: &Cylinder,
        pinion: &Pinion,
        placement: Placement,
    ) -> Self {
        Assembly {
            material: tube.material,
            placement,
            outer_radius_m: tube.outer_radius_m(),
            inner_radius_m: tube.inner_radius_m(),
            tube_max_length_m: tube.max_length_m,
            piston_radius_m: cylinder.piston_radius_m(),
            stroke_m: cylinder.stroke_m,
            piston_length_m: cylinder.length_m(p.piston_length_ratio),
            piston_mass_kg: cylinder.mass_kg,
            body_width_m: cylinder.body_width_m,
            gear_radius_m: pinion.pitch_radius_m(),
        }
    }

    /// The design variables this train has at tank length `tank_length_m` and gauge pressure
    /// `p0_gauge_pa`: r_o, r_p, L_r and r_g are the parts' real sizes.
    pub fn design(&self, tank_length_m: f64, p0_gauge_pa: f64) -> Design {
        Design {
            tank_length_m,
            tank_radius_m: self.outer_radius_m,
            p0_gauge_pa,
            gear_radius_m: self.gear_radius_m,
            stroke_m: self.stroke_m,
            piston_radius_m: self.piston_radius_m,
            material: self.material,
            placement: self.placement,
        }
    }

    /// Derived quantities from the real parts (see the module table), computed like
    /// [`Derived::new`] but with the real inner radius, piston length and mass, and height.
    ///
    /// With parts that follow the model's rules exactly, it equals [`Derived::new`]:
    ///
    /// ```
    /// use trainsweep::parts::Assembly;
    /// use trainsweep::{Derived, Design, Params};
    /// let p = Params::default();
    /// let d = Design::TABLE4;
    /// let a = Assembly {
    ///     material: d.material,
    ///     placement: d.placement,
    ///     outer_radius_m: d.tank_radius_m,
    ///     inner_radius_m: d.tank_radius_m / p.tube_radius_ratio,
    ///     tube_max_length_m: 6.0,
    ///     piston_radius_m: d.piston_radius_m,
    ///     stroke_m: d.stroke_m,
    ///     piston_length_m: p.piston_length_ratio * d.stroke_m,
    ///     piston_mass_kg: None,
    ///     body_width_m: None,
    ///     gear_radius_m: d.gear_radius_m,
    /// };
    /// let real = a.derived(&p, d.tank_length_m, d.p0_gauge_pa);
    /// let model = Derived::new(&p, &d);
    /// assert!((real.mass_kg - model.mass_kg).abs() < 1e-12);
    /// assert!((real.p0_gauge_max_pa - model.p0_gauge_max_pa).abs() < 1e-6);
    /// assert_eq!(real.height_m, model.height_m);
    /// ```
    pub fn derived(&self, p: &Params, tank_length_m: f64, p0_gauge_pa: f64) -> Derived {
        let piston_height = self.body_width_m.unwrap_or(2.0 * self.piston_radius_m);
        Derived::from_physical(
            p,
            &Physical {
                material: self.material,
                placement: self.placement,
                tank_length_m,
                outer_radius_m: self.outer_radius_m,
                inner_radius_m: self.inner_radius_m,
                piston_radius_m: self.piston_radius_m,
                piston_length_m: self.piston_length_m,
                piston_mass_kg: self.piston_mass_kg,
                piston_height_m: piston_height,
                envelope_m: (2.0 * self.outer_radius_m).max(piston_height),
                gear_radius_m: self.gear_radius_m,
                stroke_m: self.stroke_m,
                p0_gauge_pa,
            },
        )
    }

    /// Simulates the train and checks every constraint (allocates nothing).
    pub fn evaluate(
        &self,
        p: &Params,
        tank_length_m: f64,
        p0_gauge_pa: f64,
        opts: &SimOptions,
    ) -> Evaluation {
        let d = self.design(tank_length_m, p0_gauge_pa);
        evaluate_derived(p, &d, self.derived(p, tank_length_m, p0_gauge_pa), opts)
    }

    /// Simulates the train and records its trajectory (same numbers as [`Assembly::evaluate`]).
    pub fn record(
        &self,
        p: &Params,
        tank_length_m: f64,
        p0_gauge_pa: f64,
        opts: &SimOptions,
    ) -> (Evaluation, Trajectory) {
        let d = self.design(tank_length_m, p0_gauge_pa);
        record_derived(p, &d, self.derived(p, tank_length_m, p0_gauge_pa), opts)
    }

    /// The tank lengths this train can have: Table 2's range, no longer than the tube sold and,
    /// with the piston behind, short enough that tank plus cylinder fit on the set-up track.
    /// `None` when nothing is left.
    pub fn tank_length_range(&self, p: &Params) -> Option<(f64, f64)> {
        let r = p.bounds.tank_length_m;
        let mut hi = r.hi.min(self.tube_max_length_m);
        if self.placement == Placement::Behind {
            hi = hi.min(p.setup_track_m - self.piston_length_m);
        }
        (hi >= r.lo).then_some((r.lo, hi))
    }

    /// The closed-form checks that need no simulation: the parts' sizes inside Table 2, width,
    /// height, gear, and a tank length that fits (see [`Reject`]).
    pub fn check_geometry(&self, p: &Params) -> Result<(), Reject> {
        let b = &p.bounds;
        let sized = [
            (Var::TankRadius, self.outer_radius_m),
            (Var::PistonRadius, self.piston_radius_m),
            (Var::Stroke, self.stroke_m),
            (Var::GearRadius, self.gear_radius_m),
        ];
        if sized.iter().any(|(v, x)| !b.get(*v).contains(*x)) {
            return Err(Reject::Bounds);
        }
        if !(self.gear_radius_m < p.wheel_radius_m) {
            return Err(Reject::Gear);
        }
        let d = self.derived(p, b.tank_length_m.lo, b.p0_gauge_pa.lo);
        if d.width_m > p.tunnel_width_m {
            return Err(Reject::Width);
        }
        if d.height_m > p.tunnel_height_m {
            return Err(Reject::Height);
        }
        if self.tank_length_range(p).is_none() || d.length_m > p.setup_track_m {
            return Err(Reject::Length);
        }
        Ok(())
    }
}

impl Build for Assembly {
    /// [`Assembly::derived`] at the design's tank length and pressure (the rest of the design
    /// is the assembly's own).
    fn derived(&self, p: &Params, d: &Design) -> Derived {
        Assembly::derived(self, p, d.tank_length_m, d.p0_gauge_pa)
    }
}
