//! `robust`: the fastest trains that obey every rule under a gauge error and uncertain
//! C_r, C_d and mu_s, as `trainsweep robust`.

use std::path::PathBuf;

use pyo3::prelude::*;

use crate::inputs::{config, written_json};
use crate::interrupt::interruptible;
use trainsweep::pipeline::{self, RobustConfig};

/// Runs the robust study of a dataset, as `trainsweep robust DATASET --json` (its files are
/// written to `out` when given); returns the text of its whole document (`study.json`).
/// `config` is the stage's [`RobustConfig`] as JSON: the keyword arguments, each under the
/// name of its flag. `show` as for `refine_dataset`.
#[pyfunction]
#[pyo3(signature = (config, out, quiet, show))]
pub fn robust_dataset(
    py: Python<'_>,
    config: &str,
    out: Option<PathBuf>,
    quiet: bool,
    show: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let config: RobustConfig = self::config(config, "robust")?;
    // Ctrl-C stops the stage between kernel batches; it writes nothing.
    let result = interruptible(py, "robust", show.as_ref(), !quiet, |obs| {
        pipeline::robust(&config, obs)
    })?;
    written_json(
        py,
        out.as_deref(),
        |dir| result.write(dir),
        || result.study_json(),
    )
}
