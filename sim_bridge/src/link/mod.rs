//! # The simulator's MAVLink HIL link (shell side of the lockstep exchange)
//!
//! The wire protocol — messages, frame conversions, geodesy, codec, constants, CPU
//! pinning — is the `hil_wire` crate, shared with the autopilot; its crate docs are the
//! specification of the link. Here only the simulator's side of it:
//! - [`frame`]: sensor readings → the typed [`hil_wire::SensorFrame`] (pure; also used by the
//!   in-process runner, so both feed the autopilot the same groups);
//! - [`socket`]: the UDP socket and the peer (no `udpin`), decoding with
//!   [`hil_wire::decode_autopilot_datagram`];
//! - [`truth_udp`]: the optional truth stream for live viewers (`--truth-udp`), a side
//!   channel that never touches the HIL link.
//!
//! The pacing/resend logic is the pure state machine [`crate::lockstep`]; commands are
//! executed by [`crate::command`].

pub mod frame;
pub mod socket;
pub mod truth_udp;
