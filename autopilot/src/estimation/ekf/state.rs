//! # Nominal state, error state and covariance of the error-state EKF
//!
//! Nominal state (what the filter reports), paper frames, SI:
//! - position p (m) and velocity v (m/s), inertial (x north, y west, z up);
//! - attitude q, unit quaternion body → inertial (body x fwd, y left, z up);
//! - gyro bias b_g (rad/s) and accelerometer bias b_a (m/s²), body frame: the IMU reads
//!   ω_m = ω + b_g + n_g and f_m = f + b_a + n_a;
//! - baro height bias b_b (m): the barometer reads h_b = p_z + b_b + n_b.
//!
//! Error state δx (16), the deviation of the truth from the nominal:
//! `[δp(0..3), δv(3..6), δθ(6..9), δb_g(9..12), δb_a(12..15), δb_b(15)]`, with the attitude
//! error a **body-frame** rotation vector, q_true = q ⊗ Exp(δθ) (Solà, "Quaternion
//! kinematics for the error-state Kalman filter", 2017, §7). Its covariance `P` (16×16) is
//! kept symmetric positive-definite: every update is the Joseph form (`fusion`), the
//! diagonal is held within [`VAR_MIN`]…[`VAR_MAX`] by congruence (a row/column scaling that
//! preserves definiteness), and any operation that would leave P non-finite or
//! non-positive-definite is undone.

use super::math::{self, Quat, Vec3};

/// Error-state dimension.
pub const N: usize = 16;

/// Error-state offsets.
pub mod idx {
    /// δp, inertial, m.
    pub const POS: usize = 0;
    /// δv, inertial, m/s.
    pub const VEL: usize = 3;
    /// δθ, body, rad.
    pub const ATT: usize = 6;
    /// δb_g, body, rad/s.
    pub const GYRO_BIAS: usize = 9;
    /// δb_a, body, m/s².
    pub const ACCEL_BIAS: usize = 12;
    /// δb_b, m.
    pub const BARO_BIAS: usize = 15;
}

/// A covariance or any 16×16 matrix over the error state (row-major).
pub type Matrix = [[f64; N]; N];

/// An error-state vector.
pub type ErrorVector = [f64; N];

/// Smallest variance kept per error-state block [pos, vel, att, gyro bias, accel bias, baro
/// bias] (SI units squared): a floor so that no state becomes numerically certain and the
/// filter stops listening.
pub const VAR_MIN: [f64; 6] = [1e-10, 1e-10, 1e-12, 1e-16, 1e-14, 1e-10];

/// Largest variance kept per block: bounds the growth while dead-reckoning for ever and
/// keeps the numbers far from overflow. Attitude ≤ (1 rad)², gyro bias ≤ (0.5 rad/s)²,
/// accel bias ≤ (2 m/s²)².
pub const VAR_MAX: [f64; 6] = [1e8, 1e6, 1.0, 0.25, 4.0, 1e6];

fn block_of(i: usize) -> usize {
    (i / 3).min(5)
}

/// Σ_{k<n} a_k·b_k with four partial sums (shorter dependency chains).
#[inline]
fn dot_prefix(a: &[f64; N], b: &[f64; N], n: usize) -> f64 {
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// The filter's best estimate in its nominal form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalState {
    /// Position, inertial, m.
    pub position_m: Vec3,
    /// Velocity, inertial, m/s.
    pub velocity_m_s: Vec3,
    /// Attitude body → inertial, unit quaternion [w, x, y, z].
    pub attitude: Quat,
    /// Gyro bias, body, rad/s.
    pub gyro_bias_rad_s: Vec3,
    /// Accelerometer bias, body, m/s².
    pub accel_bias_m_s2: Vec3,
    /// Barometric height bias, m.
    pub baro_bias_m: f64,
}

impl Default for NominalState {
    fn default() -> Self {
        Self {
            position_m: [0.0; 3],
            velocity_m_s: [0.0; 3],
            attitude: math::QUAT_IDENTITY,
            gyro_bias_rad_s: [0.0; 3],
            accel_bias_m_s2: [0.0; 3],
            baro_bias_m: 0.0,
        }
    }
}

