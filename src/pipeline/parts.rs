//! The fastest realistic train of each material, built from a catalogue of real parts, with
//! its parts list, pressure window and sensitivity; and the files `trainsweep parts` writes:
//! `parts.md` (summary, parts lists, robustness) and `parts.json` (the same as JSON).

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize, Serializer};

use super::inputs::{self, parse_material, parse_placement, ModelFile, Step};
use crate::error::Result;
use crate::model::{Design, Material, Params, Placement};
use crate::observe::Observer;
use crate::parts::{
    catalogue, list, Catalogue, PartsList, RealisticTrain, Robustness, RobustnessOptions,
    SearchOptions, SearchReport,
};
use crate::sim::SimOptions;
use crate::view::markup::{Markdown, Markup, Text};
use crate::{io, view};

/// Everything `trainsweep parts` is told: which materials and placements, the catalogue, the
/// model and step, and ideal optima to compare with (the command line flattens it into its
/// flags; Python and code fill it through serde).
#[derive(Debug, Clone, Default, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct PartsConfig {
    /// Tube material(s), comma-separated: pvc, acrylic, galvanized_steel, stainless_steel,
    /// titanium, copper, aluminum_6061 [default: all seven].
    #[arg(long, value_name = "NAME", value_delimiter = ',', value_parser = parse_material)]
    pub material: Vec<Material>,

    /// Piston placement: behind or underneath [default: both, the faster one reported].
    #[arg(long, value_name = "WHERE", value_parser = parse_placement)]
    pub placement: Option<Placement>,

    /// Parts catalogue (TOML, or CSV when the name ends in .csv) [default: the embedded
    /// data/catalogue.toml]; docs/parts.md describes the format.
    #[arg(long, value_name = "FILE")]
    pub catalogue: Option<PathBuf>,

    /// The model file (`--model`).
    #[command(flatten)]
    #[serde(flatten)]
    pub model: ModelFile,

    /// Ideal optimum design file(s) (TOML, as for `simulate --design`): the report gives the
    /// realistic train's gap to the one of the same material and placement.
    #[arg(long, value_name = "FILE.toml")]
    pub ideal: Vec<PathBuf>,

    /// The RK4 step (`--dt`).
    #[command(flatten)]
    #[serde(flatten)]
    pub step: Step,
}

impl PartsConfig {
    /// The materials searched.
    fn materials(&self) -> Vec<Material> {
        match self.material.is_empty() {
            true => Material::ALL.to_vec(),
            false => self.material.clone(),
        }
    }

    /// The placements searched.
    fn placements(&self) -> Vec<Placement> {
        self.placement.map_or(Placement::ALL.to_vec(), |p| vec![p])
    }

    /// The ideal optima of the files.
    fn ideals(&self) -> Result<Vec<Design>> {
        self.ideal
            .iter()
            .map(|path| {
                let text = inputs::read(path, "--ideal")?;
                Design::from_toml(path, &text).map_err(|e| e.quoting_line(&text))
            })
            .collect()
    }
}

/// The winner of one material with its analyses; in `parts.json` also its material and
/// placement.
#[derive(Debug, Clone, Serialize)]
pub struct Winner {
    /// The fastest feasible train from catalogue parts.
    #[serde(flatten, serialize_with = "grouped")]
    pub train: RealisticTrain,
    /// Its parts list with prices and the total.
    #[serde(rename = "parts_list")]
    pub list: PartsList,
    /// Its working pressure window, recommended gauge setting and sensitivity cases.
    pub robustness: Robustness,
}

/// `material`, `placement` and `train` of a winner in `parts.json`.
fn grouped<S: Serializer>(t: &RealisticTrain, s: S) -> std::result::Result<S::Ok, S::Error> {
    let group = serde_json::json!({"material": t.material, "placement": t.placement, "train": t});
    group.serialize(s)
}

