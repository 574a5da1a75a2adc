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

/// Runs `cmd` and sends it SIGINT as soon as its stderr shows a line containing `needle`;
/// returns its exit code and everything it wrote on stderr.
#[cfg(unix)]
#[allow(dead_code)] // not every test binary that has `mod common` uses it
pub fn sigint_on_line(cmd: &mut std::process::Command, needle: &str) -> (Option<i32>, String) {
    use std::io::BufRead;
    let mut child = cmd
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut seen = String::new();
    for line in std::io::BufReader::new(child.stderr.take().unwrap()).lines() {
        let line = line.unwrap();
        if line.contains(needle) {
            // SAFETY: a signal to our own child.
            assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
        }
        seen.push_str(&line);
        seen.push('\n');
    }
    (child.wait().unwrap().code(), seen)
}

/// `sweeps/smoke.toml` into `data` by the command line.
#[allow(dead_code)] // not every test binary that has `mod common` uses it
pub fn smoke_sweep(data: &Path) {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/smoke.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trainsweep"))
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(data)
        .arg("--quiet")
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
