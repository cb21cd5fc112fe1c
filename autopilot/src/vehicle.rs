//! # The vehicle: every pure part of the flight stack, joined (no sockets, clocks, logging)
//!
//! Owns the [`ParamRegistry`], the control core ([`FlightControl`]), the [`Commander`], the
//! [`Navigator`], the [`MissionProtocol`] (with its store) and the [`GcsServices`]. The shell
//! (`main.rs`) feeds it three things and sends what comes back:
//! - [`Vehicle::on_sensor_frame`] once per new simulator frame (simulation time s and the
//!   whole typed [`SensorFrame`] of the HIL link, paper frame — x north, y west, z up, SI:
//!   the state when a complete ODOMETRY came, a swing measurement when one came, and the
//!   IMU, magnetometer, barometer, GPS and pose groups an estimator consumes; today only
//!   the state and swing are used) → [`ActuatorDecision`] (normalised rotor commands 0..1,
//!   armed flag);
//! - [`Vehicle::on_gcs_message`] for every decoded ground-station message → replies;
//! - [`Vehicle::poll_gcs`] once per control tick (and, while the simulator is stalled, with a
//!   clock the shell keeps advancing, so heartbeats continue) → due telemetry;
//! - [`Vehicle::on_sim_link_lost`] when frames stop (the shell's wall-clock timeout): the
//!   vehicle is paused — reported (a CRITICAL STATUSTEXT, telemetry shows the motors off and
//!   the simulator link down, arming refused) but nothing of the flight changes. A simulator
//!   that stops sending stops its clock too (lockstep waits for us; real time pauses its
//!   clock once it hears nothing), so when the same run continues the flight resumes exactly
//!   where it was: a lockstep run is bit-identical whatever the wall time (a resend storm on
//!   a loaded machine once cut the motors and rebuilt the control core). Frames lost in real
//!   time reach the HIL-loss failsafe on the sim clock instead. A new run (the simulator
//!   restarted, [`Vehicle::restart`]) finds the vehicle disarmed.
//!
//! Per frame (the commander/navigator recipe of their tests): the geofence verdict of the
//! state (the FENCE plan's [`Geofence`], rebuilt when a new one is stored; `GF_MAX_*`
//! limits; home) handed to the commander, and the RALLY points to the navigator when new →
//! commander step (with the navigator's status of the previous frame) → navigator step (its request, speed, home,
//! offboard setpoint, the mission store) → if the motors are enabled, the navigator is
//! active and the state is valid: [`FlightControl::tick`] with the navigator's setpoint; else
//! all-zero commands. Commands are clamped to 0..1; a non-finite command becomes 0 (never
//! sent). At each motors-on edge the control core is rebuilt from the registry, so an arming
//! starts the estimators exactly like a fresh process (the ESOs never integrate the
//! zero thrust of a disarmed vehicle).
//!
//! Clocks: the control core gets the simulator's time unchanged (a rerun from the same seed
//! is reproducible, and equal to the in-process runner). The commander, navigator and
//! mission protocol run on a monotonic vehicle clock = sim time + an offset that grows when
//! the simulator restarts (time going backwards: fresh control core, the stack keeps its
//! mission, parameters and home). The GCS services run on the clock the shell passes.
//! Timeouts towards ground stations (`FS_GCS_TIMEOUT`, the mission protocol's retries and
//! transfer timeout) count the link clock ([`Vehicle::set_link_clock_s`]: the shell's wall
//! clock), so a client talking at wall-clock pace is never timed out by a racing
//! simulation.
//!
//! External setpoint sources (`--hold-at-start`, `--scenario`, [`ExternalSource`]): armed
//! from the first frame with a state, flying either the first measured position and yaw or
//! a [`SetpointProfile`] sampled on the simulation clock, as an offboard-like source that
//! bypasses commander and navigator (the scenario cases start in the air, where the land
//! detector would see "landed at home"). Telemetry then reports armed, OFFBOARD, in air. A
//! ground-station disarm (COMPONENT_ARM_DISARM param1 = 0) stops the source: motors off,
//! and the commander (disarmed, on the ground rules) owns the vehicle from then on. A
//! simulator loss turns the motors off until frames return; a simulator restart re-latches
//! the source.
//!
//! Parameters: an accepted PARAM_SET is applied at once — control gains through
//! [`FlightControl::apply_registry`] (refused, and the old value restored, if the core cannot
//! run with it), the commander's and navigator's through their `set_params`;
//! [`Vehicle::take_params_changed`] tells the shell to persist the registry; with
//! [`Vehicle::set_durable_param_echo`] the PARAM_VALUE echo waits for
//! [`Vehicle::params_saved`].

use crate::commander::command::mav_frame;
use crate::commander::command::{mav_cmd, Command, CommandOutcome};
use crate::commander::offboard::OffboardSetpoint;
use crate::commander::status::{severity, StatusText};
use crate::commander::takeoff::{wants_takeoff, TakeoffGate, TakeoffPhase};
use crate::commander::{
    landed_state, mav_state, Commander, CommanderInputs, CommanderOutputs, FlightMode,
};
use crate::control::pbc::SwingEstimate;
use crate::estimation::navigation::{Navigation, StateSource};
use crate::estimation::swing_estimator::bias_corrected;
use crate::gcs::identity::sensor;
use crate::gcs::messages::{Destination, GcsInbound, GcsOutbound, InboundFrame};
use crate::gcs::params_service::ParamHost;
use crate::gcs::telemetry::SetpointSnapshot;
use crate::gcs::SensorBits;
use crate::gcs::{GcsConfig, GcsServices, VehicleContext, VehicleSnapshot};
use crate::mission::{
    Geofence, MissionMsg, MissionProtocol, MissionProtocolParams, MissionReplies, PeerId,
};
use crate::navigator::{mission_state, NavInputs, NavStatus, Navigator};
use crate::params::flight::PositionLossAction;
use crate::params::{ParamChange, ParamRegistry};
use crate::profile::SetpointProfile;
use crate::scheduler::{ControlInput, ControlOutput, FlightControl, FlightControlError};
use crate::types::{
    AttitudeSetpoint, ImuSample, PositionSetpoint, StateSource as ControlStateSource,
    SwingMeasurement, VehicleState,
};
use hil_wire::SensorFrame;

/// A setpoint source outside commander and navigator (tests, scenario runs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ExternalSource {
    /// None: the commander and navigator fly (disarmed until a ground station arms).
    #[default]
    None,
    /// Arm at the first frame with a state and hold its position and yaw.
    HoldAtStart,
    /// Arm at the first frame with a state and track this profile (simulation clock).
    Profile(SetpointProfile),
}

