//! # Campaign randomness: seed derivation and the random-axis distributions
//!
//! Everything random in a campaign is a pure function of the campaign seed and a point's
//! coordinates, never of thread or task order, so a run gives the same row whatever the job
//! count, the shard or the machine it lands on. Our own small generator (SplitMix64, Steele,
//! Lea & Flood 2014) rather than `rand`: a campaign file must draw the same values after a
//! dependency upgrade, and `rand` does not promise stable value streams across versions.
//!
//! - [`derive`]: a 64-bit value from a seed and a list of coordinates (each mixed in turn).
//! - [`Stream`]: successive 64-bit values from a derived state; [`Stream::uniform`] is
//!   uniform on [0, 1) with 53 random bits.
//! - [`Distribution`]: uniform, log-uniform, normal (optionally truncated to [low, high] by
//!   rejection), integer (uniform on low..=high) and choice (one of a list).

/// SplitMix64's output function applied to `x + golden gamma`.
fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A value from `seed` and the coordinates `parts`, well mixed (different lists give
/// unrelated values).
pub fn derive(seed: u64, parts: &[u64]) -> u64 {
    let mut h = splitmix(seed);
    for &p in parts {
        h = splitmix(h ^ splitmix(p.wrapping_add(0x632B_E59B_D9B4_E019)));
    }
    h
}

/// FNV-1a, 64 bit: a stable hash of text (an axis key, a campaign's files).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xCBF2_9CE4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01B3);
    }
    h
}

/// Successive values of SplitMix64 from a state.
#[derive(Debug, Clone)]
pub struct Stream {
    state: u64,
}

