//! Reports of evaluated designs: the handout's results table, the constraint report, the
//! machine-readable JSON object, and the x(t)/v(t) figure.
//!
//! Every stage that shows a design to a person or a program goes through here, so
//! `trainsweep simulate`, the sweep's spot checks, refinement and the final report all print
//! the same table and the same JSON keys.
//!
//! - [`table`]: the handout's item 5 table ([`table::results_table`]), the race results
//!   ([`table::race_table`]), the constraint report with margins and pass/FAIL
//!   ([`table::constraint_table`], [`table::violation_notes`]), all of it together
//!   ([`table::full_report`]) and number formatting.
//! - [`json`]: one flat JSON object per evaluation ([`json::evaluation_json`]); units are in
//!   the key names (`t_finish_s`, `p0_gauge_max_pa`).
//! - [`plot`]: x(t) and v(t) on one figure with twin y axes, PNG and SVG
//!   ([`plot::plot_trajectory`]); every PNG is its SVG rasterised by [`plot::svg_to_png`].
//!
//! Files are written atomically ([`write_atomic`]): to a hidden temporary name in the same
//! directory, then renamed, so a reader never sees half a file.

pub mod design_map;
pub mod json;
pub mod plot;
pub mod robust_section;
pub mod run;
pub mod table;
pub mod tradeoff_plot;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

pub use json::evaluation_json;
pub use plot::{plot_trajectory, svg_to_png};
pub use table::{
    constraint_table, fmt_sig, full_report, race_table, results_table, violation_notes, Table,
};
pub use tradeoff_plot::plot_tradeoff;

/// A hidden temporary name next to `path` that keeps its extension (image encoders choose the
/// format from it): `dir/trajectory.png` becomes `dir/.trajectory.tmp-<pid>.png`.
///
/// ```
/// use std::path::Path;
/// let t = trainsweep::report::temp_path(Path::new("out/trajectory.png"));
/// let name = t.file_name().unwrap().to_str().unwrap();
/// assert!(name.starts_with(".trajectory.tmp-") && name.ends_with(".png"), "{name}");
/// assert_eq!(t.parent(), Some(Path::new("out")));
/// ```
pub fn temp_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(|| "file".into(), |s| s.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    path.with_file_name(format!(".{stem}.tmp-{}{ext}", std::process::id()))
}

/// Moves a finished temporary file onto its final name (removing the temporary on failure).
pub fn commit_temp(tmp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        Error::io(path, e)
    })
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, then a rename.
///
/// ```
/// let dir = std::env::temp_dir().join(format!("trainsweep-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("hello.txt");
/// trainsweep::report::write_atomic(&path, b"hi\n").unwrap();
/// assert_eq!(std::fs::read_to_string(&path).unwrap(), "hi\n");
/// std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_path(path);
    if let Err(e) = std::fs::write(&tmp, bytes) {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    commit_temp(&tmp, path)
}
