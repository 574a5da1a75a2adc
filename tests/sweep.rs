//! `trainsweep sweep` end to end: the real binary on small specs, the real Parquet read back.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use arrow_schema::DataType;
use assert_cmd::Command;
use predicates::prelude::*;
use trainsweep::pipeline::{Observer, Quiet, SweepJob};
use trainsweep::sample::Lhs;
use trainsweep::store::{read_dataset, read_footer, schema};
use trainsweep::sweep::Spec;
use trainsweep::{evaluate, Bounds, Constraint, Design, Material, Params, Placement, SimOptions};

mod common;
use common::files;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn trainsweep() -> Command {
    let mut c = Command::cargo_bin("trainsweep").unwrap();
    c.current_dir(root());
    c
}

fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs a sweep and returns its summary JSON.
fn sweep(spec: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let output = trainsweep()
        .arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--json"])
        .args(extra)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "sweep failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

fn strings(batch: &RecordBatch, name: &str) -> Vec<String> {
    let col = batch.column_by_name(name).unwrap();
    match col.data_type() {
        DataType::Utf8 => col
            .as_string::<i32>()
            .iter()
            .map(|s| s.unwrap().to_string())
            .collect(),
        DataType::Utf8View => col
            .as_string_view()
            .iter()
            .map(|s| s.unwrap().to_string())
            .collect(),
        other => panic!("{name} is {other}"),
    }
}

fn lists(batch: &RecordBatch, name: &str) -> Vec<Vec<String>> {
    let col = batch.column_by_name(name).unwrap().as_list::<i32>();
    (0..col.len())
        .map(|i| {
            let v = col.value(i);
            match v.data_type() {
                DataType::Utf8 => v
                    .as_string::<i32>()
                    .iter()
                    .map(|s| s.unwrap().to_string())
                    .collect(),
                DataType::Utf8View => v
                    .as_string_view()
                    .iter()
                    .map(|s| s.unwrap().to_string())
                    .collect(),
                other => panic!("{name} items are {other}"),
            }
        })
        .collect()
}

fn floats(batch: &RecordBatch, name: &str) -> Vec<Option<f64>> {
    batch
        .column_by_name(name)
        .unwrap()
        .as_primitive::<Float64Type>()
        .iter()
        .collect()
}

fn ids(batch: &RecordBatch) -> Vec<u64> {
    batch
        .column_by_name("sample_id")
        .unwrap()
        .as_primitive::<UInt64Type>()
        .values()
        .to_vec()
}

fn bools(batch: &RecordBatch, name: &str) -> Vec<bool> {
    batch
        .column_by_name(name)
        .unwrap()
        .as_boolean()
        .iter()
        .map(Option::unwrap)
        .collect()
}

const SMALL: &str = "name = \"small\"\nsampler = \"lhs\"\nsamples = 300\nseed = 7\n\
                     [output]\nchunk_rows = 250\nrow_group_rows = 100\n";

#[test]
fn the_smoke_sweep_writes_every_row_partitioned_by_material() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("smoke");
    let summary = sweep(&root().join("sweeps/smoke.toml"), &out, &[]);
    assert_eq!(summary["rows"], 28_000);
    assert_eq!(summary["rows_written"], 28_000);

    let data = read_dataset(&out).unwrap();
    let mut per_material: BTreeMap<Material, usize> = BTreeMap::new();
    for (m, b) in &data {
        *per_material.entry(*m).or_default() += b.num_rows();
        let names: Vec<String> = b
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        let want: Vec<String> = schema().fields().iter().map(|f| f.name().clone()).collect();
        assert_eq!(names, want);
    }
    assert_eq!(per_material.len(), 7);
    assert!(per_material.values().all(|&n| n == 2000 * 2));
    assert_eq!(
        files(&out).len(),
        7 * 3,
        "three chunks of at most 1500 rows per material"
    );

    // Only Parquet inside, the summary beside it, no temporary files left.
    for (name, _) in files(&out) {
        assert!(
            name.starts_with("material=") && name.ends_with(".parquet"),
            "{name}"
        );
        assert!(!name.contains("/."), "{name}");
    }
    assert!(tmp.path().join("smoke.summary.json").is_file());
    let footer = read_footer(&out.join("material=pvc/part-00000.parquet")).unwrap();
    assert_eq!(footer.get("trainsweep.sampler"), Some("lhs"));
    assert_eq!(footer.get("trainsweep.seed"), Some("1"));
    assert_eq!(footer.get("trainsweep.material"), Some("pvc"));
    assert_eq!(footer.get("trainsweep.index_range"), Some("0..1500"));
    assert_eq!(footer.rows, 1500);
    assert!(footer
        .get("trainsweep.spec")
        .unwrap()
        .contains("samples = 2000"));
    assert!(footer
        .get("trainsweep.model")
        .unwrap()
        .contains("finish_line_m = 10.0"));
    assert_eq!(
        footer.get("trainsweep.version"),
        Some(env!("CARGO_PKG_VERSION"))
    );
}

