//! The inputs every call shares: the model and step, the engine's checks of one design, the
//! thread count.

use std::path::PathBuf;

use pyo3::PyResult;

use trainsweep::{Design, Error, Params, SimOptions, DEFAULT_DT_S};

/// The model (`model`: a TOML file, or the built-in one) and the checked step.
pub fn model_and_step(
    model: Option<PathBuf>,
    dt_s: Option<f64>,
) -> Result<(Params, SimOptions), Error> {
    let params = model_file(&model)?.unwrap_or_default();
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
pub fn check_design(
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

/// The model of a call: the file's, or `None` for the dataset's or the built-in one.
pub fn model_file(model: &Option<PathBuf>) -> Result<Option<Params>, Error> {
    model
        .as_ref()
        .map(|path| Params::from_file(path).map_err(|e| e.context("model")))
        .transpose()
}

/// A stage's config from the keyword arguments (JSON of the Python layer, which checked
/// their types): the same struct the command line's flags fill. A key the config does not
/// have (the configs take defaults for missing keys, so serde alone would drop it silently)
/// is a bug of the Python layer, raised as `InternalError`.
pub fn config<C: serde::de::DeserializeOwned + serde::Serialize>(
    json: &str,
    stage: &str,
) -> PyResult<C> {
    let config: C =
        serde_json::from_str(json).map_err(|e| crate::errors::bad(format!("{stage}: {e}")))?;
    let given: serde_json::Value =
        serde_json::from_str(json).map_err(|e| crate::errors::bad(format!("{stage}: {e}")))?;
    let known = serde_json::to_value(&config)
        .map_err(|e| crate::errors::py_err(Error::Internal(format!("{stage}: {e}"))))?;
    if let (Some(given), Some(known)) = (given.as_object(), known.as_object()) {
        if let Some(key) = given.keys().find(|k| !known.contains_key(*k)) {
            return Err(crate::errors::py_err(Error::Internal(format!(
                "{stage}: the keyword {key:?} reached the engine, whose config has no such key"
            ))));
        }
    }
    Ok(config)
}

/// A stage's result written to `out` (when given, with `write`) and its JSON (`json`) as
/// text, without the GIL.
pub fn written_json(
    py: pyo3::Python<'_>,
    out: Option<&std::path::Path>,
    write: impl FnOnce(&std::path::Path) -> Result<(), Error> + Send,
    json: impl FnOnce() -> serde_json::Value + Send,
) -> PyResult<String> {
    py.detach(|| {
        if let Some(dir) = out {
            write(dir)?;
        }
        serde_json::to_string(&json())
            .map_err(|e| Error::Internal(format!("cannot write the JSON: {e}")))
    })
    .map_err(crate::errors::py_err)
}

/// The worker pool of `threads` threads (`None`: one per core), made once per count and kept:
/// a fresh pool per call would pay for its threads, and for their memory arenas' first
/// touches, on every call.
pub fn pool(threads: Option<usize>) -> Result<std::sync::Arc<rayon::ThreadPool>, Error> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static POOLS: OnceLock<Mutex<HashMap<Option<usize>, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let mut pools = POOLS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Some(p) = pools.get(&threads) {
        return Ok(p.clone());
    }
    let p = Arc::new(trainsweep::pipeline::thread_pool(threads)?);
    pools.insert(threads, p.clone());
    Ok(p)
}
