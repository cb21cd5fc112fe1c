//! # HIL codec, autopilot side (pure: bytes in, bytes out)
//!
//! Inputs: datagrams from the simulator (ODOMETRY, DEBUG_VECT "SWING", HIL_SENSOR; the wire
//! protocol is specified once, in `sim_bridge::link`, and summarised in [`crate::link`]).
//! Outputs: typed [`SensorFrame`]s in the paper's frames (converted by [`crate::frames`]
//! only), and, the other way, [`ActuatorFrame`] / heartbeat → MAVLink 2 bytes
//! (HIL_ACTUATOR_CONTROLS, HEARTBEAT).
//! Ground-station commands for the simulator (addressed to 1/51, routed by
//! [`crate::gcs::forward`]) go out as COMMAND_LONG / COMMAND_INT
//! ([`ActuatorEncoder::encode_command`]); the simulator's COMMAND_ACK (from 1/51) comes back
//! in any datagram and is kept by the decoder until [`SensorDecoder::take_command_ack`].
//! Those three are framed by hand (common.xml layout, CRC_EXTRA of the generated types):
//! rust-mavlink's typed `MavCmd` cannot carry a command id it does not know.
//!
//! [`SensorDecoder`] assembles a frame: ODOMETRY and DEBUG_VECT are kept with their
//! `time_usec`; HIL_SENSOR closes the frame and picks up the ones with the same `time_usec`.
//! Units SI; `time_usec` µs of simulation time. Nothing here panics on any input: malformed
//! bytes, truncation, wrong CRC, unexpected ids, non-finite values give [`HilDecodeError`].

use crate::commander::command::{Command, CommandCoords};
use crate::frames::{
    paper_body_from_frd, paper_euler_from_ned_quaternion, paper_from_ned, quaternion_rotation,
};
use crate::types::{SwingMeasurement, VehicleState};
use mavlink::dialects::common::{
    HilActuatorControlsFlags, MavAutopilot, MavFrame, MavMessage, MavModeFlag, MavState, MavType,
    COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, DEBUG_VECT_DATA, HEARTBEAT_DATA,
    HIL_ACTUATOR_CONTROLS_DATA, HIL_SENSOR_DATA, ODOMETRY_DATA,
};
use mavlink::{MavHeader, MavlinkVersion, MessageData};

/// Autopilot MAVLink system id.
pub const AUTOPILOT_SYSTEM_ID: u8 = 1;
/// Autopilot MAVLink component id (MAV_COMP_ID_AUTOPILOT1).
pub const AUTOPILOT_COMPONENT_ID: u8 = 1;
/// Simulator MAVLink system id.
pub const SIM_SYSTEM_ID: u8 = 1;
/// Simulator MAVLink component id.
pub const SIM_COMPONENT_ID: u8 = 51;
/// DEBUG_VECT name of the swing-angle measurement.
pub const SWING_DEBUG_NAME: &str = "SWING";
/// `fields_updated` accel bits (xacc, yacc, zacc).
pub const ACCEL_FIELDS: u32 = 0b111;
/// `fields_updated` gyro bits (xgyro, ygyro, zgyro).
pub const GYRO_FIELDS: u32 = 0b111_000;
/// `fields_updated` bit 31: the simulator performed a full reset.
pub const RESET_FIELD: u32 = 1 << 31;

/// One IMU sample, paper body frame (x fwd, y left, z up).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImuMeasurement {
    /// Specific force a − g, body frame, m/s² (+g on z at rest).
    pub specific_force_m_s2: [f64; 3],
    /// Angular rate, body frame, rad/s.
    pub gyro_rad_s: [f64; 3],
}

/// One exchange from the simulator, in the paper's frames.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorFrame {
    /// Simulation time of the frame (the frame counter), µs.
    pub time_usec: u64,
    /// The simulator flagged a full reset (frame 0 of a run).
    pub reset: bool,
    /// IMU sample (both accel and gyro groups updated), if present.
    pub imu: Option<ImuMeasurement>,
    /// Measured vehicle state (ODOMETRY), if sent with this frame.
    pub state: Option<VehicleState>,
    /// Swing-angle measurement (DEBUG_VECT "SWING"), if due this frame.
    pub swing: Option<SwingMeasurement>,
    /// MAVLink sequence number of the HIL_SENSOR message.
    pub seq: u8,
}

