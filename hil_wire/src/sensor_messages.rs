//! # Sensor groups ↔ their MAVLink messages (the wire units and rounding, in one place)
//!
//! Each group of a [`SensorFrame`] has one pair of pure functions here: `*_to_wire` (paper
//! frames, SI → the message's NED/FRD fields in its units and integer/float32 types) and
//! `*_from_wire` (back, with the checks that make a bad value a typed error). The encoder and
//! the decoder use them, and so does [`SensorFrame::quantised`], so the in-process runner
//! sees exactly the numbers an autopilot decodes in SITL. Field-by-field mapping: the crate
//! docs ("Simulator → autopilot").

use crate::constants::{
    BARO_FIELDS, BATTERY_STATUS_ID, DEBUG_VECT_ID, HIL_GPS_ID, HIL_SENSOR_ID, IMU_FIELDS,
    MAG_FIELDS, MAV_ESTIMATOR_TYPE_MOCAP, MAV_ESTIMATOR_TYPE_UNKNOWN, MAX_MEASUREMENT_AGE_US,
    ODOMETRY_ID, RESET_FIELD, SWING_DEBUG_NAME,
};
use crate::error::HilDecodeError;
use crate::frames::{
    frd_from_paper_body, mat_vec, ned_euler_from_paper, ned_from_paper,
    ned_quaternion_from_paper_euler, normalised_quaternion, paper_body_from_frd,
    paper_euler_from_ned, paper_euler_from_ned_quaternion, paper_from_ned, quaternion_rotation,
};
use crate::geo::{deg_to_e7, e7_to_deg};
use crate::sensor_frame::{
    Baro, Battery, Gps, Imu, Mag, Odometry, OdometrySource, PoseCovariance, SensorFrame, Swing,
};
use mavlink::dialects::common::{
    HilSensorUpdatedFlags, MavBatteryFunction, MavBatteryType, MavFrame, BATTERY_STATUS_DATA,
    DEBUG_VECT_DATA, HIL_GPS_DATA, HIL_SENSOR_DATA, ODOMETRY_DATA,
};

/// Bytes of ODOMETRY's extension fields (reset_counter, estimator_type, quality).
pub(crate) const ODOMETRY_EXT: usize = 3;
/// Bytes of HIL_GPS's extension fields (id, yaw u16).
pub(crate) const HIL_GPS_EXT: usize = 3;
/// Bytes of BATTERY_STATUS's extension fields (time_remaining i32, charge_state u8,
/// voltages_ext u16[4], mode u8, fault_bitmask u32): accepted from other senders, ignored.
pub(crate) const BATTERY_STATUS_EXT: usize = 18;
/// Bytes of HIL_SENSOR's extension field (id).
pub(crate) const HIL_SENSOR_EXT: usize = 1;

/// Indices of the diagonal (x, y, z, roll, pitch, yaw) in a 6×6 upper-triangle covariance
/// stored row-major in 21 floats (ODOMETRY `pose_covariance`).
const COVARIANCE_DIAGONAL: [usize; 6] = [0, 6, 11, 15, 18, 20];
/// HIL_GPS "unknown" of eph, epv, vel, cog.
const UNKNOWN_U16: u16 = u16::MAX;
/// HIL_GPS "unknown" of satellites_visible.
const UNKNOWN_SATELLITES: u8 = u8::MAX;

fn f32s(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

fn f64s(v: [f32; 3]) -> [f64; 3] {
    [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])]
}

fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn non_finite(msg_id: u32) -> HilDecodeError {
    HilDecodeError::NonFinite { msg_id }
}

fn out_of_range(msg_id: u32, field: &'static str) -> HilDecodeError {
    HilDecodeError::OutOfRange { msg_id, field }
}

/// A measurement taken at `sample_usec` belongs to the frame at `frame_usec` when it is not
/// from the future and at most [`MAX_MEASUREMENT_AGE_US`] old.
pub(crate) fn measurement_attaches(frame_usec: u64, sample_usec: u64) -> bool {
    sample_usec <= frame_usec && frame_usec - sample_usec <= MAX_MEASUREMENT_AGE_US
}

// ---- HIL_SENSOR: IMU, magnetometer, barometer ----