/// What the report says of the catalogue searched.
#[derive(Debug, Clone, Serialize)]
pub struct Searched {
    /// Where the catalogue came from (a file, or the embedded one).
    #[serde(rename = "catalogue")]
    pub origin: String,
    /// Its tubes, cylinders, pinions and racks.
    #[serde(rename = "catalogue_counts", serialize_with = "counts")]
    pub counts: [usize; 4],
}

/// The counts by kind in `parts.json`.
fn counts<S: Serializer>(sizes: &[usize; 4], s: S) -> std::result::Result<S::Ok, S::Error> {
    s.collect_map(catalogue::KINDS.into_iter().zip(sizes))
}

impl Searched {
    fn of(c: &Catalogue) -> Self {
        Searched {
            origin: c.origin.clone(),
            counts: c.sizes(),
        }
    }
}

/// Every search, the winner of each material and why the others have none.
#[derive(Debug, Clone, Serialize)]
pub struct PartsResult {
    /// Where the catalogue came from and how many parts of each kind it has.
    #[serde(flatten)]
    pub catalogue: Searched,
    /// One search per material and placement, in search order.
    pub searches: Vec<SearchReport>,
    /// The winner of each material that has a feasible realistic train (its faster placement).
    pub winners: Vec<Winner>,
    /// One sentence per material without a feasible realistic train.
    pub missing: Vec<String>,
    /// The searches' wall time, s.
    pub elapsed_s: f64,
}

/// Searches the catalogue for every material and placement of the config. Stops between
/// kernel batches when `obs` asks ([`crate::Error::Interrupted`]); writes nothing (see
/// [`PartsResult::write`]).
///
/// ```no_run
/// use trainsweep::pipeline::{self, PartsConfig, Quiet};
/// use trainsweep::Material;
/// let config = PartsConfig { material: vec![Material::GalvanizedSteel], ..PartsConfig::default() };
/// let result = pipeline::parts(&config, &Quiet).unwrap();
/// let w = &result.winners[0];
/// println!("{} s with {}", w.train.t_finish_s(), w.list.to_markdown());
/// ```
pub fn parts(config: &PartsConfig, obs: &dyn Observer) -> Result<PartsResult> {
    let params = config.model.load_or_default()?;
    let catalogue = match &config.catalogue {
        Some(path) => Catalogue::from_file(path).map_err(|e| e.naming_flag("--catalogue"))?,
        None => Catalogue::embedded(),
    };
    let ideals = config.ideals()?;
    let options = SearchOptions {
        sim: SimOptions::with_dt(config.step.or_default()),
        ..SearchOptions::default()
    };
    options.sim.check(&params, "--dt")?;
    obs.say(&format!(
        "catalogue {}: {}",
        catalogue.origin,
        catalogue.counts()
    ));
    let started = Instant::now();
    let materials = config.materials();
    let groups: Vec<(Material, Placement, Option<Design>)> = materials
        .iter()
        .flat_map(|&m| config.placements().into_iter().map(move |pl| (m, pl)))
        .map(|(m, pl)| {
            let ideal = ideals.iter().find(|d| d.material == m && d.placement == pl);
            (m, pl, ideal.copied())
        })
        .collect();
    let searches = search(&params, &catalogue, &groups, &options, "searching", obs)?;
    let elapsed_s = started.elapsed().as_secs_f64();
    let (winners, missing) = winners(&params, &materials, &searches);
    Ok(PartsResult {
        catalogue: Searched::of(&catalogue),
        searches,
        winners,
        missing,
        elapsed_s,
    })
}

/// The catalogue search of `groups` (material, placement, ideal), in parallel, one progress
/// line per group: what `parts` and `run` share.
pub(crate) fn search(
    params: &Params,
    catalogue: &Catalogue,
    groups: &[(Material, Placement, Option<Design>)],
    options: &SearchOptions,
    what: &str,
    obs: &dyn Observer,
) -> Result<Vec<SearchReport>> {
    let searches = crate::parts::search_groups(params, catalogue, groups, options, what, obs)?;
    for (&(m, pl, _), r) in groups.iter().zip(&searches) {
        let result = match &r.best {
            Some(t) => format!("best {:.4} s", t.t_finish_s()),
            None => "none feasible".into(),
        };
        obs.say(&format!(
            "{m:<16} {pl:<10} {:>6} combinations, {:>5} simulated, {:>5} feasible: \
             {result} ({:.2} s)",
            r.stats.distinct, r.stats.simulated, r.stats.feasible, r.stats.elapsed_s
        ));
    }
    Ok(searches)
}

