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
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::model::{Constraint, Design, Margins, Material, Params, Placement, Var};
use crate::sim::{Evaluation, Status};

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
    ///
    /// ```
    /// use trainsweep::{evaluate, Design, Params, SimOptions};
    /// use trainsweep::refine::candidates::CandidateSet;
    /// let p = Params::default();
    /// let mut d = Design::TABLE4;
    /// d.tank_radius_m = 0.09;
    /// let rows = (0..5u64).map(|i| {
    ///     d.p0_gauge_pa = 70_000.0 + 2_000.0 * i as f64;
    ///     (i, evaluate(&p, &d, &SimOptions::default()))
    /// });
    /// let set = CandidateSet::from_evaluations(&p, rows, 3);
    /// assert_eq!(set.groups.len(), 1);
    /// assert_eq!(set.groups[0].candidates.len(), 3);
    /// ```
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

/// The error for a path that is not a dataset, saying how to make one.
fn no_dataset(dir: &Path, what: &str) -> Error {
    Error::File {
        path: dir.to_path_buf(),
        message: format!(
            "{what}; make a dataset with `trainsweep sweep sweeps/default.toml` (it writes \
             out/default) and pass its directory"
        ),
    }
}

/// Columns read from each file.
fn projected_columns() -> Vec<&'static str> {
    let mut cols = vec![
        "sample_id",
        "placement",
        "feasible",
        "status",
        "t_finish_s",
        "mass_kg",
    ];
    cols.extend(Var::ALL.map(Var::name));
    cols.extend(Constraint::ALL.map(Constraint::column));
    cols
}

/// Reads the top `k` candidates per material and placement from a sweep dataset, streaming.
pub fn read_candidates(p: &Params, dir: &Path, k: usize) -> Result<CandidateSet> {
    if !dir.exists() {
        return Err(no_dataset(dir, "the dataset directory does not exist"));
    }
    if !dir.is_dir() {
        return Err(no_dataset(dir, "not a directory"));
    }
    let files = list_files(dir)?;
    if files.is_empty() {
        return Err(no_dataset(
            dir,
            "holds no Parquet files (expected material=<name>/part-*.parquet)",
        ));
    }
    // Files in parallel, each into its own heaps; merged in file order. Every kept entry is
    // ranked by (key, sample id), a total order, so the result is the same for any number of
    // threads.
    let per_file: Vec<BTreeMap<(Material, Placement), GroupBuilder>> = files
        .par_iter()
        .map(|(material, path)| {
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

/// What a dataset says about how it was made: the model and the RK4 step of its sweep,
/// from the footer of its first file.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetModel {
    /// The model the sweep ran with (`Params::default()` when the footer has none).
    pub params: Params,
    /// The sweep's RK4 step (s).
    pub dt_s: f64,
    /// The file it was read from.
    pub file: PathBuf,
}

/// Reads the model and step of a dataset (see [`DatasetModel`]); the same errors as
/// [`read_candidates`] for a path that is not a dataset.
pub fn dataset_model(dir: &Path) -> Result<DatasetModel> {
    if !dir.exists() {
        return Err(no_dataset(dir, "the dataset directory does not exist"));
    }
    if !dir.is_dir() {
        return Err(no_dataset(dir, "not a directory"));
    }
    let files = list_files(dir)?;
    let Some((_, file)) = files.into_iter().next() else {
        return Err(no_dataset(
            dir,
            "holds no Parquet files (expected material=<name>/part-*.parquet)",
        ));
    };
    let footer = crate::store::read_footer(&file)?;
    let params = match footer.get(crate::store::dataset::META_MODEL) {
        Some(text) => Params::from_toml(&file, text)?,
        None => Params::default(),
    };
    let dt_s = footer
        .get(crate::store::dataset::META_SPEC)
        .and_then(|s| s.parse::<toml::Table>().ok())
        .and_then(|t| t.get("dt_s").and_then(toml::Value::as_float))
        .unwrap_or(crate::sim::DEFAULT_DT_S);
    Ok(DatasetModel { params, dt_s, file })
}

/// The chunk files of a dataset, with a reader's error for a directory that is not one.
fn list_files(dir: &Path) -> Result<Vec<(Material, PathBuf)>> {
    crate::store::chunk_files(dir).map_err(|e| match e {
        Error::File { .. } => no_dataset(
            dir,
            "is not a trainsweep dataset (it holds files other than \
             material=<name>/part-*.parquet)",
        ),
        other => other,
    })
}

fn file_error(path: &Path, message: String) -> Error {
    Error::File {
        path: path.to_path_buf(),
        message,
    }
}

/// A text column as one code per row (index into `names`), from plain or dictionary strings.
fn codes(
    batch: &RecordBatch,
    column: &str,
    names: &[&str],
    path: &Path,
) -> Result<Vec<Option<usize>>> {
    let col = batch
        .column_by_name(column)
        .ok_or_else(|| file_error(path, format!("has no column `{column}`")))?;
    let lookup = |s: &str| names.iter().position(|n| *n == s);
    if let Some(a) = col.as_string_opt::<i32>() {
        return Ok((0..a.len())
            .map(|i| a.is_valid(i).then(|| lookup(a.value(i))).flatten())
            .collect());
    }
    if let Some(dict) = col.as_any_dictionary_opt() {
        if let Some(values) = dict.values().as_string_opt::<i32>() {
            let map: Vec<Option<usize>> =
                (0..values.len()).map(|i| lookup(values.value(i))).collect();
            let keys = dict.normalized_keys();
            return Ok(keys
                .into_iter()
                .enumerate()
                .map(|(i, key)| {
                    col.is_valid(i)
                        .then(|| map.get(key).copied().flatten())
                        .flatten()
                })
                .collect());
        }
    }
    Err(file_error(
        path,
        format!("column `{column}` is not text ({})", col.data_type()),
    ))
}

fn f64_col<'a>(
    batch: &'a RecordBatch,
    column: &str,
    path: &Path,
) -> Result<&'a arrow_array::Float64Array> {
    batch
        .column_by_name(column)
        .and_then(|c| c.as_primitive_opt::<Float64Type>())
        .ok_or_else(|| file_error(path, format!("has no Float64 column `{column}`")))
}

