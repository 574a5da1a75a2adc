//! The binary's exit codes and its manners: one table in `--help`, a closed stdout ends it
//! quietly, bad input exits 2 with one `error:` line.

use std::io::Read;
use std::process::{Command, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trainsweep"))
}

#[test]
fn help_lists_every_exit_code() {
    let out = bin().arg("--help").output().unwrap();
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    for code in ["0 ", "1 ", "2 ", "70 ", "130, 143"] {
        assert!(
            help.lines().any(|l| l.trim_start().starts_with(code)),
            "exit code {code} in:\n{help}"
        );
    }
    assert!(help.contains("internal error, a bug"), "{help}");
}

/// Runs `args` with a stdout that the reader closes after `keep` bytes.
fn with_closed_stdout(args: &[&str], keep: usize) -> (Option<i32>, String) {
    let mut child = bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut buf = vec![0u8; keep];
    if keep > 0 {
        let _ = stdout.read_exact(&mut buf);
    }
    drop(stdout);
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (child.wait().unwrap().code(), err)
}

#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().to_str().unwrap();
    for keep in [0, 10] {
        let (code, err) = with_closed_stdout(
            &["simulate", "--preset", "table4", "--json", "--out", out],
            keep,
        );
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{err}"
        );
        // The files are written before anything is printed; the verdict stays the exit code.
        assert_eq!(code, Some(1), "{err}");
        assert!(tmp.path().join("result.json").is_file());
    }
    let (code, err) = with_closed_stdout(&["--help"], 0);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(code, Some(0));
}

#[test]
fn bad_input_exits_2_with_one_error_line_on_every_command() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nothing-here");
    let m = missing.to_str().unwrap();
    let cases: [&[&str]; 6] = [
        &["simulate", "--preset", "table4", "--dt", "1e-9"],
        &["sweep", m],
        &["verify", m],
        &["refine", m],
        &["robust", m],
        &["parts", "--catalogue", m],
    ];
    for args in cases {
        let out = bin().args(args).current_dir(tmp.path()).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn shared_flags_take_the_same_range_on_every_command() {
    for cmd in ["sweep sweeps/smoke.toml", "refine x", "robust x", "run"] {
        let mut args: Vec<&str> = cmd.split(' ').collect();
        args.extend(["--threads", "0"]);
        let out = bin()
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd}: {err}");
        assert!(
            err.contains("--threads") && err.contains("1..=1024"),
            "{cmd}: {err}"
        );
    }
}

#[test]
fn a_forced_kernel_path_that_is_unknown_exits_2_naming_the_variable_and_the_choices() {
    let out = bin()
        .args(["simulate", "--json"])
        .env("TRAINSWEEP_KERNEL", "avx9")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.starts_with("error: TRAINSWEEP_KERNEL = avx9: not a kernel path; use one of: portable, sse2, avx2, avx512 (this CPU has portable"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    let help = String::from_utf8(bin().arg("--help").output().unwrap().stdout).unwrap();
    assert!(help.contains("TRAINSWEEP_KERNEL"), "{help}");
}

#[test]
fn every_kernel_path_this_cpu_has_can_be_forced_and_gives_the_same_json() {
    let dir = tempfile::tempdir().unwrap();
    let run = |path: Option<&str>| {
        let mut cmd = bin();
        cmd.args(["simulate", "--preset", "table4", "--json"])
            .current_dir(dir.path());
        match path {
            Some(p) => cmd.env("TRAINSWEEP_KERNEL", p),
            None => cmd.env_remove("TRAINSWEEP_KERNEL"),
        };
        let out = cmd.output().unwrap();
        assert!(
            out.status.code().is_some_and(|c| c <= 1),
            "{path:?}: {out:?}"
        );
        out.stdout
    };
    let widest = run(None);
    assert!(!widest.is_empty());
    for path in trainsweep::KernelPath::available() {
        assert_eq!(run(Some(path.name())), widest, "{path}");
    }
}
