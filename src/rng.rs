//! The crate's one pseudo-random generator: SplitMix64 (Steele, Lea & Flood 2014) —
//! deterministic, seedable, dependency-free. It seeds reproducible start vectors of the
//! eigensolvers and the random normal imperfection of a load path (MODEL.md §6); nothing here
//! needs statistical quality beyond "not aligned with any structure of the mesh".

/// SplitMix64: the state advances by the golden-ratio increment, each output is a bijective
/// mix of the state.
#[derive(Clone, Debug)]
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator whose first output mixes `seed + γ` (any seed is fine, 0 included).
    pub(crate) fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }

    /// Uniform in [−1, 1) on a grid of 2⁻⁵².
    pub(crate) fn symmetric(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// `n` values uniform in [−1, 1) from a generator seeded with `seed`.
    pub(crate) fn vector(n: usize, seed: u64) -> Vec<f64> {
        let mut r = SplitMix64::new(seed);
        (0..n).map(|_| r.symmetric()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::SplitMix64;

    #[test]
    fn reference_outputs_and_range() {
        // Reference values of SplitMix64 from seed 0 (Vigna's splitmix64.c).
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220A8397B1DCDAF);
        assert_eq!(r.next_u64(), 0x6E789E6AA1B965F4);
        let v = SplitMix64::vector(1000, 7);
        assert!(v.iter().all(|x| (-1.0..1.0).contains(x)));
        assert_eq!(v, SplitMix64::vector(1000, 7));
    }
}
