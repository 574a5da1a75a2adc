//! The sweep's summary: per material and placement, how many designs, how many feasible, how
//! many break each constraint, and the fastest feasible design.
//!
//! Counts are sums and the fastest design is a minimum under a total order (finish time, then
//! sample id), so merging per-batch partial results gives the same summary in any order and on
//! any number of threads.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::group::Group;
use super::plan::Plan;
use super::shard::Shard;
use super::survey::{ChunkState, Survey};
use crate::error::Result;
use crate::model::{Constraint, Material, Var};
use crate::store;

/// The summary of a whole sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// The sweep's name.
    pub name: String,
    /// `grid` or `lhs`.
    pub sampler: &'static str,
    /// The seed.
    pub seed: u64,
    /// The dataset directory.
    pub dir: PathBuf,
    /// `all`, `feasible` or `top`.
    pub keep: &'static str,
    /// `top_k` of `keep = "top"`.
    pub top_k: Option<u64>,
    /// `infeasible_k` of `keep = "top"` (0: no least infeasible rows kept).
    pub infeasible_k: Option<u64>,
    /// The shard this summary covers (`i/N`), or none for the whole sweep.
    pub shard: Option<String>,
    /// A shard's run that wrote chunks and left the whole dataset complete (and so wrote
    /// `DIR.summary.json` as well as its own summary). Not part of the JSON: the shard's
    /// summary is its own.
    #[serde(skip)]
    pub completed_dataset: bool,
    /// `run` (made by the sweep that wrote the files) or `files` (rebuilt from the files'
    /// footers by `trainsweep summary`).
    pub source: &'static str,
    /// Design points per material and placement.
    pub designs_per_group: u64,
    /// Rows covered (designs x materials x placements, or the shard's share of them).
    pub rows: u64,
    /// Rows the covered chunk files hold.
    pub rows_written: u64,
    /// Chunk files covered.
    pub files: u64,
    /// Of those, files that were already on disk and valid (a resumed run keeps them).
    pub files_resumed: u64,
    /// Of those, files that another run wrote while this one ran (into the same directory, of
    /// the same chunks): this run left them to it (`sweep::claim`).
    pub files_by_other_runs: u64,
    /// Rows this run evaluated (the rest were on disk already).
    pub rows_evaluated: u64,
    /// Worker threads (0 when rebuilt from the files).
    pub threads: usize,
    /// Wall time of this run (s; 0 when rebuilt from the files).
    pub elapsed_s: f64,
    /// Rows this run evaluated per second of wall time.
    pub rows_per_s: f64,
    /// Per material and placement, in Table 3 then placement order.
    pub groups: Vec<Group>,
}

/// `1400000` as `1,400,000`.
pub(crate) fn thousands(n: u64) -> String {
    super::spec::thousands(u128::from(n))
}

/// `n` followed by `word`, with an `s` unless `n` is 1.
fn count(n: u64, word: &str) -> String {
    format!("{} {word}{}", thousands(n), if n == 1 { "" } else { "s" })
}

/// A short column heading for a constraint.
fn heading(c: Constraint) -> &'static str {
    c.name()
}

