//! The realistic-train search: the fastest feasible train built from catalogue parts, for one
//! material and one piston placement.
//!
//! A mixed discrete-continuous problem. The discrete part is every tube of the material x
//! every cylinder x every pinion that has a matching rack at least as long as the stroke. The
//! continuous part is the tank length L_t (the tube is cut to length) and the gauge pressure
//! P0 (set at the pump). The method:
//!
//! 1. **Deduplicate.** Parts with the same physics (a tube sold by two vendors, two pinions of
//!    the same pitch radius) are simulated once; the cheapest of them is reported.
//! 2. **Prune** by closed forms before any simulation ([`Assembly::check_geometry`]): part
//!    sizes inside Table 2, width, height and length with the shortest tank, gear.
//! 3. **Best pressure for a given length, exactly.** t_finish falls as P0 rises, so the best
//!    P0 is the largest admissible one: refine's pressure search
//!    (`largest_admissible_pressure`) on the train built from the parts ([`Assembly`] is a
//!    `Build`), in Table 2's range capped at 30 psig: the slip limit
//!    in closed form, checked with the kernel, lowered to the root of `x_stop(P0) = 12.5 m`
//!    (Brent, kept on the side that stops on the track) when the train would otherwise run
//!    off the end. Under the robust objective the same search runs on refine's
//!    [`RobustModel`] of the built train, whose pressure is the gauge setting. If the train
//!    does not reach the finish at that pressure, this length is infeasible.
//! 4. **Length.** A scan of `length_points` lengths over the admissible range (with the RK4
//!    step times `scan_dt_factor` and the root to `scan_pressure_tol_pa`), then a golden
//!    section search in the bracket around the best scan point, to `length_tol_m`, at the
//!    normal step and tolerance. Only the combinations whose scan best lies within
//!    `polish_window_s` of the overall scan best (and at least the `min_polished` best) are
//!    polished; on the embedded catalogue polishing gains at most 0.03 s, so the rest cannot
//!    win.
//! 5. **Re-simulate** the winner with [`Assembly::evaluate`] (the scalar kernel, which gives the
//!    batch kernel's bits, so the reported numbers are the search's) and compare it with the
//!    ideal optimum, if given.
//!
//! Each combination's scan and polish is a lockstep task (`lockstep_built`): its trains go
//! to the batch kernel with the other combinations'. Results are reduced in catalogue
//! order, so the answer does not depend on the number of threads.

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

use super::{Assembly, Catalogue, Cylinder, Parts, Reject, Tube, RULE_MAX_GAUGE_PA};
use crate::error::{Error, Result};
use crate::model::{Constraint, Design, Material, Params, Placement};
use crate::observe::{Observer, Quiet};
use crate::refine::fiber::{lockstep_built, Queue};
use crate::refine::pressure::largest_admissible_pressure;
use crate::refine::{Model, Nominal, PressureLimit};
use crate::robust::{Corner, RobustModel, Uncertainty};
use crate::sim::{evaluate, Evaluation, SimOptions, Status};
use crate::solve::golden;

/// Settings of the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchOptions {
    /// Kernel options.
    pub sim: SimOptions,
    /// The pressure rule (Pa gauge): 30 psig.
    pub max_gauge_pa: f64,
    /// Tank lengths scanned per combination before polishing (at least 2).
    pub length_points: usize,
    /// Length tolerance of the golden-section polish (m).
    pub length_tol_m: f64,
    /// Pressure tolerance of the track-end root (Pa).
    pub pressure_tol_pa: f64,
    /// Combinations whose scan best is within this many seconds of the overall scan best are
    /// polished.
    pub polish_window_s: f64,
    /// At least this many of the best combinations are polished.
    pub min_polished: usize,
    /// How many runners-up to report.
    pub keep_top: usize,
    /// The scan runs the kernel with this multiple of `sim.dt_s` (the polish and the reported
    /// numbers use `sim.dt_s` itself): 2 doubles the scan's speed for a finish-time error of
    /// about 2e-5 s, far inside `polish_window_s`.
    pub scan_dt_factor: f64,
    /// Pressure tolerance of the track-end root during the scan (Pa).
    pub scan_pressure_tol_pa: f64,
    /// The robust objective: when set, the pressure is a gauge setting whose whole band
    /// `[P_set - E, P_set + E]` lies inside Table 2 and under the 30 psig rule, every
    /// constraint holds at the worst corners of the box (docs/robust.md), and the time to
    /// minimise is the worst-case finish time (the slow corner's).
    pub uncertainty: Option<Uncertainty>,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            sim: SimOptions::default(),
            max_gauge_pa: RULE_MAX_GAUGE_PA,
            length_points: 9,
            length_tol_m: 1e-5,
            pressure_tol_pa: 0.01,
            polish_window_s: 0.05,
            min_polished: 16,
            scan_dt_factor: 2.0,
            scan_pressure_tol_pa: 1.0,
            keep_top: 5,
            uncertainty: None,
        }
    }
}

