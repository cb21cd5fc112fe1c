//! # PX4's side of its simulator interface: the messages `simulator_mavlink` sends
//!
//! PX4 SITL's `simulator_mavlink` module (PX4-Autopilot
//! `src/modules/simulation/simulator_mavlink/SimulatorMavlink.cpp`) connects to the simulator
//! over TCP and writes, from its own MAVLink identity (`MAV_SYS_ID` = 1 + instance,
//! `MAV_COMP_ID` = 1):
//! - `HEARTBEAT` once at start (`send_heartbeat`: autopilot 12 = PX4, type 0, base_mode 128
//!   when armed), which is what starts a simulator;
//! - `COMMAND_LONG` `MAV_CMD_SET_MESSAGE_INTERVAL` (511), param1 = 115 (`HIL_STATE_QUATERNION`),
//!   param2 = 5000 µs (`request_hil_state_quaternion`), target 0/0;
//! - `HIL_ACTUATOR_CONTROLS` each time its mixer publishes (`send_controls`): `time_usec` =
//!   PX4's clock (in lockstep the `time_usec` of the last `HIL_SENSOR` with id 0), `controls`
//!   = the output channels (motors 0..1, others −1..1), **all zero while disarmed**, `mode` =
//!   1 (custom) | 128 (armed), `flags` bit 0 = lockstep.
//!
//! Its messages go through the MAVLink channel that PX4's first `mavlink` instance also uses,
//! whose protocol version may be 1, so this side reads MAVLink 1 and MAVLink 2 frames (any
//! sender: PX4's system id depends on its instance). [`Px4StreamDecoder`] cuts them out of
//! the TCP byte stream (frames split across reads, garbage resynchronised on the next start
//! byte, a frame with a bad CRC skipped by one byte so a false start byte cannot swallow the
//! real frames after it). Every message of the common dialect with a valid CRC that is not
//! one of the three is returned as [`Px4Message::Other`] (ignored, as PX4's simulators
//! ignore unknown messages); unknown ids and bad CRCs are errors (and resynchronise one
//! byte on). Nothing here panics.

use crate::autopilot_messages::{command_from_wire, SimCommand};
use crate::constants::{COMMAND_INT_ID, COMMAND_LONG_ID};
use crate::error::HilDecodeError;
use crate::raw::{frame_len, split_frame_v1_or_v2, RawFrame, MAV_STX_V1};
use mavlink::dialects::common::{
    HilActuatorControlsFlags, MavMessage, MavModeFlag, HEARTBEAT_DATA, HIL_ACTUATOR_CONTROLS_DATA,
};
use mavlink::{Message, MessageData};

/// PX4's `HIL_ACTUATOR_CONTROLS`, as sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Px4Actuators {
    /// PX4's clock when it sent them, µs (in lockstep: the last `HIL_SENSOR`'s `time_usec`).
    pub time_usec: u64,
    /// Output channels 1..16 as PX4 scales them (motors 0..1), unchecked (may be non-finite).
    pub controls: [f32; 16],
    /// `mode` has MAV_MODE_FLAG_SAFETY_ARMED.
    pub armed: bool,
    /// `flags` has HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP.
    pub lockstep: bool,
}

/// A message from PX4's `simulator_mavlink`, with its sender (system, component).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Px4Message {
    /// HEARTBEAT (PX4 announces itself; `armed` from `base_mode`).
    Heartbeat {
        /// Sender (system, component).
        sender: (u8, u8),
        /// MAV_MODE_FLAG_SAFETY_ARMED.
        armed: bool,
    },
    /// HIL_ACTUATOR_CONTROLS.
    Actuators {
        /// Sender (system, component).
        sender: (u8, u8),
        /// The message.
        actuators: Px4Actuators,
    },
    /// COMMAND_LONG or COMMAND_INT (PX4 sends SET_MESSAGE_INTERVAL).
    Command {
        /// Sender (system, component).
        sender: (u8, u8),
        /// The command.
        command: SimCommand,
    },
    /// Another valid message of the common dialect (not used by the simulator).
    Other {
        /// Sender (system, component).
        sender: (u8, u8),
        /// Its message id.
        msg_id: u32,
    },
}

