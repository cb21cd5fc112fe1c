//! # The commander: arming, modes, pre-arm checks, failsafes, command handling
//!
//! A pure state machine (PX4's `commander` without its uORB plumbing). Inputs:
//! - [`Commander::step`] once per control tick with the sim-clock time and
//!   [`CommanderInputs`] (state estimate in the paper frame, link liveness, mission size,
//!   the navigator's [`NavStatus`] from its previous step);
//! - [`Commander::handle_command`] for every COMMAND_LONG / COMMAND_INT ([`Command`]);
//! - [`Commander::handle_offboard_setpoint`] for every SET_POSITION_TARGET_LOCAL_NED.
//!
//! Outputs ([`CommanderOutputs`]): armed, motors enabled, the [`FlightMode`] with its
//! HEARTBEAT encoding, MAV_STATE, landed state, home, the [`NavRequest`] edge for the
//! navigator, speed changes, and STATUSTEXTs. Commands return a [`CommandOutcome`] (the
//! COMMAND_ACK result and a refusal text).
//!
//! Rules (PX4 semantics unless noted):
//! - Arming needs the simulator link, a valid state estimate, a home, and the vehicle on
//!   the ground; `param2 = 21196` forces past all but the simulator link (motors cannot
//!   spin without a plant). Disarming in flight is refused unless forced.
//! - Home is set when the estimate first becomes valid and again at each arming on ground.
//! - Auto-disarm `COM_DISARM_LAND` s after landing once the vehicle has flown since arming;
//!   `COM_DISARM_PRFLT` s after arming if it never takes off.
//! - Takeoff completes into Hold. Mission / Hold / Offboard may be selected while disarmed
//!   and start when armed; Takeoff, Land and Return need the vehicle armed (Return also
//!   airborne).
//! - Offboard needs a setpoint younger than `COM_OF_LOSS_T` to enter, and falls back to
//!   Hold when the stream stops for longer than that.
//! - Ground-station loss (after having seen one) while flying: Hold, then Return or Land
//!   after `FS_GCS_DELAY` ([`GcsLossMonitor`]). Return and Land are not interrupted.
//! - Simulator link loss: motors off at once (disarm), a CRITICAL STATUSTEXT, arming
//!   refused until the link is back.
//! - A lost state estimate in flight: Land (the best a blind vehicle can do).
//! - Geofence ([`GeofenceMonitor`]; the verdict comes from [`Commander::note_geofence`]):
//!   on a breach in flight, `GF_ACTION` once — warn, hold, return, land, or terminate
//!   (motors off) — with a CRITICAL STATUSTEXT naming the breach; Return and Land are not
//!   interrupted by a hold, nor Land by a return. Arming is refused outside the fence.
//!
//! Frames: local paper frame (x north, y west, z up), SI; MAVLink yaw (NED heading) is
//! converted with [`hil_wire::frames::paper_euler_from_ned`].

use super::battery_failsafe::{BatteryEvent, BatteryLevel, BatteryMonitor};
use super::command::{mav_cmd, mav_frame, mav_result, Command, CommandOutcome, FORCE_ARM_MAGIC};
use super::failsafe::{GcsLossEvent, GcsLossMonitor};
use super::geofence::{GeofenceAction, GeofenceEvent, GeofenceMonitor};
use super::hil_loss::{HilLossEvent, HilLossMonitor};
use super::land_detector::LandDetector;
use super::modes::{FlightMode, Px4Mode};
use super::offboard::OffboardSetpoint;
use super::params::{CommanderParams, GcsLossAction};
use super::status::{severity, Outbox, StatusText};
use crate::mission::FenceViolation;
use crate::navigator::request::{HoldTarget, NavRequest, NavStatus, SpeedRequest};
use crate::types::VehicleState;
use hil_wire::GeoOrigin;

/// `MAV_STATE` values (minimal.xml) for HEARTBEAT.system_status.
pub mod mav_state {
    /// Booting (no valid estimate yet).
    pub const BOOT: u8 = 1;
    /// Ready, disarmed.
    pub const STANDBY: u8 = 3;
    /// Armed / flying.
    pub const ACTIVE: u8 = 4;
    /// A failsafe is active.
    pub const CRITICAL: u8 = 5;
}

/// `MAV_LANDED_STATE` values (common.xml) for EXTENDED_SYS_STATE.
pub mod landed_state {
    /// On the ground.
    pub const ON_GROUND: u8 = 1;
    /// Flying.
    pub const IN_AIR: u8 = 2;
    /// Taking off.
    pub const TAKEOFF: u8 = 3;
    /// Landing.
    pub const LANDING: u8 = 4;
}