#[test]
fn every_row_matches_a_direct_evaluation_of_its_design() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), "small", SMALL);
    let out = tmp.path().join("small");
    sweep(&spec, &out, &[]);
    let params = Params::default();
    let opts = SimOptions::default();
    let lhs = Lhs::new(300, 7, &Bounds::default());
    let mut rows = 0;
    for (material, b) in read_dataset(&out).unwrap() {
        let id = ids(&b);
        let placement = strings(&b, "placement");
        let status = strings(&b, "status");
        let violations = lists(&b, "violations");
        let feasible = bools(&b, "feasible");
        let col = |n: &str| floats(&b, n);
        let (tl, tr, p0, gr, st, pr) = (
            col("tank_length_m"),
            col("tank_radius_m"),
            col("p0_gauge_pa"),
            col("gear_radius_m"),
            col("stroke_m"),
            col("piston_radius_m"),
        );
        let margins: Vec<Vec<Option<f64>>> =
            Constraint::ALL.iter().map(|c| col(c.column())).collect();
        let (t_finish, x_stop, v_max, t_thrust, mass, volume, height, length, traction) = (
            col("t_finish_s"),
            col("x_stop_m"),
            col("v_max_m_s"),
            col("t_thrust_end_s"),
            col("mass_kg"),
            col("tank_volume_m3"),
            col("train_height_m"),
            col("train_length_m"),
            col("max_traction_n"),
        );
        for i in 0..b.num_rows() {
            let x = [tl[i], tr[i], p0[i], gr[i], st[i], pr[i]].map(Option::unwrap);
            assert_eq!(x, lhs.point(id[i]), "the design is the sampler's point");
            let p: Placement = placement[i].parse().unwrap();
            let e = evaluate(&params, &Design::from_array(x, material, p), &opts);
            assert_eq!(feasible[i], e.feasible());
            assert_eq!(status[i], e.outcome.status.name());
            assert_eq!(violations[i], e.violations.names());
            for (k, c) in Constraint::ALL.iter().enumerate() {
                assert_eq!(margins[k][i], Some(e.margins.get(*c)), "{}", c.column());
            }
            assert_eq!(t_finish[i], e.outcome.t_finish_s);
            assert_eq!(t_thrust[i], e.outcome.t_thrust_end_s);
            assert_eq!(x_stop[i], Some(e.outcome.x_stop_m));
            assert_eq!(v_max[i], Some(e.outcome.v_max_m_s));
            assert_eq!(mass[i], Some(e.derived.mass_kg));
            assert_eq!(volume[i], Some(e.derived.tank_volume_m3));
            assert_eq!(height[i], Some(e.derived.height_m));
            assert_eq!(length[i], Some(e.derived.length_m));
            assert_eq!(traction[i], Some(e.outcome.max_traction_n));
            rows += 1;
        }
    }
    assert_eq!(rows, 300 * 7 * 2);
}

