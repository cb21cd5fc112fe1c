//! # IMU: accelerometer and gyroscope with white noise, bias random walk and turn-on bias
//!
//! Input: the true state [`Truth`] (acceleration, attitude and body rates, paper frames) and
//! the plant's g. Output: [`ImuSample`] when due (default 250 Hz, PX4's HIL_SENSOR rate; the
//! rate must divide the physics rate, `params` checks it):
//! - specific force f = Rᵀ(a − g⃗) + b_a + n_a, g⃗ = [0, 0, −g] (body x fwd, y left, z up,
//!   m/s²; at rest level it reads [0, 0, +g]);
//! - angular rate ω + b_g + n_g (body, rad/s).
//!
//! ## Error model (per axis, independent), the Gazebo/Kalibr IMU model
//! - **White noise** n: per-sample σ = N·√rate from the noise density N (unit/√Hz, the
//!   datasheet figure; a sample averages the signal over 1/rate), plus an optional
//!   rate-independent per-sample σ₀ (`*_std_*`, the simulator's legacy model, kept so the
//!   `ideal` profile reproduces earlier runs bit for bit): σ = √(σ₀² + N²·rate), exactly σ₀
//!   when N = 0.
//! - **Bias** b = b_on + b_rw: a turn-on bias b_on ~ N(0, σ_on²) drawn once per run, plus a
//!   bias driven by white noise of density K (the "bias random walk", unit/s/√Hz), stepped
//!   between samples by [`BiasProcess`]: a pure random walk (Allan deviation K·√(τ/3)) or,
//!   with a correlation time T_c > 0, Gazebo's Gauss–Markov bias (stationary σ = K·√(T_c/2)).
//!   The walk starts at 0, as in the Gazebo plugin.
//!
//! Streams: white noise on `STREAM_IMU` (three accelerometer then three gyroscope draws per
//! sample, as before), bias walks on `STREAM_IMU_BIAS`, turn-on biases on
//! `STREAM_IMU_TURN_ON` (six draws at construction): changing one error term never changes
//! another's draws. With noise off (global or this sensor's switch) the IMU is exact.

use serde::{Deserialize, Serialize};

use super::attitude::inertial_to_body;
use super::schedule::RateSchedule;
use crate::noise::{BiasProcess, NoiseStream, STREAM_IMU, STREAM_IMU_BIAS, STREAM_IMU_TURN_ON};
use crate::truth::Truth;

/// Inertial measurement unit (accelerometer + gyroscope, body frame). Defaults: the `ideal`
/// profile (the simulator's legacy white noise, no density, no bias).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuParams {
    /// Sample rate, Hz (0 = off; must divide the physics rate). Default 250.
    pub rate_hz: f64,
    /// This sensor's noise switch (ANDed with the global one). Default true.
    pub noise_enabled: bool,
    /// Legacy rate-independent specific-force white noise σ₀ per sample, m/s². Default 0.05.
    pub accel_std_m_s2: f64,
    /// Legacy rate-independent angular-rate white noise σ₀ per sample, rad/s. Default 0.005.
    pub gyro_std_rad_s: f64,
    /// Accelerometer white-noise density N, m/s²/√Hz (σ per sample = N·√rate). Default 0.
    pub accel_noise_density_m_s2_rt_hz: f64,
    /// Gyroscope white-noise density N, rad/s/√Hz. Default 0.
    pub gyro_noise_density_rad_s_rt_hz: f64,
    /// Accelerometer bias random walk K, m/s³/√Hz (m/s²/s/√Hz). Default 0.
    pub accel_bias_random_walk_m_s3_rt_hz: f64,
    /// Gyroscope bias random walk K, rad/s²/√Hz. Default 0.
    pub gyro_bias_random_walk_rad_s2_rt_hz: f64,
    /// Accelerometer bias correlation time T_c, s (0 = pure random walk). Default 0.
    pub accel_bias_correlation_time_s: f64,
    /// Gyroscope bias correlation time T_c, s (0 = pure random walk). Default 0.
    pub gyro_bias_correlation_time_s: f64,
    /// Accelerometer turn-on bias σ_on per axis, m/s² (drawn once per run). Default 0.
    pub accel_turn_on_bias_std_m_s2: f64,
    /// Gyroscope turn-on bias σ_on per axis, rad/s. Default 0.
    pub gyro_turn_on_bias_std_rad_s: f64,
}

