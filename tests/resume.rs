//! Overnight-grade sweeps, end to end with the real binary: resume, SIGKILL at random moments,
//! SIGINT and SIGTERM, shards as separate processes, `verify`, `summary`, and the faults (a
//! changed spec, corrupt files, a read-only directory, a full disk, too little free space).
//!
//! Every comparison is against an uninterrupted run of the same spec, byte for byte: each
//! sweep writes into a directory called `d` (relative, under its own working directory), so the
//! spec stored in the footers is the same and so are the files.
//!
//! The disk faults need a small tmpfs, so root (and a system that lets it mount one). Without
//! them those tests say they skipped and why, unless `TRAINSWEEP_REQUIRE_ROOT` is set (CI sets
//! it: CI runs as root), then they fail with what is missing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use serde_json::Value;

mod common;
use common::{chunk_files, files, wait_for_chunks};

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_trainsweep"))
}

/// A working directory with a spec in it; sweeps write to `d` inside it.
struct Work {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    spec: PathBuf,
}

impl Work {
    fn new(spec: &str) -> Work {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let spec_path = root.join("spec.toml");
        std::fs::write(&spec_path, spec).unwrap();
        Work {
            _tmp: tmp,
            root,
            spec: spec_path,
        }
    }

    fn dir(&self) -> PathBuf {
        self.root.join("d")
    }

