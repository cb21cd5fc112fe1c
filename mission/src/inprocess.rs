//! # In-process runner: plant, sensors and flight control stepped together, no sockets
//!
//! Input: a [`Scenario`] and [`RunOptions`] (controller, model, control rate, noise, which
//! override the scenario's `[scenario]` choices). Output: one [`TraceRow`] per control tick
//! and, over the whole run, [`RunOutput`] (trace + metrics).
//!
//! One control tick at time t_k = k / rate (simulation clock, owned by the plant):
//! 1. sample the sensors from the plant's truth at t_k (the state sensor every tick — its
//!    rate is set to the control rate; the swing sensor when its 100 Hz schedule is due);
//! 2. tick the flight control with the measured state, the new swing measurement (if any)
//!    and the profile's setpoint at t_k → normalised rotor commands;
//! 3. step the plant `substeps = physics_rate / control_rate` times with those commands held
//!    (zero-order hold, as a real ESC does between two actuator messages).
//!
//! The trace row of tick k holds the truth at t_k and what the controller computed at t_k.
//! The ratio physics/control must be an integer (else [`RunError::RateRatio`]).
//! Deterministic: same scenario and options → bit-identical trace. No allocation in the
//! loop except the trace `Vec`, reserved for the whole run up front.
//! A scenario with a `[mission] plan` is flown by [`run`] through `crate::plan_run` (the
//! whole vehicle: commander, navigator, mission store, flight control); [`Runner`] itself
//! refuses it ([`RunError::PlanScenario`]).
//! The vehicle starts as the scenario's `[initial]` says; for airborne starts the flight
//! control is simply ticked from t = 0 (armed and flying, as in the paper's cases).
//!
//! Autopilot parameters: registry defaults, then the scenario's `[params]`, then
//! `CTRL_OUTER` from the controller choice and `SCHED_RATE_HZ` from the control rate (these
//! two are refused in `[params]`, so a run has one source for each). Sensors: the sensing
//! profile `--sensing` / `[scenario] sensing` (default `ideal`), overlaid by the scenario's
//! `[plant.sensors]` keys ([`plant_config`]); in `ideal` the global switch
//! `sensors.noise_enabled` follows `--noise` / `[scenario] noise`, the other profiles are
//! noisy by definition. With the exact state sensor (`ideal`) the flight control flies on
//! it, exactly as before. A profile without it (`mocap`, `gps`, `rtk`) flies the EKF:
//! each tick's readings become the frame SITL would send (`sim_bridge::link::frame`),
//! rounded as the wire rounds it (`SensorFrame::quantised`), fed to the autopilot's
//! navigation front-end, whose estimate the controller flies; the trace gains the estimate
//! and `metrics.json` the estimation errors.
//! If the plant faults (singular state) or its state goes non-finite, the run stops there
//! ([`RunOutput::stopped_at_s`]) and windows it does not cover get `null` settle times.

use autopilot::estimation::navigation::Navigation;
use autopilot::estimation::swing_estimator::bias_corrected;
use autopilot::params::ParamRegistry;
use autopilot::profile::SetpointProfile;
use autopilot::scheduler::{ControlInput, FlightControl};
use autopilot::types::{ImuSample, PositionSetpoint, StateSource, SwingMeasurement, VehicleState};
use sim_bridge::params::PlantConfig;
use sim_bridge::plant::Plant;
use sim_bridge::sensors::{SensingProfile, SensorSuite};

use crate::metrics::{self, MetricOptions, Metrics, RunLabel};
use crate::scenario::{Controller, Model, Scenario};
use crate::trace::{EstimateRow, TraceRow};

/// The local origin of a run: the simulator's configured home (its GPS fixes are placed
/// about it, so the autopilot's geodetic → local conversion must use the same).
pub fn home_origin(cfg: &PlantConfig) -> hil_wire::GeoOrigin {
    let h = &cfg.sensors.home;
    hil_wire::GeoOrigin {
        lat_deg: h.latitude_deg,
        lon_deg: h.longitude_deg,
        alt_amsl_m: h.altitude_msl_m,
    }
}

