//! What a refinement shows and writes: the summary table, the handout's item-5 table per
//! material and placement (with t_finish, x_stop and the active constraints), the margins,
//! the comparison with the sweep and with the handout's recipe, the `--json` array and the CSV
//! of every refined candidate.
//!
//! The `--json` array has one object per material and placement:
//!
//! | key | meaning |
//! |---|---|
//! | `material`, `placement` | the group |
//! | `result` | `optimum`, or `no feasible design found` (the other keys then describe the closest miss) |
//! | `feasible`, `violations` | verdict of the reported design |
//! | `t_finish_s`, `x_stop_m`, `t_stop_s`, `v_max_m_s`, `mass_kg` | its race and mass |
//! | `tank_length_m` ... `piston_radius_m` | the six design variables (Parquet column names) |
//! | `margins` | every constraint's margin by name (positive or zero = satisfied) |
//! | `active` | binding constraints and bounds (`track_end`, `p0_gauge_pa=max`, ...) |
//! | `pressure_limit` | what stops the pressure rising: `upper_bound`, `wheel_slip` or `track_end` (the first that binds; `active` lists them all), `slack` when nothing does, `none_wheel_slip` or `none_track_end` when no pressure is admissible |
//! | `sweep_best_t_finish_s`, `improvement_s` | the best sweep sample and how much faster the optimum is |
//! | `starts`, `starts_on_optimum_corner`, `corners` | candidates searched, how many of them Nelder-Mead took to the optimum's corner (active set), and how many distinct corners they reached |
//! | `kernel_evals` | kernel evaluations used by the refinement of this group |
//! | `check`, `reduced_check` | the two local checks (uniform samples; samples at their best pressure): `samples`, `feasible`, `best_t_finish_s`, `gain_s`, `passed`, `half_width`, `tolerance_s`, `kernel_evals` |
//! | `check_restarts` | refinements restarted from a faster design a check found |
//! | `winner` | true for the overall fastest |

use std::fmt::Write as _;

use serde_json::{json, Value};

use crate::model::{Constraint, Material, Params, Placement, Var};
use crate::sim::Evaluation;
use crate::view::json::{evaluation_keys, object, VARS};
use crate::view::{constraint_table, fixed, fmt_sig, results_table, Table};

use super::{GroupResult, HandoutRun, RefineReport, Refined};

/// A time in seconds with six decimals, `-` when absent.
pub(crate) fn t6(v: Option<f64>) -> String {
    fixed(v, 6)
}

/// The summary row of a group without candidates.
pub(crate) fn no_candidates(t: &mut Table, m: Material, pl: Placement) {
    t.row([m.name(), pl.name(), "no candidates"].map(String::from));
}

/// The active constraints of a group as one comma-separated cell.
pub fn active_label(g: &GroupResult) -> String {
    if g.active.is_empty() {
        return "-".into();
    }
    g.active
        .iter()
        .map(|a| a.short_label())
        .collect::<Vec<_>>()
        .join(", ")
}

/// How many of a group's starts Nelder-Mead took to the corner (active set) of the optimum.
pub fn starts_on_corner(g: &GroupResult) -> usize {
    let Some(b) = g.best else { return 0 };
    let corner = &g.refined[b].corner;
    g.refined.iter().filter(|r| &r.corner == corner).count()
}

/// How many distinct corners (active sets) the feasible search results of a group reached.
pub fn corners(g: &GroupResult) -> usize {
    let mut seen: Vec<&Vec<super::Active>> = Vec::new();
    for r in &g.refined {
        if r.search_eval.feasible() && !seen.contains(&&r.corner) {
            seen.push(&r.corner);
        }
    }
    seen.len()
}

/// The reported design of a group: its optimum, or its closest miss.
pub fn reported(g: &GroupResult) -> Option<&Refined> {
    g.best.or(g.closest_miss).map(|i| &g.refined[i])
}

