//! The pipeline as a library: every stage of the main job as one function with typed options
//! and a typed result, and [`run()`] as their composition.
//!
//! | stage | function | options | result | files (see each module) |
//! |---|---|---|---|---|
//! | simulate one design | [`simulate()`] | [`SimulateJob`] | [`Simulated`] | trajectory, plot, `result.json` |
//! | evaluate a table of designs | [`evaluate_rows()`] | the designs | Arrow record batches | none |
//! | sweep into Parquet | [`sweep()`] | [`SweepJob`] | [`crate::sweep::Summary`] | the dataset |
//! | check a dataset | [`verify()`] | [`VerifyJob`] | [`Verification`] | none |
//! | refine the best candidates | [`refine()`] | [`RefineJob`] | [`RefineResult`] | `optima.json`, `report.txt`, ... |
//! | build from catalogue parts | [`parts()`] | [`PartsJob`] | [`PartsResult`] | `parts.md`, `parts.json` |
//! | robust design | [`robust()`] | [`RobustJob`] | [`RobustResult`] | `study.json`, `tradeoff.png`, ... |
//! | all of it and the memo | [`run()`] | [`RunJob`] | [`RunResult`] | `report.md`, `report.json`, ... |
//!
//! Each stage computes first and returns its result; writing the stage's files is a method of
//! the result (`write(dir)`), so a caller that only wants the numbers writes nothing. Progress
//! goes to an [`Observer`] ([`Log`] prints lines on stderr, [`Quiet`] nothing). Errors are
//! [`crate::Error`]s: bad input names the file, the field, the value and the fix.
//!
//! The command line (`src/cli/`) turns flags into these options and results into output; the
//! Python package wraps the same calls.
//!
//! ```
//! use trainsweep::pipeline::{simulate, SimulateJob};
//! use trainsweep::{Design, Params, SimOptions};
//! let job = SimulateJob::new(Params::default(), Design::TABLE4, SimOptions::default());
//! let sim = simulate(&job);
//! assert!(!sim.evaluation.feasible()); // Table 4's guess breaks three rules
//! assert_eq!(sim.json["violations"], serde_json::json!(["height", "width", "wheel_slip"]));
//! ```

pub mod evaluate;
mod observe;
pub mod parts;
pub mod refine;
pub mod robust;
pub mod run;
pub mod simulate;
pub mod sweep;
pub mod verify;

pub use evaluate::{evaluate_rows, evaluate_rows_of};
pub use observe::{observer, Log, Observer, Quiet};
pub use parts::{parts, PartsJob, PartsResult, Winner};
pub use refine::{dataset_inputs, refine, RefineJob, RefineResult};
pub use robust::{robust, RobustJob, RobustResult};
pub use run::{run, RunJob, RunResult, DEFAULT_SPEC, DEFAULT_SPEC_LABEL};
pub use simulate::{simulate, SimulateJob, Simulated};
pub use sweep::{sweep, SweepJob};
pub use verify::{verify, Verification, VerifyJob};

use crate::error::{Error, Result};

/// A pool of `threads` worker threads (`None`: one per core) for a stage's parallel work.
/// Results do not depend on the number of threads.
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let n = threads.unwrap_or(0);
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| {
            Error::Input(format!(
                "cannot start {} worker threads: {e}; pass a smaller --threads",
                if n == 0 {
                    "the".to_string()
                } else {
                    n.to_string()
                }
            ))
        })
}
