//! # trainsweep
//!
//! Finds the fastest buildable compressed-air model train for the ME EN 2450 design project:
//! a cylindrical air tank on wheels, driven by a single-stroke pneumatic piston through a rack
//! and pinion, racing 10 m through a tunnel and stopping before the track ends at 12.5 m.
//!
//! The modules are listed in layer order: each imports only from the ones above it.
//!
//! | layer | modules | what |
//! |---|---|---|
//! | foundations | [`error`], `io`, [`observe`], `solve` | the one error type with exit codes; files written whole; progress and stopping; the one-dimensional solvers |
//! | the train | [`model`], [`sim`] | parameters, designs, materials, constraints; the RK4 kernel (scalar and batch) |
//! | showing a result | `view` | a plain table, number formatting, an evaluation's tables and JSON |
//! | data | [`sample`], [`store`], [`sweep`] | samplers; the Parquet dataset; the parallel sweep |
//! | optimisation | [`refine`], [`robust`], [`parts`] | Nelder-Mead optima; robust design; the catalogue train |
//! | the memo | `report` | `report.md`, plots, design maps |
//! | the pipeline | [`pipeline`] | every stage as one function with typed options and results, and `run` |
//!
//! Start at [`pipeline`] to run a stage, or at [`evaluate`] / [`evaluate_many`] to simulate
//! designs yourself:
//!
//! ```
//! use trainsweep::{evaluate, Design, Params, SimOptions};
//! let e = evaluate(&Params::default(), &Design::TABLE4, &SimOptions::default());
//! assert!(!e.feasible());
//! ```

// Comparisons like `!(x > 0.0)` are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

// Foundations.
pub mod error;
pub(crate) mod io;
pub mod observe;
pub(crate) mod solve;

// The train and its physics.
pub mod model;
pub mod sim;

// How a result is shown (a leaf that the stages fill).
pub(crate) mod view;

// Data: samplers, the Parquet dataset, the sweep.
pub mod sample;
pub mod store;
pub mod sweep;

// Optimisation: refinement, then robust design (over refinement), then the catalogue train
// (over both).
pub mod refine;

pub mod robust;

pub mod parts;

// The memo.
pub(crate) mod report;

// The stages composed.
pub mod pipeline;

pub use error::{Error, Result};
pub use model::{
    Bounds, Constraint, Derived, Design, Margins, Material, Params, Placement, Var, Violations,
};
pub use observe::{Log, Observer, Quiet};
pub use sim::{
    evaluate, evaluate_derived, record, record_derived, simulate, CoastMethod, Evaluation, Outcome,
    SimOptions, Status, Trajectory, DEFAULT_DT_S,
};
pub use sim::{evaluate_many, evaluate_many_with, KernelPath, KERNEL_ENV};
