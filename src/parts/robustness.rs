//! How forgiving a realistic train is: the pressure window it works in, a gauge setting that
//! survives a gauge read to within 1 psi, and how it responds to C_r and C_d being 20 % off.
//!
//! - **Window** `[p_lo, p_hi]`: every gauge pressure at which the train, with its parts and
//!   tank length fixed, starts, reaches the finish line, stops before the track ends, does not
//!   slip and obeys the 30 psig rule. x_stop and the traction grow with the pressure, so the
//!   window is an interval: `p_lo` is where x_stop = 10 m (found by bisection with the kernel
//!   from the no-start pressure C_r m g / (A_p G) upward), `p_hi` the smallest of the slip
//!   limit (closed form, checked with the kernel), the pressure where x_stop = 12.5 m, and
//!   30 psig. Each edge is reported with the constraint that sets it. Table 2's 70..200 kPa is
//!   a design range, not an operating limit, so it does not bound the window.
//! - **Setting**: a gauge read to within e = 1 psi puts the true pressure anywhere in
//!   `[s - e, s + e]`; the fastest setting with that interval inside the window is
//!   `s = p_hi - e` (rounded down to 0.1 psi when that still fits). When the window is
//!   narrower than 2e no setting is safe; the report says so and suggests the window's middle.
//!   A setting outside Table 2's pressure range is flagged (`inside_table2`), with the part of
//!   the window that lies inside the range.
//! - **Sensitivity**: t_finish and x_stop at the setting (or, when no setting is safe, at the
//!   search's pressure) with C_r and C_d each 20 % higher and lower.

use serde::Serialize;

use super::search::RealisticTrain;
use super::{PSI_PA, RULE_MAX_GAUGE_PA};
use crate::model::{Constraint, Params};
use crate::refine::PressureLimit;
use crate::solve::last_holding;
use crate::view::table::fixed;
use crate::view::Table;

/// Settings of the robustness analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RobustnessOptions {
    /// How far off the gauge may read (Pa): 1 psi.
    pub gauge_error_pa: f64,
    /// The pressure rule (Pa gauge): 30 psig.
    pub max_gauge_pa: f64,
    /// Relative change of C_r and C_d in the sensitivity cases: 0.2.
    pub coefficient_change: f64,
    /// Tolerance of the window's edges (Pa).
    pub tol_pa: f64,
    /// The recommended setting is rounded down to a multiple of this (Pa) when it still fits:
    /// 0.1 psi.
    pub round_to_pa: f64,
}

impl Default for RobustnessOptions {
    fn default() -> Self {
        RobustnessOptions {
            gauge_error_pa: PSI_PA,
            max_gauge_pa: RULE_MAX_GAUGE_PA,
            coefficient_change: 0.2,
            tol_pa: 0.01,
            round_to_pa: 0.1 * PSI_PA,
        }
    }
}

/// The gauge pressures at which the train works.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PressureWindow {
    /// Lowest working gauge pressure (Pa): below it the train does not reach the finish.
    pub lo_pa: f64,
    /// Highest working gauge pressure (Pa).
    pub hi_pa: f64,
    /// What fails above `hi_pa`: the pressure rule, wheel slip or the track end.
    pub hi_limit: PressureLimit,
}

impl PressureWindow {
    /// `hi - lo` (Pa).
    pub fn width_pa(&self) -> f64 {
        self.hi_pa - self.lo_pa
    }

    /// Whether `p` lies inside.
    pub fn contains(&self, p: f64) -> bool {
        p >= self.lo_pa && p <= self.hi_pa
    }
}

/// A gauge setting and how the train runs there and at the ends of the gauge's error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Setting {
    /// Gauge pressure to set at the pump (Pa).
    pub gauge_pa: f64,
    /// The same setting (kPa).
    pub gauge_kpa: f64,
    /// The same setting (psi).
    pub gauge_psi: f64,
    /// Whether `[gauge - e, gauge + e]` lies inside the window.
    pub robust: bool,
    /// Whether the setting lies inside Table 2's pressure range (70..200 kPa by default).
    pub inside_table2: bool,
    /// Finish time at this setting (s); `None` when the train does not finish.
    pub t_finish_s: Option<f64>,
    /// Stopping position at this setting (m).
    pub x_stop_m: f64,
    /// Finish time when the true pressure is e lower (the slowest case).
    pub t_finish_low_s: Option<f64>,
    /// Stopping point when the true pressure is e higher (the farthest case).
    pub x_stop_high_m: f64,
}

