//! The batch kernel: many designs stepped side by side in explicit SIMD registers.
//!
//! One RK4 step of one design is a long chain of dependent operations (the division of the
//! pressure term `q / (b + x)` at the three inner stages and at the step's end, and a few
//! dozen multiplies and adds), so a single design leaves the CPU
//! waiting on latency. Here the lanes' state is held as struct-of-arrays and each step runs
//! over `U` vectors of `Simd::W` lanes (AVX-512: 4 x 8 lanes, AVX2: 4 x 4, SSE2: 8 x 2) taken
//! together as one `Multi`, so that each operation of the step runs on all of them before the
//! next and their independent chains lie side by side where the out-of-order core can overlap
//! them. The bookkeeping is vectorised too: a plain step (no event inside it) is committed
//! through masks, with the step count, the traction maximum, the speed maximum and the clock
//! updated in the registers. Only a lane whose step holds something (the end of thrust, a
//! stall, the time limit, a number leaving f64's range) leaves the vector path: it goes through
//! the scalar kernel's own `Thrust::advance`, which handles the event inside the step exactly
//! as [`evaluate`](super::evaluate) does. The one exception is the commonest event, the end of
//! thrust: the design waits, its lane takes the next design at once, and once as many designs
//! wait as the kernel has lanes, their cuts are located together on all the vectors side by
//! side (`cut_many`, which runs the scalar kernel's own `cut_at` on a `Multi`). A design
//! whose thrust stage is over gets its coast (closed form) and constraints.
//!
//! The physics is not written here: the equations (`super::ode`) and the events
//! (`super::events`) are generic over the lane type, and the scalar kernel runs them on
//! `f64`. Every path therefore computes the scalar kernel's operations in the same order, with
//! no fused multiply-add and no approximate reciprocal (`super::simd`), and the results are
//! bit-identical to [`evaluate`](super::evaluate) on each design, on every code path
//! (`tests/batch.rs` checks every field of every design on each path this CPU can run).
//!
//! The path is chosen at run time ([`KernelPath::best`]): the widest instruction set the CPU
//! has (or the one `TRAINSWEEP_KERNEL` names), so one binary runs on any x86-64 (and, through
//! the portable path, anywhere else).

use super::events::{cut_at, peak};
use super::multi::Multi;
use super::ode::{Ode, Traction};
#[cfg(target_arch = "x86_64")]
use super::simd::{Avx2, Avx2Token, Avx512, Avx512Token, Sse2, Sse2Token};
use super::simd::{Counted, Op, Portable, Simd};
use super::{coast_after, CoastMethod, Evaluation, SimOptions, Thrust, ThrustResult, Train};
use crate::error::{Error, Result};
use crate::model::{Derived, Design, Params};

/// The environment variable that forces a kernel path ([`KernelPath::best`]): `portable`,
/// `sse2`, `avx2` or `avx512`. Every path gives the same bits; forcing one reproduces another
/// CPU's timing, or checks that claim.
pub const KERNEL_ENV: &str = "TRAINSWEEP_KERNEL";

/// Most lanes any path keeps in flight.
pub const LANES: usize = 32;

/// An implementation of the batch kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum KernelPath {
    /// Plain arrays, 4 x 4 lanes: any CPU.
    Portable,
    /// SSE2, 8 x 2 lanes: every x86-64.
    Sse2,
    /// AVX2, 4 x 4 lanes.
    Avx2,
    /// AVX-512F, 4 x 8 lanes.
    Avx512,
}

impl KernelPath {
    /// Every path, narrowest first.
    pub const ALL: [KernelPath; 4] = [
        KernelPath::Portable,
        KernelPath::Sse2,
        KernelPath::Avx2,
        KernelPath::Avx512,
    ];

