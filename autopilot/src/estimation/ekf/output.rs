//! # Output predictor: the state at the IMU rate, tracking the delayed filter
//!
//! The filter core lives at the delayed horizon t_h = t_now − d and updates at the filter
//! rate (`downsample`, ≈ 100 Hz). What the controllers need is the state at t_now at the
//! IMU rate. As PX4 EKF2's output predictor does, a strapdown INS runs on every IMU sample
//! (`predict::propagate_nominal` with the core's biases) and is pulled toward the core:
//!
//! - every INS state is kept in a ring with its time; at each filter update the entry at
//!   the core's time t_h is taken out and compared with the core (same time, so the
//!   difference is the INS's tracking error, not motion);
//! - attitude: the error rotation δ = Log(q_insᵀ ⊗ q_core) (body frame) is fed back as an
//!   extra delta angle δ·g_att on every IMU step, g_att = ½·dt_imu / max(d, dt_imu) (EKF2's
//!   gain, a damping ratio near 0.7 whatever the delay);
//! - velocity and position: a PI complementary filter with EKF2's gains, correction
//!   e·k + Σe·k²·0.1, k = dt_filter / τ (τ = [`TAU_VEL_S`], [`TAU_POS_S`]: EKF2_TAU_VEL /
//!   EKF2_TAU_POS defaults), added to the current INS state **and every entry of the
//!   ring** (so the correction loop has no delay and the comparison at the next update is
//!   against corrected history);
//! - a reset of the core (position, velocity, yaw, attitude, a restart) rebuilds the INS
//!   exactly: the core's state integrated through the IMU intervals not yet consumed, and
//!   the integrators cleared — a reset is a jump the output must take at once.
//!
//! Cost per IMU sample: one strapdown step; per filter update: one quaternion product and
//! 6 additions per ring entry (≈ 30 at 250 Hz with a 110 ms horizon). The previous design
//! re-integrated the whole horizon after every fusion (≈ 60 times a second with GNSS, baro
//! and magnetometer: ≈ 1 700 strapdown steps per simulated second); this one needs ≈ 250.
//!
//! Inputs: [`ImuStep`]s (body frame, SI), the core ([`FilterCore`]), now. Output: the
//! nominal state at the newest IMU sample, its bias-corrected rate and specific force.

use super::delay::Ring;
use super::filter::FilterCore;
use super::math::{self, Quat, Vec3};
use super::predict::{self, ImuStep};
use super::state::NominalState;

/// Velocity tracking time constant, s (EKF2_TAU_VEL default).
pub const TAU_VEL_S: f64 = 0.25;
/// Position tracking time constant, s (EKF2_TAU_POS default).
pub const TAU_POS_S: f64 = 0.25;
/// Largest time constant accepted, s (EKF2's clamp).
const TAU_MAX_S: f64 = 10.0;
/// Weight of the integral term relative to k² (EKF2's 0.1).
const INTEGRAL_WEIGHT: f64 = 0.1;

/// One INS state in the history ring.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct InsSample {
    time_s: f64,
    attitude: Quat,
    velocity_m_s: Vec3,
    position_m: Vec3,
}

/// The state at the newest IMU sample (see the module header).
#[derive(Debug, Clone)]
pub struct OutputState {
    /// Nominal state carried to `time_s` (biases: the core's).
    pub x: NominalState,
    /// Time of the newest IMU sample integrated, s.
    pub time_s: f64,
    /// Bias-corrected body rate of the newest sample, rad/s.
    pub body_rate_rad_s: Vec3,
    /// Bias-corrected specific force of the newest sample, m/s².
    pub specific_force_m_s2: Vec3,
    history: Ring<InsSample>,
    /// Attitude feedback per IMU step, body-frame rotation vector, rad.
    delta_angle_corr: Vec3,
    vel_err_integral: Vec3,
    pos_err_integral: Vec3,
    dt_imu_avg_s: f64,
    dt_filter_avg_s: f64,
    last_correction_s: Option<f64>,
}

impl OutputState {
    /// An output at `x`, `time_s`, with room for `capacity` IMU samples of history.
    pub fn new(x: NominalState, time_s: f64, capacity: usize) -> Self {
        Self {
            x,
            time_s,
            body_rate_rad_s: [0.0; 3],
            specific_force_m_s2: [0.0; 3],
            history: Ring::with_capacity(capacity),
            delta_angle_corr: [0.0; 3],
            vel_err_integral: [0.0; 3],
            pos_err_integral: [0.0; 3],
            dt_imu_avg_s: 0.0,
            dt_filter_avg_s: 0.0,
            last_correction_s: None,
        }
    }

