//! The Parquet dataset: schema, record batches, chunk files and reading back.
//!
//! A dataset is one directory, hive-partitioned by material, with one file per chunk of the
//! sweep's index space (`dataset` has the layout). Files are zstd-compressed Parquet with row
//! groups of about a million rows, written under a temporary name and renamed when complete
//! (`writer`). Columns carry their units in their names (docs/sweeps.md lists them).
//!
//! Load a dataset with Polars, pandas or DuckDB:
//!
//! ```python
//! pl.scan_parquet("out/smoke/**/*.parquet", hive_partitioning=True)
//! pd.read_parquet("out/smoke")
//! duckdb.sql("select * from read_parquet('out/smoke/**/*.parquet', hive_partitioning=true)")
//! ```

pub(crate) mod dataset;
pub(crate) mod reader;
pub(crate) mod schema;
pub(crate) mod writer;

// Reading a dataset back in Rust (the tests read every dataset they make this way) and the
// summary's place beside it (the command line prints it).
pub use dataset::{read_dataset, read_footer, summary_path};
pub use reader::dataset_files;
// The file schema and the writer's parts that `benches/sweep.rs` times on their own.
pub use schema::{record_batch, schema};
pub use writer::{properties, Compression, WriterConfig};

pub(crate) use dataset::{chunk_path, list, partition_dir, Footer, Identity};
pub(crate) use reader::{dataset_model, read_rows};
pub(crate) use schema::{record_batch_with, schema_for};
pub(crate) use writer::{ChunkWriter, Encoders, PendingFile};