/// The autopilot's answer to one sensor frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorFrame {
    /// `time_usec` of the answered sensor frame, µs.
    pub time_usec: u64,
    /// Normalised rotor commands 0..1, rotor 1 front, 2 right, 3 back, 4 left.
    pub rotor_command: [f64; 4],
    /// Motors armed.
    pub armed: bool,
    /// Lockstep flag (the autopilot steps once per frame; always true here).
    pub lockstep: bool,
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
    /// A message id this link does not use (or a DEBUG_VECT with another name).
    #[error("unexpected message id {0}")]
    UnexpectedMessage(u32),
    /// CRC mismatch.
    #[error("bad CRC on message id {msg_id}")]
    BadCrc { msg_id: u32 },
    /// The payload did not parse (bad enum value, oversize payload).
    #[error("payload of message id {msg_id} does not parse")]
    BadPayload { msg_id: u32 },
    /// A NaN or infinite value.
    #[error("non-finite value in message id {msg_id}")]
    NonFinite { msg_id: u32 },
    /// ODOMETRY in a frame we do not take (frame_id must be LOCAL_NED, child_frame_id
    /// LOCAL_NED or BODY_FRD).
    #[error("ODOMETRY frame ids {frame_id}/{child_frame_id} not supported")]
    UnsupportedFrame { frame_id: u8, child_frame_id: u8 },
    /// A zero or non-finite attitude quaternion.
    #[error("invalid attitude quaternion")]
    BadQuaternion,
    /// A message from a system/component that is not the simulator (COMMAND_ACK).
    #[error("message id {msg_id} from {system}/{component}, not the simulator")]
    WrongSender {
        msg_id: u32,
        system: u8,
        component: u8,
    },
    /// A payload longer than the message's layout.
    #[error("payload of message id {msg_id} too long ({len} bytes)")]
    PayloadTooLong { msg_id: u32, len: usize },
}

/// MAVLink message id of COMMAND_INT.
pub const COMMAND_INT_ID: u32 = 75;
/// MAVLink message id of COMMAND_LONG.
pub const COMMAND_LONG_ID: u32 = 76;
/// MAVLink message id of COMMAND_ACK.
pub const COMMAND_ACK_ID: u32 = 77;
/// COMMAND_ACKs kept between two [`SensorDecoder::take_command_ack`] calls (more are
/// dropped, oldest kept: a ground station retries a command it got no answer for).
pub const PENDING_ACKS: usize = 4;

/// The simulator's answer to a forwarded command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimCommandAck {
    /// `MAV_CMD` id acknowledged.
    pub command: u16,
    /// `MAV_RESULT`.
    pub result: u8,
    /// Addressee system (us, 1).
    pub target_system: u8,
    /// Addressee component (us, 1).
    pub target_component: u8,
}

const HEADER_LEN: usize = 10;
const CRC_LEN: usize = 2;
const SIGNATURE_LEN: usize = 13;
const IFLAG_SIGNED: u8 = 0x01;

/// One MAVLink 2 frame cut out of a datagram, CRC not yet checked.
#[derive(Debug, Clone, Copy)]
struct RawFrame<'a> {
    seq: u8,
    system: u8,
    component: u8,
    msg_id: u32,
    payload: &'a [u8],
    crc_span: &'a [u8],
    crc: u16,
}

fn split_frame(buf: &[u8]) -> Result<(RawFrame<'_>, &[u8]), HilDecodeError> {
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
    Ok((
        RawFrame {
            seq: buf[4],
            system: buf[5],
            component: buf[6],
            msg_id: u32::from_le_bytes([buf[7], buf[8], buf[9], 0]),
            payload: &buf[HEADER_LEN..payload_end],
            crc_span: &buf[1..payload_end],
            crc: u16::from_le_bytes([buf[payload_end], buf[payload_end + 1]]),
        },
        &buf[total..],
    ))
}

