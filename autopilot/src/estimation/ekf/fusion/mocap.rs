//! # Motion-capture pose: position and attitude
//!
//! Position: z = p + n, σ = max(`EKF2_EVP_NOISE`, reported σ), groups horizontal (x, y)
//! and vertical (z), gate `EKF2_EVP_GATE`.
//!
//! Attitude: the measured rotation q_m is compared with the estimate in the inertial frame,
//! ε = R̂·Log(q̂⁻¹ ⊗ q_m) (the rotation that takes the estimate to the measurement, as a
//! small inertial rotation vector), observed through H = R̂ on the body-frame error δθ.
//! Components by `EKF2_EV_CTRL`: roll/pitch (bit 4) are ε_x, ε_y; yaw (bit 3) is ε_z when
//! both are fused; when only yaw is, the ZYX heading difference ψ_m − ψ̂, whose exact row
//! H_inertial = [−R₂₀R₀₀/n, −R₂₀R₁₀/n, 1] (n = R₀₀² + R₁₀²) is fused with the heading-only
//! gain (as the magnetometer), so a yaw-only mocap never tilts the estimate. σ =
//! max(`EKF2_EVA_NOISE`, reported σ),
//! gate `EKF2_EVA_GATE`.

use super::{GainMask, Scalar};
use crate::estimation::ekf::math;
use crate::estimation::ekf::measurements::MocapSample;
use crate::estimation::ekf::state::{idx, NominalState};

/// Horizontal position observations.
pub fn horizontal(x: &NominalState, s: &MocapSample, variance: f64) -> [Scalar; 2] {
    [0, 1].map(|k| Scalar::direct(idx::POS + k, s.position_m[k] - x.position_m[k], variance))
}

/// Vertical position observation.
pub fn vertical(x: &NominalState, s: &MocapSample, variance: f64) -> [Scalar; 1] {
    [Scalar::direct(
        idx::POS + 2,
        s.position_m[2] - x.position_m[2],
        variance,
    )]
}

/// Attitude observations: `tilt` adds ε_x, ε_y; `yaw` adds the heading. Returns the
/// observations, how many are used and the gain restriction to fuse them with.
pub fn attitude(
    x: &NominalState,
    s: &MocapSample,
    variance: f64,
    tilt: bool,
    yaw: bool,
) -> ([Scalar; 3], usize, GainMask) {
    let r = x.rotation();
    let q_m = math::quat_normalise(s.attitude);
    let body_err =
        math::rotation_vector_from_quat(math::quat_mul(math::quat_conj(x.attitude), q_m));
    let eps = math::mat_vec(&r, body_err);
    let empty = Scalar::direct(idx::ATT, 0.0, variance);
    let mut out = [empty; 3];
    let mut n = 0;
    let mut mask = GainMask::All;
    if tilt {
        for k in 0..2 {
            out[n] = Scalar::row3(idx::ATT, r[k], eps[k], variance);
            n += 1;
        }
        if yaw {
            out[n] = Scalar::row3(idx::ATT, r[2], eps[2], variance);
            n += 1;
        }
    } else if yaw {
        let measured = math::yaw_of(&math::quat_to_rotation(q_m));
        let nh = (r[0][0] * r[0][0] + r[1][0] * r[1][0]).max(1e-12);
        let hw = [-r[2][0] * r[0][0] / nh, -r[2][0] * r[1][0] / nh, 1.0];
        let row = [0, 1, 2].map(|j| hw[0] * r[0][j] + hw[1] * r[1][j] + hw[2] * r[2][j]);
        out[n] = Scalar::row3(
            idx::ATT,
            row,
            math::wrap_pi(measured - math::yaw_of(&r)),
            variance,
        );
        n += 1;
        mask = GainMask::HeadingOnly { rotation: r };
    }
    (out, n, mask)
}
