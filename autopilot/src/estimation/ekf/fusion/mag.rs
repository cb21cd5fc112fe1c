//! # Magnetic heading (yaw only)
//!
//! The body field m_b is levelled with the estimated roll and pitch, m_l = Rz(−ψ̂)·R̂·m_b;
//! its horizontal direction gives the magnetic heading, and the configured declination D
//! (east positive) the true heading. In the paper's frame (x north, y west, z up; ψ
//! counter-clockwise from north seen from above) the earth field points to
//! [cos D, −sin D, ·], so ψ = −D − atan2(m_l,y, m_l,x).
//!
//! The correction is a rotation about the inertial vertical that takes the estimate's
//! heading to the measured one: a rotation Rz(Δψ) applied on the left changes the ZYX yaw
//! by exactly Δψ and leaves roll and pitch unchanged. With the body-frame error δθ the
//! inertial error is ε = R̂·δθ, and the yaw part of it is ε_z = (third row of R̂)·δθ. Only
//! yaw is corrected, so a magnetic disturbance moves the heading, never the tilt (EKF2's
//! "heading fusion" mode, as opposed to 3-axis field fusion). Noise `EKF2_HEAD_NOISE`, gate
//! `EKF2_HDG_GATE`.
//!
//! **Tilt coupling, considered.** Levelling with the *estimated* tilt makes the measured
//! heading depend on the tilt error too: with u the field in the inertial frame and h² =
//! u_x² + u_y², R̂·m_b = u + u × ε to first order, so
//! ψ_m − ψ̂ = ε_z − (u_z/h²)·(u_x·ε_x + u_y·ε_y) = ε_z + tan I·(cos D·ε_x − sin D·ε_y)
//! (I the inclination, D the declination): a tilt error moves the measured heading by up to
//! ε·tan I (1.7ε at 60°). That row is the observation H, but the gain is restricted to yaw
//! ([`GainMask::HeadingOnly`], a Schmidt update: neither the tilt nor the accelerometer
//! bias is corrected), so the innovation variance counts the tilt uncertainty and its
//! correlations while only the heading moves.
//!
//! The coupling coefficients use a **fixed** field direction — the declination and a
//! slowly averaged inclination (learned by the caller from [`sin_inclination`], the angle
//! between the body field and the specific force, which no attitude error biases) — not
//! the current levelled sample. A row that turned with the estimate would
//! report information along directions nothing observes (the EKF's classic spurious
//! information gain): measured here, the per-sample row made a still vehicle with only a
//! magnetometer tilt 30° in 6 s while its covariance claimed 5°; a yaw-only row without
//! the tilt terms instead diverged on a manoeuvring flight (heading and tilt errors driving
//! each other) when the heading noise was small against the tilt uncertainty.
//!
//! A field too close to vertical to give a direction (horizontal part below
//! [`MIN_HORIZONTAL_FRACTION`] of the magnitude) is not used.

use super::{GainMask, Scalar};
use crate::estimation::ekf::math::{self, Vec3};
use crate::estimation::ekf::state::{idx, NominalState};

/// Smallest horizontal fraction of the levelled field that still gives a heading.
pub const MIN_HORIZONTAL_FRACTION: f64 = 0.05;

/// A heading measured from the magnetometer at the estimated tilt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagHeading {
    /// True heading, rad.
    pub yaw_rad: f64,
    /// ∂ψ_m/∂ε_x and ∂ψ_m/∂ε_y: the heading's sensitivity to the inertial tilt error.
    pub tilt_coupling: [f64; 2],
}

/// Largest |f|/g − 1 at which the specific force is taken as "up" for the inclination.
pub const INCLINATION_FORCE_TOLERANCE: f64 = 0.1;

