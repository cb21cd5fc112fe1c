//! # GCS codec: typed ground-station messages ↔ MAVLink bytes
//!
//! Inputs: bytes from a UDP datagram or a TCP stream (MAVLink 1 or 2, common dialect);
//! typed [`GcsOutbound`] messages. Outputs: [`DecodedFrame`]s (typed [`GcsInbound`] with
//! sender and addressee) and MAVLink 2 frames from system/component (1, 1) with a running
//! sequence number, written into one reused buffer.
//!
//! - Framing: [`FrameStream`] finds frames in a byte stream (a frame may span several TCP
//!   reads, one read may hold several frames, garbage between frames is skipped); a UDP
//!   datagram goes through [`GcsCodec::decode_datagram`]. A candidate frame with a bad CRC,
//!   of a message outside the common dialect, or with unknown MAVLink 2 incompatibility
//!   flags costs one byte and the scan resumes, so a false start byte in garbage never
//!   hides a real frame behind it. Signed frames are framed here (the 13-byte trailer
//!   skipped; a signed frame cut before its trailer, with the next frame where the trailer
//!   should be, is dropped and the next frame kept); their signatures are checked by [`super::signing`], which the `_raw`
//!   variants ([`GcsCodec::decode_datagram_raw`], [`FrameStream::next_frame_raw`]) feed
//!   with each frame's bytes. Decoding
//!   never panics: every malformed input becomes a counted [`DecodeError`] ([`CodecStats`]).
//! - Encoding: typed messages with rust-mavlink's `write_v2_msg`. The messages whose fields
//!   are enums that must carry values outside the crate's enum tables (COMMAND_ACK of an
//!   unknown command id, MISSION_ITEM_INT's command and frame) or whose extension fields
//!   matter (COMMAND_ACK target, MISSION_* `mission_type`, MISSION_CURRENT `total` /
//!   `mission_state`) are framed here from their byte layout (common.xml field order:
//!   base fields by size, then extensions in declaration order), CRC_EXTRA from the
//!   crate. Likewise COMMAND_*/MISSION_* are decoded from their bytes, so that an unknown
//!   command id can still be answered with UNSUPPORTED and `mission_type` is read whether
//!   or not the crate was built with `mav2-message-extensions`, and PARAM_SET, so that a
//!   `param_type` outside `MAV_PARAM_TYPE` (0, 255) still reaches the parameter service,
//!   which refuses it with an answer.
//! - Frames: SET_POSITION_TARGET_LOCAL_NED is converted NED → paper with
//!   `hil_wire::frames` (x = N, y = −E, z = −D, ψ = −yaw); nothing else is converted here.

// Struct literals end in `..Default::default()` so this file compiles whether or not the
// crate's `mav2-message-extensions` feature adds fields; without it the update is empty.
#![allow(clippy::needless_update)]

use mavlink::dialects::common::{
    AttitudeTargetTypemask, EstimatorStatusFlags, GpsFixType, MavAutopilot, MavBatteryFunction,
    MavBatteryType, MavFrame, MavLandedState, MavMessage, MavModeFlag, MavParamType,
    MavProtocolCapability, MavSeverity, MavState, MavSysStatusSensor, MavType, MavVtolState,
    PositionTargetTypemask, ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, ATTITUDE_TARGET_DATA,
    AUTOPILOT_VERSION_DATA, BATTERY_STATUS_DATA, DEBUG_VECT_DATA, ESTIMATOR_STATUS_DATA,
    EXTENDED_SYS_STATE_DATA, GLOBAL_POSITION_INT_DATA, GPS_RAW_INT_DATA, HEARTBEAT_DATA,
    HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA, MESSAGE_INTERVAL_DATA, MISSION_ITEM_REACHED_DATA,
    NAMED_VALUE_FLOAT_DATA, PARAM_VALUE_DATA, POSITION_TARGET_LOCAL_NED_DATA,
    SERVO_OUTPUT_RAW_DATA, STATUSTEXT_DATA, SYSTEM_TIME_DATA, SYS_STATUS_DATA, TIMESYNC_DATA,
    VFR_HUD_DATA,
};
use mavlink::types::CharArray;
use mavlink::{MavHeader, MavlinkVersion, Message};

use crate::commander::command::Command;
use crate::commander::offboard::OffboardSetpoint;
use crate::gcs::messages::{param_type, GcsInbound, GcsOutbound, InboundFrame, WireName};
use crate::mission::{MissionItem, MissionMsg, PeerId};
use hil_wire::frames;

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const V1_HEADER: usize = 6;
const V2_HEADER: usize = 10;
const SIGNATURE_LEN: usize = 13;
const INCOMPAT_SIGNED: u8 = 0x01;
/// Largest MAVLink frame (v2, 255-byte payload, signed).
pub const MAX_FRAME_LEN: usize = V2_HEADER + 255 + 2 + SIGNATURE_LEN;

