// SPDX-License-Identifier: MIT OR Apache-2.0
//! A small deterministic pseudo-random generator for the scene generator.
//!
//! SplitMix64 is written here instead of depending on `rand` so that a seed produces the same
//! scene forever: `rand`'s algorithms and value streams are allowed to change between releases,
//! and a scene that changes under a fixed seed would make recorded expectations meaningless.

/// SplitMix64 (Steele, Lea, Flood 2014): one 64-bit state word, full period 2^64.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
}

impl Rng {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// A generator for an independent stream derived from `seed` and a stream number, so that
    /// e.g. frame k's noise does not depend on how many numbers earlier frames consumed.
    pub fn derive(seed: u64, stream: u64) -> Self {
        let mut mixer = Self::new(seed ^ stream.wrapping_mul(0xD605_BBB5_8C8A_BE0D));
        let state = mixer.next_u64() ^ stream;
        Self { state }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform value in `[0, 1)` with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        // The top 53 bits fill an f64 mantissa exactly; the conversion is exact.
        #[allow(clippy::cast_precision_loss)]
        let top = (self.next_u64() >> 11) as f64;
        top * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform value in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A uniform integer in `0..n` (`n > 0`; returns 0 for `n == 0`).
    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 {
            return 0;
        }
        // Multiply-shift keeps the bias below 2^-64 · n, irrelevant for scene layout.
        let wide = u128::from(self.next_u64()) * u128::from(n);
        // The high half of a 64×64 product is < n, so it fits in u64.
        #[allow(clippy::cast_possible_truncation)]
        let hi = (wide >> 64) as u64;
        hi
    }

    /// An approximately normal value (mean 0, standard deviation 1) from four 16-bit uniforms
    /// (Irwin–Hall). Per-pixel sensor noise needs speed, not exact tails: this costs one
    /// generator step instead of a logarithm and a cosine.
    pub fn approx_normal(&mut self) -> f32 {
        let bits = self.next_u64();
        let sum: u32 = (0..4).map(|k| ((bits >> (16 * k)) & 0xFFFF) as u32).sum();
        // Sum of four U(0,1): mean 2, variance 1/3.
        #[allow(clippy::cast_precision_loss)]
        let s = sum as f32 / 65536.0;
        (s - 2.0) * 1.732_050_8
    }

    /// Whether a Bernoulli trial with probability `p` succeeds.
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_streams_differ() {
        let a: Vec<u64> = (0..8)
            .map({
                let mut r = Rng::new(7);
                move |_| r.next_u64()
            })
            .collect();
        let b: Vec<u64> = (0..8)
            .map({
                let mut r = Rng::new(7);
                move |_| r.next_u64()
            })
            .collect();
        assert_eq!(a, b);
        let mut s1 = Rng::derive(7, 1);
        let mut s2 = Rng::derive(7, 2);
        assert_ne!(s1.next_u64(), s2.next_u64());
    }

    #[test]
    fn splitmix_matches_published_first_value() {
        // First output of SplitMix64 seeded with 0 (reference implementation by Vigna).
        assert_eq!(Rng::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn distributions_have_expected_moments() {
        let mut r = Rng::new(42);
        let n = 20_000;
        let mut sum = 0.0f64;
        let mut sq = 0.0f64;
        for _ in 0..n {
            let v = f64::from(r.approx_normal());
            sum += v;
            sq += v * v;
        }
        let mean = sum / f64::from(n);
        let var = sq / f64::from(n) - mean * mean;
        assert!(mean.abs() < 0.05, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
        for _ in 0..1000 {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            assert!(r.below(5) < 5);
        }
        assert_eq!(r.below(0), 0);
    }
}
