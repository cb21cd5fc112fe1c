//! # MAVLink frames for the fuzz targets: valid, mutated and broken
//!
//! Outputs bytes. [`frame`] frames a payload as MAVLink 1 or 2 with the right CRC (the
//! message's CRC_EXTRA from rust-mavlink), optionally signed with a random signature.
//! Payload builders lay out the fields of the ground-station messages the router handles
//! (common.xml order: base fields by size, then extensions), so that any field value —
//! command ids outside the enum tables, NaN parameters, unknown `mission_type` — can be
//! sent. [`hostile_frame`] draws from: structure-aware requests (real parameter names,
//! known commands, flyable mission items) with mutated fields and a valid CRC, random
//! payloads of real message ids with a valid CRC, corrupted frames (bit flips after the
//! CRC, truncation, bad lengths, unknown incompatibility flags) and raw garbage.

use mavlink::dialects::common::MavMessage;
use mavlink::Message;

use proptest::collection::vec;
use proptest::prelude::*;

/// MAVLink 2 start byte.
pub const STX_V2: u8 = 0xFD;
/// MAVLink 1 start byte.
pub const STX_V1: u8 = 0xFE;

/// Message ids the ground-station side handles (and a few it does not).
pub mod id {
    pub const HEARTBEAT: u32 = 0;
    pub const SET_MODE: u32 = 11;
    pub const PARAM_REQUEST_READ: u32 = 20;
    pub const PARAM_REQUEST_LIST: u32 = 21;
    pub const PARAM_SET: u32 = 23;
    pub const MISSION_ITEM: u32 = 39;
    pub const MISSION_REQUEST: u32 = 40;
    pub const MISSION_SET_CURRENT: u32 = 41;
    pub const MISSION_REQUEST_LIST: u32 = 43;
    pub const MISSION_COUNT: u32 = 44;
    pub const MISSION_CLEAR_ALL: u32 = 45;
    pub const MISSION_ACK: u32 = 47;
    pub const MISSION_REQUEST_INT: u32 = 51;
    pub const MISSION_ITEM_INT: u32 = 73;
    pub const COMMAND_INT: u32 = 75;
    pub const COMMAND_LONG: u32 = 76;
    pub const SET_POSITION_TARGET_LOCAL_NED: u32 = 84;
    pub const TIMESYNC: u32 = 111;
    pub const HIL_ACTUATOR_CONTROLS: u32 = 93;
    pub const HIL_SENSOR: u32 = 107;
    pub const ODOMETRY: u32 = 331;
    pub const DEBUG_VECT: u32 = 250;
    pub const COMMAND_ACK: u32 = 77;
    pub const SYSTEM_TIME: u32 = 2;
}

/// Frame `payload` as message `msg_id`: MAVLink 2 (`v2`, trailing zeros trimmed when
/// `trim`) or MAVLink 1 (`msg_id` ≤ 255; the payload cut to 255 bytes), CRC right for the
/// message, a 13-byte signature appended (and the signed flag set) when given.
pub fn frame(
    v2: bool,
    header: (u8, u8, u8),
    msg_id: u32,
    payload: &[u8],
    trim: bool,
    signature: Option<[u8; 13]>,
) -> Vec<u8> {
    let (seq, sys, comp) = header;
    let mut len = payload.len().min(255);
    if v2 && trim {
        while len > 1 && payload[len - 1] == 0 {
            len -= 1;
        }
    }
    let mut out = Vec::with_capacity(len + 25);
    if v2 {
        let flags = u8::from(signature.is_some());
        let idb = msg_id.to_le_bytes();
        out.extend_from_slice(&[
            STX_V2, len as u8, flags, 0, seq, sys, comp, idb[0], idb[1], idb[2],
        ]);
    } else {
        out.extend_from_slice(&[STX_V1, len as u8, seq, sys, comp, msg_id as u8]);
    }
    out.extend_from_slice(&payload[..len]);
    let crc = mavlink::calculate_crc(&out[1..], MavMessage::extra_crc(msg_id));
    out.extend_from_slice(&crc.to_le_bytes());
    if let (true, Some(sig)) = (v2, signature) {
        out.extend_from_slice(&sig);
    }
    out
}

