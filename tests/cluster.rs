//! The cluster recipe in sweeps/cluster: the Slurm job-array script run as three array tasks
//! (its environment set as Slurm sets it), and the GNU parallel script when GNU parallel is
//! installed. Both must give exactly the dataset of one unsharded run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::files;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

const SPEC: &str = "sampler = \"lhs\"\nsamples = 3000\nseed = 11\n\
                    [output]\nchunk_rows = 2500\n";

/// The unsharded dataset, written to `<tmp>/ref/d` with `--out d`.
fn reference(tmp: &Path) -> BTreeMap<String, Vec<u8>> {
    let dir = tmp.join("ref");
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_trainsweep"))
        .current_dir(&dir)
        .args(["sweep", "../spec.toml", "--out", "d", "--quiet"])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    files(&dir.join("d"))
}

/// Runs sweep-array.sbatch in `work` as task `task` of an array declared `--array=1-3`, with
/// the environment Slurm gives it.
fn array_task(work: &Path, task: u32) -> std::process::Output {
    Command::new("bash")
        .arg(root().join("sweeps/cluster/sweep-array.sbatch"))
        .current_dir(work)
        .env("SPEC", "../spec.toml")
        .env("OUT", "d")
        .env("TRAINSWEEP", env!("CARGO_BIN_EXE_trainsweep"))
        .env("SLURM_ARRAY_TASK_ID", task.to_string())
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_MAX", "3")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .env("SLURM_CPUS_PER_TASK", "1")
        .output()
        .unwrap()
}

#[test]
fn the_slurm_array_script_run_as_three_tasks_makes_the_unsharded_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("spec.toml"), SPEC).unwrap();
    let want = reference(tmp.path());
    let work = tmp.path().join("array");
    std::fs::create_dir_all(&work).unwrap();
    // An array declared as --array=1-3: Slurm numbers the tasks 1, 2, 3.
    for task in 1..=3 {
        let out = array_task(&work, task);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "task {task}: {err}");
        assert!(err.contains(&format!("shard {}/3", task - 1)), "{err}");
    }
    let got = files(&work.join("d"));
    assert!(got == want, "the union differs from the unsharded run");
    // The last task wrote the whole sweep's summary, beside each shard's own.
    for name in [
        "d.summary.json",
        "d.shard-0-of-3.summary.json",
        "d.shard-2-of-3.summary.json",
    ] {
        assert!(work.join(name).exists(), "{name}");
    }
    // Submitting the array again (a requeue) finds every chunk done.
    let out = array_task(&work, 2);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("already valid on disk, 0 to write"));
}

#[test]
fn the_gnu_parallel_script_makes_the_unsharded_dataset() {
    let has_parallel = Command::new("parallel")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_parallel {
        assert!(
            std::env::var_os("TRAINSWEEP_REQUIRE_PARALLEL").is_none(),
            "GNU parallel is required here (TRAINSWEEP_REQUIRE_PARALLEL) but not installed"
        );
        eprintln!("skipped: GNU parallel is not installed (scripts/setup installs it)");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("spec.toml"), SPEC).unwrap();
    let want = reference(tmp.path());
    let work = tmp.path().join("par");
    std::fs::create_dir_all(&work).unwrap();
    let out = Command::new("bash")
        .arg(root().join("sweeps/cluster/parallel.sh"))
        .current_dir(&work)
        .env("SPEC", "../spec.toml")
        .env("OUT", "d")
        .env("N", "3")
        .env("JOBS", "3")
        .env("TRAINSWEEP", env!("CARGO_BIN_EXE_trainsweep"))
        .env("HOME", tmp.path()) // parallel's citation notice and config stay in the tempdir
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("complete: every chunk is present and valid"),
        "{stdout}"
    );
    assert!(
        files(&work.join("d")) == want,
        "the union differs from the unsharded run"
    );
}

#[test]
fn resubmitting_one_task_with_a_pinned_shard_count_redoes_only_its_shard() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("spec.toml"), SPEC).unwrap();
    let want = reference(tmp.path());
    let work = tmp.path().join("array");
    std::fs::create_dir_all(&work).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_trainsweep"))
        .current_dir(&work)
        .args(["sweep", "../spec.toml", "--out", "d", "--quiet"])
        .output()
        .unwrap();
    assert!(out.status.success());
    // Shard 1 of 3 (chunks 1, 4, 7, ...) "failed": its files are gone. With 3 chunks per
    // material, chunk m x 3 + k is in shard k % 3.
    for (rel, _) in want.iter().filter(|(rel, _)| {
        let part: u64 = rel[rel.len() - 13..rel.len() - 8].parse().unwrap();
        part % 3 == 1
    }) {
        std::fs::remove_file(work.join("d").join(rel)).unwrap();
    }
    // `sbatch --array=1` alone: Slurm says COUNT = 1, SHARDS pins the real count.
    let out = Command::new("bash")
        .arg(root().join("sweeps/cluster/sweep-array.sbatch"))
        .current_dir(&work)
        .env("SPEC", "../spec.toml")
        .env("OUT", "d")
        .env("SHARDS", "3")
        .env("TRAINSWEEP", env!("CARGO_BIN_EXE_trainsweep"))
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("shard 1/3"), "{err}");
    assert!(
        err.contains("shard 1/3 takes 7 of them; 7 to write"),
        "{err}"
    );
    assert!(files(&work.join("d")) == want);
}
