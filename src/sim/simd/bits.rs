//! The lanes of a [`Simd`] vector as 64-bit unsigned integers: [`Bits`], for the sampler's
//! integer hashing (the Latin hypercube's Feistel networks and jitter, `crate::sample`).
//!
//! The same vector types as the kernel's, so the same tokens prove the instruction set: a
//! vector made by [`Bits::splat_u64`] or [`Bits::load_u64`] needs a token as [`Simd::splat`]
//! does. The integer methods reinterpret a lane's 64 bits (no conversion); [`Simd::select`] and
//! the masks work on them unchanged, because a blend moves bits. Only the integer operations
//! every path has are used: AVX2 and SSE2 have no 64-bit multiply, so [`Bits::mul_u64`] is
//! built from 32 x 32 -> 64-bit products ([`Bits::mul_u32`], `pmuludq`), and [`Bits::to_f64`]
//! from two exact conversions through the exponent field, which round as `u64 as f64` does.

use super::{Portable, Simd};

/// A [`Simd`] vector's lanes as `u64`s.
pub(crate) trait Bits: Simd {
    /// `x` in every lane.
    fn splat_u64(t: Self::Token, x: u64) -> Self;
    /// Loads `W` values from `p[..W]`.
    fn load_u64(t: Self::Token, p: &[u64]) -> Self;
    /// Stores the lanes into `p[..W]`.
    fn store_u64(self, p: &mut [u64]);
    fn xor(self, o: Self) -> Self;
    fn and_u64(self, o: Self) -> Self;
    fn or_u64(self, o: Self) -> Self;
    /// Wrapping addition.
    fn add_u64(self, o: Self) -> Self;
    /// `self << n` (`n < 64`).
    fn shl(self, n: u32) -> Self;
    /// `self >> n` (`n < 64`).
    fn shr(self, n: u32) -> Self;
    /// The full product of the low 32 bits of each lane of `self` and of `o`.
    fn mul_u32(self, o: Self) -> Self;
    /// `self < o`, unsigned.
    fn lt_u64(self, o: Self) -> Self::M;

    /// `self.wrapping_mul(o)`, lane by lane.
    #[inline(always)]
    fn mul_u64(self, o: Self) -> Self {
        // (a1 2^32 + a0)(b1 2^32 + b0) mod 2^64 = a0 b0 + ((a0 b1 + a1 b0) mod 2^32) 2^32.
        let cross = self.mul_u32(o.shr(32)).add_u64(self.shr(32).mul_u32(o));
        self.mul_u32(o).add_u64(cross.shl(32))
    }

    /// `u as f64` for each lane `u`: correctly rounded, so exact below 2^53.
    #[inline(always)]
    fn to_f64(self) -> Self {
        let tk = self.token();
        let k = |x: u64| Self::splat_u64(tk, x);
        // The high half as 2^84 + hi 2^32 and the low half as 2^52 + lo, both exact; the one
        // rounding is the last addition.
        let hi = self.shr(32).or_u64(k(0x4530_0000_0000_0000));
        let lo = self
            .and_u64(k(0xffff_ffff))
            .or_u64(k(0x4330_0000_0000_0000));
        let both = Self::splat(tk, f64::from_bits(0x4530_0000_0010_0000)); // 2^84 + 2^52
        hi.sub(both).add(lo)
    }
}

