//! Refinement: the pressure root find against a bisection on the kernel, the train's refined optima (feasible, locally
//! proven, deterministic for any thread count) and the `trainsweep refine` command.

mod common;

use std::process::Command;

use trainsweep::refine::{
    self, best_pressure, CandidateSet, CheckOptions, Method, PressureLimit, RefineOptions,
};
use trainsweep::sim::study::halton;
use trainsweep::{
    evaluate, evaluate_many, Constraint, Design, Evaluation, Material, Params, Placement,
    SimOptions, Var,
};

/// Halton designs over the box for one material and placement (pressure included).
fn halton_designs(p: &Params, m: Material, pl: Placement, n: u64, offset: u64) -> Vec<Design> {
    const BASES: [u64; 6] = [2, 3, 5, 7, 11, 13];
    (1..=n)
        .map(|i| {
            let x = std::array::from_fn(|k| {
                let r = p.bounds.get(Var::ALL[k]);
                r.lo + halton(i + offset, BASES[k]) * r.width()
            });
            Design::from_array(x, m, pl)
        })
        .collect()
}

fn admissible(e: &Evaluation) -> bool {
    e.margins.wheel_slip_n >= 0.0 && e.margins.track_end_m >= 0.0
}

#[test]
fn the_pressure_root_find_returns_the_largest_admissible_pressure() {
    let p = Params::default();
    let sim = SimOptions::default();
    let r = p.bounds.p0_gauge_pa;
    let mut limits = [0usize; 4];
    for m in [Material::Pvc, Material::Titanium, Material::StainlessSteel] {
        for d in halton_designs(&p, m, Placement::Behind, 40, 100) {
            let best = best_pressure(
                &trainsweep::refine::Nominal(&p, trainsweep::refine::Ideal),
                &d,
                &sim,
            );
            let at = |p0: f64| {
                let mut dd = d;
                dd.p0_gauge_pa = p0;
                evaluate(&p, &dd, &sim)
            };
            // The reference: plain bisection on admissibility, on the kernel.
            if !admissible(&at(r.lo)) {
                assert!(
                    matches!(best.limit, PressureLimit::Inadmissible(_)),
                    "{d:?}: {:?}",
                    best.limit
                );
                limits[3] += 1;
                continue;
            }
            let reference = if admissible(&at(r.hi)) {
                r.hi
            } else {
                let (mut lo, mut hi) = (r.lo, r.hi);
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if admissible(&at(mid)) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                lo
            };
            assert!(admissible(&best.eval), "{d:?}");
            assert_eq!(best.eval.design.p0_gauge_pa, best.p0_gauge_pa);
            assert!(
                (best.p0_gauge_pa - reference).abs() <= 1e-5,
                "{d:?}: root find {} vs bisection {reference}",
                best.p0_gauge_pa
            );
            assert!(best.p0_gauge_pa <= r.hi && best.p0_gauge_pa >= r.lo);
            if best.p0_gauge_pa < r.hi {
                assert!(!admissible(&at(best.p0_gauge_pa + 1e-4)), "{d:?}");
            }
            limits[match best.limit {
                PressureLimit::UpperBound => 0,
                PressureLimit::WheelSlip => 1,
                PressureLimit::TrackEnd => 2,
                PressureLimit::Inadmissible(_)
                | PressureLimit::Slack
                | PressureLimit::PressureRule => {
                    panic!("{d:?}: {:?} for an admissible design", best.limit)
                }
            }] += 1;
        }
    }
    // The sample exercises the slip limit, the track end and designs with no admissible
    // pressure.
    assert!(
        limits[1] > 0 && limits[2] > 0 && limits[3] > 0,
        "{limits:?}"
    );
}

/// Candidates for a few groups from library evaluations (no sweep).
fn candidate_set(p: &Params, groups: &[(Material, Placement)], n: u64, k: usize) -> CandidateSet {
    let sim = SimOptions::default();
    let mut rows = Vec::new();
    for &(m, pl) in groups {
        let designs = halton_designs(p, m, pl, n, 0);
        let mut out = vec![evaluate(p, &designs[0], &sim); designs.len()];
        evaluate_many(p, &designs, &sim, &mut out);
        rows.extend(out);
    }
    CandidateSet::from_evaluations(
        p,
        rows.into_iter().enumerate().map(|(i, e)| (i as u64, e)),
        k,
    )
}

