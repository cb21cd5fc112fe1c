//! # HIL codec, simulator side (pure: bytes in, bytes out)
//!
//! Inputs: a typed [`SensorFrame`] in the paper's frames (x fwd, y left, z up; SI units).
//! Outputs: one MAVLink 2 datagram (ODOMETRY, DEBUG_VECT "SWING", HIL_SENSOR; see the wire
//! protocol in [`crate::link`]), NED/FRD converted by [`super::frames`] only.
//! Inputs the other way: a datagram from the autopilot → [`AutopilotMessage`]s
//! (HIL_ACTUATOR_CONTROLS → [`ActuatorFrame`], HEARTBEAT, COMMAND_LONG / COMMAND_INT →
//! [`SimCommand`]), or a [`HilDecodeError`]; and the simulator's answer to a command,
//! [`CommandAck`] → COMMAND_ACK ([`SensorEncoder::encode_command_ack`]).
//!
//! The command messages are framed by hand (the layout of common.xml, CRC_EXTRA from the
//! generated types): rust-mavlink's typed `MavCmd` cannot hold a command id it does not
//! know, and an unknown command must still be answered (MAV_RESULT_UNSUPPORTED).
//!
//! Encoding uses rust-mavlink's `write_v2_msg` into a buffer the encoder owns and reuses;
//! decoding checks the frame structure and CRC here, then parses the payload with the
//! message's generated `MessageData::deser`. Nothing here panics on any input.

use super::frames::{frd_from_paper_body, ned_from_paper, ned_quaternion_from_paper_euler};
use mavlink::dialects::common::{
    HilActuatorControlsFlags, HilSensorUpdatedFlags, MavFrame, MavMessage, MavModeFlag,
    COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, DEBUG_VECT_DATA, HEARTBEAT_DATA,
    HIL_ACTUATOR_CONTROLS_DATA, HIL_SENSOR_DATA, ODOMETRY_DATA,
};
use mavlink::{MavHeader, MavlinkVersion, MessageData};

/// Simulator MAVLink system id.
pub const SIM_SYSTEM_ID: u8 = 1;
/// Simulator MAVLink component id (a user component, 51).
pub const SIM_COMPONENT_ID: u8 = 51;
/// Autopilot MAVLink system id the simulator accepts commands from.
pub const AUTOPILOT_SYSTEM_ID: u8 = 1;
/// Autopilot MAVLink component id (MAV_COMP_ID_AUTOPILOT1).
pub const AUTOPILOT_COMPONENT_ID: u8 = 1;
/// DEBUG_VECT name of the swing-angle measurement.
pub const SWING_DEBUG_NAME: &str = "SWING";
/// `fields_updated` bits of the IMU groups we fill: accel 0b111, gyro 0b111000.
pub const IMU_FIELDS: u32 = 0b11_1111;
/// `fields_updated` bit 31: full reset performed in the simulator (sent on frame 0).
pub const RESET_FIELD: u32 = 1 << 31;

/// One IMU sample, paper body frame (x fwd, y left, z up).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImuData {
    /// Specific force a − g in the body frame, m/s² (+g on z at rest).
    pub specific_force_m_s2: [f64; 3],
    /// Angular rate, body frame, rad/s.
    pub gyro_rad_s: [f64; 3],
}

/// The measured vehicle state (paper frames).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StateData {
    /// Position, inertial, m.
    pub position_m: [f64; 3],
    /// Velocity, inertial, m/s.
    pub velocity_m_s: [f64; 3],
    /// Euler angles [φ, θ, ψ], rad, R = Rz(ψ)Ry(θ)Rx(φ).
    pub euler_rad: [f64; 3],
    /// Body rates [ω_x, ω_y, ω_z], body frame, rad/s.
    pub body_rate_rad_s: [f64; 3],
}