impl Summary {
    /// The summary as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a summary always serialises")
    }

    /// Totals over every group.
    pub fn total(&self) -> (u64, u64, [u64; 8]) {
        let mut v = [0u64; 8];
        let (mut d, mut f) = (0, 0);
        for g in &self.groups {
            d += g.designs;
            f += g.feasible;
            for (a, b) in v.iter_mut().zip(g.violated) {
                *a += b;
            }
        }
        (d, f, v)
    }

    /// The human summary: a header, the feasibility table, the fastest designs.
    pub fn table(&self) -> String {
        let mut s = String::new();
        self.header(&mut s);
        s.push('\n');
        self.feasibility(&mut s);
        s.push_str("\nfastest feasible design per material and placement:\n");
        self.fastest(&mut s);
        s
    }

    /// The header: the sweep's size, the shard or what the files cover, and how the rows
    /// came to be (this run, or the files' footers).
    fn header(&self, s: &mut String) {
        let groups = self.groups.len().max(1) as u64;
        let materials = {
            let mut m: Vec<Material> = self.groups.iter().map(|g| g.material).collect();
            m.dedup();
            m.len()
        };
        let placements = (groups as usize) / materials.max(1);
        let _ = writeln!(
            s,
            "sweep {:?}: {}, seed {}, {} x {} x {} = {}",
            self.name,
            self.sampler,
            self.seed,
            count(self.designs_per_group, "design"),
            count(materials as u64, "material"),
            count(placements as u64, "placement"),
            count(
                self.designs_per_group * materials as u64 * placements as u64,
                "row"
            )
        );
        if let Some(shard) = &self.shard {
            let _ = writeln!(s, "shard {shard}: {} of them", count(self.rows, "row"));
        } else if self.source == "files" && self.rows != self.designs_per_group * groups {
            let _ = writeln!(
                s,
                "incomplete: the files cover {} of them",
                count(self.rows, "row")
            );
        }
        self.provenance(s);
    }

    /// The header's last line: where the rows come from, which rows are kept, and where.
    fn provenance(&self, s: &mut String) {
        let keep = match (self.top_k, self.infeasible_k) {
            (Some(k), Some(ki)) if ki > 0 => {
                format!("{} (top_k = {k}, infeasible_k = {ki})", self.keep)
            }
            (Some(k), _) => format!("{} (top_k = {k})", self.keep),
            (None, _) => self.keep.to_string(),
        };
        if self.source == "files" {
            let _ = writeln!(
                s,
                "rebuilt from the footers of {}: {} (keep = {keep}) in {}",
                count(self.files, "file"),
                count(self.rows_written, "row"),
                self.dir.display()
            );
        } else {
            let _ = writeln!(
                s,
                "{:.2} s on {}: evaluated {} ({} rows/s){}; {} (keep = {keep}) in {} in {}",
                self.elapsed_s,
                count(self.threads as u64, "thread"),
                count(self.rows_evaluated, "row"),
                thousands(self.rows_per_s.round() as u64),
                {
                    let mut also = String::new();
                    if self.files_resumed > 0 {
                        also += &format!(
                            ", kept {} already on disk",
                            count(self.files_resumed, "file")
                        );
                    }
                    if self.files_by_other_runs > 0 {
                        also += &format!(
                            ", left {} to another run at the same time",
                            count(self.files_by_other_runs, "file")
                        );
                    }
                    also
                },
                count(self.rows_written, "row"),
                count(self.files, "file"),
                self.dir.display()
            );
        }
    }

    /// The feasibility table: per group and in all, designs, feasible ones, their rate, the
    /// screened ones (when any) and the designs breaking each constraint.
    fn feasibility(&self, s: &mut String) {
        let screened: u64 = self.groups.iter().map(|g| g.screened).sum();
        let _ = write!(
            s,
            "{:<17} {:<10} {:>12} {:>10} {:>8}",
            "material", "placement", "designs", "feasible", "rate"
        );
        if screened > 0 {
            let _ = write!(s, " {:>12}", "screened");
        }
        for c in Constraint::ALL {
            let mark = match c {
                Constraint::Finish | Constraint::TrackEnd if screened > 0 => "*",
                Constraint::WheelSlip if screened > 0 => "**",
                _ => "",
            };
            let _ = write!(s, " {:>10}", format!("{}{mark}", heading(c)));
        }
        s.push('\n');
        let shown = screened > 0;
        for g in &self.groups {
            let (m, p) = (g.material.name(), g.placement.name());
            feasibility_row(
                s,
                (m, p),
                (g.designs, g.feasible),
                &g.violated,
                shown,
                g.screened,
            );
        }
        let (d, f, v) = self.total();
        feasibility_row(s, ("all", ""), (d, f), &v, shown, screened);
        if screened > 0 {
            let _ = writeln!(
                s,
                "screened: infeasible before the run (geometry, ranges, no start or wheel slip \
                 at the start line on every placement, or a stopping point beyond doubt short \
                 of the finish or past the track's end), not integrated\n\
                 * among the {} integrated designs and those screened by their stopping point\n\
                 ** integrated designs that slip, and screened ones that slip at the start line",
                thousands(d - screened)
            );
        }
    }

    /// The fastest feasible design of each group, or a dash.
    fn fastest(&self, s: &mut String) {
        let _ = write!(
            s,
            "{:<17} {:<10} {:>10} {:>10}",
            "material", "placement", "t_finish_s", "sample_id"
        );
        for var in Var::ALL {
            let _ = write!(s, " {:>15}", var.name());
        }
        s.push('\n');
        for g in &self.groups {
            let _ = write!(s, "{:<17} {:<10}", g.material.name(), g.placement.name());
            match &g.fastest {
                None => s.push_str("          -  (no feasible design)\n"),
                Some(b) => {
                    let _ = write!(s, " {:>10.4} {:>10}", b.t_finish_s, b.sample_id);
                    for var in Var::ALL {
                        let x = b.design.get(var);
                        if var == Var::P0Gauge {
                            let _ = write!(s, " {:>15.0}", x);
                        } else {
                            let _ = write!(s, " {:>15.5}", x);
                        }
                    }
                    s.push('\n');
                }
            }
        }
    }

    /// Writes the summary file `path` (exactly [`Summary::to_json`]) atomically, through
    /// `crate::io::write_atomic`.
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::io::write_atomic(path, self.to_json().as_bytes())
    }
}