/// The groups HIL_SENSOR carries.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct HilSensorGroups {
    pub(crate) time_usec: u64,
    pub(crate) reset: bool,
    pub(crate) imu: Option<Imu>,
    pub(crate) mag: Option<Mag>,
    pub(crate) baro: Option<Baro>,
}

/// HIL_SENSOR of `frame`: the present groups filled and flagged, the others 0;
/// diff_pressure 0 (no airspeed sensor), id 0 (extension, always 0).
pub(crate) fn hil_sensor_to_wire(frame: &SensorFrame) -> HIL_SENSOR_DATA {
    let mut m = HIL_SENSOR_DATA {
        time_usec: frame.time_usec,
        ..Default::default()
    };
    let mut bits = 0u32;
    if let Some(imu) = &frame.imu {
        [m.xacc, m.yacc, m.zacc] = f32s(frd_from_paper_body(imu.specific_force_m_s2));
        [m.xgyro, m.ygyro, m.zgyro] = f32s(frd_from_paper_body(imu.gyro_rad_s));
        bits |= IMU_FIELDS;
    }
    if let Some(mag) = &frame.mag {
        [m.xmag, m.ymag, m.zmag] = f32s(frd_from_paper_body(mag.field_gauss));
        bits |= MAG_FIELDS;
    }
    if let Some(baro) = &frame.baro {
        m.abs_pressure = (baro.pressure_pa / 100.0) as f32;
        m.pressure_alt = baro.pressure_altitude_m as f32;
        m.temperature = baro.temperature_degc as f32;
        bits |= BARO_FIELDS;
    }
    if frame.reset {
        bits |= RESET_FIELD;
    }
    m.fields_updated = HilSensorUpdatedFlags::from_bits_retain(bits);
    m
}

/// The groups of a HIL_SENSOR: a group is present only when all its `fields_updated` bits
/// are set (complete groups only); a present group with a non-finite value is an error;
/// a sensor id other than 0 is not ours.
pub(crate) fn hil_sensor_from_wire(
    m: &HIL_SENSOR_DATA,
    ext: [u8; HIL_SENSOR_EXT],
) -> Result<HilSensorGroups, HilDecodeError> {
    let id = HIL_SENSOR_ID;
    if ext[0] != 0 {
        return Err(out_of_range(id, "id"));
    }
    let bits = m.fields_updated.bits();
    let has = |group: u32| bits & group == group;
    let imu = if has(IMU_FIELDS) {
        let acc = [m.xacc, m.yacc, m.zacc];
        let gyro = [m.xgyro, m.ygyro, m.zgyro];
        if !all_finite(&acc) || !all_finite(&gyro) {
            return Err(non_finite(id));
        }
        Some(Imu {
            specific_force_m_s2: paper_body_from_frd(f64s(acc)),
            gyro_rad_s: paper_body_from_frd(f64s(gyro)),
        })
    } else {
        None
    };
    let mag = if has(MAG_FIELDS) {
        let field = [m.xmag, m.ymag, m.zmag];
        if !all_finite(&field) {
            return Err(non_finite(id));
        }
        Some(Mag {
            field_gauss: paper_body_from_frd(f64s(field)),
        })
    } else {
        None
    };
    let baro = if has(BARO_FIELDS) {
        if !all_finite(&[m.abs_pressure, m.pressure_alt, m.temperature]) {
            return Err(non_finite(id));
        }
        Some(Baro {
            pressure_pa: f64::from(m.abs_pressure) * 100.0,
            pressure_altitude_m: f64::from(m.pressure_alt),
            temperature_degc: f64::from(m.temperature),
        })
    } else {
        None
    };
    Ok(HilSensorGroups {
        time_usec: m.time_usec,
        reset: bits & RESET_FIELD != 0,
        imu,
        mag,
        baro,
    })
}

// ---- ODOMETRY: exact state or motion-capture pose ----

fn estimator_type(source: OdometrySource) -> u8 {
    match source {
        OdometrySource::Unknown => MAV_ESTIMATOR_TYPE_UNKNOWN,
        OdometrySource::Mocap => MAV_ESTIMATOR_TYPE_MOCAP,
        OdometrySource::Other(t) => t,
    }
}

fn odometry_source(estimator_type: u8) -> OdometrySource {
    match estimator_type {
        MAV_ESTIMATOR_TYPE_UNKNOWN => OdometrySource::Unknown,
        MAV_ESTIMATOR_TYPE_MOCAP => OdometrySource::Mocap,
        t => OdometrySource::Other(t),
    }
}

