//! # ControlConfig: the typed view of the parameter registry
//!
//! Input: a [`ParamRegistry`] (whose values are always within their ranges).
//! Output: [`ControlConfig`], plain typed fields in SI units, from which the scheduler builds
//! the ESO/ADRC, CDKF/PBC, angle and rate loops and the mixer. The registry is the single
//! source of defaults: `ControlConfig::default()` is the config of a fresh registry.
//! [`ControlConfig::write_to`] goes the other way (all-or-nothing), so a hand-built or
//! deserialised config is validated against the same ranges with [`ControlConfig::validate`].

use super::{ParamError, ParamId, ParamRegistry};
use crate::control::adrc::{AdrcConfig, AdrcGains, VelocitySource, XInput};
use crate::control::attitude::{AttitudeConfig, FeedForward};
use crate::control::mixer::MixerConfig;
use crate::control::pbc::{PbcConfig, PbcGains, PbcLaw};
use crate::control::rate::RateConfig;
use crate::control::swing::{SwingConfig, SwingSchedule};
use crate::control::swing_design::{InnerLoops, SwingPlant, SwingWeights};
use crate::estimation::cdkf::{CdkfParams, PendulumModel};
use crate::estimation::eso::{EsoDiscretisation, EsoStructure};
use crate::estimation::swing_estimator::{SwingEstimatorConfig, SwingSource};
use crate::types::StateSource;
use serde::{Deserialize, Serialize};

/// Which outer loop flies (`CTRL_OUTER`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum OuterController {
    /// 0: ESO-based ADRC (paper 3.2). Default.
    #[default]
    Adrc,
    /// 1: passivity-based controller with CDKF swing rate (paper 3.1).
    Pbc,
    /// 2: swing-damping LQR on vehicle + swing + tilt states (`control::swing`).
    Swing,
}

impl OuterController {
    /// From the `CTRL_OUTER` value (0, 1, 2).
    pub fn from_index(i: i64) -> Option<Self> {
        match i {
            0 => Some(Self::Adrc),
            1 => Some(Self::Pbc),
            2 => Some(Self::Swing),
            _ => None,
        }
    }

    /// The `CTRL_OUTER` value.
    pub fn index(self) -> i64 {
        match self {
            Self::Adrc => 0,
            Self::Pbc => 1,
            Self::Swing => 2,
        }
    }
}

/// The swing controller's and swing estimator's tuning (`SWING_`, `SWE_` rows).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SwingTuning {
    /// Swing estimate source (`SWING_SRC`). Default fused.
    pub source: SwingSource,
    /// LQR tolerances: position m, velocity m/s, swing rad, swing rate rad/s, tilt rad.
    pub position_tol_m: f64,
    /// Velocity-error tolerance, m/s.
    pub velocity_tol_m_s: f64,
    /// Swing-angle tolerance, rad.
    pub swing_tol_rad: f64,
    /// Swing-rate tolerance, rad/s.
    pub swing_rate_tol_rad_s: f64,
    /// Tilt-command tolerance, rad.
    pub tilt_tol_rad: f64,
    /// Where the position weight acts, k in e − k·μ·l·α (`SWING_POS_COM`).
    pub position_com_fraction: f64,
    /// Amplitude gain schedule (`SWING_FINE_K`, `SWING_FINE_LO`, `SWING_FINE_HI`).
    pub fine_factor: f64,
    /// Low amplitude of the schedule, rad.
    pub fine_low_rad: f64,
    /// High amplitude of the schedule, rad.
    pub fine_high_rad: f64,
    /// Swing-sensor angle variance, rad² (`SWE_R_SENS`).
    pub sensor_var_rad2: f64,
    /// Accelerometer noise σ, m/s² (`SWE_ACC_STD`).
    pub accel_std_m_s2: f64,
    /// Process-noise density on c̈, 1/s³ (`SWE_Q`).
    pub process_psd: f64,
    /// Least tension for the accelerometer direction, N (`SWE_T_MIN`).
    pub min_tension_n: f64,
}

