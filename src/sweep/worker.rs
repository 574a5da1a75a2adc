//! A worker: claims batches in order, samples their design points, runs them through the batch
//! kernel once per point, derives the other placement's rows, counts them per group and turns
//! the kept rows into Arrow columns for the writer.

use std::sync::mpsc::SyncSender;

use arrow_array::RecordBatch;

use super::group::Group;
use super::options::RunOptions;
use super::plan::{Batch, Plan};
use super::reach;
use super::schedule::{Gate, Schedule};
use super::screen::{least_violation, MAX_PLACEMENTS};
use super::screen_block::{screen_block, Known};
use super::spec::Keep;
use crate::model::{
    violation_of, Derived, Design, Margins, Material, Params, Placement, Violations,
};
use crate::sim::{evaluate_many, finish_evaluation, Evaluation, KernelPath, Outcome, Status};
use crate::store;

/// A kept row of `keep = "top"`, ranked by (finish time, design point), or for the least
/// infeasible rows by (normalised violation, design point).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ranked {
    pub(crate) t: f64,
    pub(crate) j: u64,
    /// Its row in the material's index space (files list rows in this order).
    pub(crate) r: u64,
    pub(crate) e: Evaluation,
}

impl Ranked {
    pub(crate) fn cmp(a: &Ranked, b: &Ranked) -> std::cmp::Ordering {
        Self::order(a.key(), b.key())
    }

    /// What it is ranked by: `(t, j)`.
    fn key(&self) -> (f64, u64) {
        (self.t, self.j)
    }

    /// The ranking of two keys.
    fn order((t, j): (f64, u64), (ot, oj): (f64, u64)) -> std::cmp::Ordering {
        t.total_cmp(&ot).then(j.cmp(&oj))
    }
}

/// How many rows list `i` of [`Done::top`] keeps: lists `0..P` are each placement's fastest
/// feasible rows (`top_k`), lists `P..2P` its least infeasible ones (`infeasible_k`).
pub(crate) fn top_limit(plan: &Plan, i: usize) -> usize {
    let k = plan.spec.output.keep.top_k().unwrap_or(0);
    let limit = if i < plan.spec.placements.len() {
        k
    } else {
        plan.spec.output.infeasible_k
    };
    limit as usize
}

/// The ranking key of an infeasible row: exactly the one refinement computes from the stored
/// columns when it picks its least infeasible candidates (the margins, the traction limit
/// from `mass_kg`, whether the run ended normally), so each chunk keeps what it would pick.
fn infeasibility(p: &Params, e: &Evaluation) -> f64 {
    let limit = p.traction_limit_n(e.derived.mass_kg);
    violation_of(p, &e.margins, limit, e.outcome.status == Status::Ok).max(f64::MIN_POSITIVE)
}

/// Keeps the `k` best of `v`.
fn keep_best(v: &mut Vec<Ranked>, k: usize) {
    if v.len() > k {
        v.select_nth_unstable_by(k, Ranked::cmp);
        v.truncate(k);
    }
}

/// The `k` best rows offered so far (by [`Ranked::cmp`]), gathered without holding every row:
/// rows pile up to `2 k`, are trimmed to the `k` best, and a row behind the worst of the last
/// trim is not taken at all (`k` rows are already better). [`Best::into_rows`] gives the rows
/// that keeping every row and then [`keep_best`] gives.
pub(crate) struct Best {
    k: usize,
    rows: Vec<Ranked>,
    /// `(t, j)` of the worst row of the last trim.
    cutoff: Option<(f64, u64)>,
}

impl Best {
    pub(crate) fn new(k: usize) -> Self {
        Best {
            k,
            rows: Vec::new(),
            cutoff: None,
        }
    }

    /// Whether a row ranked `key` may still be among the `k` best.
    fn wants(&self, key: (f64, u64)) -> bool {
        self.k > 0 && self.cutoff.is_none_or(|c| Ranked::order(key, c).is_lt())
    }

