//! `evaluate`: a table of designs through the batch kernel, as the sweep's result columns
//! ([`pipeline::evaluate_rows`]).

use arrow_array::RecordBatch;
use arrow_data::ArrayData;
use arrow_pyarrow::PyArrowType;
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::columns::{Names, Numbers, TextColumn};
use crate::inputs::{check_design, model_and_step};
use crate::interrupt::interruptible;
use trainsweep::pipeline;
use trainsweep::{Design, Error, Material, Params, Placement, Var};

/// The designs of one call, as the caller's columns.
struct Columns {
    x: Numbers,
    materials: Names<Material>,
    placements: Names<Placement>,
}

/// The designs of one call, each row's names resolved: what the kernel reads row by row.
struct Rows<'a> {
    x: &'a Numbers,
    materials: Vec<Option<Material>>,
    placements: Vec<Option<Placement>>,
}

/// Evaluates the designs of the columns; returns the record batches of
/// [`pipeline::evaluate_rows`].
#[pyfunction]
#[pyo3(signature = (columns, material_column, placement_column, material, placement, dt_s, model, allow_out_of_bounds, threads))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_columns(
    py: Python<'_>,
    columns: Vec<Vec<PyArrowType<ArrayData>>>,
    material_column: Option<TextColumn>,
    placement_column: Option<TextColumn>,
    material: Option<String>,
    placement: Option<String>,
    dt_s: Option<f64>,
    model: Option<std::path::PathBuf>,
    allow_out_of_bounds: bool,
    threads: Option<usize>,
) -> PyResult<Vec<PyArrowType<RecordBatch>>> {
    let x = Numbers::new(columns)?;
    let rows = x.rows();
    let cols = Columns {
        x,
        materials: Names::new(material, material_column, "material", rows)?,
        placements: Names::new(placement, placement_column, "placement", rows)?,
    };
    let (params, sim) = model_and_step(model, dt_s).map_err(crate::errors::py_err)?;
    let batches = interruptible(py, "evaluate", None, false, |obs| {
        let stop = obs.stop_flag();
        crate::inputs::pool(threads)?.install(|| {
            let rows = cols.rows();
            cols.check(&rows, &params, allow_out_of_bounds)?;
            let design = |row| rows.design(row).expect("every row was checked");
            pipeline::evaluate_rows_of(&params, rows.len(), &design, &sim, stop.as_deref())
        })
    })?;
    Ok(batches.into_iter().map(PyArrowType).collect())
}

impl Columns {
    fn rows(&self) -> Rows<'_> {
        let n = self.x.rows();
        Rows {
            x: &self.x,
            materials: self.materials.resolve(n),
            placements: self.placements.resolve(n),
        }
    }

    /// Checks every row as `trainsweep simulate` checks one design; the first bad row is the
    /// error. The rows are checked in parallel, and again in order only when one is bad.
    fn check(
        &self,
        rows: &Rows<'_>,
        params: &Params,
        allow_out_of_bounds: bool,
    ) -> Result<(), Error> {
        let check = |row| self.check_row(rows, row, params, allow_out_of_bounds);
        match (0..rows.len()).into_par_iter().try_for_each(check) {
            Ok(()) => Ok(()),
            Err(_) => Err((0..rows.len())
                .find_map(|row| check(row).err())
                .expect("a bad row")),
        }
    }

    fn check_row(
        &self,
        rows: &Rows<'_>,
        row: usize,
        params: &Params,
        allow_out_of_bounds: bool,
    ) -> Result<(), Error> {
        if let Some(k) = self.x.null_at(row) {
            let v = Var::ALL[k];
            return Err(Error::Input(format!(
                "row {row}: {} is missing (null); give a number in {}",
                v.name(),
                v.unit()
            )));
        }
        let Some(d) = rows.design(row) else {
            self.materials.get(row, "material")?;
            self.placements.get(row, "placement")?;
            unreachable!("a row without a name has an error");
        };
        check_design(&d, params, allow_out_of_bounds, || format!("row {row}"))
    }
}

impl Rows<'_> {
    fn len(&self) -> usize {
        self.materials.len()
    }

    /// Row `row` as a design; `None` if its material or placement is missing or unknown.
    fn design(&self, row: usize) -> Option<Design> {
        let x = self.x.values(row);
        Some(Design::from_array(
            x,
            self.materials[row]?,
            self.placements[row]?,
        ))
    }
}
