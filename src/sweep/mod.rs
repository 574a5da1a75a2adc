//! The sweep driver: every core evaluates batches; they are written strictly in index order.
//!
//! ```text
//!               next batch (the schedule, handed out in order, at most a window ahead)
//!                     │
//!  workers 1..N ──────┴─ sample -> evaluate_many -> other placement -> count -> Arrow ─┐
//!  (rayon pool; each keeps its own design and evaluation buffers)                       │
//!                                                             bounded sync_channel ────┘
//!                                                                       v
//!  writer thread: reorder by batch number -> summary, progress -> chunk file ──> encoders 1..N
//!                                                     (each owns some columns: encode, zstd)
//!  file thread, one per chunk file: splice row groups, footer, fsync, rename
//! ```
//!
//! - **Work.** The index space is cut into fixed chunks (one file each) and the chunks into
//!   batches (`plan`). A `Schedule` hands the batches of the chunks a run writes to the
//!   workers in order, numbered as it hands them out, so the batches finish roughly in order.
//! - **Bounded memory.** A worker may start batch `b` only when it is less than a window of
//!   batches ahead of the next one the writer needs (`Gate`). So what sits in flight, in the
//!   channel and in the reorder buffer is bounded, and memory does not grow with the sweep.
//! - **Determinism.** The writer handles batches strictly in number order, so the files are
//!   the same, byte for byte, for any number of threads.
//! - **One run per design point.** The placement changes only the train's height and length.
//!   Each design point is simulated once, and its other placement only redoes the geometry and
//!   the constraints (`worker::with_placement`).
//! - **One sample per design point.** Every material's chunk of one part holds the same
//!   design points. A sweep that screens (`keep = "feasible"` or `"top"`) hands out the same
//!   batch of each of them as one task (`Plan::shares_points`): its points are sampled, and
//!   their geometry screened, once for all materials, and the writer keeps a file open per
//!   material, each with its own encoders. With `keep = "all"` the chunks go one at a time.
//! - **Write errors.** A write error stops the workers and removes the unfinished file. Every
//!   file that already has its final name is complete.

//! - **Durability.** Each chunk is its own file, written under a temporary name, synced and
//!   renamed; a finished file is never rewritten. Its footer records the spec hash, its index
//!   range, its counts per placement and a CRC-32 of its data, so a directory can be checked
//!   chunk by chunk (`survey`) and a summary rebuilt from the files alone.
//! - **Resume, shards, signals.** A run writes the chunks of its [`Shard`] (all of them
//!   without one) that are not already valid on disk; `--resume` keeps the valid ones. A stop
//!   request (SIGINT, SIGTERM) stops the workers, abandons the chunk being written (its
//!   temporary file is removed) and waits for the last finished one to reach its final name.
//! - **Two runs, one directory.** A run claims each chunk before it evaluates it (`claim`),
//!   and skips a chunk another live run holds until it has nothing else to do (`Schedule`),
//!   so two runs of the same chunks share them and never evaluate one twice.

pub(crate) mod budget;
pub(crate) mod claim;
mod collect;
pub(crate) mod driver;
pub(crate) mod group;
mod options;
pub(crate) mod plan;
mod progress;
pub(crate) mod reach;
pub(crate) mod schedule;
pub(crate) mod screen;
pub(crate) mod screen_block;
pub(crate) mod shard;
pub(crate) mod spec;
pub(crate) mod summary;
pub(crate) mod survey;
mod worker;

// What a sweep will write, as the command line prints it before starting.
pub use budget::{estimate, Estimate};
pub(crate) use driver::plan_of_dataset;
pub use driver::{run, run_observed};
pub use options::{Progress, RunOptions};
pub use plan::Plan;
pub use shard::Shard;
pub use spec::{Compression, Keep, Spec, DEFAULT_ROW_GROUP_ROWS};
pub(crate) use summary::summarize;
pub use summary::{shard_summary_path, Summary};
pub(crate) use survey::{adopt_file_settings, survey, ChunkState, Survey};
pub(crate) use worker::with_outcome;
