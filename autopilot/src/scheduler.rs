//! # FlightControl: one control tick on the simulation clock
//!
//! Inputs ([`ControlInput`]): simulation time (s), the measured [`VehicleState`] (paper
//! frames: inertial x fwd, y left, z up; body x fwd, y left, z up), a new swing measurement
//! when one arrived (100 Hz by default), the IMU sample of this tick when there is one
//! (specific force and gyro, body frame: HIL_SENSOR), the [`PositionSetpoint`].
//! Outputs ([`ControlOutput`]): four rotor thrusts (N) and normalised commands (0..1, what
//! HIL_ACTUATOR_CONTROLS carries), the collective thrust and body torques produced, the
//! attitude and rate setpoints, saturation flags and [`ControlTelemetry`].
//!
//! Per tick (PX4 style: clamp dt, run the math, check the outputs are finite):
//! 1. dt from successive `time_s`: a step in (0, 4·T] is used as is (T = 1/`SCHED_RATE_HZ`);
//!    zero, non-finite or larger steps use T (`dt_clamped`); time going backwards resets
//!    every estimator at the current state (`reset`). The first tick resets too.
//! 2. CDKF (paper 3.1): both swing filters (θ_l, φ_l) propagate by dt, and update when a new
//!    finite measurement came with this tick. Then the swing estimator
//!    (`estimation::swing_estimator`, every tick whichever controller flies, so a switch
//!    to the swing controller finds it converged): it predicts the cable
//!    direction with the IMU (or the thrust) and corrects it with the accelerometer
//!    direction and/or the swing sensor (`SWING_SRC`), using the collective thrust the
//!    mixer produced at the previous tick (the one the IMU sample was taken under).
//! 3. Outer loops: ADRC (paper 3.2) steps every tick, whichever controller flies, so its
//!    ESOs stay current; PBC (eqs. 34–35 corrected, fed the CDKF's filtered angles and rates
//!    — the raw 0.1 rad-σ measurement would be too noisy) is a static law and is evaluated
//!    only when `CTRL_OUTER` selects it; so is the swing LQR (`control::swing`, a static
//!    law on the swing estimate, with the ADRC altitude channel's thrust). The ESO sample time is the latest measured dt (its
//!    prediction in `commit` spans the next interval, which in lockstep equals the last one),
//!    retuned only when dt changes by more than round-off (relative 1e-9). The ESO
//!    structure and bandwidths follow the state's [`StateSource`] (set by the front-end
//!    with [`FlightControl::set_state_source`]; default exact, the paper's assumption) and
//!    `ESO_MODE` ([`ControlConfig::adrc_config`]).
//!    Because the ESOs always run with the thrust actually applied and the measured attitude,
//!    a switch between controllers is bumpless for the observers, and the total-disturbance
//!    telemetry is always available. (The λ pair of the angle/rate loops changes with the
//!    controller, Tables 4/5, so the torque may step slightly at a switch.)
//!    A live switch to or from the swing controller starts from the outgoing loop's last
//!    attitude setpoint and blends into the incoming one with a decaying offset
//!    (`control::swing_transfer`, τ = 0.1 s), so neither the tilt nor the thrust steps.
//! 4. Angle loop (λθ) → body-rate setpoint; rate loop (λω) → torques (paper 3.3).
//! 5. Mixer (inverse eqs. 16–19, attitude-first saturation) → rotor thrusts.
//! 6. ADRC `commit` with the collective thrust the mixer actually produced.
//!
//! If the state or setpoint is non-finite, or any output would be, the tick outputs zero
//! thrust with `fault` set; estimators are not fed the bad values (and are reset at the next
//! good state if an output went non-finite). Deterministic: no clock, no randomness, no heap
//! allocation per tick.

