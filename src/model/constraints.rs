//! The race's constraints, each with a margin that is positive or zero when satisfied.
//!
//! | constraint   | margin                                   | unit |
//! |--------------|------------------------------------------|------|
//! | `height`     | tunnel height - H                         | m    |
//! | `width`      | tunnel width - W                          | m    |
//! | `length`     | set-up track - train length               | m    |
//! | `gear`       | r_w - r_g (must be strictly positive)     | m    |
//! | `wheel_slip` | mu_s m g / 2 - max F_t                    | N    |
//! | `finish`     | x_stop - finish line (and the run is ok)  | m    |
//! | `track_end`  | track end - x_stop                        | m    |
//! | `bounds`     | min over variables of the distance to the nearer bound, over the range width | - |

use std::fmt;

use super::{Bounds, Derived, Design, Params, Var};

/// One constraint of the race.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Constraint {
    /// The train is taller than the tunnel.
    Height,
    /// The train is wider than the tunnel.
    Width,
    /// The train is longer than the set-up track behind the start line.
    Length,
    /// The gear radius r_g is not smaller than the wheel radius r_w.
    Gear,
    /// The peak traction force exceeds the static friction limit mu_s m g / 2: the wheels slip.
    WheelSlip,
    /// The train stops short of the finish line, or never starts or stalls.
    Finish,
    /// The train rolls past the end of the track.
    TrackEnd,
    /// A design variable lies outside its allowed range.
    Bounds,
}

impl Constraint {
    /// All of them, in report order.
    pub const ALL: [Constraint; 8] = [
        Constraint::Height,
        Constraint::Width,
        Constraint::Length,
        Constraint::Gear,
        Constraint::WheelSlip,
        Constraint::Finish,
        Constraint::TrackEnd,
        Constraint::Bounds,
    ];

    /// The name used everywhere: CLI, JSON, Parquet.
    pub const fn name(self) -> &'static str {
        match self {
            Constraint::Height => "height",
            Constraint::Width => "width",
            Constraint::Length => "length",
            Constraint::Gear => "gear",
            Constraint::WheelSlip => "wheel_slip",
            Constraint::Finish => "finish",
            Constraint::TrackEnd => "track_end",
            Constraint::Bounds => "bounds",
        }
    }

    /// The unit of the margin.
    pub const fn unit(self) -> &'static str {
        match self {
            Constraint::WheelSlip => "N",
            Constraint::Bounds => "-",
            _ => "m",
        }
    }

    /// The margin's Parquet column name (units in the name).
    pub const fn column(self) -> &'static str {
        match self {
            Constraint::Height => "margin_height_m",
            Constraint::Width => "margin_width_m",
            Constraint::Length => "margin_length_m",
            Constraint::Gear => "margin_gear_m",
            Constraint::WheelSlip => "margin_wheel_slip_n",
            Constraint::Finish => "margin_finish_m",
            Constraint::TrackEnd => "margin_track_end_m",
            Constraint::Bounds => "margin_bounds",
        }
    }

    /// A short description for reports.
    pub const fn describe(self) -> &'static str {
        match self {
            Constraint::Height => "fits under the tunnel roof",
            Constraint::Width => "fits between the tunnel walls",
            Constraint::Length => "fits on the set-up track",
            Constraint::Gear => "pinion smaller than the wheel",
            Constraint::WheelSlip => "wheels do not slip",
            Constraint::Finish => "reaches the finish line",
            Constraint::TrackEnd => "stops before the track ends",
            Constraint::Bounds => "every variable inside its range",
        }
    }

    const fn bit(self) -> u8 {
        1 << (self as u8)
    }
}

impl fmt::Display for Constraint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The set of violated constraints, as a bit mask (no allocation); serialized as their
/// names in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Violations(u8);

impl Violations {
    /// No violation.
    pub const NONE: Violations = Violations(0);

    /// Whether `c` is violated.
    pub fn contains(self, c: Constraint) -> bool {
        self.0 & c.bit() != 0
    }

    /// Marks `c` as violated.
    pub fn insert(&mut self, c: Constraint) {
        self.0 |= c.bit();
    }

    /// Whether nothing is violated.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The raw bit mask (bit i is `Constraint::ALL[i]`).
    pub fn bits(self) -> u8 {
        self.0
    }

    /// The set whose raw bit mask is `bits` (see [`Violations::bits`]).
    pub(crate) fn from_bits(bits: u8) -> Self {
        Violations(bits)
    }

    /// The violated constraints in report order.
    pub fn iter(self) -> impl Iterator<Item = Constraint> {
        Constraint::ALL
            .into_iter()
            .filter(move |c| self.contains(*c))
    }

    /// The names of the violated constraints.
    pub fn names(self) -> Vec<&'static str> {
        self.iter().map(Constraint::name).collect()
    }
}

impl serde::Serialize for Violations {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.iter().map(Constraint::name))
    }
}