/// Everything the simulator sends in one exchange.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorFrame {
    /// Simulation time of this frame = frame index × exchange period, µs.
    pub time_usec: u64,
    /// True on frame 0 of a run (sets HIL_SENSOR_UPDATED_RESET).
    pub reset: bool,
    /// IMU sample, if one is fresh this exchange.
    pub imu: Option<ImuData>,
    /// Measured state, if due this exchange.
    pub state: Option<StateData>,
    /// Swing angles [θ_l, φ_l], rad (eq. 2 convention), if due this exchange.
    pub swing_rad: Option<[f64; 2]>,
}

/// The autopilot's answer to one sensor frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorFrame {
    /// `time_usec` of the sensor frame this answers, µs.
    pub time_usec: u64,
    /// Normalised rotor commands 0..1 (clamped), rotor 1 front, 2 right, 3 back, 4 left.
    pub rotor_command: [f64; 4],
    /// MAV_MODE_FLAG_SAFETY_ARMED was set.
    pub armed: bool,
    /// HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP was set.
    pub lockstep: bool,
    /// MAVLink sequence number of the message.
    pub seq: u8,
}

/// A message from the autopilot the simulator understands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AutopilotMessage {
    /// HIL_ACTUATOR_CONTROLS.
    Actuator(ActuatorFrame),
    /// HEARTBEAT (the autopilot announcing itself; `armed` from `base_mode`; `seq` the
    /// MAVLink sequence number).
    Heartbeat { armed: bool, seq: u8 },
    /// COMMAND_LONG or COMMAND_INT (a ground station's command the autopilot forwarded;
    /// handled by [`crate::command`]).
    Command(SimCommand),
}

/// MAVLink message id of COMMAND_INT.
pub const COMMAND_INT_ID: u32 = 75;
/// MAVLink message id of COMMAND_LONG.
pub const COMMAND_LONG_ID: u32 = 76;
/// MAVLink message id of COMMAND_ACK.
pub const COMMAND_ACK_ID: u32 = 77;

/// A command from the autopilot (COMMAND_LONG; a COMMAND_INT is carried the same way with
/// `x`, `y` as `params[4]`, `params[5]` (as f32) and `z` as `params[6]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimCommand {
    /// `MAV_CMD` id (any value, known or not).
    pub command: u16,
    /// param1..param7 as sent (may be non-finite: the handler refuses those).
    pub params: [f32; 7],
    /// Addressee system (0 = broadcast).
    pub target_system: u8,
    /// Addressee component (0 = broadcast).
    pub target_component: u8,
    /// `confirmation` (COMMAND_LONG; 0 for COMMAND_INT).
    pub confirmation: u8,
    /// MAVLink sequence number of the message.
    pub seq: u8,
}

/// The simulator's COMMAND_ACK (sent from 1/51 to the command's sender).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandAck {
    /// `MAV_CMD` id acknowledged.
    pub command: u16,
    /// `MAV_RESULT` ([`crate::command::mav_result`]).
    pub result: u8,
    /// Requester system (the autopilot, 1).
    pub target_system: u8,
    /// Requester component (the autopilot, 1).
    pub target_component: u8,
}

/// Why a datagram was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum HilDecodeError {
    /// Zero-length datagram.
    #[error("empty datagram")]
    Empty,
    /// The frame does not start with the MAVLink 2 marker 0xFD.
    #[error("not a MAVLink 2 frame (start byte {0:#04x})")]
    NotMavlink2(u8),
    /// Fewer bytes than the header announces.
    #[error("truncated frame: need {needed} bytes, got {got}")]
    Truncated { needed: usize, got: usize },
    /// Incompatibility flags we do not support (only signing, which we skip, is accepted).
    #[error("unsupported MAVLink 2 incompatibility flags {0:#04x}")]
    UnsupportedFlags(u8),
    /// A message id this link does not use.
    #[error("unexpected message id {0}")]
    UnexpectedMessage(u32),
    /// CRC mismatch.
    #[error("bad CRC on message id {msg_id}")]
    BadCrc { msg_id: u32 },
    /// The payload did not parse (bad enum value, oversize payload).
    #[error("payload of message id {msg_id} does not parse")]
    BadPayload { msg_id: u32 },
    /// A message from a system/component that is not the autopilot.
    #[error("message from system {system}/component {component}, not the autopilot")]
    WrongSender { system: u32, component: u8 },
    /// A command or value that is NaN or infinite.
    #[error("non-finite value in message id {msg_id}")]
    NonFinite { msg_id: u32 },
    /// A payload longer than the message's layout (MAVLink 2 only truncates).
    #[error("payload of message id {msg_id} too long ({len} bytes)")]
    PayloadTooLong { msg_id: u32, len: usize },
}