/// A frame that could not be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Checksum mismatch.
    #[error("bad CRC (message id {msg_id})")]
    BadCrc {
        /// Message id in the header.
        msg_id: u32,
    },
    /// The message is not in the common dialect.
    #[error("unknown message id {msg_id}")]
    UnknownMessage {
        /// Message id.
        msg_id: u32,
    },
    /// The payload does not parse (e.g. an enum value out of range).
    #[error("payload of message id {msg_id} does not parse")]
    BadPayload {
        /// Message id.
        msg_id: u32,
    },
    /// MAVLink 2 incompatibility flags we do not implement.
    #[error("unsupported MAVLink 2 incompatibility flags {0:#04x}")]
    IncompatFlags(u8),
}

/// Counters of what the decoder saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CodecStats {
    /// Frames decoded.
    pub frames: u64,
    /// Bytes skipped outside frames.
    pub garbage_bytes: u64,
    /// Frames with a bad CRC.
    pub bad_crc: u64,
    /// Frames of unknown messages (skipped, not an error: other dialects).
    pub unknown: u64,
    /// Frames whose payload did not parse.
    pub bad_payload: u64,
    /// Frames with unsupported incompatibility flags.
    pub bad_flags: u64,
}

impl CodecStats {
    /// Malformed frames (SYS_STATUS.errors_comm).
    pub fn errors(&self) -> u64 {
        self.bad_crc + self.bad_payload + self.bad_flags
    }

    fn count(&mut self, r: &Result<DecodedFrame, DecodeError>) {
        match r {
            Ok(_) => self.frames += 1,
            Err(DecodeError::BadCrc { .. }) => self.bad_crc += 1,
            Err(DecodeError::UnknownMessage { .. }) => self.unknown += 1,
            Err(DecodeError::BadPayload { .. }) => self.bad_payload += 1,
            Err(DecodeError::IncompatFlags(_)) => self.bad_flags += 1,
        }
    }
}

/// One decoded frame: sender ids, addressee, message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodedFrame {
    /// MAVLink version of the frame.
    pub version: MavlinkVersion,
    /// Sender system id.
    pub system: u8,
    /// Sender component id.
    pub component: u8,
    /// (target_system, target_component) of addressed messages.
    pub target: Option<(u8, u8)>,
    /// The message.
    pub msg: GcsInbound,
}

impl DecodedFrame {
    /// As an [`InboundFrame`] received on `link`.
    pub fn on_link(&self, link: u16) -> InboundFrame {
        InboundFrame {
            from: PeerId {
                system: self.system,
                component: self.component,
                link,
            },
            target: self.target,
            msg: self.msg,
        }
    }
}

enum Scan {
    /// A complete candidate frame of this length at the start of the buffer.
    Frame(usize),
    /// Need more bytes.
    Need,
    /// Skip this many garbage bytes.
    Skip(usize),
}

/// The next candidate frame at the start of `buf`. `stream`: more bytes may follow (a TCP
/// connection), so a frame that may start inside a signed frame's trailer is waited for.
fn scan(buf: &[u8], stream: bool) -> Scan {
    let Some(i) = buf.iter().position(|&b| b == STX_V1 || b == STX_V2) else {
        return Scan::Skip(buf.len());
    };
    if i > 0 {
        return Scan::Skip(i);
    }
    let Some(total) = candidate_len(buf) else {
        return Scan::Need;
    };
    if buf.len() < total {
        return Scan::Need;
    }
    let signed = buf[0] == STX_V2 && buf[2] & INCOMPAT_SIGNED != 0;
    // Only a frame that is one (valid CRC) can have been cut: a false start byte in
    // garbage costs one byte as always, and never makes a stream wait.
    if signed && decode_frame(&buf[..total]).is_ok() {
        match frame_in_signature(buf, total) {
            // A signed frame cut before its signature, the next frame right behind it: the
            // cut frame is garbage (it cannot be verified), and the next frame is kept.
            Hidden::Frame => return Scan::Skip(total - SIGNATURE_LEN),
            Hidden::Maybe if stream => return Scan::Need,
            Hidden::Maybe | Hidden::No => {}
        }
    }
    Scan::Frame(total)
}

/// Whether a frame starts inside a signed frame's 13-byte trailer.
enum Hidden {
    /// A complete frame with a valid CRC.
    Frame,
    /// The start of a plausible MAVLink 2 frame (flags 0 or 1, a known message id, as far
    /// as the bytes go) that is not complete yet.
    Maybe,
    /// Neither.
    No,
}

