//! # Measurement models: one file per aiding source
//!
//! Each model turns a measurement and the nominal state into [`Scalar`] observations of
//! the error state: an innovation y = z − h(x̂), a sparse row H of ∂h/∂δx and a noise
//! variance R. The filter core (`filter`) gates the group with the prior covariance and
//! fuses it sequentially (valid because R is diagonal), then injects the correction.
//!
//! - [`gps`]: GNSS horizontal position, altitude, 3-D velocity;
//! - [`baro`]: barometric height with its bias;
//! - [`mag`]: magnetic heading (yaw only, so magnetic disturbances cannot tilt the
//!   estimate);
//! - [`mocap`]: motion-capture position and attitude;
//! - [`const_pos`]: constant position while on the ground without aiding (EKF2's "fake
//!   position" fusion), which keeps the covariance bounded before the first fix;
//! - [`gravity`]: the accelerometer as a tilt sensor while on the ground and still
//!   (EKF2's gravity-vector fusion).

pub mod baro;
pub mod const_pos;
pub mod gps;
pub mod gravity;
pub mod mag;
pub mod mocap;

use super::math::Mat3;
use super::state::{idx, N};

/// Largest number of non-zero entries of one observation row.
pub const H_MAX: usize = 3;

/// One scalar observation of the error state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scalar {
    /// Non-zero entries (error-state index, ∂h/∂δx_i) of the row H; the first `len` are used.
    pub h: [(usize, f64); H_MAX],
    /// How many entries of `h` are used.
    pub len: usize,
    /// Innovation y = z − h(x̂).
    pub innovation: f64,
    /// Measurement noise variance R.
    pub variance: f64,
}

impl Scalar {
    /// A direct observation of error state `i` (H = e_iᵀ).
    pub fn direct(i: usize, innovation: f64, variance: f64) -> Self {
        Self {
            h: [(i, 1.0), (0, 0.0), (0, 0.0)],
            len: 1,
            innovation,
            variance,
        }
    }

    /// An observation with an arbitrary row over three consecutive states from `start`.
    pub fn row3(start: usize, row: [f64; 3], innovation: f64, variance: f64) -> Self {
        Self {
            h: [(start, row[0]), (start + 1, row[1]), (start + 2, row[2])],
            len: 3,
            innovation,
            variance,
        }
    }

    /// The used entries of H.
    pub fn entries(&self) -> &[(usize, f64)] {
        &self.h[..self.len]
    }

    /// True when the innovation and variance are finite and the variance positive.
    pub fn is_finite(&self) -> bool {
        self.innovation.is_finite()
            && self.variance.is_finite()
            && self.variance > 0.0
            && self.entries().iter().all(|(_, v)| v.is_finite())
    }
}

/// Which error states a group may correct.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GainMask {
    /// Every state: the optimal Kalman gain.
    All,
    /// Heading only — a Schmidt ("consider") update: only the rotation about the inertial
    /// vertical and the gyro bias about it are corrected; tilt, position, velocity and the
    /// other biases are considered (uncorrected), while the observation row keeps its exact
    /// tilt terms so the innovation variance and the covariance update (Joseph form, valid
    /// for any gain) account for them. Measured: also letting the heading correct velocity
    /// and position (through their correlation with the tilt) stopped a 10° initial tilt
    /// error from converging on the ground (still 6° after 10 s; 0.6° without). `rotation`
    /// is the estimate's R̂ (body → inertial).
    HeadingOnly {
        /// R̂.
        rotation: Mat3,
    },
    /// Everything but yaw — a Schmidt update that neither corrects the heading nor the gyro
    /// bias about the inertial vertical. Used for position/velocity/height fusions while no
    /// heading source is fused and the vehicle does not accelerate horizontally: yaw is then
    /// unobservable, and letting noise-level correlations move it would claim information
    /// nothing provides (measured: a hovering vehicle without magnetometer swung ±20° in
    /// yaw and lost 0.9° of tilt with the full gain).
    NoYaw {
        /// R̂.
        rotation: Mat3,
    },
}

impl GainMask {
    /// Restrict a gain column in place.
    pub fn apply(&self, k: &mut [f64; N]) {
        match self {
            GainMask::All => {}
            GainMask::HeadingOnly { rotation: r } => {
                // Keep only the inertial-vertical components of the attitude and gyro-bias
                // gains (k_w = R̂·k, body → inertial); every other state is considered.
                for start in [idx::ATT, idx::GYRO_BIAS] {
                    let kz = r[2][0] * k[start] + r[2][1] * k[start + 1] + r[2][2] * k[start + 2];
                    for j in 0..3 {
                        k[start + j] = r[2][j] * kz;
                    }
                }
                for (i, ki) in k.iter_mut().enumerate() {
                    if !(idx::ATT..idx::ACCEL_BIAS).contains(&i) {
                        *ki = 0.0;
                    }
                }
            }
            GainMask::NoYaw { rotation: r } => {
                // Remove the inertial-vertical component of the attitude and gyro-bias gains.
                for start in [idx::ATT, idx::GYRO_BIAS] {
                    let kz = r[2][0] * k[start] + r[2][1] * k[start + 1] + r[2][2] * k[start + 2];
                    for j in 0..3 {
                        k[start + j] -= r[2][j] * kz;
                    }
                }
            }
        }
    }
}

/// How a gated group of observations ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FusionStatus {
    /// Fused.
    Accepted,
    /// At least one component failed the innovation gate: nothing fused.
    Rejected,
    /// The innovation variance or the updated covariance was unusable: nothing fused.
    Numerical,
}

/// The result of one gated group.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupOutcome {
    /// What happened.
    pub status: FusionStatus,
    /// Largest test ratio y²/(gate²·S) over the components.
    pub test_ratio: f64,
    /// The innovations (unused components 0).
    pub innovation: [f64; 3],
    /// Their prior variances S = H P Hᵀ + R.
    pub innovation_var: [f64; 3],
}
