//! The storage budget: how many bytes a sweep will write, and how many the target has free.
//!
//! The expected size is rows kept x measured bytes per row + files x measured bytes per file.
//! How many rows `keep = "feasible"` or `"top"` keeps depends on the feasible share of the
//! spec's box, so a pilot of up to [`PILOT_POINTS`] design points per material, spread over the
//! sampler's index space, is evaluated first (a few milliseconds).

use std::path::{Path, PathBuf};

use super::plan::Plan;
use super::spec::{Compression, Keep};
use super::worker::with_placement;
use crate::model::Design;
use crate::sim::evaluate_many;

/// Bytes per row of a file that keeps every row, zstd at a fast (negative) level, the default.
/// Measured on this project's 2-core reference machine: `sweeps/default.toml` (28,000,000
/// rows, keep = all, zstd -1, row groups of 262,144 rows) wrote 3,039,982,218 bytes of Parquet
/// in 7 files, 108.57 bytes per row (the 14,000,000-row LHS sweep of docs/sweeps.md: 108.57).
pub const BYTES_PER_ROW_ALL_ZSTD_FAST: f64 = 108.6;

/// Bytes per row of a file that keeps every row, zstd at level 1 or higher (level 1 measured as
/// above, with row groups of 1,048,576 rows: 2,857,380,000 bytes, 102.05 bytes per row; higher
/// levels write a little less, so the estimate errs on the safe side).
pub const BYTES_PER_ROW_ALL_ZSTD: f64 = 102.0;

/// Bytes per row of a file that keeps only scattered rows (keep = feasible or top), zstd at a
/// fast level: the repetition that row blocks give (see `plan`) is gone, so they compress less.
/// Measured: keep = feasible over 100,000,012 LHS rows (seed 7) kept 85,138 rows in 14,680,503
/// bytes (28 files), 171.4 bytes per row after the files' own overhead.
pub const BYTES_PER_ROW_SPARSE_ZSTD_FAST: f64 = 172.0;

/// The same at zstd level 1 or higher. Measured at level 1: keep = feasible over 100,000,012
/// LHS rows kept 86,451 rows in 13,870,843 bytes (28 files), 159.6 bytes per row after the
/// files' own overhead.
pub const BYTES_PER_ROW_SPARSE_ZSTD: f64 = 160.0;

/// Bytes per row without compression (measured: 4,200,000 LHS rows, 773,407,795 bytes).
pub const BYTES_PER_ROW_UNCOMPRESSED: f64 = 184.0;

/// Bytes per file besides its rows: the footer (schema, spec, model, counts) and page
/// indexes. Measured: a chunk file with no rows is 2,710 bytes.
pub const BYTES_PER_FILE: f64 = 3_000.0;

/// Design points per material the pilot evaluates.
pub const PILOT_POINTS: u64 = 2048;

/// What a run is expected to write.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Rows the files will hold.
    pub rows: u64,
    /// Files.
    pub files: u64,
    /// Bytes per row used.
    pub bytes_per_row: f64,
    /// Expected bytes in all.
    pub bytes: u64,
    /// The pilot's feasible share (over every material and placement).
    pub feasible_rate: f64,
}

/// Bytes per row for `keep` and `compression`.
pub fn bytes_per_row(keep: Keep, compression: Compression) -> f64 {
    match (keep, compression) {
        (_, Compression::None) => BYTES_PER_ROW_UNCOMPRESSED,
        (Keep::All, Compression::Zstd(level)) if level < 0 => BYTES_PER_ROW_ALL_ZSTD_FAST,
        (Keep::All, Compression::Zstd(_)) => BYTES_PER_ROW_ALL_ZSTD,
        (_, Compression::Zstd(level)) if level < 0 => BYTES_PER_ROW_SPARSE_ZSTD_FAST,
        (_, Compression::Zstd(_)) => BYTES_PER_ROW_SPARSE_ZSTD,
    }
}

/// Feasible share per material (in the plan's order) and placement, from a pilot sample.
pub fn pilot_feasible_rates(plan: &Plan) -> Vec<Vec<f64>> {
    let n = plan.designs().min(PILOT_POINTS);
    let placements = &plan.spec.placements;
    let filler = crate::sim::batch::blank();
    plan.spec
        .materials
        .iter()
        .map(|&m| {
            let designs: Vec<Design> = (0..n)
                .map(|i| {
                    let j = (u128::from(i) * u128::from(plan.designs()) / u128::from(n)) as u64;
                    Design::from_array(plan.sampler.point(j), m, placements[0])
                })
                .collect();
            let mut evals = vec![filler; designs.len()];
            evaluate_many(&plan.params, &designs, &plan.sim, &mut evals);
            placements
                .iter()
                .map(|&p| {
                    let ok = evals
                        .iter()
                        .filter(|e| with_placement(&plan.params, e, p).feasible())
                        .count();
                    ok as f64 / n.max(1) as f64
                })
                .collect()
        })
        .collect()
}