/// sin I from the angle between the body field and the specific force (which points up
/// when the vehicle does not accelerate): m_b·f_b = |m||f|·(−sin I). Independent of the
/// attitude estimate, so a tilt error cannot bias the coupling row. None while the
/// vehicle accelerates (|f| not within [`INCLINATION_FORCE_TOLERANCE`] of g) or for a
/// degenerate sample.
pub fn sin_inclination(field_body: Vec3, specific_force: Vec3, gravity: f64) -> Option<f64> {
    let (nm, nf) = (math::norm(field_body), math::norm(specific_force));
    if nm.is_nan() || nm <= 0.0 || (nf / gravity - 1.0).abs() > INCLINATION_FORCE_TOLERANCE {
        return None;
    }
    Some((-math::dot(field_body, specific_force) / (nm * nf)).clamp(-0.999, 0.999))
}

/// The true heading (rad) measured by `field_body` at the estimated tilt, if defined, with
/// the tilt coupling of the field direction given by the declination and
/// `tan_inclination`.
pub fn heading(
    x: &NominalState,
    field_body: Vec3,
    declination_rad: f64,
    tan_inclination: f64,
) -> Option<MagHeading> {
    let r = x.rotation();
    let u = math::mat_vec(&r, field_body);
    let yaw = math::yaw_of(&r);
    let (s, c) = yaw.sin_cos();
    // m_l = Rz(−ψ̂)·u
    let ml = [c * u[0] + s * u[1], -s * u[0] + c * u[1]];
    let horizontal = u[0].hypot(u[1]);
    if horizontal.is_nan() || horizontal <= MIN_HORIZONTAL_FRACTION * math::norm(field_body) {
        return None;
    }
    let (sd, cd) = declination_rad.sin_cos();
    Some(MagHeading {
        yaw_rad: math::wrap_pi(-declination_rad - ml[1].atan2(ml[0])),
        tilt_coupling: [tan_inclination * cd, -tan_inclination * sd],
    })
}

/// The heading observation (exact row, see the module header) and the gain restriction to
/// fuse it with.
pub fn yaw(x: &NominalState, m: &MagHeading, heading_var: f64) -> ([Scalar; 1], GainMask) {
    let r = x.rotation();
    let innovation = math::wrap_pi(m.yaw_rad - math::yaw_of(&r));
    let c = m.tilt_coupling;
    // H_body = H_world·R̂, H_world = [c_x, c_y, 1].
    let row = [0, 1, 2].map(|j| c[0] * r[0][j] + c[1] * r[1][j] + r[2][j]);
    (
        [Scalar::row3(idx::ATT, row, innovation, heading_var)],
        GainMask::HeadingOnly { rotation: r },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The row's tilt terms (with the true inclination) predict how a small inertial
    /// attitude error moves the measured heading (finite difference against the levelling
    /// itself).
    #[test]
    fn given_attitude_error_when_heading_measured_then_row_predicts_the_innovation() {
        let decl: f64 = 0.1;
        let (si, ci) = 1.0f64.sin_cos(); // inclination ≈ 57°
        let m_earth = [ci * decl.cos(), -ci * decl.sin(), -si];
        let est = NominalState {
            attitude: math::quat_from_euler([0.2, -0.3, 1.1]),
            ..NominalState::default()
        };
        for eps in [
            [1e-4, 0.0, 0.0],
            [0.0, 1e-4, 0.0],
            [0.0, 0.0, 1e-4],
            [3e-5, -7e-5, 2e-5],
        ] {
            // truth = Exp(ε)·R̂
            let q_true = math::quat_mul(math::quat_from_rotation_vector(eps), est.attitude);
            let m_b = math::mat_t_vec(&math::quat_to_rotation(q_true), m_earth);
            let h = heading(&est, m_b, decl, 1.0f64.tan()).expect("heading");
            let (obs, _) = yaw(&est, &h, 1e-4);
            // H·δθ with δθ = R̂ᵀ·ε
            let dtheta = math::mat_t_vec(&est.rotation(), eps);
            let predicted: f64 = obs[0]
                .entries()
                .iter()
                .map(|&(i, v)| v * dtheta[i - idx::ATT])
                .sum();
            assert!(
                (obs[0].innovation - predicted).abs() < 1e-7,
                "ε {eps:?}: innovation {} vs H·δθ {predicted}",
                obs[0].innovation
            );
        }
    }
}
