//! The proof of optimality: a dense local search around each reported optimum with the sweep
//! kernel.
//!
//! Around the optimum `x*` the check builds the box `x*_i ± h (hi_i - lo_i)` for every one of
//! the six variables (default `h` = 1 % of each Table 2 range), clipped to the bounds, and
//! evaluates at least [`CheckOptions::samples`] designs in it with
//! [`evaluate_many`](crate::sim::batch::evaluate_many): the 64 corners, the 12 axis points
//! `x* ± h e_i` and the centre, then a Halton sequence (bases 2, 3, 5, 7, 11, 13; the seed
//! offsets the index) filling the rest. Chunks run in parallel with rayon; the fastest feasible
//! design is chosen by finish time, ties by sample index, so the answer is the same for any
//! number of threads. The optimum passes when no feasible design in the box beats it by more
//! than `tolerance_s` (default 1e-6 s).
//!
//! Uniform samples rarely land on the thin feasible sliver around a corner optimum, so a second
//! check ([`reduced_check`]) takes the same box and sequence with every sample's pressure set to
//! its best pressure: each sample then sits on the boundary where the optimum lives. An optimum
//! is accepted only when it passes both.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::model::{Design, Params, Var};
use crate::observe::{self, Observer};
use crate::sim::study::halton;
use crate::sim::{Evaluation, SimOptions};

use super::fiber::lockstep_here;
use super::model::Model;
use super::pressure::best_pressure;

/// Designs per parallel chunk.
const CHUNK: usize = 4096;

/// Halton bases, one per design variable.
const BASES: [u64; 6] = [2, 3, 5, 7, 11, 13];

/// How to run the local check (`--check-samples`, `--reduced-check-samples`, `--check-box`,
/// `--seed`; the same names as keys).
#[derive(Debug, Clone, Copy, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct CheckOptions {
    /// Designs evaluated by each optimum's local check (at least 77: corners, axis points,
    /// centre).
    #[arg(long = "check-samples", value_name = "N", default_value_t = 100_000,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(77..))]
    #[serde(rename = "check_samples")]
    pub samples: usize,
    /// Designs of each optimum's reduced local check (each set to its best pressure).
    #[arg(long = "reduced-check-samples", value_name = "N", default_value_t = 4096,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(77..))]
    #[serde(rename = "reduced_check_samples")]
    pub reduced_samples: usize,
    /// Half-width of the local check's box, as a fraction of each variable's range.
    #[arg(long = "check-box", value_name = "FRACTION", default_value_t = 0.01,
          value_parser = parse_fraction)]
    #[serde(rename = "check_box")]
    pub half_width: f64,
    /// The optimum passes when nothing in the box is faster by more than this (s).
    #[arg(skip = 1e-6)]
    #[serde(skip_deserializing)]
    pub tolerance_s: f64,
    /// Seed of the local checks' samples (and of robust's Monte Carlo draws); the results are
    /// the same for the same seed.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
}

/// A `--check-box` value.
fn parse_fraction(s: &str) -> std::result::Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 0.5 => Ok(v),
        Ok(v) => Err(format!(
            "{v} is outside 0 < FRACTION <= 0.5; pass e.g. 0.01 for ±1 % of each range"
        )),
        Err(_) => Err("not a number; pass e.g. 0.01 for ±1 % of each range".into()),
    }
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            samples: 100_000,
            half_width: 0.01,
            tolerance_s: 1e-6,
            seed: 0,
            reduced_samples: 4096,
        }
    }
}

