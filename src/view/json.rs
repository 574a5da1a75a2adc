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

use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::Value;

use crate::model::{Constraint, Var};
use crate::sim::{CoastMethod, Evaluation, SimOptions};

/// The name of a coast method as the CLI spells it.
pub fn coast_name(c: CoastMethod) -> &'static str {
    match c {
        CoastMethod::ClosedForm => "closed-form",
        CoastMethod::Rk4 => "rk4",
    }
}

/// A number field of a `Serialize` struct: `null` when not finite, as every JSON document
/// of trainsweep writes a number.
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
    let doc = EvaluationJson {
        feasible: e.feasible(),
        status: o.status.name(),
        violations: e.violations.names(),
        margins: Constraint::ALL
            .map(|c| (c.name(), Num(e.margins.get(c))))
            .into(),
        t_finish_s: num_opt(o.t_finish_s),
        x_stop_m: Num(o.x_stop_m),
        t_stop_s: Num(o.t_stop_s),
        v_max_m_s: Num(o.v_max_m_s),
        t_thrust_end_s: num_opt(o.t_thrust_end_s),
        v_thrust_end_m_s: num_opt(o.v_thrust_end_m_s),
        mass_kg: Num(dv.mass_kg),
        tube_mass_kg: Num(dv.tube_mass_kg),
        piston_mass_kg: Num(dv.piston_mass_kg),
        piston_length_m: Num(dv.piston_length_m),
        tank_volume_m3: Num(dv.tank_volume_m3),
        inner_radius_m: Num(dv.inner_radius_m),
        frontal_area_m2: Num(dv.frontal_area_m2),
        piston_area_m2: Num(dv.piston_area_m2),
        gear_ratio: Num(dv.gear_ratio),
        thrust_length_m: Num(dv.thrust_length_m),
        p0_abs_pa: Num(dv.p0_abs_pa),
        train_height_m: Num(dv.height_m),
        train_width_m: Num(dv.width_m),
        train_length_m: Num(dv.length_m),
        max_traction_n: Num(o.max_traction_n),
        traction_limit_n: Num(dv.traction_limit_n),
        p0_gauge_max_pa: Num(dv.p0_gauge_max_pa),
        vars: Var::ALL.map(|v| (v.name(), Num(d.get(v)))).into(),
        material: d.material.name(),
        placement: d.placement.name(),
        design: d,
        dt_s: Num(opts.dt_s),
        coast: coast_name(opts.coast),
        steps: o.steps,
    };
    serde_json::to_value(doc).unwrap_or(Value::Null)
}

/// The object [`evaluation_json`] builds; turned into a [`Value`], its keys are in alphabetical
/// order.
#[derive(Serialize)]
struct EvaluationJson<'a> {
    feasible: bool,
    status: &'static str,
    violations: Vec<&'static str>,
    margins: BTreeMap<&'static str, Num>,
    t_finish_s: Option<Num>,
    x_stop_m: Num,
    t_stop_s: Num,
    v_max_m_s: Num,
    t_thrust_end_s: Option<Num>,
    v_thrust_end_m_s: Option<Num>,
    mass_kg: Num,
    tube_mass_kg: Num,
    piston_mass_kg: Num,
    piston_length_m: Num,
    tank_volume_m3: Num,
    inner_radius_m: Num,
    frontal_area_m2: Num,
    piston_area_m2: Num,
    gear_ratio: Num,
    thrust_length_m: Num,
    p0_abs_pa: Num,
    train_height_m: Num,
    train_width_m: Num,
    train_length_m: Num,
    max_traction_n: Num,
    traction_limit_n: Num,
    p0_gauge_max_pa: Num,
    /// The six design variables by their Parquet names.
    #[serde(flatten)]
    vars: BTreeMap<&'static str, Num>,
    material: &'static str,
    placement: &'static str,
    /// The design again as a `--design` file's fields.
    design: &'a crate::model::Design,
    dt_s: Num,
    coast: &'static str,
    steps: u32,
}

#[cfg(test)]
mod tests {
    #[allow(unused_imports)]
    use super::*;

    /// The module by example.
    #[test]
    fn example_module() {
        use crate::{evaluate, view::evaluation_json, Design, Params, SimOptions};
        let opts = SimOptions::default();
        let e = evaluate(&Params::default(), &Design::TABLE4, &opts);
        let j = evaluation_json(&e, &opts);
        assert_eq!(j["feasible"], false);
        assert_eq!(
            j["violations"],
            serde_json::json!(["height", "width", "wheel_slip"])
        );
        assert!((j["t_finish_s"].as_f64().unwrap() - 5.572101).abs() < 1e-6);
        let back: Design = serde_json::from_value(j["design"].clone()).unwrap();
        assert_eq!(back, Design::TABLE4);
    }
}
