//! # Typed ground-station messages (what the GCS services read and write)
//!
//! Inputs/outputs: [`GcsInbound`] (decoded from the wire by `link::gcs_codec`) and
//! [`GcsOutbound`] (encoded by it). Values are wire-level: NED/FRD frames, MAVLink units
//! (rad, m, int 1e7 degrees, mm, cm/s, cdeg, mV, cA) — the builders in
//! [`super::telemetry`] and [`super::identity`] convert from the paper frame through
//! `hil_wire::frames`; the codec only copies fields. Ids are plain integers (common.xml
//! values) so the services do not depend on the MAVLink crate's enums, and so that an
//! unknown command id can still be answered with `MAV_RESULT_UNSUPPORTED`.

use crate::commander::command::Command;
use crate::commander::offboard::OffboardSetpoint;
use crate::commander::status::StatusText;
use crate::mission::{MissionItem, MissionMsg, PeerId};

/// MAVLink message ids (common.xml) the GCS link sends or streams.
pub mod msg_id {
    /// HEARTBEAT.
    pub const HEARTBEAT: u32 = 0;
    /// SYS_STATUS.
    pub const SYS_STATUS: u32 = 1;
    /// SYSTEM_TIME.
    pub const SYSTEM_TIME: u32 = 2;
    /// PARAM_VALUE.
    pub const PARAM_VALUE: u32 = 22;
    /// GPS_RAW_INT.
    pub const GPS_RAW_INT: u32 = 24;
    /// ATTITUDE.
    pub const ATTITUDE: u32 = 30;
    /// ATTITUDE_QUATERNION.
    pub const ATTITUDE_QUATERNION: u32 = 31;
    /// LOCAL_POSITION_NED.
    pub const LOCAL_POSITION_NED: u32 = 32;
    /// GLOBAL_POSITION_INT.
    pub const GLOBAL_POSITION_INT: u32 = 33;
    /// SERVO_OUTPUT_RAW.
    pub const SERVO_OUTPUT_RAW: u32 = 36;
    /// MISSION_CURRENT.
    pub const MISSION_CURRENT: u32 = 42;
    /// VFR_HUD.
    pub const VFR_HUD: u32 = 74;
    /// ATTITUDE_TARGET.
    pub const ATTITUDE_TARGET: u32 = 83;
    /// POSITION_TARGET_LOCAL_NED.
    pub const POSITION_TARGET_LOCAL_NED: u32 = 85;
    /// TIMESYNC.
    pub const TIMESYNC: u32 = 111;
    /// BATTERY_STATUS.
    pub const BATTERY_STATUS: u32 = 147;
    /// AUTOPILOT_VERSION.
    pub const AUTOPILOT_VERSION: u32 = 148;
    /// ESTIMATOR_STATUS.
    pub const ESTIMATOR_STATUS: u32 = 230;
    /// HOME_POSITION.
    pub const HOME_POSITION: u32 = 242;
    /// MESSAGE_INTERVAL.
    pub const MESSAGE_INTERVAL: u32 = 244;
    /// EXTENDED_SYS_STATE.
    pub const EXTENDED_SYS_STATE: u32 = 245;
    /// DEBUG_VECT.
    pub const DEBUG_VECT: u32 = 250;
    /// NAMED_VALUE_FLOAT.
    pub const NAMED_VALUE_FLOAT: u32 = 251;
    /// STATUSTEXT.
    pub const STATUSTEXT: u32 = 253;
}

/// `MAV_PARAM_TYPE` values used on the wire.
pub mod param_type {
    /// uint8.
    pub const UINT8: u8 = 1;
    /// int8.
    pub const INT8: u8 = 2;
    /// uint16.
    pub const UINT16: u8 = 3;
    /// int16.
    pub const INT16: u8 = 4;
    /// uint32.
    pub const UINT32: u8 = 5;
    /// int32 (our integer parameters).
    pub const INT32: u8 = 6;
    /// float (our real parameters).
    pub const REAL32: u8 = 9;
}

