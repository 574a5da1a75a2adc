//! `trainsweep._trainsweep`: the engine's calls for the Python package (python/trainsweep/).
//!
//! The Python layer turns whatever the caller gives (dicts, pyarrow, Polars, pandas) into
//! plain Arrow arrays (six float64 columns, two string columns) and checks column names and
//! types; this module checks the values row by row with the engine's own checks, runs the
//! batch kernel over a thread pool with the GIL released, and returns the rows as the sweep's
//! own record batch ([`trainsweep::store::record_batch`]), so every result column has the
//! sweep's name, type and value.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use arrow_array::make_array;
use arrow_array::types::Int8Type;
use arrow_array::{
    Array, ArrayRef, DictionaryArray, Float64Array, Int8Array, RecordBatch, StringArray,
};
use arrow_data::ArrayData;
use arrow_pyarrow::PyArrowType;
use arrow_schema::{DataType, Field, Schema};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;

use trainsweep::pipeline::{self, RefineJob, SimulateJob, SweepJob};
use trainsweep::refine::{CheckOptions, Method as RefineMethod, RefineOptions};
use trainsweep::sweep::{Progress, RunOptions, Spec};
use trainsweep::{
    evaluate, evaluate_many, Design, Error, Evaluation, Material, Params, Placement, SimOptions,
    Var, DEFAULT_DT_S,
};

create_exception!(
    trainsweep,
    TrainsweepError,
    PyValueError,
    "Bad input: the message names the column or field, the row, the value and the fix (the CLI's exit code 2)."
);
create_exception!(
    trainsweep,
    InternalError,
    PyRuntimeError,
    "A bug in trainsweep, not the input's fault (the CLI's exit code 70)."
);

/// Designs per call of the batch kernel: the same slices whatever the number of threads.
const SLICE: usize = 256;

/// The engine's error as the Python exception of its kind, with the CLI's message.
fn py_err(e: Error) -> PyErr {
    if e.exit_code() == trainsweep::error::EXIT_INTERNAL {
        InternalError::new_err(e.to_string())
    } else {
        TrainsweepError::new_err(e.to_string())
    }
}

fn bad(message: String) -> PyErr {
    TrainsweepError::new_err(message)
}

/// Runs `f`, turning a panic into [`InternalError`] instead of unwinding into Python.
fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T, Error>) -> Result<T, Error> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".to_string());
            Err(Error::Internal(format!("{what} panicked: {msg}")))
        }
    }
}

/// The model (`model`: a TOML file, or the built-in one) and the checked step.
fn model_and_step(
    model: Option<PathBuf>,
    dt_s: Option<f64>,
) -> Result<(Params, SimOptions), Error> {
    let params = match &model {
        Some(path) => Params::from_file(path).map_err(|e| e.context("model"))?,
        None => Params::default(),
    };
    let sim = SimOptions::with_dt(dt_s.unwrap_or(DEFAULT_DT_S));
    let field = match &model {
        Some(path) => format!("dt_s (with model {})", path.display()),
        None => "dt_s".to_string(),
    };
    sim.check(&params, &field)?;
    Ok((params, sim))
}

/// Checks a design the way `trainsweep simulate` does: finite positive values, then the
/// model's bounds unless `allow_out_of_bounds`. Messages start with `label()` (`row 3: ...`),
/// built only for a design that fails.
fn check_design(
    d: &Design,
    params: &Params,
    allow_out_of_bounds: bool,
    label: impl Fn() -> String,
) -> Result<(), Error> {
    if d.check_values("").is_err() {
        d.check_values(&format!("{}: ", label()))?;
    }
    if !allow_out_of_bounds {
        d.check_bounds(&params.bounds).map_err(|e| {
            let e = match e {
                Error::OutOfBounds {
                    name,
                    value,
                    lo,
                    hi,
                    unit,
                    ..
                } => Error::OutOfBounds {
                    name,
                    value,
                    lo,
                    hi,
                    unit,
                    hint: ", or allow_out_of_bounds=True to evaluate it anyway",
                },
                e => e,
            };
            e.context(label())
        })?;
    }
    Ok(())
}

fn float_column(data: &ArrayData, name: &str) -> PyResult<Float64Array> {
    make_array(data.clone())
        .as_any()
        .downcast_ref::<Float64Array>()
        .cloned()
        .ok_or_else(|| {
            bad(format!(
                "column {name}: expected float64 values from the Python layer, got {}",
                data.data_type()
            ))
        })
}

