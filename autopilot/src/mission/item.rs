//! # A typed mission item (MISSION_ITEM_INT) and its validation
//!
//! Input: the fields of one MISSION_ITEM_INT, as the MAVLink shell decodes them (the
//! deprecated float MISSION_ITEM is converted by the shell: lat/lon × 1e7, rounded).
//! Output: a [`MissionItem`] and, from [`MissionItem::validate`], the `MAV_MISSION_RESULT`
//! that a MISSION_ACK must carry when the item cannot be flown.
//!
//! Supported commands, per `MAV_MISSION_TYPE` (an item of one type is refused in another):
//! - MISSION: NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF
//!   (positions in GLOBAL / GLOBAL_RELATIVE_ALT and their _INT twins: QGC sends frame 3
//!   inside MISSION_ITEM_INT, MAVSDK frame 6; the int/float distinction is the message's,
//!   not the frame's), NAV_RETURN_TO_LAUNCH, DO_CHANGE_SPEED and DO_JUMP (param1 target
//!   item, param2 repeat count ≥ 0, both integers; any frame: they carry no position);
//! - FENCE: NAV_FENCE_POLYGON_VERTEX_INCLUSION / _EXCLUSION (param1 vertex count ≥ 3,
//!   param2 inclusion group ≥ 0 for inclusion), NAV_FENCE_CIRCLE_INCLUSION / _EXCLUSION
//!   (param1 radius > 0 m, param2 inclusion group); the altitude is not used (PX4: the
//!   vertical limit is `GF_MAX_VER_DIST`). NAV_FENCE_RETURN_POINT is refused (only ArduPlane
//!   flies it). How the vertices of one polygon hang together is checked over the whole
//!   plan ([`crate::mission::fence::validate_plan`]);
//! - RALLY: NAV_RALLY_POINT (a position; z its altitude).
//!
//! x/y are latitude/longitude × 1e7; z is altitude in m (AMSL or relative to home, per
//! frame). Mission item 0 is an ordinary item (PX4 style).

use crate::commander::command::{mav_cmd, mav_frame, INT_COORD_UNUSED};
use serde::{Deserialize, Serialize};

/// `MAV_MISSION_RESULT` values (common.xml) for MISSION_ACK.type.
pub mod mav_mission_result {
    /// Accepted.
    pub const ACCEPTED: u8 = 0;
    /// Generic error.
    pub const ERROR: u8 = 1;
    /// Coordinate frame not supported.
    pub const UNSUPPORTED_FRAME: u8 = 2;
    /// Command / mission type not supported.
    pub const UNSUPPORTED: u8 = 3;
    /// Mission too long for the store.
    pub const NO_SPACE: u8 = 4;
    /// A parameter is invalid.
    pub const INVALID: u8 = 5;
    /// param1 invalid.
    pub const INVALID_PARAM1: u8 = 6;
    /// param2 invalid.
    pub const INVALID_PARAM2: u8 = 7;
    /// param3 invalid.
    pub const INVALID_PARAM3: u8 = 8;
    /// param4 invalid.
    pub const INVALID_PARAM4: u8 = 9;
    /// x / latitude invalid.
    pub const INVALID_PARAM5_X: u8 = 10;
    /// y / longitude invalid.
    pub const INVALID_PARAM6_Y: u8 = 11;
    /// z / altitude invalid.
    pub const INVALID_PARAM7: u8 = 12;
    /// Item received out of sequence.
    pub const INVALID_SEQUENCE: u8 = 13;
    /// Not accepting mission commands from this partner (busy with another).
    pub const DENIED: u8 = 14;
    /// The operation was cancelled (timeout, or by the partner).
    pub const OPERATION_CANCELLED: u8 = 15;
}

/// `MAV_MISSION_TYPE` values (common.xml).
pub mod mav_mission_type {
    /// Flight plan.
    pub const MISSION: u8 = 0;
    /// Geofence (inclusion / exclusion polygons and circles).
    pub const FENCE: u8 = 1;
    /// Rally (safe return) points.
    pub const RALLY: u8 = 2;
    /// All types (MISSION_CLEAR_ALL only).
    pub const ALL: u8 = 255;
}

/// One mission item, field for field as MISSION_ITEM_INT.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MissionItem {
    /// Sequence number (0-based; item 0 is an ordinary item).
    pub seq: u16,
    /// `MAV_FRAME` of x/y/z.
    pub frame: u8,
    /// `MAV_CMD` id.
    pub command: u16,
    /// 1 if this is the current item (MAVSDK marks exactly one on upload).
    pub current: u8,
    /// 1: continue to the next item when done; 0: wait there.
    pub autocontinue: u8,
    /// param1 (hold time s for waypoints, loiter time s).
    pub param1: f32,
    /// param2 (acceptance radius m for waypoints; speed m/s for DO_CHANGE_SPEED).
    pub param2: f32,
    /// param3.
    pub param3: f32,
    /// param4 (yaw, deg, NaN = keep).
    pub param4: f32,
    /// Latitude × 1e7 (INT32_MAX = not given).
    pub x: i32,
    /// Longitude × 1e7 (INT32_MAX = not given).
    pub y: i32,
    /// Altitude, m (AMSL or relative to home, per `frame`).
    pub z: f32,
    /// `MAV_MISSION_TYPE`.
    pub mission_type: u8,
}