#[test]
fn the_dataset_is_byte_identical_for_any_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), "small", SMALL);
    let runs: Vec<_> = ["1", "2", "3"]
        .iter()
        .map(|t| {
            let out = tmp.path().join(format!("t{t}"));
            let s = sweep(&spec, &out, &["--threads", t]);
            assert_eq!(s["threads"], t.parse::<u64>().unwrap());
            (files(&out), s["groups"].clone())
        })
        .collect();
    assert_eq!(runs[0].0.len(), 7 * 3, "three chunks per material");
    for r in &runs[1..] {
        assert!(r.0 == runs[0].0, "files differ between thread counts");
        assert_eq!(r.1, runs[0].1, "summaries differ between thread counts");
    }
}

/// Counts the work it is told of ([`Observer::work`]).
#[derive(Default)]
struct Counted {
    added: AtomicU64,
    done: AtomicU64,
}

impl Observer for Counted {
    fn say(&self, _: &str) {}
    fn work(&self, added: u64, done: u64) {
        self.added.fetch_add(added, Ordering::SeqCst);
        self.done.fetch_add(done, Ordering::SeqCst);
    }
}

#[test]
fn an_observed_sweep_counts_every_row_it_writes_and_writes_the_commands_files() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), "small", SMALL);
    sweep(&spec, &tmp.path().join("cli"), &[]);
    let mut s = Spec::from_file(&spec).unwrap();
    s.output.dir = tmp.path().join("lib");
    let job = SweepJob::new(s, Params::default());
    let plan = job.plan(&Quiet).unwrap();
    let obs = Counted::default();
    let summary = trainsweep::sweep::run_observed(&plan, &job.options, &obs).unwrap();
    assert_eq!(obs.added.load(Ordering::SeqCst), summary.rows);
    assert_eq!(obs.done.load(Ordering::SeqCst), summary.rows);
    assert!(files(&tmp.path().join("lib")) == files(&tmp.path().join("cli")));
}

#[test]
fn keep_feasible_writes_only_feasible_rows_but_counts_every_design() {
    let tmp = tempfile::tempdir().unwrap();
    let text = "sampler = \"lhs\"\nsamples = 2000\nseed = 3\n\
                materials = [\"copper\", \"stainless_steel\"]\n[output]\nkeep = \"feasible\"\n";
    let spec = write_spec(tmp.path(), "feasible", text);
    let out = tmp.path().join("feasible");
    let s = sweep(&spec, &out, &[]);
    let feasible: u64 = s["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["feasible"].as_u64().unwrap())
        .sum();
    assert!(feasible > 0, "the spec should find some feasible designs");
    assert_eq!(s["rows"], 2000 * 2 * 2);
    assert_eq!(s["rows_written"], feasible);
    let mut rows = 0;
    for (_, b) in read_dataset(&out).unwrap() {
        assert!(bools(&b, "feasible").iter().all(|&f| f));
        assert!(lists(&b, "violations").iter().all(Vec::is_empty));
        assert!(floats(&b, "t_finish_s").iter().all(Option::is_some));
        rows += b.num_rows() as u64;
    }
    assert_eq!(rows, feasible);
    // The fastest feasible design is in the summary and in the data.
    let g = &s["groups"][0];
    if let Some(t) = g["fastest"]["t_finish_s"].as_f64() {
        assert!(t > 0.0 && t < 100.0);
    }
}

#[test]
fn screening_writes_exactly_the_rows_of_an_unscreened_run_and_says_what_it_skipped() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        ("lhs", 3, "keep = \"feasible\"", "samples = 6000"),
        ("lhs", 8, "keep = \"top\"\ntop_k = 7", "samples = 6000"),
        // The least infeasible rows too: screened rows that may be among them are integrated.
        ("lhs", 5, "keep = \"top\"\ntop_k = 7\ninfeasible_k = 7", "samples = 6000"),
        ("grid", 1, "keep = \"feasible\"", "[grid]\ntank_length_m = 4\ntank_radius_m = 4\np0_gauge_pa = 5\ngear_radius_m = 4\nstroke_m = 4\npiston_radius_m = 4"),
    ];
    for (k, (sampler, seed, keep, size)) in cases.into_iter().enumerate() {
        let (top, grid) = if sampler == "grid" {
            ("", size)
        } else {
            (size, "")
        };
        let run = |screen: bool| {
            let text = format!(
                "sampler = \"{sampler}\"\n{top}\nseed = {seed}\n\
                 materials = [\"aluminum\", \"galvanized_steel\", \"titanium\"]\n\
                 {grid}\n[output]\n{keep}\nchunk_rows = 2500\nscreen = {screen}\n"
            );
            let name = format!("case{k}-{screen}");
            let spec = write_spec(tmp.path(), &name, &text);
            let out = tmp.path().join(&name);
            let summary = sweep(&spec, &out, &[]);
            (summary, read_dataset(&out).unwrap())
        };
        let (on, rows_on) = run(true);
        let (off, rows_off) = run(false);
        // The same rows, value for value, in the same files and order.
        assert_eq!(rows_on.len(), rows_off.len());
        for ((m1, b1), (m2, b2)) in rows_on.iter().zip(&rows_off) {
            assert_eq!(m1, m2);
            assert_eq!(b1, b2, "case {k}: the kept rows of {m1:?} differ");
        }
        let (g_on, g_off) = (
            on["groups"].as_array().unwrap(),
            off["groups"].as_array().unwrap(),
        );
        let mut screened = 0;
        for (a, b) in g_on.iter().zip(g_off) {
            assert_eq!(a["designs"], b["designs"]);
            assert_eq!(a["feasible"], b["feasible"]);
            assert_eq!(a["fastest"], b["fastest"]);
            assert_eq!(b["screened"], 0);
            let s = a["screened"].as_u64().unwrap();
            screened += s;
            assert_eq!(
                a["integrated"].as_u64().unwrap() + s,
                a["designs"].as_u64().unwrap()
            );
            // Geometry and ranges are known exactly without a run; wheel slip is known for
            // screened designs only when they slip at the start line; finish and track_end
            // count the integrated designs only.
            for c in ["height", "width", "length", "gear", "bounds"] {
                assert_eq!(a["violations"][c], b["violations"][c], "case {k}: {c}");
            }
            for c in ["wheel_slip", "finish", "track_end"] {
                let (x, y) = (
                    a["violations"][c].as_u64().unwrap(),
                    b["violations"][c].as_u64().unwrap(),
                );
                assert!(x <= y, "case {k}: {c} {x} > {y}");
            }
        }
        assert!(
            screened > 0,
            "case {k}: the default box screens most designs out"
        );
    }
}