/// One lane.
impl Bits for f64 {
    #[inline(always)]
    fn splat_u64((): (), x: u64) -> Self {
        f64::from_bits(x)
    }
    #[inline(always)]
    fn load_u64((): (), p: &[u64]) -> Self {
        f64::from_bits(p[0])
    }
    #[inline(always)]
    fn store_u64(self, p: &mut [u64]) {
        p[0] = self.to_bits();
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        f64::from_bits(self.to_bits() ^ o.to_bits())
    }
    #[inline(always)]
    fn and_u64(self, o: Self) -> Self {
        f64::from_bits(self.to_bits() & o.to_bits())
    }
    #[inline(always)]
    fn or_u64(self, o: Self) -> Self {
        f64::from_bits(self.to_bits() | o.to_bits())
    }
    #[inline(always)]
    fn add_u64(self, o: Self) -> Self {
        f64::from_bits(self.to_bits().wrapping_add(o.to_bits()))
    }
    #[inline(always)]
    fn shl(self, n: u32) -> Self {
        f64::from_bits(self.to_bits() << n)
    }
    #[inline(always)]
    fn shr(self, n: u32) -> Self {
        f64::from_bits(self.to_bits() >> n)
    }
    #[inline(always)]
    fn mul_u32(self, o: Self) -> Self {
        f64::from_bits((self.to_bits() & 0xffff_ffff) * (o.to_bits() & 0xffff_ffff))
    }
    #[inline(always)]
    fn lt_u64(self, o: Self) -> bool {
        self.to_bits() < o.to_bits()
    }
}

impl<const N: usize> Portable<N> {
    #[inline(always)]
    fn zip_u64(self, o: Self, f: impl Fn(u64, u64) -> u64) -> Self {
        self.zip(o, |a, b| f64::from_bits(f(a.to_bits(), b.to_bits())))
    }

    #[inline(always)]
    fn map_u64(self, f: impl Fn(u64) -> u64) -> Self {
        self.zip_u64(self, |a, _| f(a))
    }
}

