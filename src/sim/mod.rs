//! The kernel: one design in, its race out.
//!
//! State (x, v) from rest at the start line. Thrust stage (x <= L_a), handout Eq. 21:
//!
//! ```text
//! a = [ A_p G (P0 V0 / (V0 + A_p G x) - P_atm) - k v^2 - c ] / (m + m_w),  k = C_d rho_a A / 2,
//!                                                                          c = C_r m g
//! ```
//!
//! integrated with classical fixed-step RK4. Coast stage (x > L_a), Eq. 22, a = -(k v^2 + c)/m,
//! solved in closed form by default (see `coast`) or with RK4 for cross-checks.
//!
//! Events are located inside their step, so results vary smoothly with the design:
//! - **end of thrust**: the step that would cross L_a is cut at the crossing (a safeguarded
//!   Newton iteration on the RK4 step length, started from the cubic Hermite interpolant),
//!   so the switch of equations costs no accuracy;
//! - **stall**: v reaches 0 in the thrust stage, located the same way;
//! - **finish** and **stop**: in the coast, from the closed form (or by the same root finder on
//!   RK4 steps when the RK4 coast is selected).
//!
//! Every formula is written once, over a lane type: the equations of motion and the traction
//! in `ode`, the event cuts in `events`. This module runs them on `f64`, one design at a
//! time; `batch` runs the same functions on vectors of designs, so the two agree bit for bit
//! by construction.
//!
//! [`evaluate`] is the sweep path: it allocates nothing, keeps the state on the stack and reduces
//! results in place (event times, maxima). [`record`] runs the very same loop with a recorder
//! attached and returns the trajectory for plots and CSV.

pub(crate) mod batch;
pub(crate) mod coast;
mod events;
pub(crate) mod lockstep;
mod multi;
mod ode;
pub(crate) mod simd;
pub mod study;

pub use batch::{evaluate_many, evaluate_many_with, KernelPath, KERNEL_ENV};
// The kernel with derived quantities given (the parts search's, tested against the scalar
// kernel in tests/batch.rs) and the roofline bench's operation count.
pub use batch::{count_lane_ops, evaluate_many_derived, LaneOps};

use events::{cut_at, locate_x, peak, root_in_step, Halt};
use ode::{CoastOde, Ode, Traction};

use crate::error::{Error, Result};
use crate::model::{Derived, Design, Margins, Params, Violations};

/// The default RK4 step (s): the largest whose finish-time error stays at or below 1e-6 s over
/// a few thousand designs spread over the Table 2 box (see the README and
/// `tests/step_accuracy.rs`).
pub const DEFAULT_DT_S: f64 = 0.006;

/// Smallest accepted RK4 step (s). The step study (README) puts the worst finish-time error at
/// 1.9e-7 s for a 4 ms step, falling as dt^4: below 1e-5 s rounding, not the step, limits the
/// accuracy, and a race takes more than 10^6 steps.
pub(crate) const MIN_DT_S: f64 = 1e-5;

/// Largest accepted RK4 step (s): coarser steps stop resolving the thrust stage (which lasts
/// about 0.2 to 1 s).
pub(crate) const MAX_DT_S: f64 = 0.1;

/// The most RK4 steps the kernel takes for one design (thrust, plus the coast when it is
/// integrated). Inputs are checked against it up front ([`SimOptions::check`]: the time limit
/// `max_time_s` over the step may not exceed it); inside the kernel it is a hard stop
/// ([`Status::StepLimit`]), so no input can make [`evaluate`] or [`record`] loop for ever.
/// The default time limit of 1000 s over the smallest step, 1e-5 s, is exactly this cap.
pub const MAX_STEPS: u32 = 100_000_000;

/// Most points a recorded [`Trajectory`] holds: a longer run is decimated evenly, keeping its
/// first and last points and its events (the end of thrust, the finish, the stop).
pub const MAX_TRAJECTORY_POINTS: usize = 20_000;

/// A step as written in messages: plain decimals from 1 ms up, else scientific (`1e-300`, not
/// three hundred zeros).
pub(crate) fn fmt_step(dt_s: f64) -> String {
    if dt_s.is_nan() {
        "nan".into() // as TOML and the flags spell it
    } else if dt_s.abs() >= 1e-3 || dt_s == 0.0 || dt_s.is_infinite() {
        dt_s.to_string()
    } else {
        format!("{dt_s:e}")
    }
}

