//! # EKF parameters: a typed configuration with PX4 EKF2's names, units and ranges
//!
//! One row per parameter: field, MAVLink name (PX4's where PX4 has it; rows PX4 lacks are
//! marked "slung-sitl" in their description), kind, default, min, max, unit, description.
//! [`EkfParams`] is the typed struct the filter runs on; [`EKF_PARAMS`] is the table a
//! parameter registry can append (same row shape as `params::table`). Values are stored in
//! the row's unit (PX4's: ms for delays, µs for `EKF2_NOAID_TOUT`, degrees for
//! `EKF2_MAG_DECL`); the accessor methods give SI.
//!
//! **Process-noise units differ from PX4's on purpose.** PX4 EKF2 treats `EKF2_ACC_NOISE`
//! (m/s²) and `EKF2_GYR_NOISE` (rad/s) as per-sample standard deviations at its 100 Hz
//! prediction rate (variance of a velocity increment = (σ·dt)²), which makes the filter's
//! process noise depend on its rate. Here every process noise is a **spectral density**
//! (white noise σ·√dt per step, random walks likewise), the way IMU datasheets and the
//! simulator's sensor models state them, so one value holds at 250 Hz and at 1 kHz.
//! Conversion from a PX4 value: density = σ_PX4·√(0.01 s); PX4's 0.35 m/s² ≈ 0.035
//! m/s²/√Hz, 0.015 rad/s ≈ 1.5e-3 rad/s/√Hz. Bias noises: PX4 `EKF2_ACC_B_NOISE` 0.003
//! m/s³ per step ≈ 3e-4 m/s³/√Hz as a density.
//!
//! Defaults target the simulator's `gps` sensing profile (`sim_bridge/config/sensing/`,
//! Gazebo's ADIS16448 IMU, a consumer GNSS receiver with 100 ms latency, an MS5611-class
//! baro, PX4's simulated magnetometer in the WMM field at PX4's SITL home, declination
//! 3.33°): IMU white noise about twice the simulated densities (room for integration error
//! at 250 Hz and unmodelled motion), the accel-bias walk as simulated (6e-3), the baro-bias
//! walk of its 0.44 m / 300 s drift (σ·√(2/τ) ≈ 0.036), heading noise 0.1 rad (0.02 G on a
//! 0.22 G horizontal field). The `mocap` profile's tracker reports its accuracy (2 mm,
//! 6 mrad), so the vision noises are only floors, and its 4 ms latency is the default
//! `EKF2_EV_DELAY`. PX4's measurement gates and timeouts.

use crate::types::ConfigError;

/// How a parameter travels on MAVLink (the registry's kind).
pub use crate::params::ParamKind as EkfParamKind;

/// One row of the EKF parameter table (the registry's row type: these rows follow the
/// control rows in the parameter registry).
pub use crate::params::ParamDef as EkfParamSpec;

/// Why an EKF parameter set was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EkfParamError {
    /// No EKF parameter of that name.
    #[error("unknown EKF parameter {0}")]
    Unknown(String),
    /// The value is out of range, non-finite or not an integer where one is needed.
    #[error("{name}: {value} is not accepted ({reason})")]
    Rejected {
        /// Parameter name.
        name: &'static str,
        /// Refused value.
        value: f64,
        /// Why.
        reason: &'static str,
    },
}

macro_rules! ekf_params {
    ($( $field:ident => $name:literal, $kind:ident, $default:expr, $min:expr, $max:expr,
        $unit:literal, $desc:literal; )*) => {
        /// Typed EKF configuration; field units are those of the table rows.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct EkfParams {
            $(
                #[doc = concat!("`", $name, "` (", $unit, "): ", $desc)]
                pub $field: f64,
            )*
        }

        impl Default for EkfParams {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }

        /// Every EKF parameter, in a stable order (append only).
        pub static EKF_PARAMS: &[EkfParamSpec] = &[$(
            EkfParamSpec {
                name: $name,
                kind: EkfParamKind::$kind,
                default: $default,
                min: $min,
                max: $max,
                unit: $unit,
                description: $desc,
            },
        )*];

        impl EkfParams {
            /// The value of the parameter called `name`.
            pub fn get(&self, name: &str) -> Option<f64> {
                match name {
                    $( $name => Some(self.$field), )*
                    _ => None,
                }
            }

            fn slot(&mut self, name: &str) -> Option<&mut f64> {
                match name {
                    $( $name => Some(&mut self.$field), )*
                    _ => None,
                }
            }

            /// Every (name, value) pair in table order.
            pub fn iter(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
                [$( ($name, self.$field), )*].into_iter()
            }
        }
    };
}

