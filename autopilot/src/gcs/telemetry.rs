//! # Telemetry from the vehicle snapshot
//!
//! Input: a [`VehicleSnapshot`] (paper frame: x north, y west, z up; SI units; sim time),
//! filled by the shell each control tick from the state estimate, the flight-control
//! output, the commander and the mission store. Output: typed [`GcsOutbound`] messages in
//! MAVLink frames and units. Every frame change goes through `hil_wire::frames`:
//! positions/velocities `ned_from_paper`, Euler angles `ned_euler_from_paper`, body rates
//! `frd_from_paper_body`, the quaternion `ned_quaternion_from_paper_euler`. Geodetic
//! positions use the flat-earth [`GeoOrigin`] (the configured home latitude/longitude/
//! altitude, the same origin the navigator uses).
//!
//! ## The slung-load channel (plottable in QGroundControl's MAVLink inspector, MAVProxy
//! `graph NAMED_VALUE_FLOAT[SW_TH].value`, and the tools' CSV recorder)
//!
//! NAMED_VALUE_FLOAT, one message per name each period:
//!
//! | name       | quantity                                                  | unit  |
//! |------------|-----------------------------------------------------------|-------|
//! | `SW_TH`    | measured lateral swing θ_l (paper eq. 2 convention)        | rad   |
//! | `SW_PH`    | measured longitudinal swing φ_l                           | rad   |
//! | `SW_TH_E`  | CDKF estimate of θ_l                                      | rad   |
//! | `SW_PH_E`  | CDKF estimate of φ_l                                      | rad   |
//! | `SW_THD_E` | CDKF swing-rate estimate θ̇_l                              | rad/s |
//! | `SW_PHD_E` | CDKF swing-rate estimate φ̇_l                              | rad/s |
//! | `TD_N`     | ESO total disturbance, north (= paper x)                  | m/s²  |
//! | `TD_E`     | ESO total disturbance, east (= −paper y)                  | m/s²  |
//! | `TD_D`     | ESO total disturbance, down (= −paper z)                  | m/s²  |
//! | `SWX_TH`   | swing estimator's θ_l (`SWING_SRC`: sensor/accelerometer) | rad   |
//! | `SWX_PH`   | swing estimator's φ_l                                     | rad   |
//! | `SWX_THD`  | swing estimator's θ̇_l                                     | rad/s |
//! | `SWX_PHD`  | swing estimator's φ̇_l                                     | rad/s |
//! | `SW_SRC`   | what the swing estimate rests on: 0 swing sensor, 1 accelerometer only, 2 both, 3 prediction only (no measurement for 0.5 s), 4 cable slack | — |
//!
//! The measured angles are sent only once a measurement has arrived. DEBUG_VECT carries
//! two vectors (QGC's inspector keys messages by id, so one DEBUG_VECT name is the cleanest
//! to plot there): `SWING_E` = (θ̂_l, φ̂_l, |swing rate|) of the CDKF and `TD_NED` = (N, E,
//! D) m/s². The swing estimator's values (`SWX_*`, `SW_SRC`: the estimate `CTRL_OUTER = 2`
//! flies on) are sent while that controller flies; they are not duplicated in a
//! DEBUG_VECT, whose stream ground stations raise to the control rate.
//!
//! Setpoints (while the control core flies; not sent with the motors off):
//! POSITION_TARGET_LOCAL_NED carries the navigator's position, velocity, acceleration and
//! yaw setpoint (LOCAL_NED, yaw rate ignored), ATTITUDE_TARGET the attitude setpoint as a
//! quaternion, the body-rate setpoint and the collective thrust normalised by the rotors'
//! full thrust (PX4 streams both; traces of flights over MAVLink get the setpoints).
//!
//! Other honest choices: GPS_RAW_INT reports the simulator's position as a 3D fix (the
//! "GPS-like position" the state message gives us) with a configurable satellite count;
//! there is no airspeed sensor, so VFR_HUD airspeed = ground speed (still air); SYSTEM_TIME
//! carries the unix time the shell supplies (0 if none).