    /// The name used in benchmarks and messages.
    pub const fn name(self) -> &'static str {
        match self {
            KernelPath::Portable => "portable",
            KernelPath::Sse2 => "sse2",
            KernelPath::Avx2 => "avx2",
            KernelPath::Avx512 => "avx512",
        }
    }

    /// Lanes in flight.
    pub const fn lanes(self) -> usize {
        match self {
            KernelPath::Portable => 16,
            KernelPath::Sse2 => 16,
            KernelPath::Avx2 => 16,
            KernelPath::Avx512 => 32,
        }
    }

    /// Whether this CPU can run the path.
    pub fn is_available(self) -> bool {
        match self {
            KernelPath::Portable => true,
            #[cfg(target_arch = "x86_64")]
            KernelPath::Sse2 => Sse2Token::detect().is_some(),
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2 => Avx2Token::detect().is_some(),
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => Avx512Token::detect().is_some(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The paths this CPU can run, narrowest first.
    pub fn available() -> Vec<KernelPath> {
        Self::ALL.into_iter().filter(|p| p.is_available()).collect()
    }

    /// The widest path this CPU can run.
    pub fn widest() -> KernelPath {
        Self::ALL
            .into_iter()
            .rev()
            .find(|p| p.is_available())
            .unwrap_or(KernelPath::Portable)
    }

    /// What [`evaluate_many`] uses: the path [`KERNEL_ENV`] names, else the widest.
    ///
    /// # Panics
    /// When [`KERNEL_ENV`] names a path this CPU lacks or none at all (the CLI and the Python
    /// package check it first with [`KernelPath::from_env`], which says so as an error).
    pub fn best() -> KernelPath {
        static BEST: std::sync::OnceLock<KernelPath> = std::sync::OnceLock::new();
        *BEST.get_or_init(|| match Self::from_env() {
            Ok(forced) => forced.unwrap_or_else(Self::widest),
            Err(e) => panic!("{e}"),
        })
    }

    /// The path [`KERNEL_ENV`] forces: `None` when it is unset or empty.
    pub fn from_env() -> Result<Option<KernelPath>> {
        Self::forced(std::env::var(KERNEL_ENV).ok().as_deref())
    }

    /// The path a value of [`KERNEL_ENV`] forces, checked against this CPU.
    ///
    /// ```
    /// use trainsweep::KernelPath;
    /// assert_eq!(KernelPath::forced(None).unwrap(), None);
    /// assert_eq!(KernelPath::forced(Some("portable")).unwrap(), Some(KernelPath::Portable));
    /// let err = KernelPath::forced(Some("avx9")).unwrap_err().to_string();
    /// assert!(err.starts_with("TRAINSWEEP_KERNEL = avx9: not a kernel path;"), "{err}");
    /// assert!(err.contains("portable, sse2, avx2, avx512"), "{err}");
    /// ```
    pub fn forced(value: Option<&str>) -> Result<Option<KernelPath>> {
        let Some(value) = value.filter(|v| !v.is_empty()) else {
            return Ok(None);
        };
        let names = |paths: &[KernelPath]| -> String {
            paths
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let here = names(&Self::available());
        let reason = match Self::ALL.into_iter().find(|p| p.name() == value) {
            Some(path) if path.is_available() => return Ok(Some(path)),
            Some(path) => format!(
                "this CPU cannot run the {path} kernel; use one it has: {here} (or unset \
                 {KERNEL_ENV} for the widest)"
            ),
            None => format!(
                "not a kernel path; use one of: {} (this CPU has {here}; or unset {KERNEL_ENV} \
                 for the widest)",
                names(&Self::ALL)
            ),
        };
        Err(Error::InvalidValue {
            what: KERNEL_ENV.to_string(),
            value: value.to_string(),
            reason,
        })
    }
}

impl std::fmt::Display for KernelPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What a busy lane carries besides its vector state.
struct Slot {
    index: usize,
    train: Train,
    derived: Derived,
    thrust: Thrust,
}

/// One value per lane, aligned for vector loads.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Col([f64; LANES]);

/// The lanes as arrays: the per-design constants the step needs, the integration state and the
/// thrust stage's running results (clock, steps, traction and speed maxima).
struct Lanes {
    q: Col,
    b: Col,
    s: Col,
    kk: Col,
    big_m: Col,
    apg_patm: Col,
    /// Where a plain step must end before: the end of thrust or the finish line, whichever
    /// comes first.
    x_end: Col,
    x: Col,
    v: Col,
    a: Col,
    t: Col,
    steps: Col,
    max_traction: Col,
    v_max: Col,
    /// Bit `i`: lane `i` holds a design.
    active: u64,
    slots: [Option<Slot>; LANES],
}

impl Lanes {
    fn idle() -> Self {
        let z = Col([0.0; LANES]);
        Lanes {
            q: z,
            b: Col([1.0; LANES]),
            s: z,
            kk: z,
            big_m: z,
            apg_patm: z,
            x_end: Col([1.0; LANES]),
            x: z,
            v: z,
            a: z,
            t: z,
            steps: z,
            max_traction: z,
            v_max: z,
            active: 0,
            slots: std::array::from_fn(|_| None),
        }
    }

    fn load(&mut self, i: usize, slot: Slot, a0: f64) {
        let tr = &slot.train;
        (self.q.0[i], self.b.0[i], self.s.0[i], self.kk.0[i]) = (tr.q, tr.b, tr.s, tr.kk);
        (self.big_m.0[i], self.apg_patm.0[i]) = (tr.big_m, tr.apg_patm);
        self.x_end.0[i] = tr.la.min(tr.finish);
        (self.x.0[i], self.v.0[i], self.a.0[i]) = (0.0, 0.0, a0);
        self.sync_from(i, &slot.thrust);
        self.slots[i] = Some(slot);
        self.active |= 1 << i;
    }

    /// Parks an empty lane on harmless numbers.
    fn park(&mut self, i: usize) {
        self.slots[i] = None;
        self.active &= !(1 << i);
        (self.q.0[i], self.b.0[i], self.s.0[i], self.kk.0[i]) = (0.0, 1.0, 0.0, 0.0);
        (self.x.0[i], self.v.0[i], self.a.0[i]) = (0.0, 0.0, 0.0);
    }

    /// The lane's running results from its thrust state.
    fn sync_from(&mut self, i: usize, th: &Thrust) {
        self.t.0[i] = th.t;
        self.steps.0[i] = f64::from(th.out.steps);
        self.max_traction.0[i] = th.out.max_traction_n;
        self.v_max.0[i] = th.out.v_max_m_s;
    }
}

/// What the kernel is asked: the model, the designs and the options, and what finishes a design.
#[derive(Clone, Copy)]
struct Job<'a> {
    p: &'a Params,
    designs: &'a [Design],
    /// Each design's derived quantities, when given (trains built from real parts); else
    /// [`Derived::new`].
    derived: Option<&'a [Derived]>,
    opts: &'a SimOptions,
}

impl<'a> Job<'a> {
    fn new(
        p: &'a Params,
        designs: &'a [Design],
        derived: Option<&'a [Derived]>,
        opts: &'a SimOptions,
    ) -> Self {
        Job {
            p,
            designs,
            derived,
            opts,
        }
    }

    /// Design `index` through the scalar kernel.
    fn scalar(&self, index: usize) -> Evaluation {
        let d = &self.designs[index];
        match self.derived {
            Some(ds) => super::evaluate_derived(self.p, d, ds[index], self.opts),
            None => super::evaluate(self.p, d, self.opts),
        }
    }

    /// Design `index`, whose thrust stage is over: its coast and constraints into `out[index]`.
    #[inline(always)]
    fn finish(
        &self,
        index: usize,
        train: &Train,
        derived: &Derived,
        done: ThrustResult,
        out: &mut [Evaluation],
    ) {
        let outcome = coast_after(train, self.opts, done, &mut ());
        let d = &self.designs[index];
        let (margins, violations) = super::judge(self.p, d, derived, &outcome);
        // Field by field, from the references: built whole (`finish_evaluation`), the design
        // and the derived quantities went through temporaries, copied in overlapping 32- and
        // 64-byte pieces, whose reloads waited for those stores to complete (measured: 5 % of
        // the kernel's samples on one instruction).
        let e = &mut out[index];
        e.design = *d;
        e.derived = *derived;
        e.outcome = outcome;
        e.margins = margins;
        e.violations = violations;
    }
}

/// A design whose step reached the end of thrust (x1 >= L_a), waiting for the cut of that step
/// to be located together with others, one design per vector lane ([`cut_many`]). Its lane has
/// already been given the next design.
struct Cut {
    slot: Slot,
    /// The step's start (x, v, a) and end (x1, v1, a1, traction), as `Thrust::advance` takes
    /// them.
    start: (f64, f64, f64),
    end: (f64, f64, f64, f64),
}

/// The waiting designs' steps and constants, one design per lane, as [`cut_many`] works on
/// them.
#[derive(Clone, Copy)]
struct CutLanes<V> {
    /// The step's start.
    x: V,
    v: V,
    a: V,
    /// The step's end.
    x1: V,
    v1: V,
    la: V,
    traction: Traction<V>,
    ode: Ode<V>,
}

/// The end of thrust of up to `V::W` designs at once (the kernel passes all its vectors as one
/// [`Multi`]). Locating the cut is a chain of dependent operations (a Newton iteration on RK4
/// sub-steps) that a single design runs at their latency; `V::W` lanes run as many of them in
/// about the same time.
///
/// The cut is [`cut_at`], the very function `Thrust::event`'s first branch runs on one design,
/// here on a vector of them: each lane iterates exactly as often as it would alone (a lane that
/// is done keeps its values through the masks). A design for which the scalar code takes
/// another branch (the train stalls inside the cut step, or the finish line lies before L_a)
/// goes through `Thrust::advance` and the scalar loop instead. Each finished design gets its
/// coast and constraints.
#[inline(always)]
fn cut_many<V: Simd>(tk: V::Token, job: Job<'_>, cuts: &mut [Option<Cut>], out: &mut [Evaluation]) {
    const { assert!(V::W <= LANES, "the gather arrays hold LANES lanes") };
    let n = cuts.len();
    debug_assert!(n <= V::W && cuts.iter().all(Option::is_some));
    if n == 0 {
        return;
    }
    let c = CutLanes::gather(tk, cuts, job.p.wheel_mass_kg);
    let h = V::splat(tk, job.opts.dt_s);
    let cut = cut_at(c.ode, c.traction, (c.x, c.v, c.a), (c.x1, c.v1), h, c.la);
    let mut at_cut = [[0.0f64; LANES]; 4];
    for (col, val) in at_cut.iter_mut().zip([cut.hs, cut.ve, cut.ft, cut.pk]) {
        val.store(col);
    }
    finish_cuts(job, cuts, &at_cut, out);
}

impl<V: Simd> CutLanes<V> {
    /// The waiting designs into lanes; unused lanes repeat the last waiting design (their
    /// results are dropped).
    #[inline(always)]
    fn gather(tk: V::Token, cuts: &[Option<Cut>], wheel_mass_kg: f64) -> Self {
        let n = cuts.len();
        let mut g = [[0.0f64; LANES]; 12];
        for lane in 0..V::W {
            let c = cuts[lane.min(n - 1)].as_ref().expect("a waiting design");
            let tr = &c.slot.train;
            let (x, v, a) = c.start;
            let (x1, v1, _, _) = c.end;
            let vals = [
                x,
                v,
                a,
                x1,
                v1,
                tr.q,
                tr.b,
                tr.s,
                tr.kk,
                tr.la,
                tr.big_m,
                tr.apg_patm,
            ];
            for (col, val) in g.iter_mut().zip(vals) {
                col[lane] = val;
            }
        }
        let [x, v, a, x1, v1, q, b, s, kk, la, big_m, apg_patm] = g.map(|c| V::load(tk, &c));
        CutLanes {
            x,
            v,
            a,
            x1,
            v1,
            la,
            traction: Traction {
                big_m,
                apg_patm,
                mw: V::splat(tk, wheel_mass_kg),
            },
            ode: Ode { q, b, s, kk },
        }
    }
}

/// Each waiting design's end of thrust from its lane of `at_cut` (`[hs, ve, ft, pk]`), then
/// its coast and constraints; a design whose cut step holds something else too goes through
/// `Thrust::advance` and the scalar loop.
#[inline(always)]
fn finish_cuts(
    job: Job<'_>,
    cuts: &mut [Option<Cut>],
    at_cut: &[[f64; LANES]; 4],
    out: &mut [Evaluation],
) {
    let dt = job.opts.dt_s;
    for (lane, cut) in cuts.iter_mut().enumerate() {
        // Read in place and emptied at the end: moved out first, the 336-byte slot was copied
        // to the stack in 64-byte pieces and read back field by field at once, and the reads
        // waited on the copy (measured: a quarter of the kernel's samples on one instruction).
        let Cut { slot, start, end } = cut.as_mut().expect("a waiting design");
        let (start, end) = (*start, *end);
        let r = at_cut;
        let (hs, ve, ft, pk) = (r[0][lane], r[1][lane], r[2][lane], r[3][lane]);
        let tr = &slot.train;
        let th = &mut slot.thrust;
        let done = if ve > 0.0 && !(tr.finish <= tr.la && start.0 < tr.finish) {
            // What `Thrust::advance` and `Thrust::event` do with a step cut at L_a (the step
            // not counted yet: `advance` counts it first).
            th.ended_at_la(tr, th.out.steps + 1, hs, ve, ft, pk)
        } else {
            let (mut x, mut v, mut a) = start;
            let (x1, v1, a1, ft1) = end;
            match th.advance(tr, dt, (&mut x, &mut v, &mut a), x1, v1, a1, ft1, &mut ()) {
                Some(done) => done,
                None => th.run(tr, dt, (x, v, a), &mut ()),
            }
        };
        job.finish(slot.index, tr, &slot.derived, done, out);
        *cut = None;
    }
}

/// Feeds designs to lanes in index order, finishing on the spot those that never start.
struct Feeder<'a> {
    job: Job<'a>,
    next: usize,
}

impl Feeder<'_> {
    fn refill(&mut self, lanes: &mut Lanes, lane: usize, out: &mut [Evaluation]) {
        let Job {
            p,
            designs,
            derived,
            opts,
        } = self.job;
        while self.next < designs.len() {
            let index = self.next;
            self.next += 1;
            let d = &designs[index];
            let derived = derived.map_or_else(|| Derived::new(p, d), |ds| ds[index]);
            let train = Train::new(p, d, &derived);
            match Thrust::start(&train, opts.dt_s, &mut ()) {
                Ok((thrust, a0)) => {
                    let slot = Slot {
                        index,
                        train,
                        derived,
                        thrust,
                    };
                    lanes.load(lane, slot, a0);
                    return;
                }
                Err(done) => self.job.finish(index, &train, &derived, done, out),
            }
        }
        lanes.park(lane);
    }
}