/// What the local check found (serialized without the optimum's time, with the best design
/// as its finish time `best_t_finish_s`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LocalCheck {
    /// Designs evaluated.
    pub samples: usize,
    /// How many of them are feasible.
    pub feasible: usize,
    /// The fastest feasible design in the box, if any.
    #[serde(rename = "best_t_finish_s", serialize_with = "t_finish")]
    pub best: Option<Evaluation>,
    /// The optimum's finish time (s).
    #[serde(skip)]
    pub optimum_t_s: f64,
    /// How much faster the box's best is than the optimum (s); negative or zero when the
    /// optimum is the fastest.
    pub gain_s: f64,
    /// Whether nothing beats the optimum by more than the tolerance.
    pub passed: bool,
    /// The half-width used (fraction of each range).
    pub half_width: f64,
    /// The tolerance used (s).
    pub tolerance_s: f64,
    /// Kernel evaluations used (the reduced check's root finds take several per sample).
    pub kernel_evals: u64,
}

/// A design's finish time, if any.
fn t_finish<S: serde::Serializer>(e: &Option<Evaluation>, s: S) -> Result<S::Ok, S::Error> {
    e.and_then(|e| e.outcome.t_finish_s).serialize(s)
}

/// The clipped box around `center`: `(lo, hi)` per variable in [`Var::ALL`] order.
fn check_box(p: &Params, center: &Design, h: f64) -> [(f64, f64); 6] {
    std::array::from_fn(|k| {
        let var = Var::ALL[k];
        let r = p.bounds.get(var);
        let x = center.get(var);
        let w = h * r.width();
        ((x - w).max(r.lo), (x + w).min(r.hi))
    })
}

/// Sample `i` of the box: corners, axis points, centre, then Halton points.
fn sample(center: &Design, b: &[(f64, f64); 6], i: usize, seed: u64) -> Design {
    let c = center.to_array();
    let x: [f64; 6] = if i < 64 {
        std::array::from_fn(|k| if i & (1 << k) == 0 { b[k].0 } else { b[k].1 })
    } else if i < 76 {
        let (k, up) = ((i - 64) / 2, (i - 64) % 2 == 1);
        let mut x = c;
        x[k] = if up { b[k].1 } else { b[k].0 };
        x
    } else if i == 76 {
        c
    } else {
        let j = (i - 76) as u64 + seed.wrapping_mul(1_000_003);
        std::array::from_fn(|k| b[k].0 + halton(j, BASES[k]) * (b[k].1 - b[k].0))
    };
    Design::from_array(x, center.material, center.placement)
}

/// Runs the local check around `optimum` (a feasible evaluation with a finish time).
pub fn local_check(
    model: &(impl Model + Sync + ?Sized),
    optimum: &Evaluation,
    sim: &SimOptions,
    opts: &CheckOptions,
    obs: &dyn Observer,
) -> Result<LocalCheck> {
    scan(model, optimum, opts.samples.max(77), opts, |designs| {
        observe::check(obs)?;
        let mut out = vec![*optimum; designs.len()];
        model.evaluate_many(&designs, sim, &mut out);
        let n = out.len() as u64 * u64::from(model.runs_per_eval());
        Ok((out, n))
    })
}

/// The reduced local check: the same box and sample sequence, but every sample's pressure is
/// replaced by its best pressure ([`best_pressure`](super::pressure::best_pressure())), so every sample lies on the boundary
/// where the optimum lives. Far more of them are feasible, and a design that a plain
/// Nelder-Mead left short of the end of a ridge (slightly faster designs exist along it, but
/// the feasible set around it is a thin sliver that uniform samples rarely hit) fails this
/// check where it passes [`local_check`]. Uses [`CheckOptions::reduced_samples`] samples.
pub fn reduced_check(
    model: &(impl Model + Sync + ?Sized),
    optimum: &Evaluation,
    sim: &SimOptions,
    opts: &CheckOptions,
    obs: &dyn Observer,
) -> Result<LocalCheck> {
    scan(
        model,
        optimum,
        opts.reduced_samples.max(77),
        opts,
        |designs| {
            // The samples' root finds side by side on this thread (scan spreads the chunks).
            let found = lockstep_here(model, sim, designs, obs, |f, d| best_pressure(f, &d, sim))?;
            let evals = found.iter().map(|ch| u64::from(ch.evals)).sum();
            Ok((found.into_iter().map(|ch| ch.eval).collect(), evals))
        },
    )
}