/// Which ESO structure the ADRC runs (`ESO_MODE`).
///
/// The state's source ([`StateSource`], set by the front-end with
/// `FlightControl::set_state_source`) picks between two tunings:
///
/// | parameter | unit | range | exact state (`ideal`) | estimate (`mocap`, `gps`, `rtk`) |
/// |---|---|---|---|---|
/// | `ESO_MODE` (0 auto) | – | 0, 1, 2 | full (paper, position-fed) | reduced (velocity-fed) |
/// | `ESO_OMEGA` | rad/s | [1, 10000] | 1000, all axes (Table 3) | – |
/// | `ESO_OMEGA_XY` | rad/s | [10, 1000] | – | 20 on x, y |
/// | `ESO_OMEGA_Z` | rad/s | [1, 1000] | – | 20 on z |
/// | `ESO_TD_LPF` | Hz | [0, 100] | – (never) | 0 = off |
/// | `CDKF_QC` | rad²/s³ | [1e-8, 1000] | 0.25 (Table 2) | – |
/// | `CDKF_QC_EST` | rad²/s³ | [1e-8, 1000] | – | 0.02 |
///
/// `ESO_MODE` 1 or 2 forces the structure whatever the source (the bandwidths still
/// follow the source). Measured reasons: `estimation/eso_reduced.rs` (structure,
/// bandwidths), `CDKF_QC_EST`: with the swing sensor's paper noise (σ 0.1 rad, on in every
/// profile but `ideal`) and q_c = 0.25, PBC's swing floor reaches 2.0–2.2° and Case 2
/// settles in up to 49 s (ideal 20.7 s); with 0.02 the floor is ≤ 1.9° and Case 2 ≤ 25.5 s
/// (8 seeds, 2 mm mocap-like estimate); lower values lag the swing and slow Case 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum EsoMode {
    /// 0: by the state's source: the paper's full ESO on an exact state, the reduced-order
    /// ESO on an estimate. Default.
    #[default]
    Auto,
    /// 1: always the full (position-fed, third-order) ESO of the paper.
    Full,
    /// 2: always the reduced-order (velocity-fed) ESO.
    Reduced,
}

impl EsoMode {
    /// The structure this mode selects for a state from `source`.
    pub fn structure(self, source: StateSource) -> EsoStructure {
        match (self, source) {
            (EsoMode::Full, _) | (EsoMode::Auto, StateSource::Exact) => EsoStructure::Full,
            (EsoMode::Reduced, _) | (EsoMode::Auto, StateSource::Estimate) => EsoStructure::Reduced,
        }
    }

    fn index(self) -> f64 {
        match self {
            EsoMode::Auto => 0.0,
            EsoMode::Full => 1.0,
            EsoMode::Reduced => 2.0,
        }
    }
}

/// PD gains per inertial axis, [x, y, z].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisGains {
    /// Position gains k_p, 1/s². ADRC default [2, 2, 2] (Table 5), PBC [1, 1, 5] (Table 4).
    pub kp: [f64; 3],
    /// Velocity gains k_d, 1/s. ADRC default [1, 1, 1] (Table 5), PBC [0.6, 0.6, 1.7].
    pub kd: [f64; 3],
}

/// The nested-loop decay rates used with one outer controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopLambdas {
    /// Angle loop λθ, 1/s. Default 10 with ADRC, 12 with PBC.
    pub attitude: f64,
    /// Rate loop λω, 1/s. Default 5.
    pub rate: f64,
}

/// The model constants the controllers use (Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleModel {
    /// m_Q, kg. Default 1.2.
    pub quad_mass_kg: f64,
    /// m_l, kg. Default 0.5.
    pub payload_mass_kg: f64,
    /// l, m. Default 0.7.
    pub cable_length_m: f64,
    /// [I_xx, I_yy, I_zz], kg·m². Default [1.367e-2, 1.367e-2, 2.586e-2].
    pub inertia_kg_m2: [f64; 3],
    /// g, m/s². Default 9.81.
    pub gravity_m_s2: f64,
}

