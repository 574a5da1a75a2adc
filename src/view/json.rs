//! One JSON object per evaluated design, for `--json` output and `result.json` files.
//!
//! Keys carry their units (`t_finish_s`, `mass_kg`, `p0_gauge_max_pa`), matching the Parquet
//! columns. Absent values (no finish, no end of thrust) and non-finite numbers are `null`.
//!
//! | key | meaning |
//! |---|---|
//! | `feasible`, `status`, `violations` | verdict, how the run ended (`ok`, `no_start`, `stall`, `step_limit`), violated constraint names in report order |
//! | `margins` | every constraint's margin by name (positive or zero = satisfied) |
//! | `t_finish_s`, `x_stop_m`, `t_stop_s`, `v_max_m_s`, `t_thrust_end_s`, `v_thrust_end_m_s` | the race |
//! | `mass_kg`, `tank_volume_m3`, `train_height_m`, `train_width_m`, `train_length_m`, ... | derived quantities |
//! | `max_traction_n`, `traction_limit_n`, `p0_gauge_max_pa` | wheel slip |
//! | `tank_length_m` ... `piston_radius_m`, `material`, `placement` | the design, flat |
//! | `design` | the design again as a `--design` file's fields (round-trips into [`Design`](crate::Design)) |
//! | `dt_s`, `coast`, `steps` | how it was integrated |
//!
//! ```
//! use trainsweep::{evaluate, view::evaluation_json, Design, Params, SimOptions};
//! let opts = SimOptions::default();
//! let e = evaluate(&Params::default(), &Design::TABLE4, &opts);
//! let j = evaluation_json(&e, &opts);
//! assert_eq!(j["feasible"], false);
//! assert_eq!(j["violations"], serde_json::json!(["height", "width", "wheel_slip"]));
//! assert!((j["t_finish_s"].as_f64().unwrap() - 5.572101).abs() < 1e-6);
//! let back: Design = serde_json::from_value(j["design"].clone()).unwrap();
//! assert_eq!(back, Design::TABLE4);
//! ```

use serde_json::{json, Map, Value};

use crate::model::{Constraint, Var};
use crate::sim::{CoastMethod, Evaluation, SimOptions};

/// The name of a coast method as the CLI spells it.
pub fn coast_name(c: CoastMethod) -> &'static str {
    match c {
        CoastMethod::ClosedForm => "closed-form",
        CoastMethod::Rk4 => "rk4",
    }
}

/// A finite number, or `null`: how every JSON document of trainsweep writes a number.
pub fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// [`num`] of a value that may be absent (`null`).
pub fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, num)
}

/// A number field of a `Serialize` struct, written as [`num`] writes it (`null` when not
/// finite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl serde::Serialize for Num {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f64(self.0)
        } else {
            s.serialize_none()
        }
    }
}

/// An optional number field (`null` when absent or not finite).
pub fn num_opt(v: Option<f64>) -> Option<Num> {
    v.map(Num)
}

/// The evaluation as one JSON object (see the module docs for the keys).
pub fn evaluation_json(e: &Evaluation, opts: &SimOptions) -> Value {
    let d = &e.design;
    let dv = &e.derived;
    let o = &e.outcome;
    let mut margins = Map::new();
    for c in Constraint::ALL {
        margins.insert(c.name().into(), num(e.margins.get(c)));
    }
    let mut obj = Map::new();
    let mut put = |k: &str, v: Value| {
        obj.insert(k.into(), v);
    };
    put("feasible", json!(e.feasible()));
    put("status", json!(o.status.name()));
    put("violations", json!(e.violations.names()));
    put("margins", Value::Object(margins));
    put("t_finish_s", opt(o.t_finish_s));
    put("x_stop_m", num(o.x_stop_m));
    put("t_stop_s", num(o.t_stop_s));
    put("v_max_m_s", num(o.v_max_m_s));
    put("t_thrust_end_s", opt(o.t_thrust_end_s));
    put("v_thrust_end_m_s", opt(o.v_thrust_end_m_s));
    put("mass_kg", num(dv.mass_kg));
    put("tube_mass_kg", num(dv.tube_mass_kg));
    put("piston_mass_kg", num(dv.piston_mass_kg));
    put("piston_length_m", num(dv.piston_length_m));
    put("tank_volume_m3", num(dv.tank_volume_m3));
    put("inner_radius_m", num(dv.inner_radius_m));
    put("frontal_area_m2", num(dv.frontal_area_m2));
    put("piston_area_m2", num(dv.piston_area_m2));
    put("gear_ratio", num(dv.gear_ratio));
    put("thrust_length_m", num(dv.thrust_length_m));
    put("p0_abs_pa", num(dv.p0_abs_pa));
    put("train_height_m", num(dv.height_m));
    put("train_width_m", num(dv.width_m));
    put("train_length_m", num(dv.length_m));
    put("max_traction_n", num(o.max_traction_n));
    put("traction_limit_n", num(dv.traction_limit_n));
    put("p0_gauge_max_pa", num(dv.p0_gauge_max_pa));
    for var in Var::ALL {
        put(var.name(), num(d.get(var)));
    }
    put("material", json!(d.material.name()));
    put("placement", json!(d.placement.name()));
    put("design", serde_json::to_value(d).unwrap_or(Value::Null));
    put("dt_s", num(opts.dt_s));
    put("coast", json!(coast_name(opts.coast)));
    put("steps", json!(o.steps));
    Value::Object(obj)
}