/// `refine_with` on the nominal model of `p`, without the handout's recipe.
fn nominal(p: &Params, set: &CandidateSet, opts: &RefineOptions) -> refine::RefineReport {
    refine::refine_with(
        &refine::Nominal(p, refine::Ideal),
        set,
        opts,
        &trainsweep::Quiet,
    )
    .unwrap()
}

#[test]
fn every_refined_optimum_is_feasible_and_passes_the_local_check() {
    let p = Params::default();
    let groups = [
        (Material::StainlessSteel, Placement::Behind),
        (Material::Titanium, Placement::Underneath),
        (Material::Pvc, Placement::Underneath),
    ];
    let set = candidate_set(&p, &groups, 2000, 4);
    let opts = RefineOptions::default();
    let report = nominal(&p, &set, &opts);
    assert_eq!(report.groups.len(), 3);
    for g in &report.groups {
        if g.material == Material::Pvc {
            // A PVC tank under the piston is too light to carry the drive without slipping.
            assert!(
                g.best.is_none() && g.closest_miss.is_some(),
                "{:?}",
                g.t_finish_s()
            );
            continue;
        }
        let e = g.optimum().expect("a feasible optimum");
        assert!(e.feasible(), "{:?}", e.violations.names());
        for c in Constraint::ALL {
            let m = e.margins.get(c);
            assert!(
                if c == Constraint::Gear {
                    m > 0.0
                } else {
                    m >= 0.0
                },
                "{c}: {m}"
            );
        }
        let check = g.check.expect("the optimum was checked");
        assert!(check.samples >= 100_000 && check.feasible > 0, "{check:?}");
        assert!(check.passed, "{check:?}");
        assert!(check.gain_s <= 1e-6);
        let reduced = g.reduced_check.expect("the reduced check ran");
        assert!(reduced.passed && reduced.feasible > 0, "{reduced:?}");
        // The track end and wheel slip bind at every optimum of this model.
        assert!(g
            .active
            .contains(&refine::Active::Constraint(Constraint::TrackEnd)));
        assert!(g
            .active
            .contains(&refine::Active::Constraint(Constraint::WheelSlip)));
    }
    // The fastest stainless steel train beats the handout's competitive 5.6 s.
    let ss = report
        .groups
        .iter()
        .find(|g| g.material == Material::StainlessSteel)
        .and_then(|g| g.t_finish_s())
        .unwrap();
    assert!(ss < 5.52, "{ss}");
}

