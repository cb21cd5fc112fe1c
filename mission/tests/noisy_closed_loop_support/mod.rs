//! Test utility (not in the product): the in-process closed loop of `mission::inprocess`
//! with a realistic **state-estimate error** injected between the plant's truth and the
//! flight control, so the controllers can be flown on an "estimate" before the EKF exists.
//!
//! Inputs: a scenario (`case1`, `case2`), a controller, an [`EstimateError`] model, a seed,
//! optional parameter overrides and a duration. Output: [`NoisyRun`]: one
//! `mission::trace::TraceRow` per tick (truth, as `mission run` writes it), the estimate
//! the controller flew on, and the scenario's metrics (`mission::metrics::compute`).
//!
//! The loop is the runner's (`mission/src/inprocess.rs`, "One control tick"): sample the
//! sensors from the truth at t_k (the swing sensor at its 100 Hz), give the flight control
//! the state (here: truth + estimate error), hold the rotor commands over the physics
//! substeps. The flight control is told the state is an estimate
//! (`FlightControl::set_state_source(StateSource::Estimate)`) unless the error model is
//! [`EstimateError::none`] and `exact_source` is asked for.
//!
//! Error models (paper frames, SI units), each seeded through `sim_bridge::noise`:
//! - white: independent N(0, σ²) per tick on position, velocity, Euler angles, body rates
//!   (what a mocap-fed estimate looks like at the control rate: pose σ 1–5 mm, 0.5°);
//! - Gauss–Markov: first-order e_{k+1} = a e_k + σ√(1 − a²) n_k, a = e^(−T/τ), stationary σ,
//!   started from its stationary distribution (a GNSS-fed EKF's slow position error,
//!   σ ≈ 0.5 m horizontal / 0.3 m vertical after baro, τ tens of seconds; its velocity and
//!   tilt errors, σ ≈ 0.05–0.1 m/s and 0.2–0.5°, on shorter time constants).

#![allow(dead_code)] // each test binary uses a part of it

use autopilot::params::ParamRegistry;
use autopilot::scheduler::{ControlInput, FlightControl};
use autopilot::types::{ImuSample, StateSource, SwingMeasurement, VehicleState};
use mission::metrics::{self, MetricOptions, Metrics, RunLabel};
use mission::scenario::{Controller, Model, Scenario};
use mission::trace::TraceRow;
use sim_bridge::noise::NoiseStream;
use sim_bridge::plant::Plant;

/// Control rate of every run here, Hz (the default of `mission run`).
pub const RATE_HZ: f64 = 250.0;

/// A Gauss–Markov error per axis: a first-order process (correlation time τ), optionally
/// smoothed by a first-order lag (time constant τ_s) so that it has a derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkov {
    /// Stationary standard deviation per axis (of the smoothed output).
    pub sigma: [f64; 3],
    /// Correlation time τ, s.
    pub tau_s: f64,
    /// Smoothing lag τ_s, s (0 = none: the output is the first-order process itself).
    pub smoothing_s: f64,
}

/// State of one [`GaussMarkov`] axis set.
#[derive(Debug, Clone)]
struct GmState {
    model: GaussMarkov,
    noise: NoiseStream,
    /// First-order process.
    x: [f64; 3],
    /// Smoothed output.
    y: [f64; 3],
}

impl GmState {
    fn new(model: GaussMarkov, mut noise: NoiseStream) -> Self {
        // σ of the first-order process such that the lagged output has σ:
        // var(y) = var(x)·τ/(τ + τ_s).
        let k = ((model.tau_s + model.smoothing_s) / model.tau_s).sqrt();
        let mut x = [0.0; 3];
        for (xi, s) in x.iter_mut().zip(model.sigma) {
            *xi = noise.gaussian(s * k);
        }
        // With smoothing the output starts at zero and converges to the process over τ_s
        // (as an estimator initialised at the truth takes in the GNSS error); without, it
        // starts stationary.
        let y = if model.smoothing_s > 0.0 { [0.0; 3] } else { x };
        Self { model, noise, x, y }
    }

    /// Output and its time derivative (zero without smoothing, where it does not exist).
    fn value(&self) -> ([f64; 3], [f64; 3]) {
        let ts = self.model.smoothing_s;
        if ts > 0.0 {
            (
                self.y,
                std::array::from_fn(|i| (self.x[i] - self.y[i]) / ts),
            )
        } else {
            (self.x, [0.0; 3])
        }
    }

