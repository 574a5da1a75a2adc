//! Sweep a spec into a Parquet dataset: the plan (with the file settings of a dataset being
//! resumed), the plan's description, and the run, which returns the summary.
//!
//! ```no_run
//! use trainsweep::pipeline::{sweep, Quiet, SweepJob};
//! use trainsweep::sweep::Spec;
//! let spec = Spec::from_file("sweeps/smoke.toml".as_ref()).unwrap();
//! let job = SweepJob::new(spec, trainsweep::Params::default());
//! let plan = job.plan(&Quiet).unwrap();
//! let summary = sweep(&plan, &job.options, &Quiet).unwrap();
//! println!("{} rows, {} feasible", summary.rows, summary.total().1);
//! ```

use crate::error::Result;
use crate::model::Params;
use crate::observe::Observer;
use crate::sweep::{self, Plan, RunOptions, Spec, Summary};

/// A sweep to plan: the spec (its `output.dir`, `allow_out_of_bounds` and `model_file`
/// already set by the caller) and the model.
#[derive(Debug, Clone)]
pub struct SweepJob {
    /// The sweep spec, as read from its TOML file.
    pub spec: Spec,
    /// The model the designs are simulated under.
    pub params: Params,
    /// Sweeps of more than 10^10 rows run only when confirmed.
    pub confirmed: bool,
    /// How to run it; with `options.resume`, the plan adopts the file settings of what is
    /// already in the directory.
    pub options: RunOptions,
}

impl SweepJob {
    /// A new (not resumed, not confirmed) sweep of `spec` under `params`.
    pub fn new(spec: Spec, params: Params) -> Self {
        SweepJob {
            spec,
            params,
            confirmed: false,
            options: RunOptions::default(),
        }
    }

    /// The validated plan. When resuming, the file settings (compression, row groups) of the
    /// dataset already in the directory are adopted, with a note to `obs`.
    pub fn plan(&self, obs: &dyn Observer) -> Result<Plan> {
        let mut plan = Plan::new(self.spec.clone(), self.params.clone(), self.confirmed)?;
        if self.options.resume {
            if let Some(note) = sweep::adopt_file_settings(&mut plan)? {
                obs.note(&format!("{note}\n"));
            }
        }
        Ok(plan)
    }
}

/// Checks, sizes and runs the plan: what will run (or, without progress, only its warnings)
/// goes to `obs` first; then the chunks are evaluated and written. A stop request (in
/// `options.stop`, or else the observer's [`Observer::stop_flag`]) ends it with
/// [`crate::Error::Interrupted`], every finished chunk on disk.
pub fn sweep(plan: &Plan, options: &RunOptions, obs: &dyn Observer) -> Result<Summary> {
    sweep::run_observed(plan, options, obs)
}