#[test]
fn results_are_the_same_for_any_number_of_threads() {
    let p = Params::default();
    let set = candidate_set(
        &p,
        &[
            (Material::Copper, Placement::Behind),
            (Material::Aluminum6061, Placement::Underneath),
        ],
        500,
        3,
    );
    let opts = RefineOptions {
        check: CheckOptions {
            samples: 5_000,
            ..CheckOptions::default()
        },
        ..RefineOptions::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| nominal(&p, &set, &opts))
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn the_penalty_method_ends_feasible_after_stepping_inside() {
    let p = Params::default();
    let set = candidate_set(&p, &[(Material::Copper, Placement::Behind)], 500, 2);
    let opts = RefineOptions {
        method: Method::Penalty,
        check: CheckOptions {
            samples: 2_000,
            ..CheckOptions::default()
        },
        ..RefineOptions::default()
    };
    let report = nominal(&p, &set, &opts);
    for r in &report.groups[0].refined {
        if let Some(t) = r.t_feasible() {
            assert!(t < 5.6, "{t}");
        }
    }
    assert!(report.groups[0].optimum().unwrap().feasible());
}

fn trainsweep(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trainsweep"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn a_missing_dataset_is_an_error_that_says_how_to_make_one() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nothing-here");
    let out = trainsweep(&["refine", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        err.trim_end(),
        format!(
            "error: {}: the dataset directory does not exist; make a dataset with `trainsweep \
             sweep sweeps/default.toml` (it writes out/default) and pass its directory",
            missing.display()
        )
    );
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = trainsweep(&["refine", empty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("holds no Parquet files")
            && err.contains("trainsweep sweep sweeps/default.toml"),
        "{err}"
    );
}

#[test]
fn refine_polishes_a_real_sweep_into_json_tables_and_files() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("smoke");
    let out_dir = dir.path().join("refine");
    common::smoke_sweep(&data);
    let out = trainsweep(&[
        "refine",
        data.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--top",
        "2",
        "--check-samples",
        "2000",
        "--reduced-check-samples",
        "200",
        "--json",
        "--quiet",
    ]);
    assert!(
        out.status.code() == Some(0) || out.status.code() == Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let groups = json.as_array().expect("an array");
    assert_eq!(groups.len(), 14, "every material and placement");
    let mut winners = 0;
    for g in groups {
        for key in [
            "material",
            "placement",
            "t_finish_s",
            "margins",
            "active",
            "check",
        ] {
            assert!(g.get(key).is_some(), "{key} in {g}");
        }
        for var in Var::ALL {
            assert!(g[var.name()].is_f64(), "{} in {g}", var.name());
        }
        if g["result"] == "optimum" {
            assert_eq!(g["feasible"], true);
            for (name, m) in g["margins"].as_object().unwrap() {
                assert!(m.as_f64().unwrap() >= 0.0, "{name} in {g}");
            }
        }
        if g["winner"] == true {
            winners += 1;
            // The handout's "competitive train" finishes in about 5.6 s.
            assert!(g["t_finish_s"].as_f64().unwrap() < 5.6, "{g}");
        }
    }
    assert_eq!(winners, 1);
    for f in [
        "report.txt",
        "optima.json",
        "refine.json",
        "candidates.csv",
        "winner.png",
        "winner.svg",
        "winner_trajectory.csv",
        "winner.toml",
    ] {
        assert!(out_dir.join(f).is_file(), "{f}");
    }
    let png = std::fs::read(out_dir.join("winner.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    let csv = std::fs::read_to_string(out_dir.join("candidates.csv")).unwrap();
    assert!(csv.starts_with("material,placement,candidate,start,"));
    let report = std::fs::read_to_string(out_dir.join("report.txt")).unwrap();
    assert!(
        report.contains("handout recipe (flat 100 s penalty)"),
        "{report}"
    );
    assert!(report.contains("total mass of train"));
}

#[test]
fn refine_and_robust_refuse_an_incomplete_dataset_naming_its_chunks_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("smoke");
    common::smoke_sweep(&data);
    // A shard still running: one chunk of copper is not there yet.
    let copper = data.join("material=copper");
    let mut parts: Vec<_> = std::fs::read_dir(&copper)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    parts.sort();
    let gone = parts[0].clone();
    std::fs::remove_file(&gone).unwrap();
    let gone_name = format!(
        "material=copper/{}",
        gone.file_name().unwrap().to_str().unwrap()
    );
    let out_dir = dir.path().join("refine");
    let light = [
        "--top",
        "2",
        "--check-samples",
        "2000",
        "--reduced-check-samples",
        "200",
    ];
    for stage in ["refine", "robust"] {
        let mut args = vec![
            stage,
            data.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ];
        args.extend(&light[..4]);
        args.push("--quiet");
        let out = trainsweep(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stage}: {err}");
        for word in [
            "the dataset is incomplete",
            &gone_name,
            "copper/behind",
            "copper/underneath",
            "--allow-incomplete",
            "trainsweep verify",
        ] {
            assert!(err.contains(word), "{stage}: {word:?} in {err}");
        }
        assert!(
            !err.contains("pvc/"),
            "only the groups of the missing chunk: {err}"
        );
        assert!(!out_dir.exists(), "{stage} wrote nothing");
    }
    // Allowed: it runs on what is there, warns, and its report says so.
    let mut args = vec![
        "refine",
        data.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ];
    args.extend(&light);
    args.extend(["--quiet", "--allow-incomplete"]);
    let out = trainsweep(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(matches!(out.status.code(), Some(0 | 1)), "{err}");
    assert!(
        err.contains("warning:") && err.contains(&gone_name),
        "{err}"
    );
    let report = std::fs::read_to_string(out_dir.join("report.txt")).unwrap();
    assert!(
        report.starts_with("WARNING: refined from an incomplete dataset"),
        "{report}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("refine.json")).unwrap()).unwrap();
    assert_eq!(json["incomplete"]["missing"][0], gone_name.as_str());
}

/// SIGINT while `refine` computes stops it cleanly between kernel batches: exit 130, the
/// message says so, and `--out` is not created.
#[cfg(unix)]
#[test]
fn sigint_stops_refine_cleanly_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("smoke");
    common::smoke_sweep(&data);
    let out_dir = dir.path().join("refine");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_trainsweep"));
    cmd.args(["refine", data.to_str().unwrap(), "--top", "4", "--out"])
        .arg(&out_dir);
    let (code, seen) = common::sigint_on_line(&mut cmd, " candidates for ");
    assert_eq!(code, Some(130), "{seen}");
    assert!(
        seen.contains("error: stopped by SIGINT before the stage finished; it wrote nothing"),
        "{seen}"
    );
    assert!(!out_dir.exists(), "nothing written: {seen}");
}
