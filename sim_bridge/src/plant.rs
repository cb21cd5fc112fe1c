//! # The plant: hybrid dynamics + rotors + disturbances, one physics step per call
//!
//! Inputs per [`Plant::step`]: four rotor commands, normalised 0..1 of the rotor's maximum
//! thrust (clamped, NaN → 0). Each step: rotors ([`crate::rotor`], eqs. 16–19 and motor lag)
//! → wrench (u1, τ body); wind forces at the step start ([`crate::disturbance`], held over the
//! step); one RK4 step of the hybrid model ([`crate::model::hybrid`]: taut 8-DOF or
//! longitudinal model, slack free bodies, ground contact, snaps); then the swing kicks
//! scheduled in (t, t + dt] ([`Plant::apply_swing_kick`]). Output: [`Truth`], refreshed every
//! step (positions, velocities, accelerations for the IMU, attitude, rates, swing, tension,
//! cable events, rotor thrusts). Frames: inertial x fwd, y left, z up; the ground is z = 0.
//! Time comes from the step count (t = k·dt), never from a clock.
//!
//! ## Initial conditions
//! - In the air (`on_ground = false`): taut cable with the given swing angles and rates, the
//!   vehicle level at the given yaw and velocity; rotors start trimmed for hover (each at
//!   (m_Q + m_l) g / 4, so a motor lag does not drop the vehicle at t = 0). The payload must
//!   be above the ground.
//! - On the ground (`on_ground = true`): vehicle at z = 0 (|z| ≤ 1 mm accepted), level, at
//!   rest, rotors stopped; the payload rests on the ground at the horizontal projection of
//!   where the given swing angles would hang it (swing 0 → directly below the vehicle, at the
//!   same point; φ_l > 0 → behind, at −x). Velocity and swing rates must be zero. The cable is
//!   slack until take-off pulls it taut.
//! - [`ModelKind::Longitudinal`] needs an x–z plane start: y = 0, yaw 0, θ_l = 0 and no lateral
//!   velocity or θ̇_l (else [`PlantError::InitialConditions`]). It runs the longitudinal model
//!   while taut and the 3-D free-body code restricted to the plane while slack or on the
//!   ground (lateral torques and forces are dropped).
//!
//! ## Faults
//! A state the equations cannot handle (pitch or lateral swing at ±90°, [`ModelError`]) never
//! produces NaN: the physical state freezes, [`Truth::fault`] turns true, [`Plant::fault`]
//! says why and when; time keeps advancing.

use crate::battery::Battery;
use serde::{Deserialize, Serialize};

use crate::disturbance::Disturbances;
use crate::model::free::{Contacts, FreeState};
use crate::model::full::{self, FullState, SINGULAR_COS};
use crate::model::hybrid::HybridModel;
use crate::model::longitudinal::LongitudinalState;
use crate::model::{BodyInput, ModelError, PhysicalParams};
use crate::params::PlantConfig;
use crate::rotor::RotorSet;
use crate::truth::Truth;

pub use crate::model::ModelKind;

/// How a run starts. `Default`: hovering at 10 m over the origin, payload hanging at rest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct InitialConditions {
    /// Vehicle position, inertial (x fwd, y left, z up), m. Default [0, 0, 10].
    pub position_m: [f64; 3],
    /// Yaw ψ, rad. Default 0.
    pub yaw_rad: f64,
    /// Swing angles [θ_l, φ_l], rad (eq. 2). Default [0, 0]. On the ground: where the
    /// payload lies (horizontal projection of the hanging position).
    pub swing_rad: [f64; 2],
    /// Swing rates [θ̇_l, φ̇_l], rad/s. Default [0, 0].
    pub swing_rate_rad_s: [f64; 2],
    /// Vehicle landed, payload resting on the ground beside/below it. Default false.
    pub on_ground: bool,
    /// Vehicle velocity, inertial, m/s. Default [0, 0, 0].
    pub velocity_m_s: [f64; 3],
}

impl Default for InitialConditions {
    fn default() -> Self {
        Self {
            position_m: [0.0, 0.0, 10.0],
            yaw_rad: 0.0,
            swing_rad: [0.0, 0.0],
            swing_rate_rad_s: [0.0, 0.0],
            on_ground: false,
            velocity_m_s: [0.0, 0.0, 0.0],
        }
    }
}

/// Why a plant could not be built, or why it stopped integrating.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The configuration failed validation.
    #[error("invalid plant configuration: {0}")]
    Config(String),
    /// The initial conditions are impossible or unsupported for the model kind.
    #[error("invalid initial conditions: {0}")]
    InitialConditions(String),
    /// The equations of motion hit a singular state.
    #[error("plant stopped at t = {time_s} s: {source}")]
    Model {
        /// Simulation time of the step that failed, s.
        time_s: f64,
        /// The singularity.
        source: ModelError,
    },
}