/// The EKF's view for the trace, beside the true velocity.
pub fn estimate_row(nav: &Navigation, true_velocity_m_s: [f64; 3]) -> EstimateRow {
    let ekf = nav.ekf();
    let nan3 = [f64::NAN; 3];
    let e = ekf.estimate();
    let r = ekf.report();
    if !e.valid {
        return EstimateRow {
            true_velocity_m_s,
            position_m: nan3,
            velocity_m_s: nan3,
            euler_rad: nan3,
            gyro_bias_rad_s: nan3,
            accel_bias_m_s2: nan3,
            baro_bias_m: f64::NAN,
            pos_horiz_std_m: f64::NAN,
            pos_vert_std_m: f64::NAN,
            flags: r.flags,
        };
    }
    EstimateRow {
        true_velocity_m_s,
        position_m: e.position_m,
        velocity_m_s: e.velocity_m_s,
        euler_rad: e.euler_rad,
        gyro_bias_rad_s: e.gyro_bias_rad_s,
        accel_bias_m_s2: e.accel_bias_m_s2,
        baro_bias_m: e.baro_bias_m,
        pos_horiz_std_m: r.pos_horiz_accuracy_m,
        pos_vert_std_m: r.pos_vert_accuracy_m,
        flags: r.flags,
    }
}

/// What the command line (or a test) overrides.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunOptions {
    /// Controller; `None` = the scenario's.
    pub controller: Option<Controller>,
    /// Plant model; `None` = the scenario's.
    pub model: Option<Model>,
    /// Control rate, Hz; `None` = [`DEFAULT_RATE_HZ`].
    pub rate_hz: Option<f64>,
    /// Sensor noise (the legacy switch, `ideal` only); `None` = the scenario's `noise`.
    pub noise: Option<bool>,
    /// Sensing profile; `None` = the scenario's `sensing`, else `ideal`.
    pub sensing: Option<SensingProfile>,
    /// Simulated duration, s; `None` = the scenario's `duration_s`.
    pub duration_s: Option<f64>,
}

/// Default control rate, Hz (PX4's HIL_SENSOR rate, `DESIGN.md`).
pub const DEFAULT_RATE_HZ: f64 = 250.0;

/// A run that cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The physics rate is not an integer multiple of the control rate.
    #[error("{origin}: physics rate {physics_hz} Hz is not an integer multiple of the control rate {control_hz} Hz (substeps per tick must be a whole number)")]
    RateRatio {
        origin: String,
        physics_hz: f64,
        control_hz: f64,
    },
    /// A parameter (from `[params]`, the controller or the rate) was refused.
    #[error("{origin}: parameter {name}: {reason}")]
    Param {
        origin: String,
        name: String,
        reason: String,
    },
    /// A parameter the runner sets itself appears in `[params]`.
    #[error("{origin}: `params.{name}` is set by the runner; use {instead}")]
    ReservedParam {
        origin: String,
        name: String,
        instead: &'static str,
    },
    /// The duration override is not a positive finite number.
    #[error("duration must be finite and > 0, got {0}")]
    Duration(f64),
    /// The plant refused the initial conditions or configuration.
    #[error("{origin}: plant: {reason}")]
    Plant { origin: String, reason: String },
    /// [`Runner`] flies setpoint profiles; a scenario with a `[mission] plan` needs the
    /// commander, navigator and mission store: [`run`] flies it with `crate::plan_run`.
    #[error("{origin}: a plan scenario (plan {plan}) is flown by `inprocess::run` / `plan_run::run`, not by `Runner`")]
    PlanScenario { origin: String, plan: String },
    /// A plan flight could not be set up or started (upload or arming refused).
    #[error("{origin}: plan flight: {reason}")]
    Plan { origin: String, reason: String },
}

/// The resolved choices of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Scenario name.
    pub scenario: String,
    /// Controller flown.
    pub controller: Controller,
    /// Plant model.
    pub model: Model,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Physics steps per control tick.
    pub substeps: u32,
    /// Number of control ticks (rows).
    pub ticks: u64,
    /// Sensor noise on (the global switch after the profile and the legacy switch).
    pub noise: bool,
    /// The sensing profile flown.
    pub sensing: SensingProfile,
}

