//! The CPU's own limits for the kernel's operations, and the kernel against them.
//!
//! First, criterion benches of each class of lane operation at every vector width this CPU has
//! (scalar, SSE2, AVX2, AVX-512): f64 division; multiply + add (separate instructions, as the
//! kernel uses them; fused multiply-add for reference); a comparison and a blend (in each
//! path's own form: SSE2 blends with and/and-not/or, AVX2 with `vblendvpd`, AVX-512 through a
//! `k` mask); a load and a store (L1-resident, as the lanes' arrays are). Criterion reports
//! elements/s = lane operations per second on one thread (a pair counts as two). Each
//! measurement runs 16 independent dependency chains, enough to cover the latency of every
//! operation, so what is measured is throughput.
//!
//! Then the roofline table, one row per kernel path this CPU has: the kernel's evaluations/s
//! on the kernel bench's mix (`sim::study::box_designs(p, 1000)`: 7,448 designs); the bound,
//! the time the kernel's own lane operations would take at these rates (the operations counted
//! by running the kernel on a lane type that counts them, `sim::batch::count_lane_ops`: the
//! step, its bookkeeping, the end-of-thrust cuts, so the per-design work of the cut is in it;
//! for the floating-point classes, the sum over them of operations over the class's rate at the
//! path's width, and the loads' and stores' time beside it, the larger of the two setting the
//! bound); and the fraction of the bound reached. The scalar code around the vectors (a design's constants,
//! the rare events, the closed-form coast, the constraints) is not counted, which makes the
//! bound too high; adding the classes' times makes it too low where they run on different
//! pipes at once. It is an estimate, not a ceiling: a quiet run may pass 100 %.
//! `cargo bench --bench roofline`; the table alone: `cargo bench --bench roofline -- table`.

use criterion::{criterion_group, Criterion, Throughput};
use std::hint::black_box;
use std::time::Instant;
use trainsweep::sim::count_lane_ops;
use trainsweep::sim::study::box_designs;
use trainsweep::{evaluate, evaluate_many_with, KernelPath, Params, SimOptions};