    pub(crate) fn offer(&mut self, r: Ranked) {
        if !self.wants(r.key()) {
            return;
        }
        self.rows.push(r);
        if self.rows.len() >= 2 * self.k {
            keep_best(&mut self.rows, self.k);
            self.cutoff = self
                .rows
                .iter()
                .max_by(|a, b| Ranked::cmp(a, b))
                .map(Ranked::key);
        }
    }

    pub(crate) fn into_rows(mut self) -> Vec<Ranked> {
        keep_best(&mut self.rows, self.k);
        self.rows
    }
}

/// The flag of a [`Scratch::slot`] entry that points into [`Scratch::screened`].
const SCREENED: u32 = 1 << 31;

/// One evaluated batch, on its way to the writer.
pub(crate) struct Done {
    pub(crate) batch: Batch,
    /// The kept rows (none when nothing is kept).
    pub(crate) rows: Option<RecordBatch>,
    /// `keep = "top"`: the batch's best feasible rows per placement, then its least
    /// infeasible rows per placement ([`top_limit`]).
    pub(crate) top: Vec<Vec<Ranked>>,
    /// Counts per placement (index into the spec's placements).
    pub(crate) groups: Vec<Group>,
}

/// A worker's reusable buffers.
struct Scratch {
    /// The batch's rows: (design point, placement index).
    rows: Vec<(u64, usize)>,
    /// Where each design point of the batch's range sits in `points` (`u32::MAX`: absent).
    slot: Vec<u32>,
    /// The batch's distinct design point indices, in order of first appearance, and their
    /// coordinates (one column per variable).
    js: Vec<u64>,
    xs: [Vec<f64>; 6],
    /// The batch's design points to integrate, with the first placement of the sweep.
    points: Vec<Design>,
    /// What the screen says of each of `js` ([`screen_block`]).
    known: Vec<Known>,
    /// What is known of the screened-out points, per placement (slots with [`SCREENED`]).
    screened: Vec<[Violations; MAX_PLACEMENTS]>,
    /// With `infeasible_k`: where each screened point is in `js` and `xs`, and the lower bounds
    /// of its rows' ranking keys ([`least_violation`]).
    screened_at: Vec<usize>,
    bounds: Vec<[f64; MAX_PLACEMENTS]>,
    /// Their evaluations.
    point_evals: Vec<Evaluation>,
    /// One evaluation per row.
    evals: Vec<Evaluation>,
    /// One design point index per row.
    ids: Vec<u64>,
    /// The rows that were not screened out, as (row in the batch, design point, placement
    /// index), and for a whole block their points' places in `js`.
    live: Vec<(u32, u64, usize)>,
    live_at: Vec<usize>,
    /// The first design point of the rows.
    jmin: u64,
    filler: Evaluation,
}

/// The evaluation of `e`'s design with another piston placement.
///
/// The placement changes the train's height and length and nothing else: mass, areas, volumes
/// and so the whole run are the same. So each design point is simulated once, and the other
/// placement only redoes the geometry and the constraints, exactly as [`evaluate`](crate::sim::evaluate) would
/// (a test checks they agree bit for bit).
#[inline]
pub fn with_placement(params: &Params, e: &Evaluation, placement: Placement) -> Evaluation {
    if e.design.placement == placement {
        return *e;
    }
    let mut design = e.design;
    design.placement = placement;
    let derived = e.derived.placed(params, &design);
    let o = e.outcome;
    let margins = Margins::new(params, &design, &derived, o.max_traction_n, o.x_stop_m);
    Evaluation {
        design,
        derived,
        outcome: o,
        margins,
        violations: margins.violations(o.status == Status::Ok),
    }
}

/// The evaluation of `d` given the run (`outcome`) of its design point with either
/// placement, exactly as [`evaluate`](crate::sim::evaluate) gives it: the run does not depend on the placement (see
/// [`with_placement`]), so only the derived quantities and the constraints are computed.
#[inline]
pub fn with_outcome(params: &Params, d: &Design, outcome: Outcome) -> Evaluation {
    finish_evaluation(params, d, Derived::new(params, d), outcome)
}

