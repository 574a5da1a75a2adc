//! The screen of [`super::screen`] on a block of design points at once, in the kernel's lanes.
//!
//! `super::screen::screen` is the readable reference (kept for the tests): it builds each placement's
//! [`Derived`](crate::model::Derived) and the kernel's start line. Here the same quantities
//! come from the six columns of a block with exactly the operations of `Derived::new`,
//! `Derived::placed`, `Train::new` and `Thrust::start` (the ones the checks need, in the same
//! order, no fused multiply-add: [`Simd`]), `W` design points per vector, and each check is a
//! mask; a point's violations are the sum of its failed checks' bits. So the decisions and the
//! known violations are those of `screen`, bit for bit (a test compares them on every path),
//! and the path is the kernel's ([`KernelPath::best`]).

use super::screen::MAX_PLACEMENTS;
use crate::model::{Constraint, Material, Params, Placement, Var, Violations};
#[cfg(target_arch = "x86_64")]
use crate::sim::simd::{Avx2, Avx2Token, Avx512, Avx512Token, Sse2, Sse2Token};
use crate::sim::simd::{Portable, Simd};
use crate::sim::KernelPath;
use std::f64::consts::PI;

/// What `super::screen::screen` says of a design point.
pub type Known = Option<[Violations; MAX_PLACEMENTS]>;

/// `out[m n + i] = screen(p, x_i, materials[m], placements, dt)` for the design point `x_i` of
/// row `i` of the columns `cols` (one per variable, each `n` long) and each of `materials`, on
/// `path`. What does not depend on the material (the geometry, the volumes, the gear) is
/// computed once for all of them.
pub fn screen_block(
    path: KernelPath,
    p: &Params,
    cols: [&[f64]; 6],
    materials: &[Material],
    placements: &[Placement],
    dt: f64,
    out: &mut [Known],
) {
    let n = cols[0].len();
    assert!(
        cols.iter().all(|c| c.len() == n) && out.len() == n * materials.len(),
        "one column value per point, one verdict per point and material"
    );
    assert!(!materials.is_empty() && materials.len() <= Material::ALL.len());
    assert!(placements.len() <= MAX_PLACEMENTS && !placements.is_empty());
    assert!(path.is_available(), "the {path} path needs a CPU with it");
    let job = Job {
        p,
        cols,
        materials,
        placements,
        dt,
    };
    #[cfg(target_arch = "x86_64")]
    const DETECTED: &str = "is_available detected the instruction set";
    match path {
        KernelPath::Portable => block::<Portable<4>>((), &job, out),
        #[cfg(target_arch = "x86_64")]
        KernelPath::Sse2 => {
            let tk = Sse2Token::detect().expect(DETECTED);
            // SAFETY: `block_sse2` is compiled for SSE2, which the token proves.
            unsafe { block_sse2(tk, &job, out) }
        }
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx2 => {
            let tk = Avx2Token::detect().expect(DETECTED);
            // SAFETY: `block_avx2` is compiled for AVX2, which the token proves.
            unsafe { block_avx2(tk, &job, out) }
        }
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx512 => {
            let tk = Avx512Token::detect().expect(DETECTED);
            // SAFETY: `block_avx512` is compiled for AVX-512F, which the token proves.
            unsafe { block_avx512(tk, &job, out) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("only the portable path is available here"),
    }
}

/// A block to screen.
struct Job<'a> {
    p: &'a Params,
    cols: [&'a [f64]; 6],
    materials: &'a [Material],
    placements: &'a [Placement],
    dt: f64,
}

/// [`block`] compiled for SSE2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
fn block_sse2(tk: Sse2Token, job: &Job<'_>, out: &mut [Known]) {
    block::<Sse2>(tk, job, out)
}

/// [`block`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn block_avx2(tk: Avx2Token, job: &Job<'_>, out: &mut [Known]) {
    block::<Avx2>(tk, job, out)
}

/// [`block`] compiled for AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn block_avx512(tk: Avx512Token, job: &Job<'_>, out: &mut [Known]) {
    block::<Avx512>(tk, job, out)
}

