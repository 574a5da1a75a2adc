//! The vector types the batch kernel is written over: one small trait, [`Simd`], with an
//! implementation per instruction set (AVX-512, AVX2, SSE2 on x86-64; plain arrays elsewhere).
//!
//! Every arithmetic method is one IEEE-754 operation, correctly rounded, on every lane: `add`,
//! `sub`, `mul`, `div`. No fused multiply-add and no approximate reciprocal, so a kernel written
//! over this trait computes, lane for lane, exactly what the scalar code computes with the same
//! operations in the same order, whichever implementation runs: `f64` itself (width 1: the
//! scalar kernel is this code on one design), plain arrays, SSE2, AVX2, AVX-512, or several
//! vectors side by side ([`super::multi`]).
//!
//! Soundness is in the types. Each implementation has a zero-sized token
//! ([`Simd::Token`]: [`Sse2Token`], [`Avx2Token`], [`Avx512Token`]) whose only constructor is
//! its `detect` function, which returns `Some` only when `is_x86_feature_detected!` says this
//! CPU has the instruction set. A vector (or an SSE2/AVX2 mask) can only be made from a token
//! ([`Simd::splat`], [`Simd::load`]) or from other vectors, so a value of the type proves the
//! instruction set is there, and every method on it can be safe. The fields are private to
//! this module and its child [`bits`] (the lanes as 64-bit integers, for the sampler), which
//! hold the proof up: nothing there makes a vector or a token any other way.
//!
//! The methods are `#[inline(always)]` and call `std::arch` intrinsics. The kernel calls them
//! from inside a function compiled with the matching `#[target_feature]` (see
//! [`super::batch`]), which is where they are inlined into single instructions; called from
//! anywhere else they would still be correct, only slower.

pub(crate) mod bits;

pub(crate) use bits::Bits;

/// A vector of `W` f64 lanes with comparison masks.
pub(crate) trait Simd: Copy {
    /// Lanes.
    const W: usize;
    /// Whether the kernel should interleave its vectors' steps stage by stage (explicit
    /// registers), or step one vector after another (plain arrays, which the compiler
    /// vectorises better that way). Either order computes the same numbers.
    const INTERLEAVE: bool = true;
    /// Proof that this CPU has the instruction set: zero-sized, made only by the
    /// implementation's detection function. Every vector is made from one.
    type Token: Copy;
    /// A comparison result, one bit per lane.
    type M: Copy;
    /// Loads `W` values from `p[..W]`.
    fn load(t: Self::Token, p: &[f64]) -> Self;
    /// Stores the lanes into `p[..W]`.
    fn store(self, p: &mut [f64]);
    /// `x` in every lane.
    fn splat(t: Self::Token, x: f64) -> Self;
    /// The token this vector was made from (a vector exists only if its token did).
    fn token(self) -> Self::Token;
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
    /// Stores the lanes where `m` is set into `p[..W]`, leaving the others. The default is a
    /// blend with `p`'s lanes and a plain store; SSE2 and AVX2 pass the blend through a barrier
    /// so that the compiler cannot fold it into a masked store (`vmaskmovpd`, microcode on AMD's
    /// Zen 1 to 3), and AVX-512 stores through its `k` mask.
    #[inline(always)]
    fn store_masked(self, m: Self::M, p: &mut [f64]) {
        Self::select(m, self, Self::load(self.token(), p)).store(p)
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
    fn all(t: Self::Token) -> Self::M {
        let z = Self::splat(t, 0.0);
        z.ge(z)
    }
    /// `!m`.
    #[inline(always)]
    fn not(t: Self::Token, m: Self::M) -> Self::M {
        Self::and_not(Self::all(t), m)
    }
    /// `|self|` for comparisons: `-0` stays `-0` (it compares as `+0`), NaN stays NaN.
    #[inline(always)]
    fn abs_cmp(self) -> Self {
        let z = Self::splat(self.token(), 0.0);
        Self::select(self.lt(z), z.sub(self), self)
    }
    /// `self.clamp(lo, hi)` as [`f64::clamp`]: NaN stays NaN.
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        let x = Self::select(self.lt(lo), lo, self);
        Self::select(x.gt(hi), hi, x)
    }
}

