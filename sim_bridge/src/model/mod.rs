//! # Equations of motion
//!
//! - [`full`]: the 8-DOF taut-cable model, q = [x_Q, y_Q, z_Q, θ_l, φ_l, φ, θ, ψ]
//!   (paper eqs. 1–13 with the ERRATA corrections).
//! - [`longitudinal`]: the x–z plane model, states [x_Q, z_Q, φ_l, θ] (eqs. 21–24 corrected).
//!
//! - [`free`]: vehicle (rigid body) and payload (point mass) as separate bodies, used while
//!   the cable is slack.
//! - [`hybrid`]: the one-sided cable and ground contact: switches between the taut models and
//!   the free bodies, applies snap impulses, counts slack events.
//!
//! Shared types: [`PhysicalParams`] (paper Table 1), [`BodyInput`] (thrust, body torques,
//! external forces), [`ModelKind`], [`ModelError`]. Frames: inertial x fwd, y left, z up;
//! gravity along −z.

pub mod free;
pub mod full;
pub mod hybrid;
pub mod longitudinal;

use serde::{Deserialize, Serialize};

/// Rigid-body and cable constants (paper Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicalParams {
    /// Quadcopter mass m_Q, kg. Default 1.2.
    pub quad_mass_kg: f64,
    /// Payload mass m_l, kg. Default 0.5.
    pub payload_mass_kg: f64,
    /// Cable length l, m. Default 0.7.
    pub cable_length_m: f64,
    /// Body inertia diagonal [I_xx, I_yy, I_zz], kg·m². Default [1.367e-2, 1.367e-2, 2.586e-2].
    pub inertia_kg_m2: [f64; 3],
    /// Gravitational acceleration g, m/s² (acts along −z). Default 9.81.
    pub gravity_m_s2: f64,
}

impl Default for PhysicalParams {
    fn default() -> Self {
        Self {
            quad_mass_kg: 1.2,
            payload_mass_kg: 0.5,
            cable_length_m: 0.7,
            inertia_kg_m2: [1.367e-2, 1.367e-2, 2.586e-2],
            gravity_m_s2: 9.81,
        }
    }
}

/// Generalised inputs acting on the plant during one derivative evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BodyInput {
    /// Collective thrust u1 along body +z, N (eq. 15: F = R·[0, 0, u1]).
    pub thrust_n: f64,
    /// Body-frame torques [τx, τy, τz], N·m (enter through J2ᵀ, ERRATA eq. 14).
    pub torque_body_nm: [f64; 3],
    /// External force on the vehicle (wind), inertial frame, N.
    pub force_vehicle_n: [f64; 3],
    /// External force on the payload (wind), inertial frame, N.
    pub force_payload_n: [f64; 3],
}

/// Which taut-cable model the plant integrates.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ModelKind {
    /// The 8-DOF model ([`full`]).
    #[default]
    Full,
    /// The x–z plane model ([`longitudinal`]): y = θ_l = φ = ψ = 0.
    Longitudinal,
}

/// A state at which the equations of motion cannot be evaluated (instead of returning NaN).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ModelError {
    /// Pitch θ at ±90°: J2 (eq. 8) is singular, Euler-angle rates undefined.
    #[error("pitch at ±90°: Euler-angle kinematics singular (gimbal lock, eq. 8)")]
    GimbalLock,
    /// Lateral swing θ_l at ±90°: the cable lies along y and φ_l is undefined (eq. 2).
    #[error("lateral swing θ_l at ±90°: swing-angle coordinates singular (eq. 2)")]
    SwingSingular,
    /// A step produced a non-finite state (non-finite input, or a blow-up near a
    /// singularity); the step is rejected.
    #[error("a step produced a non-finite state (non-finite input or blow-up)")]
    NonFinite,
}
