//! A scrambled Sobol sequence, addressable by index.
//!
//! Point `j` of the Sobol sequence in dimension `d` is the XOR of the direction numbers
//! `v_{d,k}` of the bits `k` set in `j`: `x_d(j) = XOR_k b_k(j) v_{d,k}`, read as a binary
//! fraction of 32 bits (Bratley and Fox, ACM TOMS 14, 1988). The direction numbers are Joe and
//! Kuo's "new-joe-kuo-6" set (SIAM J. Sci. Comput. 30, 2008), the set scipy.stats.qmc and SALib
//! use, computed to 32 bits by the `sobol` crate from its bundled parameter file. Dimension 1 is
//! the van der Corput sequence.
//!
//! Each dimension is then Owen-scrambled (Owen, 1995): every bit of `x` is flipped or not by a
//! pseudo-random function of the bits above it. That is a nested uniform permutation of the
//! binary intervals, so every elementary interval keeps its count, and the scrambled points are
//! uniformly distributed on `[0, 1)^6` (unbiased estimates), yet still a (t, m, s)-net for
//! every power of two. The scramble is the hash-based one of Burley (JCGT 9(4), 2020) with
//! the improved Laine-Karras hash, from the `sobol_burley` crate (`parts::owen_scramble_rev`);
//! its key for dimension `d` comes from `seed` and `d`.
//!
//! Consequences for a sweep of `N` designs:
//! - With `N = 2^m` every 1-D projection holds exactly one point in each of the `N` strata of
//!   width `1/N`, like a Latin hypercube, and every 2-D projection is also balanced on every
//!   grid of `2^a x 2^b` boxes with `a + b <= m - t`.
//! - Any `N` works (the first `N` points), but the balance is exact only at powers of two.
//! - The output is a 32-bit binary fraction, so at most `2^32` points are distinct:
//!   [`MAX_SOBOL_SAMPLES`].

use crate::model::{Bounds, Range, Var};

use super::perm::{mix64, splitmix};

/// The most points a Sobol sampler serves: its fractions have 32 bits.
pub const MAX_SOBOL_SAMPLES: u64 = 1 << 32;

/// Bits of each coordinate, and direction numbers per dimension.
const BITS: usize = 32;

/// 2^-32.
const INV_2_32: f64 = 1.0 / 4_294_967_296.0;

/// The Joe-Kuo direction numbers of the first six dimensions, 32 bits deep (computed once).
fn direction_numbers() -> &'static [[u32; BITS]; 6] {
    static DIRS: std::sync::OnceLock<[[u32; BITS]; 6]> = std::sync::OnceLock::new();
    DIRS.get_or_init(|| {
        let params = ::sobol::params::JoeKuoD6::minimal();
        let dirs = ::sobol::Sobol::<u32>::init_direction_vals::<u32>(6, BITS, &params);
        std::array::from_fn(|d| std::array::from_fn(|k| dirs[d][k]))
    })
}

/// A scrambled Sobol sequence of `n` designs over the sweep's bounds.
///
/// ```
/// use trainsweep::sample::Sobol;
/// use trainsweep::Bounds;
/// let s = Sobol::new(64, 7, &Bounds::default());
/// // 64 = 2^6 points: the pressures fall one in each of 64 equal strata of 70 ..= 200 kPa
/// let mut strata: Vec<u64> = (0..64)
///     .map(|j| ((s.point(j)[2] - 70_000.0) / 130_000.0 * 64.0) as u64)
///     .collect();
/// strata.sort();
/// assert_eq!(strata, (0..64).collect::<Vec<_>>());
/// ```
#[derive(Clone, PartialEq)]
pub struct Sobol {
    n: u64,
    seed: u64,
    /// Per dimension and byte of the index, the XOR of the direction numbers of that byte's
    /// set bits: a point is four lookups per dimension instead of one XOR per set bit.
    bytes: Box<[[[u32; 256]; 4]; 6]>,
    scramble: [u32; 6],
    ranges: [Range; 6],
}

impl std::fmt::Debug for Sobol {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sobol")
            .field("n", &self.n)
            .field("seed", &self.seed)
            .field("scramble", &self.scramble)
            .field("ranges", &self.ranges)
            .finish()
    }
}