impl SearchOptions {
    fn validate(&self) -> Result<()> {
        let bad = |what: &str, v: f64, need: &str| {
            Err(Error::Input(format!("search option {what} = {v}: {need}")))
        };
        if !(self.max_gauge_pa > 0.0) {
            return bad("max_gauge_pa", self.max_gauge_pa, "must be greater than 0");
        }
        if self.length_points < 2 {
            return bad(
                "length_points",
                self.length_points as f64,
                "must be at least 2",
            );
        }
        if !(self.length_tol_m > 0.0) || !(self.pressure_tol_pa > 0.0) {
            return bad(
                "length_tol_m / pressure_tol_pa",
                self.length_tol_m.min(self.pressure_tol_pa),
                "tolerances must be greater than 0",
            );
        }
        let scan_ok = self.scan_dt_factor >= 1.0
            && self.scan_dt_factor.is_finite()
            && self.scan_pressure_tol_pa > 0.0;
        if !scan_ok {
            return bad(
                "scan_dt_factor / scan_pressure_tol_pa",
                self.scan_dt_factor.min(self.scan_pressure_tol_pa),
                "the factor must be at least 1 and the tolerance greater than 0",
            );
        }
        if !(self.polish_window_s >= 0.0) {
            return bad("polish_window_s", self.polish_window_s, "must be 0 or more");
        }
        if let Some(u) = &self.uncertainty {
            if !(2.0 * u.gauge_error_pa < self.max_gauge_pa) {
                return bad(
                    "uncertainty.gauge_error_pa",
                    u.gauge_error_pa,
                    "the band 2 E must fit under the pressure rule",
                );
            }
        }
        Ok(())
    }
}

/// Counts of what the search did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SearchStats {
    /// Tube x cylinder x pinion combinations in the catalogue for this material.
    pub combinations: usize,
    /// Physically distinct combinations after deduplication.
    pub distinct: usize,
    /// Distinct combinations dropped by closed-form checks, by reason.
    pub rejected: BTreeMap<&'static str, usize>,
    /// Distinct combinations simulated.
    pub simulated: usize,
    /// Simulated combinations with at least one feasible (length, pressure).
    pub feasible: usize,
    /// Simulated combinations infeasible at every length, by the reason at the mid length.
    pub infeasible: BTreeMap<&'static str, usize>,
    /// Combinations polished with the golden-section search.
    pub polished: usize,
    /// Kernel runs in total.
    pub kernel_runs: u64,
    /// Wall time of the search (s).
    pub elapsed_s: f64,
}

/// One evaluated (length, pressure) point of a combination.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point {
    tank_length_m: f64,
    p0_gauge_pa: f64,
    t_finish_s: f64,
    limit: PressureLimit,
}

/// Why no pressure works at a given length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Fail {
    /// The wheels slip even at the lowest pressure of Table 2.
    SlipsAtLowestPressure,
    /// It does not reach the finish even at the largest admissible pressure.
    NoFinish,
    /// It runs off the track even at the lowest pressure of Table 2.
    OvershootsAtLowestPressure,
    /// Another constraint fails (should not happen after the geometry checks).
    Other,
}

impl Fail {
    const fn name(self) -> &'static str {
        match self {
            Fail::SlipsAtLowestPressure => "slips_at_lowest_pressure",
            Fail::NoFinish => "no_finish_at_highest_pressure",
            Fail::OvershootsAtLowestPressure => "overshoots_at_lowest_pressure",
            Fail::Other => "other",
        }
    }
}

/// One combination's view of its stage of the search (the scan or the polish): the search,
/// the stage's kernel options and root tolerance, and its task's queue to the kernel.
struct Ctx<'a> {
    search: &'a Search<'a>,
    sim: SimOptions,
    pressure_tol_pa: f64,
    queue: &'a Queue<'a>,
}