/// One MAVLink 2 frame cut out of a datagram, CRC not yet checked.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RawFrame<'a> {
    pub(crate) header: MavHeader,
    pub(crate) msg_id: u32,
    pub(crate) payload: &'a [u8],
    /// Bytes covered by the CRC (length byte … end of payload).
    crc_span: &'a [u8],
    crc: u16,
}

impl RawFrame<'_> {
    fn crc_ok(&self, extra_crc: u8) -> bool {
        mavlink::calculate_crc(self.crc_span, extra_crc) == self.crc
    }
}

const HEADER_LEN: usize = 10; // STX + 9
const CRC_LEN: usize = 2;
const SIGNATURE_LEN: usize = 13;
const IFLAG_SIGNED: u8 = 0x01;

/// Cut the first MAVLink 2 frame off `buf`; returns it and the rest.
pub(crate) fn split_frame(buf: &[u8]) -> Result<(RawFrame<'_>, &[u8]), HilDecodeError> {
    let Some(&stx) = buf.first() else {
        return Err(HilDecodeError::Empty);
    };
    if stx != mavlink::MAV_STX_V2 {
        return Err(HilDecodeError::NotMavlink2(stx));
    }
    if buf.len() < HEADER_LEN + CRC_LEN {
        return Err(HilDecodeError::Truncated {
            needed: HEADER_LEN + CRC_LEN,
            got: buf.len(),
        });
    }
    let payload_len = buf[1] as usize;
    let incompat = buf[2];
    if incompat & !IFLAG_SIGNED != 0 {
        return Err(HilDecodeError::UnsupportedFlags(incompat));
    }
    let signature = if incompat & IFLAG_SIGNED != 0 {
        SIGNATURE_LEN
    } else {
        0
    };
    let total = HEADER_LEN + payload_len + CRC_LEN + signature;
    if buf.len() < total {
        return Err(HilDecodeError::Truncated {
            needed: total,
            got: buf.len(),
        });
    }
    let payload_end = HEADER_LEN + payload_len;
    let frame = RawFrame {
        header: MavHeader {
            sequence: buf[4],
            system_id: u32::from(buf[5]),
            component_id: buf[6],
        },
        msg_id: u32::from_le_bytes([buf[7], buf[8], buf[9], 0]),
        payload: &buf[HEADER_LEN..payload_end],
        crc_span: &buf[1..payload_end],
        crc: u16::from_le_bytes([buf[payload_end], buf[payload_end + 1]]),
    };
    Ok((frame, &buf[total..]))
}

/// Check the CRC of `frame` and parse it as message type `D`.
pub(crate) fn parse_as<D: MessageData>(frame: &RawFrame<'_>) -> Result<D, HilDecodeError> {
    if !frame.crc_ok(D::EXTRA_CRC) {
        return Err(HilDecodeError::BadCrc {
            msg_id: frame.msg_id,
        });
    }
    D::deser(MavlinkVersion::V2, frame.payload).map_err(|_| HilDecodeError::BadPayload {
        msg_id: frame.msg_id,
    })
}

