//! Writing chunk files: columns encoded in parallel, files under a temporary name, renamed when
//! complete.
//!
//! **Parallel encoding.** Parquet stores a row group column by column, so one thread calling
//! `ArrowWriter::write` would encode and compress every column of every row by itself and
//! become the sweep's bottleneck. Instead, an [`Encoders`] pool owns one
//! [`ArrowColumnWriter`] per column, the columns dealt round-robin to its threads. The writer
//! thread sends each record batch (a cheap clone of `Arc`s) to every encoder, and each encodes
//! and compresses its own columns. At the end of a row group the encoders hand back their
//! column chunks, and the writer splices them into the file in column order. The bytes are
//! the same whatever the number of encoders: each column sees the same values in the same
//! order, cut at the same row-group boundaries.
//!
//! **Atomic files.** A chunk file is written as `material=pvc/.part-00003.parquet.PID.tmp` (a
//! hidden name, which Polars globs, pyarrow and DuckDB skip; `crate::io::TempName::TmpSuffix`)
//! and renamed to `part-00003.parquet` (`crate::io::commit_temp`) only after its footer is
//! written and its data are synced to disk. A file with the final name is therefore always
//! complete. On any error, and whenever a [`ChunkWriter`] is dropped without
//! [`ChunkWriter::finish`], the temporary file is removed.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

use arrow_array::RecordBatch;
use arrow_schema::SchemaRef;
use parquet::arrow::arrow_writer::{
    compute_leaves, ArrowColumnChunk, ArrowColumnWriter, ArrowRowGroupWriterFactory,
};
use parquet::arrow::ArrowSchemaConverter;
use parquet::basic::{Compression as PqCompression, ZstdLevel};
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterVersion};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::{ColumnPath, SchemaDescriptor};

use crate::error::{Error, Result};
use crate::io::{commit_temp, temp_path, TempName};

/// Page compression of the Parquet files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// zstd at a level in 1 ..= 22.
    Zstd(i32),
    /// No compression.
    None,
}

/// The writer's configuration (a sweep spec's `[output]` table converts into it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriterConfig {
    /// Page compression.
    pub compression: Compression,
    /// Rows per Parquet row group.
    pub row_group_rows: u64,
}

/// The `created_by` string of every file (no timestamps: files are reproducible byte for byte).
pub fn created_by() -> String {
    format!("trainsweep {}", env!("CARGO_PKG_VERSION"))
}

/// Columns with min/max statistics in the footer: the index and the feasibility flag, so a
/// reader can find a row range or skip row groups without feasible designs. The other columns
/// are in no useful order in a Latin hypercube, so their statistics would prune nothing and
/// cost about a tenth of the encoding time.
pub const COLUMNS_WITH_STATISTICS: [&str; 2] = ["sample_id", "feasible"];

/// Target size of a data page before compression. Every column keeps one page open while a row
/// group is written, so this times the number of columns is memory; 256 KiB keeps it under
/// 8 MB and pages still hold about 32,000 values.
pub const DATA_PAGE_BYTES: usize = 256 << 10;

