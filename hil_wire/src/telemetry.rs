//! # Payload telemetry: the plant's slung-load truth as MAVLink a ground station can plot
//!
//! When `sim_bridge` serves PX4 or ArduPilot (which know nothing of a cable), it can stream
//! the payload's state on UDP (`sim_bridge --payload-telemetry ADDR`) so that a ground
//! station (QGroundControl's MAVLink Inspector, MAVProxy `graph`, pymavlink) plots it beside
//! the autopilot's own telemetry. [`TelemetryEncoder`] writes, from its own identity
//! (default system 51, component 51: a system id no PX4/ArduPilot vehicle uses by default,
//! `MAV_SYS_ID`/`SYSID_THISMAV` = 1, and the simulator's component id), each as one MAVLink
//! 2 frame:
//! - `HEARTBEAT` (`MAV_TYPE_GENERIC`, `MAV_AUTOPILOT_INVALID`, base_mode 0, `MAV_STATE_ACTIVE`):
//!   marks a component that is not an autopilot, so ground stations list it without taking
//!   it for a second vehicle;
//! - `DEBUG_VECT` (name ≤ 10 ASCII bytes, `time_usec`, x, y, z float32);
//! - `NAMED_VALUE_FLOAT` (name ≤ 10 ASCII bytes, `time_boot_ms`, value float32).
//!
//! Times are simulation time. Which names carry what is the simulator's choice
//! (`sim_bridge::protocol::payload_telemetry`). Names longer than 10 bytes or not ASCII are
//! refused ([`TelemetryNameError`]); nothing here panics.

use crate::raw::{write_message, Sender};
use mavlink::dialects::common::{
    MavAutopilot, MavModeFlag, MavState, MavType, DEBUG_VECT_DATA, HEARTBEAT_DATA,
    NAMED_VALUE_FLOAT_DATA,
};

/// Default system id of the payload telemetry (not a vehicle's: PX4 and ArduPilot default to 1).
pub const TELEMETRY_SYSTEM_ID: u8 = 51;
/// Component id of the payload telemetry (the simulator's, [`crate::constants::SIM_COMPONENT_ID`]).
pub const TELEMETRY_COMPONENT_ID: u8 = crate::constants::SIM_COMPONENT_ID;
/// Longest `DEBUG_VECT` / `NAMED_VALUE_FLOAT` name (common.xml `char[10]`).
pub const TELEMETRY_NAME_MAX: usize = 10;

/// A name that `DEBUG_VECT` / `NAMED_VALUE_FLOAT` cannot carry.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("telemetry name {0:?} must be 1..=10 ASCII characters")]
pub struct TelemetryNameError(pub String);

fn check_name(name: &str) -> Result<(), TelemetryNameError> {
    if name.is_empty() || name.len() > TELEMETRY_NAME_MAX || !name.is_ascii() {
        return Err(TelemetryNameError(name.to_string()));
    }
    Ok(())
}

/// Encodes the payload telemetry; owns its sequence counter and a reused buffer. Messages
/// are appended to the buffer; [`TelemetryEncoder::datagram`] is them as one datagram.
#[derive(Debug)]
pub struct TelemetryEncoder {
    sender: Sender,
    buf: Vec<u8>,
}

impl TelemetryEncoder {
    /// An encoder sending as `system`/`component`, first sequence number 0.
    pub fn new(system: u8, component: u8) -> Self {
        Self {
            sender: Sender {
                system,
                component,
                next_seq: 0,
            },
            buf: Vec::with_capacity(256),
        }
    }

    /// Append a HEARTBEAT (generic, not an autopilot).
    pub fn heartbeat(&mut self) {
        let data = HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GENERIC,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        };
        write_message(&mut self.buf, self.sender.next(), &data, &[]);
    }

    /// Append a DEBUG_VECT `name` = (x, y, z) at `time_usec`.
    pub fn debug_vect(
        &mut self,
        name: &str,
        time_usec: u64,
        xyz: [f64; 3],
    ) -> Result<(), TelemetryNameError> {
        check_name(name)?;
        let data = DEBUG_VECT_DATA {
            time_usec,
            x: xyz[0] as f32,
            y: xyz[1] as f32,
            z: xyz[2] as f32,
            name: name.into(),
        };
        write_message(&mut self.buf, self.sender.next(), &data, &[]);
        Ok(())
    }

    /// Append a NAMED_VALUE_FLOAT `name` = `value` at `time_usec` (sent in ms, saturated).
    pub fn named_value_float(
        &mut self,
        name: &str,
        time_usec: u64,
        value: f64,
    ) -> Result<(), TelemetryNameError> {
        check_name(name)?;
        let data = NAMED_VALUE_FLOAT_DATA {
            time_boot_ms: u32::try_from(time_usec / 1000).unwrap_or(u32::MAX),
            value: value as f32,
            name: name.into(),
        };
        write_message(&mut self.buf, self.sender.next(), &data, &[]);
        Ok(())
    }

    /// The messages appended since the last [`TelemetryEncoder::clear`], as one datagram.
    pub fn datagram(&self) -> &[u8] {
        &self.buf
    }

    /// Start the next datagram (the buffer is reused).
    pub fn clear(&mut self) {
        self.buf.clear();
    }
}