/// A fixed-size, NUL-padded MAVLink string (`char[N]`), e.g. a parameter id (N = 16) or a
/// NAMED_VALUE_FLOAT / DEBUG_VECT name (N = 10). No allocation.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct WireName<const N: usize>(pub [u8; N]);

/// A parameter id (`char[16]`).
pub type ParamName = WireName<16>;
/// A NAMED_VALUE_FLOAT / DEBUG_VECT name (`char[10]`).
pub type ShortName = WireName<10>;

impl<const N: usize> WireName<N> {
    /// From a string, cut to N bytes.
    pub fn new(s: &str) -> Self {
        let mut b = [0u8; N];
        let n = s.len().min(N);
        b[..n].copy_from_slice(&s.as_bytes()[..n]);
        Self(b)
    }

    /// The text up to the first NUL ("" when not UTF-8).
    pub fn as_str(&self) -> &str {
        let end = self.0.iter().position(|&c| c == 0).unwrap_or(N);
        core::str::from_utf8(&self.0[..end]).unwrap_or("")
    }
}

impl<const N: usize> core::fmt::Debug for WireName<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

/// SYS_STATUS fields (sensor bit sets are `MAV_SYS_STATUS_SENSOR`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SysStatus {
    /// Sensors/controllers present.
    pub present: u32,
    /// Enabled.
    pub enabled: u32,
    /// Healthy.
    pub health: u32,
    /// Main-loop load, 0.1 % (0 = not measured).
    pub load: u16,
    /// Battery voltage, mV (UINT16_MAX unknown).
    pub voltage_mv: u16,
    /// Battery current, cA (−1 unknown).
    pub current_ca: i16,
    /// Remaining charge, % (−1 unknown).
    pub battery_remaining: i8,
    /// Communication drop rate, 0.01 %.
    pub drop_rate_comm: u16,
    /// Communication errors (malformed frames received).
    pub errors_comm: u16,
}

/// HOME_POSITION fields.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HomePosition {
    /// Latitude, deg·1e7.
    pub lat_e7: i32,
    /// Longitude, deg·1e7.
    pub lon_e7: i32,
    /// Altitude AMSL, mm.
    pub alt_mm: i32,
    /// Local NED position, m.
    pub ned_m: [f32; 3],
}

/// ATTITUDE fields (NED/FRD).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Attitude {
    /// Time since boot (sim clock), ms.
    pub time_boot_ms: u32,
    /// [roll, pitch, yaw], rad.
    pub euler_rad: [f32; 3],
    /// FRD body rates [p, q, r], rad/s.
    pub rates_rad_s: [f32; 3],
}

/// ATTITUDE_QUATERNION fields.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeQuaternion {
    /// Time since boot, ms.
    pub time_boot_ms: u32,
    /// FRD→NED quaternion [w, x, y, z].
    pub q: [f32; 4],
    /// FRD body rates, rad/s.
    pub rates_rad_s: [f32; 3],
}

/// ESTIMATOR_STATUS fields (the EKF's report, `estimation::ekf::EstimatorReport`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimatorStatus {
    /// Time since boot, µs.
    pub time_us: u64,
    /// `ESTIMATOR_STATUS_FLAGS` bits.
    pub flags: u16,
    /// Velocity innovation test ratio.
    pub vel_ratio: f32,
    /// Horizontal position innovation test ratio.
    pub pos_horiz_ratio: f32,
    /// Vertical position innovation test ratio.
    pub pos_vert_ratio: f32,
    /// Heading innovation test ratio.
    pub mag_ratio: f32,
    /// Height-above-ground innovation test ratio.
    pub hagl_ratio: f32,
    /// Airspeed innovation test ratio.
    pub tas_ratio: f32,
    /// Horizontal position accuracy (1σ), m.
    pub pos_horiz_accuracy_m: f32,
    /// Vertical position accuracy (1σ), m.
    pub pos_vert_accuracy_m: f32,
}

/// LOCAL_POSITION_NED fields.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LocalPositionNed {
    /// Time since boot, ms.
    pub time_boot_ms: u32,
    /// NED position, m.
    pub position_m: [f32; 3],
    /// NED velocity, m/s.
    pub velocity_m_s: [f32; 3],
}

