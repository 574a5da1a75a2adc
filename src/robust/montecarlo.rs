//! Monte Carlo validation: uniform draws in the uncertainty box, each a run of the kernel.
//!
//! Draw `i` of seed `s` is a pure function of `(s, i)` (splitmix64, one stream per
//! coordinate), so the result is the same for any number of threads:
//!
//! ```text
//! P0   = P_set + E (2 u_0 - 1)
//! C_r  = C_r (1 + f_r (2 u_1 - 1)),  C_d = C_d (1 + f_d (2 u_2 - 1)),  mu_s = mu_s (1 + f_mu (2 u_3 - 1))
//! ```
//!
//! A draw is a **legal run** when the train starts, reaches the finish line, stops before the
//! end of the track, does not slip and fits the tunnel and the set-up track: every race rule.
//! Whether the drawn true pressure lies inside Table 2's design range is counted apart
//! (`outside_table2`): for a robust setting it always does. When only the gauge is uncertain
//! every draw shares the nominal coefficients, and the draws go through the sweep kernel
//! ([`evaluate_many`]) in parallel chunks of 8 lanes; otherwise each draw has its own
//! parameters and goes through the same kernel one design at a time.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::Serialize;

use crate::model::{Constraint, Design, Params};
use crate::sample::perm::splitmix;
use crate::sim::{evaluate, evaluate_many, Evaluation, SimOptions};

use super::Uncertainty;

/// Draws per parallel chunk.
const CHUNK: usize = 4096;

/// The default number of draws.
pub const DEFAULT_DRAWS: usize = 100_000;

/// What the draws found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MonteCarlo {
    /// Draws made.
    pub draws: usize,
    /// The seed.
    pub seed: u64,
    /// The gauge setting (Pa).
    pub setting_pa: f64,
    /// Draws that are legal runs.
    pub legal: usize,
    /// `legal / draws`.
    pub share: f64,
    /// Draws whose true pressure lies outside Table 2's range.
    pub outside_table2: usize,
    /// Draws that break each race rule (a draw may break several).
    pub violated: BTreeMap<&'static str, usize>,
    /// Fastest finish time of the legal draws (s).
    pub t_finish_min_s: Option<f64>,
    /// Slowest finish time of the legal draws (s).
    pub t_finish_max_s: Option<f64>,
}

/// A uniform number in `[0, 1)` from 53 bits of `splitmix(seed, 4 i + k)`.
fn uniform(seed: u64, i: u64, k: u64) -> f64 {
    (splitmix(seed, 4 * i + k) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Draw `i`: the design at its true pressure and the coefficients (as positions in `[-1, 1]`).
fn draw(d: &Design, unc: &Uncertainty, seed: u64, i: u64) -> (Design, [f64; 3]) {
    let s: [f64; 4] = std::array::from_fn(|k| 2.0 * uniform(seed, i, k as u64) - 1.0);
    let mut x = *d;
    x.p0_gauge_pa = d.p0_gauge_pa + unc.gauge_error_pa * s[0];
    (x, [s[1], s[2], s[3]])
}

/// Tallies of one chunk.
#[derive(Debug, Clone, Default)]
struct Tally {
    legal: usize,
    outside: usize,
    violated: BTreeMap<&'static str, usize>,
    t_min: Option<f64>,
    t_max: Option<f64>,
}

impl Tally {
    fn add(&mut self, p: &Params, e: &Evaluation) {
        let mut legal = true;
        for c in e.violations.iter() {
            if c != Constraint::Bounds {
                legal = false;
                *self.violated.entry(c.name()).or_default() += 1;
            }
        }
        if !p.bounds.p0_gauge_pa.contains(e.design.p0_gauge_pa) {
            self.outside += 1;
        }
        if legal {
            self.legal += 1;
            if let Some(t) = e.outcome.t_finish_s {
                self.t_min = Some(self.t_min.map_or(t, |m| m.min(t)));
                self.t_max = Some(self.t_max.map_or(t, |m| m.max(t)));
            }
        }
    }

    fn merge(mut self, o: Tally) -> Tally {
        self.legal += o.legal;
        self.outside += o.outside;
        for (k, v) in o.violated {
            *self.violated.entry(k).or_default() += v;
        }
        let pick = |a: Option<f64>, b: Option<f64>, f: fn(f64, f64) -> f64| match (a, b) {
            (Some(x), Some(y)) => Some(f(x, y)),
            (x, y) => x.or(y),
        };
        self.t_min = pick(self.t_min, o.t_min, f64::min);
        self.t_max = pick(self.t_max, o.t_max, f64::max);
        self
    }
}

/// `draws` uniform draws in the box around the setting `d.p0_gauge_pa` (see the module docs).
///
/// ```
/// use trainsweep::robust::{monte_carlo, Uncertainty};
/// use trainsweep::{Design, Params, SimOptions};
/// let p = Params::default();
/// let mut d = Design::TABLE4;
/// (d.tank_radius_m, d.gear_radius_m, d.p0_gauge_pa) = (0.095, 0.003, 72_000.0);
/// let mc = monte_carlo(&p, &d, &Uncertainty::default(), 1000, 7, &SimOptions::default());
/// assert_eq!(mc.draws, 1000);
/// assert!(mc.legal < 1000 && mc.legal > 0); // this train runs off the track when the gauge reads low
/// ```
pub fn monte_carlo(
    p: &Params,
    d: &Design,
    unc: &Uncertainty,
    draws: usize,
    seed: u64,
    sim: &SimOptions,
) -> MonteCarlo {
    let chunks: Vec<(usize, usize)> = (0..draws)
        .step_by(CHUNK)
        .map(|s| (s, (s + CHUNK).min(draws)))
        .collect();
    let shared = unc.coefficients_exact();
    let tally = chunks
        .par_iter()
        .map(|&(s, e)| {
            let mut t = Tally::default();
            let drawn: Vec<(Design, [f64; 3])> =
                (s..e).map(|i| draw(d, unc, seed, i as u64)).collect();
            if shared {
                let designs: Vec<Design> = drawn.iter().map(|x| x.0).collect();
                let mut out = vec![evaluate(p, d, sim); designs.len()];
                evaluate_many(p, &designs, sim, &mut out);
                for ev in &out {
                    t.add(p, ev);
                }
            } else {
                let mut out = [evaluate(p, d, sim)];
                for (x, c) in &drawn {
                    let q = unc.params_at(p, c[0], c[1], c[2]);
                    evaluate_many(&q, std::slice::from_ref(x), sim, &mut out);
                    t.add(p, &out[0]);
                }
            }
            t
        })
        .reduce(Tally::default, Tally::merge);
    MonteCarlo {
        draws,
        seed,
        setting_pa: d.p0_gauge_pa,
        legal: tally.legal,
        share: if draws > 0 {
            tally.legal as f64 / draws as f64
        } else {
            0.0
        },
        outside_table2: tally.outside,
        violated: tally.violated,
        t_finish_min_s: tally.t_min,
        t_finish_max_s: tally.t_max,
    }
}
