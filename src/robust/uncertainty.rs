//! The uncertainty box: what may be off on race day, and its worst corners.
//!
//! The team sets the gauge to `P_set`. The gauge reads to within `E` (psi on the command line,
//! Pa here), so the true initial gauge pressure is anywhere in the band
//! `[P_set - E, P_set + E]`. The coefficients of Table 1 are known only to a relative error:
//!
//! ```text
//! P0   in [P_set - E, P_set + E]
//! C_r  in [C_r (1 - f_r),  C_r (1 + f_r)]
//! C_d  in [C_d (1 - f_d),  C_d (1 + f_d)]
//! mu_s in [mu_s (1 - f_mu), mu_s (1 + f_mu)]
//! ```
//!
//! Default: `E` = 1 psi, `f_r = f_d = f_mu = 0`. The whole band must lie inside Table 2's
//! pressure range (the tank's rating), so the setting lives in `[lo + E, hi - E]`
//! ([`Uncertainty::setting_range`]).
//!
//! **Worst corners** (proved in docs/robust.md, checked against dense sampling of the box in
//! `tests/robust.rs`). Along the thrust stage, with `u = v^2` as a function of `x`,
//! `f(x) = A_p G (P(x) - P_atm)`, `k = C_d rho_a A / 2`, `c = C_r m g`, `M = m + m_w`:
//!
//! ```text
//! du/dx = 2 (f(x) - k u - c) / M          (thrust),   du/dx = -2 (k u + c) / m   (coast)
//! F_t(x) = f(x) m / M + (m_w / M) s(x),   ds/dx = 2 k (f(x) - s) / M,   s(0) = c
//! ```
//!
//! `f` grows with `P0` at every `x`; by the comparison theorem `u(x)` (so `v(x)` at every `x`)
//! grows with `P0` and falls with `k` and `c`, so the stop position `x_stop` and the finish time
//! `t_finish = int_0^10 dx / v(x)` are monotone; the traction `F_t(x)` grows with `P0` and `c`
//! everywhere and with `k` where the train still accelerates (where its maximum lies), and
//! `mu_s` enters only the traction limit `mu_s m g / 2`. Hence:
//!
//! | corner | P0 | C_r | C_d | mu_s | decides |
//! |---|---|---|---|---|---|
//! | [`Corner::Slow`] | low | high | high | any | reaching the finish, starting, the worst finish time |
//! | [`Corner::Far`] | high | low | low | any | stopping before the end of the track |
//! | [`Corner::Slip`] | high | high | high | low | wheel slip |

use serde::Serialize;

use crate::error::{Error, Result};
use crate::model::{Params, Range};

pub use crate::model::PSI_PA;

/// The largest relative coefficient error accepted (a coefficient must stay positive).
pub const MAX_RELATIVE_ERROR: f64 = 0.9;

/// What may be off on race day (see the module docs).
///
/// ```
/// use trainsweep::robust::Uncertainty;
/// let u = Uncertainty::default();
/// assert!((u.gauge_error_pa - 6894.757).abs() < 1e-3);
/// let r = u.setting_range(&trainsweep::Params::default());
/// assert!((r.lo - 76_894.757).abs() < 1e-3 && (r.hi - 193_105.243).abs() < 1e-3);
/// ```
///
/// Serialized as in every document: its fields and the gauge error in psi too.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uncertainty {
    /// Gauge reading error `E` (Pa): the true pressure is within `E` of the setting.
    pub gauge_error_pa: f64,
    /// Relative error `f_r` of the rolling resistance coefficient C_r.
    pub rolling_resistance_rel: f64,
    /// Relative error `f_d` of the drag coefficient C_d.
    pub drag_rel: f64,
    /// Relative error `f_mu` of the static friction coefficient mu_s.
    pub friction_rel: f64,
}

impl Default for Uncertainty {
    fn default() -> Self {
        Uncertainty {
            gauge_error_pa: PSI_PA,
            rolling_resistance_rel: 0.0,
            drag_rel: 0.0,
            friction_rel: 0.0,
        }
    }
}