/// Evaluates samples `0..n` of the box around `optimum` in parallel chunks with
/// `eval(designs)` and reduces them to the fastest feasible one (ties by index).
fn scan(
    model: &(impl Model + ?Sized),
    optimum: &Evaluation,
    n: usize,
    opts: &CheckOptions,
    eval: impl Fn(Vec<Design>) -> Result<(Vec<Evaluation>, u64)> + Sync,
) -> Result<LocalCheck> {
    let center = optimum.design;
    let b = check_box(model.params(), &center, opts.half_width);
    let chunks: Vec<(usize, usize)> = (0..n)
        .step_by(CHUNK)
        .map(|s| (s, (s + CHUNK).min(n)))
        .collect();
    type Best = Option<(f64, usize, Evaluation)>;
    let reduce = |a: Result<(usize, Best, u64)>, b: Result<(usize, Best, u64)>| {
        let (a, b) = (a?, b?);
        let best = match (a.1, b.1) {
            (Some(x), Some(y)) => Some(if (y.0, y.1) < (x.0, x.1) { y } else { x }),
            (x, y) => x.or(y),
        };
        Ok((a.0 + b.0, best, a.2 + b.2))
    };
    let (feasible, best, kernel_evals) = chunks
        .par_iter()
        .map(|&(s, e)| {
            let designs = (s..e).map(|i| sample(&center, &b, i, opts.seed)).collect();
            let (out, evals) = eval(designs)?;
            let mut feasible = 0usize;
            let mut best: Best = None;
            for (j, ev) in out.iter().enumerate() {
                if let (true, Some(t)) = (ev.feasible(), ev.outcome.t_finish_s) {
                    feasible += 1;
                    if best.is_none_or(|b| t < b.0) {
                        best = Some((t, s + j, *ev));
                    }
                }
            }
            Ok((feasible, best, evals))
        })
        .reduce(|| Ok((0, None, 0)), reduce)?;
    let t_opt = optimum.outcome.t_finish_s.unwrap_or(f64::INFINITY);
    let gain = best.map_or(f64::NEG_INFINITY, |b| t_opt - b.0);
    Ok(LocalCheck {
        samples: n,
        feasible,
        best: best.map(|b| b.2),
        optimum_t_s: t_opt,
        gain_s: gain,
        passed: optimum.feasible() && !(gain > opts.tolerance_s),
        half_width: opts.half_width,
        tolerance_s: opts.tolerance_s,
        kernel_evals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refine::{Ideal, Nominal};
    use crate::Quiet;

    /// A feasible train below its best pressure (Table 4 with a slimmer tank and gear, at
    /// 72 kPa): neither check may call it an optimum.
    fn below_its_best() -> (Params, SimOptions, Evaluation) {
        let (p, opts) = (Params::default(), SimOptions::default());
        let mut d = Design::TABLE4;
        (d.tank_radius_m, d.gear_radius_m, d.p0_gauge_pa) = (0.095, 0.003, 72_000.0);
        let e = crate::evaluate(&p, &d, &opts);
        assert!(e.feasible());
        (p, opts, e)
    }

    /// `local_check` by example.
    #[test]
    fn example_local_check() {
        let (p, opts, e) = below_its_best();
        let check = CheckOptions {
            samples: 2000,
            ..Default::default()
        };
        let c = local_check(&Nominal(&p, Ideal), &e, &opts, &check, &Quiet).unwrap();
        // a pressure 1 % of its range higher is still feasible and faster: not an optimum
        assert!(!c.passed && c.gain_s > 1e-3);
    }

    /// `reduced_check` by example.
    #[test]
    fn example_reduced_check() {
        let (p, opts, e) = below_its_best();
        let check = CheckOptions {
            reduced_samples: 200,
            ..Default::default()
        };
        let c = reduced_check(&Nominal(&p, Ideal), &e, &opts, &check, &Quiet).unwrap();
        assert!(!c.passed && c.feasible > 100);
    }
}
