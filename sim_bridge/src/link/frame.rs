//! # Sensor readings → the HIL link's typed frame (pure)
//!
//! Input: the [`SensorReadings`] of one exchange (paper frames, SI; `crate::sensors`), the
//! frame's `time_usec` and whether it is frame 0. Output: the [`SensorFrame`] the encoder
//! puts on the wire (`hil_wire`). The SITL shell (`main.rs`) and the in-process runner
//! (`mission`) both build their frames here, so the autopilot gets the same groups either
//! way. Group by group (what each sensing profile sends follows from which sensors it has):
//!
//! | reading | frame group | message |
//! |---|---|---|
//! | `imu` | `imu` | HIL_SENSOR accel + gyro |
//! | `mag` | `mag` (gauss, body) | HIL_SENSOR mag |
//! | `baro` | `baro` (Pa, pressure altitude, °C) | HIL_SENSOR abs_pressure, pressure_alt, temperature |
//! | `gps` | `gps`, measured at `sample_time_s` | HIL_GPS |
//! | `state` (`ideal`) | `odometry`, exact, measured at the frame's instant | ODOMETRY |
//! | `mocap` | `odometry`, pose only, measured at `sample_time_s`, covariance from its σ | ODOMETRY |
//! | `swing` | `swing` | DEBUG_VECT "SWING" |
//! | `battery` | `battery` (V, A, mAh, J, fraction) | BATTERY_STATUS |
//!
//! One ODOMETRY per frame: if a configuration has both the exact state and motion capture,
//! the exact state is sent. Sample instants become µs of simulation time (rounded).

use crate::sensors::SensorReadings;
use hil_wire::{Baro, Battery, Gps, Imu, Mag, Odometry, PoseCovariance, SensorFrame, Swing};

/// A simulation time in s as µs (rounded, ≥ 0).
fn micros(time_s: f64) -> u64 {
    let us = (time_s * 1e6).round();
    if us.is_finite() && us > 0.0 {
        us as u64
    } else {
        0
    }
}

/// The typed frame of `readings` at `time_usec` (`reset` on frame 0 of a run).
pub fn sensor_frame(time_usec: u64, reset: bool, readings: &SensorReadings) -> SensorFrame {
    let odometry = match (readings.state, readings.mocap) {
        (Some(s), _) => Some(Odometry::exact(
            time_usec,
            s.position_m,
            s.velocity_m_s,
            s.euler_rad,
            s.body_rate_rad_s,
        )),
        (None, Some(m)) => Some(Odometry::mocap(
            micros(m.sample_time_s),
            m.position_m,
            m.euler_rad,
            PoseCovariance::from_std(m.position_std_m, m.attitude_std_rad),
        )),
        (None, None) => None,
    };
    SensorFrame {
        time_usec,
        reset,
        imu: readings.imu.map(|s| Imu {
            specific_force_m_s2: s.specific_force_m_s2,
            gyro_rad_s: s.angular_rate_rad_s,
        }),
        mag: readings.mag.map(|s| Mag {
            field_gauss: s.field_gauss,
        }),
        baro: readings.baro.map(|s| Baro {
            pressure_pa: s.pressure_pa,
            pressure_altitude_m: s.pressure_altitude_m,
            temperature_degc: s.temperature_c,
        }),
        gps: readings.gps.map(|g| Gps {
            time_usec: micros(g.sample_time_s),
            fix_type: g.fix_type.mavlink_value(),
            lat_deg: g.latitude_deg,
            lon_deg: g.longitude_deg,
            alt_amsl_m: g.altitude_msl_m,
            eph_m: Some(g.eph_m),
            epv_m: Some(g.epv_m),
            velocity_m_s: g.velocity_m_s,
            satellites_visible: Some(g.satellites),
            id: 0,
            yaw_rad: None,
        }),
        odometry,
        swing: readings.swing.map(|s| Swing {
            theta_l_rad: s.swing_rad[0],
            phi_l_rad: s.swing_rad[1],
        }),
        battery: readings.battery.map(|b| Battery {
            voltage_v: b.voltage_v,
            current_a: Some(b.current_a),
            consumed_mah: Some(b.consumed_mah),
            energy_j: Some(b.energy_j),
            remaining: Some(b.remaining),
        }),
    }
}