use super::messages::{
    Attitude, AttitudeQuaternion, AttitudeTarget, GcsOutbound, GlobalPositionInt, GpsRawInt,
    LocalPositionNed, PositionTargetLocalNed, ShortName, VfrHud,
};
use crate::commander::landed_state;
use crate::control::pbc::SwingEstimate;
use crate::types::{PositionSetpoint, SwingMeasurement, VehicleState};
use hil_wire::frames;
use hil_wire::GeoOrigin;

/// Everything telemetry needs from one control tick (paper frame, SI, sim time).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleSnapshot {
    /// Simulation time, s.
    pub time_s: f64,
    /// Unix time, µs, if the shell knows it (SYSTEM_TIME), else 0.
    pub unix_time_us: u64,
    /// State estimate.
    pub state: VehicleState,
    /// The estimate is valid.
    pub state_valid: bool,
    /// HIL sensor messages are arriving.
    pub sim_link_alive: bool,
    /// Latest swing measurement (if any arrived yet).
    pub swing_measured: Option<SwingMeasurement>,
    /// CDKF swing estimate.
    pub swing_estimate: SwingEstimate,
    /// The swing estimator's estimate (`estimation::swing_estimator`) while the swing
    /// controller flies on it.
    pub swing_observed: Option<SwingEstimate>,
    /// What that estimate rests on (`SourceUsed::code`: 0 sensor, 1 accelerometer, 2 both,
    /// 3 prediction only, 4 slack).
    pub swing_source: u8,
    /// ESO total-disturbance estimates [x, y, z], paper frame, m/s².
    pub total_disturbance: [f64; 3],
    /// Rotor thrusts, N (battery current).
    pub rotor_thrust_n: [f64; 4],
    /// Normalised rotor commands 0..1 (SERVO_OUTPUT_RAW, VFR_HUD throttle).
    pub rotor_command: [f64; 4],
    /// Armed.
    pub armed: bool,
    /// Motors may produce thrust.
    pub motors_enabled: bool,
    /// HEARTBEAT.base_mode.
    pub base_mode: u8,
    /// HEARTBEAT.custom_mode (PX4 layout).
    pub custom_mode: u32,
    /// HEARTBEAT.system_status (`MAV_STATE`).
    pub system_status: u8,
    /// `MAV_LANDED_STATE`.
    pub landed_state: u8,
    /// Home, local paper frame, m.
    pub home_m: Option<[f64; 3]>,
    /// Pre-arm checks pass.
    pub prearm_ok: bool,
    /// Current mission item.
    pub mission_seq: u16,
    /// Items stored.
    pub mission_total: u16,
    /// `MISSION_STATE`.
    pub mission_state: u8,
    /// The setpoints of the last control tick (None while the motors are off).
    pub setpoints: Option<SetpointSnapshot>,
    /// The EKF's ESTIMATOR_STATUS report while it flies the vehicle (None: the exact state
    /// is flown, no estimator runs).
    pub estimator: Option<crate::estimation::ekf::EstimatorReport>,
    /// SYS_STATUS sensor bits of the sensors that exist (None: no sensor information
    /// beyond the state, the IMU-and-exact-state bits of the `ideal` profile).
    pub sensor_bits: Option<SensorBits>,
    /// The newest GNSS fix from the simulator's receiver (GPS_RAW_INT reports it), if the
    /// sensing profile has one.
    pub gps_fix: Option<hil_wire::Gps>,
}

/// The setpoints of one control tick (paper frame, SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SetpointSnapshot {
    /// The navigator's position setpoint the outer loop tracked.
    pub position: PositionSetpoint,
    /// Attitude setpoint, paper Euler angles, rad.
    pub attitude_euler_rad: [f64; 3],
    /// Body-rate setpoint, paper body frame, rad/s.
    pub body_rate_rad_s: [f64; 3],
    /// Collective thrust / (rotors × full thrust), 0..1.
    pub thrust_normalised: f64,
}