/// ODOMETRY of `o` (LOCAL_NED pose, LOCAL_NED velocity) and its extension bytes
/// (reset_counter 0, estimator_type, quality 0 = unknown).
pub(crate) fn odometry_to_wire(o: &Odometry) -> (ODOMETRY_DATA, [u8; ODOMETRY_EXT]) {
    let [x, y, z] = f32s(ned_from_paper(o.position_m));
    let unknown = [f32::NAN; 3];
    let [vx, vy, vz] = o.velocity_m_s.map_or(unknown, |v| f32s(ned_from_paper(v)));
    let [p, q, r] = o
        .body_rate_rad_s
        .map_or(unknown, |w| f32s(frd_from_paper_body(w)));
    let mut pose_covariance = [0.0f32; 21];
    match &o.pose_covariance {
        None => pose_covariance[0] = f32::NAN,
        Some(c) => {
            let diagonal = [
                c.position_m2[0],
                c.position_m2[1],
                c.position_m2[2],
                c.attitude_rad2[0],
                c.attitude_rad2[1],
                c.attitude_rad2[2],
            ];
            for (&i, v) in COVARIANCE_DIAGONAL.iter().zip(diagonal) {
                pose_covariance[i] = v as f32;
            }
        }
    }
    let mut velocity_covariance = [0.0f32; 21];
    velocity_covariance[0] = f32::NAN;
    let data = ODOMETRY_DATA {
        time_usec: o.time_usec,
        x,
        y,
        z,
        q: ned_quaternion_from_paper_euler(o.euler_rad).map(|c| c as f32),
        vx,
        vy,
        vz,
        rollspeed: p,
        pitchspeed: q,
        yawspeed: r,
        pose_covariance,
        velocity_covariance,
        frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
    };
    (data, [0, estimator_type(o.source), 0])
}

/// A vector that is either all NaN (unknown: `None`) or all finite.
fn optional_vector(v: [f32; 3]) -> Result<Option<[f64; 3]>, HilDecodeError> {
    if v.iter().all(|x| x.is_nan()) {
        Ok(None)
    } else if all_finite(&v) {
        Ok(Some(f64s(v)))
    } else {
        Err(non_finite(ODOMETRY_ID))
    }
}

/// ODOMETRY → [`Odometry`]. Takes `frame_id` LOCAL_NED and `child_frame_id` LOCAL_NED or
/// BODY_FRD (velocity in body FRD, rotated to NED by `q`); velocity and rates all-NaN mean
/// unknown; the pose covariance is read from its diagonal (NaN first element: unknown).
pub(crate) fn odometry_from_wire(
    m: &ODOMETRY_DATA,
    ext: [u8; ODOMETRY_EXT],
) -> Result<Odometry, HilDecodeError> {
    let id = ODOMETRY_ID;
    if !all_finite(&[m.x, m.y, m.z]) || !all_finite(&m.q) {
        return Err(non_finite(id));
    }
    let velocity = optional_vector([m.vx, m.vy, m.vz])?;
    let rates = optional_vector([m.rollspeed, m.pitchspeed, m.yawspeed])?;
    let q = m.q.map(f64::from);
    let euler_rad = paper_euler_from_ned_quaternion(q).ok_or(HilDecodeError::BadQuaternion)?;
    let velocity_ned = match (m.frame_id, m.child_frame_id) {
        (MavFrame::MAV_FRAME_LOCAL_NED, MavFrame::MAV_FRAME_LOCAL_NED) => velocity,
        (MavFrame::MAV_FRAME_LOCAL_NED, MavFrame::MAV_FRAME_BODY_FRD) => {
            // Velocity in body FRD (the message's other convention): rotate to NED by q.
            let qn = normalised_quaternion(q).ok_or(HilDecodeError::BadQuaternion)?;
            velocity.map(|v| mat_vec(quaternion_rotation(qn), v))
        }
        (f, c) => {
            return Err(HilDecodeError::UnsupportedFrame {
                frame_id: f as u8,
                child_frame_id: c as u8,
            })
        }
    };
    let pose_covariance = if m.pose_covariance[0].is_nan() {
        None
    } else {
        let d = COVARIANCE_DIAGONAL.map(|i| f64::from(m.pose_covariance[i]));
        if d.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(out_of_range(id, "pose_covariance"));
        }
        Some(PoseCovariance {
            position_m2: [d[0], d[1], d[2]],
            attitude_rad2: [d[3], d[4], d[5]],
        })
    };
    Ok(Odometry {
        time_usec: m.time_usec,
        position_m: paper_from_ned(f64s([m.x, m.y, m.z])),
        euler_rad,
        velocity_m_s: velocity_ned.map(paper_from_ned),
        body_rate_rad_s: rates.map(paper_body_from_frd),
        pose_covariance,
        source: odometry_source(ext[1]),
    })
}