impl VehicleModel {
    /// m_Q + m_l, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.quad_mass_kg + self.payload_mass_kg
    }

    /// Hover thrust (m_Q + m_l)·g, N.
    pub fn hover_thrust_n(&self) -> f64 {
        self.total_mass_kg() * self.gravity_m_s2
    }
}

/// Everything the control core is configured with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControlConfig {
    /// Active outer loop. Default ADRC.
    pub outer: OuterController,
    /// ADRC PD gains (Table 5).
    pub adrc_gains: AxisGains,
    /// x/y ESO input. Default measured pitch (ERRATA).
    pub adrc_x_input: XInput,
    /// ADRC PD velocity source. Default measured.
    pub adrc_velocity_source: VelocitySource,
    /// ESO bandwidth Ω, rad/s. Default 1000 (Table 3).
    pub eso_omega_rad_s: f64,
    /// ESO discretisation. Default current.
    pub eso_method: EsoDiscretisation,
    /// ESO structure selection. Default auto.
    pub eso_mode: EsoMode,
    /// x/y ESO bandwidth on an estimated state, rad/s.
    pub eso_omega_xy_rad_s: f64,
    /// z ESO bandwidth on an estimated state, rad/s.
    pub eso_omega_z_rad_s: f64,
    /// Disturbance feed-forward low-pass on an estimated state, Hz (0 off).
    pub eso_td_filter_hz: f64,
    /// PBC PD gains (Table 4).
    pub pbc_gains: AxisGains,
    /// PBC law. Default eqs. 34–35 corrected.
    pub pbc_law: PbcLaw,
    /// CDKF measurement variance, rad². Default 0.01 (Table 2).
    pub cdkf_meas_var_rad2: f64,
    /// CDKF process-noise spectral density q_c, rad²/s³. Default 0.25 (Table 2, ERRATA).
    pub cdkf_process_psd: f64,
    /// CDKF process-noise density on an estimated state, rad²/s³. Default 0.02.
    pub cdkf_process_psd_estimated: f64,
    /// CDKF model. Default fixed pivot (paper).
    pub cdkf_model: PendulumModel,
    /// CDKF initial rate variance after a reset, rad²/s². Default 1.
    pub cdkf_initial_rate_var: f64,
    /// Nested-loop gains with ADRC (Table 5: 10, 5).
    pub lambdas_adrc: LoopLambdas,
    /// Nested-loop gains with PBC (Table 4: 12, 5).
    pub lambdas_pbc: LoopLambdas,
    /// Nested-loop gains with the swing controller (`ATT_LAM_SWING`, `RATE_LAM_SWING`).
    pub lambdas_swing: LoopLambdas,
    /// Swing controller and estimator tuning.
    pub swing: SwingTuning,
    /// Angle-loop feed-forward. Default kinematic.
    pub feed_forward: FeedForward,
    /// Command-filter natural frequency, rad/s. Default 20.
    pub filter_natural_freq_rad_s: f64,
    /// Command-filter damping ratio. Default 1.
    pub filter_damping: f64,
    /// Tilt limit, rad. Default 35° (0.6109): the outer loops limit √(φ_d² + θ_d²), the
    /// angle loop clamps φ_d and θ_d each.
    pub tilt_max_rad: f64,
    /// Mixer geometry and limits (0.225 m, 0.016 m, 10 N).
    pub mixer: MixerConfig,
    /// Nominal control rate, Hz. Default 250.
    pub rate_hz: u32,
    /// Model constants (Table 1).
    pub vehicle: VehicleModel,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self::from_registry(&ParamRegistry::new())
    }
}

