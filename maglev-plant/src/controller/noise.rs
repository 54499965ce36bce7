//! Deterministic sensor noise: xoshiro256** seeded by splitmix64, Gaussian deviates by
//! Marsaglia and Tsang's ziggurat method.
//!
//! Written here (rather than taken from a crate) so that a seed fixes the whole noise sequence
//! independently of any dependency's version: the same seed gives byte-identical runs of the
//! same build. The functions `exp`, `ln` and `sqrt` come from the platform's math library, so
//! bit-identity across different platforms is not promised.
//!
//! The ziggurat rather than the Box-Muller transform or the polar method: about 97 % of its
//! deviates cost one draw, a multiplication and a comparison, without a logarithm, a square
//! root or a division, which matters at two deviates per controller and sample (200 000 per
//! simulated 5 s ride; the polar method took about 7 ns per deviate, mostly its logarithm and
//! its rejection of a fifth of the pairs).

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

/// Number of layers of the ziggurat (a power of two: the layer comes from the low bits).
const LAYERS: usize = 128;

/// The unnormalised standard normal density exp(-x^2 / 2).
fn density(x: f64) -> f64 {
    (-0.5 * x * x).exp()
}

/// The ziggurat of the density f(x) = exp(-x^2 / 2) for x >= 0: LAYERS layers of equal area v.
/// Layer i >= 1 is the rectangle [0, x_i] x [f(x_i), f(x_i+1)], with x_1 = r > x_2 > ... >
/// x_LAYERS = 0; layer 0 is the rectangle [0, r] x [0, f(r)] together with the tail beyond r,
/// drawn as the rectangle [0, x_0] with x_0 = v / f(r). r is the root of the condition that
/// the top layer closes at f(0) = 1, found by bisection when the table is first used (Marsaglia
/// and Tsang give r = 3.442619855899 for 128 layers; the tests check the table against it).
#[derive(Debug)]
struct Ziggurat {
    /// x_0 ..= x_LAYERS \[1\].
    edge: [f64; LAYERS + 1],
    /// f(x_0) ..= f(x_LAYERS) (f(x_0) is not used).
    density: [f64; LAYERS + 1],
}

impl Ziggurat {
    /// The table, computed once per process.
    fn get() -> &'static Ziggurat {
        static TABLE: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
        TABLE.get_or_init(Ziggurat::build)
    }

    /// The layer area v(r) = r f(r) + (tail area beyond r), and the top layer's area minus v
    /// when the layers are stacked from r up: positive when r is too small (the layers reach
    /// f = 1 before the last one), negative when r is too large.
    fn stack(r: f64, edge: &mut [f64; LAYERS + 1]) -> (f64, f64) {
        let area = r * density(r) + tail_area(r);
        edge[1] = r;
        for i in 1..LAYERS - 1 {
            let y = density(edge[i]) + area / edge[i];
            if y >= 1.0 {
                return (area, f64::INFINITY);
            }
            edge[i + 1] = (-2.0 * y.ln()).sqrt();
        }
        let top = edge[LAYERS - 1];
        (area, area - top * (1.0 - density(top)))
    }

    fn build() -> Ziggurat {
        let mut edge = [0.0; LAYERS + 1];
        let (mut lo, mut hi) = (2.0, 5.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if Ziggurat::stack(mid, &mut edge).1 > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let r = hi;
        let (area, _) = Ziggurat::stack(r, &mut edge);
        edge[0] = area / density(r);
        edge[LAYERS] = 0.0;
        let mut dens = edge.map(density);
        dens[LAYERS] = 1.0;
        Ziggurat { edge, density: dens }
    }
}

/// The area under exp(-x^2 / 2) beyond r > 0, exp(-r^2 / 2) R(r) with Mills' ratio R by its
/// continued fraction R(r) = 1 / (r + 1 / (r + 2 / (r + 3 / (r + ...)))), evaluated backwards
/// (converged to rounding for r >= 2 with 200 terms).
fn tail_area(r: f64) -> f64 {
    let mut d = r;
    for k in (1..=200).rev() {
        d = r + k as f64 / d;
    }
    density(r) / d
}

/// Standard normal deviates (mean 0, variance 1) by the ziggurat method of Marsaglia and Tsang
/// (J. Stat. Softw. 5(8), 2000) on a table of 128 layers: one 64-bit draw picks a layer, a
/// sign and a position in the layer; about 97 % of the deviates are returned from that draw
/// with one multiplication and one comparison. The rest are tested against the density in the
/// wedge of their layer, or drawn from the tail beyond r by Marsaglia's exponential method.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianNoise {
    rng: Xoshiro256StarStar,
}

