//! A table of designs through the batch kernel, as the sweep's record batches: what
//! `trainsweep.evaluate` in Python returns, for any caller.
//!
//! Rows that differ only in their placement (a sweep's own rows read back hold each design
//! point twice) share one run: the run does not depend on the placement
//! (`crate::sweep::with_outcome`), so each distinct design point is simulated once, as the
//! sweep does, and every row gets exactly what [`crate::evaluate`] gives it.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use arrow_array::{ArrayRef, DictionaryArray, Int8Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::model::{Design, Material, Params};
use crate::sim::batch::evaluate_all_into;
use crate::sim::{Evaluation, Outcome, SimOptions};
use crate::store;
use crate::sweep::with_outcome;

/// Rows per record batch of the result: a stop is looked at between batches, and one batch's
/// evaluations are all that is held beside the result.
pub const BATCH_ROWS: usize = 65_536;

/// Evaluates every design, on the current rayon pool (see [`super::thread_pool`]), and
/// returns one row per design in order, in record batches of `BATCH_ROWS` rows (at least
/// one): `material`, then the sweep's columns ([`crate::store::schema()`]) without `sample_id`.
/// Stops between batches with [`Error::Interrupted`] once `stop` is set (to the signal's
/// number). The designs must already be checked (values and bounds).
///
/// ```
/// use trainsweep::pipeline::evaluate_rows;
/// use trainsweep::{Design, Params, Placement, SimOptions};
/// let mut under = Design::TABLE4;
/// under.placement = Placement::Underneath;
/// let batches = evaluate_rows(&Params::default(), &[Design::TABLE4, under], &SimOptions::default(), None).unwrap();
/// assert_eq!(batches[0].num_rows(), 2);
/// assert_eq!(batches[0].schema().field(0).name(), "material");
/// ```
pub fn evaluate_rows(
    params: &Params,
    designs: &[Design],
    sim: &SimOptions,
    stop: Option<&AtomicUsize>,
) -> Result<Vec<RecordBatch>> {
    evaluate_rows_of(params, designs.len(), &|row| designs[row], sim, stop)
}

/// [`evaluate_rows`] of `rows` designs read by `design(row)` when they are needed, so that a
/// caller holding them in columns (Arrow arrays) needs no copy of them all.
pub fn evaluate_rows_of(
    params: &Params,
    rows: usize,
    design: &(dyn Fn(usize) -> Design + Sync),
    sim: &SimOptions,
    stop: Option<&AtomicUsize>,
) -> Result<Vec<RecordBatch>> {
    let stopped = |done: usize| match stop.map(|s| s.load(Ordering::Relaxed)) {
        Some(signal) if signal != 0 => Err(Error::Interrupted {
            signal: signal as i32,
            done: done as u64,
            total: rows as u64,
        }),
        _ => Ok(()),
    };
    let runs = Runs::of(params, rows, design, sim, &stopped)?;
    // The batches side by side, each thread reusing its buffer of evaluations.
    let starts: Vec<usize> = (0..rows).step_by(BATCH_ROWS).collect();
    let mut batches: Vec<RecordBatch> = starts
        .par_iter()
        .map_init(Vec::new, |evals: &mut Vec<Evaluation>, &first| {
            stopped(first)?;
            evals.clear();
            evals.extend(
                (first..rows.min(first + BATCH_ROWS))
                    .map(|row| with_outcome(params, &design(row), runs.of_row(row))),
            );
            result_batch(evals)
        })
        .collect::<Result<_>>()?;
    if batches.is_empty() {
        batches.push(result_batch(&[])?);
    }
    Ok(batches)
}

/// The run of every distinct design point (its six values and material), and which one each
/// row has.
struct Runs {
    outcomes: Vec<Outcome>,
    /// Per row, its design point's index in `outcomes`.
    slot: Vec<u32>,
}

impl Runs {
    fn of(
        params: &Params,
        rows: usize,
        design: &(dyn Fn(usize) -> Design + Sync),
        sim: &SimOptions,
        stopped: &dyn Fn(usize) -> Result<()>,
    ) -> Result<Self> {
        let (firsts, slot) = distinct_points(rows, design)?;
        let filler = crate::sim::batch::blank();
        let mut outcomes = Vec::with_capacity(firsts.len());
        let mut evals = vec![filler; BATCH_ROWS.min(firsts.len())];
        let mut points = Vec::with_capacity(BATCH_ROWS.min(firsts.len()));
        for (k, chunk) in firsts.chunks(BATCH_ROWS).enumerate() {
            stopped(k * BATCH_ROWS)?;
            points.clear();
            points.extend(chunk.iter().map(|&r| design(r as usize)));
            let out = &mut evals[..chunk.len()];
            evaluate_all_into(params, &points, sim, out);
            outcomes.extend(out.iter().map(|e| e.outcome));
        }
        Ok(Runs { outcomes, slot })
    }