/// Iterations of each chain per measured call.
const ITERS: usize = 4096;
/// Independent chains.
const CHAINS: usize = 16;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{CHAINS, ITERS};
    use std::arch::x86_64::*;

    macro_rules! kernels {
        ($feat:literal, $div:ident, $muladd:ident, $fma:ident, $t:ty, $set1:ident, $divop:ident,
         $mulop:ident, $addop:ident, $fmaop:ident, $sum:expr) => {
            #[target_feature(enable = $feat)]
            pub unsafe fn $div(seed: f64) -> f64 {
                let d = $set1(1.000_000_1);
                let mut x: [$t; CHAINS] = [$set1(seed); CHAINS];
                for _ in 0..ITERS {
                    for c in x.iter_mut() {
                        *c = $divop(*c, d);
                    }
                }
                x.iter().map(|&v| $sum(v)).sum()
            }

            #[target_feature(enable = $feat)]
            pub unsafe fn $muladd(seed: f64) -> f64 {
                let (m, a) = ($set1(0.999_999_9), $set1(1e-7));
                let mut x: [$t; CHAINS] = [$set1(seed); CHAINS];
                for _ in 0..ITERS {
                    for c in x.iter_mut() {
                        *c = $addop($mulop(*c, m), a);
                    }
                }
                x.iter().map(|&v| $sum(v)).sum()
            }

            #[target_feature(enable = $feat, enable = "fma")]
            pub unsafe fn $fma(seed: f64) -> f64 {
                let (m, a) = ($set1(0.999_999_9), $set1(1e-7));
                let mut x: [$t; CHAINS] = [$set1(seed); CHAINS];
                for _ in 0..ITERS {
                    for c in x.iter_mut() {
                        *c = $fmaop(*c, m, a);
                    }
                }
                x.iter().map(|&v| $sum(v)).sum()
            }
        };
    }

    kernels!(
        "sse2",
        div_sd,
        muladd_sd,
        fma_sd,
        __m128d,
        _mm_set_sd,
        _mm_div_sd,
        _mm_mul_sd,
        _mm_add_sd,
        _mm_fmadd_sd,
        |v| _mm_cvtsd_f64(v)
    );
    kernels!(
        "sse2",
        div_pd128,
        muladd_pd128,
        fma_pd128,
        __m128d,
        _mm_set1_pd,
        _mm_div_pd,
        _mm_mul_pd,
        _mm_add_pd,
        _mm_fmadd_pd,
        |v| _mm_cvtsd_f64(v)
    );
    kernels!(
        "avx2",
        div_pd256,
        muladd_pd256,
        fma_pd256,
        __m256d,
        _mm256_set1_pd,
        _mm256_div_pd,
        _mm256_mul_pd,
        _mm256_add_pd,
        _mm256_fmadd_pd,
        |v| _mm256_cvtsd_f64(v)
    );
    kernels!(
        "avx512f",
        div_pd512,
        muladd_pd512,
        fma_pd512,
        __m512d,
        _mm512_set1_pd,
        _mm512_div_pd,
        _mm512_mul_pd,
        _mm512_add_pd,
        _mm512_fmadd_pd,
        |v| _mm512_cvtsd_f64(v)
    );

    /// `x` (the scalar lane's `set1`).
    #[inline(always)]
    fn plain_f64(x: f64) -> f64 {
        x
    }

    /// A comparison and a blend per chain link, in a path's own form (`$cmpsel(x, a, b)` is
    /// `if x < a { b } else { x }`), and a load and a store.
    macro_rules! bookkeeping {
        ($feat:literal, $cmpsel:ident, $ldst:ident, $t:ty, $set1:ident, $sel:expr, $sum:expr) => {
            #[target_feature(enable = $feat)]
            pub unsafe fn $cmpsel(seed: f64) -> f64 {
                let (a, b) = ($set1(1.0), $set1(0.5));
                let mut x: [$t; CHAINS] = [$set1(seed); CHAINS];
                for _ in 0..ITERS {
                    for c in x.iter_mut() {
                        *c = $sel(*c, a, b);
                    }
                }
                x.iter().map(|&v| $sum(v)).sum()
            }

            #[target_feature(enable = $feat)]
            pub unsafe fn $ldst(seed: f64) -> f64 {
                let mut buf: [$t; CHAINS] = [$set1(seed); CHAINS];
                for _ in 0..ITERS {
                    for c in 0..CHAINS {
                        // Volatile, so that each copy stays one load and one store.
                        let v = std::ptr::read_volatile(&buf[c]);
                        std::ptr::write_volatile(&mut buf[c ^ 1], v);
                    }
                }
                buf.iter().map(|&v| $sum(v)).sum()
            }
        };
    }

    bookkeeping!(
        "sse2",
        cmpsel_sd,
        ldst_sd,
        f64,
        plain_f64,
        |x: f64, a: f64, b: f64| {
            // The scalar kernel's `f64` select, in SSE2's form on one lane.
            let (x, a, b) = (_mm_set_sd(x), _mm_set_sd(a), _mm_set_sd(b));
            let m = _mm_cmplt_sd(x, a);
            _mm_cvtsd_f64(_mm_or_pd(_mm_and_pd(m, b), _mm_andnot_pd(m, x)))
        },
        |v: f64| v
    );
    bookkeeping!(
        "sse2",
        cmpsel_pd128,
        ldst_pd128,
        __m128d,
        _mm_set1_pd,
        |x, a, b| {
            let m = _mm_cmplt_pd(x, a);
            _mm_or_pd(_mm_and_pd(m, b), _mm_andnot_pd(m, x))
        },
        |v| _mm_cvtsd_f64(v)
    );
    bookkeeping!(
        "avx2",
        cmpsel_pd256,
        ldst_pd256,
        __m256d,
        _mm256_set1_pd,
        |x, a, b| _mm256_blendv_pd(x, b, _mm256_cmp_pd::<_CMP_LT_OQ>(x, a)),
        |v| _mm256_cvtsd_f64(v)
    );
    bookkeeping!(
        "avx512f",
        cmpsel_pd512,
        ldst_pd512,
        __m512d,
        _mm512_set1_pd,
        |x, a, b| _mm512_mask_blend_pd(_mm512_cmp_pd_mask::<_CMP_LT_OQ>(x, a), x, b),
        |v| _mm512_cvtsd_f64(v)
    );
}

/// One vector width's kernels: name, lanes, feature, and div, mul + add, fma, compare + blend,
/// load + store.
#[cfg(target_arch = "x86_64")]
type Width = (&'static str, u64, &'static str, K, K, K, K, K);

/// A measured kernel: runs its chains once from a seed.
type K = unsafe fn(f64) -> f64;