// ---- HIL_GPS ----

/// Metres → cm in a u16 with UINT16_MAX = unknown (`None`, non-finite or negative).
fn accuracy_cm(m: Option<f64>) -> u16 {
    match m {
        Some(v) if v.is_finite() && v >= 0.0 => (v * 100.0).round().min(65534.0) as u16,
        _ => UNKNOWN_U16,
    }
}

fn accuracy_m(cm: u16) -> Option<f64> {
    (cm != UNKNOWN_U16).then(|| f64::from(cm) / 100.0)
}

/// m/s → cm/s in an i16, rounded, saturated.
fn speed_cm_s(v: f64) -> i16 {
    (v * 100.0).round().clamp(-32767.0, 32767.0) as i16
}

/// `a` ∈ [−3π, 3π] wrapped into (−π, π] (unchanged when already inside: exact).
fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::PI;
    if a > PI {
        a - 2.0 * PI
    } else if a <= -PI {
        a + 2.0 * PI
    } else {
        a
    }
}

/// Paper ψ → HIL_GPS yaw: NED heading in cdeg, 1..=36000 (36000 = north; 0 = not available).
fn yaw_cdeg(yaw_rad: Option<f64>) -> u16 {
    match yaw_rad {
        Some(psi) if psi.is_finite() => {
            let heading = ned_euler_from_paper([0.0, 0.0, psi])[2]
                .to_degrees()
                .rem_euclid(360.0);
            match (heading * 100.0).round() as u16 {
                0 => 36000,
                c => c.min(36000),
            }
        }
        _ => 0,
    }
}

/// HIL_GPS of `g` and its extension bytes (id, yaw). `None` when a position or velocity
/// value is non-finite or the latitude/longitude is out of range: integers cannot carry
/// that, so the fix is not sent (the sensor models never produce one).
pub(crate) fn gps_to_wire(g: &Gps) -> Option<(HIL_GPS_DATA, [u8; HIL_GPS_EXT])> {
    let position_ok = g.lat_deg.abs() <= 90.0 && g.lon_deg.abs() <= 180.0;
    if !position_ok || !g.alt_amsl_m.is_finite() || !g.velocity_m_s.iter().all(|v| v.is_finite()) {
        return None;
    }
    let [vn, ve, vd] = ned_from_paper(g.velocity_m_s).map(speed_cm_s);
    let (n, e) = (f64::from(vn), f64::from(ve));
    let cog = if vn == 0 && ve == 0 {
        UNKNOWN_U16
    } else {
        ((e.atan2(n).to_degrees() * 100.0).round() as i32).rem_euclid(36000) as u16
    };
    let yaw = yaw_cdeg(g.yaw_rad).to_le_bytes();
    let data = HIL_GPS_DATA {
        time_usec: g.time_usec,
        lat: deg_to_e7(g.lat_deg),
        lon: deg_to_e7(g.lon_deg),
        alt: (g.alt_amsl_m * 1000.0)
            .round()
            .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32,
        eph: accuracy_cm(g.eph_m),
        epv: accuracy_cm(g.epv_m),
        vel: n.hypot(e).round() as u16,
        vn,
        ve,
        vd,
        cog,
        fix_type: g.fix_type,
        satellites_visible: g.satellites_visible.unwrap_or(UNKNOWN_SATELLITES),
    };
    Some((data, [g.id, yaw[0], yaw[1]]))
}