/// Trace, metrics and what happened.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The resolved choices.
    pub spec: RunSpec,
    /// One row per control tick.
    pub trace: Vec<TraceRow>,
    /// The scenario's windows evaluated on the trace.
    pub metrics: Metrics,
    /// Simulation time at which the plant could not continue (non-finite state or a
    /// singular configuration), if it happened; the trace stops there.
    pub stopped_at_s: Option<f64>,
    /// Every autopilot parameter of the run (MAVLink name, value), in index order.
    pub params: Vec<(String, f64)>,
}

impl RunOutput {
    /// Writes the run's files into `dir` (created if needed): `trace.csv`, `metrics.json`,
    /// `params.json` (`{NAME: value}`, every autopilot parameter flown) and `report.html`.
    pub fn write_dir(&self, dir: &std::path::Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        crate::trace::write_csv_file(&dir.join("trace.csv"), &self.trace)?;
        let json = serde_json::to_string_pretty(&self.metrics).map_err(std::io::Error::other)?;
        std::fs::write(dir.join("metrics.json"), json + "\n")?;
        let params: serde_json::Map<String, serde_json::Value> = self
            .params
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::json!(v)))
            .collect();
        let json = serde_json::to_string_pretty(&params).map_err(std::io::Error::other)?;
        std::fs::write(dir.join("params.json"), json + "\n")?;
        let run = crate::report::RunData::load(dir).map_err(std::io::Error::other)?;
        crate::report::write_report(&run, &dir.join("report.html")).map_err(std::io::Error::other)
    }
}

/// The stepped closed loop.
#[derive(Debug)]
pub struct Runner {
    spec: RunSpec,
    plant: Plant,
    sensors: SensorSuite,
    control: FlightControl,
    profile: SetpointProfile,
    gravity_m_s2: f64,
    tick: u64,
    last_state: VehicleState,
    stopped_at_s: Option<f64>,
    params: Vec<(String, f64)>,
    /// The navigation front-end, for a profile without the exact state: the sensors'
    /// frames (quantised as the wire would) go through it, as in SITL.
    nav: Option<Navigation>,
}

/// The autopilot parameter registry for a run: defaults, then `[params]`, then the
/// controller and the control rate.
pub(crate) fn registry_for(
    scn: &Scenario,
    controller: Controller,
    rate_hz: f64,
) -> Result<ParamRegistry, RunError> {
    let origin = &scn.origin;
    let mut reg = ParamRegistry::new();
    for (name, value) in &scn.params {
        let instead = match name.as_str() {
            "CTRL_OUTER" => Some("[scenario] controller or --controller"),
            "SCHED_RATE_HZ" => Some("--rate"),
            _ => None,
        };
        if let Some(instead) = instead {
            return Err(RunError::ReservedParam {
                origin: origin.clone(),
                name: name.clone(),
                instead,
            });
        }
        reg.set(name, *value).map_err(|e| RunError::Param {
            origin: origin.clone(),
            name: name.clone(),
            reason: e.to_string(),
        })?;
    }
    let mut set = |name: &str, v: f64| {
        reg.set(name, v).map(|_| ()).map_err(|e| RunError::Param {
            origin: origin.clone(),
            name: name.to_string(),
            reason: e.to_string(),
        })
    };
    set("CTRL_OUTER", controller.ctrl_outer())?;
    set("SCHED_RATE_HZ", rate_hz)?;
    Ok(reg)
}

/// The plant of a run, resolved from the scenario and the options.
#[derive(Debug, Clone)]
pub struct RunPlant {
    /// The validated plant configuration.
    pub config: PlantConfig,
    /// The sensing profile.
    pub sensing: SensingProfile,
    /// Physics steps per control tick.
    pub substeps: u32,
}