    /// Restart at `x`, `time_s` (history and integrators cleared, storage kept).
    pub fn restart(&mut self, x: NominalState, time_s: f64) {
        self.x = x;
        self.time_s = time_s;
        self.history.clear();
        self.delta_angle_corr = [0.0; 3];
        self.vel_err_integral = [0.0; 3];
        self.pos_err_integral = [0.0; 3];
        self.last_correction_s = None;
    }

    /// Advance by one IMU step (with the attitude feedback) and record the result.
    pub fn advance(&mut self, step: &ImuStep) {
        let dt = step.dt_s;
        if dt > 0.0 {
            self.dt_imu_avg_s = if self.dt_imu_avg_s > 0.0 {
                0.8 * self.dt_imu_avg_s + 0.2 * dt
            } else {
                dt
            };
            let mut s = *step;
            s.gyro_rad_s = math::add(s.gyro_rad_s, math::scale(self.delta_angle_corr, 1.0 / dt));
            self.x = predict::propagate_nominal(&self.x, &s).0;
        }
        self.set_newest(step);
        self.history.push(InsSample {
            time_s: self.time_s,
            attitude: self.x.attitude,
            velocity_m_s: self.x.velocity_m_s,
            position_m: self.x.position_m,
        });
    }

    fn set_newest(&mut self, step: &ImuStep) {
        self.time_s = step.sample.time_s;
        self.body_rate_rad_s = math::sub(step.sample.gyro_rad_s, self.x.gyro_bias_rad_s);
        self.specific_force_m_s2 = math::sub(step.sample.accel_m_s2, self.x.accel_bias_m_s2);
    }

    /// One filter update happened: pull the INS toward the core (see the module header).
    pub fn correct(&mut self, core: &FilterCore) {
        let th = core.time_s;
        self.x.gyro_bias_rad_s = core.x.gyro_bias_rad_s;
        self.x.accel_bias_m_s2 = core.x.accel_bias_m_s2;
        self.x.baro_bias_m = core.x.baro_bias_m;
        let mut delayed = None;
        while self.history.front().is_some_and(|s| s.time_s <= th) {
            delayed = self.history.pop_front();
        }
        let Some(d) = delayed else {
            return;
        };
        if let Some(last) = self.last_correction_s {
            let dt = (th - last).clamp(1e-4, 0.03);
            self.dt_filter_avg_s = if self.dt_filter_avg_s > 0.0 {
                0.8 * self.dt_filter_avg_s + 0.2 * dt
            } else {
                dt
            };
        }
        self.last_correction_s = Some(th);
        let dt_imu = self.dt_imu_avg_s.max(1e-4);
        let dt_filter = if self.dt_filter_avg_s > 0.0 {
            self.dt_filter_avg_s
        } else {
            dt_imu
        };
        // Attitude: a rate feedback spread over the next IMU steps.
        let q_err = math::quat_mul(math::quat_conj(d.attitude), core.x.attitude);
        let delta = math::rotation_vector_from_quat(q_err);
        let delay = (self.time_s - th).max(dt_imu);
        self.delta_angle_corr = math::scale(delta, 0.5 * dt_imu / delay);
        // Velocity and position: PI complementary filter applied to the whole history.
        let k_vel = dt_filter / TAU_VEL_S.clamp(dt_filter, TAU_MAX_S);
        let k_pos = dt_filter / TAU_POS_S.clamp(dt_filter, TAU_MAX_S);
        let vel_err = math::sub(core.x.velocity_m_s, d.velocity_m_s);
        let pos_err = math::sub(core.x.position_m, d.position_m);
        self.vel_err_integral = math::add(self.vel_err_integral, vel_err);
        self.pos_err_integral = math::add(self.pos_err_integral, pos_err);
        let dv = math::add(
            math::scale(vel_err, k_vel),
            math::scale(self.vel_err_integral, k_vel * k_vel * INTEGRAL_WEIGHT),
        );
        let dp = math::add(
            math::scale(pos_err, k_pos),
            math::scale(self.pos_err_integral, k_pos * k_pos * INTEGRAL_WEIGHT),
        );
        self.x.velocity_m_s = math::add(self.x.velocity_m_s, dv);
        self.x.position_m = math::add(self.x.position_m, dp);
        for s in self.history.iter_mut() {
            s.velocity_m_s = math::add(s.velocity_m_s, dv);
            s.position_m = math::add(s.position_m, dp);
        }
    }

    /// Rebuild exactly after a reset of the core: the core's state carried through the IMU
    /// intervals not yet consumed. `last_sample` is the newest sample seen (for the rate
    /// when the buffer is empty).
    pub fn rebuild(
        &mut self,
        core: &FilterCore,
        buffer: &Ring<ImuStep>,
        last_sample: Option<&ImuStep>,
    ) {
        self.restart(core.x, core.time_s);
        if let Some(s) = last_sample {
            self.set_newest(s);
            self.time_s = core.time_s;
        }
        for step in buffer.iter() {
            self.advance(step);
        }
    }
}
