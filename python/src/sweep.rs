//! `sweep`: a spec (a file, or the keys of one as JSON) into its Parquet dataset, exactly as
//! `trainsweep sweep` writes it.

use std::path::{Path, PathBuf};
use std::time::Duration;

use pyo3::prelude::*;

use crate::errors::bad;
use crate::inputs::model_file;
use crate::interrupt::interruptible;
use trainsweep::observe::Observer;
use trainsweep::pipeline::SweepJob;
use trainsweep::sweep::{self, Progress, RunOptions, Shard, Spec};
use trainsweep::Error;

/// What names a spec given as a dict in messages.
const DICT_SPEC: &str = "spec (a dict)";

/// Runs a sweep spec into its Parquet dataset, as `trainsweep sweep SPEC`; returns the
/// summary's JSON text (`--json`). `spec_json` is the spec's keys as JSON when the caller gave
/// a dict (then `spec` is `None`). `show` gets the rows written ([`interruptible`]); `quiet`:
/// no lines on stderr.
#[pyfunction]
#[pyo3(signature = (spec, spec_json, out, resume, shard, threads, quiet, model, allow_out_of_bounds, yes, show))]
#[allow(clippy::too_many_arguments)]
pub fn sweep_spec(
    py: Python<'_>,
    spec: Option<PathBuf>,
    spec_json: Option<String>,
    out: Option<PathBuf>,
    resume: bool,
    shard: Option<String>,
    threads: Option<usize>,
    quiet: bool,
    model: Option<PathBuf>,
    allow_out_of_bounds: bool,
    yes: bool,
    show: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let job = Job {
        spec,
        spec_json,
        out,
        model,
        allow_out_of_bounds,
        yes,
        options: options(resume, shard, threads, quiet)?,
    };
    interruptible(py, "sweep", show.as_ref(), !quiet, |obs| job.run(obs))
}

/// The sweep's options; `quiet`: no lines on stderr. Ctrl-C stops it through the observer's
/// flag, as SIGINT stops `trainsweep sweep`: every finished chunk file is kept, and
/// resume=True continues.
fn options(
    resume: bool,
    shard: Option<String>,
    threads: Option<usize>,
    quiet: bool,
) -> PyResult<RunOptions> {
    let shard = match shard.as_deref().map(Shard::parse).transpose() {
        Ok(s) => s.filter(|s| s.count > 1), // 0/1 is the whole sweep
        Err(e) => return Err(bad(format!("shard: {e}"))),
    };
    Ok(RunOptions {
        threads,
        progress: match quiet {
            true => Progress::Hidden,
            false => Progress::Log(Duration::from_secs(60)),
        },
        resume,
        shard,
        force: false,
        stop: None,
    })
}

/// One call's sweep: where its spec and model come from, what of the spec the keywords set.
struct Job {
    spec: Option<PathBuf>,
    spec_json: Option<String>,
    out: Option<PathBuf>,
    model: Option<PathBuf>,
    allow_out_of_bounds: bool,
    yes: bool,
    options: RunOptions,
}

impl Job {
    /// Reads the spec and the model, plans and runs the sweep; the summary's JSON.
    fn run(&self, obs: &dyn Observer) -> Result<String, Error> {
        let params = model_file(&self.model)?.unwrap_or_default();
        let mut s = read_spec(self.spec.as_deref(), self.spec_json.as_deref())?;
        if let Some(dir) = &self.out {
            s.output.dir = dir.clone();
        }
        s.allow_out_of_bounds = self.allow_out_of_bounds;
        s.model_file = self.model.clone();
        let name = s.path.display().to_string();
        let job = SweepJob {
            confirmed: self.yes,
            options: self.options.clone(),
            ..SweepJob::new(s, params)
        };
        job.plan(obs)
            .and_then(|plan| sweep::run_observed(&plan, &job.options, obs))
            .map(|summary| summary.to_json())
            .map_err(|e| e.context(format!("sweep {name}")))
    }
}

/// The spec of a file, or of a dict's keys (JSON text, turned into the TOML the file would
/// hold so that every key is checked as in a file).
fn read_spec(path: Option<&Path>, json: Option<&str>) -> Result<Spec, Error> {
    match (path, json) {
        (Some(path), _) => Spec::from_file(path),
        (None, Some(json)) => {
            let value: toml::Value = serde_json::from_str(json).map_err(|e| {
                Error::Input(format!(
                    "{DICT_SPEC}: {e}; give the spec file's keys with str, int, float, bool, \
                     list or dict values (no None)"
                ))
            })?;
            let text = toml::to_string(&value).map_err(|e| {
                Error::Input(format!("{DICT_SPEC}: cannot be written as TOML: {e}"))
            })?;
            Spec::from_toml(Path::new(DICT_SPEC), &text).map_err(without_place)
        }
        (None, None) => Err(Error::Internal("sweep_spec: no spec given".into())),
    }
}

/// A dict spec's error without the line and column, which point into the TOML made from the
/// dict rather than into anything the caller wrote (`spec (a dict):3:11: samples = 0 ...`).
fn without_place(e: Error) -> Error {
    if e.exit_code() != 2 {
        return e;
    }
    let text = e.to_string();
    let Some(rest) = text
        .strip_prefix(DICT_SPEC)
        .and_then(|r| r.strip_prefix(':'))
    else {
        return e;
    };
    let place: usize = rest
        .split(':')
        .take(2)
        .take_while(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
        .map(|p| p.len() + 1)
        .sum();
    Error::Input(format!("{DICT_SPEC}: {}", rest[place..].trim_start()))
}