/// Checks a step on its own: finite and within [`MIN_DT_S`] ..= [`MAX_DT_S`]. Returns the
/// reason and the fix when it is not. [`SimOptions::check`] adds the steps-per-design cap.
pub(crate) fn check_dt(dt_s: f64) -> std::result::Result<(), String> {
    if dt_s.is_finite() && (MIN_DT_S..=MAX_DT_S).contains(&dt_s) {
        return Ok(());
    }
    let what = if !dt_s.is_finite() {
        "not a finite step"
    } else if dt_s <= 0.0 {
        "not a step greater than 0"
    } else if dt_s < MIN_DT_S {
        "too fine a step: below 1e-5 s the accuracy is limited by rounding rather than by the step, and the work per race grows as 1 / dt"
    } else {
        "too coarse a step to resolve the thrust stage"
    };
    Err(format!(
        "{what}; the RK4 step must lie in 1e-5 ..= 0.1 s; pass a step in that range, e.g. \
         {DEFAULT_DT_S} (the default, finish-time error at most 1e-6 s)"
    ))
}
/// How a run ended; serialized as its [`name`](Status::name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The train ran through its thrust stage and coasted to a stop.
    Ok,
    /// The net force at rest, A_p G P0_gauge - C_r m g, is not positive.
    NoStart,
    /// v fell to 0 during the thrust stage (or the thrust lasted past `max_time_s`).
    Stall,
    /// The run hit the kernel's hard cap of [`MAX_STEPS`] RK4 steps; `x_stop_m` and
    /// `t_stop_s` are where it was then. Checked inputs never get here.
    StepLimit,
}

impl Status {
    /// The name used in JSON and Parquet.
    pub const fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::NoStart => "no_start",
            Status::Stall => "stall",
            Status::StepLimit => "step_limit",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How to integrate the coast stage.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum CoastMethod {
    /// The exact closed form (default).
    #[default]
    ClosedForm,
    /// RK4 with the same step as the thrust stage (a cross-check).
    Rk4,
}

impl CoastMethod {
    /// The name used on the command line and in JSON.
    pub const fn name(self) -> &'static str {
        match self {
            CoastMethod::ClosedForm => "closed-form",
            CoastMethod::Rk4 => "rk4",
        }
    }
}

/// Integration options.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SimOptions {
    /// RK4 step (s).
    pub dt_s: f64,
    /// Coast integration.
    pub coast: CoastMethod,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            dt_s: DEFAULT_DT_S,
            coast: CoastMethod::ClosedForm,
        }
    }
}

impl SimOptions {
    /// The one check of a step, shared by every path that takes one (simulate and parts
    /// flags, sweep specs, refine, the main run): the step alone (`check_dt`), then the
    /// work per design it implies with `p`'s time limit, `max_time_s / dt_s`, against
    /// [`MAX_STEPS`]. `field` names where the step came from (`--dt`, `spec.toml: dt_s`).
    ///
    /// ```
    /// use trainsweep::{Params, SimOptions};
    /// let p = Params::default();
    /// assert!(SimOptions::with_dt(0.006).check(&p, "--dt").is_ok());
    /// let err = SimOptions::with_dt(1e-12).check(&p, "--dt").unwrap_err().to_string();
    /// assert!(err.starts_with("--dt = 1e-12:"), "{err}");
    /// let slow = Params { max_time_s: 5000.0, ..Params::default() };
    /// let err = SimOptions::with_dt(1e-5).check(&slow, "--dt").unwrap_err().to_string();
    /// assert!(err.contains("max_time_s = 5000"), "{err}");
    /// ```
    pub fn check(&self, p: &Params, field: &str) -> Result<()> {
        let bad = |reason: String| Error::InvalidValue {
            what: field.to_string(),
            value: fmt_step(self.dt_s),
            reason,
        };
        check_dt(self.dt_s).map_err(bad)?;
        let steps = p.max_time_s / self.dt_s;
        if !(steps <= f64::from(MAX_STEPS)) {
            let min_dt = p.max_time_s / f64::from(MAX_STEPS);
            let max_time = self.dt_s * f64::from(MAX_STEPS);
            let fix = if min_dt <= MAX_DT_S {
                format!(
                    "pass a step of at least {min_dt:.3e} s, or lower max_time_s in the model \
                     file to at most {max_time:.0} s"
                )
            } else {
                // No allowed step is coarse enough: only the time limit can change.
                format!(
                    "lower max_time_s in the model file to at most {max_time:.0} s (the default \
                     is 1000 s; even the coarsest step, {MAX_DT_S} s, allows at most {:.0} s)",
                    MAX_DT_S * f64::from(MAX_STEPS)
                )
            };
            return Err(bad(format!(
                "with the model's time limit max_time_s = {} s this step allows up to {steps:.3e} \
                 RK4 steps per design, more than the cap of {MAX_STEPS}; {fix}",
                p.max_time_s,
            )));
        }
        Ok(())
    }