/// The fastest train of each material with its parts list and robustness, and a sentence for
/// each material without one.
fn winners(
    params: &Params,
    materials: &[Material],
    searches: &[SearchReport],
) -> (Vec<Winner>, Vec<String>) {
    let ropts = RobustnessOptions::default();
    let mut winners = Vec::new();
    let mut missing = Vec::new();
    for &m in materials {
        let best = searches
            .iter()
            .filter(|r| r.material == m)
            .filter_map(|r| r.best.as_ref())
            .min_by(|a, b| a.t_finish_s().total_cmp(&b.t_finish_s()));
        match best {
            Some(t) => winners.push(Winner {
                train: t.clone(),
                list: PartsList::from_train(t),
                robustness: t.robustness(params, &ropts),
            }),
            None => {
                let why: Vec<String> = searches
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
    (winners, missing)
}

impl PartsResult {
    /// Whether every material searched has a feasible realistic train.
    pub fn success(&self) -> bool {
        self.missing.is_empty()
    }

    /// The summary table, then per material its item-5 table, parts list and robustness.
    pub fn text(&self) -> String {
        let mut out = Text::default();
        render(self, &mut out);
        out.finish()
    }

    /// `parts.md`: the same report as markdown.
    pub fn markdown(&self) -> String {
        let mut out = Markdown::default();
        render(self, &mut out);
        out.finish()
    }

    /// `parts.json` (the `--json` object): the result itself, turned into a JSON value, whose
    /// keys are in alphabetical order, as in every document of trainsweep.
    pub fn json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_default()
    }

    /// Creates `dir` and writes `parts.md` and `parts.json` into it, each atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        io::create_dir(dir)?;
        io::write_atomic(&dir.join("parts.md"), self.markdown().as_bytes())?;
        io::write_json(&dir.join("parts.json"), &self.json())
    }
}

/// The report, once for both renderings: the summary table, then per material the realistic
/// train in a sentence, its item-5 table, parts list and robustness, then the materials
/// without one.
fn render(r: &PartsResult, out: &mut dyn Markup) {
    out.heading(1, "Realistic trains");
    out.para(&format!(
        "Catalogue: {} ({}). Search time: {:.1} s.",
        r.catalogue.origin,
        catalogue::counts(r.catalogue.counts),
        r.elapsed_s
    ));
    out.table(&list::summary_table(&r.searches));
    for w in &r.winners {
        let t = &w.train;
        out.heading(2, &format!("{}, piston {}", t.material, t.placement));
        out.para(&format!(
            "Finish {:.4} s, stops at {:.3} m; tank cut to {:.1} mm; pump to {:.1} kPa ({:.2} \
             psi), set by {}.",
            t.t_finish_s(),
            t.evaluation.outcome.x_stop_m,
            t.tank_length_m * 1e3,
            t.p0_gauge_pa / 1e3,
            t.p0_gauge_pa / crate::parts::PSI_PA,
            t.pressure_limit.describe()
        ));
        if let Some(g) = &t.ideal {
            if let (Some(gap), Some(ti)) = (g.gap_s, g.t_finish_s) {
                out.para(&format!(
                    "Ideal optimum: {ti:.4} s; the realistic train is {gap:+.4} s ({:+.2} %) \
                     slower.",
                    g.gap_pct.unwrap_or(f64::NAN)
                ));
            }
        }
        out.table(&view::results_table(&t.evaluation));
        out.heading(3, "Parts list");
        out.block(&w.list.to_markdown());
        out.heading(3, "Robustness");
        out.block(&w.robustness.to_markdown());
    }
    if !r.missing.is_empty() {
        out.heading(2, "Materials without a feasible realistic train");
        out.items(&r.missing);
    }
}