/// The simulated vehicle + payload with rotors and disturbances.
#[derive(Debug, Clone)]
pub struct Plant {
    physical: PhysicalParams,
    dt_s: f64,
    steps: u64,
    model: HybridModel,
    rotors: RotorSet,
    disturbances: Disturbances,
    truth: Truth,
    fault: Option<PlantError>,
    battery: Battery,
}

fn check_finite(what: &str, v: &[f64]) -> Result<(), PlantError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(PlantError::InitialConditions(format!(
            "{what} must be finite, got {v:?}"
        )))
    }
}

fn initial_model(
    p: &PhysicalParams,
    kind: ModelKind,
    ic: &InitialConditions,
) -> Result<HybridModel, PlantError> {
    let bad = |m: String| PlantError::InitialConditions(m);
    check_finite("position_m", &ic.position_m)?;
    check_finite("velocity_m_s", &ic.velocity_m_s)?;
    check_finite("yaw_rad", &[ic.yaw_rad])?;
    check_finite("swing_rad", &ic.swing_rad)?;
    check_finite("swing_rate_rad_s", &ic.swing_rate_rad_s)?;
    let [x, y, z] = ic.position_m;
    let [tl, pl] = ic.swing_rad;
    if kind == ModelKind::Longitudinal
        && (y != 0.0
            || ic.yaw_rad != 0.0
            || tl != 0.0
            || ic.swing_rate_rad_s[0] != 0.0
            || ic.velocity_m_s[1] != 0.0)
    {
        return Err(bad(format!(
            "the longitudinal model needs an x–z plane start (y = 0, yaw = 0, θ_l = 0, \
             θ̇_l = 0, v_y = 0); got y = {y}, yaw = {}, θ_l = {tl}, θ̇_l = {}, v_y = {}",
            ic.yaw_rad, ic.swing_rate_rad_s[0], ic.velocity_m_s[1]
        )));
    }
    if tl.cos().abs() < SINGULAR_COS {
        return Err(bad(format!("θ_l = {tl} rad is singular (cable along y)")));
    }
    let model_err = |e: ModelError| bad(e.to_string());
    let l = p.cable_length_m;
    if ic.on_ground {
        if z.abs() > 1e-3 {
            return Err(bad(format!(
                "on_ground needs the vehicle at z = 0 (the ground), got z = {z} m"
            )));
        }
        if ic.velocity_m_s != [0.0; 3] || ic.swing_rate_rad_s != [0.0; 2] {
            return Err(bad(format!(
                "on_ground needs zero velocity and swing rates, got {:?} and {:?}",
                ic.velocity_m_s, ic.swing_rate_rad_s
            )));
        }
        let (stl, ctl) = tl.sin_cos();
        let spl = pl.sin();
        let s = FreeState {
            vehicle_position_m: [x, y, 0.0],
            euler_rad: [0.0, 0.0, ic.yaw_rad],
            payload_position_m: [x - l * ctl * spl, y + l * stl, 0.0],
            ..Default::default()
        };
        let c = Contacts {
            vehicle_on_ground: true,
            payload_on_ground: true,
        };
        HybridModel::slack(p, kind, s, c).map_err(model_err)
    } else {
        let s = FullState {
            q: [x, y, z, tl, pl, 0.0, 0.0, ic.yaw_rad],
            qd: [
                ic.velocity_m_s[0],
                ic.velocity_m_s[1],
                ic.velocity_m_s[2],
                ic.swing_rate_rad_s[0],
                ic.swing_rate_rad_s[1],
                0.0,
                0.0,
                0.0,
            ],
        };
        let zl = full::payload_position(p, &s)[2];
        if z < 0.0 || zl < 0.0 {
            return Err(bad(format!(
                "in the air the vehicle and the hanging payload must be above the ground \
                 (z ≥ 0): vehicle z = {z} m, payload z = {zl} m; use on_ground for a landed start"
            )));
        }
        match kind {
            ModelKind::Full => HybridModel::taut_full(p, s),
            ModelKind::Longitudinal => {
                HybridModel::taut_longitudinal(p, LongitudinalState::from_full(&s))
            }
        }
        .map_err(model_err)
    }
}

