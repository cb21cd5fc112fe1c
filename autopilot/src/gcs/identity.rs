//! # Identity and health: HEARTBEAT, AUTOPILOT_VERSION, SYS_STATUS, EXTENDED_SYS_STATE,
//! HOME_POSITION
//!
//! Inputs: the [`VehicleSnapshot`] (commander outputs, link and estimate health), the
//! [`Battery`] and the codec's error count. Outputs: typed [`GcsOutbound`] messages.
//!
//! - HEARTBEAT: the codec adds `MAV_TYPE_QUADROTOR` and `MAV_AUTOPILOT_PX4` (DESIGN.md
//!   "Identity": QGC's PX4 plugin, MAVSDK and pymavlink's `mode_mapping()` need PX4);
//!   `base_mode` / `custom_mode` are the commander's PX4 encoding (main mode byte 2, sub
//!   mode byte 3), `system_status` its `MAV_STATE`.
//! - AUTOPILOT_VERSION: capabilities MAVLINK2 | MISSION_INT | COMMAND_INT |
//!   PARAM_ENCODE_BYTEWISE | SET_POSITION_TARGET_LOCAL_NED | MISSION_FENCE | MISSION_RALLY
//!   (geofence and rally plans are stored and enforced). MAVSDK refuses mission
//!   transfer without MISSION_INT; QGC and MAVSDK decode int32 parameters bytewise only
//!   when PARAM_ENCODE_BYTEWISE is set.
//! - SYS_STATUS, honest bits (`MAV_SYS_STATUS_SENSOR`): what exists in this SITL is the
//!   simulator's IMU (gyro, accel), its state message (position → GPS bit, attitude → AHRS
//!   bit, heading → MAG bit: it plays the magnetometer's role; MAVSDK's health also needs
//!   it), the controllers (rate, attitude, yaw, altitude, xy position), the motor outputs,
//!   the simulated battery and the pre-arm check. No barometer, airspeed, flow, RC.
//!   Sensors are enabled when present, healthy while the simulator link is up and the
//!   estimate valid; controllers and motors are enabled when armed; the pre-arm bit is
//!   healthy when the commander's pre-arm checks pass; the battery is healthy above 15 %.
//! - EXTENDED_SYS_STATE: the commander's landed state (VTOL state undefined).
//! - HOME_POSITION: the commander's home, NED and geodetic (flat earth about the origin).

use super::battery::Battery;
use super::messages::{GcsOutbound, HomePosition, SysStatus};
use super::telemetry::VehicleSnapshot;
use hil_wire::frames;
use hil_wire::GeoOrigin;

/// `MAV_PROTOCOL_CAPABILITY` bits (common.xml).
pub mod capability {
    /// MISSION_ITEM_INT.
    pub const MISSION_INT: u64 = 4;
    /// COMMAND_INT.
    pub const COMMAND_INT: u64 = 8;
    /// Parameters' bytes travel in the float field.
    pub const PARAM_ENCODE_BYTEWISE: u64 = 16;
    /// SET_POSITION_TARGET_LOCAL_NED.
    pub const SET_POSITION_TARGET_LOCAL_NED: u64 = 128;
    /// MAVLink 2.
    pub const MAVLINK2: u64 = 8192;
    /// Geofence plans (not supported, never set).
    pub const MISSION_FENCE: u64 = 16384;
    /// Rally plans (not supported, never set).
    pub const MISSION_RALLY: u64 = 32768;
}

/// The capabilities we advertise.
pub const CAPABILITIES: u64 = capability::MAVLINK2
    | capability::MISSION_INT
    | capability::COMMAND_INT
    | capability::PARAM_ENCODE_BYTEWISE
    | capability::SET_POSITION_TARGET_LOCAL_NED
    | capability::MISSION_FENCE
    | capability::MISSION_RALLY;

/// `MAV_SYS_STATUS_SENSOR` bits (common.xml).
pub mod sensor {
    /// Gyro.
    pub const GYRO: u32 = 1;
    /// Accelerometer.
    pub const ACCEL: u32 = 2;
    /// Magnetometer (heading source).
    pub const MAG: u32 = 4;
    /// Absolute pressure (barometer).
    pub const ABSOLUTE_PRESSURE: u32 = 8;
    /// GPS (position source).
    pub const GPS: u32 = 32;
    /// Computer-vision position (motion capture).
    pub const VISION_POSITION: u32 = 128;
    /// Rate control.
    pub const ANGULAR_RATE_CONTROL: u32 = 1024;
    /// Attitude stabilisation.
    pub const ATTITUDE_STABILIZATION: u32 = 2048;
    /// Yaw position.
    pub const YAW_POSITION: u32 = 4096;
    /// Altitude control.
    pub const Z_ALTITUDE_CONTROL: u32 = 8192;
    /// Horizontal position control.
    pub const XY_POSITION_CONTROL: u32 = 16384;
    /// Motor outputs.
    pub const MOTOR_OUTPUTS: u32 = 32768;
    /// AHRS.
    pub const AHRS: u32 = 0x0020_0000;
    /// Battery.
    pub const BATTERY: u32 = 0x0200_0000;
    /// Pre-arm checks.
    pub const PREARM_CHECK: u32 = 0x1000_0000;
}

