//! Robust design: the worst-corner claims against dense sampling of the uncertainty box, a
//! case with a known robust optimum, every reported robust design re-simulated at its corners
//! and by Monte Carlo, determinism for any thread count, and the `trainsweep robust` command.

mod common;

use std::process::Command;

use trainsweep::refine::CandidateSet;
use trainsweep::refine::{self, best_pressure, CheckOptions, RefineOptions};
use trainsweep::robust::{self, monte_carlo, Corner, RobustModel, Uncertainty, PSI_PA};
use trainsweep::sim::study::halton;
use trainsweep::{
    evaluate, evaluate_many, Constraint, Design, Material, Params, Placement, SimOptions, Status,
    Var,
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

/// Light options for tests: small local checks, no handout.
fn light(samples: usize) -> RefineOptions {
    RefineOptions {
        check: CheckOptions {
            samples,
            reduced_samples: 256,
            ..CheckOptions::default()
        },
        ..RefineOptions::default()
    }
}

/// A box with every error non-zero.
fn full_box() -> Uncertainty {
    Uncertainty {
        gauge_error_pa: 1.5 * PSI_PA,
        rolling_resistance_rel: 0.2,
        drag_rel: 0.2,
        friction_rel: 0.1,
    }
}

#[test]
fn the_worst_corners_bound_every_constraint_over_a_dense_sample_of_the_box() {
    // Many designs of every material and placement, each with its setting inside the setting
    // range; for each, a 5 x 5 x 5 x 5 grid of the box (pressure, C_r, C_d, mu_s) plus 400
    // Halton points. No sample may be worse than its constraint's corner.
    let p = Params::default();
    let sim = SimOptions::default();
    let unc = full_box();
    let model = RobustModel::new(&p, unc).unwrap();
    let setting = unc.setting_range(&p);
    let mut designs = Vec::new();
    for (j, m) in Material::ALL.into_iter().enumerate() {
        for pl in Placement::ALL {
            for mut d in halton_designs(&p, m, pl, 6, 40 * j as u64) {
                // Most Halton designs never start or slip at once; bring the pressure down to
                // where the interesting ones live, inside the setting range.
                let best = best_pressure(
                    &trainsweep::refine::Nominal(&p, trainsweep::refine::Ideal),
                    &d,
                    &sim,
                )
                .p0_gauge_pa;
                d.p0_gauge_pa = best.clamp(setting.lo, setting.hi);
                designs.push(d);
            }
        }
    }
    let mut points: Vec<[f64; 4]> = Vec::new();
    let g = [-1.0, -0.5, 0.0, 0.5, 1.0];
    for a in g {
        for b in g {
            for c in g {
                for e in g {
                    points.push([a, b, c, e]);
                }
            }
        }
    }
    for i in 1..=400u64 {
        points.push([2, 3, 5, 7].map(|b| 2.0 * halton(i, b) - 1.0));
    }
    let (mut finishing, mut checked) = (0usize, 0usize);
    for d in &designs {
        let c = model.corners(d, &sim);
        for s in &points {
            let q = unc.params_at(&p, s[1], s[2], s[3]);
            let mut x = *d;
            x.p0_gauge_pa = d.p0_gauge_pa + unc.gauge_error_pa * s[0];
            let e = evaluate(&q, &x, &sim);
            checked += 1;
            let tol = 1e-7;
            assert!(
                e.margins.finish_m >= c.slow.margins.finish_m - tol,
                "finish: {d:?} {s:?}: {} < {}",
                e.margins.finish_m,
                c.slow.margins.finish_m
            );
            assert!(
                e.margins.track_end_m >= c.far.margins.track_end_m - tol,
                "track end: {d:?} {s:?}: {} < {}",
                e.margins.track_end_m,
                c.far.margins.track_end_m
            );
            assert!(
                e.margins.wheel_slip_n >= c.slip.margins.wheel_slip_n - tol,
                "wheel slip: {d:?} {s:?}: {} < {}",
                e.margins.wheel_slip_n,
                c.slip.margins.wheel_slip_n
            );
            if c.slow.outcome.status == Status::Ok {
                assert_eq!(e.outcome.status, Status::Ok, "{d:?} {s:?}");
            }
            if let (Some(t), Some(t_worst)) = (e.outcome.t_finish_s, c.slow.outcome.t_finish_s) {
                finishing += 1;
                assert!(
                    t <= t_worst + 1e-7,
                    "t_finish: {d:?} {s:?}: {t} > {t_worst}"
                );
            }
            // Every geometric margin is the design's own, whatever the box.
            for k in [Constraint::Height, Constraint::Width, Constraint::Length] {
                assert_eq!(e.margins.get(k), c.slow.margins.get(k));
            }
        }
    }
    assert_eq!(designs.len(), 84);
    assert!(
        checked > 84 * 1000 && finishing > checked / 4,
        "{finishing} of {checked}"
    );
}

#[test]
fn without_any_error_the_robust_optimum_is_the_nominal_optimum() {
    let p = Params::default();
    let set = candidate_set(&p, &[(Material::Titanium, Placement::Behind)], 800, 4);
    let opts = light(5_000);
    let zero = Uncertainty {
        gauge_error_pa: 0.0,
        ..Uncertainty::default()
    };
    let nominal = refine::refine_with(
        &refine::Nominal(&p, refine::Ideal),
        &set,
        &opts,
        &trainsweep::Quiet,
    )
    .unwrap();
    let robust = robust::robust_refine(&p, &set, zero, &opts, None, &trainsweep::Quiet).unwrap();
    let tn = nominal.groups[0].t_finish_s().unwrap();
    let tr = robust.groups[0].worst_t_finish_s().unwrap();
    assert!((tn - tr).abs() < 1e-9, "{tn} vs {tr}");
    let o = robust.groups[0].optimum.unwrap();
    assert_eq!(o.nominal_t_finish_s(), o.worst_t_finish_s());
}

#[test]
fn a_train_with_pinned_geometry_is_set_one_gauge_error_below_its_best_pressure() {
    // Every variable but the pressure pinned: the robust optimum is known in closed form. The
    // band top is the nominal best pressure p* (exact coefficients: the far and slip corners are
    // nominal), so the setting is p* - E and the worst case is the run at p* - 2 E.
    let mut p = Params::default();
    let sim = SimOptions::default();
    let unc = Uncertainty::default();
    let e = unc.gauge_error_pa;
    // A short stroke keeps the best pressure well above the band's width.
    let d = [0.3, 0.2, 0.15, 0.12, 0.1]
        .into_iter()
        .map(|stroke| {
            let mut d = Design::TABLE4;
            (d.tank_radius_m, d.gear_radius_m, d.stroke_m) = (0.095, 0.003, stroke);
            d
        })
        .find(|d| {
            best_pressure(
                &trainsweep::refine::Nominal(&p, trainsweep::refine::Ideal),
                d,
                &sim,
            )
            .p0_gauge_pa
                > p.bounds.p0_gauge_pa.lo + 3.0 * e
        })
        .expect("a short enough stroke");
    for var in Var::ALL {
        if var != Var::P0Gauge {
            let x = d.get(var);
            *p.bounds.get_mut(var) = trainsweep::model::Range::new(x, x);
        }
    }
    let best = best_pressure(
        &trainsweep::refine::Nominal(&p, trainsweep::refine::Ideal),
        &d,
        &sim,
    );
    assert!(
        best.p0_gauge_pa - 2.0 * e > p.bounds.p0_gauge_pa.lo,
        "{best:?}"
    );
    let set = CandidateSet::from_evaluations(&p, [(0, evaluate(&p, &d, &sim))], 1);
    let opts = RefineOptions {
        explore: Some(0),
        cross_seeds: Some(0),
        ..light(2_000)
    };
    let r = robust::robust_refine(&p, &set, unc, &opts, None, &trainsweep::Quiet).unwrap();
    let o = r.groups[0].optimum.expect("robust");
    assert!(
        (o.setting_pa() - (best.p0_gauge_pa - e)).abs() < 1e-4,
        "{} vs {}",
        o.setting_pa(),
        best.p0_gauge_pa - e
    );
    let mut low = d;
    low.p0_gauge_pa = best.p0_gauge_pa - 2.0 * e;
    let t_low = evaluate(&p, &low, &sim).outcome.t_finish_s.unwrap();
    assert!((o.worst_t_finish_s().unwrap() - t_low).abs() < 1e-6);
    assert!(o.worst_t_finish_s().unwrap() > best.eval.outcome.t_finish_s.unwrap());
}

#[test]
fn every_robust_optimum_holds_at_its_corners_and_in_every_monte_carlo_draw() {
    let p = Params::default();
    let sim = SimOptions::default();
    let groups = [
        (Material::GalvanizedSteel, Placement::Behind),
        (Material::Titanium, Placement::Behind),
        (Material::Pvc, Placement::Underneath),
    ];
    let set = candidate_set(&p, &groups, 1000, 4);
    let unc = Uncertainty {
        rolling_resistance_rel: 0.03,
        drag_rel: 0.05,
        friction_rel: 0.02,
        ..Uncertainty::default()
    };
    let report =
        robust::robust_refine(&p, &set, unc, &light(5_000), None, &trainsweep::Quiet).unwrap();
    let mut robust_found = 0;
    for g in &report.groups {
        let Some(o) = g.optimum else {
            // A PVC tank under the piston slips even nominally.
            assert_eq!(g.material, Material::Pvc);
            assert!(g.closest_miss.is_some());
            continue;
        };
        robust_found += 1;
        assert!(g.check_passed(), "{:?}", g.refine.check);
        let d = o.eval.design;
        let band = unc.band(d.p0_gauge_pa);
        assert!(p.bounds.p0_gauge_pa.lo <= band.lo && band.hi <= p.bounds.p0_gauge_pa.hi);
        // Re-simulated from scratch at each corner: every rule holds.
        for c in Corner::ALL {
            let mut x = d;
            x.p0_gauge_pa = unc.corner_pressure(c, d.p0_gauge_pa);
            let e = evaluate(&unc.corner_params(&p, c), &x, &sim);
            assert!(e.feasible(), "{c:?}: {:?}", e.violations.names());
        }
        let mc = monte_carlo(&p, &d, &unc, 20_000, 3, &sim);
        assert_eq!(mc.legal, mc.draws, "{mc:?}");
        assert_eq!(mc.outside_table2, 0);
        // Its worst case is the slowest legal draw, to within the draws' reach of the corner.
        let worst = o.worst_t_finish_s().unwrap();
        assert!(mc.t_finish_max_s.unwrap() <= worst + 1e-9);
        assert!(
            worst - mc.t_finish_max_s.unwrap() < 0.05 * (worst - o.nominal_t_finish_s().unwrap())
        );
    }
    assert_eq!(robust_found, 2);
    // The nominal optimum of the same group is not robust: some draws break a rule.
    let nominal = refine::refine_with(
        &refine::Nominal(&p, refine::Ideal),
        &set,
        &light(2_000),
        &trainsweep::Quiet,
    )
    .unwrap();
    let galvanized = |g: &&refine::GroupResult| g.material == Material::GalvanizedSteel;
    let n = nominal.groups.iter().find(galvanized).unwrap();
    let n = n.optimum().unwrap().design;
    let mc = monte_carlo(&p, &n, &unc, 20_000, 3, &sim);
    assert!(mc.share < 0.9, "{mc:?}");
}

#[test]
fn robust_results_are_the_same_for_any_number_of_threads() {
    let p = Params::default();
    let set = candidate_set(&p, &[(Material::Copper, Placement::Behind)], 400, 3);
    let unc = Uncertainty {
        rolling_resistance_rel: 0.05,
        ..Uncertainty::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let r = robust::robust_refine(&p, &set, unc, &light(3_000), None, &trainsweep::Quiet)
                .unwrap();
            let d = r.groups[0].optimum.unwrap().eval.design;
            let mc = monte_carlo(&p, &d, &unc, 5_000, 1, &SimOptions::default());
            (r, mc)
        })
    };
    assert_eq!(run(1), run(2));
}

