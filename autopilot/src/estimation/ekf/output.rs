//! # The output state at the current time (the delayed horizon carried to now)
//!
//! The filter core lives at t_h = t_now − d. What the controllers need is the state at
//! t_now: the core's nominal state integrated through the buffered IMU samples between t_h
//! and t_now with the same strapdown step (`predict::propagate_nominal`) and the core's
//! biases.
//!
//! **Why exact re-integration rather than EKF2's output predictor.** EKF2 runs a second,
//! complementary-filter INS at the IMU rate and pulls it toward the delayed EKF with time
//! constants (`EKF2_TAU_VEL`/`EKF2_TAU_POS`, 0.25 s), because on a flight controller the
//! re-integration of the whole horizon at every fusion was too expensive. Here:
//! - while nothing is fused, the output advances by one strapdown step per IMU sample, and
//!   the identity "output = core carried through the buffer" holds exactly (the same
//!   deterministic function of the same inputs);
//! - after a fusion or reset changed the core, the output is rebuilt by re-integrating the
//!   buffer (once per IMU step, however many groups were fused in it).
//!
//! Cost, measured with callgrind on the `ekf` bench (instruction counts hold on a loaded
//! machine): one strapdown step ≈ 330 instructions, one covariance prediction ≈ 5 000.
//! With the `gps` profile (GNSS 10 Hz, 110 ms horizon ≈ 28 samples at 250 Hz; baro and
//! magnetometer at 50 Hz on the same ticks) the rebuilds come 50 times a second: 50 × 28 ×
//! 330 ≈ 0.46 M instructions per simulated second, ≈ 1.8 k per IMU sample, next to the
//! 16 k per IMU sample of the whole filter. Re-propagating the state *and covariance*
//! from a delayed GNSS sample instead (a filter at the current time with a state history)
//! would cost 10 × 28 × 5 000 ≈ 1.4 M instructions per second for GNSS alone (≈ 5.6 k per
//! IMU sample, three times the rebuilds), and grow with every delayed source (a 200 Hz
//! mocap with a few ms of delay).
//!
//! The result: the output is the optimal delayed estimate carried forward without the
//! complementary filter's tracking lag, at a bounded cost.

use super::delay::Ring;
use super::filter::FilterCore;
use super::math::{self, Vec3};
use super::predict::{self, ImuStep};
use super::state::NominalState;

/// The state at the newest IMU sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutputState {
    /// Nominal state carried to `time_s`.
    pub x: NominalState,
    /// Time of the newest IMU sample integrated, s.
    pub time_s: f64,
    /// Bias-corrected body rate of the newest sample, rad/s.
    pub body_rate_rad_s: Vec3,
    /// Bias-corrected specific force of the newest sample, m/s².
    pub specific_force_m_s2: Vec3,
}

impl OutputState {
    /// Advance by one IMU step.
    pub fn advance(&mut self, step: &ImuStep) {
        self.x = predict::propagate_nominal(&self.x, step).0;
        self.time_s = step.sample.time_s;
        self.body_rate_rad_s = math::sub(step.sample.gyro_rad_s, self.x.gyro_bias_rad_s);
        self.specific_force_m_s2 = math::sub(step.sample.accel_m_s2, self.x.accel_bias_m_s2);
    }

    /// Rebuild from the core and the IMU samples not yet consumed. `last_sample` is the
    /// newest sample seen (for the rate when the buffer is empty).
    pub fn rebuild(
        &mut self,
        core: &FilterCore,
        buffer: &Ring<ImuStep>,
        last_sample: Option<&ImuStep>,
    ) {
        self.x = core.x;
        self.time_s = core.time_s;
        if let Some(s) = last_sample {
            self.body_rate_rad_s = math::sub(s.sample.gyro_rad_s, core.x.gyro_bias_rad_s);
            self.specific_force_m_s2 = math::sub(s.sample.accel_m_s2, core.x.accel_bias_m_s2);
        }
        for step in buffer.iter() {
            self.advance(step);
        }
    }
}