/// The `ideal` profile's set (the exact state flown, no estimator): the IMU (HIL_SENSOR
/// carries it), the attitude solution (AHRS) and — as the global position source — GPS: the
/// simulator's exact state is a geo-referenced navigation solution standing in for GNSS +
/// INS (the paper's "state measured"), and GPS is the bit clients read for a global
/// position (MAVSDK's `is_global_position_ok`, QGroundControl's GPS indicator). No
/// magnetometer or barometer: the profile has none.
const SENSORS: u32 = sensor::GYRO | sensor::ACCEL | sensor::GPS | sensor::AHRS;
const CONTROLLERS: u32 = sensor::ANGULAR_RATE_CONTROL
    | sensor::ATTITUDE_STABILIZATION
    | sensor::YAW_POSITION
    | sensor::Z_ALTITUDE_CONTROL
    | sensor::XY_POSITION_CONTROL;

/// Battery remaining (%) under which the battery bit reports unhealthy.
pub const BATTERY_LOW_PCT: f64 = 15.0;

/// Flight software version reported (0.1.0, type "dev" = 0): PX4 layout
/// major<<24 | minor<<16 | patch<<8 | type.
pub const FLIGHT_SW_VERSION: u32 = 0x0001_0000;

/// HEARTBEAT from the snapshot's commander fields.
pub fn heartbeat(s: &VehicleSnapshot) -> GcsOutbound {
    GcsOutbound::Heartbeat {
        base_mode: s.base_mode,
        custom_mode: s.custom_mode,
        system_status: s.system_status,
    }
}

/// AUTOPILOT_VERSION.
pub fn autopilot_version(system_id: u8) -> GcsOutbound {
    GcsOutbound::AutopilotVersion {
        capabilities: CAPABILITIES,
        flight_sw_version: FLIGHT_SW_VERSION,
        uid: 0x534c_554e_4700_0000 | u64::from(system_id),
    }
}

/// SYS_STATUS (honest sensor bits, battery, comm errors).
///
/// With [`VehicleSnapshot::sensor_bits`] (the vehicle knows which sensors exist: an
/// estimator flies it) the sensor part is exactly those bits — present only for sensors
/// that delivered data, healthy only while fresh and fused — so a client's health checks
/// (MAVSDK reads GPS for "global position OK") see the truth. Without it (the exact state
/// is flown, `ideal`) the `SENSORS` set, see there.
pub fn sys_status(s: &VehicleSnapshot, battery: &Battery, comm_errors: u32) -> GcsOutbound {
    if let Some(b) = s.sensor_bits {
        let present = b.present
            | CONTROLLERS
            | sensor::MOTOR_OUTPUTS
            | sensor::BATTERY
            | sensor::PREARM_CHECK;
        let mut enabled = b.enabled | sensor::BATTERY | sensor::PREARM_CHECK;
        if s.armed {
            enabled |= CONTROLLERS;
        }
        if s.motors_enabled {
            enabled |= sensor::MOTOR_OUTPUTS;
        }
        let mut health = CONTROLLERS | sensor::MOTOR_OUTPUTS;
        if s.sim_link_alive {
            health |= b.health;
        }
        if battery.remaining_pct() > BATTERY_LOW_PCT {
            health |= sensor::BATTERY;
        }
        if s.prearm_ok {
            health |= sensor::PREARM_CHECK;
        }
        return sys_status_message(present, enabled, health, battery, comm_errors);
    }
    let present =
        SENSORS | CONTROLLERS | sensor::MOTOR_OUTPUTS | sensor::BATTERY | sensor::PREARM_CHECK;
    let mut enabled = SENSORS | sensor::BATTERY | sensor::PREARM_CHECK;
    if s.armed {
        enabled |= CONTROLLERS;
    }
    if s.motors_enabled {
        enabled |= sensor::MOTOR_OUTPUTS;
    }
    let mut health = CONTROLLERS | sensor::MOTOR_OUTPUTS;
    if s.sim_link_alive && s.state_valid {
        health |= SENSORS;
    } else if s.sim_link_alive {
        health |= sensor::GYRO | sensor::ACCEL;
    }
    if battery.remaining_pct() > BATTERY_LOW_PCT {
        health |= sensor::BATTERY;
    }
    if s.prearm_ok {
        health |= sensor::PREARM_CHECK;
    }
    sys_status_message(present, enabled, health, battery, comm_errors)
}

fn sys_status_message(
    present: u32,
    enabled: u32,
    health: u32,
    battery: &Battery,
    comm_errors: u32,
) -> GcsOutbound {
    GcsOutbound::SysStatus(SysStatus {
        present,
        enabled,
        health,
        load: 0,
        voltage_mv: (battery.voltage_v() * 1e3).round().clamp(0.0, 65534.0) as u16,
        current_ca: (battery.current_a() * 100.0).round().clamp(0.0, 32767.0) as i16,
        battery_remaining: battery.remaining_pct().round().clamp(0.0, 100.0) as i8,
        drop_rate_comm: 0,
        errors_comm: comm_errors.min(u32::from(u16::MAX)) as u16,
    })
}

/// EXTENDED_SYS_STATE.
pub fn extended_sys_state(s: &VehicleSnapshot) -> GcsOutbound {
    GcsOutbound::ExtendedSysState {
        landed_state: s.landed_state,
    }
}

/// HOME_POSITION, `None` until the commander has a home.
pub fn home_position(s: &VehicleSnapshot, origin: &GeoOrigin) -> Option<GcsOutbound> {
    let h = s.home_m?;
    if !h.iter().all(|c| c.is_finite()) {
        return None;
    }
    let (lat_e7, lon_e7) = origin.to_global_e7(h[0], h[1]);
    let ned = frames::ned_from_paper(h);
    Some(GcsOutbound::HomePosition(HomePosition {
        lat_e7,
        lon_e7,
        alt_mm: (origin.amsl_from_z(h[2]) * 1e3).round() as i32,
        ned_m: ned.map(|c| c as f32),
    }))
}