/// How the vehicle is set up (not parameters: fixed for a run).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleConfig {
    /// Identity, geodetic home/origin, stream rates, battery of the GCS services.
    pub gcs: GcsConfig,
    /// Mission protocol capacity, retries and timeouts.
    pub mission: MissionProtocolParams,
    /// External setpoint source. Default none.
    pub external: ExternalSource,
}

/// What to send to the simulator for one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorDecision {
    /// Normalised rotor commands 0..1 (1 front, 2 right, 3 back, 4 left); all zero when the
    /// motors are off. Always finite.
    pub rotor_command: [f64; 4],
    /// Motors armed (HIL_ACTUATOR_CONTROLS mode SAFETY_ARMED).
    pub armed: bool,
}

/// Counters of the run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct VehicleCounters {
    /// Control ticks run (frames with the motors on).
    pub ticks: u64,
    /// Ticks the core flagged as a fault (zero thrust sent).
    pub faults: u64,
    /// Simulator restarts seen (time went backwards).
    pub restarts: u64,
}

/// The context the GCS services call into: registry, commander, mission, control core and
/// navigator (so parameter sets reach all of them).
struct Ctx<'a> {
    registry: &'a mut ParamRegistry,
    commander: &'a mut Commander,
    mission: &'a mut MissionProtocol,
    flight: &'a mut FlightControl,
    navigator: &'a mut Navigator,
    nav: &'a mut Navigation,
    last_gps: &'a Option<hil_wire::Gps>,
    /// The simulator is lost (the vehicle paused): arming is refused.
    sim_paused: bool,
}

impl ParamHost for Ctx<'_> {
    fn registry(&self) -> &ParamRegistry {
        self.registry
    }
    fn registry_mut(&mut self) -> &mut ParamRegistry {
        self.registry
    }
    fn apply_param_change(&mut self, _change: &ParamChange) -> Result<(), StatusText> {
        self.flight
            .apply_registry(self.registry)
            .map_err(|e| StatusText::fmt(severity::WARNING, format_args!("Param refused: {e}")))?;
        self.nav
            .set_params(&self.registry.ekf_params())
            .map_err(|e| StatusText::fmt(severity::WARNING, format_args!("Param refused: {e}")))?;
        self.commander.set_params(self.registry.commander_params());
        self.navigator.set_params(self.registry.navigator_params());
        Ok(())
    }
}

impl Ctx<'_> {
    /// An arm refused for want of a state estimate while the EKF flies the vehicle: the
    /// STATUSTEXT names the failing estimator check in PX4's words (`gcs::preflight`).
    fn preflight_wording(&self, cmd: &Command, outcome: CommandOutcome) -> CommandOutcome {
        let CommandOutcome::Ack {
            result,
            text: Some(t),
        } = &outcome
        else {
            return outcome;
        };
        let arming =
            cmd.command == crate::commander::mav_cmd::COMPONENT_ARM_DISARM && cmd.params[0] == 1.0;
        if !arming
            || *result == crate::commander::mav_result::ACCEPTED
            || self.nav.source() == StateSource::Exact
            || !t.as_str().contains("no valid state estimate")
        {
            return outcome;
        }
        match crate::gcs::preflight::estimator_failure(self.nav.ekf(), self.last_gps.as_ref()) {
            Some(why) => CommandOutcome::Ack {
                result: *result,
                text: Some(StatusText::new(severity::CRITICAL, why)),
            },
            None => outcome,
        }
    }
}

impl VehicleContext for Ctx<'_> {
    fn handle_command(&mut self, now_s: f64, cmd: &Command) -> CommandOutcome {
        if cmd.command == mav_cmd::DO_SET_MISSION_CURRENT {
            // The mission store's business (its MISSION_CURRENT goes out with the next poll).
            let result = self.mission.set_current_command(cmd.param(1), cmd.param(2));
            let text = (result != crate::commander::mav_result::ACCEPTED).then(|| {
                StatusText::new(severity::WARNING, "Set mission current: item out of range")
            });
            return CommandOutcome::Ack { result, text };
        }
        let arming = cmd.command == mav_cmd::COMPONENT_ARM_DISARM && cmd.param(1) == 1.0;
        if arming && self.sim_paused && !self.commander.armed() {
            // The commander saw the link alive at its last step; the pause is the vehicle's.
            return CommandOutcome::with_text(
                crate::commander::mav_result::TEMPORARILY_REJECTED,
                StatusText::new(severity::CRITICAL, "Arming denied: simulator link down"),
            );
        }
        // An upload may have completed since the last step.
        self.commander
            .set_mission_count(self.mission.store().count());
        let outcome = self.commander.handle_command(now_s, cmd);
        self.preflight_wording(cmd, outcome)
    }
    fn handle_mission(&mut self, now_s: f64, peer: PeerId, msg: &MissionMsg) -> MissionReplies {
        self.mission.on_message(now_s, peer, msg)
    }
    fn handle_offboard(&mut self, now_s: f64, sp: OffboardSetpoint) {
        self.commander.handle_offboard_setpoint(now_s, sp);
    }
}

fn state_finite(s: &VehicleState) -> bool {
    s.position_m
        .iter()
        .chain(&s.velocity_m_s)
        .chain(&s.euler_rad)
        .chain(&s.body_rate_rad_s)
        .all(|v| v.is_finite())
}

