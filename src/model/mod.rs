//! The train model: fixed parameters, design variables, materials, derived geometry and mass,
//! and the race's constraints with their margins.
//!
//! Derived quantities (all SI):
//! - r_i = r_o / ratio, V0 = pi r_i^2 L_t, M_t = rho_t pi (r_o^2 - r_i^2) L_t
//! - L_p = 1.5 L_r, M_p = rho_p pi r_p^2 L_p, m = M_t + M_p + m_w
//! - A = pi r_o^2, A_p = pi r_p^2, G = r_g / r_w, L_a = L_r / G
//! - behind: H = 2 r_w + 2 r_o, L = L_t + L_p; underneath: H = 2 r_w + 2 r_p + 2 r_o,
//!   L = max(L_t, L_p); W = 2 r_o

/// One pound per square inch in pascals (the handout's pressure rule and the gauge are in psi).
pub const PSI_PA: f64 = 6894.757293168361;

mod constraints;
mod design;
mod params;

pub use constraints::{margin_scale, violation_of, Constraint, Margins, Violations};
pub use design::{Design, Material, Placement, Var};
pub use params::{Bounds, Densities, Params, Range};

use std::f64::consts::PI;

/// Every derived quantity of a design, in SI units (serialized by the field names, the
/// train's height, width and length as `train_height_m`, `train_width_m`, `train_length_m`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Derived {
    /// Tube inner radius r_i (m).
    pub inner_radius_m: f64,
    /// Tank gas volume V0 (m^3).
    pub tank_volume_m3: f64,
    /// Tube mass M_t (kg).
    pub tube_mass_kg: f64,
    /// Piston length L_p (m).
    pub piston_length_m: f64,
    /// Piston mass M_p (kg).
    pub piston_mass_kg: f64,
    /// Total mass m = M_t + M_p + m_w (kg).
    pub mass_kg: f64,
    /// Frontal area A (m^2).
    pub frontal_area_m2: f64,
    /// Piston area A_p (m^2).
    pub piston_area_m2: f64,
    /// Gear ratio G = r_g / r_w.
    pub gear_ratio: f64,
    /// Length of the thrust stage L_a = L_r r_w / r_g (m).
    pub thrust_length_m: f64,
    /// Absolute initial pressure P0 (Pa).
    pub p0_abs_pa: f64,
    /// Train height H (m).
    #[serde(rename = "train_height_m")]
    pub height_m: f64,
    /// Train width W (m).
    #[serde(rename = "train_width_m")]
    pub width_m: f64,
    /// Train length on the set-up track (m).
    #[serde(rename = "train_length_m")]
    pub length_m: f64,
    /// Static friction limit on the driven axle, mu_s m g / 2 (N).
    pub traction_limit_n: f64,
    /// Largest initial gauge pressure without wheel slip at the start (Pa).
    pub p0_gauge_max_pa: f64,
}

impl Derived {
    /// Computes every derived quantity.
    ///
    /// ```
    /// use trainsweep::{Derived, Design, Params};
    /// let d = Derived::new(&Params::default(), &Design::TABLE4);
    /// assert!((d.mass_kg - 22.17283).abs() < 1e-5);
    /// assert!((d.thrust_length_m - 1.2).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn new(p: &Params, d: &Design) -> Self {
        let r_o = d.tank_radius_m;
        Derived::from_physical(
            p,
            &Physical {
                material: d.material,
                placement: d.placement,
                tank_length_m: d.tank_length_m,
                outer_radius_m: r_o,
                inner_radius_m: r_o / p.tube_radius_ratio,
                piston_radius_m: d.piston_radius_m,
                piston_length_m: p.piston_length_ratio * d.stroke_m,
                piston_mass_kg: None,
                piston_height_m: 2.0 * d.piston_radius_m,
                envelope_m: 2.0 * r_o,
                gear_radius_m: d.gear_radius_m,
                stroke_m: d.stroke_m,
                p0_gauge_pa: d.p0_gauge_pa,
            },
        )
    }

    /// Computes every derived quantity from physical sizes: the model's rules give them in
    /// [`Derived::new`], real parts give them in `parts::Assembly::derived`.
    #[inline]
    pub fn from_physical(p: &Params, b: &Physical) -> Self {
        let (r_o, r_i) = (b.outer_radius_m, b.inner_radius_m);
        let tank_volume = PI * r_i * r_i * b.tank_length_m;
        let tube_mass =
            p.density_kg_m3.get(b.material) * PI * (r_o * r_o - r_i * r_i) * b.tank_length_m;
        let piston_length = b.piston_length_m;
        let piston_area = PI * b.piston_radius_m * b.piston_radius_m;
        let piston_mass = b
            .piston_mass_kg
            .unwrap_or(p.piston_density_kg_m3 * piston_area * piston_length);
        let mass = tube_mass + piston_mass + p.wheel_mass_kg;
        let gear_ratio = b.gear_radius_m / p.wheel_radius_m;
        let (height, length) = outline(p, b, piston_length);
        let g = p.gravity_m_s2;
        let mw = p.wheel_mass_kg;
        Derived {
            inner_radius_m: r_i,
            tank_volume_m3: tank_volume,
            tube_mass_kg: tube_mass,
            piston_length_m: piston_length,
            piston_mass_kg: piston_mass,
            mass_kg: mass,
            frontal_area_m2: PI * r_o * r_o,
            piston_area_m2: piston_area,
            gear_ratio,
            thrust_length_m: b.stroke_m / gear_ratio,
            p0_abs_pa: b.p0_gauge_pa + p.atmospheric_pressure_pa,
            height_m: height,
            width_m: b.envelope_m,
            length_m: length,
            traction_limit_n: p.traction_limit_n(mass),
            p0_gauge_max_pa: g
                * (p.static_friction * (mass + mw) / 2.0 - mw * p.rolling_resistance)
                / (piston_area * gear_ratio),
        }
    }
}