/// HIL_GPS → [`Gps`]. `vel` and `cog` are not read (vn, ve carry the same, unrounded).
pub(crate) fn gps_from_wire(
    m: &HIL_GPS_DATA,
    ext: [u8; HIL_GPS_EXT],
) -> Result<Gps, HilDecodeError> {
    let id = HIL_GPS_ID;
    if m.lat.unsigned_abs() > 900_000_000 {
        return Err(out_of_range(id, "lat"));
    }
    if m.lon.unsigned_abs() > 1_800_000_000 {
        return Err(out_of_range(id, "lon"));
    }
    let yaw = u16::from_le_bytes([ext[1], ext[2]]);
    let yaw_rad = match yaw {
        0 => None,
        1..=36000 => {
            let heading = (f64::from(yaw) / 100.0).to_radians();
            Some(wrap_pi(paper_euler_from_ned([0.0, 0.0, heading])[2]))
        }
        _ => return Err(out_of_range(id, "yaw")),
    };
    let cm = |v: i16| f64::from(v) / 100.0;
    Ok(Gps {
        time_usec: m.time_usec,
        fix_type: m.fix_type,
        lat_deg: e7_to_deg(m.lat),
        lon_deg: e7_to_deg(m.lon),
        alt_amsl_m: f64::from(m.alt) / 1000.0,
        eph_m: accuracy_m(m.eph),
        epv_m: accuracy_m(m.epv),
        velocity_m_s: paper_from_ned([cm(m.vn), cm(m.ve), cm(m.vd)]),
        satellites_visible: (m.satellites_visible != UNKNOWN_SATELLITES)
            .then_some(m.satellites_visible),
        id: ext[0],
        yaw_rad,
    })
}

// ---- DEBUG_VECT "SWING" ----

/// DEBUG_VECT "SWING" of `swing` in the frame at `time_usec`: x = θ_l, y = φ_l, z = 0.
pub(crate) fn swing_to_wire(time_usec: u64, swing: &Swing) -> DEBUG_VECT_DATA {
    DEBUG_VECT_DATA {
        time_usec,
        x: swing.theta_l_rad as f32,
        y: swing.phi_l_rad as f32,
        z: 0.0,
        name: SWING_DEBUG_NAME.into(),
    }
}

/// DEBUG_VECT → (its `time_usec`, the swing angles); another name is not ours.
pub(crate) fn swing_from_wire(m: &DEBUG_VECT_DATA) -> Result<(u64, Swing), HilDecodeError> {
    if m.name.to_str() != Ok(SWING_DEBUG_NAME) {
        return Err(HilDecodeError::UnexpectedMessage(DEBUG_VECT_ID));
    }
    if !all_finite(&[m.x, m.y]) {
        return Err(non_finite(DEBUG_VECT_ID));
    }
    Ok((
        m.time_usec,
        Swing {
            theta_l_rad: f64::from(m.x),
            phi_l_rad: f64::from(m.y),
        },
    ))
}

// ---- BATTERY_STATUS ----

/// A cell voltage slot that holds nothing (common.xml: UINT16_MAX).
const CELL_UNUSED: u16 = u16::MAX;
/// The highest voltage one slot holds, mV (UINT16_MAX − 1).
const CELL_MAX_MV: u16 = u16::MAX - 1;

/// An optional quantity as the wire's integer (−1 = unknown), rounded and clamped to
/// [0, `max`] (a negative reading would read as "unknown" or worse).
fn known_or_minus_one(v: Option<f64>, scale: f64, max: f64) -> f64 {
    match v {
        Some(x) if x.is_finite() => (x * scale).round().clamp(0.0, max),
        _ => -1.0,
    }
}

/// BATTERY_STATUS of `b`: pack voltage in cell 0 (overflow in cell 1), the rest unused;
/// `None` when the voltage is not a finite number ≥ 0 (the message is then not sent).
pub(crate) fn battery_to_wire(b: &Battery) -> Option<BATTERY_STATUS_DATA> {
    if !(b.voltage_v.is_finite() && b.voltage_v >= 0.0) {
        return None;
    }
    let mv = (b.voltage_v * 1e3)
        .round()
        .min(2.0 * f64::from(CELL_MAX_MV)) as u32;
    let mut voltages = [CELL_UNUSED; 10];
    voltages[0] = mv.min(u32::from(CELL_MAX_MV)) as u16;
    if mv > u32::from(CELL_MAX_MV) {
        voltages[1] = (mv - u32::from(CELL_MAX_MV)) as u16;
    }
    // Current: cA; a charging (negative) current is allowed, −1 cA means unknown.
    let current_battery = match b.current_a {
        Some(a) if a.is_finite() => (a * 100.0).round().clamp(-32768.0, 32767.0) as i16,
        _ => -1,
    };
    Some(BATTERY_STATUS_DATA {
        current_consumed: known_or_minus_one(b.consumed_mah, 1.0, f64::from(i32::MAX)) as i32,
        energy_consumed: known_or_minus_one(b.energy_j, 0.01, f64::from(i32::MAX)) as i32,
        temperature: i16::MAX,
        voltages,
        current_battery,
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        battery_remaining: known_or_minus_one(b.remaining, 100.0, 100.0) as i8,
    })
}

