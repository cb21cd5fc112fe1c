//! # The typed simulator → autopilot frame, in the paper's frames, SI units
//!
//! One [`SensorFrame`] per lockstep exchange: the frame's simulation time and every sensor
//! group that is fresh in it (`None` = no new sample this exchange). Frames: inertial x
//! north, y west, z up; body x forward, y left, z up (`DESIGN.md`); the codec converts to
//! NED/FRD through [`crate::frames`]. The wire representation of each group and the
//! rounding it imposes are in [`crate::sensor_messages`]; [`SensorFrame::quantised`] applies
//! exactly that rounding (see the crate docs, "Quantisation").

/// One IMU sample, paper body frame (HIL_SENSOR accel + gyro groups).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Imu {
    /// Specific force a − g, body frame, m/s² (+g on z at rest).
    pub specific_force_m_s2: [f64; 3],
    /// Angular rate, body frame, rad/s.
    pub gyro_rad_s: [f64; 3],
}

/// One magnetometer sample, paper body frame (HIL_SENSOR mag group).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Mag {
    /// Magnetic field, body frame, gauss (1 G = 10⁻⁴ T; the unit MAVLink and PX4 use).
    pub field_gauss: [f64; 3],
}

/// One barometer sample (HIL_SENSOR abs_pressure, pressure_alt and temperature).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Baro {
    /// Static pressure, Pa (hPa on the wire, as PX4 reads it).
    pub pressure_pa: f64,
    /// Altitude computed from the pressure (the simulator's atmosphere model), m.
    pub pressure_altitude_m: f64,
    /// Air temperature, °C (the wire's unit; the one non-SI unit kept, as every barometer
    /// reports it).
    pub temperature_degc: f64,
}

/// One GNSS fix (HIL_GPS).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Gps {
    /// The measurement instant, µs of simulation time (≤ the frame's `time_usec`: a receiver
    /// with latency delivers an older fix).
    pub time_usec: u64,
    /// GPS_FIX_TYPE (0–1 no fix, 2 2-D, 3 3-D, 6 RTK fixed; [`crate::constants`]).
    pub fix_type: u8,
    /// Latitude WGS84, degrees (1e-7° on the wire).
    pub lat_deg: f64,
    /// Longitude WGS84, degrees (1e-7° on the wire).
    pub lon_deg: f64,
    /// Altitude above mean sea level, m (mm on the wire).
    pub alt_amsl_m: f64,
    /// Horizontal position accuracy (1 σ), m; `None` = unknown (cm on the wire).
    pub eph_m: Option<f64>,
    /// Vertical position accuracy (1 σ), m; `None` = unknown (cm on the wire).
    pub epv_m: Option<f64>,
    /// Velocity, paper inertial frame (north, west, up), m/s (NED cm/s on the wire).
    pub velocity_m_s: [f64; 3],
    /// Satellites used; `None` = unknown.
    pub satellites_visible: Option<u8>,
    /// Receiver id (0 for the first).
    pub id: u8,
    /// Heading of the vehicle from a dual-antenna receiver, paper ψ, rad; `None` = not
    /// available (0.01° on the wire).
    pub yaw_rad: Option<f64>,
}

/// Diagonal of a pose covariance (the rest is zero), paper axes (variances do not change
/// sign with the frame).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PoseCovariance {
    /// Position variances x, y, z, m².
    pub position_m2: [f64; 3],
    /// Attitude variances φ, θ, ψ, rad².
    pub attitude_rad2: [f64; 3],
}

impl PoseCovariance {
    /// The covariance of independent errors with standard deviations `position_std_m` per
    /// position axis and `attitude_std_rad` per angle.
    pub fn from_std(position_std_m: f64, attitude_std_rad: f64) -> Self {
        Self {
            position_m2: [position_std_m * position_std_m; 3],
            attitude_rad2: [attitude_std_rad * attitude_std_rad; 3],
        }
    }
}

/// What produced an [`Odometry`] (ODOMETRY `estimator_type`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum OdometrySource {
    /// MAV_ESTIMATOR_TYPE_UNKNOWN (0): the `ideal` profile's exact state.
    #[default]
    Unknown,
    /// MAV_ESTIMATOR_TYPE_MOCAP (6): a motion-capture pose.
    Mocap,
    /// Any other MAV_ESTIMATOR_TYPE value (another simulator's).
    Other(u8),
}