impl Derived {
    /// The derived quantities of `d` (a model design, as [`Derived::new`] takes it) when
    /// `self` are those of the same design with another placement: the placement changes only
    /// the height and the length, so only those are computed again, exactly as
    /// [`Derived::new`] would compute them.
    pub fn placed(&self, p: &Params, d: &Design) -> Derived {
        let b = Physical {
            material: d.material,
            placement: d.placement,
            tank_length_m: d.tank_length_m,
            outer_radius_m: d.tank_radius_m,
            inner_radius_m: self.inner_radius_m,
            piston_radius_m: d.piston_radius_m,
            piston_length_m: self.piston_length_m,
            piston_mass_kg: Some(self.piston_mass_kg),
            piston_height_m: 2.0 * d.piston_radius_m,
            envelope_m: 2.0 * d.tank_radius_m,
            gear_radius_m: d.gear_radius_m,
            stroke_m: d.stroke_m,
            p0_gauge_pa: d.p0_gauge_pa,
        };
        let mut out = *self;
        (out.height_m, out.length_m) = outline(p, &b, self.piston_length_m);
        out
    }
}

/// Height and length of the train: behind, H = 2 r_w + envelope, L = L_t + L_p; underneath,
/// H = 2 r_w + piston height + 2 r_o, L = max(L_t, L_p).
#[inline]
fn outline(p: &Params, b: &Physical, piston_length: f64) -> (f64, f64) {
    match b.placement {
        Placement::Behind => (
            2.0 * p.wheel_radius_m + b.envelope_m,
            b.tank_length_m + piston_length,
        ),
        Placement::Underneath => (
            2.0 * p.wheel_radius_m + b.piston_height_m + 2.0 * b.outer_radius_m,
            b.tank_length_m.max(piston_length),
        ),
    }
}

/// The physical sizes the derived quantities come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Physical {
    /// Tube material; sets the tube's density.
    pub material: Material,
    /// Where the piston sits: behind or underneath the tank.
    pub placement: Placement,
    /// Tank length L_t (m).
    pub tank_length_m: f64,
    /// Tube outer radius r_o (m).
    pub outer_radius_m: f64,
    /// Tube inner radius r_i (m).
    pub inner_radius_m: f64,
    /// Piston radius r_p (m).
    pub piston_radius_m: f64,
    /// Piston length L_p (m).
    pub piston_length_m: f64,
    /// Known piston mass; `None` applies the rule M_p = rho_p pi r_p^2 L_p.
    pub piston_mass_kg: Option<f64>,
    /// Height the piston adds when it sits underneath (m).
    pub piston_height_m: f64,
    /// Width of the train, and its height above the wheels with the piston behind (m).
    pub envelope_m: f64,
    /// Pinion gear radius r_g (m).
    pub gear_radius_m: f64,
    /// Piston stroke L_r (m).
    pub stroke_m: f64,
    /// Initial gauge pressure of the tank P0_gauge (Pa).
    pub p0_gauge_pa: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b} (tol {tol})");
    }

    #[test]
    fn table4_derived_quantities_match_the_spec() {
        let d = Derived::new(&Params::default(), &Design::TABLE4);
        close(d.mass_kg, 22.17283, 5e-6);
        close(d.tank_volume_m3, 7.853982e-3, 5e-10);
        close(d.piston_mass_kg, 1.809557, 5e-7);
        close(d.thrust_length_m, 1.2, 1e-12);
        close(d.traction_limit_n, 76.1304, 5e-5);
        close(d.p0_gauge_max_pa, 95_050.7, 0.05);
        close(d.height_m, 0.27, 1e-12);
        close(d.width_m, 0.23, 1e-12);
        close(d.length_m, 0.7, 1e-12);
    }

    #[test]
    fn underneath_stacks_heights_and_takes_the_longer_length() {
        let mut design = Design::TABLE4;
        design.placement = Placement::Underneath;
        let d = Derived::new(&Params::default(), &design);
        close(d.height_m, 0.04 + 0.064 + 0.23, 1e-12);
        close(d.length_m, 0.45, 1e-12);
    }
}
