//! # HIL codec, autopilot side (pure: bytes in, bytes out)
//!
//! Inputs: datagrams from the simulator (ODOMETRY, DEBUG_VECT "SWING", HIL_SENSOR; the wire
//! protocol is specified once, in `sim_bridge::link`, and summarised in [`crate::link`]).
//! Outputs: typed [`SensorFrame`]s in the paper's frames (converted by [`crate::frames`]
//! only), and, the other way, [`ActuatorFrame`] / heartbeat → MAVLink 2 bytes
//! (HIL_ACTUATOR_CONTROLS, HEARTBEAT).
//!
//! [`SensorDecoder`] assembles a frame: ODOMETRY and DEBUG_VECT are kept with their
//! `time_usec`; HIL_SENSOR closes the frame and picks up the ones with the same `time_usec`.
//! Units SI; `time_usec` µs of simulation time. Nothing here panics on any input: malformed
//! bytes, truncation, wrong CRC, unexpected ids, non-finite values give [`HilDecodeError`].

use crate::frames::{
    paper_body_from_frd, paper_euler_from_ned_quaternion, paper_from_ned, quaternion_rotation,
};
use crate::types::{SwingMeasurement, VehicleState};
use mavlink::dialects::common::{
    HilActuatorControlsFlags, MavAutopilot, MavFrame, MavMessage, MavModeFlag, MavState, MavType,
    DEBUG_VECT_DATA, HEARTBEAT_DATA, HIL_ACTUATOR_CONTROLS_DATA, HIL_SENSOR_DATA, ODOMETRY_DATA,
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
}

const HEADER_LEN: usize = 10;
const CRC_LEN: usize = 2;
const SIGNATURE_LEN: usize = 13;
const IFLAG_SIGNED: u8 = 0x01;

/// One MAVLink 2 frame cut out of a datagram, CRC not yet checked.
#[derive(Debug, Clone, Copy)]
struct RawFrame<'a> {
    seq: u8,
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
}

impl SensorDecoder {
    /// A decoder with nothing pending.
    pub fn new() -> Self {
        Self::default()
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