impl ControlConfig {
    /// The typed view of `reg`.
    pub fn from_registry(reg: &ParamRegistry) -> Self {
        use ParamId as P;
        let g = |id: ParamId| reg.get(id);
        Self {
            // In 0..=2 and integral by the table's checks.
            outer: OuterController::from_index(g(P::CtrlOuter) as i64).unwrap_or_default(),
            adrc_gains: AxisGains {
                kp: [g(P::AdrcKpX), g(P::AdrcKpY), g(P::AdrcKpZ)],
                kd: [g(P::AdrcKdX), g(P::AdrcKdY), g(P::AdrcKdZ)],
            },
            adrc_x_input: if g(P::AdrcXInput) == 1.0 {
                XInput::DesiredPitch
            } else {
                XInput::MeasuredPitch
            },
            adrc_velocity_source: if g(P::AdrcVelSrc) == 1.0 {
                VelocitySource::Observer
            } else {
                VelocitySource::Measured
            },
            eso_omega_rad_s: g(P::EsoOmega),
            eso_method: match g(P::EsoMethod) as i64 {
                1 => EsoDiscretisation::Tustin,
                2 => EsoDiscretisation::ForwardEuler,
                _ => EsoDiscretisation::Current,
            },
            eso_mode: match g(P::EsoMode) as i64 {
                1 => EsoMode::Full,
                2 => EsoMode::Reduced,
                _ => EsoMode::Auto,
            },
            eso_omega_xy_rad_s: g(P::EsoOmegaXy),
            eso_omega_z_rad_s: g(P::EsoOmegaZ),
            eso_td_filter_hz: g(P::EsoTdLpf),
            pbc_gains: AxisGains {
                kp: [g(P::PbcKpX), g(P::PbcKpY), g(P::PbcKpZ)],
                kd: [g(P::PbcKdX), g(P::PbcKdY), g(P::PbcKdZ)],
            },
            pbc_law: if g(P::PbcLaw) == 1.0 {
                PbcLaw::ExactThrustVector
            } else {
                PbcLaw::Paper
            },
            cdkf_meas_var_rad2: g(P::CdkfR),
            cdkf_process_psd: g(P::CdkfQc),
            cdkf_process_psd_estimated: g(P::CdkfQcEst),
            cdkf_model: if g(P::CdkfModel) == 1.0 {
                PendulumModel::FreeVehicle
            } else {
                PendulumModel::FixedPivot
            },
            cdkf_initial_rate_var: g(P::CdkfP0Rate),
            lambdas_adrc: LoopLambdas {
                attitude: g(P::AttLamAdrc),
                rate: g(P::RateLamAdrc),
            },
            lambdas_pbc: LoopLambdas {
                attitude: g(P::AttLamPbc),
                rate: g(P::RateLamPbc),
            },
            lambdas_swing: LoopLambdas {
                attitude: g(P::AttLamSwing),
                rate: g(P::RateLamSwing),
            },
            swing: SwingTuning {
                source: SwingSource::from_index(g(P::SwingSrc) as i64).unwrap_or_default(),
                position_tol_m: g(P::SwingPosTol),
                velocity_tol_m_s: g(P::SwingVelTol),
                swing_tol_rad: g(P::SwingAngTol),
                swing_rate_tol_rad_s: g(P::SwingRateTol),
                tilt_tol_rad: g(P::SwingTiltTol),
                position_com_fraction: g(P::SwingPosCom),
                fine_factor: g(P::SwingFineK),
                fine_low_rad: g(P::SwingFineLo),
                fine_high_rad: g(P::SwingFineHi),
                sensor_var_rad2: g(P::SweRSens),
                accel_std_m_s2: g(P::SweAccStd),
                process_psd: g(P::SweQ),
                min_tension_n: g(P::SweTMin),
            },
            feed_forward: FeedForward::from_index(g(P::AttFf) as i64).unwrap_or_default(),
            filter_natural_freq_rad_s: g(P::AttFfWn),
            filter_damping: g(P::AttFfZeta),
            tilt_max_rad: g(P::AttTiltMax),
            mixer: MixerConfig {
                arm_length_m: g(P::MixArmLen),
                yaw_moment_coeff_m: g(P::MixKq),
                max_thrust_n: g(P::MixThrMax),
            },
            // In [50, 2000] and integral by the table's checks.
            rate_hz: g(P::SchedRateHz) as u32,
            vehicle: VehicleModel {
                quad_mass_kg: g(P::VehMass),
                payload_mass_kg: g(P::PayMass),
                cable_length_m: g(P::PayCableLen),
                inertia_kg_m2: [g(P::VehIxx), g(P::VehIyy), g(P::VehIzz)],
                gravity_m_s2: g(P::VehGravity),
            },
        }
    }

