//! The fastest realistic train of each material, built from a catalogue of real parts, with
//! its parts list, pressure window and sensitivity; and the files `trainsweep parts` writes:
//! `parts.md` (summary, parts lists, robustness) and `parts.json` (the same as JSON).

use std::path::Path;
use std::time::Instant;

use serde::Serialize;
use serde_json::Value;

use super::observe::Observer;
use crate::error::Result;
use crate::model::{Design, Material, Params, Placement};
use crate::parts::{
    list, Catalogue, PartsList, RealisticTrain, Robustness, RobustnessOptions, SearchOptions,
    SearchReport,
};
use crate::{io, view};

/// What to search: materials and placements, the catalogue, the model and the search options.
#[derive(Debug, Clone)]
pub struct PartsJob {
    pub params: Params,
    pub catalogue: Catalogue,
    /// The materials searched (each reported with its faster placement).
    pub materials: Vec<Material>,
    pub placements: Vec<Placement>,
    /// Ideal optima: a realistic train is compared with the one of its material and placement.
    pub ideals: Vec<Design>,
    pub options: SearchOptions,
}

impl PartsJob {
    /// Every material and placement of `catalogue`, nominal objective, no ideals.
    pub fn new(params: Params, catalogue: Catalogue, options: SearchOptions) -> Self {
        PartsJob {
            params,
            catalogue,
            materials: Material::ALL.to_vec(),
            placements: Placement::ALL.to_vec(),
            ideals: Vec::new(),
            options,
        }
    }
}

/// The winner of one material with its analyses.
#[derive(Debug, Clone)]
pub struct Winner {
    pub train: RealisticTrain,
    pub list: PartsList,
    pub robustness: Robustness,
}

/// Every search, the winner of each material and why the others have none.
#[derive(Debug, Clone)]
pub struct PartsResult {
    pub catalogue: Catalogue,
    pub searches: Vec<SearchReport>,
    pub winners: Vec<Winner>,
    /// One sentence per material without a feasible realistic train.
    pub missing: Vec<String>,
    /// The searches' wall time, s.
    pub elapsed_s: f64,
}

/// Searches the catalogue for every material and placement of the job.
///
/// ```no_run
/// use trainsweep::parts::{Catalogue, SearchOptions};
/// use trainsweep::pipeline::{self, PartsJob, Quiet};
/// use trainsweep::{Material, Params};
/// let mut job = PartsJob::new(Params::default(), Catalogue::embedded(), SearchOptions::default());
/// job.materials = vec![Material::GalvanizedSteel];
/// let result = pipeline::parts(&job, &Quiet).unwrap();
/// let w = &result.winners[0];
/// println!("{} s with {}", w.train.t_finish_s(), w.list.to_markdown());
/// ```
pub fn parts(job: &PartsJob, obs: &dyn Observer) -> Result<PartsResult> {
    job.options.sim.check(&job.params, "--dt")?;
    obs.say(&format!(
        "catalogue {}: {}",
        job.catalogue.origin,
        job.catalogue.counts()
    ));
    let started = Instant::now();
    let groups: Vec<(Material, Placement, Option<Design>)> = job
        .materials
        .iter()
        .flat_map(|&m| job.placements.iter().map(move |&pl| (m, pl)))
        .map(|(m, pl)| {
            let ideal = job
                .ideals
                .iter()
                .find(|d| d.material == m && d.placement == pl);
            (m, pl, ideal.copied())
        })
        .collect();
    let searches = crate::parts::search_groups(
        &job.params,
        &job.catalogue,
        &groups,
        &job.options,
        "searching",
    )?;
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
    let elapsed_s = started.elapsed().as_secs_f64();
    let (winners, missing) = winners(&job.params, &job.materials, &searches);
    Ok(PartsResult {
        catalogue: job.catalogue.clone(),
        searches,
        winners,
        missing,
        elapsed_s,
    })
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
        render_text(
            &self.catalogue,
            &self.searches,
            &self.winners,
            &self.missing,
            self.elapsed_s,
        )
    }

    /// `parts.md`.
    pub fn markdown(&self) -> String {
        render_markdown(
            &self.catalogue,
            &self.searches,
            &self.winners,
            &self.missing,
            self.elapsed_s,
        )
    }

    /// `parts.json` (the `--json` object).
    pub fn json(&self) -> serde_json::Value {
        render_json(
            &self.catalogue,
            &self.searches,
            &self.winners,
            &self.missing,
            self.elapsed_s,
        )
    }

    /// Creates `dir` and writes `parts.md` and `parts.json` into it, each atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        io::create_dir(dir)?;
        io::write_atomic(&dir.join("parts.md"), self.markdown().as_bytes())?;
        io::write_json(&dir.join("parts.json"), &self.json())
    }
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
            t.p0_gauge_pa / crate::parts::PSI_PA,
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
            t.p0_gauge_pa / crate::parts::PSI_PA,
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

/// `parts.json`; every object is turned into a JSON value, whose keys are in alphabetical
/// order, as in every document of trainsweep.
#[derive(Serialize)]
struct PartsJson<'a> {
    catalogue: &'a str,
    catalogue_counts: CountsJson,
    elapsed_s: f64,
    searches: Vec<SearchJson<'a>>,
    winners: Vec<WinnerJson<'a>>,
    missing: &'a [String],
}

#[derive(Serialize)]
struct CountsJson {
    tubes: usize,
    cylinders: usize,
    pinions: usize,
    racks: usize,
}

#[derive(Serialize)]
struct SearchJson<'a> {
    material: Material,
    placement: Placement,
    stats: &'a crate::parts::SearchStats,
    top: &'a [crate::parts::search::Candidate],
    best: Option<Value>,
}

#[derive(Serialize)]
struct WinnerJson<'a> {
    material: Material,
    placement: Placement,
    train: Value,
    parts_list: Value,
    robustness: &'a Robustness,
}

fn render_json(
    catalogue: &Catalogue,
    reports: &[SearchReport],
    winners: &[Winner],
    missing: &[String],
    elapsed: f64,
) -> Value {
    let doc = PartsJson {
        catalogue: &catalogue.origin,
        catalogue_counts: CountsJson {
            tubes: catalogue.tubes.len(),
            cylinders: catalogue.cylinders.len(),
            pinions: catalogue.pinions.len(),
            racks: catalogue.racks.len(),
        },
        elapsed_s: elapsed,
        searches: reports
            .iter()
            .map(|r| SearchJson {
                material: r.material,
                placement: r.placement,
                stats: &r.stats,
                top: &r.top,
                best: r.best.as_ref().map(RealisticTrain::to_json),
            })
            .collect(),
        winners: winners
            .iter()
            .map(|w| WinnerJson {
                material: w.train.material,
                placement: w.train.placement,
                train: w.train.to_json(),
                parts_list: w.list.to_json(),
                robustness: &w.robustness,
            })
            .collect(),
        missing,
    };
    serde_json::to_value(doc).unwrap_or_default()
}