/// One row of the feasibility table: material and placement, designs and feasible ones, the
/// designs breaking each constraint, and the screened ones when the table `shows_screened`.
fn feasibility_row(
    s: &mut String,
    (m, p): (&str, &str),
    (d, f): (u64, u64),
    v: &[u64; 8],
    shows_screened: bool,
    sc: u64,
) {
    let rate = if d == 0 { 0.0 } else { f as f64 / d as f64 };
    let _ = write!(
        s,
        "{:<17} {:<10} {:>12} {:>10} {:>7.3}%",
        m,
        p,
        thousands(d),
        thousands(f),
        100.0 * rate
    );
    if shows_screened {
        let _ = write!(s, " {:>12}", thousands(sc));
    }
    for n in v {
        let _ = write!(s, " {:>10}", thousands(*n));
    }
    s.push('\n');
}

/// Where a shard's summary goes: `DIR.shard-I-of-N.summary.json`, beside the directory.
pub fn shard_summary_path(dir: &Path, shard: Shard) -> PathBuf {
    let whole = store::summary_path(dir);
    let name = whole
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.strip_suffix(".summary.json").unwrap_or(&name);
    whole.with_file_name(format!(
        "{stem}.shard-{}-of-{}.summary.json",
        shard.index, shard.count
    ))
}

/// The summary of `chunks` of `plan` from the footers `survey` read: counts merged in chunk
/// order. Chunks that are not valid are left out (the caller says whether that is complete).
pub fn summarize(plan: &Plan, survey: &Survey, chunks: &[u64]) -> Summary {
    let mut groups: Vec<Group> = plan
        .spec
        .materials
        .iter()
        .flat_map(|&m| plan.spec.placements.iter().map(move |&p| Group::new(m, p)))
        .collect();
    let np = plan.spec.placements.len();
    let per = plan.chunks_per_material();
    let (mut rows, mut rows_written, mut files) = (0, 0, 0);
    for &c in chunks {
        if let ChunkState::Valid(info) = &survey.states[c as usize] {
            let m = (c / per) as usize;
            for (p, g) in info.groups.iter().enumerate() {
                groups[m * np + p].merge(g);
            }
            rows += info.groups.iter().map(|g| g.designs).sum::<u64>();
            rows_written += info.rows;
            files += 1;
        }
    }
    Summary {
        name: plan.spec.name.clone(),
        sampler: plan.sampler.name(),
        seed: plan.spec.seed,
        dir: plan.spec.output.dir.clone(),
        keep: plan.spec.output.keep.name(),
        top_k: plan.spec.output.keep.top_k(),
        infeasible_k: plan
            .spec
            .output
            .keep
            .top_k()
            .map(|_| plan.spec.output.infeasible_k),
        shard: None,
        completed_dataset: false,
        source: "files",
        designs_per_group: plan.designs(),
        rows,
        rows_written,
        files,
        files_resumed: 0,
        files_by_other_runs: 0,
        rows_evaluated: 0,
        threads: 0,
        elapsed_s: 0.0,
        rows_per_s: 0.0,
        groups,
    }
}