/// A pose with optional velocity and rates (ODOMETRY): the exact state of the `ideal`
/// profile (everything present) or a motion-capture pose (velocity and rates unknown).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Odometry {
    /// The measurement instant, µs of simulation time (≤ the frame's `time_usec`; equal to
    /// it for `ideal`, earlier by the latency for motion capture).
    pub time_usec: u64,
    /// Position, inertial, m.
    pub position_m: [f64; 3],
    /// Euler angles [φ, θ, ψ], rad, R = Rz(ψ)·Ry(θ)·Rx(φ) (a quaternion on the wire).
    pub euler_rad: [f64; 3],
    /// Velocity, inertial, m/s; `None` = not measured (NaN on the wire).
    pub velocity_m_s: Option<[f64; 3]>,
    /// Body rates [ω_x, ω_y, ω_z], body frame, rad/s; `None` = not measured (NaN).
    pub body_rate_rad_s: Option<[f64; 3]>,
    /// Pose covariance; `None` = unknown (NaN first element on the wire).
    pub pose_covariance: Option<PoseCovariance>,
    /// What produced it.
    pub source: OdometrySource,
}

impl Odometry {
    /// The exact vehicle state measured at `time_usec` (the `ideal` profile: everything
    /// present, covariance unknown, source unknown — today's ODOMETRY).
    pub fn exact(
        time_usec: u64,
        position_m: [f64; 3],
        velocity_m_s: [f64; 3],
        euler_rad: [f64; 3],
        body_rate_rad_s: [f64; 3],
    ) -> Self {
        Self {
            time_usec,
            position_m,
            euler_rad,
            velocity_m_s: Some(velocity_m_s),
            body_rate_rad_s: Some(body_rate_rad_s),
            pose_covariance: None,
            source: OdometrySource::Unknown,
        }
    }

    /// A motion-capture pose measured at `time_usec` with covariance `covariance`
    /// (velocity and rates unknown).
    pub fn mocap(
        time_usec: u64,
        position_m: [f64; 3],
        euler_rad: [f64; 3],
        covariance: PoseCovariance,
    ) -> Self {
        Self {
            time_usec,
            position_m,
            euler_rad,
            velocity_m_s: None,
            body_rate_rad_s: None,
            pose_covariance: Some(covariance),
            source: OdometrySource::Mocap,
        }
    }
}

/// The cable swing angles (DEBUG_VECT "SWING"), paper eq. 2 convention, rad.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Swing {
    /// Lateral swing θ_l, rad.
    pub theta_l_rad: f64,
    /// Longitudinal swing φ_l, rad (φ_l > 0 puts the payload at −x of the vehicle).
    pub phi_l_rad: f64,
}

/// One battery reading (BATTERY_STATUS, the pack the plant's battery model simulates).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Battery {
    /// Pack voltage under load, V (mV on the wire, in cell 0; above 65.534 V the rest in
    /// cell 1, as common.xml asks).
    pub voltage_v: f64,
    /// Current drawn, A (cA on the wire); `None` = unknown (−1).
    pub current_a: Option<f64>,
    /// Charge drawn since full, mAh (whole mAh on the wire); `None` = unknown (−1).
    pub consumed_mah: Option<f64>,
    /// Energy drawn since full, J (hJ on the wire); `None` = unknown (−1).
    pub energy_j: Option<f64>,
    /// Remaining charge, fraction 0..1 (whole % on the wire); `None` = unknown (−1).
    pub remaining: Option<f64>,
}

/// Everything the simulator sends in one exchange.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorFrame {
    /// Simulation time of this frame = frame index × exchange period, µs (the frame
    /// counter, 0 at every (re)start).
    pub time_usec: u64,
    /// True on frame 0 of a run (HIL_SENSOR_UPDATED_RESET).
    pub reset: bool,
    /// IMU sample, if fresh this exchange.
    pub imu: Option<Imu>,
    /// Magnetometer sample, if fresh.
    pub mag: Option<Mag>,
    /// Barometer sample, if fresh.
    pub baro: Option<Baro>,
    /// GNSS fix, if one is delivered this exchange.
    pub gps: Option<Gps>,
    /// Odometry (exact state or motion-capture pose), if delivered this exchange.
    pub odometry: Option<Odometry>,
    /// Swing angles, if due this exchange.
    pub swing: Option<Swing>,
    /// Battery reading, if due this exchange.
    pub battery: Option<Battery>,
}