/// POSITION_TARGET_LOCAL_NED fields (frame LOCAL_NED; yaw rate not used).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PositionTargetLocalNed {
    /// Time since boot, ms.
    pub time_boot_ms: u32,
    /// NED position setpoint, m.
    pub position_m: [f32; 3],
    /// NED velocity setpoint, m/s.
    pub velocity_m_s: [f32; 3],
    /// NED acceleration feed-forward, m/s².
    pub acceleration_m_s2: [f32; 3],
    /// Yaw setpoint (NED heading), rad.
    pub yaw_rad: f32,
}

/// ATTITUDE_TARGET fields (attitude, body rates and thrust all used).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeTarget {
    /// Time since boot, ms.
    pub time_boot_ms: u32,
    /// FRD→NED attitude setpoint quaternion [w, x, y, z].
    pub q: [f32; 4],
    /// FRD body-rate setpoint, rad/s.
    pub body_rates_rad_s: [f32; 3],
    /// Collective thrust, normalised 0..1 (of all rotors at full thrust).
    pub thrust: f32,
}

/// GLOBAL_POSITION_INT fields.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GlobalPositionInt {
    /// Time since boot, ms.
    pub time_boot_ms: u32,
    /// Latitude, deg·1e7.
    pub lat_e7: i32,
    /// Longitude, deg·1e7.
    pub lon_e7: i32,
    /// Altitude AMSL, mm.
    pub alt_mm: i32,
    /// Altitude above home, mm.
    pub relative_alt_mm: i32,
    /// NED velocity, cm/s.
    pub velocity_cm_s: [i16; 3],
    /// Heading, cdeg 0..35999 (UINT16_MAX unknown).
    pub hdg_cdeg: u16,
}

/// GPS_RAW_INT fields.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GpsRawInt {
    /// Time since boot, µs.
    pub time_usec: u64,
    /// `GPS_FIX_TYPE` (3 = 3D fix).
    pub fix_type: u8,
    /// Latitude, deg·1e7.
    pub lat_e7: i32,
    /// Longitude, deg·1e7.
    pub lon_e7: i32,
    /// Altitude AMSL, mm.
    pub alt_mm: i32,
    /// HDOP ×100.
    pub eph: u16,
    /// VDOP ×100.
    pub epv: u16,
    /// Ground speed, cm/s.
    pub vel_cm_s: u16,
    /// Course over ground, cdeg (UINT16_MAX unknown).
    pub cog_cdeg: u16,
    /// Satellites visible.
    pub satellites: u8,
}

/// VFR_HUD fields.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VfrHud {
    /// Airspeed, m/s.
    pub airspeed: f32,
    /// Ground speed, m/s.
    pub groundspeed: f32,
    /// Altitude AMSL, m.
    pub alt_m: f32,
    /// Climb rate (up), m/s.
    pub climb_m_s: f32,
    /// Heading, deg 0..359.
    pub heading_deg: i16,
    /// Throttle, %.
    pub throttle_pct: u16,
}

/// BATTERY_STATUS fields.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BatteryStatus {
    /// Pack voltage, mV (in `voltages[0]`).
    pub voltage_mv: u16,
    /// Current, cA.
    pub current_ca: i16,
    /// Consumed charge, mAh.
    pub consumed_mah: i32,
    /// Consumed energy, hJ.
    pub energy_hj: i32,
    /// Remaining, %.
    pub remaining_pct: i8,
}

/// PARAM_VALUE fields; `value` is already wire-encoded (int32 parameters bytewise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamValue {
    /// Parameter id.
    pub name: ParamName,
    /// Wire value (REAL32 as is; INT32 with its bytes in the float, PARAM_ENCODE_BYTEWISE).
    pub value: f32,
    /// `MAV_PARAM_TYPE`.
    pub param_type: u8,
    /// Number of parameters.
    pub count: u16,
    /// This parameter's index.
    pub index: u16,
}

