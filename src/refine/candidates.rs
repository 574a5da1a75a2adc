//! Starting points for the refinement: the best K designs per material and placement.
//!
//! From a sweep's Parquet dataset (`DIR/material=<name>/part-*.parquet`, the material read from
//! the directory name) the reader streams record batches with a projection of only the columns
//! it needs (`sample_id`, `placement`, the six design variables, `feasible`, `status`,
//! `t_finish_s`, the margins and `mass_kg`), and keeps, per material and placement, two bounded
//! heaps: the K fastest feasible rows (by `t_finish_s`, ties by `sample_id`) and the K least
//! infeasible rows (by the normalised violation of
//! [`objective::violation_of`](super::objective::violation_of), ties by `sample_id`). Files
//! are read in parallel, each into its own heaps, merged at the end; memory holds one batch per
//! thread and 2 K rows per group and file, whatever the size of the dataset.
//!
//! The candidates of a group are its feasible rows, fastest first, filled up to K with the least
//! infeasible ones: the feasible region is often a thin sliver of the Table 2 box, and a
//! polished near-miss is often feasible. The same selection runs on evaluations made in memory
//! ([`CandidateSet::from_evaluations`]), which is how tests and other stages build candidates
//! without a sweep.

use std::cmp::Ordering;
use std::collections::{BTreeMap, BinaryHeap};
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::model::{Design, Material, Params, Placement};
use crate::observe::{self, Observer};
use crate::sim::Evaluation;

use super::objective::violation_of;

/// Rows per record batch read from Parquet.
const BATCH_ROWS: usize = 1 << 15;

/// Where a candidate came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// A sweep row (its `sample_id`).
    Sweep { sample_id: u64 },
    /// The fastest feasible design of a local check that beat the previous optimum.
    CheckRestart,
    /// The end of a screened exploration corner (the corner's index, bit k = high level of the
    /// k-th non-pressure variable).
    Explore { index: u64 },
    /// The optimum of another material or placement (cross-seeding).
    Seed {
        material: Material,
        placement: Placement,
    },
    /// Given directly (a library caller, the handout's guess).
    Given,
}

impl Source {
    /// A short label for tables and files: `sweep:<id>`, `check`, `given`.
    pub fn label(&self) -> String {
        match self {
            Source::Sweep { sample_id } => format!("sweep:{sample_id}"),
            Source::CheckRestart => "check".into(),
            Source::Explore { index } => format!("explore:{index}"),
            Source::Seed {
                material,
                placement,
            } => format!("seed:{material}/{placement}"),
            Source::Given => "given".into(),
        }
    }
}

/// One starting design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub design: Design,
    pub source: Source,
    /// Whether the design is feasible (as the sweep saw it).
    pub feasible: bool,
    /// Its finish time, if it finishes.
    pub t_finish_s: Option<f64>,
    /// Its normalised violation (0 when feasible).
    pub violation: f64,
}

impl Candidate {
    /// A candidate from an evaluation.
    pub fn from_evaluation(p: &Params, e: &Evaluation, source: Source) -> Self {
        Candidate {
            design: e.design,
            source,
            feasible: e.feasible(),
            t_finish_s: e.outcome.t_finish_s,
            violation: super::objective::violation(p, e),
        }
    }

    fn sample_id(&self) -> u64 {
        match self.source {
            Source::Sweep { sample_id } => sample_id,
            _ => u64::MAX,
        }
    }
}

/// A heap entry ordered by (key, sample id): the heap's top is the worst kept entry.
#[derive(Debug, Clone, Copy)]
struct Ranked {
    key: f64,
    id: u64,
    cand: Candidate,
}

impl PartialEq for Ranked {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Ranked {}
impl PartialOrd for Ranked {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Ranked {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key.total_cmp(&other.key).then(self.id.cmp(&other.id))
    }
}

/// The K smallest entries seen.
#[derive(Debug, Clone)]
struct TopK {
    k: usize,
    heap: BinaryHeap<Ranked>,
}

impl TopK {
    fn new(k: usize) -> Self {
        TopK {
            k,
            heap: BinaryHeap::with_capacity(k + 1),
        }
    }

    /// Whether an entry with this key and id would be kept (cheap test before building it).
    fn wants(&self, key: f64, id: u64) -> bool {
        if self.heap.len() < self.k {
            return self.k > 0;
        }
        let top = self.heap.peek().expect("a full heap is not empty");
        key.total_cmp(&top.key).then(id.cmp(&top.id)) == Ordering::Less
    }