use crate::control::adrc::Adrc;
use crate::control::attitude::AttitudeController;
use crate::control::mixer::{Mixer, MixerError, SaturationFlags};
use crate::control::pbc::{Pbc, SwingEstimate};
use crate::control::rate::RateController;
use crate::control::swing::{SwingAxes, SwingController};
use crate::control::swing_design::DesignError;
use crate::control::swing_transfer::BumplessTransfer;
use crate::estimation::cdkf::{Cdkf, CdkfParams};
use crate::estimation::swing_estimator::{SwingEstimator, SwingEstimatorInput, SwingObservation};
use crate::params::{ControlConfig, OuterController, ParamError, ParamRegistry};
use crate::types::{
    AttitudeSetpoint, ConfigError, ImuSample, PositionSetpoint, StateSource, SwingMeasurement,
    VehicleState,
};
use thiserror::Error;

/// A dt larger than this many nominal periods is treated as a glitch (nominal used).
pub const DT_MAX_PERIODS: f64 = 4.0;

/// Relative change of the measured dt below which the ESOs keep their sample time. The
/// floating-point jitter of t_k − t_{k−1} on a fixed-rate clock is ~1e-12 relative (t_k = k·T
/// rounded); retuning the observer gains for it would change them by round-off only, so
/// they are recomputed only when the period really changes.
const SAMPLE_TIME_REL_TOL: f64 = 1e-9;

/// What one tick consumes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ControlInput {
    /// Simulation time of the measurement, s.
    pub time_s: f64,
    /// Measured vehicle state.
    pub state: VehicleState,
    /// `Some` only when a new swing measurement arrived with this tick.
    pub swing: Option<SwingMeasurement>,
    /// `Some` when an IMU sample came with this tick (HIL_SENSOR accel + gyro).
    pub imu: Option<ImuSample>,
    /// What to track.
    pub setpoint: PositionSetpoint,
}

/// Estimates and flags of one tick, for logs and MAVLink telemetry.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ControlTelemetry {
    /// Which outer loop flew this tick.
    pub controller: OuterController,
    /// ESO total-disturbance estimates [TD_x, TD_y, TD_z], m/s² (always running).
    pub total_disturbance: [f64; 3],
    /// CDKF swing estimate (angles rad, rates rad/s).
    pub swing: SwingEstimate,
    /// True when a swing measurement was used this tick.
    pub swing_updated: bool,
    /// The swing estimator's estimate and what it rests on (`SWING_SRC`).
    pub swing_observer: SwingObservation,
    /// The dt used, s.
    pub dt_s: f64,
    /// True when the measured dt was replaced by the nominal period.
    pub dt_clamped: bool,
    /// True when the estimators were reset this tick (first tick, time went backwards).
    pub reset: bool,
    /// True when the roll/pitch setpoint hit the tilt limit in the angle loop.
    pub tilt_limited: bool,
    /// What the mixer gave up.
    pub mixer: SaturationFlags,
    /// Non-finite input or output: zero thrust was commanded.
    pub fault: bool,
}

/// What one tick produces.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ControlOutput {
    /// Rotor thrusts [f1..f4], N, in [0, f_max] (1 front, 2 right, 3 back, 4 left).
    pub rotor_thrust_n: [f64; 4],
    /// Normalised rotor commands f_i / f_max in [0, 1].
    pub rotor_command: [f64; 4],
    /// Collective thrust produced, N.
    pub thrust_n: f64,
    /// Body torques produced, N·m.
    pub torque_nm: [f64; 3],
    /// The outer loop's setpoint (u1 demanded, φ_d, θ_d, ψ_d).
    pub attitude_setpoint: AttitudeSetpoint,
    /// Body-rate setpoint, rad/s.
    pub rate_setpoint_rad_s: [f64; 3],
    /// True when the mixer limited anything.
    pub saturated: bool,
    /// Estimates and flags.
    pub telemetry: ControlTelemetry,
}