#[cfg(target_arch = "x86_64")]
fn has(feature: &str) -> bool {
    match feature {
        "sse2" => true,
        "avx2" => std::arch::is_x86_feature_detected!("avx2"),
        "avx512f" => std::arch::is_x86_feature_detected!("avx512f"),
        _ => false,
    }
}

#[cfg(target_arch = "x86_64")]
fn widths() -> [Width; 4] {
    [
        (
            "scalar",
            1,
            "sse2",
            x86::div_sd,
            x86::muladd_sd,
            x86::fma_sd,
            x86::cmpsel_sd,
            x86::ldst_sd,
        ),
        (
            "sse2",
            2,
            "sse2",
            x86::div_pd128,
            x86::muladd_pd128,
            x86::fma_pd128,
            x86::cmpsel_pd128,
            x86::ldst_pd128,
        ),
        (
            "avx2",
            4,
            "avx2",
            x86::div_pd256,
            x86::muladd_pd256,
            x86::fma_pd256,
            x86::cmpsel_pd256,
            x86::ldst_pd256,
        ),
        (
            "avx512",
            8,
            "avx512f",
            x86::div_pd512,
            x86::muladd_pd512,
            x86::fma_pd512,
            x86::cmpsel_pd512,
            x86::ldst_pd512,
        ),
    ]
}

#[cfg(target_arch = "x86_64")]
fn roofline(c: &mut Criterion) {
    let fma = std::arch::is_x86_feature_detected!("fma");
    let mut g = c.benchmark_group("roofline");
    g.sample_size(20);
    for (name, lanes, feat, div, muladd, fmadd, cmpsel, ldst) in widths() {
        if !has(feat) {
            continue;
        }
        let ops = (ITERS * CHAINS) as u64 * lanes;
        g.throughput(Throughput::Elements(ops));
        // SAFETY: the CPU has the feature (checked above).
        g.bench_function(format!("div_{name}"), |b| {
            b.iter(|| unsafe { div(black_box(1.5)) })
        });
        g.throughput(Throughput::Elements(2 * ops));
        g.bench_function(format!("mul_add_{name}"), |b| {
            b.iter(|| unsafe { muladd(black_box(1.5)) })
        });
        if fma {
            g.bench_function(format!("fma_{name}"), |b| {
                b.iter(|| unsafe { fmadd(black_box(1.5)) })
            });
        }
        g.bench_function(format!("cmp_select_{name}"), |b| {
            b.iter(|| unsafe { cmpsel(black_box(1.5)) })
        });
        g.bench_function(format!("load_store_{name}"), |b| {
            b.iter(|| unsafe { ldst(black_box(1.5)) })
        });
    }
    g.finish();
}

/// The median of `runs` timings of `f`, in seconds.
fn median_s(runs: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[runs / 2]
}

/// A width's measured rates, lane operations per second.
#[derive(Clone, Copy)]
struct Rates {
    div: f64,
    mul_add: f64,
    cmp_select: f64,
    load_store: f64,
}

#[cfg(target_arch = "x86_64")]
fn rates(w: &Width) -> Rates {
    let (_, lanes, _, div, muladd, _, cmpsel, ldst) = *w;
    let ops = (ITERS * CHAINS) as f64 * lanes as f64;
    // SAFETY: the caller checked the feature.
    let rate = |k: K, per: f64| {
        per * ops
            / median_s(101, || unsafe {
                black_box(k(black_box(1.5)));
            })
    };
    Rates {
        div: rate(div, 1.0),
        mul_add: rate(muladd, 2.0),
        cmp_select: rate(cmpsel, 2.0),
        load_store: rate(ldst, 2.0),
    }
}

