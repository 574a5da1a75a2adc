//! The robust model: a design with a gauge setting, evaluated at the worst corners of the
//! uncertainty box and merged into one evaluation the refinement can optimise.
//!
//! For a design whose `p0_gauge_pa` is the setting `P_set` (docs/robust.md proves which corner
//! decides which constraint; [`Corner`]):
//!
//! ```text
//! slow = run(P_set - E, C_r+, C_d+)          finish margin, start/stall, worst t_finish
//! far  = run(P_set + E, C_r-, C_d-)          track-end margin
//! slip = run(P_set + E, C_r+, C_d+, mu_s-)   wheel-slip margin
//! ```
//!
//! The merged evaluation has the design at its setting, the geometric margins (height, width,
//! length, gear) of the design itself, the three run margins of their corners, and a bounds
//! margin over the *setting range* `[lo + E, hi - E]` (the whole band inside Table 2). Its
//! outcome is the slow corner's (so `t_finish_s` is the worst-case finish time, the largest
//! over the box), with the slip corner's largest traction; its derived quantities are the
//! design's, with the slip corner's traction limit and the slip limit on the *setting*
//! `P0_gauge,max(slip corner) - E`. So for fixed other variables its slip and track-end
//! margins fall and its finish margin rises with the setting, as
//! `Model` requires, and refine's root find, polish and checks apply unchanged.
//!
//! Runs that coincide are made once: without coefficient errors the far and slip corners are
//! the same run (two kernel runs per evaluation), and with `E = 0` as well all three are.

use crate::model::{Design, Margins, Params};
use crate::refine::{Build, Ideal, Model};
use crate::sim::{Evaluation, SimOptions};

use super::uncertainty::{Corner, Uncertainty};
use crate::error::Result;

/// The three corner runs of one design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corners {
    /// The slow corner: lowest pressure, highest C_r and C_d; its finish time is the worst case.
    pub slow: Evaluation,
    /// The far corner: highest pressure, lowest C_r and C_d; its stop is the farthest.
    pub far: Evaluation,
    /// The slip corner: highest pressure, highest C_r and C_d, lowest mu_s; the worst wheel slip.
    pub slip: Evaluation,
}

impl Corners {
    /// The run of one corner.
    pub fn get(&self, c: Corner) -> &Evaluation {
        match c {
            Corner::Slow => &self.slow,
            Corner::Far => &self.far,
            Corner::Slip => &self.slip,
        }
    }
}

/// Which corner runs are distinct.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sharing {
    /// slow, far and slip are three runs.
    None,
    /// far and slip are one run (no coefficient error).
    FarIsSlip,
    /// all three are one run (no error at all).
    All,
}

/// The robust model for one uncertainty box (see the module docs), its trains made by a
/// `Build` ([`Ideal`] by default; real parts in the parts search).
#[derive(Debug, Clone, PartialEq)]
pub struct RobustModel<B = Ideal> {
    unc: Uncertainty,
    /// The nominal model (Table 2 bounds).
    nominal: Params,
    /// The nominal model with the pressure bounds narrowed to the setting range: the search
    /// space of the optimiser.
    search: Params,
    slow: Params,
    far: Params,
    slip: Params,
    sharing: Sharing,
    build: B,
}

impl RobustModel {
    /// The robust model of `p` under `unc` (validated), for ideal trains.
    pub fn new(p: &Params, unc: Uncertainty) -> Result<Self> {
        unc.validate(p)?;
        let mut search = p.clone();
        search.bounds.p0_gauge_pa = unc.setting_range(p);
        let slow = unc.corner_params(p, Corner::Slow);
        let far = unc.corner_params(p, Corner::Far);
        let slip = unc.corner_params(p, Corner::Slip);
        let sharing = if far != slip {
            Sharing::None
        } else if unc.gauge_error_pa == 0.0 && slow == far {
            Sharing::All
        } else {
            Sharing::FarIsSlip
        };
        Ok(RobustModel {
            unc,
            nominal: p.clone(),
            search,
            slow,
            far,
            slip,
            sharing,
            build: Ideal,
        })
    }
}

impl<B: Build> RobustModel<B> {
    /// The same box and parameters with trains made by `build`.
    pub fn built<C: Build>(&self, build: C) -> RobustModel<C> {
        RobustModel {
            unc: self.unc,
            nominal: self.nominal.clone(),
            search: self.search.clone(),
            slow: self.slow.clone(),
            far: self.far.clone(),
            slip: self.slip.clone(),
            sharing: self.sharing,
            build,
        }
    }

    /// The uncertainty box.
    pub fn uncertainty(&self) -> &Uncertainty {
        &self.unc
    }

    /// The nominal parameters (Table 2 bounds, nominal coefficients).
    pub fn nominal(&self) -> &Params {
        &self.nominal
    }

    /// The parameters of a corner.
    pub fn corner_params(&self, c: Corner) -> &Params {
        match c {
            Corner::Slow => &self.slow,
            Corner::Far => &self.far,
            Corner::Slip => &self.slip,
        }
    }

