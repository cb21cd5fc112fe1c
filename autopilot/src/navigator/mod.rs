//! # Navigator: missions and flight tasks → swing-friendly position setpoints (pure)
//!
//! Inputs: the commander's requests (mode edges, reposition, speed), armed/landed, the
//! state estimate (paper frame x north, y west, z up; SI), home, offboard setpoints and the
//! stored mission (lat/lon int 1e7 deg). Outputs: a [`crate::types::PositionSetpoint`]
//! (position, velocity, acceleration, yaw) per tick, MISSION_ITEM_REACHED / MISSION_CURRENT
//! events and a [`NavStatus`] for the commander.
//!
//! Files: [`geo`] (flat-earth projection), [`request`] (commander ↔ navigator types),
//! [`trajectory`] (minimum-jerk, acceleration-limited references for the slung load),
//! [`params`], [`state_machine`] (the navigator itself).

pub mod geo;
pub mod params;
pub mod request;
pub mod state_machine;
pub mod trajectory;

pub use geo::GeoOrigin;
pub use params::NavigatorParams;
pub use request::{mission_state, HoldTarget, NavRequest, NavStatus, SpeedRequest};
pub use state_machine::{NavInputs, NavOutputs, Navigator};
pub use trajectory::{Limits, RefState, Trajectory};
