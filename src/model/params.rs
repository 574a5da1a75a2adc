//! Fixed parameters of the race and the train (handout Table 1 and its stated assumptions),
//! the Table 2 bounds and the Table 3 densities, all overridable from a TOML model file.
//!
//! Every key of the model file is optional; a missing key keeps the default below. Unknown keys
//! are rejected with the list of valid ones.
//!
//! ```toml
//! # model.toml: a rougher track and a higher drag
//! rolling_resistance = 0.036
//! drag_coefficient = 0.96
//! [bounds]
//! p0_gauge_pa = [70000.0, 180000.0]
//! [density_kg_m3]
//! pvc = 1380.0
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Material, Var};
use crate::error::{Error, Result};

/// The fixed parameters: race rules, physical constants and modelling assumptions.
///
/// ```
/// let p = trainsweep::Params::default();
/// assert_eq!(p.finish_line_m, 10.0);
/// assert_eq!(p.wheel_radius_m, 0.02);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Finish line, measured from the start line (m).
    pub finish_line_m: f64,
    /// End of the run-out track; the train must stop before it (m).
    pub track_end_m: f64,
    /// Set-up track before the start line; the whole train must fit on it (m).
    pub setup_track_m: f64,
    /// Tunnel inner width (m).
    pub tunnel_width_m: f64,
    /// Tunnel inner height above the rails (m).
    pub tunnel_height_m: f64,
    /// Air density rho_a (kg/m^3).
    pub air_density_kg_m3: f64,
    /// Atmospheric pressure P_atm (Pa).
    pub atmospheric_pressure_pa: f64,
    /// Drag coefficient C_d of a cylinder in axial flow.
    pub drag_coefficient: f64,
    /// Rolling resistance coefficient C_r.
    pub rolling_resistance: f64,
    /// Static friction coefficient mu_s between wheel and rail.
    pub static_friction: f64,
    /// Wheel radius r_w (m).
    pub wheel_radius_m: f64,
    /// Mass of the wheels and axles m_w (kg).
    pub wheel_mass_kg: f64,
    /// Gravitational acceleration g (m/s^2).
    pub gravity_m_s2: f64,
    /// Piston mass per unit volume rho_p (kg/m^3): M_p = rho_p pi r_p^2 L_p.
    pub piston_density_kg_m3: f64,
    /// Ratio of tube outer to inner radius r_o / r_i.
    pub tube_radius_ratio: f64,
    /// Ratio of piston length to stroke L_p / L_r.
    pub piston_length_ratio: f64,
    /// Simulated time after which a train still in its thrust stage counts as stalled (s).
    pub max_time_s: f64,
    /// Allowed range of each design variable (Table 2).
    pub bounds: Bounds,
    /// Tube material densities (Table 3).
    pub density_kg_m3: Densities,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            finish_line_m: 10.0,
            track_end_m: 12.5,
            setup_track_m: 1.5,
            tunnel_width_m: 0.2,
            tunnel_height_m: 0.23,
            air_density_kg_m3: 1.0,
            atmospheric_pressure_pa: 101_325.0,
            drag_coefficient: 0.8,
            rolling_resistance: 0.03,
            static_friction: 0.7,
            wheel_radius_m: 0.02,
            wheel_mass_kg: 0.1,
            gravity_m_s2: 9.81,
            piston_density_kg_m3: 1250.0,
            tube_radius_ratio: 1.15,
            piston_length_ratio: 1.5,
            max_time_s: 1000.0,
            bounds: Bounds::default(),
            density_kg_m3: Densities::default(),
        }
    }
}

/// An inclusive range `[lo, hi]`, written in TOML as a two-element array.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct Range {
    /// Lower end, included.
    pub lo: f64,
    /// Upper end, included.
    pub hi: f64,
}

impl From<[f64; 2]> for Range {
    fn from([lo, hi]: [f64; 2]) -> Self {
        Range { lo, hi }
    }
}

impl From<Range> for [f64; 2] {
    fn from(r: Range) -> Self {
        [r.lo, r.hi]
    }
}

impl Range {
    /// Creates `[lo, hi]`.
    pub const fn new(lo: f64, hi: f64) -> Self {
        Range { lo, hi }
    }

    /// Whether `value` lies in `[lo, hi]`.
    pub fn contains(&self, value: f64) -> bool {
        value >= self.lo && value <= self.hi
    }

    /// `hi - lo`.
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }
}

/// Allowed range of each continuous design variable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Bounds {
    /// Range of the tank length L_t (m).
    pub tank_length_m: Range,
    /// Range of the tank outer radius r_o (m).
    pub tank_radius_m: Range,
    /// Range of the initial gauge pressure P0_gauge (Pa).
    pub p0_gauge_pa: Range,
    /// Range of the pinion gear radius r_g (m).
    pub gear_radius_m: Range,
    /// Range of the piston stroke L_r (m).
    pub stroke_m: Range,
    /// Range of the piston radius r_p (m).
    pub piston_radius_m: Range,
}