/// Writer properties for a dataset: Parquet 2 data pages, compression, dictionary encoding
/// only for the text columns (floats do not repeat), chunk-level statistics for
/// `COLUMNS_WITH_STATISTICS`, and the footer metadata shared by every file.
pub fn properties(config: &WriterConfig, metadata: Vec<KeyValue>) -> Result<WriterProperties> {
    let compression = match config.compression {
        Compression::Zstd(level) => PqCompression::ZSTD(
            ZstdLevel::try_new(level).map_err(|e| Error::Input(format!("zstd level: {e}")))?,
        ),
        Compression::None => PqCompression::UNCOMPRESSED,
    };
    let mut b = WriterProperties::builder()
        .set_created_by(created_by())
        .set_writer_version(WriterVersion::PARQUET_2_0)
        .set_write_batch_size(8192)
        .set_data_page_size_limit(DATA_PAGE_BYTES)
        .set_compression(compression)
        .set_dictionary_enabled(false)
        .set_statistics_enabled(EnabledStatistics::None)
        // No page indexes: the statistics are per column chunk, so they would only hold page
        // locations, and without them the data checksum covers every byte up to the footer.
        .set_offset_index_disabled(true)
        .set_key_value_metadata(Some(metadata));
    for name in COLUMNS_WITH_STATISTICS {
        b = b.set_column_statistics_enabled(
            ColumnPath::new(vec![name.to_string()]),
            EnabledStatistics::Chunk,
        );
    }
    for path in [
        vec!["placement"],
        vec!["status"],
        vec!["violations", "list", "element"],
    ] {
        let col = ColumnPath::new(path.into_iter().map(String::from).collect());
        b = b.set_column_dictionary_enabled(col, true);
    }
    Ok(b.build())
}

/// Takes an exclusive advisory lock (`flock`) on `file` without waiting; false when another
/// process holds one. A writer holds it on its temporary file until the file has its final
/// name, so a stale temporary file (its writer is gone) is one whose lock is free.
#[cfg(unix)]
pub fn try_lock(file: &File) -> bool {
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock only reads the descriptor number of a file we own.
    unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) == 0 }
}

#[cfg(not(unix))]
pub fn try_lock(_file: &File) -> bool {
    true
}

/// Removes `tmp` if no live writer holds it; whether it was removed.
pub fn remove_if_stale(tmp: &Path) -> Result<bool> {
    let file = match File::open(tmp) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(Error::io(tmp, e)),
    };
    if !try_lock(&file) {
        return Ok(false);
    }
    match std::fs::remove_file(tmp) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(Error::io(tmp, e)),
    }
}

fn pq_err(path: &Path, what: &str, e: impl std::fmt::Display) -> Error {
    Error::File {
        path: path.to_path_buf(),
        message: format!("{what}: {e}"),
    }
}

enum Job {
    /// Column writers for a new row group: (column index, writer).
    Start(Vec<(usize, ArrowColumnWriter)>),
    /// Rows to encode.
    Write(RecordBatch),
    /// Close the row group and send the column chunks back.
    Close,
}

type Chunks = std::result::Result<Vec<(usize, ArrowColumnChunk)>, ParquetError>;

struct Encoder {
    jobs: SyncSender<Job>,
    done: Receiver<Chunks>,
    thread: Option<JoinHandle<()>>,
}

fn encode_loop(schema: SchemaRef, jobs: Receiver<Job>, done: Sender<Chunks>) {
    let mut writers: Vec<(usize, ArrowColumnWriter)> = Vec::new();
    let mut failed: Option<ParquetError> = None;
    for job in jobs {
        match job {
            Job::Start(ws) => {
                writers = ws;
                failed = None;
            }
            Job::Write(batch) => {
                if failed.is_some() {
                    continue;
                }
                'cols: for (i, w) in &mut writers {
                    let leaves = match compute_leaves(schema.field(*i), batch.column(*i)) {
                        Ok(l) => l,
                        Err(e) => {
                            failed = Some(e);
                            break 'cols;
                        }
                    };
                    for leaf in leaves {
                        if let Err(e) = w.write(&leaf) {
                            failed = Some(e);
                            break 'cols;
                        }
                    }
                }
            }
            Job::Close => {
                let result = match failed.take() {
                    Some(e) => Err(e),
                    None => writers
                        .drain(..)
                        .map(|(i, w)| w.close().map(|c| (i, c)))
                        .collect(),
                };
                writers.clear();
                if done.send(result).is_err() {
                    return;
                }
            }
        }
    }
}

/// A pool of threads that encode and compress columns in parallel.
pub struct Encoders {
    encoders: Vec<Encoder>,
    /// The Arrow schema of the files they encode.
    schema: SchemaRef,
}

