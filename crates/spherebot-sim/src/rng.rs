//! Seeded random numbers for reproducible runs: sensor noise and Monte-Carlo
//! sampling. xoshiro256** seeded by SplitMix64; not for cryptography.

/// One step of SplitMix64 (Steele, Lea & Flood, "Fast splittable
/// pseudorandom number generators", OOPSLA 2014): advances `state` by the
/// golden-ratio increment and returns its mix. Used to seed [`Xoshiro256`].
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    mix64(*state)
}

/// SplitMix64's finaliser: a bijection of u64 that spreads every input bit
/// over every output bit.
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of run `index` of a sweep with seed `seed`. For a fixed `seed`
/// it is a bijection of `index` (compositions of bijections), so no two runs
/// of a sweep share a seed.
pub fn run_seed(seed: u64, index: u64) -> u64 {
    mix64(mix64(seed) ^ mix64(index ^ 0xD1B5_4A32_D192_ED03))
}

/// The FNV-1a hash of a key's name, which separates the keys' streams.
pub(crate) fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xCBF2_9CE4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

/// xoshiro256** 1.0 (Blackman & Vigna, "Scrambled linear pseudorandom
/// number generators", ACM TOMS 2021): 256 bits of state, period 2²⁵⁶ − 1,
/// passes BigCrush and PractRand. Statistical quality for Monte-Carlo
/// sampling, not cryptography. Seeded by four outputs of [`splitmix64`], as
/// its authors recommend (which never gives the all-zero state).
#[derive(Clone, Debug)]
pub struct Xoshiro256 {
    s: [u64; 4],
}

impl Xoshiro256 {
    /// A generator whose sequence is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        let mut sm = seed;
        Self {
            s: [(); 4].map(|()| splitmix64(&mut sm)),
        }
    }

    /// The generator of `key` in the run whose seed is `run_seed`.
    pub fn for_key(run_seed: u64, key: &str) -> Self {
        Self::new(mix64(run_seed ^ fnv1a(key)))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform on [0, 1): the top 53 bits as a binary fraction.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal N(0, 1), by the Box–Muller transform of two uniforms
    /// (the second deviate is discarded: each key draws one value per run).
    pub fn next_normal(&mut self) -> f64 {
        // 1 − u ∈ (0, 1]: the logarithm is finite.
        let r = (-2.0 * (1.0 - self.next_f64()).ln()).sqrt();
        r * (std::f64::consts::TAU * self.next_f64()).cos()
    }

    /// Uniform on the integers of [0, n), n ≥ 1, by the high half of a
    /// 64×64-bit product (Lemire's method without the rejection step: its
    /// bias, below n/2⁶⁴, is far beneath anything a sweep can see).
    pub fn below(&mut self, n: u64) -> u64 {
        ((u128::from(self.next_u64()) * u128::from(n)) >> 64) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xoshiro256** from the state (1, 2, 3, 4): the first outputs of the
    /// reference C implementation (Blackman & Vigna's xoshiro256starstar.c).
    #[test]
    fn xoshiro_matches_the_reference() {
        let mut r = Xoshiro256 { s: [1, 2, 3, 4] };
        let got: Vec<u64> = (0..4).map(|_| r.next_u64()).collect();
        assert_eq!(got, [11520, 0, 1509978240, 1215971899390074240]);
    }

    /// SplitMix64 from state 0 (Vigna's splitmix64.c): first output.
    #[test]
    fn splitmix_matches_the_reference() {
        let mut s = 0u64;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
    }

    /// Over n = 200 000 draws the sample mean of U[0,1) has std 0.29/√n ≈ 6.5e-4
    /// and that of N(0,1) 1/√n ≈ 2.2e-3; bounds are 5 σ. The sample variance of
    /// N(0,1) has std √(2/n) ≈ 3.2e-3.
    #[test]
    fn moments_match_the_distributions() {
        let n = 200_000;
        let mut r = Xoshiro256::new(42);
        let u: Vec<f64> = (0..n).map(|_| r.next_f64()).collect();
        assert!(u.iter().all(|v| (0.0..1.0).contains(v)));
        let mean_u = u.iter().sum::<f64>() / n as f64;
        assert!((mean_u - 0.5).abs() < 5.0 * 6.5e-4, "{mean_u}");
        let z: Vec<f64> = (0..n).map(|_| r.next_normal()).collect();
        let mean = z.iter().sum::<f64>() / n as f64;
        let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        assert!(mean.abs() < 5.0 * 2.2e-3, "{mean}");
        assert!((var - 1.0).abs() < 5.0 * 3.2e-3, "{var}");
    }
}
