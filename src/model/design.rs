//! The design: six continuous variables (Table 2), a tube material (Table 3) and the piston
//! placement, with parsing that accepts what people type.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::params::{Bounds, Params};
use crate::error::{Error, Result};

/// One of the six continuous design variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Var {
    /// Tank length L_t (m).
    TankLength,
    /// Tank outer radius r_o (m).
    TankRadius,
    /// Initial gauge pressure of the tank P0_gauge (Pa).
    P0Gauge,
    /// Pinion gear radius r_g (m).
    GearRadius,
    /// Piston stroke L_r (m).
    Stroke,
    /// Piston radius r_p (m).
    PistonRadius,
}

impl Var {
    /// All six, in the canonical order used by samplers, columns and arrays.
    pub const ALL: [Var; 6] = [
        Var::TankLength,
        Var::TankRadius,
        Var::P0Gauge,
        Var::GearRadius,
        Var::Stroke,
        Var::PistonRadius,
    ];

    /// The name used in TOML keys, JSON and Parquet columns (units in the name).
    pub const fn name(self) -> &'static str {
        match self {
            Var::TankLength => "tank_length_m",
            Var::TankRadius => "tank_radius_m",
            Var::P0Gauge => "p0_gauge_pa",
            Var::GearRadius => "gear_radius_m",
            Var::Stroke => "stroke_m",
            Var::PistonRadius => "piston_radius_m",
        }
    }

    /// The handout's symbol.
    pub const fn symbol(self) -> &'static str {
        match self {
            Var::TankLength => "L_t",
            Var::TankRadius => "r_o",
            Var::P0Gauge => "P0_gauge",
            Var::GearRadius => "r_g",
            Var::Stroke => "L_r",
            Var::PistonRadius => "r_p",
        }
    }

    /// The command-line flag of `trainsweep simulate`.
    pub const fn flag(self) -> &'static str {
        match self {
            Var::TankLength => "--tank-length",
            Var::TankRadius => "--tank-radius",
            Var::P0Gauge => "--pressure",
            Var::GearRadius => "--gear-radius",
            Var::Stroke => "--stroke",
            Var::PistonRadius => "--piston-radius",
        }
    }

    /// The unit.
    pub const fn unit(self) -> &'static str {
        match self {
            Var::P0Gauge => "Pa",
            _ => "m",
        }
    }

    /// Looks a variable up by its column name.
    pub fn from_name(name: &str) -> Option<Var> {
        Var::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// Tube material (Table 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Material {
    /// PVC, 1400 kg/m^3 by default.
    Pvc,
    /// Acrylic (PMMA), 1200 kg/m^3 by default.
    Acrylic,
    /// Galvanized steel, 7700 kg/m^3 by default.
    GalvanizedSteel,
    /// Stainless steel, 8000 kg/m^3 by default.
    StainlessSteel,
    /// Titanium, 4500 kg/m^3 by default.
    Titanium,
    /// Copper, 8940 kg/m^3 by default.
    Copper,
    /// Aluminum 6061, 2700 kg/m^3 by default.
    Aluminum6061,
}

impl Material {
    /// All seven, in Table 3 order.
    pub const ALL: [Material; 7] = [
        Material::Pvc,
        Material::Acrylic,
        Material::GalvanizedSteel,
        Material::StainlessSteel,
        Material::Titanium,
        Material::Copper,
        Material::Aluminum6061,
    ];

    /// Canonical name.
    pub const fn name(self) -> &'static str {
        match self {
            Material::Pvc => "pvc",
            Material::Acrylic => "acrylic",
            Material::GalvanizedSteel => "galvanized_steel",
            Material::StainlessSteel => "stainless_steel",
            Material::Titanium => "titanium",
            Material::Copper => "copper",
            Material::Aluminum6061 => "aluminum_6061",
        }
    }

    /// Position in [`Material::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    fn allowed() -> String {
        Material::ALL.map(|m| m.name()).join(", ")
    }
}

impl FromStr for Material {
    type Err = Error;

