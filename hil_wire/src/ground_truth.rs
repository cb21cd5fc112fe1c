//! # Ground truth for PX4: [`GroundTruth`] ↔ `HIL_STATE_QUATERNION` (#115)
//!
//! PX4's `simulator_mavlink` asks the simulator for `HIL_STATE_QUATERNION` with
//! `MAV_CMD_SET_MESSAGE_INTERVAL` and publishes it as its `*_groundtruth` topics (attitude,
//! angular velocity, global and local position): it never feeds the estimator, it is what
//! the logs compare the estimate with. Inputs here are the plant's truth in the paper's
//! frames (inertial x north, y west, z up; body x fwd, y left, z up), SI; the wire is
//! NED/FRD through [`crate::frames`].
//!
//! | field | wire | unit / frame |
//! |---|---|---|
//! | `attitude_quaternion` | body FRD → NED, [w, x, y, z] | — |
//! | `rollspeed`, `pitchspeed`, `yawspeed` | body FRD | rad/s |
//! | `lat`, `lon` | WGS84 ([`crate::GeoOrigin`]'s projection of the local position) | degE7 |
//! | `alt` | above mean sea level | mm |
//! | `vx`, `vy`, `vz` | NED, rounded, saturated to ±32767 | cm/s |
//! | `ind_airspeed`, `true_airspeed` | airspeed (no wind model here: the ground speed), saturated | cm/s |
//! | `xacc`, `yacc`, `zacc` | **NED kinematic acceleration, mm/s²**, saturated to ±32.767 m/s² | see below |
//!
//! **Acceleration units: PX4's code, not common.xml.** common.xml says `xacc` is in mG;
//! `SimulatorMavlink::handle_message_hil_state_quaternion` (PX4-Autopilot
//! `src/modules/simulation/simulator_mavlink/SimulatorMavlink.cpp`) stores `xacc / 1000` in
//! `vehicle_local_position_groundtruth.ax`, a local-NED acceleration in m/s², so we send the
//! NED acceleration in mm/s² to make that topic right (Gazebo-classic's
//! `gazebo_mavlink_interface.cpp` sends the body-frame acceleration × 1000, which PX4 then
//! files as NED). Nothing else reads these fields.
//!
//! Pure functions; the decoder (for tests and other simulators' clients) rejects non-finite
//! values and an invalid quaternion with a typed [`HilDecodeError`].

use crate::constants::HIL_STATE_QUATERNION_ID;
use crate::error::HilDecodeError;
use crate::frames::{
    frd_from_paper_body, ned_from_paper, ned_quaternion_from_paper_euler, paper_body_from_frd,
    paper_euler_from_ned_quaternion, paper_from_ned,
};
use crate::geo::{deg_to_e7, e7_to_deg};
use mavlink::dialects::common::HIL_STATE_QUATERNION_DATA;

/// The vehicle's true state at one instant, paper frames, SI (what `HIL_STATE_QUATERNION`
/// carries).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GroundTruth {
    /// Simulation time of the state, µs.
    pub time_usec: u64,
    /// Euler angles [φ, θ, ψ], rad, R = Rz(ψ)·Ry(θ)·Rx(φ) (a quaternion on the wire).
    pub euler_rad: [f64; 3],
    /// Body rates, body frame (x fwd, y left, z up), rad/s.
    pub body_rate_rad_s: [f64; 3],
    /// Latitude WGS84, degrees.
    pub lat_deg: f64,
    /// Longitude WGS84, degrees.
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_amsl_m: f64,
    /// Velocity, inertial (north, west, up), m/s.
    pub velocity_m_s: [f64; 3],
    /// Kinematic acceleration, inertial (north, west, up), m/s² (no gravity).
    pub acceleration_m_s2: [f64; 3],
    /// Airspeed, m/s (indicated = true here).
    pub airspeed_m_s: f64,
}

fn round_sat_i16(v: f64) -> i16 {
    if v.is_finite() {
        v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
    } else {
        0
    }
}

fn round_sat_u16(v: f64) -> u16 {
    if v.is_finite() {
        v.round().clamp(0.0, f64::from(u16::MAX)) as u16
    } else {
        0
    }
}

