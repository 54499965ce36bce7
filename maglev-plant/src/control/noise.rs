//! Deterministic sensor noise: the xoshiro256** generator of `rand_xoshiro`, seeded by
//! `SeedableRng::seed_from_u64` (splitmix64), and standard normal deviates from
//! `rand_distr::StandardNormal` (a ziggurat of 256 layers: most deviates cost one 64-bit draw,
//! a multiplication and a comparison, without a logarithm, square root or division, which
//! matters at two deviates per controller and sample, 200 000 per simulated 5 s ride).
//!
//! The same seed gives the same sequence, and so byte-identical runs, for the same build: the
//! versions of both crates are pinned by `Cargo.lock`. A new major version of either may change
//! the sequence (not its distribution). The density's `exp` and the tail's `ln` come from the
//! platform's math library, so bit-identity across platforms is not promised.

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256StarStar;

/// A seeded source of Gaussian deviates.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianNoise {
    rng: Xoshiro256StarStar,
}

impl GaussianNoise {
    /// Seeded generator: xoshiro256** whose state is the first four splitmix64 outputs of
    /// `seed` (`SeedableRng::seed_from_u64`).
    pub fn new(seed: u64) -> Self {
        GaussianNoise { rng: Xoshiro256StarStar::seed_from_u64(seed) }
    }

    /// A standard normal deviate (mean 0, variance 1; dimensionless).
    #[inline]
    pub fn standard_normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// A normal deviate with mean 0 and standard deviation `rms`, in the unit of `rms`.
    #[inline]
    pub fn normal(&mut self, rms: f64) -> f64 {
        rms * self.standard_normal()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// P(|z| < k) for a standard normal z: erf(k / sqrt 2).
    const WITHIN: [(f64, f64); 5] =
        [(0.5, 0.382_925), (1.0, 0.682_689), (1.5, 0.866_386), (2.0, 0.954_500), (3.0, 0.997_300)];

    #[test]
    fn gaussian_deviates_have_the_standard_normal_distribution() {
        let n = 200_000;
        let mut g = GaussianNoise::new(7);
        let xs: Vec<f64> = (0..n).map(|_| g.standard_normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // Standard errors at n = 200 000: 0.0022 for the mean, 0.0032 for the variance.
        assert!(mean.abs() < 0.011, "mean {mean}");
        assert!((var - 1.0).abs() < 0.016, "variance {var}");
        // The shape, not just two moments: P(|z| < k), standard errors sqrt(p (1 - p) / n) of
        // 0.0011, 0.0010, 0.0008, 0.0005, 0.0001; allow 5 sigma.
        let within = |k: f64| xs.iter().filter(|x| x.abs() < k).count() as f64 / n as f64;
        for (k, p) in WITHIN {
            let found = within(k);
            let sigma = (p * (1.0 - p) / n as f64).sqrt();
            assert!((found - p).abs() < 5.0 * sigma, "P(|z| < {k}) = {found}, expected {p}");
        }
        // Both signs equally often, also far in the tail (P(z > 3.5) = 2.326e-4 per sign:
        // about 47 of 200 000, allow 5 sigma).
        let positive = xs.iter().filter(|&&x| x > 0.0).count() as f64 / n as f64;
        assert!((positive - 0.5).abs() < 0.006, "P(z > 0) = {positive}");
        for sign in [1.0, -1.0] {
            let count = xs.iter().filter(|&&x| sign * x > 3.5).count() as f64;
            let expected = 2.326e-4 * n as f64;
            assert!(
                (count - expected).abs() < 5.0 * expected.sqrt(),
                "{count} beyond {}",
                sign * 3.5
            );
        }
        // Kurtosis 3 (its standard error at this n is about 0.011).
        let kurtosis = xs.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n as f64 / var.powi(2);
        assert!((kurtosis - 3.0).abs() < 0.05, "kurtosis {kurtosis}");
        // Consecutive deviates are uncorrelated (standard error 0.0022).
        let lag1 = xs.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n - 1) as f64;
        assert!(lag1.abs() < 0.011, "lag-1 correlation {lag1}");
    }

    #[test]
    fn normal_scales_the_standard_deviate_by_rms() {
        let (mut a, mut b) = (GaussianNoise::new(3), GaussianNoise::new(3));
        for _ in 0..1000 {
            let z = a.standard_normal();
            assert_eq!(b.normal(2.5e-6).to_bits(), (2.5e-6 * z).to_bits());
        }
        let n = 100_000;
        let mut g = GaussianNoise::new(11);
        let rms = 1e-6;
        let var = (0..n).map(|_| g.normal(rms).powi(2)).sum::<f64>() / n as f64;
        // Standard error of the variance estimate: sqrt(2 / n) relative, 0.45 %.
        assert!((var.sqrt() / rms - 1.0).abs() < 0.012, "rms {}", var.sqrt());
    }

    #[test]
    fn a_seed_fixes_the_sequence_and_other_seeds_give_other_sequences() {
        let draw = |seed| {
            let mut g = GaussianNoise::new(seed);
            (0..1000).map(|_| g.standard_normal().to_bits()).collect::<Vec<u64>>()
        };
        let first = draw(7);
        assert_eq!(first, draw(7));
        // A clone continues the same sequence.
        let mut g = GaussianNoise::new(7);
        g.standard_normal();
        let mut h = g.clone();
        assert_eq!(g.standard_normal().to_bits(), h.standard_normal().to_bits());
        for seed in [0, 1, 8, u64::MAX] {
            let other = draw(seed);
            // Independent sequences agree nowhere (equal f64 bits have probability ~ 0).
            let same = first.iter().zip(&other).filter(|(a, b)| a == b).count();
            assert_eq!(same, 0, "seed {seed} repeats seed 7 at {same} places");
        }
    }
}
