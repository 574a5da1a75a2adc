//! The dataset on disk: layout, footer metadata, the "same sweep?" check and reading back.
//!
//! ```text
//! DIR/                              nothing but Parquet in here
//!   material=pvc/part-00000.parquet   chunk 0 of pvc: rows 0 .. chunk_rows of its index space
//!   material=pvc/part-00001.parquet
//!   material=copper/part-00000.parquet
//! DIR.summary.json                  beside the directory
//! ```
//!
//! Every file's footer carries the canonical spec, the model, the engine version, the sampler,
//! the seed, a hash of everything that determines the data, and the file's own material, chunk
//! number and index range, so a file explains itself and a directory can be checked against a
//! spec before anything is written into it.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::RecordBatch;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::reader::{FileReader, SerializedFileReader};

use super::writer;
use crate::error::{Error, Result};
use crate::model::Material;

/// Footer key: the engine version.
pub const META_VERSION: &str = "trainsweep.version";
/// Footer key: the canonical spec TOML.
pub const META_SPEC: &str = "trainsweep.spec";
/// Footer key: hash (hex) of everything that determines the data.
pub const META_SPEC_HASH: &str = "trainsweep.spec_hash";
/// Footer key: the model parameters as TOML.
pub const META_MODEL: &str = "trainsweep.model";
/// Footer key: `grid` or `lhs`.
pub const META_SAMPLER: &str = "trainsweep.sampler";
/// Footer key: the seed.
pub const META_SEED: &str = "trainsweep.seed";
/// Footer key: this file's material.
pub const META_MATERIAL: &str = "trainsweep.material";
/// Footer key: this file's chunk number within its material.
pub const META_CHUNK: &str = "trainsweep.chunk";
/// Footer key: this file's half-open range `start..end` of the sweep's global index space.
pub const META_INDEX_RANGE: &str = "trainsweep.index_range";
/// Footer key: the chunk's counts per placement (JSON), see `sweep::summary`.
pub const META_GROUPS: &str = "trainsweep.groups";
pub use super::writer::META_CRC32;

/// Keys of a spec that may differ between runs writing into one directory (ignored when
/// deciding whether a directory holds "the same sweep"). Only the output directory: every
/// other key is written into each file's footer, so a resumed run with another `name` or
/// `confirm_large` would write chunk files that differ, byte for byte, from the rest.
pub const KEYS_THAT_DO_NOT_CHANGE_DATA: [&str; 1] = ["output.dir"];

/// The keys (dotted) whose values differ between two TOML documents, with both values, as
/// `key: a -> b`. Keys in `ignore` are skipped. Unparseable input is one difference.
pub fn toml_differences(a: &str, b: &str, ignore: &[&str]) -> Vec<String> {
    fn flatten(prefix: &str, v: &toml::Value, out: &mut Vec<(String, String)>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&key, v, out);
                }
            }
            other => out.push((prefix.to_string(), other.to_string())),
        }
    }
    let parse = |s: &str| s.parse::<toml::Table>().map(toml::Value::Table);
    let (Ok(ta), Ok(tb)) = (parse(a), parse(b)) else {
        return vec!["(a spec that does not parse)".into()];
    };
    let (mut fa, mut fb) = (Vec::new(), Vec::new());
    flatten("", &ta, &mut fa);
    flatten("", &tb, &mut fb);
    let mut keys: Vec<&String> = fa.iter().chain(fb.iter()).map(|(k, _)| k).collect();
    keys.sort();
    keys.dedup();
    let find = |f: &[(String, String)], k: &str| {
        f.iter()
            .find(|(key, _)| key == k)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| "(absent)".into())
    };
    keys.into_iter()
        .filter(|k| !ignore.contains(&k.as_str()))
        .filter_map(|k| {
            let (va, vb) = (find(&fa, k), find(&fb, k));
            (va != vb).then(|| format!("{k}: {va} -> {vb}"))
        })
        .collect()
}

/// The directory of one material: `DIR/material=<name>`.
pub fn partition_dir(dir: &Path, material: Material) -> PathBuf {
    dir.join(format!("material={}", material.name()))
}