/// Is there a frame inside the 13-byte "signature" of the signed frame of length `total`
/// at the start of `buf`? Then that frame was cut before its signature (a sender that died
/// mid-frame, a truncated write), and taking the next frame's first bytes as its signature
/// would eat the next frame. A real signature holds a complete frame only by chance (a
/// start byte, a plausible header and a matching 16-bit CRC with the message's CRC_EXTRA:
/// ~10⁻⁸ per signed frame, costing that frame); it holds a MAVLink 2 start byte followed
/// by plausible flags in ~1 of 2500 signed frames, which on a stream then waits for the
/// next bytes before it is decoded.
fn frame_in_signature(buf: &[u8], total: usize) -> Hidden {
    let mut hidden = Hidden::No;
    for p in total - SIGNATURE_LEN..total {
        let rest = &buf[p..];
        match rest[0] {
            STX_V2 => {
                if rest.len() < 3 || rest[2] & !INCOMPAT_SIGNED != 0 {
                    continue;
                }
                if rest.len() >= V2_HEADER {
                    let msg_id = u32::from_le_bytes([rest[7], rest[8], rest[9], 0]);
                    if MavMessage::default_message_from_id(msg_id).is_none() {
                        continue;
                    }
                }
            }
            STX_V1 => {}
            _ => continue,
        }
        match candidate_len(rest) {
            Some(m) if m <= rest.len() && decode_frame(&rest[..m]).is_ok() => {
                return Hidden::Frame;
            }
            Some(m) if m <= rest.len() => {}
            _ if rest[0] == STX_V2 => hidden = Hidden::Maybe,
            _ => {}
        }
    }
    hidden
}

/// The length a frame starting at `buf[0]` (a start byte) announces, signature included;
/// `None` when the header is not complete yet.
fn candidate_len(buf: &[u8]) -> Option<usize> {
    let total = match buf[0] {
        STX_V1 => match buf.get(1) {
            Some(&len) => V1_HEADER + usize::from(len) + 2,
            None => return None,
        },
        _ => match (buf.get(1), buf.get(2)) {
            (Some(&len), Some(&flags)) => {
                let sig = if flags & INCOMPAT_SIGNED != 0 {
                    SIGNATURE_LEN
                } else {
                    0
                };
                V2_HEADER + usize::from(len) + 2 + sig
            }
            _ => return None,
        },
    };
    Some(total)
}

/// Little-endian field reads from a (possibly zero-truncated) payload.
struct Payload<'a>(&'a [u8]);

impl Payload<'_> {
    fn bytes<const N: usize>(&self, at: usize) -> [u8; N] {
        let mut b = [0u8; N];
        for (k, v) in b.iter_mut().enumerate() {
            *v = self.0.get(at + k).copied().unwrap_or(0);
        }
        b
    }
    fn u8(&self, at: usize) -> u8 {
        self.0.get(at).copied().unwrap_or(0)
    }
    fn u16(&self, at: usize) -> u16 {
        u16::from_le_bytes(self.bytes(at))
    }
    fn i32(&self, at: usize) -> i32 {
        i32::from_le_bytes(self.bytes(at))
    }
    fn f32(&self, at: usize) -> f32 {
        f32::from_le_bytes(self.bytes(at))
    }
    fn f32s<const N: usize>(&self, at: usize) -> [f32; N] {
        core::array::from_fn(|k| self.f32(at + 4 * k))
    }
}

mod id {
    pub const PARAM_SET: u32 = 23;
    pub const MISSION_ITEM: u32 = 39;
    pub const MISSION_REQUEST: u32 = 40;
    pub const MISSION_SET_CURRENT: u32 = 41;
    pub const MISSION_CURRENT: u32 = 42;
    pub const MISSION_REQUEST_LIST: u32 = 43;
    pub const MISSION_COUNT: u32 = 44;
    pub const MISSION_CLEAR_ALL: u32 = 45;
    pub const MISSION_ACK: u32 = 47;
    pub const MISSION_REQUEST_INT: u32 = 51;
    pub const MISSION_ITEM_INT: u32 = 73;
    pub const COMMAND_INT: u32 = 75;
    pub const COMMAND_LONG: u32 = 76;
    pub const COMMAND_ACK: u32 = 77;
}

fn mission_item_from(p: &Payload<'_>, int_coords: bool) -> (MissionItem, (u8, u8)) {
    let [param1, param2, param3, param4] = p.f32s::<4>(0);
    let (x, y) = if int_coords {
        (p.i32(16), p.i32(20))
    } else {
        // Deprecated float MISSION_ITEM: degrees → 1e7 (rounded).
        let e7 = |d: f32| {
            let v = (f64::from(d) * 1e7).round();
            if v.is_finite() {
                v.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
            } else {
                i32::MAX
            }
        };
        (e7(p.f32(16)), e7(p.f32(20)))
    };
    let item = MissionItem {
        seq: p.u16(28),
        frame: p.u8(34),
        command: p.u16(30),
        current: p.u8(35),
        autocontinue: p.u8(36),
        param1,
        param2,
        param3,
        param4,
        x,
        y,
        z: p.f32(24),
        mission_type: p.u8(37),
    };
    (item, (p.u8(32), p.u8(33)))
}