impl Default for Bounds {
    /// Table 2 of the handout.
    fn default() -> Self {
        Bounds {
            tank_length_m: Range::new(0.2, 0.3),
            tank_radius_m: Range::new(0.05, 0.2),
            p0_gauge_pa: Range::new(70_000.0, 200_000.0),
            gear_radius_m: Range::new(0.002, 0.01),
            stroke_m: Range::new(0.1, 0.5),
            piston_radius_m: Range::new(0.02, 0.04),
        }
    }
}

impl Bounds {
    /// The range of one variable.
    pub fn get(&self, var: Var) -> Range {
        match var {
            Var::TankLength => self.tank_length_m,
            Var::TankRadius => self.tank_radius_m,
            Var::P0Gauge => self.p0_gauge_pa,
            Var::GearRadius => self.gear_radius_m,
            Var::Stroke => self.stroke_m,
            Var::PistonRadius => self.piston_radius_m,
        }
    }

    /// Mutable access to the range of one variable.
    pub fn get_mut(&mut self, var: Var) -> &mut Range {
        match var {
            Var::TankLength => &mut self.tank_length_m,
            Var::TankRadius => &mut self.tank_radius_m,
            Var::P0Gauge => &mut self.p0_gauge_pa,
            Var::GearRadius => &mut self.gear_radius_m,
            Var::Stroke => &mut self.stroke_m,
            Var::PistonRadius => &mut self.piston_radius_m,
        }
    }

    /// Checks that every range is finite, positive and not reversed.
    pub fn validate(&self, origin: &str) -> Result<()> {
        for var in Var::ALL {
            let r = self.get(var);
            // The words of a spec's `[bounds]` check (`sweep::spec`), so both files read alike.
            let problem = if !(r.lo.is_finite() && r.hi.is_finite()) {
                "must be finite"
            } else if r.lo <= 0.0 {
                "must be above 0"
            } else if r.lo > r.hi {
                "is reversed (lo > hi)"
            } else {
                continue;
            };
            return Err(Error::Input(format!(
                "{origin}: bounds.{} = [{}, {}] {problem}; give [lo, hi] with 0 < lo <= hi in {}",
                var.name(),
                r.lo,
                r.hi,
                var.unit()
            )));
        }
        Ok(())
    }
}

/// Density of each tube material (Table 3), kg/m^3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Densities {
    /// Density of PVC (kg/m^3); 1400 by default.
    pub pvc: f64,
    /// Density of acrylic (kg/m^3); 1200 by default.
    pub acrylic: f64,
    /// Density of galvanized steel (kg/m^3); 7700 by default.
    pub galvanized_steel: f64,
    /// Density of stainless steel (kg/m^3); 8000 by default.
    pub stainless_steel: f64,
    /// Density of titanium (kg/m^3); 4500 by default.
    pub titanium: f64,
    /// Density of copper (kg/m^3); 8940 by default.
    pub copper: f64,
    /// Density of aluminum 6061 (kg/m^3); 2700 by default.
    pub aluminum_6061: f64,
}

impl Default for Densities {
    fn default() -> Self {
        Densities {
            pvc: 1400.0,
            acrylic: 1200.0,
            galvanized_steel: 7700.0,
            stainless_steel: 8000.0,
            titanium: 4500.0,
            copper: 8940.0,
            aluminum_6061: 2700.0,
        }
    }
}

impl Densities {
    /// The density of one material.
    pub fn get(&self, material: Material) -> f64 {
        match material {
            Material::Pvc => self.pvc,
            Material::Acrylic => self.acrylic,
            Material::GalvanizedSteel => self.galvanized_steel,
            Material::StainlessSteel => self.stainless_steel,
            Material::Titanium => self.titanium,
            Material::Copper => self.copper,
            Material::Aluminum6061 => self.aluminum_6061,
        }
    }
}

impl Params {
    /// The static friction limit on the driven axle of a train of `mass_kg`,
    /// `mu_s m g / 2` (N): the one place the wheel-slip limit is written.
    #[inline]
    pub fn traction_limit_n(&self, mass_kg: f64) -> f64 {
        self.static_friction * mass_kg * self.gravity_m_s2 / 2.0
    }

