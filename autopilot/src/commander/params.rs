//! # Commander parameters
//!
//! Every field is a MAVLink parameter (name in the field doc, ≤ 16 chars, `COM_` / `FS_` /
//! `LND_` prefixes) with its unit, default and range. Consumed by
//! [`crate::commander::Commander`] and its land detector.

use super::battery_failsafe::BatteryFailsafeParams;
use super::geofence::GeofenceParams;
use super::hil_loss::HilLossParams;
use serde::{Deserialize, Serialize};

/// What to do when the ground-station link is lost (`FS_GCS_ACTION`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GcsLossAction {
    /// 0: no failsafe.
    Disabled,
    /// 1: hold position and stay there.
    Hold,
    /// 2: hold, then return home after `FS_GCS_DELAY` (default).
    #[default]
    Return,
    /// 3: hold, then land where we are after `FS_GCS_DELAY`.
    Land,
}

impl GcsLossAction {
    /// From the integer parameter value (0..=3).
    pub fn from_index(i: u8) -> Option<Self> {
        match i {
            0 => Some(Self::Disabled),
            1 => Some(Self::Hold),
            2 => Some(Self::Return),
            3 => Some(Self::Land),
            _ => None,
        }
    }
}

/// Commander parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CommanderParams {
    /// `MIS_TAKEOFF_ALT`: takeoff altitude above home when NAV_TAKEOFF gives none (param7
    /// NaN or ≤ 0), m. Default 2.5 (PX4), range 0.5..100.
    pub takeoff_alt_m: f64,
    /// `COM_ALT_MAX`: highest altitude above home a takeoff or reposition may ask for, m.
    /// Default 120, range 1..1000.
    pub max_alt_m: f64,
    /// `COM_DISARM_LAND`: disarm this long after landing is detected, s. Default 2 (PX4),
    /// range 0..20; < 0 disables.
    pub disarm_land_delay_s: f64,
    /// `COM_DISARM_PRFLT`: disarm if armed on the ground this long without taking off, s.
    /// Default 10 (PX4), range 0..60; ≤ 0 disables.
    pub disarm_preflight_s: f64,
    /// `FS_GCS_TIMEOUT`: ground-station silence that counts as link loss, s (sim clock).
    /// Default 5, range 1..60.
    pub gcs_timeout_s: f64,
    /// `FS_GCS_ACTION`: 0 disabled, 1 hold, 2 hold then return, 3 hold then land.
    /// Default 2.
    pub gcs_action: GcsLossAction,
    /// `FS_GCS_DELAY`: how long to hold after GCS link loss before returning / landing, s.
    /// Default 10, range 0..300.
    pub gcs_action_delay_s: f64,
    /// `COM_OF_LOSS_T`: offboard setpoint silence that triggers the offboard failsafe
    /// (hold), and the freshness required to enter offboard, s. Default 1.0 (PX4 ≥ 1.14
    /// uses 1 s), range 0.1..10.
    pub offboard_timeout_s: f64,
    /// `LND_ALT_MAX`: height above home under which the vehicle may be landed, m.
    /// Default 0.3, range 0.05..5.
    pub land_alt_max_m: f64,
    /// `LND_VZ_MAX`: vertical speed under which the vehicle may be landed, m/s.
    /// Default 0.25, range 0.05..2.
    pub land_vz_max_m_s: f64,
    /// `LND_VXY_MAX`: horizontal speed under which the vehicle may be landed, m/s.
    /// Default 0.5, range 0.05..5.
    pub land_vxy_max_m_s: f64,
    /// `LND_TRIG_TIME`: how long the landed conditions must hold, s. Default 0.5.
    pub land_trigger_s: f64,
    /// `HIL_LOSS_*`: the HIL-link loss failsafe.
    pub hil_loss: HilLossParams,
    /// `BAT_*_THR`, `COM_LOW_BAT_ACT`: the battery failsafe.
    pub battery: BatteryFailsafeParams,
    /// `GF_ACTION`, `GF_MAX_HOR_DIST`, `GF_MAX_VER_DIST`: the geofence.
    pub geofence: GeofenceParams,
}

impl Default for CommanderParams {
    fn default() -> Self {
        Self {
            takeoff_alt_m: 2.5,
            max_alt_m: 120.0,
            disarm_land_delay_s: 2.0,
            disarm_preflight_s: 10.0,
            gcs_timeout_s: 5.0,
            gcs_action: GcsLossAction::Return,
            gcs_action_delay_s: 10.0,
            offboard_timeout_s: 1.0,
            land_alt_max_m: 0.3,
            land_vz_max_m_s: 0.25,
            land_vxy_max_m_s: 0.5,
            land_trigger_s: 0.5,
            hil_loss: HilLossParams::default(),
            battery: BatteryFailsafeParams::default(),
            geofence: GeofenceParams::default(),
        }
    }
}