/// A payload under construction (little-endian fields at fixed offsets).
#[derive(Debug, Clone)]
pub struct Payload(pub Vec<u8>);

impl Payload {
    /// `len` zero bytes.
    pub fn new(len: usize) -> Self {
        Self(vec![0; len])
    }
    /// Put bytes at `at`.
    pub fn put(mut self, at: usize, bytes: &[u8]) -> Self {
        self.0[at..at + bytes.len()].copy_from_slice(bytes);
        self
    }
    /// Put a u8.
    pub fn u8(self, at: usize, v: u8) -> Self {
        self.put(at, &[v])
    }
    /// Put a u16.
    pub fn u16(self, at: usize, v: u16) -> Self {
        self.put(at, &v.to_le_bytes())
    }
    /// Put an i16.
    pub fn i16(self, at: usize, v: i16) -> Self {
        self.put(at, &v.to_le_bytes())
    }
    /// Put a u32.
    pub fn u32(self, at: usize, v: u32) -> Self {
        self.put(at, &v.to_le_bytes())
    }
    /// Put an i32.
    pub fn i32(self, at: usize, v: i32) -> Self {
        self.put(at, &v.to_le_bytes())
    }
    /// Put an i64.
    pub fn i64(self, at: usize, v: i64) -> Self {
        self.put(at, &v.to_le_bytes())
    }
    /// Put an f32.
    pub fn f32(self, at: usize, v: f32) -> Self {
        self.put(at, &v.to_le_bytes())
    }
    /// Put a 16-byte name (NUL padded, cut at 16).
    pub fn name(self, at: usize, name: &[u8]) -> Self {
        let mut b = [0u8; 16];
        let n = name.len().min(16);
        b[..n].copy_from_slice(&name[..n]);
        self.put(at, &b)
    }
}

/// A ground-station request, by field (the structure-aware half of the inputs).
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// HEARTBEAT of a GCS.
    Heartbeat,
    /// PARAM_REQUEST_LIST.
    ParamRequestList { target: (u8, u8) },
    /// PARAM_REQUEST_READ.
    ParamRequestRead {
        target: (u8, u8),
        name: Vec<u8>,
        index: i16,
    },
    /// PARAM_SET.
    ParamSet {
        target: (u8, u8),
        name: Vec<u8>,
        value: f32,
        param_type: u8,
    },
    /// COMMAND_LONG.
    CommandLong {
        target: (u8, u8),
        command: u16,
        params: [f32; 7],
        confirmation: u8,
    },
    /// COMMAND_INT.
    CommandInt {
        target: (u8, u8),
        command: u16,
        frame: u8,
        params: [f32; 4],
        x: i32,
        y: i32,
        z: f32,
    },
    /// MISSION_COUNT.
    MissionCount {
        target: (u8, u8),
        count: u16,
        mission_type: u8,
    },
    /// MISSION_ITEM_INT (`int`) or MISSION_ITEM.
    MissionItem {
        target: (u8, u8),
        int: bool,
        item: autopilot::mission::MissionItem,
    },
    /// MISSION_REQUEST_INT (`int`) or MISSION_REQUEST.
    MissionRequest {
        target: (u8, u8),
        int: bool,
        seq: u16,
        mission_type: u8,
    },
    /// MISSION_REQUEST_LIST.
    MissionRequestList { target: (u8, u8), mission_type: u8 },
    /// MISSION_ACK.
    MissionAck {
        target: (u8, u8),
        result: u8,
        mission_type: u8,
    },
    /// MISSION_CLEAR_ALL.
    MissionClearAll { target: (u8, u8), mission_type: u8 },
    /// MISSION_SET_CURRENT.
    MissionSetCurrent { target: (u8, u8), seq: u16 },
    /// SET_MODE.
    SetMode {
        target: u8,
        base_mode: u8,
        custom_mode: u32,
    },
    /// SET_POSITION_TARGET_LOCAL_NED.
    SetPositionTarget {
        target: (u8, u8),
        frame: u8,
        type_mask: u16,
        v: [f32; 11],
    },
    /// TIMESYNC.
    Timesync { tc1: i64, ts1: i64 },
}