/// A message the services want sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GcsOutbound {
    /// HEARTBEAT (type QUADROTOR, autopilot PX4 added by the codec).
    Heartbeat {
        /// `MAV_MODE_FLAG` bits.
        base_mode: u8,
        /// PX4 custom mode.
        custom_mode: u32,
        /// `MAV_STATE`.
        system_status: u8,
    },
    /// AUTOPILOT_VERSION.
    AutopilotVersion {
        /// `MAV_PROTOCOL_CAPABILITY` bits.
        capabilities: u64,
        /// Flight software version (PX4 layout: major<<24 | minor<<16 | patch<<8 | type).
        flight_sw_version: u32,
        /// Unique id.
        uid: u64,
    },
    /// SYS_STATUS.
    SysStatus(SysStatus),
    /// EXTENDED_SYS_STATE.
    ExtendedSysState {
        /// `MAV_LANDED_STATE`.
        landed_state: u8,
    },
    /// HOME_POSITION.
    HomePosition(HomePosition),
    /// STATUSTEXT.
    StatusText(StatusText),
    /// ATTITUDE.
    Attitude(Attitude),
    /// ATTITUDE_QUATERNION.
    AttitudeQuaternion(AttitudeQuaternion),
    /// LOCAL_POSITION_NED.
    LocalPositionNed(LocalPositionNed),
    /// POSITION_TARGET_LOCAL_NED.
    PositionTargetLocalNed(PositionTargetLocalNed),
    /// ATTITUDE_TARGET.
    AttitudeTarget(AttitudeTarget),
    /// ESTIMATOR_STATUS.
    EstimatorStatus(EstimatorStatus),
    /// GLOBAL_POSITION_INT.
    GlobalPositionInt(GlobalPositionInt),
    /// GPS_RAW_INT.
    GpsRawInt(GpsRawInt),
    /// VFR_HUD.
    VfrHud(VfrHud),
    /// BATTERY_STATUS.
    BatteryStatus(BatteryStatus),
    /// SYSTEM_TIME.
    SystemTime {
        /// Unix time, µs (0 unknown).
        time_unix_usec: u64,
        /// Time since boot (sim clock), ms.
        time_boot_ms: u32,
    },
    /// TIMESYNC reply.
    Timesync {
        /// Our time, ns.
        tc1: i64,
        /// The requester's time, echoed.
        ts1: i64,
    },
    /// MISSION_CURRENT (with the `total` and `mission_state` extensions).
    MissionCurrent {
        /// Current item.
        seq: u16,
        /// Items stored.
        total: u16,
        /// `MISSION_STATE`.
        mission_state: u8,
    },
    /// SERVO_OUTPUT_RAW: rotors 1–4 as 1000–2000 µs.
    ServoOutputRaw {
        /// Time since boot, µs (wraps).
        time_usec: u32,
        /// Rotor outputs, µs.
        servo_us: [u16; 4],
    },
    /// NAMED_VALUE_FLOAT.
    NamedValueFloat {
        /// Time since boot, ms.
        time_boot_ms: u32,
        /// Name (≤ 10 chars).
        name: ShortName,
        /// Value.
        value: f32,
    },
    /// DEBUG_VECT.
    DebugVect {
        /// Time since boot, µs.
        time_usec: u64,
        /// Name (≤ 10 chars).
        name: ShortName,
        /// Components.
        xyz: [f32; 3],
    },
    /// PARAM_VALUE.
    ParamValue(ParamValue),
    /// COMMAND_ACK (with the target extension).
    CommandAck {
        /// `MAV_CMD` id.
        command: u16,
        /// `MAV_RESULT`.
        result: u8,
        /// Requester system.
        target_system: u8,
        /// Requester component.
        target_component: u8,
    },
    /// MESSAGE_INTERVAL.
    MessageInterval {
        /// Message id.
        message_id: u16,
        /// Interval, µs (−1 disabled, 0 not available).
        interval_us: i32,
    },
    /// MISSION_REQUEST_INT.
    MissionRequestInt {
        /// Item requested.
        seq: u16,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
        /// Destination system/component.
        target: (u8, u8),
    },
    /// MISSION_COUNT.
    MissionCount {
        /// Count.
        count: u16,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
        /// Destination.
        target: (u8, u8),
    },
    /// MISSION_ITEM_INT.
    MissionItemInt {
        /// The item.
        item: MissionItem,
        /// Destination.
        target: (u8, u8),
    },
    /// MISSION_ACK.
    MissionAck {
        /// `MAV_MISSION_RESULT`.
        result: u8,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
        /// Destination.
        target: (u8, u8),
    },
    /// MISSION_ITEM_REACHED.
    MissionItemReached {
        /// Item reached.
        seq: u16,
    },
}

