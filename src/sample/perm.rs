//! An index-addressable pseudo-random permutation of `0..n`, for any `n >= 1`, in O(1) memory.
//!
//! A balanced Feistel network on `2k` bits is a bijection of `0..4^k` whatever its round
//! function: each round maps `(l, r)` to `(r, l ^ f(r))`, which is undone by
//! `(l, r) = (r' ^ f(l'), l')`. We take the smallest `4^k >= n` (so the domain is below `4n`)
//! and *cycle-walk*: apply the network again until the value lands in `0..n`. Walking stays on
//! the cycle of the starting point, so it always ends, and it restricts the bijection of
//! `0..4^k` to a bijection of `0..n` (on average fewer than 4 passes, usually 1 or 2).
//!
//! The round function is a multiplicative hash: the top bits of `(r ^ key_round) * C` for an
//! odd 64-bit constant `C`, one multiplication per round. Four rounds of it with independent
//! keys are plenty for a sampler (we need "looks shuffled", not cryptography), and keep the
//! sampler a small share of a sweep's time.

/// Rounds of the Feistel network.
pub(super) const ROUNDS: usize = 4;

/// The splitmix64 finaliser: a fast, well-mixing 64-bit hash.
#[inline(always)]
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Multiplicative hashing: the top `bits` bits of `x * C` (`1 <= bits <= 32`).
#[inline(always)]
pub(crate) fn top_bits(x: u64, bits: u32) -> u64 {
    x.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> (64 - bits)
}

/// The splitmix64 step: the `i`-th value of the stream seeded by `seed`.
#[inline(always)]
pub(crate) fn splitmix(seed: u64, i: u64) -> u64 {
    mix64(seed.wrapping_add(i.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15)))
}

/// A keyed pseudo-random permutation of `0..n`: [`Permutation::apply`] maps an index to its
/// image without any table.
///
/// ```
/// use trainsweep::sample::Permutation;
/// let p = Permutation::new(10, 42);
/// let mut seen: Vec<u64> = (0..10).map(|i| p.apply(i)).collect();
/// seen.sort();
/// assert_eq!(seen, (0..10).collect::<Vec<_>>());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Permutation {
    pub(super) n: u64,
    pub(super) half_bits: u32,
    pub(super) mask: u64,
    pub(super) keys: [u64; ROUNDS],
}

impl Permutation {
    /// The permutation of `0..n` (`n >= 1`) selected by `key`.
    pub fn new(n: u64, key: u64) -> Self {
        assert!(n >= 1, "a permutation needs at least one element");
        let bits = 64 - (n - 1).leading_zeros(); // bits needed for n - 1
        let half_bits = bits.div_ceil(2).max(1);
        let mut keys = [0; ROUNDS];
        for (i, k) in keys.iter_mut().enumerate() {
            *k = splitmix(key, i as u64);
        }
        Permutation {
            n,
            half_bits,
            mask: (1u64 << half_bits) - 1,
            keys,
        }
    }

    /// The number of elements.
    pub fn len(&self) -> u64 {
        self.n
    }

    /// Always false: a permutation has at least one element.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The image of `i` (`i < n`).
    #[inline]
    pub fn apply(&self, i: u64) -> u64 {
        debug_assert!(i < self.n, "index {i} outside 0..{}", self.n);
        if self.n == 1 {
            return 0;
        }
        let mut x = i;
        loop {
            x = self.network(x);
            if x < self.n {
                return x;
            }
        }
    }

    #[inline(always)]
    fn network(&self, x: u64) -> u64 {
        let (mut l, mut r) = (x >> self.half_bits, x & self.mask);
        for k in self.keys {
            let t = l ^ top_bits(r ^ k, self.half_bits);
            l = r;
            r = t;
        }
        (l << self.half_bits) | r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_size_up_to_a_few_hundred_is_a_bijection() {
        for n in 1..300u64 {
            let p = Permutation::new(n, n * 7 + 1);
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let j = p.apply(i) as usize;
                assert!(!seen[j], "n = {n}: {j} hit twice");
                seen[j] = true;
            }
        }
    }

    #[test]
    fn a_large_permutation_is_a_bijection_and_not_the_identity() {
        let n = 100_003;
        let p = Permutation::new(n, 9);
        let mut seen = vec![false; n as usize];
        let mut fixed = 0;
        for i in 0..n {
            let j = p.apply(i);
            fixed += u64::from(i == j);
            assert!(!std::mem::replace(&mut seen[j as usize], true));
        }
        assert!(fixed < 10, "{fixed} fixed points");
    }

    #[test]
    fn different_keys_give_different_permutations() {
        let a = Permutation::new(1000, 1);
        let b = Permutation::new(1000, 2);
        let same = (0..1000).filter(|&i| a.apply(i) == b.apply(i)).count();
        assert!(same < 10, "{same}");
    }
}
