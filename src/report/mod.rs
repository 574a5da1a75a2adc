//! The memo and its figures: the run report (`report.md`) composed from every stage's
//! results, the x(t)/v(t) figure, the trade-off plot and the design maps.
//!
//! The plain tables and the JSON view of a design that the stages fill live one layer down, in
//! [`view`](crate::view); this module only composes them.
//!
//! - [`run`]: the memo of the main job ([`run::RunReport`]).
//! - [`robust_section`]: its section "A train that survives race day".
//! - [`plot`]: x(t) and v(t) on one figure with twin y axes, PNG and SVG
//!   ([`plot::plot_trajectory`]); every PNG is its SVG rasterised by [`plot::svg_to_png`].
//! - [`tradeoff_plot`]: the price of robustness as the errors grow.
//! - [`design_map`]: 2-D slices around the optimum with every constraint's zero-margin curve.
//!
//! Files are written atomically through [`crate::io::write_atomic`].

pub mod design_map;
pub mod plot;
pub mod robust_section;
pub mod run;
pub mod tradeoff_plot;

pub use plot::plot_trajectory;
pub use tradeoff_plot::plot_tradeoff;