    /// Every (id, value) pair this config stands for.
    fn pairs(&self) -> [(ParamId, f64); 62] {
        use ParamId as P;
        let enum_val = |b: bool| if b { 1.0 } else { 0.0 };
        [
            (P::CtrlOuter, self.outer.index() as f64),
            (P::AdrcKpX, self.adrc_gains.kp[0]),
            (P::AdrcKdX, self.adrc_gains.kd[0]),
            (P::AdrcKpY, self.adrc_gains.kp[1]),
            (P::AdrcKdY, self.adrc_gains.kd[1]),
            (P::AdrcKpZ, self.adrc_gains.kp[2]),
            (P::AdrcKdZ, self.adrc_gains.kd[2]),
            (
                P::AdrcXInput,
                enum_val(self.adrc_x_input == XInput::DesiredPitch),
            ),
            (
                P::AdrcVelSrc,
                enum_val(self.adrc_velocity_source == VelocitySource::Observer),
            ),
            (P::EsoOmega, self.eso_omega_rad_s),
            (
                P::EsoMethod,
                match self.eso_method {
                    EsoDiscretisation::Current => 0.0,
                    EsoDiscretisation::Tustin => 1.0,
                    EsoDiscretisation::ForwardEuler => 2.0,
                },
            ),
            (P::PbcKpX, self.pbc_gains.kp[0]),
            (P::PbcKdX, self.pbc_gains.kd[0]),
            (P::PbcKpY, self.pbc_gains.kp[1]),
            (P::PbcKdY, self.pbc_gains.kd[1]),
            (P::PbcKpZ, self.pbc_gains.kp[2]),
            (P::PbcKdZ, self.pbc_gains.kd[2]),
            (
                P::PbcLaw,
                enum_val(self.pbc_law == PbcLaw::ExactThrustVector),
            ),
            (P::CdkfR, self.cdkf_meas_var_rad2),
            (P::CdkfQc, self.cdkf_process_psd),
            (
                P::CdkfModel,
                enum_val(self.cdkf_model == PendulumModel::FreeVehicle),
            ),
            (P::CdkfP0Rate, self.cdkf_initial_rate_var),
            (P::AttLamAdrc, self.lambdas_adrc.attitude),
            (P::AttLamPbc, self.lambdas_pbc.attitude),
            (P::AttFf, self.feed_forward.index() as f64),
            (P::AttFfWn, self.filter_natural_freq_rad_s),
            (P::AttFfZeta, self.filter_damping),
            (P::AttTiltMax, self.tilt_max_rad),
            (P::RateLamAdrc, self.lambdas_adrc.rate),
            (P::RateLamPbc, self.lambdas_pbc.rate),
            (P::MixArmLen, self.mixer.arm_length_m),
            (P::MixKq, self.mixer.yaw_moment_coeff_m),
            (P::MixThrMax, self.mixer.max_thrust_n),
            (P::SchedRateHz, f64::from(self.rate_hz)),
            (P::VehMass, self.vehicle.quad_mass_kg),
            (P::VehIxx, self.vehicle.inertia_kg_m2[0]),
            (P::VehIyy, self.vehicle.inertia_kg_m2[1]),
            (P::VehIzz, self.vehicle.inertia_kg_m2[2]),
            (P::VehGravity, self.vehicle.gravity_m_s2),
            (P::PayMass, self.vehicle.payload_mass_kg),
            (P::PayCableLen, self.vehicle.cable_length_m),
            (P::EsoMode, self.eso_mode.index()),
            (P::EsoOmegaXy, self.eso_omega_xy_rad_s),
            (P::EsoOmegaZ, self.eso_omega_z_rad_s),
            (P::EsoTdLpf, self.eso_td_filter_hz),
            (P::CdkfQcEst, self.cdkf_process_psd_estimated),
            (P::SwingSrc, self.swing.source.index() as f64),
            (P::SwingPosTol, self.swing.position_tol_m),
            (P::SwingVelTol, self.swing.velocity_tol_m_s),
            (P::SwingAngTol, self.swing.swing_tol_rad),
            (P::SwingRateTol, self.swing.swing_rate_tol_rad_s),
            (P::SwingTiltTol, self.swing.tilt_tol_rad),
            (P::SwingPosCom, self.swing.position_com_fraction),
            (P::SwingFineK, self.swing.fine_factor),
            (P::SwingFineLo, self.swing.fine_low_rad),
            (P::SwingFineHi, self.swing.fine_high_rad),
            (P::AttLamSwing, self.lambdas_swing.attitude),
            (P::RateLamSwing, self.lambdas_swing.rate),
            (P::SweRSens, self.swing.sensor_var_rad2),
            (P::SweAccStd, self.swing.accel_std_m_s2),
            (P::SweQ, self.swing.process_psd),
            (P::SweTMin, self.swing.min_tension_n),
        ]
    }