/// The whole pure stack.
#[derive(Debug)]
pub struct Vehicle {
    registry: ParamRegistry,
    flight: FlightControl,
    commander: Commander,
    navigator: Navigator,
    mission: MissionProtocol,
    gcs: GcsServices,
    external: ExternalSource,
    /// The external source is flying (latched at the first frame with a state).
    external_active: bool,
    /// A ground station stopped the external source.
    external_stopped: bool,
    hold: Option<PositionSetpoint>,
    state: Option<VehicleState>,
    swing_measured: Option<SwingMeasurement>,
    /// IMU sample of the current frame, for its control tick (the swing estimator).
    imu: Option<ImuSample>,
    nav_status: NavStatus,
    cmd_out: Option<CommanderOutputs>,
    last_output: Option<ControlOutput>,
    /// The setpoint of the last control tick (flight log).
    last_setpoint: Option<PositionSetpoint>,
    motors_on: bool,
    /// Armed on the ground: idle until the setpoint climbs (PX4's takeoff state machine).
    takeoff: TakeoffGate,
    /// Armed and idling on the ground (the gate's ready-for-takeoff): the motors are armed
    /// at zero collective, the controllers do not run, `last_output` is the idle output.
    idling: bool,
    /// Frames flow (false before the first and while the shell reports the simulator lost:
    /// the vehicle is paused, see the module docs).
    sim_alive: bool,
    last_sim_s: Option<f64>,
    clock_offset_s: f64,
    now_s: f64,
    link_clock_s: Option<f64>,
    unix_time_us: u64,
    snapshot: VehicleSnapshot,
    counters: VehicleCounters,
    /// Frames lost before the next sensor frame (HIL-loss failsafe).
    hil_frames_lost: u64,
    /// The stored FENCE plan as geometry, and the fence store generation it was built from.
    geofence: Geofence,
    fence_generation: Option<u32>,
    /// The rally store generation (and home) the navigator's rally points come from.
    rally_generation: Option<(u32, [u64; 3])>,
    /// The navigation front-end: exact state passed through, or the EKF.
    nav: Navigation,
    /// `MAV_SYS_STATUS_SENSOR` bits of the sensor groups seen so far.
    sensors_seen: u32,
    /// Simulation time of the last IMU sample, s.
    last_imu_s: Option<f64>,
    /// Position-loss failsafe state.
    pos_loss: PositionLoss,
    /// Where the EKF starts at every simulator (re)start (an airborne scenario start; see
    /// [`Vehicle::set_start_estimate`]).
    start_estimate: Option<VehicleState>,
    /// The newest GNSS fix received (GPS_RAW_INT, the pre-flight GPS checks).
    last_gps: Option<hil_wire::Gps>,
}

/// The position-loss failsafe's memory (see [`Vehicle::on_sensor_frame`]).
#[derive(Debug, Clone, Copy, Default)]
struct PositionLoss {
    /// Since when the horizontal position has been invalid while flying.
    invalid_since_s: Option<f64>,
    /// "Dead-reckoning" announced for the current outage.
    announced_dead_reckoning: bool,
    /// The failsafe fired for the current outage.
    fired: bool,
    /// The landing flown for an external source (its profile knows no failsafe), once the
    /// failsafe fired with `COM_POS_FS_ACT` = land.
    landing: Option<ExternalLanding>,
}

/// A failsafe landing in place of an external source's profile: hold the horizontal
/// position where the failsafe fired (dead-reckoned), lower the height reference at
/// `NAV_LAND_SPD`, and stop the motors once down (near the ground, still, for 1 s).
#[derive(Debug, Clone, Copy)]
struct ExternalLanding {
    /// Horizontal position and yaw held, paper frame.
    hold_xy_m: [f64; 2],
    yaw_rad: f64,
    /// The height reference now, m.
    z_ref_m: f64,
    /// Simulation time of the last reference update, s.
    last_t: f64,
    /// Since when the vehicle is down and still, s.
    down_since_s: Option<f64>,
}

/// Height above the ground (z = 0, the landing surface of the scenarios) under which a
/// still vehicle counts as landed, m.
const LANDED_HEIGHT_M: f64 = 0.3;
/// Vertical speed under which it counts as still, m/s.
const LANDED_SPEED_M_S: f64 = 0.2;
/// How long it must stay down and still before the motors stop, s.
const LANDED_HOLD_S: f64 = 1.0;

impl Vehicle {
    /// A disarmed vehicle on `registry`'s parameters (e.g. loaded from the parameter file).
    pub fn new(registry: ParamRegistry, cfg: &VehicleConfig) -> Result<Self, FlightControlError> {
        let flight = FlightControl::from_registry(&registry)?;
        let origin = cfg.gcs.origin;
        let ekf_params = registry.ekf_params();
        // The registry's rows keep every value in range, so this cannot fail; checked anyway
        // (a typed error, never a panic).
        ekf_params.validate_config()?;
        let nav = Navigation::new(&ekf_params, origin).map_err(|_| {
            FlightControlError::Config(crate::types::ConfigError::NonFinite {
                field: "EKF2_*",
                value: f64::NAN,
            })
        })?;
        Ok(Self {
            commander: Commander::new(registry.commander_params(), origin),
            navigator: Navigator::new(registry.navigator_params(), origin),
            mission: MissionProtocol::new(cfg.mission),
            gcs: GcsServices::new(&cfg.gcs),
            registry,
            flight,
            external: cfg.external,
            external_active: false,
            external_stopped: false,
            hold: None,
            state: None,
            swing_measured: None,
            imu: None,
            nav_status: NavStatus::default(),
            cmd_out: None,
            last_output: None,
            last_setpoint: None,
            motors_on: false,
            takeoff: TakeoffGate::default(),
            idling: false,
            sim_alive: false,
            last_sim_s: None,
            clock_offset_s: 0.0,
            now_s: 0.0,
            link_clock_s: None,
            unix_time_us: 0,
            snapshot: VehicleSnapshot::at_rest(),
            counters: VehicleCounters::default(),
            hil_frames_lost: 0,
            geofence: Geofence::empty(),
            fence_generation: None,
            rally_generation: None,
            nav,
            sensors_seen: 0,
            last_imu_s: None,
            pos_loss: PositionLoss::default(),
            start_estimate: None,
            last_gps: None,
        })
    }

    /// The parameters.
    pub fn registry(&self) -> &ParamRegistry {
        &self.registry
    }

    /// The commander (mode, armed, home).
    pub fn commander(&self) -> &Commander {
        &self.commander
    }

    /// The mission protocol and its store.
    pub fn mission(&self) -> &MissionProtocol {
        &self.mission
    }

    /// The GCS services (stream intervals, battery).
    pub fn gcs(&self) -> &GcsServices {
        &self.gcs
    }

    /// The navigator's status after the last frame.
    pub fn nav_status(&self) -> &NavStatus {
        &self.nav_status
    }

    /// The control core's output of the last tick (None while the motors are off; the
    /// idle output — zero thrust, level — while armed on the ground before takeoff).
    pub fn last_output(&self) -> Option<&ControlOutput> {
        self.last_output.as_ref().filter(|_| self.motors_armed())
    }

    /// Motors armed: flying, or idling on the ground before takeoff.
    fn motors_armed(&self) -> bool {
        self.motors_on || self.idling
    }

    /// The last measured state.
    pub fn state(&self) -> Option<&VehicleState> {
        self.state.as_ref()
    }

