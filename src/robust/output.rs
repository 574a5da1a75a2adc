//! What robust design shows and writes: the table of robust optima beside the nominal ones,
//! the trade-off table, the Monte Carlo shares and the `--json` array.
//!
//! The `--json` array has one object per material and placement:
//!
//! | key | meaning |
//! |---|---|
//! | `material`, `placement` | the group |
//! | `result` | `robust optimum`, or `no robust design` (the keys then describe the closest miss, `closest_miss` lists its worst-case violations) |
//! | `worst_t_finish_s` | the finish time at the slow corner: the largest over the box |
//! | `nominal_t_finish_s` | at the setting with the nominal coefficients |
//! | `tank_length_m` ... `piston_radius_m` | the six design variables; `p0_gauge_pa` is the gauge setting |
//! | `p0_gauge_psi` | the setting in psi |
//! | `p0_band_pa` | `[P_set - E, P_set + E]` |
//! | `worst_margins` | every constraint's worst-case margin (run margins at their corners) |
//! | `active` | binding worst-case constraints and bounds (`p0_gauge_pa=max` = band top at Table 2's bound) |
//! | `corners` | each corner's true pressure, coefficients, finish time and stop position |
//! | `nominal_optimum_t_finish_s` | the group's nominal optimum, when known |
//! | `check` | whether both uncertainty-aware local checks passed |
//! | `uncertainty` | the box: `gauge_error_psi`, `gauge_error_pa`, `rolling_resistance_rel`, `drag_rel`, `friction_rel` |
//! | `winner` | true for the fastest worst case |

use std::collections::BTreeMap;

use serde_json::{json, Map, Value};

use crate::refine::output::{no_candidates, t6};
use crate::view::json::{evaluation_keys, object, VARS};
use crate::view::Table;

use super::montecarlo::MonteCarlo;
use super::tradeoff::{TradeOff, TradeOffAxis};
use super::{Corner, RobustDesign, RobustGroup, RobustReport, PSI_PA};

/// `72.10 kPa (10.46 psi)`.
pub fn kpa_psi(pa: f64) -> String {
    format!("{:.2} kPa ({:.2} psi)", pa / 1e3, pa / PSI_PA)
}

/// The worst-case design of a group: the optimum, else the closest miss.
fn reported(g: &RobustGroup) -> Option<&RobustDesign> {
    g.optimum.as_ref().or(g.closest_miss.as_ref())
}

/// The keys of one corner's run.
const CORNER_KEYS: [&str; 5] = [
    "p0_gauge_pa",
    "t_finish_s",
    "x_stop_m",
    "max_traction_n",
    "traction_limit_n",
];

/// The JSON object of one robust design (no group keys), or of the box alone without one.
fn design_json(r: Option<&RobustDesign>, unc: &super::Uncertainty) -> Map<String, Value> {
    let Some(r) = r else {
        return Map::from_iter([("uncertainty".into(), json!(unc))]);
    };
    let e = &r.eval;
    let corner = |c: Corner| (c.name(), evaluation_keys(r.corners.get(c), CORNER_KEYS));
    let mut doc = object(json!({
        "worst_t_finish_s": r.worst_t_finish_s(),
        "nominal_t_finish_s": r.nominal_t_finish_s(),
        "p0_gauge_psi": r.setting_pa() / PSI_PA,
        "p0_band_pa": [r.band.lo, r.band.hi],
        "worst_margins": e.margins,
        "corners": BTreeMap::from(Corner::ALL.map(corner)),
        "uncertainty": unc,
    }));
    doc.extend(evaluation_keys(e, VARS.into_iter().chain(["mass_kg"])));
    doc
}

/// The `--json` array (see the module docs).
pub fn json_array(report: &RobustReport) -> Value {
    let group = |(i, g): (usize, &RobustGroup)| {
        let r = reported(g);
        let mut doc = design_json(r, &report.uncertainty);
        doc.extend(object(json!({
            "material": g.material,
            "placement": g.placement,
            "result": if g.optimum.is_some() { "robust optimum" } else { "no robust design" },
            "active": g.active,
            "nominal_optimum_t_finish_s": g.nominal_optimum.and_then(|e| e.outcome.t_finish_s),
            "check": g.check_passed(),
            "winner": report.winner == Some(i),
        })));
        if let Some(r) = r.filter(|_| g.optimum.is_none()) {
            doc.insert("closest_miss".into(), json!(r.eval.violations));
        }
        Value::Object(doc)
    };
    report.groups.iter().enumerate().map(group).collect()
}