fn text_column(data: &ArrayData, name: &str) -> PyResult<StringArray> {
    make_array(data.clone())
        .as_any()
        .downcast_ref::<StringArray>()
        .cloned()
        .ok_or_else(|| {
            bad(format!(
                "column {name}: expected strings from the Python layer, got {}",
                data.data_type()
            ))
        })
}

/// Where each design's material or placement comes from: one value for every row, or a
/// column.
enum Names<T> {
    All(T),
    Column(StringArray),
}

impl<T: Copy + std::str::FromStr<Err = Error>> Names<T> {
    fn new(
        keyword: Option<String>,
        column: Option<PyArrowType<ArrayData>>,
        name: &str,
        rows: usize,
    ) -> PyResult<Self> {
        if let Some(k) = keyword {
            return Ok(Names::All(k.parse().map_err(py_err)?));
        }
        let Some(PyArrowType(col)) = column else {
            return Err(bad(format!(
                "column {name} is missing; give it as a column or as the keyword {name}="
            )));
        };
        let col = text_column(&col, name)?;
        if col.len() != rows {
            return Err(bad(format!(
                "column {name} has {} rows where the design columns have {rows}",
                col.len()
            )));
        }
        Ok(Names::Column(col))
    }

    fn get(&self, row: usize, name: &str) -> Result<T, Error> {
        match self {
            Names::All(v) => Ok(*v),
            Names::Column(c) if c.is_null(row) => Err(Error::Input(format!(
                "row {row}: {name} is missing (null); give a name"
            ))),
            Names::Column(c) => c
                .value(row)
                .parse()
                .map_err(|e: Error| e.context(format!("row {row}"))),
        }
    }
}

fn name_dictionary(keys: Vec<i8>, names: Vec<&'static str>) -> ArrayRef {
    Arc::new(DictionaryArray::<Int8Type>::new(
        Int8Array::from(keys),
        Arc::new(StringArray::from(names)),
    ))
}

/// Evaluates the designs of the columns; returns the sweep's record batch of them with a
/// `material` column in front (and no `sample_id`).
#[pyfunction]
#[pyo3(signature = (columns, material_column, placement_column, material, placement, dt_s, model, allow_out_of_bounds, threads))]
#[allow(clippy::too_many_arguments)]
fn evaluate_columns(
    py: Python<'_>,
    columns: Vec<PyArrowType<ArrayData>>,
    material_column: Option<PyArrowType<ArrayData>>,
    placement_column: Option<PyArrowType<ArrayData>>,
    material: Option<String>,
    placement: Option<String>,
    dt_s: Option<f64>,
    model: Option<PathBuf>,
    allow_out_of_bounds: bool,
    threads: Option<usize>,
) -> PyResult<PyArrowType<RecordBatch>> {
    if columns.len() != Var::ALL.len() {
        return Err(InternalError::new_err(format!(
            "expected {} design columns, got {}",
            Var::ALL.len(),
            columns.len()
        )));
    }
    if threads == Some(0) {
        return Err(bad(
            "threads = 0: give at least 1, or None for one per core".to_string(),
        ));
    }
    let cols: Vec<Float64Array> = columns
        .iter()
        .zip(Var::ALL)
        .map(|(c, v)| float_column(&c.0, v.name()))
        .collect::<PyResult<_>>()?;
    let rows = cols[0].len();
    for (c, v) in cols.iter().zip(Var::ALL) {
        if c.len() != rows {
            return Err(bad(format!(
                "column {} has {} rows where {} has {rows}",
                v.name(),
                c.len(),
                Var::ALL[0].name()
            )));
        }
    }
    let materials = Names::<Material>::new(material, material_column, "material", rows)?;
    let placements = Names::<Placement>::new(placement, placement_column, "placement", rows)?;
    let (params, sim) = model_and_step(model, dt_s).map_err(py_err)?;

    // Every row checked before anything runs; the first bad one is the error.
    let mut designs = Vec::with_capacity(rows);
    for row in 0..rows {
        let mut x = [0.0; 6];
        for (k, (c, v)) in cols.iter().zip(Var::ALL).enumerate() {
            if c.is_null(row) {
                return Err(bad(format!(
                    "row {row}: {} is missing (null); give a number in {}",
                    v.name(),
                    v.unit()
                )));
            }
            x[k] = c.value(row);
        }
        let m = materials.get(row, "material").map_err(py_err)?;
        let p = placements.get(row, "placement").map_err(py_err)?;
        let d = Design::from_array(x, m, p);
        check_design(&d, &params, allow_out_of_bounds, || format!("row {row}")).map_err(py_err)?;
        designs.push(d);
    }

    let batch = py
        .detach(|| {
            guarded("evaluate", || {
                let pool = pipeline::thread_pool(threads)?;
                let filler = evaluate(&params, &Design::TABLE4, &sim);
                let mut evals: Vec<Evaluation> = vec![filler; designs.len()];
                pool.install(|| {
                    designs
                        .par_chunks(SLICE)
                        .zip(evals.par_chunks_mut(SLICE))
                        .for_each(|(d, out)| evaluate_many(&params, d, &sim, out));
                });
                let ids: Vec<u64> = (0..evals.len() as u64).collect();
                let batch = trainsweep::store::record_batch(&evals, &ids);
                // The material in front (a sweep's is its partition directory), no sample_id.
                let material = name_dictionary(
                    designs.iter().map(|d| d.material.index() as i8).collect(),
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
            })
        })
        .map_err(py_err)?;
    Ok(PyArrowType(batch))
}

/// Simulates one design as `trainsweep simulate --json` does: returns the JSON object's text
/// and, with `trajectory`, the recorded (t, x, v, a) samples.
#[pyfunction]
#[pyo3(signature = (x, material, placement, dt_s, model, allow_out_of_bounds, trajectory))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn simulate_design(
    py: Python<'_>,
    x: [f64; 6],
    material: String,
    placement: String,
    dt_s: Option<f64>,
    model: Option<PathBuf>,
    allow_out_of_bounds: bool,
    trajectory: bool,
) -> PyResult<(String, Option<[Vec<f64>; 4]>)> {
    let m: Material = material.parse().map_err(py_err)?;
    let p: Placement = placement.parse().map_err(py_err)?;
    let design = Design::from_array(x, m, p);
    let (params, sim) = model_and_step(model, dt_s).map_err(py_err)?;
    check_design(&design, &params, allow_out_of_bounds, || {
        "design".to_string()
    })
    .map_err(py_err)?;
    let job = SimulateJob::new(params, design, sim);
    let (json, traj) = py
        .detach(|| {
            guarded("simulate", || {
                let s = pipeline::simulate(&job);
                let json = serde_json::to_string(&s.json)
                    .map_err(|e| Error::Internal(format!("cannot write the JSON: {e}")))?;
                Ok((json, s.trajectory))
            })
        })
        .map_err(py_err)?;
    let traj = trajectory.then_some([traj.t_s, traj.x_m, traj.v_m_s, traj.a_m_s2]);
    Ok((json, traj))
}