/// `MAV_SYS_STATUS_SENSOR` sets for the sensors, as the vehicle sees them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SensorBits {
    /// Sensors that exist (have delivered data).
    pub present: u32,
    /// Sensors in use.
    pub enabled: u32,
    /// Sensors healthy (data fresh and accepted).
    pub health: u32,
}

impl VehicleSnapshot {
    /// Copy the commander's outputs (mode encoding, status, home, landed state).
    pub fn set_commander(&mut self, c: &crate::commander::CommanderOutputs) {
        self.armed = c.armed;
        self.motors_enabled = c.motors_enabled;
        self.base_mode = c.base_mode;
        self.custom_mode = c.custom_mode;
        self.system_status = c.system_status;
        self.landed_state = c.landed_state;
        self.home_m = c.home_m;
        self.prearm_ok = c.prearm_ok;
    }

    /// A disarmed vehicle at rest on the ground at the origin (tests, before the first tick).
    pub fn at_rest() -> Self {
        Self {
            landed_state: landed_state::ON_GROUND,
            ..Self::default()
        }
    }
}

/// GPS_RAW_INT of one receiver fix (paper-frame velocity → NED; unknown accuracies and
/// satellite count as MAVLink's "unknown" values).
fn gps_raw_from_fix(g: &hil_wire::Gps) -> GcsOutbound {
    let ground = g.velocity_m_s[0].hypot(g.velocity_m_s[1]);
    let cog = if ground > 0.2 {
        let ned = frames::ned_from_paper(g.velocity_m_s);
        (sat_u16(ned[1].atan2(ned[0]).to_degrees().rem_euclid(360.0) * 100.0)) % 36000
    } else {
        u16::MAX
    };
    // Accuracy in cm; UINT16_MAX means unknown, so a known one stops just below it.
    let cm = |m: Option<f64>| m.map_or(u16::MAX, |m| sat_u16(m * 100.0).min(u16::MAX - 1));
    GcsOutbound::GpsRawInt(GpsRawInt {
        time_usec: g.time_usec,
        fix_type: g.fix_type,
        lat_e7: sat_i32(g.lat_deg * 1e7),
        lon_e7: sat_i32(g.lon_deg * 1e7),
        alt_mm: sat_i32(g.alt_amsl_m * 1e3),
        eph: cm(g.eph_m),
        epv: cm(g.epv_m),
        vel_cm_s: sat_u16(ground * 100.0),
        cog_cdeg: cog,
        satellites: g.satellites_visible.unwrap_or(u8::MAX),
    })
}

/// Time since boot in ms (sim clock), saturating.
pub fn boot_ms(time_s: f64) -> u32 {
    sat_u64(time_s * 1e3).min(u64::from(u32::MAX)) as u32
}

/// Time since boot in µs (sim clock), saturating.
pub fn boot_us(time_s: f64) -> u64 {
    sat_u64(time_s * 1e6)
}

fn sat_u64(v: f64) -> u64 {
    if v.is_finite() && v > 0.0 {
        v.round().min(u64::MAX as f64) as u64
    } else {
        0
    }
}

fn sat_i32(v: f64) -> i32 {
    if v.is_finite() {
        v.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    } else {
        0
    }
}

fn sat_i16(v: f64) -> i16 {
    if v.is_finite() {
        v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
    } else {
        0
    }
}

fn sat_u16(v: f64) -> u16 {
    if v.is_finite() {
        v.round().clamp(0.0, f64::from(u16::MAX)) as u16
    } else {
        0
    }
}

fn f32s(v: [f64; 3]) -> [f32; 3] {
    v.map(|c| if c.is_finite() { c as f32 } else { 0.0 })
}

/// Heading (NED yaw) in [0, 360) degrees.
fn heading_deg(s: &VehicleState) -> f64 {
    let yaw = frames::ned_euler_from_paper(s.euler_rad)[2];
    yaw.to_degrees().rem_euclid(360.0)
}

