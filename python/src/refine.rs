//! `refine`: a dataset's best candidates polished by Nelder-Mead, as `trainsweep refine`.

use std::path::PathBuf;

use pyo3::prelude::*;

use crate::errors::bad;
use crate::inputs::{dataset_model, written_json};
use crate::interrupt::abandonable;
use trainsweep::pipeline::{self, RefineJob};
use trainsweep::refine::{CheckOptions, Method, RefineOptions};

/// Refines a dataset's best candidates, as `trainsweep refine DATASET --json` (its files are
/// written to `out` when given); returns the JSON array's text.
#[pyfunction]
#[pyo3(signature = (dataset, top, method, threads, dt_s, model, out, quiet, check_samples, reduced_check_samples, seed))]
#[allow(clippy::too_many_arguments)]
pub fn refine_dataset(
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
    let method = match method.as_str() {
        "reduced" => Method::Reduced,
        "penalty" => Method::Penalty,
        _ => {
            return Err(bad(format!(
                "method = {method:?} is not known; use one of: reduced, penalty"
            )))
        }
    };
    let result = abandonable(py, "refine", move || {
        let (params, sim) = dataset_model(&dataset, &model, dt_s)?;
        let plain = method == Method::Penalty;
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
            dataset,
            top,
            params,
            options,
            threads,
        };
        pipeline::refine(&job, &*pipeline::observer(quiet, "refine"))
    })?;
    written_json(
        py,
        out.as_deref(),
        |dir| result.write(dir),
        || result.json(),
    )
}
