//! # plan — mission plans in the ground stations' file formats
//!
//! A neutral [`Plan`] (a list of MAVLink mission items plus home, geofence and rally points)
//! with readers and writers for:
//! - [`qgc_plan`]: QGroundControl's `.plan` JSON (`fileType` "Plan", version 1, mission v2 with
//!   `SimpleItem`s whose `params` array holds param1..4 then lat, lon, alt).
//! - [`wpl`]: the `QGC WPL 110` text format that MAVProxy and pymavlink's `mavwp` read and write.
//!
//! Inputs: file text. Outputs: [`Plan`], or a [`PlanError`] naming the line (WPL) or the JSON
//! field path (`.plan`) on bad input; never a panic.
//!
//! Units and frames: latitude and longitude in degrees (WGS-84), altitude in metres, in the
//! item's MAVLink `MAV_FRAME` (3 = `GLOBAL_RELATIVE_ALT`: metres above home, what our shipped
//! plans use; 0 = `GLOBAL`: metres AMSL). Home altitude is AMSL.
//!
//! Sequence numbers: item `i` of [`Plan::items`] is MAVLink mission sequence `i` — item 0 is an
//! ordinary item, PX4 style (see DESIGN.md). The WPL format (ArduPilot style) keeps home in row 0;
//! [`wpl`] documents how the two map onto each other.
//!
//! Values MAVLink allows to be NaN (param1..4, e.g. yaw = NaN "keep current heading") are kept
//! as NaN; coordinates and altitudes must be finite, and in global frames latitude must lie in
//! [-90, 90] and longitude in [-180, 180].

pub mod qgc_plan;
pub mod wpl;

use std::path::Path;

use serde::{Deserialize, Serialize};

/// `MAV_CMD_NAV_WAYPOINT`.
pub const MAV_CMD_NAV_WAYPOINT: u16 = 16;
/// `MAV_CMD_NAV_LOITER_TIME`.
pub const MAV_CMD_NAV_LOITER_TIME: u16 = 19;
/// `MAV_CMD_NAV_RETURN_TO_LAUNCH`.
pub const MAV_CMD_NAV_RETURN_TO_LAUNCH: u16 = 20;
/// `MAV_CMD_NAV_LAND`.
pub const MAV_CMD_NAV_LAND: u16 = 21;
/// `MAV_CMD_NAV_TAKEOFF`.
pub const MAV_CMD_NAV_TAKEOFF: u16 = 22;
/// `MAV_CMD_DO_JUMP` (param1 = target item, param2 = repeat count). In a [`Plan`] param1 is
/// the target's index in [`Plan::items`]; each file format converts to its own numbering.
pub const MAV_CMD_DO_JUMP: u16 = 177;
/// `MAV_FRAME_GLOBAL` (altitude AMSL).
pub const MAV_FRAME_GLOBAL: u8 = 0;
/// `MAV_FRAME_MISSION` (params are not a position).
pub const MAV_FRAME_MISSION: u8 = 2;
/// `MAV_FRAME_GLOBAL_RELATIVE_ALT` (altitude above home).
pub const MAV_FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;

/// Default `mission.cruiseSpeed` written to `.plan` files (m/s), QGroundControl's default.
pub const DEFAULT_CRUISE_SPEED_M_S: f64 = 15.0;
/// Default `mission.hoverSpeed` written to `.plan` files (m/s), QGroundControl's default.
pub const DEFAULT_HOVER_SPEED_M_S: f64 = 5.0;
/// Default `mission.firmwareType`: `MAV_AUTOPILOT_PX4` (our vehicle's identity).
pub const DEFAULT_FIRMWARE_TYPE: u8 = 12;
/// Default `mission.vehicleType`: `MAV_TYPE_QUADROTOR`.
pub const DEFAULT_VEHICLE_TYPE: u8 = 2;

/// One MAVLink mission item (the fields of `MISSION_ITEM_INT`, coordinates in degrees).
///
/// Equality treats NaN params as equal to NaN (a NaN param is a meaningful MAVLink value).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct PlanItem {
    /// `MAV_FRAME` of x/y/z. Default 3 (`GLOBAL_RELATIVE_ALT`).
    pub frame: u8,
    /// `MAV_CMD`. Default 16 (`NAV_WAYPOINT`).
    pub command: u16,
    /// Whether this is the current item (WPL `CURRENT_WP`; not stored in `.plan`). Default false.
    pub current: bool,
    /// Continue to the next item when this one completes. Default true.
    pub autocontinue: bool,
    /// Command parameter 1 (meaning per `MAV_CMD`, e.g. hold time in s for `NAV_WAYPOINT`).
    pub param1: f32,
    /// Command parameter 2 (e.g. acceptance radius in m for `NAV_WAYPOINT`).
    pub param2: f32,
    /// Command parameter 3.
    pub param3: f32,
    /// Command parameter 4 (e.g. yaw in degrees; NaN = keep current heading).
    pub param4: f32,
    /// x: latitude in degrees for global frames (param5 otherwise).
    pub x_lat_deg: f64,
    /// y: longitude in degrees for global frames (param6 otherwise).
    pub y_lon_deg: f64,
    /// z: altitude in metres in `frame` (param7 otherwise).
    pub z_m: f32,
}

