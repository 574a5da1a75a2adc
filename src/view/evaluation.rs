//! Plain-text tables for people: the handout's item 5 results table, the race results and the
//! constraint report (each margin with its unit and pass/FAIL), plus the notes that explain
//! each violation (for wheel slip: the largest allowed P0_gauge, the spec's closed form
//! `P0_gauge,max = g [mu_s (m + m_w) / 2 - m_w C_r] / (A_p G)`).

use std::fmt::Write as _;

use super::table::{fixed, fmt_sig, Table};
use crate::model::{Constraint, Params, Var};
use crate::sim::{Evaluation, Status};

/// The handout's item 5 table ("Display optimum design solution"): parameter, symbol, value,
/// unit, with the piston placement added after the material.
pub fn results_table(e: &Evaluation) -> Table {
    let d = &e.design;
    let dv = &e.derived;
    let mut t = Table::new(&["parameter", "symbol", "value", "unit"]).right_align(2);
    let num = |v: f64| fmt_sig(v, 7);
    t.row([
        "length of train",
        Var::TankLength.symbol(),
        &num(d.tank_length_m),
        "m",
    ]);
    t.row([
        "outer radius of train",
        Var::TankRadius.symbol(),
        &num(d.tank_radius_m),
        "m",
    ]);
    t.row(["height of train", "H_t", &num(dv.height_m), "m"]);
    t.row(["material of train", "-", d.material.name(), "-"]);
    t.row(["piston placement", "-", d.placement.name(), "-"]);
    t.row(["total mass of train", "m", &num(dv.mass_kg), "kg"]);
    t.row(["train frontal area", "A", &num(dv.frontal_area_m2), "m^2"]);
    t.row([
        "initial tank gauge pressure",
        Var::P0Gauge.symbol(),
        &num(d.p0_gauge_pa),
        "Pa",
    ]);
    t.row(["tank volume", "V0", &num(dv.tank_volume_m3), "m^3"]);
    t.row([
        "pinion gear radius",
        Var::GearRadius.symbol(),
        &num(d.gear_radius_m),
        "m",
    ]);
    t.row([
        "length of piston stroke",
        Var::Stroke.symbol(),
        &num(d.stroke_m),
        "m",
    ]);
    t.row([
        "total length of piston",
        "L_p",
        &num(dv.piston_length_m),
        "m",
    ]);
    t.row([
        "radius of piston",
        Var::PistonRadius.symbol(),
        &num(d.piston_radius_m),
        "m",
    ]);
    t.row(["mass of piston", "M_p", &num(dv.piston_mass_kg), "kg"]);
    t
}

/// The race: finish time, end of thrust, top speed, where and when the train stops, the
/// largest traction force and how the run ended.
pub fn race_table(e: &Evaluation) -> Table {
    let o = &e.outcome;
    let mut t = Table::new(&["result", "symbol", "value", "unit"]).right_align(2);
    let finish = match o.t_finish_s {
        Some(v) => fixed(Some(v), 6),
        None => "did not finish".into(),
    };
    t.row(["time to cross the finish line", "t_finish", &finish, "s"]);
    t.row([
        "end of thrust",
        "t_thrust_end",
        &fixed(o.t_thrust_end_s, 6),
        "s",
    ]);
    t.row([
        "speed at the end of thrust",
        "v_thrust_end",
        &fixed(o.v_thrust_end_m_s, 6),
        "m/s",
    ]);
    t.row(["top speed", "v_max", &fixed(Some(o.v_max_m_s), 6), "m/s"]);
    t.row(["stop position", "x_stop", &fixed(Some(o.x_stop_m), 6), "m"]);
    t.row(["stop time", "t_stop", &fixed(Some(o.t_stop_s), 6), "s"]);
    t.row([
        "length of the thrust stage",
        "L_a",
        &fmt_sig(e.derived.thrust_length_m, 7),
        "m",
    ]);
    t.row([
        "largest traction force",
        "F_t,max",
        &fixed(Some(o.max_traction_n), 4),
        "N",
    ]);
    t.row([
        "traction limit",
        "mu_s m g/2",
        &fixed(Some(e.derived.traction_limit_n), 4),
        "N",
    ]);
    t.row(["run", "-", o.status.name(), "-"]);
    t
}

