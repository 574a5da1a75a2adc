//! The whole robust study in one call: the robust optima, the trade-off of the winner's
//! material and placement, and the Monte Carlo validation of the robust winner and of the
//! nominal optimum. `trainsweep robust` and `trainsweep run` both call [`study`].

use rayon::prelude::*;

use crate::error::Result;
use crate::model::Params;
use crate::observe::{self, Observer};
use crate::refine::{CandidateSet, RefineOptions, RefineReport};

use super::montecarlo::{monte_carlo, MonteCarlo, DEFAULT_DRAWS};
use super::tradeoff::{trade_off, TradeOff};
use super::{robust_refine, RobustReport, Uncertainty};

/// What the study runs besides the robust optima.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyOptions {
    /// Run the trade-off of the winner's material and placement.
    pub trade_off: bool,
    /// Monte Carlo draws per design (0 skips the validation).
    pub draws: usize,
    /// Seed of the draws.
    pub seed: u64,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            trade_off: true,
            draws: DEFAULT_DRAWS,
            seed: 0,
        }
    }
}

/// Everything [`study`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The robust optima of every material and placement.
    pub robust: RobustReport,
    /// The trade-off of the winner's group, when it ran.
    pub trade_off: Option<TradeOff>,
    /// The robust winner's draws.
    pub mc_robust: Option<MonteCarlo>,
    /// The nominal optimum's draws, its own pressure taken as the gauge setting.
    pub mc_nominal: Option<MonteCarlo>,
}

impl Study {
    /// `100.0 % of 100000` for the robust winner's draws, `-` without them.
    pub fn robust_share_label(&self) -> String {
        self.mc_robust.as_ref().map_or("-".into(), |m| {
            format!("{:.1} % of {}", 100.0 * m.share, m.draws)
        })
    }
}

/// Runs the study (see the module docs). `nominal` is a nominal refinement of the same
/// candidates: its optima seed the robust search and its winner is the nominal optimum of the
/// Monte Carlo comparison.
pub fn study(
    p: &Params,
    set: &CandidateSet,
    unc: Uncertainty,
    opts: &RefineOptions,
    nominal: &RefineReport,
    so: &StudyOptions,
    obs: &dyn Observer,
) -> Result<Study> {
    let robust = robust_refine(p, set, unc, opts, Some(nominal), obs)?;
    let winner = robust.winner();
    let trade_off = match winner {
        Some(w) if so.trade_off => {
            let group = set
                .groups
                .iter()
                .find(|g| g.material == w.material && g.placement == w.placement)
                .expect("the winner's group has candidates");
            let mut seeds = Vec::new();
            seeds.extend(w.optimum.map(|o| o.nominal));
            seeds.extend(w.nominal_optimum);
            Some(trade_off(p, group, unc, opts, &seeds, obs)?)
        }
        _ => None,
    };
    observe::check(obs)?;
    let (mc_robust, mc_nominal) = if so.draws > 0 {
        let r = winner.and_then(|w| w.optimum.map(|o| o.eval.design));
        let n = nominal.winner().map(|e| e.design);
        let jobs = [r, n];
        let mc: Vec<Option<MonteCarlo>> = jobs
            .par_iter()
            .map(|d| d.map(|d| monte_carlo(p, &d, &unc, so.draws, so.seed, &opts.sim)))
            .collect();
        (mc[0].clone(), mc[1].clone())
    } else {
        (None, None)
    };
    Ok(Study {
        robust,
        trade_off,
        mc_robust,
        mc_nominal,
    })
}
