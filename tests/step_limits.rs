//! No step makes anything run away: absurd steps are refused up front on every path that
//! takes one (exit 2, one message naming the field, the value, the allowed range and the fix,
//! nothing written); the kernel itself stops at its hard cap of steps whatever it is given; a
//! recorded trajectory is decimated to a fixed number of points; and the first SIGTERM stops a
//! sweep at a fine step promptly.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use assert_cmd::cargo::CommandCargoExt as _;
use trainsweep::sim::{MAX_STEPS, MAX_TRAJECTORY_POINTS};
use trainsweep::{
    evaluate, evaluate_many, record, CoastMethod, Design, Params, SimOptions, Status,
};

fn bin() -> Command {
    Command::cargo_bin("trainsweep").unwrap()
}

/// Runs `args` in `dir`; asserts exit 2 with one `error:` line holding every needle, and
/// that nothing was written into `dir` besides the files named in `keep`.
fn refused(dir: &Path, args: &[&str], needles: &[&str], keep: &[&str]) {
    let out = bin()
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.starts_with("error: ") && err.trim_end().lines().count() == 1,
        "{args:?}: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} missing from {err}");
    }
    let mut left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect();
    left.sort();
    assert!(left.is_empty(), "{args:?} wrote {left:?}");
}

const RANGE: &str = "1e-5 ..= 0.1 s";

#[test]
fn absurd_steps_are_refused_by_simulate_parts_sweep_and_run() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    for (dt, shown) in [
        ("1e-7", "--dt = 1e-7"),
        ("1e-12", "--dt = 1e-12"),
        ("1e-300", "--dt = 1e-300"),
        ("0", "--dt = 0"),
        ("-0.006", "--dt = -0.006"),
        ("nan", "--dt = nan"),
        ("0.5", "--dt = 0.5"),
    ] {
        refused(
            d,
            &["simulate", "--preset", "table4", "--dt", dt, "--out", "o"],
            &[shown, RANGE, "e.g. 0.006"],
            &[],
        );
        refused(
            d,
            &["parts", "--material", "pvc", "--dt", dt, "--out", "o"],
            &[shown, RANGE],
            &[],
        );
    }
    // A model file's time limit counts: 5000 s at 1e-5 s would be 5e8 steps per design.
    std::fs::write(d.join("slow.toml"), "max_time_s = 5000.0\n").unwrap();
    refused(
        d,
        &[
            "simulate",
            "--preset",
            "table4",
            "--dt",
            "1e-5",
            "--model",
            "slow.toml",
            "--out",
            "o",
        ],
        &[
            "--dt (with --model slow.toml) = 1e-5",
            "max_time_s = 5000",
            "cap of 100000000",
            "at least 5.000e-5 s",
        ],
        &["slow.toml"],
    );

    // Sweep specs, for sweep and run alike.
    std::fs::write(
        d.join("tiny.toml"),
        "dt_s = 1e-300\nsampler = \"lhs\"\nsamples = 10\n",
    )
    .unwrap();
    std::fs::write(
        d.join("fine.toml"),
        "dt_s = 1e-5\nsampler = \"lhs\"\nsamples = 10\n",
    )
    .unwrap();
    std::fs::write(d.join("plain.toml"), "sampler = \"lhs\"\nsamples = 10\n").unwrap();
    std::fs::write(d.join("endless.toml"), "max_time_s = 1e9\n").unwrap();
    let keep = [
        "slow.toml",
        "tiny.toml",
        "fine.toml",
        "plain.toml",
        "endless.toml",
    ];
    for cmd in ["sweep", "run"] {
        refused(
            d,
            &[cmd, "tiny.toml", "--out", "o"],
            &["tiny.toml:1:8: dt_s = 1e-300", RANGE],
            &keep,
        );
        refused(
            d,
            &[cmd, "fine.toml", "--model", "slow.toml", "--out", "o"],
            &[
                "fine.toml:1:8: dt_s (with --model slow.toml) = 1e-5",
                "max_time_s = 5000",
            ],
            &keep,
        );
        // A spec without dt_s: its default step and the model file are named, not a key the
        // spec does not have.
        refused(
            d,
            &[cmd, "plain.toml", "--model", "endless.toml", "--out", "o"],
            &[
                "--model endless.toml with plain.toml's default dt_s = 0.006",
                "lower max_time_s in the model file to at most 600000 s",
            ],
            &keep,
        );
    }
}

