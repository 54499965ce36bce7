//! Deterministic sensor noise: xoshiro256** seeded by splitmix64, Gaussian deviates by
//! Marsaglia's polar method.
//!
//! Written here (rather than taken from a crate) so that a seed fixes the whole noise sequence
//! independently of any dependency's version: the same seed gives byte-identical runs of the
//! same build. The functions `ln` and `sqrt` come from the platform's
//! math library, so bit-identity across different platforms is not promised.
//!
//! The polar method rather than the Box-Muller transform: it needs no sine and cosine (one
//! logarithm and one square root per pair), which matters at two deviates per controller and
//! sample (200 000 per simulated 5 s ride).

/// One step of splitmix64 (Steele, Lea, Flood; Vigna's reference `splitmix64.c`): advances
/// `state` and returns the next output. Used to expand a 64-bit seed into a xoshiro state.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The xoshiro256** generator of Blackman and Vigna (period 2^256 - 1).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Xoshiro256StarStar {
    s: [u64; 4],
}

impl Xoshiro256StarStar {
    /// A generator whose state is the first four splitmix64 outputs from `seed`.
    pub fn seed_from_u64(seed: u64) -> Self {
        let mut sm = seed;
        let mut s = [0u64; 4];
        for w in &mut s {
            *w = splitmix64(&mut sm);
        }
        // splitmix64 never yields four zeros in a row, but keep the generator valid regardless.
        if s == [0; 4] {
            s[0] = 1;
        }
        Xoshiro256StarStar { s }
    }

    /// A generator with the given raw state (must not be all zero; an all-zero state is
    /// replaced by `[1, 0, 0, 0]`).
    pub fn from_state(mut s: [u64; 4]) -> Self {
        if s == [0; 4] {
            s[0] = 1;
        }
        Xoshiro256StarStar { s }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// A uniform deviate in [0, 1) with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Standard normal deviates (mean 0, variance 1) by Marsaglia's polar method: a point (u, v)
/// uniform in the unit disc (by rejection from the square, accepted with probability pi/4)
/// gives the two independent deviates u f and v f with f = sqrt(-2 ln s / s), s = u^2 + v^2.
/// The second is kept for the next call.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianNoise {
    rng: Xoshiro256StarStar,
    spare: Option<f64>,
}

impl GaussianNoise {
    /// A noise source whose sequence is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        GaussianNoise { rng: Xoshiro256StarStar::seed_from_u64(seed), spare: None }
    }

    /// The next standard normal deviate.
    pub fn standard_normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        loop {
            let u = 2.0 * self.rng.next_f64() - 1.0;
            let v = 2.0 * self.rng.next_f64() - 1.0;
            let s = u * u + v * v;
            // s = 0 would make ln(s) / s undefined; s >= 1 lies outside the disc.
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                self.spare = Some(v * f);
                return u * f;
            }
        }
    }

    /// A normal deviate with standard deviation `rms` (mean 0).
    pub fn normal(&mut self, rms: f64) -> f64 {
        rms * self.standard_normal()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // Vigna's splitmix64.c from seed 1234567.
        let mut s = 1234567u64;
        let out: Vec<u64> = (0..5).map(|_| splitmix64(&mut s)).collect();
        assert_eq!(
            out,
            [
                0x599e_d017_fb08_fc85,
                0x2c73_f084_5854_0fa5,
                0x883e_bce5_a3f2_7c77,
                0x3fbe_f740_e917_7b3f,
                0xe3b8_3467_08cb_5ecd
            ]
        );
    }

    #[test]
    fn xoshiro256starstar_matches_the_reference_sequence() {
        let mut g = Xoshiro256StarStar::from_state([1, 2, 3, 4]);
        let out: Vec<u64> = (0..10).map(|_| g.next_u64()).collect();
        assert_eq!(
            out,
            [
                11520,
                0,
                1509978240,
                1215971899390074240,
                1216172134540287360,
                607988272756665600,
                16172922978634559625,
                8476171486693032832,
                10595114339597558777,
                2904607092377533576
            ]
        );
    }

    #[test]
    fn gaussian_deviates_have_unit_variance_and_are_reproducible() {
        let n = 200_000;
        let mut g = GaussianNoise::new(7);
        let xs: Vec<f64> = (0..n).map(|_| g.standard_normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
        // The shape, not just two moments: the probabilities of |z| < 1 and |z| < 2 and the
        // fourth moment (kurtosis 3) of the standard normal distribution.
        let within = |k: f64| xs.iter().filter(|x| x.abs() < k).count() as f64 / n as f64;
        assert!((within(1.0) - 0.682_689).abs() < 0.005, "P(|z| < 1) = {}", within(1.0));
        assert!((within(2.0) - 0.954_500).abs() < 0.003, "P(|z| < 2) = {}", within(2.0));
        let kurtosis = xs.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n as f64 / var.powi(2);
        assert!((kurtosis - 3.0).abs() < 0.05, "kurtosis {kurtosis}");
        // Consecutive deviates (the two of a pair) are uncorrelated.
        let lag1 = xs.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n - 1) as f64;
        assert!(lag1.abs() < 0.01, "lag-1 correlation {lag1}");
        let mut h = GaussianNoise::new(7);
        assert!(xs.iter().all(|x| x.to_bits() == h.standard_normal().to_bits()));
        let mut other = GaussianNoise::new(8);
        assert_ne!(xs[0].to_bits(), other.standard_normal().to_bits());
    }
}
