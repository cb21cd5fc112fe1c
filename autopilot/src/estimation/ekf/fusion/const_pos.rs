//! # Constant-position fusion (on the ground, no aiding yet)
//!
//! EKF2 fuses a "fake" position when no source constrains the horizontal velocity while
//! the vehicle is on the ground, so the inertial solution cannot run away and the tilt
//! stays observable through the velocity it would otherwise accumulate. Model: z = p_held
//! (the position when the mode began), σ = [`NOISE_M`] per horizontal axis.

use super::Scalar;
use crate::estimation::ekf::math::Vec3;
use crate::estimation::ekf::state::{idx, NominalState};

/// Observation noise, m (PX4's `EKF2_NOAID_NOISE` default).
pub const NOISE_M: f64 = 10.0;

/// Rate of the constant-position fusion, Hz.
pub const RATE_HZ: f64 = 10.0;

/// Horizontal observations of the held position.
pub fn horizontal(x: &NominalState, held: Vec3) -> [Scalar; 2] {
    [0, 1].map(|k| Scalar::direct(idx::POS + k, held[k] - x.position_m[k], NOISE_M * NOISE_M))
}