    fn advance(&mut self, dt: f64) {
        let m = self.model;
        let k = ((m.tau_s + m.smoothing_s) / m.tau_s).sqrt();
        let a = (-dt / m.tau_s).exp();
        let q = (1.0 - a * a).sqrt();
        for i in 0..3 {
            if m.smoothing_s > 0.0 {
                let b = -(-dt / m.smoothing_s).exp_m1();
                self.y[i] += b * (self.x[i] - self.y[i]);
            }
            self.x[i] = a * self.x[i] + self.noise.gaussian(m.sigma[i] * k * q);
        }
    }
}

/// What separates the state the controller is given from the truth.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimateError {
    /// White position error σ per axis, m.
    pub position_white_m: [f64; 3],
    /// White velocity error σ per axis, m/s.
    pub velocity_white_m_s: [f64; 3],
    /// White Euler-angle error σ per angle, rad.
    pub euler_white_rad: [f64; 3],
    /// White body-rate error σ per axis, rad/s.
    pub rate_white_rad_s: [f64; 3],
    /// Correlated position error, m.
    pub position_gm: Option<GaussMarkov>,
    /// Correlated velocity error, m/s.
    pub velocity_gm: Option<GaussMarkov>,
    /// Correlated Euler-angle error, rad.
    pub euler_gm: Option<GaussMarkov>,
}

impl EstimateError {
    /// No error at all (the controller sees the truth).
    pub fn none() -> Self {
        Self::default()
    }

    /// A mocap-fed estimate: white pose noise σ_p per axis (m) and `att_deg` on the
    /// angles, velocity σ 0.01 m/s and rates σ 0.005 rad/s (`sim_bridge`'s state-sensor
    /// defaults, `plant.toml`).
    pub fn mocap(position_sigma_m: f64, att_deg: f64) -> Self {
        Self {
            position_white_m: [position_sigma_m; 3],
            velocity_white_m_s: [0.01; 3],
            euler_white_rad: [att_deg.to_radians(); 3],
            rate_white_rad_s: [0.005; 3],
            ..Self::default()
        }
    }

    /// A GNSS-fed estimate: slow position error σ 0.5 m horizontal / 0.3 m vertical
    /// (τ = 60 s as the `gps` profile's receiver, smoothed over `smoothing_s`, whose derivative also enters the velocity:
    /// σ ≈ σ_p/√(τ·τ_s)), velocity noise σ `vel_white` m/s white, tilt error σ `tilt_deg`
    /// (τ = 5 s; yaw 2°), gyro noise 0.005 rad/s white.
    pub fn gps(smoothing_s: f64, vel_white_m_s: f64, tilt_deg: f64) -> Self {
        let tilt = tilt_deg.to_radians();
        Self {
            position_gm: Some(GaussMarkov {
                sigma: [0.5, 0.5, 0.3],
                tau_s: 60.0,
                smoothing_s,
            }),
            velocity_white_m_s: [vel_white_m_s; 3],
            euler_gm: Some(GaussMarkov {
                sigma: [tilt, tilt, 2f64.to_radians()],
                tau_s: 5.0,
                smoothing_s: 0.0,
            }),
            rate_white_rad_s: [0.005; 3],
            ..Self::default()
        }
    }
}

/// Stream ids of the injected errors (distinct from `sim_bridge`'s, which stop at 16).
const STREAM_BASE: u64 = 9_000;

/// The seeded error generator.
#[derive(Debug)]
struct Injector {
    model: EstimateError,
    white: NoiseStream,
    position: Option<GmState>,
    velocity: Option<GmState>,
    euler: Option<GmState>,
    dt: f64,
}

impl Injector {
    fn new(model: EstimateError, seed: u64, dt: f64) -> Self {
        let stream = |i| NoiseStream::new(seed, STREAM_BASE + i);
        Self {
            model,
            white: stream(0),
            position: model.position_gm.map(|g| GmState::new(g, stream(1))),
            velocity: model.velocity_gm.map(|g| GmState::new(g, stream(2))),
            euler: model.euler_gm.map(|g| GmState::new(g, stream(3))),
            dt,
        }
    }

