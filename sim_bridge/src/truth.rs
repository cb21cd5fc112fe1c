//! # True plant state, as handed to sensors, logs and the HIL link
//!
//! A snapshot of everything physical after a physics step, in the paper's frames
//! (inertial x fwd, y left, z up; body x fwd, y left, z up), SI units. Produced by
//! [`crate::plant::Plant`]; consumed by [`crate::sensors`], the link and the mission logs.

/// The vehicle (quadcopter rigid body).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VehicleTruth {
    /// Position of the centre of mass (= cable attachment), inertial, m.
    pub position_m: [f64; 3],
    /// Velocity, inertial, m/s.
    pub velocity_m_s: [f64; 3],
    /// Acceleration, inertial, m/s² (for the IMU's specific force).
    pub acceleration_m_s2: [f64; 3],
    /// Euler angles [φ roll, θ pitch, ψ yaw], rad, R = Rz(ψ)Ry(θ)Rx(φ).
    pub euler_rad: [f64; 3],
    /// Euler angle rates [φ̇, θ̇, ψ̇], rad/s.
    pub euler_rate_rad_s: [f64; 3],
    /// Body angular rates ω = J2·η̇ (eq. 7), body frame, rad/s.
    pub body_rate_rad_s: [f64; 3],
    /// True while the vehicle rests on the ground.
    pub on_ground: bool,
    /// Sum of the velocity jumps from impulses (ground touchdown, cable snap) since the
    /// plant started, inertial, m/s: the part of Δv no instantaneous acceleration shows.
    pub impulse_dv_m_s: [f64; 3],
}

/// The payload (point mass) and the cable.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PayloadTruth {
    /// Payload position, inertial, m.
    pub position_m: [f64; 3],
    /// Payload velocity, inertial, m/s.
    pub velocity_m_s: [f64; 3],
    /// Swing angles [θ_l, φ_l], rad (eq. 2 convention). When the cable is slack these are
    /// the angles of the vehicle→payload direction.
    pub swing_rad: [f64; 2],
    /// Swing angle rates [θ̇_l, φ̇_l], rad/s.
    pub swing_rate_rad_s: [f64; 2],
    /// True while the payload rests on the ground.
    pub on_ground: bool,
}

/// The cable's one-sided constraint.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CableTruth {
    /// True while the cable is taut (8-DOF model applies).
    pub taut: bool,
    /// Cable tension, N (0 when slack).
    pub tension_n: f64,
    /// Number of taut→slack transitions so far.
    pub slack_events: u32,
    /// Simulation time of the last taut→slack transition, s.
    pub last_slack_time_s: Option<f64>,
    /// Simulation time of the last slack→taut snap, s.
    pub last_snap_time_s: Option<f64>,
    /// Number of slack→taut snaps so far.
    pub snap_events: u32,
    /// Impulse of the last snap along the cable, N·s.
    pub last_snap_impulse_n_s: f64,
    /// Total simulated time spent slack so far, s.
    pub slack_duration_s: f64,
}

/// Everything physical at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Truth {
    /// Simulation time, s.
    pub time_s: f64,
    pub vehicle: VehicleTruth,
    pub payload: PayloadTruth,
    pub cable: CableTruth,
    /// Actual rotor thrusts after limits and motor lag [f1, f2, f3, f4], N.
    pub rotor_thrust_n: [f64; 4],
    /// The flight battery (`crate::battery`).
    pub battery: crate::battery::BatteryTruth,
    /// True once the plant hit a state its equations cannot handle (pitch or lateral swing
    /// at ±90°): the physical state is frozen from then on (`Plant::fault` says why).
    pub fault: bool,
}
