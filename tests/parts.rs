//! The realistic train: catalogue parsing and its error messages, the search against hand
//! reasoning and a brute-force grid, the robustness window against the kernel, the parts list,
//! and the `trainsweep parts` command.

use std::f64::consts::PI;
use std::path::Path;

use trainsweep::model::Constraint;
use trainsweep::parts::{
    realistic_search, search, Assembly, Catalogue, PartsList, RobustnessOptions, SearchOptions,
    PSI_PA,
};
use trainsweep::refine::PressureLimit;
use trainsweep::{Material, Params, Placement};

const INCH: f64 = 0.0254;

fn toml_err(text: &str) -> String {
    Catalogue::from_toml(Path::new("parts.toml"), text)
        .unwrap_err()
        .to_string()
}

fn csv_err(text: &str) -> String {
    Catalogue::from_csv(Path::new("parts.csv"), text)
        .unwrap_err()
        .to_string()
}

const ONE_TUBE: &str = "\
# a comment line
[[tube]]
material = \"stainless\"
outer_diameter_in = 6.625
wall_in = 0.109
max_length_ft = 20
source = \"ASME B36.19M Schedule 5S\"
";

#[test]
fn a_bad_field_value_is_reported_with_the_file_line_column_and_field() {
    let msg = toml_err(&ONE_TUBE.replace("wall_in = 0.109", "wall_in = 0"));
    assert_eq!(
        msg,
        "parts.toml:5:11: tube.wall_in = 0: must be a finite number greater than 0"
    );
    let msg = toml_err(&ONE_TUBE.replace("\"stainless\"", "\"wood\""));
    assert!(
        msg.starts_with("parts.toml:3:12: tube.material: material = \"wood\" is not known"),
        "{msg}"
    );
}

#[test]
fn a_missing_field_is_reported_at_the_line_of_its_entry() {
    let msg = toml_err(&ONE_TUBE.replace("source = \"ASME B36.19M Schedule 5S\"\n", ""));
    assert_eq!(
        msg,
        "parts.toml:2:1: tube entry is missing `source`; name the standard the size comes \
         from, or write \"vendor catalogue (estimate)\""
    );
    let msg = toml_err(&ONE_TUBE.replace("wall_in = 0.109\n", ""));
    assert_eq!(
        msg,
        "parts.toml:2:1: tube entry is missing the wall thickness (`wall_mm` or `wall_in`)"
    );
}

#[test]
fn an_unknown_key_is_reported_with_its_line_and_the_allowed_keys() {
    let msg = toml_err(&ONE_TUBE.replace("wall_in", "wal_in"));
    assert!(
        msg.starts_with("parts.toml:5:10: unknown field `wal_in` in a tube entry; expected one of: designation, material,"),
        "{msg}"
    );
    let msg = toml_err("[[gear]]\nteeth = 12\n");
    assert!(
        msg.starts_with("parts.toml:1:3: unknown table `gear`; a catalogue holds arrays of tables named tube, cylinder, pinion, rack"),
        "{msg}"
    );
}

#[test]
fn a_toml_syntax_error_names_its_line() {
    let msg = toml_err("[[tube]]\nmaterial = \n");
    assert!(msg.starts_with("parts.toml:2:"), "{msg}");
}

#[test]
fn csv_errors_name_the_line_column_and_field() {
    let header = "kind,material,outer_diameter_in,wall_in,max_length_ft,stroke_mm,source\n";
    let ok = "tube,pvc,4.5,0.237,20,,ASTM D1785\n";
    assert!(Catalogue::from_csv(Path::new("parts.csv"), &format!("{header}{ok}")).is_ok());
    // A bad number on line 3, column of the wall cell.
    let msg = csv_err(&format!("{header}{ok}tube,pvc,4.5,thin,20,,ASTM D1785\n"));
    assert_eq!(msg, "parts.csv:3:14: tube.wall_in = thin: not a number; give a number greater than 0, in inches");
    // A cell in a column that does not belong to the kind is an unknown field.
    let msg = csv_err(&format!("{header}tube,pvc,4.5,0.237,20,100,ASTM D1785\n"));
    assert!(
        msg.starts_with("parts.csv:2:23: unknown field `stroke_mm` in a tube entry"),
        "{msg}"
    );
    // An empty required cell is a missing field, at the row's line.
    let msg = csv_err(&format!("{header}tube,pvc,4.5,0.237,20,,\n"));
    assert!(
        msg.starts_with("parts.csv:2:1: tube entry is missing `source`"),
        "{msg}"
    );
    // Too many cells.
    let msg = csv_err(&format!("{header}tube,pvc,4.5,0.237,20,,ASTM, D1785\n"));
    assert!(
        msg.starts_with("parts.csv:2:29: 8 cells but the header names 7 columns"),
        "{msg}"
    );
    // No kind column.
    let msg = csv_err("material,source\npvc,x\n");
    assert!(
        msg.starts_with("parts.csv:1:1: the header has no `kind` column"),
        "{msg}"
    );
}