/// The file of one chunk: `DIR/material=<name>/part-<chunk:05>.parquet`.
pub fn chunk_path(dir: &Path, material: Material, chunk: u64) -> PathBuf {
    partition_dir(dir, material).join(format!("part-{chunk:05}.parquet"))
}

/// Where the summary goes: `DIR.summary.json`, beside the dataset directory.
pub fn summary_path(dir: &Path) -> PathBuf {
    let dir = match dir.file_name() {
        Some(_) => dir.to_path_buf(),
        // `.` or `..`: name it after the real directory.
        None => std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf()),
    };
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "dataset".into());
    dir.with_file_name(format!("{name}.summary.json"))
}

/// FNV-1a, 64 bit: a small stable hash for the spec hash (not for security).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// What identifies a sweep's data: spec, model and engine version.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Identity {
    /// The canonical spec TOML.
    pub spec: String,
    /// The model TOML.
    pub model: String,
    /// The engine version.
    pub version: String,
}

impl Identity {
    /// The hash of everything that determines the data (the spec without the keys that do not,
    /// the model and the version), as 16 hex digits.
    pub fn hash(&self) -> String {
        let spec: toml::Table = self.spec.parse().unwrap_or_default();
        let mut spec = spec;
        for key in KEYS_THAT_DO_NOT_CHANGE_DATA {
            match key.split_once('.') {
                Some((t, k)) => {
                    if let Some(toml::Value::Table(tab)) = spec.get_mut(t) {
                        tab.remove(k);
                    }
                }
                None => {
                    spec.remove(key);
                }
            }
        }
        let text = format!("{spec}\n--\n{}\n--\n{}", self.model, self.version);
        format!("{:016x}", fnv1a64(text.as_bytes()))
    }

    /// What differs from `other` (`self` is what a directory holds, `other` the new sweep),
    /// one entry per key, `key: old -> new`.
    pub fn differences(&self, other: &Identity) -> Vec<String> {
        let mut out = Vec::new();
        if self.version != other.version {
            out.push(format!(
                "engine version: {} -> {}",
                self.version, other.version
            ));
        }
        out.extend(toml_differences(
            &self.spec,
            &other.spec,
            &KEYS_THAT_DO_NOT_CHANGE_DATA,
        ));
        out.extend(
            toml_differences(&self.model, &other.model, &[])
                .into_iter()
                .map(|d| format!("model {d}")),
        );
        out
    }
}

/// A file's footer: its key-value metadata and row count.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Footer {
    pub metadata: BTreeMap<String, String>,
    pub rows: u64,
}

impl Footer {
    /// One metadata value.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.metadata.get(key).map(String::as_str)
    }

    /// The identity recorded in this footer, if it is a trainsweep file.
    pub fn identity(&self) -> Option<Identity> {
        Some(Identity {
            spec: self.get(META_SPEC)?.to_string(),
            model: self.get(META_MODEL)?.to_string(),
            version: self.get(META_VERSION)?.to_string(),
        })
    }
}