/// BATTERY_STATUS → [`Battery`]: the valid cells summed (up to the first unused slot), −1
/// fields unknown. Errors: no voltage at all, battery `id` ≠ 0, a remaining charge outside
/// −1..=100 %, a consumed charge or energy below −1.
pub(crate) fn battery_from_wire(m: &BATTERY_STATUS_DATA) -> Result<Battery, HilDecodeError> {
    let id = BATTERY_STATUS_ID;
    if m.id != 0 {
        return Err(out_of_range(id, "id"));
    }
    let mv: u32 = m
        .voltages
        .iter()
        .take_while(|&&c| c != CELL_UNUSED)
        .map(|&c| u32::from(c))
        .sum();
    if m.voltages[0] == CELL_UNUSED {
        return Err(out_of_range(id, "voltages"));
    }
    let unknown_or = |v: i32, scale: f64, field| match v {
        -1 => Ok(None),
        v if v >= 0 => Ok(Some(f64::from(v) * scale)),
        _ => Err(out_of_range(id, field)),
    };
    let remaining = match m.battery_remaining {
        -1 => None,
        r @ 0..=100 => Some(f64::from(r) / 100.0),
        _ => return Err(out_of_range(id, "battery_remaining")),
    };
    Ok(Battery {
        voltage_v: f64::from(mv) * 1e-3,
        current_a: (m.current_battery != -1).then(|| f64::from(m.current_battery) * 0.01),
        consumed_mah: unknown_or(m.current_consumed, 1.0, "current_consumed")?,
        energy_j: unknown_or(m.energy_consumed, 100.0, "energy_consumed")?,
        remaining,
    })
}

impl SensorFrame {
    /// This frame with exactly the rounding and checks of the wire applied: what an
    /// autopilot's [`crate::SensorDecoder`] returns for the datagram
    /// [`crate::SensorEncoder::encode`] makes of it (float32 values, 1e-7° latitude and
    /// longitude, mm altitude, cm/s velocity, cm accuracies, 0.01° yaw, the quaternion round
    /// trip of the attitude, a measurement outside its frame's window dropped). `Err` when
    /// the decoder would reject the datagram (a non-finite value). The in-process runner
    /// feeds the autopilot `quantised()` frames so that it computes on the same numbers as
    /// over MAVLink.
    pub fn quantised(&self) -> Result<SensorFrame, HilDecodeError> {
        let odometry = match &self.odometry {
            Some(o) => {
                let (data, ext) = odometry_to_wire(o);
                let back = odometry_from_wire(&data, ext)?;
                measurement_attaches(self.time_usec, back.time_usec).then_some(back)
            }
            None => None,
        };
        let gps = match self.gps.as_ref().and_then(gps_to_wire) {
            Some((data, ext)) => {
                let back = gps_from_wire(&data, ext)?;
                measurement_attaches(self.time_usec, back.time_usec).then_some(back)
            }
            None => None,
        };
        let swing = match &self.swing {
            Some(s) => Some(swing_from_wire(&swing_to_wire(self.time_usec, s))?.1),
            None => None,
        };
        let battery = match self.battery.as_ref().and_then(battery_to_wire) {
            Some(data) => Some(battery_from_wire(&data)?),
            None => None,
        };
        let sensor = hil_sensor_from_wire(&hil_sensor_to_wire(self), [0])?;
        Ok(SensorFrame {
            time_usec: sensor.time_usec,
            reset: sensor.reset,
            imu: sensor.imu,
            mag: sensor.mag,
            baro: sensor.baro,
            gps,
            odometry,
            swing,
            battery,
        })
    }
}