    fn push(&mut self, key: f64, cand: Candidate) {
        let id = cand.sample_id();
        if self.wants(key, id) {
            self.heap.push(Ranked { key, id, cand });
            if self.heap.len() > self.k {
                self.heap.pop();
            }
        }
    }

    fn sorted(self) -> Vec<Candidate> {
        self.heap
            .into_sorted_vec()
            .into_iter()
            .map(|r| r.cand)
            .collect()
    }
}

/// Collects the candidates of one material and placement.
#[derive(Debug, Clone)]
struct GroupBuilder {
    rows: u64,
    feasible_rows: u64,
    feasible: TopK,
    infeasible: TopK,
}

impl GroupBuilder {
    fn new(k: usize) -> Self {
        GroupBuilder {
            rows: 0,
            feasible_rows: 0,
            feasible: TopK::new(k),
            infeasible: TopK::new(k),
        }
    }

    fn push(&mut self, c: Candidate) {
        self.rows += 1;
        if c.feasible {
            self.feasible_rows += 1;
            self.feasible.push(c.t_finish_s.unwrap_or(f64::INFINITY), c);
        } else {
            self.infeasible.push(c.violation, c);
        }
    }

    /// Adds another builder's rows and kept entries.
    fn merge(&mut self, other: GroupBuilder) {
        self.rows += other.rows;
        self.feasible_rows += other.feasible_rows;
        for r in other.feasible.heap {
            self.feasible.push(r.key, r.cand);
        }
        for r in other.infeasible.heap {
            self.infeasible.push(r.key, r.cand);
        }
    }

    fn finish(self, material: Material, placement: Placement, k: usize) -> GroupCandidates {
        let feasible = self.feasible.sorted();
        let infeasible = self.infeasible.sorted();
        let best_sample = feasible.first().copied();
        let closest_miss = infeasible.first().copied();
        let mut candidates = feasible;
        let fill = k.saturating_sub(candidates.len());
        candidates.extend(infeasible.into_iter().take(fill));
        GroupCandidates {
            material,
            placement,
            rows: self.rows,
            feasible_rows: self.feasible_rows,
            best_sample,
            closest_miss,
            candidates,
        }
    }
}

/// The candidates of one material and placement.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupCandidates {
    pub material: Material,
    pub placement: Placement,
    /// Rows of this group in the source.
    pub rows: u64,
    /// Feasible rows among them.
    pub feasible_rows: u64,
    /// The fastest feasible row, if any: what the refinement is compared with.
    pub best_sample: Option<Candidate>,
    /// The least infeasible row, if any.
    pub closest_miss: Option<Candidate>,
    /// Starting points: feasible rows fastest first, then the least infeasible ones, K in all
    /// (fewer when the source has fewer rows).
    pub candidates: Vec<Candidate>,
}

/// Candidates for every material and placement present, in Table 3 then placement order.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateSet {
    /// Candidates kept per group (K).
    pub top_k: usize,
    /// One entry per material and placement present.
    pub groups: Vec<GroupCandidates>,
    /// Where they came from (a dataset directory), if from disk.
    pub dataset: Option<PathBuf>,
}

/// Builds a set from per-group builders.
fn collect(
    builders: BTreeMap<(Material, Placement), GroupBuilder>,
    k: usize,
    dataset: Option<PathBuf>,
) -> CandidateSet {
    CandidateSet {
        top_k: k,
        groups: builders
            .into_iter()
            .map(|((m, pl), b)| b.finish(m, pl, k))
            .collect(),
        dataset,
    }
}

impl CandidateSet {
    /// The top `k` candidates per group from evaluations made in memory; each evaluation comes
    /// with its sample id (used for ties and labels).
    pub fn from_evaluations(
        p: &Params,
        rows: impl IntoIterator<Item = (u64, Evaluation)>,
        k: usize,
    ) -> Self {
        let mut groups: BTreeMap<(Material, Placement), GroupBuilder> = BTreeMap::new();
        for (id, e) in rows {
            let key = (e.design.material, e.design.placement);
            groups
                .entry(key)
                .or_insert_with(|| GroupBuilder::new(k))
                .push(Candidate::from_evaluation(
                    p,
                    &e,
                    Source::Sweep { sample_id: id },
                ));
        }
        collect(groups, k, None)
    }

    /// Total number of candidates.
    pub fn len(&self) -> usize {
        self.groups.iter().map(|g| g.candidates.len()).sum()
    }

