//! `simulate`: one design, as `trainsweep simulate --json`, with its trajectory.

use std::path::PathBuf;

use pyo3::prelude::*;

use crate::errors::{guarded, py_err};
use crate::inputs::{check_design, model_and_step};
use trainsweep::pipeline::{self, ModelFile, SimulateConfig, Step};
use trainsweep::{Design, Error, Placement, Trajectory};

/// Simulates one design as `trainsweep simulate --json` does: returns the JSON object's text
/// and, with `trajectory`, the recorded (t, x, v, a) samples.
#[pyfunction]
#[pyo3(signature = (x, material, placement, dt_s, model, allow_out_of_bounds, trajectory))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn simulate_design(
    py: Python<'_>,
    x: [f64; 6],
    material: String,
    placement: String,
    dt_s: Option<f64>,
    model: Option<PathBuf>,
    allow_out_of_bounds: bool,
    trajectory: bool,
) -> PyResult<(String, Option<[Vec<f64>; 4]>)> {
    let config = checked(x, &material, &placement, dt_s, model, allow_out_of_bounds);
    let config = config.map_err(py_err)?;
    let (json, traj) = py
        .detach(|| guarded("simulate", || run(&config)))
        .map_err(py_err)?;
    let traj = trajectory.then_some([traj.t_s, traj.x_m, traj.v_m_s, traj.a_m_s2]);
    Ok((json, traj))
}

/// The stage's config of one design, checked here first so that the messages name keywords
/// rather than the command line's flags.
fn checked(
    x: [f64; 6],
    material: &str,
    placement: &str,
    dt_s: Option<f64>,
    model: Option<PathBuf>,
    allow_out_of_bounds: bool,
) -> Result<SimulateConfig, Error> {
    let design = Design::from_array(x, material.parse()?, placement.parse::<Placement>()?);
    let (params, _) = model_and_step(model.clone(), dt_s)?;
    check_design(&design, &params, allow_out_of_bounds, || {
        "design".to_string()
    })?;
    Ok(SimulateConfig {
        step: Step { dt: dt_s },
        model: ModelFile { model },
        allow_out_of_bounds: true,
        ..SimulateConfig::of(&design)
    })
}

/// The simulation's JSON object as text and its trajectory.
fn run(config: &SimulateConfig) -> Result<(String, Trajectory), Error> {
    let s = pipeline::simulate(config)?;
    let json = serde_json::to_string(&s.json)
        .map_err(|e| Error::Internal(format!("cannot write the JSON: {e}")))?;
    Ok((json, s.trajectory))
}