    /// Store this config in `reg`, all-or-nothing (a refused value changes nothing).
    pub fn write_to(&self, reg: &mut ParamRegistry) -> Result<(), ParamError> {
        let pairs = self.pairs();
        reg.set_all(pairs.iter().map(|(id, v)| (id.def().name, *v)))?;
        Ok(())
    }

    /// Check every field against the parameter ranges.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.write_to(&mut ParamRegistry::new())
    }

    /// The λ pair of the given outer controller.
    pub fn lambdas(&self, outer: OuterController) -> LoopLambdas {
        match outer {
            OuterController::Adrc => self.lambdas_adrc,
            OuterController::Pbc => self.lambdas_pbc,
            OuterController::Swing => self.lambdas_swing,
        }
    }

    /// Angle-loop settings for the given outer controller.
    pub fn attitude_config(&self, outer: OuterController) -> AttitudeConfig {
        AttitudeConfig {
            lambda_theta: self.lambdas(outer).attitude,
            feed_forward: self.feed_forward,
            filter_natural_freq_rad_s: self.filter_natural_freq_rad_s,
            filter_damping: self.filter_damping,
            tilt_max_rad: self.tilt_max_rad,
        }
    }

    /// Rate-loop settings for the given outer controller.
    pub fn rate_config(&self, outer: OuterController) -> RateConfig {
        RateConfig {
            lambda_omega: self.lambdas(outer).rate,
            inertia_kg_m2: self.vehicle.inertia_kg_m2,
        }
    }

    /// Nominal control period 1 / rate, s.
    pub fn control_period_s(&self) -> f64 {
        1.0 / f64::from(self.rate_hz.max(1))
    }

    /// Largest collective thrust the mixer can give, 4·f_max, N.
    pub fn max_collective_n(&self) -> f64 {
        4.0 * self.mixer.max_thrust_n
    }

    /// The ADRC outer loop's configuration, with ESO sample time `sample_time_s`, for a
    /// state coming from `source`: on an exact state every axis uses `ESO_OMEGA` (the
    /// paper's Ω) and no feed-forward filter; on an estimate x/y use `ESO_OMEGA_XY`, z
    /// `ESO_OMEGA_Z`, and `ESO_TD_LPF`. The structure is `ESO_MODE`'s for that source.
    pub fn adrc_config(&self, sample_time_s: f64, source: StateSource) -> AdrcConfig {
        let (bandwidth, td_filter_hz) = match source {
            StateSource::Exact => ([self.eso_omega_rad_s; 3], 0.0),
            StateSource::Estimate => (
                [
                    self.eso_omega_xy_rad_s,
                    self.eso_omega_xy_rad_s,
                    self.eso_omega_z_rad_s,
                ],
                self.eso_td_filter_hz,
            ),
        };
        AdrcConfig {
            gains: AdrcGains {
                kp: self.adrc_gains.kp,
                kd: self.adrc_gains.kd,
            },
            eso_bandwidth_rad_s: bandwidth,
            eso_discretisation: self.eso_method,
            eso_structure: self.eso_mode.structure(source),
            td_filter_hz,
            total_mass_kg: self.vehicle.total_mass_kg(),
            gravity_m_s2: self.vehicle.gravity_m_s2,
            sample_time_s,
            tilt_limit_rad: self.tilt_max_rad,
            max_thrust_n: self.max_collective_n(),
            x_input: self.adrc_x_input,
            velocity_source: self.adrc_velocity_source,
        }
    }

    /// The PBC outer loop's configuration.
    pub fn pbc_config(&self) -> PbcConfig {
        PbcConfig {
            gains: PbcGains {
                kp: self.pbc_gains.kp,
                kd: self.pbc_gains.kd,
            },
            vehicle_mass_kg: self.vehicle.quad_mass_kg,
            payload_mass_kg: self.vehicle.payload_mass_kg,
            cable_length_m: self.vehicle.cable_length_m,
            gravity_m_s2: self.vehicle.gravity_m_s2,
            tilt_limit_rad: self.tilt_max_rad,
            max_thrust_n: self.max_collective_n(),
            law: self.pbc_law,
        }
    }

    /// The swing CDKF's parameters (one filter per swing angle) for a state from `source`:
    /// the process-noise density is `CDKF_QC` (Table 2) on an exact state, `CDKF_QC_EST` on
    /// an estimate.
    pub fn cdkf_params(&self, source: StateSource) -> CdkfParams {
        CdkfParams {
            measurement_variance_rad2: self.cdkf_meas_var_rad2,
            process_noise_density: match source {
                StateSource::Exact => self.cdkf_process_psd,
                StateSource::Estimate => self.cdkf_process_psd_estimated,
            },
            gravity_m_s2: self.vehicle.gravity_m_s2,
            cable_length_m: self.vehicle.cable_length_m,
            vehicle_mass_kg: self.vehicle.quad_mass_kg,
            payload_mass_kg: self.vehicle.payload_mass_kg,
            model: self.cdkf_model,
            initial_rate_variance_rad2_s2: self.cdkf_initial_rate_var,
        }
    }

    /// The swing controller's configuration with control period `period_s`.
    pub fn swing_config(&self, period_s: f64) -> SwingConfig {
        let v = &self.vehicle;
        SwingConfig {
            plant: SwingPlant {
                quad_mass_kg: v.quad_mass_kg,
                payload_mass_kg: v.payload_mass_kg,
                cable_length_m: v.cable_length_m,
                gravity_m_s2: v.gravity_m_s2,
            },
            inner: InnerLoops {
                lambda_theta: self.lambdas_swing.attitude,
                lambda_omega: self.lambdas_swing.rate,
                period_s,
            },
            weights: SwingWeights {
                position_m: self.swing.position_tol_m,
                velocity_m_s: self.swing.velocity_tol_m_s,
                swing_rad: self.swing.swing_tol_rad,
                swing_rate_rad_s: self.swing.swing_rate_tol_rad_s,
                tilt_rad: self.swing.tilt_tol_rad,
                com_fraction: self.swing.position_com_fraction,
            },
            tilt_limit_rad: self.tilt_max_rad,
            schedule: SwingSchedule {
                fine_factor: self.swing.fine_factor,
                amplitude_low_rad: self.swing.fine_low_rad,
                amplitude_high_rad: self.swing.fine_high_rad,
            },
        }
    }

    /// The swing estimator's configuration.
    pub fn swing_estimator_config(&self) -> SwingEstimatorConfig {
        SwingEstimatorConfig {
            source: self.swing.source,
            cable_length_m: self.vehicle.cable_length_m,
            quad_mass_kg: self.vehicle.quad_mass_kg,
            gravity_m_s2: self.vehicle.gravity_m_s2,
            sensor_variance_rad2: self.swing.sensor_var_rad2,
            accel_std_m_s2: self.swing.accel_std_m_s2,
            process_psd: self.swing.process_psd,
            min_tension_n: self.swing.min_tension_n,
        }
    }
}
