//! # Typed commands (COMMAND_LONG / COMMAND_INT) and their outcomes
//!
//! Inputs: what the MAVLink shell decodes from COMMAND_LONG or COMMAND_INT, as a
//! [`Command`] (command id, params 1–4, the location params 5–7 and, for COMMAND_INT, the
//! frame). Outputs: a [`CommandOutcome`], i.e. the COMMAND_ACK result (`MAV_RESULT_*`) plus
//! an optional STATUSTEXT, or "delegate" for commands the shell answers itself.
//!
//! Numeric ids are the MAVLink common.xml values, kept as plain integers so that this pure
//! core does not depend on the MAVLink crate's types.

use super::status::StatusText;

/// `MAV_CMD` ids (common.xml) the stack knows.
pub mod mav_cmd {
    /// Navigate to waypoint (mission).
    pub const NAV_WAYPOINT: u16 = 16;
    /// Loiter indefinitely (mission).
    pub const NAV_LOITER_UNLIM: u16 = 17;
    /// Loiter for a time (mission).
    pub const NAV_LOITER_TIME: u16 = 19;
    /// Return to launch.
    pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
    /// Land.
    pub const NAV_LAND: u16 = 21;
    /// Take off.
    pub const NAV_TAKEOFF: u16 = 22;
    /// Set mode (PX4 encoding in params 1–3).
    pub const DO_SET_MODE: u16 = 176;
    /// Jump in mission: param1 target item, param2 repeat count.
    pub const DO_JUMP: u16 = 177;
    /// Change speed.
    pub const DO_CHANGE_SPEED: u16 = 178;
    /// Reposition to a global position.
    pub const DO_REPOSITION: u16 = 192;
    /// Set the current mission item (param1 seq, −1 keep; param2 1 = reset jump counters).
    pub const DO_SET_MISSION_CURRENT: u16 = 224;
    /// Set a standard mode.
    pub const DO_SET_STANDARD_MODE: u16 = 262;
    /// Start the mission.
    pub const MISSION_START: u16 = 300;
    /// Arm / disarm.
    pub const COMPONENT_ARM_DISARM: u16 = 400;
    /// Request HOME_POSITION (shell).
    pub const GET_HOME_POSITION: u16 = 410;
    /// Set a message's interval (shell).
    pub const SET_MESSAGE_INTERVAL: u16 = 511;
    /// Request one message (shell).
    pub const REQUEST_MESSAGE: u16 = 512;
    /// Request AUTOPILOT_VERSION, deprecated (shell).
    pub const REQUEST_AUTOPILOT_CAPABILITIES: u16 = 520;
    /// Fence return point (ArduPlane's GUIDED breach action; refused here).
    pub const NAV_FENCE_RETURN_POINT: u16 = 5000;
    /// Vertex of an inclusion polygon (param1 vertex count, param2 inclusion group).
    pub const NAV_FENCE_POLYGON_VERTEX_INCLUSION: u16 = 5001;
    /// Vertex of an exclusion polygon (param1 vertex count).
    pub const NAV_FENCE_POLYGON_VERTEX_EXCLUSION: u16 = 5002;
    /// Inclusion circle (param1 radius m, param2 inclusion group).
    pub const NAV_FENCE_CIRCLE_INCLUSION: u16 = 5003;
    /// Exclusion circle (param1 radius m).
    pub const NAV_FENCE_CIRCLE_EXCLUSION: u16 = 5004;
    /// Rally (safe return) point.
    pub const NAV_RALLY_POINT: u16 = 5100;
}

/// `MAV_RESULT` values (common.xml) for COMMAND_ACK.
pub mod mav_result {
    /// Command accepted and executed.
    pub const ACCEPTED: u8 = 0;
    /// Valid, but cannot be executed now.
    pub const TEMPORARILY_REJECTED: u8 = 1;
    /// Invalid (e.g. bad parameters); retrying is pointless.
    pub const DENIED: u8 = 2;
    /// Unknown / unsupported command.
    pub const UNSUPPORTED: u8 = 3;
    /// Executed, but failed.
    pub const FAILED: u8 = 4;
}

/// `MAV_FRAME` values (common.xml) used by commands and mission items.
pub mod mav_frame {
    /// Global, altitude AMSL (float lat/lon in degrees in COMMAND_LONG / MISSION_ITEM).
    pub const GLOBAL: u8 = 0;
    /// Local NED.
    pub const LOCAL_NED: u8 = 1;
    /// Not a coordinate frame: the item's params are not positions.
    pub const MISSION: u8 = 2;
    /// Global, altitude relative to home.
    pub const GLOBAL_RELATIVE_ALT: u8 = 3;
    /// Local ENU.
    pub const LOCAL_ENU: u8 = 4;
    /// Global, lat/lon as int 1e7 degrees, altitude AMSL.
    pub const GLOBAL_INT: u8 = 5;
    /// Global, lat/lon as int 1e7 degrees, altitude relative to home.
    pub const GLOBAL_RELATIVE_ALT_INT: u8 = 6;
    /// Local offset NED.
    pub const LOCAL_OFFSET_NED: u8 = 7;
    /// Global, altitude above terrain.
    pub const GLOBAL_TERRAIN_ALT: u8 = 10;
    /// Global int, altitude above terrain.
    pub const GLOBAL_TERRAIN_ALT_INT: u8 = 11;

    /// True for the frames whose altitude is relative to home.
    pub fn is_relative_alt(frame: u8) -> bool {
        frame == GLOBAL_RELATIVE_ALT || frame == GLOBAL_RELATIVE_ALT_INT
    }

    /// True for the frames whose altitude is above mean sea level.
    pub fn is_amsl(frame: u8) -> bool {
        frame == GLOBAL || frame == GLOBAL_INT
    }
}

