//! Samplers: the design point at index `j` is a pure function of (sampler, seed, `j`).
//!
//! Nothing here holds an O(N) table, so any slice of a sweep can be computed on its own (by
//! another thread, another process, another machine) and still agree with the whole.
//!
//! - **Grid** ([`Grid`]): a mixed-radix counter. With `n_v` levels for variable `v`, index `j`
//!   has digits `d_v` (the last variable, `piston_radius_m`, varies fastest) and variable `v`
//!   takes `lo + (hi - lo) d_v / (n_v - 1)`: the end points are included exactly. One level
//!   means the middle of the range.
//! - **Latin hypercube** ([`Lhs`]): `N` designs, and for every variable the range is cut into
//!   `N` equal strata with exactly one design in each. Design `j` sits in stratum
//!   `pi_v(j)` of variable `v`, where `pi_v` is a keyed pseudo-random permutation of `0..N`
//!   ([`Permutation`], a cycle-walking Feistel network, addressable by index), and at a
//!   pseudo-random offset inside it: `u = (pi_v(j) + jitter_v(j)) / N`. Because each `pi_v` is a
//!   bijection, the strata of one variable are all hit exactly once.
//!
//! - **Sobol** ([`Sobol`]): a scrambled Sobol sequence (Joe-Kuo direction numbers, Owen
//!   scrambling keyed by the seed); see [`Sobol`] for the construction.
//! - **Table** ([`DesignTable`]): designs made elsewhere, one per row of a CSV or Parquet
//!   file; design `j` is row `j`.
//!
//! Every material and placement of a sweep uses the same sampler, so they see the same design
//! points and compare like for like.

mod batch;
pub(crate) mod perm;
mod sobol;
mod table;

pub use self::sobol::{Sobol, MAX_SOBOL_SAMPLES};
pub use perm::Permutation;
pub use table::{DesignTable, DESIGN_ID};

use crate::model::{Bounds, Range, Var};
use perm::{mix64, splitmix};

/// 2^-53: turns the top 53 bits of a hash into a number in [0, 1).
const UNIT: f64 = 1.0 / (1u64 << 53) as f64;

/// The multiplier of the jitter hash.
const JITTER_MUL: u64 = 0xd1b5_4a32_d192_ed03;

/// A mixed-radix grid with inclusive end points.
///
/// ```
/// use trainsweep::sample::Grid;
/// use trainsweep::Bounds;
/// let g = Grid::new([1, 1, 3, 1, 1, 2], &Bounds::default());
/// assert_eq!(g.len(), 6);
/// assert_eq!(g.point(0)[2], 70_000.0);
/// assert_eq!(g.point(5)[2], 200_000.0);
/// assert_eq!(g.point(1)[5], 0.04); // the last variable varies fastest
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    levels: [u64; 6],
    ranges: [Range; 6],
    len: u64,
}

impl Grid {
    /// A grid with `levels[v]` levels (each at least 1) of variable `Var::ALL[v]` over `bounds`.
    ///
    /// # Panics
    /// When a level count is 0 or the product overflows `u64` (the sweep spec refuses both first).
    pub fn new(levels: [u64; 6], bounds: &Bounds) -> Self {
        assert!(
            levels.iter().all(|&n| n >= 1),
            "every variable needs a level"
        );
        let len = levels
            .iter()
            .try_fold(1u64, |acc, &n| acc.checked_mul(n))
            .expect("the grid size fits in u64");
        Grid {
            levels,
            ranges: Var::ALL.map(|v| bounds.get(v)),
            len,
        }
    }

    /// The number of design points.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Always false: every variable has at least one level.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Levels per variable.
    pub fn levels(&self) -> [u64; 6] {
        self.levels
    }

