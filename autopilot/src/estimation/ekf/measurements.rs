//! # Aiding measurements the EKF accepts (already in the paper's local frame)
//!
//! The wrapper converts wire values first (geodetic → local metres about the home origin,
//! pressure → height, NED → paper frame); the filter sees:
//! - [`GpsSample`]: local position (m) and velocity (m/s), x north, y west, z up, with the
//!   receiver's fix type, satellites and reported accuracies;
//! - [`BaroSample`]: barometric height, m (any datum: the baro bias state absorbs it);
//! - [`MagSample`]: the body-frame magnetic field (any unit; only its direction is used);
//! - [`MocapSample`]: a motion-capture pose, position (m) and attitude (unit quaternion body
//!   → inertial), with optional reported standard deviations.
//!
//! Each push carries the arrival time (s, simulation clock); the filter subtracts the
//! source's configured delay to get the time of validity. Every field is checked finite
//! before use; a non-finite sample is rejected and counted, and changes nothing.

use super::math::{self, Quat, Vec3};

/// GNSS fix type at or above which the position is 3-D (MAVLink GPS_FIX_TYPE_3D_FIX).
pub const GPS_FIX_3D: u8 = 3;

/// One GNSS solution.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GpsSample {
    /// Local position, m (x north, y west, z up, about the home origin).
    pub position_m: Vec3,
    /// Velocity, m/s, same frame.
    pub velocity_m_s: Vec3,
    /// MAVLink GPS_FIX_TYPE (0 none … 3 3-D, 4 DGPS, 5/6 RTK).
    pub fix_type: u8,
    /// Satellites used.
    pub satellites: u8,
    /// Reported horizontal position accuracy (1σ), m, if any.
    pub eph_m: Option<f64>,
    /// Reported vertical position accuracy (1σ), m, if any.
    pub epv_m: Option<f64>,
    /// Reported speed accuracy (1σ), m/s, if any.
    pub sacc_m_s: Option<f64>,
}

impl GpsSample {
    /// True when every value present is finite (accuracies must also be ≥ 0).
    pub fn is_finite(&self) -> bool {
        let acc_ok = |a: Option<f64>| a.is_none_or(|v| v.is_finite() && v >= 0.0);
        math::finite3(self.position_m)
            && math::finite3(self.velocity_m_s)
            && acc_ok(self.eph_m)
            && acc_ok(self.epv_m)
            && acc_ok(self.sacc_m_s)
    }
}

/// One barometric height.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BaroSample {
    /// Height, m, up.
    pub height_m: f64,
}

/// One magnetometer reading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MagSample {
    /// Field in the body frame (x fwd, y left, z up), any unit (gauss on the wire).
    pub field_body: Vec3,
}

impl MagSample {
    /// True when finite and not (numerically) zero.
    pub fn is_usable(&self) -> bool {
        math::finite3(self.field_body) && math::norm(self.field_body) > 1e-9
    }
}

/// One motion-capture pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    /// Position, m, inertial (paper frame).
    pub position_m: Vec3,
    /// Attitude body → inertial, unit quaternion [w, x, y, z] (normalised on use).
    pub attitude: Quat,
    /// Reported position standard deviation, m, if any.
    pub position_std_m: Option<f64>,
    /// Reported angle standard deviation, rad, if any.
    pub angle_std_rad: Option<f64>,
}

impl Default for MocapSample {
    fn default() -> Self {
        Self {
            position_m: [0.0; 3],
            attitude: math::QUAT_IDENTITY,
            position_std_m: None,
            angle_std_rad: None,
        }
    }
}

impl MocapSample {
    /// True when finite, with a non-degenerate quaternion.
    pub fn is_finite(&self) -> bool {
        let std_ok = |a: Option<f64>| a.is_none_or(|v| v.is_finite() && v >= 0.0);
        let qn = self.attitude.iter().map(|c| c * c).sum::<f64>();
        math::finite3(self.position_m)
            && self.attitude.iter().all(|c| c.is_finite())
            && qn > 1e-6
            && std_ok(self.position_std_m)
            && std_ok(self.angle_std_rad)
    }
}