impl Request {
    /// Message id and payload.
    pub fn payload(&self) -> (u32, Vec<u8>) {
        use Request as R;
        let (mid, p) = match self {
            R::Heartbeat => (id::HEARTBEAT, Payload::new(9).u8(4, 6).u8(5, 8).u8(8, 3)),
            R::ParamRequestList { target } => (
                id::PARAM_REQUEST_LIST,
                Payload::new(2).u8(0, target.0).u8(1, target.1),
            ),
            R::ParamRequestRead {
                target,
                name,
                index,
            } => (
                id::PARAM_REQUEST_READ,
                Payload::new(20)
                    .i16(0, *index)
                    .u8(2, target.0)
                    .u8(3, target.1)
                    .name(4, name),
            ),
            R::ParamSet {
                target,
                name,
                value,
                param_type,
            } => (
                id::PARAM_SET,
                Payload::new(23)
                    .f32(0, *value)
                    .u8(4, target.0)
                    .u8(5, target.1)
                    .name(6, name)
                    .u8(22, *param_type),
            ),
            R::CommandLong {
                target,
                command,
                params,
                confirmation,
            } => {
                let mut p = Payload::new(33);
                for (i, v) in params.iter().enumerate() {
                    p = p.f32(4 * i, *v);
                }
                (
                    id::COMMAND_LONG,
                    p.u16(28, *command)
                        .u8(30, target.0)
                        .u8(31, target.1)
                        .u8(32, *confirmation),
                )
            }
            R::CommandInt {
                target,
                command,
                frame,
                params,
                x,
                y,
                z,
            } => {
                let mut p = Payload::new(35);
                for (i, v) in params.iter().enumerate() {
                    p = p.f32(4 * i, *v);
                }
                (
                    id::COMMAND_INT,
                    p.i32(16, *x)
                        .i32(20, *y)
                        .f32(24, *z)
                        .u16(28, *command)
                        .u8(30, target.0)
                        .u8(31, target.1)
                        .u8(32, *frame)
                        .u8(34, 1),
                )
            }
            R::MissionCount {
                target,
                count,
                mission_type,
            } => (
                id::MISSION_COUNT,
                Payload::new(9)
                    .u16(0, *count)
                    .u8(2, target.0)
                    .u8(3, target.1)
                    .u8(4, *mission_type),
            ),
            R::MissionItem { target, int, item } => {
                let p = Payload::new(38)
                    .f32(0, item.param1)
                    .f32(4, item.param2)
                    .f32(8, item.param3)
                    .f32(12, item.param4);
                let p = if *int {
                    p.i32(16, item.x).i32(20, item.y)
                } else {
                    p.f32(16, (f64::from(item.x) * 1e-7) as f32)
                        .f32(20, (f64::from(item.y) * 1e-7) as f32)
                };
                (
                    if *int {
                        id::MISSION_ITEM_INT
                    } else {
                        id::MISSION_ITEM
                    },
                    p.f32(24, item.z)
                        .u16(28, item.seq)
                        .u16(30, item.command)
                        .u8(32, target.0)
                        .u8(33, target.1)
                        .u8(34, item.frame)
                        .u8(35, item.current)
                        .u8(36, item.autocontinue)
                        .u8(37, item.mission_type),
                )
            }
            R::MissionRequest {
                target,
                int,
                seq,
                mission_type,
            } => (
                if *int {
                    id::MISSION_REQUEST_INT
                } else {
                    id::MISSION_REQUEST
                },
                Payload::new(5)
                    .u16(0, *seq)
                    .u8(2, target.0)
                    .u8(3, target.1)
                    .u8(4, *mission_type),
            ),
            R::MissionRequestList {
                target,
                mission_type,
            } => (
                id::MISSION_REQUEST_LIST,
                Payload::new(3)
                    .u8(0, target.0)
                    .u8(1, target.1)
                    .u8(2, *mission_type),
            ),
            R::MissionAck {
                target,
                result,
                mission_type,
            } => (
                id::MISSION_ACK,
                Payload::new(8)
                    .u8(0, target.0)
                    .u8(1, target.1)
                    .u8(2, *result)
                    .u8(3, *mission_type),
            ),
            R::MissionClearAll {
                target,
                mission_type,
            } => (
                id::MISSION_CLEAR_ALL,
                Payload::new(3)
                    .u8(0, target.0)
                    .u8(1, target.1)
                    .u8(2, *mission_type),
            ),
            R::MissionSetCurrent { target, seq } => (
                id::MISSION_SET_CURRENT,
                Payload::new(4).u16(0, *seq).u8(2, target.0).u8(3, target.1),
            ),
            R::SetMode {
                target,
                base_mode,
                custom_mode,
            } => (
                id::SET_MODE,
                Payload::new(6)
                    .u32(0, *custom_mode)
                    .u8(4, *target)
                    .u8(5, *base_mode),
            ),
            R::SetPositionTarget {
                target,
                frame,
                type_mask,
                v,
            } => {
                let mut p = Payload::new(53);
                for (i, x) in v.iter().enumerate() {
                    p = p.f32(4 + 4 * i, *x);
                }
                (
                    id::SET_POSITION_TARGET_LOCAL_NED,
                    p.u16(48, *type_mask)
                        .u8(50, target.0)
                        .u8(51, target.1)
                        .u8(52, *frame),
                )
            }
            R::Timesync { tc1, ts1 } => (id::TIMESYNC, Payload::new(16).i64(0, *tc1).i64(8, *ts1)),
        };
        (mid, p.0)
    }
}

