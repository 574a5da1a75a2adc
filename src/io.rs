//! Files written whole or not at all.
//!
//! Every file trainsweep writes goes to a hidden temporary name in the same directory first
//! and is then renamed onto its final name ([`write_atomic`]), so a reader (or a run stopped
//! midway) never sees half a file, and a file that exists is finished.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// How [`temp_path`] names a temporary file. Both forms are hidden and carry this process's id,
/// so two processes writing the same file never share a temporary one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TempName {
    /// `dir/trajectory.png` becomes `dir/.trajectory.tmp-<pid>.png`: the extension kept
    /// (image encoders choose the format from it). What [`write_atomic`] uses.
    KeepExtension,
    /// `dir/part-00003.parquet` becomes `dir/.part-00003.parquet.<pid>.tmp`: the whole name,
    /// then the id and `.tmp`. A dataset's chunk files are written under this name, which the
    /// dataset's listing (`store::list`) recognises as an unfinished chunk and which readers
    /// globbing `*.parquet` skip even where they do not skip hidden files.
    TmpSuffix,
}

/// A hidden temporary name next to `path`, in the form `name` says.
pub fn temp_path(path: &Path, name: TempName) -> PathBuf {
    let pid = std::process::id();
    match name {
        TempName::KeepExtension => {
            let stem = path
                .file_stem()
                .map_or_else(|| "file".into(), |s| s.to_string_lossy().into_owned());
            let ext = path
                .extension()
                .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
            path.with_file_name(format!(".{stem}.tmp-{pid}{ext}"))
        }
        TempName::TmpSuffix => {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            path.with_file_name(format!(".{name}.{pid}.tmp"))
        }
    }
}

/// Moves a finished temporary file onto its final name (removing the temporary on failure).
pub fn commit_temp(tmp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        Error::io(path, e)
    })
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_path(path, TempName::KeepExtension);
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

#[cfg(test)]
mod tests {
    #[allow(unused_imports)]
    use super::*;

    /// `temp_path` by example.
    #[test]
    fn example_temp_path() {
        use crate::io::{temp_path, TempName};
        use std::path::Path;
        let t = temp_path(Path::new("out/trajectory.png"), TempName::KeepExtension);
        let name = t.file_name().unwrap().to_str().unwrap();
        assert!(
            name.starts_with(".trajectory.tmp-") && name.ends_with(".png"),
            "{name}"
        );
        assert_eq!(t.parent(), Some(Path::new("out")));
        let t = temp_path(Path::new("d/part-00003.parquet"), TempName::TmpSuffix);
        let pid = std::process::id();
        assert_eq!(t, Path::new(&format!("d/.part-00003.parquet.{pid}.tmp")));
    }

    /// `write_atomic` by example.
    #[test]
    fn example_write_atomic() {
        let dir = std::env::temp_dir().join(format!("trainsweep-doc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("hello.txt");
        crate::io::write_atomic(&path, b"hi\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "hi\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