ekf_params! {
    // --- IMU process noise (spectral densities, see the module header) ---
    gyr_noise => "EKF2_GYR_NOISE", Float, 7.0e-4, 1e-6, 0.1, "rad/s/sqrt(Hz)",
        "Rate-gyro white-noise density for covariance prediction";
    acc_noise => "EKF2_ACC_NOISE", Float, 8.0e-3, 1e-5, 1.0, "m/s^2/sqrt(Hz)",
        "Accelerometer white-noise density for covariance prediction";
    gyr_b_noise => "EKF2_GYR_B_NOISE", Float, 1.0e-4, 0.0, 0.01, "rad/s^2/sqrt(Hz)",
        "Gyro-bias random-walk density";
    acc_b_noise => "EKF2_ACC_B_NOISE", Float, 6.0e-3, 0.0, 0.1, "m/s^3/sqrt(Hz)",
        "Accelerometer-bias random-walk density";
    baro_b_noise => "EKF2_BARO_B_NSD", Float, 0.03, 0.0, 1.0, "m/s/sqrt(Hz)",
        "Baro height-bias random-walk density (slung-sitl)";
    // --- initial uncertainties ---
    angerr_init => "EKF2_ANGERR_INIT", Float, 0.1, 0.0, 0.5, "rad",
        "1-sigma tilt uncertainty after gravity alignment (floor; larger if the accel is noisy)";
    gbias_init => "EKF2_GBIAS_INIT", Float, 0.1, 0.0, 0.2, "rad/s",
        "1-sigma gyro switch-on bias (used when alignment cannot average the gyro)";
    abias_init => "EKF2_ABIAS_INIT", Float, 0.2, 0.0, 0.5, "m/s^2",
        "1-sigma accelerometer switch-on bias";
    align_time => "EKF2_ALIGN_TIME", Float, 1.0, 0.1, 10.0, "s",
        "Still IMU data averaged for the ground alignment (slung-sitl)";
    // --- bias learning limits ---
    gyr_b_lim => "EKF2_GYR_B_LIM", Float, 0.15, 0.0, 0.4, "rad/s",
        "Gyro-bias states are limited to +- this";
    abl_lim => "EKF2_ABL_LIM", Float, 0.4, 0.0, 0.8, "m/s^2",
        "Accelerometer-bias states are limited to +- this";
    vel_lim => "EKF2_VEL_LIM", Float, 100.0, 1.0, 1000.0, "m/s",
        "Velocity states limited to +- this per axis; faster GNSS/vision velocities are not fused";
    // --- GNSS ---
    gps_ctrl => "EKF2_GPS_CTRL", Int, 7.0, 0.0, 7.0, "",
        "GNSS aiding bitmask: 0 horizontal position, 1 altitude, 2 3-D velocity";
    gps_delay => "EKF2_GPS_DELAY", Float, 100.0, 0.0, 300.0, "ms",
        "GNSS measurement delay relative to the IMU";
    gps_p_noise => "EKF2_GPS_P_NOISE", Float, 0.5, 0.01, 10.0, "m",
        "GNSS position noise (lower bound of the receiver's reported accuracy)";
    gps_v_noise => "EKF2_GPS_V_NOISE", Float, 0.15, 0.01, 5.0, "m/s",
        "GNSS velocity noise (lower bound of the receiver's reported speed accuracy)";
    gps_p_gate => "EKF2_GPS_P_GATE", Float, 5.0, 1.0, 100.0, "SD",
        "GNSS position innovation gate";
    gps_v_gate => "EKF2_GPS_V_GATE", Float, 5.0, 1.0, 100.0, "SD",
        "GNSS velocity innovation gate";
    req_eph => "EKF2_REQ_EPH", Float, 3.0, 1.0, 100.0, "m",
        "GNSS check: maximum reported horizontal accuracy";
    req_epv => "EKF2_REQ_EPV", Float, 5.0, 1.0, 100.0, "m",
        "GNSS check: maximum reported vertical accuracy";
    req_sacc => "EKF2_REQ_SACC", Float, 0.5, 0.5, 5.0, "m/s",
        "GNSS check: maximum reported speed accuracy";
    req_nsats => "EKF2_REQ_NSATS", Int, 6.0, 4.0, 12.0, "",
        "GNSS check: minimum number of satellites";
    req_gps_h => "EKF2_REQ_GPS_H", Float, 10.0, 0.1, 100.0, "s",
        "GNSS checks must pass this long before GNSS is first used";
    // --- barometer ---
    baro_ctrl => "EKF2_BARO_CTRL", Int, 1.0, 0.0, 1.0, "",
        "Barometric height aiding: 0 off, 1 on";
    baro_delay => "EKF2_BARO_DELAY", Float, 0.0, 0.0, 300.0, "ms",
        "Barometer measurement delay relative to the IMU";
    baro_noise => "EKF2_BARO_NOISE", Float, 0.5, 0.01, 15.0, "m",
        "Barometric height noise";
    baro_gate => "EKF2_BARO_GATE", Float, 5.0, 1.0, 100.0, "SD",
        "Barometric height innovation gate";
    // --- magnetometer (heading only) ---
    mag_type => "EKF2_MAG_TYPE", Int, 1.0, 0.0, 6.0, "",
        "Magnetometer use: 0 automatic (= heading), 1 heading, 5 none, 6 initial heading only";
    mag_delay => "EKF2_MAG_DELAY", Float, 0.0, 0.0, 300.0, "ms",
        "Magnetometer measurement delay relative to the IMU";
    mag_decl => "EKF2_MAG_DECL", Float, 3.33, -180.0, 180.0, "deg",
        "Magnetic declination, east positive";
    head_noise => "EKF2_HEAD_NOISE", Float, 0.1, 0.01, 1.0, "rad",
        "Magnetic heading noise";
    hdg_gate => "EKF2_HDG_GATE", Float, 2.6, 1.0, 100.0, "SD",
        "Heading innovation gate";
    // --- external vision / motion capture ---
    ev_ctrl => "EKF2_EV_CTRL", Int, 27.0, 0.0, 31.0, "",
        "Vision/mocap aiding bitmask: 0 horizontal position, 1 vertical position, 3 yaw, 4 roll/pitch (slung-sitl)";
    ev_delay => "EKF2_EV_DELAY", Float, 4.0, 0.0, 300.0, "ms",
        "Vision/mocap measurement delay relative to the IMU";
    evp_noise => "EKF2_EVP_NOISE", Float, 0.001, 1e-4, 10.0, "m",
        "Vision/mocap position noise (lower bound of the reported accuracy)";
    eva_noise => "EKF2_EVA_NOISE", Float, 0.005, 1e-4, 1.0, "rad",
        "Vision/mocap angle noise (lower bound of the reported accuracy)";
    evp_gate => "EKF2_EVP_GATE", Float, 5.0, 1.0, 100.0, "SD",
        "Vision/mocap position innovation gate";
    eva_gate => "EKF2_EVA_GATE", Float, 5.0, 1.0, 100.0, "SD",
        "Vision/mocap angle innovation gate (slung-sitl)";
    // --- timeouts ---
    noaid_tout => "EKF2_NOAID_TOUT", Int, 5.0e6, 5.0e5, 1.0e7, "us",
        "Dead-reckoning longer than this: horizontal solution invalid, reset to GNSS on return";
}