#[test]
fn a_grid_sweep_covers_every_level_with_its_end_points() {
    let tmp = tempfile::tempdir().unwrap();
    let text = "sampler = \"grid\"\nmaterials = [\"pvc\"]\nplacements = [\"behind\"]\n\
                [grid]\ntank_length_m = 2\ntank_radius_m = 3\np0_gauge_pa = 2\n\
                gear_radius_m = 1\nstroke_m = 2\npiston_radius_m = 2\n\
                [bounds]\ngear_radius_m = [0.005, 0.005]\n";
    let spec = write_spec(tmp.path(), "grid", text);
    let out = tmp.path().join("grid");
    let s = sweep(&spec, &out, &[]);
    assert_eq!(s["rows"], 48);
    let data = read_dataset(&out).unwrap();
    let b = &data[0].1;
    assert_eq!(data.len(), 1);
    assert_eq!(b.num_rows(), 48);
    assert_eq!(ids(b), (0..48).collect::<Vec<_>>());
    let distinct = |n: &str| {
        let mut v: Vec<f64> = floats(b, n).into_iter().map(Option::unwrap).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    assert_eq!(distinct("tank_length_m"), [0.2, 0.3]);
    assert_eq!(distinct("tank_radius_m"), [0.05, 0.125, 0.2]);
    assert_eq!(distinct("p0_gauge_pa"), [70_000.0, 200_000.0]);
    assert_eq!(distinct("gear_radius_m"), [0.005]);
    assert!(strings(b, "placement").iter().all(|p| p == "behind"));
}

#[test]
fn bounds_wider_than_table_2_are_swept_and_reported_as_violations() {
    let tmp = tempfile::tempdir().unwrap();
    let text = "sampler = \"lhs\"\nsamples = 50\nmaterials = [\"pvc\"]\n\
                [bounds]\nstroke_m = [0.6, 0.7]\n";
    let spec = write_spec(tmp.path(), "wide", text);
    let out = tmp.path().join("wide");
    let s = sweep(&spec, &out, &[]);
    assert_eq!(s["groups"][0]["violations"]["bounds"], 50);
    for (_, b) in read_dataset(&out).unwrap() {
        assert!(lists(&b, "violations")
            .iter()
            .all(|v| v.contains(&"bounds".to_string())));
        assert!(floats(&b, "margin_bounds").iter().all(|m| m.unwrap() < 0.0));
    }
}

#[test]
fn a_directory_holding_a_different_sweep_is_refused_with_what_differs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("d");
    let spec = write_spec(tmp.path(), "a", SMALL);
    sweep(&spec, &out, &[]);
    let before = files(&out);
    // The same sweep again, resumed, keeps every file as it is.
    sweep(&spec, &out, &["--threads", "1", "--resume"]);
    assert!(files(&out) == before);

    let changed = write_spec(tmp.path(), "b", &SMALL.replace("seed = 7", "seed = 8"));
    trainsweep()
        .arg("sweep")
        .arg(&changed)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "holds a file of a different sweep",
        ))
        .stderr(predicate::str::contains("seed: 7 -> 8"));
    assert!(files(&out) == before, "nothing was touched");

    let model = tmp.path().join("model.toml");
    std::fs::write(&model, "drag_coefficient = 1.0\n").unwrap();
    trainsweep()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .arg("--model")
        .arg(&model)
        .arg("--quiet")
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "model drag_coefficient: 0.8 -> 1.0",
        ));
}

