//! `trainsweep simulate` end to end: the real binary, its report, its JSON, its files, and its
//! refusal of bad input (exit 2, one `error: ` message, nothing written).

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;
use tempfile::TempDir;
use trainsweep::{Design, DEFAULT_DT_S};

/// A feasible design found with a small loop over the library: aluminium 6061, piston behind.
/// It finishes in about 6.1 s and stops near 11.6 m, well clear of both ends.
const FEASIBLE: [&str; 16] = [
    "--tank-length",
    "0.22",
    "--tank-radius",
    "0.09",
    "--pressure",
    "76000",
    "--gear-radius",
    "0.0022",
    "--stroke",
    "0.15",
    "--piston-radius",
    "0.021",
    "--material",
    "aluminum_6061",
    "--placement",
    "behind",
];

/// The Table 4 guess as a `--design` file.
const TABLE4_TOML: &str = "\
# the handout's Table 4 guess
tank_length_m = 0.25
tank_radius_m = 0.115
p0_gauge_pa = 96000
gear_radius_m = 0.005
stroke_m = 0.3
piston_radius_m = 0.032
material = \"stainless steel\"
placement = \"behind\"
";

fn simulate(out: &Path) -> Command {
    let mut cmd = Command::cargo_bin("trainsweep").unwrap();
    cmd.arg("simulate").arg("--out").arg(out);
    cmd
}

fn json_of(cmd: &mut Command, code: i32) -> Value {
    let output = cmd
        .arg("--json")
        .assert()
        .code(code)
        .get_output()
        .stdout
        .clone();
    serde_json::from_slice(&output).expect("stdout is one JSON object")
}

fn close(name: &str, got: &Value, want: f64, tol: f64) {
    let got = got
        .as_f64()
        .unwrap_or_else(|| panic!("{name}: {got} is not a number"));
    assert!(
        (got - want).abs() <= tol,
        "{name}: got {got}, want {want} (tolerance {tol})"
    );
}

fn out_dir(tmp: &TempDir) -> PathBuf {
    tmp.path().join("out")
}

/// Runs `simulate` with `args`, expects exit 2 with one `error: ` message containing every
/// needle, and checks that no output directory was created.
fn assert_rejected(args: &[&str], needles: &[&str]) {
    let tmp = TempDir::new().unwrap();
    let out = out_dir(&tmp);
    let assert = simulate(&out)
        .args(args)
        .current_dir(tmp.path())
        .assert()
        .code(2)
        .stdout(predicate::str::is_empty());
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(
        stderr.starts_with("error: "),
        "{args:?}: stderr does not start with `error: `:\n{stderr}"
    );
    assert_eq!(
        stderr.matches("error: ").count(),
        1,
        "{args:?}: more than one message:\n{stderr}"
    );
    for n in needles {
        assert!(
            stderr.contains(n),
            "{args:?}: {n:?} missing from:\n{stderr}"
        );
    }
    assert!(!out.exists(), "{args:?}: the output directory was created");
    assert!(
        !tmp.path().join("out").exists(),
        "{args:?}: the default output directory was created"
    );
}

#[test]
fn the_table4_preset_prints_the_results_table_and_exits_1() {
    let tmp = TempDir::new().unwrap();
    let assert = simulate(&out_dir(&tmp))
        .args(["--preset", "table4"])
        .assert()
        .code(1);
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).into_owned();
    for (parameter, symbol, value, unit) in [
        ("length of train", "L_t", "0.25", "m"),
        ("outer radius of train", "r_o", "0.115", "m"),
        ("height of train", "H_t", "0.27", "m"),
        ("material of train", "-", "stainless_steel", "-"),
        ("total mass of train", "m", "22.17283", "kg"),
        ("train frontal area", "A", "0.04154756", "m^2"),
        ("initial tank gauge pressure", "P0_gauge", "96000", "Pa"),
        ("tank volume", "V0", "0.007853982", "m^3"),
        ("pinion gear radius", "r_g", "0.005", "m"),
        ("length of piston stroke", "L_r", "0.3", "m"),
        ("total length of piston", "L_p", "0.45", "m"),
        ("radius of piston", "r_p", "0.032", "m"),
        ("mass of piston", "M_p", "1.809557", "kg"),
    ] {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(parameter))
            .unwrap_or_else(|| panic!("no row {parameter:?} in\n{stdout}"));
        let cells: Vec<&str> = line[parameter.len()..].split_whitespace().collect();
        assert_eq!(cells, [symbol, value, unit], "row {parameter:?}");
    }
    for needle in [
        "t_finish",
        "5.572101",
        "x_stop",
        "12.383865",
        "v_max",
        "2.576492",
        "t_thrust_end",
        "0.890050",
        "t_stop",
        "9.595854",
        "INFEASIBLE: 3 constraints violated (height, width, wheel_slip)",
    ] {
        assert!(stdout.contains(needle), "{needle:?} missing from\n{stdout}");
    }
}