/// `EKF2_GPS_CTRL` bits.
pub mod gps_ctrl {
    /// Horizontal position.
    pub const HPOS: u32 = 1;
    /// Altitude.
    pub const ALT: u32 = 2;
    /// 3-D velocity.
    pub const VEL: u32 = 4;
}

/// `EKF2_EV_CTRL` bits.
pub mod ev_ctrl {
    /// Horizontal position.
    pub const HPOS: u32 = 1;
    /// Vertical position.
    pub const VPOS: u32 = 2;
    /// 3-D velocity (not used: the motion-capture sample carries a pose).
    pub const VEL: u32 = 4;
    /// Yaw.
    pub const YAW: u32 = 8;
    /// Roll and pitch (slung-sitl).
    pub const TILT: u32 = 16;
}

/// `EKF2_MAG_TYPE` values.
pub mod mag_type {
    /// Automatic: heading fusion (no 3-axis mode here).
    pub const AUTO: u32 = 0;
    /// Heading fusion.
    pub const HEADING: u32 = 1;
    /// Never use the magnetometer.
    pub const NONE: u32 = 5;
    /// Only for the initial heading.
    pub const INIT: u32 = 6;
}

impl EkfParams {
    /// The table row of `name`.
    pub fn spec(name: &str) -> Option<&'static EkfParamSpec> {
        EKF_PARAMS.iter().find(|s| s.name == name)
    }

    /// Set one parameter; refused (nothing changes) for an unknown name, a non-finite or
    /// out-of-range value, a non-integer where an integer is needed, or an enumeration
    /// value without meaning.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), EkfParamError> {
        let spec = Self::spec(name).ok_or_else(|| EkfParamError::Unknown(name.to_string()))?;
        check_row(spec, value)?;
        if let Some(slot) = self.slot(name) {
            *slot = value;
        }
        Ok(())
    }

    /// Check every value against its row (what [`EkfParams::set`] checks, for a struct
    /// built field by field).
    pub fn validate(&self) -> Result<(), EkfParamError> {
        for spec in EKF_PARAMS {
            if let Some(v) = self.get(spec.name) {
                check_row(spec, v)?;
            }
        }
        Ok(())
    }

    /// The same check as a [`ConfigError`] (for callers that report config errors).
    pub fn validate_config(&self) -> Result<(), ConfigError> {
        for spec in EKF_PARAMS {
            if let Some(v) = self.get(spec.name) {
                ConfigError::check(spec.name, v, spec.min, spec.max)?;
            }
        }
        Ok(())
    }

    /// GNSS delay, s.
    pub fn gps_delay_s(&self) -> f64 {
        self.gps_delay * 1e-3
    }
    /// Barometer delay, s.
    pub fn baro_delay_s(&self) -> f64 {
        self.baro_delay * 1e-3
    }
    /// Magnetometer delay, s.
    pub fn mag_delay_s(&self) -> f64 {
        self.mag_delay * 1e-3
    }
    /// Vision/mocap delay, s.
    pub fn ev_delay_s(&self) -> f64 {
        self.ev_delay * 1e-3
    }
    /// Declination, rad (east positive).
    pub fn mag_decl_rad(&self) -> f64 {
        self.mag_decl.to_radians()
    }
    /// Dead-reckoning timeout, s.
    pub fn noaid_timeout_s(&self) -> f64 {
        self.noaid_tout * 1e-6
    }
    /// `EKF2_GPS_CTRL` as bits.
    pub fn gps_bits(&self) -> u32 {
        self.gps_ctrl as u32
    }
    /// `EKF2_EV_CTRL` as bits.
    pub fn ev_bits(&self) -> u32 {
        self.ev_ctrl as u32
    }
    /// True when barometric height is fused.
    pub fn baro_enabled(&self) -> bool {
        self.baro_ctrl >= 1.0
    }
    /// True when magnetic heading is fused continuously.
    pub fn mag_heading_enabled(&self) -> bool {
        matches!(self.mag_type as u32, mag_type::AUTO | mag_type::HEADING)
    }
    /// True when the magnetometer sets the initial heading.
    pub fn mag_init_enabled(&self) -> bool {
        self.mag_type as u32 != mag_type::NONE
    }
}