    /// Options with a given step and the closed-form coast.
    pub fn with_dt(dt_s: f64) -> Self {
        SimOptions {
            dt_s,
            ..Self::default()
        }
    }
}

/// What one run produced. `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Outcome {
    /// How the run ended: normally, without starting, stalled, or at the step cap.
    pub status: Status,
    /// Time the thrust stage ended (x = L_a), if it did.
    pub t_thrust_end_s: Option<f64>,
    /// Speed at the end of thrust, if it ended.
    pub v_thrust_end_m_s: Option<f64>,
    /// Time the train crossed the finish line, if it did.
    pub t_finish_s: Option<f64>,
    /// Where the train came to rest (m).
    pub x_stop_m: f64,
    /// When the train came to rest (s).
    pub t_stop_s: f64,
    /// Highest speed (m/s).
    pub v_max_m_s: f64,
    /// Largest traction force over the thrust stage (N).
    pub max_traction_n: f64,
    /// RK4 steps taken (thrust, plus coast when integrated).
    pub steps: u32,
}

/// A design with everything the kernel and the constraints say about it. `Copy`, no heap.
/// Serialized flat (the design's, derived and run keys side by side, then `margins` and
/// `violations`): the `--json` object of `trainsweep simulate` without `feasible`, `design`,
/// `dt_s` and `coast`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Evaluation {
    /// The design that was run.
    #[serde(flatten)]
    pub design: Design,
    /// Its derived quantities: masses, areas, volumes, the tank's inner radius.
    #[serde(flatten)]
    pub derived: Derived,
    /// The race: end of thrust, finish, stop, peaks.
    #[serde(flatten)]
    pub outcome: Outcome,
    /// Every constraint's margin (>= 0 holds; the gear needs > 0).
    pub margins: Margins,
    /// The constraints it breaks.
    pub violations: Violations,
}

impl Evaluation {
    /// Whether every constraint holds.
    pub fn feasible(&self) -> bool {
        self.violations.is_empty()
    }
}

/// Per-design constants of the equations of motion, computed once.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Train {
    /// P0 V0 / (m + m_w): thrust term numerator (m^2/s^2 after dividing by b + x).
    pub q: f64,
    /// V0 / (A_p G): offset of x in the pressure term (m).
    pub b: f64,
    /// (A_p G P_atm + c) / (m + m_w) (m/s^2).
    pub s: f64,
    /// k / (m + m_w) (1/m).
    pub kk: f64,
    /// Coast: k / m (1/m).
    pub kc: f64,
    /// Coast: c / m = C_r g (m/s^2).
    pub cc: f64,
    /// Thrust length L_a (m).
    pub la: f64,
    /// Finish line (m).
    pub finish: f64,
    /// Net force at rest (N): A_p G P0_gauge - c.
    pub f_rest: f64,
    /// A_p G P_atm (N).
    pub apg_patm: f64,
    /// m + m_w (kg).
    pub big_m: f64,
    /// m_w (kg).
    pub mw: f64,
    /// Largest simulated thrust time (s).
    pub max_time: f64,
}

impl Train {
    pub fn new(p: &Params, d: &Design, derived: &Derived) -> Self {
        let m = derived.mass_kg;
        let big_m = m + p.wheel_mass_kg;
        let apg = derived.piston_area_m2 * derived.gear_ratio;
        let k = 0.5 * p.drag_coefficient * p.air_density_kg_m3 * derived.frontal_area_m2;
        let c = p.rolling_resistance * m * p.gravity_m_s2;
        Train {
            q: derived.p0_abs_pa * derived.tank_volume_m3 / big_m,
            b: derived.tank_volume_m3 / apg,
            s: (apg * p.atmospheric_pressure_pa + c) / big_m,
            kk: k / big_m,
            kc: k / m,
            cc: c / m,
            la: derived.thrust_length_m,
            finish: p.finish_line_m,
            f_rest: apg * d.p0_gauge_pa - c,
            apg_patm: apg * p.atmospheric_pressure_pa,
            big_m,
            mw: p.wheel_mass_kg,
            max_time: p.max_time_s,
        }
    }