fn read_file(
    p: &Params,
    path: &Path,
    material: Material,
    k: usize,
    groups: &mut BTreeMap<(Material, Placement), GroupBuilder>,
) -> Result<()> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let perr = |e: parquet::errors::ParquetError| file_error(path, format!("reading Parquet: {e}"));
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(perr)?;
    let wanted = projected_columns();
    let schema = builder.parquet_schema();
    for c in &wanted {
        if !schema.columns().iter().any(|col| col.name() == *c) {
            return Err(file_error(
                path,
                format!(
                    "has no column `{c}`; it is not a trainsweep sweep file (re-run the sweep \
                     with this version of trainsweep)"
                ),
            ));
        }
    }
    let mask = ProjectionMask::columns(schema, wanted.iter().copied());
    let reader = builder
        .with_projection(mask)
        .with_batch_size(BATCH_ROWS)
        .build()
        .map_err(perr)?;
    let placements = Placement::ALL.map(Placement::name);
    let statuses = [Status::Ok.name()];
    for batch in reader {
        let batch = batch.map_err(|e| file_error(path, format!("reading Parquet: {e}")))?;
        let ids = batch
            .column_by_name("sample_id")
            .and_then(|c| c.as_primitive_opt::<UInt64Type>())
            .ok_or_else(|| file_error(path, "has no UInt64 column `sample_id`".into()))?;
        let place = codes(&batch, "placement", &placements, path)?;
        let status = codes(&batch, "status", &statuses, path)?;
        let feasible = batch
            .column_by_name("feasible")
            .and_then(|c| c.as_boolean_opt())
            .ok_or_else(|| file_error(path, "has no Boolean column `feasible`".into()))?;
        let t_finish = f64_col(&batch, "t_finish_s", path)?;
        let mass = f64_col(&batch, "mass_kg", path)?;
        let vars: Vec<&arrow_array::Float64Array> = Var::ALL
            .iter()
            .map(|v| f64_col(&batch, v.name(), path))
            .collect::<Result<_>>()?;
        let margins: Vec<&arrow_array::Float64Array> = Constraint::ALL
            .iter()
            .map(|c| f64_col(&batch, c.column(), path))
            .collect::<Result<_>>()?;
        for i in 0..batch.num_rows() {
            let Some(pl) = place[i] else {
                return Err(file_error(
                    path,
                    format!("row {i} of a batch has an unknown placement"),
                ));
            };
            let placement = Placement::ALL[pl];
            let id = ids.value(i);
            let is_feasible = feasible.value(i);
            let t = t_finish.is_valid(i).then(|| t_finish.value(i));
            let group = groups
                .entry((material, placement))
                .or_insert_with(|| GroupBuilder::new(k));
            // Cheap rejection before building the candidate.
            let m = |c: Constraint| margins[c as usize].value(i);
            let violation = if is_feasible {
                0.0
            } else {
                let mm = Margins {
                    height_m: m(Constraint::Height),
                    width_m: m(Constraint::Width),
                    length_m: m(Constraint::Length),
                    gear_m: m(Constraint::Gear),
                    wheel_slip_n: m(Constraint::WheelSlip),
                    finish_m: m(Constraint::Finish),
                    track_end_m: m(Constraint::TrackEnd),
                    bounds: m(Constraint::Bounds),
                };
                let limit = p.traction_limit_n(mass.value(i));
                violation_of(p, &mm, limit, status[i] == Some(0)).max(f64::MIN_POSITIVE)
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
            let x = std::array::from_fn(|k| vars[k].value(i));
            let cand = Candidate {
                design: Design::from_array(x, material, placement),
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
    }
    Ok(())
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
        let msg = read_candidates(&Params::default(), Path::new("no/such/dir"), 20)
            .unwrap_err()
            .to_string();
        assert_eq!(
            msg,
            "no/such/dir: the dataset directory does not exist; make a dataset with `trainsweep \
             sweep sweeps/default.toml` (it writes out/default) and pass its directory"
        );
    }
}
