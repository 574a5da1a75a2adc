//! Many design points at once: [`Sampler::points`].
//!
//! A screened sweep (`keep = "feasible"`) spends most of its time sampling, because most design
//! points are rejected before their run. The Latin hypercube's six permutations are integer
//! Feistel networks with cycle walking: a data-dependent loop per variable, whose exits a CPU
//! cannot predict. On a CPU with AVX-512 (F and DQ) eight points go through each network side by
//! side in 64-bit integer lanes, walking the cycles through masks, and the jitter and scaling
//! run in f64 lanes with the same operations as [`Lhs::point`]: the results are bit-identical
//! (a test compares every coordinate). Elsewhere, and for the other samplers, it is one
//! [`Sampler::point`] after another.

use super::{Lhs, Sampler};

impl Sampler {
    /// `out[i] = self.point(js[i])` for every `i` (same length).
    pub fn points(&self, js: &[u64], out: &mut [[f64; 6]]) {
        assert_eq!(js.len(), out.len(), "one output point per index");
        match self {
            Sampler::Lhs(l) => l.points(js, out),
            #[allow(unreachable_patterns)]
            _ => {
                for (o, &j) in out.iter_mut().zip(js) {
                    *o = self.point(j);
                }
            }
        }
    }
}

impl Lhs {
    /// `out[i] = self.point(js[i])` for every `i` (same length).
    pub fn points(&self, js: &[u64], out: &mut [[f64; 6]]) {
        assert_eq!(js.len(), out.len(), "one output point per index");
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
        {
            // SAFETY: the CPU has AVX-512F and DQ.
            unsafe { avx512::points(self, js, out) };
            return;
        }
        for (o, &j) in out.iter_mut().zip(js) {
            *o = self.point(j);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::super::perm::Permutation;
    use super::super::{Lhs, JITTER_GUARD, JITTER_MUL, UNIT};
    use std::arch::x86_64::*;

    /// The multiplier of `perm::top_bits`.
    const TOP_MUL: u64 = 0x9e37_79b9_7f4a_7c15;

    #[inline(always)]
    unsafe fn splat(x: u64) -> __m512i {
        _mm512_set1_epi64(x as i64)
    }

    /// One Feistel network of `p` on eight values.
    #[inline(always)]
    unsafe fn network(p: &Permutation, x: __m512i) -> __m512i {
        let half = splat(u64::from(p.half_bits));
        let low = splat(64 - u64::from(p.half_bits));
        let mask = splat(p.mask);
        let mul = splat(TOP_MUL);
        let (mut l, mut r) = (_mm512_srlv_epi64(x, half), _mm512_and_si512(x, mask));
        for k in p.keys {
            let top =
                _mm512_srlv_epi64(_mm512_mullo_epi64(_mm512_xor_si512(r, splat(k)), mul), low);
            let t = _mm512_xor_si512(l, top);
            l = r;
            r = t;
        }
        _mm512_or_si512(_mm512_sllv_epi64(l, half), r)
    }

    /// `Permutation::apply` of all six permutations on eight indices. The six networks are
    /// independent chains of 64-bit multiplies (whose latency is long), so they are stepped
    /// together; cycle walking goes on, through masks, for the lanes still outside 0..n.
    #[inline(always)]
    unsafe fn apply_all(perms: &[Permutation; 6], j: __m512i) -> [__m512i; 6] {
        let mut x = [j; 6];
        let mut todo: [__mmask8; 6] = perms.map(|p| if p.n == 1 { 0 } else { 0xff });
        while todo.iter().any(|&t| t != 0) {
            for v in 0..6 {
                if todo[v] != 0 {
                    let p = &perms[v];
                    x[v] = _mm512_mask_blend_epi64(todo[v], x[v], network(p, x[v]));
                    todo[v] &= _mm512_cmpge_epu64_mask(x[v], splat(p.n));
                }
            }
        }
        for v in 0..6 {
            if perms[v].n == 1 {
                x[v] = _mm512_setzero_si512();
            }
        }
        x
    }

    /// Eight points `js[..8]` into `out[..8]`.
    #[inline(always)]
    unsafe fn eight(l: &Lhs, js: &[u64], out: &mut [[f64; 6]]) {
        let j = _mm512_loadu_si512(js.as_ptr().cast());
        let inv_n = _mm512_set1_pd(1.0 / l.n as f64);
        let (guard_lo, guard_hi) = (
            _mm512_set1_pd(JITTER_GUARD),
            _mm512_set1_pd(1.0 - JITTER_GUARD),
        );
        let strata = apply_all(&l.perms, j);
        let mut cols = [[0.0f64; 8]; 6];
        for (v, col) in cols.iter_mut().enumerate() {
            let s = strata[v];
            let h = _mm512_mullo_epi64(
                _mm512_xor_si512(j, splat(l.jitter_keys[v])),
                splat(JITTER_MUL),
            );
            let raw = _mm512_mul_pd(
                _mm512_cvtepu64_pd(_mm512_srli_epi64::<11>(h)),
                _mm512_set1_pd(UNIT),
            );
            // f64::clamp on values that are never NaN.
            let jitter = _mm512_min_pd(_mm512_max_pd(raw, guard_lo), guard_hi);
            let u = _mm512_mul_pd(_mm512_add_pd(_mm512_cvtepu64_pd(s), jitter), inv_n);
            let r = l.ranges[v];
            let (lo, hi) = (_mm512_set1_pd(r.lo), _mm512_set1_pd(r.hi));
            let x = _mm512_add_pd(lo, _mm512_mul_pd(_mm512_sub_pd(hi, lo), u));
            _mm512_storeu_pd(col.as_mut_ptr(), x);
        }
        for (i, o) in out[..8].iter_mut().enumerate() {
            *o = std::array::from_fn(|v| cols[v][i]);
        }
    }

    /// [`Lhs::points`] in lanes of eight (the tail one point at a time).
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) unsafe fn points(l: &Lhs, js: &[u64], out: &mut [[f64; 6]]) {
        let whole = js.len() / 8 * 8;
        for (jc, oc) in js[..whole].chunks_exact(8).zip(out.chunks_exact_mut(8)) {
            eight(l, jc, oc);
        }
        for (o, &j) in out[whole..].iter_mut().zip(&js[whole..]) {
            *o = l.point(j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Bounds;

    #[test]
    fn points_in_bulk_are_bit_identical_to_one_at_a_time() {
        let b = Bounds::default();
        // Sizes just above and below powers of two walk the cycles most.
        for (n, seed) in [
            (1u64, 1u64),
            (7, 2),
            (1000, 3),
            (4097, 4),
            (65_535, 5),
            (6_000_000_000, 6),
        ] {
            let lhs = Lhs::new(n, seed, &b);
            let js: Vec<u64> = (0..3001u64).map(|i| (i * 2_654_435_761) % n).collect();
            let mut out = vec![[0.0; 6]; js.len()];
            lhs.points(&js, &mut out);
            for (&j, x) in js.iter().zip(&out) {
                let want = lhs.point(j);
                assert_eq!(x.map(f64::to_bits), want.map(f64::to_bits), "n {n}, j {j}");
            }
        }
    }
}