/// A dataset written with other file settings (the defaults of an earlier release: zstd level
/// 1, row groups of 1,048,576 rows) resumes with its own settings, to the same bytes as an
/// uninterrupted run; without `--resume` the message says so.
#[test]
fn a_dataset_written_with_other_file_settings_resumes_with_them() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("d");
    let base = "name = \"small\"\nsampler = \"lhs\"\nsamples = 300\nseed = 7\n\
                [output]\nchunk_rows = 250\n";
    let old = write_spec(
        tmp.path(),
        "old",
        &format!("{base}zstd_level = 1\nrow_group_rows = 1048576\n"),
    );
    sweep(&old, &out, &[]);
    let before = files(&out);
    std::fs::remove_file(out.join("material=copper/part-00001.parquet")).unwrap();
    let now = write_spec(tmp.path(), "now", base);
    let refused = trainsweep()
        .arg("sweep")
        .arg(&now)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .assert()
        .code(2)
        .get_output()
        .stderr
        .clone();
    let refused = String::from_utf8(refused).unwrap();
    assert!(refused.contains("output.zstd_level: 1 -> -1"), "{refused}");
    assert!(
        refused.contains("output.row_group_rows: 1048576 -> 262144"),
        "{refused}"
    );
    assert!(
        refused.contains("--resume continues this dataset with its own settings"),
        "{refused}"
    );
    // `verify` with the spec checks the data against the dataset's own settings.
    std::fs::remove_dir_all(&out).unwrap();
    sweep(&old, &out, &[]);
    trainsweep()
        .arg("verify")
        .arg(&out)
        .arg("--spec")
        .arg(&now)
        .assert()
        .success();
    std::fs::remove_file(out.join("material=copper/part-00001.parquet")).unwrap();
    let resumed = trainsweep()
        .arg("sweep")
        .arg(&now)
        .arg("--out")
        .arg(&out)
        .args(["--quiet", "--resume"])
        .assert()
        .success()
        .get_output()
        .stderr
        .clone();
    let resumed = String::from_utf8(resumed).unwrap();
    assert!(
        resumed.contains("written with other file settings"),
        "{resumed}"
    );
    assert!(
        files(&out) == before,
        "the resumed dataset is the uninterrupted one"
    );
}

