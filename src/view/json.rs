//! One JSON object per evaluated design, for `--json` output and `result.json` files.
//!
//! Keys carry their units (`t_finish_s`, `mass_kg`, `p0_gauge_max_pa`), matching the Parquet
//! columns. Absent values (no finish, no end of thrust) and non-finite numbers are `null` (as
//! `serde_json` writes a non-finite `f64` in every document of trainsweep).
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

use serde::Serialize;
use serde_json::{Map, Value};

use crate::model::{Design, Var};
use crate::sim::{Evaluation, SimOptions};

/// The keys of the six design variables, in [`Var::ALL`] order.
pub(crate) const VARS: [&str; 6] = [
    Var::TankLength.name(),
    Var::TankRadius.name(),
    Var::P0Gauge.name(),
    Var::GearRadius.name(),
    Var::Stroke.name(),
    Var::PistonRadius.name(),
];

/// The object a document's [`json!`](serde_json::json) built (empty for anything else).
pub(crate) fn object(v: Value) -> Map<String, Value> {
    match v {
        Value::Object(o) => o,
        _ => Map::new(),
    }
}

/// An evaluation's object: its own keys (see [`Evaluation`]), its verdict, the design again
/// and, for [`evaluation_json`], how it was integrated.
#[derive(Serialize)]
struct Evaluated<'a> {
    #[serde(flatten)]
    eval: &'a Evaluation,
    feasible: bool,
    design: &'a Design,
    #[serde(flatten)]
    sim: Option<&'a SimOptions>,
}

/// [`Evaluated`] as a JSON value.
fn evaluated(e: &Evaluation, sim: Option<&SimOptions>) -> Value {
    let doc = Evaluated {
        eval: e,
        feasible: e.feasible(),
        design: &e.design,
        sim,
    };
    serde_json::to_value(doc).unwrap_or(Value::Null)
}

/// The evaluation as one JSON object (see the module docs for the keys).
pub fn evaluation_json(e: &Evaluation, opts: &SimOptions) -> Value {
    evaluated(e, Some(opts))
}

/// Some keys of [`evaluation_json`]'s object (not `dt_s` nor `coast`), for the documents that
/// report a design in brief.
pub(crate) fn evaluation_keys<'k>(
    e: &Evaluation,
    keys: impl IntoIterator<Item = &'k str>,
) -> Map<String, Value> {
    let Value::Object(mut all) = evaluated(e, None) else {
        return Map::new();
    };
    keys.into_iter()
        .filter_map(|k| all.remove_entry(k))
        .collect()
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
