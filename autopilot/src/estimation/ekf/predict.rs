//! # Prediction: strapdown integration of one IMU sample and the covariance step
//!
//! Input: an [`ImuStep`]: the interval dt between two [`ImuSample`]s (body-frame specific
//! force f_m, m/s², and angular rate ω_m, rad/s, instantaneous values at their sample
//! times, as HIL_SENSOR carries them; dt from the sample times) and the interval's mean
//! rate and specific force, the average of the two samples — the trapezoidal integral, so
//! the attitude and velocity carry no half-sample time shift (a zero-order hold of the
//! newest sample would lag by dt/2, 2 ms at 250 Hz, ≈ 2 mrad at 1 rad/s). Output: the
//! nominal state and the error covariance at the interval's end.
//!
//! Nominal (paper frames, gravity g = [0, 0, −g₀]): with ω = ω̄_m − b_g, a = f̄_m − b_a,
//! - q⁺ = q ⊗ Exp(ω·dt);
//! - v⁺ = v + (R_½·a + g)·dt with R_½ the attitude at mid-interval, q ⊗ Exp(ω·dt/2)
//!   (second-order accurate in the attitude, which matters for a rotating vehicle);
//! - p⁺ = p + ½(v + v⁺)·dt (trapezoid).
//!
//! Error state (Solà 2017, §7.2, body-frame attitude error), first order in dt:
//! - δp⁺ = δp + δv·dt
//! - δv⁺ = δv − R_½`[a]×`·δθ·dt − R_½·δb_a·dt + n_v, var(n_v) = σ_a²·dt·I
//! - δθ⁺ = R{ω·dt}ᵀ·δθ − δb_g·dt + n_θ, var(n_θ) = σ_g²·dt·I (R{·}: rotation of a vector)
//! - δb⁺ = δb + n_b, var = σ_b²·dt (random walks of both IMU biases and the baro bias)
//!
//! σ are spectral densities (`EKF2_ACC_NOISE` etc., see `params`). P⁺ = F·P·Fᵀ + Q is
//! evaluated block-sparse and in place ([`propagate_covariance`]): F differs from I only in
//! 5 of its 3×3 blocks (the p, v and θ rows), so only those 9 rows of P change — their
//! upper triangle is computed and mirrored. With the filter update at ≈ 100 Hz
//! (`downsample`), dt is the combined interval.

use super::math::{self, Mat3, Vec3};
use super::state::{idx, Matrix, NominalState, N};

/// Standard gravity, m/s² (the paper's g).
pub const GRAVITY_M_S2: f64 = 9.81;

/// One IMU sample, body frame (x fwd, y left, z up).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuSample {
    /// Sample time, s (simulation clock).
    pub time_s: f64,
    /// Angular rate ω_m, rad/s.
    pub gyro_rad_s: Vec3,
    /// Specific force f_m, m/s² (reads +g₀ on z at rest, level).
    pub accel_m_s2: Vec3,
}

impl ImuSample {
    /// Largest accepted |ω_m|, rad/s (≈ 2000 °/s full scale of a MEMS gyro, with margin).
    pub const GYRO_MAX_RAD_S: f64 = 50.0;
    /// Largest accepted |f_m|, m/s² (≈ 32 g).
    pub const ACCEL_MAX_M_S2: f64 = 320.0;

    /// True when the sample is finite and within the sensor ranges.
    pub fn is_valid(&self) -> bool {
        self.time_s.is_finite()
            && math::finite3(self.gyro_rad_s)
            && math::finite3(self.accel_m_s2)
            && math::norm(self.gyro_rad_s) <= Self::GYRO_MAX_RAD_S
            && math::norm(self.accel_m_s2) <= Self::ACCEL_MAX_M_S2
    }
}

/// One integration interval, as buffered for the delayed horizon.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuStep {
    /// The sample that ends the interval.
    pub sample: ImuSample,
    /// Interval since the previous sample, s.
    pub dt_s: f64,
    /// Mean rate over the interval (average of its two samples), rad/s.
    pub gyro_rad_s: Vec3,
    /// Mean specific force over the interval, m/s².
    pub accel_m_s2: Vec3,
}