impl Default for ImuParams {
    fn default() -> Self {
        Self {
            rate_hz: 250.0,
            noise_enabled: true,
            accel_std_m_s2: 0.05,
            gyro_std_rad_s: 0.005,
            accel_noise_density_m_s2_rt_hz: 0.0,
            gyro_noise_density_rad_s_rt_hz: 0.0,
            accel_bias_random_walk_m_s3_rt_hz: 0.0,
            gyro_bias_random_walk_rad_s2_rt_hz: 0.0,
            accel_bias_correlation_time_s: 0.0,
            gyro_bias_correlation_time_s: 0.0,
            accel_turn_on_bias_std_m_s2: 0.0,
            gyro_turn_on_bias_std_rad_s: 0.0,
        }
    }
}

impl ImuParams {
    /// Per-sample white-noise σ (accelerometer m/s², gyroscope rad/s) at `rate_hz`.
    pub fn white_std_per_sample(&self) -> (f64, f64) {
        let per_sample = |legacy: f64, density: f64| {
            if density == 0.0 {
                legacy
            } else {
                (legacy * legacy + density * density * self.rate_hz.max(0.0)).sqrt()
            }
        };
        (
            per_sample(self.accel_std_m_s2, self.accel_noise_density_m_s2_rt_hz),
            per_sample(self.gyro_std_rad_s, self.gyro_noise_density_rad_s_rt_hz),
        )
    }
}

/// One IMU sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImuSample {
    /// Simulation time of the sample, s.
    pub time_s: f64,
    /// Specific force Rᵀ(a − g⃗), g⃗ = [0, 0, −g], body frame (x fwd, y left, z up), m/s².
    pub specific_force_m_s2: [f64; 3],
    /// Angular rate ω, body frame, rad/s.
    pub angular_rate_rad_s: [f64; 3],
}

/// The IMU's current biases (truth, for estimator tests and logs), body frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImuBias {
    /// Accelerometer bias, m/s².
    pub accel_m_s2: [f64; 3],
    /// Gyroscope bias, rad/s.
    pub gyro_rad_s: [f64; 3],
}

/// One bias process with its cached step coefficients.
#[derive(Debug, Clone, Copy)]
struct Bias {
    process: BiasProcess,
    turn_on: [f64; 3],
    walk: [f64; 3],
    cached_dt_s: f64,
    decay: f64,
    drive: f64,
}

impl Bias {
    fn new(process: BiasProcess, turn_on: [f64; 3]) -> Self {
        Self {
            process,
            turn_on,
            walk: [0.0; 3],
            cached_dt_s: f64::NAN,
            decay: 1.0,
            drive: 0.0,
        }
    }

    fn step(&mut self, dt_s: f64, noise: &mut NoiseStream) {
        if self.process.is_constant() || !(dt_s > 0.0 && dt_s.is_finite()) {
            return;
        }
        if (dt_s - self.cached_dt_s).abs() > 1e-12 * dt_s || self.cached_dt_s.is_nan() {
            (self.decay, self.drive) = self.process.coefficients(dt_s);
            self.cached_dt_s = dt_s;
        }
        for w in &mut self.walk {
            *w = self.decay * *w + noise.gaussian(self.drive);
        }
    }

    fn value(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| self.turn_on[i] + self.walk[i])
    }

    fn is_zero(&self) -> bool {
        self.process.is_constant() && self.turn_on == [0.0; 3]
    }
}

/// The IMU of one run.
#[derive(Debug, Clone)]
pub(crate) struct Imu {
    noisy: bool,
    gravity_m_s2: f64,
    accel_std: f64,
    gyro_std: f64,
    schedule: RateSchedule,
    white: NoiseStream,
    bias_noise: NoiseStream,
    accel_bias: Bias,
    gyro_bias: Bias,
    last_sample_s: Option<f64>,
    /// Time and the plant's cumulative impulse Δv (m/s) at the previous sample.
    last_impulse: Option<(f64, [f64; 3])>,
}