    /// The thrust stage's equation of motion ([`ode`]).
    #[inline(always)]
    pub fn ode(&self) -> Ode<f64> {
        Ode {
            q: self.q,
            b: self.b,
            s: self.s,
            kk: self.kk,
        }
    }

    /// The traction law ([`ode::Traction`]).
    #[inline(always)]
    pub fn traction(&self) -> Traction<f64> {
        Traction {
            big_m: self.big_m,
            apg_patm: self.apg_patm,
            mw: self.mw,
        }
    }

    /// The coast stage's equation of motion ([`ode::CoastOde`]).
    #[inline(always)]
    pub fn coast(&self) -> CoastOde<f64> {
        CoastOde {
            kc: self.kc,
            cc: self.cc,
        }
    }

    /// Whether every constant is usable (guards against absurd inputs).
    pub fn is_finite(&self) -> bool {
        [
            self.q,
            self.b,
            self.s,
            self.kk,
            self.kc,
            self.cc,
            self.la,
            self.f_rest,
        ]
        .iter()
        .all(|v| v.is_finite())
            && self.big_m > 0.0
            && self.b > 0.0
            && self.la > 0.0
    }
}

/// Receives the points of a run. The sweep path uses `()`, which compiles to nothing.
pub(crate) trait Sink {
    fn point(&mut self, t: f64, x: f64, v: f64, a: f64);

    /// A point a decimated recording must keep (the end of thrust, a stall, the finish).
    #[inline(always)]
    fn event(&mut self, t: f64, x: f64, v: f64, a: f64) {
        self.point(t, x, v, a);
    }
}

impl Sink for () {
    #[inline(always)]
    fn point(&mut self, _: f64, _: f64, _: f64, _: f64) {}
}

/// Counts the points of a run (the first pass of a decimated recording).
struct Counter(usize);

impl Sink for Counter {
    fn point(&mut self, _: f64, _: f64, _: f64, _: f64) {
        self.0 += 1;
    }
}

/// Records every `stride`-th point of a run of `total` points, plus its last point and every
/// event, so a recording holds at most [`MAX_TRAJECTORY_POINTS`] points however long the run.
struct Decimator {
    traj: Trajectory,
    stride: usize,
    total: usize,
    seen: usize,
}

impl Sink for Decimator {
    fn point(&mut self, t: f64, x: f64, v: f64, a: f64) {
        if self.seen.is_multiple_of(self.stride) || self.seen + 1 == self.total {
            self.traj.point(t, x, v, a);
        }
        self.seen += 1;
    }

    fn event(&mut self, t: f64, x: f64, v: f64, a: f64) {
        self.traj.point(t, x, v, a);
        self.seen += 1;
    }
}

/// What the thrust stage hands to the coast.
pub(crate) struct ThrustResult {
    pub outcome: Outcome,
    /// Coast start (t1, x1, v1) when thrust ended normally.
    pub coast_from: Option<(f64, f64, f64)>,
}

/// The thrust stage as a state machine, so the scalar loop ([`thrust`]) and the lane-interleaved
/// batch kernel ([`batch`]) share the event handling and bookkeeping (the end of thrust, which
/// the batch kernel locates for a vector of designs, runs the same [`cut_at`]): the caller
/// computes one RK4 step `(x1, v1)` and the acceleration `a1` there, and [`Thrust::advance`]
/// either commits it or handles the event inside it. The integration state (x, v, a) stays with
/// the caller (locals in the scalar loop, lane arrays in the batch kernel).
pub(crate) struct Thrust {
    pub t: f64,
    pub out: Outcome,
}

