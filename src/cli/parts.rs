//! `trainsweep parts`: the fastest realistic train per material, built from a catalogue of
//! real parts, with its parts list, pressure window and sensitivity.
//!
//! For each material (default: all seven) and placement (default: both) it searches every
//! tube x cylinder x pinion (+ rack) combination of the catalogue (default: the embedded
//! `data/catalogue.toml`; `--catalogue FILE` reads TOML or CSV), keeps the faster placement
//! per material, and prints a summary table, then for each material the handout's item-5
//! table of the realistic train, its parts list and its robustness. `--json` prints one JSON
//! object instead. `DIR/parts.md` and `DIR/parts.json` hold the same. Progress goes to stderr.
//!
//! Exit codes: 0 every material has a feasible realistic train, 1 some have none (the report
//! says why), 2 bad input.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use serde_json::json;
use trainsweep::parts::{
    list, Catalogue, PartsList, RealisticTrain, Robustness, RobustnessOptions, SearchOptions,
    SearchReport,
};
use trainsweep::view;
use trainsweep::{Design, Error, Material, Params, Placement, SimOptions, DEFAULT_DT_S};

/// Flags of `trainsweep parts`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/parts.md (summary, parts lists, robustness) and DIR/parts.json (the --json object).

Exit codes: 0 every material searched has a feasible realistic train, 1 some have none, \
2 bad input.")]
pub struct Args {
    /// Tube material(s), comma-separated: pvc, acrylic, galvanized_steel, stainless_steel,
    /// titanium, copper, aluminum_6061 [default: all seven].
    #[arg(long, value_name = "NAME", value_delimiter = ',', value_parser = parse_material)]
    material: Vec<Material>,
    /// Piston placement: behind or underneath [default: both, the faster one reported].
    #[arg(long, value_name = "WHERE", value_parser = parse_placement)]
    placement: Option<Placement>,
    /// Parts catalogue (TOML, or CSV when the name ends in .csv) [default: the embedded
    /// data/catalogue.toml]; docs/parts.md describes the format.
    #[arg(long, value_name = "FILE")]
    catalogue: Option<PathBuf>,
    /// Model file (TOML) overriding fixed parameters, bounds or densities.
    #[arg(long, value_name = "FILE.toml")]
    model: Option<PathBuf>,
    /// Ideal optimum design file(s) (TOML, as for `simulate --design`): the report gives the
    /// realistic train's gap to the one of the same material and placement.
    #[arg(long, value_name = "FILE.toml")]
    ideal: Vec<PathBuf>,
    /// RK4 step, s [1e-5 .. 0.1; at most 10^8 steps up to the model's max_time_s].
    #[arg(long, value_name = "S", default_value_t = DEFAULT_DT_S, allow_negative_numbers = true,
          value_parser = super::parse_dt)]
    dt: f64,
    /// Output directory (created).
    #[arg(long, value_name = "DIR", default_value = "out/parts")]
    out: PathBuf,
    /// Print one JSON object on stdout instead of the human report.
    #[arg(long)]
    json: bool,
    /// No progress lines on stderr.
    #[arg(long, short)]
    quiet: bool,
}

fn parse_material(s: &str) -> Result<Material, String> {
    s.parse().map_err(|e: Error| e.to_string())
}

fn parse_placement(s: &str) -> Result<Placement, String> {
    s.parse().map_err(|e: Error| e.to_string())
}

/// The winner of one material with its analyses.
struct Winner {
    train: RealisticTrain,
    list: PartsList,
    robustness: Robustness,
}