impl Scratch {
    fn new(plan: &Plan) -> Self {
        let n = plan.batch_rows() as usize;
        Scratch {
            rows: Vec::with_capacity(n),
            slot: Vec::with_capacity(2 * n),
            js: Vec::with_capacity(n),
            xs: std::array::from_fn(|_| Vec::with_capacity(n)),
            points: Vec::with_capacity(n),
            known: Vec::with_capacity(n),
            screened: Vec::with_capacity(n),
            screened_at: Vec::with_capacity(n),
            bounds: Vec::with_capacity(n),
            point_evals: Vec::with_capacity(n),
            evals: Vec::with_capacity(n),
            ids: Vec::with_capacity(n),
            live: Vec::with_capacity(n),
            live_at: Vec::with_capacity(n),
            jmin: 0,
            filler: crate::sim::batch::blank(),
        }
    }

    /// Evaluates a task (the same rows of one or more materials' chunks), or returns `None`
    /// when `stop()` turns true between two of its slices of [`SLICE`] design points, so a stop
    /// request is seen within one slice's work (a fraction of a second even at the smallest
    /// step) rather than one batch's. The design points are sampled once for the whole task.
    fn run(&mut self, plan: &Plan, task: Vec<Batch>, stop: impl Fn() -> bool) -> Option<Vec<Done>> {
        let rows = task.first()?.rows.clone();
        self.sample(plan, rows);
        let materials: Vec<Material> = task.iter().map(|b| b.material).collect();
        self.screen(plan, &materials);
        (task.into_iter().enumerate())
            .map(|(m, batch)| self.evaluate(plan, m, batch, &stop))
            .collect()
    }

    /// The rows of `rows` as (design point, placement index), and their distinct design
    /// points, sampled in one go.
    fn sample(&mut self, plan: &Plan, rows: std::ops::Range<u64>) {
        // Their design points lie in a range of at most two blocks.
        self.rows.clear();
        self.rows.extend(plan.row_indices(rows));
        let jmin = self.rows.iter().map(|r| r.0).min().unwrap_or(0);
        let jmax = self.rows.iter().map(|r| r.0).max().unwrap_or(0);
        self.jmin = jmin;
        self.slot.clear();
        self.slot.resize((jmax - jmin + 1) as usize, u32::MAX);
        // The distinct design points, in order of first appearance.
        self.js.clear();
        for &(j, _) in &self.rows {
            let s = &mut self.slot[(j - jmin) as usize];
            if *s == u32::MAX {
                *s = 0;
                self.js.push(j);
            }
        }
        for c in &mut self.xs {
            c.resize(self.js.len(), 0.0);
        }
        plan.sampler
            .columns(&self.js, self.xs.each_mut().map(|c| &mut c[..]));
    }

    /// What the screen says of the sampled points, for each of `materials` (nothing is known
    /// of any when the sweep does not screen).
    fn screen(&mut self, plan: &Plan, materials: &[Material]) {
        let n = self.js.len();
        self.known.clear();
        self.known.resize(n * materials.len(), None);
        if plan.screens() {
            let cols = self.xs.each_ref().map(|c| &c[..]);
            let (p, placements, dt) = (&plan.params, &plan.spec.placements, plan.sim.dt_s);
            screen_block(
                KernelPath::best(),
                p,
                cols,
                materials,
                placements,
                dt,
                &mut self.known,
            );
        }
    }