    /// The design point at index `j < len`, in [`Var::ALL`] order.
    #[inline]
    pub fn point(&self, j: u64) -> [f64; 6] {
        debug_assert!(j < self.len);
        let mut rest = j;
        let mut x = [0.0; 6];
        for v in (0..6).rev() {
            let n = self.levels[v];
            let d = rest % n;
            rest /= n;
            x[v] = level(self.ranges[v], d, n);
        }
        x
    }
}

/// Level `d` of `n` over `r`, end points exact.
#[inline(always)]
fn level(r: Range, d: u64, n: u64) -> f64 {
    if n == 1 {
        0.5 * (r.lo + r.hi)
    } else if d + 1 == n {
        r.hi
    } else {
        r.lo + (r.hi - r.lo) * (d as f64 / (n - 1) as f64)
    }
}

/// The smallest jitter inside a stratum (and one minus the largest), so that rounding never
/// moves a point into the next stratum.
const JITTER_GUARD: f64 = 1.0 / (1u64 << 20) as f64;

/// A Latin hypercube of `n` designs: one design per stratum per variable.
///
/// ```
/// use trainsweep::sample::Lhs;
/// use trainsweep::Bounds;
/// let lhs = Lhs::new(100, 7, &Bounds::default());
/// // the tank lengths fall one in each of the 100 strata of 0.2 ..= 0.3 m
/// let mut strata: Vec<u64> =
///     (0..100).map(|j| ((lhs.point(j)[0] - 0.2) / 0.1 * 100.0) as u64).collect();
/// strata.sort();
/// assert_eq!(strata, (0..100).collect::<Vec<_>>());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Lhs {
    n: u64,
    seed: u64,
    perms: [Permutation; 6],
    jitter_keys: [u64; 6],
    ranges: [Range; 6],
}