/// Decode a payload whose CRC was verified.
fn decode_payload(
    version: MavlinkVersion,
    msg_id: u32,
    payload: &[u8],
) -> Result<(Option<(u8, u8)>, GcsInbound), DecodeError> {
    let p = Payload(payload);
    let t2 = |a: usize| Some((p.u8(a), p.u8(a + 1)));
    let mission = |target, m| Ok((target, GcsInbound::Mission(m)));
    match msg_id {
        // From its bytes: `param_type` may be any byte (0 and 255 are not MAV_PARAM_TYPEs,
        // which the crate's enum refuses); the parameter service answers a wrong type.
        id::PARAM_SET => Ok((
            t2(4),
            GcsInbound::ParamSet {
                name: WireName(p.bytes::<16>(6)),
                value: p.f32(0),
                param_type: p.u8(22),
            },
        )),
        id::COMMAND_LONG => {
            let mut cmd = Command::long(p.u16(28), p.f32s::<7>(0));
            cmd.source_system = 0;
            cmd.source_component = 0;
            Ok((t2(30), GcsInbound::Command(cmd)))
        }
        id::COMMAND_INT => {
            let cmd = Command::int(
                p.u16(28),
                p.u8(32),
                p.f32s::<4>(0),
                p.i32(16),
                p.i32(20),
                p.f32(24),
            );
            Ok((t2(30), GcsInbound::Command(cmd)))
        }
        id::MISSION_ITEM_INT | id::MISSION_ITEM => {
            let (item, target) = mission_item_from(&p, msg_id == id::MISSION_ITEM_INT);
            mission(Some(target), MissionMsg::Item(item))
        }
        id::MISSION_COUNT => mission(
            t2(2),
            MissionMsg::Count {
                count: p.u16(0),
                mission_type: p.u8(4),
            },
        ),
        id::MISSION_REQUEST_INT => mission(
            t2(2),
            MissionMsg::RequestInt {
                seq: p.u16(0),
                mission_type: p.u8(4),
            },
        ),
        id::MISSION_REQUEST => mission(
            t2(2),
            MissionMsg::Request {
                seq: p.u16(0),
                mission_type: p.u8(4),
            },
        ),
        id::MISSION_REQUEST_LIST => mission(
            t2(0),
            MissionMsg::RequestList {
                mission_type: p.u8(2),
            },
        ),
        id::MISSION_ACK => mission(
            t2(0),
            MissionMsg::Ack {
                result: p.u8(2),
                mission_type: p.u8(3),
            },
        ),
        id::MISSION_CLEAR_ALL => mission(
            t2(0),
            MissionMsg::ClearAll {
                mission_type: p.u8(2),
            },
        ),
        id::MISSION_SET_CURRENT => mission(t2(2), MissionMsg::SetCurrent { seq: p.u16(0) }),
        _ => {
            let msg = MavMessage::parse(version, msg_id, payload)
                .map_err(|_| DecodeError::BadPayload { msg_id })?;
            let target = msg
                .target_system_id()
                .map(|s| (s, msg.target_component_id().unwrap_or(0)));
            let typed = match msg {
                MavMessage::HEARTBEAT(h) => GcsInbound::Heartbeat {
                    mav_type: h.mavtype as u8,
                    autopilot: h.autopilot as u8,
                },
                MavMessage::PARAM_REQUEST_LIST(_) => GcsInbound::ParamRequestList,
                MavMessage::PARAM_REQUEST_READ(r) => GcsInbound::ParamRequestRead {
                    name: WireName(*r.param_id),
                    index: r.param_index,
                },
                // Deprecated, but older QGroundControl versions still send it.
                #[allow(deprecated)]
                MavMessage::SET_MODE(m) => GcsInbound::SetMode {
                    base_mode: m.base_mode.bits(),
                    custom_mode: m.custom_mode,
                },
                MavMessage::TIMESYNC(t) => GcsInbound::Timesync {
                    tc1: t.tc1,
                    ts1: t.ts1,
                },
                MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) => {
                    let pos =
                        frames::paper_from_ned([f64::from(s.x), f64::from(s.y), f64::from(s.z)]);
                    let vel =
                        frames::paper_from_ned([f64::from(s.vx), f64::from(s.vy), f64::from(s.vz)]);
                    let acc = frames::paper_from_ned([
                        f64::from(s.afx),
                        f64::from(s.afy),
                        f64::from(s.afz),
                    ]);
                    // ψ = −yaw (and ψ̇ = −yaw_rate): the Euler map of DESIGN.md.
                    let yaw = frames::paper_euler_from_ned([0.0, 0.0, f64::from(s.yaw)])[2];
                    let yaw_rate =
                        frames::paper_euler_from_ned([0.0, 0.0, f64::from(s.yaw_rate)])[2];
                    GcsInbound::SetPositionTarget {
                        frame: s.coordinate_frame as u8,
                        setpoint: OffboardSetpoint::from_type_mask(
                            s.type_mask.bits(),
                            pos,
                            vel,
                            acc,
                            yaw,
                            yaw_rate,
                        ),
                    }
                }
                other => GcsInbound::Other {
                    message_id: other.message_id(),
                },
            };
            Ok((target, typed))
        }
    }
}