impl Ctx<'_> {
    /// The best pressure of train `a` at length `lt` under the search's objective: refine's
    /// pressure search ([`largest_admissible_pressure`]) on the nominal or the robust model
    /// of the train built from the parts.
    fn best_pressure(&self, a: &Assembly, lt: f64, runs: &mut u64) -> Result<Point, Fail> {
        let build = self.queue.build(*a);
        match &self.search.robust {
            None => self.point(&Nominal(&self.search.capped, build), a, lt, runs),
            Some(r) => self.point(&r.built(build), a, lt, runs),
        }
    }

    /// The largest admissible pressure (the setting, under the robust model) of `a` at length
    /// `lt` and its finish time (the worst case, under the robust model).
    fn point(&self, m: &impl Model, a: &Assembly, lt: f64, runs: &mut u64) -> Result<Point, Fail> {
        let s = self.search;
        let mut d = a.design(lt, 0.0);
        let range = m.params().bounds.p0_gauge_pa;
        let p_slip = m.slip_limit(&d);
        if p_slip < range.lo {
            // The closed form is the traction at the start itself, so the kernel would say
            // the same: most combinations of a light tube end here, without a run.
            return Err(Fail::SlipsAtLowestPressure);
        }
        let ch = largest_admissible_pressure(range, p_slip, self.pressure_tol_pa, |p0| {
            d.p0_gauge_pa = p0;
            m.evaluate(&d, &self.sim)
        });
        *runs += u64::from(ch.evals * m.runs_per_eval());
        // Whether the pressure rule lies below Table 2's upper bound (and so caps the range).
        let rule_caps = s.opts.max_gauge_pa < s.p.bounds.p0_gauge_pa.hi;
        let limit = match ch.limit {
            PressureLimit::Inadmissible(Constraint::WheelSlip) => {
                return Err(Fail::SlipsAtLowestPressure)
            }
            PressureLimit::Inadmissible(_) => return Err(Fail::OvershootsAtLowestPressure),
            PressureLimit::UpperBound if rule_caps => PressureLimit::PressureRule,
            limit => limit,
        };
        let e = &ch.eval;
        if e.outcome.status != Status::Ok || e.outcome.x_stop_m < s.capped.finish_line_m {
            return Err(Fail::NoFinish);
        }
        match (e.feasible(), e.outcome.t_finish_s) {
            (true, Some(t)) => Ok(Point {
                tank_length_m: lt,
                p0_gauge_pa: ch.p0_gauge_pa,
                t_finish_s: t,
                limit,
            }),
            _ => Err(Fail::Other),
        }
    }

    /// [`Ctx::best_pressure`] at length `lt`, kept in `best` when it is faster.
    fn try_length(
        &self,
        a: &Assembly,
        lt: f64,
        best: &mut Option<Point>,
        runs: &mut u64,
    ) -> Result<Point, Fail> {
        let pt = self.best_pressure(a, lt, runs)?;
        if best.is_none_or(|b| pt.t_finish_s < b.t_finish_s) {
            *best = Some(pt);
        }
        Ok(pt)
    }

    /// The scan: `a` at `length_points` lengths over its range (one when the range is a
    /// point), its best point and, when none is feasible, why (at the mid length).
    fn scan(&self, a: &Assembly) -> ScanResult {
        let (mut best, mut fail, mut runs) = (None, None, 0);
        let Some((lo, hi)) = a.tank_length_range(&self.search.capped) else {
            fail = Some(Fail::Other);
            return ScanResult { best, fail, runs };
        };
        let n = if hi > lo {
            self.search.opts.length_points
        } else {
            1
        };
        for i in 0..n {
            let lt = match n {
                1 => lo,
                _ => lo + (hi - lo) * i as f64 / (n - 1) as f64,
            };
            if let Err(f) = self.try_length(a, lt, &mut best, &mut runs) {
                if i == n / 2 || fail.is_none() {
                    fail = Some(f);
                }
            }
        }
        ScanResult { best, fail, runs }
    }

    /// Golden-section polish of the length around the scan's best point `start`, everything
    /// at the polish's step and tolerance (the scan's own numbers are not kept).
    fn polish(&self, a: &Assembly, start: Point) -> (Option<Point>, u64) {
        let (mut best, mut runs) = (None, 0);
        let Some((lo, hi)) = a.tank_length_range(&self.search.capped) else {
            return (best, runs);
        };
        let _ = self.try_length(a, start.tank_length_m, &mut best, &mut runs);
        let n = self.search.opts.length_points;
        if hi <= lo || n < 2 {
            return (best, runs);
        }
        let step = (hi - lo) / (n - 1) as f64;
        let a_lo = (start.tank_length_m - step).max(lo);
        let a_hi = (start.tank_length_m + step).min(hi);
        golden(
            |lt| match self.try_length(a, lt, &mut best, &mut runs) {
                Ok(pt) => pt.t_finish_s,
                Err(_) => f64::INFINITY,
            },
            a_lo,
            a_hi,
            self.search.opts.length_tol_m,
        );
        (best, runs)
    }
}

/// A simulated combination: which parts (indices into the catalogue), its physics, and the
/// best point found so far.
#[derive(Debug, Clone)]
struct Combo {
    tube: usize,
    cylinder: usize,
    pinion: usize,
    rack: usize,
    assembly: Assembly,
    price: f64,
}

struct ScanResult {
    best: Option<Point>,
    fail: Option<Fail>,
    runs: u64,
}

/// A runner-up combination and its best point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// The tube, described (designation, material, size).
    pub tube: String,
    /// The cylinder, described (designation, bore, stroke).
    pub cylinder: String,
    /// The pinion, described (tooth size, teeth, pitch radius).
    pub pinion: String,
    /// Best tank length for this combination (m).
    pub tank_length_m: f64,
    /// Gauge pressure at that length (Pa); `limit` says what caps it.
    pub p0_gauge_pa: f64,
    /// Finish time there (s).
    pub t_finish_s: f64,
    /// What sets that pressure (the range's top, the 30 psig rule, wheel slip, the track end).
    pub limit: PressureLimit,
}

