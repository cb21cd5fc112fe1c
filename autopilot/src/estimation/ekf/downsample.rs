//! # IMU down-sampling to the filter update rate
//!
//! Input: consecutive IMU intervals ([`ImuStep`]: dt, mean rate ω̄, mean specific force f̄,
//! body frame, s / rad/s / m/s²) at the IMU rate (250 Hz default, up to 1 kHz). Output: one
//! combined interval per filter update (≈ [`FILTER_UPDATE_PERIOD_S`], PX4 EKF2's
//! `EKF2_PREDICT_US` = 10 ms), as the same [`ImuStep`] so the strapdown and covariance
//! steps (`predict`) take it unchanged.
//!
//! Why: the covariance prediction is the filter's dominant cost, and the error state
//! changes slowly compared with the IMU rate; EKF2 predicts the covariance at 100 Hz and
//! carries the state to the IMU rate with an output predictor (`output`). Down-sampling
//! must not lose the motion inside the interval, so it accumulates:
//! - the rotation as a quaternion product, ΔR = Π Exp(ω̄_k·dt_k) — exact for the sampled
//!   rates, so the coning of a vibrating vehicle is kept (what EKF2's down-sampler does
//!   with its accumulated delta quaternion);
//! - the velocity increment in the body frame at the interval's start,
//!   Δv = Σ ΔR(t_k,mid)·f̄_k·dt_k, each piece rotated by the accumulated rotation at its own
//!   mid-point (sculling).
//!
//! The combined interval's mean rate is ω = Log(ΔR)/T and its mean specific force
//! f = Exp(ω·T/2)ᵀ·Δv/T: `predict::propagate_nominal`, which rotates f by the mid-interval
//! attitude, then adds exactly R_start·Δv (the bias corrections are applied to these means,
//! first order in the bias — the biases are small and nearly constant over 10 ms).
//!
//! When is an interval complete: when adding another IMU interval of the current length
//! would take it further from the target than stopping now (T > target − dt/2), so a
//! 250 Hz IMU gives 3-sample (12 ms) intervals, as EKF2's rounding of 2.5 samples does, and
//! a 1 kHz IMU 10-sample ones.

use super::math::{self, Quat, Vec3};
use super::predict::{ImuSample, ImuStep};

/// Target interval of one filter update, s (EKF2's `EKF2_PREDICT_US` default, 10 ms).
pub const FILTER_UPDATE_PERIOD_S: f64 = 0.01;

/// Accumulates IMU intervals into filter-update intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuDownSampler {
    target_s: f64,
    dt_s: f64,
    rotation: Quat,
    delta_velocity: Vec3,
    last: ImuSample,
    count: u32,
}

impl Default for ImuDownSampler {
    fn default() -> Self {
        Self::new(FILTER_UPDATE_PERIOD_S)
    }
}

impl ImuDownSampler {
    /// A down-sampler to intervals of about `target_s`.
    pub fn new(target_s: f64) -> Self {
        Self {
            target_s,
            dt_s: 0.0,
            rotation: math::QUAT_IDENTITY,
            delta_velocity: [0.0; 3],
            last: ImuSample::default(),
            count: 0,
        }
    }

    /// Forget the partial interval.
    pub fn clear(&mut self) {
        *self = Self::new(self.target_s);
    }

    /// IMU intervals accumulated in the partial interval.
    pub fn pending(&self) -> u32 {
        self.count
    }

    /// Add one IMU interval; returns the combined interval once it is complete.
    pub fn push(&mut self, step: &ImuStep) -> Option<ImuStep> {
        let dt = step.dt_s;
        let half = math::quat_from_rotation_vector(math::scale(step.gyro_rad_s, 0.5 * dt));
        let mid = math::quat_mul(self.rotation, half);
        let dv = math::mat_vec(
            &math::quat_to_rotation(mid),
            math::scale(step.accel_m_s2, dt),
        );
        self.delta_velocity = math::add(self.delta_velocity, dv);
        self.rotation = math::quat_normalise(math::quat_mul(mid, half));
        self.dt_s += dt;
        self.last = step.sample;
        self.count += 1;
        if self.dt_s <= self.target_s - 0.5 * dt + 1e-7 {
            return None;
        }
        let out = self.combined();
        self.clear();
        Some(out)
    }