/// Reads the footer of a Parquet file.
pub fn read_footer(path: &Path) -> Result<Footer> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let reader = SerializedFileReader::new(file).map_err(|e| Error::File {
        path: path.to_path_buf(),
        message: format!("not a readable Parquet file: {e}"),
    })?;
    let meta = reader.metadata().file_metadata();
    let metadata = meta
        .key_value_metadata()
        .map(|kvs| {
            kvs.iter()
                .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default();
    Ok(Footer {
        metadata,
        rows: meta.num_rows() as u64,
    })
}

/// Spec keys that change how a file is written (its compression, its row groups) but not which
/// rows it holds nor their values. They are part of a sweep's identity all the same, so that a
/// dataset's files are written alike and a fresh run reproduces them byte for byte; a resumed
/// run takes them over from the dataset (`sweep::adopt_file_settings`), and
/// [`different_sweep`] says so when they are the only difference.
pub const KEYS_THAT_CHANGE_ONLY_THE_FILES: [&str; 3] = [
    "output.compression",
    "output.zstd_level",
    "output.row_group_rows",
];

/// Whether two sweeps' differences (as [`toml_differences`] gives them, `key: a -> b`) are
/// all in [`KEYS_THAT_CHANGE_ONLY_THE_FILES`], and there is at least one.
pub fn only_file_settings_differ(diffs: &[String]) -> bool {
    !diffs.is_empty()
        && diffs.iter().all(|d| {
            KEYS_THAT_CHANGE_ONLY_THE_FILES
                .iter()
                .any(|k| d.strip_prefix(k).is_some_and(|rest| rest.starts_with(':')))
        })
}

/// The error for a directory holding a file of a different sweep: what differs, key by key
/// (as [`toml_differences`] gives them).
pub fn different_sweep(dir: &Path, file: &Path, diffs: &[String]) -> Error {
    let d = crate::error::shell_quote(&dir.to_string_lossy());
    let model_differs = diffs.iter().any(|d| d.starts_with("model "));
    let fix = if only_file_settings_differ(diffs) {
        "these keys change only how the files are written, not their rows: --resume \
         continues this dataset with its own settings (or choose another --out or output.dir)"
            .to_string()
    } else if diffs.iter().any(|d| d.starts_with("engine version")) {
        "its files were written by another version of trainsweep, and a dataset is written \
         by one: finish it with that version, or choose another --out or output.dir for this \
         sweep"
            .to_string()
    } else if model_differs
        && diffs
            .iter()
            .all(|d| d.starts_with("model ") || d.starts_with("bounds."))
    {
        // A model file's [bounds] shows up in the spec's bounds as well.
        format!(
            "the dataset was made with another model: to continue it, pass that model with \
             --model (`trainsweep verify {d} --print-model > model.toml` writes it); to write \
             this sweep, choose another --out or output.dir"
        )
    } else {
        let model = if model_differs {
            " and its model (`--print-model > model.toml`, passed with --model)"
        } else {
            ""
        };
        format!(
            "a directory holds one sweep: to continue this dataset, give the spec it was made \
             with (`trainsweep verify {d} --print-spec > spec.toml`){model}; to write this \
             sweep, choose another --out or output.dir, or remove the directory (or that file)"
        )
    };
    Error::File {
        path: dir.to_path_buf(),
        message: format!(
            "holds a file of a different sweep ({}); what differs (that file's -> this \
             sweep's): {}; {fix}",
            file.display(),
            diffs.join("; ")
        ),
    }
}

fn not_a_dataset(dir: &Path, found: &Path) -> Error {
    Error::File {
        path: dir.to_path_buf(),
        message: format!(
            "the directory is not empty and is not a trainsweep dataset ({} is not a chunk \
             file); to write a sweep, choose another --out or output.dir; to read one, give \
             the directory its chunk files are in",
            found.display()
        ),
    }
}

/// What a dataset directory holds: its chunk files and the temporary files of unfinished ones.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Listing {
    /// Finished chunk files: material, chunk number within the material, path; sorted.
    pub files: Vec<(Material, u64, PathBuf)>,
    /// Temporary files (`.part-NNNNN.parquet.PID.tmp`) and claims (`.part-NNNNN.parquet.claim`)
    /// of chunks being written, or left by a run that was stopped or killed: material, chunk
    /// number, path. A live writer holds both locked (`flock`).
    pub stale: Vec<(Material, u64, PathBuf)>,
}

/// `part-00012.parquet` -> 12.
fn part_number(name: &str) -> Option<u64> {
    let digits = name.strip_prefix("part-")?.strip_suffix(".parquet")?;
    (!digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()))
        .then(|| digits.parse().ok())
        .flatten()
}