/// Evaluates many designs into `out` (same length) on the widest path this CPU has. The
/// sweep's entry point to the kernel: results are identical to calling
/// [`evaluate`](super::evaluate) on each design.
///
/// ```
/// use trainsweep::{evaluate, evaluate_many, Design, Params, SimOptions};
/// let p = Params::default();
/// let opts = SimOptions::default();
/// let designs = [Design::TABLE4; 3];
/// let mut out = [evaluate(&p, &designs[0], &opts); 3];
/// evaluate_many(&p, &designs, &opts, &mut out);
/// assert_eq!(out[2], evaluate(&p, &Design::TABLE4, &opts));
/// ```
pub fn evaluate_many(p: &Params, designs: &[Design], opts: &SimOptions, out: &mut [Evaluation]) {
    evaluate_many_with(KernelPath::best(), p, designs, opts, out);
}

/// An evaluation to fill an output slice before a batch call writes every slot (the Table 4
/// guess at the defaults, made once per process).
pub fn blank() -> Evaluation {
    static BLANK: std::sync::OnceLock<Evaluation> = std::sync::OnceLock::new();
    *BLANK.get_or_init(|| {
        super::evaluate(&Params::default(), &Design::TABLE4, &SimOptions::default())
    })
}

/// [`evaluate_many`] with each design's derived quantities given (trains built from real
/// parts): the same results as [`evaluate_derived`](super::evaluate_derived) on each.
///
/// ```
/// use trainsweep::sim::evaluate_many_derived;
/// use trainsweep::{evaluate_derived, Derived, Design, Params, SimOptions};
/// let (p, opts) = (Params::default(), SimOptions::default());
/// let mut dv = Derived::new(&p, &Design::TABLE4);
/// dv.mass_kg *= 1.1; // a heavier tube than the model's
/// let alone = evaluate_derived(&p, &Design::TABLE4, dv, &opts);
/// let mut out = [alone; 2];
/// evaluate_many_derived(&p, &[Design::TABLE4; 2], &[dv; 2], &opts, &mut out);
/// assert_eq!(out, [alone; 2]);
/// ```
///
/// # Panics
/// When `derived` or `out` is not as long as `designs`.
pub fn evaluate_many_derived(
    p: &Params,
    designs: &[Design],
    derived: &[Derived],
    opts: &SimOptions,
    out: &mut [Evaluation],
) {
    assert_eq!(designs.len(), derived.len(), "one derived per design");
    dispatch(
        KernelPath::best(),
        Job::new(p, designs, Some(derived), opts),
        out,
    );
}