/// The realistic train's finish time against the ideal optimum's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IdealGap {
    /// The ideal optimum (model rules, continuous sizes).
    pub design: Design,
    /// Its finish time, re-simulated.
    pub t_finish_s: Option<f64>,
    /// Whether the ideal design is feasible.
    pub feasible: bool,
    /// Realistic minus ideal finish time (s).
    pub gap_s: Option<f64>,
    /// The gap as a percentage of the ideal finish time.
    pub gap_pct: Option<f64>,
}

/// The fastest feasible train built from catalogue parts.
#[derive(Debug, Clone, PartialEq)]
pub struct RealisticTrain {
    /// Tube material.
    pub material: Material,
    /// Where the cylinder sits: behind or underneath the tank.
    pub placement: Placement,
    /// The parts (the cheapest among parts with the same physics).
    pub parts: Parts,
    /// Their physics.
    pub assembly: Assembly,
    /// Tank length the tube is cut to (m).
    pub tank_length_m: f64,
    /// Gauge pressure set at the pump (Pa): the largest admissible one.
    pub p0_gauge_pa: f64,
    /// What sets that pressure.
    pub pressure_limit: PressureLimit,
    /// The re-simulated run at (tank_length_m, p0_gauge_pa), nominal coefficients.
    pub evaluation: Evaluation,
    /// Under the robust objective: the run at the slow corner of the box (the lowest true
    /// pressure, the highest C_r and C_d), whose finish time is the worst case.
    pub worst_case: Option<Evaluation>,
    /// The box of the robust objective, if it was used.
    pub uncertainty: Option<Uncertainty>,
    /// Comparison with the ideal optimum, when one was given.
    pub ideal: Option<IdealGap>,
    /// Kernel options of the search (the robustness analysis reuses them).
    pub sim: SimOptions,
    /// Where the catalogue came from.
    pub catalogue: String,
}

impl RealisticTrain {
    /// ` (true pressure 70.1 .. 83.9 kPa)`: the band the true pressure lies in at this
    /// train's gauge setting, for a train searched with an uncertainty box; else empty.
    pub fn true_pressure_note(&self) -> String {
        self.uncertainty
            .map(|u| u.band(self.p0_gauge_pa))
            .map_or(String::new(), |b| {
                format!(
                    " (true pressure {:.1} .. {:.1} kPa)",
                    b.lo / 1e3,
                    b.hi / 1e3
                )
            })
    }

    /// The finish time (s).
    pub fn t_finish_s(&self) -> f64 {
        self.evaluation.outcome.t_finish_s.unwrap_or(f64::NAN)
    }

    /// The finish time the search minimised (s): the worst case under the robust objective,
    /// else the nominal finish time.
    pub fn objective_t_finish_s(&self) -> f64 {
        self.worst_case.map_or(self.t_finish_s(), |e| {
            e.outcome.t_finish_s.unwrap_or(f64::NAN)
        })
    }

    /// Re-simulates at another pressure (and parameters), same parts and length.
    pub fn evaluate_at(&self, p: &Params, p0_gauge_pa: f64) -> Evaluation {
        self.assembly
            .evaluate(p, self.tank_length_m, p0_gauge_pa, &self.sim)
    }

    /// The recorded run, for plots and CSV.
    pub fn record(&self, p: &Params) -> (Evaluation, crate::sim::Trajectory) {
        self.assembly
            .record(p, self.tank_length_m, self.p0_gauge_pa, &self.sim)
    }

    /// The design as a `--design` file would hold it (real sizes).
    pub fn design(&self) -> Design {
        self.evaluation.design
    }

    /// The train as one JSON object: parts, cut length, pressure, the evaluation
    /// (`evaluation_json`) and the gap to the ideal.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "material": self.material,
            "placement": self.placement,
            "tank_length_m": self.tank_length_m,
            "p0_gauge_pa": self.p0_gauge_pa,
            "p0_gauge_psi": self.p0_gauge_pa / super::PSI_PA,
            "pressure_limit": self.pressure_limit,
            "t_finish_s": self.evaluation.outcome.t_finish_s,
            "x_stop_m": self.evaluation.outcome.x_stop_m,
            "parts": self.parts,
            "assembly": self.assembly,
            "evaluation": crate::view::evaluation_json(&self.evaluation, &self.sim),
            "ideal": self.ideal,
            "uncertainty": self.uncertainty.map(|u| u.to_json()),
            "worst_t_finish_s": self.worst_case.and_then(|e| e.outcome.t_finish_s),
            "p0_band_pa": self.uncertainty.map(|u| {
                let b = u.band(self.p0_gauge_pa);
                [b.lo, b.hi]
            }),
            "catalogue": self.catalogue,
        })
    }
}

