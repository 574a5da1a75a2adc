//! `trainsweep run` end to end on a tiny sweep: every stage runs, the report holds every table
//! the handout asks for, and its images exist and are valid PNG and SVG.

use std::path::Path;

use assert_cmd::Command;

mod common;

const TINY: &str = r#"
name = "tiny"
sampler = "lhs"
samples = 300
seed = 7
[output]
dir = "out/tiny"
keep = "all"
"#;

fn is_png(path: &Path) -> bool {
    let bytes = std::fs::read(path).unwrap_or_default();
    bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG\r\n\x1a\n")
}

fn is_svg(path: &Path) -> bool {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    (text.starts_with("<svg") || text.starts_with("<?xml")) && text.trim_end().ends_with("</svg>")
}

#[test]
fn run_goes_from_a_spec_to_a_report_with_every_table_and_valid_images() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = tmp.path().join("tiny.toml");
    std::fs::write(&spec, TINY).unwrap();
    let out = tmp.path().join("run");
    let assert = Command::cargo_bin("trainsweep")
        .unwrap()
        .args([
            "run",
            spec.to_str().unwrap(),
            "--top",
            "3",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).to_string();
    assert!(stdout.contains("report.md"), "{stdout}");

    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "## The optimum",
        "| total mass of train | m |",
        "| mass of piston | M_p |",
        "## Optimum per material and placement",
        "## The handout's recipe beside ours",
        "## The realistic train",
        "### Parts list",
        "### Robustness",
        "](optimum.png)",
        "](realistic.png)",
        "## Design maps",
        "](design_map_1.png)",
        "](design_map_3.png)",
        "## A train that survives race day",
        "### The price of robustness",
        "### Monte Carlo check",
        "### The robust realistic train",
        "](tradeoff.png)",
        "## The sweep",
    ] {
        assert!(report.contains(needle), "report.md lacks {needle:?}");
    }
    for material in [
        "pvc",
        "acrylic",
        "galvanized_steel",
        "stainless_steel",
        "titanium",
        "copper",
        "aluminum_6061",
    ] {
        assert!(
            report.contains(&format!("| {material} |")),
            "no row for {material}"
        );
    }
    // Every linked image exists next to the report and is valid.
    for name in ["design_map_1", "design_map_2", "design_map_3"] {
        assert!(is_png(&out.join(format!("{name}.png"))), "{name}.png");
        assert!(is_svg(&out.join(format!("{name}.svg"))), "{name}.svg");
    }
    // Each map's sentence names what binds at the optimum (the winner is on the wheel slip
    // limit, whatever the slice).
    let maps = report.split("## Design maps").nth(1).unwrap();
    let maps = maps.split("## Optimum per material").next().unwrap();
    assert_eq!(maps.matches("the optimum sits on the").count(), 3, "{maps}");
    assert!(maps.contains("wheel_slip"), "{maps}");
    assert!(is_png(&out.join("tradeoff.png")) && is_svg(&out.join("tradeoff.svg")));
    for name in ["optimum", "realistic"] {
        assert!(is_png(&out.join(format!("{name}.png"))), "{name}.png");
        assert!(is_svg(&out.join(format!("{name}.svg"))), "{name}.svg");
        let csv = std::fs::read_to_string(out.join(format!("{name}_trajectory.csv"))).unwrap();
        assert!(csv.starts_with("t_s,x_m,v_m_s,a_m_s2\n") && csv.lines().count() > 100);
    }
    // The machine-readable twin names the same winner as the memo.
    let data: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let t = data["realistic"]["train"]["t_finish_s"].as_f64().unwrap();
    assert!(t > 5.0 && t < 6.0, "realistic t_finish {t}");
    assert!(
        report.contains(&format!("**{t:.6} s**")),
        "report shows {t:.6}"
    );
    assert!(out.join("sweep").join("material=pvc").is_dir());
    // The robust winner's draws are all legal runs, and the memo says so.
    let share = &data["robust"]["monte_carlo"]["robust_winner"];
    assert_eq!(share["legal"], share["draws"], "{share}");
    assert!(report.contains("100.0 % of 100000"), "robust share missing");
}

#[test]
fn run_refuses_a_bad_spec_before_writing_anything() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = tmp.path().join("bad.toml");
    std::fs::write(&spec, "name = \"bad\"\nsampler = \"lhs\"\nsamples = 0\n").unwrap();
    let out = tmp.path().join("run");
    let assert = Command::cargo_bin("trainsweep")
        .unwrap()
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).to_string();
    assert!(
        stderr.contains("bad.toml") && stderr.contains("samples"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing written");
}

/// SIGINT during `run`'s sweep exits 130 and says how to go on; the same command then keeps the
/// finished chunk files and completes the job.
#[cfg(unix)]
#[test]
fn run_stopped_in_its_sweep_resumes_with_the_same_command() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = tmp.path().join("medium.toml");
    std::fs::write(
        &spec,
        "sampler = \"lhs\"\nsamples = 100000\nseed = 5\n[output]\nchunk_rows = 50000\n",
    )
    .unwrap();
    let out = tmp.path().join("run");
    let bin = assert_cmd::cargo::cargo_bin("trainsweep");
    let args = |c: &mut std::process::Command| {
        c.arg("run")
            .arg(&spec)
            .args(["--top", "2", "--no-robust", "--quiet", "--out"])
            .arg(&out);
    };
    let mut cmd = std::process::Command::new(&bin);
    args(&mut cmd);
    let mut child = cmd
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    common::wait_for_chunks(&out.join("sweep"), 1, &mut child);
    // SAFETY: a signal to our own child.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let stopped = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&stopped.stderr);
    assert_eq!(stopped.status.code(), Some(130), "{err}");
    assert!(err.contains("same `trainsweep run` command"), "{err}");
    assert!(!out.join("report.md").exists());

    let mut again = std::process::Command::new(&bin);
    args(&mut again);
    let done = again.output().unwrap();
    assert!(
        done.status.code() == Some(0) || done.status.code() == Some(1),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert!(out.join("report.md").exists());
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("sweep.summary.json")).unwrap()).unwrap();
    assert!(summary["files_resumed"].as_u64().unwrap() >= 1, "{summary}");
    assert_eq!(summary["files"], 28);

    // After the sweep stage, a signal stops the stage that is running (here refine) cleanly,
    // between kernel batches: exit 130, nothing of it written, the same advice.
    let mut third = std::process::Command::new(&bin);
    third
        .arg("run")
        .arg(&spec)
        .args(["--top", "2", "--no-robust", "--out"])
        .arg(&out);
    let (code, seen) = common::sigint_on_line(&mut third, " candidates for ");
    assert_eq!(code, Some(130), "{seen}");
    assert!(
        seen.contains("error: stopped by SIGINT before the stage finished; it wrote nothing"),
        "{seen}"
    );
    assert!(seen.contains("same `trainsweep run` command"), "{seen}");
}