    fn cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new(bin());
        c.current_dir(&self.root)
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("SLURM_ARRAY_TASK_COUNT")
            .args(args);
        c
    }

    fn sweep_cmd(&self, extra: &[&str]) -> Command {
        let mut c = self.cmd(&["sweep", "spec.toml", "--out", "d", "--quiet", "--json"]);
        c.args(extra);
        c
    }

    /// Runs a sweep to the end; its summary JSON.
    fn sweep(&self, extra: &[&str]) -> Value {
        let out = self.sweep_cmd(extra).output().unwrap();
        assert!(out.status.success(), "sweep failed: {}", stderr(&out));
        serde_json::from_slice(&out.stdout).unwrap()
    }

    fn spawn(&self, extra: &[&str]) -> Child {
        self.sweep_cmd(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    }

    /// `verify` against the spec file (so that it also answers for a run killed before it
    /// finished its first file).
    fn verify(&self, extra: &[&str]) -> (Option<i32>, Value) {
        std::fs::create_dir_all(self.dir()).unwrap();
        let mut args = vec!["verify", "d", "--json", "--spec", "spec.toml"];
        args.extend(extra);
        let out = self.cmd(&args).output().unwrap();
        let v = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("verify printed no JSON ({e}): {}", stderr(&out)));
        (out.status.code(), v)
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_same_dataset(got: &Path, want: &Path) {
    let (g, w) = (files(got), files(want));
    assert_eq!(
        g.keys().collect::<Vec<_>>(),
        w.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (k, v) in &w {
        assert!(g[k] == *v, "{k} differs from the uninterrupted run's");
    }
}

/// About 1.4 M rows in 28 chunks of 50 000: a second or two on two cores.
const MEDIUM: &str = "sampler = \"lhs\"\nsamples = 100000\nseed = 7\n\
                      [output]\nchunk_rows = 50000\nrow_group_rows = 25000\n";

/// 84 000 rows in 21 chunks.
const SMALL: &str = "sampler = \"lhs\"\nsamples = 6000\nseed = 3\n\
                     [output]\nchunk_rows = 4000\nrow_group_rows = 2000\n";

fn reference(spec: &str) -> Work {
    let w = Work::new(spec);
    w.sweep(&[]);
    w
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill only sends a signal to our own child process.
    let rc = unsafe { libc::kill(child.id() as i32, sig) };
    assert_eq!(rc, 0);
}

#[test]
fn resume_redoes_missing_and_corrupt_chunks_and_ends_with_the_uninterrupted_dataset() {
    let want = reference(SMALL);
    let w = Work::new(SMALL);
    // --resume where nothing was written simply starts.
    let first = w.sweep(&["--resume"]);
    assert_eq!(first["files_resumed"], 0);
    assert_same_dataset(&w.dir(), &want.dir());

    // Remove one chunk, truncate one, flip a byte inside another's data, leave a stale
    // temporary file.
    let d = w.dir();
    std::fs::remove_file(d.join("material=pvc/part-00001.parquet")).unwrap();
    let t = d.join("material=copper/part-00002.parquet");
    let len = std::fs::metadata(&t).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&t)
        .unwrap()
        .set_len(len / 2)
        .unwrap();
    let g = d.join("material=titanium/part-00000.parquet");
    let mut bytes = std::fs::read(&g).unwrap();
    bytes[4000] ^= 0x5a;
    std::fs::write(&g, &bytes).unwrap();
    std::fs::write(
        d.join("material=acrylic/.part-00000.parquet.999999.tmp"),
        b"half",
    )
    .unwrap();

    let (code, v) = w.verify(&[]);
    assert_eq!(code, Some(1));
    assert_eq!(v["valid"], 18);
    assert_eq!(
        v["missing"],
        serde_json::json!(["material=pvc/part-00001.parquet"])
    );
    let corrupt: Vec<String> = v["corrupt"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| format!("{} {}", c["path"], c["reason"]))
        .collect();
    assert_eq!(corrupt.len(), 2, "{corrupt:?}");
    assert!(
        corrupt[0].contains("titanium") && corrupt[0].contains("checksum"),
        "{corrupt:?}"
    );
    assert!(
        corrupt[1].contains("copper") && corrupt[1].contains("footer"),
        "{corrupt:?}"
    );
    assert_eq!(v["unfinished_temporary_files"].as_array().unwrap().len(), 1);
    // Without --spec, verify takes the sweep from the files' footers and says the same.
    let out = w.cmd(&["verify", "d", "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let from_footers: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(from_footers["valid"], v["valid"]);
    assert_eq!(from_footers["missing"], v["missing"]);

    // Without --resume the directory is refused and left as it is.
    let before = files(&d);
    let out = w.sweep_cmd(&[]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("pass --resume"), "{}", stderr(&out));
    assert!(files(&d) == before);

    let resumed = w.sweep(&["--resume"]);
    assert_eq!(resumed["files_resumed"], 18);
    assert_eq!(resumed["rows_evaluated"], 3 * 4000);
    assert_same_dataset(&w.dir(), &want.dir());
    assert_eq!(resumed["groups"], first["groups"]);
    assert_eq!(w.verify(&[]).0, Some(0));

    // A complete dataset resumes to itself without evaluating anything.
    let again = w.sweep(&["--resume"]);
    assert_eq!(again["rows_evaluated"], 0);
    assert_eq!(again["groups"], first["groups"]);
}

#[test]
fn killed_with_sigkill_at_random_moments_and_resumed_it_ends_with_the_uninterrupted_dataset() {
    let want = reference(MEDIUM);
    let total = chunk_files(&want.dir()).len();
    let w = Work::new(MEDIUM);
    // Random kill times, printed so that a failure can be replayed.
    let mut seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    eprintln!("kill seed {seed}");
    let mut next = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 33) as f64 / (1u64 << 31) as f64
    };
    let mut partial_kills = 0;
    for round in 0..6 {
        let mut child = w.spawn(&["--resume"]);
        let delay = Duration::from_secs_f64(0.05 + 0.5 * next());
        std::thread::sleep(delay);
        let _ = child.kill(); // SIGKILL
        let status = child.wait().unwrap();
        let (code, v) = w.verify(&["--quick"]);
        let valid = v["valid"].as_u64().unwrap() as usize;
        eprintln!("round {round}: killed after {delay:?} ({status}); {valid} of {total} valid");
        assert!(
            v["corrupt"].as_array().unwrap().is_empty(),
            "a killed run left a file that looks finished but is not: {v}"
        );
        // Every file with a final name is complete, whatever the moment.
        assert_eq!(code == Some(0), valid == total);
        if valid > 0 && valid < total {
            partial_kills += 1;
        }
    }
    assert!(
        partial_kills > 0,
        "no kill landed in the middle of the sweep"
    );
    let last = w.sweep(&["--resume"]);
    assert_eq!(last["files"], total as u64);
    assert_same_dataset(&w.dir(), &want.dir());
}

#[cfg(unix)]
#[test]
fn sigint_and_sigterm_stop_cleanly_with_130_and_143_and_say_how_to_resume() {
    let want = reference(MEDIUM);
    for (sig, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143)] {
        let w = Work::new(MEDIUM);
        let mut child = w.spawn(&[]);
        wait_for_chunks(&w.dir(), 2, &mut child);
        signal(&child, sig);
        let out = child.wait_with_output().unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(code), "{err}");
        assert!(
            err.contains("resume with: trainsweep sweep spec.toml --out d --resume"),
            "{err}"
        );
        // Nothing half-written is left, not even a temporary file.
        let left = files(&w.dir());
        assert!(left.keys().all(|k| !k.contains("/.")), "{:?}", left.keys());
        let (_, v) = w.verify(&[]);
        assert!(v["corrupt"].as_array().unwrap().is_empty());
        let valid = v["valid"].as_u64().unwrap();
        assert!((2..28).contains(&valid), "{valid} chunks");
        assert!(err.contains(&format!("{valid} of 28 chunk files")), "{err}");
        w.sweep(&["--resume"]);
        assert_same_dataset(&w.dir(), &want.dir());
    }
}