impl Serialize for RealisticTrain {
    /// As [`RealisticTrain::to_json`].
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.to_json().serialize(s)
    }
}

/// Everything one search found: the winner (if any), runners-up and statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchReport {
    /// Tube material searched.
    pub material: Material,
    /// Piston placement searched.
    pub placement: Placement,
    /// The fastest feasible train; `None` when no combination of parts is feasible.
    pub best: Option<RealisticTrain>,
    /// The best few combinations (the winner first), each with its own best point.
    pub top: Vec<Candidate>,
    /// Counts of what the search did (combinations, rejections, kernel runs) and its wall time.
    pub stats: SearchStats,
}

impl SearchReport {
    /// The winner, or an error that says why there is none.
    pub fn into_best(self) -> Result<RealisticTrain> {
        match self.best {
            Some(t) => Ok(t),
            None => Err(Error::Input(format!(
                "no feasible realistic {} train with the piston {}: {}",
                self.material,
                self.placement,
                self.stats.explain()
            ))),
        }
    }
}

impl SearchStats {
    /// One sentence: how many combinations, what removed them.
    pub fn explain(&self) -> String {
        let list = |what: &str, m: &BTreeMap<&'static str, usize>| {
            let items: Vec<String> = m.iter().map(|(k, v)| format!("{k} {v}")).collect();
            (!m.is_empty()).then(|| format!("{what}: {}", items.join(", ")))
        };
        let (n, distinct) = (self.combinations, self.distinct);
        [
            Some(format!("{n} part combinations ({distinct} distinct)")),
            list("rejected before simulation", &self.rejected),
            Some(format!(
                "{} simulated, {} feasible",
                self.simulated, self.feasible
            )),
            list("infeasible at every length", &self.infeasible),
        ]
        .into_iter()
        .flatten()
        .collect::<Vec<_>>()
        .join("; ")
    }
}

fn price_or_inf(p: Option<f64>) -> f64 {
    p.unwrap_or(f64::INFINITY)
}

/// Bit-exact physics keys for deduplication.
fn tube_key(t: &Tube, p: &Params) -> [u64; 3] {
    [
        t.outer_diameter_m.to_bits(),
        t.wall_m.to_bits(),
        t.max_length_m.min(p.bounds.tank_length_m.hi).to_bits(),
    ]
}

fn cylinder_key(c: &Cylinder, p: &Params) -> [u64; 5] {
    [
        c.bore_m.to_bits(),
        c.stroke_m.to_bits(),
        c.length_m(p.piston_length_ratio).to_bits(),
        c.mass_kg.map_or(u64::MAX, f64::to_bits),
        c.body_width_m.map_or(u64::MAX, f64::to_bits),
    ]
}

/// Groups indices by key, keeping catalogue order; each group lists its members cheapest first.
fn group_by<K: PartialEq + Copy>(
    items: impl Iterator<Item = (usize, K, f64)>,
) -> Vec<(K, Vec<usize>)> {
    let mut groups: Vec<(K, Vec<(usize, f64)>)> = Vec::new();
    for (i, k, price) in items {
        match groups.iter_mut().find(|(g, _)| *g == k) {
            Some((_, members)) => members.push((i, price)),
            None => groups.push((k, vec![(i, price)])),
        }
    }
    groups
        .into_iter()
        .map(|(k, mut m)| {
            m.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            (k, m.into_iter().map(|(i, _)| i).collect())
        })
        .collect()
}

/// Searches every combination of the catalogue's parts for the fastest feasible train of
/// `material` with the piston at `placement`. `ideal`, when given, is re-simulated with the
/// model's rules and the gap reported. Errors only on unusable input (no tube of the material,
/// no cylinder, no pinion or rack, bad options); "nothing feasible" is a report with no winner.
///
/// The stages of the module docs, in order: deduplicate and prune (`Search::combos`), the best
/// pressure at each length and the length (`Search::scan`, `Search::polish`), then rank and
/// re-simulate the winner (`Search::ranked`, `Search::winner`).
pub fn search(
    p: &Params,
    catalogue: &Catalogue,
    material: Material,
    placement: Placement,
    ideal: Option<&Design>,
    opts: &SearchOptions,
    obs: &dyn Observer,
) -> Result<SearchReport> {
    opts.validate()?;
    opts.sim.check(p, "search option sim.dt_s")?;
    let start = Instant::now();
    let mut capped = p.clone();
    let range = &mut capped.bounds.p0_gauge_pa;
    range.hi = range.hi.min(opts.max_gauge_pa);
    let robust = match opts.uncertainty {
        Some(u) => Some(RobustModel::new(&capped, u)?),
        None => None,
    };
    let s = Search {
        p,
        capped,
        robust,
        catalogue,
        material,
        placement,
        opts,
        obs,
    };
    let tubes = s.tubes()?;
    let mut stats = SearchStats {
        combinations: tubes.len() * catalogue.cylinders.len() * catalogue.pinions.len(),
        ..SearchStats::default()
    };
    let combos = s.combos(&tubes, &mut stats);
    stats.simulated = combos.len();
    let scans = s.scan(&combos, &mut stats)?;
    let polished = s.polish(&combos, &scans, &mut stats)?;
    let ranked = s.ranked(&combos, polished);
    let top = ranked
        .iter()
        .take(opts.keep_top)
        .map(|(i, pt)| s.candidate(&combos[*i], pt))
        .collect();
    let best = ranked
        .first()
        .map(|(i, pt)| s.winner(&combos[*i], pt, ideal, &mut stats.kernel_runs));
    stats.elapsed_s = start.elapsed().as_secs_f64();
    Ok(SearchReport {
        material,
        placement,
        best,
        top,
        stats,
    })
}