/// One sensitivity case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensitivity {
    /// "nominal", "C_r +20%", ...
    pub case: String,
    /// Rolling resistance coefficient C_r of this case (-).
    pub rolling_resistance: f64,
    /// Drag coefficient C_d of this case (-).
    pub drag_coefficient: f64,
    /// Gauge pressure the case runs at (Pa).
    pub p0_gauge_pa: f64,
    /// Finish time (s); `None` when the train does not finish.
    pub t_finish_s: Option<f64>,
    /// Stopping position (m).
    pub x_stop_m: f64,
    /// Change of t_finish against the nominal case (s).
    pub dt_finish_s: Option<f64>,
    /// Change of x_stop against the nominal case (m).
    pub dx_stop_m: f64,
    /// Whether the train satisfies every constraint in this case.
    pub feasible: bool,
    /// Names of the constraints it breaks (`wheel_slip`, `finish`, ...).
    pub violations: Vec<&'static str>,
}

/// The robustness of one realistic train.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Robustness {
    /// The gauge pressures at which the train works.
    pub window: PressureWindow,
    /// How far off the gauge may read, e (Pa).
    pub gauge_error_pa: f64,
    /// The recommended setting (`robust` false when the window is narrower than 2 e: then it
    /// is the window's middle).
    pub recommended: Setting,
    /// One or two sentences for the report.
    pub statement: String,
    /// The pressure the sensitivity cases run at (Pa).
    pub sensitivity_pressure_pa: f64,
    /// The nominal case, then C_r and C_d each higher and lower.
    pub sensitivity: Vec<Sensitivity>,
}

/// The last point from `ok` towards `bad` where the train still satisfies `holds`.
fn edge(ok: f64, bad: f64, tol: f64, mut holds: impl FnMut(f64) -> bool) -> f64 {
    last_holding(ok, (), bad, tol, |x| (holds(x), ())).0
}

fn kpa(p: f64) -> String {
    format!("{:.1} kPa", p / 1e3)
}

fn psi(p: f64) -> String {
    format!("{:.2} psi", p / PSI_PA)
}

impl RealisticTrain {
    /// The pressure window, a recommended gauge setting and the C_r / C_d sensitivity (see the
    /// module docs). `p` must be the parameters the train was searched with.
    pub fn robustness(&self, p: &Params, opts: &RobustnessOptions) -> Robustness {
        let window = self.window(p, opts);
        let recommended = self.setting(p, opts, &window);
        let statement = statement(p, &window, &recommended, opts.gauge_error_pa);
        let at_pressure = if recommended.robust {
            recommended.gauge_pa
        } else {
            self.p0_gauge_pa
        };
        Robustness {
            window,
            gauge_error_pa: opts.gauge_error_pa,
            recommended,
            statement,
            sensitivity_pressure_pa: at_pressure,
            sensitivity: self.sensitivity(p, opts.coefficient_change, at_pressure),
        }
    }

    /// The window: from where the train first reaches the finish (bisection up from the
    /// no-start pressure) to the first of the pressure rule, the slip limit and the track end.
    fn window(&self, p: &Params, opts: &RobustnessOptions) -> PressureWindow {
        let works = |x: f64, c: Constraint| !self.evaluate_at(p, x).violations.contains(c);
        let p_op = self.p0_gauge_pa;
        let tol = opts.tol_pa;

        // Lower edge: from the no-start pressure up to the operating pressure.
        let d = self.assembly.derived(p, self.tank_length_m, p_op);
        let apg = d.piston_area_m2 * d.gear_ratio;
        let no_start = p.rolling_resistance * d.mass_kg * p.gravity_m_s2 / apg;
        let lo = edge(p_op, no_start.min(p_op), tol, |x| {
            works(x, Constraint::Finish)
        });

        // Upper edge: the rule, the slip limit, the track end.
        let (mut hi, mut hi_limit) = (opts.max_gauge_pa, PressureLimit::PressureRule);
        if d.p0_gauge_max_pa < hi {
            hi = d.p0_gauge_max_pa;
            hi_limit = PressureLimit::WheelSlip;
        }
        hi = hi.max(p_op);
        if !works(hi, Constraint::WheelSlip) {
            hi = edge(p_op, hi, tol, |x| works(x, Constraint::WheelSlip));
            hi_limit = PressureLimit::WheelSlip;
        }
        if !works(hi, Constraint::TrackEnd) {
            hi = edge(p_op, hi, tol, |x| works(x, Constraint::TrackEnd));
            hi_limit = PressureLimit::TrackEnd;
        }
        PressureWindow {
            lo_pa: lo,
            hi_pa: hi,
            hi_limit,
        }
    }