/// A configuration the flight control cannot run with.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FlightControlError {
    /// A value outside its parameter range.
    #[error("parameter: {0}")]
    Param(#[from] ParamError),
    /// A derived controller/estimator configuration is invalid.
    #[error("controller configuration: {0}")]
    Config(#[from] ConfigError),
    /// The mixer geometry is invalid.
    #[error("mixer: {0}")]
    Mixer(#[from] MixerError),
    /// No swing-controller gain can be designed with these values.
    #[error("swing controller: {0}")]
    Swing(#[from] DesignError),
}

/// The control core: estimators, outer loops, nested attitude loops and the mixer.
#[derive(Debug, Clone)]
pub struct FlightControl {
    cfg: ControlConfig,
    nominal_dt_s: f64,
    /// Where the state comes from (selects the ESO structure under `ESO_MODE` auto).
    state_source: StateSource,
    adrc: Adrc,
    pbc: Pbc,
    /// Swing filters [θ_l, φ_l].
    cdkf: [Cdkf; 2],
    swing: SwingController,
    swing_estimator: SwingEstimator,
    /// Collective thrust the mixer produced at the previous tick, N.
    last_thrust_n: f64,
    attitude: AttitudeController,
    rate: RateController,
    mixer: Mixer,
    last_time_s: Option<f64>,
    last_swing: SwingMeasurement,
    needs_reset: bool,
    last_attitude_sp: AttitudeSetpoint,
    /// The outer loop that flew the last good tick (None after a reset).
    last_outer: Option<OuterController>,
    /// Blends the attitude setpoint across a switch to or from the swing controller.
    transfer: BumplessTransfer,
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn state_finite(s: &VehicleState) -> bool {
    all_finite(&s.position_m)
        && all_finite(&s.velocity_m_s)
        && all_finite(&s.euler_rad)
        && all_finite(&s.body_rate_rad_s)
}

fn setpoint_finite(s: &PositionSetpoint) -> bool {
    all_finite(&s.position_m)
        && all_finite(&s.velocity_m_s)
        && all_finite(&s.acceleration_m_s2)
        && s.yaw_rad.is_finite()
}

impl FlightControl {
    /// Build from a typed configuration; refuses values outside the parameter ranges.
    pub fn new(cfg: &ControlConfig) -> Result<Self, FlightControlError> {
        cfg.validate()?;
        let dt = cfg.control_period_s();
        let adrc = Adrc::try_new(&cfg.adrc_config(dt, StateSource::Exact))?;
        let pbc = Pbc::try_new(&cfg.pbc_config())?;
        let cdkf = Cdkf::try_new(&cfg.cdkf_params(StateSource::Exact))?;
        let swing = SwingController::try_new(&cfg.swing_config(dt))?;
        let swing_estimator = SwingEstimator::try_new(&cfg.swing_estimator_config())?;
        let outer = cfg.outer;
        Ok(Self {
            cfg: *cfg,
            nominal_dt_s: dt,
            state_source: StateSource::Exact,
            adrc,
            pbc,
            cdkf: [cdkf.clone(), cdkf],
            swing,
            swing_estimator,
            last_thrust_n: cfg.vehicle.hover_thrust_n().min(cfg.max_collective_n()),
            attitude: AttitudeController::new(&cfg.attitude_config(outer)),
            rate: RateController::new(&cfg.rate_config(outer)),
            mixer: Mixer::new(&cfg.mixer)?,
            last_time_s: None,
            last_swing: SwingMeasurement::default(),
            needs_reset: true,
            last_attitude_sp: AttitudeSetpoint::default(),
            last_outer: None,
            transfer: BumplessTransfer::default(),
        })
    }

    /// Build from the parameter registry.
    pub fn from_registry(reg: &ParamRegistry) -> Result<Self, FlightControlError> {
        Self::new(&reg.control_config())
    }

    /// The configuration in use.
    pub fn config(&self) -> &ControlConfig {
        &self.cfg
    }

    /// Nominal control period 1/`SCHED_RATE_HZ`, s.
    pub fn nominal_period_s(&self) -> f64 {
        self.nominal_dt_s
    }

    /// ESO total-disturbance estimates [TD_x, TD_y, TD_z], m/s².
    pub fn total_disturbance(&self) -> [f64; 3] {
        self.adrc.total_disturbance()
    }

    /// The swing controller (its designed gains and closed-loop poles).
    pub fn swing_controller(&self) -> &SwingController {
        &self.swing
    }

    /// Restart every estimator at `state` (ESOs at hover disturbance, CDKFs at the last
    /// measured swing with zero rate, command filters at the measured attitude).
    pub fn reset(&mut self, time_s: f64, state: &VehicleState) {
        self.adrc.reset(state);
        self.cdkf[0].reset(self.last_swing.theta_l_rad);
        self.cdkf[1].reset(self.last_swing.phi_l_rad);
        self.swing_estimator.reset(Some(self.last_swing));
        let hover = self
            .cfg
            .vehicle
            .hover_thrust_n()
            .min(self.cfg.max_collective_n());
        self.last_thrust_n = hover;
        self.swing.reset(hover, state.euler_rad[2]);
        self.attitude.reset(state.euler_rad);
        self.last_time_s = time_s.is_finite().then_some(time_s);
        self.needs_reset = !state_finite(state);
        self.last_attitude_sp = AttitudeSetpoint {
            thrust_n: 0.0,
            euler_rad: [0.0, 0.0, state.euler_rad[2]],
        };
        self.last_outer = None;
        self.transfer.reset();
    }

    /// Live tuning: apply a new configuration keeping the estimator states (ESO states,
    /// command filters). A change of the CDKF parameters restarts the swing filters at
    /// their current angle estimates (the filter has no in-place retune).
    pub fn apply_params(&mut self, cfg: &ControlConfig) -> Result<(), FlightControlError> {
        cfg.validate()?;
        let mixer = Mixer::new(&cfg.mixer)?;
        let sample_time = self.adrc.config().sample_time_s;
        let adrc_cfg = cfg.adrc_config(sample_time, self.state_source);
        adrc_cfg.validate()?;
        let pbc_cfg = cfg.pbc_config();
        pbc_cfg.validate()?;
        let cdkf_params = cfg.cdkf_params(self.state_source);
        cdkf_params.validate()?;
        let est_cfg = cfg.swing_estimator_config();
        est_cfg.validate()?;
        // The design can fail only for values the ranges admit but the model cannot use;
        // designing into a copy keeps "refused changes nothing".
        let mut swing = self.swing.clone();
        swing.set_config(&cfg.swing_config(cfg.control_period_s()))?;
        // Every check passed: apply.
        self.adrc.set_config(&adrc_cfg)?;
        self.pbc.set_config(&pbc_cfg)?;
        self.swing = swing;
        self.swing_estimator.set_config(&est_cfg)?;
        if cdkf_params != self.cfg.cdkf_params(self.state_source) {
            self.restart_swing_filters(&cdkf_params);
        }
        self.mixer = mixer;
        self.cfg = *cfg;
        self.nominal_dt_s = cfg.control_period_s();
        self.select_inner_gains(cfg.outer);
        Ok(())
    }

    /// Restart both swing filters with `params` at their current angle estimates (the
    /// filter has no in-place retune).
    fn restart_swing_filters(&mut self, params: &CdkfParams) {
        for f in &mut self.cdkf {
            let angle = f.angle();
            *f = Cdkf::new(params);
            f.reset(angle);
        }
    }

    /// Declare where the states given to [`Self::tick`] come from: the exact state
    /// (default; the paper's tunings) or an estimate (tunings for real sensing). Under
    /// `ESO_MODE` auto this switches the ESO structure (bumplessly: the observers keep
    /// their velocity and disturbance estimates) and the bandwidths to `ESO_OMEGA_XY` /
    /// `ESO_OMEGA_Z`; the swing filters restart at their angle estimates with
    /// `CDKF_QC_EST` (`params/config.rs` has the measured reasons).
    pub fn set_state_source(&mut self, source: StateSource) {
        if source == self.state_source {
            return;
        }
        let sample_time = self.adrc.config().sample_time_s;
        let cdkf_params = self.cfg.cdkf_params(source);
        // The config was validated when it was applied; the source only picks among its
        // validated values.
        if cdkf_params.validate().is_err()
            || self
                .adrc
                .set_config(&self.cfg.adrc_config(sample_time, source))
                .is_err()
        {
            return;
        }
        if cdkf_params != self.cfg.cdkf_params(self.state_source) {
            self.restart_swing_filters(&cdkf_params);
        }
        self.state_source = source;
    }

    /// Where the states come from (see [`Self::set_state_source`]).
    pub fn state_source(&self) -> StateSource {
        self.state_source
    }

    /// Apply the registry's current values (see [`Self::apply_params`]).
    pub fn apply_registry(&mut self, reg: &ParamRegistry) -> Result<(), FlightControlError> {
        self.apply_params(&reg.control_config())
    }

    fn select_inner_gains(&mut self, outer: OuterController) {
        self.attitude.set_config(&self.cfg.attitude_config(outer));
        self.rate.set_config(&self.cfg.rate_config(outer));
    }

    /// The step to use and whether it was clamped; resets on time going backwards.
    fn step_time(&mut self, input: &ControlInput, telem: &mut ControlTelemetry) -> f64 {
        let t = input.time_s;
        let nominal = self.nominal_dt_s;
        if self.needs_reset || self.last_time_s.is_none() {
            self.reset(t, &input.state);
            telem.reset = true;
            return nominal;
        }
        let Some(t0) = self.last_time_s else {
            return nominal;
        };
        if !t.is_finite() {
            telem.dt_clamped = true;
            return nominal;
        }
        let dt = t - t0;
        if dt < 0.0 {
            self.reset(t, &input.state);
            telem.reset = true;
            return nominal;
        }
        self.last_time_s = Some(t);
        if dt > 0.0 && dt <= DT_MAX_PERIODS * nominal {
            dt
        } else {
            telem.dt_clamped = true;
            nominal
        }
    }

    fn fault_output(&mut self, mut telem: ControlTelemetry) -> ControlOutput {
        telem.fault = true;
        ControlOutput {
            attitude_setpoint: self.last_attitude_sp,
            telemetry: telem,
            ..ControlOutput::default()
        }
    }

    /// One control period.
    pub fn tick(&mut self, input: &ControlInput) -> ControlOutput {
        let outer = self.cfg.outer;
        let mut telem = ControlTelemetry {
            controller: outer,
            ..ControlTelemetry::default()
        };
        let dt = self.step_time(input, &mut telem);
        telem.dt_s = dt;

        // 2. Swing filters: propagate to now, update with a new finite measurement.
        for f in &mut self.cdkf {
            f.propagate(dt);
        }
        if let Some(m) = input.swing {
            if m.theta_l_rad.is_finite() && m.phi_l_rad.is_finite() {
                self.cdkf[0].update(m.theta_l_rad);
                self.cdkf[1].update(m.phi_l_rad);
                self.last_swing = m;
                telem.swing_updated = true;
            }
        }
        let swing = SwingEstimate {
            theta_l_rad: self.cdkf[0].angle(),
            theta_l_rate_rad_s: self.cdkf[0].rate(),
            phi_l_rad: self.cdkf[1].angle(),
            phi_l_rate_rad_s: self.cdkf[1].rate(),
        };
        telem.swing = swing;
        telem.total_disturbance = self.adrc.total_disturbance();

        let state = &input.state;
        let sp = &input.setpoint;
        if !state_finite(state) || !setpoint_finite(sp) {
            telem.swing_observer = *self.swing_estimator.observation_last();
            return self.fault_output(telem);
        }

        // 2. (cont.) Swing estimator (IMU sample taken under the previous tick's thrust).
        let obs = self.swing_estimator.step(&SwingEstimatorInput {
            dt_s: dt,
            euler_rad: state.euler_rad,
            thrust_n: self.last_thrust_n,
            imu: input.imu,
            sensor: input.swing,
        });
        telem.swing_observer = obs;

        // The ESO sample time is the control period actually elapsing (up to round-off).
        let ts = self.adrc.config().sample_time_s;
        if (dt - ts).abs() > SAMPLE_TIME_REL_TOL * ts {
            let mut c = *self.adrc.config();
            c.sample_time_s = dt;
            // dt ∈ (0, 4/50 s] always lies in the ESO's accepted range.
            if self.adrc.set_config(&c).is_err() {
                return self.fault_output(telem);
            }
        }

        // 3. The ADRC step (ESO correction + its law) runs every tick so its observers stay
        //    current; the PBC law (stateless but for its held last command) only when it flies.
        let adrc_sp = self.adrc.step(state, sp);
        let att_sp = match outer {
            OuterController::Adrc => adrc_sp,
            OuterController::Pbc => self.pbc.step(state, &swing, sp),
            OuterController::Swing => self.swing.step(
                state,
                &SwingAxes::from_cable(obs.cable_dir, obs.cable_dir_rate),
                sp,
                adrc_sp.thrust_n,
            ),
        };
        // A switch to or from the swing controller in flight starts from the outgoing
        // command and blends into the incoming one (control::swing_transfer).
        if let Some(prev) = self.last_outer {
            if prev != outer && (prev == OuterController::Swing || outer == OuterController::Swing)
            {
                self.transfer.start(&self.last_attitude_sp, &att_sp);
            }
        }
        let att_sp = self.transfer.apply(att_sp, dt, self.cfg.tilt_max_rad);

        // 4. Nested loops (paper 3.3).
        let att = self
            .attitude
            .step(att_sp.euler_rad, state.euler_rad, state.body_rate_rad_s, dt);
        let torque = self.rate.step(
            state.body_rate_rad_s,
            att.rate_setpoint_rad_s,
            att.rate_setpoint_dot_rad_s2,
        );
        telem.tilt_limited = att.tilt_limited;

        // 5. Mixer.
        let mix = self.mixer.mix(att_sp.thrust_n, torque);
        telem.mixer = mix.saturation;

        // 6. ESO prediction with the thrust actually produced.
        self.adrc.commit(mix.thrust_n, state);
        self.last_thrust_n = mix.thrust_n;
        telem.total_disturbance = self.adrc.total_disturbance();

        let out = ControlOutput {
            rotor_thrust_n: mix.rotor_thrust_n,
            rotor_command: mix.rotor_command,
            thrust_n: mix.thrust_n,
            torque_nm: mix.torque_nm,
            attitude_setpoint: att_sp,
            rate_setpoint_rad_s: att.rate_setpoint_rad_s,
            saturated: mix.saturation.any(),
            telemetry: telem,
        };
        let finite = all_finite(&out.rotor_thrust_n)
            && all_finite(&out.rotor_command)
            && out.thrust_n.is_finite()
            && all_finite(&out.torque_nm)
            && out.attitude_setpoint.thrust_n.is_finite()
            && all_finite(&out.attitude_setpoint.euler_rad)
            && all_finite(&out.rate_setpoint_rad_s)
            && all_finite(&telem.total_disturbance)
            && !mix.saturation.invalid_input;
        if !finite {
            // Recover at the next good tick rather than carry poisoned estimator states.
            self.needs_reset = true;
            let mut t = telem;
            t.total_disturbance = [0.0; 3];
            return self.fault_output(t);
        }
        self.last_attitude_sp = att_sp;
        self.last_outer = Some(outer);
        out
    }
}