    fn apply(&mut self, truth: &VehicleState) -> VehicleState {
        let m = self.model;
        let zero = ([0.0; 3], [0.0; 3]);
        // A smoothed position error moves the velocity estimate with it (as an EKF's
        // position is the integral of its velocity).
        let (ep, ep_dot) = self.position.as_ref().map_or(zero, GmState::value);
        let (ev, _) = self.velocity.as_ref().map_or(zero, GmState::value);
        let (ea, _) = self.euler.as_ref().map_or(zero, GmState::value);
        let mut s = *truth;
        for i in 0..3 {
            s.position_m[i] += self.white.gaussian(m.position_white_m[i]) + ep[i];
            s.velocity_m_s[i] += self.white.gaussian(m.velocity_white_m_s[i]) + ev[i] + ep_dot[i];
            s.euler_rad[i] += self.white.gaussian(m.euler_white_rad[i]) + ea[i];
            s.body_rate_rad_s[i] += self.white.gaussian(m.rate_white_rad_s[i]);
        }
        for g in [&mut self.position, &mut self.velocity, &mut self.euler]
            .into_iter()
            .flatten()
        {
            g.advance(self.dt);
        }
        s
    }
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct NoisyRun {
    /// One row per tick (truth), as `mission run` records it.
    pub trace: Vec<TraceRow>,
    /// The position the controller was given at each tick, m.
    pub estimate_m: Vec<[f64; 3]>,
    /// The scenario's windows evaluated on the trace.
    pub metrics: Metrics,
    /// The plant stopped (non-finite or singular) at this time, s.
    pub stopped_at_s: Option<f64>,
}

/// How to fly.
#[derive(Debug, Clone)]
pub struct RunSpec<'a> {
    /// Scenario (case1 or case2).
    pub scenario: &'a Scenario,
    /// Controller.
    pub controller: Controller,
    /// State-estimate error.
    pub error: EstimateError,
    /// Seed of the error streams (and of the plant's sensors).
    pub seed: u64,
    /// Parameter overrides (MAVLink name, value).
    pub params: Vec<(&'a str, f64)>,
    /// Simulated duration, s (`None` = the scenario's).
    pub duration_s: Option<f64>,
    /// Tell the flight control the state is exact (only meaningful with no error).
    pub exact_source: bool,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// The swing sensor's noise (paper Table 2, σ 0.1 rad, as in every sensing profile but
    /// `ideal`); `false` = the scenario's choice.
    pub swing_noise: bool,
}

impl<'a> RunSpec<'a> {
    /// Defaults: 250 Hz, seed 1, no overrides, the scenario's duration, source estimated,
    /// swing-sensor noise as the scenario says.
    pub fn new(scenario: &'a Scenario, controller: Controller, error: EstimateError) -> Self {
        Self {
            scenario,
            controller,
            error,
            seed: 1,
            params: Vec::new(),
            duration_s: None,
            exact_source: false,
            rate_hz: RATE_HZ,
            swing_noise: false,
        }
    }
}

/// Flies `spec`. Panics on a setup error (a test bug).
pub fn fly(spec: &RunSpec) -> NoisyRun {
    let scn = spec.scenario;
    let rate = spec.rate_hz;
    let mut reg = ParamRegistry::new();
    for (k, v) in &scn.params {
        reg.set(k, *v).expect("scenario param");
    }
    reg.set("CTRL_OUTER", spec.controller.ctrl_outer())
        .expect("controller");
    reg.set("SCHED_RATE_HZ", rate).expect("rate");
    for (k, v) in &spec.params {
        reg.set(k, *v).unwrap_or_else(|e| panic!("{k}: {e}"));
    }
    let mut control = FlightControl::new(&reg.control_config()).expect("control");
    if !spec.exact_source {
        control.set_state_source(StateSource::Estimate);
    }

    let mut cfg = scn.plant.config.clone();
    cfg.seed = spec.seed;
    // Only the swing sensor's noise matters here (the state comes from the injector).
    cfg.sensors.noise_enabled = scn.meta.noise || spec.swing_noise;
    cfg.sensors.state.rate_hz = rate;
    cfg.sensors.imu.rate_hz = rate;
    let substeps = (cfg.physics_rate_hz / rate).round() as u32;
    let mut plant = Plant::new(&cfg, Model::Full.kind(), &scn.plant.initial).expect("plant");
    let mut sensors = cfg.sensor_suite();
    let mut injector = Injector::new(spec.error, spec.seed, 1.0 / rate);

    let duration = spec.duration_s.unwrap_or(scn.meta.duration_s);
    let ticks = (duration * rate - 1e-9).ceil() as usize;
    let mut trace = Vec::with_capacity(ticks);
    let mut estimate_m = Vec::with_capacity(ticks);
    let mut stopped_at_s = None;
    for _ in 0..ticks {
        let truth = *plant.truth();
        let t = truth.time_s;
        let readings = sensors.sample(&truth);
        let exact = VehicleState {
            position_m: truth.vehicle.position_m,
            velocity_m_s: truth.vehicle.velocity_m_s,
            euler_rad: truth.vehicle.euler_rad,
            body_rate_rad_s: truth.vehicle.body_rate_rad_s,
        };
        let state = injector.apply(&exact);
        let swing = readings.swing.map(|s| SwingMeasurement {
            theta_l_rad: s.swing_rad[0],
            phi_l_rad: s.swing_rad[1],
        });
        let setpoint = scn.setpoint.sample(t);
        let out = control.tick(&ControlInput {
            time_s: t,
            state,
            swing,
            setpoint,
            imu: readings.imu.map(|i| ImuSample {
                specific_force_m_s2: i.specific_force_m_s2,
                gyro_rad_s: i.angular_rate_rad_s,
            }),
        });
        let tel = &out.telemetry;
        trace.push(TraceRow {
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
            estimate: None,
        });
        estimate_m.push(state.position_m);
        for _ in 0..substeps {
            plant.step(&out.rotor_command);
        }
        let after = plant.truth();
        let finite = after
            .vehicle
            .position_m
            .iter()
            .chain(&after.payload.swing_rad)
            .all(|v| v.is_finite());
        if after.fault || plant.fault().is_some() || !finite {
            stopped_at_s = Some(after.time_s);
            break;
        }
    }
    let label = RunLabel {
        scenario: scn.meta.name.clone(),
        controller: spec.controller.name().to_string(),
        model: Model::Full.name().to_string(),
        rate_hz: rate,
    };
    let mopt = MetricOptions {
        include_td: spec.controller == Controller::Adrc,
        gravity_m_s2: cfg.physical.gravity_m_s2,
    };
    let windows: Vec<_> = scn
        .windows
        .iter()
        .filter(|w| w.end_s <= duration + 1e-9)
        .cloned()
        .collect();
    let mut metrics = metrics::compute(&trace, &windows, &label, &mopt);
    if let Some(t_stop) = stopped_at_s {
        for w in metrics.windows.iter_mut().filter(|w| w.end_s > t_stop) {
            w.mark_incomplete();
        }
    }
    NoisyRun {
        trace,
        estimate_m,
        metrics,
        stopped_at_s,
    }
}

/// Figures of a run over an interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverFigures {
    /// Truth position RMS about the setpoint, 3-D, m.
    pub position_rms_m: f64,
    /// The same with the estimator's mean error over the interval removed (the slow GNSS
    /// bias the estimator is responsible for, not the controller), 3-D, m.
    pub position_rms_unbiased_m: f64,
    /// Per axis [x, y, z] of `position_rms_unbiased_m`, m.
    pub position_rms_axis_m: [f64; 3],
    /// RMS of TD_x, m/s² (zero in a settled hover without noise).
    pub td_x_rms: f64,
    /// RMS of TD_z + g, m/s².
    pub td_z_rms: f64,
    /// RMS of the commanded tilt √(φ_d² + θ_d²), deg (the actuator activity noise causes).
    pub tilt_cmd_rms_deg: f64,
    /// Largest swing angle from vertical, deg.
    pub swing_max_deg: f64,
}

