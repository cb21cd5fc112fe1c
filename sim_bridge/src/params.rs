//! # Plant configuration: one TOML file for the whole plant
//!
//! Input: TOML text (or a file path); output: a validated [`PlantConfig`] or a
//! [`ConfigError`] naming the file and the offending field. Never panics.
//!
//! Layout (see the shipped, commented `sim_bridge/config/plant.toml`, which parses to exactly
//! `PlantConfig::default()`):
//!
//! ```toml
//! physics_rate_hz = 1000.0   # RK4 rate, Hz
//! seed = 0                   # run seed for every noise stream
//! [physical]                 # paper Table 1 (model::PhysicalParams)
//! [rotor]                    # eqs. 16–19 constants and motor lag (rotor::RotorParams)
//! [sensors]                  # + [sensors.home], .state, .imu, .mag, .baro, .gps, .mocap, .swing
//! [disturbance]              # + [disturbance.wind], [[disturbance.swing_kicks]],
//!                            #   [[disturbance.gps_dropouts]]
//! [battery]                  # the flight battery (battery::BatteryParams)
//! ```
//!
//! The `[sensors]` table starts from a sensing profile (`ideal` unless the caller picks one:
//! [`PlantConfig::from_toml_str_with_sensing`]) and the file's `[sensors]` keys override it.
//!
//! Units SI (the unit is part of every key name). Every table and key is optional: missing
//! ones take the defaults (`#[serde(default)]`); unknown keys and wrong types are rejected
//! with the toml parser's message (it names the key and the line). After parsing,
//! [`PlantConfig::validate`] checks the values (positive masses, cable length and inertia,
//! finite numbers, physics rate in [100, 100000] Hz, sensor rates in [0, physics rate], an
//! IMU rate that divides the physics rate, latencies in [0, 0.2] s, home and magnetic-field
//! angles in range, non-negative noise and drag, positive dropout durations, …).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::battery::BatteryParams;
use crate::disturbance::{DisturbanceParams, Disturbances};
use crate::model::PhysicalParams;
use crate::rotor::{RotorParams, RotorSet};
use crate::sensors::gps::GPS_LATENCY_MAX_S;
use crate::sensors::mocap::MOCAP_LATENCY_MAX_S;
use crate::sensors::{SensingProfile, SensorParams, SensorSuite};

/// Lowest accepted physics rate, Hz.
pub const PHYSICS_RATE_MIN_HZ: f64 = 100.0;
/// Highest accepted physics rate, Hz.
pub const PHYSICS_RATE_MAX_HZ: f64 = 100_000.0;

/// Origin reported by [`PlantConfig::validate`] for a configuration not read from a file.
pub const IN_MEMORY_ORIGIN: &str = "<in-memory config>";

/// A configuration that could not be read, parsed or accepted.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file's path.
        file: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// Not valid TOML, a wrong type, or an unknown key (`message` names key and line).
    #[error("{file}: {message}")]
    Parse {
        /// Where the text came from (a path, or a caller-given name).
        file: String,
        /// The parser's message.
        message: String,
    },
    /// Parsed, but a value is out of range.
    #[error("{file}: invalid `{field}`: {reason}")]
    Invalid {
        /// Where the configuration came from.
        file: String,
        /// Dotted path of the field, e.g. `physical.cable_length_m`.
        field: String,
        /// What is wrong, with the value found.
        reason: String,
    },
    /// The configuration could not be written as TOML.
    #[error("cannot write the configuration as TOML: {message}")]
    Serialize {
        /// The serializer's message.
        message: String,
    },
}