fn round_sat_i32(v: f64) -> i32 {
    if v.is_finite() {
        v.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    } else {
        0
    }
}

/// `HIL_STATE_QUATERNION` of `g` (see the module table). Non-finite integers are sent as 0;
/// non-finite floats as they are (the plant never produces them).
pub(crate) fn ground_truth_to_wire(g: &GroundTruth) -> HIL_STATE_QUATERNION_DATA {
    let [rollspeed, pitchspeed, yawspeed] =
        frd_from_paper_body(g.body_rate_rad_s).map(|w| w as f32);
    let [vx, vy, vz] = ned_from_paper(g.velocity_m_s).map(|v| round_sat_i16(v * 100.0));
    let [xacc, yacc, zacc] = ned_from_paper(g.acceleration_m_s2).map(|a| round_sat_i16(a * 1000.0));
    let airspeed = round_sat_u16(g.airspeed_m_s * 100.0);
    HIL_STATE_QUATERNION_DATA {
        time_usec: g.time_usec,
        attitude_quaternion: ned_quaternion_from_paper_euler(g.euler_rad).map(|c| c as f32),
        rollspeed,
        pitchspeed,
        yawspeed,
        lat: deg_to_e7(g.lat_deg),
        lon: deg_to_e7(g.lon_deg),
        alt: round_sat_i32(g.alt_amsl_m * 1000.0),
        vx,
        vy,
        vz,
        ind_airspeed: airspeed,
        true_airspeed: airspeed,
        xacc,
        yacc,
        zacc,
    }
}

/// `HIL_STATE_QUATERNION` → [`GroundTruth`] (units and frames back, as the module table).
fn ground_truth_from_wire(m: &HIL_STATE_QUATERNION_DATA) -> Result<GroundTruth, HilDecodeError> {
    let id = HIL_STATE_QUATERNION_ID;
    let floats = [m.rollspeed, m.pitchspeed, m.yawspeed];
    if !floats
        .iter()
        .chain(m.attitude_quaternion.iter())
        .all(|v| v.is_finite())
    {
        return Err(HilDecodeError::NonFinite { msg_id: id });
    }
    if m.lat.unsigned_abs() > 900_000_000 {
        return Err(HilDecodeError::OutOfRange {
            msg_id: id,
            field: "lat",
        });
    }
    if m.lon.unsigned_abs() > 1_800_000_000 {
        return Err(HilDecodeError::OutOfRange {
            msg_id: id,
            field: "lon",
        });
    }
    let euler_rad = paper_euler_from_ned_quaternion(m.attitude_quaternion.map(f64::from))
        .ok_or(HilDecodeError::BadQuaternion)?;
    let cm = |v: i16| f64::from(v) / 100.0;
    let mm = |v: i16| f64::from(v) / 1000.0;
    Ok(GroundTruth {
        time_usec: m.time_usec,
        euler_rad,
        body_rate_rad_s: paper_body_from_frd(floats.map(f64::from)),
        lat_deg: e7_to_deg(m.lat),
        lon_deg: e7_to_deg(m.lon),
        alt_amsl_m: f64::from(m.alt) / 1000.0,
        velocity_m_s: paper_from_ned([cm(m.vx), cm(m.vy), cm(m.vz)]),
        acceleration_m_s2: paper_from_ned([mm(m.xacc), mm(m.yacc), mm(m.zacc)]),
        airspeed_m_s: f64::from(m.true_airspeed) / 100.0,
    })
}

/// Decode one HIL_STATE_QUATERNION frame (MAVLink 2, any sender) into a [`GroundTruth`]:
/// what a PX4-side client reads back (tests, other simulators' tools).
pub fn decode_ground_truth(frame: &[u8]) -> Result<GroundTruth, HilDecodeError> {
    let (raw, _) = crate::raw::split_frame(frame)?;
    if raw.msg_id != HIL_STATE_QUATERNION_ID {
        return Err(HilDecodeError::UnexpectedMessage(raw.msg_id));
    }
    let (m, _) = raw.parse::<HIL_STATE_QUATERNION_DATA, 0>()?;
    ground_truth_from_wire(&m)
}
