//! Events inside a step, over a lane type ([`Simd`]) like the equations ([`super::ode`]): the
//! cubic Hermite guess of a crossing, the safeguarded Newton iteration on the step length, the
//! speed peak inside a step, and the end-of-thrust cut built from them. The scalar kernel runs
//! them on `f64`, the batch kernel on vectors of designs waiting for their cut; a lane that is
//! done keeps its values through the masks, so each lane iterates exactly as often as it would
//! alone and every path computes the same bits.

use super::ode::{rk4, step_lengths, Field, Ode, Traction};
use super::simd::Simd;

/// A function of the step length whose root [`root_in_step`] finds: `(value, derivative)`.
pub(crate) trait Residual<V: Simd> {
    fn at(&self, h: V) -> (V, V);
}

/// The RK4 sub-step of length `h` from `(x, v, a)` reaches `target`: `(x(h) - target, v(h))`.
#[derive(Clone, Copy)]
pub(crate) struct Reach<F, V> {
    pub f: F,
    pub start: (V, V, V),
    pub target: V,
}

impl<V: Simd, F: Field<V>> Residual<V> for Reach<F, V> {
    #[inline(always)]
    fn at(&self, h: V) -> (V, V) {
        let (x, v, a) = self.start;
        let (xe, ve) = rk4(self.f, x, v, a, step_lengths(h));
        (xe.sub(self.target), ve)
    }
}

/// The RK4 sub-step of length `h` from `(x, v, a)` comes to rest: `(v(h), a(h))`.
#[derive(Clone, Copy)]
pub(crate) struct Halt<F, V> {
    pub f: F,
    pub start: (V, V, V),
}

impl<V: Simd, F: Field<V>> Residual<V> for Halt<F, V> {
    #[inline(always)]
    fn at(&self, h: V) -> (V, V) {
        let (x, v, a) = self.start;
        let (xe, ve) = rk4(self.f, x, v, a, step_lengths(h));
        (ve, self.f.accel(xe, ve))
    }
}

/// Root of `g` on `(0, h]` where `g(0) = g0` and `g(h)` differ in sign: safeguarded Newton from
/// `guess`. Converges to rounding in a few iterations because the derivative of an RK4 step
/// with respect to its length is the end speed (or acceleration) to O(h^4).
#[inline(always)]
pub(crate) fn root_in_step<V: Simd>(g: &impl Residual<V>, g0: V, h: V, guess: V) -> V {
    let tk = h.token();
    let (zero, half) = (V::splat(tk, 0.0), V::splat(tk, 0.5));
    let (mut lo, mut hi) = (zero, h);
    let neg_at_lo = g0.lt(zero);
    let mut t = guess.clamp(zero, h);
    let mut root = t;
    let mut going = V::all(tk);
    let tol = V::splat(tk, 4.0 * f64::EPSILON).mul(h);
    for _ in 0..40 {
        let (val, der) = g.at(t);
        let hit = V::and(going, val.eq(zero));
        root = V::select(hit, t, root);
        going = V::and_not(going, hit);
        let neg = val.lt(zero);
        let same = V::or(
            V::and(neg, neg_at_lo),
            V::and_not(V::not(tk, neg), neg_at_lo),
        );
        lo = V::select(V::and(going, same), t, lo);
        hi = V::select(V::and_not(going, same), t, hi);
        let mut next = t.sub(val.div(der));
        let inside = V::and(next.gt(lo), next.lt(hi));
        next = V::select(inside, next, half.mul(lo.add(hi)));
        let done = V::and(going, next.sub(t).abs_cmp().le(tol));
        root = V::select(done, next, root);
        going = V::and_not(going, done);
        t = V::select(going, next, t);
        if V::bits(going) == 0 {
            break;
        }
    }
    V::select(going, t, root)
}