/// The robust optimum of every group beside the nominal optimum.
pub fn summary_table(report: &RobustReport) -> Table {
    let mut t = Table::new(&[
        "material",
        "piston",
        "worst t_finish s",
        "nominal t s",
        "nominal optimum s",
        "cost s",
        "setting kPa",
        "setting psi",
        "band kPa",
        "L_t m",
        "r_o m",
        "r_g mm",
        "L_r m",
        "r_p mm",
        "active (worst case)",
        "check",
    ]);
    for c in [2, 3, 4, 5, 6, 7, 9, 10, 11, 12, 13] {
        t = t.right_align(c);
    }
    for (i, g) in report.groups.iter().enumerate() {
        let nominal_opt = g.nominal_optimum.and_then(|e| e.outcome.t_finish_s);
        let Some(r) = reported(g) else {
            no_candidates(&mut t, g.material, g.placement);
            continue;
        };
        let d = &r.eval.design;
        let worst = match g.optimum {
            Some(_) => {
                let star = if report.winner == Some(i) { " *" } else { "" };
                format!("{}{star}", t6(r.worst_t_finish_s()))
            }
            None => "no robust design".into(),
        };
        let cost = match (g.worst_t_finish_s(), nominal_opt) {
            (Some(w), Some(n)) => format!("{:+.6}", w - n),
            _ => "-".into(),
        };
        let active = if g.optimum.is_some() {
            g.active
                .iter()
                .map(|a| a.short_label())
                .collect::<Vec<_>>()
                .join(", ")
        } else {
            format!("closest miss: {}", r.eval.violations.names().join(", "))
        };
        t.row([
            g.material.name().to_string(),
            g.placement.name().to_string(),
            worst,
            // A closest miss's own finish time would read as a time this group can reach.
            t6(r.nominal_t_finish_s().filter(|_| g.optimum.is_some())),
            t6(nominal_opt),
            cost,
            format!("{:.3}", r.setting_pa() / 1e3),
            format!("{:.3}", r.setting_pa() / PSI_PA),
            format!("{:.2} .. {:.2}", r.band.lo / 1e3, r.band.hi / 1e3),
            format!("{:.6}", d.tank_length_m),
            format!("{:.6}", d.tank_radius_m),
            format!("{:.5}", d.gear_radius_m * 1e3),
            format!("{:.6}", d.stroke_m),
            format!("{:.5}", d.piston_radius_m * 1e3),
            active,
            if g.optimum.is_none() {
                "-".into()
            } else if g.check_passed() {
                "pass".into()
            } else {
                "FAIL".into()
            },
        ]);
    }
    t
}

/// The corners of one robust design: true pressure, coefficients, finish and stop.
pub fn corner_table(r: &RobustDesign, model: &super::RobustModel) -> Table {
    let mut t = Table::new(&[
        "corner",
        "P0 kPa",
        "C_r",
        "C_d",
        "mu_s",
        "t_finish s",
        "x_stop m",
        "traction N",
        "limit N",
        "decides",
    ]);
    for c in 1..9 {
        t = t.right_align(c);
    }
    for c in Corner::ALL {
        let e = r.corners.get(c);
        let q = model.corner_params(c);
        let decides = match c {
            Corner::Slow => "finish line, worst finish time",
            Corner::Far => "end of the track",
            Corner::Slip => "wheel slip",
        };
        t.row([
            c.name().to_string(),
            format!("{:.3}", e.design.p0_gauge_pa / 1e3),
            format!("{:.4}", q.rolling_resistance),
            format!("{:.3}", q.drag_coefficient),
            format!("{:.3}", q.static_friction),
            t6(e.outcome.t_finish_s),
            format!("{:.6}", e.outcome.x_stop_m),
            format!("{:.4}", e.outcome.max_traction_n),
            format!("{:.4}", e.derived.traction_limit_n),
            decides.to_string(),
        ]);
    }
    t
}