/// The payload of `frame` zero-extended to `N` bytes (MAVLink 2 truncates trailing
/// zeros), after checking the CRC with `extra_crc`.
fn padded_payload<const N: usize>(
    frame: &RawFrame<'_>,
    extra_crc: u8,
) -> Result<[u8; N], HilDecodeError> {
    if !frame.crc_ok(extra_crc) {
        return Err(HilDecodeError::BadCrc {
            msg_id: frame.msg_id,
        });
    }
    if frame.payload.len() > N {
        return Err(HilDecodeError::PayloadTooLong {
            msg_id: frame.msg_id,
            len: frame.payload.len(),
        });
    }
    let mut p = [0u8; N];
    p[..frame.payload.len()].copy_from_slice(frame.payload);
    Ok(p)
}

fn f32_at(p: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]])
}

fn i32_at(p: &[u8], i: usize) -> i32 {
    i32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]])
}

/// COMMAND_LONG (#76, 33 bytes: param1..7 f32, command u16, target_system, target_component,
/// confirmation) or COMMAND_INT (#75, 35 bytes: param1..4 f32, x i32, y i32, z f32, command
/// u16, target_system, target_component, frame, current, autocontinue) → [`SimCommand`].
fn parse_command(frame: &RawFrame<'_>) -> Result<SimCommand, HilDecodeError> {
    if frame.msg_id == COMMAND_LONG_ID {
        let p: [u8; 33] = padded_payload(frame, COMMAND_LONG_DATA::EXTRA_CRC)?;
        let mut params = [0.0f32; 7];
        for (i, v) in params.iter_mut().enumerate() {
            *v = f32_at(&p, 4 * i);
        }
        Ok(SimCommand {
            command: u16::from_le_bytes([p[28], p[29]]),
            params,
            target_system: p[30],
            target_component: p[31],
            confirmation: p[32],
            seq: frame.header.sequence,
        })
    } else {
        let p: [u8; 35] = padded_payload(frame, COMMAND_INT_DATA::EXTRA_CRC)?;
        Ok(SimCommand {
            command: u16::from_le_bytes([p[28], p[29]]),
            params: [
                f32_at(&p, 0),
                f32_at(&p, 4),
                f32_at(&p, 8),
                f32_at(&p, 12),
                i32_at(&p, 16) as f32,
                i32_at(&p, 20) as f32,
                f32_at(&p, 24),
            ],
            target_system: p[30],
            target_component: p[31],
            confirmation: 0,
            seq: frame.header.sequence,
        })
    }
}

/// Append one unsigned MAVLink 2 frame (header, payload with trailing zeros truncated, CRC).
fn write_raw_v2(buf: &mut Vec<u8>, header: MavHeader, msg_id: u32, extra_crc: u8, payload: &[u8]) {
    // MAVLink 2 drops trailing zero bytes of the payload (at least one byte stays).
    let len = payload
        .iter()
        .rposition(|&b| b != 0)
        .map_or(1, |i| i + 1)
        .min(payload.len());
    let start = buf.len();
    let id = msg_id.to_le_bytes();
    buf.extend_from_slice(&[
        mavlink::MAV_STX_V2,
        len as u8,
        0,
        0,
        header.sequence,
        header.system_id as u8,
        header.component_id,
        id[0],
        id[1],
        id[2],
    ]);
    buf.extend_from_slice(&payload[..len]);
    let crc = mavlink::calculate_crc(&buf[start + 1..], extra_crc);
    buf.extend_from_slice(&crc.to_le_bytes());
}