impl Stream {
    /// A stream starting at `state` (e.g. from [`derive`]).
    pub fn new(state: u64) -> Self {
        Stream { state }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform on [0, 1), 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller; the first of the pair).
    pub fn normal(&mut self) -> f64 {
        // 1 − u is in (0, 1]: the logarithm is finite.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Rejection attempts for a truncated normal before falling back to the nearer bound.
pub const MAX_REJECTIONS: usize = 10_000;

/// A random axis's distribution (validated by the campaign reader).
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on [low, high).
    Uniform { low: f64, high: f64 },
    /// Log-uniform on [low, high), 0 < low < high.
    LogUniform { low: f64, high: f64 },
    /// Normal(mean, std²), optionally truncated to [low, high] by rejection.
    Normal {
        mean: f64,
        std: f64,
        low: Option<f64>,
        high: Option<f64>,
    },
    /// Uniform integer in low..=high.
    Integer { low: i64, high: i64 },
    /// One of the values, uniformly.
    Choice(Vec<toml::Value>),
}

impl std::fmt::Display for Distribution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Distribution::Uniform { low, high } => write!(f, "uniform on [{low}, {high})"),
            Distribution::LogUniform { low, high } => write!(f, "log-uniform on [{low}, {high})"),
            Distribution::Normal {
                mean,
                std,
                low,
                high,
            } => {
                write!(f, "normal, mean {mean}, std {std}")?;
                match (low, high) {
                    (None, None) => Ok(()),
                    (l, h) => write!(
                        f,
                        ", truncated to [{}, {}]",
                        l.map_or("-inf".into(), |x| x.to_string()),
                        h.map_or("inf".into(), |x| x.to_string())
                    ),
                }
            }
            Distribution::Integer { low, high } => write!(f, "integers {low}..={high}, uniform"),
            Distribution::Choice(v) => write!(
                f,
                "one of {}",
                v.iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
}

impl Distribution {
    /// One draw from `s`.
    pub fn sample(&self, s: &mut Stream) -> toml::Value {
        match self {
            Distribution::Uniform { low, high } => {
                toml::Value::Float(low + (high - low) * s.uniform())
            }
            Distribution::LogUniform { low, high } => {
                let (a, b) = (low.ln(), high.ln());
                toml::Value::Float((a + (b - a) * s.uniform()).exp().clamp(*low, *high))
            }
            Distribution::Normal {
                mean,
                std,
                low,
                high,
            } => {
                let lo = low.unwrap_or(f64::NEG_INFINITY);
                let hi = high.unwrap_or(f64::INFINITY);
                let mut v = mean + std * s.normal();
                for _ in 0..MAX_REJECTIONS {
                    if (lo..=hi).contains(&v) {
                        break;
                    }
                    v = mean + std * s.normal();
                }
                toml::Value::Float(v.clamp(lo, hi))
            }
            Distribution::Integer { low, high } => {
                // (high − low + 1) fits in u64 for any i64 pair; bias ≤ 2^-64·span, negligible.
                let span = (*high as i128 - *low as i128 + 1) as u128;
                let k = (u128::from(s.next_u64()) * span) >> 64;
                toml::Value::Integer((*low as i128 + k as i128) as i64)
            }
            Distribution::Choice(values) => {
                let k = ((u128::from(s.next_u64()) * values.len() as u128) >> 64) as usize;
                values[k].clone()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derive_is_stable_and_sensitive_to_every_part() {
        // Pinned values: a change here changes every campaign's draws.
        assert_eq!(derive(0, &[]), splitmix(0));
        let a = derive(42, &[1, 2, 3]);
        assert_eq!(a, derive(42, &[1, 2, 3]));
        assert_ne!(a, derive(42, &[1, 2, 4]));
        assert_ne!(a, derive(42, &[2, 1, 3]));
        assert_ne!(a, derive(43, &[1, 2, 3]));
        assert_eq!(fnv1a(b""), 0xCBF2_9CE4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xAF63_DC4C_8601_EC8C);
    }

    #[test]
    fn distributions_have_their_moments_and_bounds() {
        let n = 20_000;
        let mut s = Stream::new(derive(7, &[1]));
        let draws = |d: &Distribution, s: &mut Stream| -> Vec<f64> {
            (0..n)
                .map(|_| match d.sample(s) {
                    toml::Value::Float(f) => f,
                    toml::Value::Integer(i) => i as f64,
                    v => panic!("{v:?}"),
                })
                .collect()
        };
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let var = |v: &[f64]| {
            let m = mean(v);
            v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64
        };
        // Uniform on [2, 4): mean 3, variance 4/12; standard error of the mean ≈ 0.004.
        let u = draws(
            &Distribution::Uniform {
                low: 2.0,
                high: 4.0,
            },
            &mut s,
        );
        assert!(u.iter().all(|x| (2.0..4.0).contains(x)));
        assert!((mean(&u) - 3.0).abs() < 0.02 && (var(&u) - 1.0 / 3.0).abs() < 0.02);
        // Normal(1, 0.5²).
        let g = draws(
            &Distribution::Normal {
                mean: 1.0,
                std: 0.5,
                low: None,
                high: None,
            },
            &mut s,
        );
        assert!((mean(&g) - 1.0).abs() < 0.02 && (var(&g) - 0.25).abs() < 0.02);
        // Truncated to [0.8, 1.2]: inside the bounds, symmetric about the mean.
        let t = draws(
            &Distribution::Normal {
                mean: 1.0,
                std: 0.5,
                low: Some(0.8),
                high: Some(1.2),
            },
            &mut s,
        );
        assert!(t.iter().all(|x| (0.8..=1.2).contains(x)) && (mean(&t) - 1.0).abs() < 0.01);
        // Log-uniform on [0.1, 10): log10 uniform on [−1, 1).
        let l = draws(
            &Distribution::LogUniform {
                low: 0.1,
                high: 10.0,
            },
            &mut s,
        );
        let l10: Vec<f64> = l.iter().map(|x| x.log10()).collect();
        assert!(mean(&l10).abs() < 0.03 && (var(&l10) - 4.0 / 12.0).abs() < 0.03);
        // Integers in 1..=3, each about a third.
        let k = draws(&Distribution::Integer { low: 1, high: 3 }, &mut s);
        for v in [1.0, 2.0, 3.0] {
            let f = k.iter().filter(|&&x| x == v).count() as f64 / n as f64;
            assert!((f - 1.0 / 3.0).abs() < 0.02, "{v}: {f}");
        }
    }
}