impl Lhs {
    /// `n >= 1` designs over `bounds`, shuffled by `seed`.
    pub fn new(n: u64, seed: u64, bounds: &Bounds) -> Self {
        assert!(n >= 1, "a Latin hypercube needs at least one design");
        let base = mix64(seed ^ 0x5452_4149_4e53_5745); // "TRAINSWE"
        Lhs {
            n,
            seed,
            perms: std::array::from_fn(|v| Permutation::new(n, splitmix(base, 2 * v as u64))),
            jitter_keys: std::array::from_fn(|v| splitmix(base, 2 * v as u64 + 1)),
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

    /// The stratum (`0..n`) of design `j` for variable index `v`.
    #[inline]
    pub fn stratum(&self, v: usize, j: u64) -> u64 {
        self.perms[v].apply(j)
    }

    /// Design `j < n` in the unit cube `[0, 1)^6`.
    #[inline]
    pub fn unit(&self, j: u64) -> [f64; 6] {
        debug_assert!(j < self.n);
        let inv_n = 1.0 / self.n as f64;
        std::array::from_fn(|v| {
            let s = self.perms[v].apply(j);
            let h = (j ^ self.jitter_keys[v]).wrapping_mul(JITTER_MUL);
            let jitter = ((h >> 11) as f64 * UNIT).clamp(JITTER_GUARD, 1.0 - JITTER_GUARD);
            (s as f64 + jitter) * inv_n
        })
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

/// Any sampler, behind one call. (The hypercube and the Sobol sequence are boxed: they carry
/// six permutations or 6 x 32 direction numbers.)
#[derive(Debug, Clone, PartialEq)]
pub enum Sampler {
    /// Every combination of each variable's levels (`sampler = "grid"`).
    Grid(Grid),
    /// A Latin hypercube (`sampler = "lhs"`).
    Lhs(Box<Lhs>),
    /// A scrambled Sobol sequence (`sampler = "sobol"`).
    Sobol(Box<Sobol>),
    /// The user's own designs from a CSV table (`sampler = "table"`).
    Table(std::sync::Arc<DesignTable>),
}

impl Sampler {
    /// The number of design points.
    pub fn len(&self) -> u64 {
        match self {
            Sampler::Grid(g) => g.len(),
            Sampler::Lhs(l) => l.len(),
            Sampler::Sobol(s) => s.len(),
            Sampler::Table(t) => t.len(),
        }
    }

    /// Always false.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The design point at index `j`, in [`Var::ALL`] order.
    #[inline]
    pub fn point(&self, j: u64) -> [f64; 6] {
        match self {
            Sampler::Grid(g) => g.point(j),
            Sampler::Lhs(l) => l.point(j),
            Sampler::Sobol(s) => s.point(j),
            Sampler::Table(t) => t.point(j),
        }
    }

    /// `grid`, `lhs`, `sobol` or `table`.
    pub fn name(&self) -> &'static str {
        match self {
            Sampler::Grid(_) => "grid",
            Sampler::Lhs(_) => "lhs",
            Sampler::Sobol(_) => "sobol",
            Sampler::Table(_) => "table",
        }
    }

    /// The `design_id` of design `j`: only a table with that column has one.
    #[inline]
    pub fn design_id(&self, j: u64) -> Option<i64> {
        match self {
            Sampler::Table(t) => t.design_id(j),
            _ => None,
        }
    }

    /// Whether the rows carry a `design_id`.
    pub fn has_design_id(&self) -> bool {
        matches!(self, Sampler::Table(t) if t.has_design_id())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_visits_every_level_combination_once_with_exact_end_points() {
        let b = Bounds::default();
        let g = Grid::new([2, 3, 1, 1, 4, 2], &b);
        assert_eq!(g.len(), 48);
        let mut pts: Vec<[f64; 6]> = (0..g.len()).map(|j| g.point(j)).collect();
        pts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        pts.dedup();
        assert_eq!(pts.len(), 48);
        let first = g.point(0);
        let last = g.point(47);
        assert_eq!(first[0], 0.2);
        assert_eq!(last[0], 0.3);
        assert_eq!(first[4], 0.1);
        assert_eq!(last[4], 0.5);
        assert_eq!(first[2], 135_000.0); // one level: the middle
    }

    #[test]
    fn a_latin_hypercube_has_one_design_per_stratum_for_every_variable() {
        let b = Bounds::default();
        for n in [1u64, 2, 3, 17, 1000, 4099] {
            let lhs = Lhs::new(n, 3, &b);
            for v in 0..6 {
                let mut hit = vec![false; n as usize];
                for j in 0..n {
                    let u = lhs.unit(j)[v];
                    let s = (u * n as f64).floor() as usize;
                    assert!(!hit[s], "n {n}, var {v}: stratum {s} twice");
                    hit[s] = true;
                    assert_eq!(s as u64, lhs.stratum(v, j));
                }
            }
        }
    }

    #[test]
    fn latin_hypercube_points_stay_in_bounds_and_depend_on_the_seed() {
        let b = Bounds::default();
        let a = Lhs::new(500, 1, &b);
        let c = Lhs::new(500, 2, &b);
        for j in 0..500 {
            let x = a.point(j);
            for (v, var) in Var::ALL.into_iter().enumerate() {
                assert!(b.get(var).contains(x[v]), "{} = {}", var.name(), x[v]);
            }
            assert_eq!(x, Lhs::new(500, 1, &b).point(j));
        }
        assert_ne!(a.point(0), c.point(0));
    }

    #[test]
    fn the_variables_of_a_latin_hypercube_are_not_correlated() {
        let n = 20_000;
        let lhs = Lhs::new(n, 11, &Bounds::default());
        let us: Vec<[f64; 6]> = (0..n).map(|j| lhs.unit(j)).collect();
        for a in 0..6 {
            for b in (a + 1)..6 {
                let r: f64 =
                    us.iter().map(|u| (u[a] - 0.5) * (u[b] - 0.5)).sum::<f64>() / n as f64 * 12.0;
                assert!(r.abs() < 0.05, "vars {a}, {b}: correlation {r}");
            }
        }
    }
}