/// What a constraint compares, in words, for the report's last column.
fn detail(c: Constraint, e: &Evaluation, p: &Params) -> String {
    let m = |v: f64| fmt_sig(v, 7);
    let dv = &e.derived;
    match c {
        Constraint::Height => format!(
            "H_t {} m vs tunnel {} m",
            m(dv.height_m),
            m(p.tunnel_height_m)
        ),
        Constraint::Width => format!("W {} m vs tunnel {} m", m(dv.width_m), m(p.tunnel_width_m)),
        Constraint::Length => format!(
            "train {} m vs set-up track {} m",
            m(dv.length_m),
            m(p.setup_track_m)
        ),
        Constraint::Gear => format!(
            "r_g {} m vs wheel r_w {} m",
            m(e.design.gear_radius_m),
            m(p.wheel_radius_m)
        ),
        Constraint::WheelSlip => format!(
            "F_t,max {:.4} N vs limit {:.4} N",
            e.outcome.max_traction_n, dv.traction_limit_n
        ),
        Constraint::Finish => format!(
            "x_stop {:.6} m vs finish line {} m (run: {})",
            e.outcome.x_stop_m,
            m(p.finish_line_m),
            e.outcome.status
        ),
        Constraint::TrackEnd => format!(
            "x_stop {:.6} m vs track end {} m",
            e.outcome.x_stop_m,
            m(p.track_end_m)
        ),
        Constraint::Bounds => "distance to the nearer bound / range width".into(),
    }
}

/// The constraint report: every constraint with its margin (positive or zero = satisfied),
/// the margin's unit, `pass` or `FAIL`, and what it compares.
pub fn constraint_table(e: &Evaluation, p: &Params) -> Table {
    let mut t = Table::new(&["constraint", "margin", "unit", "result", "check"]).right_align(1);
    for c in Constraint::ALL {
        let result = if e.violations.contains(c) {
            "FAIL"
        } else {
            "pass"
        };
        t.row([
            c.name().to_string(),
            fmt_sig(e.margins.get(c), 7),
            c.unit().to_string(),
            result.to_string(),
            format!("{}: {}", c.describe(), detail(c, e, p)),
        ]);
    }
    t
}

/// One sentence per violated constraint, saying what is wrong and by how much. For wheel slip
/// it quotes the largest allowed P0_gauge for the design (`derived.p0_gauge_max_pa`).
pub fn violation_notes(e: &Evaluation, p: &Params) -> Vec<String> {
    let m = |v: f64| fmt_sig(v, 7);
    let d = &e.design;
    let dv = &e.derived;
    let o = &e.outcome;
    let mut notes = Vec::new();
    for c in e.violations.iter() {
        let note = match c {
            Constraint::Height => format!(
                "height: the train is {} m tall, {} m more than the tunnel's {} m",
                m(dv.height_m),
                m(-e.margins.height_m),
                m(p.tunnel_height_m)
            ),
            Constraint::Width => format!(
                "width: the train is {} m wide, {} m more than the tunnel's {} m",
                m(dv.width_m),
                m(-e.margins.width_m),
                m(p.tunnel_width_m)
            ),
            Constraint::Length => format!(
                "length: the train is {} m long, {} m more than the set-up track's {} m",
                m(dv.length_m),
                m(-e.margins.length_m),
                m(p.setup_track_m)
            ),
            Constraint::Gear => format!(
                "gear: the pinion radius {} m must be smaller than the wheel radius {} m",
                m(d.gear_radius_m),
                m(p.wheel_radius_m)
            ),
            Constraint::WheelSlip => {
                if d.p0_gauge_pa > dv.p0_gauge_max_pa {
                    format!(
                        "wheel slip: P0_gauge {} Pa exceeds the largest allowed {} Pa for this \
                         design",
                        fmt_sig(d.p0_gauge_pa, 6),
                        fmt_sig(dv.p0_gauge_max_pa, 6)
                    )
                } else {
                    format!(
                        "wheel slip: the traction force reaches {:.4} N, above the limit \
                         {:.4} N (largest allowed P0_gauge at rest: {} Pa)",
                        o.max_traction_n,
                        dv.traction_limit_n,
                        fmt_sig(dv.p0_gauge_max_pa, 6)
                    )
                }
            }
            Constraint::Finish => match o.status {
                Status::NoStart => format!(
                    "finish: the train does not start; the drive at rest A_p G P0_gauge does \
                     not beat rolling resistance C_r m g = {} N",
                    fmt_sig(p.rolling_resistance * dv.mass_kg * p.gravity_m_s2, 6)
                ),
                Status::Stall => format!(
                    "finish: the train stalls at x = {:.6} m, before the end of thrust at \
                     L_a = {} m",
                    o.x_stop_m,
                    m(dv.thrust_length_m)
                ),
                Status::StepLimit => format!(
                    "finish: the run hit the kernel's cap of {} RK4 steps at x = {:.6} m; \
                     use a larger step",
                    crate::sim::MAX_STEPS,
                    o.x_stop_m
                ),
                Status::Ok => format!(
                    "finish: the train stops at x = {:.6} m, {} m short of the finish line at \
                     {} m",
                    o.x_stop_m,
                    m(-e.margins.finish_m),
                    m(p.finish_line_m)
                ),
            },
            Constraint::TrackEnd => format!(
                "track end: the train stops at x = {:.6} m, {} m past the end of the track at \
                 {} m",
                o.x_stop_m,
                m(-e.margins.track_end_m),
                m(p.track_end_m)
            ),
            Constraint::Bounds => {
                let outside: Vec<String> = Var::ALL
                    .into_iter()
                    .filter_map(|var| {
                        let r = p.bounds.get(var);
                        let v = d.get(var);
                        (!r.contains(v)).then(|| {
                            format!(
                                "{} = {} {} is outside {} ..= {}",
                                var.name(),
                                m(v),
                                var.unit(),
                                m(r.lo),
                                m(r.hi)
                            )
                        })
                    })
                    .collect();
                format!("bounds: {}", outside.join("; "))
            }
        };
        notes.push(note);
    }
    notes
}

