//! Simulate one design: its evaluation, its trajectory and its JSON object, and the files
//! `trainsweep simulate` writes (`trajectory.csv`, `trajectory.png`, `trajectory.svg`,
//! `result.json`, `design.toml`).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::model::{Design, Params};
use crate::sim::{record, Evaluation, SimOptions, Trajectory};
use crate::{io, report, view};

/// One design to simulate, already validated (bounds, step) by the caller.
#[derive(Debug, Clone)]
pub struct SimulateJob {
    pub params: Params,
    pub design: Design,
    pub sim: SimOptions,
    /// The plot's title.
    pub title: String,
}

impl SimulateJob {
    /// A job titled after the design's material and placement.
    pub fn new(params: Params, design: Design, sim: SimOptions) -> Self {
        let title = format!(
            "Design: {}, piston {}",
            design.material.name(),
            design.placement.name()
        );
        SimulateJob {
            params,
            design,
            sim,
            title,
        }
    }
}

/// The simulated design.
#[derive(Debug, Clone)]
pub struct Simulated {
    pub evaluation: Evaluation,
    pub trajectory: Trajectory,
    /// `view::evaluation_json` of the evaluation: the `--json` object.
    pub json: serde_json::Value,
}

/// Simulates `job.design` and records its trajectory.
pub fn simulate(job: &SimulateJob) -> Simulated {
    let (evaluation, trajectory) = record(&job.params, &job.design, &job.sim);
    let json = view::evaluation_json(&evaluation, &job.sim);
    Simulated {
        evaluation,
        trajectory,
        json,
    }
}

/// The files [`Simulated::write`] writes, in order.
pub const FILES: [&str; 5] = [
    "trajectory.csv",
    "trajectory.png",
    "trajectory.svg",
    "result.json",
    "design.toml",
];

impl Simulated {
    /// The human report: results table, race, constraints, notes and the verdict.
    pub fn text(&self, job: &SimulateJob) -> String {
        view::full_report(&self.evaluation, &job.params, &job.title)
    }

    /// Creates `dir` and writes `FILES` into it, each atomically; returns their paths.
    pub fn write(&self, dir: &Path, job: &SimulateJob) -> Result<Vec<PathBuf>> {
        io::create_dir(dir)?;
        let path = |f: &str| dir.join(f);
        io::write_atomic(&path(FILES[0]), self.trajectory.to_csv().as_bytes())?;
        report::plot_trajectory(
            &self.trajectory,
            &self.evaluation,
            &job.params,
            &job.title,
            &path(FILES[1]),
            &path(FILES[2]),
        )?;
        io::write_json(&path(FILES[3]), &self.json)?;
        write_design(&path(FILES[4]), &job.design)?;
        Ok(FILES.map(path).to_vec())
    }
}

/// A design as a `--design` file.
pub(crate) fn write_design(path: &Path, design: &Design) -> Result<()> {
    let text = toml::to_string(design)
        .map_err(|e| Error::Internal(format!("cannot write the design as TOML: {e}")))?;
    io::write_atomic(path, text.as_bytes())
}