    /// The recommended setting (the fastest one whose error band fits the window, rounded
    /// down when it still fits; the window's middle when none fits) and the runs at it and at
    /// the ends of its band.
    fn setting(&self, p: &Params, opts: &RobustnessOptions, window: &PressureWindow) -> Setting {
        let (lo, hi) = (window.lo_pa, window.hi_pa);
        let err = opts.gauge_error_pa;
        let robust = window.width_pa() >= 2.0 * err;
        let gauge = if robust {
            let s = hi - err;
            let rounded = if opts.round_to_pa > 0.0 {
                (s / opts.round_to_pa).floor() * opts.round_to_pa
            } else {
                s
            };
            if rounded - err >= lo {
                rounded
            } else {
                s
            }
        } else {
            0.5 * (lo + hi)
        };
        let at = self.evaluate_at(p, gauge);
        let low = self.evaluate_at(p, gauge - err);
        let high = self.evaluate_at(p, gauge + err);
        Setting {
            gauge_pa: gauge,
            gauge_kpa: gauge / 1e3,
            gauge_psi: gauge / PSI_PA,
            robust,
            inside_table2: p.bounds.p0_gauge_pa.contains(gauge),
            t_finish_s: at.outcome.t_finish_s,
            x_stop_m: at.outcome.x_stop_m,
            t_finish_low_s: low.outcome.t_finish_s,
            x_stop_high_m: high.outcome.x_stop_m,
        }
    }

    /// The train at `at_pressure` with C_r and C_d each `change` higher and lower.
    fn sensitivity(&self, p: &Params, change: f64, at_pressure: f64) -> Vec<Sensitivity> {
        let pct = format!("{:.0}%", 100.0 * change);
        let cases: [(String, f64, f64); 5] = [
            ("nominal".into(), 1.0, 1.0),
            (format!("C_r +{pct}"), 1.0 + change, 1.0),
            (format!("C_r -{pct}"), 1.0 - change, 1.0),
            (format!("C_d +{pct}"), 1.0, 1.0 + change),
            (format!("C_d -{pct}"), 1.0, 1.0 - change),
        ];
        let mut sensitivity: Vec<Sensitivity> = Vec::with_capacity(cases.len());
        for (case, fr, fd) in cases {
            let mut q = p.clone();
            q.rolling_resistance *= fr;
            q.drag_coefficient *= fd;
            let e = self.evaluate_at(&q, at_pressure);
            let (t0, x0) = sensitivity
                .first()
                .map_or((e.outcome.t_finish_s, e.outcome.x_stop_m), |n| {
                    (n.t_finish_s, n.x_stop_m)
                });
            sensitivity.push(Sensitivity {
                case,
                rolling_resistance: q.rolling_resistance,
                drag_coefficient: q.drag_coefficient,
                p0_gauge_pa: at_pressure,
                t_finish_s: e.outcome.t_finish_s,
                x_stop_m: e.outcome.x_stop_m,
                dt_finish_s: e.outcome.t_finish_s.zip(t0).map(|(a, b)| a - b),
                dx_stop_m: e.outcome.x_stop_m - x0,
                feasible: e.feasible(),
                violations: e.violations.names(),
            });
        }
        sensitivity
    }
}

/// The report's sentences on the window and the setting, and a note when the setting lies
/// outside Table 2.
fn statement(p: &Params, window: &PressureWindow, setting: &Setting, err: f64) -> String {
    let (lo, hi, gauge) = (window.lo_pa, window.hi_pa, setting.gauge_pa);
    let span = format!(
        "The train works from {} ({}; any lower and {}) to {} ({}; any higher and {})",
        kpa(lo),
        psi(lo),
        "it does not reach the finish",
        kpa(hi),
        psi(hi),
        match window.hi_limit {
            PressureLimit::WheelSlip => "the wheels slip",
            PressureLimit::TrackEnd => "it runs off the end of the track",
            _ => "the 30 psig rule is broken",
        }
    );
    let mut statement = if setting.robust {
        format!(
            "{span}: {} wide. Set the gauge to {} ({}): a reading off by up to {} keeps the \
             pressure inside the window; finish in {} s ({} s if the true pressure is {} \
             lower).",
            psi(window.width_pa()),
            kpa(gauge),
            psi(gauge),
            psi(err),
            fixed(setting.t_finish_s, 3),
            fixed(setting.t_finish_low_s, 3),
            psi(err)
        )
    } else {
        format!(
            "{span}: only {} wide, narrower than the {} a gauge read to within {} needs, so no \
             setting is safe against that error. Aim for the middle, {} ({}), which tolerates \
             a reading error of {}.",
            psi(window.width_pa()),
            psi(2.0 * err),
            psi(err),
            kpa(gauge),
            psi(gauge),
            psi(0.5 * window.width_pa())
        )
    };
    let range = p.bounds.p0_gauge_pa;
    if !setting.inside_table2 {
        let inside = (lo.max(range.lo), hi.min(range.hi));
        let within = if inside.1 - inside.0 < 50.0 && inside.0 <= inside.1 {
            // Both ends would print as the same 0.1 kPa: one pressure, not a range.
            format!(
                "works only at {} itself (a window of {:.2} Pa, far too narrow for a gauge)",
                kpa(inside.0),
                inside.1 - inside.0
            )
        } else if inside.0 <= inside.1 {
            format!("works only from {} to {}", kpa(inside.0), kpa(inside.1))
        } else {
            "does not work at all".to_string()
        };
        statement.push_str(&format!(
            " Note: {} lies outside Table 2's design range {} to {}; inside that range the \
             train {within}.",
            kpa(gauge),
            kpa(range.lo),
            kpa(range.hi),
        ));
    }
    statement
}