/// True for the commands this navigator flies.
pub fn is_supported_command(command: u16) -> bool {
    matches!(
        command,
        mav_cmd::NAV_WAYPOINT
            | mav_cmd::NAV_LOITER_UNLIM
            | mav_cmd::NAV_LOITER_TIME
            | mav_cmd::NAV_RETURN_TO_LAUNCH
            | mav_cmd::NAV_LAND
            | mav_cmd::NAV_TAKEOFF
            | mav_cmd::DO_CHANGE_SPEED
            | mav_cmd::DO_JUMP
    )
}

/// True for the fence commands the geofence enforces.
pub fn is_fence_command(command: u16) -> bool {
    matches!(
        command,
        mav_cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | mav_cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION
            | mav_cmd::NAV_FENCE_CIRCLE_INCLUSION
            | mav_cmd::NAV_FENCE_CIRCLE_EXCLUSION
    )
}

/// A non-negative integer parameter (jump target, repeat count, vertex count, group).
fn whole(v: f32) -> Option<u16> {
    (v.is_finite() && v >= 0.0 && v <= f32::from(u16::MAX) && v.fract() == 0.0).then_some(v as u16)
}

fn global_frame(frame: u8) -> bool {
    matches!(
        frame,
        mav_frame::GLOBAL
            | mav_frame::GLOBAL_INT
            | mav_frame::GLOBAL_RELATIVE_ALT
            | mav_frame::GLOBAL_RELATIVE_ALT_INT
    )
}

/// A required latitude/longitude: given and within ±90° / ±180°.
fn check_lat_lon(x: i32, y: i32) -> Result<(), u8> {
    use mav_mission_result as r;
    if x == INT_COORD_UNUSED || x.unsigned_abs() > 900_000_000 {
        return Err(r::INVALID_PARAM5_X);
    }
    if y == INT_COORD_UNUSED || y.unsigned_abs() > 1_800_000_000 {
        return Err(r::INVALID_PARAM6_Y);
    }
    Ok(())
}

/// True for commands whose x/y/z are a position.
pub fn has_location(command: u16) -> bool {
    matches!(
        command,
        mav_cmd::NAV_WAYPOINT
            | mav_cmd::NAV_LOITER_UNLIM
            | mav_cmd::NAV_LOITER_TIME
            | mav_cmd::NAV_LAND
            | mav_cmd::NAV_TAKEOFF
    )
}

impl MissionItem {
    /// The item's lat/lon in int 1e7 degrees, `None` if not given (INT32_MAX, or 0/0 for
    /// takeoff and land, which then act "here").
    pub fn lat_lon_e7(&self) -> Option<(i32, i32)> {
        if self.x == INT_COORD_UNUSED || self.y == INT_COORD_UNUSED {
            return None;
        }
        let here_ok = matches!(self.command, mav_cmd::NAV_TAKEOFF | mav_cmd::NAV_LAND);
        if here_ok && self.x == 0 && self.y == 0 {
            return None;
        }
        Some((self.x, self.y))
    }

    /// Check the item can be used as an item of its `mission_type`; `Err(MAV_MISSION_RESULT)`
    /// otherwise.
    pub fn validate(&self) -> Result<(), u8> {
        match self.mission_type {
            mav_mission_type::MISSION => self.validate_mission(),
            mav_mission_type::FENCE => self.validate_fence(),
            mav_mission_type::RALLY => self.validate_rally(),
            _ => Err(mav_mission_result::UNSUPPORTED),
        }
    }