    fn of_row(&self, row: usize) -> Outcome {
        self.outcomes[self.slot[row] as usize]
    }
}

/// The first row of each distinct design point, in row order, and each row's index among
/// them. Rows are grouped by a hash of the point (sorted in parallel), then compared exactly.
fn distinct_points(
    rows: usize,
    design: &(dyn Fn(usize) -> Design + Sync),
) -> Result<(Vec<u32>, Vec<u32>)> {
    let n = u32::try_from(rows).map_err(|_| {
        Error::Input(format!(
            "{rows} designs in one call: give at most {} (split the table)",
            u32::MAX
        ))
    })?;
    // (32 bits of hash, row) in one u64, so that the sort moves and compares single words
    let mut keyed: Vec<u64> = (0..n)
        .into_par_iter()
        .map(|r| (point_hash(&design(r as usize)) >> 32) << 32 | r as u64)
        .collect();
    keyed.par_sort_unstable();
    let first = first_rows(rows, &keyed, design);
    let mut firsts = Vec::new();
    let mut slot = vec![0u32; rows];
    for r in 0..rows {
        if first[r] as usize == r {
            slot[r] = firsts.len() as u32;
            firsts.push(r as u32);
        } else {
            slot[r] = slot[first[r] as usize];
        }
    }
    Ok((firsts, slot))
}

/// Per row, the first row of its design point, from the rows sorted by (hash, row), each
/// packed as `hash << 32 | row`.
///
/// Each row of a hash group is paired with the group's first row, and the pairs are
/// compared in the order of their later row: a sweep's twins (the same point with the other
/// placement, a fixed number of rows on) are then read in two ascending streams rather than
/// at random. A pair that differs (a hash collision, or several points behind one hash)
/// sends its row to the exact comparison with every distinct point of its group.
fn first_rows(rows: usize, keyed: &[u64], design: &(dyn Fn(usize) -> Design + Sync)) -> Vec<u32> {
    let hash = |k: u64| (k >> 32) as u32;
    let row = |k: u64| k as u32;
    let mut first: Vec<u32> = (0..rows as u32).collect();
    // (later row, the group's first row, the group's hash)
    let mut pairs: Vec<(u32, u32, u32)> = keyed
        .chunk_by(|&a, &b| hash(a) == hash(b))
        .filter(|g| g.len() > 1)
        .flat_map(|g| g[1..].iter().map(move |&k| (row(k), row(g[0]), hash(k))))
        .collect();
    pairs.par_sort_unstable();
    let same: Vec<bool> = pairs
        .par_iter()
        .map(|&(r, g, _)| same_point(&design(r as usize), &design(g as usize)))
        .collect();
    let mut unsure = Vec::new();
    for (&(r, g, h), same) in pairs.iter().zip(same) {
        if same {
            first[r as usize] = g;
        } else {
            unsure.push((r, h)); // ascending: earlier rows are settled first
        }
    }
    for (r, h) in unsure {
        let group = &keyed[keyed.partition_point(|&k| hash(k) < h)..];
        let d = design(r as usize);
        let same = group
            .iter()
            .take_while(|&&k| hash(k) == h && row(k) < r)
            .map(|&k| row(k))
            .find(|&g| first[g as usize] == g && same_point(&design(g as usize), &d));
        first[r as usize] = same.unwrap_or(r);
    }
    first
}

/// The six values' bits and the material: what the run depends on.
fn point_key(d: &Design) -> [u64; 7] {
    let x = d.to_array();
    [
        x[0].to_bits(),
        x[1].to_bits(),
        x[2].to_bits(),
        x[3].to_bits(),
        x[4].to_bits(),
        x[5].to_bits(),
        d.material.index() as u64,
    ]
}

fn same_point(a: &Design, b: &Design) -> bool {
    point_key(a) == point_key(b)
}