impl ImuStep {
    /// The interval from `previous` (if any) to `sample`.
    pub fn between(previous: Option<&ImuSample>, sample: &ImuSample, dt_s: f64) -> Self {
        let (gyro, accel) = match previous {
            Some(p) => (
                math::scale(math::add(p.gyro_rad_s, sample.gyro_rad_s), 0.5),
                math::scale(math::add(p.accel_m_s2, sample.accel_m_s2), 0.5),
            ),
            None => (sample.gyro_rad_s, sample.accel_m_s2),
        };
        Self {
            sample: *sample,
            dt_s,
            gyro_rad_s: gyro,
            accel_m_s2: accel,
        }
    }
}

/// Process-noise densities, squared (variance per second).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    /// σ_g², (rad/s)²/Hz.
    pub gyro: f64,
    /// σ_a², (m/s²)²/Hz.
    pub accel: f64,
    /// Gyro-bias random walk, (rad/s²)²/Hz.
    pub gyro_bias: f64,
    /// Accel-bias random walk, (m/s³)²/Hz.
    pub accel_bias: f64,
    /// Baro-bias random walk, (m/s)²/Hz.
    pub baro_bias: f64,
}

/// Bias-corrected mean rate and specific force of a step.
#[inline]
fn corrected(x: &NominalState, imu: &ImuStep) -> (Vec3, Vec3) {
    (
        math::sub(imu.gyro_rad_s, x.gyro_bias_rad_s),
        math::sub(imu.accel_m_s2, x.accel_bias_m_s2),
    )
}

/// Strapdown step of the nominal state over `imu.dt_s` (see the module header).
/// Returns the new state and the mid-interval rotation used (for the covariance step).
pub fn propagate_nominal(x: &NominalState, imu: &ImuStep) -> (NominalState, Mat3) {
    let dt = imu.dt_s;
    let (omega, accel) = corrected(x, imu);
    // One half-step rotation serves twice: q_½ = q ⊗ Exp(ω·dt/2), q⁺ = q_½ ⊗ Exp(ω·dt/2).
    let dq_half = math::quat_from_rotation_vector(math::scale(omega, 0.5 * dt));
    let q_half = math::quat_mul(x.attitude, dq_half);
    let r_half = math::quat_to_rotation(q_half);
    let q_next = math::quat_normalise(math::quat_mul(q_half, dq_half));
    let mut acc_world = math::mat_vec(&r_half, accel);
    acc_world[2] -= GRAVITY_M_S2;
    let v_next = math::add(x.velocity_m_s, math::scale(acc_world, dt));
    let p_next = math::add(
        x.position_m,
        math::scale(math::add(x.velocity_m_s, v_next), 0.5 * dt),
    );
    (
        NominalState {
            position_m: p_next,
            velocity_m_s: v_next,
            attitude: q_next,
            ..*x
        },
        r_half,
    )
}

/// The non-identity blocks of the error transition F over one step.
#[derive(Debug, Clone, Copy)]
struct Transition {
    dt: f64,
    /// ∂δv⁺/∂δθ = −R_½·`[a]×`·dt.
    v_theta: Mat3,
    /// ∂δv⁺/∂δb_a = −R_½·dt.
    v_ba: Mat3,
    /// ∂δθ⁺/∂δθ = R{ω·dt}ᵀ.
    theta_theta: Mat3,
}