fn decode_raw(frame: &RawFrame<'_>) -> Result<Px4Message, HilDecodeError> {
    let sender = (frame.header.system, frame.header.component);
    match frame.msg_id {
        HIL_ACTUATOR_CONTROLS_DATA::ID => {
            let (m, _) = frame.parse::<HIL_ACTUATOR_CONTROLS_DATA, 0>()?;
            Ok(Px4Message::Actuators {
                sender,
                actuators: Px4Actuators {
                    time_usec: m.time_usec,
                    controls: m.controls,
                    armed: m.mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                    lockstep: m
                        .flags
                        .contains(HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP),
                },
            })
        }
        HEARTBEAT_DATA::ID => {
            let (m, _) = frame.parse::<HEARTBEAT_DATA, 0>()?;
            Ok(Px4Message::Heartbeat {
                sender,
                armed: m
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
            })
        }
        COMMAND_LONG_ID | COMMAND_INT_ID => Ok(Px4Message::Command {
            sender,
            command: command_from_wire(frame)?,
        }),
        id => {
            if MavMessage::default_message_from_id(id).is_none() {
                return Err(HilDecodeError::UnexpectedMessage(id));
            }
            frame.check_crc(MavMessage::extra_crc(id))?;
            Ok(Px4Message::Other { sender, msg_id: id })
        }
    }
}

/// Decode one complete MAVLink 1 or 2 frame from PX4 (`frame` starts at its start byte;
/// bytes after the frame are ignored).
pub fn decode_px4_frame(frame: &[u8]) -> Result<Px4Message, HilDecodeError> {
    let (raw, _) = split_frame_v1_or_v2(frame)?;
    decode_raw(&raw)
}

/// Reassembles PX4's messages from a byte stream (TCP). Owns a buffer that only grows to
/// one read plus one partial frame (≤ 280 bytes).
#[derive(Debug, Clone, Default)]
pub struct Px4StreamDecoder {
    buf: Vec<u8>,
    start: usize,
}

impl Px4StreamDecoder {
    /// An empty decoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Append bytes received from the stream.
    pub fn push(&mut self, bytes: &[u8]) {
        if self.start > 0 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// Bytes held that are not a complete frame yet.
    pub fn pending(&self) -> usize {
        self.buf.len() - self.start
    }

    /// Forget everything held (a new connection).
    pub fn clear(&mut self) {
        self.buf.clear();
        self.start = 0;
    }

    /// The next message, or an error for bytes that are skipped; `None` when the bytes held
    /// do not hold a complete frame yet.
    #[allow(clippy::should_implement_trait)] // not an Iterator: `None` means "wait for more"
    pub fn next(&mut self) -> Option<Result<Px4Message, HilDecodeError>> {
        let data = &self.buf[self.start..];
        let first = *data.first()?;
        if first != mavlink::MAV_STX_V2 && first != MAV_STX_V1 {
            // Garbage: skip to the next start byte, report it once.
            let skip = data
                .iter()
                .position(|&b| b == mavlink::MAV_STX_V2 || b == MAV_STX_V1)
                .unwrap_or(data.len());
            self.start += skip;
            return Some(Err(HilDecodeError::NotMavlink2(first)));
        }
        let total = match frame_len(data) {
            Ok(Some(n)) => n,
            Ok(None) => return None,
            Err(e) => {
                self.start += 1;
                return Some(Err(e));
            }
        };
        if data.len() < total {
            return None;
        }
        let result = decode_px4_frame(&data[..total]);
        match result {
            // A bad CRC or an unknown id may be a false start byte inside garbage (its
            // length byte is then meaningless): resynchronise one byte on.
            Err(HilDecodeError::BadCrc { .. } | HilDecodeError::UnexpectedMessage(_)) => {
                self.start += 1
            }
            _ => self.start += total,
        }
        Some(result)
    }
}