/// [`search()`] of several groups at once, each a `(material, placement, ideal)`, in parallel
/// on the current rayon pool: the reports in the groups' order, the same as one at a time. An
/// error names its group after `what` ("searching the catalogue for pvc, piston behind"); a
/// stop request is returned as it is.
pub fn search_groups(
    p: &Params,
    catalogue: &Catalogue,
    groups: &[(Material, Placement, Option<Design>)],
    opts: &SearchOptions,
    what: &str,
    obs: &dyn Observer,
) -> Result<Vec<SearchReport>> {
    use rayon::prelude::*;
    groups
        .par_iter()
        .map(|(m, pl, ideal)| {
            search(p, catalogue, *m, *pl, ideal.as_ref(), opts, obs).map_err(|e| match e {
                e @ Error::Interrupted { .. } => e,
                e => e.context(format!("{what} {m}, piston {pl}")),
            })
        })
        // Every group's result first, then the first error in the groups' order (collecting
        // into a `Result` at once would report whichever failed first in time).
        .collect::<Vec<_>>()
        .into_iter()
        .collect()
}

/// The inputs every stage of one [`search()`] reads.
struct Search<'a> {
    p: &'a Params,
    /// `p` with the pressure range capped at the pressure rule: what the stages search in.
    capped: Params,
    /// The robust objective's model (over `capped`), when there is one.
    robust: Option<RobustModel>,
    catalogue: &'a Catalogue,
    material: Material,
    placement: Placement,
    opts: &'a SearchOptions,
    obs: &'a dyn Observer,
}

