//! Helpers shared by the integration tests (each test crate uses some of them).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

/// Every file under `dir` (none if it does not exist): relative path and full path.
fn walk(dir: &Path) -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.push((rel, p));
            }
        }
    }
    out
}

/// Every file under `dir` (none if it does not exist), by path relative to it, with its bytes.
/// Hidden files are included, so that a leftover temporary file shows.
pub fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    walk(dir)
        .into_iter()
        .map(|(rel, p)| (rel, std::fs::read(p).unwrap()))
        .collect()
}

/// The finished chunk files under a dataset directory, by relative path.
pub fn chunk_files(dir: &Path) -> Vec<String> {
    walk(dir)
        .into_iter()
        .map(|(rel, _)| rel)
        .filter(|k| k.ends_with(".parquet") && !k.contains("/."))
        .collect()
}

/// Waits until `child`'s sweep has finished `n` chunk files in `dir`.
pub fn wait_for_chunks(dir: &Path, n: usize, child: &mut Child) {
    let t = Instant::now();
    while chunk_files(dir).len() < n {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before {n} chunks were written"
        );
        assert!(t.elapsed() < Duration::from_secs(60), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
}