#[test]
fn refine_and_robust_refuse_an_absurd_step_from_the_flag_or_the_model() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(
        d.join("spec.toml"),
        "sampler = \"lhs\"\nsamples = 50\nmaterials = [\"pvc\"]\n",
    )
    .unwrap();
    let out = bin()
        .args(["sweep", "spec.toml", "--out", "data", "--quiet"])
        .current_dir(d)
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    std::fs::write(d.join("slow.toml"), "max_time_s = 5000.0\n").unwrap();
    let keep = ["spec.toml", "slow.toml", "data", "data.summary.json"];
    // The sweep's own step (6 ms) with a model whose time limit makes it too fine.
    std::fs::write(d.join("slow.toml"), "max_time_s = 1e9\n").unwrap();
    for cmd in ["refine", "robust"] {
        refused(
            d,
            &[cmd, "data", "--dt", "1e-9", "--out", "o"],
            &["--dt = 1e-9", RANGE],
            &keep,
        );
        refused(
            d,
            &[cmd, "data", "--model", "slow.toml", "--out", "o"],
            &["the sweep's dt_s = 0.006", "max_time_s = 1000000000"],
            &keep,
        );
    }
}

#[test]
fn the_scalar_and_batch_kernels_stop_at_the_step_cap_whatever_the_step() {
    let p = Params::default();
    let opts = SimOptions::with_dt(1e-300); // unchecked: the library's callers may skip it
    let e = evaluate(&p, &Design::TABLE4, &opts);
    assert_eq!(e.outcome.status, Status::StepLimit);
    assert_eq!(e.outcome.steps, MAX_STEPS);
    assert!(!e.feasible());
    assert!(e.violations.names().contains(&"finish"));
    let mut out = [e; 2];
    evaluate_many(&p, &[Design::TABLE4; 2], &opts, &mut out);
    assert_eq!(out, [e; 2], "the batch kernel stops at the same step");
}

#[test]
fn an_endless_rk4_coast_stops_at_the_step_cap() {
    // Almost no rolling resistance and no drag: the coast would last some 10^8 s.
    let p = Params {
        rolling_resistance: 1e-9,
        drag_coefficient: 0.0,
        ..Params::default()
    };
    let opts = SimOptions {
        coast: CoastMethod::Rk4,
        ..SimOptions::default()
    };
    let e = evaluate(&p, &Design::TABLE4, &opts);
    assert_eq!(e.outcome.status, Status::StepLimit);
    assert_eq!(e.outcome.steps, MAX_STEPS);
    assert!(e.outcome.t_thrust_end_s.is_some());
}

#[test]
fn a_recorded_trajectory_is_decimated_keeping_its_events_and_its_evaluation() {
    let p = Params::default();
    for coast in [CoastMethod::ClosedForm, CoastMethod::Rk4] {
        let opts = SimOptions { dt_s: 1e-5, coast };
        let (e, traj) = record(&p, &Design::TABLE4, &opts);
        assert_eq!(e, evaluate(&p, &Design::TABLE4, &opts), "{coast:?}");
        // About 10^5 steps, far more than a recording keeps.
        assert!(e.outcome.steps > 80_000, "{}", e.outcome.steps);
        assert!(
            traj.len() <= MAX_TRAJECTORY_POINTS && traj.len() > MAX_TRAJECTORY_POINTS / 2,
            "{coast:?}: {} points",
            traj.len()
        );
        assert_eq!(traj.t_s[0], 0.0);
        let te = e.outcome.t_thrust_end_s.unwrap();
        let k = traj
            .t_s
            .iter()
            .position(|&t| t == te)
            .expect("end of thrust");
        assert_eq!(traj.x_m[k], e.derived.thrust_length_m);
        assert_eq!(*traj.t_s.last().unwrap(), e.outcome.t_stop_s);
        assert_eq!(*traj.x_m.last().unwrap(), e.outcome.x_stop_m);
        assert!(traj.t_s.windows(2).all(|w| w[0] < w[1]), "time increases");
    }
    // A short run is not decimated: every step is there.
    let opts = SimOptions::default();
    let (e, traj) = record(&p, &Design::TABLE4, &opts);
    let thrust_points = traj
        .t_s
        .iter()
        .filter(|&&t| t <= e.outcome.t_thrust_end_s.unwrap())
        .count();
    assert_eq!(thrust_points as u32, e.outcome.steps + 1);
}

#[test]
fn the_first_sigterm_stops_a_sweep_at_the_finest_step() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // 10^5 designs at 1e-5 s: minutes of work on two threads.
    std::fs::write(
        d.join("slow.toml"),
        "dt_s = 1e-5\nsampler = \"lhs\"\nsamples = 100000\nmaterials = [\"pvc\"]\n",
    )
    .unwrap();
    let mut child = bin()
        .args(["sweep", "slow.toml", "--out", "o", "--threads", "2"])
        .current_dir(d)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Let the workers get into their first batches.
    std::thread::sleep(Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "the sweep ended early");
    // SAFETY: kill(2) of our own child, not yet reaped.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("one SIGTERM did not stop the sweep within 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(143), "{err}");
    assert!(err.contains("stopped by SIGTERM"), "{err}");
}