/// One lane: the scalar kernel is the batch kernel at width 1.
impl Simd for f64 {
    const W: usize = 1;
    /// Plain `f64` runs on any CPU: nothing to prove.
    type Token = ();
    type M = bool;
    #[inline(always)]
    fn load((): (), p: &[f64]) -> Self {
        p[0]
    }
    #[inline(always)]
    fn store(self, p: &mut [f64]) {
        p[0] = self;
    }
    #[inline(always)]
    fn splat((): (), x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn token(self) {}
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self + o
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self - o
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self * o
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self / o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn finite(self) -> bool {
        self.is_finite()
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn and_not(a: bool, b: bool) -> bool {
        a & !b
    }
    #[inline(always)]
    fn bits(m: bool) -> u32 {
        m as u32
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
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
    /// Plain arrays run on any CPU: nothing to prove.
    type Token = ();
    type M = u32;
    #[inline(always)]
    fn load((): (), p: &[f64]) -> Self {
        Portable(p[..N].try_into().expect("N values"))
    }
    #[inline(always)]
    fn store(self, p: &mut [f64]) {
        p[..N].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn splat((): (), x: f64) -> Self {
        Portable([x; N])
    }
    #[inline(always)]
    fn token(self) {}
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

/// The classes of lane operations that [`Counted`] counts.
#[derive(Clone, Copy)]
pub(crate) enum Op {
    Div,
    Mul,
    /// Adds and subtracts.
    Add,
    /// Comparisons.
    Cmp,
    /// Mask logic (and, or, and-not, the mask's bits).
    Mask,
    /// Blends.
    Select,
    /// Loads.
    Load,
    Store,
    /// Constants in every lane (`splat`): in registers, or memory operands, in compiled code.
    Splat,
}

impl Op {
    /// Classes.
    pub(crate) const N: usize = 9;
}

thread_local! {
    /// [`Counted`]'s counts on this thread, by [`Op`].
    static COUNTS: std::cell::Cell<[u64; Op::N]> = const { std::cell::Cell::new([0; Op::N]) };
}

/// One lane that counts its operations by class: the kernel run on it
/// ([`super::batch::count_lane_ops`]) counts the lane operations of the step, its bookkeeping
/// and the end-of-thrust cut as they are written, for the roofline bench. Each method is the
/// `f64` one, so the numbers are the scalar kernel's.
#[derive(Clone, Copy)]
pub(crate) struct Counted(f64);

impl Counted {
    #[inline]
    fn tick(op: Op) {
        COUNTS.with(|c| {
            let mut n = c.get();
            n[op as usize] += 1;
            c.set(n);
        });
    }

    /// This thread's counts since the last call, by [`Op`]; starts them again from zero.
    pub(crate) fn take() -> [u64; Op::N] {
        COUNTS.with(|c| c.replace([0; Op::N]))
    }
}

impl Simd for Counted {
    const W: usize = 1;
    type Token = ();
    type M = bool;
    fn load((): (), p: &[f64]) -> Self {
        Self::tick(Op::Load);
        Counted(p[0])
    }
    fn store(self, p: &mut [f64]) {
        Self::tick(Op::Store);
        p[0] = self.0;
    }
    fn splat((): (), x: f64) -> Self {
        Self::tick(Op::Splat);
        Counted(x)
    }
    fn token(self) {}
    fn add(self, o: Self) -> Self {
        Self::tick(Op::Add);
        Counted(self.0 + o.0)
    }
    fn sub(self, o: Self) -> Self {
        Self::tick(Op::Add);
        Counted(self.0 - o.0)
    }
    fn mul(self, o: Self) -> Self {
        Self::tick(Op::Mul);
        Counted(self.0 * o.0)
    }
    fn div(self, o: Self) -> Self {
        Self::tick(Op::Div);
        Counted(self.0 / o.0)
    }
    fn ge(self, o: Self) -> bool {
        Self::tick(Op::Cmp);
        self.0 >= o.0
    }
    fn gt(self, o: Self) -> bool {
        Self::tick(Op::Cmp);
        self.0 > o.0
    }
    fn lt(self, o: Self) -> bool {
        Self::tick(Op::Cmp);
        self.0 < o.0
    }
    /// A subtract and a compare, as the vector implementations do it.
    fn finite(self) -> bool {
        Self::tick(Op::Add);
        Self::tick(Op::Cmp);
        self.0.is_finite()
    }
    fn and(a: bool, b: bool) -> bool {
        Self::tick(Op::Mask);
        a & b
    }
    fn or(a: bool, b: bool) -> bool {
        Self::tick(Op::Mask);
        a | b
    }
    fn and_not(a: bool, b: bool) -> bool {
        Self::tick(Op::Mask);
        a & !b
    }
    fn bits(m: bool) -> u32 {
        Self::tick(Op::Mask);
        m as u32
    }
    fn select(m: bool, a: Self, b: Self) -> Self {
        Self::tick(Op::Select);
        if m {
            a
        } else {
            b
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx2, Avx2Mask, Avx2Token, Avx512, Avx512Token, Sse2, Sse2Mask, Sse2Token};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Simd;
    use std::arch::x86_64::*;

    /// Proof that this CPU has SSE2 (every x86-64 does; detected all the same, like the others).
    #[derive(Clone, Copy)]
    pub(crate) struct Sse2Token(());

    /// Proof that this CPU has AVX2 (and so AVX).
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2Token(());

    /// Proof that this CPU has AVX-512F.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512Token(());

    impl Sse2Token {
        /// The token, if this CPU has SSE2: its only constructor.
        #[inline]
        pub(crate) fn detect() -> Option<Self> {
            std::arch::is_x86_feature_detected!("sse2").then_some(Sse2Token(()))
        }
    }

    impl Avx2Token {
        /// The token, if this CPU has AVX2: its only constructor.
        #[inline]
        pub(crate) fn detect() -> Option<Self> {
            std::arch::is_x86_feature_detected!("avx2").then_some(Avx2Token(()))
        }
    }

    impl Avx512Token {
        /// The token, if this CPU has AVX-512F: its only constructor.
        #[inline]
        pub(crate) fn detect() -> Option<Self> {
            std::arch::is_x86_feature_detected!("avx512f").then_some(Avx512Token(()))
        }
    }

    // The masked stores of SSE2 and AVX2. Written as `select(m, new, load(p)).store(p)`, LLVM
    // folds the AVX pair into one masked store, `vmaskmovpd`, which AMD's Zen 1 to 3 run as
    // microcode (about 42 micro-ops, one per 12 cycles, per uops.info; newer LLVM turns the
    // fold off when tuning for those cores, but the kernel is built for the generic x86-64 and
    // older and newer toolchains differ). The blend goes through an empty `asm!` block instead:
    // the compiler cannot see that the value it returns is the one it was given, so the store
    // is no longer a store of `p`'s own lanes where `m` is clear and cannot be folded. The
    // block emits no instruction: the value stays in its register. `tests/no_masked_stores.rs`
    // checks the release binary's disassembly for any masked store outside the AVX-512 paths.

    /// `v`, through an optimisation barrier (see above).
    #[inline]
    #[target_feature(enable = "sse2")]
    fn opaque128(mut v: __m128d) -> __m128d {
        // SAFETY: the block is empty: it touches no memory, stack or flags, only the register
        // it is given, which it leaves as it is.
        unsafe {
            std::arch::asm!(
                "/* {v} */",
                v = inout(xmm_reg) v,
                options(pure, nomem, nostack, preserves_flags)
            )
        };
        v
    }

    /// `v`, through an optimisation barrier (see above).
    #[inline]
    #[target_feature(enable = "avx")]
    fn opaque256(mut v: __m256d) -> __m256d {
        // SAFETY: as in `opaque128`.
        unsafe {
            std::arch::asm!(
                "/* {v} */",
                v = inout(ymm_reg) v,
                options(pure, nomem, nostack, preserves_flags)
            )
        };
        v
    }

    /// Two lanes in an SSE2 register. Made only from an [`Sse2Token`] or other `Sse2` values.
    #[derive(Clone, Copy)]
    pub(crate) struct Sse2(pub(super) __m128d);

    /// An SSE2 comparison mask (all bits of a lane set or clear), made only by comparing `Sse2`
    /// values, so it proves SSE2 too.
    #[derive(Clone, Copy)]
    pub(crate) struct Sse2Mask(pub(super) __m128d);

    /// Four lanes in an AVX register. Made only from an [`Avx2Token`] or other `Avx2` values.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2(pub(super) __m256d);

    /// An AVX comparison mask, made only by comparing `Avx2` values, so it proves AVX2 too.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2Mask(pub(super) __m256d);

    /// Eight lanes in an AVX-512 register, with `k` mask registers (plain `u8`s: their
    /// operations are integer ones, which need no proof). Made only from an [`Avx512Token`] or
    /// other `Avx512` values.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512(pub(super) __m512d);

    // SAFETY, for every `unsafe` block below: the intrinsic needs its instruction set (SSE2 for
    // `Sse2`, AVX/AVX2 for `Avx2`, AVX-512F for `Avx512`), and the block runs only in a method
    // that has a token of it or a vector or mask of the type, each of which exists only after
    // the token's `detect` saw the instruction set on this CPU (see the module's doc). Loads and
    // stores are unaligned and go through a slice already cut to the vector's width, so the
    // bounds are checked before the pointer is taken.
    impl Simd for Sse2 {
        const W: usize = 2;
        type Token = Sse2Token;
        type M = Sse2Mask;
        #[inline(always)]
        fn load(_: Sse2Token, p: &[f64]) -> Self {
            let p = &p[..2];
            // SAFETY: SSE2 is proven by the token; `p` holds the 2 values read.
            unsafe { Sse2(_mm_loadu_pd(p.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, p: &mut [f64]) {
            let p = &mut p[..2];
            // SAFETY: SSE2 is proven by `self`; `p` holds the 2 values written.
            unsafe { _mm_storeu_pd(p.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn splat(_: Sse2Token, x: f64) -> Self {
            // SAFETY: SSE2 is proven by the token.
            unsafe { Sse2(_mm_set1_pd(x)) }
        }
        #[inline(always)]
        fn token(self) -> Sse2Token {
            Sse2Token(())
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: SSE2 is proven by `self`.
            unsafe { Sse2(_mm_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            // SAFETY: SSE2 is proven by `self`.
            unsafe { Sse2(_mm_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            // SAFETY: SSE2 is proven by `self`.
            unsafe { Sse2(_mm_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            // SAFETY: SSE2 is proven by `self`.
            unsafe { Sse2(_mm_div_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> Sse2Mask {
            // SAFETY: SSE2 is proven by `self`.
            unsafe { Sse2Mask(_mm_cmpge_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Sse2Mask {
            // SAFETY: SSE2 is proven by `self`.
            unsafe { Sse2Mask(_mm_cmpgt_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Sse2Mask {
            // SAFETY: SSE2 is proven by `self`.
            unsafe { Sse2Mask(_mm_cmplt_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn finite(self) -> Sse2Mask {
            // SAFETY: SSE2 is proven by `self`.
            unsafe { Sse2Mask(_mm_cmpeq_pd(_mm_sub_pd(self.0, self.0), _mm_setzero_pd())) }
        }
        #[inline(always)]
        fn and(a: Sse2Mask, b: Sse2Mask) -> Sse2Mask {
            // SAFETY: SSE2 is proven by the masks.
            unsafe { Sse2Mask(_mm_and_pd(a.0, b.0)) }
        }
        #[inline(always)]
        fn or(a: Sse2Mask, b: Sse2Mask) -> Sse2Mask {
            // SAFETY: SSE2 is proven by the masks.
            unsafe { Sse2Mask(_mm_or_pd(a.0, b.0)) }
        }
        #[inline(always)]
        fn and_not(a: Sse2Mask, b: Sse2Mask) -> Sse2Mask {
            // SAFETY: SSE2 is proven by the masks.
            unsafe { Sse2Mask(_mm_andnot_pd(b.0, a.0)) }
        }
        #[inline(always)]
        fn bits(m: Sse2Mask) -> u32 {
            // SAFETY: SSE2 is proven by the mask.
            unsafe { _mm_movemask_pd(m.0) as u32 }
        }
        #[inline(always)]
        fn select(m: Sse2Mask, a: Self, b: Self) -> Self {
            // SAFETY: SSE2 is proven by the vectors.
            unsafe { Sse2(_mm_or_pd(_mm_and_pd(m.0, a.0), _mm_andnot_pd(m.0, b.0))) }
        }
        #[inline(always)]
        fn store_masked(self, m: Sse2Mask, p: &mut [f64]) {
            let blend = Self::select(m, self, Self::load(self.token(), p));
            // SAFETY: SSE2 is proven by `self`.
            Sse2(unsafe { opaque128(blend.0) }).store(p)
        }
    }

    impl Simd for Avx2 {
        const W: usize = 4;
        type Token = Avx2Token;
        type M = Avx2Mask;
        #[inline(always)]
        fn load(_: Avx2Token, p: &[f64]) -> Self {
            let p = &p[..4];
            // SAFETY: AVX is proven by the token; `p` holds the 4 values read.
            unsafe { Avx2(_mm256_loadu_pd(p.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, p: &mut [f64]) {
            let p = &mut p[..4];
            // SAFETY: AVX is proven by `self`; `p` holds the 4 values written.
            unsafe { _mm256_storeu_pd(p.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn splat(_: Avx2Token, x: f64) -> Self {
            // SAFETY: AVX is proven by the token.
            unsafe { Avx2(_mm256_set1_pd(x)) }
        }
        #[inline(always)]
        fn token(self) -> Avx2Token {
            Avx2Token(())
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: AVX is proven by `self`.
            unsafe { Avx2(_mm256_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            // SAFETY: AVX is proven by `self`.
            unsafe { Avx2(_mm256_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            // SAFETY: AVX is proven by `self`.
            unsafe { Avx2(_mm256_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            // SAFETY: AVX is proven by `self`.
            unsafe { Avx2(_mm256_div_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> Avx2Mask {
            // SAFETY: AVX is proven by `self`.
            unsafe { Avx2Mask(_mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> Avx2Mask {
            // SAFETY: AVX is proven by `self`.
            unsafe { Avx2Mask(_mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Avx2Mask {
            // SAFETY: AVX is proven by `self`.
            unsafe { Avx2Mask(_mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0)) }
        }
        #[inline(always)]
        fn finite(self) -> Avx2Mask {
            // SAFETY: AVX is proven by `self`.
            unsafe {
                Avx2Mask(_mm256_cmp_pd::<_CMP_EQ_OQ>(
                    _mm256_sub_pd(self.0, self.0),
                    _mm256_setzero_pd(),
                ))
            }
        }
        #[inline(always)]
        fn and(a: Avx2Mask, b: Avx2Mask) -> Avx2Mask {
            // SAFETY: AVX is proven by the masks.
            unsafe { Avx2Mask(_mm256_and_pd(a.0, b.0)) }
        }
        #[inline(always)]
        fn or(a: Avx2Mask, b: Avx2Mask) -> Avx2Mask {
            // SAFETY: AVX is proven by the masks.
            unsafe { Avx2Mask(_mm256_or_pd(a.0, b.0)) }
        }
        #[inline(always)]
        fn and_not(a: Avx2Mask, b: Avx2Mask) -> Avx2Mask {
            // SAFETY: AVX is proven by the masks.
            unsafe { Avx2Mask(_mm256_andnot_pd(b.0, a.0)) }
        }
        #[inline(always)]
        fn bits(m: Avx2Mask) -> u32 {
            // SAFETY: AVX is proven by the mask.
            unsafe { _mm256_movemask_pd(m.0) as u32 }
        }
        #[inline(always)]
        fn select(m: Avx2Mask, a: Self, b: Self) -> Self {
            // SAFETY: AVX is proven by the vectors.
            unsafe { Avx2(_mm256_blendv_pd(b.0, a.0, m.0)) }
        }
        #[inline(always)]
        fn store_masked(self, m: Avx2Mask, p: &mut [f64]) {
            let blend = Self::select(m, self, Self::load(self.token(), p));
            // SAFETY: AVX is proven by `self`.
            Avx2(unsafe { opaque256(blend.0) }).store(p)
        }
    }

    impl Simd for Avx512 {
        const W: usize = 8;
        type Token = Avx512Token;
        type M = __mmask8;
        #[inline(always)]
        fn load(_: Avx512Token, p: &[f64]) -> Self {
            let p = &p[..8];
            // SAFETY: AVX-512F is proven by the token; `p` holds the 8 values read.
            unsafe { Avx512(_mm512_loadu_pd(p.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, p: &mut [f64]) {
            let p = &mut p[..8];
            // SAFETY: AVX-512F is proven by `self`; `p` holds the 8 values written.
            unsafe { _mm512_storeu_pd(p.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn splat(_: Avx512Token, x: f64) -> Self {
            // SAFETY: AVX-512F is proven by the token.
            unsafe { Avx512(_mm512_set1_pd(x)) }
        }
        #[inline(always)]
        fn token(self) -> Avx512Token {
            Avx512Token(())
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: AVX-512F is proven by `self`.
            unsafe { Avx512(_mm512_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            // SAFETY: AVX-512F is proven by `self`.
            unsafe { Avx512(_mm512_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            // SAFETY: AVX-512F is proven by `self`.
            unsafe { Avx512(_mm512_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            // SAFETY: AVX-512F is proven by `self`.
            unsafe { Avx512(_mm512_div_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn ge(self, o: Self) -> __mmask8 {
            // SAFETY: AVX-512F is proven by `self`.
            unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __mmask8 {
            // SAFETY: AVX-512F is proven by `self`.
            unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> __mmask8 {
            // SAFETY: AVX-512F is proven by `self`.
            unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn finite(self) -> __mmask8 {
            // SAFETY: AVX-512F is proven by `self`.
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
            // SAFETY: AVX-512F is proven by the vectors.
            unsafe { Avx512(_mm512_mask_blend_pd(m, b.0, a.0)) }
        }
        #[inline(always)]
        fn store_masked(self, m: __mmask8, p: &mut [f64]) {
            let p = &mut p[..8];
            // SAFETY: AVX-512F is proven by `self`; `p` holds the 8 values the mask may write.
            unsafe { _mm512_mask_storeu_pd(p.as_mut_ptr(), m, self.0) }
        }
    }
}