/// Lists the chunk files (`material=*/part-*.parquet`) and stale temporary files under `dir`
/// (nothing when `dir` does not exist). Hidden files are skipped; anything else makes the
/// directory "not a dataset", an error.
pub fn list(dir: &Path) -> Result<Listing> {
    let mut out = Listing::default();
    if dir.exists() && !dir.is_dir() {
        return Err(Error::File {
            path: dir.to_path_buf(),
            message: "the output path exists and is not a directory; choose another --out".into(),
        });
    }
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(Error::io(dir, e)),
    };
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let material = name
            .strip_prefix("material=")
            .and_then(|m| Material::ALL.into_iter().find(|k| k.name() == m));
        let Some(material) = material.filter(|_| path.is_dir()) else {
            return Err(not_a_dataset(dir, &path));
        };
        for inner in std::fs::read_dir(&path).map_err(|e| Error::io(&path, e))? {
            let inner = inner.map_err(|e| Error::io(&path, e))?;
            let p = inner.path();
            let n = inner.file_name().to_string_lossy().into_owned();
            if let Some(claimed) = n.strip_prefix('.').and_then(|t| t.strip_suffix(".claim")) {
                // `.part-00003.parquet.claim`: a run's claim on the chunk (`sweep::claim`).
                if let Some(part) = part_number(claimed) {
                    out.stale.push((material, part, p));
                    continue;
                }
            }
            if let Some(tmp) = n.strip_prefix('.').and_then(|t| t.strip_suffix(".tmp")) {
                // `.part-00003.parquet.<pid>.tmp` (or without the pid).
                let base = match tmp.rsplit_once('.') {
                    Some((b, pid)) if pid.bytes().all(|c| c.is_ascii_digit()) => b,
                    _ => tmp,
                };
                if let Some(part) = part_number(base) {
                    out.stale.push((material, part, p));
                }
                continue;
            }
            match part_number(&n) {
                Some(part) if p.is_file() => out.files.push((material, part, p)),
                _ => return Err(not_a_dataset(dir, &p)),
            }
        }
    }
    out.files.sort();
    out.stale.sort();
    Ok(out)
}

/// Whether a footer's `trainsweep.*` entries match the checksum it records over them (a footer
/// without one, from another engine version, passes).
pub fn check_metadata(footer: &Footer) -> std::result::Result<(), String> {
    let Some(want) = footer.get(META_CRC32) else {
        return Ok(());
    };
    let got = writer::metadata_crc32(
        footer
            .metadata
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str())),
    );
    if got != want {
        return Err(format!(
            "its footer's metadata do not match their checksum (CRC-32 {got}, recorded {want}): \
             the footer was changed after it was written"
        ));
    }
    Ok(())
}

/// Whether the footer's map of the data holds together: in every row group the column chunks
/// lie back to back, the first right after the magic number or the previous row group, and the
/// last ends where the checksummed data end; every column has the row group's rows.
fn check_layout(path: &Path, data_bytes: u64, design_id: bool) -> std::result::Result<(), String> {
    use parquet::file::metadata::ParquetMetaDataReader;
    let file = File::open(path).map_err(|e| e.to_string())?;
    let meta = ParquetMetaDataReader::new()
        .parse_and_finish(&file)
        .map_err(|e| format!("its footer does not decode ({e})"))?;
    // The schema, column by column: the path, physical and logical type and repetition.
    let want = parquet::arrow::ArrowSchemaConverter::new()
        .convert(&super::schema::schema_for(design_id))
        .map_err(|e| e.to_string())?;
    let describe = |d: &parquet::schema::types::SchemaDescriptor| -> Vec<String> {
        d.columns()
            .iter()
            .map(|c| {
                format!(
                    "{} {:?} {:?} {:?}",
                    c.path(),
                    c.physical_type(),
                    c.logical_type_ref(),
                    c.self_type().get_basic_info().repetition()
                )
            })
            .collect()
    };
    if describe(meta.file_metadata().schema_descr()) != describe(&want) {
        return Err("its schema is not the dataset schema (a column name or type changed)".into());
    }
    let mut next = 4u64; // after "PAR1"
    for (g, rg) in meta.row_groups().iter().enumerate() {
        for (c, col) in rg.columns().iter().enumerate() {
            let start = col
                .dictionary_page_offset()
                .unwrap_or(col.data_page_offset()) as u64;
            let flat = !col
                .column_descr()
                .path()
                .parts()
                .iter()
                .any(|p| p == "list");
            if start != next || (flat && col.num_values() != rg.num_rows()) {
                return Err(format!(
                    "its footer does not describe its data (row group {g}, column {c})"
                ));
            }
            next = start + col.compressed_size() as u64;
        }
    }
    if next != data_bytes {
        return Err(format!(
            "its footer describes {next} bytes of data, its checksum covers {data_bytes}"
        ));
    }
    Ok(())
}