fn check_row(spec: &EkfParamSpec, value: f64) -> Result<(), EkfParamError> {
    let reject = |reason| EkfParamError::Rejected {
        name: spec.name,
        value,
        reason,
    };
    if !value.is_finite() {
        return Err(reject("not finite"));
    }
    if value < spec.min || value > spec.max {
        return Err(reject("out of range"));
    }
    if spec.kind == EkfParamKind::Int && value.fract() != 0.0 {
        return Err(reject("not an integer"));
    }
    if spec.name == "EKF2_MAG_TYPE" && ![0.0, 1.0, 5.0, 6.0].contains(&value) {
        return Err(reject("EKF2_MAG_TYPE must be 0, 1, 5 or 6"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn given_defaults_when_validated_then_every_row_accepts_its_default() {
        EkfParams::default().validate().expect("defaults valid");
        for spec in EKF_PARAMS {
            assert!(spec.name.len() <= 16, "{} too long", spec.name);
            assert!(
                spec.min <= spec.default && spec.default <= spec.max,
                "{}",
                spec.name
            );
        }
    }

    #[test]
    fn given_bad_values_when_set_then_refused_and_unchanged() {
        let mut p = EkfParams::default();
        let before = p;
        assert!(p.set("EKF2_GPS_DELAY", f64::NAN).is_err());
        assert!(p.set("EKF2_GPS_DELAY", 301.0).is_err());
        assert!(p.set("EKF2_GPS_CTRL", 2.5).is_err());
        assert!(p.set("EKF2_MAG_TYPE", 3.0).is_err());
        assert!(p.set("EKF2_NOPE", 1.0).is_err());
        assert_eq!(p, before);
        p.set("EKF2_GPS_DELAY", 50.0).expect("in range");
        assert_eq!(p.gps_delay_s(), 0.05);
    }

    #[test]
    fn given_table_when_names_listed_then_unique() {
        let mut names: Vec<_> = EKF_PARAMS.iter().map(|s| s.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), EKF_PARAMS.len());
    }
}