/// Runs `trainsweep parts`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let params = match &args.model {
        Some(path) => super::given(Params::from_file(path), "--model")?,
        None => Params::default(),
    };
    let catalogue = match &args.catalogue {
        Some(path) => super::given(Catalogue::from_file(path), "--catalogue")?,
        None => Catalogue::embedded(),
    };
    let mut ideals: Vec<Design> = Vec::new();
    for path in &args.ideal {
        let text = super::given(
            std::fs::read_to_string(path).map_err(|e| Error::io(path, e)),
            "--ideal",
        )?;
        ideals.push(Design::from_toml(path, &text)?);
    }
    let materials = if args.material.is_empty() {
        Material::ALL.to_vec()
    } else {
        args.material.clone()
    };
    let placements = match args.placement {
        Some(p) => vec![p],
        None => Placement::ALL.to_vec(),
    };
    let opts = SearchOptions {
        sim: SimOptions::with_dt(args.dt),
        ..SearchOptions::default()
    };
    opts.sim.check(&params, "--dt")?;
    if !args.quiet {
        eprintln!(
            "parts: catalogue {}: {}",
            catalogue.origin,
            catalogue.counts()
        );
    }

    let started = Instant::now();
    let mut reports: Vec<SearchReport> = Vec::new();
    for &m in &materials {
        for &pl in &placements {
            let ideal = ideals.iter().find(|d| d.material == m && d.placement == pl);
            let r = trainsweep::parts::search(&params, &catalogue, m, pl, ideal, &opts)
                .with_context(|| format!("searching {m}, piston {pl}"))?;
            if !args.quiet {
                let result = match &r.best {
                    Some(t) => format!("best {:.4} s", t.t_finish_s()),
                    None => "none feasible".into(),
                };
                eprintln!(
                    "parts: {m:<16} {pl:<10} {:>6} combinations, {:>5} simulated, {:>5} feasible: \
                     {result} ({:.2} s)",
                    r.stats.distinct, r.stats.simulated, r.stats.feasible, r.stats.elapsed_s
                );
            }
            reports.push(r);
        }
    }
    let elapsed = started.elapsed().as_secs_f64();

    let ropts = RobustnessOptions::default();
    let mut winners: Vec<Winner> = Vec::new();
    let mut missing: Vec<String> = Vec::new();
    for &m in &materials {
        let best = reports
            .iter()
            .filter(|r| r.material == m)
            .filter_map(|r| r.best.as_ref())
            .min_by(|a, b| a.t_finish_s().total_cmp(&b.t_finish_s()));
        match best {
            Some(t) => winners.push(Winner {
                train: t.clone(),
                list: PartsList::from_train(t),
                robustness: t.robustness(&params, &ropts),
            }),
            None => {
                let why: Vec<String> = reports
                    .iter()
                    .filter(|r| r.material == m)
                    .map(|r| format!("piston {}: {}", r.placement, r.stats.explain()))
                    .collect();
                missing.push(format!(
                    "{m}: no feasible realistic train ({})",
                    why.join("; ")
                ));
            }
        }
    }

    let markdown = render_markdown(&catalogue, &reports, &winners, &missing, elapsed);
    let json = render_json(&catalogue, &reports, &winners, &missing, elapsed);
    super::create_out_dir(&args.out)?;
    trainsweep::io::write_atomic(&args.out.join("parts.md"), markdown.as_bytes())?;
    let mut json_text = serde_json::to_string_pretty(&json)?;
    json_text.push('\n');
    trainsweep::io::write_atomic(&args.out.join("parts.json"), json_text.as_bytes())?;

    let text = if args.json {
        json_text
    } else {
        let mut s = render_text(&catalogue, &reports, &winners, &missing, elapsed);
        s.push_str(&format!(
            "\nwrote {}, {}\n",
            args.out.join("parts.md").display(),
            args.out.join("parts.json").display()
        ));
        s
    };
    super::print_stdout(&text)?;
    Ok(if missing.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn render_text(
    catalogue: &Catalogue,
    reports: &[SearchReport],
    winners: &[Winner],
    missing: &[String],
    elapsed: f64,
) -> String {
    let mut s = format!(
        "Realistic trains from {} ({}); searched in {elapsed:.1} s\n\n",
        catalogue.origin,
        catalogue.counts()
    );
    s.push_str(&list::summary_table(reports).render());
    for w in winners {
        let t = &w.train;
        s.push_str(&format!(
            "\n== {}: piston {}, t_finish {:.4} s, x_stop {:.3} m, {:.1} kPa ({:.2} psi, set by {}) ==\n\n",
            t.material,
            t.placement,
            t.t_finish_s(),
            t.evaluation.outcome.x_stop_m,
            t.p0_gauge_pa / 1e3,
            t.p0_gauge_pa / trainsweep::parts::PSI_PA,
            t.pressure_limit.describe()
        ));
        if let Some(g) = &t.ideal {
            if let (Some(gap), Some(ti)) = (g.gap_s, g.t_finish_s) {
                s.push_str(&format!(
                    "ideal optimum {ti:.4} s; realistic train {gap:+.4} s ({:+.2} %)\n\n",
                    g.gap_pct.unwrap_or(f64::NAN)
                ));
            }
        }
        s.push_str(&view::results_table(&t.evaluation).render());
        s.push('\n');
        s.push_str(&w.list.to_markdown());
        s.push('\n');
        s.push_str(&w.robustness.to_markdown());
    }
    for m in missing {
        s.push_str(&format!("\n{m}\n"));
    }
    s
}

fn render_markdown(
    catalogue: &Catalogue,
    reports: &[SearchReport],
    winners: &[Winner],
    missing: &[String],
    elapsed: f64,
) -> String {
    let mut s = format!(
        "# Realistic trains\n\nCatalogue: {} ({}). Search time: {elapsed:.1} s.\n\n",
        catalogue.origin,
        catalogue.counts()
    );
    s.push_str(&list::summary_markdown(reports));
    for w in winners {
        let t = &w.train;
        s.push_str(&format!(
            "\n## {}, piston {}\n\nFinish {:.4} s, stops at {:.3} m; tank cut to {:.1} mm; \
             pump to {:.1} kPa ({:.2} psi), set by {}.\n\n",
            t.material,
            t.placement,
            t.t_finish_s(),
            t.evaluation.outcome.x_stop_m,
            t.tank_length_m * 1e3,
            t.p0_gauge_pa / 1e3,
            t.p0_gauge_pa / trainsweep::parts::PSI_PA,
            t.pressure_limit.describe()
        ));
        if let Some(g) = &t.ideal {
            if let (Some(gap), Some(ti)) = (g.gap_s, g.t_finish_s) {
                s.push_str(&format!(
                    "Ideal optimum: {ti:.4} s; the realistic train is {gap:+.4} s ({:+.2} %) \
                     slower.\n\n",
                    g.gap_pct.unwrap_or(f64::NAN)
                ));
            }
        }
        s.push_str("### Parts list\n\n");
        s.push_str(&w.list.to_markdown());
        s.push_str("\n### Robustness\n\n");
        s.push_str(&w.robustness.to_markdown());
    }
    if !missing.is_empty() {
        s.push_str("\n## Materials without a feasible realistic train\n\n");
        for m in missing {
            s.push_str(&format!("- {m}\n"));
        }
    }
    s
}

fn render_json(
    catalogue: &Catalogue,
    reports: &[SearchReport],
    winners: &[Winner],
    missing: &[String],
    elapsed: f64,
) -> serde_json::Value {
    json!({
        "catalogue": catalogue.origin,
        "catalogue_counts": {
            "tubes": catalogue.tubes.len(),
            "cylinders": catalogue.cylinders.len(),
            "pinions": catalogue.pinions.len(),
            "racks": catalogue.racks.len(),
        },
        "elapsed_s": elapsed,
        "searches": reports.iter().map(|r| json!({
            "material": r.material,
            "placement": r.placement,
            "stats": r.stats,
            "top": r.top,
            "best": r.best.as_ref().map(RealisticTrain::to_json),
        })).collect::<Vec<_>>(),
        "winners": winners.iter().map(|w| json!({
            "material": w.train.material,
            "placement": w.train.placement,
            "train": w.train.to_json(),
            "parts_list": w.list.to_json(),
            "robustness": w.robustness,
        })).collect::<Vec<_>>(),
        "missing": missing,
    })
}