#[cfg(unix)]
#[test]
fn a_second_ctrl_c_exits_at_once_and_leaves_no_file_that_looks_finished() {
    let want = reference(MEDIUM);
    let w = Work::new(MEDIUM);
    let mut child = w.spawn(&[]);
    wait_for_chunks(&w.dir(), 1, &mut child);
    signal(&child, libc::SIGINT);
    signal(&child, libc::SIGINT);
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(130), "{err}");
    // Whichever signal ended it, it says how to go on.
    assert!(
        err.contains("resume with: trainsweep sweep spec.toml --out d --resume"),
        "{err}"
    );
    let (_, v) = w.verify(&[]);
    assert!(v["corrupt"].as_array().unwrap().is_empty(), "{v}");
    w.sweep(&["--resume"]);
    assert_same_dataset(&w.dir(), &want.dir());
}

#[test]
fn three_shards_as_separate_processes_make_exactly_the_unsharded_dataset() {
    let want = reference(SMALL);
    let want_summary: Value =
        serde_json::from_slice(&std::fs::read(want.root.join("d.summary.json")).unwrap()).unwrap();

    // Into one shared directory, all three at once.
    let w = Work::new(SMALL);
    let children: Vec<Child> = (0..3)
        .map(|i| w.spawn(&["--shard", &format!("{i}/3"), "--resume"]))
        .collect();
    let mut shares = Vec::new();
    for c in children {
        let out = c.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        shares.push(v["files"].as_u64().unwrap());
    }
    assert_eq!(shares, [7, 7, 7]);
    for i in 0..3 {
        assert!(w
            .root
            .join(format!("d.shard-{i}-of-3.summary.json"))
            .exists());
    }
    // The last shard to finish wrote the whole summary; it is the unsharded one's.
    let union: Value =
        serde_json::from_slice(&std::fs::read(w.root.join("d.summary.json")).unwrap()).unwrap();
    assert_eq!(union["groups"], want_summary["groups"]);
    std::fs::remove_file(w.root.join("d.summary.json")).unwrap();
    let shard_summaries: Vec<PathBuf> = (0..3)
        .map(|i| w.root.join(format!("d.shard-{i}-of-3.summary.json")))
        .collect();
    for p in &shard_summaries {
        std::fs::remove_file(p).unwrap();
    }
    assert_same_dataset(&w.dir(), &want.dir());
    assert_eq!(w.verify(&[]).0, Some(0));

    // On three "machines" (directories) from a Slurm job array numbered 1-3, copied together.
    let merged = Work::new(SMALL);
    for task in 1..=3 {
        let m = Work::new(SMALL);
        let out = m
            .sweep_cmd(&[])
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["shard"], format!("{}/3", task - 1));
        for (rel, bytes) in files(&m.dir()) {
            let to = merged.dir().join(&rel);
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            assert!(!to.exists(), "{rel} written by two shards");
            std::fs::write(to, bytes).unwrap();
        }
    }
    assert_same_dataset(&merged.dir(), &want.dir());
    // `summary` rebuilds the per-material summary from the files alone.
    let out = merged.cmd(&["summary", "d", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let rebuilt: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(rebuilt["groups"], want_summary["groups"]);
    assert_eq!(rebuilt["source"], "files");
    assert!(merged.root.join("d.summary.json").exists());
}

#[test]
fn summary_rebuilds_the_counts_of_a_keep_feasible_sweep_from_its_footers() {
    let spec = format!("{SMALL}keep = \"feasible\"\n");
    let w = Work::new(&spec);
    let ran = w.sweep(&[]);
    let out = w.cmd(&["summary", "d", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let rebuilt: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(rebuilt["groups"], ran["groups"]);
    assert_eq!(rebuilt["rows"], 84_000);
    assert!(rebuilt["rows_written"].as_u64().unwrap() < 1000);

    // An incomplete dataset: the summary covers what is there, exits 1 and says so.
    std::fs::remove_file(w.dir().join("material=pvc/part-00000.parquet")).unwrap();
    let out = w.cmd(&["summary", "d"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("20 valid chunk files of 21"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn keep_top_holds_exactly_the_k_fastest_feasible_designs_of_every_group() {
    let all = reference(&format!(
        "{}keep = \"all\"\n",
        SMALL.replace("samples = 6000", "samples = 30000")
    ));
    let k = 4;
    let top = Work::new(&format!(
        "{}keep = \"top\"\ntop_k = {k}\n",
        SMALL.replace("samples = 6000", "samples = 30000")
    ));
    let summary = top.sweep(&[]);
    assert_eq!(summary["keep"], "top");
    assert_eq!(summary["top_k"], k);
    let best = |dir: &Path, k: usize| -> BTreeMap<(String, String), Vec<(u64, f64)>> {
        let mut by: BTreeMap<(String, String), Vec<(u64, f64)>> = BTreeMap::new();
        for (m, batch) in trainsweep::store::read_dataset(dir).unwrap() {
            use arrow_array::cast::AsArray;
            use arrow_array::types::{Float64Type, UInt64Type};
            let id = batch.column_by_name("sample_id").unwrap();
            let id = id.as_primitive::<UInt64Type>();
            let t = batch.column_by_name("t_finish_s").unwrap();
            let t = t.as_primitive::<Float64Type>();
            let f = batch.column_by_name("feasible").unwrap();
            let f = f.as_boolean();
            let p = batch.column_by_name("placement").unwrap();
            let p = arrow_cast_strings(p.as_ref());
            for (i, p) in p.iter().enumerate() {
                if f.value(i) {
                    by.entry((m.name().to_string(), p.clone()))
                        .or_default()
                        .push((id.value(i), t.value(i)));
                }
            }
        }
        for v in by.values_mut() {
            v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            v.truncate(k);
        }
        by
    };
    let want = best(&all.dir(), k);
    let got = best(&top.dir(), k);
    assert_eq!(got, want);
    assert!(
        want.values().filter(|v| v.len() == k).count() >= 3,
        "{want:?}"
    );
    // Each file keeps at most k rows per placement.
    for (_, batch) in trainsweep::store::read_dataset(&top.dir()).unwrap() {
        assert!(batch.num_rows() <= 2 * k);
    }
    assert_eq!(top.verify(&[]).0, Some(0));
}

/// The values of a string or dictionary column.
fn arrow_cast_strings(a: &dyn arrow_array::Array) -> Vec<String> {
    use arrow_array::cast::AsArray;
    use arrow_array::types::Int32Type;
    use arrow_schema::DataType;
    match a.data_type() {
        DataType::Utf8 => a
            .as_string::<i32>()
            .iter()
            .map(|s| s.unwrap().to_string())
            .collect(),
        DataType::Dictionary(_, _) => {
            let d = a.as_dictionary::<Int32Type>();
            let values = d.values().as_string::<i32>();
            d.keys()
                .iter()
                .map(|k| values.value(k.unwrap() as usize).to_string())
                .collect()
        }
        other => panic!("not a string column: {other}"),
    }
}

#[test]
fn resuming_with_a_changed_spec_is_refused_with_the_keys_that_differ() {
    let w = Work::new(SMALL);
    w.sweep(&[]);
    let before = files(&w.dir());
    std::fs::write(&w.spec, SMALL.replace("seed = 3", "seed = 4")).unwrap();
    let out = w.sweep_cmd(&["--resume"]).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("different sweep") && err.contains("seed: 3 -> 4"),
        "{err}"
    );
    assert!(files(&w.dir()) == before, "nothing was touched");
}

#[test]
fn a_sweep_made_with_a_model_file_is_resumed_from_what_verify_prints() {
    let w = Work::new(SMALL);
    // A model file: the built-in model (as a dataset records it) with another drag
    // coefficient.
    w.sweep(&[]);
    let printed = w.cmd(&["verify", "d", "--print-model"]).output().unwrap();
    assert!(printed.status.success(), "{}", stderr(&printed));
    let text = String::from_utf8(printed.stdout).unwrap();
    assert!(text.contains("drag_coefficient = 0.8"), "{text}");
    std::fs::write(
        w.root.join("m.toml"),
        text.replace("drag_coefficient = 0.8", "drag_coefficient = 0.9"),
    )
    .unwrap();
    std::fs::remove_dir_all(w.dir()).unwrap();
    let full = w.sweep(&["--model", "m.toml"]);
    let chunk = w.dir().join(&chunk_files(&w.dir())[0]);
    std::fs::remove_file(&chunk).unwrap();

    // The printed spec says the model is needed, and how to get it.
    let spec = w.cmd(&["verify", "d", "--print-spec"]).output().unwrap();
    let spec = String::from_utf8(spec.stdout).unwrap();
    assert!(
        spec.starts_with("# This dataset was made with a model file")
            && spec.contains("--print-model"),
        "{spec}"
    );
    std::fs::write(w.root.join("printed.toml"), &spec).unwrap();
    // Without the model: refused, pointing to --model rather than to deleting anything.
    let resume = |extra: &[&str]| {
        let mut c = w.cmd(&[
            "sweep",
            "printed.toml",
            "--out",
            "d",
            "--quiet",
            "--json",
            "--resume",
        ]);
        c.args(extra).output().unwrap()
    };
    let out = resume(&[]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("model drag_coefficient: 0.9 -> 0.8")
            && err.contains("pass that model with --model")
            && !err.contains("remove the directory"),
        "{err}"
    );
    // With the model verify prints, the resume finishes the dataset.
    let model = w.cmd(&["verify", "d", "--print-model"]).output().unwrap();
    std::fs::write(w.root.join("m2.toml"), model.stdout).unwrap();
    let out = resume(&["--model", "m2.toml"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(chunk.is_file());
    let again: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(again["groups"], full["groups"]);
}

/// A test that needs what `why` says is missing: a failure when `TRAINSWEEP_REQUIRE_ROOT` is
/// set (CI), else a note that it skipped.
fn cannot_run(why: &str) {
    assert!(
        std::env::var_os("TRAINSWEEP_REQUIRE_ROOT").is_none(),
        "this test must run here (TRAINSWEEP_REQUIRE_ROOT is set) but {why}"
    );
    eprintln!("skipped: {why} (TRAINSWEEP_REQUIRE_ROOT=1 makes this a failure)");
}

/// Bytes free for an unprivileged user on the file system holding `dir`.
#[cfg(unix)]
fn free_bytes(dir: &Path) -> u64 {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).unwrap();
    // SAFETY: statvfs is plain data, for which all zero bytes are a valid value.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a valid NUL-terminated path and `st` a struct of the right type to fill.
    assert_eq!(unsafe { libc::statvfs(c.as_ptr(), &mut st) }, 0);
    st.f_bavail as u64 * st.f_frsize as u64
}

#[cfg(unix)]
#[test]
fn an_output_larger_than_the_free_space_is_refused_with_both_numbers_unless_forced() {
    let w = Work::new(SMALL);
    // On a small tmpfs over the working directory (as root) the disk is small wherever the
    // test runs; otherwise the temporary directory's own disk, if a sweep can outgrow it.
    let fs = Tmpfs::mount(&w.root, "16m");
    let free = free_bytes(&w.root);
    // Twice the free space at about 104 bytes per row, over 14 rows per design point.
    let samples = (2 * free / 104 / 14).max(1000);
    if let Err(why) = &fs {
        if samples * 14 > 90_000_000_000 {
            let dir = w.root.display();
            cannot_run(&format!(
                "{why}, and the {free} bytes free on {dir} are more than a sweep can fill"
            ));
            return;
        }
    }
    let spec = SMALL.replace("samples = 6000", &format!("samples = {samples}"));
    std::fs::write(&w.spec, spec).unwrap();
    let out = w.sweep_cmd(&["--yes"]).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("is expected to write") && err.contains(" free on "),
        "{err}"
    );
    assert!(err.contains("--force"), "{err}");
    assert!(!w.dir().exists(), "nothing was written");
}

/// A small tmpfs, mounted while the guard lives (needs root; else why it could not be).
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, size: &str) -> Result<Tmpfs, String> {
        // SAFETY: geteuid has no preconditions and cannot fail.
        let uid = unsafe { libc::geteuid() };
        if uid != 0 {
            return Err(format!(
                "it runs as uid {uid}, not root, so it cannot mount a tmpfs"
            ));
        }
        std::fs::create_dir_all(at).unwrap();
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(at)
            .output()
            .map_err(|e| format!("`mount` could not be run ({e})"))?;
        if !out.status.success() {
            return Err(format!(
                "`mount -t tmpfs` failed as root ({}: {})",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        Ok(Tmpfs(at.to_path_buf()))
    }

    fn remount(&self, opt: &str) {
        let s = Command::new("mount")
            .args(["-o", &format!("remount,{opt}")])
            .arg(&self.0)
            .status()
            .unwrap();
        assert!(s.success());
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// Makes a dataset directory read-only (or writable again) by its permission bits.
#[cfg(unix)]
fn set_writable(dir: &Path, writable: bool) {
    use std::os::unix::fs::PermissionsExt;
    let mode = if writable { 0o755 } else { 0o555 };
    for d in std::iter::once(dir.to_path_buf()).chain(
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_dir()),
    ) {
        std::fs::set_permissions(&d, std::fs::Permissions::from_mode(mode)).unwrap();
    }
}

#[cfg(unix)]
#[test]
fn a_read_only_directory_is_a_clear_error_and_loses_no_finished_chunk() {
    let want = reference(SMALL);
    let w = Work::new(SMALL);
    // As root, permission bits do not stop writes: a tmpfs remounted read-only does. As
    // another user, the permission bits do.
    // SAFETY: geteuid has no preconditions and cannot fail.
    let root = unsafe { libc::geteuid() } == 0;
    let fs = if root {
        match Tmpfs::mount(&w.dir(), "64m") {
            Ok(fs) => Some(fs),
            Err(why) => {
                cannot_run(&why);
                return;
            }
        }
    } else {
        None
    };
    w.sweep(&[]);
    for part in ["pvc/part-00001", "copper/part-00000"] {
        std::fs::remove_file(w.dir().join(format!("material={part}.parquet"))).unwrap();
    }
    let before = files(&w.dir());
    match &fs {
        Some(fs) => fs.remount("ro"),
        None => set_writable(&w.dir(), false),
    }
    let out = w.sweep_cmd(&["--resume"]).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let lower = err.to_lowercase();
    assert!(
        lower.contains("read-only file system") || lower.contains("permission denied"),
        "{err}"
    );
    assert!(err.contains("d/material="), "names the path: {err}");
    assert!(err.contains("--resume"), "says how to go on: {err}");
    assert!(files(&w.dir()) == before, "no finished chunk lost");
    match &fs {
        Some(fs) => fs.remount("rw"),
        None => set_writable(&w.dir(), true),
    }
    w.sweep(&["--resume"]);
    assert_same_dataset(&w.dir(), &want.dir());
}

#[cfg(unix)]
#[test]
fn a_full_disk_stops_the_sweep_cleanly_and_resume_finishes_it_once_there_is_room() {
    let want = reference(SMALL);
    let total: u64 = files(&want.dir()).values().map(|b| b.len() as u64).sum();
    let w = Work::new(SMALL);
    let fs = match Tmpfs::mount(&w.dir(), &format!("{}", total / 3)) {
        Ok(fs) => fs,
        Err(why) => {
            cannot_run(&why);
            return;
        }
    };
    // The budget check sees the small disk first.
    let out = w.sweep_cmd(&[]).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("is expected to write"), "{err}");
    // Forced, it starts, fills the disk and stops with the cause.
    let out = w.sweep_cmd(&["--force"]).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.to_lowercase().contains("no space left on device"),
        "{err}"
    );
    assert!(err.contains("--resume"), "{err}");
    let (_, v) = w.verify(&[]);
    assert!(v["corrupt"].as_array().unwrap().is_empty(), "{v}");
    assert!(v["valid"].as_u64().unwrap() > 0);
    assert!(
        files(&w.dir()).keys().all(|k| !k.contains("/.")),
        "no temporary file left"
    );
    fs.remount(&format!("size={}", 4 * total));
    w.sweep(&["--resume"]);
    assert_same_dataset(&w.dir(), &want.dir());
}

#[test]
fn two_runs_of_the_same_chunks_at_once_share_them_and_never_evaluate_one_twice() {
    let want = reference(MEDIUM);
    let total_rows = 28 * 50_000;
    let w = Work::new(MEDIUM);
    let a = w.spawn(&["--resume", "--threads", "1"]);
    let b = w.spawn(&["--resume", "--threads", "1"]);
    let mut evaluated = 0;
    let mut written = 0;
    for c in [a, b] {
        let out = c.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        eprintln!(
            "a run evaluated {} rows, kept {} files from before, left {} to the other",
            v["rows_evaluated"], v["files_resumed"], v["files_by_other_runs"]
        );
        // Each run ends with the whole dataset on disk: what it wrote, what was there when it
        // started and what the other run wrote meanwhile.
        assert_eq!(v["files"], 28, "{v}");
        assert_eq!(v["rows"], total_rows, "{v}");
        let files = |k: &str| v[k].as_u64().unwrap();
        let own = 28 - files("files_resumed") - files("files_by_other_runs");
        assert_eq!(
            files("rows_evaluated"),
            own * 50_000,
            "a run evaluates exactly its chunks: {v}"
        );
        evaluated += files("rows_evaluated");
        written += own;
    }
    // Not one chunk was evaluated by both.
    assert_eq!(evaluated, total_rows);
    assert_eq!(written, 28);
    assert_same_dataset(&w.dir(), &want.dir());
    assert_eq!(w.verify(&[]).0, Some(0));
}

/// The claim file of `material=pvc/part-00000.parquet` in `dir`.
fn first_claim(dir: &Path) -> PathBuf {
    dir.join("material=pvc/.part-00000.parquet.claim")
}

#[test]
fn a_claim_left_by_a_dead_run_is_taken_over() {
    let want = reference(SMALL);
    let w = Work::new(SMALL);
    // A process that has exited: its pid names the claim, and nothing holds its lock.
    let mut gone = Command::new("true").spawn().unwrap();
    let pid = gone.id();
    gone.wait().unwrap();
    std::fs::create_dir_all(w.dir().join("material=pvc")).unwrap();
    let host = String::from_utf8(Command::new("hostname").output().unwrap().stdout).unwrap();
    let holder = format!("{pid}@{}", host.trim());
    std::fs::write(first_claim(&w.dir()), format!("{holder}\n")).unwrap();
    // Without --quiet, the notes go to stderr (as log lines: it is not a terminal).
    let out = w
        .cmd(&["sweep", "spec.toml", "--out", "d", "--json", "--resume"])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains(&format!("was claimed by {holder}, which is gone")),
        "{err}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["rows_evaluated"], 21 * 4000);
    // The claim is gone with the run: the directory is the uninterrupted run's.
    assert_same_dataset(&w.dir(), &want.dir());
    assert_eq!(w.verify(&[]).0, Some(0));
}

#[cfg(unix)]
#[test]
fn a_chunk_another_live_run_holds_is_skipped_and_waited_for_at_the_end() {
    use std::os::unix::io::AsRawFd;
    let want = reference(SMALL);
    let w = Work::new(SMALL);
    std::fs::create_dir_all(w.dir().join("material=pvc")).unwrap();
    // This test process holds chunk 0's claim, as another run would.
    let held = std::fs::File::create(first_claim(&w.dir())).unwrap();
    // SAFETY: flock only reads the descriptor number of a file we own.
    let rc = unsafe { libc::flock(held.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    assert_eq!(rc, 0);
    std::fs::write(first_claim(&w.dir()), "4711@elsewhere\n").unwrap();
    let mut child = w
        .cmd(&["sweep", "spec.toml", "--out", "d", "--json", "--resume"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Every other chunk is written; the held one is not, and the run waits for it.
    wait_for_chunks(&w.dir(), 20, &mut child);
    std::thread::sleep(Duration::from_millis(300));
    assert!(child.try_wait().unwrap().is_none(), "the run waits");
    assert_eq!(chunk_files(&w.dir()).len(), 20);
    assert!(!w.dir().join("material=pvc/part-00000.parquet").exists());
    // Its holder goes away without writing it: the run takes it over and finishes.
    drop(held);
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("material=pvc/part-00000.parquet, which 4711@elsewhere is writing"),
        "{err}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["rows_evaluated"], 21 * 4000);
    assert_same_dataset(&w.dir(), &want.dir());
}

#[test]
fn a_changed_footer_is_corrupt_and_a_renamed_spec_is_a_different_sweep() {
    let want = reference(SMALL);
    let w = Work::new(SMALL);
    w.sweep(&[]);
    // Change the spec text inside one file's footer, keeping its length.
    let f = w.dir().join("material=copper/part-00001.parquet");
    let mut bytes = std::fs::read(&f).unwrap();
    let at = bytes
        .windows(14)
        .position(|x| x == b"samples = 6000")
        .unwrap();
    bytes[at + 13] = b'1';
    std::fs::write(&f, &bytes).unwrap();
    let (code, v) = w.verify(&[]);
    assert_eq!(code, Some(1));
    let reason = v["corrupt"][0]["reason"].as_str().unwrap();
    assert!(
        reason.contains("metadata do not match their checksum"),
        "{v}"
    );
    w.sweep(&["--resume"]);
    assert_same_dataset(&w.dir(), &want.dir());

    // Another name would write other footers into the same dataset: refused.
    std::fs::write(&w.spec, format!("name = \"renamed\"\n{SMALL}")).unwrap();
    let out = w.sweep_cmd(&["--resume"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("name: \"spec\" -> \"renamed\""),
        "{}",
        stderr(&out)
    );
}

#[test]
fn keep_top_with_infeasible_k_holds_every_candidate_refinement_reads_and_resumes_verifies_and_summarises(
) {
    // pvc and copper have no feasible sample here: their candidates are all near misses.
    let spec = SMALL.replace("samples = 6000", "samples = 20000");
    let all = reference(&format!("{spec}keep = \"all\"\n"));
    let k = 6;
    let top = Work::new(&format!(
        "{spec}keep = \"top\"\ntop_k = {k}\ninfeasible_k = {k}\n"
    ));
    let summary = top.sweep(&[]);
    assert_eq!(summary["keep"], "top");
    assert_eq!(summary["top_k"], k);
    assert_eq!(summary["infeasible_k"], k);
    let p = trainsweep::Params::default();
    let read = |dir: &Path| {
        let files = trainsweep::store::dataset_files(dir).unwrap();
        trainsweep::refine::read_candidates(&p, dir, &files, k, &trainsweep::Quiet).unwrap()
    };
    let want = read(&all.dir());
    let got = read(&top.dir());
    assert_eq!(got.groups.len(), want.groups.len());
    let mut without_feasible = 0;
    for (g, w) in got.groups.iter().zip(&want.groups) {
        assert_eq!(g.candidates, w.candidates, "{} {}", w.material, w.placement);
        assert_eq!(g.best_sample, w.best_sample);
        assert_eq!(g.closest_miss, w.closest_miss);
        assert_eq!(g.candidates.len(), k);
        without_feasible += usize::from(w.feasible_rows == 0);
    }
    assert!(
        without_feasible >= 2,
        "{without_feasible} groups without a feasible sample"
    );
    // Each file keeps at most k fastest and k least infeasible rows per placement.
    for (_, batch) in trainsweep::store::read_dataset(&top.dir()).unwrap() {
        assert!(batch.num_rows() <= 2 * 2 * k);
    }
    assert_eq!(top.verify(&[]).0, Some(0));

    // Resume: a lost and a corrupt chunk are rewritten byte for byte.
    let before = top.root.join("before");
    copy_dir(&top.dir(), &before);
    std::fs::remove_file(top.dir().join("material=pvc/part-00001.parquet")).unwrap();
    let copper = top.dir().join("material=copper/part-00000.parquet");
    let mut bytes = std::fs::read(&copper).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&copper, bytes).unwrap();
    assert_eq!(top.verify(&[]).0, Some(1));
    top.sweep(&["--resume"]);
    assert_same_dataset(&top.dir(), &before);

    // The summary rebuilt from the footers says what the run said.
    let out = top.cmd(&["summary", "d", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let rebuilt: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(rebuilt["infeasible_k"], k);
    assert_eq!(rebuilt["groups"], summary["groups"]);
}

fn copy_dir(from: &Path, to: &Path) {
    for (rel, bytes) in files(from) {
        let dst = to.join(rel);
        std::fs::create_dir_all(dst.parent().unwrap()).unwrap();
        std::fs::write(dst, bytes).unwrap();
    }
}