/// Runs a sweep spec into its Parquet dataset, as `trainsweep sweep SPEC`; returns the
/// summary's JSON text (`--json`).
#[pyfunction]
#[pyo3(signature = (spec, out, resume, threads, quiet, model, allow_out_of_bounds, yes))]
#[allow(clippy::too_many_arguments)]
fn sweep_spec(
    py: Python<'_>,
    spec: PathBuf,
    out: Option<PathBuf>,
    resume: bool,
    threads: Option<usize>,
    quiet: bool,
    model: Option<PathBuf>,
    allow_out_of_bounds: bool,
    yes: bool,
) -> PyResult<String> {
    if threads == Some(0) {
        return Err(bad(
            "threads = 0: give at least 1, or None for one per core".to_string(),
        ));
    }
    let stop = Arc::new(AtomicUsize::new(0));
    let stop_run = stop.clone();
    // The sweep runs on its own thread; this one waits with the GIL released and looks for
    // Ctrl-C (Python's signal handlers) in between, which stops the sweep the way SIGINT stops
    // `trainsweep sweep`: every finished chunk file is kept, and resume=True continues.
    let run = std::thread::spawn(move || {
        guarded("sweep", || {
            let params = match &model {
                Some(path) => Params::from_file(path).map_err(|e| e.context("model"))?,
                None => Params::default(),
            };
            let mut s = Spec::from_file(&spec)?;
            if let Some(dir) = &out {
                s.output.dir = dir.clone();
            }
            s.allow_out_of_bounds = allow_out_of_bounds;
            s.model_file = model.clone();
            let job = SweepJob {
                confirmed: yes,
                options: RunOptions {
                    threads,
                    progress: if quiet {
                        Progress::Hidden
                    } else {
                        Progress::Log(Duration::from_secs(60))
                    },
                    resume,
                    shard: None,
                    force: false,
                    stop: Some(stop_run),
                },
                ..SweepJob::new(s, params)
            };
            let summary = if quiet {
                let plan = job.plan(&pipeline::Quiet)?;
                pipeline::sweep(&plan, &job.options, &pipeline::Quiet)
            } else {
                let log = pipeline::Log::new("sweep");
                let plan = job.plan(&log)?;
                pipeline::sweep(&plan, &job.options, &log)
            }
            .map_err(|e| e.context(format!("sweep {}", spec.display())))?;
            Ok(summary.to_json())
        })
    });
    let mut interrupt: Option<PyErr> = None;
    while !run.is_finished() {
        py.detach(|| std::thread::sleep(Duration::from_millis(20)));
        if interrupt.is_none() {
            if let Err(e) = py.check_signals() {
                stop.store(2, Ordering::SeqCst); // as SIGINT
                interrupt = Some(e);
            }
        }
    }
    let result = run
        .join()
        .unwrap_or_else(|_| Err(Error::Internal("the sweep thread panicked".into())));
    let interrupted = |e: &Error| match e {
        Error::Context { inner, .. } => matches!(**inner, Error::Interrupted { .. }),
        e => matches!(e, Error::Interrupted { .. }),
    };
    match (interrupt, result) {
        // A bad spec or a write error stays the error; else Ctrl-C is KeyboardInterrupt.
        (_, Err(e)) if !interrupted(&e) => Err(py_err(e)),
        (Some(e), _) => Err(e),
        (None, r) => r.map_err(py_err),
    }
}

