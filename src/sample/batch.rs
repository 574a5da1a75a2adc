//! Many design points at once, into columns: [`Sampler::columns`].
//!
//! A screened sweep (`keep = "feasible"`) spends much of its time sampling, because most design
//! points are rejected before their run. The Latin hypercube's six permutations are integer
//! Feistel networks with cycle walking: a data-dependent loop per variable, whose exits a CPU
//! cannot predict. Here `W` points go through each network side by side in the 64-bit integer
//! lanes of the kernel's vector types ([`Bits`]: AVX-512 8 lanes, AVX2 4, SSE2 2, plain arrays
//! 4), walking the cycles through masks, and the jitter and scaling run in the same lanes as
//! f64 with the same operations as [`Lhs::point`]: the results are bit-identical on every path
//! (a test compares every coordinate), and the path is the kernel's ([`KernelPath::best`], so
//! `TRAINSWEEP_KERNEL` forces it too). One generic implementation serves every path; the tail
//! of a slice runs it at width 1 (`f64`). The other samplers give one [`Sampler::point`] after
//! another.

use super::perm::{Permutation, ROUNDS};
use super::{Lhs, Sampler, JITTER_GUARD, JITTER_MUL, UNIT};
#[cfg(target_arch = "x86_64")]
use crate::sim::simd::{Avx2, Avx2Token, Avx512, Avx512Token, Sse2, Sse2Token};
use crate::sim::simd::{Bits, Portable};
use crate::sim::KernelPath;

/// Six columns of design points, one per variable in [`crate::model::Var::ALL`] order.
pub type Columns<'a> = [&'a mut [f64]; 6];

impl Sampler {
    /// `cols[v][i] = self.point(js[i])[v]` for every `i` (every column as long as `js`), on the
    /// kernel's path ([`KernelPath::best`]).
    pub fn columns(&self, js: &[u64], cols: Columns<'_>) {
        self.columns_with(KernelPath::best(), js, cols)
    }

    /// [`Sampler::columns`] on `path` (which this CPU must have): the same bits on every path.
    pub fn columns_with(&self, path: KernelPath, js: &[u64], mut cols: Columns<'_>) {
        assert!(
            cols.iter().all(|c| c.len() == js.len()),
            "one output value per index"
        );
        match self {
            Sampler::Lhs(l) => l.columns_with(path, js, cols),
            _ => {
                for (i, &j) in js.iter().enumerate() {
                    for (c, x) in cols.iter_mut().zip(self.point(j)) {
                        c[i] = x;
                    }
                }
            }
        }
    }
}

impl Lhs {
    /// [`Sampler::columns_with`] of the hypercube.
    fn columns_with(&self, path: KernelPath, js: &[u64], cols: Columns<'_>) {
        assert!(path.is_available(), "the {path} path needs a CPU with it");
        #[cfg(target_arch = "x86_64")]
        const DETECTED: &str = "is_available detected the instruction set";
        match path {
            KernelPath::Portable => columns::<Portable<4>>((), self, js, cols),
            #[cfg(target_arch = "x86_64")]
            KernelPath::Sse2 => {
                let tk = Sse2Token::detect().expect(DETECTED);
                // SAFETY: `columns_sse2` is compiled for SSE2, which the token proves.
                unsafe { columns_sse2(tk, self, js, cols) }
            }
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2 => {
                let tk = Avx2Token::detect().expect(DETECTED);
                // SAFETY: `columns_avx2` is compiled for AVX2, which the token proves.
                unsafe { columns_avx2(tk, self, js, cols) }
            }
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => {
                let tk = Avx512Token::detect().expect(DETECTED);
                // SAFETY: `columns_avx512` is compiled for AVX-512F, which the token proves.
                unsafe { columns_avx512(tk, self, js, cols) }
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => unreachable!("only the portable path is available here"),
        }
    }
}

/// [`columns`] compiled for SSE2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
fn columns_sse2(tk: Sse2Token, l: &Lhs, js: &[u64], cols: Columns<'_>) {
    columns::<Sse2>(tk, l, js, cols)
}

/// [`columns`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn columns_avx2(tk: Avx2Token, l: &Lhs, js: &[u64], cols: Columns<'_>) {
    columns::<Avx2>(tk, l, js, cols)
}