    /// Evaluates `batch`, the `m`-th material of the task whose rows [`Scratch::sample`]
    /// sampled and [`Scratch::screen`] screened.
    fn evaluate(
        &mut self,
        plan: &Plan,
        m: usize,
        batch: Batch,
        stop: &impl Fn() -> bool,
    ) -> Option<Done> {
        let placements = &plan.spec.placements;
        let jmin = self.jmin;
        self.points.clear();
        self.screened.clear();
        self.screened_at.clear();
        self.bounds.clear();
        let keep = plan.spec.output.keep;
        // Rows of infeasible designs are not written with these keep modes, so designs known
        // to be infeasible before their run are not integrated (exact screening). With
        // `infeasible_k`, the least infeasible rows need exact margins: a screened design that
        // may be among them is integrated after all ([`Scratch::integrate_near_misses`]).
        let screening = plan.screens();
        let least_infeasible = plan.spec.output.infeasible_k > 0;
        let dt = plan.sim.dt_s;
        let n = self.js.len();
        for (at, &j) in self.js.iter().enumerate() {
            let s = &mut self.slot[(j - jmin) as usize];
            let x = || self.xs.each_ref().map(|c| c[at]);
            let material = batch.material;
            let reached = (screening && self.known[m * n + at].is_none())
                .then(|| reach::certain(&plan.params, x(), material, placements, dt))
                .flatten();
            let known = self.known[m * n + at].or(reached.map(|r| r.known));
            if let Some(known) = known {
                *s = SCREENED | self.screened.len() as u32;
                self.screened.push(known);
                if least_infeasible {
                    self.screened_at.push(at);
                    self.bounds.push(match reached {
                        Some(r) => r.bound,
                        None => least_violation(&plan.params, x(), material, placements, dt),
                    });
                }
                continue;
            }
            *s = self.points.len() as u32;
            self.points
                .push(Design::from_array(x(), material, placements[0]));
        }
        self.point_evals.resize(self.points.len(), self.filler);
        for (designs, out) in self
            .points
            .chunks(SLICE)
            .zip(self.point_evals.chunks_mut(SLICE))
        {
            if stop() {
                return None;
            }
            evaluate_many(&plan.params, designs, &plan.sim, out);
        }
        if screening && least_infeasible && !self.screened.is_empty() {
            self.integrate_near_misses(plan, batch.material, jmin, stop)?;
        }

        let mut groups: Vec<Group> = placements
            .iter()
            .map(|&p| Group::new(batch.material, p))
            .collect();
        let np = placements.len();
        let mut top: Vec<Best> = match keep {
            Keep::Top(_) => (0..2 * np).map(|i| Best::new(top_limit(plan, i))).collect(),
            _ => Vec::new(),
        };
        self.evals.clear();
        self.ids.clear();
        let mut screened = [[[0u32; 256]; MAX_PLACEMENTS]; 4];
        self.live_rows(plan, &batch, &mut screened);
        for &(i, j, p) in &self.live {
            let slot = self.slot[(j - jmin) as usize];
            let point = &self.point_evals[slot as usize];
            let e = with_placement(&plan.params, point, placements[p]);
            groups[p].add(&e, j);
            match keep {
                Keep::All => {
                    self.evals.push(e);
                    self.ids.push(j);
                }
                Keep::Feasible if e.feasible() => {
                    self.evals.push(e);
                    self.ids.push(j);
                }
                Keep::Top(_) if e.feasible() => top[p].offer(Ranked {
                    t: e.outcome.t_finish_s.unwrap_or(f64::INFINITY),
                    j,
                    r: batch.rows.start + u64::from(i),
                    e,
                }),
                Keep::Top(_) if least_infeasible => top[np + p].offer(Ranked {
                    t: infeasibility(&plan.params, &e),
                    j,
                    r: batch.rows.start + u64::from(i),
                    e,
                }),
                _ => {}
            }
        }
        for (p, group) in groups.iter_mut().enumerate() {
            for bits in 0..256 {
                let n: u64 = screened.iter().map(|h| u64::from(h[p][bits])).sum();
                if n > 0 {
                    group.add_screened_times(Violations::from_bits(bits as u8), n);
                }
            }
        }
        let top: Vec<Vec<Ranked>> = top.into_iter().map(Best::into_rows).collect();
        let rows = (!self.evals.is_empty()).then(|| rows_of(plan, &self.evals, &self.ids));
        Some(Done {
            batch,
            rows,
            top,
            groups,
        })
    }
}

/// The screened rows of a batch, counted by placement and known violations: four histograms
/// taken in turn, so that rows with the same verdict (most of them) do not wait for each
/// other's increment of one counter.
type Screened = [[[u32; 256]; MAX_PLACEMENTS]; 4];