    /// The position setpoint the control core tracked at its last tick (None while the
    /// motors are off).
    pub fn setpoint(&self) -> Option<&PositionSetpoint> {
        self.last_setpoint.as_ref().filter(|_| self.motors_armed())
    }

    /// The commander's pre-arm checks pass (after the last frame).
    pub fn prearm_ok(&self) -> bool {
        self.cmd_out.as_ref().is_some_and(|c| c.prearm_ok)
    }

    /// The latest swing measurement (None until one arrived).
    pub fn swing_measured(&self) -> Option<&SwingMeasurement> {
        self.swing_measured.as_ref()
    }

    /// The navigation front-end (where the state comes from; the EKF and its health).
    pub fn navigation(&self) -> &Navigation {
        &self.nav
    }

    /// Start the EKF at a known state (an airborne scenario start: the vehicle aligned on
    /// the ground before it; see [`Navigation::initialise_at`]). No effect on exact odometry.
    pub fn initialise_estimate(&mut self, time_s: f64, state: &VehicleState) -> bool {
        self.nav.initialise_at(time_s, state)
    }

    /// Start the EKF at `state` on every simulator (re)start frame (`reset`), instead of
    /// aligning on the ground: a scenario that starts the vehicle in the air (the shell
    /// reads its `[initial]`), as the in-process runner does with
    /// [`Vehicle::initialise_estimate`]. No effect on exact odometry.
    pub fn set_start_estimate(&mut self, state: Option<VehicleState>) {
        self.start_estimate = state;
    }

    /// Counters so far.
    pub fn counters(&self) -> VehicleCounters {
        self.counters
    }

    /// Vehicle clock of the last frame, s (sim time + restart offset): the base of the
    /// clock the shell passes to [`Self::poll_gcs`] and [`Self::on_gcs_message`].
    pub fn clock_s(&self) -> f64 {
        self.now_s
    }

    /// Motors armed (flying, or idling on the ground before takeoff) after the last frame.
    pub fn armed(&self) -> bool {
        self.motors_armed()
    }

    /// The external source is flying.
    pub fn external_active(&self) -> bool {
        self.external_active && !self.external_stopped
    }

    /// The link clock, s (any origin; the shell passes its monotonic wall clock, and sets
    /// it before each call): ground-station timeouts — the GCS-loss failsafe
    /// (`FS_GCS_TIMEOUT`), the mission protocol's item retries and transfer timeout — count
    /// it, because ground stations live in wall time whatever the simulation speed. Until
    /// it is set (in-process runs) the vehicle's own clocks serve as the link clock.
    pub fn set_link_clock_s(&mut self, t: f64) {
        if t.is_finite() {
            self.link_clock_s = Some(t);
            self.gcs.set_link_clock_s(t);
        }
    }

    /// Unix time for SYSTEM_TIME, µs (the shell knows it; 0 = unknown).
    pub fn set_unix_time_us(&mut self, t: u64) {
        self.unix_time_us = t;
    }

    /// SYS_STATUS.errors_comm: malformed frames counted by the link.
    pub fn set_comm_errors(&mut self, n: u32) {
        self.gcs.set_comm_errors(n);
    }

    /// True (once) after an accepted PARAM_SET: the shell persists [`Self::registry`].
    pub fn take_params_changed(&mut self) -> bool {
        self.gcs.take_params_changed()
    }

    /// `lost` simulator frames went missing before the next one (the frame counter's gap;
    /// feeds the HIL-loss failsafe with the next [`Self::on_sensor_frame`]).
    pub fn note_hil_frames_lost(&mut self, lost: u64) {
        self.hil_frames_lost = self.hil_frames_lost.saturating_add(lost);
    }

    /// With a parameter file: hold each PARAM_SET's echo until [`Self::params_saved`]
    /// reports that the registry holding it was stored (an echo is an acknowledgement).
    pub fn set_durable_param_echo(&mut self, on: bool) {
        self.gcs.set_durable_param_echo(on);
    }

    /// Accepted PARAM_SETs so far: a save of [`Self::registry`] taken now covers them.
    pub fn params_generation(&self) -> u64 {
        self.gcs.params_generation()
    }