/// The plant configuration of a run at control rate `rate_hz`: the scenario's `[plant]`
/// over the sensing profile (`opt.sensing`, else the scenario's, else `ideal`), the legacy
/// noise switch (`opt.noise`, else the scenario's; `ideal` only), and the exact-state and
/// IMU sensors, when the profile has them, at the control rate (the controller reads the
/// state every tick; one IMU sample per tick, as HIL_SENSOR carries).
pub fn plant_config(scn: &Scenario, opt: &RunOptions, rate_hz: f64) -> Result<RunPlant, RunError> {
    let sensing = opt.sensing.or(scn.meta.sensing).unwrap_or_default();
    let noise = opt.noise.unwrap_or(scn.meta.noise);
    let plant_err = |e: sim_bridge::scenario::ScenarioError| RunError::Plant {
        origin: scn.origin.clone(),
        reason: e.to_string(),
    };
    let mut cfg = scn
        .plant
        .config_for(sensing, Some(noise))
        .map_err(plant_err)?;
    let physics_hz = cfg.physics_rate_hz;
    let n_sub = substeps(physics_hz, rate_hz).ok_or_else(|| RunError::RateRatio {
        origin: scn.origin.clone(),
        physics_hz,
        control_hz: rate_hz,
    })?;
    if cfg.sensors.state.rate_hz > 0.0 {
        cfg.sensors.state.rate_hz = rate_hz;
    }
    if cfg.sensors.imu.rate_hz > 0.0 {
        cfg.sensors.imu.rate_hz = rate_hz;
    }
    cfg.validate_as(&scn.origin).map_err(|e| RunError::Plant {
        origin: scn.origin.clone(),
        reason: e.to_string(),
    })?;
    Ok(RunPlant {
        config: cfg,
        sensing,
        substeps: n_sub,
    })
}

/// Physics steps per control tick, if `physics_hz / control_hz` is a whole number.
pub fn substeps(physics_hz: f64, control_hz: f64) -> Option<u32> {
    if !(physics_hz.is_finite() && control_hz.is_finite() && control_hz > 0.0) {
        return None;
    }
    let r = physics_hz / control_hz;
    let n = r.round();
    ((r - n).abs() <= 1e-9 * r.max(1.0) && n >= 1.0 && n <= u32::MAX as f64).then_some(n as u32)
}

impl Runner {
    /// Sets up the loop of `scn` with the overrides in `opt`.
    pub fn new(scn: &Scenario, opt: &RunOptions) -> Result<Self, RunError> {
        if let Some(p) = &scn.plan {
            return Err(RunError::PlanScenario {
                origin: scn.origin.clone(),
                plan: p.path.display().to_string(),
            });
        }
        let controller = opt.controller.unwrap_or(scn.meta.controller);
        let model = opt.model.unwrap_or(scn.meta.model);
        let rate_hz = opt.rate_hz.unwrap_or(DEFAULT_RATE_HZ);
        let duration_s = opt.duration_s.unwrap_or(scn.meta.duration_s);
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(RunError::Duration(duration_s));
        }

        // The registry first: it refuses a rate outside SCHED_RATE_HZ's range or not whole.
        let reg = registry_for(scn, controller, rate_hz)?;
        let RunPlant {
            config: cfg,
            sensing,
            substeps: n_sub,
        } = plant_config(scn, opt, rate_hz)?;
        let noise = cfg.sensors.noise_enabled;

        let mut control =
            FlightControl::new(&reg.control_config()).map_err(|e| RunError::Param {
                origin: scn.origin.clone(),
                name: "(control configuration)".into(),
                reason: e.to_string(),
            })?;

        let plant =
            Plant::new(&cfg, model.kind(), &scn.plant.initial).map_err(|e| RunError::Plant {
                origin: scn.origin.clone(),
                reason: e.to_string(),
            })?;
        let sensors = cfg.sensor_suite();
        // Without the exact state the EKF flies the vehicle. The scenario starts it at its
        // `[initial]` state as a vehicle that aligned on the ground before: the filter starts
        // there with a converged filter's uncertainties and zero IMU biases (the simulated
        // turn-on biases are not told to it).
        let nav = if cfg.sensors.state.rate_hz > 0.0 {
            None
        } else {
            let mut n = Navigation::new(&reg.ekf_params(), home_origin(&cfg)).map_err(|e| {
                RunError::Param {
                    origin: scn.origin.clone(),
                    name: "EKF2_*".into(),
                    reason: e.to_string(),
                }
            })?;
            let t0 = plant.truth();
            let v = &t0.vehicle;
            n.set_in_air(!scn.plant.initial.on_ground);
            n.initialise_at(
                t0.time_s,
                &VehicleState {
                    position_m: v.position_m,
                    velocity_m_s: v.velocity_m_s,
                    euler_rad: v.euler_rad,
                    body_rate_rad_s: v.body_rate_rad_s,
                },
            );
            // The controllers fly an estimate: under ESO_MODE auto the reduced-order ESO on
            // the EKF velocity and the estimate's bandwidths (as the vehicle does).
            control.set_state_source(StateSource::Estimate);
            Some(n)
        };