impl std::fmt::Debug for Encoders {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Encoders({})", self.encoders.len())
    }
}

impl Encoders {
    /// Starts `n >= 1` encoder threads for files of `schema` (a schema of
    /// [`super::schema::schema_for`]).
    pub fn with_schema(n: usize, file_schema: SchemaRef) -> Result<Self> {
        let mut encoders = Vec::with_capacity(n.max(1));
        for k in 0..n.max(1) {
            // A short queue: batches waiting here are memory the window does not count.
            let (jobs, jobs_rx) = sync_channel::<Job>(2);
            let (done_tx, done) = channel::<Chunks>();
            let schema = file_schema.clone();
            let thread = std::thread::Builder::new()
                .name(format!("trainsweep-encoder-{k}"))
                .spawn(move || encode_loop(schema, jobs_rx, done_tx))
                .map_err(|e| Error::Input(format!("cannot start an encoder thread: {e}")))?;
            encoders.push(Encoder {
                jobs,
                done,
                thread: Some(thread),
            });
        }
        Ok(Encoders {
            encoders,
            schema: file_schema,
        })
    }

    fn send(&self, k: usize, job: Job) -> Result<()> {
        self.encoders[k]
            .jobs
            .send(job)
            .map_err(|_| Error::Internal("an encoder thread stopped".into()))
    }

    /// Deals fresh column writers round-robin to the encoders.
    fn start(&self, writers: Vec<ArrowColumnWriter>) -> Result<()> {
        let n = self.encoders.len();
        let mut parts: Vec<Vec<(usize, ArrowColumnWriter)>> = (0..n).map(|_| Vec::new()).collect();
        for (i, w) in writers.into_iter().enumerate() {
            parts[i % n].push((i, w));
        }
        for (k, part) in parts.into_iter().enumerate() {
            self.send(k, Job::Start(part))?;
        }
        Ok(())
    }

    fn write(&self, batch: &RecordBatch) -> Result<()> {
        for k in 0..self.encoders.len() {
            self.send(k, Job::Write(batch.clone()))?;
        }
        Ok(())
    }

    /// Closes the row group on every encoder; the chunks come back in column order.
    fn close(&self) -> std::result::Result<Vec<ArrowColumnChunk>, String> {
        for k in 0..self.encoders.len() {
            self.send(k, Job::Close).map_err(|e| e.to_string())?;
        }
        let mut all = Vec::new();
        let mut first_err = None;
        for e in &self.encoders {
            match e.done.recv() {
                Ok(Ok(chunks)) => all.extend(chunks),
                Ok(Err(err)) => {
                    first_err.get_or_insert(err.to_string());
                }
                Err(_) => {
                    first_err.get_or_insert("an encoder thread stopped".into());
                }
            }
        }
        if let Some(e) = first_err {
            return Err(e);
        }
        all.sort_by_key(|(i, _)| *i);
        Ok(all.into_iter().map(|(_, c)| c).collect())
    }
}

impl Drop for Encoders {
    fn drop(&mut self) {
        for e in &mut self.encoders {
            // Closing the job channel ends the thread's loop.
            let (dead, _) = sync_channel(0);
            drop(std::mem::replace(&mut e.jobs, dead));
            if let Some(t) = e.thread.take() {
                let _ = t.join();
            }
        }
    }
}

fn parquet_schema(props: &WriterProperties, schema: &SchemaRef) -> Result<SchemaDescriptor> {
    ArrowSchemaConverter::new()
        .with_coerce_types(props.coerce_types())
        .convert(schema)
        .map_err(|e| Error::Input(format!("the dataset schema does not convert: {e}")))
}

enum FileJob {
    /// A closed row group, in column order.
    RowGroup(Vec<ArrowColumnChunk>),
    /// Add these footer entries and the data checksum, write the footer, sync, rename.
    Finish(Vec<KeyValue>),
}