impl Robustness {
    /// The window, the setting and the sensitivity cases as markdown.
    pub fn to_markdown(&self) -> String {
        let w = &self.window;
        let r = &self.recommended;
        let mut t = Table::new(&["pressure", "kPa", "psi", "limit"])
            .right_align(1)
            .right_align(2);
        let setting = match r.robust {
            true => (
                "recommended gauge setting",
                format!("±{:.0} psi stays inside", self.gauge_error_pa / PSI_PA),
            ),
            false => (
                "middle of the window (not robust)",
                "window narrower than 2 psi".into(),
            ),
        };
        for (what, pa, limit) in [
            ("window low", w.lo_pa, "reaches the finish line".into()),
            ("window high", w.hi_pa, w.hi_limit.describe().into()),
            (setting.0, r.gauge_pa, setting.1),
        ] {
            t.row([
                what.to_string(),
                format!("{:.1}", pa / 1e3),
                format!("{:.2}", pa / PSI_PA),
                limit,
            ]);
        }
        let mut s = t.to_markdown();
        s.push('\n');
        s.push_str(&self.statement);
        s.push_str("\n\n");
        s.push_str(&format!(
            "Sensitivity at {:.1} kPa ({:.2} psi):\n\n",
            self.sensitivity_pressure_pa / 1e3,
            self.sensitivity_pressure_pa / PSI_PA
        ));
        let header = [
            "case",
            "C_r",
            "C_d",
            "t_finish (s)",
            "change (s)",
            "x_stop (m)",
            "change (m)",
            "verdict",
        ];
        let mut t = (1..=6).fold(Table::new(&header), Table::right_align);
        for c in &self.sensitivity {
            t.row([
                c.case.clone(),
                format!("{:.4}", c.rolling_resistance),
                format!("{:.3}", c.drag_coefficient),
                fixed(c.t_finish_s, 3),
                c.dt_finish_s
                    .map_or_else(|| "-".into(), |d| format!("{d:+.3}")),
                format!("{:.3}", c.x_stop_m),
                format!("{:+.3}", c.dx_stop_m),
                if c.feasible {
                    "feasible".to_string()
                } else {
                    format!("fails: {}", c.violations.join(", "))
                },
            ]);
        }
        s.push_str(&t.to_markdown());
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A setting below Table 2 whose window only touches the range's lower end.
    fn below_table2(hi_pa: f64) -> String {
        let p = Params::default();
        let window = PressureWindow {
            lo_pa: 55_800.0,
            hi_pa,
            hi_limit: PressureLimit::TrackEnd,
        };
        let gauge = 62_700.0;
        let setting = Setting {
            gauge_pa: gauge,
            gauge_kpa: gauge / 1e3,
            gauge_psi: gauge / PSI_PA,
            robust: true,
            inside_table2: false,
            t_finish_s: Some(6.27),
            x_stop_m: 11.0,
            t_finish_low_s: Some(8.5),
            x_stop_high_m: 12.4,
        };
        statement(&p, &window, &setting, PSI_PA)
    }

    #[test]
    fn a_window_that_only_touches_table_2_is_one_pressure_not_a_range() {
        let s = below_table2(70_000.14);
        assert!(
            s.contains("works only at 70.0 kPa itself (a window of 0.14 Pa"),
            "{s}"
        );
        let s = below_table2(73_700.0);
        assert!(s.contains("works only from 70.0 kPa to 73.7 kPa"), "{s}");
    }
}