/// Designs per kernel call in [`evaluate_all_into`]: the same slices whatever the number of
/// threads.
pub const SLICE: usize = 256;

/// Evaluates every design on the current rayon pool and returns them in order:
/// [`evaluate_many`] over [`SLICE`]s of the designs spread over the threads, the same results
/// as [`evaluate`](super::evaluate) on each.
pub fn evaluate_all(p: &Params, designs: &[Design], opts: &SimOptions) -> Vec<Evaluation> {
    let mut out = vec![blank(); designs.len()];
    evaluate_all_into(p, designs, opts, &mut out);
    out
}

/// [`evaluate_all`] into `out` (same length).
pub fn evaluate_all_into(
    p: &Params,
    designs: &[Design],
    opts: &SimOptions,
    out: &mut [Evaluation],
) {
    use rayon::prelude::*;
    designs
        .par_chunks(SLICE)
        .zip(out.par_chunks_mut(SLICE))
        .for_each(|(d, o)| evaluate_many(p, d, opts, o));
}

/// [`evaluate_many`] on a given path (for tests and benchmarks). A single design runs through
/// the scalar kernel whatever the path (the same bits).
///
/// # Panics
/// When `path` is not available on this CPU, or `out` is not as long as `designs`.
pub fn evaluate_many_with(
    path: KernelPath,
    p: &Params,
    designs: &[Design],
    opts: &SimOptions,
    out: &mut [Evaluation],
) {
    dispatch(path, Job::new(p, designs, None, opts), out);
}