/// Footer key: CRC-32 (hex) of every byte of the file before the footer.
pub const META_DATA_CRC32: &str = "trainsweep.data_crc32";
/// Footer key: how many bytes [`META_DATA_CRC32`] covers (the file's length before its footer).
pub const META_DATA_BYTES: &str = "trainsweep.data_bytes";
/// Footer key: CRC-32 (hex) of every other `trainsweep.*` footer entry, as `key=value\n` in key
/// order ([`metadata_crc32`]), so that a changed byte in the footer's text shows too.
pub const META_CRC32: &str = "trainsweep.meta_crc32";

/// The CRC-32 of the `trainsweep.*` entries of `kvs` other than [`META_CRC32`], in key order.
pub fn metadata_crc32<'a>(kvs: impl IntoIterator<Item = (&'a str, &'a str)>) -> String {
    let mut ours: Vec<(&str, &str)> = kvs
        .into_iter()
        .filter(|(k, _)| k.starts_with("trainsweep.") && *k != META_CRC32)
        .collect();
    ours.sort_unstable();
    let mut crc = crc32fast::Hasher::new();
    for (k, v) in ours {
        crc.update(k.as_bytes());
        crc.update(b"=");
        crc.update(v.as_bytes());
        crc.update(b"\n");
    }
    format!("{:08x}", crc.finalize())
}

/// A writer that computes the CRC-32 of everything written through it.
#[derive(Debug)]
pub struct Crc32Writer<W> {
    inner: W,
    crc: crc32fast::Hasher,
    bytes: u64,
}

impl<W> Crc32Writer<W> {
    fn new(inner: W) -> Self {
        Crc32Writer {
            inner,
            crc: crc32fast::Hasher::new(),
            bytes: 0,
        }
    }

    /// The checksum and count of the bytes written so far.
    fn sum(&self) -> (u32, u64) {
        (self.crc.clone().finalize(), self.bytes)
    }
}

impl<W: std::io::Write> std::io::Write for Crc32Writer<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The file's write buffer. A compressed data page (about 130 KB at the default page size) is
/// larger, so pages go to the file in one `write` each without being copied into it; only the
/// small pieces (page headers, the footer) are gathered here.
const FILE_BUFFER_BYTES: usize = 64 << 10;

type FileWriter = SerializedFileWriter<Crc32Writer<BufWriter<File>>>;

/// The file thread: splices row groups into the file while the encoders go on with the next
/// one, then writes the footer, syncs and renames. Whatever stops it early removes the
/// temporary file.
fn file_loop(
    mut writer: FileWriter,
    mut meta: Vec<KeyValue>,
    tmp: PathBuf,
    path: PathBuf,
    jobs: Receiver<FileJob>,
) -> Result<PathBuf> {
    let fail = |e: Error| {
        let _ = std::fs::remove_file(&tmp);
        e
    };
    for job in jobs {
        match job {
            FileJob::RowGroup(chunks) => {
                let before = writer.bytes_written();
                let append = || -> std::result::Result<(), ParquetError> {
                    let mut rg = writer.next_row_group()?;
                    for c in chunks {
                        c.append_to_row_group(&mut rg)?;
                    }
                    rg.close()?;
                    Ok(())
                };
                append().map_err(|e| fail(pq_err(&tmp, "writing Parquet", e)))?;
                if writer.bytes_written() - before >= TRIM_AFTER_BYTES {
                    release_free_memory();
                }
            }
            FileJob::Finish(extra) => {
                // Everything before the footer goes through the checksum; the footer then
                // records it, so a reader can tell a garbled data page from a good one.
                writer.flush().map_err(|e| fail(Error::io(&tmp, e)))?;
                let (crc, bytes) = writer.inner().sum();
                let mut last = extra;
                last.push(KeyValue::new(META_DATA_CRC32.into(), format!("{crc:08x}")));
                last.push(KeyValue::new(META_DATA_BYTES.into(), bytes.to_string()));
                meta.extend(last.iter().cloned());
                let sum = metadata_crc32(
                    meta.iter()
                        .map(|kv| (kv.key.as_str(), kv.value.as_deref().unwrap_or(""))),
                );
                last.push(KeyValue::new(META_CRC32.into(), sum));
                for kv in last {
                    writer.append_key_value_metadata(kv);
                }
                let buf = writer
                    .into_inner()
                    .map_err(|e| fail(pq_err(&tmp, "closing Parquet", e)))?;
                let file = buf
                    .inner
                    .into_inner()
                    .map_err(|e| fail(Error::io(&tmp, e.into_error())))?;
                file.sync_all().map_err(|e| fail(Error::io(&tmp, e)))?;
                // Renamed while still open and locked, so that no one takes it for stale.
                commit_temp(&tmp, &path)?;
                drop(file);
                return Ok(path);
            }
        }
    }
    drop(writer);
    Err(fail(Error::File {
        path: tmp.clone(),
        message: "abandoned before it was finished".into(),
    }))
}