fn parse_as<D: MessageData>(frame: &RawFrame<'_>) -> Result<D, HilDecodeError> {
    if mavlink::calculate_crc(frame.crc_span, D::EXTRA_CRC) != frame.crc {
        return Err(HilDecodeError::BadCrc {
            msg_id: frame.msg_id,
        });
    }
    D::deser(MavlinkVersion::V2, frame.payload).map_err(|_| HilDecodeError::BadPayload {
        msg_id: frame.msg_id,
    })
}

/// COMMAND_ACK (#77: command u16, result, progress, result_param2 i32, target_system,
/// target_component; trailing zeros truncated) from the simulator → [`SimCommandAck`].
fn parse_command_ack(frame: &RawFrame<'_>) -> Result<SimCommandAck, HilDecodeError> {
    let id = frame.msg_id;
    if mavlink::calculate_crc(frame.crc_span, COMMAND_ACK_DATA::EXTRA_CRC) != frame.crc {
        return Err(HilDecodeError::BadCrc { msg_id: id });
    }
    if (frame.system, frame.component) != (SIM_SYSTEM_ID, SIM_COMPONENT_ID) {
        return Err(HilDecodeError::WrongSender {
            msg_id: id,
            system: frame.system,
            component: frame.component,
        });
    }
    let mut p = [0u8; 10];
    if frame.payload.len() > p.len() {
        return Err(HilDecodeError::PayloadTooLong {
            msg_id: id,
            len: frame.payload.len(),
        });
    }
    p[..frame.payload.len()].copy_from_slice(frame.payload);
    Ok(SimCommandAck {
        command: u16::from_le_bytes([p[0], p[1]]),
        result: p[2],
        target_system: p[8],
        target_component: p[9],
    })
}

fn f64s(v: [f32; 3]) -> [f64; 3] {
    [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])]
}

fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn mat_vec(m: [[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// ODOMETRY → paper-frame vehicle state.
fn state_from_odometry(m: &ODOMETRY_DATA) -> Result<VehicleState, HilDecodeError> {
    let id = ODOMETRY_DATA::ID;
    let values = [
        m.x,
        m.y,
        m.z,
        m.vx,
        m.vy,
        m.vz,
        m.rollspeed,
        m.pitchspeed,
        m.yawspeed,
    ];
    if !all_finite(&values) || !all_finite(&m.q) {
        return Err(HilDecodeError::NonFinite { msg_id: id });
    }
    let q = m.q.map(f64::from);
    let euler_rad = paper_euler_from_ned_quaternion(q).ok_or(HilDecodeError::BadQuaternion)?;
    let v = f64s([m.vx, m.vy, m.vz]);
    let velocity_ned = match (m.frame_id, m.child_frame_id) {
        (MavFrame::MAV_FRAME_LOCAL_NED, MavFrame::MAV_FRAME_LOCAL_NED) => v,
        (MavFrame::MAV_FRAME_LOCAL_NED, MavFrame::MAV_FRAME_BODY_FRD) => {
            // Velocity in body FRD (the message's other convention): rotate to NED by q.
            let n2: f64 = q.iter().map(|c| c * c).sum();
            let qn = q.map(|c| c / n2.sqrt());
            mat_vec(quaternion_rotation(qn), v)
        }
        (f, c) => {
            return Err(HilDecodeError::UnsupportedFrame {
                frame_id: f as u8,
                child_frame_id: c as u8,
            })
        }
    };
    Ok(VehicleState {
        position_m: paper_from_ned(f64s([m.x, m.y, m.z])),
        velocity_m_s: paper_from_ned(velocity_ned),
        euler_rad,
        body_rate_rad_s: paper_body_from_frd(f64s([m.rollspeed, m.pitchspeed, m.yawspeed])),
    })
}

/// Assembles [`SensorFrame`]s from the simulator's datagrams. Keeps at most one pending
/// state and one pending swing sample (no allocation).
#[derive(Debug, Clone, Default)]
pub struct SensorDecoder {
    pending_state: Option<(u64, VehicleState)>,
    pending_swing: Option<(u64, SwingMeasurement)>,
    acks: [Option<SimCommandAck>; PENDING_ACKS],
}

impl SensorDecoder {
    /// A decoder with nothing pending.
    pub fn new() -> Self {
        Self::default()
    }

    /// The oldest COMMAND_ACK from the simulator not taken yet (see [`PENDING_ACKS`]).
    pub fn take_command_ack(&mut self) -> Option<SimCommandAck> {
        let first = self.acks[0].take();
        self.acks.rotate_left(1);
        first
    }

    fn keep_ack(&mut self, ack: SimCommandAck) {
        if let Some(slot) = self.acks.iter_mut().find(|a| a.is_none()) {
            *slot = Some(ack);
        }
    }

    /// Decode one datagram. `Ok(Some(frame))` when it completes a frame (HIL_SENSOR), in
    /// which case anything after the HIL_SENSOR in the same datagram is ignored;
    /// `Ok(None)` when it only carried parts of the next frame; `Err` at the first
    /// malformed message (the parts decoded before it stay pending).
    pub fn decode(&mut self, datagram: &[u8]) -> Result<Option<SensorFrame>, HilDecodeError> {
        if datagram.is_empty() {
            return Err(HilDecodeError::Empty);
        }
        let mut rest = datagram;
        while !rest.is_empty() {
            let (frame, tail) = split_frame(rest)?;
            rest = tail;
            match frame.msg_id {
                ODOMETRY_DATA::ID => {
                    let m: ODOMETRY_DATA = parse_as(&frame)?;
                    self.pending_state = Some((m.time_usec, state_from_odometry(&m)?));
                }
                DEBUG_VECT_DATA::ID => {
                    let m: DEBUG_VECT_DATA = parse_as(&frame)?;
                    if m.name.to_str() != Ok(SWING_DEBUG_NAME) {
                        return Err(HilDecodeError::UnexpectedMessage(frame.msg_id));
                    }
                    if !all_finite(&[m.x, m.y]) {
                        return Err(HilDecodeError::NonFinite {
                            msg_id: frame.msg_id,
                        });
                    }
                    self.pending_swing = Some((
                        m.time_usec,
                        SwingMeasurement {
                            theta_l_rad: f64::from(m.x),
                            phi_l_rad: f64::from(m.y),
                        },
                    ));
                }
                COMMAND_ACK_ID => {
                    let ack = parse_command_ack(&frame)?;
                    self.keep_ack(ack);
                }
                HIL_SENSOR_DATA::ID => {
                    let m: HIL_SENSOR_DATA = parse_as(&frame)?;
                    return self.close(&m, frame.seq).map(Some);
                }
                id => return Err(HilDecodeError::UnexpectedMessage(id)),
            }
        }
        Ok(None)
    }

    fn close(&mut self, m: &HIL_SENSOR_DATA, seq: u8) -> Result<SensorFrame, HilDecodeError> {
        let bits = m.fields_updated.bits();
        let imu_bits = ACCEL_FIELDS | GYRO_FIELDS;
        let imu = if bits & imu_bits == imu_bits {
            let acc = [m.xacc, m.yacc, m.zacc];
            let gyro = [m.xgyro, m.ygyro, m.zgyro];
            if !all_finite(&acc) || !all_finite(&gyro) {
                return Err(HilDecodeError::NonFinite {
                    msg_id: HIL_SENSOR_DATA::ID,
                });
            }
            Some(ImuMeasurement {
                specific_force_m_s2: paper_body_from_frd(f64s(acc)),
                gyro_rad_s: paper_body_from_frd(f64s(gyro)),
            })
        } else {
            None
        };
        let t = m.time_usec;
        let state = self
            .pending_state
            .take()
            .and_then(|(ts, s)| (ts == t).then_some(s));
        let swing = self
            .pending_swing
            .take()
            .and_then(|(ts, s)| (ts == t).then_some(s));
        Ok(SensorFrame {
            time_usec: t,
            reset: bits & RESET_FIELD != 0,
            imu,
            state,
            swing,
            seq,
        })
    }
}

/// Encodes the autopilot's messages to the simulator; owns the MAVLink sequence counter and
/// a reused output buffer.
#[derive(Debug)]
pub struct ActuatorEncoder {
    seq: u8,
    buf: Vec<u8>,
}

impl Default for ActuatorEncoder {
    fn default() -> Self {
        Self::new(0)
    }
}

impl ActuatorEncoder {
    /// An encoder whose first message carries sequence number `first_seq`.
    pub fn new(first_seq: u8) -> Self {
        Self {
            seq: first_seq,
            buf: Vec::with_capacity(128),
        }
    }

    fn encode(&mut self, msg: &MavMessage) -> &[u8] {
        let header = MavHeader {
            system_id: u32::from(AUTOPILOT_SYSTEM_ID),
            component_id: AUTOPILOT_COMPONENT_ID,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        self.buf.clear();
        // Writing into a Vec cannot fail.
        let _ = mavlink::write_v2_msg(&mut self.buf, header, msg);
        &self.buf
    }

    /// HIL_ACTUATOR_CONTROLS for `frame`. Commands are clamped to 0..1 and a non-finite
    /// command is sent as 0: the autopilot never puts a non-finite command on the wire.
    pub fn encode_actuator(&mut self, frame: &ActuatorFrame) -> &[u8] {
        let mut controls = [0.0f32; 16];
        for (c, &u) in controls.iter_mut().zip(frame.rotor_command.iter()) {
            *c = if u.is_finite() {
                u.clamp(0.0, 1.0) as f32
            } else {
                0.0
            };
        }
        let mut mode = MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED;
        if frame.armed {
            mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        let flags = if frame.lockstep {
            HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
        } else {
            HilActuatorControlsFlags::empty()
        };
        self.encode(&MavMessage::HIL_ACTUATOR_CONTROLS(
            HIL_ACTUATOR_CONTROLS_DATA {
                time_usec: frame.time_usec,
                flags,
                controls,
                mode,
            },
        ))
    }

    /// `cmd` (a ground station's command addressed to the simulator) as COMMAND_LONG, or as
    /// COMMAND_INT when it came as one, from 1/1 to `target` (system, component).
    /// Non-finite params are sent as they are: the simulator answers MAV_RESULT_FAILED.
    pub fn encode_command(&mut self, cmd: &Command, target: (u8, u8)) -> &[u8] {
        let header = MavHeader {
            system_id: u32::from(AUTOPILOT_SYSTEM_ID),
            component_id: AUTOPILOT_COMPONENT_ID,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        self.buf.clear();
        let mut p = [0u8; 35];
        for (i, v) in cmd.params.iter().enumerate() {
            p[4 * i..4 * i + 4].copy_from_slice(&v.to_le_bytes());
        }
        let (id, extra, len) = match cmd.coords {
            CommandCoords::Float { param5, param6 } => {
                // COMMAND_LONG: param1..7 f32, command, target_system, target_component,
                // confirmation (33 bytes).
                p[16..20].copy_from_slice(&param5.to_le_bytes());
                p[20..24].copy_from_slice(&param6.to_le_bytes());
                (COMMAND_LONG_ID, COMMAND_LONG_DATA::EXTRA_CRC, 33)
            }
            CommandCoords::Int { x, y, frame } => {
                // COMMAND_INT: param1..4, x, y, z, command, targets, frame, current,
                // autocontinue (35 bytes).
                p[16..20].copy_from_slice(&x.to_le_bytes());
                p[20..24].copy_from_slice(&y.to_le_bytes());
                p[32] = frame;
                (COMMAND_INT_ID, COMMAND_INT_DATA::EXTRA_CRC, 35)
            }
        };
        p[24..28].copy_from_slice(&cmd.param7.to_le_bytes());
        p[28..30].copy_from_slice(&cmd.command.to_le_bytes());
        p[30] = target.0;
        p[31] = target.1;
        write_raw_v2(&mut self.buf, header, id, extra, &p[..len]);
        &self.buf
    }

    /// HEARTBEAT announcing the autopilot to the simulator (quadrotor, PX4 identity).
    pub fn encode_heartbeat(&mut self, armed: bool) -> &[u8] {
        let mut base_mode =
            MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if armed {
            base_mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        self.encode(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode,
            system_status: if armed {
                MavState::MAV_STATE_ACTIVE
            } else {
                MavState::MAV_STATE_STANDBY
            },
            mavlink_version: 3,
        }))
    }
}

/// Append one unsigned MAVLink 2 frame (payload with trailing zeros truncated, as MAVLink 2
/// senders do; at least one byte stays).
fn write_raw_v2(buf: &mut Vec<u8>, header: MavHeader, msg_id: u32, extra_crc: u8, payload: &[u8]) {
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

#[cfg(test)]
mod command_tests {
    use super::*;
    use mavlink::dialects::common::MavCmd;

    fn ack_from(system: u8, component: u8, command: u16, result: u8) -> Vec<u8> {
        let c = command.to_le_bytes();
        let mut buf = Vec::new();
        let header = MavHeader {
            system_id: u32::from(system),
            component_id: component,
            sequence: 0,
        };
        let payload = [c[0], c[1], result, 0, 0, 0, 0, 0, 1, 1];
        write_raw_v2(
            &mut buf,
            header,
            COMMAND_ACK_ID,
            COMMAND_ACK_DATA::EXTRA_CRC,
            &payload,
        );
        buf
    }

    #[test]
    fn a_forwarded_command_long_parses_as_rust_mavlinks_command_long() {
        let mut cmd = Command::long(31010, [0.25, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        cmd.source_system = 255;
        let mut enc = ActuatorEncoder::new(9);
        let bytes = enc.encode_command(&cmd, (1, 51)).to_vec();
        let (frame, rest) = split_frame(&bytes).unwrap();
        assert!(rest.is_empty());
        assert_eq!((frame.system, frame.component, frame.seq), (1, 1, 9));
        assert_eq!(frame.msg_id, COMMAND_LONG_ID);
        let m: COMMAND_LONG_DATA = parse_as(&frame).unwrap();
        assert_eq!(m.command, MavCmd::MAV_CMD_USER_1);
        assert_eq!((m.param1, m.param2, m.param7), (0.25, -0.5, 0.0));
        assert_eq!((m.target_system, m.target_component), (1, 51));
    }

    #[test]
    fn a_forwarded_command_int_keeps_its_int_coordinates_and_frame() {
        let cmd = Command::int(31010, 6, [0.1, 0.2, 0.0, 0.0], 123, -456, 7.5);
        let mut enc = ActuatorEncoder::new(0);
        let bytes = enc.encode_command(&cmd, (1, 51)).to_vec();
        let (frame, _) = split_frame(&bytes).unwrap();
        let m: COMMAND_INT_DATA = parse_as(&frame).unwrap();
        assert_eq!((m.x, m.y, m.z, m.param1), (123, -456, 7.5, 0.1));
        assert_eq!(m.frame as u8, 6);
        assert_eq!(m.command, MavCmd::MAV_CMD_USER_1);
    }

    #[test]
    fn the_simulators_ack_is_kept_until_taken_even_beside_a_sensor_frame() {
        let mut d = SensorDecoder::new();
        // An ACK alone completes no frame.
        assert_eq!(d.decode(&ack_from(1, 51, 31010, 0)), Ok(None));
        assert_eq!(
            d.take_command_ack(),
            Some(SimCommandAck {
                command: 31010,
                result: 0,
                target_system: 1,
                target_component: 1
            })
        );
        assert_eq!(d.take_command_ack(), None);
        // More than PENDING_ACKS: the oldest are kept, in order.
        for r in 0..6u8 {
            assert_eq!(d.decode(&ack_from(1, 51, 400, r)), Ok(None));
        }
        for r in 0..PENDING_ACKS as u8 {
            assert_eq!(d.take_command_ack().map(|a| a.result), Some(r));
        }
        assert_eq!(d.take_command_ack(), None);
    }

    #[test]
    fn acks_from_others_or_damaged_are_typed_errors() {
        let mut d = SensorDecoder::new();
        assert!(matches!(
            d.decode(&ack_from(1, 1, 31010, 0)),
            Err(HilDecodeError::WrongSender { component: 1, .. })
        ));
        let mut bad = ack_from(1, 51, 31010, 0);
        let n = bad.len();
        bad[n - 2] ^= 0x55;
        assert!(matches!(d.decode(&bad), Err(HilDecodeError::BadCrc { .. })));
        let good = ack_from(1, 51, 31010, 0);
        for cut in 1..good.len() {
            assert!(d.decode(&good[..cut]).is_err());
        }
        assert_eq!(d.take_command_ack(), None);
    }
}
