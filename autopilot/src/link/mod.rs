//! # The autopilot's MAVLink links (shell)
//!
//! HIL link to the simulator (the rest of the crate sees only its typed structs):
//! - [`hil`]: the pure codec, bytes → [`hil::SensorFrame`] (paper frames, via
//!   [`crate::frames`]), [`hil::ActuatorFrame`] / heartbeat → bytes; typed errors, no panics.
//! - [`hil_sync`]: following the simulator's clock: step once per new frame, answer repeats
//!   without stepping, reset when time goes backwards (pure).
//! - [`hil_session`]: sensor frame in → actuator frame out around the bare control core, with
//!   the setpoint source (`--hold-at-start`, a scenario profile, or disarmed) (pure). The
//!   binary now drives [`crate::vehicle::Vehicle`] (commander, navigator, GCS services) with
//!   [`hil_sync`] directly; this commander-less session stays for its tests.
//! - [`hil_socket`]: the blocking UDP socket (no rust-mavlink `udpin`, `DESIGN.md`).
//! - [`affinity`]: `--cpu`, pinning the process to the simulator's CPU (lockstep speed).
//!
//! ## HIL wire protocol (summary; the specification is `sim_bridge::link`)
//! UDP, MAVLink 2, common dialect. Simulator = system 1 / component 51 on 127.0.0.1:4560;
//! autopilot = system 1 / component 1 on an ephemeral port, speaking first with HEARTBEAT
//! (wall clock: 10 Hz until frames arrive, then 1 Hz). Exchange k carries
//! `time_usec = k × 4000` µs (250 Hz default).
//! - sim → autopilot, one datagram per exchange: ODOMETRY (when the state is due:
//!   LOCAL_NED position, FRD→NED quaternion, NED velocity with `child_frame_id =
//!   LOCAL_NED` — BODY_FRD velocities are also accepted and rotated — FRD body rates, all
//!   float32), DEBUG_VECT `"SWING"` (x = θ_l, y = φ_l rad, paper eq. 2 convention, 100 Hz),
//!   then HIL_SENSOR (FRD specific force and gyro, `fields_updated` 0x3F, bit 31 on frame 0)
//!   which closes the frame.
//! - autopilot → sim: one HIL_ACTUATOR_CONTROLS per frame, `time_usec` of the answered
//!   frame, `controls[0..4]` rotor commands 0..1 (1 front, 2 right, 3 back, 4 left), `mode`
//!   HIL_ENABLED | SAFETY_ARMED when armed, `flags` = LOCKSTEP.

pub mod affinity;
pub mod gcs_codec;
pub mod gcs_socket;
pub mod hil;
pub mod hil_session;
pub mod hil_socket;
pub mod hil_sync;