impl Thrust {
    /// Starts the run at rest: `Ok` with the state to integrate from (x = 0, v = 0, a), or
    /// `Err` with the finished result when the train does not start.
    #[inline]
    pub fn start<S: Sink>(
        tr: &Train,
        dt: f64,
        sink: &mut S,
    ) -> Result<(Thrust, f64), ThrustResult> {
        let mut out = Outcome {
            status: Status::NoStart,
            t_thrust_end_s: None,
            v_thrust_end_m_s: None,
            t_finish_s: None,
            x_stop_m: 0.0,
            t_stop_s: 0.0,
            v_max_m_s: 0.0,
            max_traction_n: 0.0,
            steps: 0,
        };
        let p_rest = tr.ode().pressure(0.0);
        let a_rest = tr.ode().accel_from(p_rest, 0.0);
        if !(tr.f_rest > 0.0) || !tr.is_finite() || !(dt > 0.0) {
            // The train does not move: the drive cannot beat rolling resistance at rest. The
            // wheels then carry the static drive force A_p G P0_gauge (a = 0).
            let static_drive = tr.traction().at(p_rest, 0.0);
            out.max_traction_n = if static_drive.is_finite() {
                static_drive.max(0.0)
            } else {
                0.0
            };
            sink.point(0.0, 0.0, 0.0, 0.0);
            return Err(ThrustResult {
                outcome: out,
                coast_from: None,
            });
        }
        out.max_traction_n = tr.traction().at(p_rest, a_rest);
        sink.point(0.0, 0.0, 0.0, a_rest);
        Ok((Thrust { t: 0.0, out }, a_rest))
    }

    /// Takes the RK4 step from `(x, v, a)` that lands at `(x1, v1)` with acceleration `a1` and
    /// traction `ft1`: commits it and returns `None`, or handles the event inside it (end of thrust, stall,
    /// time limit) and returns the result.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn advance<S: Sink>(
        &mut self,
        tr: &Train,
        dt: f64,
        state: (&mut f64, &mut f64, &mut f64),
        x1: f64,
        v1: f64,
        a1: f64,
        ft1: f64,
        sink: &mut S,
    ) -> Option<ThrustResult> {
        let (x, v, a) = (*state.0, *state.1, *state.2);
        self.out.steps += 1;
        if x1 >= tr.la || !(v1 > 0.0 && x1.is_finite()) || x1 >= tr.finish {
            if let Some(r) = self.event(tr, dt, x, v, a, x1, v1, sink) {
                return Some(r);
            }
        }
        let out = &mut self.out;
        out.max_traction_n = out.max_traction_n.max(ft1);
        out.v_max_m_s = out.v_max_m_s.max(v1).max(peak(v, a, a1, dt));
        self.t += dt;
        *state.0 = x1;
        *state.1 = v1;
        *state.2 = a1;
        sink.point(self.t, x1, v1, a1);
        if self.t > tr.max_time || self.out.steps >= MAX_STEPS {
            self.out.status = if self.t > tr.max_time {
                Status::Stall
            } else {
                Status::StepLimit
            };
            self.out.x_stop_m = x1;
            self.out.t_stop_s = self.t;
            return Some(ThrustResult {
                outcome: self.out,
                coast_from: None,
            });
        }
        None
    }

    /// The end of thrust: the step from the clock `self.t`, cut `hs` into it at L_a with speed
    /// `ve > 0`, traction `ft` there and speed peak `pk` inside the cut step; `steps` counts the
    /// cut step. The one commit of a cut step, for the scalar kernel ([`Thrust::event`]) and
    /// the batch kernel's cuts of many designs (`batch::finish_cuts`) alike. The outcome is
    /// built whole: written field by field and then copied, the copy's wide loads would wait
    /// for the narrow stores.
    #[inline(always)]
    pub(crate) fn ended_at_la(
        &self,
        tr: &Train,
        steps: u32,
        hs: f64,
        ve: f64,
        ft: f64,
        pk: f64,
    ) -> ThrustResult {
        let o = &self.out;
        let te = self.t + hs;
        ThrustResult {
            outcome: Outcome {
                status: Status::Ok,
                t_thrust_end_s: Some(te),
                v_thrust_end_m_s: Some(ve),
                steps,
                max_traction_n: o.max_traction_n.max(ft),
                v_max_m_s: o.v_max_m_s.max(ve).max(pk),
                ..*o
            },
            coast_from: Some((te, tr.la, ve)),
        }
    }

    /// The rare path: something happens inside the step from `(x, v, a)` to `(x1, v1)`.
    #[allow(clippy::too_many_arguments)]
    #[cold]
    #[inline(never)]
    fn event<S: Sink>(
        &mut self,
        tr: &Train,
        dt: f64,
        x: f64,
        v: f64,
        a: f64,
        x1: f64,
        v1: f64,
        sink: &mut S,
    ) -> Option<ThrustResult> {
        let ode = tr.ode();
        let out = &mut self.out;
        let t = self.t;
        if x1 >= tr.la && x1.is_finite() {
            // Cut the step at the end of thrust: the code the batch kernel runs on a vector of
            // waiting designs (`batch::cut_many`), here on one.
            let cut = cut_at(ode, tr.traction(), (x, v, a), (x1, v1), dt, tr.la);
            if cut.ve > 0.0 {
                if tr.finish <= tr.la && x < tr.finish {
                    let end = (cut.xe, cut.ve);
                    out.t_finish_s = Some(t + locate_x(ode, (x, v, a), end, cut.hs, tr.finish));
                }
                sink.event(t + cut.hs, tr.la, cut.ve, cut.ae);
                let steps = self.out.steps;
                return Some(self.ended_at_la(tr, steps, cut.hs, cut.ve, cut.ft, cut.pk));
            }
            // Otherwise the train stalled inside this step before reaching L_a.
        }
        if !(v1 > 0.0 && x1.is_finite()) {
            out.status = Status::Stall;
            if !v1.is_finite() || !x1.is_finite() {
                // The numbers left the range of f64 (absurd inputs): stop where we were.
                out.x_stop_m = x;
                out.t_stop_s = t;
            } else {
                // Stall: locate v = 0 inside the step.
                let (hs, xs) = halt_in_step(ode, (x, v, a), v1, dt);
                sink.event(t + hs, xs, 0.0, 0.0);
                out.x_stop_m = xs.max(0.0);
                out.t_stop_s = t + hs;
                if tr.finish < xs && x < tr.finish {
                    out.t_finish_s = Some(t + locate_x(ode, (x, v, a), (xs, 0.0), hs, tr.finish));
                }
            }
            return Some(ThrustResult {
                outcome: *out,
                coast_from: None,
            });
        }
        // The finish line is crossed during thrust (only when it lies before L_a).
        if x < tr.finish && x1 >= tr.finish {
            out.t_finish_s = Some(t + locate_x(ode, (x, v, a), (x1, v1), dt, tr.finish));
        }
        None
    }
}