/// The lane operations of the batch kernel over a batch, by class: what
/// [`count_lane_ops`] counts. One per lane: an instruction of a path with `W` lanes does `W`.
#[doc(hidden)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LaneOps {
    pub div: u64,
    pub mul: u64,
    /// Adds and subtracts.
    pub add: u64,
    /// Comparisons.
    pub cmp: u64,
    /// Mask logic: and, or, and-not, a mask's bits.
    pub mask: u64,
    /// Blends (a masked store is a load, a blend and a store on SSE2 and AVX2).
    pub select: u64,
    /// Loads from the lanes' arrays.
    pub load: u64,
    pub store: u64,
    /// Constants put in every lane (kept in registers, or memory operands, by the compiler).
    pub splat: u64,
    /// The RK4 steps of the thrust stage, summed over the designs (`Outcome::steps`).
    pub steps: u64,
}

/// Runs the batch kernel over `designs` on a lane type that counts its operations (one lane,
/// so no idle lane steps), and returns the counts: the step, its bookkeeping, the end-of-thrust
/// cut and the rest of the vector code as written, not the scalar code around it (a design's
/// constants, the rare events through `Thrust::advance`, the closed-form coast, the
/// constraints). For the roofline bench (`benches/roofline.rs`), which divides these by each
/// class's measured rate; the results are the kernel's own (the counting lane is `f64`).
///
/// ```
/// use trainsweep::sim::count_lane_ops;
/// use trainsweep::{evaluate, Design, Params, SimOptions};
/// let (p, opts) = (Params::default(), SimOptions::default());
/// let ops = count_lane_ops(&p, &[Design::TABLE4; 2], &opts);
/// assert_eq!(ops.steps, 2 * u64::from(evaluate(&p, &Design::TABLE4, &opts).outcome.steps));
/// assert!(ops.div >= 4 * ops.steps, "four divisions a step, and the cut's"); // q / (b + x)
/// ```
#[doc(hidden)]
pub fn count_lane_ops(p: &Params, designs: &[Design], opts: &SimOptions) -> LaneOps {
    let mut out = vec![blank(); designs.len()];
    Counted::take();
    run::<Counted, 1>((), Job::new(p, designs, None, opts), &mut out);
    let n = Counted::take();
    LaneOps {
        div: n[Op::Div as usize],
        mul: n[Op::Mul as usize],
        add: n[Op::Add as usize],
        cmp: n[Op::Cmp as usize],
        mask: n[Op::Mask as usize],
        select: n[Op::Select as usize],
        load: n[Op::Load as usize],
        store: n[Op::Store as usize],
        splat: n[Op::Splat as usize],
        steps: out.iter().map(|e| u64::from(e.outcome.steps)).sum(),
    }
}