#[test]
fn a_directory_with_other_files_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("d");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let spec = write_spec(tmp.path(), "a", SMALL);
    trainsweep()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("is not a trainsweep dataset"))
        .stderr(predicate::str::contains("notes.txt"));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn output_paths_that_cannot_work_are_refused_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), "a", SMALL);
    std::fs::write(tmp.path().join("afile"), "mine").unwrap();
    let refused = |out: &std::path::Path, says: &str| {
        trainsweep()
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(out)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(says))
            .stderr(predicate::str::contains("pass another --out"));
    };
    refused(&tmp.path().join("afile"), "is a file, not a directory");
    refused(&tmp.path().join("afile/sub"), "cannot be created: ");
    // A directory where the summary goes: refused at the start, not after the sweep.
    std::fs::create_dir_all(tmp.path().join("d.summary.json")).unwrap();
    refused(
        &tmp.path().join("d"),
        "d.summary.json: is a directory, where the sweep writes its summary",
    );
    assert!(!tmp.path().join("d").exists(), "nothing was written");
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("afile")).unwrap(),
        "mine"
    );
}

#[test]
fn verify_points_from_a_run_directory_to_its_sweep_and_names_a_missing_one_once() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    std::fs::create_dir_all(run.join("sweep")).unwrap();
    std::fs::write(run.join("report.md"), "# report").unwrap();
    for cmd in ["verify", "summary"] {
        let out = trainsweep().arg(cmd).arg(&run).assert().code(2);
        let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
        let sweep = run.join("sweep");
        assert!(
            err.contains("the output of `trainsweep run`")
                && err.contains(&format!("trainsweep {cmd} {}", sweep.display())),
            "{err}"
        );
    }
    let missing = tmp.path().join("nowhere");
    let out = trainsweep().arg("verify").arg(&missing).assert().code(2);
    let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert_eq!(err.matches("nowhere").count(), 1, "{err}");
    assert!(err.contains("no such directory"), "{err}");
}

#[test]
fn spec_errors_name_the_file_line_key_and_value() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (
            "sampler = \"lhs\"\nseed = 1\nsamples = 0\n",
            "bad.toml:3:11: samples = 0 must be at least 1",
        ),
        (
            "sampler = \"lhs\"\nseed = 1\nsamples = \"lots\"\n",
            "bad.toml:3:11: samples = \"lots\" is a string, but samples takes an integer, at least 1",
        ),
        (
            "sampler = \"lhs\"\nsamples = 5\n[bounds]\ntank_radius_m = [0.2, 0.05]\n",
            "bad.toml:4:17: bounds.tank_radius_m = [0.2, 0.05] is reversed",
        ),
        (
            "sampler = \"lhs\"\nsamples = 5\nmaterials = [\"oak\"]\n",
            "bad.toml:3:14: materials: material = \"oak\" is not known; use one of: pvc",
        ),
        (
            "sampler = \"lhs\"\nsamples = 5\nsample_count = 3\n",
            "bad.toml:3:1: unknown field `sample_count`, expected one of",
        ),
        (
            "sampler = \"grid\"\n[grid]\ntank_length_m = 0\ntank_radius_m = 1\n\
             p0_gauge_pa = 1\ngear_radius_m = 1\nstroke_m = 1\npiston_radius_m = 1\n",
            "bad.toml:3:17: grid.tank_length_m = 0 must be at least 1 level",
        ),
    ];
    for (text, want) in cases {
        let spec = write_spec(tmp.path(), "bad", text);
        trainsweep()
            .arg("sweep")
            .arg(&spec)
            .arg("--out")
            .arg(tmp.path().join("never"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains(want));
        assert!(!tmp.path().join("never").exists());
    }
}

#[test]
fn a_sweep_over_ten_billion_designs_needs_yes() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(
        tmp.path(),
        "huge",
        "sampler = \"lhs\"\nsamples = 1000000000\n",
    );
    trainsweep()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(tmp.path().join("never"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "this sweep runs 14,000,000,000 designs",
        ))
        .stderr(predicate::str::contains(
            "pass --yes or set confirm_large = true",
        ));
    assert!(!tmp.path().join("never").exists());
}