    /// The registry as of `generation` was saved (or not: `Err(why)`): the echoes to send.
    pub fn params_saved(
        &mut self,
        generation: u64,
        result: Result<(), &str>,
    ) -> std::vec::Drain<'_, (Destination, GcsOutbound)> {
        self.gcs.params_saved(&self.registry, generation, result)
    }

    /// The simulator restarted (its time went backwards): fresh control core on the new
    /// run's clock, external source re-latched; mission, parameters and home are kept. A
    /// vehicle armed in the old run is disarmed (the commander's simulator-link-loss rule:
    /// motors off, CRITICAL text): the new run's plant is another flight.
    pub fn restart(&mut self) {
        if self.commander.armed() {
            self.commander_link_down();
            // The commander's texts tell the story ("link lost", then "restored").
            self.sim_alive = true;
        }
        if let Ok(f) = FlightControl::from_registry(&self.registry) {
            self.flight = f;
        }
        self.last_sim_s = None;
        self.hold = None;
        self.state = None;
        self.swing_measured = None;
        self.imu = None;
        self.last_output = None;
        self.motors_on = false;
        self.takeoff = TakeoffGate::default();
        self.idling = false;
        self.external_active = false;
        self.counters.restarts += 1;
        self.nav.restart();
        self.last_imu_s = None;
        self.last_gps = None;
        self.pos_loss = PositionLoss::default();
    }

    /// One new simulator frame `frame` at simulation time `time_s` (the shell passes
    /// `frame.time_usec · 1e-6`; the in-process runner its plant clock, so its figures stay
    /// those of record): the state when a complete ODOMETRY came with it (else the last one is
    /// held), the swing when a swing measurement came. The other groups (IMU, magnetometer,
    /// barometer, GPS, a pose without velocity) are carried for the estimator and not used
    /// yet.
    pub fn on_sensor_frame(&mut self, time_s: f64, frame: &SensorFrame) -> ActuatorDecision {
        // The land detector's view of the previous step tells the EKF whether it may fuse
        // a constant position (on the ground, no aiding).
        let in_air = self.external_active() || self.cmd_out.as_ref().is_some_and(|c| !c.landed);
        self.nav.set_in_air(in_air);
        let state = match self
            .start_estimate
            .filter(|_| frame.reset && time_s.is_finite())
        {
            Some(start) => {
                // A fresh filter at the start state, then this frame without its reset flag
                // (the front-end would restart the filter again on it).
                if self.nav.counters().frames > 0 {
                    self.nav.restart();
                }
                // Airborne from the first frame (the land detector has no view yet).
                self.nav.set_in_air(true);
                self.nav.initialise_at(time_s, &start);
                let mut f = *frame;
                f.reset = false;
                self.nav.on_frame(&f)
            }
            None => self.nav.on_frame(frame),
        };
        self.note_sensors(frame);
        let swing = frame.swing.map(SwingMeasurement::from);
        self.imu = frame.imu.map(ImuSample::from);
        if let Some(b) = &frame.battery {
            // The plant's battery (BATTERY_STATUS): SYS_STATUS, BATTERY_STATUS and BAT_*.
            self.gcs.battery_mut().set_measured(b);
        }
        let t = if time_s.is_finite() {
            time_s
        } else {
            self.last_sim_s.unwrap_or(0.0)
        };
        if self.last_sim_s.is_some_and(|last| t < last) {
            self.restart();
        }
        if self.last_sim_s.is_none() && self.counters.restarts > 0 {
            // First frame of a restarted simulator: the vehicle clock continues one period
            // after where it was.
            self.clock_offset_s = self.now_s + self.flight.nominal_period_s() - t;
        }
        self.last_sim_s = Some(t);
        self.now_s = (t + self.clock_offset_s).max(self.now_s);
        let now = self.now_s;
        // The control core tunes its observers for where the state comes from (ESO_MODE
        // auto: full ESO on exact odometry, reduced-order on the EKF). Set on every frame:
        // a rebuilt control core (parameter change, restart) starts at `Exact`.
        match self.nav.source() {
            StateSource::Exact => self.flight.set_state_source(ControlStateSource::Exact),
            StateSource::Estimate => self.flight.set_state_source(ControlStateSource::Estimate),
            StateSource::None => {}
        }
        if let Some(s) = state {
            self.state = Some(s);
        }
        if let Some(m) = swing.filter(|m| m.theta_l_rad.is_finite() && m.phi_l_rad.is_finite()) {
            self.swing_measured = Some(m);
        }
        if !self.sim_alive && self.cmd_out.is_some() {
            // The same run goes on after a pause: the flight resumes where it was.
            self.gcs
                .push_status(StatusText::new(severity::NOTICE, "Simulator link restored"));
        }
        self.sim_alive = true;
        self.commander
            .note_hil_frame(now, core::mem::take(&mut self.hil_frames_lost));
        let st = self.state.unwrap_or_default();
        // Flyable: a finite state exists (exact, or the EKF's, dead-reckoned or not).
        // Valid (what the commander arms on and keeps flying on): see `estimate_valid`.
        let flyable = self.state.is_some_and(|s| state_finite(&s));
        let state_valid = flyable && self.estimate_valid(now);

        self.update_fence_and_rally(&st, state_valid);
        let inputs = CommanderInputs {
            state: st,
            state_valid,
            sim_link_alive: true,
            gcs_last_seen_s: self.gcs.gcs_last_seen_s(),
            link_now_s: self.link_clock_s,
            mission_count: self.mission.store().count(),
            nav: self.nav_status,
            battery_remaining: self.gcs.battery().remaining(),
            thrust_fraction: self.thrust_fraction(),
        };
        let co = self.commander.step(now, &inputs);
        for s in co.status.iter() {
            self.gcs.push_status(*s);
        }
        self.cmd_out = Some(co);

        // External source: offboard-like, bypasses the navigator.
        if let Some(sp) = self.external_setpoint(t, flyable) {
            return self.fly(t, &st, swing, &sp);
        }

        let ni = NavInputs {
            armed: co.armed,
            landed: co.landed,
            state: st,
            home_m: co.home_m.unwrap_or(st.position_m),
            offboard: self.commander.offboard_setpoint().copied(),
            request: co.nav_request,
            speed: co.speed_request,
        };
        let no = self.navigator.step(now, &ni, self.mission.store_mut());
        self.nav_status = no.status;
        if let Some(seq) = no.item_reached {
            self.gcs.item_reached(seq);
        }
        let motors_may_run = co.motors_enabled && no.active && flyable;
        let phase = self
            .takeoff
            .step(motors_may_run, co.landed, wants_takeoff(&st, &no.setpoint));
        match phase {
            TakeoffPhase::Flight => self.fly(t, &st, swing, &no.setpoint),
            // Armed on the ground: the motors idle until the setpoint climbs (the control
            // core starts fresh then, as on any motors-on edge).
            TakeoffPhase::ReadyForTakeoff => self.ground_idle(&no.setpoint),
            TakeoffPhase::Disarmed => self.motors_off(),
        }
    }

    /// The geometry of a newly stored FENCE plan, the RALLY points in the local frame, and
    /// the fence verdict of the state for the commander.
    fn update_fence_and_rally(&mut self, st: &VehicleState, state_valid: bool) {
        let origin = *self.navigator.origin();
        let fence = self.mission.fence_store();
        if self.fence_generation != Some(fence.generation()) {
            self.fence_generation = Some(fence.generation());
            // A stored plan always validates; should it not, no zones rather than stale ones.
            self.geofence = Geofence::from_items(fence.items(), &origin).unwrap_or_default();
        }
        let home = self.commander.home();
        let rally = self.mission.rally_store();
        let home_z = home.map_or(0.0, |h| h[2]);
        let key = (
            rally.generation(),
            home.unwrap_or_default().map(f64::to_bits),
        );
        if self.rally_generation != Some(key) {
            self.rally_generation = Some(key);
            // Only when the rally plan (or home) changed: a small allocation is fine here.
            let points: Vec<[f64; 3]> = rally
                .items()
                .iter()
                .filter_map(|it| {
                    let [x, y] = origin.to_local_xy_e7(it.x, it.y)?;
                    let z = f64::from(it.z);
                    let z = if mav_frame::is_relative_alt(it.frame) {
                        home_z + z
                    } else {
                        origin.z_from_amsl(z)
                    };
                    Some([x, y, z])
                })
                .collect();
            self.navigator.set_rally_points(&points);
        }
        let gf = self.commander.params().geofence;
        let violation = match home {
            Some(h) if state_valid => {
                let limits = gf.limits();
                self.geofence.check(st.position_m, h, &limits).or_else(|| {
                    // GF_PREDICT: where the navigator's reference would stop (airborne
                    // tasks only; None while idle).
                    let stop = self.navigator.stopping_point().filter(|_| gf.predict)?;
                    self.geofence.check(stop, h, &limits)
                })
            }
            _ => None,
        };
        self.commander.note_geofence(violation);
    }

    /// Is the state good enough for the commander?
    /// - exact odometry: always;
    /// - the EKF on the ground, not flying: its readiness checks (aligned, converged,
    ///   innovations consistent — PX4's pre-flight EKF checks), so arming is refused
    ///   ("Arming denied: no valid state estimate") until the estimate is good;
    /// - the EKF while flying: the horizontal solution valid (dead-reckoning at most
    ///   `EKF2_NOAID_TOUT`); once invalid for `COM_POS_FS_DELAY`, the position-loss
    ///   failsafe: `COM_POS_FS_ACT` = land reports the state invalid (the commander's
    ///   estimate-loss landing, flown on the dead-reckoned estimate), = hold keeps it valid
    ///   (the vehicle holds on dead-reckoning) with a warning.
    fn estimate_valid(&mut self, now: f64) -> bool {
        match self.nav.source() {
            StateSource::Exact => true,
            StateSource::None => false,
            StateSource::Estimate => {
                let ekf = self.nav.ekf();
                if !self.motors_on {
                    self.pos_loss = PositionLoss::default();
                    return ekf.readiness().converged;
                }
                let st = ekf.status();
                if st.control.dead_reckoning && !self.pos_loss.announced_dead_reckoning {
                    self.pos_loss.announced_dead_reckoning = true;
                    self.gcs.push_status(StatusText::new(
                        severity::WARNING,
                        "Position aiding lost: dead-reckoning",
                    ));
                }
                if ekf.horizontal_valid() {
                    if self.pos_loss.fired || self.pos_loss.invalid_since_s.is_some() {
                        self.gcs.push_status(StatusText::new(
                            severity::NOTICE,
                            "Position estimate regained",
                        ));
                        // Said once per outage.
                        self.pos_loss.fired = false;
                        self.pos_loss.invalid_since_s = None;
                    }
                    if !st.control.dead_reckoning {
                        self.pos_loss = PositionLoss {
                            landing: self.pos_loss.landing,
                            ..PositionLoss::default()
                        };
                    }
                    return true;
                }
                let since = *self.pos_loss.invalid_since_s.get_or_insert(now);
                let (delay, action) = self.registry.position_failsafe();
                if now - since < delay {
                    return true;
                }
                if !self.pos_loss.fired {
                    self.pos_loss.fired = true;
                    let text = match action {
                        PositionLossAction::Land => "Position lost: failsafe, landing",
                        PositionLossAction::Hold => {
                            "Position lost: failsafe, holding on dead-reckoning"
                        }
                    };
                    self.gcs
                        .push_status(StatusText::new(severity::CRITICAL, text));
                }
                action == PositionLossAction::Hold
            }
        }
    }

    /// While the EKF flies: the last commanded collective thrust over the hover thrust
    /// (0 with the motors off), for the land detector's ground-contact rule.
    fn thrust_fraction(&self) -> Option<f64> {
        if self.nav.source() != StateSource::Estimate {
            return None;
        }
        let hover = self.registry.control_config().vehicle.hover_thrust_n();
        let thrust = self.last_output().map_or(0.0, |o| o.thrust_n);
        (hover > 0.0 && thrust.is_finite()).then(|| thrust / hover)
    }

    /// Record which sensor groups this frame carries.
    fn note_sensors(&mut self, frame: &SensorFrame) {
        if frame.imu.is_some() {
            self.sensors_seen |= sensor::GYRO | sensor::ACCEL;
            self.last_imu_s = Some(frame.time_usec as f64 * 1e-6);
        }
        if frame.mag.is_some() {
            self.sensors_seen |= sensor::MAG;
        }
        if frame.baro.is_some() {
            self.sensors_seen |= sensor::ABSOLUTE_PRESSURE;
        }
        if let Some(g) = frame.gps {
            self.sensors_seen |= sensor::GPS;
            self.last_gps = Some(g);
        }
        if frame
            .odometry
            .is_some_and(|o| o.source == hil_wire::OdometrySource::Mocap)
        {
            self.sensors_seen |= sensor::VISION_POSITION;
        }
    }

    /// SYS_STATUS sensor bits while the EKF flies the vehicle (None for exact odometry).
    fn sensor_bits(&self) -> Option<SensorBits> {
        if self.nav.source() == StateSource::Exact {
            return None;
        }
        let ekf = self.nav.ekf();
        let present = self.sensors_seen | sensor::AHRS;
        let p = ekf.params();
        let mut enabled = present & (sensor::GYRO | sensor::ACCEL | sensor::AHRS);
        if p.mag_init_enabled() {
            enabled |= present & sensor::MAG;
        }
        if p.baro_enabled() {
            enabled |= present & sensor::ABSOLUTE_PRESSURE;
        }
        if p.gps_bits() != 0 {
            enabled |= present & sensor::GPS;
        }
        if p.ev_bits() != 0 {
            enabled |= present & sensor::VISION_POSITION;
        }
        let mut health = 0;
        let c = &ekf.status().control;
        let imu_fresh = match (self.last_imu_s, self.last_sim_s) {
            (Some(i), Some(t)) => t - i <= 0.1,
            _ => false,
        };
        if imu_fresh && !ekf.status().faults.bad_imu {
            health |= sensor::GYRO | sensor::ACCEL;
        }
        if c.mag_hdg {
            health |= sensor::MAG;
        }
        if c.baro_hgt {
            health |= sensor::ABSOLUTE_PRESSURE;
        }
        let ready = ekf.readiness();
        if c.gps_pos && ekf.horizontal_valid() && ready.horizontal_position_ok {
            health |= sensor::GPS;
        }
        if c.ev_pos && ekf.horizontal_valid() {
            health |= sensor::VISION_POSITION;
        }
        if ready.attitude_ok {
            health |= sensor::AHRS;
        }
        Some(SensorBits {
            present,
            enabled,
            health: health & enabled,
        })
    }

    fn external_setpoint(&mut self, t: f64, state_valid: bool) -> Option<PositionSetpoint> {
        if self.external_stopped || !state_valid {
            return None;
        }
        let st = self.state?;
        // A failsafe landing, once begun, goes on to the ground (regaining the position does
        // not climb back into the profile).
        let landing_due =
            self.pos_loss.fired && self.registry.position_failsafe().1 == PositionLossAction::Land;
        if self.external_active && (self.pos_loss.landing.is_some() || landing_due) {
            return self.external_landing(t, &st);
        }
        let sp = match self.external {
            ExternalSource::None => return None,
            ExternalSource::Profile(p) => p.sample(t),
            ExternalSource::HoldAtStart => *self.hold.get_or_insert(PositionSetpoint {
                position_m: st.position_m,
                yaw_rad: st.euler_rad[2],
                ..PositionSetpoint::default()
            }),
        };
        self.external_active = true;
        Some(sp)
    }

    /// The failsafe landing of an external source (see [`ExternalLanding`]); None once
    /// landed (the external source is stopped, the motors go off).
    fn external_landing(&mut self, t: f64, st: &VehicleState) -> Option<PositionSetpoint> {
        let speed = self.registry.navigator_params().land_speed_m_s;
        let l = self.pos_loss.landing.get_or_insert(ExternalLanding {
            hold_xy_m: [st.position_m[0], st.position_m[1]],
            yaw_rad: st.euler_rad[2],
            z_ref_m: st.position_m[2],
            last_t: t,
            down_since_s: None,
        });
        let dt = (t - l.last_t).clamp(0.0, 0.1);
        l.last_t = t;
        // The reference goes on below the ground until touchdown (it presses the vehicle
        // down), at most 1 m below.
        l.z_ref_m = (l.z_ref_m - speed * dt).max(-1.0);
        let down =
            st.position_m[2] < LANDED_HEIGHT_M && st.velocity_m_s[2].abs() < LANDED_SPEED_M_S;
        l.down_since_s = if down {
            l.down_since_s.or(Some(t))
        } else {
            None
        };
        if l.down_since_s.is_some_and(|s| t - s >= LANDED_HOLD_S) {
            self.external_stopped = true;
            self.gcs.push_status(StatusText::new(
                severity::INFO,
                "Landed (position-loss failsafe): motors off",
            ));
            return None;
        }
        Some(PositionSetpoint {
            position_m: [l.hold_xy_m[0], l.hold_xy_m[1], l.z_ref_m],
            velocity_m_s: [0.0, 0.0, -speed],
            yaw_rad: l.yaw_rad,
            ..PositionSetpoint::default()
        })
    }

    fn fly(
        &mut self,
        t: f64,
        state: &VehicleState,
        swing: Option<SwingMeasurement>,
        setpoint: &PositionSetpoint,
    ) -> ActuatorDecision {
        if !self.motors_on {
            // Motors-on edge: start the estimators as a fresh process does.
            if let Ok(f) = FlightControl::from_registry(&self.registry) {
                self.flight = f;
            }
        }
        self.motors_on = true;
        self.idling = false;
        // On the EKF's estimate the control core's IMU consumer (the swing estimator, which
        // reads the cable direction off the specific force) gets the EKF's bias-corrected
        // sample: a MEMS accelerometer's turn-on bias (σ ≈ 0.2 m/s²) over the cable pull
        // m_l g / m_Q ≈ 4 m/s² would otherwise read as a ≈ 3° swing.
        let mut imu = self.imu.take();
        if self.nav.source() == StateSource::Estimate {
            imu = imu.map(|s| bias_corrected(s, &self.nav.ekf().estimate()));
        }
        let out = self.flight.tick(&ControlInput {
            time_s: t,
            state: *state,
            swing,
            setpoint: *setpoint,
            imu,
        });
        self.counters.ticks += 1;
        if out.telemetry.fault {
            self.counters.faults += 1;
        }
        let rotor_command = if out.rotor_command.iter().all(|c| c.is_finite()) {
            out.rotor_command.map(|c| c.clamp(0.0, 1.0))
        } else {
            [0.0; 4]
        };
        self.last_output = Some(out);
        self.last_setpoint = Some(*setpoint);
        ActuatorDecision {
            rotor_command,
            armed: true,
        }
    }

    fn motors_off(&mut self) -> ActuatorDecision {
        self.motors_on = false;
        self.idling = false;
        ActuatorDecision::default()
    }

    /// Armed on the ground before takeoff: zero collective, level at the setpoint's yaw
    /// (logged and streamed as the setpoint, as PX4 does while it idles).
    fn ground_idle(&mut self, setpoint: &PositionSetpoint) -> ActuatorDecision {
        self.motors_on = false;
        self.idling = true;
        self.last_output = Some(ControlOutput {
            attitude_setpoint: AttitudeSetpoint {
                thrust_n: 0.0,
                euler_rad: [0.0, 0.0, setpoint.yaw_rad],
            },
            ..ControlOutput::default()
        });
        self.last_setpoint = Some(*setpoint);
        ActuatorDecision {
            rotor_command: [0.0; 4],
            armed: true,
        }
    }

    /// Frames stopped arriving (the shell's wall-clock timeout): the vehicle is paused (see
    /// the module docs) — a CRITICAL STATUSTEXT, telemetry with the motors off and the
    /// simulator link down, arming refused — and nothing of the flight changes: no simulated
    /// time passes without frames, so the next frame of the same run resumes it exactly.
    /// `_now_s` (the shell's extrapolated clock) is not used: wall time must not reach the
    /// flight.
    pub fn on_sim_link_lost(&mut self, _now_s: f64) {
        if self.paused() || self.cmd_out.is_none() {
            return;
        }
        self.sim_alive = false;
        let flying = self.motors_on || self.commander.armed();
        self.gcs.push_status(StatusText::new(
            severity::CRITICAL,
            if flying {
                "Simulator link lost: motors off"
            } else {
                "Simulator link lost"
            },
        ));
    }

    /// The simulator is lost and the vehicle paused (after a first frame).
    pub fn paused(&self) -> bool {
        !self.sim_alive && self.cmd_out.is_some()
    }

    /// The commander and navigator stepped once with the simulator link down (a new run
    /// begins): the commander disarms with its CRITICAL text, the navigator goes idle.
    fn commander_link_down(&mut self) {
        let now = self.now_s;
        let st = self.state.unwrap_or_default();
        let inputs = CommanderInputs {
            state: st,
            state_valid: self.state.is_some_and(|s| state_finite(&s)),
            sim_link_alive: false,
            gcs_last_seen_s: self.gcs.gcs_last_seen_s(),
            link_now_s: self.link_clock_s,
            mission_count: self.mission.store().count(),
            nav: self.nav_status,
            battery_remaining: self.gcs.battery().remaining(),
            thrust_fraction: self.thrust_fraction(),
        };
        let co = self.commander.step(now, &inputs);
        for s in co.status.iter() {
            self.gcs.push_status(*s);
        }
        self.cmd_out = Some(co);
        let ni = NavInputs {
            armed: false,
            landed: co.landed,
            state: st,
            home_m: co.home_m.unwrap_or(st.position_m),
            ..NavInputs::default()
        };
        self.nav_status = self
            .navigator
            .step(now, &ni, self.mission.store_mut())
            .status;
        self.motors_off();
    }

    /// One decoded ground-station message at `now_s` (vehicle clock, see
    /// [`Self::clock_s`]); returns what to send now.
    pub fn on_gcs_message(
        &mut self,
        now_s: f64,
        frame: &InboundFrame,
    ) -> std::vec::Drain<'_, (Destination, GcsOutbound)> {
        if let GcsInbound::Command(cmd) = &frame.msg {
            let disarm = cmd.command == mav_cmd::COMPONENT_ARM_DISARM && cmd.param(1) == 0.0;
            if disarm && self.external_active() {
                // A ground station takes the motors away from the external source.
                self.external_stopped = true;
                self.motors_on = false;
                self.gcs.push_status(StatusText::new(
                    severity::INFO,
                    "Disarmed: external setpoint source stopped",
                ));
            }
        }
        let sim_paused = self.paused();
        let mut ctx = Ctx {
            registry: &mut self.registry,
            commander: &mut self.commander,
            mission: &mut self.mission,
            flight: &mut self.flight,
            navigator: &mut self.navigator,
            nav: &mut self.nav,
            last_gps: &self.last_gps,
            sim_paused,
        };
        self.gcs.on_message(now_s, frame, &mut ctx)
    }

    /// Due telemetry, queued texts and mission-protocol retries at `now_s` (call once per
    /// control tick, and with an advancing clock while the simulator is stalled).
    pub fn poll_gcs(&mut self, now_s: f64) -> std::vec::Drain<'_, (Destination, GcsOutbound)> {
        let replies = self.mission.poll(self.gcs.link_clock_s(now_s));
        self.gcs.forward_mission(&replies);
        self.fill_snapshot(now_s);
        self.gcs.poll(now_s, &self.snapshot, &self.registry)
    }

    /// [`Self::poll_gcs`] while the simulator is stalled, on the shell's extrapolated clock:
    /// telemetry and heartbeats go on, but nothing that models the vehicle advances (the
    /// stand-in battery drains on the sim clock only), so a lockstep run does not depend on
    /// how long the wall-clock stalls were.
    pub fn poll_gcs_idle(&mut self, now_s: f64) -> std::vec::Drain<'_, (Destination, GcsOutbound)> {
        let replies = self.mission.poll(self.gcs.link_clock_s(now_s));
        self.gcs.forward_mission(&replies);
        // Once frames have come, stamped with the vehicle clock (no simulated time passes
        // without frames) and scheduled on the shell's clock: the simulator's next frame is
        // usually behind that guess (a loaded machine, lockstep), and stamps from it would
        // make `time_boot_ms` go back. Before the first frame the clock is the shell's (the
        // wall clock); the first frame then resets it, as clients expect (`mission fly`).
        let stamp_s = if self.cmd_out.is_some() {
            self.now_s
        } else {
            now_s
        };
        self.fill_snapshot(stamp_s);
        self.gcs.poll_idle(now_s, &self.snapshot, &self.registry)
    }

    fn fill_snapshot(&mut self, now_s: f64) {
        let external = self.external_active();
        let full_thrust_n = 4.0 * self.registry.get(crate::params::ParamId::MixThrMax);
        let bits = self.sensor_bits();
        let motors_armed = self.motors_armed();
        let s = &mut self.snapshot;
        s.sensor_bits = bits;
        s.gps_fix = self.last_gps;
        s.time_s = now_s;
        s.unix_time_us = self.unix_time_us;
        s.state = self.state.unwrap_or_default();
        s.state_valid = self.state.is_some_and(|st| state_finite(&st));
        s.sim_link_alive = self.sim_alive;
        s.swing_measured = self.swing_measured;
        s.estimator = (self.nav.source() == StateSource::Estimate).then(|| self.nav.ekf().report());
        match self.last_output.as_ref().filter(|_| motors_armed) {
            Some(o) => {
                s.swing_estimate = o.telemetry.swing;
                let obs = &o.telemetry.swing_observer;
                // Only while the swing controller flies on it (keeps the ADRC/PBC streams
                // as they were: ground stations raise NAMED_VALUE_FLOAT to 25 Hz).
                let flying = o.telemetry.controller == crate::params::OuterController::Swing;
                s.swing_observed = flying.then_some(SwingEstimate {
                    theta_l_rad: obs.theta_l_rad,
                    theta_l_rate_rad_s: obs.theta_l_rate_rad_s,
                    phi_l_rad: obs.phi_l_rad,
                    phi_l_rate_rad_s: obs.phi_l_rate_rad_s,
                });
                s.swing_source = obs.source_used.code();
                s.total_disturbance = o.telemetry.total_disturbance;
                s.rotor_thrust_n = o.rotor_thrust_n;
                s.rotor_command = o.rotor_command;
                s.setpoints = self.last_setpoint.map(|position| SetpointSnapshot {
                    position,
                    attitude_euler_rad: o.attitude_setpoint.euler_rad,
                    body_rate_rad_s: o.rate_setpoint_rad_s,
                    thrust_normalised: o.attitude_setpoint.thrust_n / full_thrust_n,
                });
            }
            None => {
                s.rotor_thrust_n = [0.0; 4];
                s.rotor_command = [0.0; 4];
                s.setpoints = None;
            }
        }
        if let Some(co) = &self.cmd_out {
            s.set_commander(co);
        }
        if external && self.motors_on {
            s.armed = true;
            s.motors_enabled = true;
            s.base_mode = FlightMode::Offboard.base_mode(true);
            s.custom_mode = FlightMode::Offboard.custom_mode();
            s.system_status = mav_state::ACTIVE;
            s.landed_state = landed_state::IN_AIR;
        }
        if !self.sim_alive && self.cmd_out.is_some() {
            // Paused: nothing spins; the flight resumes with the same run.
            s.armed = false;
            s.motors_enabled = false;
            s.base_mode &= !crate::commander::modes::base_mode::SAFETY_ARMED;
            s.system_status = mav_state::CRITICAL;
        }
        let store = self.mission.store();
        s.mission_seq = store.current();
        s.mission_total = store.count();
        s.mission_state = match self.nav_status.mission_state {
            mission_state::UNKNOWN if store.count() == 0 => mission_state::NO_MISSION,
            mission_state::UNKNOWN => mission_state::NOT_STARTED,
            m => m,
        };
    }
}