fn f32s(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

/// Encodes sensor frames; owns the MAVLink sequence counter and a reused output buffer.
#[derive(Debug)]
pub struct SensorEncoder {
    seq: u8,
    buf: Vec<u8>,
}

impl Default for SensorEncoder {
    fn default() -> Self {
        Self::new(0)
    }
}

impl SensorEncoder {
    /// An encoder whose first message carries sequence number `first_seq`.
    pub fn new(first_seq: u8) -> Self {
        Self {
            seq: first_seq,
            buf: Vec::with_capacity(512),
        }
    }

    fn header(&mut self) -> MavHeader {
        let h = MavHeader {
            system_id: u32::from(SIM_SYSTEM_ID),
            component_id: SIM_COMPONENT_ID,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        h
    }

    fn push(&mut self, msg: &MavMessage) {
        let header = self.header();
        // Writing into a Vec cannot fail; the message ids are all MAVLink 2 valid.
        let _ = mavlink::write_v2_msg(&mut self.buf, header, msg);
    }

    /// Encode one exchange's datagram (ODOMETRY?, DEBUG_VECT?, HIL_SENSOR) and return it.
    /// Non-finite inputs are sent as they are: the autopilot rejects them (the sensors never
    /// produce them; the plant refuses to step into them).
    pub fn encode(&mut self, frame: &SensorFrame) -> &[u8] {
        self.buf.clear();
        if let Some(state) = &frame.state {
            let [x, y, z] = f32s(ned_from_paper(state.position_m));
            let [vx, vy, vz] = f32s(ned_from_paper(state.velocity_m_s));
            let [p, q, r] = f32s(frd_from_paper_body(state.body_rate_rad_s));
            let quat = ned_quaternion_from_paper_euler(state.euler_rad);
            let mut pose_covariance = [0.0f32; 21];
            pose_covariance[0] = f32::NAN;
            let mut velocity_covariance = [0.0f32; 21];
            velocity_covariance[0] = f32::NAN;
            let msg = MavMessage::ODOMETRY(ODOMETRY_DATA {
                time_usec: frame.time_usec,
                x,
                y,
                z,
                q: quat.map(|c| c as f32),
                vx,
                vy,
                vz,
                rollspeed: p,
                pitchspeed: q,
                yawspeed: r,
                pose_covariance,
                velocity_covariance,
                frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
                child_frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
            });
            self.push(&msg);
        }
        if let Some([theta_l, phi_l]) = frame.swing_rad {
            let msg = MavMessage::DEBUG_VECT(DEBUG_VECT_DATA {
                time_usec: frame.time_usec,
                x: theta_l as f32,
                y: phi_l as f32,
                z: 0.0,
                name: SWING_DEBUG_NAME.into(),
            });
            self.push(&msg);
        }
        let mut sensor = HIL_SENSOR_DATA {
            time_usec: frame.time_usec,
            ..Default::default()
        };
        let mut bits = 0u32;
        if let Some(imu) = &frame.imu {
            [sensor.xacc, sensor.yacc, sensor.zacc] =
                f32s(frd_from_paper_body(imu.specific_force_m_s2));
            [sensor.xgyro, sensor.ygyro, sensor.zgyro] = f32s(frd_from_paper_body(imu.gyro_rad_s));
            bits |= IMU_FIELDS;
        }
        if frame.reset {
            bits |= RESET_FIELD;
        }
        sensor.fields_updated = HilSensorUpdatedFlags::from_bits_retain(bits);
        self.push(&MavMessage::HIL_SENSOR(sensor));
        &self.buf
    }

    /// Encode a COMMAND_ACK (#77: command u16, result, progress 0, result_param2 0,
    /// target_system, target_component) from 1/51 as its own datagram and return it.
    pub fn encode_command_ack(&mut self, ack: &CommandAck) -> &[u8] {
        self.buf.clear();
        let header = self.header();
        let c = ack.command.to_le_bytes();
        let payload = [
            c[0],
            c[1],
            ack.result,
            0,
            0,
            0,
            0,
            0,
            ack.target_system,
            ack.target_component,
        ];
        write_raw_v2(
            &mut self.buf,
            header,
            COMMAND_ACK_ID,
            COMMAND_ACK_DATA::EXTRA_CRC,
            &payload,
        );
        &self.buf
    }
}

/// Decode one message frame from the autopilot.
fn decode_frame(frame: &RawFrame<'_>) -> Result<AutopilotMessage, HilDecodeError> {
    let from_autopilot = frame.header.system_id == u32::from(AUTOPILOT_SYSTEM_ID)
        && frame.header.component_id == AUTOPILOT_COMPONENT_ID;
    let msg = match frame.msg_id {
        HIL_ACTUATOR_CONTROLS_DATA::ID => {
            let m: HIL_ACTUATOR_CONTROLS_DATA = parse_as(frame)?;
            if m.controls[..4].iter().any(|c| !c.is_finite()) {
                return Err(HilDecodeError::NonFinite {
                    msg_id: frame.msg_id,
                });
            }
            let c = |i: usize| f64::from(m.controls[i]).clamp(0.0, 1.0);
            AutopilotMessage::Actuator(ActuatorFrame {
                time_usec: m.time_usec,
                rotor_command: [c(0), c(1), c(2), c(3)],
                armed: m.mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                lockstep: m
                    .flags
                    .contains(HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP),
                seq: frame.header.sequence,
            })
        }
        HEARTBEAT_DATA::ID => {
            let m: HEARTBEAT_DATA = parse_as(frame)?;
            AutopilotMessage::Heartbeat {
                armed: m
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                seq: frame.header.sequence,
            }
        }
        COMMAND_LONG_ID | COMMAND_INT_ID => AutopilotMessage::Command(parse_command(frame)?),
        id => return Err(HilDecodeError::UnexpectedMessage(id)),
    };
    if !from_autopilot {
        return Err(HilDecodeError::WrongSender {
            system: frame.header.system_id,
            component: frame.header.component_id,
        });
    }
    Ok(msg)
}

/// Iterator over the messages of one datagram from the autopilot. Yields each message in
/// order; at the first malformed frame it yields the error and stops (the rest of the
/// datagram cannot be framed reliably).
#[derive(Debug, Clone)]
pub struct AutopilotMessages<'a> {
    rest: &'a [u8],
    first: bool,
}

/// Decode a datagram received from the autopilot.
pub fn decode_autopilot_datagram(datagram: &[u8]) -> AutopilotMessages<'_> {
    AutopilotMessages {
        rest: datagram,
        first: true,
    }
}