// Generation speed: a `prop_oneof!` builds the value trees of every branch before the one
// it picks (so it can shrink towards earlier branches), which made one input cost ~1 ms.
// The hot strategies below draw a few primitives and pick in a `prop_map` instead: same
// distribution, shrinking towards the first choice, ~20x cheaper.

/// Weighted pick: index of the bucket `k` (0..sum of weights) falls in.
pub fn pick(k: u32, weights: &[u32]) -> usize {
    let mut acc = 0;
    for (i, w) in weights.iter().enumerate() {
        acc += w;
        if k < acc {
            return i;
        }
    }
    weights.len() - 1
}

/// Floats a hostile sender likes: NaN, infinities, extremes, and ordinary values.
pub fn hostile_f32() -> impl Strategy<Value = f32> {
    (0u32..16, -100.0f32..100.0, any::<u32>()).prop_map(|(k, x, bits)| match k {
        0..=5 => x,
        6 => f32::NAN,
        7 => f32::INFINITY,
        8 => f32::NEG_INFINITY,
        9 => f32::MAX,
        10 => -f32::MAX,
        11 => f32::MIN_POSITIVE,
        12 | 13 => (bits % 8) as f32,
        14 => 1.0,
        _ => f32::from_bits(bits),
    })
}

/// (target_system, target_component): mostly us, sometimes broadcast or anyone.
pub fn small_target() -> impl Strategy<Value = (u8, u8)> {
    (0u32..12, any::<(u8, u8)>()).prop_map(|(k, t)| match k {
        0..=7 => (1, 1),
        8 | 9 => (0, 0),
        10 => (1, 0),
        _ => t,
    })
}

fn param_names() -> Vec<Vec<u8>> {
    autopilot::params::ParamRegistry::new()
        .iter()
        .map(|(_, d, _)| d.name.as_bytes().to_vec())
        .collect()
}

/// The autopilot's parameter names (and some that are not).
pub fn param_name() -> impl Strategy<Value = Vec<u8>> {
    let names = param_names();
    (0u32..9, 0usize..names.len(), vec(any::<u8>(), 0..=17)).prop_map(move |(k, i, junk)| match k {
        0..=5 => names[i].clone(),
        6 => {
            let mut n = names[i].clone();
            n.push(b'X');
            n
        }
        7 => junk,
        _ => Vec::new(),
    })
}