/// A row group at least this large (its compressed pages) has its memory handed back to the
/// operating system once it is in the file (`release_free_memory`); a smaller one leaves it
/// to the allocator, for the next row group's pages.
///
/// Handing pages back is not free: the next row group's pages are then fresh pages, which the
/// kernel faults in and zeroes one by one. On the 14,000,000-row `keep = "all"` sweep with the
/// default row groups (about 28 MB) that was 0.6 to 0.9 s of system time, 6 to 9 % of the
/// sweep's CPU, while keeping the freed pages raised the peak by only about 10 MB (108 against
/// 98 MB). Row groups of 100 MB or more (a million rows) left to the allocator raise the peak
/// by about 50 MB (250 against 200 MB), so those are still handed back.
pub const TRIM_AFTER_BYTES: usize = 64 << 20;

/// Hands the heap's free pages back to the operating system.
///
/// A row group's pages are freed as they are spliced into the file, while the next row group's
/// pages are being allocated. glibc keeps the freed pages mapped, so after a large row group
/// (see [`TRIM_AFTER_BYTES`]) the resident size would creep up by tens of megabytes over what
/// is live. One call costs a few milliseconds.
fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn malloc_trim(pad: usize) -> std::os::raw::c_int;
        }
        // SAFETY: malloc_trim only walks glibc's own arenas; it takes no pointers from us.
        unsafe {
            malloc_trim(0);
        }
    }
}

/// A chunk file whose footer is being written, synced and renamed in the background.
#[derive(Debug)]
pub struct PendingFile {
    thread: JoinHandle<Result<PathBuf>>,
}

impl PendingFile {
    /// Whether the file is done: it has its final name, or failed ([`PendingFile::wait`] then
    /// returns at once).
    pub fn is_finished(&self) -> bool {
        self.thread.is_finished()
    }

    /// Waits until the file has its final name (or failed and was removed).
    pub fn wait(self) -> Result<PathBuf> {
        self.thread
            .join()
            .unwrap_or_else(|_| Err(Error::Internal("a file thread panicked".into())))
    }
}

/// One chunk file being written.
pub struct ChunkWriter<'a> {
    tmp: PathBuf,
    path: PathBuf,
    jobs: Option<SyncSender<FileJob>>,
    thread: Option<JoinHandle<Result<PathBuf>>>,
    factory: ArrowRowGroupWriterFactory,
    encoders: &'a Encoders,
    row_group_rows: u64,
    /// Rows in the open row group, if one is open.
    open_rows: Option<u64>,
    row_groups: usize,
    rows: u64,
}

impl std::fmt::Debug for ChunkWriter<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ChunkWriter")
            .field("path", &self.path)
            .field("rows", &self.rows)
            .finish()
    }
}