#[test]
fn the_constraint_report_gives_every_margin_with_its_unit_and_verdict() {
    let tmp = TempDir::new().unwrap();
    let assert = simulate(&out_dir(&tmp))
        .args(["--preset", "table4"])
        .assert()
        .code(1);
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).into_owned();
    let section = &stdout[stdout.find("\nConstraints").expect("a Constraints section")..];
    for (name, margin, unit, verdict) in [
        ("height", "-0.04", "m", "FAIL"),
        ("width", "-0.03", "m", "FAIL"),
        ("length", "0.8", "m", "pass"),
        ("gear", "0.015", "m", "pass"),
        ("wheel_slip", "-0.76", "N", "FAIL"),
        ("finish", "2.38386", "m", "pass"),
        ("track_end", "0.11613", "m", "pass"),
        ("bounds", "0.2", "-", "pass"),
    ] {
        let line = section
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no constraint {name:?} in\n{section}"));
        let cells: Vec<&str> = line.split_whitespace().take(4).collect();
        assert!(cells[1].starts_with(margin), "{name}: margin {}", cells[1]);
        assert_eq!(&cells[2..], [unit, verdict], "{name}: {line}");
    }
}

#[test]
fn wheel_slip_is_reported_with_the_largest_allowed_pressure() {
    let tmp = TempDir::new().unwrap();
    simulate(&out_dir(&tmp))
        .args(["--preset", "table4"])
        .assert()
        .code(1)
        .stdout(predicate::str::contains(
            "wheel slip: P0_gauge 96000 Pa exceeds the largest allowed 95050.7 Pa for this design",
        ));
}

#[test]
fn the_table4_json_has_the_reference_values() {
    let tmp = TempDir::new().unwrap();
    let j = json_of(simulate(&out_dir(&tmp)).args(["--preset", "table4"]), 1);
    assert_eq!(j["feasible"], false);
    assert_eq!(j["status"], "ok");
    assert_eq!(
        j["violations"],
        serde_json::json!(["height", "width", "wheel_slip"])
    );
    close("t_finish_s", &j["t_finish_s"], 5.572101, 1e-6);
    close("x_stop_m", &j["x_stop_m"], 12.383865, 1e-6);
    close("t_stop_s", &j["t_stop_s"], 9.595854, 1e-6);
    close("t_thrust_end_s", &j["t_thrust_end_s"], 0.890050, 1e-6);
    close("v_max_m_s", &j["v_max_m_s"], 2.576492, 1e-6);
    close("mass_kg", &j["mass_kg"], 22.17283, 5e-6);
    close("tank_volume_m3", &j["tank_volume_m3"], 7.853982e-3, 5e-10);
    close("train_height_m", &j["train_height_m"], 0.27, 1e-12);
    close("train_length_m", &j["train_length_m"], 0.7, 1e-12);
    close("max_traction_n", &j["max_traction_n"], 76.8904, 5e-5);
    close("p0_gauge_max_pa", &j["p0_gauge_max_pa"], 95_050.7, 0.05);
    close("dt_s", &j["dt_s"], DEFAULT_DT_S, 0.0);
    close("margins.height", &j["margins"]["height"], -0.04, 1e-12);
    close("margins.width", &j["margins"]["width"], -0.03, 1e-12);
    close(
        "margins.wheel_slip",
        &j["margins"]["wheel_slip"],
        76.1304 - 76.8904,
        1e-4,
    );
    let margins = j["margins"].as_object().unwrap();
    for c in trainsweep::Constraint::ALL {
        assert!(margins.contains_key(c.name()), "margin {}", c.name());
    }
    for var in trainsweep::Var::ALL {
        close(var.name(), &j[var.name()], Design::TABLE4.get(var), 0.0);
    }
    assert_eq!(j["material"], "stainless_steel");
    assert_eq!(j["placement"], "behind");
    let design: Design = serde_json::from_value(j["design"].clone()).unwrap();
    assert_eq!(design, Design::TABLE4);
}

