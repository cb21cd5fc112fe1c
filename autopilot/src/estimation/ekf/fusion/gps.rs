//! # GNSS: horizontal position, altitude and 3-D velocity
//!
//! Model: z_p = p + n_p, z_v = v + n_v (local frame, x north, y west, z up; the antenna at
//! the centre of mass). Noise: σ_h = max(`EKF2_GPS_P_NOISE`, reported eph), σ_z =
//! max(`EKF2_GPS_P_NOISE`, reported epv, or 1.5·`EKF2_GPS_P_NOISE` when none is reported),
//! σ_v = max(`EKF2_GPS_V_NOISE`, reported speed accuracy) — PX4's rule: the parameter is a
//! floor under what the receiver says. Groups, each gated on its own: horizontal position
//! (`EKF2_GPS_P_GATE`), altitude (`EKF2_GPS_P_GATE`), velocity (`EKF2_GPS_V_GATE`).
//!
//! Receiver checks before use ([`quality_ok`], PX4's `EKF2_REQ_*`): a 3-D fix, at least
//! `EKF2_REQ_NSATS` satellites, reported eph/epv/speed accuracy within `EKF2_REQ_EPH`,
//! `EKF2_REQ_EPV`, `EKF2_REQ_SACC`.

use super::Scalar;
use crate::estimation::ekf::measurements::{GpsSample, GPS_FIX_3D};
use crate::estimation::ekf::params::EkfParams;
use crate::estimation::ekf::state::{idx, NominalState};

/// Measurement variances of one GNSS sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsNoise {
    /// Horizontal position variance, m².
    pub horizontal_var: f64,
    /// Vertical position variance, m².
    pub vertical_var: f64,
    /// Velocity variance per axis, (m/s)².
    pub velocity_var: f64,
}

/// Noise of `s` under the parameters.
pub fn noise(s: &GpsSample, p: &EkfParams) -> GpsNoise {
    let sh = s.eph_m.map_or(p.gps_p_noise, |e| e.max(p.gps_p_noise));
    let sv = s
        .epv_m
        .map_or(1.5 * p.gps_p_noise, |e| e.max(p.gps_p_noise));
    let svel = s.sacc_m_s.map_or(p.gps_v_noise, |e| e.max(p.gps_v_noise));
    GpsNoise {
        horizontal_var: sh * sh,
        vertical_var: sv * sv,
        velocity_var: svel * svel,
    }
}

/// PX4-style receiver checks.
pub fn quality_ok(s: &GpsSample, p: &EkfParams) -> bool {
    let within = |v: Option<f64>, max: f64| v.is_none_or(|x| x <= max);
    s.fix_type >= GPS_FIX_3D
        && f64::from(s.satellites) >= p.req_nsats
        && within(s.eph_m, p.req_eph)
        && within(s.epv_m, p.req_epv)
        && within(s.sacc_m_s, p.req_sacc)
}

/// Horizontal position observations (x, y).
pub fn horizontal(x: &NominalState, s: &GpsSample, n: &GpsNoise) -> [Scalar; 2] {
    [0, 1].map(|k| {
        Scalar::direct(
            idx::POS + k,
            s.position_m[k] - x.position_m[k],
            n.horizontal_var,
        )
    })
}

/// Altitude observation (z).
pub fn altitude(x: &NominalState, s: &GpsSample, n: &GpsNoise) -> [Scalar; 1] {
    [Scalar::direct(
        idx::POS + 2,
        s.position_m[2] - x.position_m[2],
        n.vertical_var,
    )]
}

/// Velocity observations (x, y, z).
pub fn velocity(x: &NominalState, s: &GpsSample, n: &GpsNoise) -> [Scalar; 3] {
    [0, 1, 2].map(|k| {
        Scalar::direct(
            idx::VEL + k,
            s.velocity_m_s[k] - x.velocity_m_s[k],
            n.velocity_var,
        )
    })
}
