//! Several vectors as one: [`Multi`]`<V, U>` holds `U` vectors of `V` and applies each
//! operation to all of them before the next, so the `U` independent dependency chains of a step
//! lie side by side in the instruction stream, where the out-of-order core overlaps them.
//!
//! The batch kernel steps its `U` vectors of designs as one `Multi` ([`super::batch`]): the
//! step is the one generic RK4 step ([`super::ode`]) at a wider type, not a hand-interleaved
//! copy of it. Each lane sees exactly the operations it would see in `V` alone, so the bits do
//! not depend on the interleaving.

use super::simd::Simd;

/// `U` vectors of `V`, lanes `k * V::W ..` in vector `k`.
#[derive(Clone, Copy)]
pub(crate) struct Multi<V, const U: usize>(pub [V; U]);

/// `Multi(r)` with `r[k] = $body` for each vector `k` (a plain loop, no closure: every call
/// in it is then inlined where the kernel is compiled for its instruction set).
macro_rules! each {
    ($first:expr, |$k:ident| $body:expr) => {{
        let mut r = [$first; U];
        for $k in 0..U {
            r[$k] = $body;
        }
        r
    }};
}

impl<V: Simd, const U: usize> Simd for Multi<V, U> {
    const W: usize = V::W * U;
    type Token = V::Token;
    type M = [V::M; U];
    #[inline(always)]
    fn load(t: V::Token, p: &[f64]) -> Self {
        Multi(each!(V::load(t, p), |k| V::load(t, &p[k * V::W..])))
    }
    #[inline(always)]
    fn store(self, p: &mut [f64]) {
        for k in 0..U {
            self.0[k].store(&mut p[k * V::W..]);
        }
    }
    #[inline(always)]
    fn splat(t: V::Token, x: f64) -> Self {
        Multi([V::splat(t, x); U])
    }
    #[inline(always)]
    fn token(self) -> V::Token {
        self.0[0].token()
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Multi(each!(self.0[0], |k| self.0[k].add(o.0[k])))
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Multi(each!(self.0[0], |k| self.0[k].sub(o.0[k])))
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Multi(each!(self.0[0], |k| self.0[k].mul(o.0[k])))
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        Multi(each!(self.0[0], |k| self.0[k].div(o.0[k])))
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self::M {
        each!(self.0[0].ge(o.0[0]), |k| self.0[k].ge(o.0[k]))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self::M {
        each!(self.0[0].gt(o.0[0]), |k| self.0[k].gt(o.0[k]))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self::M {
        each!(self.0[0].lt(o.0[0]), |k| self.0[k].lt(o.0[k]))
    }
    #[inline(always)]
    fn finite(self) -> Self::M {
        each!(self.0[0].finite(), |k| self.0[k].finite())
    }
    #[inline(always)]
    fn and(a: Self::M, b: Self::M) -> Self::M {
        each!(a[0], |k| V::and(a[k], b[k]))
    }
    #[inline(always)]
    fn or(a: Self::M, b: Self::M) -> Self::M {
        each!(a[0], |k| V::or(a[k], b[k]))
    }
    #[inline(always)]
    fn and_not(a: Self::M, b: Self::M) -> Self::M {
        each!(a[0], |k| V::and_not(a[k], b[k]))
    }
    #[inline(always)]
    fn bits(m: Self::M) -> u32 {
        let mut bits = 0;
        for (k, m) in m.into_iter().enumerate() {
            bits |= V::bits(m) << (k * V::W);
        }
        bits
    }
    #[inline(always)]
    fn select(m: Self::M, a: Self, b: Self) -> Self {
        Multi(each!(a.0[0], |k| V::select(m[k], a.0[k], b.0[k])))
    }
    /// Each vector's own masked store (AVX-512's `k` mask; no folded masked store elsewhere).
    #[inline(always)]
    fn store_masked(self, m: Self::M, p: &mut [f64]) {
        for k in 0..U {
            self.0[k].store_masked(m[k], &mut p[k * V::W..]);
        }
    }
}