/// Whether a file's data match the CRC-32 its footer records.
///
/// The checksum covers every byte before the page indexes and the footer (the magic number and
/// every row group: the files have no page indexes, so that is everything before the footer).
/// The footer is checked by decoding it, by [`check_metadata`], and by checking that its map of
/// the column chunks tiles exactly those bytes. Reads the file whole.
pub fn check_data(path: &Path, footer: &Footer) -> std::result::Result<(), String> {
    use std::io::{Read, Seek, SeekFrom};
    let want = footer
        .get(writer::META_DATA_CRC32)
        .ok_or("the footer records no data checksum")?;
    let bytes: u64 = footer
        .get(writer::META_DATA_BYTES)
        .and_then(|b| b.parse().ok())
        .ok_or("the footer records no data length")?;
    let mut f = File::open(path).map_err(|e| e.to_string())?;
    let len = f.metadata().map_err(|e| e.to_string())?.len();
    let mut tail = [0u8; 8];
    f.seek(SeekFrom::End(-8)).map_err(|e| e.to_string())?;
    f.read_exact(&mut tail).map_err(|e| e.to_string())?;
    let footer_len = u64::from(u32::from_le_bytes(tail[..4].try_into().expect("4 bytes")));
    if &tail[4..] != b"PAR1" || bytes + footer_len + 8 != len {
        return Err(format!(
            "the file is {len} bytes but its footer describes {} bytes",
            bytes + footer_len + 8
        ));
    }
    f.seek(SeekFrom::Start(0)).map_err(|e| e.to_string())?;
    let mut crc = crc32fast::Hasher::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut left = bytes;
    while left > 0 {
        let n = (left as usize).min(buf.len());
        f.read_exact(&mut buf[..n]).map_err(|e| e.to_string())?;
        crc.update(&buf[..n]);
        left -= n as u64;
    }
    let got = format!("{:08x}", crc.finalize());
    if got != want {
        return Err(format!(
            "the data do not match their checksum (CRC-32 {got}, the footer says {want}): the \
             file was changed after it was written"
        ));
    }
    // A table sweep whose table has a design_id column writes that column too; the
    // canonical spec in the footer says so (`design_id = true`).
    let design_id = footer
        .get(META_SPEC)
        .and_then(|s| s.parse::<toml::Table>().ok())
        .and_then(|t| t.get("design_id").and_then(toml::Value::as_bool))
        .unwrap_or(false);
    check_layout(path, bytes, design_id)
}

/// Every chunk file of a dataset, in material (Table 3) then chunk order.
pub fn chunk_files(dir: &Path) -> Result<Vec<(Material, PathBuf)>> {
    Ok(list(dir)?
        .files
        .into_iter()
        .map(|(m, _, p)| (m, p))
        .collect())
}