impl Default for PlanItem {
    fn default() -> Self {
        Self {
            frame: MAV_FRAME_GLOBAL_RELATIVE_ALT,
            command: MAV_CMD_NAV_WAYPOINT,
            current: false,
            autocontinue: true,
            param1: 0.0,
            param2: 0.0,
            param3: 0.0,
            param4: 0.0,
            x_lat_deg: 0.0,
            y_lon_deg: 0.0,
            z_m: 0.0,
        }
    }
}

fn same_f32(a: f32, b: f32) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()) || a == b
}

impl PartialEq for PlanItem {
    fn eq(&self, other: &Self) -> bool {
        self.frame == other.frame
            && self.command == other.command
            && self.current == other.current
            && self.autocontinue == other.autocontinue
            && same_f32(self.param1, other.param1)
            && same_f32(self.param2, other.param2)
            && same_f32(self.param3, other.param3)
            && same_f32(self.param4, other.param4)
            && self.x_lat_deg == other.x_lat_deg
            && self.y_lon_deg == other.y_lon_deg
            && self.z_m == other.z_m
    }
}

impl PlanItem {
    /// A global-frame item at (lat, lon) and `rel_alt_m` above home.
    pub fn global_rel(command: u16, lat_deg: f64, lon_deg: f64, rel_alt_m: f32) -> Self {
        Self {
            command,
            x_lat_deg: lat_deg,
            y_lon_deg: lon_deg,
            z_m: rel_alt_m,
            ..Self::default()
        }
    }

    /// Latitude in 1e-7 degrees, as `MISSION_ITEM_INT.x` carries it.
    pub fn x_e7(&self) -> i32 {
        deg_to_e7(self.x_lat_deg)
    }

    /// Longitude in 1e-7 degrees, as `MISSION_ITEM_INT.y` carries it.
    pub fn y_e7(&self) -> i32 {
        deg_to_e7(self.y_lon_deg)
    }

    /// Check the item's numbers; the message names the offending field.
    pub fn check(&self) -> Result<(), String> {
        for (name, v) in [
            ("param1", self.param1),
            ("param2", self.param2),
            ("param3", self.param3),
            ("param4", self.param4),
        ] {
            if v.is_infinite() {
                return Err(format!(
                    "{name} is infinite (only NaN or finite values allowed)"
                ));
            }
        }
        if !self.x_lat_deg.is_finite() {
            return Err(format!("x/latitude is not finite ({})", self.x_lat_deg));
        }
        if !self.y_lon_deg.is_finite() {
            return Err(format!("y/longitude is not finite ({})", self.y_lon_deg));
        }
        if !self.z_m.is_finite() {
            return Err(format!("z/altitude is not finite ({})", self.z_m));
        }
        if is_global_frame(self.frame) {
            check_lat_lon(self.x_lat_deg, self.y_lon_deg)?;
        }
        Ok(())
    }
}

/// Degrees to 1e-7 degrees, saturating (callers check range first).
fn deg_to_e7(deg: f64) -> i32 {
    let v = (deg * 1e7).round();
    if v.is_nan() {
        0
    } else {
        v.clamp(i32::MIN as f64, i32::MAX as f64) as i32
    }
}

/// True for the `MAV_FRAME`s whose x/y are latitude/longitude.
pub fn is_global_frame(frame: u8) -> bool {
    // GLOBAL, GLOBAL_RELATIVE_ALT, GLOBAL_INT, GLOBAL_RELATIVE_ALT_INT, GLOBAL_TERRAIN_ALT(_INT).
    matches!(frame, 0 | 3 | 5 | 6 | 10 | 11)
}

fn check_lat_lon(lat: f64, lon: f64) -> Result<(), String> {
    if !(-90.0..=90.0).contains(&lat) {
        return Err(format!("latitude {lat} is outside [-90, 90] degrees"));
    }
    if !(-180.0..=180.0).contains(&lon) {
        return Err(format!("longitude {lon} is outside [-180, 180] degrees"));
    }
    Ok(())
}

/// A geographic position: latitude/longitude in degrees, altitude in metres AMSL.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GeoPoint {
    /// Latitude in degrees, [-90, 90].
    pub lat_deg: f64,
    /// Longitude in degrees, [-180, 180].
    pub lon_deg: f64,
    /// Altitude in metres (AMSL for home; as the file gives it for rally points).
    pub alt_m: f64,
}