/// The block in vectors of `V::W` points (the tail at width 1).
#[inline(always)]
fn block<V: Simd>(tk: V::Token, job: &Job<'_>, out: &mut [Known]) {
    let n = job.cols[0].len();
    let whole = n / V::W * V::W;
    let wide = Consts::<V>::new(tk, job);
    for at in (0..whole).step_by(V::W) {
        wide.vector(job, at, out);
    }
    let one = Consts::<f64>::new((), job);
    for at in whole..n {
        one.vector(job, at, out);
    }
}

/// The model's constants in lanes.
struct Consts<V: Simd> {
    zero: V,
    two: V,
    /// Each variable's range.
    bounds: [(V, V); 6],
    ratio: V,
    pi: V,
    /// Each material's density times pi (as `Derived::from_physical` multiplies them).
    rho_pi: [V; Material::ALL.len()],
    piston_length_ratio: V,
    piston_density: V,
    mw: V,
    rw: V,
    two_rw: V,
    mu: V,
    g: V,
    /// `0.5 C_d rho_air`, as `Train::new` multiplies them.
    half_cd_rho: V,
    crr: V,
    patm: V,
    tunnel_height: V,
    tunnel_width: V,
    setup_track: V,
    /// Whether the step is positive (`Thrust::start` does not start otherwise).
    dt_ok: V::M,
    /// Each placement's bit, as a number (`Violations::bits`).
    bit: [V; 8],
}

impl<V: Simd> Consts<V> {
    #[inline(always)]
    fn new(tk: V::Token, job: &Job<'_>) -> Self {
        let p = job.p;
        let k = |x: f64| V::splat(tk, x);
        let all = V::all(tk);
        Consts {
            zero: k(0.0),
            two: k(2.0),
            bounds: Var::ALL.map(|v| (k(p.bounds.get(v).lo), k(p.bounds.get(v).hi))),
            ratio: k(p.tube_radius_ratio),
            pi: k(PI),
            rho_pi: std::array::from_fn(|m| {
                let m = job.materials.get(m).copied().unwrap_or(Material::ALL[0]);
                k(p.density_kg_m3.get(m) * PI)
            }),
            piston_length_ratio: k(p.piston_length_ratio),
            piston_density: k(p.piston_density_kg_m3),
            mw: k(p.wheel_mass_kg),
            rw: k(p.wheel_radius_m),
            two_rw: k(2.0 * p.wheel_radius_m),
            mu: k(p.static_friction),
            g: k(p.gravity_m_s2),
            half_cd_rho: k(0.5 * p.drag_coefficient * p.air_density_kg_m3),
            crr: k(p.rolling_resistance),
            patm: k(p.atmospheric_pressure_pa),
            tunnel_height: k(p.tunnel_height_m),
            tunnel_width: k(p.tunnel_width_m),
            setup_track: k(p.setup_track_m),
            dt_ok: if job.dt > 0.0 {
                all
            } else {
                V::and_not(all, all)
            },
            bit: std::array::from_fn(|i| k(f64::from(1u8 << i))),
        }
    }

    /// `bit(c)` where `m` is set, else 0.
    #[inline(always)]
    fn flag(&self, m: V::M, c: Constraint) -> V {
        V::select(m, self.bit[c as usize], self.zero)
    }

    /// `f64::max(a, b)` as far as a comparison can tell (NaN gives the other operand).
    #[inline(always)]
    fn max(a: V, b: V) -> V {
        let tk = a.token();
        V::select(V::or(b.gt(a), V::not(tk, a.eq(a))), b, a)
    }