/// Which failsafe is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failsafe {
    /// Ground-station link lost.
    GcsLoss,
    /// Offboard setpoints stopped.
    OffboardLoss,
    /// Simulator link lost: motors off.
    SimLinkLoss,
    /// State estimate lost in flight.
    EstimateLoss,
    /// Too many simulator frames lost (real-time pacing): hold, then land.
    HilLoss,
    /// Battery at its critical or emergency level: return or land.
    LowBattery,
    /// Geofence breached: the `GF_ACTION` is flying.
    Geofence,
}

/// What the commander reads each step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CommanderInputs {
    /// State estimate, paper frame.
    pub state: VehicleState,
    /// The estimate is valid (converged, finite).
    pub state_valid: bool,
    /// HIL sensor messages are arriving.
    pub sim_link_alive: bool,
    /// Link-clock time of the last message from any ground station (`None` = never).
    pub gcs_last_seen_s: Option<f64>,
    /// Link-clock time now (the wall clock in SITL: ground-station timeouts count wall
    /// time, see [`super::failsafe`]); `None` = the step's own clock.
    pub link_now_s: Option<f64>,
    /// Number of items in the stored mission.
    pub mission_count: u16,
    /// The navigator's status from its previous step.
    pub nav: NavStatus,
    /// Remaining battery charge, 0..1 (`None`: unknown, no battery failsafe).
    pub battery_remaining: Option<f64>,
    /// On an estimated state: the commanded collective thrust / hover thrust, for the land
    /// detector's ground-contact rule (`None`: the exact state, height rule only).
    pub thrust_fraction: Option<f64>,
}

/// What the commander decides each step.
#[derive(Debug, Clone, Copy)]
pub struct CommanderOutputs {
    /// Armed.
    pub armed: bool,
    /// Motors may produce thrust (armed and simulator link up); else command zero thrust.
    pub motors_enabled: bool,
    /// Current mode.
    pub mode: FlightMode,
    /// HEARTBEAT.base_mode.
    pub base_mode: u8,
    /// HEARTBEAT.custom_mode (PX4 layout).
    pub custom_mode: u32,
    /// HEARTBEAT.system_status (`MAV_STATE`).
    pub system_status: u8,
    /// Land detector verdict.
    pub landed: bool,
    /// EXTENDED_SYS_STATE.landed_state (`MAV_LANDED_STATE`).
    pub landed_state: u8,
    /// Home, local paper frame, m (`None` until the estimate is valid).
    pub home_m: Option<[f64; 3]>,
    /// All pre-arm checks pass (SYS_STATUS pre-arm bit).
    pub prearm_ok: bool,
    /// Active failsafe.
    pub failsafe: Option<Failsafe>,
    /// New task for the navigator (edge; `None` = keep the current task).
    pub nav_request: Option<NavRequest>,
    /// Speed change for the navigator (edge).
    pub speed_request: Option<SpeedRequest>,
    /// STATUSTEXTs to send.
    pub status: Outbox<StatusText, 4>,
}

/// The commander state machine.
#[derive(Debug, Clone)]
pub struct Commander {
    params: CommanderParams,
    origin: GeoOrigin,
    armed: bool,
    mode: FlightMode,
    land: LandDetector,
    landed: bool,
    home: Option<[f64; 3]>,
    inputs: CommanderInputs,
    /// Link-clock time of the arming (`CommanderInputs::link_now_s`, else the step clock):
    /// `COM_DISARM_PRFLT` waits for the operator's takeoff, a peer in wall time.
    armed_at_link_s: f64,
    flown_since_arming: bool,
    landed_since_s: Option<f64>,
    gcs: GcsLossMonitor,
    hil_loss: HilLossMonitor,
    battery: BatteryMonitor,
    geofence: GeofenceMonitor,
    fence_violation: Option<FenceViolation>,
    offboard: Option<OffboardSetpoint>,
    offboard_at_s: f64,
    failsafe: Option<Failsafe>,
    sim_lost: bool,
    pending_nav: Option<NavRequest>,
    pending_speed: Option<SpeedRequest>,
    pending_mission_start: Option<u16>,
    texts: Outbox<StatusText, 4>,
    now_s: f64,
}

fn text(sev: u8, s: &str) -> StatusText {
    StatusText::new(sev, s)
}

fn refuse(result: u8, s: &str) -> CommandOutcome {
    CommandOutcome::with_text(result, text(severity::WARNING, s))
}

fn finite_state(s: &VehicleState) -> bool {
    s.position_m
        .iter()
        .chain(s.velocity_m_s.iter())
        .chain(s.euler_rad.iter())
        .all(|v| v.is_finite())
}

impl Commander {
    /// A disarmed commander in Hold; `origin` is the local origin's geodetic position
    /// (the same the navigator and the telemetry use).
    pub fn new(params: CommanderParams, origin: GeoOrigin) -> Self {
        Self {
            params,
            origin,
            armed: false,
            mode: FlightMode::Hold,
            land: LandDetector::default(),
            landed: true,
            home: None,
            inputs: CommanderInputs::default(),
            armed_at_link_s: 0.0,
            flown_since_arming: false,
            landed_since_s: None,
            gcs: GcsLossMonitor::default(),
            hil_loss: HilLossMonitor::default(),
            battery: BatteryMonitor::default(),
            geofence: GeofenceMonitor::default(),
            fence_violation: None,
            offboard: None,
            offboard_at_s: f64::NEG_INFINITY,
            failsafe: None,
            sim_lost: false,
            pending_nav: None,
            pending_speed: None,
            pending_mission_start: None,
            texts: Outbox::new(),
            now_s: 0.0,
        }
    }