impl NominalState {
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        math::finite3(self.position_m)
            && math::finite3(self.velocity_m_s)
            && self.attitude.iter().all(|c| c.is_finite())
            && math::finite3(self.gyro_bias_rad_s)
            && math::finite3(self.accel_bias_m_s2)
            && self.baro_bias_m.is_finite()
    }

    /// Add an error-state correction: p += δp, v += δv, q ← q ⊗ Exp(δθ), biases += δb.
    /// Biases are then limited to ±`gyro_bias_limit` / ±`accel_bias_limit` (PX4's
    /// `EKF2_GYR_B_LIM`, `EKF2_ABL_LIM`).
    pub fn inject(&mut self, dx: &ErrorVector, gyro_bias_limit: f64, accel_bias_limit: f64) {
        for i in 0..3 {
            self.position_m[i] += dx[idx::POS + i];
            self.velocity_m_s[i] += dx[idx::VEL + i];
            self.gyro_bias_rad_s[i] = (self.gyro_bias_rad_s[i] + dx[idx::GYRO_BIAS + i])
                .clamp(-gyro_bias_limit, gyro_bias_limit);
            self.accel_bias_m_s2[i] = (self.accel_bias_m_s2[i] + dx[idx::ACCEL_BIAS + i])
                .clamp(-accel_bias_limit, accel_bias_limit);
        }
        let dtheta = [dx[idx::ATT], dx[idx::ATT + 1], dx[idx::ATT + 2]];
        self.attitude = math::quat_normalise(math::quat_mul(
            self.attitude,
            math::quat_from_rotation_vector(dtheta),
        ));
        self.baro_bias_m += dx[idx::BARO_BIAS];
    }

    /// Rotation matrix body → inertial.
    pub fn rotation(&self) -> math::Mat3 {
        math::quat_to_rotation(self.attitude)
    }

    /// The paper's Euler angles [φ, θ, ψ], rad.
    pub fn euler_rad(&self) -> Vec3 {
        math::euler_from_quat(self.attitude)
    }
}

/// The error-state covariance and the operations that keep it a covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance {
    p: Matrix,
}

impl Covariance {
    /// A diagonal covariance from per-state standard deviations.
    pub fn from_std(std: &ErrorVector) -> Self {
        let mut p = [[0.0; N]; N];
        for i in 0..N {
            p[i][i] = std[i] * std[i];
        }
        let mut c = Self { p };
        c.constrain();
        c
    }

    /// A covariance from a full matrix: symmetrised, refused (None) unless finite and
    /// positive-definite.
    pub fn from_matrix(m: &Matrix) -> Option<Self> {
        let mut c = Self { p: *m };
        c.symmetrise();
        (c.is_finite() && c.is_positive_definite()).then_some(c)
    }

    /// The matrix.
    pub fn matrix(&self) -> &Matrix {
        &self.p
    }

    /// Mutable matrix, for the prediction and fusion steps of this module's siblings.
    pub(super) fn matrix_mut(&mut self) -> &mut Matrix {
        &mut self.p
    }

    /// Variance of error state `i`.
    pub fn var(&self, i: usize) -> f64 {
        self.p[i][i]
    }

    /// Standard deviations of the three components starting at `i`.
    pub fn std3(&self, i: usize) -> Vec3 {
        [
            self.p[i][i].max(0.0).sqrt(),
            self.p[i + 1][i + 1].max(0.0).sqrt(),
            self.p[i + 2][i + 2].max(0.0).sqrt(),
        ]
    }

    /// True when every element is finite.
    pub fn is_finite(&self) -> bool {
        self.p.iter().all(|row| row.iter().all(|x| x.is_finite()))
    }

    /// Make P exactly symmetric (average of P and Pᵀ).
    pub fn symmetrise(&mut self) {
        for i in 0..N {
            for j in (i + 1)..N {
                let m = 0.5 * (self.p[i][j] + self.p[j][i]);
                self.p[i][j] = m;
                self.p[j][i] = m;
            }
        }
    }

    /// Hold every variance within its block's [`VAR_MIN`]…[`VAR_MAX`]. A variance above the
    /// maximum is brought down by scaling its row and column by √(max/P_ii) — a congruence
    /// D·P·D with D diagonal positive, so P stays positive-definite and keeps its
    /// correlation coefficients. A variance below the floor is raised (adding a positive
    /// diagonal term keeps P positive-definite).
    pub fn constrain(&mut self) {
        for i in 0..N {
            let b = block_of(i);
            let v = self.p[i][i];
            if v > VAR_MAX[b] {
                let s = (VAR_MAX[b] / v).sqrt();
                for j in 0..N {
                    self.p[i][j] *= s;
                    self.p[j][i] *= s;
                }
            } else if v < VAR_MIN[b] {
                self.p[i][i] = VAR_MIN[b];
            }
        }
    }

