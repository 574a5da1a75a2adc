//! Reading a dataset back for the stages after the sweep: which files it has (with the error
//! that says how to make one when it is not a dataset), the model and step it was made with
//! (from a footer), and its rows streamed file by file as batches of the columns a stage
//! reads ([`Rows`]), with a projection, so memory holds one batch per thread whatever the
//! size of the dataset.

use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use arrow_array::{Array, BooleanArray, Float64Array, RecordBatch, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;

use crate::error::{Error, Result};
use crate::model::{Constraint, Design, Margins, Material, Params, Placement, Var};
use crate::sim::{Status, DEFAULT_DT_S};

use super::dataset::{self, META_MODEL, META_SPEC};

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

/// The chunk files of a dataset in material then chunk order; an error that says how to make
/// a dataset when `dir` is none (missing, not a directory, other files, no chunk file).
pub fn dataset_files(dir: &Path) -> Result<Vec<(Material, PathBuf)>> {
    if !dir.exists() {
        return Err(no_dataset(dir, "the dataset directory does not exist"));
    }
    if !dir.is_dir() {
        return Err(no_dataset(dir, "not a directory"));
    }
    let files = dataset::chunk_files(dir).map_err(|e| match e {
        Error::File { .. } => no_dataset(
            dir,
            "is not a trainsweep dataset (it holds files other than \
             material=<name>/part-*.parquet)",
        ),
        other => other,
    })?;
    if files.is_empty() {
        return Err(no_dataset(
            dir,
            "holds no Parquet files (expected material=<name>/part-*.parquet)",
        ));
    }
    Ok(files)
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

/// Reads the model and step of a dataset (see [`DatasetModel`]); the errors of
/// [`dataset_files`] for a path that is not a dataset.
pub fn dataset_model(dir: &Path) -> Result<DatasetModel> {
    let (_, file) = dataset_files(dir)?.swap_remove(0);
    let footer = dataset::read_footer(&file)?;
    let params = match footer.get(META_MODEL) {
        Some(text) => Params::from_toml(&file, text)?,
        None => Params::default(),
    };
    let dt_s = footer
        .get(META_SPEC)
        .and_then(|s| s.parse::<toml::Table>().ok())
        .and_then(|t| t.get("dt_s").and_then(toml::Value::as_float))
        .unwrap_or(DEFAULT_DT_S);
    Ok(DatasetModel { params, dt_s, file })
}

fn file_error(path: &Path, message: String) -> Error {
    Error::File {
        path: path.to_path_buf(),
        message,
    }
}

/// The columns [`Rows`] reads.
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

/// One record batch of a chunk file, as the columns a later stage reads: each row's sample
/// id, placement, verdict, finish time, mass, margins and design.
pub struct Rows<'a> {
    material: Material,
    ids: &'a UInt64Array,
    placement: Vec<Option<usize>>,
    status_ok: Vec<Option<usize>>,
    feasible: &'a BooleanArray,
    t_finish: &'a Float64Array,
    mass: &'a Float64Array,
    vars: Vec<&'a Float64Array>,
    margins: Vec<&'a Float64Array>,
}

impl Rows<'_> {
    /// Rows in the batch.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Row `i`'s sample id.
    pub fn sample_id(&self, i: usize) -> u64 {
        self.ids.value(i)
    }

    /// Row `i`'s placement (`None`: a name this engine does not know).
    pub fn placement(&self, i: usize) -> Option<Placement> {
        self.placement[i].map(|k| Placement::ALL[k])
    }

    /// Whether row `i` is feasible.
    pub fn feasible(&self, i: usize) -> bool {
        self.feasible.value(i)
    }

    /// Whether row `i`'s run ended normally (status `ok`).
    pub fn ok(&self, i: usize) -> bool {
        self.status_ok[i] == Some(0)
    }

    /// Row `i`'s finish time, if it finishes.
    pub fn t_finish_s(&self, i: usize) -> Option<f64> {
        self.t_finish.is_valid(i).then(|| self.t_finish.value(i))
    }

    /// Row `i`'s total mass, kg.
    pub fn mass_kg(&self, i: usize) -> f64 {
        self.mass.value(i)
    }

    /// Row `i`'s margins.
    pub fn margins(&self, i: usize) -> Margins {
        let m = |c: Constraint| self.margins[c as usize].value(i);
        Margins {
            height_m: m(Constraint::Height),
            width_m: m(Constraint::Width),
            length_m: m(Constraint::Length),
            gear_m: m(Constraint::Gear),
            wheel_slip_n: m(Constraint::WheelSlip),
            finish_m: m(Constraint::Finish),
            track_end_m: m(Constraint::TrackEnd),
            bounds: m(Constraint::Bounds),
        }
    }

    /// Row `i`'s design, at `placement`.
    pub fn design(&self, i: usize, placement: Placement) -> Design {
        let x = std::array::from_fn(|k| self.vars[k].value(i));
        Design::from_array(x, self.material, placement)
    }
}

/// Streams the chunk file `path` (of `material`) in batches of `batch_rows` rows, each handed
/// to `f` as [`Rows`]. An error names the file and what is wrong with it.
pub fn read_rows(
    path: &Path,
    material: Material,
    batch_rows: usize,
    mut f: impl FnMut(&Rows<'_>) -> Result<()>,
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
        .with_batch_size(batch_rows)
        .build()
        .map_err(perr)?;
    let placements = Placement::ALL.map(Placement::name);
    let statuses = [Status::Ok.name()];
    for batch in reader {
        let batch = batch.map_err(|e| file_error(path, format!("reading Parquet: {e}")))?;
        let f64s = |names: &[&str]| -> Result<Vec<&Float64Array>> {
            names.iter().map(|&c| f64_col(&batch, c, path)).collect()
        };
        let rows = Rows {
            material,
            ids: batch
                .column_by_name("sample_id")
                .and_then(|c| c.as_primitive_opt::<UInt64Type>())
                .ok_or_else(|| file_error(path, "has no UInt64 column `sample_id`".into()))?,
            placement: codes(&batch, "placement", &placements, path)?,
            status_ok: codes(&batch, "status", &statuses, path)?,
            feasible: batch
                .column_by_name("feasible")
                .and_then(|c| c.as_boolean_opt())
                .ok_or_else(|| file_error(path, "has no Boolean column `feasible`".into()))?,
            t_finish: f64_col(&batch, "t_finish_s", path)?,
            mass: f64_col(&batch, "mass_kg", path)?,
            vars: f64s(&Var::ALL.map(Var::name))?,
            margins: f64s(&Constraint::ALL.map(Constraint::column))?,
        };
        f(&rows)?;
    }
    Ok(())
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