/// One row per material and placement: time, stop, design, active constraints, comparison.
pub fn summary_table(report: &RefineReport) -> Table {
    let mut t = Table::new(&[
        "material",
        "piston",
        "t_finish s",
        "x_stop m",
        "P0 kPa",
        "L_t m",
        "r_o m",
        "r_g mm",
        "L_r m",
        "r_p mm",
        "mass kg",
        "active constraints",
        "sweep best s",
        "gain s",
        "starts",
        "corners",
        "check",
    ]);
    for c in [2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 13, 14, 15] {
        t = t.right_align(c);
    }
    for (i, g) in report.groups.iter().enumerate() {
        let sweep = t6(g.best_sample.and_then(|c| c.t_finish_s));
        let Some(r) = reported(g) else {
            no_candidates(&mut t, g.material, g.placement);
            continue;
        };
        let e = &r.eval;
        let d = &e.design;
        let time = match (g.best, e.outcome.t_finish_s) {
            (Some(_), Some(t)) => {
                let star = if report.winner == Some(i) { " *" } else { "" };
                format!("{t:.6}{star}")
            }
            _ => "no feasible".into(),
        };
        let active = if g.best.is_some() {
            active_label(g)
        } else {
            format!("closest miss: {}", e.violations.names().join(", "))
        };
        let check = match (g.check, g.reduced_check) {
            (Some(c), Some(r)) if c.passed && r.passed => "pass".to_string(),
            (Some(c), Some(r)) => format!("FAIL ({:.1e} s)", c.gain_s.max(r.gain_s)),
            _ => "-".into(),
        };
        t.row([
            g.material.name().to_string(),
            g.placement.name().to_string(),
            time,
            format!("{:.6}", e.outcome.x_stop_m),
            format!("{:.4}", d.p0_gauge_pa / 1e3),
            format!("{:.6}", d.tank_length_m),
            format!("{:.6}", d.tank_radius_m),
            format!("{:.5}", d.gear_radius_m * 1e3),
            format!("{:.6}", d.stroke_m),
            format!("{:.5}", d.piston_radius_m * 1e3),
            format!("{:.5}", e.derived.mass_kg),
            active,
            sweep,
            g.improvement_s()
                .map_or_else(|| "-".into(), |x| format!("{x:.6}")),
            g.refined.len().to_string(),
            corners(g).to_string(),
            check,
        ]);
    }
    t
}

/// The handout's item-5 table of one design plus its finish time, stop position and active
/// constraints.
pub fn design_table(g: &GroupResult, e: &Evaluation) -> Table {
    let mut t = results_table(e);
    t.row([
        "time to cross the finish line",
        "t_finish",
        &t6(e.outcome.t_finish_s),
        "s",
    ]);
    t.row([
        "stop position",
        "x_stop",
        &format!("{:.6}", e.outcome.x_stop_m),
        "m",
    ]);
    let active = if g.best.is_some() {
        active_label(g)
    } else {
        "-".into()
    };
    t.row(["active constraints", "-", &active, "-"]);
    t
}

/// The comparison with the handout's recipe: one row per run, and ours.
pub fn handout_table(report: &RefineReport) -> Table {
    let mut t = Table::new(&[
        "method",
        "start",
        "t_finish s",
        "feasible",
        "violations",
        "kernel evals",
    ])
    .right_align(2)
    .right_align(5);
    for h in &report.handout {
        row_handout(&mut t, h);
    }
    let ss = report
        .groups
        .iter()
        .find(|g| g.material == Material::StainlessSteel && g.placement == Placement::Behind);
    if let Some(g) = ss {
        if let Some(e) = g.optimum() {
            t.row([
                format!("this refinement ({})", report.method.name()),
                format!("{} starts", g.refined.len()),
                t6(e.outcome.t_finish_s),
                "yes".into(),
                "-".into(),
                g.kernel_evals().to_string(),
            ]);
        }
    }
    t
}

fn row_handout(t: &mut Table, h: &HandoutRun) {
    let e = &h.result;
    t.row([
        "handout recipe (flat 100 s penalty)".to_string(),
        h.start_label.clone(),
        t6(e.outcome.t_finish_s),
        if e.feasible() { "yes" } else { "NO" }.to_string(),
        if e.feasible() {
            "-".into()
        } else {
            e.violations.names().join(", ")
        },
        h.evals.to_string(),
    ]);
}

