//! # The plant's truth → `hil_wire::GroundTruth` (PX4's HIL_STATE_QUATERNION)
//!
//! Input: [`Truth`] (paper frames, SI) and the home origin (`[sensors.home]`). Output: the
//! typed ground truth the wire crate encodes (NED/FRD and PX4's units there): attitude, body
//! rates, WGS84 position by the same flat-earth projection as HIL_GPS
//! ([`hil_wire::GeoOrigin`]), inertial velocity and kinematic acceleration, and the airspeed
//! (the ground speed: the wind of `crate::disturbance` is a force model whose air velocity is
//! not exposed here, as Gazebo-classic's interface also reports ground speed).

use hil_wire::{GeoOrigin, GroundTruth};

use crate::sensors::HomeParams;
use crate::truth::Truth;

/// The geodetic origin of `home`.
pub fn geo_origin(home: &HomeParams) -> GeoOrigin {
    GeoOrigin {
        lat_deg: home.latitude_deg,
        lon_deg: home.longitude_deg,
        alt_amsl_m: home.altitude_msl_m,
    }
}

/// The ground truth of `truth` at `time_usec`.
pub fn ground_truth(truth: &Truth, time_usec: u64, origin: &GeoOrigin) -> GroundTruth {
    let v = &truth.vehicle;
    let (lat_deg, lon_deg, alt_amsl_m) = origin.to_geodetic(v.position_m);
    let speed = v.velocity_m_s.iter().map(|c| c * c).sum::<f64>().sqrt();
    GroundTruth {
        time_usec,
        euler_rad: v.euler_rad,
        body_rate_rad_s: v.body_rate_rad_s,
        lat_deg,
        lon_deg,
        alt_amsl_m,
        velocity_m_s: v.velocity_m_s,
        acceleration_m_s2: v.acceleration_m_s2,
        airspeed_m_s: speed,
    }
}
