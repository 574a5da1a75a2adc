//! `robust`: the fastest trains that obey every rule under a gauge error and uncertain
//! C_r, C_d and mu_s, as `trainsweep robust`.

use std::path::PathBuf;

use pyo3::prelude::*;

use crate::errors::bad;
use crate::inputs::{dataset_model, written_json};
use crate::interrupt::abandonable;
use trainsweep::parts::Catalogue;
use trainsweep::pipeline::{self, RobustJob};
use trainsweep::refine::{CheckOptions, RefineOptions};
use trainsweep::robust::{self, StudyOptions, Uncertainty, PSI_PA};

/// The study's settings beyond the dataset and the uncertainty box.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub struct Settings {
    top: usize,
    draws: usize,
    seed: u64,
    trade_off: bool,
    catalogue: Option<PathBuf>,
    parts: bool,
    check_samples: usize,
}

/// Runs the robust study of a dataset, as `trainsweep robust DATASET --json` (its files are
/// written to `out` when given); returns the JSON array's text.
#[pyfunction]
#[pyo3(signature = (dataset, uncertainty, settings, threads, dt_s, model, out, quiet))]
#[allow(clippy::too_many_arguments)]
pub fn robust_dataset(
    py: Python<'_>,
    dataset: PathBuf,
    uncertainty: [f64; 4],
    settings: Settings,
    threads: Option<usize>,
    dt_s: Option<f64>,
    model: Option<PathBuf>,
    out: Option<PathBuf>,
    quiet: bool,
) -> PyResult<String> {
    let [gauge_psi, cr_rel, cd_rel, mu_rel] = uncertainty;
    for (name, v) in [
        ("gauge_psi", gauge_psi),
        ("cr_rel", cr_rel),
        ("cd_rel", cd_rel),
        ("mu_rel", mu_rel),
    ] {
        if !v.is_finite() {
            return Err(bad(format!("{name} = {v}: give a finite number")));
        }
    }
    let uncertainty = Uncertainty {
        gauge_error_pa: gauge_psi * PSI_PA,
        rolling_resistance_rel: cr_rel,
        drag_rel: cd_rel,
        friction_rel: mu_rel,
    };
    let result = abandonable(py, "robust", move || {
        let (params, sim) = dataset_model(&dataset, &model, dt_s)?;
        uncertainty.validate(&params)?;
        let catalogue = match (&settings.catalogue, settings.parts) {
            (_, false) => None,
            (Some(path), true) => {
                Some(Catalogue::from_file(path).map_err(|e| e.context("catalogue"))?)
            }
            (None, true) => Some(Catalogue::embedded()),
        };
        let options = RefineOptions {
            check: CheckOptions {
                samples: settings.check_samples,
                seed: settings.seed,
                ..CheckOptions::default()
            },
            ..robust::default_options(sim)
        };
        let job = RobustJob {
            dataset,
            top: settings.top,
            params,
            uncertainty,
            options,
            study: StudyOptions {
                trade_off: settings.trade_off,
                draws: settings.draws,
                seed: settings.seed,
            },
            catalogue,
            threads,
        };
        pipeline::robust(&job, &*pipeline::observer(quiet, "robust"))
    })?;
    written_json(
        py,
        out.as_deref(),
        |dir| result.write(dir),
        || result.json(),
    )
}