const COMMANDS: [u16; 23] = [
    400, 176, 22, 21, 20, 17, 16, 300, 192, 511, 510, 512, 520, 410, 179, 246, 241, 31000, 31010,
    178, 183, 2500, 201,
];

/// Commands a ground station sends (and unknown ones).
pub fn command_id() -> impl Strategy<Value = u16> {
    (0u32..9, 0usize..COMMANDS.len(), any::<u16>())
        .prop_map(|(k, i, any)| if k < 8 { COMMANDS[i] } else { any })
}

const ITEM_COMMANDS: [u16; 8] = [16, 17, 19, 20, 21, 22, 178, 177];

/// A mission item that usually validates (waypoints near the SITL home).
pub fn mission_item() -> impl Strategy<Value = autopilot::mission::MissionItem> {
    (
        (
            any::<u16>(),
            0u32..9,
            any::<u8>(),
            0u32..7,
            0usize..ITEM_COMMANDS.len(),
            any::<u16>(),
        ),
        (hostile_f32(), hostile_f32(), hostile_f32(), hostile_f32()),
        (
            0u32..8,
            473_977_420i32..473_987_420,
            85_455_940i32..85_465_940,
            any::<(i32, i32)>(),
        ),
        (0u32..5, 0.0f32..50.0, hostile_f32()),
        (0u32..10, any::<u8>()),
    )
        .prop_map(
            |((seq, kf, f, kc, ic, c), p, (kxy, x, y, xy), (kz, z, hz), (kt, t))| {
                let frame = [6, 6, 6, 6, 3, 3, 0, 5, f][kf as usize];
                let command = if kc < 6 { ITEM_COMMANDS[ic] } else { c };
                let (x, y) = match kxy {
                    0..=5 => (x, y),
                    6 => xy,
                    _ => (i32::MAX, i32::MAX),
                };
                autopilot::mission::MissionItem {
                    seq,
                    frame,
                    command,
                    current: 0,
                    autocontinue: 1,
                    param1: if p.0.is_nan() { 0.0 } else { p.0.abs() },
                    param2: p.1,
                    param3: p.2,
                    param4: p.3,
                    x,
                    y,
                    z: if kz < 4 { z } else { hz },
                    mission_type: if kt < 9 { 0 } else { t },
                }
            },
        )
}

/// `MAV_MISSION_TYPE`: mostly MISSION, sometimes FENCE, ALL or anything.
pub fn mission_type() -> impl Strategy<Value = u8> {
    (0u32..13, any::<u8>()).prop_map(|(k, t)| match k {
        0..=6 => 0,
        7 | 8 => 1,
        9 => 2,
        10 => 255,
        _ => t,
    })
}

/// Turn `item` into a FENCE (`mission_type` 1) or RALLY (2) item that usually validates:
/// fence vertices and circles (commands 5001–5004, or the refused 5000, or any), small
/// vertex counts (3, 4) or radii, rally points (5100); `k` picks the shape.
pub fn shape_plan_item(item: &mut autopilot::mission::MissionItem, mission_type: u8, k: u8) {
    match mission_type {
        1 => {
            item.command =
                [5001, 5002, 5003, 5004, 5001, 5002, 5000, item.command][usize::from(k % 8)];
            if matches!(item.command, 5001 | 5002) {
                item.param1 = if k & 0x10 == 0 { 3.0 } else { 4.0 };
                item.param2 = 0.0;
            } else if k & 0x20 == 0 {
                item.param1 = 1.0 + f32::from(k % 16) * 5.0;
            }
        }
        2 if k % 8 != 7 => item.command = 5100,
        _ => {}
    }
}