fn trainsweep(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trainsweep"))
        .args(args)
        .output()
        .expect("run trainsweep")
}

#[test]
fn a_gauge_error_wider_than_the_pressure_range_is_refused_with_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("smoke");
    common::smoke_sweep(&data);
    let res = dir.path().join("robust");
    let out = trainsweep(&[
        "robust",
        data.to_str().unwrap(),
        "--gauge-psi",
        "12",
        "--out",
        res.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "--gauge-psi = 12: the band P_set ± E must fit inside Table 2's pressure range"
        ) && err.contains("pass e.g. --gauge-psi 1"),
        "{err}"
    );
    assert!(!res.exists(), "nothing may be written on bad input");

    // A real run on the smoke sweep, kept small: JSON with the shape.
    let out = trainsweep(&[
        "robust",
        data.to_str().unwrap(),
        "--top",
        "3",
        "--check-samples",
        "2000",
        "--draws",
        "2000",
        "--no-trade-off",
        "--json",
        "--quiet",
        "--out",
        res.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 14);
    let winners: Vec<&serde_json::Value> = arr.iter().filter(|g| g["winner"] == true).collect();
    assert_eq!(winners.len(), 1);
    let w = winners[0];
    assert_eq!(w["result"], "robust optimum");
    for key in [
        "material",
        "placement",
        "worst_t_finish_s",
        "nominal_t_finish_s",
        "tank_length_m",
        "tank_radius_m",
        "p0_gauge_pa",
        "gear_radius_m",
        "stroke_m",
        "piston_radius_m",
        "p0_band_pa",
        "worst_margins",
        "uncertainty",
    ] {
        assert!(!w[key].is_null(), "{key} missing in {w}");
    }
    let band = w["p0_band_pa"].as_array().unwrap();
    let set = w["p0_gauge_pa"].as_f64().unwrap();
    assert!((band[1].as_f64().unwrap() - set - PSI_PA).abs() < 1e-6);
    assert!(w["worst_t_finish_s"].as_f64() > w["nominal_t_finish_s"].as_f64());
    for (_, m) in w["worst_margins"].as_object().unwrap() {
        assert!(m.as_f64().unwrap() >= 0.0, "{w}");
    }
    assert!(arr
        .iter()
        .any(|g| g["result"] == "no robust design" && !g["closest_miss"].is_null()));
    for f in [
        "report.txt",
        "robust.json",
        "study.json",
        "winner.toml",
        "winner.png",
        "winner.svg",
    ] {
        assert!(res.join(f).is_file(), "{f}");
    }
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(res.join("study.json")).unwrap()).unwrap();
    assert_eq!(study["monte_carlo"]["robust_winner"]["legal"], 2000);
    assert!(study["robust_realistic"]["worst_t_finish_s"]
        .as_f64()
        .is_some());
}