impl Transition {
    fn new(x_before: &NominalState, imu: &ImuStep, r_half: &Mat3) -> Self {
        let dt = imu.dt_s;
        let (omega, accel) = corrected(x_before, imu);
        let ra = math::mat_mul(r_half, &math::skew(accel));
        let mut v_theta = [[0.0; 3]; 3];
        let mut v_ba = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                v_theta[i][j] = -ra[i][j] * dt;
                v_ba[i][j] = -r_half[i][j] * dt;
            }
        }
        let step = math::quat_to_rotation(math::quat_from_rotation_vector(math::scale(omega, dt)));
        Self {
            dt,
            v_theta,
            v_ba,
            theta_theta: math::transpose(&step),
        }
    }

    /// Row `r` (0..9: the δp, δv, δθ rows, the only ones of F that differ from I) of F·m.
    #[inline]
    fn row_times(&self, r: usize, m: &Matrix) -> [f64; N] {
        let (v, a, bg, ba) = (idx::VEL, idx::ATT, idx::GYRO_BIAS, idx::ACCEL_BIAS);
        let mut out = [0.0; N];
        match r {
            0..=2 => {
                let i = r;
                for j in 0..N {
                    out[j] = m[i][j] + self.dt * m[v + i][j];
                }
            }
            3..=5 => {
                let i = r - 3;
                let (t, b) = (&self.v_theta[i], &self.v_ba[i]);
                for j in 0..N {
                    out[j] = m[v + i][j]
                        + t[0] * m[a][j]
                        + t[1] * m[a + 1][j]
                        + t[2] * m[a + 2][j]
                        + b[0] * m[ba][j]
                        + b[1] * m[ba + 1][j]
                        + b[2] * m[ba + 2][j];
                }
            }
            _ => {
                let i = r - 6;
                let t = &self.theta_theta[i];
                for j in 0..N {
                    out[j] = t[0] * m[a][j] + t[1] * m[a + 1][j] + t[2] * m[a + 2][j]
                        - self.dt * m[bg + i][j];
                }
            }
        }
        out
    }

    /// (x·Fᵀ)_c for a row vector x: column c of F·xᵀ, i.e. row c of F applied to x.
    #[inline]
    fn apply_to_vector(&self, c: usize, x: &[f64; N]) -> f64 {
        let (v, a, bg, ba) = (idx::VEL, idx::ATT, idx::GYRO_BIAS, idx::ACCEL_BIAS);
        match c {
            0..=2 => x[c] + self.dt * x[v + c],
            3..=5 => {
                let i = c - 3;
                let (t, b) = (&self.v_theta[i], &self.v_ba[i]);
                x[c] + t[0] * x[a]
                    + t[1] * x[a + 1]
                    + t[2] * x[a + 2]
                    + b[0] * x[ba]
                    + b[1] * x[ba + 1]
                    + b[2] * x[ba + 2]
            }
            6..=8 => {
                let i = c - 6;
                let t = &self.theta_theta[i];
                t[0] * x[a] + t[1] * x[a + 1] + t[2] * x[a + 2] - self.dt * x[bg + i]
            }
            _ => x[c],
        }
    }
}

/// Number of leading error states whose rows of F differ from the identity (δp, δv, δθ).
const MOVING: usize = 9;