/// Verify and decode one complete frame (`frame.len()` as found by the scanner).
fn decode_frame(frame: &[u8]) -> Result<DecodedFrame, DecodeError> {
    let (version, hdr, len, system, component, msg_id) = if frame[0] == STX_V1 {
        (
            MavlinkVersion::V1,
            V1_HEADER,
            usize::from(frame[1]),
            frame[3],
            frame[4],
            u32::from(frame[5]),
        )
    } else {
        let flags = frame[2];
        let msg_id = u32::from_le_bytes([frame[7], frame[8], frame[9], 0]);
        if flags & !INCOMPAT_SIGNED != 0 {
            return Err(DecodeError::IncompatFlags(flags));
        }
        (
            MavlinkVersion::V2,
            V2_HEADER,
            usize::from(frame[1]),
            frame[5],
            frame[6],
            msg_id,
        )
    };
    if MavMessage::default_message_from_id(msg_id).is_none() {
        return Err(DecodeError::UnknownMessage { msg_id });
    }
    let crc_at = hdr + len;
    let want = u16::from_le_bytes([frame[crc_at], frame[crc_at + 1]]);
    let got = mavlink::calculate_crc(&frame[1..crc_at], MavMessage::extra_crc(msg_id));
    if want != got {
        return Err(DecodeError::BadCrc { msg_id });
    }
    let (target, msg) = decode_payload(version, msg_id, &frame[hdr..crc_at])?;
    let msg = match msg {
        GcsInbound::Command(mut c) => {
            c.source_system = system;
            c.source_component = component;
            GcsInbound::Command(c)
        }
        m => m,
    };
    Ok(DecodedFrame {
        version,
        system,
        component,
        target,
        msg,
    })
}

/// Bytes a scanned candidate frame of length `n` consumes: all of it when it was a real
/// frame (decoded, or a CRC-valid frame whose payload did not parse); one byte otherwise,
/// because the start byte may have been a false one inside garbage and a real frame may
/// begin right after it.
fn consumed_by(r: &Result<DecodedFrame, DecodeError>, n: usize) -> usize {
    match r {
        Ok(_) | Err(DecodeError::BadPayload { .. }) => n,
        Err(_) => 1,
    }
}

/// Incremental decoder for a byte stream (one per TCP connection).
#[derive(Debug, Clone, Default)]
pub struct FrameStream {
    buf: Vec<u8>,
    /// What this stream decoded so far.
    pub stats: CodecStats,
}

impl FrameStream {
    /// An empty stream.
    pub fn new() -> Self {
        Self {
            buf: Vec::with_capacity(2 * MAX_FRAME_LEN),
            stats: CodecStats::default(),
        }
    }

    /// Append received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The next frame (or error), `None` when more bytes are needed.
    pub fn next_frame(&mut self) -> Option<Result<DecodedFrame, DecodeError>> {
        let mut raw = Vec::new();
        self.next_frame_raw(&mut raw)
    }

    /// As [`Self::next_frame`], with the frame's bytes copied into `raw` (cleared first).
    pub fn next_frame_raw(
        &mut self,
        raw: &mut Vec<u8>,
    ) -> Option<Result<DecodedFrame, DecodeError>> {
        raw.clear();
        loop {
            match scan(&self.buf, true) {
                Scan::Need => return None,
                Scan::Skip(n) => {
                    self.stats.garbage_bytes += n as u64;
                    self.buf.drain(..n);
                    if self.buf.is_empty() {
                        return None;
                    }
                }
                Scan::Frame(n) => {
                    let r = decode_frame(&self.buf[..n]);
                    self.stats.count(&r);
                    if r.is_ok() {
                        raw.extend_from_slice(&self.buf[..n]);
                    }
                    let consumed = consumed_by(&r, n);
                    self.buf.drain(..consumed);
                    return Some(r);
                }
            }
        }
    }
}

fn header(system: u8, component: u8, seq: u8) -> MavHeader {
    MavHeader {
        system_id: u32::from(system),
        component_id: component,
        sequence: seq,
    }
}

fn mav_state(s: u8) -> MavState {
    match s {
        1 => MavState::MAV_STATE_BOOT,
        2 => MavState::MAV_STATE_CALIBRATING,
        3 => MavState::MAV_STATE_STANDBY,
        4 => MavState::MAV_STATE_ACTIVE,
        5 => MavState::MAV_STATE_CRITICAL,
        6 => MavState::MAV_STATE_EMERGENCY,
        7 => MavState::MAV_STATE_POWEROFF,
        8 => MavState::MAV_STATE_FLIGHT_TERMINATION,
        _ => MavState::MAV_STATE_UNINIT,
    }
}

fn severity(s: u8) -> MavSeverity {
    match s {
        0 => MavSeverity::MAV_SEVERITY_EMERGENCY,
        1 => MavSeverity::MAV_SEVERITY_ALERT,
        2 => MavSeverity::MAV_SEVERITY_CRITICAL,
        3 => MavSeverity::MAV_SEVERITY_ERROR,
        4 => MavSeverity::MAV_SEVERITY_WARNING,
        5 => MavSeverity::MAV_SEVERITY_NOTICE,
        6 => MavSeverity::MAV_SEVERITY_INFO,
        _ => MavSeverity::MAV_SEVERITY_DEBUG,
    }
}

fn landed(s: u8) -> MavLandedState {
    match s {
        1 => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
        2 => MavLandedState::MAV_LANDED_STATE_IN_AIR,
        3 => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
        4 => MavLandedState::MAV_LANDED_STATE_LANDING,
        _ => MavLandedState::MAV_LANDED_STATE_UNDEFINED,
    }
}

