//! # Constants of the HIL link: identities, names, message ids, `fields_updated` bits
//!
//! Numeric values are common.xml's (MAVLink common dialect); the bit names follow
//! `HIL_SENSOR_UPDATED_FLAGS`. No units.

/// Simulator MAVLink system id.
pub const SIM_SYSTEM_ID: u8 = 1;
/// Simulator MAVLink component id (a user component, 51: never collides with the
/// autopilot's MAV_COMP_ID_AUTOPILOT1 on the same vehicle).
pub const SIM_COMPONENT_ID: u8 = 51;
/// Autopilot MAVLink system id.
pub const AUTOPILOT_SYSTEM_ID: u8 = 1;
/// Autopilot MAVLink component id (MAV_COMP_ID_AUTOPILOT1).
pub const AUTOPILOT_COMPONENT_ID: u8 = 1;

/// DEBUG_VECT name of the swing-angle measurement.
pub const SWING_DEBUG_NAME: &str = "SWING";

/// MAVLink message id of HEARTBEAT.
pub const HEARTBEAT_ID: u32 = 0;
/// MAVLink message id of COMMAND_INT.
pub const COMMAND_INT_ID: u32 = 75;
/// MAVLink message id of COMMAND_LONG.
pub const COMMAND_LONG_ID: u32 = 76;
/// MAVLink message id of COMMAND_ACK.
pub const COMMAND_ACK_ID: u32 = 77;
/// MAVLink message id of HIL_ACTUATOR_CONTROLS.
pub const HIL_ACTUATOR_CONTROLS_ID: u32 = 93;
/// MAVLink message id of HIL_SENSOR.
pub const HIL_SENSOR_ID: u32 = 107;
/// MAVLink message id of HIL_GPS.
pub const HIL_GPS_ID: u32 = 113;
/// MAVLink message id of BATTERY_STATUS.
pub const BATTERY_STATUS_ID: u32 = 147;
/// MAVLink message id of HIL_STATE_QUATERNION (ground truth for PX4).
pub const HIL_STATE_QUATERNION_ID: u32 = 115;
/// MAVLink message id of NAMED_VALUE_FLOAT (payload telemetry).
pub const NAMED_VALUE_FLOAT_ID: u32 = 251;
/// `MAV_CMD_SET_MESSAGE_INTERVAL`: PX4 asks for HIL_STATE_QUATERNION with it.
pub const MAV_CMD_SET_MESSAGE_INTERVAL: u16 = 511;
/// MAVLink message id of DEBUG_VECT.
pub const DEBUG_VECT_ID: u32 = 250;
/// MAVLink message id of ODOMETRY.
pub const ODOMETRY_ID: u32 = 331;

/// `fields_updated` accel group (HIL_SENSOR_UPDATED_XACC | _YACC | _ZACC).
pub const ACCEL_FIELDS: u32 = 0b111;
/// `fields_updated` gyro group (HIL_SENSOR_UPDATED_XGYRO | _YGYRO | _ZGYRO).
pub const GYRO_FIELDS: u32 = 0b111_000;
/// Both IMU groups (what an [`crate::Imu`] sample sets).
pub const IMU_FIELDS: u32 = ACCEL_FIELDS | GYRO_FIELDS;
/// `fields_updated` magnetometer group (HIL_SENSOR_UPDATED_XMAG | _YMAG | _ZMAG).
pub const MAG_FIELDS: u32 = 0b111_000_000;
/// `fields_updated` bit 9: HIL_SENSOR_UPDATED_ABS_PRESSURE.
pub const ABS_PRESSURE_FIELD: u32 = 1 << 9;
/// `fields_updated` bit 10: HIL_SENSOR_UPDATED_DIFF_PRESSURE (never set: no airspeed sensor).
pub const DIFF_PRESSURE_FIELD: u32 = 1 << 10;
/// `fields_updated` bit 11: HIL_SENSOR_UPDATED_PRESSURE_ALT.
pub const PRESSURE_ALT_FIELD: u32 = 1 << 11;
/// `fields_updated` bit 12: HIL_SENSOR_UPDATED_TEMPERATURE.
pub const TEMPERATURE_FIELD: u32 = 1 << 12;
/// The barometer group (what a [`crate::Baro`] sample sets): abs_pressure, pressure_alt,
/// temperature.
pub const BARO_FIELDS: u32 = ABS_PRESSURE_FIELD | PRESSURE_ALT_FIELD | TEMPERATURE_FIELD;
/// `fields_updated` bit 31: HIL_SENSOR_UPDATED_RESET, the simulator performed a full reset
/// (sent on frame 0).
pub const RESET_FIELD: u32 = 1 << 31;

/// ODOMETRY `estimator_type`: MAV_ESTIMATOR_TYPE_UNKNOWN (the exact state of `ideal`).
pub const MAV_ESTIMATOR_TYPE_UNKNOWN: u8 = 0;
/// ODOMETRY `estimator_type`: MAV_ESTIMATOR_TYPE_MOCAP (a motion-capture pose).
pub const MAV_ESTIMATOR_TYPE_MOCAP: u8 = 6;

/// HIL_GPS `fix_type` (GPS_FIX_TYPE): no fix.
pub const GPS_FIX_TYPE_NO_FIX: u8 = 1;
/// HIL_GPS `fix_type` (GPS_FIX_TYPE): 2-D fix.
pub const GPS_FIX_TYPE_2D_FIX: u8 = 2;
/// HIL_GPS `fix_type` (GPS_FIX_TYPE): 3-D fix.
pub const GPS_FIX_TYPE_3D_FIX: u8 = 3;
/// HIL_GPS `fix_type` (GPS_FIX_TYPE): RTK fixed (cm level).
pub const GPS_FIX_TYPE_RTK_FIXED: u8 = 6;

/// Oldest a measurement (ODOMETRY, HIL_GPS) may be relative to the frame that carries it,
/// µs: its `time_usec` must lie in [frame − this, frame] (see the crate docs, "Assembly").
/// Far above any configured latency (GPS ≤ 200 ms).
pub const MAX_MEASUREMENT_AGE_US: u64 = 1_000_000;

/// COMMAND_ACKs the autopilot's decoder keeps between two
/// [`crate::SensorDecoder::take_command_ack`] calls (more are dropped, oldest kept: a ground
/// station retries a command it got no answer for).
pub const PENDING_ACKS: usize = 4;