#[test]
fn the_table_lists_every_material_and_placement_with_constraint_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), "small", SMALL);
    let out = tmp.path().join("small");
    let assert = trainsweep()
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let stdout = String::from_utf8(assert.get_output().stdout.clone()).unwrap();
    for m in Material::ALL {
        for p in Placement::ALL {
            assert!(
                stdout
                    .lines()
                    .any(|l| l.starts_with(m.name()) && l.contains(p.name())),
                "{m} {p} missing:\n{stdout}"
            );
        }
    }
    for c in Constraint::ALL {
        assert!(stdout.contains(c.name()), "{c} missing");
    }
    assert!(stdout.contains("fastest feasible design"));
    assert!(stdout.contains("small.summary.json"));
    // The progress bar never reaches a pipe: stderr has what the sweep is about to do and its
    // expected size (a progress line only comes after a minute).
    let stderr = String::from_utf8(assert.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("expected output: "), "{stderr}");
    assert!(stderr.contains(" free on "), "{stderr}");
    assert!(
        !stderr.contains('\r') && !stderr.contains("progress:"),
        "{stderr}"
    );
}

#[cfg(unix)]
#[test]
fn a_write_error_stops_the_sweep_and_leaves_no_file_that_looks_complete() {
    let tmp = tempfile::tempdir().unwrap();
    // Bounds around a good galvanized steel design: no pvc design is feasible (its file is a
    // few kB), most galvanized ones are (its file is several hundred kB).
    let spec = write_spec(
        tmp.path(),
        "dense",
        "sampler = \"lhs\"\nsamples = 6000\nmaterials = [\"pvc\", \"galvanized_steel\"]\n\
         placements = [\"behind\"]\n[bounds]\ntank_length_m = [0.288, 0.294]\n\
         tank_radius_m = [0.086, 0.0875]\np0_gauge_pa = [91000, 93000]\n\
         gear_radius_m = [0.0065, 0.0066]\nstroke_m = [0.425, 0.432]\n\
         piston_radius_m = [0.0218, 0.0222]\n[output]\nkeep = \"feasible\"\n",
    );
    let out = tmp.path().join("full");
    let bin = assert_cmd::cargo::cargo_bin("trainsweep");
    // A 100 kB file size limit (dash counts 512-byte blocks): the pvc file fits, the
    // galvanized steel one does not. SIGXFSZ is ignored so that the write fails with EFBIG
    // ("File too large"), as on a full disk, instead of killing the process.
    let output = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 200; exec '{}' sweep '{}' --out '{}' --quiet",
            bin.display(),
            spec.display(),
            out.display()
        ))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("the sweep stopped"), "{stderr}");
    assert!(stderr.to_lowercase().contains("file too large"), "{stderr}");
    let left: Vec<String> = files(&out).into_keys().collect();
    assert_eq!(
        left,
        ["material=pvc/part-00000.parquet"],
        "no temporary file is left"
    );
    let footer = read_footer(&out.join(&left[0])).unwrap();
    assert_eq!(footer.get("trainsweep.index_range"), Some("0..6000"));
    assert!(!tmp.path().join("full.summary.json").exists());
}

/// The storage budget's bytes per row are what a sweep with the default output settings
/// writes (the default zstd level and row groups), within a few percent.
#[test]
fn the_expected_output_is_what_a_default_sweep_writes() {
    use trainsweep::sweep::{estimate, Plan, Spec};
    let tmp = tempfile::tempdir().unwrap();
    let text = "name = \"est\"\nsampler = \"lhs\"\nsamples = 40000\nseed = 3\n";
    let path = write_spec(tmp.path(), "est", text);
    let out = tmp.path().join("est");
    sweep(&path, &out, &[]);
    let spec = Spec::from_toml(&path, text).unwrap();
    let plan = Plan::new(spec, Params::default(), false).unwrap();
    let all: Vec<u64> = (0..plan.chunks()).collect();
    let expected = estimate(&plan, &all).bytes as f64;
    let written: usize = files(&out).values().map(Vec::len).sum();
    let ratio = written as f64 / expected;
    assert!(
        (0.95..=1.05).contains(&ratio),
        "wrote {written} bytes, expected {expected} ({ratio:.3})"
    );
}