fn fix(s: u8) -> GpsFixType {
    match s {
        0 => GpsFixType::GPS_FIX_TYPE_NO_GPS,
        2 => GpsFixType::GPS_FIX_TYPE_2D_FIX,
        3 => GpsFixType::GPS_FIX_TYPE_3D_FIX,
        _ => GpsFixType::GPS_FIX_TYPE_NO_FIX,
    }
}

/// Encoder/decoder with our identity and the outgoing sequence number.
#[derive(Debug, Clone)]
pub struct GcsCodec {
    system: u8,
    component: u8,
    seq: u8,
    buf: Vec<u8>,
    /// Datagram decoding statistics (TCP streams keep their own in [`FrameStream`]).
    pub stats: CodecStats,
}

impl GcsCodec {
    /// A codec sending as `system`/`component` (1/1 for the autopilot).
    pub fn new(system: u8, component: u8) -> Self {
        Self {
            system,
            component,
            seq: 0,
            buf: Vec::with_capacity(MAX_FRAME_LEN),
            stats: CodecStats::default(),
        }
    }

    /// Decode every frame of one UDP datagram.
    pub fn decode_datagram(
        &mut self,
        bytes: &[u8],
        mut f: impl FnMut(Result<DecodedFrame, DecodeError>),
    ) {
        self.decode_datagram_raw(bytes, |_, r| f(r));
    }

    /// As [`Self::decode_datagram`], with each frame's bytes (empty for an error).
    pub fn decode_datagram_raw(
        &mut self,
        bytes: &[u8],
        mut f: impl FnMut(&[u8], Result<DecodedFrame, DecodeError>),
    ) {
        let mut at = 0;
        while at < bytes.len() {
            match scan(&bytes[at..], false) {
                Scan::Need => {
                    // A candidate longer than the rest of the datagram: its start byte is
                    // garbage (a false one, or a truncated frame), but a real frame may
                    // begin right after it, so skip one byte, as for a bad CRC.
                    self.stats.garbage_bytes += 1;
                    at += 1;
                }
                Scan::Skip(n) => {
                    self.stats.garbage_bytes += n as u64;
                    at += n;
                }
                Scan::Frame(n) => {
                    let r = decode_frame(&bytes[at..at + n]);
                    self.stats.count(&r);
                    let raw = if r.is_ok() {
                        &bytes[at..at + n]
                    } else {
                        &[][..]
                    };
                    at += consumed_by(&r, n);
                    f(raw, r);
                }
            }
        }
    }

    fn next_seq(&mut self) -> u8 {
        let s = self.seq;
        self.seq = self.seq.wrapping_add(1);
        s
    }

    fn typed(&mut self, msg: &MavMessage) -> &[u8] {
        let h = header(self.system, self.component, self.next_seq());
        self.buf.clear();
        // Writing into a Vec cannot fail.
        let _ = mavlink::write_v2_msg(&mut self.buf, h, msg);
        &self.buf
    }

    /// Frame a raw payload (trailing zeros trimmed, as MAVLink 2 requires).
    fn raw(&mut self, msg_id: u32, payload: &[u8]) -> &[u8] {
        let mut len = payload.len();
        while len > 1 && payload[len - 1] == 0 {
            len -= 1;
        }
        let seq = self.next_seq();
        self.buf.clear();
        let id = msg_id.to_le_bytes();
        self.buf.extend_from_slice(&[
            STX_V2,
            len as u8,
            0,
            0,
            seq,
            self.system,
            self.component,
            id[0],
            id[1],
            id[2],
        ]);
        self.buf.extend_from_slice(&payload[..len]);
        let crc = mavlink::calculate_crc(&self.buf[1..], MavMessage::extra_crc(msg_id));
        self.buf.extend_from_slice(&crc.to_le_bytes());
        &self.buf
    }