impl Iterator for AutopilotMessages<'_> {
    type Item = Result<AutopilotMessage, HilDecodeError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            if self.first {
                self.first = false;
                return Some(Err(HilDecodeError::Empty));
            }
            return None;
        }
        self.first = false;
        match split_frame(self.rest) {
            Ok((frame, rest)) => {
                self.rest = rest;
                Some(decode_frame(&frame))
            }
            Err(e) => {
                self.rest = &[];
                Some(Err(e))
            }
        }
    }
}

/// Decode the first frame of `datagram` as a command from the autopilot (COMMAND_LONG or
/// COMMAND_INT from 1/1); any other message is [`HilDecodeError::UnexpectedMessage`].
pub fn decode_command(datagram: &[u8]) -> Result<SimCommand, HilDecodeError> {
    let (frame, _) = split_frame(datagram)?;
    match frame.msg_id {
        COMMAND_LONG_ID | COMMAND_INT_ID => {
            let cmd = parse_command(&frame)?;
            if frame.header.system_id != u32::from(AUTOPILOT_SYSTEM_ID)
                || frame.header.component_id != AUTOPILOT_COMPONENT_ID
            {
                return Err(HilDecodeError::WrongSender {
                    system: frame.header.system_id,
                    component: frame.header.component_id,
                });
            }
            Ok(cmd)
        }
        id => Err(HilDecodeError::UnexpectedMessage(id)),
    }
}

#[cfg(test)]
mod command_tests {
    use super::*;
    use mavlink::dialects::common::{MavCmd, MavResult};

