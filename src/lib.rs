//! # trainsweep
//!
//! Finds the fastest buildable compressed-air model train for the ME EN 2450 design project:
//! a cylindrical air tank on wheels, driven by a single-stroke pneumatic piston through a rack
//! and pinion, racing 10 m through a tunnel and stopping before the track ends at 12.5 m.
//!
//! - [`model`]: fixed parameters, design variables, materials, derived quantities, constraints.
//! - [`sim`]: the allocation-free fixed-step RK4 kernel with in-step event location.
//! - [`refine`]: the constrained optimum of every material and placement.
//! - [`robust`]: the fastest train that survives the gauge, friction and drag being off.
//!
//! ```
//! use trainsweep::{evaluate, Design, Params, SimOptions};
//! let e = evaluate(&Params::default(), &Design::TABLE4, &SimOptions::default());
//! assert!(!e.feasible());
//! ```

// Comparisons like `!(x > 0.0)` are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod error;
pub mod io;
pub mod model;
pub mod pipeline;
pub mod report;
pub mod sim;
pub mod view;

pub use error::{Error, Result};
pub use model::{
    Bounds, Constraint, Derived, Design, Margins, Material, Params, Placement, Var, Violations,
};
pub use sim::batch::{evaluate_many, evaluate_many_with, KernelPath};
pub use sim::{
    evaluate, evaluate_derived, record, record_derived, simulate, CoastMethod, Evaluation, Outcome,
    SimOptions, Status, Trajectory, DEFAULT_DT_S,
};
pub mod parts;
pub mod refine;
pub mod robust;
pub mod sample;
pub mod store;
pub mod sweep;
