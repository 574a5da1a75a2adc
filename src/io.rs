//! Files written whole or not at all.
//!
//! Every file trainsweep writes goes to a hidden temporary name in the same directory first
//! and is then renamed onto its final name ([`write_atomic`]), so a reader (or a run stopped
//! midway) never sees half a file, and a file that exists is finished.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A hidden temporary name next to `path` that keeps its extension (image encoders choose the
/// format from it): `dir/trajectory.png` becomes `dir/.trajectory.tmp-<pid>.png`.
///
/// ```
/// use std::path::Path;
/// let t = trainsweep::io::temp_path(Path::new("out/trajectory.png"));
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
/// trainsweep::io::write_atomic(&path, b"hi\n").unwrap();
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

/// Writes `value` as pretty JSON with a final newline, atomically.
pub fn write_json<T: serde::Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::Internal(format!("cannot encode {} as JSON: {e}", path.display())))?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// Creates an output directory and its parents, or says which and how to fix it.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        Error::Input(format!(
            "cannot create the output directory {}: {e}; pass a writable --out DIR",
            dir.display()
        ))
    })
}