impl Imu {
    pub(crate) fn new(p: &ImuParams, global_noise: bool, seed: u64, gravity_m_s2: f64) -> Self {
        let noisy = global_noise && p.noise_enabled;
        let (accel_std, gyro_std) = p.white_std_per_sample();
        let mut turn_on = NoiseStream::new(seed, STREAM_IMU_TURN_ON);
        let (mut ta, mut tg) = ([0.0; 3], [0.0; 3]);
        if noisy {
            ta = turn_on.perturb(ta, p.accel_turn_on_bias_std_m_s2);
            tg = turn_on.perturb(tg, p.gyro_turn_on_bias_std_rad_s);
        }
        let accel = BiasProcess {
            random_walk_density: p.accel_bias_random_walk_m_s3_rt_hz,
            correlation_time_s: p.accel_bias_correlation_time_s,
        };
        let gyro = BiasProcess {
            random_walk_density: p.gyro_bias_random_walk_rad_s2_rt_hz,
            correlation_time_s: p.gyro_bias_correlation_time_s,
        };
        Self {
            noisy,
            gravity_m_s2,
            accel_std,
            gyro_std,
            schedule: RateSchedule::new(p.rate_hz),
            white: NoiseStream::new(seed, STREAM_IMU),
            bias_noise: NoiseStream::new(seed, STREAM_IMU_BIAS),
            accel_bias: Bias::new(accel, ta),
            gyro_bias: Bias::new(gyro, tg),
            last_sample_s: None,
            last_impulse: None,
        }
    }

    pub(crate) fn reset_schedule(&mut self) {
        self.schedule.reset();
        self.last_impulse = None;
    }

    pub(crate) fn bias(&self) -> ImuBias {
        if !self.noisy {
            return ImuBias::default();
        }
        ImuBias {
            accel_m_s2: self.accel_bias.value(),
            gyro_rad_s: self.gyro_bias.value(),
        }
    }

    pub(crate) fn sample(&mut self, truth: &Truth) -> Option<ImuSample> {
        let t = truth.time_s;
        if !self.schedule.due(t) {
            return None;
        }
        let v = &truth.vehicle;
        // The acceleration at the sample instant plus the mean of the impulses over the
        // sample interval (an IMU integrates delta-velocity): the plant's ground touchdown
        // stops the vehicle within one physics step and a cable snap jerks it, with no
        // finite acceleration at any instant, so a point sample alone misses them and an
        // INS integrating it keeps "moving" after touchdown (the EKF's height ran 0.6 m into
        // the ground on landing). Smooth motion: unchanged (no impulse).
        let mut a = v.acceleration_m_s2;
        if let Some((t0, j0)) = self.last_impulse {
            if t > t0 {
                for i in 0..3 {
                    a[i] += (v.impulse_dv_m_s[i] - j0[i]) / (t - t0);
                }
            }
        }
        self.last_impulse = Some((t, v.impulse_dv_m_s));
        // a − g⃗ with g⃗ = [0, 0, −g], then into the body frame.
        let inertial = [a[0], a[1], a[2] + self.gravity_m_s2];
        let mut s = ImuSample {
            time_s: t,
            specific_force_m_s2: inertial_to_body(v.euler_rad, inertial),
            angular_rate_rad_s: v.body_rate_rad_s,
        };
        if self.noisy {
            s.specific_force_m_s2 = self.white.perturb(s.specific_force_m_s2, self.accel_std);
            s.angular_rate_rad_s = self.white.perturb(s.angular_rate_rad_s, self.gyro_std);
            if let Some(prev) = self.last_sample_s {
                let dt = t - prev;
                self.accel_bias.step(dt, &mut self.bias_noise);
                self.gyro_bias.step(dt, &mut self.bias_noise);
            }
            if !self.accel_bias.is_zero() {
                let b = self.accel_bias.value();
                for (f, b) in s.specific_force_m_s2.iter_mut().zip(b) {
                    *f += b;
                }
            }
            if !self.gyro_bias.is_zero() {
                let b = self.gyro_bias.value();
                for (w, b) in s.angular_rate_rad_s.iter_mut().zip(b) {
                    *w += b;
                }
            }
        }
        self.last_sample_s = Some(t);
        Some(s)
    }
}