/// Where the step of length `dt` from `(x, v, a)`, whose end speed `v1` is not positive, comes
/// to rest under `f`: the time into the step and the position there.
#[inline]
pub(crate) fn halt_in_step<F: ode::Field<f64>>(
    f: F,
    start: (f64, f64, f64),
    v1: f64,
    dt: f64,
) -> (f64, f64) {
    let (x, v, a) = start;
    let guess = if v > v1 { dt * v / (v - v1) } else { dt };
    let hs = root_in_step(&Halt { f, start }, v, dt, guess);
    let (xs, _) = ode::rk4(f, x, v, a, ode::step_lengths(hs));
    (hs, xs)
}

/// Integrates the thrust stage with fixed-step RK4, cutting the last step at L_a. The scalar
/// path.
#[inline]
fn thrust<S: Sink>(tr: &Train, dt: f64, sink: &mut S) -> ThrustResult {
    let (mut th, a0) = match Thrust::start(tr, dt, sink) {
        Ok(started) => started,
        Err(done) => return done,
    };
    th.run(tr, dt, (0.0, 0.0, a0), sink)
}

impl Thrust {
    /// Integrates from the state `(x, v, a)` to the end of the thrust stage: the scalar loop,
    /// the batch kernel's step at width 1.
    #[inline(always)]
    pub fn run<S: Sink>(
        &mut self,
        tr: &Train,
        dt: f64,
        (mut x, mut v, mut a): (f64, f64, f64),
        sink: &mut S,
    ) -> ThrustResult {
        let (ode, traction) = (tr.ode(), tr.traction());
        let h = ode::step_lengths(dt);
        loop {
            let (x1, v1, p1) = ode.rk4_with(x, v, a, h);
            let a1 = ode.accel_from(p1, v1);
            let ft1 = traction.at(p1, a1);
            let state = (&mut x, &mut v, &mut a);
            if let Some(done) = self.advance(tr, dt, state, x1, v1, a1, ft1, sink) {
                return done;
            }
        }
    }
}