impl Sobol {
    /// The first `n` points (`1 <= n <= 2^32`) of the sequence scrambled by `seed`, over
    /// `bounds`.
    ///
    /// # Panics
    /// When `n` is 0 or above [`MAX_SOBOL_SAMPLES`] (the sweep spec refuses both first).
    pub fn new(n: u64, seed: u64, bounds: &Bounds) -> Self {
        assert!(
            (1..=MAX_SOBOL_SAMPLES).contains(&n),
            "a Sobol sampler serves 1 ..= 2^32 points, not {n}"
        );
        let base = mix64(seed ^ 0x534f_424f_4c53_4551); // "SOBOLSEQ"
        let dirs = direction_numbers();
        let mut bytes = Box::new([[[0u32; 256]; 4]; 6]);
        for (d, table) in bytes.iter_mut().enumerate() {
            for (b, t) in table.iter_mut().enumerate() {
                for (v, x) in t.iter_mut().enumerate() {
                    *x = (0..8)
                        .filter(|k| v >> k & 1 == 1)
                        .fold(0, |acc, k| acc ^ dirs[d][8 * b + k]);
                }
            }
        }
        Sobol {
            n,
            seed,
            bytes,
            scramble: std::array::from_fn(|d| {
                sobol_burley::parts::hash(splitmix(base, d as u64) as u32)
            }),
            ranges: Var::ALL.map(|v| bounds.get(v)),
        }
    }

    /// The number of designs.
    pub fn len(&self) -> u64 {
        self.n
    }

    /// Always false.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Coordinate `d` of point `j` as a scrambled 32-bit binary fraction (`x / 2^32`).
    #[inline]
    pub fn bits(&self, d: usize, j: u64) -> u32 {
        debug_assert!(j < self.n);
        let t = &self.bytes[d];
        let j = j as u32; // j < 2^32
        let x = t[0][(j & 0xff) as usize]
            ^ t[1][(j >> 8 & 0xff) as usize]
            ^ t[2][(j >> 16 & 0xff) as usize]
            ^ t[3][(j >> 24) as usize];
        sobol_burley::parts::owen_scramble_rev(x.reverse_bits(), self.scramble[d]).reverse_bits()
    }

    /// Design `j < n` in the unit cube: the middle of its 2^-32 cell, so never 0 or 1.
    #[inline]
    pub fn unit(&self, j: u64) -> [f64; 6] {
        std::array::from_fn(|d| (self.bits(d, j) as f64 + 0.5) * INV_2_32)
    }