/// Runs `job` into `out` on `path` (see [`evaluate_many_with`]).
fn dispatch(path: KernelPath, job: Job<'_>, out: &mut [Evaluation]) {
    assert_eq!(job.designs.len(), out.len(), "one output slot per design");
    assert!(path.is_available(), "the {path} kernel needs a CPU with it");
    // One design alone leaves the vector loop's lanes idle: the scalar kernel (the same bits)
    // is faster then.
    if job.opts.coast != CoastMethod::ClosedForm || job.designs.len() == 1 {
        for (i, o) in out.iter_mut().enumerate() {
            *o = job.scalar(i);
        }
        return;
    }
    #[cfg(target_arch = "x86_64")]
    const DETECTED: &str = "is_available detected the instruction set";
    match path {
        KernelPath::Portable => run::<Portable<4>, 4>((), job, out),
        #[cfg(target_arch = "x86_64")]
        KernelPath::Sse2 => {
            let tk = Sse2Token::detect().expect(DETECTED);
            // SAFETY: `run_sse2` is compiled for SSE2, and the token proves this CPU has it.
            unsafe { run_sse2(tk, job, out) }
        }
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx2 => {
            let tk = Avx2Token::detect().expect(DETECTED);
            // SAFETY: `run_avx2` is compiled for AVX2, and the token proves this CPU has it.
            unsafe { run_avx2(tk, job, out) }
        }
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx512 => {
            let tk = Avx512Token::detect().expect(DETECTED);
            // SAFETY: `run_avx512` is compiled for AVX-512F, and the token proves this CPU has
            // it.
            unsafe { run_avx512(tk, job, out) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("only the portable path is available here"),
    }
}

/// The SSE2 kernel: [`run`] compiled for SSE2, which the token proves this CPU has (calling it
/// is `unsafe` only because of the `#[target_feature]`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
fn run_sse2(tk: Sse2Token, job: Job<'_>, out: &mut [Evaluation]) {
    run::<Sse2, 8>(tk, job, out)
}

/// The AVX2 kernel: [`run`] compiled for AVX2, which the token proves this CPU has.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2(tk: Avx2Token, job: Job<'_>, out: &mut [Evaluation]) {
    run::<Avx2, 4>(tk, job, out)
}

/// The AVX-512 kernel: [`run`] compiled for AVX-512F, which the token proves this CPU has.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_avx512(tk: Avx512Token, job: Job<'_>, out: &mut [Evaluation]) {
    run::<Avx512, 4>(tk, job, out)
}

/// The constants of a step, splatted once per batch.
struct StepConsts<V: Simd> {
    tk: V::Token,
    dt: f64,
    /// `dt`, `0.5 dt` and `dt / 6`, as [`rk4_many`] takes them.
    h: (V, V, V),
    zero: V,
    /// The wheels' mass, for the traction.
    mw: V,
    max_time: V,
    /// A plain step must leave the count below the kernel's cap (`Thrust::advance` stops
    /// there).
    last_free_step: V,
}

impl<V: Simd> StepConsts<V> {
    #[inline(always)]
    fn new(tk: V::Token, p: &Params, dt: f64) -> Self {
        let k = |c: f64| V::splat(tk, c);
        StepConsts {
            tk,
            dt,
            h: (k(dt), k(0.5 * dt), k(dt / 6.0)),
            zero: k(0.0),
            mw: k(p.wheel_mass_kg),
            max_time: k(p.max_time_s),
            last_free_step: k(f64::from(super::MAX_STEPS - 1)),
        }
    }
}

/// The kernel over `U` vectors of `V::W` lanes (inlined into each path's function, so it is
/// compiled for that path's instruction set).
#[inline(always)]
fn run<V: Simd, const U: usize>(tk: V::Token, job: Job<'_>, out: &mut [Evaluation]) {
    let n = V::W * U;
    debug_assert!(n <= LANES);
    let mut lanes = Lanes::idle();
    let mut feeder = Feeder { job, next: 0 };
    for lane in 0..n {
        feeder.refill(&mut lanes, lane, out);
    }
    let (mut cuts, mut ends) = (Default::default(), [Col([0.0; LANES]); 4]);
    let mut batch = Batch {
        job,
        lanes: &mut lanes,
        feeder: &mut feeder,
        cuts: &mut cuts,
        waiting: 0,
        ends: &mut ends,
        out,
    };
    let c = StepConsts::new(tk, job.p, job.opts.dt_s);
    while batch.lanes.active != 0 {
        batch.step::<V, U>(&c);
    }
    batch.cut_waiting::<V, U>(tk);
}

/// The kernel's state: the lanes, the designs still to come, the designs at the end of thrust
/// waiting for their cut ([`cut_many`]), and the results. Borrowed, each from its own local in
/// [`run`]: the lanes and the feeder are handed to [`Feeder::refill`], which is not inlined,
/// and a struct holding them whole would keep everything else in it (the count of waiting
/// designs, the results' slice) in memory too, reloaded after every call (measured: 0.5 % more
/// instructions on the AVX2 path).
struct Batch<'a, 'b> {
    job: Job<'a>,
    lanes: &'b mut Lanes,
    feeder: &'b mut Feeder<'a>,
    /// `cuts[..waiting]` wait for their cut.
    cuts: &'b mut [Option<Cut>; LANES],
    waiting: usize,
    /// A step's end (x1, v1, a1, traction), kept only for the lanes that leave the vector path.
    ends: &'b mut [Col; 4],
    out: &'b mut [Evaluation],
}