/// The whole human report: results table, race, constraints, notes and the verdict.
pub fn full_report(e: &Evaluation, p: &Params, title: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{title}\n");
    let _ = writeln!(s, "Design (handout item 5)");
    s.push_str(&results_table(e).render());
    let _ = writeln!(s, "\nRace");
    s.push_str(&race_table(e).render());
    let _ = writeln!(s, "\nConstraints (margin >= 0 passes; gear needs > 0)");
    s.push_str(&constraint_table(e, p).render());
    let notes = violation_notes(e, p);
    if !notes.is_empty() {
        s.push('\n');
        for n in &notes {
            let _ = writeln!(s, "{n}");
        }
    }
    if e.feasible() {
        let _ = writeln!(s, "\nFEASIBLE: every constraint holds");
    } else {
        let _ = writeln!(
            s,
            "\nINFEASIBLE: {} violated ({})",
            plural(notes.len(), "constraint"),
            e.violations.names().join(", ")
        );
    }
    s
}

fn plural(n: usize, word: &str) -> String {
    if n == 1 {
        format!("1 {word}")
    } else {
        format!("{n} {word}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{evaluate, Design, SimOptions};

    #[test]
    fn numbers_keep_their_significant_digits() {
        assert_eq!(fmt_sig(95_050.678_9, 6), "95050.7");
        assert_eq!(fmt_sig(-0.00000001, 3), "-1e-8");
        assert_eq!(fmt_sig(1.0, 7), "1");
        assert_eq!(fmt_sig(-1e-20, 7), "-1e-20");
    }

    #[test]
    fn the_table4_report_flags_exactly_its_three_violations() {
        let p = Params::default();
        let e = evaluate(&p, &Design::TABLE4, &SimOptions::default());
        let r = full_report(&e, &p, "t");
        assert!(r.contains("INFEASIBLE: 3 constraints violated (height, width, wheel_slip)"));
        assert_eq!(r.matches("FAIL").count(), 3, "{r}");
        assert!(r.contains(
            "wheel slip: P0_gauge 96000 Pa exceeds the largest allowed 95050.7 Pa for this design"
        ));
    }

    #[test]
    fn the_results_table_has_every_handout_row() {
        let e = evaluate(&Params::default(), &Design::TABLE4, &SimOptions::default());
        let t = results_table(&e).render();
        assert_eq!(t.lines().count(), 15);
        for s in [
            "L_t", "r_o", "H_t", "m", "A", "P0_gauge", "V0", "r_g", "L_r", "L_p", "r_p", "M_p",
        ] {
            assert!(
                t.lines().any(|l| l.split_whitespace().any(|w| w == s)),
                "{s} in\n{t}"
            );
        }
    }
    /// The module by example.
    #[test]
    fn example_module() {
        use crate::{evaluate, view, Design, Params, SimOptions};
        let p = Params::default();
        let e = evaluate(&p, &Design::TABLE4, &SimOptions::default());
        let t = view::results_table(&e).render();
        assert!(t.contains("total mass of train") && t.contains("22.17283"));
        let notes = view::evaluation::violation_notes(&e, &p);
        assert!(notes
            .iter()
            .any(|n| n.contains("largest allowed 95050.7 Pa")));
    }
}