impl<const N: usize> Bits for Portable<N> {
    #[inline(always)]
    fn splat_u64((): (), x: u64) -> Self {
        Portable([f64::from_bits(x); N])
    }
    #[inline(always)]
    fn load_u64((): (), p: &[u64]) -> Self {
        Portable(std::array::from_fn(|i| f64::from_bits(p[..N][i])))
    }
    #[inline(always)]
    fn store_u64(self, p: &mut [u64]) {
        for (p, x) in p[..N].iter_mut().zip(self.0) {
            *p = x.to_bits();
        }
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        self.zip_u64(o, |a, b| a ^ b)
    }
    #[inline(always)]
    fn and_u64(self, o: Self) -> Self {
        self.zip_u64(o, |a, b| a & b)
    }
    #[inline(always)]
    fn or_u64(self, o: Self) -> Self {
        self.zip_u64(o, |a, b| a | b)
    }
    #[inline(always)]
    fn add_u64(self, o: Self) -> Self {
        self.zip_u64(o, u64::wrapping_add)
    }
    #[inline(always)]
    fn shl(self, n: u32) -> Self {
        self.map_u64(|a| a << n)
    }
    #[inline(always)]
    fn shr(self, n: u32) -> Self {
        self.map_u64(|a| a >> n)
    }
    #[inline(always)]
    fn mul_u32(self, o: Self) -> Self {
        self.zip_u64(o, |a, b| (a & 0xffff_ffff) * (b & 0xffff_ffff))
    }
    #[inline(always)]
    fn lt_u64(self, o: Self) -> u32 {
        self.cmp(o, |a, b| a.to_bits() < b.to_bits())
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::super::{Avx2, Avx2Mask, Avx2Token, Avx512, Avx512Token, Sse2, Sse2Mask, Sse2Token};
    use super::Bits;
    use std::arch::x86_64::*;

    // SAFETY, for every `unsafe` block below: as in `simd`'s: the intrinsic needs the
    // instruction set of its type (SSE2, AVX2, AVX-512F), which the token or the vector the
    // method is given proves; loads and stores go through a slice already cut to the width.

    /// The integer view of a vector type (`int`, `of`: bit casts).
    macro_rules! lanes {
        ($t:ident, $int:ty, $to_int:ident, $to_pd:ident) => {
            impl $t {
                #[inline(always)]
                fn int(self) -> $int {
                    // SAFETY: the instruction set is proven by `self`.
                    unsafe { $to_int(self.0) }
                }
                #[inline(always)]
                fn of(x: $int) -> Self {
                    // SAFETY: only called on a value made by this type's intrinsics.
                    $t(unsafe { $to_pd(x) })
                }
            }
        };
    }

    /// The [`Bits`] methods that are one intrinsic each: the type, its token and width, then
    /// the intrinsics of splat, load, store, xor, and, or, add, shift left, shift right and
    /// multiply.
    macro_rules! ops {
        ($t:ident, $tk:ident, $w:literal: $set1:ident, $load:ident, $store:ident, $xor:ident,
         $and:ident, $or:ident, $add:ident, $sll:ident, $srl:ident, $mul:ident) => {
            #[inline(always)]
            fn splat_u64(_: $tk, x: u64) -> Self {
                // SAFETY: the instruction set is proven by the token.
                $t::of(unsafe { $set1(x as i64) })
            }
            #[inline(always)]
            fn load_u64(_: $tk, p: &[u64]) -> Self {
                let p = &p[..$w];
                // SAFETY: the instruction set is proven by the token; `p` holds the values
                // read.
                $t::of(unsafe { $load(p.as_ptr().cast()) })
            }
            #[inline(always)]
            fn store_u64(self, p: &mut [u64]) {
                let p = &mut p[..$w];
                // SAFETY: the instruction set is proven by `self`; `p` holds the values
                // written.
                unsafe { $store(p.as_mut_ptr().cast(), self.int()) }
            }
            #[inline(always)]
            fn xor(self, o: Self) -> Self {
                // SAFETY: the instruction set is proven by `self`.
                $t::of(unsafe { $xor(self.int(), o.int()) })
            }
            #[inline(always)]
            fn and_u64(self, o: Self) -> Self {
                // SAFETY: the instruction set is proven by `self`.
                $t::of(unsafe { $and(self.int(), o.int()) })
            }
            #[inline(always)]
            fn or_u64(self, o: Self) -> Self {
                // SAFETY: the instruction set is proven by `self`.
                $t::of(unsafe { $or(self.int(), o.int()) })
            }
            #[inline(always)]
            fn add_u64(self, o: Self) -> Self {
                // SAFETY: the instruction set is proven by `self`.
                $t::of(unsafe { $add(self.int(), o.int()) })
            }
            #[inline(always)]
            fn shl(self, n: u32) -> Self {
                // SAFETY: the instruction set is proven by `self` (SSE2 for the count).
                $t::of(unsafe { $sll(self.int(), _mm_cvtsi32_si128(n as i32)) })
            }
            #[inline(always)]
            fn shr(self, n: u32) -> Self {
                // SAFETY: as `shl`.
                $t::of(unsafe { $srl(self.int(), _mm_cvtsi32_si128(n as i32)) })
            }
            #[inline(always)]
            fn mul_u32(self, o: Self) -> Self {
                // SAFETY: the instruction set is proven by `self`.
                $t::of(unsafe { $mul(self.int(), o.int()) })
            }
        };
    }

    lanes!(Sse2, __m128i, _mm_castpd_si128, _mm_castsi128_pd);
    lanes!(Avx2, __m256i, _mm256_castpd_si256, _mm256_castsi256_pd);
    lanes!(Avx512, __m512i, _mm512_castpd_si512, _mm512_castsi512_pd);

    impl Bits for Sse2 {
        ops!(Sse2, Sse2Token, 2:
            _mm_set1_epi64x, _mm_loadu_si128, _mm_storeu_si128, _mm_xor_si128, _mm_and_si128,
            _mm_or_si128, _mm_add_epi64, _mm_sll_epi64, _mm_srl_epi64, _mm_mul_epu32);
        #[inline(always)]
        fn lt_u64(self, o: Self) -> Sse2Mask {
            // SSE2 has no 64-bit comparison: lane by lane.
            let (mut a, mut b) = ([0u64; 2], [0u64; 2]);
            self.store_u64(&mut a);
            o.store_u64(&mut b);
            let m = |i: usize| -i64::from(a[i] < b[i]);
            // SAFETY: SSE2 is proven by `self`.
            Sse2Mask(unsafe { _mm_castsi128_pd(_mm_set_epi64x(m(1), m(0))) })
        }
    }

    impl Bits for Avx2 {
        ops!(Avx2, Avx2Token, 4:
            _mm256_set1_epi64x, _mm256_loadu_si256, _mm256_storeu_si256, _mm256_xor_si256,
            _mm256_and_si256, _mm256_or_si256, _mm256_add_epi64, _mm256_sll_epi64,
            _mm256_srl_epi64, _mm256_mul_epu32);
        #[inline(always)]
        fn lt_u64(self, o: Self) -> Avx2Mask {
            // Unsigned through the signed comparison, with the sign bits flipped.
            // SAFETY: AVX2 is proven by `self`.
            unsafe {
                let flip = _mm256_set1_epi64x(i64::MIN);
                let (a, b) = (
                    _mm256_xor_si256(self.int(), flip),
                    _mm256_xor_si256(o.int(), flip),
                );
                Avx2Mask(_mm256_castsi256_pd(_mm256_cmpgt_epi64(b, a)))
            }
        }
    }

    impl Bits for Avx512 {
        ops!(Avx512, Avx512Token, 8:
            _mm512_set1_epi64, _mm512_loadu_si512, _mm512_storeu_si512, _mm512_xor_si512,
            _mm512_and_si512, _mm512_or_si512, _mm512_add_epi64, _mm512_sll_epi64,
            _mm512_srl_epi64, _mm512_mul_epu32);
        #[inline(always)]
        fn lt_u64(self, o: Self) -> __mmask8 {
            // SAFETY: AVX-512F is proven by `self`.
            unsafe { _mm512_cmplt_epu64_mask(self.int(), o.int()) }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values where the halves and the sign bit matter.
    const XS: [u64; 8] = [
        0,
        1,
        0xffff_ffff,
        0x1_0000_0000,
        0x9e37_79b9_7f4a_7c15,
        u64::MAX,
        (1 << 53) - 1,
        0x8000_0000_0000_0001,
    ];

    fn check<V: Bits>(tk: V::Token) {
        let w = V::W;
        for &a in &XS {
            for &b in &XS {
                let (va, vb) = (V::splat_u64(tk, a), V::splat_u64(tk, b));
                let mut out = vec![0u64; w];
                let mut got = |v: V| {
                    v.store_u64(&mut out);
                    out[w - 1]
                };
                assert_eq!(got(va.mul_u64(vb)), a.wrapping_mul(b), "{a:x} * {b:x}");
                assert_eq!(got(va.add_u64(vb)), a.wrapping_add(b));
                assert_eq!(got(va.xor(vb)), a ^ b);
                assert_eq!(got(va.shr(11)), a >> 11);
                assert_eq!(got(va.shl(32)), a << 32);
                assert_eq!(V::bits(va.lt_u64(vb)) != 0, a < b, "{a:x} < {b:x}");
                let mut f = vec![0.0; w];
                va.to_f64().store(&mut f);
                assert_eq!(f[w - 1].to_bits(), (a as f64).to_bits(), "{a:x} as f64");
            }
        }
    }

    #[test]
    fn every_path_computes_the_integer_operations_of_u64() {
        check::<f64>(());
        check::<Portable<4>>(());
        #[cfg(target_arch = "x86_64")]
        {
            use super::super::{Avx2, Avx2Token, Avx512, Avx512Token, Sse2, Sse2Token};
            if let Some(tk) = Sse2Token::detect() {
                check::<Sse2>(tk);
            }
            if let Some(tk) = Avx2Token::detect() {
                check::<Avx2>(tk);
            }
            if let Some(tk) = Avx512Token::detect() {
                check::<Avx512>(tk);
            }
        }
    }
}