impl Batch<'_, '_> {
    /// One step of every busy lane. Every vector's step first (idle lanes step harmless
    /// numbers), then each vector's bookkeeping: the steps only read the lanes, and a vector's
    /// bookkeeping only changes its own lanes.
    #[inline(always)]
    fn step<V: Simd, const U: usize>(&mut self, c: &StepConsts<V>) {
        let lane_bits = (1u64 << V::W) - 1;
        // Interleaved only while every vector holds a design: at a batch's tail (or in a
        // batch smaller than the lanes) the vectors without one are skipped instead.
        let interleave =
            V::INTERLEAVE && (0..U).all(|k| (self.lanes.active >> (k * V::W)) & lane_bits != 0);
        let ends = if interleave {
            self.lanes.rk4_all::<V, U>(c)
        } else {
            [(c.zero, c.zero, c.zero); U]
        };
        // By index, not by iterator: `k < U` then bounds the lanes' offsets at compile time (no
        // bounds checks in the loop; measured: fewer instructions than `enumerate`).
        #[allow(clippy::needless_range_loop)]
        for k in 0..U {
            let o = k * V::W;
            let busy = (self.lanes.active >> o) & lane_bits;
            if busy == 0 {
                continue;
            }
            let (end, plain) = self.lanes.commit_plain(c, k, interleave, ends[k]);
            let events = busy & !u64::from(V::bits(plain));
            if events != 0 {
                self.take_events::<V, U>(c, o, events, end);
            }
        }
    }

    /// The lanes of `events` (bits from lane `o`), whose step holds something: each leaves the
    /// vector path with its step's end `end` (x1, v1, a1, traction).
    #[inline(always)]
    fn take_events<V: Simd, const U: usize>(
        &mut self,
        c: &StepConsts<V>,
        o: usize,
        mut events: u64,
        end: [V; 4],
    ) {
        for (col, val) in self.ends.iter_mut().zip(end) {
            val.store(&mut col.0[o..]);
        }
        while events != 0 {
            let i = o + events.trailing_zeros() as usize;
            events &= events - 1;
            self.take_event::<V, U>(c.tk, c.dt, i);
        }
    }

    /// Lane `i`'s step with something in it: its running results back into its thrust state,
    /// then the end of thrust waits for its cut, and anything else goes through the scalar
    /// kernel.
    #[inline(always)]
    fn take_event<V: Simd, const U: usize>(&mut self, tk: V::Token, dt: f64, i: usize) {
        let l = &mut self.lanes;
        let slot = l.slots[i].as_mut().expect("a busy lane holds a design");
        let th = &mut slot.thrust;
        th.t = l.t.0[i];
        th.out.steps = l.steps.0[i] as u32;
        th.out.max_traction_n = l.max_traction.0[i];
        th.out.v_max_m_s = l.v_max.0[i];
        let e = &self.ends;
        let (x1, v1, a1, ft1) = (e[0].0[i], e[1].0[i], e[2].0[i], e[3].0[i]);
        if x1 >= slot.train.la && x1.is_finite() {
            self.wait_for_cut::<V, U>(tk, i, (x1, v1, a1, ft1));
        } else {
            self.advance_lane(dt, i, (x1, v1, a1, ft1));
        }
    }

    /// Lane `i`'s design reached the end of thrust: it waits for the cut with other designs
    /// (located once as many wait as the kernel has lanes, `V::W * U`), and the lane takes the
    /// next design now.
    #[inline(always)]
    fn wait_for_cut<V: Simd, const U: usize>(
        &mut self,
        tk: V::Token,
        i: usize,
        end: (f64, f64, f64, f64),
    ) {
        let l = &mut self.lanes;
        let slot = l.slots[i].take().expect("a busy lane holds a design");
        self.cuts[self.waiting] = Some(Cut {
            slot,
            start: (l.x.0[i], l.v.0[i], l.a.0[i]),
            end,
        });
        self.waiting += 1;
        self.feeder.refill(self.lanes, i, self.out);
        if self.waiting == V::W * U {
            self.cut_waiting::<V, U>(tk);
        }
    }

    /// The cuts of the designs waiting for one, and their results.
    #[inline(always)]
    fn cut_waiting<V: Simd, const U: usize>(&mut self, tk: V::Token) {
        let job = self.job;
        cut_many::<Multi<V, U>>(tk, job, &mut self.cuts[..self.waiting], self.out);
        self.waiting = 0;
    }

    /// Lane `i`'s step, ending at `(x1, v1, a1, ft1)`, through the scalar kernel's
    /// `Thrust::advance`; when the design's thrust stage is over, its results, and the lane
    /// takes the next design.
    #[inline(always)]
    fn advance_lane(&mut self, dt: f64, i: usize, (x1, v1, a1, ft1): (f64, f64, f64, f64)) {
        let l = &mut self.lanes;
        let slot = l.slots[i].as_mut().expect("a busy lane holds a design");
        let th = &mut slot.thrust;
        let state = (&mut l.x.0[i], &mut l.v.0[i], &mut l.a.0[i]);
        match th.advance(&slot.train, dt, state, x1, v1, a1, ft1, &mut ()) {
            None => {
                let th = &slot.thrust;
                (l.t.0[i], l.steps.0[i]) = (th.t, f64::from(th.out.steps));
                l.max_traction.0[i] = th.out.max_traction_n;
                l.v_max.0[i] = th.out.v_max_m_s;
            }
            Some(done) => {
                let job = self.job;
                job.finish(slot.index, &slot.train, &slot.derived, done, self.out);
                self.feeder.refill(self.lanes, i, self.out);
            }
        }
    }
}