/// COMPONENT_ARM_DISARM param2 magic that forces arming / disarming.
pub const FORCE_ARM_MAGIC: f32 = 21196.0;

/// COMMAND_INT's "x/y not used" marker.
pub const INT_COORD_UNUSED: i32 = i32::MAX;

/// Where the command's location params 5/6 come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommandCoords {
    /// COMMAND_LONG: params 5 and 6 as floats (degrees for lat/lon commands).
    Float {
        /// param5.
        param5: f32,
        /// param6.
        param6: f32,
    },
    /// COMMAND_INT: x and y as int 1e7 degrees ([`INT_COORD_UNUSED`] = not given) and the frame.
    Int {
        /// Latitude ×1e7 (or x).
        x: i32,
        /// Longitude ×1e7 (or y).
        y: i32,
        /// `MAV_FRAME` of x/y/z.
        frame: u8,
    },
}

/// A command from a ground station, mirroring COMMAND_LONG / COMMAND_INT.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// `MAV_CMD` id ([`mav_cmd`]).
    pub command: u16,
    /// params 1–4.
    pub params: [f32; 4],
    /// params 5–6 (COMMAND_LONG) or x/y/frame (COMMAND_INT).
    pub coords: CommandCoords,
    /// param7 / z.
    pub param7: f32,
    /// Sender system id (for the ACK's target).
    pub source_system: u8,
    /// Sender component id.
    pub source_component: u8,
}

impl Command {
    /// A COMMAND_LONG with its seven params.
    pub fn long(command: u16, p: [f32; 7]) -> Self {
        Self {
            command,
            params: [p[0], p[1], p[2], p[3]],
            coords: CommandCoords::Float {
                param5: p[4],
                param6: p[5],
            },
            param7: p[6],
            source_system: 255,
            source_component: 190,
        }
    }

    /// A COMMAND_INT.
    pub fn int(command: u16, frame: u8, params: [f32; 4], x: i32, y: i32, z: f32) -> Self {
        Self {
            command,
            params,
            coords: CommandCoords::Int { x, y, frame },
            param7: z,
            source_system: 255,
            source_component: 190,
        }
    }

    /// param `i` (1-based, 1..=7) as COMMAND_LONG would carry it; NaN if out of range.
    /// For COMMAND_INT, params 5/6 are the int coordinates scaled to degrees.
    pub fn param(&self, i: usize) -> f32 {
        match i {
            1..=4 => self.params[i - 1],
            5 | 6 => match self.coords {
                CommandCoords::Float { param5, param6 } => {
                    if i == 5 {
                        param5
                    } else {
                        param6
                    }
                }
                CommandCoords::Int { x, y, .. } => {
                    let v = if i == 5 { x } else { y };
                    if v == INT_COORD_UNUSED {
                        f32::NAN
                    } else {
                        v as f32
                    }
                }
            },
            7 => self.param7,
            _ => f32::NAN,
        }
    }

    /// The location in params 5/6 as (lat, lon) degrees, `None` when absent (NaN, the
    /// INT32_MAX marker) or out of range (|lat| > 90°, |lon| > 180°).
    pub fn lat_lon_deg(&self) -> Option<(f64, f64)> {
        let (lat, lon) = match self.coords {
            CommandCoords::Float { param5, param6 } => (f64::from(param5), f64::from(param6)),
            CommandCoords::Int { x, y, .. } => {
                if x == INT_COORD_UNUSED || y == INT_COORD_UNUSED {
                    return None;
                }
                (f64::from(x) * 1e-7, f64::from(y) * 1e-7)
            }
        };
        if lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0 {
            Some((lat, lon))
        } else {
            None
        }
    }

    /// The frame of the location params: COMMAND_INT's frame, or for COMMAND_LONG the
    /// MAVLink default for global commands, `MAV_FRAME_GLOBAL` (altitude AMSL).
    pub fn frame(&self) -> u8 {
        match self.coords {
            CommandCoords::Float { .. } => mav_frame::GLOBAL,
            CommandCoords::Int { frame, .. } => frame,
        }
    }

    /// True for a COMMAND_INT.
    pub fn is_int(&self) -> bool {
        matches!(self.coords, CommandCoords::Int { .. })
    }
}

/// What the shell must do with a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandOutcome {
    /// Answer COMMAND_ACK with `result`; if `text` is set, also send it as STATUSTEXT.
    Ack {
        /// `MAV_RESULT_*` ([`mav_result`]).
        result: u8,
        /// The human-readable reason (always set for refusals).
        text: Option<StatusText>,
    },
    /// Not the commander's business: the shell handles it and sends the ACK
    /// (SET_MESSAGE_INTERVAL, REQUEST_MESSAGE, REQUEST_AUTOPILOT_CAPABILITIES,
    /// GET_HOME_POSITION).
    Delegate,
}

impl CommandOutcome {
    /// ACCEPTED without a text.
    pub fn accepted() -> Self {
        CommandOutcome::Ack {
            result: mav_result::ACCEPTED,
            text: None,
        }
    }

    /// A result with a text.
    pub fn with_text(result: u8, text: StatusText) -> Self {
        CommandOutcome::Ack {
            result,
            text: Some(text),
        }
    }

    /// The ACK result, `None` for [`CommandOutcome::Delegate`].
    pub fn result(&self) -> Option<u8> {
        match self {
            CommandOutcome::Ack { result, .. } => Some(*result),
            CommandOutcome::Delegate => None,
        }
    }

    /// The status text, if any.
    pub fn text(&self) -> Option<&StatusText> {
        match self {
            CommandOutcome::Ack { text, .. } => text.as_ref(),
            CommandOutcome::Delegate => None,
        }
    }
}