    /// The accumulated interval as one [`ImuStep`] (see the module header).
    fn combined(&self) -> ImuStep {
        let t = self.dt_s;
        if t <= 0.0 {
            return ImuStep {
                sample: self.last,
                dt_s: 0.0,
                gyro_rad_s: self.last.gyro_rad_s,
                accel_m_s2: self.last.accel_m_s2,
            };
        }
        let omega = math::scale(math::rotation_vector_from_quat(self.rotation), 1.0 / t);
        let r_half =
            math::quat_to_rotation(math::quat_from_rotation_vector(math::scale(omega, 0.5 * t)));
        let accel = math::scale(math::mat_t_vec(&r_half, self.delta_velocity), 1.0 / t);
        ImuStep {
            sample: self.last,
            dt_s: t,
            gyro_rad_s: omega,
            accel_m_s2: accel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::ekf::predict::propagate_nominal;
    use crate::estimation::ekf::state::NominalState;

    fn step(t: f64, dt: f64, w: Vec3, f: Vec3) -> ImuStep {
        ImuStep {
            sample: ImuSample {
                time_s: t,
                gyro_rad_s: w,
                accel_m_s2: f,
            },
            dt_s: dt,
            gyro_rad_s: w,
            accel_m_s2: f,
        }
    }

    #[test]
    fn given_250hz_and_1khz_imu_when_down_sampled_then_12ms_and_10ms_intervals() {
        for (dt, n) in [(0.004, 3), (0.001, 10), (0.002, 5)] {
            let mut d = ImuDownSampler::default();
            let mut seen = Vec::new();
            for k in 1..=(3 * n) {
                if let Some(s) = d.push(&step(k as f64 * dt, dt, [0.0; 3], [0.0, 0.0, 9.81])) {
                    seen.push((k, s.dt_s));
                }
            }
            assert_eq!(seen.len(), 3, "dt {dt}: {seen:?}");
            assert_eq!(seen[0].0, n);
            assert!((seen[0].1 - n as f64 * dt).abs() < 1e-12);
        }
    }

    /// Carrying a state through the combined interval equals carrying it through the
    /// IMU intervals one by one (rotating, accelerating vehicle, no bias), to second order.
    #[test]
    fn given_rotating_accelerating_imu_when_combined_then_state_matches_step_by_step() {
        let mut d = ImuDownSampler::default();
        let x0 = NominalState {
            attitude: math::quat_from_euler([0.2, -0.1, 0.5]),
            velocity_m_s: [1.0, -2.0, 0.5],
            ..NominalState::default()
        };
        let mut x = x0;
        let mut combined = None;
        for k in 1..=3 {
            let t = k as f64 * 0.004;
            let w = [0.8 + 0.3 * t * 100.0, -0.5, 1.2];
            let f = [0.5, 1.0 - 10.0 * t, 9.5];
            let s = step(t, 0.004, w, f);
            x = propagate_nominal(&x, &s).0;
            combined = combined.or(d.push(&s));
        }
        let c = combined.expect("complete after 3 samples");
        let y = propagate_nominal(&x0, &c).0;
        let dq = math::quat_mul(math::quat_conj(x.attitude), y.attitude);
        assert!(math::norm(math::rotation_vector_from_quat(dq)) < 1e-9);
        assert!(math::norm(math::sub(x.velocity_m_s, y.velocity_m_s)) < 1e-9);
        // Position: the trapezoid over one 12 ms interval vs three 4 ms ones (a 2nd-order
        // difference in the velocity's curvature, ≪ 1 µm here).
        assert!(math::norm(math::sub(x.position_m, y.position_m)) < 1e-5);
    }
}