impl Search<'_> {
    /// `f` on every item side by side ([`lockstep_built`]), each a lockstep task with its own
    /// [`Ctx`] at the stage's kernel options and root tolerance: the same results as one at a
    /// time.
    fn lockstep<T: Sync, R: Send>(
        &self,
        (sim, pressure_tol_pa): (SimOptions, f64),
        items: &[T],
        f: impl Fn(&Ctx<'_>, &T) -> R + Sync,
    ) -> Result<Vec<R>> {
        lockstep_built(&sim, items, self.obs, |queue, item| {
            let ctx = Ctx {
                search: self,
                sim,
                pressure_tol_pa,
                queue,
            };
            f(&ctx, item)
        })
    }

    /// The catalogue's tubes of the material (indices), after checking that every kind of part
    /// is there.
    fn tubes(&self) -> Result<Vec<usize>> {
        let (catalogue, material) = (self.catalogue, self.material);
        let origin = &catalogue.origin;
        let tubes: Vec<usize> = (0..catalogue.tubes.len())
            .filter(|&i| catalogue.tubes[i].material == material)
            .collect();
        if tubes.is_empty() {
            return Err(Error::Input(format!(
                "{origin}: no tube of material {material}; add a [[tube]] with material = \
                 \"{material}\" (in a CSV catalogue: a row with kind = tube and that material)"
            )));
        }
        for (what, n) in [
            ("cylinder", catalogue.cylinders.len()),
            ("pinion", catalogue.pinions.len()),
            ("rack", catalogue.racks.len()),
        ] {
            if n == 0 {
                return Err(Error::Input(format!(
                    "{origin}: no {what} in the catalogue; add at least one [[{what}]] (in a \
                     CSV catalogue: a row with kind = {what})"
                )));
            }
        }
        Ok(tubes)
    }

    /// Stages 1 and 2: one combination per physically distinct tube x cylinder x pinion (the
    /// cheapest parts of each, with the cheapest rack that covers the stroke), those that fail
    /// a closed-form check counted in `stats.rejected` and dropped.
    fn combos(&self, tubes: &[usize], stats: &mut SearchStats) -> Vec<Combo> {
        let (p, catalogue) = (self.p, self.catalogue);
        let tube_groups = group_by(tubes.iter().map(|&i| {
            let t = &catalogue.tubes[i];
            (i, tube_key(t, p), price_or_inf(t.price_usd_per_m))
        }));
        let cyl_groups = group_by(
            catalogue
                .cylinders
                .iter()
                .enumerate()
                .map(|(i, c)| (i, cylinder_key(c, p), price_or_inf(c.price_usd))),
        );
        let pinion_groups = group_by(
            catalogue
                .pinions
                .iter()
                .enumerate()
                .map(|(i, g)| (i, g.pitch_radius_m().to_bits(), price_or_inf(g.price_usd))),
        );
        let mut combos = Vec::new();
        for (_, tm) in &tube_groups {
            for (_, cm) in &cyl_groups {
                for (_, gm) in &pinion_groups {
                    stats.distinct += 1;
                    match self.combo(tm[0], cm[0], gm) {
                        Ok(c) => combos.push(c),
                        Err(r) => *stats.rejected.entry(r.name()).or_default() += 1,
                    }
                }
            }
        }
        combos
    }

    /// Tube `ti` and cylinder `ci` with the cheapest drive of the pinion group `gm`, or why
    /// they are dropped.
    fn combo(&self, ti: usize, ci: usize, gm: &[usize]) -> Result<Combo, Reject> {
        let (p, catalogue) = (self.p, self.catalogue);
        let cyl = &catalogue.cylinders[ci];
        let (gi, ri, drive_price) = self.drive(gm, cyl.stroke_m).ok_or(Reject::NoRack)?;
        let (tube, pinion) = (&catalogue.tubes[ti], &catalogue.pinions[gi]);
        let assembly = Assembly::new(p, tube, cyl, pinion, self.placement);
        assembly.check_geometry(p)?;
        Ok(Combo {
            tube: ti,
            cylinder: ci,
            pinion: gi,
            rack: ri,
            assembly,
            price: drive_price + price_or_inf(cyl.price_usd),
        })
    }

    /// The cheapest (pinion, rack, price) of a pinion group whose rack covers `stroke`.
    fn drive(&self, members: &[usize], stroke: f64) -> Option<(usize, usize, f64)> {
        let catalogue = self.catalogue;
        let mut best: Option<(usize, usize, f64)> = None;
        for &gi in members {
            let g = &catalogue.pinions[gi];
            for (ri, r) in catalogue.racks.iter().enumerate() {
                if r.meshes_with(g) && r.length_m >= stroke {
                    let price = price_or_inf(g.price_usd) + price_or_inf(r.price_usd);
                    if best.is_none_or(|b| price < b.2) {
                        best = Some((gi, ri, price));
                    }
                }
            }
        }
        best
    }

    /// Stage 4, the scan: every combination at `length_points` lengths with the scan's step
    /// and tolerance (in parallel, in catalogue order), feasible and infeasible ones counted.
    fn scan(&self, combos: &[Combo], stats: &mut SearchStats) -> Result<Vec<ScanResult>> {
        let opts = self.opts;
        let sim = SimOptions {
            dt_s: opts.sim.dt_s * opts.scan_dt_factor,
            ..opts.sim
        };
        let stage = (sim, opts.scan_pressure_tol_pa);
        let scans: Vec<ScanResult> =
            self.lockstep(stage, combos, |ctx, c| ctx.scan(&c.assembly))?;
        stats.kernel_runs += scans.iter().map(|s| s.runs).sum::<u64>();
        for s in &scans {
            match s.best {
                Some(_) => stats.feasible += 1,
                None => {
                    let why = s.fail.unwrap_or(Fail::Other).name();
                    *stats.infeasible.entry(why).or_default() += 1
                }
            }
        }
        Ok(scans)
    }

    /// Stage 4, the polish: the scan's best `min_polished` and every combination within
    /// `polish_window_s` of the scan's best, each polished at the normal step and tolerance.
    /// Returns (combination, its polished best point) in the polish order.
    fn polish(
        &self,
        combos: &[Combo],
        scans: &[ScanResult],
        stats: &mut SearchStats,
    ) -> Result<Vec<(usize, Option<Point>)>> {
        let opts = self.opts;
        let mut order: Vec<usize> = (0..combos.len())
            .filter(|&i| scans[i].best.is_some())
            .collect();
        let t_of = |i: usize| scans[i].best.map_or(f64::INFINITY, |b| b.t_finish_s);
        order.sort_by(|&a, &b| t_of(a).total_cmp(&t_of(b)).then(a.cmp(&b)));
        let cut = order.first().map_or(0.0, |&first| t_of(first)) + opts.polish_window_s;
        let polish_set: Vec<usize> = order
            .iter()
            .enumerate()
            .filter(|(rank, &i)| *rank < opts.min_polished || t_of(i) <= cut)
            .map(|(_, &i)| i)
            .collect();
        stats.polished = polish_set.len();
        let stage = (opts.sim, opts.pressure_tol_pa);
        let polished: Vec<(usize, Option<Point>, u64)> =
            self.lockstep(stage, &polish_set, |ctx, &i| {
                let start = scans[i].best.expect("feasible");
                let (pt, runs) = ctx.polish(&combos[i].assembly, start);
                (i, pt, runs)
            })?;
        stats.kernel_runs += polished.iter().map(|x| x.2).sum::<u64>();
        Ok(polished.into_iter().map(|(i, pt, _)| (i, pt)).collect())
    }

    /// Stage 5, the ranking: the polished points, fastest first, then cheapest, then in
    /// catalogue order.
    fn ranked(
        &self,
        combos: &[Combo],
        polished: Vec<(usize, Option<Point>)>,
    ) -> Vec<(usize, Point)> {
        let mut ranked: Vec<(usize, Point)> = polished
            .into_iter()
            .filter_map(|(i, pt)| pt.map(|pt| (i, pt)))
            .collect();
        ranked.sort_by(|a, b| {
            a.1.t_finish_s
                .total_cmp(&b.1.t_finish_s)
                .then(combos[a.0].price.total_cmp(&combos[b.0].price))
                .then(a.0.cmp(&b.0))
        });
        ranked
    }

    /// A ranked combination as a runner-up row.
    fn candidate(&self, c: &Combo, pt: &Point) -> Candidate {
        let catalogue = self.catalogue;
        Candidate {
            tube: catalogue.tubes[c.tube].describe(),
            cylinder: catalogue.cylinders[c.cylinder].describe(),
            pinion: catalogue.pinions[c.pinion].describe(),
            tank_length_m: pt.tank_length_m,
            p0_gauge_pa: pt.p0_gauge_pa,
            t_finish_s: pt.t_finish_s,
            limit: pt.limit,
        }
    }

    /// Stage 5, the winner: re-simulated with [`Assembly::evaluate`] (and at the slow corner
    /// under the robust objective), compared with the ideal optimum if given.
    fn winner(
        &self,
        c: &Combo,
        pt: &Point,
        ideal: Option<&Design>,
        kernel_runs: &mut u64,
    ) -> RealisticTrain {
        let (p, catalogue, opts) = (self.p, self.catalogue, self.opts);
        *kernel_runs += 1;
        let evaluation = c
            .assembly
            .evaluate(p, pt.tank_length_m, pt.p0_gauge_pa, &opts.sim);
        let ideal = ideal.map(|d| ideal_gap(p, d, &evaluation, &opts.sim));
        let worst_case = opts.uncertainty.map(|u| {
            *kernel_runs += 1;
            let slow = u.corner_params(p, Corner::Slow);
            let setting = u.corner_pressure(Corner::Slow, pt.p0_gauge_pa);
            c.assembly
                .evaluate(&slow, pt.tank_length_m, setting, &opts.sim)
        });
        RealisticTrain {
            material: self.material,
            placement: self.placement,
            parts: Parts {
                tube: catalogue.tubes[c.tube].clone(),
                cylinder: catalogue.cylinders[c.cylinder].clone(),
                pinion: catalogue.pinions[c.pinion].clone(),
                rack: catalogue.racks[c.rack].clone(),
            },
            assembly: c.assembly,
            tank_length_m: pt.tank_length_m,
            p0_gauge_pa: pt.p0_gauge_pa,
            pressure_limit: pt.limit,
            evaluation,
            worst_case,
            uncertainty: opts.uncertainty,
            ideal,
            sim: opts.sim,
            catalogue: catalogue.origin.clone(),
        }
    }
}