impl GaussianNoise {
    /// Seeded generator (splitmix64-expanded seed, as `rand`'s `seed_from_u64` does).
    pub fn new(seed: u64) -> Self {
        GaussianNoise { rng: Xoshiro256StarStar::seed_from_u64(seed) }
    }

    /// A standard normal deviate.
    pub fn standard_normal(&mut self) -> f64 {
        let z = Ziggurat::get();
        loop {
            let bits = self.rng.next_u64();
            // Bits 0-6 the layer, bit 7 the sign, bits 11-63 the position: disjoint bits of
            // one draw are independent.
            let layer = (bits & (LAYERS as u64 - 1)) as usize;
            // The sign bit set without a branch: a random sign would be mispredicted half the
            // time.
            let signed = |x: f64| f64::from_bits(x.to_bits() ^ ((bits & 0x80) << 56));
            let x = (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64) * z.edge[layer];
            if x < z.edge[layer + 1] {
                // Inside the part of the layer that lies under the density everywhere.
                return signed(x);
            }
            if layer == 0 {
                return signed(self.tail(z.edge[1]));
            }
            // The wedge between x_{i+1} and x_i: accept under the density.
            let (low, high) = (z.density[layer], z.density[layer + 1]);
            let y = low + self.rng.next_f64() * (high - low);
            if y < density(x) {
                return signed(x);
            }
        }
    }

    /// A deviate of the normal tail beyond r > 0, r + a with a accepted from an exponential of
    /// rate r (Marsaglia 1964): a = -ln(u1) / r, accepted if -2 ln(u2) > a^2.
    #[cold]
    fn tail(&mut self, r: f64) -> f64 {
        loop {
            // 1 - u lies in (0, 1]: the logarithms are finite.
            let a = -(1.0 - self.rng.next_f64()).ln() / r;
            let b = -(1.0 - self.rng.next_f64()).ln();
            if 2.0 * b > a * a {
                return r + a;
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
    fn the_ziggurat_has_layers_of_equal_area_and_marsaglia_tsangs_tail_start() {
        let z = Ziggurat::get();
        let r = z.edge[1];
        assert!((r - 3.442_619_855_899).abs() < 1e-11, "r = {r}");
        // Layer 0, drawn as [0, x_0] x [0, f(r)], has the area v of every layer (x_0 is defined
        // so); Marsaglia and Tsang's v to the digits they give (1e-11 relative).
        let area = z.edge[0] * density(r);
        assert!((area / 9.912_563_035_262_17e-3 - 1.0).abs() < 1e-10, "v = {area}");
        for i in 1..LAYERS {
            let layer = z.edge[i] * (z.density[i + 1] - z.density[i]);
            assert!((layer - area).abs() < 1e-12 * area, "layer {i}: {layer}");
            assert!(z.edge[i + 1] < z.edge[i]);
        }
        // The tail area against a numerical integral of the density beyond r (Simpson's rule
        // to r + 12).
        let steps = 20_000;
        let h = 12.0 / steps as f64;
        let simpson: f64 = (0..=steps)
            .map(|k| {
                let w = if k == 0 || k == steps {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * density(r + k as f64 * h)
            })
            .sum::<f64>()
            * h
            / 3.0;
        assert!((simpson - tail_area(r)).abs() < 1e-14, "{simpson} vs {}", tail_area(r));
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
        // P(|z| < k) = erf(k / sqrt 2), and the standard errors sqrt(p (1 - p) / n) at n =
        // 200 000: 0.0011, 0.0010, 0.0008, 0.0005, 0.0001.
        for (k, p) in [
            (0.5, 0.382_925),
            (1.0, 0.682_689),
            (1.5, 0.866_386),
            (2.0, 0.954_500),
            (3.0, 0.997_300),
        ] {
            let found = within(k);
            let sigma = (p * (1.0 - p) / n as f64).sqrt();
            assert!((found - p).abs() < 5.0 * sigma, "P(|z| < {k}) = {found}, expected {p}");
        }
        // Both signs equally often, also in the tail beyond r = 3.44 that has its own
        // algorithm (P(z > 3.5) = 2.326e-4 per sign: about 47 of 200 000, allow 5 sigma).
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