    /// Screens the points `at .. at + W` of the job, for each of its materials `m`, into
    /// `out[m n + at..][..W]`.
    #[inline(always)]
    fn vector(&self, job: &Job<'_>, at: usize, out: &mut [Known]) {
        let tk = self.zero.token();
        let x: [V; 6] = std::array::from_fn(|v| V::load(tk, &job.cols[v][at..]));
        let [lt, r_o, _, rg, stroke, rp] = x;
        let mut out_of_bounds = V::and_not(V::all(tk), V::all(tk));
        for (xv, (lo, hi)) in x.into_iter().zip(self.bounds) {
            out_of_bounds = V::or(out_of_bounds, V::or(xv.lt(lo), xv.gt(hi)));
        }
        // What the materials share: the geometry and its checks.
        let r_i = r_o.div(self.ratio);
        let volume = self.pi.mul(r_i).mul(r_i).mul(lt);
        let piston_length = self.piston_length_ratio.mul(stroke);
        let piston_area = self.pi.mul(rp).mul(rp);
        let piston_mass = self.piston_density.mul(piston_area).mul(piston_length);
        let gear_ratio = rg.div(self.rw);
        let envelope = self.two.mul(r_o);
        let gear_ok = self.rw.sub(rg).gt(self.zero);
        let width_ok = self.tunnel_width.sub(envelope).ge(self.zero);
        let mut geometry_passes = V::and_not(V::all(tk), V::all(tk));
        let mut codes = [self.zero; MAX_PLACEMENTS];
        for (k, &placement) in job.placements.iter().enumerate() {
            let (height, length) = match placement {
                Placement::Behind => (self.two_rw.add(envelope), lt.add(piston_length)),
                Placement::Underneath => (
                    self.two_rw.add(self.two.mul(rp)).add(self.two.mul(r_o)),
                    Self::max(lt, piston_length),
                ),
            };
            let height_ok = self.tunnel_height.sub(height).ge(self.zero);
            let length_ok = self.setup_track.sub(length).ge(self.zero);
            let bounds_ok = V::not(tk, out_of_bounds);
            let fits = V::and(
                V::and(V::and(height_ok, width_ok), V::and(length_ok, gear_ok)),
                bounds_ok,
            );
            geometry_passes = V::or(geometry_passes, fits);
            codes[k] = self
                .flag(V::not(tk, height_ok), Constraint::Height)
                .add(self.flag(V::not(tk, width_ok), Constraint::Width))
                .add(self.flag(V::not(tk, length_ok), Constraint::Length))
                .add(self.flag(V::not(tk, gear_ok), Constraint::Gear))
                .add(self.flag(out_of_bounds, Constraint::Bounds));
        }
        // Each material's mass, start line and traction.
        let n = job.cols[0].len();
        let half = V::splat(tk, 0.5);
        for (m, rho_pi) in self.rho_pi[..job.materials.len()].iter().enumerate() {
            let tube_mass = rho_pi.mul(r_o.mul(r_o).sub(r_i.mul(r_i))).mul(lt);
            let mass = tube_mass.add(piston_mass).add(self.mw);
            let traction_limit = self.mu.mul(mass).mul(self.g).mul(half);
            let traction = self.start_line(x, volume, mass, piston_area, gear_ratio);
            let slips = V::not(tk, traction_limit.sub(traction.1).ge(self.zero));
            let integrate = V::and_not(V::and(geometry_passes, traction.0), slips);
            let integrate = V::bits(integrate);
            let mut code = [[0.0; 8]; MAX_PLACEMENTS];
            let slip = self.flag(slips, Constraint::WheelSlip);
            for (c, v) in code.iter_mut().zip(codes).take(job.placements.len()) {
                v.add(slip).store(&mut c[..]);
            }
            for (i, o) in out[m * n + at..][..V::W].iter_mut().enumerate() {
                *o = (integrate >> i & 1 == 0)
                    .then(|| std::array::from_fn(|k| Violations::from_bits(code[k][i] as u8)));
            }
        }
    }