    /// Case-insensitive; spaces, hyphens and underscores are equivalent; common aliases accepted.
    ///
    /// ```
    /// use trainsweep::Material;
    /// assert_eq!("Stainless".parse::<Material>().unwrap(), Material::StainlessSteel);
    /// assert_eq!("aluminium".parse::<Material>().unwrap(), Material::Aluminum6061);
    /// assert!("wood".parse::<Material>().is_err());
    /// ```
    fn from_str(s: &str) -> Result<Self> {
        let key: String = s
            .trim()
            .chars()
            .filter(|c| !matches!(c, ' ' | '-' | '_'))
            .flat_map(char::to_lowercase)
            .collect();
        let m = match key.as_str() {
            "pvc" => Material::Pvc,
            "acrylic" | "pmma" | "plexiglass" | "perspex" => Material::Acrylic,
            "galvanizedsteel" | "galvanized" | "galvanisedsteel" | "galvanised" => {
                Material::GalvanizedSteel
            }
            "stainlesssteel" | "stainless" | "ss" | "inox" => Material::StainlessSteel,
            "titanium" | "ti" => Material::Titanium,
            "copper" | "cu" => Material::Copper,
            "aluminum6061" | "aluminium6061" | "aluminum" | "aluminium" | "al" | "al6061"
            | "6061" => Material::Aluminum6061,
            _ => {
                return Err(Error::UnknownName {
                    what: "material",
                    value: s.to_string(),
                    allowed: Material::allowed(),
                })
            }
        };
        Ok(m)
    }
}

impl fmt::Display for Material {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Material {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Material {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// Where the piston sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Placement {
    /// Behind the tank like a caboose: the lengths add up.
    Behind,
    /// Under the tank: the heights add up.
    Underneath,
}

impl Placement {
    /// Both placements.
    pub const ALL: [Placement; 2] = [Placement::Behind, Placement::Underneath];

    /// Canonical name.
    pub const fn name(self) -> &'static str {
        match self {
            Placement::Behind => "behind",
            Placement::Underneath => "underneath",
        }
    }
}

impl FromStr for Placement {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "behind" | "caboose" | "rear" => Ok(Placement::Behind),
            "underneath" | "under" | "below" => Ok(Placement::Underneath),
            _ => Err(Error::UnknownName {
                what: "placement",
                value: s.to_string(),
                allowed: "behind, underneath".into(),
            }),
        }
    }
}

impl fmt::Display for Placement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Placement {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Placement {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// One train design: the six variables, the material and the placement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Design {
    /// Tank length L_t (m).
    pub tank_length_m: f64,
    /// Tank outer radius r_o (m).
    pub tank_radius_m: f64,
    /// Initial gauge pressure of the tank P0_gauge (Pa).
    pub p0_gauge_pa: f64,
    /// Pinion gear radius r_g (m).
    pub gear_radius_m: f64,
    /// Piston stroke L_r (m).
    pub stroke_m: f64,
    /// Piston radius r_p (m).
    pub piston_radius_m: f64,
    /// Tube material; sets the tube's density.
    pub material: Material,
    /// Where the piston sits: behind or underneath the tank.
    pub placement: Placement,
}

impl Design {
    /// The handout's Table 4 initial guess: stainless steel, piston behind.
    pub const TABLE4: Design = Design {
        tank_length_m: 0.25,
        tank_radius_m: 0.115,
        p0_gauge_pa: 96_000.0,
        gear_radius_m: 0.005,
        stroke_m: 0.3,
        piston_radius_m: 0.032,
        material: Material::StainlessSteel,
        placement: Placement::Behind,
    };

    /// Builds a design from the six variables in [`Var::ALL`] order.
    pub fn from_array(x: [f64; 6], material: Material, placement: Placement) -> Self {
        Design {
            tank_length_m: x[0],
            tank_radius_m: x[1],
            p0_gauge_pa: x[2],
            gear_radius_m: x[3],
            stroke_m: x[4],
            piston_radius_m: x[5],
            material,
            placement,
        }
    }