/// Builds telemetry messages; holds the geodetic origin and the GPS figures.
#[derive(Debug, Clone, Copy)]
pub struct TelemetryBuilder {
    /// Local origin.
    pub origin: GeoOrigin,
    /// Satellites reported in GPS_RAW_INT.
    pub satellites: u8,
}

impl TelemetryBuilder {
    /// ATTITUDE.
    pub fn attitude(&self, s: &VehicleSnapshot) -> GcsOutbound {
        GcsOutbound::Attitude(Attitude {
            time_boot_ms: boot_ms(s.time_s),
            euler_rad: f32s(frames::ned_euler_from_paper(s.state.euler_rad)),
            rates_rad_s: f32s(frames::frd_from_paper_body(s.state.body_rate_rad_s)),
        })
    }

    /// ATTITUDE_QUATERNION.
    pub fn attitude_quaternion(&self, s: &VehicleSnapshot) -> GcsOutbound {
        let q = frames::ned_quaternion_from_paper_euler(s.state.euler_rad);
        let q = if q.iter().all(|c| c.is_finite()) {
            q.map(|c| c as f32)
        } else {
            [1.0, 0.0, 0.0, 0.0]
        };
        GcsOutbound::AttitudeQuaternion(AttitudeQuaternion {
            time_boot_ms: boot_ms(s.time_s),
            q,
            rates_rad_s: f32s(frames::frd_from_paper_body(s.state.body_rate_rad_s)),
        })
    }

    /// ESTIMATOR_STATUS, while an estimator flies the vehicle.
    pub fn estimator_status(&self, s: &VehicleSnapshot) -> Option<GcsOutbound> {
        let r = s.estimator?;
        let f = |v: f64| if v.is_finite() { v as f32 } else { 0.0 };
        Some(GcsOutbound::EstimatorStatus(
            super::messages::EstimatorStatus {
                time_us: boot_us(s.time_s),
                flags: r.flags,
                vel_ratio: f(r.vel_ratio),
                pos_horiz_ratio: f(r.pos_horiz_ratio),
                pos_vert_ratio: f(r.pos_vert_ratio),
                mag_ratio: f(r.mag_ratio),
                hagl_ratio: f(r.hagl_ratio),
                tas_ratio: f(r.tas_ratio),
                pos_horiz_accuracy_m: f(r.pos_horiz_accuracy_m),
                pos_vert_accuracy_m: f(r.pos_vert_accuracy_m),
            },
        ))
    }

    /// LOCAL_POSITION_NED.
    pub fn local_position(&self, s: &VehicleSnapshot) -> GcsOutbound {
        GcsOutbound::LocalPositionNed(LocalPositionNed {
            time_boot_ms: boot_ms(s.time_s),
            position_m: f32s(frames::ned_from_paper(s.state.position_m)),
            velocity_m_s: f32s(frames::ned_from_paper(s.state.velocity_m_s)),
        })
    }

    /// GLOBAL_POSITION_INT (altitude above home; above the origin before home is set).
    pub fn global_position(&self, s: &VehicleSnapshot) -> GcsOutbound {
        let p = s.state.position_m;
        let (lat_e7, lon_e7) = self.origin.to_global_e7(p[0], p[1]);
        let home_z = s.home_m.map_or(0.0, |h| h[2]);
        let v = frames::ned_from_paper(s.state.velocity_m_s);
        GcsOutbound::GlobalPositionInt(GlobalPositionInt {
            time_boot_ms: boot_ms(s.time_s),
            lat_e7,
            lon_e7,
            alt_mm: sat_i32(self.origin.amsl_from_z(p[2]) * 1e3),
            relative_alt_mm: sat_i32((p[2] - home_z) * 1e3),
            velocity_cm_s: v.map(|c| sat_i16(c * 100.0)),
            hdg_cdeg: (sat_u16(heading_deg(&s.state) * 100.0)) % 36000,
        })
    }