/// The whole human report: summary, comparison, and per material and placement the item-5
/// table and the margins. With `all_groups` false only the winner gets its tables.
pub fn text_report(report: &RefineReport, p: &Params, all_groups: bool) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Refinement ({} method, top {} candidates per material and placement)\n",
        report.method.name(),
        report.top_k
    );
    s.push_str(&summary_table(report).render());
    let _ = writeln!(
        s,
        "\n* overall winner. starts: sweep candidates, exploration corners and cross-seeds \
         searched; corners: distinct sets of active constraints their searches ended on (the \
         best of each is polished). check: no feasible design among {} in a box of ±{} % of \
         each range around the optimum, nor among {} more set to their best pressure, is faster \
         by more than {:e} s.",
        report.options.check.samples.max(77),
        fmt_sig(report.options.check.half_width * 100.0, 3),
        report.options.check.reduced_samples.max(77),
        report.options.check.tolerance_s
    );
    for g in &report.groups {
        if g.best.is_none() {
            if let Some(r) = reported(g) {
                let _ = writeln!(
                    s,
                    "{} {}: no feasible design found; closest miss violates {} (normalised \
                     violation {:.3e})",
                    g.material,
                    g.placement,
                    r.eval.violations.names().join(", "),
                    super::objective::violation(p, &r.eval)
                );
            }
        }
    }
    if let (Some(w), Some(e)) = (report.winner, report.winner()) {
        let g = &report.groups[w];
        let _ = writeln!(
            s,
            "\nWinner: {} with the piston {}, t_finish = {:.6} s",
            g.material,
            g.placement,
            e.outcome.t_finish_s.unwrap_or(f64::NAN)
        );
        if let Some(c) = report.best_sample() {
            let ts = c.t_finish_s.unwrap_or(f64::NAN);
            let _ = writeln!(
                s,
                "The sweep's best sample ({} {}, {}) finishes in {:.6} s: refinement is {:.6} s \
                 faster.",
                c.design.material,
                c.design.placement,
                c.source.label(),
                ts,
                ts - e.outcome.t_finish_s.unwrap_or(f64::NAN)
            );
        }
    }
    let _ = writeln!(
        s,
        "Kernel evaluations: {} for the refinement, {} for the local checks.",
        report.kernel_evals(),
        report.check_evals()
    );
    if !report.handout.is_empty() {
        let _ = writeln!(
            s,
            "\nThe handout's recipe beside this refinement (stainless steel, piston behind)"
        );
        s.push_str(&handout_table(report).render());
    }
    for (i, g) in report.groups.iter().enumerate() {
        if !all_groups && report.winner != Some(i) {
            continue;
        }
        let Some(r) = reported(g) else { continue };
        let what = if g.best.is_some() {
            if report.winner == Some(i) {
                "optimum (overall winner)"
            } else {
                "optimum"
            }
        } else {
            "no feasible design found; closest miss"
        };
        let _ = writeln!(s, "\n{}, piston {}: {what}", g.material, g.placement);
        s.push_str(&design_table(g, &r.eval).render());
        let _ = writeln!(s, "\nMargins (>= 0 passes; gear needs > 0)");
        s.push_str(&constraint_table(&r.eval, p).render());
    }
    s
}

/// The `--json` array: one object per material and placement (see the module docs).
pub fn json_array(report: &RefineReport) -> Value {
    let group = |(i, g): (usize, &GroupResult)| group_json(g, report.winner == Some(i));
    report.groups.iter().enumerate().map(group).collect()
}

/// The keys of a group's reported design besides the six variables.
const DESIGN_KEYS: [&str; 8] = [
    "feasible",
    "violations",
    "t_finish_s",
    "x_stop_m",
    "t_stop_s",
    "v_max_m_s",
    "mass_kg",
    "margins",
];