#[test]
fn a_catalogue_file_is_read_as_csv_or_toml_by_its_extension() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("c.csv");
    std::fs::write(
        &csv,
        "kind,module_mm,teeth,length_mm,source\n\
         pinion,0.5,12;20,,ISO 54\n\
         rack,0.5,,500,ISO 54\n",
    )
    .unwrap();
    let cat = Catalogue::from_file(&csv).unwrap();
    assert_eq!((cat.pinions.len(), cat.racks.len()), (2, 1));
    assert_eq!(cat.origin, csv.display().to_string());
    let toml = dir.path().join("c.toml");
    std::fs::write(&toml, ONE_TUBE).unwrap();
    assert_eq!(Catalogue::from_file(&toml).unwrap().tubes.len(), 1);
    let missing = dir.path().join("nope.toml");
    let msg = Catalogue::from_file(&missing).unwrap_err().to_string();
    assert!(msg.starts_with(&missing.display().to_string()), "{msg}");
}

#[test]
fn the_embedded_catalogue_names_a_source_for_every_part_and_invents_no_part_number() {
    let cat = Catalogue::embedded();
    assert!(
        cat.tubes.len() >= 100 && cat.cylinders.len() >= 100,
        "{}",
        cat.counts()
    );
    assert!(cat.tubes.iter().all(|t| !t.listing.source.is_empty()));
    assert!(cat.cylinders.iter().all(|c| !c.listing.source.is_empty()));
    assert!(cat.pinions.iter().all(|p| !p.listing.source.is_empty()));
    assert!(cat.racks.iter().all(|r| !r.listing.source.is_empty()));
    // No part number is known for certain, so none is given.
    assert!(cat.tubes.iter().all(|t| t.listing.part_number.is_empty()));
    assert!(cat
        .cylinders
        .iter()
        .all(|c| c.listing.part_number.is_empty()));
    // ASTM D1785 4 in Schedule 40: OD 4.500 in, wall 0.237 in.
    let t = cat
        .tubes
        .iter()
        .find(|t| t.listing.designation == "NPS 4 Sch 40" && t.material == Material::Pvc)
        .unwrap();
    assert!((t.outer_diameter_m - 4.5 * INCH).abs() < 1e-12);
    assert!((t.wall_m - 0.237 * INCH).abs() < 1e-12);
    // ISO 15552 and ISO 6432 bores are both listed.
    for bore in [8.0, 25.0, 40.0, 80.0, 320.0] {
        assert!(
            cat.cylinders
                .iter()
                .any(|c| (c.bore_m - bore * 1e-3).abs() < 1e-12),
            "bore {bore}"
        );
    }
}

/// Two tubes, two cylinders, two pinions (and their racks) where only one combination can work:
/// an 8 in pipe is wider than the tunnel, a 25 mm bore and a 12 mm pinion are outside Table 2.
const ONLY_ONE: &str = "\
[[tube]]
material = \"stainless_steel\"
designation = \"NPS 6 Sch 5S\"
outer_diameter_in = 6.625
wall_in = 0.109
max_length_ft = 20
price_usd_per_m = 90
source = \"ASME B36.19M\"

[[tube]]
material = \"stainless_steel\"
designation = \"NPS 8 Sch 5S\"
outer_diameter_in = 8.625
wall_in = 0.109
max_length_ft = 20
source = \"ASME B36.19M\"

[[cylinder]]
bore_mm = 40
stroke_mm = 125
dead_length_mm = 135
price_usd = 85
source = \"ISO 15552\"