/// Everything the plant needs. Missing keys take these defaults; unknown keys are errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantConfig {
    /// Physics rate (RK4 steps per simulated second), Hz, in [100, 100000]. Default 1000.
    pub physics_rate_hz: f64,
    /// Run seed of every noise stream (sensors, gusts), ≥ 0. Default 0.
    pub seed: u64,
    /// Masses, cable length, inertia, gravity (paper Table 1).
    pub physical: PhysicalParams,
    /// Rotor geometry, limits and lag (eqs. 16–19).
    pub rotor: RotorParams,
    /// Sensor rates and noise.
    pub sensors: SensorParams,
    /// Swing kicks and wind.
    pub disturbance: DisturbanceParams,
    /// The flight battery (capacity, cells, sag, floor).
    pub battery: BatteryParams,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            physics_rate_hz: 1000.0,
            seed: 0,
            physical: PhysicalParams::default(),
            rotor: RotorParams::default(),
            sensors: SensorParams::default(),
            disturbance: DisturbanceParams::default(),
            battery: BatteryParams::default(),
        }
    }
}

impl PlantConfig {
    /// Parses and validates TOML `text` on the `ideal` sensing profile (the defaults);
    /// `origin` (a path or a name) is quoted in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        Self::from_toml_str_with_sensing(text, origin, SensingProfile::Ideal)
    }

    /// Parses and validates TOML `text` with the sensors of profile `sensing`, overlaid by
    /// the `[sensors]` keys `text` writes (see [`crate::sensors::profile`]).
    pub fn from_toml_str_with_sensing(
        text: &str,
        origin: &str,
        sensing: SensingProfile,
    ) -> Result<Self, ConfigError> {
        let parse = |e: toml::de::Error| ConfigError::Parse {
            file: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        };
        // Parsed once as it stands, for the parser's messages (key and line) on a bad file.
        let plain: Self = toml::from_str(text).map_err(parse)?;
        let cfg = if sensing.is_ideal() {
            // `ideal` is the defaults: the overlay would change nothing.
            plain
        } else {
            let table: toml::Table = toml::from_str(text).map_err(parse)?;
            Self::overlay_sensing(table, origin, sensing)?
        };
        cfg.validate_as(origin)?;
        Ok(cfg)
    }

    /// The configuration of the top-level `table` (a `plant.toml` or a scenario's `[plant]`
    /// table, already known to parse) with the sensors of `sensing` overlaid by `table`'s
    /// `[sensors]` keys. Not validated.
    pub fn overlay_sensing(
        mut table: toml::Table,
        origin: &str,
        sensing: SensingProfile,
    ) -> Result<Self, ConfigError> {
        let mut sensors = sensing
            .sensors_table()
            .map_err(|message| ConfigError::Parse {
                file: sensing.origin(),
                message,
            })?;
        match table.remove("sensors") {
            None => {}
            Some(toml::Value::Table(own)) => overlay(&mut sensors, own),
            Some(other) => {
                return Err(ConfigError::Parse {
                    file: origin.to_string(),
                    message: format!("`sensors` must be a table, got {}", other.type_str()),
                })
            }
        }
        table.insert("sensors".into(), toml::Value::Table(sensors));
        toml::Value::Table(table)
            .try_into::<Self>()
            .map_err(|e| ConfigError::Parse {
                file: origin.to_string(),
                message: e.to_string().trim_end().to_string(),
            })
    }

    /// Reads, parses and validates the TOML file at `path` (`ideal` sensing).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::load_with_sensing(path, SensingProfile::Ideal)
    }

    /// Reads, parses and validates the TOML file at `path` with the sensors of `sensing`
    /// overlaid by the file's `[sensors]` keys.
    pub fn load_with_sensing(path: &Path, sensing: SensingProfile) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            file: origin.clone(),
            source,
        })?;
        Self::from_toml_str_with_sensing(&text, &origin, sensing)
    }

    /// Checks every value; errors name the field and [`IN_MEMORY_ORIGIN`] as the file.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_as(IN_MEMORY_ORIGIN)
    }

    /// Like [`PlantConfig::validate`], naming `origin` as the file in errors.
    pub fn validate_as(&self, origin: &str) -> Result<(), ConfigError> {
        self.check()
            .map_err(|(field, reason)| ConfigError::Invalid {
                file: origin.to_string(),
                field,
                reason,
            })
    }

    /// The physics step 1 / physics_rate_hz, s.
    pub fn physics_dt_s(&self) -> f64 {
        1.0 / self.physics_rate_hz
    }

    /// The configuration as TOML text (parses back to an equal configuration).
    pub fn to_toml_string(&self) -> Result<String, ConfigError> {
        toml::to_string(self).map_err(|e| ConfigError::Serialize {
            message: e.to_string(),
        })
    }

    /// Rotors built from `rotor`.
    pub fn rotor_set(&self) -> RotorSet {
        RotorSet::new(&self.rotor)
    }

    /// Sensors built from `sensors`, seeded with `seed`, with the IMU using `physical`'s g
    /// and the GPS dropouts of `disturbance.gps_dropouts`.
    pub fn sensor_suite(&self) -> SensorSuite {
        SensorSuite::with_dropouts(
            &self.sensors,
            self.seed,
            self.physical.gravity_m_s2,
            &self.disturbance.gps_dropouts,
        )
    }

    /// Disturbances built from `disturbance`, seeded with `seed`.
    pub fn disturbances(&self) -> Disturbances {
        Disturbances::new(&self.disturbance, self.seed)
    }

    /// The first problem found, as (field, reason).
    fn check(&self) -> Result<(), (String, String)> {
        let rate = self.physics_rate_hz;
        if !(rate.is_finite() && (PHYSICS_RATE_MIN_HZ..=PHYSICS_RATE_MAX_HZ).contains(&rate)) {
            return Err((
                "physics_rate_hz".into(),
                format!("must be in [{PHYSICS_RATE_MIN_HZ}, {PHYSICS_RATE_MAX_HZ}] Hz, got {rate}"),
            ));
        }

        let p = &self.physical;
        positive("physical.quad_mass_kg", p.quad_mass_kg)?;
        positive("physical.payload_mass_kg", p.payload_mass_kg)?;
        positive("physical.cable_length_m", p.cable_length_m)?;
        for (i, &v) in p.inertia_kg_m2.iter().enumerate() {
            positive(&format!("physical.inertia_kg_m2[{i}]"), v)?;
        }
        positive("physical.gravity_m_s2", p.gravity_m_s2)?;

        let r = &self.rotor;
        positive("rotor.arm_length_m", r.arm_length_m)?;
        positive("rotor.thrust_max_n", r.thrust_max_n)?;
        non_negative("rotor.torque_coefficient_m", r.torque_coefficient_m)?;
        non_negative("rotor.motor_time_constant_s", r.motor_time_constant_s)?;

        check_sensors(&self.sensors, rate)?;
        self.battery
            .check()
            .map_err(|(field, reason)| (format!("battery.{field}"), reason))?;

        let d = &self.disturbance;
        for (i, k) in d.swing_kicks.iter().enumerate() {
            non_negative(&format!("disturbance.swing_kicks[{i}].time_s"), k.time_s)?;
            for (j, &v) in k.delta_rate_rad_s.iter().enumerate() {
                finite(
                    &format!("disturbance.swing_kicks[{i}].delta_rate_rad_s[{j}]"),
                    v,
                )?;
            }
        }
        let w = &d.wind;
        for i in 0..3 {
            finite(
                &format!("disturbance.wind.mean_velocity_m_s[{i}]"),
                w.mean_velocity_m_s[i],
            )?;
            non_negative(
                &format!("disturbance.wind.gust_amplitude_m_s[{i}]"),
                w.gust_amplitude_m_s[i],
            )?;
            finite(
                &format!("disturbance.wind.vehicle_force_n[{i}]"),
                w.vehicle_force_n[i],
            )?;
            finite(
                &format!("disturbance.wind.payload_force_n[{i}]"),
                w.payload_force_n[i],
            )?;
        }
        positive("disturbance.wind.gust_period_s", w.gust_period_s)?;
        positive(
            "disturbance.wind.gust_time_constant_s",
            w.gust_time_constant_s,
        )?;
        positive(
            "disturbance.wind.gust_update_period_s",
            w.gust_update_period_s,
        )?;
        for (i, g) in d.gps_dropouts.iter().enumerate() {
            non_negative(&format!("disturbance.gps_dropouts[{i}].start_s"), g.start_s)?;
            positive(
                &format!("disturbance.gps_dropouts[{i}].duration_s"),
                g.duration_s,
            )?;
        }
        non_negative(
            "disturbance.wind.vehicle_drag_n_s2_m2",
            w.vehicle_drag_n_s2_m2,
        )?;
        non_negative(
            "disturbance.wind.payload_drag_n_s2_m2",
            w.payload_drag_n_s2_m2,
        )?;
        Ok(())
    }
}

