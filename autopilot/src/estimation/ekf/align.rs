//! # Ground alignment from still IMU data
//!
//! Before the filter starts, IMU samples are averaged over `EKF2_ALIGN_TIME` seconds. If
//! the vehicle was still over the window (per-axis standard deviation of the specific force
//! ≤ [`ACCEL_STILL_STD_M_S2`] and of the rate ≤ [`GYRO_STILL_STD_RAD_S`], mean specific
//! force within ±[`GRAVITY_TOLERANCE`] of g), the **coarse alignment** is:
//! - tilt from the mean specific force f̄ = Rᵀ·[0, 0, g] = g·[−sin θ, cos θ sin φ, cos θ
//!   cos φ]: φ = atan2(f̄_y, f̄_z), θ = atan2(−f̄_x, √(f̄_y² + f̄_z²));
//! - gyro bias = the mean rate (the earth's rate, 7.3e-5 rad/s, is below the bias floor);
//! - heading from the magnetometer (done by the caller with the tilt found here, `mag`),
//!   else yaw 0 with a π uncertainty and "yaw not aligned".
//!
//! Otherwise the window restarts. Initial covariances: tilt `EKF2_ANGERR_INIT` (PX4's
//! after-gravity-alignment uncertainty; it also covers the accel-bias ambiguity b_a/g, which
//! no estimator can resolve until the vehicle rotates or changes thrust), gyro bias the
//! window's standard error (≥ [`GYRO_BIAS_STD_FLOOR_RAD_S`]), accel bias `EKF2_ABIAS_INIT`.

use super::math::{self, Quat, Vec3};
use super::predict::{ImuSample, GRAVITY_M_S2};

/// Largest per-axis standard deviation of the specific force while "still", m/s².
pub const ACCEL_STILL_STD_M_S2: f64 = 0.5;
/// Largest per-axis standard deviation of the rate while "still", rad/s.
pub const GYRO_STILL_STD_RAD_S: f64 = 0.05;
/// Accepted |f̄| / g − 1.
pub const GRAVITY_TOLERANCE: f64 = 0.1;
/// Smallest initial gyro-bias standard deviation after alignment, rad/s.
pub const GYRO_BIAS_STD_FLOOR_RAD_S: f64 = 1e-3;

/// The coarse alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoarseAlignment {
    /// Attitude with yaw 0.
    pub tilt: Quat,
    /// Mean rate over the window, rad/s.
    pub gyro_bias_rad_s: Vec3,
    /// Standard error of that mean, rad/s.
    pub gyro_bias_std_rad_s: f64,
    /// Time of the last sample used, s.
    pub time_s: f64,
}

/// Accumulates still IMU data.
#[derive(Debug, Clone, Default)]
pub struct Alignment {
    start_s: Option<f64>,
    n: u32,
    sum_f: Vec3,
    sum_f2: Vec3,
    sum_w: Vec3,
    sum_w2: Vec3,
    /// Windows discarded because the vehicle moved.
    pub restarts: u32,
}

impl Alignment {
    /// Forget the window.
    pub fn restart(&mut self) {
        let restarts = self.restarts;
        *self = Self {
            restarts,
            ..Self::default()
        };
    }

    /// Add a sample; returns the alignment once `window_s` of still data is in.
    pub fn accumulate(
        &mut self,
        imu: &ImuSample,
        window_s: f64,
        gyro_noise_density: f64,
    ) -> Option<CoarseAlignment> {
        let start = *self.start_s.get_or_insert(imu.time_s);
        self.n += 1;
        for k in 0..3 {
            self.sum_f[k] += imu.accel_m_s2[k];
            self.sum_f2[k] += imu.accel_m_s2[k] * imu.accel_m_s2[k];
            self.sum_w[k] += imu.gyro_rad_s[k];
            self.sum_w2[k] += imu.gyro_rad_s[k] * imu.gyro_rad_s[k];
        }
        let span = imu.time_s - start;
        if span < window_s || self.n < 10 {
            return None;
        }
        let n = f64::from(self.n);
        let mean_f = math::scale(self.sum_f, 1.0 / n);
        let mean_w = math::scale(self.sum_w, 1.0 / n);
        let std = |s2: f64, m: f64| (s2 / n - m * m).max(0.0).sqrt();
        let f_std = (0..3)
            .map(|k| std(self.sum_f2[k], mean_f[k]))
            .fold(0.0, f64::max);
        let w_std = (0..3)
            .map(|k| std(self.sum_w2[k], mean_w[k]))
            .fold(0.0, f64::max);
        let g_ratio = math::norm(mean_f) / GRAVITY_M_S2;
        let still = f_std <= ACCEL_STILL_STD_M_S2
            && w_std <= GYRO_STILL_STD_RAD_S
            && (g_ratio - 1.0).abs() <= GRAVITY_TOLERANCE;
        if !still {
            self.restarts += 1;
            self.restart();
            return None;
        }
        let roll = mean_f[1].atan2(mean_f[2]);
        let pitch = (-mean_f[0]).atan2(mean_f[1].hypot(mean_f[2]));
        // Standard error of the mean rate: white noise of density σ over the window.
        let se = gyro_noise_density / span.max(1e-3).sqrt();
        Some(CoarseAlignment {
            tilt: math::quat_from_euler([roll, pitch, 0.0]),
            gyro_bias_rad_s: mean_w,
            gyro_bias_std_rad_s: (3.0 * se).max(GYRO_BIAS_STD_FLOOR_RAD_S),
            time_s: imu.time_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn given_still_tilted_imu_when_aligned_then_tilt_recovered() {
        let truth = math::quat_from_euler([0.1, -0.15, 0.0]);
        let r = math::quat_to_rotation(truth);
        let f = math::mat_t_vec(&r, [0.0, 0.0, GRAVITY_M_S2]);
        let mut a = Alignment::default();
        let mut out = None;
        for k in 0..300 {
            let imu = ImuSample {
                time_s: k as f64 * 0.004,
                gyro_rad_s: [0.01, 0.0, -0.02],
                accel_m_s2: f,
            };
            out = out.or(a.accumulate(&imu, 1.0, 1e-3));
        }
        let c = out.expect("aligned");
        let e = math::euler_from_quat(c.tilt);
        assert!(
            (e[0] - 0.1).abs() < 1e-12 && (e[1] + 0.15).abs() < 1e-12,
            "{e:?}"
        );
        assert!((c.gyro_bias_rad_s[2] + 0.02).abs() < 1e-12);
    }

    #[test]
    fn given_moving_imu_when_accumulated_then_window_restarts() {
        let mut a = Alignment::default();
        for k in 0..300 {
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            let imu = ImuSample {
                time_s: k as f64 * 0.004,
                gyro_rad_s: [0.0; 3],
                accel_m_s2: [s, 0.0, GRAVITY_M_S2],
            };
            assert!(a.accumulate(&imu, 1.0, 1e-3).is_none());
        }
        assert!(a.restarts >= 1);
    }
}