/// Runs thrust then coast; returns the outcome and the coast's start (t1, x1, v1), if any.
#[inline]
fn run<S: Sink>(tr: &Train, opts: &SimOptions, sink: &mut S) -> (Outcome, Option<(f64, f64, f64)>) {
    let thrust_end = thrust(tr, opts.dt_s, sink);
    let coast_from = thrust_end.coast_from;
    (coast_after(tr, opts, thrust_end, sink), coast_from)
}

/// Completes a run after its thrust stage: the coast, its stop and (if not yet) the finish.
#[inline]
pub(crate) fn coast_after<S: Sink>(
    tr: &Train,
    opts: &SimOptions,
    thrust_end: ThrustResult,
    sink: &mut S,
) -> Outcome {
    let mut outcome = thrust_end.outcome;
    if let Some((t1, x1, v1)) = thrust_end.coast_from {
        // Each arm ends the outcome itself, and the RK4 coast counts its steps in a local: a
        // coast end shared by the two arms, or an outcome whose field's address is taken, is
        // kept in memory and copied out with loads wider than its stores, which stall until the
        // stores complete (measured: 15 %, and 3.4 % plus 2.5 %, of the batch kernel's samples).
        match opts.coast {
            CoastMethod::ClosedForm => end_coast(&mut outcome, coast::closed_form(tr, t1, x1, v1)),
            CoastMethod::Rk4 => {
                let mut steps = outcome.steps;
                let c = coast::rk4(tr, t1, x1, v1, opts.dt_s, &mut steps, sink);
                outcome.steps = steps;
                end_coast(&mut outcome, c)
            }
        }
    }
    outcome
}

/// The coast's end into the outcome.
#[inline(always)]
fn end_coast(outcome: &mut Outcome, c: coast::CoastEnd) {
    if outcome.steps >= MAX_STEPS {
        outcome.status = Status::StepLimit;
    }
    outcome.x_stop_m = c.x_stop;
    outcome.t_stop_s = c.t_stop;
    if outcome.t_finish_s.is_none() {
        outcome.t_finish_s = c.t_finish;
    }
}

/// What the kernel knows of a design at the start line, before any step: whether the train
/// starts (the net force at rest is positive), and the traction there (N). A run's traction
/// maximum is at least this, so a design that slips here slips in its run; one that does not
/// start has exactly this traction (the static drive) and never finishes. Exactly the numbers
/// [`evaluate`] starts from.
pub(crate) fn start_line(p: &Params, d: &Design, derived: &Derived, dt: f64) -> (bool, f64) {
    let tr = Train::new(p, d, derived);
    match Thrust::start(&tr, dt, &mut ()) {
        Ok((th, _)) => (true, th.out.max_traction_n),
        Err(done) => (false, done.outcome.max_traction_n),
    }
}

/// Simulates one design: the kernel alone, no constraints. Allocates nothing.
pub fn simulate(p: &Params, d: &Design, opts: &SimOptions) -> Outcome {
    let derived = Derived::new(p, d);
    let tr = Train::new(p, d, &derived);
    run(&tr, opts, &mut ()).0
}

/// Simulates one design and checks every constraint. Allocates nothing.
///
/// ```
/// use trainsweep::{evaluate, Design, Params, SimOptions};
/// let e = evaluate(&Params::default(), &Design::TABLE4, &SimOptions::default());
/// assert!((e.outcome.t_finish_s.unwrap() - 5.572101).abs() < 1e-6);
/// assert_eq!(e.violations.names(), ["height", "width", "wheel_slip"]);
/// ```
pub fn evaluate(p: &Params, d: &Design, opts: &SimOptions) -> Evaluation {
    evaluate_derived(p, d, Derived::new(p, d), opts)
}

/// Like [`evaluate`], with derived quantities supplied by the caller instead of the model's
/// rules: a train built from real parts has its own inner radius, piston mass and length.
/// The kernel and the constraints use `derived` as given (plus `d.p0_gauge_pa` and
/// `d.gear_radius_m`). Allocates nothing.
pub fn evaluate_derived(p: &Params, d: &Design, derived: Derived, opts: &SimOptions) -> Evaluation {
    let tr = Train::new(p, d, &derived);
    let (outcome, _) = run(&tr, opts, &mut ());
    finish_evaluation(p, d, derived, outcome)
}