    /// Is the estimate there to report? The exact state (`ideal`) always is once the
    /// simulator link is up; an estimator's once it runs (PX4 sends LOCAL_POSITION_NED,
    /// GLOBAL_POSITION_INT and ATTITUDE only from a running estimator, never zeros that
    /// look like a position).
    pub fn estimate_reportable(s: &VehicleSnapshot) -> bool {
        s.sensor_bits.is_none() || (s.estimator.is_some() && s.state_valid)
    }

    /// GPS_RAW_INT: the receiver's newest fix as the simulator sent it (fix type, satellites
    /// and accuracies included: a dropout is reported as one), when the sensing profile has
    /// a GNSS receiver; no GPS (fix type 0) when an estimator flies without one; in the
    /// `ideal` profile the state's position as a 3D fix (no fix without a valid state).
    pub fn gps_raw(&self, s: &VehicleSnapshot) -> GcsOutbound {
        if let Some(g) = &s.gps_fix {
            return gps_raw_from_fix(g);
        }
        if s.sensor_bits.is_some() {
            return GcsOutbound::GpsRawInt(GpsRawInt {
                time_usec: boot_us(s.time_s),
                fix_type: 0,
                eph: u16::MAX,
                epv: u16::MAX,
                cog_cdeg: u16::MAX,
                ..GpsRawInt::default()
            });
        }
        let p = s.state.position_m;
        let (lat_e7, lon_e7) = self.origin.to_global_e7(p[0], p[1]);
        let v = s.state.velocity_m_s;
        let ground = v[0].hypot(v[1]);
        // Course over ground is undefined when (almost) standing still.
        let cog = if ground > 0.2 {
            let ned = frames::ned_from_paper(v);
            (sat_u16(ned[1].atan2(ned[0]).to_degrees().rem_euclid(360.0) * 100.0)) % 36000
        } else {
            u16::MAX
        };
        let valid = s.state_valid && s.sim_link_alive;
        GcsOutbound::GpsRawInt(GpsRawInt {
            time_usec: boot_us(s.time_s),
            fix_type: if valid { 3 } else { 1 },
            lat_e7,
            lon_e7,
            alt_mm: sat_i32(self.origin.amsl_from_z(p[2]) * 1e3),
            eph: 80,
            epv: 120,
            vel_cm_s: sat_u16(ground * 100.0),
            cog_cdeg: cog,
            satellites: if valid { self.satellites } else { 0 },
        })
    }

    /// VFR_HUD.
    pub fn vfr_hud(&self, s: &VehicleSnapshot) -> GcsOutbound {
        let v = s.state.velocity_m_s;
        let ground = v[0].hypot(v[1]);
        let throttle = s.rotor_command.iter().sum::<f64>() * 25.0;
        GcsOutbound::VfrHud(VfrHud {
            airspeed: f32s([ground, 0.0, 0.0])[0],
            groundspeed: f32s([ground, 0.0, 0.0])[0],
            alt_m: f32s([self.origin.amsl_from_z(s.state.position_m[2]), 0.0, 0.0])[0],
            climb_m_s: f32s([v[2], 0.0, 0.0])[0],
            heading_deg: (sat_i16(heading_deg(&s.state))) % 360,
            throttle_pct: sat_u16(throttle).min(100),
        })
    }

    /// POSITION_TARGET_LOCAL_NED (None while the motors are off).
    pub fn position_target(&self, s: &VehicleSnapshot) -> Option<GcsOutbound> {
        let sp = s.setpoints?.position;
        let yaw = frames::ned_euler_from_paper([0.0, 0.0, sp.yaw_rad])[2];
        Some(GcsOutbound::PositionTargetLocalNed(
            PositionTargetLocalNed {
                time_boot_ms: boot_ms(s.time_s),
                position_m: f32s(frames::ned_from_paper(sp.position_m)),
                velocity_m_s: f32s(frames::ned_from_paper(sp.velocity_m_s)),
                acceleration_m_s2: f32s(frames::ned_from_paper(sp.acceleration_m_s2)),
                yaw_rad: f32s([yaw, 0.0, 0.0])[0],
            },
        ))
    }