    fn validate_fence(&self) -> Result<(), u8> {
        use mav_mission_result as r;
        if !is_fence_command(self.command) {
            return Err(r::UNSUPPORTED);
        }
        if !global_frame(self.frame) {
            return Err(r::UNSUPPORTED_FRAME);
        }
        check_lat_lon(self.x, self.y)?;
        let inclusion = matches!(
            self.command,
            mav_cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION | mav_cmd::NAV_FENCE_CIRCLE_INCLUSION
        );
        match self.command {
            mav_cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | mav_cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
                if whole(self.param1).is_none_or(|n| n < 3) {
                    return Err(r::INVALID_PARAM1);
                }
            }
            _ => {
                if !(self.param1.is_finite() && self.param1 > 0.0) {
                    return Err(r::INVALID_PARAM1);
                }
            }
        }
        // The inclusion group: an integer ≥ 0 (NaN: group 0); exclusions have none.
        if inclusion && !self.param2.is_nan() && whole(self.param2).is_none() {
            return Err(r::INVALID_PARAM2);
        }
        Ok(())
    }

    fn validate_rally(&self) -> Result<(), u8> {
        use mav_mission_result as r;
        if self.command != mav_cmd::NAV_RALLY_POINT {
            return Err(r::UNSUPPORTED);
        }
        if !global_frame(self.frame) {
            return Err(r::UNSUPPORTED_FRAME);
        }
        check_lat_lon(self.x, self.y)?;
        if !self.z.is_finite() {
            return Err(r::INVALID_PARAM7);
        }
        Ok(())
    }

    /// The inclusion group of a fence inclusion item (param2; NaN = 0).
    pub fn inclusion_group(&self) -> u16 {
        whole(self.param2).unwrap_or(0)
    }

    /// DO_JUMP's (target item, repeat count), if this is a valid DO_JUMP.
    pub fn jump(&self) -> Option<(u16, u16)> {
        if self.command != mav_cmd::DO_JUMP {
            return None;
        }
        Some((whole(self.param1)?, whole(self.param2)?))
    }

    fn validate_mission(&self) -> Result<(), u8> {
        use mav_mission_result as r;
        if !is_supported_command(self.command) {
            return Err(r::UNSUPPORTED);
        }
        if has_location(self.command) {
            let frame_ok = matches!(
                self.frame,
                mav_frame::GLOBAL
                    | mav_frame::GLOBAL_INT
                    | mav_frame::GLOBAL_RELATIVE_ALT
                    | mav_frame::GLOBAL_RELATIVE_ALT_INT
            );
            if !frame_ok {
                return Err(r::UNSUPPORTED_FRAME);
            }
            let optional_xy = matches!(self.command, mav_cmd::NAV_TAKEOFF | mav_cmd::NAV_LAND);
            let unset = self.x == INT_COORD_UNUSED || self.y == INT_COORD_UNUSED;
            if unset && !optional_xy {
                return Err(if self.x == INT_COORD_UNUSED {
                    r::INVALID_PARAM5_X
                } else {
                    r::INVALID_PARAM6_Y
                });
            }
            if !unset {
                if self.x.unsigned_abs() > 900_000_000 {
                    return Err(r::INVALID_PARAM5_X);
                }
                if self.y.unsigned_abs() > 1_800_000_000 {
                    return Err(r::INVALID_PARAM6_Y);
                }
            }
            // Land may leave the altitude to the ground; everything else needs one.
            if !self.z.is_finite() && self.command != mav_cmd::NAV_LAND {
                return Err(r::INVALID_PARAM7);
            }
        }
        match self.command {
            mav_cmd::NAV_WAYPOINT => {
                if self.param1 < 0.0 || self.param1.is_infinite() {
                    return Err(r::INVALID_PARAM1);
                }
                if self.param2 < 0.0 || self.param2.is_infinite() {
                    return Err(r::INVALID_PARAM2);
                }
            }
            mav_cmd::NAV_LOITER_TIME if !(self.param1.is_finite() && self.param1 >= 0.0) => {
                return Err(r::INVALID_PARAM1);
            }
            mav_cmd::DO_JUMP => {
                if whole(self.param1).is_none() {
                    return Err(r::INVALID_PARAM1);
                }
                if whole(self.param2).is_none() {
                    return Err(r::INVALID_PARAM2);
                }
            }
            mav_cmd::DO_CHANGE_SPEED => {
                let t = self.param1;
                if !(t.is_nan() || t == 0.0 || t == 1.0 || t == 2.0 || t == 3.0) {
                    return Err(r::INVALID_PARAM1);
                }
                let v = self.param2;
                if !(v == -1.0 || v == -2.0 || (v.is_finite() && v > 0.0)) {
                    return Err(r::INVALID_PARAM2);
                }
            }
            _ => {}
        }
        Ok(())
    }
}

/// Check a whole plan of `mission_type` whose items each validated: DO_JUMP targets exist
/// and are not the jump itself (MISSION); the vertices of each polygon come together, as
/// many as they announce, and the polygon is simple (FENCE). `Err((seq, MAV_MISSION_RESULT))`
/// names the first offending item.
pub fn validate_plan(items: &[MissionItem], mission_type: u8) -> Result<(), (u16, u8)> {
    match mission_type {
        mav_mission_type::MISSION => {
            for (i, it) in items.iter().enumerate() {
                if let Some((target, _)) = it.jump() {
                    if usize::from(target) >= items.len() || usize::from(target) == i {
                        return Err((i as u16, mav_mission_result::INVALID_PARAM1));
                    }
                }
            }
            Ok(())
        }
        mav_mission_type::FENCE => super::fence::validate_plan(items),
        _ => Ok(()),
    }
}