    /// `d` with its pressure moved from the setting to the corner's true pressure.
    fn at(&self, c: Corner, d: &Design) -> Design {
        let mut x = *d;
        x.p0_gauge_pa = self.unc.corner_pressure(c, d.p0_gauge_pa);
        x
    }

    /// The corner runs of a design whose `p0_gauge_pa` is the setting.
    pub fn corners(&self, d: &Design, sim: &SimOptions) -> Corners {
        let far = self
            .build
            .evaluate(&self.far, &self.at(Corner::Far, d), sim);
        let slip = match self.sharing {
            Sharing::None => self
                .build
                .evaluate(&self.slip, &self.at(Corner::Slip, d), sim),
            _ => far,
        };
        let slow = match self.sharing {
            Sharing::All => far,
            _ => self
                .build
                .evaluate(&self.slow, &self.at(Corner::Slow, d), sim),
        };
        Corners { slow, far, slip }
    }

    /// The design at its setting with the nominal coefficients.
    pub fn nominal_eval(&self, d: &Design, sim: &SimOptions) -> Evaluation {
        self.build.evaluate(&self.nominal, d, sim)
    }

    /// Merges the corner runs of `d` into one evaluation (see the module docs).
    pub fn merge(&self, d: &Design, c: &Corners) -> Evaluation {
        let mut derived = self.build.derived(&self.search, d);
        derived.traction_limit_n = c.slip.derived.traction_limit_n;
        derived.p0_gauge_max_pa = c.slip.derived.p0_gauge_max_pa - self.unc.gauge_error_pa;
        let mut outcome = c.slow.outcome;
        outcome.max_traction_n = c.slip.outcome.max_traction_n;
        let own = Margins::new(&self.search, d, &derived, 0.0, 0.0);
        let margins = Margins {
            wheel_slip_n: c.slip.margins.wheel_slip_n,
            finish_m: c.slow.margins.finish_m,
            track_end_m: c.far.margins.track_end_m,
            ..own
        };
        let violations = margins.violations(c.slow.outcome.status == crate::sim::Status::Ok);
        Evaluation {
            design: *d,
            derived,
            outcome,
            margins,
            violations,
        }
    }
}

impl<B: Build> Model for RobustModel<B> {
    fn params(&self) -> &Params {
        &self.search
    }

    fn evaluate(&self, design: &Design, sim: &SimOptions) -> Evaluation {
        self.merge(design, &self.corners(design, sim))
    }

    fn evaluate_many(&self, designs: &[Design], sim: &SimOptions, out: &mut [Evaluation]) {
        assert_eq!(designs.len(), out.len(), "one output slot per design");
        let run = |c: Corner| {
            let shifted: Vec<Design> = designs.iter().map(|d| self.at(c, d)).collect();
            let mut o = out.to_vec();
            self.build
                .evaluate_many(self.corner_params(c), &shifted, sim, &mut o);
            o
        };
        let far = run(Corner::Far);
        let slip = match self.sharing {
            Sharing::None => run(Corner::Slip),
            _ => far.clone(),
        };
        let slow = match self.sharing {
            Sharing::All => far.clone(),
            _ => run(Corner::Slow),
        };
        for (i, o) in out.iter_mut().enumerate() {
            let c = Corners {
                slow: slow[i],
                far: far[i],
                slip: slip[i],
            };
            *o = self.merge(&designs[i], &c);
        }
    }

    fn slip_limit(&self, design: &Design) -> f64 {
        let d = self.at(Corner::Slip, design);
        self.build.derived(&self.slip, &d).p0_gauge_max_pa - self.unc.gauge_error_pa
    }

    fn runs_per_eval(&self) -> u32 {
        match self.sharing {
            Sharing::None => 3,
            Sharing::FarIsSlip => 2,
            Sharing::All => 1,
        }
    }
}

#[cfg(test)]
mod tests {
    #[allow(unused_imports)]
    use super::*;

    /// `robust_model` by example.
    #[test]
    fn example_robust_model() {
        use crate::refine::Model;
        use crate::robust::{RobustModel, Uncertainty, PSI_PA};
        use crate::{Design, Params, SimOptions};
        let p = Params::default();
        let m = RobustModel::new(&p, Uncertainty::default()).unwrap();
        let mut d = Design::TABLE4;
        (d.tank_radius_m, d.gear_radius_m, d.p0_gauge_pa) = (0.095, 0.003, 80_000.0);
        let sim = SimOptions::default();
        let c = m.corners(&d, &sim);
        assert_eq!(c.slow.design.p0_gauge_pa, 80_000.0 - PSI_PA);
        let e = m.evaluate(&d, &sim);
        assert_eq!(e.outcome.t_finish_s, c.slow.outcome.t_finish_s); // the worst finish time
        assert_eq!(e.margins.track_end_m, c.far.margins.track_end_m);
        assert_eq!(m.runs_per_eval(), 2); // far and slip coincide without coefficient errors
    }
}