    /// Reads a model file: TOML with any subset of the keys of [`Params`].
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_toml(path, &text)
    }

    /// Parses model TOML; `path` is only used in messages.
    pub fn from_toml(path: &Path, text: &str) -> Result<Self> {
        let params: Params =
            toml::from_str(text).map_err(|e| Error::toml_keyed(path, text, &e, &takes))?;
        let origin = path.display().to_string();
        params
            .validate(&origin)
            .map_err(|e| at_key(e, &origin, path, text))?;
        Ok(params)
    }

    /// The model as TOML (for Parquet metadata and reports).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the model parameters always serialise")
    }

    /// Checks that every parameter is finite and physically meaningful.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let positive = [
            ("finish_line_m", self.finish_line_m),
            ("track_end_m", self.track_end_m),
            ("setup_track_m", self.setup_track_m),
            ("tunnel_width_m", self.tunnel_width_m),
            ("tunnel_height_m", self.tunnel_height_m),
            ("atmospheric_pressure_pa", self.atmospheric_pressure_pa),
            ("rolling_resistance", self.rolling_resistance),
            ("static_friction", self.static_friction),
            ("wheel_radius_m", self.wheel_radius_m),
            ("gravity_m_s2", self.gravity_m_s2),
            ("tube_radius_ratio", self.tube_radius_ratio),
            ("piston_length_ratio", self.piston_length_ratio),
            ("max_time_s", self.max_time_s),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Input(format!(
                    "{origin}: {key} = {v} must be a finite number greater than 0"
                )));
            }
        }
        let non_negative = [
            ("air_density_kg_m3", self.air_density_kg_m3),
            ("drag_coefficient", self.drag_coefficient),
            ("wheel_mass_kg", self.wheel_mass_kg),
            ("piston_density_kg_m3", self.piston_density_kg_m3),
        ];
        for (key, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Input(format!(
                    "{origin}: {key} = {v} must be a finite number at or above 0"
                )));
            }
        }
        if self.tube_radius_ratio <= 1.0 {
            return Err(Error::Input(format!(
                "{origin}: tube_radius_ratio = {} must be greater than 1 (outer radius over inner)",
                self.tube_radius_ratio
            )));
        }
        if self.track_end_m < self.finish_line_m {
            return Err(Error::Input(format!(
                "{origin}: track_end_m = {} must not be before finish_line_m = {}",
                self.track_end_m, self.finish_line_m
            )));
        }
        for m in Material::ALL {
            let d = self.density_kg_m3.get(m);
            if !(d.is_finite() && d > 0.0) {
                return Err(Error::Input(format!(
                    "{origin}: density_kg_m3.{} = {d} must be a finite number greater than 0",
                    m.name()
                )));
            }
        }
        self.bounds.validate(origin)
    }
}

/// What each key of a model file takes, with its default as the example: the message for a
/// value of the wrong type (the ranges are checked, with their own messages, in
/// [`Params::validate`]). A test checks every example against the defaults.
fn takes(key: &str) -> Option<(&'static str, &'static str)> {
    const ABOVE_0: &str = "a number greater than 0";
    const AT_LEAST_0: &str = "a number at or above 0";
    Some(match key {
        "finish_line_m" => (ABOVE_0, "finish_line_m = 10.0"),
        "track_end_m" => (ABOVE_0, "track_end_m = 12.5"),
        "setup_track_m" => (ABOVE_0, "setup_track_m = 1.5"),
        "tunnel_width_m" => (ABOVE_0, "tunnel_width_m = 0.2"),
        "tunnel_height_m" => (ABOVE_0, "tunnel_height_m = 0.23"),
        "air_density_kg_m3" => (AT_LEAST_0, "air_density_kg_m3 = 1.0"),
        "atmospheric_pressure_pa" => (ABOVE_0, "atmospheric_pressure_pa = 101325.0"),
        "drag_coefficient" => (AT_LEAST_0, "drag_coefficient = 0.8"),
        "rolling_resistance" => (ABOVE_0, "rolling_resistance = 0.03"),
        "static_friction" => (ABOVE_0, "static_friction = 0.7"),
        "wheel_radius_m" => (ABOVE_0, "wheel_radius_m = 0.02"),
        "wheel_mass_kg" => (AT_LEAST_0, "wheel_mass_kg = 0.1"),
        "gravity_m_s2" => (ABOVE_0, "gravity_m_s2 = 9.81"),
        "piston_density_kg_m3" => (AT_LEAST_0, "piston_density_kg_m3 = 1250.0"),
        "tube_radius_ratio" => (
            "a number greater than 1 (outer radius over inner)",
            "tube_radius_ratio = 1.15",
        ),
        "piston_length_ratio" => (ABOVE_0, "piston_length_ratio = 1.5"),
        "max_time_s" => ("a number of seconds greater than 0", "max_time_s = 1000.0"),
        "bounds" => (
            "a table of [lo, hi] ranges",
            "[bounds] then stroke_m = [0.1, 0.5]",
        ),
        "density_kg_m3" => ("a table of densities", "[density_kg_m3] then pvc = 1400.0"),
        k if k.starts_with("bounds.") => (
            "a range [lo, hi] of two numbers, lo <= hi",
            "stroke_m = [0.1, 0.5] under [bounds]",
        ),
        k if k.starts_with("density_kg_m3.") => (
            "a density in kg/m^3 greater than 0",
            "pvc = 1400.0 under [density_kg_m3]",
        ),
        _ => return None,
    })
}