/// Every constraint's margin (positive or zero = satisfied, except `gear`: strictly positive).
/// Serialized as a map from each constraint's name to its margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// Tunnel height minus train height H (m).
    pub height_m: f64,
    /// Tunnel width minus train width W (m).
    pub width_m: f64,
    /// Set-up track minus train length (m).
    pub length_m: f64,
    /// Wheel radius minus gear radius, r_w - r_g (m); must be strictly positive.
    pub gear_m: f64,
    /// Static friction limit minus the peak traction force (N).
    pub wheel_slip_n: f64,
    /// Stopping position minus the finish line's (m).
    pub finish_m: f64,
    /// Track end minus the stopping position (m).
    pub track_end_m: f64,
    /// Smallest distance of a variable to its nearer bound, as a fraction of its range's width (-).
    pub bounds: f64,
}

impl Margins {
    /// Computes every margin from the design, its derived quantities and the run's results.
    pub fn new(
        p: &Params,
        d: &Design,
        derived: &Derived,
        max_traction_n: f64,
        x_stop_m: f64,
    ) -> Self {
        Margins {
            height_m: p.tunnel_height_m - derived.height_m,
            width_m: p.tunnel_width_m - derived.width_m,
            length_m: p.setup_track_m - derived.length_m,
            gear_m: p.wheel_radius_m - d.gear_radius_m,
            wheel_slip_n: derived.traction_limit_n - max_traction_n,
            finish_m: x_stop_m - p.finish_line_m,
            track_end_m: p.track_end_m - x_stop_m,
            bounds: bounds_margin(&p.bounds, d),
        }
    }

    /// The margin of one constraint.
    pub fn get(&self, c: Constraint) -> f64 {
        match c {
            Constraint::Height => self.height_m,
            Constraint::Width => self.width_m,
            Constraint::Length => self.length_m,
            Constraint::Gear => self.gear_m,
            Constraint::WheelSlip => self.wheel_slip_n,
            Constraint::Finish => self.finish_m,
            Constraint::TrackEnd => self.track_end_m,
            Constraint::Bounds => self.bounds,
        }
    }

    /// The violated constraints. `run_ok` is false when the train never started or stalled,
    /// which breaks `finish` whatever its margin.
    pub fn violations(&self, run_ok: bool) -> Violations {
        let mut v = Violations::NONE;
        for c in Constraint::ALL {
            let m = self.get(c);
            let ok = match c {
                Constraint::Gear => m > 0.0,
                Constraint::Finish => run_ok && m >= 0.0,
                _ => m >= 0.0,
            };
            // A NaN margin never counts as satisfied.
            if !ok {
                v.insert(c);
            }
        }
        v
    }
}

impl serde::Serialize for Margins {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(Constraint::ALL.map(|c| (c.name(), self.get(c))))
    }
}

/// Smallest normalised distance of any variable to the nearer end of its range: 0 on a bound,
/// negative outside.
fn bounds_margin(bounds: &Bounds, d: &Design) -> f64 {
    Var::ALL
        .into_iter()
        .map(|var| {
            let r = bounds.get(var);
            let x = d.get(var);
            let w = if r.width() > 0.0 { r.width() } else { 1.0 };
            ((x - r.lo).min(r.hi - x)) / w
        })
        .fold(f64::INFINITY, f64::min)
}

/// The scale `s_c` of one constraint's margin: the tunnel height and width, the set-up track,
/// r_w, the design's traction limit `traction_limit_n` (mu_s m g / 2), the run-out (track end
/// minus finish line), and 1 for the bounds margin. See `refine::objective` for the method.
pub fn margin_scale(p: &Params, c: Constraint, traction_limit_n: f64) -> f64 {
    let s = match c {
        Constraint::Height => p.tunnel_height_m,
        Constraint::Width => p.tunnel_width_m,
        Constraint::Length => p.setup_track_m,
        Constraint::Gear => p.wheel_radius_m,
        Constraint::WheelSlip => traction_limit_n,
        Constraint::Finish | Constraint::TrackEnd => p.track_end_m - p.finish_line_m,
        Constraint::Bounds => 1.0,
    };
    if s.is_finite() && s > 0.0 {
        s
    } else {
        1.0
    }
}

/// The normalised violation `V` of a set of margins. `run_ok` is false for a train that never
/// starts or stalls.
pub fn violation_of(p: &Params, m: &Margins, traction_limit_n: f64, run_ok: bool) -> f64 {
    let mut v = 0.0;
    for c in Constraint::ALL {
        let x = m.get(c) / margin_scale(p, c, traction_limit_n);
        v += if x.is_nan() { 1.0 } else { (-x).max(0.0) };
    }
    if !run_ok {
        v += 1.0;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn violations_list_every_broken_constraint_in_order() {
        let mut v = Violations::NONE;
        v.insert(Constraint::WheelSlip);
        v.insert(Constraint::Height);
        assert_eq!(v.names(), ["height", "wheel_slip"]);
        assert!(!v.is_empty());
    }

    #[test]
    fn the_bounds_margin_is_zero_on_a_bound_and_negative_outside() {
        let b = Bounds::default();
        let mut d = Design::TABLE4;
        d.stroke_m = 0.5;
        assert_eq!(bounds_margin(&b, &d), 0.0);
        d.stroke_m = 0.6;
        assert!((bounds_margin(&b, &d) + 0.25).abs() < 1e-12);
    }
}