/// [`columns`] compiled for AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn columns_avx512(tk: Avx512Token, l: &Lhs, js: &[u64], cols: Columns<'_>) {
    columns::<Avx512>(tk, l, js, cols)
}

/// The hypercube in lanes of `V::W` (the tail at width 1).
#[inline(always)]
fn columns<V: Bits>(tk: V::Token, l: &Lhs, js: &[u64], mut cols: Columns<'_>) {
    let whole = js.len() / V::W * V::W;
    let wide = Consts::<V>::new(tk, l);
    for at in (0..whole).step_by(V::W) {
        wide.vector(&js[at..], &mut cols, at);
    }
    let one = Consts::<f64>::new((), l);
    for at in whole..js.len() {
        one.vector(&js[at..], &mut cols, at);
    }
}

/// One Feistel network's constants, in lanes.
#[derive(Clone, Copy)]
struct Network<V> {
    half: u32,
    /// `64 - half`: the shift that keeps a product's top `half` bits.
    low: u32,
    mask: V,
    keys: [V; ROUNDS],
    /// Each key's share of its round's product (see [`Network::apply`]).
    cross: [V; ROUNDS],
    n: V,
    /// A permutation of one element (no walking: its image is 0).
    single: bool,
}

impl<V: Bits> Network<V> {
    fn new(tk: V::Token, p: &Permutation) -> Self {
        let k = |x: u64| V::splat_u64(tk, x);
        Network {
            half: p.half_bits,
            low: 64 - p.half_bits,
            mask: k(p.mask),
            keys: p.keys.map(k),
            cross: p
                .keys
                .map(|key| k((key >> 32).wrapping_mul(TOP_MUL & 0xffff_ffff))),
            n: k(p.n),
            single: p.n == 1,
        }
    }

    /// `Permutation::network` on each lane. The round's hash is the top bits of
    /// `(r ^ key) * C` (`perm::top_bits`); `r` is below 2^32, so the high half of `r ^ key` is
    /// the key's, and the product is two 32 x 32-bit ones and the key's constant share.
    #[inline(always)]
    fn apply(&self, c_lo: V, c_hi: V, x: V) -> V {
        let (mut l, mut r) = (x.shr(self.half), x.and_u64(self.mask));
        for i in 0..ROUNDS {
            let t = r.xor(self.keys[i]);
            let high = t.mul_u32(c_hi).add_u64(self.cross[i]).shl(32);
            let top = t.mul_u32(c_lo).add_u64(high).shr(self.low);
            (l, r) = (r, l.xor(top));
        }
        l.shl(self.half).or_u64(r)
    }
}

/// The multiplier of `perm::top_bits`.
const TOP_MUL: u64 = 0x9e37_79b9_7f4a_7c15;

/// A hypercube's constants, in lanes.
struct Consts<V> {
    nets: [Network<V>; 6],
    c_lo: V,
    c_hi: V,
    jitter_keys: [V; 6],
    jitter_mul: V,
    unit: V,
    guard: (V, V),
    inv_n: V,
    /// Each variable's `(lo, hi - lo)`.
    ranges: [(V, V); 6],
}

impl<V: Bits> Consts<V> {
    #[inline(always)]
    fn new(tk: V::Token, l: &Lhs) -> Self {
        let k = |x: u64| V::splat_u64(tk, x);
        let f = |x: f64| V::splat(tk, x);
        Consts {
            nets: l.perms.map(|p| Network::new(tk, &p)),
            c_lo: k(TOP_MUL & 0xffff_ffff),
            c_hi: k(TOP_MUL >> 32),
            jitter_keys: l.jitter_keys.map(k),
            jitter_mul: k(JITTER_MUL),
            unit: f(UNIT),
            guard: (f(JITTER_GUARD), f(1.0 - JITTER_GUARD)),
            inv_n: f(1.0 / l.n as f64),
            ranges: l.ranges.map(|r| (f(r.lo), f(r.hi).sub(f(r.lo)))),
        }
    }

