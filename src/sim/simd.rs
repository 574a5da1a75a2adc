//! The vector types the batch kernel is written over: one small trait, [`Simd`], with an
//! implementation per instruction set (AVX-512, AVX2, SSE2 on x86-64; plain arrays elsewhere).
//!
//! Every arithmetic method is one IEEE-754 operation, correctly rounded, on every lane: `add`,
//! `sub`, `mul`, `div`. No fused multiply-add and no approximate reciprocal, so a kernel written
//! over this trait computes, lane for lane, exactly what the scalar code computes with the same
//! operations in the same order, whichever implementation runs.
//!
//! The methods are `#[inline(always)]` and call `std::arch` intrinsics. They are only ever
//! called from inside a function compiled with the matching `#[target_feature]` (see
//! [`super::batch`]), which is where they are inlined; the dispatcher checks the CPU first.

/// A vector of `W` f64 lanes with comparison masks.
pub(crate) trait Simd: Copy {
    /// Lanes.
    const W: usize;
    /// Whether the kernel should interleave its vectors' steps stage by stage (explicit
    /// registers), or step one vector after another (plain arrays, which the compiler
    /// vectorises better that way). Either order computes the same numbers.
    const INTERLEAVE: bool = true;
    /// A comparison result, one bit per lane.
    type M: Copy;
    /// Loads `W` values from `p[..W]`.
    fn load(p: &[f64]) -> Self;
    /// Stores the lanes into `p[..W]`.
    fn store(self, p: &mut [f64]);
    fn splat(x: f64) -> Self;
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn div(self, o: Self) -> Self;
    /// `self >= o` (false where either is NaN, as Rust's `>=`).
    fn ge(self, o: Self) -> Self::M;
    /// `self > o` (false where either is NaN).
    fn gt(self, o: Self) -> Self::M;
    /// `self < o` (false where either is NaN).
    fn lt(self, o: Self) -> Self::M;
    /// Lanes that are neither infinite nor NaN (`x - x == 0`).
    fn finite(self) -> Self::M;
    fn and(a: Self::M, b: Self::M) -> Self::M;
    fn or(a: Self::M, b: Self::M) -> Self::M;
    /// `a & !b`.
    fn and_not(a: Self::M, b: Self::M) -> Self::M;
    /// The mask as bits, lane 0 in bit 0.
    fn bits(m: Self::M) -> u32;
    /// `a` where `m` is set, else `b`.
    fn select(m: Self::M, a: Self, b: Self) -> Self;
    /// Stores the lanes where `m` is set into `p[..W]`, leaving the others.
    #[inline(always)]
    fn store_masked(self, m: Self::M, p: &mut [f64]) {
        Self::select(m, self, Self::load(p)).store(p)
    }
    /// `self <= o` (false where either is NaN).
    #[inline(always)]
    fn le(self, o: Self) -> Self::M {
        o.ge(self)
    }
    /// `self == o` (false where either is NaN; -0 equals +0).
    #[inline(always)]
    fn eq(self, o: Self) -> Self::M {
        Self::and(self.ge(o), o.ge(self))
    }
    /// Every lane set.
    #[inline(always)]
    fn all() -> Self::M {
        let z = Self::splat(0.0);
        z.ge(z)
    }
    /// `!m`.
    #[inline(always)]
    fn not(m: Self::M) -> Self::M {
        Self::and_not(Self::all(), m)
    }
    /// `|self|` for comparisons: `-0` stays `-0` (it compares as `+0`), NaN stays NaN.
    #[inline(always)]
    fn abs_cmp(self) -> Self {
        let z = Self::splat(0.0);
        Self::select(self.lt(z), z.sub(self), self)
    }
    /// `self.clamp(lo, hi)` as [`f64::clamp`]: NaN stays NaN.
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        let x = Self::select(self.lt(lo), lo, self);
        Self::select(x.gt(hi), hi, x)
    }
}