    /// Whether there are no candidates at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Reads the top `k` candidates per material and placement from a sweep dataset, streaming.
///
/// `files` are the chunk files to read (those of `dir`: [`crate::store::dataset_files`], or the
/// valid ones of a survey); `obs` is asked before each file whether to stop.
pub fn read_candidates(
    p: &Params,
    dir: &Path,
    files: &[(Material, PathBuf)],
    k: usize,
    obs: &dyn Observer,
) -> Result<CandidateSet> {
    // Files in parallel, each into its own heaps; merged in file order. Every kept entry is
    // ranked by (key, sample id), a total order, so the result is the same for any number of
    // threads.
    let per_file: Vec<BTreeMap<(Material, Placement), GroupBuilder>> = files
        .par_iter()
        .map(|(material, path)| {
            observe::check(obs)?;
            let mut groups = BTreeMap::new();
            read_file(p, path, *material, k, &mut groups)?;
            Ok(groups)
        })
        .collect::<Result<_>>()?;
    let mut groups: BTreeMap<(Material, Placement), GroupBuilder> = BTreeMap::new();
    for file in per_file {
        for (key, b) in file {
            match groups.entry(key) {
                std::collections::btree_map::Entry::Vacant(v) => {
                    v.insert(b);
                }
                std::collections::btree_map::Entry::Occupied(mut o) => o.get_mut().merge(b),
            }
        }
    }
    Ok(collect(groups, k, Some(dir.to_path_buf())))
}

/// The rows of one chunk file into `groups`' heaps.
fn read_file(
    p: &Params,
    path: &Path,
    material: Material,
    k: usize,
    groups: &mut BTreeMap<(Material, Placement), GroupBuilder>,
) -> Result<()> {
    crate::store::read_rows(path, material, BATCH_ROWS, |rows| {
        for i in 0..rows.len() {
            let Some(placement) = rows.placement(i) else {
                return Err(Error::File {
                    path: path.to_path_buf(),
                    message: format!("row {i} of a batch has an unknown placement"),
                });
            };
            let id = rows.sample_id(i);
            let is_feasible = rows.feasible(i);
            let t = rows.t_finish_s(i);
            let group = groups
                .entry((material, placement))
                .or_insert_with(|| GroupBuilder::new(k));
            // Cheap rejection before building the candidate.
            let violation = if is_feasible {
                0.0
            } else {
                let limit = p.traction_limit_n(rows.mass_kg(i));
                violation_of(p, &rows.margins(i), limit, rows.ok(i)).max(f64::MIN_POSITIVE)
            };
            let (heap, key) = if is_feasible {
                (&group.feasible, t.unwrap_or(f64::INFINITY))
            } else {
                (&group.infeasible, violation)
            };
            group.rows += 1;
            group.feasible_rows += u64::from(is_feasible);
            if !heap.wants(key, id) {
                continue;
            }
            let cand = Candidate {
                design: rows.design(i, placement),
                source: Source::Sweep { sample_id: id },
                feasible: is_feasible,
                t_finish_s: t,
                violation,
            };
            if is_feasible {
                group.feasible.push(key, cand);
            } else {
                group.infeasible.push(key, cand);
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(id: u64, t: f64) -> Candidate {
        Candidate {
            design: Design::TABLE4,
            source: Source::Sweep { sample_id: id },
            feasible: true,
            t_finish_s: Some(t),
            violation: 0.0,
        }
    }

    #[test]
    fn the_heap_keeps_the_k_smallest_with_ties_by_sample_id() {
        let mut top = TopK::new(3);
        for (id, t) in [(5, 2.0), (1, 3.0), (2, 1.0), (3, 2.0), (4, 9.0), (0, 2.0)] {
            top.push(t, cand(id, t));
        }
        let ids: Vec<u64> = top.sorted().iter().map(Candidate::sample_id).collect();
        assert_eq!(ids, [2, 0, 3]);
    }

    #[test]
    fn a_missing_dataset_says_how_to_make_one() {
        let msg = crate::store::dataset_files(Path::new("no/such/dir"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            msg,
            "no/such/dir: the dataset directory does not exist; make a dataset with `trainsweep \
             sweep sweeps/default.toml` (it writes out/default) and pass its directory"
        );
    }
    /// `from_evaluations` by example.
    #[test]
    fn example_from_evaluations() {
        use crate::refine::candidates::CandidateSet;
        use crate::{evaluate, Design, Params, SimOptions};
        let p = Params::default();
        let mut d = Design::TABLE4;
        d.tank_radius_m = 0.09;
        let rows = (0..5u64).map(|i| {
            d.p0_gauge_pa = 70_000.0 + 2_000.0 * i as f64;
            (i, evaluate(&p, &d, &SimOptions::default()))
        });
        let set = CandidateSet::from_evaluations(&p, rows, 3);
        assert_eq!(set.groups.len(), 1);
        assert_eq!(set.groups[0].candidates.len(), 3);
    }
}