/// One group of the `--json` array.
fn group_json(g: &GroupResult, winner: bool) -> Value {
    let mut doc = object(json!({
        "material": g.material,
        "placement": g.placement,
        "result": if g.best.is_some() { "optimum" } else { "no feasible design found" },
        "sweep_best_t_finish_s": g.best_sample.and_then(|c| c.t_finish_s),
        "improvement_s": g.improvement_s(),
        "starts": g.refined.len(),
        "starts_on_optimum_corner": starts_on_corner(g),
        "corners": corners(g),
        "kernel_evals": g.kernel_evals(),
        "check": g.check,
        "check_restarts": g.check_restarts,
        "reduced_check": g.reduced_check,
        "winner": winner,
    }));
    if let Some(r) = reported(g) {
        doc.extend(evaluation_keys(
            &r.eval,
            DESIGN_KEYS.into_iter().chain(VARS),
        ));
        doc.insert("active".into(), json!(g.active));
        doc.insert("pressure_limit".into(), json!(r.pressure_limit));
    }
    Value::Object(doc)
}

/// Everything in one JSON object: method, options, per-group results, winner, comparisons.
pub fn report_json(report: &RefineReport) -> Value {
    let winner = report.winner.map(|i| &report.groups[i]).map(
        |g| json!({"material": g.material, "placement": g.placement, "t_finish_s": g.t_finish_s()}),
    );
    let sweep_best = report.best_sample().map(|c| {
        json!({
            "material": c.design.material,
            "placement": c.design.placement,
            "source": c.source.label(),
            "t_finish_s": c.t_finish_s,
        })
    });
    json!({
        "method": report.method,
        "top_k": report.top_k,
        "groups": json_array(report),
        "winner": winner,
        "sweep_best": sweep_best,
        "handout": report.handout,
        "kernel_evals": report.kernel_evals(),
        "check_evals": report.check_evals(),
        // As given, with the presets filled in: a new option reaches the file by itself.
        "options": report.options.resolved(),
    })
}

fn csv_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.17e}")
    } else {
        String::new()
    }
}

/// Every refined candidate as CSV: group, start, result, design, margins and effort.
pub fn candidates_csv(report: &RefineReport) -> String {
    let mut s = String::from(
        "material,placement,candidate,start,start_feasible,start_t_finish_s,feasible,t_finish_s,\
         x_stop_m,violations",
    );
    for var in Var::ALL {
        let _ = write!(s, ",{}", var.name());
    }
    for c in Constraint::ALL {
        let _ = write!(s, ",{}", c.column());
    }
    s.push_str(
        ",search_t_finish_s,corner,pressure_limit,kernel_evals,nm_evals,nm_iterations,nm_restarts,\
         polished,polish_gain_s,optimum\n",
    );
    for g in &report.groups {
        for (k, r) in g.refined.iter().enumerate() {
            let e = &r.eval;
            let _ = write!(
                s,
                "{},{},{},{},{},{},{},{},{},{}",
                g.material,
                g.placement,
                k,
                r.start.source.label(),
                r.start_eval.feasible(),
                r.start_eval
                    .outcome
                    .t_finish_s
                    .map_or_else(String::new, csv_num),
                e.feasible(),
                e.outcome.t_finish_s.map_or_else(String::new, csv_num),
                csv_num(e.outcome.x_stop_m),
                e.violations.names().join(";"),
            );
            for var in Var::ALL {
                let _ = write!(s, ",{}", csv_num(e.design.get(var)));
            }
            for c in Constraint::ALL {
                let _ = write!(s, ",{}", csv_num(e.margins.get(c)));
            }
            let corner: Vec<String> = r.corner.iter().map(|a| a.label()).collect();
            let _ = writeln!(
                s,
                ",{},{},{},{},{},{},{},{},{},{}",
                r.search_eval
                    .outcome
                    .t_finish_s
                    .filter(|_| r.search_eval.feasible())
                    .map_or_else(String::new, csv_num),
                corner.join(";"),
                r.pressure_limit.name(),
                r.kernel_evals,
                r.nm_evals,
                r.iters,
                r.restarts,
                r.polished,
                csv_num(r.polish_gain_s),
                g.best == Some(k)
            );
        }
    }
    s
}