        // Ticks at t_k = k / rate for t_k < duration.
        let ticks = (duration_s * rate_hz - 1e-9).ceil().max(0.0) as u64;
        Ok(Runner {
            spec: RunSpec {
                scenario: scn.meta.name.clone(),
                controller,
                model,
                rate_hz,
                substeps: n_sub,
                ticks,
                noise,
                sensing,
            },
            plant,
            sensors,
            control,
            profile: scn.setpoint,
            gravity_m_s2: cfg.physical.gravity_m_s2,
            tick: 0,
            last_state: VehicleState::default(),
            stopped_at_s: None,
            params: reg
                .iter()
                .map(|(_, def, v)| (def.name.to_string(), v))
                .collect(),
            nav,
        })
    }

    /// The plant's true state now (before the next [`Runner::step`]): for an observer that
    /// samples its own sensors from the same flight (e.g. an estimator run open-loop).
    pub fn truth(&self) -> &sim_bridge::truth::Truth {
        self.plant.truth()
    }

    /// The navigation front-end, when the run flies an estimate.
    pub fn navigation(&self) -> Option<&Navigation> {
        self.nav.as_ref()
    }

    /// The resolved choices.
    pub fn spec(&self) -> &RunSpec {
        &self.spec
    }

    /// True once every tick has run, or the plant stopped.
    pub fn finished(&self) -> bool {
        self.tick >= self.spec.ticks || self.stopped_at_s.is_some()
    }

    /// Simulation time at which the plant could not continue, if it happened.
    pub fn stopped_at_s(&self) -> Option<f64> {
        self.stopped_at_s
    }

    /// One control tick (sense → control → `substeps` physics steps). Returns the tick's
    /// row, or `None` when the run is finished.
    pub fn step(&mut self) -> Option<TraceRow> {
        if self.finished() {
            return None;
        }
        let truth = self.plant.truth();
        let t = truth.time_s;
        let readings = self.sensors.sample(truth);
        let mut estimate = None;
        if let Some(nav) = &mut self.nav {
            // The frame SITL would carry, rounded as the wire rounds it (`mission run` ≈
            // `mission fly`); a frame the wire could not carry is not delivered.
            let frame = sim_bridge::link::frame::sensor_frame(
                (t * 1e6).round() as u64,
                self.tick == 0,
                &readings,
            );
            if let Ok(q) = frame.quantised() {
                if let Some(s) = nav.on_frame(&q) {
                    self.last_state = s;
                }
            }
            estimate = Some(estimate_row(nav, truth.vehicle.velocity_m_s));
        } else if let Some(s) = readings.state {
            self.last_state = VehicleState {
                position_m: s.position_m,
                velocity_m_s: s.velocity_m_s,
                euler_rad: s.euler_rad,
                body_rate_rad_s: s.body_rate_rad_s,
            };
        }
        let swing = readings.swing.map(|s| SwingMeasurement {
            theta_l_rad: s.swing_rad[0],
            phi_l_rad: s.swing_rad[1],
        });
        let setpoint: PositionSetpoint = self.profile.sample(t);
        let mut imu = readings.imu.map(|i| ImuSample {
            specific_force_m_s2: i.specific_force_m_s2,
            gyro_rad_s: i.angular_rate_rad_s,
        });
        if let Some(nav) = &self.nav {
            // As the vehicle does (vehicle.rs): on the estimate, the EKF's biases removed.
            imu = imu.map(|s| bias_corrected(s, &nav.ekf().estimate()));
        }
        let out = self.control.tick(&ControlInput {
            time_s: t,
            state: self.last_state,
            swing,
            setpoint,
            imu,
        });

        let tel = &out.telemetry;
        let row = TraceRow {
            time_s: t,
            position_m: truth.vehicle.position_m,
            setpoint_m: setpoint.position_m,
            swing_rad: truth.payload.swing_rad,
            swing_est_rad: [tel.swing.theta_l_rad, tel.swing.phi_l_rad],
            swing_rate_rad_s: truth.payload.swing_rate_rad_s,
            swing_rate_est_rad_s: [tel.swing.theta_l_rate_rad_s, tel.swing.phi_l_rate_rad_s],
            euler_rad: truth.vehicle.euler_rad,
            body_rate_rad_s: truth.vehicle.body_rate_rad_s,
            attitude_sp_rad: out.attitude_setpoint.euler_rad,
            total_disturbance_m_s2: tel.total_disturbance,
            thrust_n: out.thrust_n,
            torque_nm: out.torque_nm,
            rotor_thrust_n: out.rotor_thrust_n,
            tension_n: truth.cable.tension_n,
            taut: truth.cable.taut,
            saturated: out.saturated,
            estimate,
        };

        for _ in 0..self.spec.substeps {
            self.plant.step(&out.rotor_command);
        }
        // A singular state freezes the plant (`Plant::fault`); stop the run there. The
        // finiteness check is a second guard: a run never continues on NaN.
        let after = self.plant.truth();
        if after.fault || self.plant.fault().is_some() || !truth_is_finite(after) {
            self.stopped_at_s = Some(after.time_s);
        }
        self.tick += 1;
        Some(row)
    }

    /// Runs to the end, appending every row to `trace` (reserve it with [`Runner::spec`]'s
    /// `ticks` to keep the loop allocation-free).
    pub fn run_into(&mut self, trace: &mut Vec<TraceRow>) {
        while let Some(row) = self.step() {
            trace.push(row);
        }
    }

    /// The flight control, e.g. to apply a parameter change in flight as a PARAM_SET does
    /// (`FlightControl::apply_registry`).
    pub fn control_mut(&mut self) -> &mut FlightControl {
        &mut self.control
    }

    /// Every autopilot parameter of the run (MAVLink name, value), in index order.
    pub fn params(&self) -> &[(String, f64)] {
        &self.params
    }

    /// g used by the metrics, m/s² (the plant's).
    pub fn gravity_m_s2(&self) -> f64 {
        self.gravity_m_s2
    }
}