[[cylinder]]
bore_mm = 25
stroke_mm = 125
source = \"ISO 6432\"

[[pinion]]
diametral_pitch = 72
teeth = 12
price_usd = 18
source = \"AGMA\"

[[pinion]]
module_mm = 1
teeth = 24
source = \"ISO 54\"

[[rack]]
diametral_pitch = 72
length_in = 24
price_usd = 28
source = \"AGMA\"

[[rack]]
module_mm = 1
length_mm = 500
source = \"ISO 54\"
";

fn cat(text: &str) -> Catalogue {
    Catalogue::from_toml(Path::new("tiny.toml"), text).unwrap()
}

#[test]
fn the_search_finds_the_only_feasible_combination_of_a_tiny_catalogue() {
    let p = Params::default();
    let c = cat(ONLY_ONE);
    let opts = SearchOptions::default();
    let r = search(
        &p,
        &c,
        Material::StainlessSteel,
        Placement::Behind,
        None,
        &opts,
        &trainsweep::Quiet,
    )
    .unwrap();
    // 8 combinations, all distinct; the 25 mm bore (4) and the 12 mm pinion (2 more) are out of
    // bounds, the 8 in pipe with the good parts is too wide, one is simulated.
    assert_eq!((r.stats.combinations, r.stats.distinct), (8, 8));
    assert_eq!(r.stats.rejected.get("bounds"), Some(&6));
    assert_eq!(r.stats.rejected.get("width"), Some(&1));
    assert_eq!((r.stats.simulated, r.stats.feasible), (1, 1));
    let t = r.best.expect("the one combination is feasible");
    assert_eq!(t.parts.tube.listing.designation, "NPS 6 Sch 5S");
    assert_eq!(t.parts.cylinder.bore_m, 0.040);
    assert_eq!(t.parts.pinion.teeth, 12);
    assert!(
        t.evaluation.feasible(),
        "{:?}",
        t.evaluation.violations.names()
    );
    // The finish time is the kernel's at the reported point (re-simulated, same numbers).
    let again = t.evaluate_at(&p, t.p0_gauge_pa);
    assert_eq!(again.outcome.t_finish_s, t.evaluation.outcome.t_finish_s);
    // An 8 in pipe only: nothing is feasible, and the error says why.
    let only_wide = ONLY_ONE.replacen("outer_diameter_in = 6.625", "outer_diameter_in = 8.625", 1);
    let err = realistic_search(
        &p,
        &cat(&only_wide),
        Material::StainlessSteel,
        Placement::Behind,
        None,
        &opts,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.starts_with("no feasible realistic stainless_steel train with the piston behind"),
        "{err}"
    );
    // The two 8 in pipes are now the same physics: simulated once.
    assert!(err.contains("8 part combinations (4 distinct)"), "{err}");
    assert!(err.contains("bounds 3, width 1"), "{err}");
}

#[test]
fn derived_quantities_come_from_the_real_parts_not_the_model_rules() {
    let p = Params::default();
    let c = cat(ONLY_ONE);
    let a = Assembly::new(
        &p,
        &c.tubes[0],
        &c.cylinders[0],
        &c.pinions[0],
        Placement::Underneath,
    );
    let (lt, p0) = (0.25, 80_000.0);
    let d = a.derived(&p, lt, p0);
    let r_o = 0.5 * 6.625 * INCH;
    let r_i = r_o - 0.109 * INCH;
    let close = |a: f64, b: f64| assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
    close(d.inner_radius_m, r_i);
    close(d.tank_volume_m3, PI * r_i * r_i * lt);
    close(d.tube_mass_kg, 8000.0 * PI * (r_o * r_o - r_i * r_i) * lt);
    close(d.piston_length_m, 0.125 + 0.135);
    close(d.piston_mass_kg, 1250.0 * PI * 0.02 * 0.02 * 0.26);
    let r_g = 0.5 * 12.0 / 72.0 * INCH;
    close(d.gear_ratio, r_g / 0.02);
    close(d.thrust_length_m, 0.125 * 0.02 / r_g);
    close(d.height_m, 0.04 + 0.04 + 2.0 * r_o);
    close(d.length_m, 0.26);
    // A catalogue mass replaces the model's rule.
    let mut cyl = c.cylinders[0].clone();
    cyl.mass_kg = Some(1.25);
    let heavy = Assembly::new(&p, &c.tubes[0], &cyl, &c.pinions[0], Placement::Behind);
    close(heavy.derived(&p, lt, p0).piston_mass_kg, 1.25);
}

