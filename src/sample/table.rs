//! A table of designs made elsewhere (scipy.stats.qmc, SALib, OpenMDAO, Dakota, a spreadsheet):
//! one design per row, read from CSV or Parquet.
//!
//! - The six columns are named like the dataset's: `tank_length_m`, `tank_radius_m`,
//!   `p0_gauge_pa`, `gear_radius_m`, `stroke_m`, `piston_radius_m`, in any order. An optional
//!   integer `design_id` column is carried into every output row. Other columns are ignored:
//!   a sweep's rows join back to them on `design_id` (or on `sample_id`, the row number).
//! - Row `j` (0-based, header not counted) is design point `j`: its `sample_id` in the dataset.
//! - The file is read once, checked whole before anything runs, and held as six numbers per
//!   row (48 bytes, 56 with `design_id`). A missing column, a value that is not a number, NaN
//!   or an infinity is an error naming the file, the row and the column.
//! - Its content hash (64 bit, over the file's bytes) is part of the sweep's identity,
//!   so a resumed sweep whose table changed is refused.
//!
//! The format follows the extension: `.parquet` (or `.pq`) is Parquet, anything else CSV
//! (comma-separated, one header line, quoting as RFC 4180).

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use arrow_array::{Array, RecordBatch};
use arrow_schema::DataType;

use crate::error::{Error, Result};
use crate::model::{Bounds, Var};

/// The optional column carried into the dataset.
pub const DESIGN_ID: &str = "design_id";

/// The designs of a table, checked and held in memory.
#[derive(Clone)]
pub struct DesignTable {
    path: PathBuf,
    points: Vec<[f64; 6]>,
    design_ids: Option<Vec<i64>>,
    hash: u64,
}

impl std::fmt::Debug for DesignTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DesignTable")
            .field("path", &self.path)
            .field("rows", &self.points.len())
            .field("design_id", &self.design_ids.is_some())
            .field("hash", &self.hash_hex())
            .finish()
    }
}

/// Two tables are the same when they came from the same file with the same content.
impl PartialEq for DesignTable {
    fn eq(&self, other: &Self) -> bool {
        self.path == other.path && self.hash == other.hash && self.len() == other.len()
    }
}

impl Eq for DesignTable {}

/// The content hash of a file: FNV-1a's step (xor, multiply by the 64-bit FNV prime) over the
/// file's 64-bit little-endian words (the last one zero-padded), then its length, then the
/// splitmix64 finaliser. Word by word it runs at several GB/s, so hashing never limits the read.
fn content_hash(path: &Path) -> Result<u64> {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut len = 0u64;
    let mut buf = vec![0u8; 1 << 20];
    let mut fill = 0usize;
    loop {
        let n = f.read(&mut buf[fill..]).map_err(|e| Error::io(path, e))?;
        fill += n;
        len += n as u64;
        if n != 0 && fill < buf.len() {
            continue;
        }
        let words = fill / 8;
        for w in buf[..words * 8].chunks_exact(8) {
            h = (h ^ u64::from_le_bytes(w.try_into().expect("8 bytes"))).wrapping_mul(PRIME);
        }
        if n == 0 {
            if !fill.is_multiple_of(8) {
                let mut last = [0u8; 8];
                last[..fill % 8].copy_from_slice(&buf[words * 8..fill]);
                h = (h ^ u64::from_le_bytes(last)).wrapping_mul(PRIME);
            }
            return Ok(super::perm::mix64(h ^ len));
        }
        fill = 0;
    }
}

fn columns_needed() -> String {
    Var::ALL.map(|v| v.name()).join(", ")
}