impl Scratch {
    /// Counts `batch`'s screened rows into `screened`, and lists its other rows in
    /// [`Scratch::live`], in row order. A batch that is one whole block (its points in order
    /// with each placement in turn: every batch of a sweep whose chunks hold whole blocks) is
    /// counted point by point, without a look at each row.
    fn live_rows(&mut self, plan: &Plan, batch: &Batch, screened: &mut Screened) {
        self.live.clear();
        let jmin = self.jmin;
        if plan.whole_block(&batch.rows) {
            let n = self.js.len();
            self.live_at.clear();
            for (at, &j) in self.js.iter().enumerate() {
                let slot = self.slot[(j - jmin) as usize];
                if slot & SCREENED == 0 {
                    self.live_at.push(at);
                    continue;
                }
                let known = &self.screened[(slot & !SCREENED) as usize];
                for (p, k) in known.iter().enumerate().take(plan.spec.placements.len()) {
                    screened[at % 4][p][k.bits() as usize] += 1;
                }
            }
            for p in 0..plan.spec.placements.len() {
                let row = |&at: &usize| ((p * n + at) as u32, self.js[at], p);
                self.live.extend(self.live_at.iter().map(row));
            }
            return;
        }
        for (i, &(j, p)) in self.rows.iter().enumerate() {
            let slot = self.slot[(j - jmin) as usize];
            if slot & SCREENED != 0 {
                let known = self.screened[(slot & !SCREENED) as usize][p];
                screened[i % 4][p][known.bits() as usize] += 1;
            } else {
                self.live.push((i as u32, j, p));
            }
        }
    }

    /// `keep = "top"` with `infeasible_k`: integrates, after all, the screened design points
    /// whose rows may be among the batch's least infeasible ones, so that those are exactly
    /// what integrating every point would give, and leaves the rest screened.
    ///
    /// Per placement, the rows compete by (key, design point): an integrated row by its key
    /// ([`infeasibility`]), a screened one by a lower bound on it ([`least_violation`]). The
    /// `infeasible_k` first of them are the list. A screened row in the list is integrated (with
    /// its point's other rows) and competes again by its key; once the list holds only
    /// integrated rows, `infeasible_k` rows rank before every screened row's bound, so before its
    /// key: none of them can be in the list. Every screened row is infeasible, so the fastest
    /// feasible rows do not change.
    fn integrate_near_misses(
        &mut self,
        plan: &Plan,
        material: Material,
        jmin: u64,
        stop: &impl Fn() -> bool,
    ) -> Option<()> {
        let placements = &plan.spec.placements;
        let k = plan.spec.output.infeasible_k as usize;
        // Per placement: (key or bound, design point, screened entry or NONE).
        const NONE: u32 = u32::MAX;
        let mut rivals: Vec<Vec<(f64, u64, u32)>> = vec![Vec::new(); placements.len()];
        for &(j, p) in &self.rows {
            let slot = self.slot[(j - jmin) as usize];
            if slot & SCREENED != 0 {
                let i = slot & !SCREENED;
                rivals[p].push((self.bounds[i as usize][p], j, i));
            } else {
                let e = with_placement(
                    &plan.params,
                    &self.point_evals[slot as usize],
                    placements[p],
                );
                if !e.feasible() {
                    rivals[p].push((infeasibility(&plan.params, &e), j, NONE));
                }
            }
        }
        let rank = |a: &(f64, u64, u32), b: &(f64, u64, u32)| Ranked::order((a.0, a.1), (b.0, b.1));
        let mut wanted: Vec<u32> = Vec::new();
        // Each round integrates the screened rows among the first `m` (k, then twice as many
        // each round), so that a few rounds do: a screened row's key is often well above its
        // bound, and each round costs a pass over the batch's rows.
        let mut m = k;
        loop {
            wanted.clear();
            let mut settled = true;
            for list in &mut rivals {
                let m = m.min(list.len());
                if list.len() > m {
                    list.select_nth_unstable_by(m, rank);
                }
                let (head, _) = list.split_at_mut(m);
                if head.len() > k {
                    head.select_nth_unstable_by(k, rank);
                }
                settled &= head[..k.min(head.len())].iter().all(|r| r.2 == NONE);
                wanted.extend(head.iter().map(|r| r.2).filter(|&i| i != NONE));
            }
            if settled {
                return Some(());
            }
            m = m.saturating_mul(2);
            wanted.sort_unstable();
            wanted.dedup();
            let first = self.points.len();
            for &i in &wanted {
                let at = self.screened_at[i as usize];
                let j = self.js[at];
                self.slot[(j - jmin) as usize] = self.points.len() as u32;
                let x = self.xs.each_ref().map(|c| c[at]);
                self.points
                    .push(Design::from_array(x, material, placements[0]));
            }
            self.point_evals.resize(self.points.len(), self.filler);
            for (designs, out) in self.points[first..]
                .chunks(SLICE)
                .zip(self.point_evals[first..].chunks_mut(SLICE))
            {
                if stop() {
                    return None;
                }
                evaluate_many(&plan.params, designs, &plan.sim, out);
            }
            // The integrated rows compete by their keys now.
            for (p, list) in rivals.iter_mut().enumerate() {
                for r in list.iter_mut().filter(|r| r.2 != NONE) {
                    let slot = self.slot[(r.1 - jmin) as usize];
                    if slot & SCREENED == 0 {
                        let e = with_placement(
                            &plan.params,
                            &self.point_evals[slot as usize],
                            placements[p],
                        );
                        *r = (infeasibility(&plan.params, &e), r.1, NONE);
                    }
                }
            }
        }
    }
}