/// Two tubes x two cylinders x two pinions, all plausible.
const SMALL: &str = "\
[[tube]]
material = \"stainless_steel\"
outer_diameter_in = 5.563
wall_in = 0.109
max_length_ft = 20
source = \"ASME B36.19M\"

[[tube]]
material = \"stainless_steel\"
outer_diameter_in = 6.625
wall_in = 0.109
max_length_ft = 20
source = \"ASME B36.19M\"

[[cylinder]]
bore_mm = 40
strokes_mm = [125, 160]
dead_length_mm = 135
source = \"ISO 15552\"

[[pinion]]
diametral_pitch = 72
teeth = 12
source = \"AGMA\"

[[pinion]]
diametral_pitch = 80
teeth = 14
source = \"AGMA\"

[[rack]]
diametral_pitch = 72
length_in = 24
source = \"AGMA\"

[[rack]]
diametral_pitch = 80
length_in = 24
source = \"AGMA\"
";

#[test]
fn the_search_is_at_least_as_fast_as_a_brute_force_grid_with_the_kernel() {
    let p = Params::default();
    let c = cat(SMALL);
    let opts = SearchOptions::default();
    let placement = Placement::Behind;
    let r = search(
        &p,
        &c,
        Material::StainlessSteel,
        placement,
        None,
        &opts,
        &trainsweep::Quiet,
    )
    .unwrap();
    let best = r.best.expect("a feasible train");
    // Brute force: every combination, lengths every 5 mm, pressures every 250 Pa.
    let mut grid_best = (f64::INFINITY, 0usize, 0usize, 0usize);
    for (ti, t) in c.tubes.iter().enumerate() {
        for (ci, cy) in c.cylinders.iter().enumerate() {
            for (gi, g) in c.pinions.iter().enumerate() {
                let a = Assembly::new(&p, t, cy, g, placement);
                for i in 0..=20 {
                    let lt = 0.2 + 0.005 * i as f64;
                    for j in 0..=520 {
                        let p0 = 70_000.0 + 250.0 * j as f64;
                        let e = a.evaluate(&p, lt, p0, &opts.sim);
                        if e.feasible() {
                            let tf = e.outcome.t_finish_s.unwrap();
                            if tf < grid_best.0 {
                                grid_best = (tf, ti, ci, gi);
                            }
                        }
                    }
                }
            }
        }
    }
    let t = best.t_finish_s();
    assert!(grid_best.0.is_finite(), "the grid found nothing feasible");
    assert!(
        t <= grid_best.0 + 1e-9,
        "search {t} is slower than the grid {}",
        grid_best.0
    );
    assert!(
        t > grid_best.0 - 0.01,
        "search {t} vs grid {}: too far apart",
        grid_best.0
    );
    // The same combination wins.
    assert_eq!(best.parts.tube, c.tubes[grid_best.1]);
    assert_eq!(best.parts.cylinder, c.cylinders[grid_best.2]);
    assert_eq!(best.parts.pinion, c.pinions[grid_best.3]);
    assert!(best.evaluation.feasible());
}

#[test]
fn the_best_pressure_is_the_largest_admissible_one() {
    let p = Params::default();
    let t = realistic_search(
        &p,
        &cat(SMALL),
        Material::StainlessSteel,
        Placement::Behind,
        None,
        &SearchOptions::default(),
    )
    .unwrap();
    // A little more pressure breaks the constraint that set it; a little less is slower.
    let up = t.evaluate_at(&p, t.p0_gauge_pa + 1.0);
    let down = t.evaluate_at(&p, t.p0_gauge_pa - 1.0);
    let broken = match t.pressure_limit {
        PressureLimit::TrackEnd => up.violations.contains(Constraint::TrackEnd),
        PressureLimit::WheelSlip => up.violations.contains(Constraint::WheelSlip),
        PressureLimit::UpperBound => up.violations.contains(Constraint::Bounds),
        _ => false,
    };
    assert!(
        broken || t.pressure_limit == PressureLimit::PressureRule,
        "{:?}",
        t.pressure_limit
    );
    assert!(down.feasible());
    assert!(down.outcome.t_finish_s.unwrap() > t.t_finish_s());
}