impl Plant {
    /// Builds a plant from a configuration, a model kind and initial conditions.
    pub fn new(
        cfg: &PlantConfig,
        kind: ModelKind,
        ic: &InitialConditions,
    ) -> Result<Plant, PlantError> {
        cfg.validate()
            .map_err(|e| PlantError::Config(e.to_string()))?;
        let p = cfg.physical;
        let dt_s = cfg.physics_dt_s();
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::Config(format!(
                "physics rate {} Hz gives no usable step",
                cfg.physics_rate_hz
            )));
        }
        let model = initial_model(&p, kind, ic)?;
        let mut rotors = RotorSet::new(&cfg.rotor);
        if !ic.on_ground {
            let trim = (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2 / 4.0;
            rotors.reset([trim; 4]);
        }
        let disturbances = Disturbances::new(&cfg.disturbance, cfg.seed);
        let mut plant = Plant {
            physical: p,
            dt_s,
            steps: 0,
            model,
            rotors,
            disturbances,
            truth: Truth::default(),
            fault: None,
            battery: Battery::new(&cfg.battery),
        };
        let thrusts = plant.rotors.thrusts();
        let u = plant.body_input(&thrusts, 0.0);
        plant
            .model
            .refresh_outputs(&u)
            .map_err(|e| PlantError::InitialConditions(e.to_string()))?;
        plant.update_truth(thrusts);
        Ok(plant)
    }

    #[inline]
    fn body_input(&mut self, thrusts: &[f64; 4], t_s: f64) -> BodyInput {
        let (u1, tau) = self.rotors.wrench(thrusts);
        let f = self.model.free_state();
        let (fv, fp) =
            self.disturbances
                .wind_forces(t_s, f.vehicle_velocity_m_s, f.payload_velocity_m_s);
        BodyInput {
            thrust_n: u1,
            torque_body_nm: tau,
            force_vehicle_n: fv,
            force_payload_n: fp,
        }
    }

    /// One physics step of [`Plant::physics_dt_s`]. Commands are normalised 0..1 of the
    /// rotor's maximum thrust, clamped; NaN counts as 0.
    pub fn step(&mut self, rotor_command: &[f64; 4]) {
        let cmd = rotor_command.map(|c| if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) });
        let t0 = self.time_s();
        let thrusts = self.rotors.step(&cmd, self.dt_s);
        self.battery.step(self.dt_s, &thrusts);
        let u = self.body_input(&thrusts, t0);
        if self.fault.is_none() {
            if let Err(source) = self.model.step(&u, self.dt_s, t0) {
                self.fault = Some(PlantError::Model { time_s: t0, source });
            }
        }
        self.steps += 1;
        let t1 = self.time_s();
        if self.fault.is_none() {
            for kick in self.disturbances.kicks_between(t0, t1) {
                self.model.add_swing_rate(kick);
            }
        }
        self.update_truth(thrusts);
    }

    fn update_truth(&mut self, thrusts: [f64; 4]) {
        let f = self.model.free_state();
        let (swing, swing_rate) = self.model.swing();
        let out = *self.model.outputs();
        let c = self.model.contacts();
        let ev = *self.model.events();
        let t = &mut self.truth;
        t.time_s = self.steps as f64 * self.dt_s;
        t.vehicle.position_m = f.vehicle_position_m;
        t.vehicle.velocity_m_s = f.vehicle_velocity_m_s;
        t.vehicle.acceleration_m_s2 = out.vehicle_acceleration_m_s2;
        t.vehicle.euler_rad = f.euler_rad;
        t.vehicle.euler_rate_rad_s = f.euler_rate_rad_s;
        t.vehicle.body_rate_rad_s = self.model.body_rates_rad_s();
        t.vehicle.on_ground = c.vehicle_on_ground;
        t.vehicle.impulse_dv_m_s = self.model.vehicle_impulse_dv_m_s();
        t.payload.position_m = f.payload_position_m;
        t.payload.velocity_m_s = f.payload_velocity_m_s;
        t.payload.swing_rad = swing;
        t.payload.swing_rate_rad_s = swing_rate;
        t.payload.on_ground = c.payload_on_ground;
        t.cable.taut = self.model.is_taut();
        t.cable.tension_n = out.tension_n;
        t.cable.slack_events = ev.slack_events;
        t.cable.last_slack_time_s = ev.last_slack_time_s;
        t.cable.last_snap_time_s = ev.last_snap_time_s;
        t.cable.snap_events = ev.snap_events;
        t.cable.last_snap_impulse_n_s = ev.last_snap_impulse_n_s;
        t.cable.slack_duration_s = ev.slack_duration_s;
        t.rotor_thrust_n = thrusts;
        t.battery = self.battery.truth();
        t.fault = self.fault.is_some();
    }

    /// The physical state after the last step.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// Simulation time, s (step count × dt).
    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }

    /// Physics step, s.
    pub fn physics_dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Adds Δ[θ̇_l, φ̇_l] (rad/s) to the swing rates if taut; while slack with the payload in
    /// the air, the equivalent payload velocity change; ignored for a payload on the ground
    /// (see [`HybridModel::add_swing_rate`]).
    pub fn apply_swing_kick(&mut self, delta_rate_rad_s: [f64; 2]) {
        if self.fault.is_none() && delta_rate_rad_s.iter().all(|v| v.is_finite()) {
            self.model.add_swing_rate(delta_rate_rad_s);
            let thrusts = self.rotors.thrusts();
            self.update_truth(thrusts);
        }
    }

    /// Why the plant stopped integrating, if it did.
    pub fn fault(&self) -> Option<&PlantError> {
        self.fault.as_ref()
    }

    /// The hybrid dynamics (state, energy, momentum, cable events).
    pub fn model(&self) -> &HybridModel {
        &self.model
    }

    /// Which taut model runs.
    pub fn kind(&self) -> ModelKind {
        self.model.kind()
    }

    /// Physical constants in use.
    pub fn physical(&self) -> &PhysicalParams {
        &self.physical
    }
}