    /// Encode one message as a MAVLink 2 frame (valid until the next call).
    pub fn encode(&mut self, msg: &GcsOutbound) -> &[u8] {
        let m = match *msg {
            GcsOutbound::CommandAck {
                command,
                result,
                target_system,
                target_component,
            } => {
                let mut p = [0u8; 10];
                p[0..2].copy_from_slice(&command.to_le_bytes());
                p[2] = result;
                p[8] = target_system;
                p[9] = target_component;
                return self.raw(id::COMMAND_ACK, &p);
            }
            GcsOutbound::MissionAck {
                result,
                mission_type,
                target,
            } => {
                let p = [target.0, target.1, result, mission_type];
                return self.raw(id::MISSION_ACK, &p);
            }
            GcsOutbound::MissionCount {
                count,
                mission_type,
                target,
            } => {
                let c = count.to_le_bytes();
                return self.raw(
                    id::MISSION_COUNT,
                    &[c[0], c[1], target.0, target.1, mission_type],
                );
            }
            GcsOutbound::MissionRequestInt {
                seq,
                mission_type,
                target,
            } => {
                let s = seq.to_le_bytes();
                return self.raw(
                    id::MISSION_REQUEST_INT,
                    &[s[0], s[1], target.0, target.1, mission_type],
                );
            }
            GcsOutbound::MissionItemInt { item, target } => {
                let mut p = [0u8; 38];
                for (k, v) in [item.param1, item.param2, item.param3, item.param4]
                    .iter()
                    .enumerate()
                {
                    p[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
                }
                p[16..20].copy_from_slice(&item.x.to_le_bytes());
                p[20..24].copy_from_slice(&item.y.to_le_bytes());
                p[24..28].copy_from_slice(&item.z.to_le_bytes());
                p[28..30].copy_from_slice(&item.seq.to_le_bytes());
                p[30..32].copy_from_slice(&item.command.to_le_bytes());
                p[32] = target.0;
                p[33] = target.1;
                p[34] = item.frame;
                p[35] = item.current;
                p[36] = item.autocontinue;
                p[37] = item.mission_type;
                return self.raw(id::MISSION_ITEM_INT, &p);
            }
            GcsOutbound::MissionCurrent {
                seq,
                total,
                mission_state,
            } => {
                let (s, t) = (seq.to_le_bytes(), total.to_le_bytes());
                return self.raw(
                    id::MISSION_CURRENT,
                    &[s[0], s[1], t[0], t[1], mission_state, 0],
                );
            }
            GcsOutbound::Heartbeat {
                base_mode,
                custom_mode,
                system_status,
            } => MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode,
                mavtype: MavType::MAV_TYPE_QUADROTOR,
                autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
                base_mode: MavModeFlag::from_bits_retain(base_mode),
                system_status: mav_state(system_status),
                mavlink_version: 3,
            }),
            GcsOutbound::AutopilotVersion {
                capabilities,
                flight_sw_version,
                uid,
            } => MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
                capabilities: MavProtocolCapability::from_bits_retain(capabilities),
                uid,
                flight_sw_version,
                ..Default::default()
            }),
            GcsOutbound::SysStatus(s) => MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                onboard_control_sensors_present: MavSysStatusSensor::from_bits_retain(s.present),
                onboard_control_sensors_enabled: MavSysStatusSensor::from_bits_retain(s.enabled),
                onboard_control_sensors_health: MavSysStatusSensor::from_bits_retain(s.health),
                load: s.load,
                voltage_battery: s.voltage_mv,
                current_battery: s.current_ca,
                drop_rate_comm: s.drop_rate_comm,
                errors_comm: s.errors_comm,
                battery_remaining: s.battery_remaining,
                ..Default::default()
            }),
            GcsOutbound::ExtendedSysState { landed_state } => {
                MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
                    vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
                    landed_state: landed(landed_state),
                    ..Default::default()
                })
            }
            GcsOutbound::HomePosition(h) => MavMessage::HOME_POSITION(HOME_POSITION_DATA {
                latitude: h.lat_e7,
                longitude: h.lon_e7,
                altitude: h.alt_mm,
                x: h.ned_m[0],
                y: h.ned_m[1],
                z: h.ned_m[2],
                q: [1.0, 0.0, 0.0, 0.0],
                ..Default::default()
            }),
            GcsOutbound::StatusText(t) => MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity: severity(t.severity),
                text: CharArray::new(*t.bytes()),
                ..Default::default()
            }),
            GcsOutbound::Attitude(a) => MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: a.time_boot_ms,
                roll: a.euler_rad[0],
                pitch: a.euler_rad[1],
                yaw: a.euler_rad[2],
                rollspeed: a.rates_rad_s[0],
                pitchspeed: a.rates_rad_s[1],
                yawspeed: a.rates_rad_s[2],
                ..Default::default()
            }),
            GcsOutbound::AttitudeQuaternion(a) => {
                MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                    time_boot_ms: a.time_boot_ms,
                    q1: a.q[0],
                    q2: a.q[1],
                    q3: a.q[2],
                    q4: a.q[3],
                    rollspeed: a.rates_rad_s[0],
                    pitchspeed: a.rates_rad_s[1],
                    yawspeed: a.rates_rad_s[2],
                    ..Default::default()
                })
            }
            GcsOutbound::EstimatorStatus(e) => {
                MavMessage::ESTIMATOR_STATUS(ESTIMATOR_STATUS_DATA {
                    time_usec: e.time_us,
                    vel_ratio: e.vel_ratio,
                    pos_horiz_ratio: e.pos_horiz_ratio,
                    pos_vert_ratio: e.pos_vert_ratio,
                    mag_ratio: e.mag_ratio,
                    hagl_ratio: e.hagl_ratio,
                    tas_ratio: e.tas_ratio,
                    pos_horiz_accuracy: e.pos_horiz_accuracy_m,
                    pos_vert_accuracy: e.pos_vert_accuracy_m,
                    flags: EstimatorStatusFlags::from_bits_retain(e.flags),
                })
            }
            GcsOutbound::LocalPositionNed(l) => {
                MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                    time_boot_ms: l.time_boot_ms,
                    x: l.position_m[0],
                    y: l.position_m[1],
                    z: l.position_m[2],
                    vx: l.velocity_m_s[0],
                    vy: l.velocity_m_s[1],
                    vz: l.velocity_m_s[2],
                    ..Default::default()
                })
            }
            GcsOutbound::PositionTargetLocalNed(p) => {
                MavMessage::POSITION_TARGET_LOCAL_NED(POSITION_TARGET_LOCAL_NED_DATA {
                    time_boot_ms: p.time_boot_ms,
                    x: p.position_m[0],
                    y: p.position_m[1],
                    z: p.position_m[2],
                    vx: p.velocity_m_s[0],
                    vy: p.velocity_m_s[1],
                    vz: p.velocity_m_s[2],
                    afx: p.acceleration_m_s2[0],
                    afy: p.acceleration_m_s2[1],
                    afz: p.acceleration_m_s2[2],
                    yaw: p.yaw_rad,
                    yaw_rate: 0.0,
                    type_mask: PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
                    coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                })
            }
            GcsOutbound::AttitudeTarget(a) => MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
                time_boot_ms: a.time_boot_ms,
                q: a.q,
                body_roll_rate: a.body_rates_rad_s[0],
                body_pitch_rate: a.body_rates_rad_s[1],
                body_yaw_rate: a.body_rates_rad_s[2],
                thrust: a.thrust,
                type_mask: AttitudeTargetTypemask::empty(),
            }),
            GcsOutbound::GlobalPositionInt(g) => {
                MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                    time_boot_ms: g.time_boot_ms,
                    lat: g.lat_e7,
                    lon: g.lon_e7,
                    alt: g.alt_mm,
                    relative_alt: g.relative_alt_mm,
                    vx: g.velocity_cm_s[0],
                    vy: g.velocity_cm_s[1],
                    vz: g.velocity_cm_s[2],
                    hdg: g.hdg_cdeg,
                    ..Default::default()
                })
            }
            GcsOutbound::GpsRawInt(g) => MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                time_usec: g.time_usec,
                lat: g.lat_e7,
                lon: g.lon_e7,
                alt: g.alt_mm,
                eph: g.eph,
                epv: g.epv,
                vel: g.vel_cm_s,
                cog: g.cog_cdeg,
                fix_type: fix(g.fix_type),
                satellites_visible: g.satellites,
                ..Default::default()
            }),
            GcsOutbound::VfrHud(v) => MavMessage::VFR_HUD(VFR_HUD_DATA {
                airspeed: v.airspeed,
                groundspeed: v.groundspeed,
                alt: v.alt_m,
                climb: v.climb_m_s,
                heading: v.heading_deg,
                throttle: v.throttle_pct,
                ..Default::default()
            }),
            GcsOutbound::BatteryStatus(b) => {
                let mut voltages = [u16::MAX; 10];
                voltages[0] = b.voltage_mv;
                MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
                    current_consumed: b.consumed_mah,
                    energy_consumed: b.energy_hj,
                    temperature: i16::MAX,
                    voltages,
                    current_battery: b.current_ca,
                    id: 0,
                    battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
                    mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
                    battery_remaining: b.remaining_pct,
                    ..Default::default()
                })
            }
            GcsOutbound::SystemTime {
                time_unix_usec,
                time_boot_ms,
            } => MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
                time_unix_usec,
                time_boot_ms,
                ..Default::default()
            }),
            GcsOutbound::Timesync { tc1, ts1 } => MavMessage::TIMESYNC(TIMESYNC_DATA {
                tc1,
                ts1,
                ..Default::default()
            }),
            GcsOutbound::ServoOutputRaw {
                time_usec,
                servo_us,
            } => MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
                time_usec,
                servo1_raw: servo_us[0],
                servo2_raw: servo_us[1],
                servo3_raw: servo_us[2],
                servo4_raw: servo_us[3],
                ..Default::default()
            }),
            GcsOutbound::NamedValueFloat {
                time_boot_ms,
                name,
                value,
            } => MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                time_boot_ms,
                value,
                name: CharArray::new(name.0),
                ..Default::default()
            }),
            GcsOutbound::DebugVect {
                time_usec,
                name,
                xyz,
            } => MavMessage::DEBUG_VECT(DEBUG_VECT_DATA {
                time_usec,
                x: xyz[0],
                y: xyz[1],
                z: xyz[2],
                name: CharArray::new(name.0),
                ..Default::default()
            }),
            GcsOutbound::ParamValue(v) => MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                param_value: v.value,
                param_count: v.count,
                param_index: v.index,
                param_id: CharArray::new(v.name.0),
                param_type: if v.param_type == param_type::INT32 {
                    MavParamType::MAV_PARAM_TYPE_INT32
                } else {
                    MavParamType::MAV_PARAM_TYPE_REAL32
                },
                ..Default::default()
            }),
            GcsOutbound::MessageInterval {
                message_id,
                interval_us,
            } => MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                interval_us,
                message_id,
                ..Default::default()
            }),
            GcsOutbound::MissionItemReached { seq } => {
                MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA {
                    seq,
                    ..Default::default()
                })
            }
        };
        self.typed(&m)
    }
}
