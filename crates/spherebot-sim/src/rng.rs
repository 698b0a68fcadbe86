//! A small seeded random-number generator for reproducible runs.
//!
//! SplitMix64 (Steele, Lea, Flood 2014; the seeding generator of xoshiro):
//! 64-bit state, passes BigCrush, one add and three xor-shift-multiplies per
//! number. Good enough for sensor noise and Monte-Carlo sampling, not for
//! cryptography. Normal deviates by the Box–Muller transform.

/// A seeded SplitMix64 generator.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    /// The second Box–Muller deviate, kept for the next call.
    spare: Option<f64>,
}

impl Rng {
    /// A generator whose sequence is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare: None,
        }
    }

    /// A generator for stream `index` of `seed`: streams of different indices
    /// are independent, so run i of a sweep gets the same numbers whatever
    /// thread runs it.
    pub fn stream(seed: u64, index: u64) -> Self {
        let mut mix = Self::new(seed ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03));
        Self::new(mix.next_u64())
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform on [0, 1), with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal N(0, 1) (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // 1 − u ∈ (0, 1], so the logarithm is finite.
        let r = (-2.0 * (1.0 - self.uniform()).ln()).sqrt();
        let a = std::f64::consts::TAU * self.uniform();
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_sequence_and_streams_differ() {
        let a: Vec<u64> = (0..5)
            .map({
                let mut r = Rng::new(7);
                move |_| r.next_u64()
            })
            .collect();
        let mut r = Rng::new(7);
        assert!(a.iter().all(|v| *v == r.next_u64()));
        assert_ne!(Rng::stream(1, 0).next_u64(), Rng::stream(1, 1).next_u64());
    }

    /// Over n = 200 000 draws the sample mean of U[0,1) has std 0.29/√n ≈ 6.5e-4
    /// and that of N(0,1) 1/√n ≈ 2.2e-3; bounds are 5 σ. The sample variance of
    /// N(0,1) has std √(2/n) ≈ 3.2e-3.
    #[test]
    fn moments_match_the_distributions() {
        let n = 200_000;
        let mut r = Rng::new(42);
        let u: Vec<f64> = (0..n).map(|_| r.uniform()).collect();
        assert!(u.iter().all(|v| (0.0..1.0).contains(v)));
        let mean_u = u.iter().sum::<f64>() / n as f64;
        assert!((mean_u - 0.5).abs() < 5.0 * 6.5e-4, "{mean_u}");
        let z: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = z.iter().sum::<f64>() / n as f64;
        let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        assert!(mean.abs() < 5.0 * 2.2e-3, "{mean}");
        assert!((var - 1.0).abs() < 5.0 * 3.2e-3, "{var}");
    }
}