/// Any structure-aware request: a bag of field values, shaped by the kind drawn.
pub fn request() -> impl Strategy<Value = Request> {
    (
        (0u32..36, small_target(), param_name(), any::<bool>()),
        (
            proptest::array::uniform7(hostile_f32()),
            proptest::array::uniform4(hostile_f32()),
        ),
        (
            command_id(),
            any::<u8>(),
            any::<i32>(),
            any::<i32>(),
            any::<u32>(),
            any::<i64>(),
        ),
        (
            0u32..6,
            any::<u16>(),
            mission_type(),
            mission_item(),
            any::<u8>(),
        ),
    )
        .prop_map(
            |(
                (kind, target, name, flag),
                (f7, f4),
                (command, b, x, y, u, l),
                (ks, wide, mt, mut item, b2),
            )| {
                let small = if ks < 5 { ks as u16 } else { wide };
                let ptype = [9u8, 9, 9, 9, 6, 6, b % 12, b][usize::from(b2 % 8)];
                use Request as R;
                // Weights: parameters 8, commands 6, mission 14, the rest 8 (out of 36).
                match kind {
                    0 | 1 => R::Heartbeat,
                    2 => R::ParamRequestList { target },
                    3 | 4 => R::ParamRequestRead {
                        target,
                        name,
                        index: if flag { -1 } else { wide as i16 },
                    },
                    5..=10 => R::ParamSet {
                        target,
                        name,
                        value: f7[0],
                        param_type: ptype,
                    },
                    11..=14 => R::CommandLong {
                        target,
                        command,
                        params: f7,
                        confirmation: b,
                    },
                    15 | 16 => R::CommandInt {
                        target,
                        command,
                        frame: b,
                        params: f4,
                        x,
                        y,
                        z: f7[6],
                    },
                    17..=19 => R::MissionCount {
                        target,
                        count: small,
                        mission_type: mt,
                    },
                    20..=25 => {
                        item.seq = small;
                        R::MissionItem {
                            target,
                            int: flag,
                            item,
                        }
                    }
                    26 | 27 => R::MissionRequest {
                        target,
                        int: flag,
                        seq: small,
                        mission_type: mt,
                    },
                    28 => R::MissionRequestList {
                        target,
                        mission_type: mt,
                    },
                    29 => R::MissionAck {
                        target,
                        result: b,
                        mission_type: mt,
                    },
                    30 => R::MissionClearAll {
                        target,
                        mission_type: mt,
                    },
                    31 => R::MissionSetCurrent { target, seq: small },
                    32 => R::SetMode {
                        target: if flag { 1 } else { b },
                        base_mode: b2,
                        custom_mode: u,
                    },
                    33 | 34 => {
                        let mut v = [0f32; 11];
                        v[..7].copy_from_slice(&f7);
                        v[7..].copy_from_slice(&f4);
                        R::SetPositionTarget {
                            target,
                            frame: if flag { 1 } else { b },
                            type_mask: wide,
                            v,
                        }
                    }
                    _ => R::Timesync {
                        tc1: if flag { 0 } else { l },
                        ts1: l,
                    },
                }
            },
        )
}

/// How a frame is wrapped and damaged.
#[derive(Debug, Clone, PartialEq)]
pub enum Damage {
    /// Sent as built.
    None,
    /// Payload bytes overwritten before the CRC (CRC still right): hostile field values.
    Fields(Vec<(usize, u8)>),
    /// Bytes overwritten after the CRC (usually a CRC error).
    Bits(Vec<(usize, u8)>),
    /// Cut to this many bytes.
    Truncate(usize),
    /// Payload cut or padded to this length before the CRC.
    Length(usize),
    /// Unknown MAVLink 2 incompatibility flags.
    Incompat(u8),
}

/// A frame on the wire: the request, its header, version, signature and damage.
#[derive(Debug, Clone, PartialEq)]
pub struct WireFrame {
    /// What is sent.
    pub request: Request,
    /// Sender (system, component) and sequence.
    pub sender: (u8, u8),
    /// Sequence number.
    pub seq: u8,
    /// MAVLink 2.
    pub v2: bool,
    /// A (random, never valid) signature.
    pub signature: Option<[u8; 13]>,
    /// Damage.
    pub damage: Damage,
}

