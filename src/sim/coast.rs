//! The coast stage, x > L_a: m a = -k v^2 - c, with k = C_d rho_a A / 2 and c = C_r m g.
//!
//! Closed form, from the coast start (t1, x1, v1), with v_c = sqrt(c/k), w = sqrt(k c)/m and
//! phi = atan(v1 / v_c):
//!
//! ```text
//! v(t)   = v_c tan(phi - w (t - t1))
//! x(t)   = x1 + (m/k) ln( cos(phi - w (t - t1)) / cos(phi) )
//! t_stop = t1 + phi / w
//! x_stop = x1 + (m / 2k) ln(1 + k v1^2 / c)
//! t(X)   = t1 + (phi - acos(cos(phi) exp(k (X - x1) / m))) / w      for x1 < X <= x_stop
//! ```
//!
//! Without drag (k = 0) it degenerates to constant deceleration c/m, handled exactly.
//! The RK4 coast integrates the same equation with the thrust stage's step, locating the finish
//! and the stop inside their steps; it exists to cross-check the closed form.

use super::events::locate_x;
use super::ode::{self, step_lengths, Field};
use super::{halt_in_step, Outcome, Sink, Train};

/// Coast results.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoastEnd {
    pub t_finish: Option<f64>,
    pub x_stop: f64,
    pub t_stop: f64,
}

/// The exact coast.
#[inline]
pub(crate) fn closed_form(tr: &Train, t1: f64, x1: f64, v1: f64) -> CoastEnd {
    let (kc, cc) = (tr.kc, tr.cc);
    let reach = tr.finish - x1;
    if kc > 0.0 {
        let vc = (cc / kc).sqrt();
        let w = (kc * cc).sqrt();
        let phi = (v1 / vc).atan();
        let x_stop = x1 + (kc * v1 * v1 / cc).ln_1p() / (2.0 * kc);
        let t_stop = t1 + phi / w;
        let t_finish = if reach <= 0.0 {
            Some(t1)
        } else if tr.finish <= x_stop {
            let arg = (phi.cos() * (kc * reach).exp()).min(1.0);
            Some(t1 + (phi - arg.acos()) / w)
        } else {
            None
        };
        CoastEnd {
            t_finish,
            x_stop,
            t_stop,
        }
    } else {
        let x_stop = x1 + v1 * v1 / (2.0 * cc);
        let t_stop = t1 + v1 / cc;
        let t_finish = if reach <= 0.0 {
            Some(t1)
        } else if tr.finish <= x_stop {
            let disc = (v1 * v1 - 2.0 * cc * reach).max(0.0);
            Some(t1 + 2.0 * reach / (v1 + disc.sqrt()))
        } else {
            None
        };
        CoastEnd {
            t_finish,
            x_stop,
            t_stop,
        }
    }
}

/// The coast by fixed-step RK4, events located inside their steps.
pub(crate) fn rk4<S: Sink>(
    tr: &Train,
    t1: f64,
    x1: f64,
    v1: f64,
    dt: f64,
    steps: &mut u32,
    sink: &mut S,
) -> CoastEnd {
    let f = tr.coast();
    let h = step_lengths(dt);
    let (mut t, mut x, mut v) = (t1, x1, v1);
    let mut a = f.accel(x, v);
    let mut t_finish = if x >= tr.finish { Some(t) } else { None };
    loop {
        let (xn, vn) = ode::rk4(f, x, v, a, h);
        *steps += 1;
        if vn <= 0.0 {
            let (hs, xs) = halt_in_step(f, (x, v, a), vn, dt);
            if t_finish.is_none() && xs >= tr.finish {
                t_finish = Some(t + locate_x(f, (x, v, a), (xs, 0.0), hs, tr.finish));
            }
            sink.point(t + hs, xs, 0.0, f.accel(xs, 0.0));
            return CoastEnd {
                t_finish,
                x_stop: xs,
                t_stop: t + hs,
            };
        }
        if t_finish.is_none() && xn >= tr.finish {
            t_finish = Some(t + locate_x(f, (x, v, a), (xn, vn), dt, tr.finish));
        }
        t += dt;
        x = xn;
        v = vn;
        a = f.accel(x, v);
        sink.point(t, x, v, a);
        if *steps >= super::MAX_STEPS {
            // The kernel's hard cap (the caller marks the run `StepLimit`): stop where it is.
            return CoastEnd {
                t_finish,
                x_stop: x,
                t_stop: t,
            };
        }
    }
}

/// Samples the closed-form coast every `dt` (and exactly at the finish and the stop) into `sink`.
pub(crate) fn sample<S: Sink>(
    tr: &Train,
    t1: f64,
    x1: f64,
    v1: f64,
    outcome: &Outcome,
    dt: f64,
    sink: &mut S,
) {
    let (kc, cc) = (tr.kc, tr.cc);
    let at = |tau: f64| -> (f64, f64) {
        if kc > 0.0 {
            let vc = (cc / kc).sqrt();
            let w = (kc * cc).sqrt();
            let phi = (v1 / vc).atan();
            let arg = phi - w * tau;
            (
                x1 + (arg.cos() / phi.cos()).ln() / kc,
                (vc * arg.tan()).max(0.0),
            )
        } else {
            (
                x1 + v1 * tau - 0.5 * cc * tau * tau,
                (v1 - cc * tau).max(0.0),
            )
        }
    };
    let span = outcome.t_stop_s - t1;
    // Every dt, but never more samples than a recording keeps (a very long coast).
    let n = (span / dt)
        .ceil()
        .min(super::MAX_TRAJECTORY_POINTS as f64)
        .max(1.0) as usize;
    let h = span / n as f64;
    let finish = outcome.t_finish_s.filter(|&tf| tf > t1);
    let mut finish_pending = finish.is_some();
    for i in 1..=n {
        let t = t1 + i as f64 * h;
        if let Some(tf) = finish {
            if finish_pending && tf <= t {
                let (x, v) = at(tf - t1);
                sink.event(tf, x, v, tr.coast().accel(x, v));
                finish_pending = false;
            }
        }
        let (x, v) = if i == n {
            (outcome.x_stop_m, 0.0)
        } else {
            at(t - t1)
        };
        sink.point(t, x, v, tr.coast().accel(x, v));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Derived, Design, Params};

    fn train() -> Train {
        let p = Params::default();
        let d = Design::TABLE4;
        Train::new(&p, &d, &Derived::new(&p, &d))
    }

    #[test]
    fn closed_form_and_rk4_coast_agree() {
        let tr = train();
        let exact = closed_form(&tr, 0.89, 1.2, 2.576492);
        let mut steps = 0;
        let num = rk4(&tr, 0.89, 1.2, 2.576492, 1e-3, &mut steps, &mut ());
        assert!(
            (exact.x_stop - num.x_stop).abs() < 1e-10,
            "{exact:?} {num:?}"
        );
        assert!(
            (exact.t_stop - num.t_stop).abs() < 1e-9,
            "{exact:?} {num:?}"
        );
        assert!((exact.t_finish.unwrap() - num.t_finish.unwrap()).abs() < 1e-10);
    }

    #[test]
    fn without_drag_the_coast_is_constant_deceleration() {
        let mut tr = train();
        tr.kc = 0.0;
        let c = closed_form(&tr, 0.0, 0.0, 3.0);
        let decel = tr.cc;
        assert!((c.x_stop - 9.0 / (2.0 * decel)).abs() < 1e-12);
        assert!((c.t_stop - 3.0 / decel).abs() < 1e-12);
    }
}