/// The Arrow rows of `evals` (design points `ids`), with their `design_id`s when the sweep's
/// table has them.
pub(crate) fn rows_of(plan: &Plan, evals: &[Evaluation], ids: &[u64]) -> RecordBatch {
    if plan.sampler.has_design_id() {
        let design_ids: Vec<i64> = ids
            .iter()
            .map(|&j| plan.sampler.design_id(j).unwrap_or_default())
            .collect();
        store::record_batch_with(evals, ids, Some(&design_ids))
    } else {
        store::record_batch(evals, ids)
    }
}

/// Design points evaluated between two looks at the stop flag: about a millisecond of work
/// at the default step, a few tenths of a second at the smallest (the results do not depend
/// on it: the kernel's result for a design does not depend on its neighbours).
const SLICE: usize = 1024;

pub(crate) fn worker(
    plan: &Plan,
    schedule: &Schedule,
    gate: &Gate,
    tx: &SyncSender<Done>,
    opts: &RunOptions,
    say: &dyn Fn(&str),
) {
    let mut scratch = Scratch::new(plan);
    let stop = || opts.stop_signal().is_some();
    loop {
        if stop() {
            return;
        }
        let task = match schedule.next(plan, &stop, say) {
            Ok(Some(t)) => t,
            Ok(None) => return,
            Err(e) => {
                schedule.fail(e);
                gate.abort();
                return;
            }
        };
        let last = task.last().map_or(0, |b| b.id);
        if !gate.enter(last) {
            return;
        }
        let Some(dones) = scratch.run(plan, task, stop) else {
            return;
        };
        for done in dones {
            if tx.send(done).is_err() {
                gate.abort();
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Bounds, Material};
    use crate::sample::Lhs;
    use crate::sim::{evaluate, SimOptions};

    #[test]
    fn switching_the_placement_gives_exactly_what_evaluate_gives() {
        let params = Params::default();
        let opts = SimOptions::default();
        let lhs = Lhs::new(3000, 5, &Bounds::default());
        for j in 0..3000 {
            let m = Material::ALL[j as usize % 7];
            let d = Design::from_array(lhs.point(j), m, Placement::Behind);
            let behind = evaluate(&params, &d, &opts);
            for p in Placement::ALL {
                let mut dp = d;
                dp.placement = p;
                assert_eq!(
                    with_placement(&params, &behind, p),
                    evaluate(&params, &dp, &opts)
                );
            }
        }
    }
}
