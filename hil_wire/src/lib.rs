//! # hil_wire — the HIL link between `sim_bridge` and `autopilot` (wire protocol v2)
//!
//! This header is **the specification of the HIL link**; both binaries use this crate for
//! every byte they put on it or take off it, so the contract has one home and cannot drift
//! (`DESIGN.md`: the two binaries share only the wire contract, as a simulator and an
//! autopilot share a MAVLink message definition).
//!
//! - [`constants`]: identities, names, message ids, `fields_updated` bits.
//! - [`frames`]: every paper ↔ NED/FRD conversion (the only conversion point).
//! - [`geo`]: geodetic ↔ local metres at a home origin ([`GeoOrigin`]), the projection both
//!   ends use for GPS (and the autopilot for missions and telemetry).
//! - [`sensor_frame`]: the typed simulator → autopilot frame ([`SensorFrame`]: IMU, magnetometer,
//!   barometer, GPS, odometry, swing) in the paper's frames, SI units;
//!   [`sensor_messages`]: each group ↔ its message, and [`SensorFrame::quantised`].
//! - [`autopilot_messages`]: the typed autopilot → simulator messages ([`ActuatorFrame`],
//!   heartbeat, [`SimCommand`]) and the simulator's [`CommandAck`].
//! - [`sensor_codec`] ([`SensorEncoder`], [`SensorDecoder`]) and [`autopilot_codec`]
//!   ([`ActuatorEncoder`], [`decode_autopilot_datagram`]): one codec, both directions, into
//!   reused buffers; every decoder returns a typed [`HilDecodeError`] and never panics.
//! - [`affinity`]: `--cpu`, pinning the lockstep pair to one CPU (Linux; elsewhere "not
//!   supported" and `auto` does nothing).
//!
//! Pure code: no sockets, clocks or logging (the shells own those).
//!
//! ## Transport
//! UDP. The simulator binds `127.0.0.1:4560` (`--bind`); the autopilot binds an ephemeral
//! port (or `--hil-bind`) and talks to `--sim 127.0.0.1:4560`. MAVLink 2 only, unsigned
//! (a signed frame is accepted, its signature skipped), common dialect. The autopilot speaks
//! first: it sends HEARTBEAT (wall clock: 10 Hz while no frames arrive, 1 Hz while they do),
//! and the simulator takes the address of the latest valid HEARTBEAT from system 1 /
//! component 1 as its peer (so a simulator started or restarted after the autopilot finds it
//! within 0.1 s, and a restarted autopilot is found by its first heartbeat);
//! HIL_ACTUATOR_CONTROLS and commands from any other address are dropped (counted
//! `foreign`).
//!
//! ## Identities
//! Simulator: system 1, component 51 ([`constants::SIM_SYSTEM_ID`],
//! [`constants::SIM_COMPONENT_ID`]; a user component id, so it never collides with the
//! autopilot's MAV_COMP_ID_AUTOPILOT1 on the same vehicle). Autopilot: system 1, component 1.
//! Each sender increments its MAVLink `seq` per message (the simulator counts the gaps).
//!
//! ## Clock and frame counter
//! Exchange k (k = 0, 1, 2, …) carries `time_usec = k × exchange period` (default 4000 µs =
//! 4 physics substeps of 1 ms, 250 Hz) in HIL_SENSOR. That `time_usec` is the frame counter:
//! the simulation clock, starting at 0 on every (re)start. Frame 0 sets
//! HIL_SENSOR_UPDATED_RESET (bit 31) in `fields_updated`. All times on the link are
//! simulation time in µs.
//!
//! ## Simulator → autopilot
//! One datagram per exchange, messages in this order, each only when its group is present
//! in the [`SensorFrame`] (which groups a sensing profile sends is the simulator's
//! configuration; issue 9: `ideal` = exact ODOMETRY + SWING + IMU-only HIL_SENSOR, today's
//! flight; `mocap` = the pose-only ODOMETRY instead of the exact one; `gps`/`rtk` = HIL_GPS
//! and the full HIL_SENSOR, no ODOMETRY):
//!
//! 1. **`ODOMETRY` (#331)** — [`Odometry`]. `frame_id = MAV_FRAME_LOCAL_NED`,
//!    `child_frame_id = MAV_FRAME_LOCAL_NED` (the velocity is NED); `x, y, z` position NED m;
//!    `q` attitude FRD → NED [w, x, y, z]; `vx, vy, vz` NED m/s; `rollspeed, pitchspeed,
//!    yawspeed` body FRD rad/s; all float32. A quantity that is not measured is NaN (the
//!    message definition's "unknown"): a motion-capture pose has velocity and rates NaN
//!    (`velocity_m_s`/`body_rate_rad_s` = `None`). `pose_covariance`: NaN first element when
//!    unknown (the exact state), else the diagonal (x, y, z, roll, pitch, yaw variances, m²
//!    and rad², indices 0, 6, 11, 15, 18, 20 of the upper triangle) from the pose σ, the
//!    rest 0. `velocity_covariance[0]` = NaN (unknown). Extensions: `reset_counter` 0,
//!    `estimator_type` = MAV_ESTIMATOR_TYPE_UNKNOWN (0) for the exact state,
//!    MAV_ESTIMATOR_TYPE_MOCAP (6) for a motion-capture pose (PX4 routes MOCAP odometry to
//!    its mocap input), `quality` 0 (unknown).
//!    **Timing:** `time_usec` = the measurement instant, ≤ the frame's `time_usec`: equal
//!    for the exact state; earlier by the configured latency for motion capture. This is
//!    what ODOMETRY's timestamp means to PX4 (its `timestamp_sample`), it needs no other
//!    field, and an estimator with a delay buffer fuses the pose at the instant it was taken.
//!    Why ODOMETRY and not HIL_STATE_QUATERNION: the latter quantises velocity to int16 cm/s,
//!    position to 1e-7° (≈ 1.1 cm) and mm altitude and needs a geodetic origin; ODOMETRY is
//!    all float32 in a local frame (≈ 1e-7 relative), which keeps SITL and in-process runs
//!    equal to float32 precision; PX4 takes the same message from motion capture. Why
//!    `child_frame_id = LOCAL_NED`: ODOMETRY expresses the velocity in `child_frame_id`, and
//!    sending it in NED avoids a float32 rotation; the decoder also accepts
//!    `MAV_FRAME_BODY_FRD` (velocity in body FRD, rotated to NED by `q`) from other
//!    simulators. HIL_STATE_QUATERNION is not sent.
//! 2. **`HIL_GPS` (#113)** — [`Gps`]. `time_usec` = the fix's measurement instant (≤ the
//!    frame's; a receiver's latency makes it older), `fix_type` (GPS_FIX_TYPE), `lat`, `lon`
//!    degE7 (WGS84, placed by [`GeoOrigin`] from the local position), `alt` mm above MSL,
//!    `eph`, `epv` = the 1 σ horizontal/vertical position accuracy in **cm** (UINT16_MAX =
//!    unknown; common.xml now calls these fields "DOP × 100", but PX4's simulator interface
//!    reads them as accuracy in cm, `eph · 1e-2` m, and Gazebo's GPS plugin sends them so:
//!    we follow PX4), `vn, ve, vd` cm/s NED, `vel` = |(vn, ve)| cm/s and `cog` =
//!    atan2(ve, vn) in cdeg 0..35999 (UINT16_MAX when vn = ve = 0), both computed from the
//!    rounded vn, ve (the decoder does not read them), `satellites_visible` (UINT8_MAX =
//!    unknown); extensions `id` (0), `yaw` = heading NED in cdeg 1..36000 (36000 = north,
//!    0 = not available). A fix with a non-finite value or a latitude beyond ±90° cannot be
//!    put in integers and is not sent.
//! 3. **`DEBUG_VECT` (#250) named `"SWING"`** — [`Swing`], when a swing sample is due (100 Hz
//!    by default): the measured cable swing angles in the paper's eq. 2 convention (not
//!    frame-converted): `x = θ_l` rad (lateral), `y = φ_l` rad (longitudinal), `z = 0`
//!    (reserved), `time_usec` = the frame's.
//! 4. **`BATTERY_STATUS` (#147)** — [`Battery`], when a battery reading is due (10 Hz by
//!    default): the plant's battery model (`sim_bridge::battery`). `voltages[0]` = pack
//!    voltage mV (cells not measured separately: common.xml's rule; above 65 534 mV the rest
//!    in `voltages[1]`), the other cells UINT16_MAX; `current_battery` cA,
//!    `current_consumed` mAh, `energy_consumed` hJ, `battery_remaining` % (−1 = unknown
//!    each); `id` 0, `battery_function` ALL, `type` LIPO, `temperature` INT16_MAX
//!    (unknown); no extensions. The decoder sums the valid cells (as PX4's receiver does:
//!    it takes BATTERY_STATUS from another component of its own system as an external
//!    battery) and attaches the reading to the next HIL_SENSOR.
//! 5. **`HIL_SENSOR` (#107)**, always, last: it closes the frame; `time_usec` = the frame's.
//!    Groups, each filled and flagged in `fields_updated` only when present, all float32:
//!    - [`Imu`]: `xacc, yacc, zacc` specific force FRD m/s² (−9.81 on z at rest), `xgyro,
//!      ygyro, zgyro` FRD rad/s; bits 0b111 (accel) | 0b111000 (gyro);
//!    - [`Mag`]: `xmag, ymag, zmag` body FRD gauss; bits 0b111000000;
//!    - [`Baro`]: `abs_pressure` hPa (PX4 multiplies by 100 to Pa), `pressure_alt` m,
//!      `temperature` °C; bits 9, 11, 12;
//!    - `diff_pressure` 0 and bit 10 never set (no airspeed sensor); absent groups' fields 0;
//!      bit 31 on frame 0; extension `id` 0.
//!
//!    (Bits as common.xml's HIL_SENSOR_UPDATED_FLAGS: XACC 1, YACC 2, ZACC 4, XGYRO 8,
//!    YGYRO 16, ZGYRO 32, XMAG 64, YMAG 128, ZMAG 256, ABS_PRESSURE 512, DIFF_PRESSURE 1024,
//!    PRESSURE_ALT 2048, TEMPERATURE 4096, RESET 2³¹.) A receiver takes a group only when
//!    all its bits are set (complete groups only) and rejects a present group with a
//!    non-finite value, or a sensor `id` ≠ 0.
//!
//! **Assembly.** The receiver ([`SensorDecoder`]) keeps the last ODOMETRY, HIL_GPS and SWING
//! received since the previous HIL_SENSOR and emits the frame when HIL_SENSOR arrives, with
//! SWING if its `time_usec` equals the frame's and ODOMETRY / HIL_GPS if their measurement
//! instant lies in [frame − [`constants::MAX_MEASUREMENT_AGE_US`] (1 s), frame] (a part from
//! the future — e.g. left over from before a simulator restart — or older is dropped). So
//! the messages may also come in separate datagrams, in this order. A frame's groups are
//! `None` when absent; the autopilot holds the last state between ODOMETRY messages.
//!
//! **Quantisation.** [`SensorFrame::quantised`] applies to a typed frame exactly the
//! rounding encode + decode imposes (float32 values, the quaternion round trip of the
//! attitude, 1e-7° latitude/longitude, mm altitude, cm/s velocity, cm accuracies, 0.01°
//! yaw, hPa pressure in float32, the assembly window), and fails where the decoder would
//! reject; `decode(encode(f)) == f.quantised()` is a test. The in-process runner uses it to
//! feed the autopilot the numbers SITL does.
//!
//! ## Autopilot → simulator
//! Exactly one **`HIL_ACTUATOR_CONTROLS` (#93)** per sensor frame (a repeated frame is
//! answered again with the same command, not re-stepped): `time_usec` = the answered frame's
//! `time_usec`; `controls[0..4]` = normalised rotor commands 0..1, rotor 1 front, 2 right,
//! 3 back, 4 left (body "+" layout); `controls[4..16]` = 0; `mode` =
//! MAV_MODE_FLAG_HIL_ENABLED | MAV_MODE_FLAG_SAFETY_ARMED (when armed); `flags` bit 0 =
//! HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP. The encoder clamps to 0..1 and sends a non-finite
//! command as 0; the simulator clamps commands to 0..1, applies zero thrust while not armed,
//! and rejects non-finite commands.
//! Plus **`HEARTBEAT` (#0)**, 10 Hz / 1 Hz wall clock (above): MAV_TYPE_QUADROTOR,
//! MAV_AUTOPILOT_PX4, `base_mode` HIL_ENABLED | CUSTOM_MODE_ENABLED (| SAFETY_ARMED),
//! `system_status` STANDBY (ACTIVE when armed), `mavlink_version` 3.
//! Plus, any time, forwarded ground-station **`COMMAND_LONG` (#76) / `COMMAND_INT` (#75)**.
//!
//! ## Commands (ground station → simulator, forwarded by the autopilot)
//! A ground station addresses the simulator as system 1 / component 51 on the autopilot's
//! ground-station link (standard MAVLink routing, as PX4's mavlink module forwards to other
//! components). The autopilot forwards every COMMAND_LONG / COMMAND_INT with
//! target_component = 51 (target_system 1 or 0) on the HIL link, re-encoded from itself
//! (system 1 / component 1, its own `seq`), all 7 params (COMMAND_INT: x, y, z and frame)
//! and the command id unchanged; a broadcast (component 0) is not forwarded. The simulator
//! accepts commands only from its peer (others: `foreign`), executes them between two physics
//! steps (`sim_bridge::command`) and answers each one addressed to it (target_system ∈
//! {0, 1}, target_component ∈ {0, 51}) with a **`COMMAND_ACK` (#77)** from 1/51 to 1/1 in a
//! datagram of its own: `command` = the id, `result` = MAV_RESULT, `progress` = 0,
//! `result_param2` = 0, `target_system` 1, `target_component` 1. The autopilot takes a
//! COMMAND_ACK only from 1/51, in any datagram (it completes no sensor frame), and sends it
//! to the ground-station peer that sent the command (the earliest still waiting for that
//! command id, ≤ 10 s), from its own GCS identity 1/1. Unknown command ids are acknowledged
//! MAV_RESULT_UNSUPPORTED (3). Commands and acks are framed by hand (common.xml layout,
//! CRC_EXTRA of rust-mavlink's generated types): rust-mavlink's typed `MavCmd` cannot hold an
//! id it does not know. Commands the simulator executes:
//! - `MAV_CMD_USER_1` (31010), **payload kick**: `param1` = Δθ̇_l, `param2` = Δφ̇_l, rad/s
//!   (eq. 2 convention, paper frame; added to the swing rates, as a scenario's
//!   `[[disturbance.swing_kicks]]`), `param3..7` = 0 (reserved). ACCEPTED (0); DENIED (2)
//!   when the payload rests on the ground, the plant stopped on a fault, or Δθ̇_l ≠ 0 with
//!   the longitudinal model; FAILED (4) for a non-finite value or |Δ| > 10 rad/s.
//!
//! ## Geodesy
//! Local positions are the paper frame (x north, y west, z up) about the home origin;
//! HIL_GPS carries WGS84 latitude/longitude and MSL altitude converted with [`GeoOrigin`]'s
//! flat-earth (equirectangular) projection, R = 6 371 000 m. The simulator uses it to place
//! a fix and the autopilot to read it back, so the projection's own error (< 0.5 % of the
//! distance from home over a few km) is common to both ends and never appears as a GPS
//! error; its inverse is exact.
//!
//! ## Errors
//! Bytes that are not a MAVLink 2 frame, truncated frames, wrong CRC, payloads longer than
//! the message (extensions included), unknown or unexpected message ids, non-finite or
//! out-of-range values, mismatched names and wrong senders decode to a typed
//! [`HilDecodeError`]; the shells count them (`malformed`) and drop the datagram. Golden
//! frames for every message (pymavlink 2.4.50): `tools/golden/make_golden_frames.py`,
//! checked in `hil_wire/tests/golden.rs`.

pub mod affinity;
pub mod autopilot_codec;
pub mod autopilot_messages;
pub mod constants;
pub mod error;
pub mod frames;
pub mod geo;
pub mod ground_truth;
pub mod px4;
mod raw;
pub mod sensor_codec;
pub mod sensor_frame;
pub mod sensor_messages;
pub mod telemetry;

pub use autopilot_codec::{
    decode_autopilot_datagram, decode_command, ActuatorEncoder, AutopilotMessages,
};
pub use autopilot_messages::{
    ActuatorFrame, AutopilotMessage, CommandAck, CommandLocation, SimCommand,
};
pub use error::HilDecodeError;
pub use geo::GeoOrigin;
pub use ground_truth::{decode_ground_truth, GroundTruth};
pub use px4::{decode_px4_frame, Px4Actuators, Px4Message, Px4StreamDecoder};
pub use sensor_codec::{SensorDecoder, SensorEncoder};
pub use sensor_frame::{
    Baro, Battery, Gps, Imu, Mag, Odometry, OdometrySource, PoseCovariance, SensorFrame, Swing,
};
pub use telemetry::{TelemetryEncoder, TelemetryNameError};