    /// Design `j < n`, in [`Var::ALL`] order.
    #[inline]
    pub fn point(&self, j: u64) -> [f64; 6] {
        let u = self.unit(j);
        std::array::from_fn(|v| {
            let r = self.ranges[v];
            r.lo + (r.hi - r.lo) * u[v]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unscrambled_direction_numbers_are_joe_and_kuos() {
        // Dimension 1 is van der Corput (v_k = 2^-(k+1)); dimension 2 (s = 1, m_1 = 1) has
        // v_1 = 1/2, v_2 = 3/4.
        let d = direction_numbers();
        assert_eq!(d[0][0], 1 << 31);
        assert_eq!(d[0][1], 1 << 30);
        assert_eq!(d[1][0], 1 << 31);
        assert_eq!(d[1][1], 3 << 30);
        // Dimension 3 (s = 2, a = 1, m = 1, 3): m_3 = 2 a m_2 ^ 4 m_1 ^ m_1 = 6 ^ 4 ^ 1 = 3.
        assert_eq!(d[2][0], 1 << 31);
        assert_eq!(d[2][1], 3 << 30);
        assert_eq!(d[2][2], 3 << 29);
        // v_k = m_k / 2^k with m_k odd: its lowest set bit is 2^-k, so the first 2^m points use
        // a triangular m x m generator matrix with a unit diagonal, which is invertible
        for (dim, v) in d.iter().enumerate() {
            for (k, &x) in v.iter().enumerate() {
                assert_eq!(x.trailing_zeros() as usize, 31 - k, "dim {dim}, k {k}");
            }
        }
    }

    #[test]
    fn power_of_two_counts_hold_one_point_per_stratum_in_every_dimension() {
        let b = Bounds::default();
        for m in [0u32, 1, 3, 8, 12, 16] {
            let n = 1u64 << m;
            for seed in [0u64, 1, 99] {
                let s = Sobol::new(n, seed, &b);
                for d in 0..6 {
                    let mut hit = vec![false; n as usize];
                    for j in 0..n {
                        let u = s.unit(j)[d];
                        let k = (u * n as f64).floor() as usize;
                        assert!(!hit[k], "n {n}, seed {seed}, dim {d}: stratum {k} twice");
                        hit[k] = true;
                    }
                }
            }
        }
    }

    #[test]
    fn power_of_two_counts_balance_every_pair_of_variables_on_coarse_grids() {
        // 2^12 points: each pair, on a 2^a x 2^b grid with a + b = 6, holds 64 points per box.
        // That holds for any pair whose projection is a (t, 12, 2)-net with t <= 6; Joe and
        // Kuo chose their numbers for small t of the 2-D projections, and the scramble keeps it.
        let n = 1u64 << 12;
        let s = Sobol::new(n, 5, &Bounds::default());
        let us: Vec<[f64; 6]> = (0..n).map(|j| s.unit(j)).collect();
        for a in 0..6 {
            for b in (a + 1)..6 {
                for bits_a in [1u32, 3, 5] {
                    let bits_b = 6 - bits_a;
                    let mut count = vec![0u32; 64];
                    for u in &us {
                        let ia = (u[a] * (1u64 << bits_a) as f64) as usize;
                        let ib = (u[b] * (1u64 << bits_b) as f64) as usize;
                        count[(ia << bits_b) | ib] += 1;
                    }
                    assert!(
                        count.iter().all(|&c| c == 64),
                        "dims {a},{b} at {bits_a}x{bits_b}: {count:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn points_stay_in_bounds_are_deterministic_and_depend_on_the_seed() {
        let b = Bounds::default();
        let a = Sobol::new(3000, 1, &b);
        let c = Sobol::new(3000, 2, &b);
        for j in 0..3000 {
            let x = a.point(j);
            for (v, var) in Var::ALL.into_iter().enumerate() {
                assert!(b.get(var).contains(x[v]), "{} = {}", var.name(), x[v]);
            }
            // a point does not depend on how many points the sampler serves
            assert_eq!(x, Sobol::new(1 << 20, 1, &b).point(j));
        }
        assert_ne!(a.point(0), c.point(0));
        let differ = (0..3000).filter(|&j| a.point(j) != c.point(j)).count();
        assert_eq!(differ, 3000);
    }

    #[test]
    fn the_scramble_is_not_the_plain_sequence_and_the_mean_is_a_half() {
        let n = 1u64 << 14;
        let s = Sobol::new(n, 3, &Bounds::default());
        assert_ne!(
            s.bits(0, 0),
            0,
            "point 0 of the plain sequence is the origin"
        );
        for d in 0..6 {
            let mean: f64 = (0..n).map(|j| s.unit(j)[d]).sum::<f64>() / n as f64;
            assert!((mean - 0.5).abs() < 1e-4, "dim {d}: mean {mean}");
        }
    }

    #[test]
    fn the_byte_tables_give_the_xor_of_the_direction_numbers() {
        let s = Sobol::new(MAX_SOBOL_SAMPLES, 8, &Bounds::default());
        let dirs = direction_numbers();
        for j in [
            0u64,
            1,
            2,
            3,
            255,
            256,
            65_535,
            1 << 20,
            123_456_789,
            (1 << 32) - 1,
        ] {
            for (d, dir) in dirs.iter().enumerate() {
                let plain = (0..32)
                    .filter(|k| j >> k & 1 == 1)
                    .fold(0u32, |acc, k| acc ^ dir[k]);
                let want =
                    sobol_burley::parts::owen_scramble_rev(plain.reverse_bits(), s.scramble[d])
                        .reverse_bits();
                assert_eq!(s.bits(d, j), want, "j {j}, dim {d}");
            }
        }
    }

    #[test]
    fn the_largest_index_is_served() {
        let s = Sobol::new(MAX_SOBOL_SAMPLES, 0, &Bounds::default());
        let u = s.unit(MAX_SOBOL_SAMPLES - 1);
        assert!(u.iter().all(|&x| x > 0.0 && x < 1.0), "{u:?}");
    }
}
