//! # Typed inputs and outputs of the flight-control core
//!
//! What the rest of the autopilot exchanges with the core, in the paper's frames
//! (inertial x forward/north, y left/west, z up; body x forward, y left, z up), SI units.
//! The MAVLink shell converts NED/FRD wire values into these in [`crate::frames`] only.

/// The measured vehicle state the paper assumes available (position, velocity, attitude, rates).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VehicleState {
    /// Position, inertial, m.
    pub position_m: [f64; 3],
    /// Velocity, inertial, m/s.
    pub velocity_m_s: [f64; 3],
    /// Euler angles [φ roll, θ pitch, ψ yaw], rad.
    pub euler_rad: [f64; 3],
    /// Body angular rates [ω_x, ω_y, ω_z], body frame, rad/s.
    pub body_rate_rad_s: [f64; 3],
}

/// One swing-angle measurement of the cable (paper eq. 2 convention), rad.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SwingMeasurement {
    /// Lateral swing θ_l, rad.
    pub theta_l_rad: f64,
    /// Longitudinal swing φ_l, rad (φ_l > 0 puts the payload at −x of the vehicle).
    pub phi_l_rad: f64,
}

/// What the outer loop should track: position, its first two derivatives, and yaw.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PositionSetpoint {
    /// Desired position, inertial, m.
    pub position_m: [f64; 3],
    /// Desired velocity (feed-forward), inertial, m/s.
    pub velocity_m_s: [f64; 3],
    /// Desired acceleration (feed-forward), inertial, m/s².
    pub acceleration_m_s2: [f64; 3],
    /// Desired yaw ψ_d, rad.
    pub yaw_rad: f64,
}

/// Outer-loop output: collective thrust and the attitude the inner loops must hold.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AttitudeSetpoint {
    /// Collective thrust u1, N.
    pub thrust_n: f64,
    /// Desired [φ_d, θ_d, ψ_d], rad.
    pub euler_rad: [f64; 3],
}

/// A configuration value of an estimator or controller that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The value is NaN or infinite.
    #[error("{field} must be finite, got {value}")]
    NonFinite {
        /// Name of the offending field.
        field: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// The value lies outside its allowed range.
    #[error("{field} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Name of the offending field.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
}

impl ConfigError {
    /// Check that `value` is finite and within `[min, max]`.
    pub fn check(field: &'static str, value: f64, min: f64, max: f64) -> Result<(), Self> {
        if !value.is_finite() {
            Err(Self::NonFinite { field, value })
        } else if value < min || value > max {
            Err(Self::OutOfRange {
                field,
                value,
                min,
                max,
            })
        } else {
            Ok(())
        }
    }
}