#[test]
fn the_robustness_window_edges_match_the_kernel() {
    let p = Params::default();
    let t = realistic_search(
        &p,
        &cat(SMALL),
        Material::StainlessSteel,
        Placement::Behind,
        None,
        &SearchOptions::default(),
    )
    .unwrap();
    let rob = t.robustness(&p, &RobustnessOptions::default());
    let w = rob.window;
    assert!(w.contains(t.p0_gauge_pa));
    let at = |x: f64| t.evaluate_at(&p, x);
    // Lower edge: it finishes at lo, not 1 Pa below.
    assert!(!at(w.lo_pa).violations.contains(Constraint::Finish));
    assert!(at(w.lo_pa - 1.0).violations.contains(Constraint::Finish));
    // Upper edge: the named limit holds at hi and breaks 1 Pa above.
    let hi_constraint = match w.hi_limit {
        PressureLimit::TrackEnd => Some(Constraint::TrackEnd),
        PressureLimit::WheelSlip => Some(Constraint::WheelSlip),
        _ => None,
    };
    match hi_constraint {
        Some(c) => {
            assert!(!at(w.hi_pa).violations.contains(c));
            assert!(at(w.hi_pa + 1.0).violations.contains(c));
        }
        None => assert!((w.hi_pa - 30.0 * PSI_PA).abs() < 1e-6),
    }
    // Everything in between works (ignoring Table 2's design range).
    for i in 0..=10 {
        let x = w.lo_pa + (w.hi_pa - w.lo_pa) * i as f64 / 10.0;
        let v = at(x).violations;
        for c in [
            Constraint::Finish,
            Constraint::TrackEnd,
            Constraint::WheelSlip,
        ] {
            assert!(!v.contains(c), "{c} fails at {x} Pa inside the window");
        }
    }
    // The setting survives a 1 psi reading error, or the statement says none does.
    let s = rob.recommended;
    if s.robust {
        assert!(s.gauge_pa - PSI_PA >= w.lo_pa && s.gauge_pa + PSI_PA <= w.hi_pa);
        assert!((s.gauge_psi - s.gauge_pa / PSI_PA).abs() < 1e-12);
        assert!(
            rob.statement.contains("Set the gauge to"),
            "{}",
            rob.statement
        );
    } else {
        assert!(w.width_pa() < 2.0 * PSI_PA);
        assert!(
            rob.statement.contains("no setting is safe"),
            "{}",
            rob.statement
        );
    }
    // Sensitivity: more rolling resistance or drag stops the train sooner, less farther.
    let by = |case: &str| rob.sensitivity.iter().find(|c| c.case == case).unwrap();
    let nominal = by("nominal");
    assert_eq!(nominal.dx_stop_m, 0.0);
    assert!(by("C_r +20%").x_stop_m < nominal.x_stop_m);
    assert!(by("C_r -20%").x_stop_m > nominal.x_stop_m);
    assert!(by("C_d +20%").x_stop_m < nominal.x_stop_m);
    assert!(by("C_d -20%").x_stop_m > nominal.x_stop_m);
    assert!((by("C_r +20%").rolling_resistance - 0.036).abs() < 1e-12);
    assert!(rob.to_markdown().contains("| C_d -20% |"));
}

#[test]
fn the_parts_list_total_is_the_sum_of_its_prices() {
    let p = Params::default();
    let t = realistic_search(
        &p,
        &cat(ONLY_ONE),
        Material::StainlessSteel,
        Placement::Behind,
        None,
        &SearchOptions::default(),
    )
    .unwrap();
    let list = PartsList::from_train(&t);
    assert_eq!(list.rows.len(), 4);
    let sum: f64 = list.rows.iter().filter_map(|r| r.price_usd).sum();
    assert_eq!(list.total_usd, sum);
    // Tube per metre x cut length, cylinder, pinion, rack.
    let expected = 90.0 * t.tank_length_m + 85.0 + 18.0 + 28.0;
    assert!(
        (list.total_usd - expected).abs() < 1e-9,
        "{}",
        list.total_usd
    );
    assert_eq!(list.unpriced, 0);
    let md = list.to_markdown();
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| ")).count(),
        6,
        "{md}"
    );
    assert!(md.contains(&format!("**~{:.2} (est.)**", expected)), "{md}");
    let j = list.to_json();
    assert_eq!(j["rows"].as_array().unwrap().len(), 4);
    assert!((j["total_usd"].as_f64().unwrap() - expected).abs() < 1e-9);
}