    /// `Permutation::apply` of all six permutations on `V::W` indices. The six networks are
    /// independent chains of multiplies, so they are stepped together; cycle walking goes on,
    /// through masks, for the lanes still outside `0..n`. (Each network's lanes are a variable
    /// of their own, not an element of an array indexed in a loop: in memory, LLVM would fold
    /// the masked update into `vmaskmovpd`, microcode on AMD's Zen 1 to 3.)
    #[inline(always)]
    fn strata(&self, j: V) -> [V; 6] {
        let tk = j.token();
        let (all, zero) = (V::all(tk), V::splat_u64(tk, 0));
        let todo = |v: usize| {
            if self.nets[v].single {
                V::and_not(all, all)
            } else {
                all
            }
        };
        let [mut t0, mut t1, mut t2, mut t3, mut t4, mut t5] = std::array::from_fn(todo);
        let [mut x0, mut x1, mut x2, mut x3, mut x4, mut x5] = [j; 6];
        loop {
            let mut walking = self.walk(0, &mut x0, &mut t0);
            walking |= self.walk(1, &mut x1, &mut t1);
            walking |= self.walk(2, &mut x2, &mut t2);
            walking |= self.walk(3, &mut x3, &mut t3);
            walking |= self.walk(4, &mut x4, &mut t4);
            walking |= self.walk(5, &mut x5, &mut t5);
            if !walking {
                break;
            }
        }
        let x = [x0, x1, x2, x3, x4, x5];
        std::array::from_fn(|v| if self.nets[v].single { zero } else { x[v] })
    }

    /// One more pass of network `v` for the lanes `todo` holds; whether there were any.
    #[inline(always)]
    fn walk(&self, v: usize, x: &mut V, todo: &mut V::M) -> bool {
        if V::bits(*todo) == 0 {
            return false;
        }
        let net = &self.nets[v];
        *x = V::select(*todo, net.apply(self.c_lo, self.c_hi, *x), *x);
        *todo = V::and_not(*todo, x.lt_u64(net.n));
        true
    }

    /// Points `js[..W]` into `cols[v][at..at + W]`, with the operations of [`Lhs::unit`] and
    /// [`Lhs::point`].
    #[inline(always)]
    fn vector(&self, js: &[u64], cols: &mut Columns<'_>, at: usize) {
        let j = V::load_u64(self.unit.token(), js);
        let strata = self.strata(j);
        for v in 0..6 {
            let h = j.xor(self.jitter_keys[v]).mul_u64(self.jitter_mul);
            let jitter = h
                .shr(11)
                .to_f64()
                .mul(self.unit)
                .clamp(self.guard.0, self.guard.1);
            let u = strata[v].to_f64().add(jitter).mul(self.inv_n);
            let (lo, width) = self.ranges[v];
            lo.add(width.mul(u)).store(&mut cols[v][at..]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Bounds;

    #[test]
    fn columns_are_bit_identical_to_one_point_at_a_time_on_every_path() {
        let b = Bounds::default();
        // Sizes just above and below powers of two walk the cycles most.
        for (n, seed) in [
            (1u64, 1u64),
            (7, 2),
            (1000, 3),
            (4097, 4),
            (65_535, 5),
            (6_000_000_000, 6),
            (35_000_000_000, 20250),
            ((1 << 62) + 3, 7),
            (u64::MAX, 8),
        ] {
            let lhs = Sampler::Lhs(Box::new(Lhs::new(n, seed, &b)));
            let js: Vec<u64> = (0..3001u64)
                .map(|i| ((i as u128 * 2_654_435_761 * 1_000_003) % n as u128) as u64)
                .collect();
            for path in KernelPath::available() {
                let mut out = vec![vec![0.0; js.len()]; 6];
                let [a, b, c, d, e, f] = &mut out[..] else {
                    unreachable!()
                };
                lhs.columns_with(path, &js, [a, b, c, d, e, f]);
                for (i, &j) in js.iter().enumerate() {
                    let want = lhs.point(j);
                    for v in 0..6 {
                        assert_eq!(
                            out[v][i].to_bits(),
                            want[v].to_bits(),
                            "{path}: n {n}, j {j}"
                        );
                    }
                }
            }
        }
    }
}