    /// `sim::start_line` from the derived quantities it needs: whether the train starts, and
    /// the traction at the start line, by the operations of `Train::new` and `Thrust::start`.
    #[inline(always)]
    fn start_line(&self, x: [V; 6], volume: V, mass: V, area: V, gear_ratio: V) -> (V::M, V) {
        let tk = self.zero.token();
        let (p0, stroke) = (x[2], x[4]);
        let frontal = self.pi.mul(x[1]).mul(x[1]);
        let big_m = mass.add(self.mw);
        let apg = area.mul(gear_ratio);
        let k = self.half_cd_rho.mul(frontal);
        let c = self.crr.mul(mass).mul(self.g);
        let q = p0.add(self.patm).mul(volume).div(big_m);
        let b = volume.div(apg);
        let s = apg.mul(self.patm).add(c).div(big_m);
        let kk = k.div(big_m);
        let la = stroke.div(gear_ratio);
        let f_rest = apg.mul(p0).sub(c);
        let apg_patm = apg.mul(self.patm);
        // Train::is_finite.
        let mut finite = V::and(
            big_m.gt(self.zero),
            V::and(b.gt(self.zero), la.gt(self.zero)),
        );
        for v in [q, b, s, kk, k.div(mass), c.div(mass), la, f_rest] {
            finite = V::and(finite, v.finite());
        }
        let p_rest = q.div(b.add(self.zero));
        let a_rest = p_rest.sub(s).sub(kk.mul(self.zero).mul(self.zero));
        let starts = V::and(V::and(f_rest.gt(self.zero), finite), self.dt_ok);
        let drive = big_m.mul(p_rest).sub(apg_patm);
        let moving = drive.sub(self.mw.mul(a_rest));
        let still = drive.sub(self.mw.mul(self.zero));
        let still = V::select(still.finite(), Self::max(still, self.zero), self.zero);
        let _ = tk;
        (starts, V::select(starts, moving, still))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Bounds;
    use crate::sample::Lhs;
    use crate::sweep::screen::screen;

    #[test]
    fn a_block_is_screened_as_each_point_alone_on_every_path() {
        let p = Params::default();
        let n = 4003;
        let lhs = Lhs::new(n as u64, 13, &Bounds::default());
        let mut cols: [Vec<f64>; 6] = std::array::from_fn(|_| vec![0.0; n]);
        for j in 0..n {
            let mut x = lhs.point(j as u64);
            if j % 5 == 0 {
                // Some beyond the Table 2 box, for the bounds check.
                x[j % 6] *= if j % 2 == 0 { 1.3 } else { 0.7 };
            }
            if j % 97 == 0 {
                x[j % 6] = [0.0, f64::NAN, -1.0, f64::INFINITY][j % 4];
            }
            for v in 0..6 {
                cols[v][j] = x[v];
            }
        }
        let placements: [&[Placement]; 3] = [
            &Placement::ALL,
            &[Placement::Underneath],
            &[Placement::Underneath, Placement::Behind],
        ];
        let materials: [&[Material]; 3] = [
            &Material::ALL,
            &[Material::Copper],
            &[Material::Pvc, Material::Titanium, Material::Acrylic],
        ];
        for path in KernelPath::available() {
            for ms in materials {
                for pl in placements {
                    let mut out = vec![None; n * ms.len()];
                    let c = cols.each_ref().map(|c| &c[..]);
                    screen_block(path, &p, c, ms, pl, 0.001, &mut out);
                    for (o, (m, j)) in out
                        .iter()
                        .zip(ms.iter().flat_map(|&m| (0..n).map(move |j| (m, j))))
                    {
                        let x = std::array::from_fn(|v| cols[v][j]);
                        assert_eq!(*o, screen(&p, x, m, pl, 0.001), "{path} {m:?} {pl:?} {x:?}");
                    }
                }
            }
        }
    }
}