/// Reads a whole dataset back, file by file in material then chunk order (for tests and small
/// datasets; the Python tools are the way to read big ones).
pub fn read_dataset(dir: &Path) -> Result<Vec<(Material, RecordBatch)>> {
    let mut out = Vec::new();
    for (m, path) in chunk_files(dir)? {
        let file = File::open(&path).map_err(|e| Error::io(&path, e))?;
        let err = |e: parquet::errors::ParquetError| Error::File {
            path: path.clone(),
            message: format!("reading Parquet: {e}"),
        };
        let reader = ParquetRecordBatchReaderBuilder::try_new(file)
            .map_err(err)?
            .with_batch_size(1 << 16)
            .build()
            .map_err(err)?;
        for batch in reader {
            let batch = batch.map_err(|e| Error::File {
                path: path.clone(),
                message: format!("reading Parquet: {e}"),
            })?;
            out.push((m, batch));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_writers_temporary_name_of_a_chunk_is_listed_as_stale() {
        use crate::io::{temp_path, TempName};
        let dir = tempfile::tempdir().unwrap();
        let part = chunk_path(dir.path(), Material::Pvc, 3);
        std::fs::create_dir_all(part.parent().unwrap()).unwrap();
        let tmp = temp_path(&part, TempName::TmpSuffix);
        std::fs::write(&tmp, b"").unwrap();
        let listing = list(dir.path()).unwrap();
        assert_eq!(listing.stale, vec![(Material::Pvc, 3, tmp.clone())]);
        assert!(listing.files.is_empty());
        // So is a run's claim on a chunk.
        let claim = part.with_file_name(".part-00004.parquet.claim");
        std::fs::write(&claim, b"4711@host\n").unwrap();
        let listing = list(dir.path()).unwrap();
        assert_eq!(
            listing.stale,
            vec![(Material::Pvc, 3, tmp), (Material::Pvc, 4, claim)]
        );
    }

    #[test]
    fn a_different_sweep_is_told_what_would_continue_it() {
        let fix = |diffs: &[&str]| {
            let diffs: Vec<String> = diffs.iter().map(|d| d.to_string()).collect();
            different_sweep(Path::new("my dir"), Path::new("f.parquet"), &diffs).to_string()
        };
        // Only the model (its bounds show in the spec's too): pass that model.
        let e = fix(&[
            "bounds.stroke_m: [0.1, 0.5] -> [0.1, 0.4]",
            "model bounds.stroke_m: x -> y",
        ]);
        assert!(e.contains("pass that model with --model"), "{e}");
        assert!(
            e.contains("trainsweep verify 'my dir' --print-model"),
            "{e}"
        );
        // The spec's own bounds, same model: the spec, not the model.
        let e = fix(&["bounds.stroke_m: [0.1, 0.5] -> [0.1, 0.4]"]);
        assert!(
            e.contains("give the spec it was made with") && !e.contains("--model"),
            "{e}"
        );
        // The spec and the model: both.
        let e = fix(&["seed: 3 -> 4", "model drag_coefficient: 0.9 -> 0.8"]);
        assert!(
            e.contains("--print-spec") && e.contains("--print-model"),
            "{e}"
        );
        let e = fix(&["engine version: 0.3.0 -> 0.5.0"]);
        assert!(e.contains("finish it with that version"), "{e}");
    }

    #[test]
    fn the_summary_goes_beside_the_dataset_directory() {
        assert_eq!(
            summary_path(Path::new("out/smoke")),
            PathBuf::from("out/smoke.summary.json")
        );
        assert_eq!(
            summary_path(Path::new("out/smoke/")),
            PathBuf::from("out/smoke.summary.json")
        );
    }

    #[test]
    fn part_numbers_parse_only_from_chunk_file_names() {
        assert_eq!(part_number("part-00012.parquet"), Some(12));
        assert_eq!(part_number("part-123456.parquet"), Some(123_456));
        assert_eq!(part_number("part-.parquet"), None);
        assert_eq!(part_number("part-1x.parquet"), None);
        assert_eq!(part_number("notes.txt"), None);
    }

    #[test]
    fn chunk_files_are_named_by_material_and_number() {
        assert_eq!(
            chunk_path(Path::new("d"), Material::Pvc, 3),
            PathBuf::from("d/material=pvc/part-00003.parquet")
        );
    }

    #[test]
    fn the_hash_ignores_the_output_directory_but_not_the_seed() {
        let id = |spec: &str| Identity {
            spec: spec.into(),
            model: "a = 1".into(),
            version: "0".into(),
        };
        let a = id("seed = 1\n[output]\ndir = \"x\"\n");
        let b = id("seed = 1\n[output]\ndir = \"y\"\n");
        let c = id("seed = 2\n[output]\ndir = \"x\"\n");
        assert_eq!(a.hash(), b.hash());
        assert_ne!(a.hash(), c.hash());
        assert_eq!(a.differences(&c), ["seed: 1 -> 2"]);
    }
}