    /// ATTITUDE_TARGET (None while the motors are off).
    pub fn attitude_target(&self, s: &VehicleSnapshot) -> Option<GcsOutbound> {
        let sp = s.setpoints?;
        let q = frames::ned_quaternion_from_paper_euler(sp.attitude_euler_rad);
        let q = if q.iter().all(|c| c.is_finite()) {
            q.map(|c| c as f32)
        } else {
            [1.0, 0.0, 0.0, 0.0]
        };
        let thrust = if sp.thrust_normalised.is_finite() {
            sp.thrust_normalised.clamp(0.0, 1.0) as f32
        } else {
            0.0
        };
        Some(GcsOutbound::AttitudeTarget(AttitudeTarget {
            time_boot_ms: boot_ms(s.time_s),
            q,
            body_rates_rad_s: f32s(frames::frd_from_paper_body(sp.body_rate_rad_s)),
            thrust,
        }))
    }

    /// SERVO_OUTPUT_RAW: rotor commands 0..1 as 1000–2000 µs.
    pub fn servo_output(&self, s: &VehicleSnapshot) -> GcsOutbound {
        GcsOutbound::ServoOutputRaw {
            time_usec: (boot_us(s.time_s) & u64::from(u32::MAX)) as u32,
            servo_us: s.rotor_command.map(|u| {
                let u = if u.is_finite() {
                    u.clamp(0.0, 1.0)
                } else {
                    0.0
                };
                1000 + (u * 1000.0).round() as u16
            }),
        }
    }

    /// The NAMED_VALUE_FLOAT slung-load set (see the module table), in order.
    pub fn slung_named_values(&self, s: &VehicleSnapshot, mut emit: impl FnMut(GcsOutbound)) {
        let t = boot_ms(s.time_s);
        let mut put = |name: &str, v: f64| {
            if v.is_finite() {
                emit(GcsOutbound::NamedValueFloat {
                    time_boot_ms: t,
                    name: ShortName::new(name),
                    value: v as f32,
                });
            }
        };
        if let Some(m) = s.swing_measured {
            put("SW_TH", m.theta_l_rad);
            put("SW_PH", m.phi_l_rad);
        }
        let e = s.swing_estimate;
        put("SW_TH_E", e.theta_l_rad);
        put("SW_PH_E", e.phi_l_rad);
        put("SW_THD_E", e.theta_l_rate_rad_s);
        put("SW_PHD_E", e.phi_l_rate_rad_s);
        let td = frames::ned_from_paper(s.total_disturbance);
        put("TD_N", td[0]);
        put("TD_E", td[1]);
        put("TD_D", td[2]);
        if let Some(x) = s.swing_observed {
            put("SWX_TH", x.theta_l_rad);
            put("SWX_PH", x.phi_l_rad);
            put("SWX_THD", x.theta_l_rate_rad_s);
            put("SWX_PHD", x.phi_l_rate_rad_s);
            put("SW_SRC", f64::from(s.swing_source));
        }
    }

    /// The DEBUG_VECT slung-load vectors `SWING_E` and `TD_NED`.
    pub fn slung_debug_vects(&self, s: &VehicleSnapshot, mut emit: impl FnMut(GcsOutbound)) {
        let t = boot_us(s.time_s);
        let e = s.swing_estimate;
        let rate = e.theta_l_rate_rad_s.hypot(e.phi_l_rate_rad_s);
        emit(GcsOutbound::DebugVect {
            time_usec: t,
            name: ShortName::new("SWING_E"),
            xyz: f32s([e.theta_l_rad, e.phi_l_rad, rate]),
        });
        emit(GcsOutbound::DebugVect {
            time_usec: t,
            name: ShortName::new("TD_NED"),
            xyz: f32s(frames::ned_from_paper(s.total_disturbance)),
        });
    }
}