    /// The six variables in [`Var::ALL`] order.
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.tank_length_m,
            self.tank_radius_m,
            self.p0_gauge_pa,
            self.gear_radius_m,
            self.stroke_m,
            self.piston_radius_m,
        ]
    }

    /// One variable.
    pub fn get(&self, var: Var) -> f64 {
        self.to_array()[var as usize]
    }

    /// Sets one variable.
    pub fn set(&mut self, var: Var, value: f64) {
        let mut x = self.to_array();
        x[var as usize] = value;
        *self = Design::from_array(x, self.material, self.placement);
    }

    /// Rejects values that are not finite and positive. `origin` prefixes the message (a file
    /// name, or empty for flags).
    pub fn check_values(&self, origin: &str) -> Result<()> {
        for var in Var::ALL {
            let v = self.get(var);
            if !v.is_finite() || v <= 0.0 {
                let what = if origin.is_empty() {
                    format!("{} ({})", var.flag(), var.name())
                } else {
                    format!("{origin}{}", var.name())
                };
                let r = Bounds::default().get(var);
                return Err(Error::InvalidValue {
                    what,
                    value: v.to_string(),
                    reason: format!(
                        "must be a finite number greater than 0; Table 2 allows {} ..= {} {}: \
                         give a value in that range, e.g. {}",
                        r.lo,
                        r.hi,
                        var.unit(),
                        Design::TABLE4.get(var)
                    ),
                });
            }
        }
        Ok(())
    }

    /// The first variable outside its bounds, as an error naming the variable, value and range.
    pub fn check_bounds(&self, bounds: &Bounds) -> Result<()> {
        for var in Var::ALL {
            let r = bounds.get(var);
            let v = self.get(var);
            if !r.contains(v) {
                return Err(Error::OutOfBounds {
                    name: var.name(),
                    value: v,
                    lo: r.lo,
                    hi: r.hi,
                    unit: var.unit(),
                    hint: ", or --allow-out-of-bounds to simulate it anyway",
                });
            }
        }
        Ok(())
    }

    /// Reads a design file: TOML with the six variables, `material` and `placement`.
    pub fn from_toml(path: &std::path::Path, text: &str) -> Result<Self> {
        let d: Design = toml::from_str(text).map_err(|e| Error::toml(path, text, &e))?;
        d.check_values(&format!("{}: ", path.display()))?;
        Ok(d)
    }

    /// Tube density for this design's material.
    pub fn density(&self, params: &Params) -> f64 {
        params.density_kg_m3.get(self.material)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn materials_parse_by_canonical_name_case_and_alias() {
        for m in Material::ALL {
            assert_eq!(m.name().parse::<Material>().unwrap(), m);
            assert_eq!(m.name().to_uppercase().parse::<Material>().unwrap(), m);
        }
        assert_eq!(
            "Galvanized Steel".parse::<Material>().unwrap(),
            Material::GalvanizedSteel
        );
        assert_eq!(
            "aluminum-6061".parse::<Material>().unwrap(),
            Material::Aluminum6061
        );
    }

    #[test]
    fn an_unknown_material_lists_the_valid_ones() {
        let msg = "wood".parse::<Material>().unwrap_err().to_string();
        assert_eq!(
            msg,
            "material = \"wood\" is not known; use one of: pvc, acrylic, galvanized_steel, \
             stainless_steel, titanium, copper, aluminum_6061"
        );
    }

    #[test]
    fn an_out_of_bounds_value_names_the_variable_and_range() {
        let mut d = Design::TABLE4;
        d.tank_radius_m = 0.3;
        let msg = d.check_bounds(&Bounds::default()).unwrap_err().to_string();
        assert_eq!(
            msg,
            "tank_radius_m = 0.3 is outside its allowed range 0.05 ..= 0.2 m; pass a value inside \
             the range, or --allow-out-of-bounds to simulate it anyway"
        );
    }

    #[test]
    fn set_and_get_address_the_same_variable() {
        let mut d = Design::TABLE4;
        for (i, var) in Var::ALL.into_iter().enumerate() {
            d.set(var, i as f64 + 1.0);
            assert_eq!(d.get(var), i as f64 + 1.0);
            assert_eq!(Var::from_name(var.name()), Some(var));
        }
    }
}
