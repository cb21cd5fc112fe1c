//! # Typed inputs and outputs of the flight-control core
//!
//! What the rest of the autopilot exchanges with the core, in the paper's frames
//! (inertial x forward/north, y left/west, z up; body x forward, y left, z up), SI units.
//! The MAVLink shell converts NED/FRD wire values into these in `hil_wire::frames` only.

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

impl VehicleState {
    /// The state an ODOMETRY carries when it is complete (position, attitude, velocity and
    /// rates: the `ideal` profile's exact state); `None` for a pose alone (motion capture),
    /// which only an estimator can turn into a state.
    pub fn from_odometry(o: &hil_wire::Odometry) -> Option<Self> {
        Some(Self {
            position_m: o.position_m,
            velocity_m_s: o.velocity_m_s?,
            euler_rad: o.euler_rad,
            body_rate_rad_s: o.body_rate_rad_s?,
        })
    }

    /// This state as the exact ODOMETRY measured at `time_usec` (what the simulator sends in
    /// the `ideal` profile).
    pub fn to_odometry(&self, time_usec: u64) -> hil_wire::Odometry {
        hil_wire::Odometry::exact(
            time_usec,
            self.position_m,
            self.velocity_m_s,
            self.euler_rad,
            self.body_rate_rad_s,
        )
    }
}

/// Where the [`VehicleState`] the core is given comes from. It decides the observer
/// structure of the ADRC under `ESO_MODE = 0` (auto) and which bandwidths apply.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StateSource {
    /// The exact state (sensing `ideal`: the plant's truth, the paper's assumption). Default.
    #[default]
    Exact,
    /// A state estimate (an EKF on mocap or GNSS, or any noisy measurement of the state).
    Estimate,
}

/// One swing-angle measurement of the cable (paper eq. 2 convention), rad.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SwingMeasurement {
    /// Lateral swing θ_l, rad.
    pub theta_l_rad: f64,
    /// Longitudinal swing φ_l, rad (φ_l > 0 puts the payload at −x of the vehicle).
    pub phi_l_rad: f64,
}

impl From<hil_wire::Swing> for SwingMeasurement {
    fn from(s: hil_wire::Swing) -> Self {
        Self {
            theta_l_rad: s.theta_l_rad,
            phi_l_rad: s.phi_l_rad,
        }
    }
}

impl From<SwingMeasurement> for hil_wire::Swing {
    fn from(s: SwingMeasurement) -> Self {
        Self {
            theta_l_rad: s.theta_l_rad,
            phi_l_rad: s.phi_l_rad,
        }
    }
}

/// One IMU sample (what HIL_SENSOR carries), paper body frame (x fwd, y left, z up).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImuSample {
    /// Specific force a − g⃗ (g⃗ = [0, 0, −g]), body frame, m/s² (+g on z at rest, level).
    pub specific_force_m_s2: [f64; 3],
    /// Angular rate, body frame, rad/s.
    pub gyro_rad_s: [f64; 3],
}

impl From<hil_wire::Imu> for ImuSample {
    fn from(i: hil_wire::Imu) -> Self {
        Self {
            specific_force_m_s2: i.specific_force_m_s2,
            gyro_rad_s: i.gyro_rad_s,
        }
    }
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