/// Plain arrays: the portable implementation (any CPU; the compiler may still vectorise it).
#[derive(Clone, Copy)]
pub(crate) struct Portable<const N: usize>([f64; N]);

impl<const N: usize> Portable<N> {
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut r = self.0;
        for (r, o) in r.iter_mut().zip(o.0) {
            *r = f(*r, o);
        }
        Portable(r)
    }

    #[inline(always)]
    fn cmp(self, o: Self, f: impl Fn(f64, f64) -> bool) -> u32 {
        let mut m = 0;
        for i in 0..N {
            m |= (f(self.0[i], o.0[i]) as u32) << i;
        }
        m
    }
}

impl<const N: usize> Simd for Portable<N> {
    const INTERLEAVE: bool = false;
    const W: usize = N;
    type M = u32;
    #[inline(always)]
    fn load(p: &[f64]) -> Self {
        Portable(p[..N].try_into().expect("N values"))
    }
    #[inline(always)]
    fn store(self, p: &mut [f64]) {
        p[..N].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Portable([x; N])
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self.zip(o, |a, b| a / b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> u32 {
        self.cmp(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> u32 {
        self.cmp(o, |a, b| a > b)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> u32 {
        self.cmp(o, |a, b| a < b)
    }
    #[inline(always)]
    fn finite(self) -> u32 {
        self.cmp(self, |a, _| a.is_finite())
    }
    #[inline(always)]
    fn and(a: u32, b: u32) -> u32 {
        a & b
    }
    #[inline(always)]
    fn or(a: u32, b: u32) -> u32 {
        a | b
    }
    #[inline(always)]
    fn and_not(a: u32, b: u32) -> u32 {
        a & !b
    }
    #[inline(always)]
    fn bits(m: u32) -> u32 {
        m & ((1u32 << N) - 1)
    }
    #[inline(always)]
    fn select(m: u32, a: Self, b: Self) -> Self {
        let mut r = b.0;
        for (i, (r, a)) in r.iter_mut().zip(a.0).enumerate() {
            if m >> i & 1 == 1 {
                *r = a;
            }
        }
        Portable(r)
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx2, Avx512, Sse2};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Simd;
    use std::arch::x86_64::*;

    /// Two lanes in an SSE2 register (every x86-64 CPU has SSE2).
    #[derive(Clone, Copy)]
    pub(crate) struct Sse2(__m128d);

    /// Four lanes in an AVX register (the dispatcher requires AVX2).
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2(__m256d);

    /// Eight lanes in an AVX-512 register, with `k` mask registers.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512(__m512d);

    // SAFETY (all three): the intrinsics need their instruction set, and these methods are only
    // inlined into functions compiled for it, which the dispatcher calls only after
    // `is_x86_feature_detected!` said the CPU has it. Loads and stores are unaligned and
    // bounds-checked by the slice index first.
    impl Simd for Sse2 {
        const W: usize = 2;
        type M = __m128d;
        #[inline(always)]
        fn load(p: &[f64]) -> Self {
            let p = &p[..2];
            unsafe { Sse2(_mm_loadu_pd(p.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, p: &mut [f64]) {
            let p = &mut p[..2];
            unsafe { _mm_storeu_pd(p.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn splat(x: f64) -> Self {
            unsafe { Sse2(_mm_set1_pd(x)) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe { Sse2(_mm_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { Sse2(_mm_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { Sse2(_mm_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            unsafe { Sse2(_mm_div_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> __m128d {
            unsafe { _mm_cmpge_pd(self.0, o.0) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __m128d {
            unsafe { _mm_cmpgt_pd(self.0, o.0) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> __m128d {
            unsafe { _mm_cmplt_pd(self.0, o.0) }
        }
        #[inline(always)]
        fn finite(self) -> __m128d {
            unsafe { _mm_cmpeq_pd(_mm_sub_pd(self.0, self.0), _mm_setzero_pd()) }
        }
        #[inline(always)]
        fn and(a: __m128d, b: __m128d) -> __m128d {
            unsafe { _mm_and_pd(a, b) }
        }
        #[inline(always)]
        fn or(a: __m128d, b: __m128d) -> __m128d {
            unsafe { _mm_or_pd(a, b) }
        }
        #[inline(always)]
        fn and_not(a: __m128d, b: __m128d) -> __m128d {
            unsafe { _mm_andnot_pd(b, a) }
        }
        #[inline(always)]
        fn bits(m: __m128d) -> u32 {
            unsafe { _mm_movemask_pd(m) as u32 }
        }
        #[inline(always)]
        fn select(m: __m128d, a: Self, b: Self) -> Self {
            unsafe { Sse2(_mm_or_pd(_mm_and_pd(m, a.0), _mm_andnot_pd(m, b.0))) }
        }
    }

    impl Simd for Avx2 {
        const W: usize = 4;
        type M = __m256d;
        #[inline(always)]
        fn load(p: &[f64]) -> Self {
            let p = &p[..4];
            unsafe { Avx2(_mm256_loadu_pd(p.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, p: &mut [f64]) {
            let p = &mut p[..4];
            unsafe { _mm256_storeu_pd(p.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn splat(x: f64) -> Self {
            unsafe { Avx2(_mm256_set1_pd(x)) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_div_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn finite(self) -> __m256d {
            unsafe {
                _mm256_cmp_pd::<_CMP_EQ_OQ>(_mm256_sub_pd(self.0, self.0), _mm256_setzero_pd())
            }
        }
        #[inline(always)]
        fn and(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_and_pd(a, b) }
        }
        #[inline(always)]
        fn or(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_or_pd(a, b) }
        }
        #[inline(always)]
        fn and_not(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_andnot_pd(b, a) }
        }
        #[inline(always)]
        fn bits(m: __m256d) -> u32 {
            unsafe { _mm256_movemask_pd(m) as u32 }
        }
        #[inline(always)]
        fn select(m: __m256d, a: Self, b: Self) -> Self {
            unsafe { Avx2(_mm256_blendv_pd(b.0, a.0, m)) }
        }
    }

    impl Simd for Avx512 {
        const W: usize = 8;
        type M = __mmask8;
        #[inline(always)]
        fn load(p: &[f64]) -> Self {
            let p = &p[..8];
            unsafe { Avx512(_mm512_loadu_pd(p.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, p: &mut [f64]) {
            let p = &mut p[..8];
            unsafe { _mm512_storeu_pd(p.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn splat(x: f64) -> Self {
            unsafe { Avx512(_mm512_set1_pd(x)) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe { Avx512(_mm512_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { Avx512(_mm512_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { Avx512(_mm512_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            unsafe { Avx512(_mm512_div_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn finite(self) -> __mmask8 {
            unsafe {
                _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(_mm512_sub_pd(self.0, self.0), _mm512_setzero_pd())
            }
        }
        #[inline(always)]
        fn and(a: __mmask8, b: __mmask8) -> __mmask8 {
            a & b
        }
        #[inline(always)]
        fn or(a: __mmask8, b: __mmask8) -> __mmask8 {
            a | b
        }
        #[inline(always)]
        fn and_not(a: __mmask8, b: __mmask8) -> __mmask8 {
            a & !b
        }
        #[inline(always)]
        fn bits(m: __mmask8) -> u32 {
            m as u32
        }
        #[inline(always)]
        fn select(m: __mmask8, a: Self, b: Self) -> Self {
            unsafe { Avx512(_mm512_mask_blend_pd(m, b.0, a.0)) }
        }
        #[inline(always)]
        fn store_masked(self, m: __mmask8, p: &mut [f64]) {
            let p = &mut p[..8];
            unsafe { _mm512_mask_storeu_pd(p.as_mut_ptr(), m, self.0) }
        }
    }
}
