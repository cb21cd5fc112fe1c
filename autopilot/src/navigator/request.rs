//! # What the commander asks of the navigator, and what the navigator reports back
//!
//! [`NavRequest`] is an edge: the commander emits one when the flight task changes (mode
//! change, reposition, takeoff command, failsafe). Each request fully describes the new
//! task, so if several arrive between two navigator steps only the last matters.
//! [`NavStatus`] is level information the commander reads every step. Positions are local,
//! paper frame (x north, y west, z up), m.

/// A guided target (DO_REPOSITION), local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldTarget {
    /// Where to hold, m.
    pub position_m: [f64; 3],
    /// Yaw to hold, rad (`None` = keep).
    pub yaw_rad: Option<f64>,
    /// Ground speed for the transit, m/s (`None` = cruise speed).
    pub speed_m_s: Option<f64>,
}

/// A new flight task for the navigator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NavRequest {
    /// Motors off / disarmed: track the vehicle, no trajectory.
    Idle,
    /// Stop smoothly and hold where the stop ends (`target: None`), or fly to `target` and
    /// hold there.
    Hold {
        /// DO_REPOSITION target.
        target: Option<HoldTarget>,
    },
    /// Climb vertically to `altitude_m` above home, then report takeoff complete.
    Takeoff {
        /// Height above home, m.
        altitude_m: f64,
    },
    /// Fly the stored mission from `start_seq` (`None` = resume at the store's current item).
    Mission {
        /// First item to fly.
        start_seq: Option<u16>,
    },
    /// Return: climb to the return altitude, fly home, land.
    Return,
    /// Land here.
    Land,
    /// Track offboard setpoints.
    Offboard,
}

/// Which speed DO_CHANGE_SPEED changes (`SPEED_TYPE`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpeedRequest {
    /// Horizontal cruise speed (airspeed or ground speed), m/s; `None` = back to default.
    Horizontal(Option<f64>),
    /// Climb speed, m/s; `None` = default.
    Climb(Option<f64>),
    /// Descent speed, m/s; `None` = default.
    Descent(Option<f64>),
}

/// `MISSION_STATE` values (common.xml) for MISSION_CURRENT.mission_state.
pub mod mission_state {
    /// Unknown.
    pub const UNKNOWN: u8 = 0;
    /// No mission stored.
    pub const NO_MISSION: u8 = 1;
    /// Stored, not started.
    pub const NOT_STARTED: u8 = 2;
    /// Being flown.
    pub const ACTIVE: u8 = 3;
    /// Paused (not in mission mode, or waiting on an item without autocontinue).
    pub const PAUSED: u8 = 4;
    /// All items done.
    pub const COMPLETE: u8 = 5;
}

/// The navigator's state, for the commander and telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NavStatus {
    /// The takeoff task reached its altitude.
    pub takeoff_complete: bool,
    /// The hold / reposition target is reached and the reference is at rest.
    pub hold_settled: bool,
    /// The mission ran to its end.
    pub mission_complete: bool,
    /// Descending to land (Land, Return's last phase, a mission NAV_LAND).
    pub landing: bool,
    /// `MISSION_STATE_*` for MISSION_CURRENT.
    pub mission_state: u8,
}