/// Where the cubic Hermite interpolant of x on a step of length `h` from `(x0, v0)` to
/// `(x1, v1)` reaches `target`, as a step fraction in [0, 1]: the starting guess for the
/// step-cutting Newton iteration.
#[inline(always)]
pub(crate) fn hermite_fraction<V: Simd>(start: (V, V), end: (V, V), h: V, target: V) -> V {
    let ((x0, v0), (x1, v1)) = (start, end);
    let tk = h.token();
    let k = |c: f64| V::splat(tk, c);
    let (zero, one, half) = (k(0.0), k(1.0), k(0.5));
    let span = x1.sub(x0);
    let mut th = V::select(
        span.gt(zero),
        target.sub(x0).div(span).clamp(zero, one),
        half,
    );
    let mut going = V::all(tk);
    for _ in 0..3 {
        let (t2, t3) = (th.mul(th), th.mul(th).mul(th));
        let pos = k(2.0)
            .mul(t3)
            .sub(k(3.0).mul(t2))
            .add(one)
            .mul(x0)
            .add(t3.sub(k(2.0).mul(t2)).add(th).mul(h).mul(v0))
            .add(k(-2.0).mul(t3).add(k(3.0).mul(t2)).mul(x1))
            .add(t3.sub(t2).mul(h).mul(v1));
        let dpos = k(6.0)
            .mul(t2)
            .sub(k(6.0).mul(th))
            .mul(x0)
            .add(k(3.0).mul(t2).sub(k(4.0).mul(th)).add(one).mul(h).mul(v0))
            .add(k(-6.0).mul(t2).add(k(6.0).mul(th)).mul(x1))
            .add(k(3.0).mul(t2).sub(k(2.0).mul(th)).mul(h).mul(v1));
        going = V::and_not(going, dpos.le(zero));
        if V::bits(going) == 0 {
            break;
        }
        let next = th.sub(pos.sub(target).div(dpos)).clamp(zero, one);
        th = V::select(going, next, th);
    }
    th
}

/// Time into a step of length `h` from `(x, v, a)` at which the RK4 solution of `f` reaches
/// `target`; `(x1, v1)` is the step's end.
#[inline(always)]
pub(crate) fn locate_x<V: Simd, F: Field<V>>(
    f: F,
    start: (V, V, V),
    end: (V, V),
    h: V,
    target: V,
) -> V {
    let (x, v, _) = start;
    let guess = h.mul(hermite_fraction((x, v), end, h, target));
    let reach = Reach { f, start, target };
    root_in_step(&reach, x.sub(target), h, guess)
}

/// Peak speed inside a step of length `h` from speed `v0` where the acceleration changes sign
/// from `a0 > 0` to `a1 < 0` (quadratic model); 0 where it does not.
#[inline(always)]
pub(crate) fn peak<V: Simd>(v0: V, a0: V, a1: V, h: V) -> V {
    let tk = h.token();
    let (zero, half) = (V::splat(tk, 0.0), V::splat(tk, 0.5));
    let turns = V::and(a0.gt(zero), a1.lt(zero));
    if V::bits(turns) == 0 {
        return zero; // the common case, without the division
    }
    let tau = a0.mul(h).div(a0.sub(a1));
    V::select(turns, v0.add(half.mul(a0).mul(tau)), zero)
}

/// A step cut at the end of thrust.
#[derive(Clone, Copy)]
pub(crate) struct Cut<V> {
    /// The cut step's length.
    pub hs: V,
    /// Position and speed at the cut (x is L_a to rounding).
    pub xe: V,
    pub ve: V,
    /// Acceleration and traction at x = L_a, speed `ve`.
    pub ae: V,
    pub ft: V,
    /// The speed peak inside the cut step ([`peak`]).
    pub pk: V,
}

/// The step of length `h` from `(x, v, a)` to `(x1, v1)`, which crosses `la`, cut at the
/// crossing: the Hermite guess, the Newton iteration on the step length, the state there.
#[inline(always)]
pub(crate) fn cut_at<V: Simd>(
    ode: Ode<V>,
    traction: Traction<V>,
    start: (V, V, V),
    end: (V, V),
    h: V,
    la: V,
) -> Cut<V> {
    let hs = locate_x(ode, start, end, h, la);
    let (x, v, a) = start;
    let (xe, ve) = rk4(ode, x, v, a, step_lengths(hs));
    let pe = ode.pressure(la);
    let ae = ode.accel_from(pe, ve);
    Cut {
        hs,
        xe,
        ve,
        ae,
        ft: traction.at(pe, ae),
        pk: peak(v, a, ae, hs),
    }
}