    /// One simulator frame stepped at `now_s`, `lost` frames missing before it (the frame
    /// counter's gap): feeds the HIL-loss failsafe.
    pub fn note_hil_frame(&mut self, now_s: f64, lost: u64) {
        self.hil_loss.on_frame(now_s, lost, &self.params.hil_loss);
    }

    /// The geofence verdict of the current state estimate (`None`: inside, or no fence),
    /// for the next [`Self::step`] and arming checks.
    pub fn note_geofence(&mut self, violation: Option<FenceViolation>) {
        self.fence_violation = violation;
    }

    /// Replace the parameters (live tuning).
    pub fn set_params(&mut self, params: CommanderParams) {
        self.params = params;
    }

    /// The parameters.
    pub fn params(&self) -> &CommanderParams {
        &self.params
    }

    /// Armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// Current mode.
    pub fn mode(&self) -> FlightMode {
        self.mode
    }

    /// Home, local frame, m.
    pub fn home(&self) -> Option<[f64; 3]> {
        self.home
    }

    /// The latest offboard setpoint, if it is fresh (younger than `COM_OF_LOSS_T`).
    pub fn offboard_setpoint(&self) -> Option<&OffboardSetpoint> {
        if self.offboard_fresh(self.now_s) {
            self.offboard.as_ref()
        } else {
            None
        }
    }

    /// The stored mission's size changed between steps (an upload or clear completed):
    /// commands handled before the next step (MISSION_START, mode Mission) see it.
    pub fn set_mission_count(&mut self, count: u16) {
        self.inputs.mission_count = count;
    }

    /// Record one SET_POSITION_TARGET_LOCAL_NED (paper frame). Unusable setpoints (no
    /// position or velocity on some axis) are dropped and do not refresh the stream.
    pub fn handle_offboard_setpoint(&mut self, now_s: f64, sp: OffboardSetpoint) {
        if sp.is_usable() && now_s.is_finite() {
            self.offboard = Some(sp);
            self.offboard_at_s = now_s;
        }
    }

    fn offboard_fresh(&self, now_s: f64) -> bool {
        self.offboard.is_some() && now_s - self.offboard_at_s <= self.params.offboard_timeout_s
    }

    fn say(&mut self, sev: u8, s: &str) {
        self.texts.push(text(sev, s));
    }

    fn set_mode(&mut self, mode: FlightMode, req: Option<NavRequest>) {
        self.mode = mode;
        if let Some(r) = req {
            self.pending_nav = Some(r);
        }
    }

    fn home_z(&self) -> f64 {
        self.home.map_or(self.inputs.state.position_m[2], |h| h[2])
    }