impl GcsOutbound {
    /// True for a message that reports an event once (STATUSTEXT, MISSION_ITEM_REACHED, the
    /// PARAM_VALUE broadcast after a change, HOME_POSITION when home moves, the mission
    /// protocol's messages, COMMAND_ACK) rather than a sample of a stream that the next
    /// period repeats: a shell that must shed load drops stream samples, never these — a
    /// ground station cannot recover a lost MISSION_ITEM_REACHED from the next message.
    pub fn is_event(&self) -> bool {
        matches!(
            self,
            Self::StatusText(_)
                | Self::MissionItemReached { .. }
                | Self::ParamValue(_)
                | Self::HomePosition(_)
                | Self::CommandAck { .. }
                | Self::MessageInterval { .. }
                | Self::MissionRequestInt { .. }
                | Self::MissionCount { .. }
                | Self::MissionItemInt { .. }
                | Self::MissionAck { .. }
                | Self::AutopilotVersion { .. }
        )
    }
}

/// A message from a ground station, decoded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GcsInbound {
    /// HEARTBEAT (a GCS announcing itself).
    Heartbeat {
        /// `MAV_TYPE` of the sender (6 = GCS).
        mav_type: u8,
        /// `MAV_AUTOPILOT` of the sender.
        autopilot: u8,
    },
    /// PARAM_REQUEST_LIST.
    ParamRequestList,
    /// PARAM_REQUEST_READ (`index` −1: use the name).
    ParamRequestRead {
        /// Parameter id.
        name: ParamName,
        /// Index, or −1.
        index: i16,
    },
    /// PARAM_SET.
    ParamSet {
        /// Parameter id.
        name: ParamName,
        /// Wire value (bytewise for integer types).
        value: f32,
        /// `MAV_PARAM_TYPE` claimed by the sender.
        param_type: u8,
    },
    /// COMMAND_LONG or COMMAND_INT (source ids filled from the frame header).
    Command(Command),
    /// SET_MODE (no ACK in the protocol; the heartbeat shows the result).
    SetMode {
        /// `MAV_MODE_FLAG` bits.
        base_mode: u8,
        /// PX4 custom mode.
        custom_mode: u32,
    },
    /// A mission-protocol message.
    Mission(MissionMsg),
    /// SET_POSITION_TARGET_LOCAL_NED, converted to the paper frame.
    SetPositionTarget {
        /// `MAV_FRAME` of the message (only LOCAL_NED = 1 is flown).
        frame: u8,
        /// The setpoint, paper frame.
        setpoint: OffboardSetpoint,
    },
    /// TIMESYNC (tc1 = 0: a request to answer).
    Timesync {
        /// Remote's tc1.
        tc1: i64,
        /// Remote's ts1.
        ts1: i64,
    },
    /// Any other (valid) message: only refreshes the link liveness.
    Other {
        /// Message id.
        message_id: u32,
    },
}

/// Where a message goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Destination {
    /// Every peer on every link (and the default targets 14550 / 14540).
    All,
    /// Only the link (socket peer or TCP connection) `peer.link`.
    Peer(PeerId),
}

/// One decoded message with its sender and addressee.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InboundFrame {
    /// Sender (system, component, and the link it came in on).
    pub from: PeerId,
    /// (target_system, target_component) for addressed messages; 0 = broadcast.
    pub target: Option<(u8, u8)>,
    /// The message.
    pub msg: GcsInbound,
}