impl Lanes {
    /// Vector `k`'s equation of motion and state (the vector type `V` may be several vectors
    /// side by side, a [`Multi`], loaded from `k = 0`).
    #[inline(always)]
    fn vectors<V: Simd>(&self, tk: V::Token, k: usize) -> (Ode<V>, V, V, V) {
        let o = k * V::W;
        let ode = Ode {
            q: V::load(tk, &self.q.0[o..]),
            b: V::load(tk, &self.b.0[o..]),
            s: V::load(tk, &self.s.0[o..]),
            kk: V::load(tk, &self.kk.0[o..]),
        };
        let (x, v, a) = (
            V::load(tk, &self.x.0[o..]),
            V::load(tk, &self.v.0[o..]),
            V::load(tk, &self.a.0[o..]),
        );
        (ode, x, v, a)
    }

    /// The step of the first `U` vectors, as one [`Multi`]: each operation of the step on all
    /// of them before the next, so that their independent dependency chains lie side by side in
    /// the instruction stream (one vector's step is one long chain; written one vector after
    /// another, the out-of-order window does not reach far enough to overlap them).
    /// `(x1, v1, p1)` each.
    #[inline(always)]
    fn rk4_all<V: Simd, const U: usize>(&self, c: &StepConsts<V>) -> [(V, V, V); U] {
        let (ode, x, v, a) = self.vectors::<Multi<V, U>>(c.tk, 0);
        let (h, h2, h6) = c.h;
        let h = (Multi([h; U]), Multi([h2; U]), Multi([h6; U]));
        let (xe, ve, pe) = ode.rk4_with(x, v, a, h);
        std::array::from_fn(|k| (xe.0[k], ve.0[k], pe.0[k]))
    }

    /// Vector `k`'s step (`stepped` when it was `interleaved`, else taken here), and the commit
    /// of its plain lanes: the step's end (x1, v1, a1, traction) and the plain lanes' mask. The
    /// other lanes keep the step's start for the scalar path.
    #[inline(always)]
    fn commit_plain<V: Simd>(
        &mut self,
        c: &StepConsts<V>,
        k: usize,
        interleaved: bool,
        stepped: (V, V, V),
    ) -> ([V; 4], V::M) {
        let (tk, o) = (c.tk, k * V::W);
        let vdt = c.h.0;
        // Loaded again rather than kept from the interleaved step: keeping all `U` vectors'
        // inputs live across the step measured slower (they spill).
        let (ode, x, v, a) = self.vectors(tk, k);
        // The scalar loop's step (`Thrust::run`), on vectors.
        let (x1, v1, p1) = if interleaved {
            stepped
        } else {
            ode.rk4_with(x, v, a, c.h)
        };
        let a1 = ode.accel_from(p1, v1);
        let traction = Traction {
            big_m: V::load(tk, &self.big_m.0[o..]),
            apg_patm: V::load(tk, &self.apg_patm.0[o..]),
            mw: c.mw,
        };
        let ft1 = traction.at(p1, a1);
        let t = V::load(tk, &self.t.0[o..]);
        let t1 = t.add(vdt);

        // A plain step: still moving forward, inside the thrust stage (and before the
        // finish line) and the time limit, and every number finite (their sum is finite
        // only if each one is).
        let x_end = V::load(tk, &self.x_end.0[o..]);
        let mut plain = V::and(v1.gt(c.zero), x1.lt(x_end));
        plain = V::and(
            plain,
            V::and(c.max_time.ge(t1), x1.add(a1).add(ft1).finite()),
        );
        // The step that reaches the kernel's step cap goes through the scalar path too.
        let steps = V::load(tk, &self.steps.0[o..]);
        plain = V::and(plain, c.last_free_step.gt(steps));

        // Commit the plain lanes; the others keep the step's start for the scalar path.
        x1.store_masked(plain, &mut self.x.0[o..]);
        v1.store_masked(plain, &mut self.v.0[o..]);
        a1.store_masked(plain, &mut self.a.0[o..]);
        t1.store_masked(plain, &mut self.t.0[o..]);
        steps
            .add(V::splat(tk, 1.0))
            .store_masked(plain, &mut self.steps.0[o..]);
        let mt = V::load(tk, &self.max_traction.0[o..]);
        ft1.store_masked(V::and(plain, ft1.gt(mt)), &mut self.max_traction.0[o..]);
        // The speed maximum: `max(v_max, v1, peak(v, a, a1, dt))` (the peak is 0 where the
        // acceleration does not turn from + to -, and v1 > 0 in a plain step).
        let pk = peak(v, a, a1, vdt);
        let v_top = V::select(pk.gt(v1), pk, v1);
        let vm = V::load(tk, &self.v_max.0[o..]);
        v_top.store_masked(V::and(plain, v_top.gt(vm)), &mut self.v_max.0[o..]);
        ([x1, v1, a1, ft1], plain)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `evaluate_all` by example: more designs than one slice, in order.
    #[test]
    fn example_evaluate_all() {
        let (p, opts) = (Params::default(), SimOptions::default());
        let all = evaluate_all(&p, &[Design::TABLE4; 600], &opts);
        assert_eq!(all[599], crate::evaluate(&p, &Design::TABLE4, &opts));
    }
}
