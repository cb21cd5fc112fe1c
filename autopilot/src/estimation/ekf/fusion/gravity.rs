//! # Gravity (levelling) fusion: the accelerometer as a tilt sensor on the ground
//!
//! On the ground and still, the mean specific force over a filter interval is gravity seen
//! in the body frame plus the accelerometer bias: f̄_m = Rᵀ·[0, 0, g] + b_a + n. PX4 EKF2
//! fuses the same observation (its "gravity vector" fusion, `EKF2_IMU_CTRL` bit 2,
//! `EKF2_GRAV_NOISE`).
//!
//! Why it matters: without it, tilt on the ground is learnt only through the velocity and
//! position it makes up (GNSS, constant position), and those corrections act about the
//! *inertial* horizontal axes, mapped to the body-frame attitude error through the
//! estimated heading. With a wrong heading (a 10° error about an oblique axis is ≈ 5° of
//! yaw) part of every tilt correction goes about the wrong axis while the covariance
//! shrinks as if it had not; the remainder (≈ tilt·sin(yaw error)) is then shared with the
//! accelerometer bias by their now unequal variances and never leaves. This observation is
//! in the body frame, its row does not involve the heading, and it corrects the tilt the
//! way it is wrong from the first filter update.
//!
//! Model (body-frame attitude error, q_true = q̂ ⊗ Exp(δθ)): Rᵀ·g_up ≈ u + u × δθ with
//! u = R̂ᵀ·[0, 0, g], so H = [ [u]× | I ] over (δθ, δb_a); one scalar per body axis (each
//! row has two attitude entries and one bias entry). Innovation y = f̄_m − b̂_a − u. The
//! horizontal-bias/tilt ambiguity stays what it physically is (H has both).

use super::Scalar;
use crate::estimation::ekf::math::{self, Vec3};
use crate::estimation::ekf::state::{idx, NominalState};

/// Observation noise per axis, m/s². EKF2_GRAV_NOISE defaults to 1.0 because EKF2 also
/// fuses gravity in flight without aiding (accelerating vehicle); here it is fused only on
/// the ground and still, where the mean of a 12 ms interval carries the accelerometer's
/// white noise (≈ 0.04 m/s² for the simulated MEMS IMU) and little else, so a smaller
/// value, still ≈ 8× that noise (margin for the accelerometer data the velocity
/// prediction uses as well), lets the tilt converge while its variance is large.
/// Measured on the 10°-error alignment test (tilt after 10 s): 1.0 → 0.59°, 0.5 → 0.43°,
/// 0.3 → 0.29°, 0.15 → 0.35°; without the fusion 1.23°.
pub const NOISE_M_S2: f64 = 0.3;

/// Innovation gate, standard deviations.
pub const GATE_SD: f64 = 5.0;

/// Accepted |f̄| / g − 1 (EKF2's 0.9…1.1 g window).
pub const GRAVITY_TOLERANCE: f64 = 0.1;

/// Largest bias-corrected mean rate for "still", rad/s.
pub const STILL_RATE_RAD_S: f64 = 0.05;

/// True when a filter interval with bias-corrected mean specific force `f` and rate `w`
/// looks like a vehicle at rest (gravity only).
pub fn still(f: Vec3, w: Vec3, g: f64) -> bool {
    (math::norm(f) / g - 1.0).abs() <= GRAVITY_TOLERANCE && math::norm(w) <= STILL_RATE_RAD_S
}

/// The three body-axis observations of gravity, from the bias-corrected mean specific
/// force `f` (f̄_m − b̂_a), body frame, m/s².
pub fn observations(x: &NominalState, f: Vec3, g: f64) -> [Scalar; 3] {
    let u = math::mat_t_vec(&x.rotation(), [0.0, 0.0, g]);
    let s = math::skew(u);
    let var = NOISE_M_S2 * NOISE_M_S2;
    let (a, b) = (idx::ATT, idx::ACCEL_BIAS);
    [0, 1, 2].map(|k| {
        // [u]× row k has a zero on its diagonal: two attitude entries.
        let (j1, j2) = ((k + 1) % 3, (k + 2) % 3);
        Scalar {
            h: [(a + j1, s[k][j1]), (a + j2, s[k][j2]), (b + k, 1.0)],
            len: 3,
            innovation: f[k] - u[k],
            variance: var,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// H·δx predicts the change of Rᵀ·g_up + b_a for a small error (finite difference).
    #[test]
    fn given_small_errors_when_linearised_then_rows_match_the_model() {
        let x = NominalState {
            attitude: math::quat_from_euler([0.2, -0.3, 1.1]),
            ..NominalState::default()
        };
        let g = 9.81;
        let dth = [1e-6, -2e-6, 1.5e-6];
        let dba = [3e-6, 1e-6, -2e-6];
        let q = math::quat_mul(x.attitude, math::quat_from_rotation_vector(dth));
        let truth = math::add(
            math::mat_t_vec(&math::quat_to_rotation(q), [0.0, 0.0, g]),
            dba,
        );
        // Innovation of the exact truth equals H·δx to first order.
        let obs = observations(&x, truth, g);
        let mut dx = [0.0; crate::estimation::ekf::state::N];
        dx[idx::ATT..idx::ATT + 3].copy_from_slice(&dth);
        dx[idx::ACCEL_BIAS..idx::ACCEL_BIAS + 3].copy_from_slice(&dba);
        for o in &obs {
            let hdx: f64 = o.entries().iter().map(|&(i, v)| v * dx[i]).sum();
            assert!(
                (hdx - o.innovation).abs() < 1e-10,
                "{hdx} vs {}",
                o.innovation
            );
        }
    }
}