/// The expected output of writing `chunks` of `plan`.
pub fn estimate(plan: &Plan, chunks: &[u64]) -> Estimate {
    let keep = plan.spec.output.keep;
    let rates = match keep {
        Keep::All => Vec::new(),
        _ => pilot_feasible_rates(plan),
    };
    let np = plan.spec.placements.len() as f64;
    let per = plan.chunks_per_material();
    let mut rows = 0f64;
    for &c in chunks {
        let chunk = plan.chunk(c);
        let n = (chunk.rows.end - chunk.rows.start) as f64;
        let m = (c / per) as usize;
        rows += match keep {
            Keep::All => n,
            Keep::Feasible => rates[m].iter().map(|r| r * n / np).sum(),
            Keep::Top(k) => {
                let ki = plan.spec.output.infeasible_k as f64;
                rates[m]
                    .iter()
                    .map(|r| (r * n / np).min(k as f64) + ((1.0 - r) * n / np).min(ki))
                    .sum()
            }
        };
    }
    let feasible_rate = if rates.is_empty() {
        f64::NAN
    } else {
        let all: Vec<f64> = rates.iter().flatten().copied().collect();
        all.iter().sum::<f64>() / all.len() as f64
    };
    let bpr = bytes_per_row(keep, plan.spec.output.compression);
    let files = chunks.len() as u64;
    Estimate {
        rows: rows.round() as u64,
        files,
        bytes_per_row: bpr,
        bytes: (rows * bpr + files as f64 * BYTES_PER_FILE).round() as u64,
        feasible_rate,
    }
}

/// Free bytes (for an unprivileged user) on the file system that holds `dir`, or its nearest
/// existing ancestor, and that directory.
pub fn free_space(dir: &Path) -> Option<(u64, PathBuf)> {
    let mut d = if dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        dir.to_path_buf()
    };
    loop {
        if d.is_dir() {
            break;
        }
        match d.parent() {
            Some(p) if !p.as_os_str().is_empty() => d = p.to_path_buf(),
            _ => {
                d = PathBuf::from(".");
                break;
            }
        }
    }
    statvfs_free(&d).map(|b| (b, d))
}

#[cfg(unix)]
fn statvfs_free(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st = std::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: `c` is a valid NUL-terminated path and `st` points to writable memory of the
    // right type; statvfs fills it on success.
    let rc = unsafe { libc::statvfs(c.as_ptr(), st.as_mut_ptr()) };
    if rc != 0 {
        return None;
    }
    // SAFETY: statvfs returned 0, so it initialised `st`.
    let st = unsafe { st.assume_init() };
    #[allow(clippy::unnecessary_cast)] // the field types differ between platforms
    Some(st.f_bavail as u64 * st.f_frsize as u64)
}

#[cfg(not(unix))]
fn statvfs_free(_dir: &Path) -> Option<u64> {
    None
}

/// `1.23 GB`, `456 MB`, `789 kB`, `12 B` (decimal units, as `df -H` prints them).
pub fn human_bytes(b: u64) -> String {
    let x = b as f64;
    if x >= 1e12 {
        format!("{:.2} TB", x / 1e12)
    } else if x >= 1e9 {
        format!("{:.2} GB", x / 1e9)
    } else if x >= 1e6 {
        format!("{:.1} MB", x / 1e6)
    } else if x >= 1e3 {
        format!("{:.0} kB", x / 1e3)
    } else {
        format!("{b} B")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn human_bytes_uses_decimal_units() {
        assert_eq!(human_bytes(12), "12 B");
        assert_eq!(human_bytes(2_913_166_170), "2.91 GB");
        assert_eq!(human_bytes(57_000_000), "57.0 MB");
    }

    #[test]
    fn the_free_space_of_a_missing_directory_is_its_ancestors() {
        let tmp = tempfile::tempdir().unwrap();
        let (free, at) = free_space(&tmp.path().join("a/b/c")).unwrap();
        assert_eq!(at, tmp.path());
        assert!(free > 0);
    }
}
