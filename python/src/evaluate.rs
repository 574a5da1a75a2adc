//! `evaluate`: a table of designs through the batch kernel, as the sweep's result columns.

use std::sync::Arc;

use arrow_array::{Array, Float64Array, RecordBatch};
use arrow_data::ArrayData;
use arrow_pyarrow::PyArrowType;
use arrow_schema::{DataType, Field, Schema};
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::columns::{float_column, name_dictionary, Names};
use crate::errors::{bad, InternalError};
use crate::inputs::{check_design, model_and_step, threads as check_threads};
use crate::interrupt::{interruptible, is_set, stopped, Stop};
use trainsweep::pipeline;
use trainsweep::{
    evaluate, evaluate_many, Design, Error, Evaluation, Material, Params, Placement, SimOptions,
    Var,
};

/// Designs per call of the batch kernel: the same slices whatever the number of threads.
const SLICE: usize = 256;
/// Rows per record batch of the result: Ctrl-C is looked at between them, and only one
/// batch's `Evaluation`s are held beside the output.
const CHUNK: usize = 256 * SLICE;

/// The designs of one call, not yet checked.
struct Columns {
    x: Vec<Float64Array>,
    materials: Names<Material>,
    placements: Names<Placement>,
}

/// Evaluates the designs of the columns; returns the sweep's record batches of them (one per
/// [`CHUNK`] rows, at least one) with a `material` column in front and no `sample_id`.
#[pyfunction]
#[pyo3(signature = (columns, material_column, placement_column, material, placement, dt_s, model, allow_out_of_bounds, threads))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_columns(
    py: Python<'_>,
    columns: Vec<PyArrowType<ArrayData>>,
    material_column: Option<PyArrowType<ArrayData>>,
    placement_column: Option<PyArrowType<ArrayData>>,
    material: Option<String>,
    placement: Option<String>,
    dt_s: Option<f64>,
    model: Option<std::path::PathBuf>,
    allow_out_of_bounds: bool,
    threads: Option<usize>,
) -> PyResult<Vec<PyArrowType<RecordBatch>>> {
    if columns.len() != Var::ALL.len() {
        return Err(InternalError::new_err(format!(
            "expected {} design columns, got {}",
            Var::ALL.len(),
            columns.len()
        )));
    }
    let threads = check_threads(threads)?;
    let x: Vec<Float64Array> = columns
        .iter()
        .zip(Var::ALL)
        .map(|(c, v)| float_column(&c.0, v.name()))
        .collect::<PyResult<_>>()?;
    let rows = x[0].len();
    for (c, v) in x.iter().zip(Var::ALL) {
        if c.len() != rows {
            return Err(bad(format!(
                "column {} has {} rows where {} has {rows}",
                v.name(),
                c.len(),
                Var::ALL[0].name()
            )));
        }
    }
    let cols = Columns {
        x,
        materials: Names::new(material, material_column, "material", rows)?,
        placements: Names::new(placement, placement_column, "placement", rows)?,
    };
    let (params, sim) = model_and_step(model, dt_s).map_err(crate::errors::py_err)?;
    let batches = interruptible(py, "evaluate", |stop| {
        let designs = cols.designs(&params, allow_out_of_bounds)?;
        let pool = pipeline::thread_pool(threads)?;
        pool.install(|| evaluate_chunks(&params, &designs, &sim, stop))
    })?;
    Ok(batches.into_iter().map(PyArrowType).collect())
}

impl Columns {
    /// Every row as a design, each checked as `trainsweep simulate` checks one (the first bad
    /// row is the error).
    fn designs(&self, params: &Params, allow_out_of_bounds: bool) -> Result<Vec<Design>, Error> {
        let rows = self.x[0].len();
        let mut designs = Vec::with_capacity(rows);
        for row in 0..rows {
            let mut x = [0.0; 6];
            for (k, (c, v)) in self.x.iter().zip(Var::ALL).enumerate() {
                if c.is_null(row) {
                    return Err(Error::Input(format!(
                        "row {row}: {} is missing (null); give a number in {}",
                        v.name(),
                        v.unit()
                    )));
                }
                x[k] = c.value(row);
            }
            let m = self.materials.get(row, "material")?;
            let p = self.placements.get(row, "placement")?;
            let d = Design::from_array(x, m, p);
            check_design(&d, params, allow_out_of_bounds, || format!("row {row}"))?;
            designs.push(d);
        }
        Ok(designs)
    }
}

/// The designs through the batch kernel in [`CHUNK`]s, each a record batch, on the current
/// thread pool; stops between chunks once `stop` is set.
fn evaluate_chunks(
    params: &Params,
    designs: &[Design],
    sim: &SimOptions,
    stop: &Stop,
) -> Result<Vec<RecordBatch>, Error> {
    let filler = evaluate(params, &Design::TABLE4, sim);
    let mut evals: Vec<Evaluation> = Vec::with_capacity(designs.len().min(CHUNK));
    let mut batches = Vec::with_capacity(designs.len().div_ceil(CHUNK).max(1));
    for (k, chunk) in designs.chunks(CHUNK).enumerate() {
        if is_set(stop) {
            return Err(stopped((k * CHUNK) as u64, designs.len() as u64));
        }
        evals.clear();
        evals.resize(chunk.len(), filler);
        chunk
            .par_chunks(SLICE)
            .zip(evals.par_chunks_mut(SLICE))
            .for_each(|(d, out)| evaluate_many(params, d, sim, out));
        batches.push(result_batch(&evals)?);
    }
    if batches.is_empty() {
        batches.push(result_batch(&[])?);
    }
    Ok(batches)
}

/// The sweep's record batch of `evals` with the material in front (a sweep's is its
/// partition directory) and no `sample_id`.
fn result_batch(evals: &[Evaluation]) -> Result<RecordBatch, Error> {
    let ids: Vec<u64> = (0..evals.len() as u64).collect();
    let batch = trainsweep::store::record_batch(evals, &ids);
    let material = name_dictionary(
        evals
            .iter()
            .map(|e| e.design.material.index() as i8)
            .collect(),
        Material::ALL.map(|m| m.name()).to_vec(),
    );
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
