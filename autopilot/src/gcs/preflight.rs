//! # Pre-flight estimator check texts, in PX4's wording
//!
//! Input: the EKF ([`Ekf`]: its readiness, ESTIMATOR_STATUS report and control flags) and
//! the newest GNSS fix the vehicle received (if any). Output: the first failing check as a
//! STATUSTEXT line (`"Preflight Fail: …"`), or `None` when the estimate is good enough to
//! arm.
//!
//! PX4's commander (`health_and_arming_checks/checks/estimatorCheck`) sends one
//! `Preflight Fail: …` line per failing check when an arm is refused; ground stations
//! (QGroundControl, MAVProxy, MAVSDK's status texts) show it, and scripts match on it. We
//! use the same texts for the same conditions, checked in PX4's order, the first only:
//! - the filter is not running yet (collecting still IMU data for its ground alignment):
//!   `ekf2 missing data` (PX4: "Waiting for estimator to initialize");
//! - attitude or heading not aligned/converged: `heading estimate not stable`;
//! - an innovation test ratio above 1 (the EKF's consistency gate): `velocity estimate
//!   error`, `position estimate error`, `height estimate error`, `Yaw estimate error`;
//! - GNSS configured but the fix is poor or not fused: `GPS fix too low` (no 3-D fix),
//!   `not enough GPS Satellites`, `GPS Horizontal Pos Error too high` (eph above
//!   `EKF2_REQ_EPH`), `Estimator not using GPS`;
//! - otherwise (horizontal/vertical solution not yet accurate enough): `horizontal velocity
//!   estimate not stable`, `position estimate error`, `height estimate not stable`.

use crate::estimation::ekf::Ekf;
use hil_wire::Gps;

/// GPS_FIX_TYPE_3D_FIX.
const FIX_3D: u8 = 3;

/// The first failing pre-flight estimator check as PX4 words it, or None when the
/// estimate is ready (`Ekf::readiness().converged`).
pub fn estimator_failure(ekf: &Ekf, gps: Option<&Gps>) -> Option<&'static str> {
    let ready = ekf.readiness();
    if ready.converged {
        return None;
    }
    if !ekf.is_running() {
        return Some("Preflight Fail: ekf2 missing data");
    }
    if !ready.attitude_ok {
        return Some("Preflight Fail: heading estimate not stable");
    }
    let r = ekf.report();
    if !ready.innovations_ok {
        let text = if r.vel_ratio > 1.0 {
            "Preflight Fail: velocity estimate error"
        } else if r.pos_horiz_ratio > 1.0 {
            "Preflight Fail: position estimate error"
        } else if r.pos_vert_ratio > 1.0 {
            "Preflight Fail: height estimate error"
        } else {
            "Preflight Fail: Yaw estimate error"
        };
        return Some(text);
    }
    let p = ekf.params();
    let c = &ekf.status().control;
    if p.gps_bits() != 0 && !(ready.horizontal_position_ok && ready.velocity_ok) {
        if let Some(g) = gps {
            if g.fix_type < FIX_3D {
                return Some("Preflight Fail: GPS fix too low");
            }
            if g.satellites_visible
                .is_some_and(|n| f64::from(n) < p.req_nsats)
            {
                return Some("Preflight Fail: not enough GPS Satellites");
            }
            if g.eph_m.is_some_and(|e| e > p.req_eph) {
                return Some("Preflight Fail: GPS Horizontal Pos Error too high");
            }
        }
        if !c.gps_pos {
            return Some("Preflight Fail: Estimator not using GPS");
        }
    }
    if !ready.velocity_ok {
        return Some("Preflight Fail: horizontal velocity estimate not stable");
    }
    if !ready.horizontal_position_ok {
        return Some("Preflight Fail: position estimate error");
    }
    Some("Preflight Fail: height estimate not stable")
}
