//! The Parquet dataset: schema, record batches, chunk files and reading back.
//!
//! A dataset is one directory, hive-partitioned by material, with one file per chunk of the
//! sweep's index space ([`dataset`] has the layout). Files are zstd-compressed Parquet with row
//! groups of about a million rows, written under a temporary name and renamed when complete
//! ([`writer`]). Columns carry their units in their names ([`schema::columns`]).
//!
//! Load a dataset with Polars, pandas or DuckDB:
//!
//! ```python
//! pl.scan_parquet("out/smoke/**/*.parquet", hive_partitioning=True)
//! pd.read_parquet("out/smoke")
//! duckdb.sql("select * from read_parquet('out/smoke/**/*.parquet', hive_partitioning=true)")
//! ```

pub mod dataset;
pub mod reader;
pub mod schema;
pub mod writer;

pub use dataset::{
    check_data, check_metadata, chunk_files, chunk_path, different_sweep, list, partition_dir,
    read_dataset, read_footer, summary_path, Footer, Identity, Listing,
};
pub use reader::{dataset_files, dataset_model, read_rows, DatasetModel, Rows};
pub use schema::{columns, record_batch, record_batch_with, schema, schema_for, ColumnDoc};
pub use writer::{
    properties, ChunkWriter, Compression, Encoders, PendingFile, WriterConfig, TRIM_AFTER_BYTES,
};
