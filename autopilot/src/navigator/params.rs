//! # Navigator parameters
//!
//! Every field is a MAVLink parameter (`NAV_` prefix; name in the field doc) with unit,
//! default and range. The kinematic limits are chosen for the slung load (see
//! [`crate::navigator::trajectory`] for why): accelerations ≤ 1 m/s², minimum-jerk ramps of
//! at least 2.8 s (two pendulum periods at ω ≈ 4.5 rad/s).

use super::trajectory::Limits;
use serde::{Deserialize, Serialize};

/// Navigator parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NavigatorParams {
    /// `NAV_SPEED`: default horizontal cruise speed, m/s. Default 3 (the paper's
    /// transport case, 10.8 km/h), range 0.1..`NAV_SPEED_MAX`.
    pub cruise_speed_m_s: f64,
    /// `NAV_SPEED_MAX`: cap for DO_CHANGE_SPEED / reposition speeds, m/s. Default 6, range 0.5..15.
    pub max_speed_m_s: f64,
    /// `NAV_CLIMB_SPD`: climb speed, m/s. Default 1.0, range 0.1..5.
    pub climb_speed_m_s: f64,
    /// `NAV_DESC_SPD`: descent speed for transits, m/s. Default 0.8, range 0.1..5.
    pub descent_speed_m_s: f64,
    /// `NAV_LAND_SPD`: final landing sink rate, m/s. Default 0.5, range 0.1..2.
    pub land_speed_m_s: f64,
    /// `NAV_ACC_MAX`: acceleration limit of the reference, m/s². Default 1.0 (quasi-static
    /// swing ≈ a/g ≈ 6°), range 0.1..5.
    pub accel_max_m_s2: f64,
    /// `NAV_JERK_MAX`: jerk limit of the reference, m/s³. Default 1.0, range 0.1..20.
    pub jerk_max_m_s3: f64,
    /// `NAV_RAMP_MIN`: shortest speed ramp, s. Default 2.8 (≈ 2 pendulum periods at
    /// ω = 4.5 rad/s), range 0..10.
    pub ramp_min_s: f64,
    /// `NAV_ACC_RAD`: default horizontal acceptance radius, m. Default 1.0, range 0.05..50.
    pub accept_radius_m: f64,
    /// `NAV_ACC_ALT`: vertical acceptance, m. Default 0.5, range 0.05..10.
    pub accept_alt_m: f64,
    /// `NAV_RTL_ALT`: lowest return altitude above home, m. Default 10, range 0..200.
    pub rtl_alt_m: f64,
    /// `NAV_MIS_CLIMB`: below this height above home a mission item is reached by climbing
    /// vertically first, m. Default 1.0, range 0..10.
    pub mission_climb_first_m: f64,
    /// `NAV_YAW_RATE`: yaw reference rate limit, rad/s. Default 0.5, range 0.05..3.
    pub yaw_rate_max_rad_s: f64,
    /// `NAV_LAND_LEAD`: the landing reference is kept at most this far below the vehicle,
    /// m (so it cannot wind up once the vehicle touches down). Default 0.5, range 0.1..3.
    pub land_lead_m: f64,
}

impl Default for NavigatorParams {
    fn default() -> Self {
        Self {
            cruise_speed_m_s: 3.0,
            max_speed_m_s: 6.0,
            climb_speed_m_s: 1.0,
            descent_speed_m_s: 0.8,
            land_speed_m_s: 0.5,
            accel_max_m_s2: 1.0,
            jerk_max_m_s3: 1.0,
            ramp_min_s: 2.8,
            accept_radius_m: 1.0,
            accept_alt_m: 0.5,
            rtl_alt_m: 10.0,
            mission_climb_first_m: 1.0,
            yaw_rate_max_rad_s: 0.5,
            land_lead_m: 0.5,
        }
    }
}

impl NavigatorParams {
    /// Planning limits for a horizontal speed of `speed_h` m/s (capped by `NAV_SPEED_MAX`).
    pub fn limits(&self, speed_h: f64, climb: f64, descent: f64) -> Limits {
        let cap = |v: f64, d: f64| {
            if v.is_finite() && v > 0.0 {
                v.min(self.max_speed_m_s)
            } else {
                d
            }
        };
        Limits {
            speed_h_m_s: cap(speed_h, self.cruise_speed_m_s),
            speed_up_m_s: cap(climb, self.climb_speed_m_s),
            speed_down_m_s: cap(descent, self.descent_speed_m_s),
            accel_m_s2: self.accel_max_m_s2,
            jerk_m_s3: self.jerk_max_m_s3,
            ramp_min_s: self.ramp_min_s,
        }
    }
}