/// The evaluation of a finished run: the design, its derived quantities, the run and its
/// constraints.
pub(crate) fn finish_evaluation(
    p: &Params,
    d: &Design,
    derived: Derived,
    outcome: Outcome,
) -> Evaluation {
    let (margins, violations) = judge(p, d, &derived, &outcome);
    Evaluation {
        design: *d,
        derived,
        outcome,
        margins,
        violations,
    }
}

/// The constraints' margins of a run, and which of them it violates.
#[inline(always)]
pub(crate) fn judge(
    p: &Params,
    d: &Design,
    derived: &Derived,
    outcome: &Outcome,
) -> (Margins, Violations) {
    let margins = Margins::new(p, d, derived, outcome.max_traction_n, outcome.x_stop_m);
    let violations = margins.violations(outcome.status == Status::Ok);
    (margins, violations)
}

/// A recorded run: one row per RK4 step in the thrust stage, then the coast sampled every
/// `dt` from its closed form (or its RK4 steps), ending at the stop. A run of more than
/// [`MAX_TRAJECTORY_POINTS`] points is decimated evenly to at most that many, keeping the
/// first and last points and the events (end of thrust, stall, finish).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Time of each point (s).
    pub t_s: Vec<f64>,
    /// Position along the track (m).
    pub x_m: Vec<f64>,
    /// Speed (m/s).
    pub v_m_s: Vec<f64>,
    /// Acceleration (m/s^2).
    pub a_m_s2: Vec<f64>,
}

impl Sink for Trajectory {
    fn point(&mut self, t: f64, x: f64, v: f64, a: f64) {
        self.t_s.push(t);
        self.x_m.push(x);
        self.v_m_s.push(v);
        self.a_m_s2.push(a);
    }
}

impl Trajectory {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The trajectory as CSV with a header.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t_s,x_m,v_m_s,a_m_s2\n");
        for i in 0..self.len() {
            s.push_str(&format!(
                "{:.9},{:.9},{:.9},{:.9}\n",
                self.t_s[i], self.x_m[i], self.v_m_s[i], self.a_m_s2[i]
            ));
        }
        s
    }
}

/// Simulates one design and records its trajectory (for plots and CSV), decimated to at most
/// [`MAX_TRAJECTORY_POINTS`] points. The evaluation is the same as [`evaluate`]'s, bit for
/// bit: the same loop runs, with a recorder attached.
pub fn record(p: &Params, d: &Design, opts: &SimOptions) -> (Evaluation, Trajectory) {
    record_derived(p, d, Derived::new(p, d), opts)
}

/// Like [`record`], with derived quantities supplied by the caller (see [`evaluate_derived`]).
pub fn record_derived(
    p: &Params,
    d: &Design,
    derived: Derived,
    opts: &SimOptions,
) -> (Evaluation, Trajectory) {
    let tr = Train::new(p, d, &derived);
    // Pass 1 counts the points (no memory), pass 2 keeps an even selection of them.
    let mut counter = Counter(0);
    let (outcome, coast_from) = run(&tr, opts, &mut counter);
    if let (Some((t1, x1, v1)), CoastMethod::ClosedForm) = (coast_from, opts.coast) {
        coast::sample(&tr, t1, x1, v1, &outcome, opts.dt_s, &mut counter);
    }
    // Room for the events and the last point beside the regular picks.
    let total = counter.0;
    let mut rec = Decimator {
        traj: Trajectory::default(),
        stride: total.div_ceil(MAX_TRAJECTORY_POINTS - 8).max(1),
        total,
        seen: 0,
    };
    let (outcome, coast_from) = run(&tr, opts, &mut rec);
    if let (Some((t1, x1, v1)), CoastMethod::ClosedForm) = (coast_from, opts.coast) {
        coast::sample(&tr, t1, x1, v1, &outcome, opts.dt_s, &mut rec);
    }
    (finish_evaluation(p, d, derived, outcome), rec.traj)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `check_dt` by example: the default step passes, one below the range says the range.
    #[test]
    fn example_check_dt() {
        assert!(check_dt(0.006).is_ok());
        let why = check_dt(1e-7).unwrap_err();
        assert!(why.contains("1e-5 ..= 0.1 s"), "{why}");
    }
}