/// Refines a dataset's best candidates, as `trainsweep refine DATASET --json` (its files are
/// written to `out` when given); returns the JSON array's text.
#[pyfunction]
#[pyo3(signature = (dataset, top, method, threads, dt_s, model, out, quiet, check_samples, reduced_check_samples, seed))]
#[allow(clippy::too_many_arguments)]
fn refine_dataset(
    py: Python<'_>,
    dataset: PathBuf,
    top: usize,
    method: String,
    threads: Option<usize>,
    dt_s: Option<f64>,
    model: Option<PathBuf>,
    out: Option<PathBuf>,
    quiet: bool,
    check_samples: usize,
    reduced_check_samples: usize,
    seed: u64,
) -> PyResult<String> {
    for (name, n) in [
        ("check_samples", check_samples),
        ("reduced_check_samples", reduced_check_samples),
    ] {
        if n < 77 {
            return Err(bad(format!(
                "{name} = {n}: give at least 77 (the local check samples every corner)"
            )));
        }
    }
    if threads == Some(0) {
        return Err(bad(
            "threads = 0: give at least 1, or None for one per core".to_string(),
        ));
    }
    if !(1..=10_000).contains(&top) {
        return Err(bad(format!(
            "top = {top}: give 1 ..= 10000 candidates per material and placement"
        )));
    }
    let method = match method.as_str() {
        "reduced" => RefineMethod::Reduced,
        "penalty" => RefineMethod::Penalty,
        _ => {
            return Err(bad(format!(
                "method = {method:?} is not known; use one of: reduced, penalty"
            )))
        }
    };
    py.detach(|| {
        guarded("refine", || {
            let params = match &model {
                Some(path) => Some(Params::from_file(path).map_err(|e| e.context("model"))?),
                None => None,
            };
            let (params, sim) =
                pipeline::dataset_inputs(&dataset, params, model.as_deref(), dt_s, "dt_s")?;
            let plain = method == RefineMethod::Penalty;
            let options = RefineOptions {
                method,
                polish: !plain,
                cross_seeds: if plain { 0 } else { 3 },
                sim,
                check: CheckOptions {
                    samples: check_samples,
                    reduced_samples: reduced_check_samples,
                    seed,
                    ..CheckOptions::default()
                },
                ..RefineOptions::default()
            };
            let job = RefineJob {
                dataset: dataset.clone(),
                top,
                params,
                options,
                threads,
            };
            let result = if quiet {
                pipeline::refine(&job, &pipeline::Quiet)
            } else {
                pipeline::refine(&job, &pipeline::Log::new("refine"))
            }?;
            if let Some(dir) = &out {
                result.write(dir)?;
            }
            serde_json::to_string(&result.json())
                .map_err(|e| Error::Internal(format!("cannot write the JSON: {e}")))
        })
    })
    .map_err(py_err)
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
    m.add_function(wrap_pyfunction!(evaluate_columns, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_design, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_spec, m)?)?;
    m.add_function(wrap_pyfunction!(refine_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(names, m)?)?;
    Ok(())
}
