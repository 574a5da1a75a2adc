//! Claims: which run writes a chunk when several runs share a dataset directory.
//!
//! Before it evaluates a chunk, a run claims it: it opens (creating it if need be) the chunk's
//! claim file beside the chunk file, `material=pvc/.part-00003.parquet.claim`, takes an
//! exclusive advisory lock on it without waiting (`flock`), and writes `pid@host` into it. A
//! chunk whose claim another process holds locked is skipped; the [`super::schedule`] comes
//! back to it when it has nothing else to do.
//!
//! - **A dead holder.** The operating system drops a lock with the process that held it, so a
//!   claim left by a killed run is free: the next run to try it takes it over, and its
//!   `pid@host` names who left it. A claim is never taken over because of its age, and no pid
//!   is guessed at: a run that is alive, on any host that shares the directory, keeps its
//!   claim.
//! - **Release.** A claim is released once its chunk file has its final name (or the chunk is
//!   abandoned): the claim file is removed while still locked, then closed. Whoever locks a
//!   claim file then checks that the path still names the file it locked (its holder may have
//!   removed it in between) and otherwise starts again on the new file.
//! - **Shards and versions.** Each chunk has its own claim, so shards of one sweep that share a
//!   directory never contend. Claim files are hidden, as the temporary files are: dataset
//!   readers skip them, and the dataset's listing counts a left-over one among the stale files
//!   (removed by the next run that owns the chunk, when no one holds it).

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The claim file of the chunk file `chunk`: `dir/.part-00003.parquet.claim`.
pub(crate) fn claim_path(chunk: &Path) -> PathBuf {
    let name = chunk
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    chunk.with_file_name(format!(".{name}.claim"))
}

/// This process as a claim names it: `pid@host`.
pub(crate) fn holder() -> String {
    format!("{}@{}", std::process::id(), hostname())
}

#[cfg(unix)]
fn hostname() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname writes at most `buf.len()` bytes into the buffer we own.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    if rc != 0 {
        return "unknown-host".into();
    }
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    String::from_utf8_lossy(&buf[..end]).into_owned()
}

#[cfg(not(unix))]
fn hostname() -> String {
    std::env::var("COMPUTERNAME").unwrap_or_else(|_| "unknown-host".into())
}

/// A chunk this run holds: released (its file removed) when dropped.
#[derive(Debug)]
pub(crate) struct Claim {
    path: PathBuf,
    _file: File,
}

impl Drop for Claim {
    fn drop(&mut self) {
        // Removed while the lock is still held; the file closes (and unlocks) after.
        let _ = std::fs::remove_file(&self.path);
    }
}

/// What trying to claim a chunk gave.
#[derive(Debug)]
pub(crate) enum Attempt {
    /// The chunk is this run's now; `left_by` names the gone process whose claim was taken
    /// over, if there was one.
    Claimed {
        claim: Claim,
        left_by: Option<String>,
    },
    /// A live process holds it: its `pid@host`, or "another run" before it has written it.
    Held { by: String },
}

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::File {
        path: path.to_path_buf(),
        message: format!(
            "cannot claim the chunk ({e}); the directory must be writable and its file system \
             must support advisory locks (flock)"
        ),
    }
}

/// Tries to claim the chunk whose claim file is `path` (its directory must exist), without
/// waiting.
pub(crate) fn try_claim(path: &Path) -> Result<Attempt> {
    loop {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| io(path, e))?;
        if !lock(&file).map_err(|e| io(path, e))? {
            let by = read_holder(&file);
            return Ok(Attempt::Held {
                by: by.unwrap_or_else(|| "another run".into()),
            });
        }
        if !still_named(&file, path) {
            // Its holder removed it after we opened it: try the new one.
            continue;
        }
        let previous = read_holder(&file);
        if let Err(e) = write_holder(&file) {
            // Locked and ours, but it cannot say so (a full disk): leave no claim file.
            let _ = std::fs::remove_file(path);
            return Err(io(path, e));
        }
        let me = holder();
        return Ok(Attempt::Claimed {
            claim: Claim {
                path: path.to_path_buf(),
                _file: file,
            },
            left_by: previous.filter(|p| *p != me),
        });
    }
}

/// The `pid@host` a claim file names, if it names one.
fn read_holder(mut file: &File) -> Option<String> {
    let mut text = String::new();
    file.read_to_string(&mut text).ok()?;
    let text = text.trim();
    (!text.is_empty()).then(|| text.to_string())
}

#[cfg(unix)]
fn write_holder(file: &File) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    file.set_len(0)?;
    file.write_all_at(format!("{}\n", holder()).as_bytes(), 0)
}

#[cfg(not(unix))]
fn write_holder(mut file: &File) -> std::io::Result<()> {
    use std::io::{Seek, Write};
    file.set_len(0)?;
    file.seek(std::io::SeekFrom::Start(0))?;
    writeln!(file, "{}", holder())
}

/// An exclusive advisory lock on `file`, without waiting: false when another process holds one.
#[cfg(unix)]
fn lock(file: &File) -> std::io::Result<bool> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock only reads the descriptor number of a file we own.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    if e.kind() == std::io::ErrorKind::WouldBlock {
        Ok(false)
    } else {
        Err(e)
    }
}

#[cfg(not(unix))]
fn lock(_file: &File) -> std::io::Result<bool> {
    Ok(true)
}

/// Whether `path` still names the file `file` has open.
#[cfg(unix)]
fn still_named(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn still_named(_file: &File, path: &Path) -> bool {
    path.exists()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_claim_is_held_until_dropped_and_a_dead_holders_claim_is_taken_over() {
        let tmp = tempfile::tempdir().unwrap();
        let path = claim_path(&tmp.path().join("part-00003.parquet"));
        assert_eq!(path, tmp.path().join(".part-00003.parquet.claim"));
        let Attempt::Claimed { claim, left_by } = try_claim(&path).unwrap() else {
            panic!("a new claim is free");
        };
        assert_eq!(left_by, None);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), holder() + "\n");
        // flock locks belong to the open file, so a second open in this process contends.
        match try_claim(&path).unwrap() {
            Attempt::Held { by } => assert_eq!(by, holder()),
            other => panic!("{other:?}"),
        }
        drop(claim);
        assert!(!path.exists(), "a released claim leaves no file");
        // A claim file whose writer is gone (no lock on it) is taken over.
        std::fs::write(&path, "4194303@elsewhere\n").unwrap();
        let Attempt::Claimed { claim, left_by } = try_claim(&path).unwrap() else {
            panic!("an unlocked claim is free");
        };
        assert_eq!(left_by.as_deref(), Some("4194303@elsewhere"));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), holder() + "\n");
        drop(claim);
        assert!(!path.exists());
    }
}
