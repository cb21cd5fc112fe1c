//! # The autopilot's MAVLink links (shell)
//!
//! HIL link to the simulator. The wire protocol — messages, frame conversions, geodesy,
//! codec, constants, CPU pinning — is the `hil_wire` crate, shared with the simulator; its
//! crate docs are the specification of the link. Here only what the autopilot does with it:
//! - [`hil_sync`]: following the simulator's clock: step once per new frame, answer repeats
//!   without stepping, reset when time goes backwards (pure).
//! - [`hil_session`]: sensor frame in → actuator frame out around the bare control core, with
//!   the setpoint source (`--hold-at-start`, a scenario profile, or disarmed) (pure). The
//!   binary now drives [`crate::vehicle::Vehicle`] (commander, navigator, GCS services) with
//!   [`hil_sync`] directly; this commander-less session stays for its tests.
//! - [`hil_socket`]: the blocking UDP socket (no rust-mavlink `udpin`, `DESIGN.md`), decoding
//!   with [`hil_wire::SensorDecoder`] and pinning with `hil_wire::affinity`.
//!
//! Ground-station links: [`gcs_codec`] (pure: bytes ↔ typed messages), [`gcs_socket`] (the
//! tokio UDP endpoints, peer table and TCP server), [`gcs_io`] (the thread that runs them,
//! with bounded queues to and from the control loop).

pub mod gcs_codec;
pub mod gcs_io;
pub mod gcs_peers;
pub mod gcs_socket;
pub mod hil_session;
pub mod hil_socket;
pub mod hil_sync;
pub mod signing;
pub mod signing_store;