impl GeoPoint {
    /// Check finiteness and ranges.
    pub fn check(&self) -> Result<(), String> {
        if !self.lat_deg.is_finite() || !self.lon_deg.is_finite() || !self.alt_m.is_finite() {
            return Err(format!(
                "position ({}, {}, {}) has a non-finite value",
                self.lat_deg, self.lon_deg, self.alt_m
            ));
        }
        check_lat_lon(self.lat_deg, self.lon_deg)
    }
}

/// A circular geofence (QGroundControl `geoFence.circles[]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FenceCircle {
    /// Centre latitude in degrees.
    pub lat_deg: f64,
    /// Centre longitude in degrees.
    pub lon_deg: f64,
    /// Radius in metres (> 0).
    pub radius_m: f64,
    /// true = the vehicle must stay inside, false = must stay outside.
    pub inclusion: bool,
}

/// A polygon geofence (QGroundControl `geoFence.polygons[]`); vertices as (lat, lon) degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FencePolygon {
    /// Vertices (lat_deg, lon_deg), at least 3.
    pub vertices: Vec<(f64, f64)>,
    /// true = the vehicle must stay inside, false = must stay outside.
    pub inclusion: bool,
}

/// The geofence of a plan (only `.plan` files carry one).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GeoFence {
    /// Circular fences.
    pub circles: Vec<FenceCircle>,
    /// Polygon fences.
    pub polygons: Vec<FencePolygon>,
    /// Breach return point (`geoFence.breachReturn`), if given.
    pub breach_return: Option<GeoPoint>,
}

/// A mission plan, independent of file format.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Mission items; index = MAVLink mission sequence (item 0 is an ordinary item).
    pub items: Vec<PlanItem>,
    /// Planned home position (altitude AMSL), if known.
    pub home: Option<GeoPoint>,
    /// Geofence (`.plan` only; dropped when written as WPL).
    pub geofence: GeoFence,
    /// Rally points (`.plan` only; dropped when written as WPL).
    pub rally_points: Vec<GeoPoint>,
    /// `mission.cruiseSpeed` in m/s. Default 15.
    pub cruise_speed_m_s: f64,
    /// `mission.hoverSpeed` in m/s. Default 5.
    pub hover_speed_m_s: f64,
    /// `mission.firmwareType` (`MAV_AUTOPILOT`). Default 12 (PX4).
    pub firmware_type: u8,
    /// `mission.vehicleType` (`MAV_TYPE`). Default 2 (quadrotor).
    pub vehicle_type: u8,
}

impl Default for Plan {
    fn default() -> Self {
        Self {
            items: Vec::new(),
            home: None,
            geofence: GeoFence::default(),
            rally_points: Vec::new(),
            cruise_speed_m_s: DEFAULT_CRUISE_SPEED_M_S,
            hover_speed_m_s: DEFAULT_HOVER_SPEED_M_S,
            firmware_type: DEFAULT_FIRMWARE_TYPE,
            vehicle_type: DEFAULT_VEHICLE_TYPE,
        }
    }
}

/// Which file format a plan file is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanFormat {
    /// QGroundControl `.plan` JSON.
    QgcPlan,
    /// `QGC WPL 110` text.
    Wpl,
}