pub(crate) fn truth_is_finite(t: &sim_bridge::truth::Truth) -> bool {
    let v = &t.vehicle;
    let p = &t.payload;
    v.position_m
        .iter()
        .chain(&v.velocity_m_s)
        .chain(&v.euler_rad)
        .chain(&v.body_rate_rad_s)
        .chain(&p.swing_rad)
        .chain(&p.swing_rate_rad_s)
        .all(|x| x.is_finite())
}

/// Runs `scn` with `opt` to the end and evaluates its windows.
pub fn run(scn: &Scenario, opt: &RunOptions) -> Result<RunOutput, RunError> {
    if scn.plan.is_some() {
        // A plan: commander, navigator and mission store fly it (`crate::plan_run`).
        return crate::plan_run::run(scn, opt);
    }
    let mut runner = Runner::new(scn, opt)?;
    let mut trace = Vec::with_capacity(runner.spec().ticks as usize);
    runner.run_into(&mut trace);
    let spec = runner.spec().clone();
    let label = RunLabel {
        scenario: spec.scenario.clone(),
        controller: spec.controller.name().to_string(),
        model: spec.model.name().to_string(),
        rate_hz: spec.rate_hz,
    };
    let mopt = MetricOptions {
        include_td: spec.controller == Controller::Adrc,
        gravity_m_s2: runner.gravity_m_s2(),
    };
    let mut metrics = metrics::compute(&trace, &scn.windows, &label, &mopt);
    if let Some(t_stop) = runner.stopped_at_s() {
        // A window the trace does not cover to its end has no settle times or final value.
        for w in metrics.windows.iter_mut().filter(|w| w.end_s > t_stop) {
            w.mark_incomplete();
        }
    }
    Ok(RunOutput {
        spec,
        trace,
        metrics,
        stopped_at_s: runner.stopped_at_s(),
        params: runner.params().to_vec(),
    })
}
