//! # The simulator's MAVLink HIL link (shell side of the lockstep exchange)
//!
//! - [`frames`]: the paper ↔ NED/FRD conversions (the simulator's only conversion point).
//! - [`hil`]: the pure codec: typed [`hil::SensorFrame`] → MAVLink 2 bytes, bytes →
//!   [`hil::AutopilotMessage`] (incl. forwarded commands, [`hil::SimCommand`]), and
//!   [`hil::CommandAck`] → COMMAND_ACK; never panics on bad input ([`hil::HilDecodeError`]).
//! - [`socket`]: the UDP shell that owns the socket and the peer (no `udpin`).
//! - [`affinity`]: `--cpu`, pinning the lockstep pair to one CPU.
//!
//! The pacing/resend logic is the pure state machine [`crate::lockstep`].
//!
//! ## Wire protocol (HIL link v1; this is the one place it is specified)
//!
//! **Transport.** UDP. The simulator binds `127.0.0.1:4560` (`--bind`); the autopilot binds
//! an ephemeral port (or `--hil-bind`) and talks to `--sim 127.0.0.1:4560`. MAVLink 2 only,
//! unsigned, common dialect. The autopilot speaks first: it sends HEARTBEAT (wall clock:
//! 10 Hz while no frames arrive, 1 Hz while they do), and the simulator takes the address of
//! the latest valid HEARTBEAT from system 1 / component 1 as its peer (so a simulator started
//! or restarted after the autopilot finds it within 0.1 s, and a restarted autopilot is found
//! by its first heartbeat); HIL_ACTUATOR_CONTROLS from any other address are dropped
//! (counted `foreign`).
//!
//! **Identities.** Simulator: system 1, component 51 ([`hil::SIM_SYSTEM_ID`],
//! [`hil::SIM_COMPONENT_ID`]; a user component id, so it never collides with the autopilot's
//! MAV_COMP_ID_AUTOPILOT1 on the same vehicle). Autopilot: system 1, component 1. Each sender
//! increments its MAVLink `seq` per message.
//!
//! **Clock and frame counter.** Exchange k (k = 0, 1, 2, …) carries
//! `time_usec = k × exchange period` (default 4000 µs = 4 physics substeps of 1 ms, 250 Hz).
//! `time_usec` is the frame counter: the simulation clock, starting at 0 on every (re)start.
//! Frame 0 sets HIL_SENSOR_UPDATED_RESET (bit 31) in `fields_updated`.
//!
//! **Simulator → autopilot**, one datagram per exchange, messages in this order:
//! 1. `ODOMETRY` (#331), when a state sample is due: the vehicle state the paper assumes
//!    measured (motion-capture-like). `frame_id = MAV_FRAME_LOCAL_NED`,
//!    `child_frame_id = MAV_FRAME_LOCAL_NED` (the velocity is NED, see below), `x, y, z`
//!    position NED m, `q` attitude FRD → NED [w, x, y, z], `vx, vy, vz` NED m/s,
//!    `rollspeed, pitchspeed, yawspeed` body FRD rad/s, `pose_covariance[0]` and
//!    `velocity_covariance[0]` = NaN (unknown, per the message definition).
//!    Why ODOMETRY and not HIL_STATE_QUATERNION: the latter quantises velocity to int16 cm/s,
//!    position to 1e-7° (≈ 1.1 cm) and mm altitude and needs a geodetic origin; ODOMETRY is all
//!    float32 in a local frame (≈ 1e-7 relative), which is what keeps SITL and in-process runs
//!    equal to float32 precision; PX4 takes the same message from motion capture. Why
//!    `child_frame_id = LOCAL_NED`: ODOMETRY expresses the velocity in `child_frame_id`, and
//!    sending it in NED avoids a float32 rotation; the autopilot also accepts
//!    `MAV_FRAME_BODY_FRD` (velocity in body FRD, rotated by `q`) from other simulators.
//!    HIL_STATE_QUATERNION is not sent.
//! 2. `DEBUG_VECT` (#250) named `"SWING"`, when a swing sample is due (100 Hz by default): the
//!    measured cable swing angles in the paper's eq. 2 convention (not frame-converted):
//!    `x = θ_l` rad (lateral), `y = φ_l` rad (longitudinal), `z = 0` (reserved),
//!    `time_usec` = the frame's.
//! 3. `HIL_SENSOR` (#107), always, last: it closes the frame. `xacc, yacc, zacc` specific force
//!    FRD m/s² (−9.81 on z at rest), `xgyro, ygyro, zgyro` FRD rad/s, other fields 0;
//!    `fields_updated` = 0b111 (accel) | 0b111000 (gyro) when an IMU sample is present, plus
//!    bit 31 on frame 0. No magnetometer or baro groups are filled.
//!
//! A receiver collects ODOMETRY and DEBUG_VECT with the frame's `time_usec` and emits the
//! frame when HIL_SENSOR with that `time_usec` arrives; so the messages may also come in
//! separate datagrams, in this order.
//!
//! **Autopilot → simulator**: exactly one `HIL_ACTUATOR_CONTROLS` (#93) per sensor frame
//! (a repeated frame is answered again with the same command, not re-stepped):
//! `time_usec` = the answered frame's `time_usec`; `controls[0..4]` = normalised rotor
//! commands 0..1, rotor 1 front, 2 right, 3 back, 4 left (body "+" layout);
//! `controls[4..16]` = 0; `mode` = MAV_MODE_FLAG_HIL_ENABLED | MAV_MODE_FLAG_SAFETY_ARMED
//! (when armed); `flags` bit 0 = HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP. The simulator clamps
//! commands to 0..1, applies zero thrust while not armed, and rejects non-finite commands.
//! Plus `HEARTBEAT` (#0), 10 Hz / 1 Hz wall clock (above): MAV_TYPE_QUADROTOR,
//! MAV_AUTOPILOT_PX4, `base_mode` with HIL_ENABLED | CUSTOM_MODE_ENABLED (| SAFETY_ARMED).
//! Plus, any time, forwarded ground-station `COMMAND_LONG` (#76) / `COMMAND_INT` (#75)
//! (next paragraph).
//!
//! **Commands (ground station → simulator, forwarded by the autopilot).** A ground station
//! addresses the simulator as system 1 / component 51 on the autopilot's ground-station
//! link (standard MAVLink routing, as PX4's mavlink module forwards to other components).
//! The autopilot forwards every COMMAND_LONG / COMMAND_INT with target_component = 51
//! (target_system 1 or 0) on the HIL link, re-encoded from itself (system 1 / component 1,
//! its own `seq`), all 7 params and the command id unchanged; a broadcast (component 0) is
//! not forwarded. The simulator accepts commands only from its peer (others: `foreign`),
//! executes them between two physics steps ([`crate::command`]) and answers each one
//! addressed to it (target_system ∈ {0, 1}, target_component ∈ {0, 51}) with a
//! `COMMAND_ACK` (#77) from 1/51 to 1/1 in a datagram of its own: `command` = the id,
//! `result` = MAV_RESULT, `progress` = 0, `result_param2` = 0, `target_system` 1,
//! `target_component` 1. The autopilot takes a COMMAND_ACK only from 1/51, in any datagram
//! (it completes no sensor frame), and sends it to the ground-station peer that sent the
//! command (the earliest still waiting for that command id, ≤ 10 s), from its own GCS
//! identity 1/1. Unknown command ids are acknowledged MAV_RESULT_UNSUPPORTED (3).
//! Commands the simulator executes:
//! - `MAV_CMD_USER_1` (31010), **payload kick**: `param1` = Δθ̇_l, `param2` = Δφ̇_l, rad/s
//!   (eq. 2 convention, paper frame; added to the swing rates, as a scenario's
//!   `[[disturbance.swing_kicks]]`), `param3..7` = 0 (reserved). ACCEPTED (0); DENIED (2)
//!   when the payload rests on the ground, the plant stopped on a fault, or Δθ̇_l ≠ 0 with
//!   the longitudinal model; FAILED (4) for a non-finite value or |Δ| > 10 rad/s.
//!
//! **Errors.** Bytes that are not a MAVLink 2 frame, truncated frames, wrong CRC, unknown or
//! unexpected message ids, non-finite values and mismatched names decode to a typed error;
//! the shells count them (`malformed`) and drop the datagram. Golden frames for every message:
//! `tools/golden/make_golden_frames.py` (pymavlink), checked in `tests/hil_codec.rs`.

pub mod affinity;
pub mod frames;
pub mod hil;
pub mod socket;
