//! # Commander: arming, flight modes, failsafes, command handling (pure)
//!
//! Inputs: the state estimate (paper frame), link liveness, the navigator's status,
//! typed commands ([`Command`], mirroring COMMAND_LONG / COMMAND_INT) and offboard
//! setpoints ([`OffboardSetpoint`]). Outputs: armed / mode (with the PX4 `custom_mode`
//! encoding of [`modes`]), MAV_STATE, landed state, home, navigator requests, STATUSTEXTs,
//! and one [`CommandOutcome`] per command (COMMAND_ACK result + refusal text).
//! No sockets, clocks or MAVLink crate types: the shell maps wire messages to these.
//!
//! Files: [`modes`] (mode encoding, client name mappings), [`command`] (ids, command and
//! outcome types), [`offboard`] (SET_POSITION_TARGET_LOCAL_NED semantics), [`params`],
//! [`land_detector`], [`takeoff`] (armed on the ground: idle until a setpoint climbs), [`failsafe`] (ground-station loss), [`geofence`] (the geofence
//! breach action, `GF_ACTION`), [`status`] (STATUSTEXT,
//! allocation-free outbox), [`state_machine`] (the commander itself).

pub mod battery_failsafe;
pub mod command;
pub mod failsafe;
pub mod geofence;
pub mod hil_loss;
pub mod land_detector;
pub mod modes;
pub mod offboard;
pub mod params;
pub mod state_machine;
pub mod status;
pub mod takeoff;

pub use command::{mav_cmd, mav_frame, mav_result, Command, CommandCoords, CommandOutcome};
pub use geofence::{GeofenceAction, GeofenceParams};
pub use modes::{FlightMode, Px4Mode};
pub use offboard::OffboardSetpoint;
pub use params::{CommanderParams, GcsLossAction};
pub use state_machine::{
    landed_state, mav_state, Commander, CommanderInputs, CommanderOutputs, Failsafe,
};
pub use status::{severity, Outbox, StatusText};