/// [`HoverFigures`] of `run` over [from_s, to_s).
pub fn hover_figures(run: &NoisyRun, from_s: f64, to_s: f64, g: f64) -> HoverFigures {
    let rows: Vec<(&TraceRow, &[f64; 3])> = run
        .trace
        .iter()
        .zip(&run.estimate_m)
        .filter(|(r, _)| r.time_s >= from_s && r.time_s < to_s)
        .collect();
    let n = rows.len().max(1) as f64;
    let mut bias = [0.0; 3];
    for (r, est) in &rows {
        for ((b, p), e) in bias.iter_mut().zip(r.position_m).zip(*est) {
            *b += (p - e) / n;
        }
    }
    let (mut p, mut tx, mut tz, mut tilt, mut swing) = (0.0, 0.0, 0.0, 0.0, 0.0_f64);
    let mut pu = [0.0; 3];
    for (r, _) in &rows {
        for (a, pu_a) in pu.iter_mut().enumerate() {
            let e = r.position_m[a] - r.setpoint_m[a];
            p += e * e;
            *pu_a += (e - bias[a]).powi(2);
        }
        tx += r.total_disturbance_m_s2[0].powi(2);
        tz += (r.total_disturbance_m_s2[2] + g).powi(2);
        tilt += r.attitude_sp_rad[0].powi(2) + r.attitude_sp_rad[1].powi(2);
        swing = swing.max(metrics::swing_angle_rad(r.swing_rad[0], r.swing_rad[1]));
    }
    HoverFigures {
        position_rms_m: (p / n).sqrt(),
        position_rms_unbiased_m: (pu.iter().sum::<f64>() / n).sqrt(),
        position_rms_axis_m: pu.map(|v| (v / n).sqrt()),
        td_x_rms: (tx / n).sqrt(),
        td_z_rms: (tz / n).sqrt(),
        tilt_cmd_rms_deg: (tilt / n).sqrt().to_degrees(),
        swing_max_deg: swing.to_degrees(),
    }
}
