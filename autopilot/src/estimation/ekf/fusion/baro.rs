//! # Barometric height with a bias state
//!
//! Model: h_b = p_z + b_b + n_b, σ = `EKF2_BARO_NOISE`, gate `EKF2_BARO_GATE`. The bias b_b
//! (a random walk, `EKF2_BARO_B_NSD`) absorbs the datum of the pressure altitude and its
//! slow drift; it is observable whenever another height source (GNSS altitude, mocap) is
//! fused, and otherwise held (its variance grows slowly), so the baro still gives a smooth
//! relative height while GNSS is lost.

use super::Scalar;
use crate::estimation::ekf::state::{idx, NominalState};

/// The height observation.
pub fn height(x: &NominalState, height_m: f64, variance: f64) -> [Scalar; 1] {
    [Scalar {
        h: [(idx::POS + 2, 1.0), (idx::BARO_BIAS, 1.0), (0, 0.0)],
        len: 2,
        innovation: height_m - (x.position_m[2] + x.baro_bias_m),
        variance,
    }]
}