impl<'a> ChunkWriter<'a> {
    /// Starts writing the chunk file `path` (its directory must exist) with row groups of
    /// `row_group_rows` rows and `extra` footer metadata on top of what `props` carries.
    pub fn create(
        path: &Path,
        props: Arc<WriterProperties>,
        extra: Vec<KeyValue>,
        row_group_rows: u64,
        encoders: &'a Encoders,
    ) -> Result<Self> {
        // Hidden, with this process's id and a `.tmp` suffix (`.part-00003.parquet.4711.tmp`),
        // so that two processes never share one and `store::list` knows it for an unfinished
        // chunk.
        let tmp = temp_path(path, TempName::TmpSuffix);
        let descr = parquet_schema(&props, &encoders.schema)?;
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|e| Error::io(&tmp, e))?;
        if !try_lock(&file) {
            let _ = std::fs::remove_file(&tmp);
            return Err(Error::File {
                path: tmp,
                message: "cannot lock the new temporary file".into(),
            });
        }
        // Every footer entry, for the metadata checksum at the end.
        let mut meta: Vec<KeyValue> = props.key_value_metadata().cloned().unwrap_or_default();
        meta.extend(extra.iter().cloned());
        let setup = || -> std::result::Result<_, ParquetError> {
            let mut writer = SerializedFileWriter::new(
                Crc32Writer::new(BufWriter::with_capacity(FILE_BUFFER_BYTES, file)),
                descr.root_schema_ptr(),
                props,
            )?;
            for kv in extra {
                writer.append_key_value_metadata(kv);
            }
            let factory = ArrowRowGroupWriterFactory::try_new(&writer, encoders.schema.clone())?;
            Ok((writer, factory))
        };
        let (writer, factory) = setup().map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            pq_err(&tmp, "starting a Parquet file", e)
        })?;
        // Rendezvous: at most one closed row group waits while the next one is encoded.
        let (jobs, jobs_rx) = sync_channel::<FileJob>(0);
        let (t, p) = (tmp.clone(), path.to_path_buf());
        let thread = std::thread::Builder::new()
            .name("trainsweep-file".into())
            .spawn(move || file_loop(writer, meta, t, p, jobs_rx))
            .map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                Error::Input(format!("cannot start a file thread: {e}"))
            })?;
        Ok(ChunkWriter {
            tmp,
            path: path.to_path_buf(),
            jobs: Some(jobs),
            thread: Some(thread),
            factory,
            encoders,
            row_group_rows: row_group_rows.max(1),
            open_rows: None,
            row_groups: 0,
            rows: 0,
        })
    }

    /// The file thread's error, once it has stopped.
    fn file_error(&mut self) -> Error {
        self.jobs = None;
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(Err(e))) => e,
            _ => pq_err(&self.tmp, "writing Parquet", "the file thread stopped"),
        }
    }

    /// Appends rows, cutting row groups every `row_group_rows` rows.
    pub fn write(&mut self, batch: &RecordBatch) -> Result<()> {
        let mut offset = 0usize;
        let n = batch.num_rows();
        while offset < n {
            let open = match self.open_rows {
                Some(r) => r,
                None => {
                    let writers = self
                        .factory
                        .create_column_writers(self.row_groups)
                        .map_err(|e| pq_err(&self.tmp, "starting a row group", e))?;
                    self.encoders.start(writers)?;
                    self.open_rows = Some(0);
                    0
                }
            };
            let take = ((self.row_group_rows - open) as usize).min(n - offset);
            let part = if offset == 0 && take == n {
                batch.clone()
            } else {
                batch.slice(offset, take)
            };
            self.encoders.write(&part)?;
            offset += take;
            self.rows += take as u64;
            let now = open + take as u64;
            self.open_rows = Some(now);
            if now == self.row_group_rows {
                self.close_row_group()?;
            }
        }
        Ok(())
    }

    fn close_row_group(&mut self) -> Result<()> {
        if self.open_rows.take().is_none() {
            return Ok(());
        }
        let chunks = self
            .encoders
            .close()
            .map_err(|e| pq_err(&self.tmp, "encoding Parquet", e))?;
        let sent = self
            .jobs
            .as_ref()
            .map(|j| j.send(FileJob::RowGroup(chunks)).is_ok());
        if sent != Some(true) {
            return Err(self.file_error());
        }
        self.row_groups += 1;
        Ok(())
    }

    /// Closes the last row group and hands the file to its thread, which adds `extra` and the
    /// data checksum to the footer, writes it, syncs and renames the file to its final name;
    /// [`PendingFile::wait`] says how that went.
    pub fn finish(mut self, extra: Vec<KeyValue>) -> Result<PendingFile> {
        self.close_row_group()?;
        let sent = self
            .jobs
            .take()
            .map(|j| j.send(FileJob::Finish(extra)).is_ok());
        if sent != Some(true) {
            return Err(self.file_error());
        }
        Ok(PendingFile {
            thread: self
                .thread
                .take()
                .expect("the file thread runs until finish"),
        })
    }
}