/// A worst corner of the box (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Corner {
    /// Lowest pressure, highest C_r and C_d: the slowest run.
    Slow,
    /// Highest pressure, lowest C_r and C_d: the longest run.
    Far,
    /// Highest pressure, highest C_r and C_d, lowest mu_s: the largest traction against the
    /// smallest grip.
    Slip,
}

impl Corner {
    /// Every corner, in report order.
    pub const ALL: [Corner; 3] = [Corner::Slow, Corner::Far, Corner::Slip];

    /// The name in files and tables.
    pub const fn name(self) -> &'static str {
        match self {
            Corner::Slow => "slow",
            Corner::Far => "far",
            Corner::Slip => "slip",
        }
    }
}

impl Uncertainty {
    /// The gauge error in psi.
    pub fn gauge_error_psi(&self) -> f64 {
        self.gauge_error_pa / PSI_PA
    }

    /// Whether every coefficient is exact (only the gauge is uncertain).
    pub fn coefficients_exact(&self) -> bool {
        self.rolling_resistance_rel == 0.0 && self.drag_rel == 0.0 && self.friction_rel == 0.0
    }

    /// Checks the box against the model: every error finite and non-negative, relative errors
    /// at most `MAX_RELATIVE_ERROR`, and the band `2 E` narrower than Table 2's pressure
    /// range. The message names the flag, the value, the allowed range and the fix.
    ///
    /// ```
    /// use trainsweep::robust::{Uncertainty, PSI_PA};
    /// let p = trainsweep::Params::default();
    /// let u = Uncertainty { gauge_error_pa: 10.0 * PSI_PA, ..Uncertainty::default() };
    /// assert_eq!(
    ///     u.validate(&p).unwrap_err().to_string(),
    ///     "--gauge-psi = 10: the band P_set ± E must fit inside Table 2's pressure range \
    ///      70000..200000 Pa, so E must be at least 0 and below 9.427 psi; pass e.g. --gauge-psi 1"
    /// );
    /// ```
    pub fn validate(&self, p: &Params) -> Result<()> {
        let r = p.bounds.p0_gauge_pa;
        let e_max_psi = 0.5 * r.width() / PSI_PA;
        let e = self.gauge_error_pa;
        if !(e.is_finite() && e >= 0.0 && 2.0 * e < r.width()) {
            return Err(Error::InvalidValue {
                what: "--gauge-psi".into(),
                value: trim(e / PSI_PA),
                reason: format!(
                    "the band P_set ± E must fit inside Table 2's pressure range {}..{} Pa, so E \
                     must be at least 0 and below {e_max_psi:.3} psi; pass e.g. --gauge-psi 1",
                    r.lo, r.hi
                ),
            });
        }
        for (flag, v, what) in [
            ("--cr-rel", self.rolling_resistance_rel, "C_r"),
            ("--cd-rel", self.drag_rel, "C_d"),
            ("--mu-rel", self.friction_rel, "mu_s"),
        ] {
            if !(v.is_finite() && (0.0..=MAX_RELATIVE_ERROR).contains(&v)) {
                return Err(Error::InvalidValue {
                    what: flag.into(),
                    value: trim(v),
                    reason: format!(
                        "the relative error of {what} must be between 0 and \
                         {MAX_RELATIVE_ERROR} (a fraction, 0.2 for ±20 %); pass e.g. {flag} 0.2"
                    ),
                });
            }
        }
        Ok(())
    }

    /// The settings whose whole band lies inside Table 2: `[lo + E, hi - E]`.
    pub fn setting_range(&self, p: &Params) -> Range {
        let r = p.bounds.p0_gauge_pa;
        Range::new(r.lo + self.gauge_error_pa, r.hi - self.gauge_error_pa)
    }

    /// The band of true pressures for a setting: `[P_set - E, P_set + E]`.
    pub fn band(&self, setting_pa: f64) -> Range {
        Range::new(
            setting_pa - self.gauge_error_pa,
            setting_pa + self.gauge_error_pa,
        )
    }

    /// The true pressure of a corner for a setting.
    pub fn corner_pressure(&self, corner: Corner, setting_pa: f64) -> f64 {
        match corner {
            Corner::Slow => setting_pa - self.gauge_error_pa,
            Corner::Far | Corner::Slip => setting_pa + self.gauge_error_pa,
        }
    }

