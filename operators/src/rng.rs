//! The seeded random numbers of the simulators and filters: SplitMix64 (the `rand_xoshiro`
//! crate's), so the same seed gives the same sequence on every platform and every version,
//! which recordings compared byte for byte need. The distributions on top are ours.

use rand_xoshiro::rand_core::{Rng as _, SeedableRng};
use rand_xoshiro::SplitMix64;

#[derive(Clone, Debug)]
pub struct Rng(SplitMix64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(SplitMix64::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15))
    }

    /// A generator for one item of a stream (ping `k`), independent of the others.
    pub fn derive(seed: u64, k: u64) -> Self {
        let mut r = Rng::new(seed ^ k.wrapping_mul(0xD1B5_4A32_D192_ED03));
        r.next_u64();
        r
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    #[inline]
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal (Box-Muller).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Rayleigh amplitude with E[R²] = 1 (fully developed speckle).
    #[inline]
    pub fn rayleigh(&mut self) -> f64 {
        (-(1.0 - self.uniform()).ln()).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_well_spread() {
        let a: Vec<u64> = {
            let mut r = Rng::new(7);
            (0..5).map(|_| r.next_u64()).collect()
        };
        let b: Vec<u64> = {
            let mut r = Rng::new(7);
            (0..5).map(|_| r.next_u64()).collect()
        };
        assert_eq!(a, b);
        let mut r = Rng::new(1);
        let n = 100_000;
        let (mut m, mut m2, mut ray2) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let x = r.normal();
            m += x;
            m2 += x * x;
            ray2 += r.rayleigh().powi(2);
        }
        assert!((m / n as f64).abs() < 0.02);
        assert!((m2 / n as f64 - 1.0).abs() < 0.02);
        assert!((ray2 / n as f64 - 1.0).abs() < 0.02);
    }

    #[test]
    fn the_sequence_is_splitmix64_from_the_seed_xor_the_golden_gamma() {
        // SplitMix64 written out (Steele, Lea and Flood; Vigna's reference code): the pinned
        // recordings and figures depend on exactly this sequence.
        let mut x: u64 = 42 ^ 0x9E37_79B9_7F4A_7C15;
        let mut r = Rng::new(42);
        for _ in 0..100 {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            assert_eq!(r.next_u64(), z ^ (z >> 31));
        }
    }
}
