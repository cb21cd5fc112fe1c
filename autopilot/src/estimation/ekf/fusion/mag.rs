//! # Magnetic heading (yaw only)
//!
//! The body field m_b is levelled with the estimated roll and pitch, m_l = Rz(−ψ̂)·R̂·m_b;
//! its horizontal direction gives the magnetic heading, and the configured declination D
//! (east positive) the true heading. In the paper's frame (x north, y west, z up; ψ
//! counter-clockwise from north seen from above) the earth field points to
//! [cos D, −sin D, ·], so ψ = −D − atan2(m_l,y, m_l,x).
//!
//! The measurement is the rotation about the inertial vertical that takes the estimate's
//! heading to the measured one: a rotation Rz(Δψ) applied on the left changes the ZYX yaw
//! by exactly Δψ and leaves roll and pitch unchanged. With the body-frame error δθ the
//! inertial error is ε = R̂·δθ, so h = ε_z and H = (third row of R̂) on δθ. Only yaw is
//! observed: a magnetic disturbance moves the heading, never the tilt (EKF2's
//! "heading fusion" mode, as opposed to 3-axis field fusion). Noise `EKF2_HEAD_NOISE`,
//! gate `EKF2_HDG_GATE`. A field too close to vertical to give a direction (horizontal part
//! below [`MIN_HORIZONTAL_FRACTION`] of the magnitude) is not used.

use super::Scalar;
use crate::estimation::ekf::math::{self, Vec3};
use crate::estimation::ekf::state::{idx, NominalState};

/// Smallest horizontal fraction of the levelled field that still gives a heading.
pub const MIN_HORIZONTAL_FRACTION: f64 = 0.05;

/// The true heading (rad) measured by `field_body` at the estimated tilt, if defined.
pub fn heading(x: &NominalState, field_body: Vec3, declination_rad: f64) -> Option<f64> {
    let r = x.rotation();
    let m_world = math::mat_vec(&r, field_body);
    let yaw = math::yaw_of(&r);
    let (s, c) = yaw.sin_cos();
    // m_l = Rz(−ψ̂)·m_world
    let ml = [
        c * m_world[0] + s * m_world[1],
        -s * m_world[0] + c * m_world[1],
    ];
    let horizontal = ml[0].hypot(ml[1]);
    if horizontal.is_nan() || horizontal <= MIN_HORIZONTAL_FRACTION * math::norm(field_body) {
        return None;
    }
    Some(math::wrap_pi(-declination_rad - ml[1].atan2(ml[0])))
}

/// The heading observation for a measured true heading.
pub fn yaw(x: &NominalState, measured_yaw_rad: f64, variance: f64) -> [Scalar; 1] {
    let r = x.rotation();
    let innovation = math::wrap_pi(measured_yaw_rad - math::yaw_of(&r));
    [Scalar::row3(idx::ATT, r[2], innovation, variance)]
}