impl WireFrame {
    /// The bytes.
    pub fn bytes(&self) -> Vec<u8> {
        let (mid, mut payload) = self.request.payload();
        match &self.damage {
            Damage::Fields(edits) => {
                for (at, v) in edits {
                    if !payload.is_empty() {
                        let i = at % payload.len();
                        payload[i] = *v;
                    }
                }
            }
            Damage::Length(n) => payload.resize(*n, 0),
            _ => {}
        }
        let v2 = self.v2 || mid > 255;
        let mut out = frame(
            v2,
            (self.seq, self.sender.0, self.sender.1),
            mid,
            &payload,
            true,
            self.signature,
        );
        match &self.damage {
            Damage::Bits(edits) => {
                for (at, v) in edits {
                    let i = at % out.len();
                    out[i] ^= v | 1;
                }
            }
            Damage::Truncate(n) => out.truncate(*n),
            Damage::Incompat(f) if v2 => out[2] = *f | 0x02,
            _ => {}
        }
        out
    }
}

/// Senders: mostly a GCS (255/190) and MAVSDK (245/190), sometimes ourselves or anyone.
pub fn sender() -> impl Strategy<Value = (u8, u8)> {
    (0u32..11, any::<(u8, u8)>()).prop_map(|(k, s)| match k {
        0..=5 => (255, 190),
        6..=8 => (245, 190),
        9 => (1, 1),
        _ => s,
    })
}

/// Damage, mostly none.
pub fn damage() -> impl Strategy<Value = Damage> {
    (0u32..20, vec((0usize..300, any::<u8>()), 1..4), any::<u8>()).prop_map(|(k, edits, b)| match k
    {
        0..=11 => Damage::None,
        12..=14 => Damage::Fields(edits.into_iter().map(|(a, v)| (a % 64, v)).collect()),
        15 | 16 => Damage::Bits(edits),
        17 => Damage::Truncate(usize::from(b % 60)),
        18 => Damage::Length(usize::from(b)),
        _ => Damage::Incompat(b.max(1)),
    })
}

/// A structure-aware frame.
pub fn wire_frame() -> impl Strategy<Value = WireFrame> {
    (
        request(),
        sender(),
        any::<u8>(),
        0u32..5,
        (0u32..10, any::<[u8; 13]>()),
        damage(),
    )
        .prop_map(|(request, sender, seq, kv, (ks, sig), damage)| WireFrame {
            request,
            sender,
            seq,
            v2: kv < 4,
            signature: (ks == 0).then_some(sig),
            damage,
        })
}

/// A random payload of a real message id, CRC right (exercises rust-mavlink's parsers).
pub fn random_message_frame() -> impl Strategy<Value = Vec<u8>> {
    let ids: Vec<u32> = (0u32..=512)
        .chain([331u32, 12901, 12915, 12920, 399])
        .filter(|i| MavMessage::default_message_from_id(*i).is_some())
        .collect();
    (
        proptest::sample::select(ids),
        vec(any::<u8>(), 0..=255),
        any::<bool>(),
        sender(),
    )
        .prop_map(|(mid, payload, v1, (s, c))| {
            frame(!v1 || mid > 255, (0, s, c), mid, &payload, false, None)
        })
}

/// Raw garbage: random bytes, start bytes sprinkled in.
pub fn garbage() -> impl Strategy<Value = Vec<u8>> {
    (vec(any::<u8>(), 0..300), any::<bool>()).prop_map(|(mut b, sprinkle)| {
        if sprinkle {
            for (i, x) in b.iter_mut().enumerate() {
                match (i * 7 + usize::from(*x)) % 5 {
                    0 => *x = STX_V2,
                    1 => *x = STX_V1,
                    _ => {}
                }
            }
        }
        b
    })
}

/// One datagram's bytes from a hostile ground station: one to a few frames (structured,
/// random-message or garbage), concatenated.
pub fn datagram() -> impl Strategy<Value = Vec<u8>> {
    vec(
        (0u32..9, wire_frame(), random_message_frame(), garbage()),
        1..4,
    )
    .prop_map(|parts| {
        parts
            .into_iter()
            .flat_map(|(k, f, m, g)| match k {
                0..=5 => f.bytes(),
                6 | 7 => m,
                _ => g,
            })
            .collect()
    })
}
