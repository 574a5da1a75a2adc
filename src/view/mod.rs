//! How a result is shown: a plain aligned [`Table`], number formatting ([`fmt_sig`]), the
//! tables of one evaluated design, and its flat JSON object.
//!
//! This is a leaf below the stages: refine, parts and robust fill these tables with their
//! results, and [`report`](crate::report) composes them into the memo. Nothing here knows a
//! stage, so every stage and every face (the CLI, the library, Python) shows a design the same
//! way.
//!
//! - [`table`]: [`Table`] and [`fmt_sig`].
//! - [`evaluation`]: the handout's item 5 table ([`results_table`]), the race
//!   ([`race_table`]), the constraint report with margins and pass/FAIL ([`constraint_table`],
//!   [`violation_notes`]) and all of it together ([`full_report`]).
//! - [`json`]: one flat JSON object per evaluation ([`evaluation_json`]); units are in the key
//!   names (`t_finish_s`, `p0_gauge_max_pa`).
//! - [`markup`]: a report written once and rendered as text or markdown.

pub mod evaluation;
pub mod json;
pub mod markup;
pub mod table;

pub use evaluation::{constraint_table, full_report, race_table, results_table};
pub use json::evaluation_json;
pub use table::{fixed, fmt_sig, Table};