/// A validation error (`ORIGIN: key = value ...`) at the line and column of the key's value in
/// the model file, where the file sets it (a default value has no line).
fn at_key(e: Error, origin: &str, path: &Path, text: &str) -> Error {
    let Error::Input(message) = &e else {
        return e;
    };
    let Some(rest) = message
        .strip_prefix(origin)
        .and_then(|r| r.strip_prefix(": "))
    else {
        return e;
    };
    let Some((key, _)) = rest.split_once(" = ") else {
        return e;
    };
    // The line whose value `error::key_at` (the reading of TOML keys that names a value of
    // the wrong type) places under this key.
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        if let Some(eq) = line.find('=') {
            let after = &line[eq + 1..];
            let value = start + eq + 1 + (after.len() - after.trim_start().len());
            if crate::error::key_at(text, value).as_deref() == Some(key) {
                let (line, column) = crate::error::line_col(text, value);
                return Error::Toml {
                    path: path.to_path_buf(),
                    line,
                    column,
                    message: format!("{rest}; change it in the model file"),
                };
            }
        }
        start += line.len();
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_value_is_reported_at_its_line_and_column() {
        let err = |t: &str| {
            Params::from_toml(Path::new("m.toml"), t)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            err("drag_coefficient = 1.0\nstatic_friction = -0.5\n"),
            "m.toml:2:19: static_friction = -0.5 must be a finite number greater than 0; \
             change it in the model file"
        );
        assert!(
            err("[density_kg_m3]\npvc = 0\n").starts_with("m.toml:2:7: density_kg_m3.pvc = 0"),
            "{}",
            err("[density_kg_m3]\npvc = 0\n")
        );
        // Not set in the file: no line to point at.
        assert!(err("finish_line_m = 20\n").starts_with("m.toml: track_end_m ="));
    }

    #[test]
    fn a_value_of_the_wrong_type_names_what_the_key_takes_with_its_default_as_example() {
        let defaults: toml::Table = toml::from_str(&Params::default().to_toml()).unwrap();
        for (key, value) in &defaults {
            let (what, example) = takes(key).unwrap_or_else(|| panic!("no entry for {key}"));
            if value.is_table() {
                continue;
            }
            // The example is the default, as a model file would write it.
            let parsed: toml::Table = toml::from_str(example).unwrap();
            assert_eq!(parsed.get(key), Some(value), "{key}: {example}");
            let e = Params::from_toml(Path::new("m.toml"), &format!("{key} = \"high\"\n"))
                .unwrap_err()
                .to_string();
            assert_eq!(
                e,
                format!(
                    "m.toml:1:{}: {key} = \"high\" is a string, but {key} takes {what}; write \
                     it as, for example, {example}",
                    key.len() + 4
                )
            );
        }
        let e = Params::from_toml(Path::new("m.toml"), "[bounds]\nstroke_m = 0.3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bounds.stroke_m = 0.3 is a number with a fraction, but bounds.stroke_m takes a range [lo, hi]"), "{e}");
    }

    #[test]
    fn a_model_file_overrides_only_what_it_names() {
        let p = Params::from_toml(
            Path::new("m.toml"),
            "drag_coefficient = 1.0\n[bounds]\np0_gauge_pa = [1.0, 2.0]\n",
        )
        .unwrap();
        assert_eq!(p.drag_coefficient, 1.0);
        assert_eq!(p.bounds.p0_gauge_pa, Range::new(1.0, 2.0));
        assert_eq!(p.rolling_resistance, 0.03);
        assert_eq!(p.bounds.stroke_m, Range::new(0.1, 0.5));
    }

    #[test]
    fn an_unknown_key_names_the_file_line_and_the_valid_keys() {
        let err = Params::from_toml(Path::new("m.toml"), "\ndrag = 1.0\n").unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("m.toml:2:1: unknown field `drag`"), "{msg}");
        assert!(msg.contains("drag_coefficient"), "{msg}");
    }

    #[test]
    fn a_reversed_bound_is_refused() {
        let err = Params::from_toml(Path::new("m.toml"), "[bounds]\nstroke_m = [0.5, 0.1]\n")
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "m.toml:2:12: bounds.stroke_m = [0.5, 0.1] is reversed (lo > hi); give [lo, hi] \
             with 0 < lo <= hi in m; change it in the model file"
        );
    }

    #[test]
    fn the_model_round_trips_through_toml() {
        let p = Params::default();
        assert_eq!(Params::from_toml(Path::new("x"), &p.to_toml()).unwrap(), p);
    }
}