/// The roofline table: each kernel path this CPU has, its evaluations/s on the kernel bench's
/// mix, the bound from its counted operations and the measured rates, and the fraction.
///
/// The bound: the floating-point classes (division, multiply and add, compare, mask logic and
/// blend) share the core's floating-point pipes, so their times add up (each class's count over
/// its measured rate at the path's width); loads and stores go through the load/store unit,
/// which works beside them, so the bound is set by the larger of the two times. Constants put
/// in every lane (`splat`) are left out: compiled, they are registers or memory operands.
#[cfg(target_arch = "x86_64")]
fn table() {
    let p = Params::default();
    let designs = box_designs(&p, 1000);
    let opts = SimOptions::default();
    let n = designs.len() as f64;
    let ops = count_lane_ops(&p, &designs, &opts);
    let per = |x: u64| x as f64 / n;
    let per_step = |x: u64| x as f64 / ops.steps as f64;
    println!();
    println!(
        "Lane operations per design on the kernel bench's mix ({} designs, {:.1} RK4 steps \
         each), counted by sim::batch::count_lane_ops:",
        designs.len(),
        per(ops.steps)
    );
    println!(
        "  div {:.1}, mul {:.1}, add/sub {:.1}, compare {:.1}, mask logic {:.1}, blend {:.1}, \
         load {:.1}, store {:.1} (constants splatted: {:.1})",
        per(ops.div),
        per(ops.mul),
        per(ops.add),
        per(ops.cmp),
        per(ops.mask),
        per(ops.select),
        per(ops.load),
        per(ops.store),
        per(ops.splat),
    );
    println!(
        "  per RK4 step: div {:.2}, mul + add {:.2}, compare + mask + blend {:.2}, \
         load + store {:.2}",
        per_step(ops.div),
        per_step(ops.mul + ops.add),
        per_step(ops.cmp + ops.mask + ops.select),
        per_step(ops.load + ops.store),
    );
    let widths = widths();
    println!();
    println!(
        "| path | lanes | measured G lane ops/s: div; mul + add; compare + blend; \
         load + store | kernel evaluations/s | bound: floating point (div + mul/add + \
         compare/mask/blend shares) | bound: loads + stores | fraction of the bound |"
    );
    println!("|---|---|---|---|---|---|---|");
    for path in KernelPath::available() {
        // The portable path is compiled for the baseline x86-64: SSE2 at most.
        let width = match path {
            KernelPath::Portable | KernelPath::Sse2 => "sse2",
            KernelPath::Avx2 => "avx2",
            KernelPath::Avx512 => "avx512",
        };
        let r = rates(widths.iter().find(|w| w.0 == width).expect("a width"));
        let mut out = vec![evaluate(&p, &designs[0], &opts); designs.len()];
        let s = median_s(15, || {
            evaluate_many_with(path, &p, black_box(&designs), &opts, &mut out)
        });
        let evals = n / s;
        let fp = [
            ops.div as f64 / r.div,
            (ops.mul + ops.add) as f64 / r.mul_add,
            (ops.cmp + ops.mask + ops.select) as f64 / r.cmp_select,
        ];
        let fp_s: f64 = fp.iter().sum();
        let mem_s = (ops.load + ops.store) as f64 / r.load_store;
        let bound = n / fp_s.max(mem_s);
        let shares: Vec<String> = fp
            .iter()
            .map(|x| format!("{:.0} %", 100.0 * x / fp_s))
            .collect();
        println!(
            "| {path} | {} | {:.2}; {:.1}; {:.1}; {:.1} | {:.3} M | {:.3} M ({}) | {:.3} M | \
             **{:.0} %** |",
            path.lanes(),
            r.div / 1e9,
            r.mul_add / 1e9,
            r.cmp_select / 1e9,
            r.load_store / 1e9,
            evals / 1e6,
            n / fp_s / 1e6,
            shares.join(" + "),
            n / mem_s / 1e6,
            100.0 * evals / bound,
        );
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn roofline(_: &mut Criterion) {}

#[cfg(not(target_arch = "x86_64"))]
fn table() {}

criterion_group!(benches, roofline);

/// The benchmark filters among criterion's arguments: the words that are neither options nor
/// an option's value.
fn filters(args: &[String]) -> Vec<&str> {
    const WITH_VALUE: [&str; 15] = [
        "--warm-up-time",
        "--measurement-time",
        "--sample-size",
        "--save-baseline",
        "--baseline",
        "--baseline-lenient",
        "--load-baseline",
        "--profile-time",
        "--noise-threshold",
        "--confidence-level",
        "--significance-level",
        "--nresamples",
        "--plotting-backend",
        "--output-format",
        "--color",
    ];
    let mut out = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if WITH_VALUE.contains(&a.as_str()) || a == "-c" {
            it.next();
        } else if !a.starts_with('-') {
            out.push(a.as_str());
        }
    }
    out
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    // Under `cargo bench` (not `cargo test --benches`), unless a filter leaves the table out.
    let args: Vec<String> = std::env::args().skip(1).collect();
    let filters = filters(&args);
    let wanted = filters.is_empty()
        || filters
            .iter()
            .any(|f| "table".contains(f) || f.contains("table"));
    if args.iter().any(|a| a == "--bench") && wanted {
        table();
    }
}