/// The trade-off as a table: one row per point.
pub fn tradeoff_table(tr: &TradeOff) -> Table {
    let mut t = Table::new(&[
        "varied",
        "error",
        "worst t_finish s",
        "nominal t s",
        "setting kPa",
        "L_t m",
        "r_o m",
        "r_g mm",
        "L_r m",
        "r_p mm",
    ]);
    for c in 1..10 {
        t = t.right_align(c);
    }
    for pt in &tr.points {
        let (varied, err) = match pt.axis {
            TradeOffAxis::Gauge => ("gauge", format!("±{:.1} psi", pt.value)),
            TradeOffAxis::RollingResistance => ("C_r", format!("±{:.0} %", 100.0 * pt.value)),
        };
        match &pt.optimum {
            Some(o) => {
                let d = &o.eval.design;
                t.row([
                    varied.to_string(),
                    err,
                    t6(o.worst_t_finish_s()),
                    t6(o.nominal_t_finish_s()),
                    format!("{:.3}", o.setting_pa() / 1e3),
                    format!("{:.6}", d.tank_length_m),
                    format!("{:.6}", d.tank_radius_m),
                    format!("{:.5}", d.gear_radius_m * 1e3),
                    format!("{:.6}", d.stroke_m),
                    format!("{:.5}", d.piston_radius_m * 1e3),
                ]);
            }
            None => t.row([
                varied.to_string(),
                err,
                if pt.ran {
                    "no robust design".to_string()
                } else {
                    "none (a smaller error has none)".to_string()
                },
            ]),
        }
    }
    t
}

/// The trade-off as CSV: `axis,value,worst_t_finish_s,nominal_t_finish_s,setting_pa,` then the
/// six variables (empty cells where no design survives).
pub fn tradeoff_csv(tr: &TradeOff) -> String {
    let mut s = String::from(
        "axis,value,ran,worst_t_finish_s,nominal_t_finish_s,setting_pa,tank_length_m,\
         tank_radius_m,gear_radius_m,stroke_m,piston_radius_m\n",
    );
    for pt in &tr.points {
        s.push_str(&format!("{},{},{}", pt.axis.name(), pt.value, pt.ran));
        match &pt.optimum {
            Some(o) => {
                let d = &o.eval.design;
                s.push_str(&format!(
                    ",{},{},{},{},{},{},{},{}\n",
                    o.worst_t_finish_s()
                        .map_or(String::new(), |t| t.to_string()),
                    o.nominal_t_finish_s()
                        .map_or(String::new(), |t| t.to_string()),
                    d.p0_gauge_pa,
                    d.tank_length_m,
                    d.tank_radius_m,
                    d.gear_radius_m,
                    d.stroke_m,
                    d.piston_radius_m
                ));
            }
            None => s.push_str(",,,,,,,,\n"),
        }
    }
    s
}

/// The trade-off as JSON.
pub fn tradeoff_json(tr: &TradeOff) -> Value {
    let point = |pt: &super::TradeOffPoint| {
        let mut doc = design_json(pt.optimum.as_ref(), &pt.uncertainty);
        doc.extend(object(json!({
            "axis": pt.axis.name(),
            "value": pt.value,
            "ran": pt.ran,
            "result": if pt.optimum.is_some() { "robust optimum" } else { "no robust design" },
        })));
        if pt.optimum.is_some() {
            doc.insert("check".into(), json!(pt.check_passed));
        }
        Value::Object(doc)
    };
    json!({
        "material": tr.material,
        "placement": tr.placement,
        "base_uncertainty": tr.base,
        "points": tr.points.iter().map(point).collect::<Vec<_>>(),
    })
}

/// The Monte Carlo results as a table: one row per design.
pub fn montecarlo_table(rows: &[(&str, &MonteCarlo)]) -> Table {
    let mut t = Table::new(&[
        "design",
        "setting kPa",
        "draws",
        "legal runs",
        "share",
        "outside Table 2",
        "broken rules (draws)",
        "t_finish range s",
    ]);
    for c in 1..6 {
        t = t.right_align(c);
    }
    for (name, mc) in rows {
        let broken = if mc.violated.is_empty() {
            "none".to_string()
        } else {
            mc.violated
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        t.row([
            name.to_string(),
            format!("{:.3}", mc.setting_pa / 1e3),
            mc.draws.to_string(),
            mc.legal.to_string(),
            format!("{:.3} %", 100.0 * mc.share),
            mc.outside_table2.to_string(),
            broken,
            format!("{} .. {}", t6(mc.t_finish_min_s), t6(mc.t_finish_max_s)),
        ]);
    }
    t
}
