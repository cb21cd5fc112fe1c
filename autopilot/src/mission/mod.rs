//! # Missions: typed items, the stored mission, and the MAVLink mission protocol (pure)
//!
//! Inputs: mission-protocol messages ([`MissionMsg`]) with the sim-clock time and the
//! sender ([`PeerId`]). Outputs: the replies to send ([`MissionReply`]) and the
//! [`MissionStore`] the navigator flies. Positions stay geodetic here (lat/lon int 1e7 deg,
//! altitude m); the navigator converts them to the local paper frame.
//!
//! Files: [`item`] (MISSION_ITEM_INT as a struct, validation → `MAV_MISSION_RESULT`),
//! [`store`] (a stored plan: one each for the mission, the fence and the rally points),
//! [`protocol`] (upload/download state machine), [`fence`] (the FENCE plan as local
//! geometry and the breach test).

pub mod fence;
pub mod item;
pub mod protocol;
pub mod store;

pub use fence::{FenceLimits, FenceViolation, Geofence};
pub use item::{mav_mission_result, mav_mission_type, validate_plan, MissionItem};
pub use protocol::{
    MissionMsg, MissionProtocol, MissionProtocolParams, MissionReplies, MissionReply, PeerId,
};
pub use store::{MissionLoadError, MissionStore};
