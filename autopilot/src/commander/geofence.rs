//! # Geofence breach failsafe (`GF_ACTION`), pure
//!
//! Input each commander step: the fence verdict of the vehicle's position estimate
//! ([`FenceViolation`] from [`crate::mission::Geofence::check`], `None` inside), the
//! step's time (s, vehicle clock) and whether the vehicle flies. Output: a
//! [`GeofenceEvent`] on the edges — [`GeofenceEvent::Breached`] when a breach starts (once
//! per breach: the action is taken once, as PX4's navigator does, so a pilot can fly back
//! in), [`GeofenceEvent::Cleared`] once the vehicle has been back inside for
//! [`CLEAR_AFTER_S`] (so a position estimate dithering on the boundary does not re-trigger
//! the action at every crossing).
//!
//! Actions ([`GeofenceAction`]) are numbered as PX4's `GF_ACTION`: 0 none, 1 warning
//! (CRITICAL STATUSTEXT only), 2 hold, 3 return, 4 flight termination (motors off), 5 land.
//! The distance limits `GF_MAX_HOR_DIST` / `GF_MAX_VER_DIST` (m from / above home, 0 = off)
//! are PX4's too; the zones come from the FENCE plan. With `GF_PREDICT` (PX4's name) the
//! vehicle also judges where a stop begun now would end: at 3 m/s the slung-load brake
//! (≤ 1 m/s², ≥ 2.8 s ramps) runs on for about 8 m, so acting only on the position would
//! stop the vehicle well inside an exclusion zone. The commander also refuses to arm
//! while the vehicle stands outside the fence (unless `GF_ACTION` is 0), as PX4 does.

use crate::mission::{FenceLimits, FenceViolation};
use serde::{Deserialize, Serialize};

/// Back inside this long before a breach counts as over, s.
pub const CLEAR_AFTER_S: f64 = 1.0;

/// What to do on a geofence breach (`GF_ACTION`, PX4 numbering).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GeofenceAction {
    /// 0: nothing (no arming check either).
    None,
    /// 1: a CRITICAL STATUSTEXT.
    Warn,
    /// 2: hold where the stop ends (PX4's default).
    #[default]
    Hold,
    /// 3: return to the closest safe point and land.
    Return,
    /// 4: flight termination: motors off.
    Terminate,
    /// 5: land where we are.
    Land,
}

impl GeofenceAction {
    /// From the integer parameter value (0..=5).
    pub fn from_index(i: u8) -> Option<Self> {
        match i {
            0 => Some(Self::None),
            1 => Some(Self::Warn),
            2 => Some(Self::Hold),
            3 => Some(Self::Return),
            4 => Some(Self::Terminate),
            5 => Some(Self::Land),
            _ => None,
        }
    }
}

/// Geofence parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GeofenceParams {
    /// `GF_ACTION`: 0 none, 1 warn, 2 hold, 3 return, 4 terminate, 5 land. Default 2 (PX4).
    pub action: GeofenceAction,
    /// `GF_MAX_HOR_DIST`: largest horizontal distance from home, m; 0 disables. Default 0
    /// (PX4), range 0..10000.
    pub max_horizontal_m: f64,
    /// `GF_MAX_VER_DIST`: largest height above home, m; 0 disables. Default 0 (PX4),
    /// range 0..10000.
    pub max_vertical_m: f64,
    /// `GF_PREDICT`: also judge the point where a stop begun now would end (the
    /// navigator's brake, [`crate::navigator::Navigator::stopping_point`]), so the action
    /// starts while the slung load can still stop outside the zone. Default true (PX4's
    /// default 1).
    pub predict: bool,
}

impl Default for GeofenceParams {
    fn default() -> Self {
        Self {
            action: GeofenceAction::Hold,
            max_horizontal_m: 0.0,
            max_vertical_m: 0.0,
            predict: true,
        }
    }
}

impl GeofenceParams {
    /// The distance limits for [`crate::mission::Geofence::check`].
    pub fn limits(&self) -> FenceLimits {
        FenceLimits {
            max_horizontal_m: self.max_horizontal_m,
            max_vertical_m: self.max_vertical_m,
        }
    }
}

/// An edge of the breach state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GeofenceEvent {
    /// A breach started: take `action`.
    Breached {
        /// What is wrong.
        violation: FenceViolation,
        /// `GF_ACTION` at that moment.
        action: GeofenceAction,
    },
    /// Back inside for [`CLEAR_AFTER_S`].
    Cleared,
}

/// Tracks breaches across steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GeofenceMonitor {
    breached: bool,
    inside_since_s: Option<f64>,
}

impl GeofenceMonitor {
    /// True from a breach until it is cleared.
    pub fn breached(&self) -> bool {
        self.breached
    }

    /// Forget any breach (disarmed: the next flight starts clean).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// One step at `now_s` with the fence verdict; only a flying vehicle breaches.
    pub fn update(
        &mut self,
        now_s: f64,
        violation: Option<FenceViolation>,
        flying: bool,
        params: &GeofenceParams,
    ) -> Option<GeofenceEvent> {
        match violation {
            Some(v) if flying && params.action != GeofenceAction::None => {
                self.inside_since_s = None;
                if self.breached {
                    return None;
                }
                self.breached = true;
                Some(GeofenceEvent::Breached {
                    violation: v,
                    action: params.action,
                })
            }
            _ => {
                if !self.breached {
                    return None;
                }
                let since = *self.inside_since_s.get_or_insert(now_s);
                if now_s - since >= CLEAR_AFTER_S {
                    self.reset();
                    Some(GeofenceEvent::Cleared)
                } else {
                    None
                }
            }
        }
    }
}