impl DesignTable {
    /// Reads and checks the table at `path` (CSV, or Parquet for `.parquet` / `.pq`).
    pub fn load(path: &Path) -> Result<Self> {
        let hash = content_hash(path)?;
        let parquet = matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("parquet" | "pq")
        );
        let (points, design_ids) = if parquet {
            read_parquet(path)?
        } else {
            read_csv(path)?
        };
        if points.is_empty() {
            return Err(Error::File {
                path: path.to_path_buf(),
                message: format!(
                    "holds no design rows; give one design per row under the columns {}",
                    columns_needed()
                ),
            });
        }
        Ok(DesignTable {
            path: path.to_path_buf(),
            points,
            design_ids,
            hash,
        })
    }

    /// The file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The number of designs (rows).
    pub fn len(&self) -> u64 {
        self.points.len() as u64
    }

    /// Always false: an empty table is refused.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The content hash as written in the canonical spec: `fnv64w:<16 hex digits>`.
    pub fn hash_hex(&self) -> String {
        format!("fnv64w:{:016x}", self.hash)
    }

    /// Whether the table has a `design_id` column.
    pub fn has_design_id(&self) -> bool {
        self.design_ids.is_some()
    }

    /// Design `j`, in [`Var::ALL`] order.
    #[inline]
    pub fn point(&self, j: u64) -> [f64; 6] {
        self.points[j as usize]
    }

    /// The `design_id` of row `j`, when the table has the column.
    #[inline]
    pub fn design_id(&self, j: u64) -> Option<i64> {
        self.design_ids.as_ref().map(|d| d[j as usize])
    }

    /// Refuses the first value outside `bounds`, naming the row and the column.
    pub fn check_bounds(&self, bounds: &Bounds) -> Result<()> {
        for (j, x) in self.points.iter().enumerate() {
            for (v, var) in Var::ALL.into_iter().enumerate() {
                let r = bounds.get(var);
                if !r.contains(x[v]) {
                    return Err(Error::File {
                        path: self.path.clone(),
                        message: format!(
                            "{}, column {}: {} is outside the sweep's range {} ..= {} {}; \
                             fix the row, widen [bounds] in the spec, or pass \
                             --allow-out-of-bounds to evaluate it anyway (the bounds \
                             constraint then flags it)",
                            row_name(&self.path, j),
                            var.name(),
                            x[v],
                            r.lo,
                            r.hi,
                            var.unit()
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

fn at(path: &Path, row: usize, col: &str, message: String) -> Error {
    Error::File {
        path: path.to_path_buf(),
        message: format!("{}, column {col}: {message}", row_name(path, row)),
    }
}

/// Design row `j` (0-based, the design's index) as a user finds it: in a CSV file, its line
/// (the header is line 1).
fn row_name(path: &Path, j: usize) -> String {
    let csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if csv {
        format!("line {} (design row {j})", j + 2)
    } else {
        format!("design row {j} (counted from 0)")
    }
}

/// A design value: finite, or an error naming row and column (`shown` formats the cell, only
/// for the message).
#[inline]
fn value(path: &Path, row: usize, var: Var, x: f64, shown: impl Fn() -> String) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        let shown = shown();
        Err(at(
            path,
            row,
            var.name(),
            format!(
                "{shown} is not a design value; give a finite number in {}",
                var.unit()
            ),
        ))
    }
}

fn missing(path: &Path, name: &str, found: &[String]) -> Error {
    Error::File {
        path: path.to_path_buf(),
        message: format!(
            "column {name} is missing (found: {}); the table needs the columns {} (and may \
             have design_id)",
            if found.is_empty() {
                "none".to_string()
            } else {
                found.join(", ")
            },
            columns_needed()
        ),
    }
}

type Columns = (Vec<[f64; 6]>, Option<Vec<i64>>);

fn read_csv(path: &Path) -> Result<Columns> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .buffer_capacity(1 << 18)
        .from_reader(file);
    let csv_err = |e: csv::Error| {
        let line = e
            .position()
            .map_or(String::new(), |p| format!("line {}: ", p.line()));
        Error::File {
            path: path.to_path_buf(),
            message: format!(
                "{line}not readable as CSV ({e}); every line needs as many comma-separated \
                 fields as the header"
            ),
        }
    };
    let header: Vec<String> = rdr
        .byte_headers()
        .map_err(csv_err)?
        .iter()
        .map(|h| {
            String::from_utf8_lossy(h)
                .trim_start_matches('\u{feff}')
                .trim()
                .to_string()
        })
        .collect();
    let find = |name: &str| header.iter().position(|h| h == name);
    let mut idx = [0usize; 6];
    for (v, var) in Var::ALL.into_iter().enumerate() {
        idx[v] = find(var.name()).ok_or_else(|| missing(path, var.name(), &header))?;
    }
    let id_col = find(DESIGN_ID);
    let mut points = Vec::new();
    let mut ids = id_col.map(|_| Vec::new());
    let mut rec = csv::ByteRecord::new();
    let mut row = 0usize;
    while rdr.read_byte_record(&mut rec).map_err(csv_err)? {
        let field = |c: usize| rec.get(c).unwrap_or(b"");
        let text = |c: usize| String::from_utf8_lossy(field(c)).trim().to_string();
        let mut x = [0.0; 6];
        for (v, var) in Var::ALL.into_iter().enumerate() {
            let f = field(idx[v]);
            let parsed = std::str::from_utf8(f)
                .ok()
                .and_then(|s| s.trim().parse::<f64>().ok());
            let Some(p) = parsed else {
                let shown = text(idx[v]);
                return Err(at(
                    path,
                    row,
                    var.name(),
                    if shown.is_empty() {
                        format!("the value is empty; give a number in {}", var.unit())
                    } else {
                        format!("{shown:?} is not a number; give a number in {}", var.unit())
                    },
                ));
            };
            x[v] = value(path, row, var, p, || text(idx[v]))?;
        }
        points.push(x);
        if let (Some(c), Some(ids)) = (id_col, ids.as_mut()) {
            let parsed = std::str::from_utf8(field(c))
                .ok()
                .and_then(|s| s.trim().parse::<i64>().ok());
            let Some(id) = parsed else {
                return Err(at(
                    path,
                    row,
                    DESIGN_ID,
                    format!(
                        "{:?} is not a whole number; design_id must be an integer",
                        text(c)
                    ),
                ));
            };
            ids.push(id);
        }
        row += 1;
    }
    Ok((points, ids))
}

/// The values of a numeric Arrow column as f64 (`None` for a null), or `Err(type)`.
fn f64_values(col: &dyn Array) -> std::result::Result<Vec<Option<f64>>, DataType> {
    use arrow_array::cast::AsArray;
    use arrow_array::types::*;
    macro_rules! conv {
        ($t:ty) => {
            col.as_primitive::<$t>()
                .iter()
                .map(|v| v.map(|v| v as f64))
                .collect()
        };
    }
    Ok(match col.data_type() {
        DataType::Float64 => col.as_primitive::<Float64Type>().iter().collect(),
        DataType::Float32 => conv!(Float32Type),
        DataType::Int64 => conv!(Int64Type),
        DataType::Int32 => conv!(Int32Type),
        DataType::Int16 => conv!(Int16Type),
        DataType::Int8 => conv!(Int8Type),
        DataType::UInt64 => conv!(UInt64Type),
        DataType::UInt32 => conv!(UInt32Type),
        DataType::UInt16 => conv!(UInt16Type),
        DataType::UInt8 => conv!(UInt8Type),
        other => return Err(other.clone()),
    })
}

/// The values of an integer Arrow column as i64 (`None` for a null), or `Err(type)`.
fn i64_values(col: &dyn Array) -> std::result::Result<Vec<Option<i64>>, DataType> {
    use arrow_array::cast::AsArray;
    use arrow_array::types::*;
    macro_rules! conv {
        ($t:ty) => {
            col.as_primitive::<$t>()
                .iter()
                .map(|v| v.map(i64::from))
                .collect()
        };
    }
    Ok(match col.data_type() {
        DataType::Int64 => col.as_primitive::<Int64Type>().iter().collect(),
        DataType::Int32 => conv!(Int32Type),
        DataType::Int16 => conv!(Int16Type),
        DataType::Int8 => conv!(Int8Type),
        DataType::UInt32 => conv!(UInt32Type),
        DataType::UInt16 => conv!(UInt16Type),
        DataType::UInt8 => conv!(UInt8Type),
        DataType::UInt64 => col
            .as_primitive::<UInt64Type>()
            .iter()
            .map(|v| v.and_then(|v| i64::try_from(v).ok()))
            .collect(),
        other => return Err(other.clone()),
    })
}

fn read_parquet(path: &Path) -> Result<Columns> {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ProjectionMask;
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let pq_err = |e: &dyn std::fmt::Display| {
        let e = e.to_string();
        let hint = if e.contains("Disabled feature") {
            "; write the table uncompressed or with zstd or snappy compression"
        } else {
            ""
        };
        Error::File {
            path: path.to_path_buf(),
            message: format!("not readable as Parquet ({e}){hint}"),
        }
    };
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| pq_err(&e))?;
    let schema = builder.schema().clone();
    let names: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
    let find = |name: &str| names.iter().position(|h| h == name);
    let mut wanted: Vec<&str> = Var::ALL.map(|v| v.name()).to_vec();
    for name in &wanted {
        find(name).ok_or_else(|| missing(path, name, &names))?;
    }
    let has_id = find(DESIGN_ID).is_some();
    if has_id {
        wanted.push(DESIGN_ID);
    }
    // Only top-level leaf columns are projected (nested columns are refused by type below).
    let leaves: Vec<usize> = builder
        .parquet_schema()
        .columns()
        .iter()
        .enumerate()
        .filter(|(_, c)| wanted.contains(&c.path().string().as_str()))
        .map(|(i, _)| i)
        .collect();
    let mask = ProjectionMask::leaves(builder.parquet_schema(), leaves);
    let reader = builder
        .with_projection(mask)
        .with_batch_size(65_536)
        .build()
        .map_err(|e| pq_err(&e))?;
    let mut points: Vec<[f64; 6]> = Vec::new();
    let mut ids: Option<Vec<i64>> = has_id.then(Vec::new);
    let mut row0 = 0usize;
    for batch in reader {
        let batch: RecordBatch = batch.map_err(|e| pq_err(&e))?;
        let n = batch.num_rows();
        let mut cols: Vec<Vec<Option<f64>>> = Vec::with_capacity(6);
        for var in Var::ALL {
            let col = batch.column_by_name(var.name()).ok_or_else(|| {
                missing(path, var.name(), &names) // a nested column of that name
            })?;
            cols.push(f64_values(col.as_ref()).map_err(|t| Error::File {
                path: path.to_path_buf(),
                message: format!(
                    "column {} has type {t}, which is not numeric; store it as float64",
                    var.name()
                ),
            })?);
        }
        points.reserve(n);
        #[allow(clippy::needless_range_loop)] // i indexes six columns at once
        for i in 0..n {
            let row = row0 + i;
            let mut x = [0.0; 6];
            for (v, var) in Var::ALL.into_iter().enumerate() {
                let Some(p) = cols[v][i] else {
                    return Err(at(
                        path,
                        row,
                        var.name(),
                        format!("the value is null; give a number in {}", var.unit()),
                    ));
                };
                x[v] = value(path, row, var, p, || p.to_string())?;
            }
            points.push(x);
        }
        if let Some(ids) = ids.as_mut() {
            let col = batch
                .column_by_name(DESIGN_ID)
                .ok_or_else(|| missing(path, DESIGN_ID, &names))?;
            let vals = i64_values(col.as_ref()).map_err(|t| Error::File {
                path: path.to_path_buf(),
                message: format!(
                    "column design_id has type {t}; design_id must be an integer column"
                ),
            })?;
            for (i, v) in vals.into_iter().enumerate() {
                let Some(v) = v else {
                    return Err(at(
                        path,
                        row0 + i,
                        DESIGN_ID,
                        "the value is null (or does not fit a 64-bit integer); give every \
                         row a design_id"
                            .into(),
                    ));
                };
                ids.push(v);
            }
        }
        row0 += n;
    }
    Ok((points, ids))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        (dir, p)
    }

    const HEAD: &str =
        "tank_length_m,tank_radius_m,p0_gauge_pa,gear_radius_m,stroke_m,piston_radius_m";

    fn msg(text: &str) -> String {
        let (_d, p) = write("t.csv", text);
        DesignTable::load(&p)
            .unwrap_err()
            .to_string()
            .replace(&p.display().to_string(), "t.csv")
    }

    #[test]
    fn a_csv_table_reads_in_any_column_order_with_its_design_ids() {
        let (_d, p) = write(
            "t.csv",
            "design_id,note,piston_radius_m,stroke_m,gear_radius_m,p0_gauge_pa,tank_radius_m,\
             tank_length_m\n7,a,0.03,0.3,0.005,96000,0.115,0.25\n-2,\"b, c\",0.02,0.1,0.002,70000,0.05,0.2\n",
        );
        let t = DesignTable::load(&p).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.point(0), [0.25, 0.115, 96000.0, 0.005, 0.3, 0.03]);
        assert_eq!(t.design_id(1), Some(-2));
        assert!(t.hash_hex().starts_with("fnv64w:"));
        t.check_bounds(&Bounds::default()).unwrap();
    }

    #[test]
    fn bad_cells_are_refused_with_their_row_and_column() {
        assert_eq!(
            msg("tank_length_m,tank_radius_m\n0.2,0.1\n"),
            "t.csv: column p0_gauge_pa is missing (found: tank_length_m, tank_radius_m); the \
             table needs the columns tank_length_m, tank_radius_m, p0_gauge_pa, gear_radius_m, \
             stroke_m, piston_radius_m (and may have design_id)"
        );
        assert_eq!(
            msg(&format!(
                "{HEAD}\n0.25,0.1,1e5,0.005,0.3,0.03\n0.25,0.1,1e5,0.005,abc,0.03\n"
            )),
            "t.csv: line 3 (design row 1), column stroke_m: \"abc\" is not a number; give a number in m"
        );
        assert_eq!(
            msg(&format!("{HEAD}\n0.25,0.1,NaN,0.005,0.3,0.03\n")),
            "t.csv: line 2 (design row 0), column p0_gauge_pa: NaN is not a design value; give a finite number \
             in Pa"
        );
        assert_eq!(
            msg(&format!("{HEAD}\n0.25,,1e5,0.005,0.3,0.03\n")),
            "t.csv: line 2 (design row 0), column tank_radius_m: the value is empty; give a number in m"
        );
        assert_eq!(
            msg(&format!(
                "{HEAD},design_id\n0.25,0.1,1e5,0.005,0.3,0.03,1.5\n"
            )),
            "t.csv: line 2 (design row 0), column design_id: \"1.5\" is not a whole number; design_id must be \
             an integer"
        );
        assert!(msg(&format!("{HEAD}\n")).contains("holds no design rows"));
    }

    #[test]
    fn an_out_of_bounds_value_names_the_row_the_column_and_the_flag() {
        let (_d, p) = write(
            "t.csv",
            &format!("{HEAD}\n0.25,0.1,1e5,0.005,0.3,0.03\n0.25,0.1,1e5,0.005,0.7,0.03\n"),
        );
        let t = DesignTable::load(&p).unwrap();
        let m = t.check_bounds(&Bounds::default()).unwrap_err().to_string();
        assert!(
            m.ends_with(
                "line 3 (design row 1), column stroke_m: 0.7 is outside the sweep's range 0.1 ..= 0.5 m; fix \
                 the row, widen [bounds] in the spec, or pass --allow-out-of-bounds to evaluate \
                 it anyway (the bounds constraint then flags it)"
            ),
            "{m}"
        );
    }

    #[test]
    fn a_parquet_table_reads_like_the_csv_and_refuses_nulls_and_text() {
        use arrow_array::{Float32Array, Float64Array, Int32Array, StringArray};
        use std::sync::Arc;
        let dir = tempfile::tempdir().unwrap();
        let write_pq = |name: &str, cols: Vec<(&str, Arc<dyn Array>)>| {
            let batch = RecordBatch::try_from_iter(cols).unwrap();
            let p = dir.path().join(name);
            let f = File::create(&p).unwrap();
            let mut w = parquet::arrow::ArrowWriter::try_new(f, batch.schema(), None).unwrap();
            w.write(&batch).unwrap();
            w.close().unwrap();
            p
        };
        let f64s = |v: Vec<Option<f64>>| Arc::new(Float64Array::from(v)) as Arc<dyn Array>;
        let good = write_pq(
            "good.parquet",
            vec![
                ("design_id", Arc::new(Int32Array::from(vec![10, 11]))),
                ("tank_length_m", f64s(vec![Some(0.25), Some(0.2)])),
                ("tank_radius_m", f64s(vec![Some(0.1), Some(0.05)])),
                ("p0_gauge_pa", f64s(vec![Some(1e5), Some(7e4)])),
                ("gear_radius_m", f64s(vec![Some(0.005), Some(0.002)])),
                ("stroke_m", f64s(vec![Some(0.3), Some(0.1)])),
                (
                    "piston_radius_m",
                    Arc::new(Float32Array::from(vec![0.03f32, 0.02])),
                ),
            ],
        );
        let t = DesignTable::load(&good).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.point(1)[..5], [0.2, 0.05, 7e4, 0.002, 0.1]);
        assert_eq!(t.point(1)[5], 0.02f32 as f64);
        assert_eq!(t.design_id(0), Some(10));

        let null = write_pq(
            "null.parquet",
            vec![
                ("tank_length_m", f64s(vec![Some(0.25), Some(0.2)])),
                ("tank_radius_m", f64s(vec![Some(0.1), Some(0.05)])),
                ("p0_gauge_pa", f64s(vec![Some(1e5), None])),
                ("gear_radius_m", f64s(vec![Some(0.005), Some(0.002)])),
                ("stroke_m", f64s(vec![Some(0.3), Some(0.1)])),
                ("piston_radius_m", f64s(vec![Some(0.03), Some(0.02)])),
            ],
        );
        let m = DesignTable::load(&null).unwrap_err().to_string();
        assert!(
            m.ends_with("design row 1 (counted from 0), column p0_gauge_pa: the value is null; give a number in Pa"),
            "{m}"
        );
        let text = write_pq(
            "text.parquet",
            vec![
                ("tank_length_m", f64s(vec![Some(0.25)])),
                ("tank_radius_m", f64s(vec![Some(0.1)])),
                ("p0_gauge_pa", f64s(vec![Some(1e5)])),
                ("gear_radius_m", f64s(vec![Some(0.005)])),
                ("stroke_m", Arc::new(StringArray::from(vec!["0.3"]))),
                ("piston_radius_m", f64s(vec![Some(0.03)])),
            ],
        );
        let m = DesignTable::load(&text).unwrap_err().to_string();
        assert!(
            m.ends_with("column stroke_m has type Utf8, which is not numeric; store it as float64"),
            "{m}"
        );
    }

    #[test]
    fn the_hash_reads_across_buffers_and_sees_every_byte_and_the_length() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.bin");
        let bytes: Vec<u8> = (0..2_500_003u32).map(|i| (i * 7 + i / 251) as u8).collect();
        std::fs::write(&p, &bytes).unwrap();
        let h = content_hash(&p).unwrap();
        assert_eq!(content_hash(&p).unwrap(), h);
        for at in [0usize, 1 << 20, 1_500_001, 2_500_002] {
            let mut b = bytes.clone();
            b[at] ^= 1;
            std::fs::write(&p, &b).unwrap();
            assert_ne!(content_hash(&p).unwrap(), h, "byte {at}");
        }
        let mut b = bytes.clone();
        b.push(0);
        std::fs::write(&p, &b).unwrap();
        assert_ne!(content_hash(&p).unwrap(), h, "a trailing zero byte");
    }

    #[test]
    fn the_hash_follows_the_content() {
        let (_d, p) = write("t.csv", &format!("{HEAD}\n0.25,0.1,1e5,0.005,0.3,0.03\n"));
        let a = DesignTable::load(&p).unwrap();
        std::fs::write(&p, format!("{HEAD}\n0.25,0.1,1e5,0.005,0.3,0.031\n")).unwrap();
        let b = DesignTable::load(&p).unwrap();
        assert_ne!(a.hash_hex(), b.hash_hex());
        assert_ne!(a, b);
    }
}