    /// Cholesky test: true when P is (numerically) positive-definite. (Run after every
    /// fused group, so written for speed: reciprocal pivots, dot products with four
    /// partial sums.)
    pub fn is_positive_definite(&self) -> bool {
        let mut l = [[0.0; N]; N];
        let mut inv_pivot = [0.0; N];
        for i in 0..N {
            for j in 0..=i {
                let s = self.p[i][j] - dot_prefix(&l[i], &l[j], j);
                if i == j {
                    if s.is_nan() || s <= 0.0 || !s.is_finite() {
                        return false;
                    }
                    let d = s.sqrt();
                    l[i][i] = d;
                    inv_pivot[i] = 1.0 / d;
                } else {
                    l[i][j] = s * inv_pivot[j];
                }
            }
        }
        true
    }

    /// After injecting an attitude correction δθ the error is re-referenced to the new
    /// nominal: P ← G·P·Gᵀ with G = I except G_θθ = I − ½`[δθ]×` (Solà §7.2). Only the
    /// attitude rows and columns change.
    pub fn reset_attitude_reference(&mut self, dtheta: Vec3) {
        if math::dot(dtheta, dtheta) < 1e-14 {
            return;
        }
        let s = math::skew(math::scale(dtheta, 0.5));
        let g = [
            [1.0 - s[0][0], -s[0][1], -s[0][2]],
            [-s[1][0], 1.0 - s[1][1], -s[1][2]],
            [-s[2][0], -s[2][1], 1.0 - s[2][2]],
        ];
        let a = idx::ATT;
        // Rows: (G·P)[θ,:]; outside the attitude block these are P⁺'s rows (and, mirrored,
        // its columns); inside it P⁺_θθ = (G·P)_θθ·Gᵀ. Written symmetric directly.
        let mut rows = [[0.0; N]; 3];
        for (r, row) in rows.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = g[r][0] * self.p[a][j]
                    + g[r][1] * self.p[a + 1][j]
                    + g[r][2] * self.p[a + 2][j];
            }
        }
        let mut block = [[0.0; 3]; 3];
        for (r, out) in block.iter_mut().enumerate() {
            for (c, x) in out.iter_mut().enumerate() {
                *x = (0..3).map(|k| rows[r][a + k] * g[c][k]).sum();
            }
        }
        for (r, row) in rows.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                if !(a..a + 3).contains(&j) {
                    self.p[a + r][j] = v;
                    self.p[j][a + r] = v;
                }
            }
        }
        for r in 0..3 {
            for c in 0..3 {
                self.p[a + r][a + c] = 0.5 * (block[r][c] + block[c][r]);
            }
        }
    }

    /// Forget every correlation of the states in `range` and give them `variance`:
    /// what a state reset to a measurement does (the reset value's error is the
    /// measurement's, independent of the rest).
    pub fn reset_block(&mut self, range: std::ops::Range<usize>, variance: f64) {
        for i in range.clone() {
            for j in 0..N {
                self.p[i][j] = 0.0;
                self.p[j][i] = 0.0;
            }
        }
        for i in range {
            self.p[i][i] = variance;
        }
        self.constrain();
    }

    /// A yaw reset: the attitude error expressed in the inertial frame (ε = R·δθ) loses its
    /// vertical component's correlations and gets `yaw_variance`; the tilt part is kept.
    /// `r` is the rotation of the (new) nominal attitude.
    pub fn reset_yaw(&mut self, r: &math::Mat3, yaw_variance: f64) {
        let a = idx::ATT;
        // T = blockdiag(I, …, R, …, I): body error → inertial error, P_w = T P Tᵀ.
        self.rotate_attitude_block(r);
        for j in 0..N {
            self.p[a + 2][j] = 0.0;
            self.p[j][a + 2] = 0.0;
        }
        self.p[a + 2][a + 2] = yaw_variance;
        self.rotate_attitude_block(&math::transpose(r));
        self.symmetrise();
        self.constrain();
    }

    /// P ← T P Tᵀ with T = R on the attitude block, identity elsewhere.
    fn rotate_attitude_block(&mut self, r: &math::Mat3) {
        let a = idx::ATT;
        let mut rows = [[0.0; N]; 3];
        for (i, row) in rows.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = r[i][0] * self.p[a][j]
                    + r[i][1] * self.p[a + 1][j]
                    + r[i][2] * self.p[a + 2][j];
            }
        }
        for (i, row) in rows.iter().enumerate() {
            self.p[a + i] = *row;
        }
        for i in 0..N {
            let c = [self.p[i][a], self.p[i][a + 1], self.p[i][a + 2]];
            for k in 0..3 {
                self.p[i][a + k] = r[k][0] * c[0] + r[k][1] * c[1] + r[k][2] * c[2];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn given_diagonal_std_when_built_then_pd_and_symmetric() {
        let c = Covariance::from_std(&[1.0; N]);
        assert!(c.is_positive_definite());
        assert_eq!(c.var(5), 1.0);
    }

    #[test]
    fn given_huge_variance_when_constrained_then_capped_and_still_pd() {
        let mut c = Covariance::from_std(&[1.0; N]);
        // var 1e12 (σ 1e6) correlated 0.9 with a unit-variance state.
        c.matrix_mut()[0][0] = 1e12;
        c.matrix_mut()[0][1] = 0.9 * 1e6;
        c.matrix_mut()[1][0] = 0.9 * 1e6;
        assert!(c.is_positive_definite());
        c.constrain();
        assert!(c.var(0) <= VAR_MAX[0] * (1.0 + 1e-12));
        assert!(c.is_positive_definite());
    }

    #[test]
    fn given_yaw_reset_when_applied_then_inertial_yaw_variance_is_set() {
        let mut c = Covariance::from_std(&[0.1; N]);
        let r = math::quat_to_rotation(math::quat_from_euler([0.3, 0.2, 1.0]));
        c.reset_yaw(&r, 0.04);
        // inertial error covariance = R P_att Rᵀ; its (2,2) must be 0.04
        let p = c.matrix();
        let a = idx::ATT;
        let mut pw = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                pw += r[2][i] * p[a + i][a + j] * r[2][j];
            }
        }
        assert!((pw - 0.04).abs() < 1e-12, "{pw}");
        assert!(c.is_positive_definite());
    }

    /// The in-place, symmetric re-referencing equals the dense G·P·Gᵀ.
    #[test]
    fn given_attitude_correction_when_rereferenced_then_equals_dense_product() {
        let mut m = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                m[i][j] = 0.1 * ((i * 7 + j * 3) % 11) as f64 * ((i + j) as f64).cos();
            }
        }
        // A = M·Mᵀ + I, symmetric positive-definite.
        let mut p = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                p[i][j] = (0..N).map(|k| m[i][k] * m[j][k]).sum::<f64>() + f64::from(i == j);
            }
        }
        let dth = [0.03, -0.02, 0.05];
        let mut c = Covariance::from_matrix(&p).expect("pd");
        assert!(c.is_positive_definite());
        c.reset_attitude_reference(dth);
        let s = math::skew(math::scale(dth, 0.5));
        let mut g = [[0.0; N]; N];
        for (i, row) in g.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        for r in 0..3 {
            for k in 0..3 {
                g[idx::ATT + r][idx::ATT + k] -= s[r][k];
            }
        }
        for i in 0..N {
            for j in 0..N {
                let mut d = 0.0;
                for k in 0..N {
                    for l in 0..N {
                        d += g[i][k] * p[k][l] * g[j][l];
                    }
                }
                let got = c.matrix()[i][j];
                assert!(
                    (d - got).abs() < 1e-12 * (1.0 + d.abs()),
                    "({i},{j}) {d} vs {got}"
                );
            }
        }
    }

    #[test]
    fn given_small_correction_when_injected_then_nominal_moves_by_it() {
        let mut x = NominalState::default();
        let mut dx = [0.0; N];
        dx[idx::POS] = 1.0;
        dx[idx::ATT + 2] = 0.1;
        dx[idx::GYRO_BIAS] = 1.0; // beyond the limit
        x.inject(&dx, 0.15, 0.4);
        assert_eq!(x.position_m[0], 1.0);
        assert!((x.euler_rad()[2] - 0.1).abs() < 1e-12);
        assert_eq!(x.gyro_bias_rad_s[0], 0.15);
    }
}