    /// The parameters of a corner: `p` with its coefficients moved to the corner's ends of
    /// their intervals (bounds and everything else unchanged).
    pub fn corner_params(&self, p: &Params, corner: Corner) -> Params {
        let (sr, sd, smu) = match corner {
            Corner::Slow => (1.0, 1.0, 0.0),
            Corner::Far => (-1.0, -1.0, 0.0),
            Corner::Slip => (1.0, 1.0, -1.0),
        };
        self.params_at(p, sr, sd, smu)
    }

    /// The parameters at a point of the coefficient box: each `s` in `[-1, 1]` is the position
    /// in its interval (`-1` the low end, `1` the high end).
    pub fn params_at(&self, p: &Params, s_r: f64, s_d: f64, s_mu: f64) -> Params {
        let mut q = p.clone();
        q.rolling_resistance = p.rolling_resistance * (1.0 + s_r * self.rolling_resistance_rel);
        q.drag_coefficient = p.drag_coefficient * (1.0 + s_d * self.drag_rel);
        q.static_friction = p.static_friction * (1.0 + s_mu * self.friction_rel);
        q
    }

    /// One line for tables and titles: `gauge ±1.00 psi, C_r ±0 %, C_d ±0 %, mu_s ±0 %`.
    pub fn describe(&self) -> String {
        format!(
            "gauge ±{:.2} psi, C_r ±{} %, C_d ±{} %, mu_s ±{} %",
            self.gauge_error_psi(),
            trim(100.0 * self.rolling_resistance_rel),
            trim(100.0 * self.drag_rel),
            trim(100.0 * self.friction_rel)
        )
    }

    /// The box as JSON (see [`Uncertainty`]).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_default()
    }
}

impl Serialize for Uncertainty {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut doc = s.serialize_struct("Uncertainty", 5)?;
        doc.serialize_field("gauge_error_psi", &self.gauge_error_psi())?;
        doc.serialize_field("gauge_error_pa", &self.gauge_error_pa)?;
        doc.serialize_field("rolling_resistance_rel", &self.rolling_resistance_rel)?;
        doc.serialize_field("drag_rel", &self.drag_rel)?;
        doc.serialize_field("friction_rel", &self.friction_rel)?;
        doc.end()
    }
}

/// A number without trailing zeros (`1`, `0.25`).
fn trim(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_relative_error_of_one_is_refused_with_the_flag_and_the_fix() {
        let p = Params::default();
        let u = Uncertainty {
            rolling_resistance_rel: 1.0,
            ..Uncertainty::default()
        };
        assert_eq!(
            u.validate(&p).unwrap_err().to_string(),
            "--cr-rel = 1: the relative error of C_r must be between 0 and 0.9 (a fraction, \
             0.2 for ±20 %); pass e.g. --cr-rel 0.2"
        );
    }

    #[test]
    fn corners_move_each_coefficient_to_the_end_that_hurts() {
        let p = Params::default();
        let u = Uncertainty {
            rolling_resistance_rel: 0.2,
            drag_rel: 0.1,
            friction_rel: 0.05,
            ..Uncertainty::default()
        };
        let slow = u.corner_params(&p, Corner::Slow);
        assert!((slow.rolling_resistance - 0.036).abs() < 1e-15);
        assert!((slow.drag_coefficient - 0.88).abs() < 1e-15);
        assert_eq!(slow.static_friction, 0.7);
        let far = u.corner_params(&p, Corner::Far);
        assert!((far.rolling_resistance - 0.024).abs() < 1e-15);
        assert!((far.drag_coefficient - 0.72).abs() < 1e-15);
        let slip = u.corner_params(&p, Corner::Slip);
        assert!((slip.static_friction - 0.665).abs() < 1e-15);
        assert!((slip.rolling_resistance - 0.036).abs() < 1e-15);
        assert_eq!(u.corner_pressure(Corner::Slow, 80_000.0), 80_000.0 - PSI_PA);
        assert_eq!(u.corner_pressure(Corner::Slip, 80_000.0), 80_000.0 + PSI_PA);
    }
}