/// Errors reading or writing plans. Every variant names where the problem is.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A WPL line is malformed (`line` counts from 1, the header is line 1).
    #[error("WPL line {line}: {message}")]
    Wpl {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The `.plan` text is not valid JSON.
    #[error(".plan JSON syntax error at line {line}, column {column}: {message}")]
    JsonSyntax {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A `.plan` field is missing or has the wrong type or value.
    #[error(".plan field `{field}`: {message}")]
    Field {
        /// JSON path of the field, e.g. `mission.items[2].params[4]`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A plan given to a writer is invalid (e.g. a non-finite coordinate).
    #[error("cannot write plan: {what}: {message}")]
    Invalid {
        /// Which part, e.g. `items[3]` or `home`.
        what: String,
        /// What is wrong.
        message: String,
    },
}

impl Plan {
    /// The geofence as MAV_MISSION_TYPE_FENCE items (what QGroundControl uploads): each
    /// polygon as its vertices (NAV_FENCE_POLYGON_VERTEX_INCLUSION / _EXCLUSION, param1 the
    /// vertex count, inclusion group 0), each circle as one NAV_FENCE_CIRCLE_INCLUSION /
    /// _EXCLUSION item (param1 the radius), frame GLOBAL. The breach return point is not
    /// included: only ArduPlane flies one (the vehicle refuses it).
    pub fn fence_items(&self) -> Vec<PlanItem> {
        let item = |command: u16, lat: f64, lon: f64, p1: f32| PlanItem {
            frame: 0,
            command,
            param1: p1,
            x_lat_deg: lat,
            y_lon_deg: lon,
            ..PlanItem::default()
        };
        let mut out = Vec::new();
        for p in &self.geofence.polygons {
            let cmd = if p.inclusion { 5001 } else { 5002 };
            for &(lat, lon) in &p.vertices {
                out.push(item(cmd, lat, lon, p.vertices.len() as f32));
            }
        }
        for c in &self.geofence.circles {
            let cmd = if c.inclusion { 5003 } else { 5004 };
            out.push(item(cmd, c.lat_deg, c.lon_deg, c.radius_m as f32));
        }
        out
    }

    /// The rally points as MAV_MISSION_TYPE_RALLY items (NAV_RALLY_POINT, frame
    /// GLOBAL_RELATIVE_ALT: QGroundControl's rally altitudes are relative to home).
    pub fn rally_items(&self) -> Vec<PlanItem> {
        self.rally_points
            .iter()
            .map(|p| PlanItem::global_rel(5100, p.lat_deg, p.lon_deg, p.alt_m as f32))
            .collect()
    }

    /// Check every item, home, the geofence and rally points; the error names the part.
    pub fn validate(&self) -> Result<(), PlanError> {
        let invalid = |what: String, message: String| PlanError::Invalid { what, message };
        for (i, item) in self.items.iter().enumerate() {
            item.check()
                .map_err(|m| invalid(format!("items[{i}]"), m))?;
            let t = item.param1;
            if item.command == MAV_CMD_DO_JUMP
                && !(t >= 0.0 && t.fract() == 0.0 && (t as usize) < self.items.len())
            {
                return Err(invalid(
                    format!("items[{i}]"),
                    format!("DO_JUMP target {t} is not an item index"),
                ));
            }
        }
        if let Some(h) = &self.home {
            h.check().map_err(|m| invalid("home".into(), m))?;
        }
        for (i, c) in self.geofence.circles.iter().enumerate() {
            check_lat_lon(c.lat_deg, c.lon_deg)
                .and_then(|_| {
                    if c.radius_m.is_finite() && c.radius_m > 0.0 {
                        Ok(())
                    } else {
                        Err(format!("radius {} is not a positive number", c.radius_m))
                    }
                })
                .map_err(|m| invalid(format!("geofence.circles[{i}]"), m))?;
        }
        for (i, p) in self.geofence.polygons.iter().enumerate() {
            for (j, &(lat, lon)) in p.vertices.iter().enumerate() {
                if !lat.is_finite() || !lon.is_finite() {
                    return Err(invalid(
                        format!("geofence.polygons[{i}].vertices[{j}]"),
                        "non-finite coordinate".into(),
                    ));
                }
                check_lat_lon(lat, lon)
                    .map_err(|m| invalid(format!("geofence.polygons[{i}].vertices[{j}]"), m))?;
            }
        }
        if let Some(b) = &self.geofence.breach_return {
            b.check()
                .map_err(|m| invalid("geofence.breach_return".into(), m))?;
        }
        for (i, r) in self.rally_points.iter().enumerate() {
            r.check()
                .map_err(|m| invalid(format!("rally_points[{i}]"), m))?;
        }
        for (what, v) in [
            ("cruise_speed_m_s", self.cruise_speed_m_s),
            ("hover_speed_m_s", self.hover_speed_m_s),
        ] {
            if !v.is_finite() {
                return Err(invalid(what.into(), format!("{v} is not finite")));
            }
        }
        Ok(())
    }

    /// Guess the format from the text: `QGC WPL` header → WPL, otherwise `.plan` JSON.
    pub fn detect_format(text: &str) -> PlanFormat {
        if text.trim_start_matches('\u{feff}').starts_with("QGC WPL") {
            PlanFormat::Wpl
        } else {
            PlanFormat::QgcPlan
        }
    }

    /// Parse text in either format (detected from the content).
    pub fn parse(text: &str) -> Result<Plan, PlanError> {
        match Self::detect_format(text) {
            PlanFormat::Wpl => wpl::from_str(text),
            PlanFormat::QgcPlan => qgc_plan::from_str(text),
        }
    }

    /// Read a plan file in either format (detected from the content, not the extension).
    pub fn read_file(path: &Path) -> Result<Plan, PlanError> {
        let text = std::fs::read_to_string(path).map_err(|source| PlanError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text)
    }

    /// Write a plan file; the format follows the extension (`.plan` → JSON, anything else
    /// such as `.waypoints`/`.txt` → WPL).
    pub fn write_file(&self, path: &Path) -> Result<(), PlanError> {
        let is_plan = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("plan"));
        let text = if is_plan {
            qgc_plan::to_string(self)?
        } else {
            wpl::to_string(self)?
        };
        std::fs::write(path, text).map_err(|source| PlanError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}
