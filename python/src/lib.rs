//! `trainsweep._trainsweep`: the engine's calls for the Python package (python/trainsweep/).
//!
//! The Python layer turns whatever the caller gives (dicts, pyarrow, Polars, pandas) into
//! plain Arrow arrays (six float64 columns, two string columns) and checks column names and
//! types; this crate checks the values row by row with the engine's own checks, runs the
//! engine with the GIL released (Ctrl-C raises `KeyboardInterrupt`: [`interrupt`]), and
//! returns the sweep's own record batches and the CLI's own JSON, so every result has the
//! CLI's name, type and value.
//!
//! One file per call: [`evaluate`], [`simulate`], [`sweep`], [`refine`], [`robust`]; what they
//! share is in [`errors`], [`inputs`], [`columns`] and [`interrupt`].

use pyo3::prelude::*;

use trainsweep::{Material, Placement, Var};

mod columns;
mod errors;
mod evaluate;
mod inputs;
mod interrupt;
mod refine;
mod robust;
mod simulate;
mod sweep;

use errors::{InternalError, TrainsweepError};

/// The model the engine uses (`model`: a TOML file, or the built-in one) as the JSON of its
/// parameters: the fixed ones, Table 2's bounds and the densities, as a model file spells them.
#[pyfunction]
#[pyo3(signature = (model))]
fn params_json(model: Option<std::path::PathBuf>) -> PyResult<String> {
    let params = inputs::model_file(&model)
        .map_err(errors::py_err)?
        .unwrap_or_default();
    serde_json::to_string(&params).map_err(|e| InternalError::new_err(e.to_string()))
}

/// The names the engine accepts, canonical spelling.
#[pyfunction]
fn names() -> (Vec<&'static str>, Vec<&'static str>, Vec<&'static str>) {
    (
        Var::ALL.map(|v| v.name()).to_vec(),
        Material::ALL.map(|m| m.name()).to_vec(),
        Placement::ALL.map(|p| p.name()).to_vec(),
    )
}

#[pymodule]
fn _trainsweep(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("TrainsweepError", m.py().get_type::<TrainsweepError>())?;
    m.add("InternalError", m.py().get_type::<InternalError>())?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate_columns, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate_design, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_spec, m)?)?;
    m.add_function(wrap_pyfunction!(refine::refine_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(robust::robust_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(names, m)?)?;
    m.add_function(wrap_pyfunction!(params_json, m)?)?;
    Ok(())
}
