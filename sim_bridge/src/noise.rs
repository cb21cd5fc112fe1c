//! # Seeded Gaussian noise streams
//!
//! Inputs: a run seed (`u64`) and a stream id (`u64`); outputs: independent standard-normal
//! draws scaled by a standard deviation given per call. No units of its own (the caller's).
//!
//! Every noise consumer (each sensor, the gust model) owns one [`NoiseStream`]: a
//! `ChaCha8Rng` seeded with the run seed and switched to its own ChaCha stream
//! (`set_stream`). Streams of one seed are independent sequences, so adding a sensor or
//! changing how often one sensor draws never changes another sensor's samples — a run is
//! reproducible from `(seed, configuration)` alone. The stream ids in use are the
//! `STREAM_*` constants below; a new consumer takes a new id.
//!
//! Draws are `σ · n` with `n ~ N(0, 1)` (`rand_distr::StandardNormal`), i.e. the same
//! distribution as `rand_distr::Normal::new(0, σ)` but without a fallible constructor, so a
//! zero σ is allowed and still advances the stream (keeps streams aligned when one
//! component's σ is changed).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Stream id of the "mocap-like" state sensor ([`crate::sensors`]).
pub const STREAM_STATE: u64 = 1;
/// Stream id of the IMU ([`crate::sensors`]).
pub const STREAM_IMU: u64 = 2;
/// Stream id of the payload swing-angle sensor ([`crate::sensors`]).
pub const STREAM_SWING: u64 = 3;
/// Stream id of the random wind-gust process ([`crate::disturbance`]).
pub const STREAM_GUST: u64 = 16;

/// One reproducible stream of Gaussian noise.
#[derive(Debug, Clone)]
pub struct NoiseStream {
    rng: ChaCha8Rng,
}

impl NoiseStream {
    /// Stream `stream` of the run seeded with `seed`.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self { rng }
    }

    /// One draw from N(0, σ²). `std_dev` must be finite and ≥ 0 (validated in the config);
    /// the stream advances by one draw whatever σ is.
    #[inline]
    pub fn gaussian(&mut self, std_dev: f64) -> f64 {
        let n: f64 = StandardNormal.sample(&mut self.rng);
        std_dev * n
    }

    /// Adds independent N(0, σ²) noise to every element of `values` (one draw each).
    #[inline]
    pub fn perturb<const N: usize>(&mut self, values: [f64; N], std_dev: f64) -> [f64; N] {
        let mut out = values;
        for v in &mut out {
            *v += self.gaussian(std_dev);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_and_stream_repeat_exactly() {
        // Given two streams with the same seed and id, When drawn, Then identical.
        let mut a = NoiseStream::new(42, STREAM_SWING);
        let mut b = NoiseStream::new(42, STREAM_SWING);
        for _ in 0..1000 {
            assert_eq!(a.gaussian(1.0).to_bits(), b.gaussian(1.0).to_bits());
        }
    }

    #[test]
    fn different_streams_and_seeds_differ() {
        let draw = |seed, stream| {
            let mut s = NoiseStream::new(seed, stream);
            (0..8).map(|_| s.gaussian(1.0)).collect::<Vec<_>>()
        };
        assert_ne!(draw(42, STREAM_STATE), draw(42, STREAM_IMU));
        assert_ne!(draw(42, STREAM_STATE), draw(43, STREAM_STATE));
    }

    #[test]
    fn moments_match_standard_deviation() {
        // Given σ = 0.1, When drawing 200 000 samples, Then mean ≈ 0 and variance ≈ 0.01
        // (standard errors: mean 2.2e-4, variance 3.2e-5; bounds are > 4.5 σ).
        let mut s = NoiseStream::new(7, STREAM_SWING);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| s.gaussian(0.1)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        assert!(mean.abs() < 1e-3, "mean {mean}");
        assert!((var - 0.01).abs() < 1.5e-4, "variance {var}");
    }

    #[test]
    fn zero_sigma_gives_zero_but_advances() {
        let mut a = NoiseStream::new(1, 1);
        let mut b = NoiseStream::new(1, 1);
        assert_eq!(a.gaussian(0.0), 0.0);
        b.gaussian(5.0);
        assert_eq!(a.gaussian(1.0).to_bits(), b.gaussian(1.0).to_bits());
    }
}
