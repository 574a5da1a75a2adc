//! Design of experiments through the real binary: a Sobol sweep, and a sweep of a design table
//! (design_id carried into every row, errors naming file, row and column, out-of-bounds rows,
//! a changed table refused on resume, verify).

use std::path::{Path, PathBuf};

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int64Type, Int8Type, UInt64Type};
use arrow_array::{Array, RecordBatch, StringArray};
use assert_cmd::Command;
use trainsweep::sample::Sobol;
use trainsweep::store::read_dataset;
use trainsweep::{evaluate, Bounds, Design, Params, SimOptions, Var};

fn trainsweep() -> Command {
    Command::cargo_bin("trainsweep").unwrap()
}

const HEAD: &str = "tank_length_m,tank_radius_m,p0_gauge_pa,gear_radius_m,stroke_m,piston_radius_m";

/// A table of `n` designs spread over Table 2 (a Sobol sequence), with design ids 1000 + row
/// in the first column and a text column that is ignored.
fn table(dir: &Path, n: u64) -> PathBuf {
    let s = Sobol::new(n, 9, &Bounds::default());
    let mut text = format!("design_id,label,{HEAD}\n");
    for j in 0..n {
        let x = s.point(j);
        let cells: Vec<String> = x.iter().map(|v| format!("{v:?}")).collect();
        text.push_str(&format!("{},\"row {j}\",{}\n", 1000 + j, cells.join(",")));
    }
    let p = dir.join("designs.csv");
    std::fs::write(&p, text).unwrap();
    p
}

fn placement(batch: &RecordBatch, i: usize) -> String {
    let col = batch.column_by_name("placement").unwrap();
    if let Some(s) = col.as_any().downcast_ref::<StringArray>() {
        return s.value(i).to_string();
    }
    let d = col.as_dictionary::<Int8Type>();
    let names = d.values().as_any().downcast_ref::<StringArray>().unwrap();
    names.value(d.keys().value(i) as usize).to_string()
}

fn spec(dir: &Path, extra: &str) -> PathBuf {
    let p = dir.join("table.toml");
    std::fs::write(
        &p,
        format!(
            "sampler = \"table\"\ndesigns = \"designs.csv\"\nmaterials = [\"copper\", \"pvc\"]\n\
             {extra}[output]\nchunk_rows = 100\n"
        ),
    )
    .unwrap();
    p
}