    fn prearm_failure(&self) -> Option<&'static str> {
        if !self.inputs.sim_link_alive {
            Some("Arming denied: simulator link down")
        } else if !self.inputs.state_valid || !finite_state(&self.inputs.state) {
            Some("Arming denied: no valid state estimate")
        } else if self.home.is_none() {
            Some("Arming denied: home not set")
        } else if !self.landed {
            Some("Arming denied: not landed")
        } else if self.mode == FlightMode::Offboard && !self.offboard_fresh(self.now_s) {
            Some("Arming denied: no offboard setpoints")
        } else if self.mode == FlightMode::Mission && self.inputs.mission_count == 0 {
            Some("Arming denied: mission mode, no mission")
        } else if self.fence_violation.is_some()
            && self.params.geofence.action != GeofenceAction::None
        {
            Some("Arming denied: outside geofence")
        } else {
            None
        }
    }

    fn disarm(&mut self, why: &str, sev: u8) {
        self.armed = false;
        self.flown_since_arming = false;
        self.landed_since_s = None;
        self.gcs.reset();
        self.geofence.reset();
        if matches!(
            self.failsafe,
            Some(Failsafe::GcsLoss | Failsafe::OffboardLoss | Failsafe::Geofence)
        ) {
            self.failsafe = None;
        }
        if matches!(
            self.mode,
            FlightMode::Takeoff | FlightMode::Land | FlightMode::Return
        ) {
            self.mode = FlightMode::Hold;
        }
        self.pending_nav = Some(NavRequest::Idle);
        self.say(sev, why);
    }

    fn arm(&mut self) {
        self.armed = true;
        self.armed_at_link_s = self.inputs.link_now_s.unwrap_or(self.now_s);
        self.flown_since_arming = false;
        self.landed_since_s = None;
        if self.landed && self.inputs.state_valid && finite_state(&self.inputs.state) {
            self.home = Some(self.inputs.state.position_m);
        }
        let req = match self.mode {
            FlightMode::Mission => NavRequest::Mission {
                start_seq: self.pending_mission_start.take(),
            },
            FlightMode::Offboard => NavRequest::Offboard,
            _ => {
                self.mode = FlightMode::Hold;
                NavRequest::Hold { target: None }
            }
        };
        self.pending_nav = Some(req);
        self.say(severity::INFO, "Armed");
    }

    /// One control tick.
    pub fn step(&mut self, now_s: f64, inputs: &CommanderInputs) -> CommanderOutputs {
        if now_s.is_finite() {
            self.now_s = now_s;
        }
        let now = self.now_s;
        self.inputs = *inputs;
        let valid = inputs.state_valid && finite_state(&inputs.state);

        // Simulator link: motors off at once.
        if !inputs.sim_link_alive {
            if !self.sim_lost {
                self.sim_lost = true;
                self.failsafe = Some(Failsafe::SimLinkLoss);
                if self.armed {
                    self.disarm("Simulator link lost: motors off", severity::CRITICAL);
                } else {
                    self.say(severity::CRITICAL, "Simulator link lost");
                }
            }
        } else if self.sim_lost {
            self.sim_lost = false;
            if self.failsafe == Some(Failsafe::SimLinkLoss) {
                self.failsafe = None;
            }
            self.say(severity::NOTICE, "Simulator link restored");
        }

        if valid && self.home.is_none() {
            self.home = Some(inputs.state.position_m);
        }
        if valid {
            let h = inputs.state.position_m[2] - self.home_z();
            self.landed = self.land.update(
                now,
                h,
                inputs.state.velocity_m_s,
                inputs.thrust_fraction,
                &self.params,
            );
            // Disarmed and landed, home follows the estimate (as PX4's commander keeps
            // updating it on the ground; fixed from arming on): an EKF height that settles
            // on baro and GNSS while the vehicle waits does not leave it "not landed"
            // against a home taken from the first rough fix. A jump (a vehicle in the air)
            // is seen by the land detector first, so it is not followed.
            if self.landed && !self.armed {
                self.home = Some(inputs.state.position_m);
            }
        }

        if self.armed {
            self.step_armed(now, inputs, valid);
        }

        let failsafe_active = self.failsafe.is_some();
        let system_status = if failsafe_active {
            mav_state::CRITICAL
        } else if self.armed {
            mav_state::ACTIVE
        } else if self.home.is_none() {
            mav_state::BOOT
        } else {
            mav_state::STANDBY
        };
        let landed_state = if self.landed {
            landed_state::ON_GROUND
        } else if inputs.nav.landing {
            landed_state::LANDING
        } else if self.mode == FlightMode::Takeoff {
            landed_state::TAKEOFF
        } else {
            landed_state::IN_AIR
        };
        let prearm_ok = self.prearm_failure().is_none();
        let out = CommanderOutputs {
            armed: self.armed,
            motors_enabled: self.armed && inputs.sim_link_alive,
            mode: self.mode,
            base_mode: self.mode.base_mode(self.armed),
            custom_mode: self.mode.custom_mode(),
            system_status,
            landed: self.landed,
            landed_state,
            home_m: self.home,
            prearm_ok,
            failsafe: self.failsafe,
            nav_request: self.pending_nav.take(),
            speed_request: self.pending_speed.take(),
            status: self.texts,
        };
        self.texts.clear();
        out
    }

    fn step_armed(&mut self, now: f64, inputs: &CommanderInputs, valid: bool) {
        if !self.landed {
            self.flown_since_arming = true;
            self.landed_since_s = None;
        }
        // Auto-disarm.
        if self.landed {
            if self.flown_since_arming {
                let since = *self.landed_since_s.get_or_insert(now);
                if self.params.disarm_land_delay_s >= 0.0
                    && now - since >= self.params.disarm_land_delay_s
                {
                    self.disarm("Landed: disarmed", severity::INFO);
                    return;
                }
            } else if self.params.disarm_preflight_s > 0.0
                && inputs.link_now_s.unwrap_or(now) - self.armed_at_link_s
                    >= self.params.disarm_preflight_s
            {
                // Counted on the link clock (wall time in SITL): the wait is for a ground
                // station's takeoff command, which at full lockstep speed would otherwise
                // come "late" by hundreds of simulated seconds (a GCS's arm-then-takeoff
                // was disarmed in between once the takeoff gate kept the vehicle landed).
                self.disarm("No takeoff after arming: disarmed", severity::INFO);
                return;
            }
        }
        // Estimate loss in flight.
        if !valid && !self.landed && self.failsafe != Some(Failsafe::EstimateLoss) {
            self.failsafe = Some(Failsafe::EstimateLoss);
            self.say(severity::CRITICAL, "State estimate lost: landing");
            self.set_mode(FlightMode::Land, Some(NavRequest::Land));
        } else if valid && self.failsafe == Some(Failsafe::EstimateLoss) {
            self.failsafe = None;
        }
        // Mode completions.
        match self.mode {
            FlightMode::Takeoff if inputs.nav.takeoff_complete => {
                self.set_mode(FlightMode::Hold, Some(NavRequest::Hold { target: None }));
            }
            FlightMode::Mission if inputs.mission_count == 0 => {
                self.say(severity::WARNING, "Mission cleared: holding");
                self.set_mode(FlightMode::Hold, Some(NavRequest::Hold { target: None }));
            }
            FlightMode::Offboard if !self.offboard_fresh(now) => {
                self.failsafe = Some(Failsafe::OffboardLoss);
                self.say(severity::WARNING, "Offboard setpoints lost: holding");
                self.set_mode(FlightMode::Hold, Some(NavRequest::Hold { target: None }));
            }
            _ => {}
        }
        // Ground-station link.
        let flying = !self.landed;
        match self.gcs.update(
            now,
            inputs.link_now_s.unwrap_or(now),
            inputs.gcs_last_seen_s,
            flying,
            &self.params,
        ) {
            Some(GcsLossEvent::Lost) => {
                self.failsafe = Some(Failsafe::GcsLoss);
                if matches!(self.mode, FlightMode::Return | FlightMode::Land) {
                    self.say(severity::WARNING, "GCS link lost");
                } else {
                    self.say(severity::WARNING, "GCS link lost: holding");
                    self.set_mode(FlightMode::Hold, Some(NavRequest::Hold { target: None }));
                }
            }
            Some(GcsLossEvent::Act(action))
                if !matches!(self.mode, FlightMode::Return | FlightMode::Land) =>
            {
                if action == GcsLossAction::Land {
                    self.say(severity::WARNING, "GCS link lost: landing");
                    self.set_mode(FlightMode::Land, Some(NavRequest::Land));
                } else {
                    self.say(severity::WARNING, "GCS link lost: returning");
                    self.set_mode(FlightMode::Return, Some(NavRequest::Return));
                }
            }
            Some(GcsLossEvent::Regained) => {
                if self.failsafe == Some(Failsafe::GcsLoss) {
                    self.failsafe = None;
                }
                self.say(severity::NOTICE, "GCS link regained");
            }
            Some(GcsLossEvent::Act(_)) | None => {}
        }
        self.step_link_and_battery_failsafes(now, inputs);
        if self.armed {
            self.step_geofence(now);
        }
    }

    fn step_geofence(&mut self, now: f64) {
        let flying = !self.landed;
        let params = self.params.geofence;
        let event = self
            .geofence
            .update(now, self.fence_violation, flying, &params);
        let landing = self.mode == FlightMode::Land;
        let returning = self.mode == FlightMode::Return;
        // A return or landing the fence started stays the fence's failsafe until it ends
        // (or the pilot changes mode): leaving and re-touching the zone on the way is not
        // a new breach.
        let acting = self.failsafe == Some(Failsafe::Geofence) && (landing || returning);
        let Some(GeofenceEvent::Breached { violation, action }) = event else {
            if event == Some(GeofenceEvent::Cleared)
                && self.failsafe == Some(Failsafe::Geofence)
                && !acting
            {
                self.failsafe = None;
            }
            return;
        };
        if acting {
            return;
        }
        let (what, mode) = match action {
            GeofenceAction::None => return,
            GeofenceAction::Warn => ("", None),
            GeofenceAction::Hold if landing || returning => ("", None),
            GeofenceAction::Hold => (", holding", Some(FlightMode::Hold)),
            GeofenceAction::Return if landing || returning => ("", None),
            GeofenceAction::Return => (", returning", Some(FlightMode::Return)),
            GeofenceAction::Land if landing => ("", None),
            GeofenceAction::Land => (", landing", Some(FlightMode::Land)),
            GeofenceAction::Terminate => (", motors off", None),
        };
        self.texts.push(StatusText::fmt(
            severity::CRITICAL,
            format_args!("Geofence breached: {violation}{what}"),
        ));
        if action != GeofenceAction::Warn {
            self.failsafe = Some(Failsafe::Geofence);
        }
        match (action, mode) {
            (GeofenceAction::Terminate, _) => {
                self.disarm("Flight termination (geofence)", severity::EMERGENCY);
            }
            (_, Some(FlightMode::Hold)) => {
                self.set_mode(FlightMode::Hold, Some(NavRequest::Hold { target: None }))
            }
            (_, Some(FlightMode::Return)) => {
                self.set_mode(FlightMode::Return, Some(NavRequest::Return))
            }
            (_, Some(FlightMode::Land)) => self.set_mode(FlightMode::Land, Some(NavRequest::Land)),
            _ => {}
        }
    }

    // ---- HIL-link loss and battery failsafes (hil_loss.rs, battery_failsafe.rs) ----

    fn step_link_and_battery_failsafes(&mut self, now: f64, inputs: &CommanderInputs) {
        let flying = !self.landed;
        let landing_or_returning = matches!(self.mode, FlightMode::Return | FlightMode::Land);
        match self.hil_loss.update(now, flying, &self.params.hil_loss) {
            Some(HilLossEvent::Degraded(share)) => {
                self.failsafe = Some(Failsafe::HilLoss);
                let pct = share * 100.0;
                if landing_or_returning {
                    let t = StatusText::fmt(
                        severity::CRITICAL,
                        format_args!("HIL link: {pct:.0}% of frames lost"),
                    );
                    self.texts.push(t);
                } else {
                    let t = StatusText::fmt(
                        severity::CRITICAL,
                        format_args!("HIL link: {pct:.0}% of frames lost, holding"),
                    );
                    self.texts.push(t);
                    self.set_mode(FlightMode::Hold, Some(NavRequest::Hold { target: None }));
                }
            }
            Some(HilLossEvent::Land(share)) if self.mode != FlightMode::Land => {
                let pct = share * 100.0;
                let t = StatusText::fmt(
                    severity::CRITICAL,
                    format_args!("HIL link: {pct:.0}% of frames still lost, landing"),
                );
                self.texts.push(t);
                self.set_mode(FlightMode::Land, Some(NavRequest::Land));
            }
            Some(HilLossEvent::Land(_)) => {}
            Some(HilLossEvent::Recovered) => {
                if self.failsafe == Some(Failsafe::HilLoss) {
                    self.failsafe = None;
                }
                self.say(severity::NOTICE, "HIL link recovered");
            }
            None => {}
        }
        let event = self
            .battery
            .update(inputs.battery_remaining, flying, &self.params.battery);
        let name = |l: BatteryLevel| match l {
            BatteryLevel::Ok => "ok",
            BatteryLevel::Low => "low",
            BatteryLevel::Critical => "critical",
            BatteryLevel::Emergency => "emergency",
        };
        match event {
            Some(BatteryEvent::Warn { level, remaining }) => {
                let sev = if level >= BatteryLevel::Critical {
                    severity::CRITICAL
                } else {
                    severity::WARNING
                };
                let t = StatusText::fmt(
                    sev,
                    format_args!(
                        "Battery {}: {:.0}% remaining",
                        name(level),
                        remaining * 100.0
                    ),
                );
                self.texts.push(t);
            }
            Some(BatteryEvent::Return { level, remaining }) => {
                self.failsafe = Some(Failsafe::LowBattery);
                let t = StatusText::fmt(
                    severity::CRITICAL,
                    format_args!(
                        "Battery {}: {:.0}% remaining, returning",
                        name(level),
                        remaining * 100.0
                    ),
                );
                self.texts.push(t);
                if !landing_or_returning {
                    self.set_mode(FlightMode::Return, Some(NavRequest::Return));
                }
            }
            Some(BatteryEvent::Land { level, remaining }) => {
                self.failsafe = Some(Failsafe::LowBattery);
                let t = StatusText::fmt(
                    severity::CRITICAL,
                    format_args!(
                        "Battery {}: {:.0}% remaining, landing",
                        name(level),
                        remaining * 100.0
                    ),
                );
                self.texts.push(t);
                if self.mode != FlightMode::Land {
                    self.set_mode(FlightMode::Land, Some(NavRequest::Land));
                }
            }
            None => {}
        }
    }

    /// Handle one COMMAND_LONG / COMMAND_INT.
    pub fn handle_command(&mut self, now_s: f64, cmd: &Command) -> CommandOutcome {
        if now_s.is_finite() {
            self.now_s = now_s;
        }
        match cmd.command {
            mav_cmd::COMPONENT_ARM_DISARM => self.cmd_arm_disarm(cmd),
            mav_cmd::NAV_TAKEOFF => self.cmd_takeoff(cmd),
            mav_cmd::NAV_LAND => self.request_mode(FlightMode::Land),
            mav_cmd::NAV_RETURN_TO_LAUNCH => self.request_mode(FlightMode::Return),
            mav_cmd::DO_SET_MODE => self.cmd_set_mode(cmd),
            mav_cmd::DO_SET_STANDARD_MODE => {
                let p = cmd.param(1);
                let mode = if (0.0..=255.0).contains(&p) && p.fract() == 0.0 {
                    FlightMode::from_standard_mode(p as u8)
                } else {
                    None
                };
                match mode {
                    Some(m) => self.request_mode(m),
                    // The spec asks for FAILED when the standard mode is not supported.
                    None => refuse(mav_result::FAILED, "Standard mode not supported"),
                }
            }
            mav_cmd::MISSION_START => self.cmd_mission_start(cmd),
            mav_cmd::DO_REPOSITION => self.cmd_reposition(cmd),
            mav_cmd::DO_CHANGE_SPEED => self.cmd_change_speed(cmd),
            mav_cmd::SET_MESSAGE_INTERVAL
            | mav_cmd::REQUEST_MESSAGE
            | mav_cmd::REQUEST_AUTOPILOT_CAPABILITIES
            | mav_cmd::GET_HOME_POSITION => CommandOutcome::Delegate,
            _ => CommandOutcome::Ack {
                result: mav_result::UNSUPPORTED,
                text: None,
            },
        }
    }

    fn cmd_arm_disarm(&mut self, cmd: &Command) -> CommandOutcome {
        let force = cmd.param(2) == FORCE_ARM_MAGIC;
        let p1 = cmd.param(1);
        if p1 == 1.0 {
            if self.armed {
                return CommandOutcome::accepted();
            }
            if !self.inputs.sim_link_alive {
                return refuse(
                    mav_result::TEMPORARILY_REJECTED,
                    "Arming denied: simulator link down",
                );
            }
            if !force {
                if let Some(why) = self.prearm_failure() {
                    return refuse(mav_result::TEMPORARILY_REJECTED, why);
                }
            }
            self.arm();
            CommandOutcome::accepted()
        } else if p1 == 0.0 {
            if !self.armed {
                return CommandOutcome::accepted();
            }
            if !self.landed && !force {
                return refuse(
                    mav_result::DENIED,
                    "Disarm refused: flying (force: param2 21196)",
                );
            }
            self.disarm(
                if force {
                    "Disarmed (forced)"
                } else {
                    "Disarmed"
                },
                severity::INFO,
            );
            CommandOutcome::accepted()
        } else {
            refuse(mav_result::DENIED, "Arm/disarm: param1 must be 0 or 1")
        }
    }

    fn cmd_takeoff(&mut self, cmd: &Command) -> CommandOutcome {
        if !self.armed {
            return refuse(
                mav_result::TEMPORARILY_REJECTED,
                "Takeoff denied: not armed",
            );
        }
        let p7 = f64::from(cmd.param(7));
        // COMMAND_LONG: param7 is read as height above home, which is what MAVSDK and
        // pymavlink users send (DESIGN.md "Client behaviours"); COMMAND_INT follows its frame.
        let rel = if cmd.is_int() && mav_frame::is_amsl(cmd.frame()) {
            self.origin.z_from_amsl(p7) - self.home_z()
        } else {
            p7
        };
        let alt = if rel.is_finite() && rel > 0.0 {
            rel
        } else {
            self.params.takeoff_alt_m
        };
        if alt > self.params.max_alt_m {
            return CommandOutcome::with_text(
                mav_result::DENIED,
                StatusText::fmt(
                    severity::WARNING,
                    format_args!("Takeoff denied: {alt:.0} m above max"),
                ),
            );
        }
        self.set_mode(
            FlightMode::Takeoff,
            Some(NavRequest::Takeoff { altitude_m: alt }),
        );
        CommandOutcome::accepted()
    }

    fn cmd_set_mode(&mut self, cmd: &Command) -> CommandOutcome {
        let base = cmd.param(1);
        let custom_enabled = (0.0..=255.0).contains(&base)
            && (base as u8) & super::modes::base_mode::CUSTOM_MODE_ENABLED != 0;
        if !custom_enabled {
            return refuse(
                mav_result::UNSUPPORTED,
                "Set mode: only PX4 custom modes supported",
            );
        }
        match Px4Mode::from_params(cmd.param(2), cmd.param(3)) {
            Some(px4) => match FlightMode::from_px4(px4) {
                Some(m) => self.request_mode(m),
                None => CommandOutcome::with_text(
                    mav_result::DENIED,
                    StatusText::fmt(
                        severity::WARNING,
                        format_args!("Mode {} not available (no RC)", px4.name()),
                    ),
                ),
            },
            None => refuse(mav_result::DENIED, "Set mode: invalid mode numbers"),
        }
    }

    /// Apply the mode rules for a commanded mode change.
    fn request_mode(&mut self, mode: FlightMode) -> CommandOutcome {
        let flying = self.armed && !self.landed;
        let rej = mav_result::TEMPORARILY_REJECTED;
        match mode {
            FlightMode::Hold => {
                let req = self.armed.then_some(NavRequest::Hold { target: None });
                if self.mode != FlightMode::Hold {
                    self.set_mode(FlightMode::Hold, req);
                }
            }
            FlightMode::Takeoff => {
                if !self.armed {
                    return refuse(rej, "Takeoff denied: not armed");
                }
                let alt = self.params.takeoff_alt_m;
                self.set_mode(mode, Some(NavRequest::Takeoff { altitude_m: alt }));
            }
            FlightMode::Mission => {
                if self.inputs.mission_count == 0 {
                    return refuse(rej, "Mission denied: no mission");
                }
                if self.mode != FlightMode::Mission {
                    let req = self
                        .armed
                        .then_some(NavRequest::Mission { start_seq: None });
                    self.set_mode(mode, req);
                }
            }
            FlightMode::Return => {
                if !flying {
                    return refuse(rej, "Return denied: not flying");
                }
                if self.mode != mode {
                    self.set_mode(mode, Some(NavRequest::Return));
                }
            }
            FlightMode::Land => {
                if !self.armed {
                    return refuse(rej, "Land denied: not armed");
                }
                if self.mode != mode {
                    self.set_mode(mode, Some(NavRequest::Land));
                }
            }
            FlightMode::Offboard => {
                if !self.offboard_fresh(self.now_s) {
                    return refuse(rej, "Offboard denied: no setpoint stream");
                }
                if self.mode != mode {
                    let req = self.armed.then_some(NavRequest::Offboard);
                    self.set_mode(mode, req);
                }
                if self.failsafe == Some(Failsafe::OffboardLoss) {
                    self.failsafe = None;
                }
            }
        }
        CommandOutcome::accepted()
    }

    fn cmd_mission_start(&mut self, cmd: &Command) -> CommandOutcome {
        let count = self.inputs.mission_count;
        if count == 0 {
            return refuse(
                mav_result::TEMPORARILY_REJECTED,
                "Mission denied: no mission",
            );
        }
        // (0, 0) and NaN mean "the whole mission from the first item" (PX4, ArduPilot).
        // param2 (last item) is not used: the mission always runs to its end.
        let p1 = cmd.param(1);
        let first = if p1.is_nan() { 0.0 } else { p1 };
        if !(first >= 0.0 && first < f32::from(count) && first.fract() == 0.0) {
            return refuse(mav_result::DENIED, "Mission start: first item out of range");
        }
        let first = first as u16;
        if self.armed {
            self.set_mode(
                FlightMode::Mission,
                Some(NavRequest::Mission {
                    start_seq: Some(first),
                }),
            );
        } else {
            self.mode = FlightMode::Mission;
            self.pending_mission_start = Some(first);
        }
        CommandOutcome::accepted()
    }

    fn cmd_reposition(&mut self, cmd: &Command) -> CommandOutcome {
        if !self.armed || self.landed {
            return refuse(
                mav_result::TEMPORARILY_REJECTED,
                "Reposition denied: not flying",
            );
        }
        let cur = self.inputs.state.position_m;
        let xy = match cmd.lat_lon_deg() {
            Some((lat, lon)) => match self.origin.to_local_xy(lat, lon) {
                Some(xy) => xy,
                None => return refuse(mav_result::DENIED, "Reposition: bad coordinates"),
            },
            None => [cur[0], cur[1]],
        };
        let alt = f64::from(cmd.param(7));
        let z = if !alt.is_finite() {
            cur[2]
        } else if cmd.is_int() && mav_frame::is_relative_alt(cmd.frame()) {
            self.home_z() + alt
        } else {
            // COMMAND_LONG DO_REPOSITION altitude is AMSL (MAV_FRAME_GLOBAL), as in PX4.
            self.origin.z_from_amsl(alt)
        };
        let h = z - self.home_z();
        if !(0.0..=self.params.max_alt_m).contains(&h) {
            return refuse(mav_result::DENIED, "Reposition: altitude out of range");
        }
        let yaw = f64::from(cmd.param(4));
        let speed = f64::from(cmd.param(1));
        let target = HoldTarget {
            position_m: [xy[0], xy[1], z],
            // NED heading → paper yaw ψ (the frames module owns the conversion).
            yaw_rad: yaw
                .is_finite()
                .then(|| hil_wire::frames::paper_euler_from_ned([0.0, 0.0, yaw])[2]),
            speed_m_s: (speed.is_finite() && speed > 0.0).then_some(speed),
        };
        self.set_mode(
            FlightMode::Hold,
            Some(NavRequest::Hold {
                target: Some(target),
            }),
        );
        CommandOutcome::accepted()
    }

    fn cmd_change_speed(&mut self, cmd: &Command) -> CommandOutcome {
        let kind = cmd.param(1);
        let v = cmd.param(2);
        let value = if v == -1.0 {
            return CommandOutcome::accepted();
        } else if v == -2.0 {
            None
        } else if v.is_finite() && v > 0.0 {
            Some(f64::from(v))
        } else {
            return refuse(mav_result::DENIED, "Change speed: invalid speed");
        };
        let req = match kind {
            k if k == 0.0 || k == 1.0 || k.is_nan() => SpeedRequest::Horizontal(value),
            2.0 => SpeedRequest::Climb(value),
            3.0 => SpeedRequest::Descent(value),
            _ => return refuse(mav_result::DENIED, "Change speed: invalid speed type"),
        };
        self.pending_speed = Some(req);
        CommandOutcome::accepted()
    }
}