/// A 64-bit mix of [`point_key`] (multiply and rotate; collisions are only slower).
fn point_hash(d: &Design) -> u64 {
    point_key(d).iter().fold(0x9E37_79B9_7F4A_7C15u64, |h, &k| {
        (h ^ k).wrapping_mul(0xBF58_476D_1CE4_E5B9).rotate_left(29)
    })
}

/// The sweep's record batch of `evals` with the material in front (a sweep's is its
/// partition directory) and no `sample_id`.
fn result_batch(evals: &[Evaluation]) -> Result<RecordBatch> {
    let ids: Vec<u64> = (0..evals.len() as u64).collect();
    let batch = store::record_batch(evals, &ids);
    let material: ArrayRef = Arc::new(DictionaryArray::new(
        Int8Array::from_iter_values(evals.iter().map(|e| e.design.material.index() as i8)),
        Arc::new(StringArray::from(Material::ALL.map(|m| m.name()).to_vec())),
    ));
    let schema = batch.schema();
    let mut fields = vec![Field::new(
        "material",
        DataType::Dictionary(Box::new(DataType::Int8), Box::new(DataType::Utf8)),
        false,
    )];
    let mut arrays = vec![material];
    for (f, a) in schema.fields().iter().zip(batch.columns()) {
        if f.name() != "sample_id" {
            fields.push(f.as_ref().clone());
            arrays.push(a.clone());
        }
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
        .map_err(|e| Error::Internal(format!("cannot assemble the result: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Placement;
    use crate::sim::evaluate;
    use crate::sim::study::box_designs;

    /// Rows with repeated points (the same point with both placements, and exact repeats)
    /// get exactly what `evaluate` gives each of them.
    #[test]
    fn every_row_is_what_evaluate_gives_it_repeats_and_twins_included() {
        let p = Params::default();
        let sim = SimOptions::default();
        let mut designs = box_designs(&p, 300); // (64 + 300) x 7 distinct points
        let distinct = designs.len();
        let twins: Vec<Design> = designs
            .iter()
            .step_by(3)
            .map(|d| {
                let mut t = *d;
                t.placement = match d.placement {
                    Placement::Behind => Placement::Underneath,
                    Placement::Underneath => Placement::Behind,
                };
                t
            })
            .collect();
        designs.extend(twins);
        designs.extend_from_within(..500);
        let (firsts, _) = distinct_points(designs.len(), &|r| designs[r]).unwrap();
        assert_eq!(
            firsts.len(),
            distinct,
            "each twin and repeat shares its point's run"
        );
        let batches = evaluate_rows(&p, &designs, &sim, None).unwrap();
        let rows: Vec<Evaluation> = designs.iter().map(|d| evaluate(&p, d, &sim)).collect();
        let ids: Vec<u64> = (0..rows.len() as u64).collect();
        let want = store::record_batch(&rows, &ids);
        let got = &batches[0];
        assert_eq!(got.num_rows(), designs.len());
        for f in want.schema().fields() {
            if f.name() != "sample_id" {
                assert_eq!(
                    got.column_by_name(f.name()),
                    want.column_by_name(f.name()),
                    "{}",
                    f.name()
                );
            }
        }
    }

    /// Points behind one hash (forced here: every row has hash 0) are told apart exactly.
    #[test]
    fn points_behind_one_hash_are_compared_exactly() {
        let p = Params::default();
        let base = box_designs(&p, 2); // 66 x 7 distinct points
        let designs: Vec<Design> = [&base[..], &base[..10], &base[40..50]].concat();
        let keyed: Vec<u64> = (0..designs.len() as u64).collect(); // hash 0, row r
        let first = first_rows(designs.len(), &keyed, &|r| designs[r]);
        let want: Vec<u32> = (0..base.len() as u32).chain(0..10).chain(40..50).collect();
        assert_eq!(first, want);
    }

    #[test]
    fn a_set_stop_ends_the_call_with_interrupted() {
        let p = Params::default();
        let designs = box_designs(&p, 100);
        let stop = AtomicUsize::new(2);
        let e = evaluate_rows(&p, &designs, &SimOptions::default(), Some(&stop)).unwrap_err();
        assert!(matches!(e, Error::Interrupted { signal: 2, .. }), "{e}");
        let empty = evaluate_rows(&p, &[], &SimOptions::default(), None).unwrap();
        assert_eq!((empty.len(), empty[0].num_rows()), (1, 0));
    }
}
