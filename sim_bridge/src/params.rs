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
//! [sensors]                  # + [sensors.state], [sensors.imu], [sensors.swing]
//! [disturbance]              # + [disturbance.wind], [[disturbance.swing_kicks]]
//! ```
//!
//! Units SI (the unit is part of every key name). Every table and key is optional: missing
//! ones take the defaults (`#[serde(default)]`); unknown keys and wrong types are rejected
//! with the toml parser's message (it names the key and the line). After parsing,
//! [`PlantConfig::validate`] checks the values (positive masses, cable length and inertia,
//! finite numbers, physics rate in [100, 100000] Hz, sensor rates in [0, physics rate],
//! non-negative noise and drag, …).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::disturbance::{DisturbanceParams, Disturbances};
use crate::model::PhysicalParams;
use crate::rotor::{RotorParams, RotorSet};
use crate::sensors::{SensorParams, SensorSuite};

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
        }
    }
}

impl PlantConfig {
    /// Parses and validates TOML `text`; `origin` (a path or a name) is quoted in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Self = toml::from_str(text).map_err(|e| ConfigError::Parse {
            file: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        cfg.validate_as(origin)?;
        Ok(cfg)
    }

    /// Reads, parses and validates the TOML file at `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            file: origin.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &origin)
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

    /// Sensors built from `sensors`, seeded with `seed`, with the IMU using `physical`'s g.
    pub fn sensor_suite(&self) -> SensorSuite {
        SensorSuite::with_gravity(&self.sensors, self.seed, self.physical.gravity_m_s2)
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

        let s = &self.sensors;
        sensor_rate("sensors.state.rate_hz", s.state.rate_hz, rate)?;
        non_negative("sensors.state.position_std_m", s.state.position_std_m)?;
        non_negative("sensors.state.velocity_std_m_s", s.state.velocity_std_m_s)?;
        non_negative("sensors.state.attitude_std_rad", s.state.attitude_std_rad)?;
        non_negative(
            "sensors.state.body_rate_std_rad_s",
            s.state.body_rate_std_rad_s,
        )?;
        sensor_rate("sensors.imu.rate_hz", s.imu.rate_hz, rate)?;
        non_negative("sensors.imu.accel_std_m_s2", s.imu.accel_std_m_s2)?;
        non_negative("sensors.imu.gyro_std_rad_s", s.imu.gyro_std_rad_s)?;
        sensor_rate("sensors.swing.rate_hz", s.swing.rate_hz, rate)?;
        non_negative(
            "sensors.swing.angle_variance_rad2",
            s.swing.angle_variance_rad2,
        )?;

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