impl Drop for ChunkWriter<'_> {
    fn drop(&mut self) {
        // Not finished (an error, or a panic elsewhere): leave nothing behind.
        if self.open_rows.take().is_some() {
            let _ = self.encoders.close();
        }
        self.jobs = None; // the file thread sees the channel close and removes the file
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::{record_batch, schema};
    use crate::{evaluate, Design, Params, SimOptions};

    fn batch(n: usize) -> RecordBatch {
        let p = Params::default();
        let evals: Vec<_> = (0..n)
            .map(|i| {
                let mut d = Design::TABLE4;
                d.p0_gauge_pa = 70_000.0 + 100.0 * i as f64;
                evaluate(&p, &d, &SimOptions::default())
            })
            .collect();
        let ids: Vec<u64> = (0..n as u64).collect();
        record_batch(&evals, &ids)
    }

    fn write(dir: &Path, encoders: usize, rg: u64) -> Vec<u8> {
        let pool = Encoders::with_schema(encoders, schema()).unwrap();
        let props = Arc::new(
            properties(
                &WriterConfig {
                    compression: Compression::Zstd(1),
                    row_group_rows: 0,
                },
                vec![],
            )
            .unwrap(),
        );
        let path = dir.join(format!("f{encoders}-{rg}.parquet"));
        let mut w = ChunkWriter::create(&path, props, vec![], rg, &pool).unwrap();
        let b = batch(700);
        w.write(&b).unwrap();
        w.write(&b.slice(0, 300)).unwrap();
        assert!(temp_path(&path, TempName::TmpSuffix).exists());
        assert!(!path.exists());
        w.finish(vec![]).unwrap().wait().unwrap();
        assert!(!temp_path(&path, TempName::TmpSuffix).exists());
        std::fs::read(&path).unwrap()
    }

    #[test]
    fn the_bytes_do_not_depend_on_the_number_of_encoders() {
        let dir = tempfile::tempdir().unwrap();
        let one = write(dir.path(), 1, 256);
        assert_eq!(one, write(dir.path(), 3, 256));
        let footer = crate::store::read_footer(&dir.path().join("f1-256.parquet")).unwrap();
        assert_eq!(footer.rows, 1000);
    }

    #[test]
    fn an_unfinished_file_removes_itself() {
        let dir = tempfile::tempdir().unwrap();
        let pool = Encoders::with_schema(2, schema()).unwrap();
        let props = Arc::new(
            properties(
                &WriterConfig {
                    compression: Compression::None,
                    row_group_rows: 0,
                },
                vec![],
            )
            .unwrap(),
        );
        let path = dir.path().join("x.parquet");
        let mut w = ChunkWriter::create(&path, props, vec![], 100, &pool).unwrap();
        w.write(&batch(150)).unwrap();
        drop(w);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