fn ideal_gap(p: &Params, d: &Design, real: &Evaluation, sim: &SimOptions) -> IdealGap {
    let e = evaluate(p, d, sim);
    let t_ideal = e.outcome.t_finish_s;
    let gap = match (real.outcome.t_finish_s, t_ideal) {
        (Some(r), Some(i)) => Some(r - i),
        _ => None,
    };
    IdealGap {
        design: *d,
        t_finish_s: t_ideal,
        feasible: e.feasible(),
        gap_s: gap,
        gap_pct: gap.zip(t_ideal).map(|(g, i)| 100.0 * g / i),
    }
}

/// The fastest feasible realistic train of `material` with the piston at `placement`, or an
/// error that says why there is none (see [`search()`]; this one does not stop halfway).
///
/// ```no_run
/// use trainsweep::parts::{realistic_search, Catalogue, SearchOptions};
/// use trainsweep::{Material, Params, Placement};
/// let p = Params::default();
/// let cat = Catalogue::embedded();
/// let train = realistic_search(&p, &cat, Material::Pvc, Placement::Behind, None,
///                              &SearchOptions::default()).unwrap();
/// assert!(train.evaluation.feasible());
/// ```
pub fn realistic_search(
    p: &Params,
    catalogue: &Catalogue,
    material: Material,
    placement: Placement,
    ideal: Option<&Design>,
    opts: &SearchOptions,
) -> Result<RealisticTrain> {
    search(p, catalogue, material, placement, ideal, opts, &Quiet)?.into_best()
}
