//! The equations of motion, written once over a lane type ([`Simd`]): `f64` for one design
//! (the scalar kernel and the recorder), a vector or several vectors of designs for the batch
//! kernel. Every path runs these functions, so every path computes the same bits.
//!
//! ```text
//! thrust:  a = q / (b + x) - s - kk v^2       q = P0 V0 / (m + m_w),  b = V0 / (A_p G),
//!                                             s = (A_p G P_atm + c) / (m + m_w),  kk = k / (m + m_w)
//! traction F_t = (m + m_w) q / (b + x) - A_p G P_atm - m_w a
//! coast:   a = -(kc v^2 + cc)                 kc = k / m,  cc = c / m
//! ```
//!
//! (`(m + m_w) q / (b + x)` is A_p G P(x), the drive force: the pressure term of Eq. 21 with its
//! constants folded, see [`super::Train`].) The step is classical RK4 ([`rk4`]).

use super::simd::Simd;

/// An acceleration field x'' = f(x, x') for [`rk4`].
pub(crate) trait Field<V: Simd>: Copy {
    fn accel(self, x: V, v: V) -> V;
}

/// The thrust stage's equation of motion (per-design constants, one per lane).
#[derive(Clone, Copy)]
pub(crate) struct Ode<V> {
    pub q: V,
    pub b: V,
    pub s: V,
    pub kk: V,
}

impl<V: Simd> Ode<V> {
    /// The pressure term `q / (b + x)` (m/s^2).
    #[inline(always)]
    pub fn pressure(self, x: V) -> V {
        self.q.div(self.b.add(x))
    }

    /// The acceleration from the pressure term `p` at the same point.
    #[inline(always)]
    pub fn accel_from(self, p: V, v: V) -> V {
        p.sub(self.s).sub(self.kk.mul(v).mul(v))
    }

    /// One RK4 step of length `h` (with `h2 = 0.5 h`, `h6 = h / 6`) and the pressure term at
    /// its end, which the caller shares between the acceleration and the traction there.
    #[inline(always)]
    pub fn rk4_with(self, x: V, v: V, a: V, h: (V, V, V)) -> (V, V, V) {
        let (xe, ve) = rk4(self, x, v, a, h);
        (xe, ve, self.pressure(xe))
    }
}

impl<V: Simd> Field<V> for Ode<V> {
    #[inline(always)]
    fn accel(self, x: V, v: V) -> V {
        self.accel_from(self.pressure(x), v)
    }
}

/// The traction law: F_t = A_p G (P - P_atm) - m_w a, from the pressure term `p`.
#[derive(Clone, Copy)]
pub(crate) struct Traction<V> {
    /// m + m_w (kg).
    pub big_m: V,
    /// A_p G P_atm (N).
    pub apg_patm: V,
    /// m_w (kg).
    pub mw: V,
}

impl<V: Simd> Traction<V> {
    /// The traction (N) where the pressure term is `p` and the acceleration `a`.
    #[inline(always)]
    pub fn at(self, p: V, a: V) -> V {
        self.big_m.mul(p).sub(self.apg_patm).sub(self.mw.mul(a))
    }
}

/// The coast stage's equation of motion.
#[derive(Clone, Copy)]
pub(crate) struct CoastOde<V> {
    pub kc: V,
    pub cc: V,
}

impl<V: Simd> Field<V> for CoastOde<V> {
    #[inline(always)]
    fn accel(self, _x: V, v: V) -> V {
        // -0 - y is -y for every y, zeros included.
        V::splat(v.token(), -0.0).sub(self.kc.mul(v).mul(v).add(self.cc))
    }
}

/// `(h, 0.5 h, h / 6)`: a step length as [`rk4`] takes it.
#[inline(always)]
pub(crate) fn step_lengths<V: Simd>(h: V) -> (V, V, V) {
    let tk = h.token();
    (h, V::splat(tk, 0.5).mul(h), h.div(V::splat(tk, 6.0)))
}

/// One classical RK4 step of x'' = f(x, x') from `(x, v)`, given f there (`a`), with the step
/// lengths `(h, 0.5 h, h / 6)`: the end `(x, v)`.
#[inline(always)]
pub(crate) fn rk4<V: Simd, F: Field<V>>(f: F, x: V, v: V, a: V, (h, h2, h6): (V, V, V)) -> (V, V) {
    let two = V::splat(h.token(), 2.0);
    let v2 = v.add(h2.mul(a));
    let a2 = f.accel(x.add(h2.mul(v)), v2);
    let v3 = v.add(h2.mul(a2));
    let a3 = f.accel(x.add(h2.mul(v2)), v3);
    let v4 = v.add(h.mul(a3));
    let a4 = f.accel(x.add(h.mul(v3)), v4);
    let xe = x.add(h6.mul(v.add(two.mul(v2)).add(two.mul(v3)).add(v4)));
    let ve = v.add(h6.mul(a.add(two.mul(a2)).add(two.mul(a3)).add(a4)));
    (xe, ve)
}