#[test]
fn a_feasible_design_exits_0_and_says_so() {
    let tmp = TempDir::new().unwrap();
    let j = json_of(simulate(&out_dir(&tmp)).args(FEASIBLE), 0);
    assert_eq!(j["feasible"], true, "{j:#}");
    assert_eq!(j["violations"], serde_json::json!([]));
    let t = j["t_finish_s"].as_f64().unwrap();
    assert!(t > 0.0 && t < 10.0, "t_finish {t}");
    let x = j["x_stop_m"].as_f64().unwrap();
    assert!(x > 10.0 && x < 12.5, "x_stop {x}");

    simulate(&out_dir(&tmp))
        .args(FEASIBLE)
        .assert()
        .code(0)
        .stdout(predicate::str::contains("FEASIBLE: every constraint holds"))
        .stdout(predicate::str::contains("FAIL").not());
}

#[test]
fn a_train_that_does_not_finish_is_reported_with_a_null_finish_time() {
    let tmp = TempDir::new().unwrap();
    let mut args = FEASIBLE;
    args[5] = "70000"; // --pressure
    args[9] = "0.1"; // --stroke: a short push, the train stops before the line
    let j = json_of(simulate(&out_dir(&tmp)).args(args), 1);
    assert_eq!(j["t_finish_s"], Value::Null, "{j:#}");
    assert!(j["violations"]
        .as_array()
        .unwrap()
        .contains(&Value::from("finish")));
    simulate(&out_dir(&tmp))
        .args(args)
        .assert()
        .code(1)
        .stdout(predicate::str::contains("did not finish"))
        .stdout(predicate::str::contains("short of the finish line"));
}

