//! `refine`: a dataset's best candidates polished by Nelder-Mead, as `trainsweep refine`.

use std::path::PathBuf;

use pyo3::prelude::*;

use crate::inputs::{config, written_json};
use crate::interrupt::interruptible;
use trainsweep::pipeline::{self, RefineConfig};

/// Refines a dataset's best candidates, as `trainsweep refine DATASET --json` (its files are
/// written to `out` when given); returns the JSON array's text. `config` is the stage's
/// [`RefineConfig`] as JSON: the keyword arguments, each under the name of its flag. `show`
/// gets the searches and checks done and the progress lines ([`interruptible`]); `quiet`: no
/// lines on stderr.
#[pyfunction]
#[pyo3(signature = (config, out, quiet, show))]
pub fn refine_dataset(
    py: Python<'_>,
    config: &str,
    out: Option<PathBuf>,
    quiet: bool,
    show: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let config: RefineConfig = self::config(config, "refine")?;
    // Ctrl-C stops the stage between kernel batches; it writes nothing.
    let result = interruptible(py, "refine", show.as_ref(), !quiet, |obs| {
        pipeline::refine(&config, obs)
    })?;
    written_json(
        py,
        out.as_deref(),
        |dir| result.write(dir),
        || result.json(),
    )
}
