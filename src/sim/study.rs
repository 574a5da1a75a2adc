//! Step-size study: how far the finish time at a step `dt` is from the finish time at a much
//! finer step, over designs spread over the Table 2 box.
//!
//! Designs come from a Halton sequence (bases 2, 3, 5, 7, 11, 13 for the six variables), each
//! point simulated with every material, so every material sees the whole box. Used by
//! `examples/step_study.rs` (the measurement in the README) and `tests/step_accuracy.rs` (its
//! check).

use super::{simulate, SimOptions};
use crate::model::{Design, Material, Params, Placement, Var};

/// Radical inverse of `i` in base `b`: the i-th Halton coordinate in [0, 1).
pub fn halton(mut i: u64, b: u64) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

/// The 64 corners of the box of `p` and `points` Halton points inside it, each with all seven
/// materials. The corners matter: the largest errors sit where the pressure falls fastest
/// (small tank, large piston, large pinion, long stroke).
pub fn box_designs(p: &Params, points: u64) -> Vec<Design> {
    const BASES: [u64; 6] = [2, 3, 5, 7, 11, 13];
    let mut out = Vec::with_capacity((64 + points as usize) * Material::ALL.len());
    for corner in 0..64u32 {
        let mut x = [0.0; 6];
        for (k, var) in Var::ALL.into_iter().enumerate() {
            let r = p.bounds.get(var);
            x[k] = if corner & (1 << k) == 0 { r.lo } else { r.hi };
        }
        for m in Material::ALL {
            out.push(Design::from_array(x, m, Placement::Behind));
        }
    }
    for i in 1..=points {
        let mut x = [0.0; 6];
        for (k, var) in Var::ALL.into_iter().enumerate() {
            let r = p.bounds.get(var);
            x[k] = r.lo + halton(i, BASES[k]) * r.width();
        }
        for m in Material::ALL {
            out.push(Design::from_array(x, m, Placement::Behind));
        }
    }
    out
}

/// Finish-time errors at `dt` against `reference` (finish times at the fine step), for the
/// designs that finish at the fine step. A design that finishes at one step but not the
/// other counts as an infinite error.
pub fn finish_errors(
    p: &Params,
    designs: &[Design],
    reference: &[Option<f64>],
    dt: f64,
) -> Vec<f64> {
    designs
        .iter()
        .zip(reference)
        .filter_map(
            |(d, r)| match (r, simulate(p, d, &SimOptions::with_dt(dt)).t_finish_s) {
                (Some(a), Some(b)) => Some((a - b).abs()),
                (None, None) => None,
                _ => Some(f64::INFINITY),
            },
        )
        .collect()
}

/// Finish times of `designs` at step `dt`.
pub fn finish_times(p: &Params, designs: &[Design], dt: f64) -> Vec<Option<f64>> {
    designs
        .iter()
        .map(|d| simulate(p, d, &SimOptions::with_dt(dt)).t_finish_s)
        .collect()
}
