//! The CPU's own limits for the kernel's operations: f64 division, and multiply + add (separate
//! instructions, as the kernel uses them; fused multiply-add for reference), at every vector
//! width this CPU has (scalar, SSE2, AVX2, AVX-512). `cargo bench --bench roofline`; criterion
//! reports elements/s = f64 operations per second on one thread (a multiply-add pair counts as
//! two).
//!
//! Each measurement runs 16 independent dependency chains, enough to cover the latency of every
//! operation, so what is measured is throughput. The README's roofline table turns these into
//! the kernel's limit in evaluations per second.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;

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
}

#[cfg(target_arch = "x86_64")]
fn roofline(c: &mut Criterion) {
    type K = unsafe fn(f64) -> f64;
    let has = |f: &str| match f {
        "sse2" => true,
        "avx2" => std::arch::is_x86_feature_detected!("avx2"),
        "avx512f" => std::arch::is_x86_feature_detected!("avx512f"),
        _ => false,
    };
    let fma = std::arch::is_x86_feature_detected!("fma");
    // (width name, lanes, feature, div, mul+add, fma)
    let widths: [(&str, u64, &str, K, K, K); 4] = [
        (
            "scalar",
            1,
            "sse2",
            x86::div_sd,
            x86::muladd_sd,
            x86::fma_sd,
        ),
        (
            "sse2",
            2,
            "sse2",
            x86::div_pd128,
            x86::muladd_pd128,
            x86::fma_pd128,
        ),
        (
            "avx2",
            4,
            "avx2",
            x86::div_pd256,
            x86::muladd_pd256,
            x86::fma_pd256,
        ),
        (
            "avx512",
            8,
            "avx512f",
            x86::div_pd512,
            x86::muladd_pd512,
            x86::fma_pd512,
        ),
    ];
    let mut g = c.benchmark_group("roofline");
    g.sample_size(20);
    for (name, lanes, feat, div, muladd, fmadd) in widths {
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
    }
    g.finish();
}

#[cfg(not(target_arch = "x86_64"))]
fn roofline(_: &mut Criterion) {}

criterion_group!(benches, roofline);
criterion_main!(benches);