/// The `[sensors]` checks (rates against the physics rate `physics_rate_hz`).
fn check_sensors(s: &SensorParams, physics_rate_hz: f64) -> Result<(), (String, String)> {
    let h = &s.home;
    in_range("sensors.home.latitude_deg", h.latitude_deg, -89.0, 89.0)?;
    in_range("sensors.home.longitude_deg", h.longitude_deg, -180.0, 180.0)?;
    in_range(
        "sensors.home.altitude_msl_m",
        h.altitude_msl_m,
        -500.0,
        9000.0,
    )?;

    let st = &s.state;
    sensor_rate("sensors.state.rate_hz", st.rate_hz, physics_rate_hz)?;
    sensor_rate(
        "sensors.battery.rate_hz",
        s.battery.rate_hz,
        physics_rate_hz,
    )?;
    non_negative("sensors.state.position_std_m", st.position_std_m)?;
    non_negative("sensors.state.velocity_std_m_s", st.velocity_std_m_s)?;
    non_negative("sensors.state.attitude_std_rad", st.attitude_std_rad)?;
    non_negative("sensors.state.body_rate_std_rad_s", st.body_rate_std_rad_s)?;

    let i = &s.imu;
    sensor_rate("sensors.imu.rate_hz", i.rate_hz, physics_rate_hz)?;
    if i.rate_hz > 0.0 {
        let ratio = physics_rate_hz / i.rate_hz;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio {
            return Err((
                "sensors.imu.rate_hz".into(),
                format!(
                    "must divide physics_rate_hz = {physics_rate_hz} Hz (a whole number of \
                     physics steps per sample), got {}",
                    i.rate_hz
                ),
            ));
        }
    }
    for (field, v) in [
        ("sensors.imu.accel_std_m_s2", i.accel_std_m_s2),
        ("sensors.imu.gyro_std_rad_s", i.gyro_std_rad_s),
        (
            "sensors.imu.accel_noise_density_m_s2_rt_hz",
            i.accel_noise_density_m_s2_rt_hz,
        ),
        (
            "sensors.imu.gyro_noise_density_rad_s_rt_hz",
            i.gyro_noise_density_rad_s_rt_hz,
        ),
        (
            "sensors.imu.accel_bias_random_walk_m_s3_rt_hz",
            i.accel_bias_random_walk_m_s3_rt_hz,
        ),
        (
            "sensors.imu.gyro_bias_random_walk_rad_s2_rt_hz",
            i.gyro_bias_random_walk_rad_s2_rt_hz,
        ),
        (
            "sensors.imu.accel_bias_correlation_time_s",
            i.accel_bias_correlation_time_s,
        ),
        (
            "sensors.imu.gyro_bias_correlation_time_s",
            i.gyro_bias_correlation_time_s,
        ),
        (
            "sensors.imu.accel_turn_on_bias_std_m_s2",
            i.accel_turn_on_bias_std_m_s2,
        ),
        (
            "sensors.imu.gyro_turn_on_bias_std_rad_s",
            i.gyro_turn_on_bias_std_rad_s,
        ),
    ] {
        non_negative(field, v)?;
    }

    let m = &s.mag;
    sensor_rate("sensors.mag.rate_hz", m.rate_hz, physics_rate_hz)?;
    in_range(
        "sensors.mag.field_intensity_gauss",
        m.field_intensity_gauss,
        1e-6,
        1.0,
    )?;
    in_range(
        "sensors.mag.inclination_deg",
        m.inclination_deg,
        -90.0,
        90.0,
    )?;
    in_range(
        "sensors.mag.declination_deg",
        m.declination_deg,
        -180.0,
        180.0,
    )?;
    for k in 0..3 {
        non_negative(
            &format!("sensors.mag.noise_std_gauss[{k}]"),
            m.noise_std_gauss[k],
        )?;
        finite(&format!("sensors.mag.offset_gauss[{k}]"), m.offset_gauss[k])?;
    }

    let b = &s.baro;
    sensor_rate("sensors.baro.rate_hz", b.rate_hz, physics_rate_hz)?;
    non_negative("sensors.baro.noise_std_pa", b.noise_std_pa)?;
    non_negative("sensors.baro.drift_std_pa", b.drift_std_pa)?;
    non_negative(
        "sensors.baro.drift_correlation_time_s",
        b.drift_correlation_time_s,
    )?;
    in_range("sensors.baro.offset_pa", b.offset_pa, -10_000.0, 10_000.0)?;

    let g = &s.gps;
    sensor_rate("sensors.gps.rate_hz", g.rate_hz, physics_rate_hz)?;
    in_range("sensors.gps.latency_s", g.latency_s, 0.0, GPS_LATENCY_MAX_S)?;
    non_negative("sensors.gps.horizontal_std_m", g.horizontal_std_m)?;
    non_negative("sensors.gps.vertical_std_m", g.vertical_std_m)?;
    non_negative(
        "sensors.gps.position_correlation_time_s",
        g.position_correlation_time_s,
    )?;
    non_negative(
        "sensors.gps.velocity_horizontal_std_m_s",
        g.velocity_horizontal_std_m_s,
    )?;
    non_negative(
        "sensors.gps.velocity_vertical_std_m_s",
        g.velocity_vertical_std_m_s,
    )?;
    if !g.fix_type.is_3d_or_better() {
        return Err((
            "sensors.gps.fix_type".into(),
            format!(
                "the fix while tracking must be \"3d\", \"dgps\", \"rtk_float\" or \
                 \"rtk_fixed\" (dropouts report \"no_fix\" by themselves), got {:?}",
                g.fix_type
            ),
        ));
    }
    if g.satellites > 50 {
        return Err((
            "sensors.gps.satellites".into(),
            format!("must be in [0, 50], got {}", g.satellites),
        ));
    }

    let c = &s.mocap;
    sensor_rate("sensors.mocap.rate_hz", c.rate_hz, physics_rate_hz)?;
    in_range(
        "sensors.mocap.latency_s",
        c.latency_s,
        0.0,
        MOCAP_LATENCY_MAX_S,
    )?;
    non_negative("sensors.mocap.position_std_m", c.position_std_m)?;
    non_negative("sensors.mocap.attitude_std_rad", c.attitude_std_rad)?;

    let w = &s.swing;
    sensor_rate("sensors.swing.rate_hz", w.rate_hz, physics_rate_hz)?;
    non_negative("sensors.swing.angle_variance_rad2", w.angle_variance_rad2)?;
    Ok(())
}

/// `over`'s keys written into `base`: sub-tables merged key by key, anything else replaced.
fn overlay(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => overlay(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn in_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<(), (String, String)> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err((field.into(), format!("must be in [{lo}, {hi}], got {v}")))
    }
}

fn finite(field: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() {
        Ok(())
    } else {
        Err((field.into(), format!("must be finite, got {v}")))
    }
}

fn positive(field: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err((field.into(), format!("must be finite and > 0, got {v}")))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err((field.into(), format!("must be finite and ≥ 0, got {v}")))
    }
}

fn sensor_rate(field: &str, v: f64, physics_rate_hz: f64) -> Result<(), (String, String)> {
    if v.is_finite() && (0.0..=physics_rate_hz).contains(&v) {
        Ok(())
    } else {
        Err((
            field.into(),
            format!("must be in [0, physics_rate_hz = {physics_rate_hz}] Hz (0 = off), got {v}"),
        ))
    }
}
