//! The pipeline as a library: every stage of the main job as one function with one config and
//! a typed result, and [`run()`] as their composition.
//!
//! | stage | function | config | result | files (see each module) |
//! |---|---|---|---|---|
//! | simulate one design | [`simulate()`] | [`SimulateConfig`] | [`Simulated`] | trajectory, plot, `result.json` |
//! | evaluate a table of designs | [`evaluate_rows()`] | the designs | Arrow record batches | none |
//! | sweep into Parquet | [`sweep()`] | [`SweepJob`] | [`crate::sweep::Summary`] | the dataset |
//! | check a dataset | [`verify()`] | [`VerifyConfig`] | [`Verification`] | none |
//! | refine the best candidates | [`refine()`] | [`RefineConfig`] | [`RefineResult`] | `optima.json`, `report.txt`, ... |
//! | build from catalogue parts | [`parts()`] | [`PartsConfig`] | [`PartsResult`] | `parts.md`, `parts.json` |
//! | robust design | [`robust()`] | [`RobustConfig`] | [`RobustResult`] | `study.json`, `tradeoff.png`, ... |
//! | all of it and the memo | [`run()`] | [`RunConfig`] | [`RunResult`] | `report.md`, `report.json`, ... |
//!
//! A config is one struct for every face: clap flattens it into the command's flags, serde
//! fills it from Python's keyword arguments (or any JSON), code writes it as a literal; its
//! defaults and presets live on it, and the stage validates it before any work. The inputs
//! several stages share are in `inputs`: [`DatasetInput`] (with its completeness check:
//! a dataset with missing chunk files is refused unless `allow_incomplete`), [`ModelFile`],
//! [`Step`], [`Threads`].
//!
//! Each stage computes first and returns its result; writing the stage's files is a method of
//! the result (`write(dir)`), so a caller that only wants the numbers writes nothing. Progress
//! goes to an [`Observer`] ([`Log`] prints lines on stderr, [`Quiet`] nothing), which every
//! stage also asks between batches whether to stop: a stopped stage returns
//! [`crate::Error::Interrupted`] and has written nothing. Errors are [`crate::Error`]s: bad
//! input names the file, the field, the value and the fix.
//!
//! The command line (`src/cli/`) flattens these configs and prints the results; the Python
//! package fills the same configs.
//!
//! ```
//! use trainsweep::pipeline::{simulate, SimulateConfig};
//! use trainsweep::Design;
//! let sim = simulate(&SimulateConfig::of(&Design::TABLE4)).unwrap();
//! assert!(!sim.evaluation.feasible()); // Table 4's guess breaks three rules
//! ```

pub(crate) mod evaluate;
pub(crate) mod inputs;
pub(crate) mod parts;
pub(crate) mod refine;
pub(crate) mod robust;
pub(crate) mod run;
pub(crate) mod simulate;
pub(crate) mod sweep;
pub(crate) mod verify;

pub use crate::observe::{observer, Log, Observer, Quiet};
pub use evaluate::{evaluate_rows, evaluate_rows_of};
pub use inputs::{Dataset, DatasetInput, Incomplete, ModelFile, Step, Threads};
pub use parts::{parts, PartsConfig, PartsResult, Winner};
pub use refine::{refine, RefineConfig, RefineResult};
pub use robust::{robust, RobustConfig, RobustResult, UncertaintyInput};
pub use run::{run, RunConfig, RunResult, DEFAULT_SPEC, DEFAULT_SPEC_LABEL};
pub use simulate::{simulate, Preset, SimulateConfig, Simulated};
pub use sweep::{sweep, SweepJob};
pub use verify::{rebuild_summary, verify, Verification, VerifyConfig};

use crate::error::{Error, Result};

/// A pool of `threads` worker threads (`None`: one per core) for a stage's parallel work.
/// Results do not depend on the number of threads.
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let n = threads.unwrap_or(0);
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| pool_error(n, e))
}

/// The error of a pool of `n` threads (0: one per core) that could not start.
fn pool_error(n: usize, e: rayon::ThreadPoolBuildError) -> Error {
    let what = match n {
        0 => "the".to_string(),
        n => n.to_string(),
    };
    Error::Input(format!(
        "cannot start {what} worker threads: {e}; pass a smaller --threads"
    ))
}