#[test]
fn the_ideal_optimum_gap_is_the_difference_of_finish_times() {
    let p = Params::default();
    let c = cat(ONLY_ONE);
    let opts = SearchOptions::default();
    let mut ideal = trainsweep::Design::TABLE4;
    ideal.placement = Placement::Behind;
    let t = realistic_search(
        &p,
        &c,
        Material::StainlessSteel,
        Placement::Behind,
        Some(&ideal),
        &opts,
    )
    .unwrap();
    let g = t.ideal.unwrap();
    let ti = trainsweep::evaluate(&p, &ideal, &opts.sim)
        .outcome
        .t_finish_s
        .unwrap();
    assert_eq!(g.t_finish_s, Some(ti));
    assert!((g.gap_s.unwrap() - (t.t_finish_s() - ti)).abs() < 1e-12);
    assert!(!g.feasible);
}

#[test]
fn the_embedded_catalogue_builds_a_feasible_titanium_train() {
    let p = Params::default();
    let t = realistic_search(
        &p,
        &Catalogue::embedded(),
        Material::Titanium,
        Placement::Behind,
        None,
        &SearchOptions::default(),
    )
    .unwrap();
    assert!(t.evaluation.feasible());
    assert!(
        t.t_finish_s() > 5.0 && t.t_finish_s() < 7.0,
        "{}",
        t.t_finish_s()
    );
}

#[test]
fn the_parts_command_prints_json_and_writes_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let catalogue = dir.path().join("tiny.toml");
    std::fs::write(&catalogue, ONLY_ONE).unwrap();
    let out = dir.path().join("out");
    let output = assert_cmd::Command::cargo_bin("trainsweep")
        .unwrap()
        .args([
            "parts",
            "--material",
            "stainless",
            "--placement",
            "behind",
            "--json",
            "-q",
        ])
        .arg("--catalogue")
        .arg(&catalogue)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let w = &j["winners"][0];
    assert_eq!(w["material"], "stainless_steel");
    assert_eq!(w["train"]["evaluation"]["feasible"], true);
    assert!(w["robustness"]["window"]["lo_pa"].as_f64().unwrap() > 0.0);
    let md = std::fs::read_to_string(out.join("parts.md")).unwrap();
    assert!(
        md.contains("### Parts list") && md.contains("### Robustness"),
        "{md}"
    );
    assert!(out.join("parts.json").exists());
}

#[test]
fn the_parts_command_reports_a_bad_catalogue_with_its_line_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let catalogue = dir.path().join("bad.toml");
    std::fs::write(
        &catalogue,
        ONE_TUBE.replace("wall_in = 0.109", "wall_in = -2"),
    )
    .unwrap();
    let output = assert_cmd::Command::cargo_bin("trainsweep")
        .unwrap()
        .args(["parts", "-q"])
        .arg("--catalogue")
        .arg(&catalogue)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        err.contains(&format!(
            "{}:5:11: tube.wall_in = -2: must be a finite number greater than 0",
            catalogue.display()
        )),
        "{err}"
    );
}

#[test]
fn a_material_without_any_feasible_train_exits_1_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let catalogue = dir.path().join("wide.toml");
    std::fs::write(
        &catalogue,
        ONLY_ONE.replacen("outer_diameter_in = 6.625", "outer_diameter_in = 8.625", 1),
    )
    .unwrap();
    let output = assert_cmd::Command::cargo_bin("trainsweep")
        .unwrap()
        .args(["parts", "--material", "stainless", "-q"])
        .arg("--catalogue")
        .arg(&catalogue)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(
        text.contains("stainless_steel: no feasible realistic train"),
        "{text}"
    );
}