#[test]
fn a_sobol_sweep_of_a_power_of_two_fills_every_stratum_of_every_variable() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("sobol.toml");
    std::fs::write(
        &p,
        "sampler = \"sobol\"\nsamples = 1024\nseed = 4\nmaterials = [\"titanium\"]\n\
         placements = [\"behind\"]\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    trainsweep()
        .args(["sweep", p.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .success();
    let data = read_dataset(&out).unwrap();
    let b = Bounds::default();
    for var in Var::ALL {
        let r = b.get(var);
        let mut hit = vec![false; 1024];
        for (_, batch) in &data {
            for x in batch
                .column_by_name(var.name())
                .unwrap()
                .as_primitive::<Float64Type>()
                .values()
            {
                let k = ((x - r.lo) / (r.hi - r.lo) * 1024.0).floor() as usize;
                assert!(!hit[k], "{}: stratum {k} twice", var.name());
                hit[k] = true;
            }
        }
        assert!(hit.iter().all(|&h| h), "{}", var.name());
    }
    // the rows are the sampler's points
    let s = Sobol::new(1024, 4, &b);
    let (_, batch) = &data[0];
    let ids = batch
        .column_by_name("sample_id")
        .unwrap()
        .as_primitive::<UInt64Type>()
        .values();
    let p0 = batch
        .column_by_name("p0_gauge_pa")
        .unwrap()
        .as_primitive::<Float64Type>()
        .values();
    for (i, &j) in ids.iter().enumerate().take(50) {
        assert_eq!(p0[i], s.point(j)[2]);
    }
}

#[test]
fn a_table_sweep_evaluates_every_row_and_carries_its_design_id() {
    let dir = tempfile::tempdir().unwrap();
    table(dir.path(), 300);
    let spec = spec(dir.path(), "");
    let out = dir.path().join("out");
    trainsweep()
        .args(["sweep", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .assert()
        .success();
    let params = Params::default();
    let sim = SimOptions::default();
    let s = Sobol::new(300, 9, &Bounds::default());
    let mut rows = 0;
    for (material, batch) in read_dataset(&out).unwrap() {
        rows += batch.num_rows();
        let names: Vec<String> = batch
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        assert_eq!(names[..3], ["sample_id", "design_id", "placement"]);
        assert!(!names.iter().any(|n| n == "label"), "{names:?}");
        let ids = batch
            .column_by_name("sample_id")
            .unwrap()
            .as_primitive::<UInt64Type>()
            .values()
            .to_vec();
        let design_ids = batch
            .column_by_name("design_id")
            .unwrap()
            .as_primitive::<Int64Type>()
            .values()
            .to_vec();
        let t = batch
            .column_by_name("t_finish_s")
            .unwrap()
            .as_primitive::<Float64Type>();
        for (i, (&j, &d)) in ids.iter().zip(&design_ids).enumerate() {
            assert_eq!(d, 1000 + j as i64);
            if i % 37 == 0 {
                let p = placement(&batch, i);
                let design = Design::from_array(s.point(j), material, p.parse().unwrap());
                let e = evaluate(&params, &design, &sim);
                assert_eq!(t.is_valid(i).then(|| t.value(i)), e.outcome.t_finish_s);
            }
        }
    }
    assert_eq!(rows, 300 * 2 * 2);
    trainsweep().args(["verify"]).arg(&out).assert().success();
    let canon = trainsweep()
        .args(["verify", "--print-spec"])
        .arg(&out)
        .output()
        .unwrap();
    let canon = String::from_utf8(canon.stdout).unwrap();
    assert!(canon.contains("designs_hash = \"fnv64w:"), "{canon}");
    assert!(canon.contains("design_id = true"), "{canon}");
}

#[test]
fn bad_tables_are_refused_naming_the_file_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let spec = spec(dir.path(), "");
    let csv = dir.path().join("designs.csv");
    let run = |text: &str, extra: &[&str]| {
        std::fs::write(&csv, text).unwrap();
        let out = dir.path().join("out");
        let _ = std::fs::remove_dir_all(&out);
        let o = trainsweep()
            .args(["sweep", spec.to_str().unwrap(), "--quiet", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).to_string(),
            out,
        )
    };
    let (code, err, out) = run(
        &format!("{HEAD}\n0.25,0.1,1e5,0.005,0.3,0.03\n0.25,0.1,1e5,0.005,0.3,bad\n"),
        &[],
    );
    assert_eq!(code, Some(2));
    assert!(
        err.contains(
            "designs.csv: line 3 (design row 1), column piston_radius_m: \"bad\" is not a number"
        ),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written");
    let (code, err, _) = run("tank_length_m\n0.25\n", &[]);
    assert_eq!(code, Some(2));
    assert!(err.contains("column tank_radius_m is missing"), "{err}");
    let far = format!("{HEAD}\n0.25,0.1,1e5,0.005,0.3,0.03\n0.25,0.1,3e5,0.005,0.3,0.03\n");
    let (code, err, out) = run(&far, &[]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains(
            "line 3 (design row 1), column p0_gauge_pa: 300000 is outside the sweep's range"
        ),
        "{err}"
    );
    assert!(!out.exists());
    // with the flag the row is evaluated and flagged by the bounds constraint
    let (code, err, out) = run(&far, &["--allow-out-of-bounds"]);
    assert_eq!(code, Some(0), "{err}");
    for (_, batch) in read_dataset(&out).unwrap() {
        let m = batch
            .column_by_name("margin_bounds")
            .unwrap()
            .as_primitive::<Float64Type>()
            .values()
            .to_vec();
        let ids = batch
            .column_by_name("sample_id")
            .unwrap()
            .as_primitive::<UInt64Type>()
            .values()
            .to_vec();
        for (id, m) in ids.iter().zip(m) {
            assert_eq!(m < 0.0, *id == 1, "row {id}: margin_bounds {m}");
        }
    }
}

#[test]
fn a_changed_table_is_refused_on_resume() {
    let dir = tempfile::tempdir().unwrap();
    let csv = table(dir.path(), 120);
    let spec = spec(dir.path(), "");
    let out = dir.path().join("out");
    let sweep = |extra: &[&str]| {
        trainsweep()
            .args(["sweep", spec.to_str().unwrap(), "--quiet", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    assert!(sweep(&[]).status.success());
    assert!(sweep(&["--resume"]).status.success());
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, text.replacen("1000,", "1000 ,", 1)).unwrap();
    let o = sweep(&["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("designs_hash: \"fnv64w:"), "{err}");
}
