//! The main job's memo, `report.md`: what the handout asks to be handed in.
//!
//! In order:
//! - the chosen design in the handout's item-5 table, with its race and constraint margins;
//! - the x(t), v(t) plot of the optimum;
//! - the optimum of every material and placement;
//! - the handout's own recipe beside ours;
//! - the realistic train: its parts list, its finish time and gap to the optimum, its plot and
//!   its robustness table;
//! - the realistic train of every material, and the sweep's summary.
//!
//! Images are linked by relative paths, so the folder renders wherever it is copied.

use std::fmt::Write as _;

use crate::model::Params;
use crate::parts::list::{summary_table, PartsList};
use crate::parts::{RealisticTrain, Robustness, SearchReport};
use crate::refine::{output, RefineReport};
use crate::sim::Evaluation;
use crate::sweep::Summary;

use crate::view::{constraint_table, race_table, results_table};

/// The realistic winner with what the report shows about it.
pub struct RealisticSection<'a> {
    pub train: &'a RealisticTrain,
    pub parts: &'a PartsList,
    pub robustness: &'a Robustness,
    /// The plot, relative to the report (PNG), and its SVG twin.
    pub plot_png: &'a str,
    pub plot_svg: &'a str,
}

/// Everything `report.md` is made from.
pub struct RunReport<'a> {
    pub params: &'a Params,
    /// The sweep spec's name and where it came from.
    pub spec_label: &'a str,
    pub sweep: &'a Summary,
    pub refine: &'a RefineReport,
    /// The optimum's evaluation (re-simulated) and its plot paths.
    pub optimum: Option<(&'a Evaluation, &'a str, &'a str)>,
    pub parts: &'a [SearchReport],
    pub realistic: Option<RealisticSection<'a>>,
    /// Wall time of each stage (name, seconds).
    pub stages: &'a [(&'static str, f64)],
    /// The design maps of the optimum (none when there is no optimum).
    pub design_maps: &'a [super::design_map::DesignMap],
    /// The section "A train that survives race day", when robust design ran.
    pub robust: Option<super::robust_section::RobustSection<'a>>,
}

/// A spec's label as Markdown: its path in a code span, a "(built in)" note outside it.
fn spec_span(label: &str) -> String {
    match label.strip_suffix(" (built in)") {
        Some(path) => format!("`{path}` (built in)"),
        None => format!("`{label}`"),
    }
}

fn secs(t: Option<f64>) -> String {
    t.map_or_else(|| "-".into(), |t| format!("{t:.6} s"))
}

impl RunReport<'_> {
    /// The memo as markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# trainsweep: the fastest buildable train\n");
        let total: f64 = self.stages.iter().map(|(_, t)| t).sum();
        let stages: Vec<String> = self
            .stages
            .iter()
            .map(|(name, t)| format!("{name} {t:.1} s"))
            .collect();
        let robust = if self.robust.is_some() {
            ", robust design"
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "Sweep of {} rows of {}, refinement of the best {} candidates per material and \
             placement, search of the parts catalogue{robust}. Wall time {total:.1} s ({}).\n",
            self.sweep.rows,
            spec_span(self.spec_label),
            self.refine.top_k,
            stages.join(", ")
        );

        let _ = writeln!(s, "## The optimum\n");
        match self.optimum {
            Some((e, png, svg)) => {
                let _ = writeln!(
                    s,
                    "The fastest feasible train of the model: **{}**, piston **{}**, crossing \
                     the finish line at **{}** and stopping at {:.6} m.\n",
                    e.design.material,
                    e.design.placement,
                    secs(e.outcome.t_finish_s),
                    e.outcome.x_stop_m
                );
                let _ = writeln!(s, "{}", results_table(e).to_markdown());
                let _ = writeln!(s, "{}", race_table(e).to_markdown());
                let _ = writeln!(s, "{}", constraint_table(e, self.params).to_markdown());
                let _ = writeln!(
                    s,
                    "![x(t) and v(t) of the optimum]({png})\n\n[SVG]({svg})\n"
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "No feasible design was found for any material. The closest misses are in \
                     the table below.\n"
                );
            }
        }

        s.push_str(&super::design_map::section_markdown(self.design_maps));

        let _ = writeln!(s, "## Optimum per material and placement\n");
        let _ = writeln!(s, "{}", output::summary_table(self.refine).to_markdown());
        if !self.refine.handout.is_empty() {
            let _ = writeln!(s, "## The handout's recipe beside ours\n");
            let _ = writeln!(
                s,
                "Plain Nelder-Mead on a fixed 100 s penalty, as the handout suggests, beside \
                 this refinement in the same group: stainless steel, piston behind (the \
                 material of the Table 4 guess; the optimum above may be another one):\n"
            );
            let _ = writeln!(s, "{}", output::handout_table(self.refine).to_markdown());
        }

        let _ = writeln!(s, "## The realistic train\n");
        match &self.realistic {
            Some(r) => {
                let t = r.train;
                let gap = t
                    .ideal
                    .as_ref()
                    .and_then(|g| g.gap_s)
                    .map_or_else(String::new, |g| {
                        format!(", {g:+.6} s against the ideal optimum of its material")
                    });
                let _ = writeln!(
                    s,
                    "Built from catalogue parts ({}, piston {}): tube cut to {:.1} mm, gauge set \
                     to {:.1} kPa ({:.2} psi), the fastest pressure these parts allow (below: \
                     the setting to use when the gauge may read wrong). Re-simulated, it crosses \
                     the finish line at **{:.6} s** and stops at {:.6} m{gap}.\n",
                    t.material,
                    t.placement,
                    t.tank_length_m * 1e3,
                    t.p0_gauge_pa / 1e3,
                    t.p0_gauge_pa / crate::model::PSI_PA,
                    t.t_finish_s(),
                    t.evaluation.outcome.x_stop_m,
                );
                let _ = writeln!(s, "### Parts list\n\n{}", r.parts.to_markdown());
                let _ = writeln!(
                    s,
                    "![x(t) and v(t) of the realistic train]({})\n\n[SVG]({})\n",
                    r.plot_png, r.plot_svg
                );
                let _ = writeln!(s, "### Robustness\n\n{}", r.robustness.to_markdown());
                let _ = writeln!(s, "### Its design table\n");
                let _ = writeln!(s, "{}", results_table(&t.evaluation).to_markdown());
            }
            None => {
                let _ = writeln!(s, "No feasible train could be built from the catalogue.\n");
            }
        }
        let _ = writeln!(s, "### The realistic train of every material\n");
        let _ = writeln!(s, "{}", summary_table(self.parts).to_markdown());

        if let Some(r) = &self.robust {
            s.push_str(&r.to_markdown());
        }
        let _ = writeln!(s, "## The sweep\n");
        let _ = writeln!(s, "```text\n{}```\n", self.sweep.table());
        s
    }
}