/// P⁺ = F·P·Fᵀ + Q for the step `imu` from `x_before` (`r_half` from
/// [`propagate_nominal`]), in place. Returns false, with `p` unchanged, if the result is
/// not finite.
///
/// Structure used: F = I except in the δp, δv, δθ rows (`MOVING`), so
/// - A = F·P differs from P only in those 9 rows (each a sparse combination of P's rows);
/// - P⁺ = A·Fᵀ differs from A only in those 9 columns; by symmetry P⁺'s 9 moving rows hold
///   every changed entry: P⁺[i][j] = (row j of F)·A[i] for i < 9, and the bias block is
///   untouched. Only the upper triangle of the moving rows is computed (45 + 63 entries,
///   each ≤ 7 multiply–adds) and mirrored; no 16×16 temporary, no dense product.
pub fn propagate_covariance(
    p: &mut Matrix,
    x_before: &NominalState,
    imu: &ImuStep,
    r_half: &Mat3,
    noise: &ProcessNoise,
) -> bool {
    let dt = imu.dt_s;
    let f = Transition::new(x_before, imu, r_half);
    let mut a = [[0.0; N]; MOVING];
    for (r, row) in a.iter_mut().enumerate() {
        *row = f.row_times(r, p);
    }
    let mut out = [[0.0; N]; MOVING];
    for i in 0..MOVING {
        for j in i..N {
            out[i][j] = f.apply_to_vector(j, &a[i]);
        }
    }
    let q = [
        (idx::VEL, noise.accel * dt),
        (idx::ATT, noise.gyro * dt),
        (idx::GYRO_BIAS, noise.gyro_bias * dt),
        (idx::ACCEL_BIAS, noise.accel_bias * dt),
    ];
    for (start, var) in q {
        for k in 0..3 {
            let i = start + k;
            if i < MOVING {
                out[i][i] += var;
            }
        }
    }
    let diag_finite = (0..MOVING).all(|i| out[i][i].is_finite());
    let bias_q = [
        (idx::GYRO_BIAS, noise.gyro_bias * dt),
        (idx::ACCEL_BIAS, noise.accel_bias * dt),
    ];
    let bias_finite = bias_q
        .iter()
        .all(|&(s, v)| (0..3).all(|k| (p[s + k][s + k] + v).is_finite()));
    if !diag_finite || !bias_finite {
        return false;
    }
    for i in 0..MOVING {
        for j in i..N {
            p[i][j] = out[i][j];
            p[j][i] = out[i][j];
        }
    }
    for (start, var) in bias_q {
        for k in 0..3 {
            p[start + k][start + k] += var;
        }
    }
    p[idx::BARO_BIAS][idx::BARO_BIAS] += noise.baro_bias * dt;
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn given_level_vehicle_at_rest_when_propagated_then_it_stays_put() {
        let x = NominalState::default();
        let imu = ImuSample {
            time_s: 0.004,
            gyro_rad_s: [0.0; 3],
            accel_m_s2: [0.0, 0.0, GRAVITY_M_S2],
        };
        let step = ImuStep::between(Some(&imu), &imu, 0.004);
        let mut y = x;
        for _ in 0..1000 {
            y = propagate_nominal(&y, &step).0;
        }
        assert!(math::norm(y.position_m) < 1e-12 && math::norm(y.velocity_m_s) < 1e-12);
    }

    #[test]
    fn given_constant_yaw_rate_when_propagated_then_yaw_integrates_exactly() {
        let mut x = NominalState::default();
        let imu = ImuSample {
            time_s: 0.0,
            gyro_rad_s: [0.0, 0.0, 0.5],
            accel_m_s2: [0.0, 0.0, GRAVITY_M_S2],
        };
        let step = ImuStep::between(None, &imu, 0.004);
        for _ in 0..250 {
            x = propagate_nominal(&x, &step).0;
        }
        assert!((x.euler_rad()[2] - 0.5).abs() < 1e-12);
    }

    /// F·P·Fᵀ by the sparse path equals the dense product.
    #[test]
    fn given_random_covariance_when_propagated_then_sparse_equals_dense_product() {
        let x = NominalState {
            attitude: math::quat_from_euler([0.2, -0.1, 0.7]),
            gyro_bias_rad_s: [0.01, -0.02, 0.005],
            accel_bias_m_s2: [0.1, 0.0, -0.05],
            ..NominalState::default()
        };
        let imu = ImuSample {
            time_s: 0.0,
            gyro_rad_s: [0.3, -0.2, 0.1],
            accel_m_s2: [0.5, 0.2, 9.0],
        };
        let step = ImuStep::between(None, &imu, 0.004);
        let (_, r_half) = propagate_nominal(&x, &step);
        // A symmetric PD matrix: A·Aᵀ + I with A pseudo-random.
        let mut a = [[0.0; N]; N];
        let mut s: u64 = 12345;
        for row in a.iter_mut() {
            for v in row.iter_mut() {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *v = ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
            }
        }
        let mut p = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                p[i][j] =
                    (0..N).map(|k| a[i][k] * a[j][k]).sum::<f64>() + if i == j { 1.0 } else { 0.0 };
            }
        }
        let zero = ProcessNoise {
            gyro: 0.0,
            accel: 0.0,
            gyro_bias: 0.0,
            accel_bias: 0.0,
            baro_bias: 0.0,
        };
        let mut out = p;
        assert!(propagate_covariance(&mut out, &x, &step, &r_half, &zero));
        // Dense F, built from its blocks.
        let t = Transition::new(&x, &step, &r_half);
        let mut f = [[0.0; N]; N];
        for (i, row) in f.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        for i in 0..3 {
            f[idx::POS + i][idx::VEL + i] = t.dt;
            f[idx::ATT + i][idx::GYRO_BIAS + i] = -t.dt;
            for j in 0..3 {
                f[idx::VEL + i][idx::ATT + j] = t.v_theta[i][j];
                f[idx::VEL + i][idx::ACCEL_BIAS + j] = t.v_ba[i][j];
                f[idx::ATT + i][idx::ATT + j] = t.theta_theta[i][j];
            }
        }
        for i in 0..N {
            for j in 0..N {
                let mut d = 0.0;
                for k in 0..N {
                    for l in 0..N {
                        d += f[i][k] * p[k][l] * f[j][l];
                    }
                }
                assert!(
                    (d - out[i][j]).abs() < 1e-12 * (1.0 + d.abs()),
                    "({i},{j}) {d} vs {}",
                    out[i][j]
                );
            }
        }
    }
}