    fn command_long_from(system: u8, component: u8, cmd: COMMAND_LONG_DATA) -> Vec<u8> {
        let mut buf = Vec::new();
        let header = MavHeader {
            system_id: u32::from(system),
            component_id: component,
            sequence: 7,
        };
        mavlink::write_v2_msg(&mut buf, header, &MavMessage::COMMAND_LONG(cmd)).unwrap();
        buf
    }

    fn kick(d_theta: f32, d_phi: f32) -> COMMAND_LONG_DATA {
        COMMAND_LONG_DATA {
            param1: d_theta,
            param2: d_phi,
            command: MavCmd::MAV_CMD_USER_1,
            target_system: 1,
            target_component: 51,
            ..Default::default()
        }
    }

    #[test]
    fn a_command_long_encoded_by_rust_mavlink_decodes_with_its_params_and_target() {
        let bytes = command_long_from(1, 1, kick(0.25, -0.5));
        let c = decode_command(&bytes).unwrap();
        assert_eq!(c.command, 31010);
        assert_eq!(c.params, [0.25, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!((c.target_system, c.target_component, c.seq), (1, 51, 7));
    }

    #[test]
    fn a_command_id_unknown_to_the_dialect_still_decodes() {
        // Patch the command field (payload offset 28) to 60000 and fix the CRC.
        let mut bytes = command_long_from(1, 1, kick(0.1, 0.0));
        let len = bytes[1] as usize;
        assert!(len >= 30);
        bytes[10 + 28..10 + 30].copy_from_slice(&60000u16.to_le_bytes());
        let crc = mavlink::calculate_crc(&bytes[1..10 + len], COMMAND_LONG_DATA::EXTRA_CRC);
        bytes[10 + len..10 + len + 2].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(decode_command(&bytes).unwrap().command, 60000);
    }

    #[test]
    fn commands_from_others_or_damaged_are_typed_errors_never_panics() {
        let bytes = command_long_from(255, 190, kick(0.1, 0.0));
        assert!(matches!(
            decode_command(&bytes),
            Err(HilDecodeError::WrongSender { system: 255, .. })
        ));
        let good = command_long_from(1, 1, kick(0.1, 0.2));
        let mut bad_crc = good.clone();
        let n = bad_crc.len();
        bad_crc[n - 1] ^= 0xff;
        assert!(matches!(
            decode_command(&bad_crc),
            Err(HilDecodeError::BadCrc { .. })
        ));
        for cut in 0..good.len() {
            assert!(decode_command(&good[..cut]).is_err());
        }
        // A payload longer than COMMAND_LONG's 33 bytes.
        let mut long = good[..10].to_vec();
        long[1] = 40;
        long.extend_from_slice(&[1u8; 40]);
        let crc = mavlink::calculate_crc(&long[1..], COMMAND_LONG_DATA::EXTRA_CRC);
        long.extend_from_slice(&crc.to_le_bytes());
        assert!(matches!(
            decode_command(&long),
            Err(HilDecodeError::PayloadTooLong { len: 40, .. })
        ));
    }

    #[test]
    fn the_command_ack_parses_with_rust_mavlinks_own_layout_and_crc() {
        let mut enc = SensorEncoder::new(3);
        let bytes = enc
            .encode_command_ack(&CommandAck {
                command: 31010,
                result: 4,
                target_system: 1,
                target_component: 1,
            })
            .to_vec();
        let (frame, rest) = split_frame(&bytes).unwrap();
        assert!(rest.is_empty());
        assert_eq!(frame.msg_id, COMMAND_ACK_ID);
        assert_eq!((frame.header.system_id, frame.header.component_id), (1, 51));
        assert_eq!(frame.header.sequence, 3);
        let ack: COMMAND_ACK_DATA = parse_as(&frame).unwrap();
        assert_eq!(ack.command, MavCmd::MAV_CMD_USER_1);
        assert_eq!(ack.result, MavResult::MAV_RESULT_FAILED);
        assert_eq!(&frame.payload[8..10], &[1, 1]);
    }
}