#[test]
fn the_plot_csv_and_result_files_are_written() {
    let tmp = TempDir::new().unwrap();
    let out = tmp.path().join("nested/dir/run");
    let j = json_of(simulate(&out).args(["--preset", "table4"]), 1);

    let png = std::fs::read(out.join("trajectory.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "PNG signature");
    assert!(
        png.len() > 20_000,
        "PNG of {} bytes is too small",
        png.len()
    );

    let svg = std::fs::read_to_string(out.join("trajectory.svg")).unwrap();
    assert!(svg.starts_with("<svg") || svg.starts_with("<?xml"));
    assert!(svg.trim_end().ends_with("</svg>"));
    for text in [
        "position x (m)",
        "speed v (m/s)",
        "time t (s)",
        "finish line",
    ] {
        assert!(svg.contains(text), "{text:?} missing from the SVG");
    }

    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t_s,x_m,v_m_s,a_m_s2"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() > 500, "only {} rows", rows.len());
    assert!(rows.iter().all(|r| r.len() == 4));
    let last = rows.last().unwrap();
    assert!(
        (last[1] - 12.383865).abs() < 1e-6,
        "ends at x = {}",
        last[1]
    );

    let saved: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(saved, j, "result.json is the --json object");

    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn a_design_file_round_trips() {
    let tmp = TempDir::new().unwrap();
    let file = tmp.path().join("table4.toml");
    std::fs::write(&file, TABLE4_TOML).unwrap();
    let from_file = json_of(
        simulate(&tmp.path().join("a")).arg("--design").arg(&file),
        1,
    );
    let from_preset = json_of(
        simulate(&tmp.path().join("b")).args(["--preset", "table4"]),
        1,
    );
    assert_eq!(from_file, from_preset);

    // The design.toml a run writes feeds straight back in.
    let written = tmp.path().join("b/design.toml");
    let again = json_of(
        simulate(&tmp.path().join("c"))
            .arg("--design")
            .arg(&written),
        1,
    );
    assert_eq!(again, from_preset);
}

#[test]
fn flags_override_the_values_of_a_preset_or_design_file() {
    let tmp = TempDir::new().unwrap();
    let file = tmp.path().join("table4.toml");
    std::fs::write(&file, TABLE4_TOML).unwrap();
    // Below P0_gauge,max = 95050.7 Pa the wheels no longer slip.
    let j = json_of(
        simulate(&out_dir(&tmp)).arg("--design").arg(&file).args([
            "--pressure",
            "90000",
            "--material",
            "Stainless",
        ]),
        1,
    );
    close("p0_gauge_pa", &j["p0_gauge_pa"], 90_000.0, 0.0);
    assert_eq!(j["violations"], serde_json::json!(["height", "width"]));

    let j = json_of(
        simulate(&out_dir(&tmp)).args(["--preset", "table4", "--placement", "underneath"]),
        1,
    );
    assert_eq!(j["placement"], "underneath");
    close("train_length_m", &j["train_length_m"], 0.45, 1e-12);
}

#[test]
fn allow_out_of_bounds_simulates_anyway_and_flags_bounds() {
    let tmp = TempDir::new().unwrap();
    let args = [
        "--preset",
        "table4",
        "--tank-radius",
        "0.25",
        "--allow-out-of-bounds",
    ];
    let j = json_of(simulate(&out_dir(&tmp)).args(args), 1);
    let violations: Vec<&str> = j["violations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(violations.contains(&"bounds"), "{violations:?}");
    assert!(j["margins"]["bounds"].as_f64().unwrap() < 0.0);
    assert!(out_dir(&tmp).join("trajectory.png").exists());

    simulate(&out_dir(&tmp))
        .args(args)
        .assert()
        .code(1)
        .stdout(predicate::str::contains(
            "bounds: tank_radius_m = 0.25 m is outside 0.05 ..= 0.2",
        ));
}

#[test]
fn the_rk4_coast_and_a_finer_step_agree_with_the_default() {
    let tmp = TempDir::new().unwrap();
    let rk4 = json_of(
        simulate(&out_dir(&tmp)).args(["--preset", "table4", "--coast", "rk4"]),
        1,
    );
    assert_eq!(rk4["coast"], "rk4");
    close("rk4 t_finish_s", &rk4["t_finish_s"], 5.572101, 1e-5);
    close("rk4 x_stop_m", &rk4["x_stop_m"], 12.383865, 1e-5);

    let fine = json_of(
        simulate(&out_dir(&tmp)).args(["--preset", "table4", "--dt", "0.001"]),
        1,
    );
    close("dt_s", &fine["dt_s"], 0.001, 0.0);
    close("fine t_finish_s", &fine["t_finish_s"], 5.572101, 1e-6);
}

#[test]
fn a_model_file_changes_the_physics() {
    let tmp = TempDir::new().unwrap();
    let model = tmp.path().join("model.toml");
    std::fs::write(&model, "rolling_resistance = 0.036\n").unwrap();
    let j = json_of(
        simulate(&out_dir(&tmp))
            .args(["--preset", "table4", "--model"])
            .arg(&model),
        1,
    );
    let x = j["x_stop_m"].as_f64().unwrap();
    assert!(x < 12.0, "more rolling resistance, shorter run: x_stop {x}");
}

// ---- bad input: exit 2, one message naming the flag or field and the value, no files ----

#[test]
fn a_non_numeric_value_is_rejected_naming_the_flag_and_value() {
    assert_rejected(
        &["--preset", "table4", "--tank-length", "abc"],
        &["--tank-length", "'abc'", "not a number"],
    );
    assert_rejected(
        &["--preset", "table4", "--pressure", "96 kPa"],
        &["--pressure", "96 kPa"],
    );
}

#[test]
fn nan_and_infinite_values_are_rejected() {
    assert_rejected(
        &["--preset", "table4", "--pressure", "nan"],
        &["--pressure", "'nan'", "not a finite number"],
    );
    assert_rejected(
        &["--preset", "table4", "--gear-radius", "inf"],
        &["--gear-radius", "'inf'", "not a finite number"],
    );
    assert_rejected(
        &["--preset", "table4", "--stroke=-inf"],
        &["--stroke", "'-inf'"],
    );
}

#[test]
fn zero_and_negative_values_are_rejected() {
    assert_rejected(
        &["--preset", "table4", "--stroke", "0"],
        &["--stroke", "'0'", "greater than 0"],
    );
    assert_rejected(
        &["--preset", "table4", "--piston-radius", "-0.03"],
        &["--piston-radius", "'-0.03'", "greater than 0"],
    );
    assert_rejected(
        &["--preset", "table4", "--tank-radius=-1"],
        &["--tank-radius", "'-1'"],
    );
}

#[test]
fn an_unknown_material_or_placement_is_rejected_with_the_valid_names() {
    assert_rejected(
        &["--preset", "table4", "--material", "wood"],
        &["--material", "\"wood\"", "pvc", "aluminum_6061"],
    );
    assert_rejected(
        &["--preset", "table4", "--placement", "sideways"],
        &["--placement", "\"sideways\"", "behind, underneath"],
    );
}

#[test]
fn a_value_outside_its_bounds_names_the_variable_value_and_range() {
    assert_rejected(
        &["--preset", "table4", "--tank-radius", "0.3"],
        &[
            "--tank-radius",
            "tank_radius_m = 0.3",
            "0.05 ..= 0.2 m",
            "--allow-out-of-bounds",
        ],
    );
    assert_rejected(
        &["--preset", "table4", "--pressure", "250000"],
        &["p0_gauge_pa = 250000", "70000 ..= 200000 Pa"],
    );
}

#[test]
fn a_missing_design_says_what_to_pass() {
    assert_rejected(
        &[],
        &[
            "no design given",
            "--preset table4",
            "--design FILE.toml",
            "--tank-length",
        ],
    );
}

#[test]
fn an_incomplete_flag_set_lists_the_missing_flags() {
    let mut args: Vec<&str> = FEASIBLE.to_vec();
    args.drain(6..8); // --gear-radius
    args.truncate(args.len() - 2); // --placement
    assert_rejected(
        &args,
        &["incomplete design", "missing --gear-radius, --placement"],
    );
}

#[test]
fn a_bad_step_is_rejected() {
    for dt in ["0", "-0.01", "nan", "inf", "0.5", "fast"] {
        assert_rejected(&["--preset", "table4", "--dt", dt], &["--dt", dt]);
    }
}

#[test]
fn a_malformed_design_file_reports_its_line_number() {
    let tmp = TempDir::new().unwrap();
    let file = tmp.path().join("broken.toml");
    std::fs::write(
        &file,
        TABLE4_TOML.replace("stroke_m = 0.3", "stroke_m = = 0.3"),
    )
    .unwrap();
    let path = file.to_str().unwrap();
    assert_rejected(&["--design", path], &[&format!("{path}:6:"), "stroke_m"]);
}

#[test]
fn a_design_file_with_a_bad_value_names_the_field_and_value() {
    let tmp = TempDir::new().unwrap();
    for (from, to, needles) in [
        (
            "stroke_m = 0.3",
            "stroke_m = \"long\"",
            &["broken.toml:6:", "stroke_m = \"long\""][..],
        ),
        (
            "tank_radius_m = 0.115",
            "tank_radius_m = nan",
            &["tank_radius_m", "NaN"][..],
        ),
        (
            "gear_radius_m = 0.005",
            "gear_radius_m = -0.005",
            &["gear_radius_m", "-0.005", "greater than 0"][..],
        ),
        (
            "material = \"stainless steel\"",
            "material = \"wood\"",
            &["broken.toml:8:", "material = \"wood\" is not known"][..],
        ),
        (
            "tank_radius_m = 0.115",
            "tank_radius_m = 0.5",
            &["broken.toml", "tank_radius_m = 0.5", "0.05 ..= 0.2"][..],
        ),
        (
            "piston_radius_m = 0.032\n",
            "",
            &["missing field `piston_radius_m`"][..],
        ),
        (
            "placement = \"behind\"",
            "placement = \"behind\"\ncolour = \"red\"",
            &["broken.toml:10:", "unknown field `colour`"][..],
        ),
    ] {
        let file = tmp.path().join("broken.toml");
        assert!(TABLE4_TOML.contains(from));
        std::fs::write(&file, TABLE4_TOML.replace(from, to)).unwrap();
        assert_rejected(&["--design", file.to_str().unwrap()], needles);
    }
}

#[test]
fn a_missing_design_or_model_file_is_reported() {
    assert_rejected(
        &["--design", "no/such/design.toml"],
        &["no/such/design.toml", "--design"],
    );
    assert_rejected(
        &["--preset", "table4", "--model", "no/such/model.toml"],
        &["no/such/model.toml", "--model"],
    );
}

#[test]
fn a_malformed_model_file_reports_its_line() {
    let tmp = TempDir::new().unwrap();
    let model = tmp.path().join("model.toml");
    std::fs::write(
        &model,
        "# rougher track\nrolling_resistance = 0.036\ndrag = 1.0\n",
    )
    .unwrap();
    let path = model.to_str().unwrap();
    assert_rejected(
        &["--preset", "table4", "--model", path],
        &[&format!("{path}:3:"), "unknown field `drag`"],
    );
}

#[test]
fn a_preset_and_a_design_file_together_are_refused() {
    assert_rejected(
        &["--preset", "table4", "--design", "x.toml"],
        &["--preset", "--design"],
    );
}
