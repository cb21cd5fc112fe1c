//! # The GCS services and the one place where inbound messages are routed
//!
//! Inputs: every decoded [`InboundFrame`] ([`GcsServices::on_message`], with the sim time
//! and a [`VehicleContext`]: the registry, commander, mission protocol, offboard sink), and
//! one [`VehicleSnapshot`] per control tick ([`GcsServices::poll`]). Outputs:
//! `(Destination, GcsOutbound)` pairs for the socket layer to encode and send.
//!
//! Routing:
//! - addressed to another system (target_system ∉ {0, ours}) or another component
//!   (target_component ∉ {0, ours}) → ignored; our own frames looped back → ignored;
//! - PARAM_* → [`ParamsService`]; MISSION_* → the mission protocol (replies mapped here);
//!   SET_POSITION_TARGET_LOCAL_NED (frame LOCAL_NED only) → the offboard sink; SET_MODE →
//!   the commander as DO_SET_MODE (no ACK exists for SET_MODE); TIMESYNC requests (tc1 = 0)
//!   → answered with the sim time in ns;
//! - COMMAND_LONG / COMMAND_INT: SET_MESSAGE_INTERVAL (511), GET_MESSAGE_INTERVAL (510),
//!   REQUEST_MESSAGE (512), REQUEST_AUTOPILOT_CAPABILITIES (520) and GET_HOME_POSITION (410)
//!   are answered here; every other command goes to the commander. Every command gets one
//!   COMMAND_ACK to its sender (unknown → MAV_RESULT_UNSUPPORTED), and every refusal text a
//!   STATUSTEXT to all.
//!
//! `poll` also forwards what was queued between polls (commander STATUSTEXTs, mission
//! timeouts, MISSION_ITEM_REACHED), paces parameter lists, sends HOME_POSITION when home
//! changes, and steps the simulated battery. Output buffers are reused (no allocation
//! after warm-up). Time: the simulation clock; the shell keeps polling with a clock that
//! advances (e.g. the last sim time plus wall time) while the simulator is not running, so
//! heartbeats continue.

use super::battery::Battery;
use super::identity;
use super::messages::{msg_id, Destination, GcsInbound, GcsOutbound, InboundFrame};
use super::params_service::{ParamHost, ParamsService};
use super::streams::Streams;
use super::telemetry::{boot_ms, TelemetryBuilder, VehicleSnapshot};
use super::GcsConfig;
use crate::commander::command::{mav_cmd, mav_result, Command, CommandOutcome};
use crate::commander::offboard::{OffboardSetpoint, OFFBOARD_FRAME_LOCAL_NED};
use crate::commander::status::{severity, StatusText};
use crate::commander::Commander;
use crate::mission::{MissionMsg, MissionProtocol, MissionReplies, MissionReply, PeerId};
use crate::params::{ParamChange, ParamRegistry};
use crate::scheduler::FlightControl;

/// What the services call into: parameters, commands, missions, offboard setpoints.
pub trait VehicleContext: ParamHost {
    /// A COMMAND_LONG / COMMAND_INT the services do not answer themselves.
    fn handle_command(&mut self, now_s: f64, cmd: &Command) -> CommandOutcome;
    /// A mission-protocol message at link-clock time `now_s` (the wall clock in SITL: its
    /// retries and timeouts wait for a peer that lives in wall time).
    fn handle_mission(&mut self, now_s: f64, peer: PeerId, msg: &MissionMsg) -> MissionReplies;
    /// An offboard setpoint (paper frame).
    fn handle_offboard(&mut self, now_s: f64, sp: OffboardSetpoint);
}

/// The ready-made context over the stack's pure parts.
#[derive(Debug)]
pub struct CoreContext<'a> {
    /// Parameters.
    pub registry: &'a mut ParamRegistry,
    /// The commander.
    pub commander: &'a mut Commander,
    /// The mission protocol (owns the store).
    pub mission: &'a mut MissionProtocol,
    /// The flight control, to apply parameter changes live (None: store only).
    pub flight: Option<&'a mut FlightControl>,
}

impl ParamHost for CoreContext<'_> {
    fn registry(&self) -> &ParamRegistry {
        self.registry
    }
    fn registry_mut(&mut self) -> &mut ParamRegistry {
        self.registry
    }
    fn apply_param_change(&mut self, _change: &ParamChange) -> Result<(), StatusText> {
        match self.flight.as_deref_mut() {
            Some(f) => f.apply_registry(self.registry).map_err(|e| {
                StatusText::fmt(severity::WARNING, format_args!("Param refused: {e}"))
            }),
            None => Ok(()),
        }
    }
}

impl VehicleContext for CoreContext<'_> {
    fn handle_command(&mut self, now_s: f64, cmd: &Command) -> CommandOutcome {
        self.commander.handle_command(now_s, cmd)
    }
    fn handle_mission(&mut self, now_s: f64, peer: PeerId, msg: &MissionMsg) -> MissionReplies {
        self.mission.on_message(now_s, peer, msg)
    }
    fn handle_offboard(&mut self, now_s: f64, sp: OffboardSetpoint) {
        self.commander.handle_offboard_setpoint(now_s, sp);
    }
}

/// `MAV_CMD_GET_MESSAGE_INTERVAL`.
pub const CMD_GET_MESSAGE_INTERVAL: u16 = 510;

fn sim_us(now_s: f64) -> i64 {
    if now_s.is_finite() {
        (now_s * 1e6).round().clamp(-9.0e18, 9.0e18) as i64
    } else {
        0
    }
}

/// A float command param that must hold a message id.
fn msg_id_param(p: f32) -> Option<u32> {
    (p.is_finite() && p >= 0.0 && p.fract() == 0.0 && p <= 16_777_215.0).then_some(p as u32)
}

/// The GCS services: identity, streams, parameters, battery, timesync, routing.
#[derive(Debug)]
pub struct GcsServices {
    system_id: u8,
    component_id: u8,
    streams: Streams,
    params: ParamsService,
    battery: Battery,
    telem: TelemetryBuilder,
    out: Vec<(Destination, GcsOutbound)>,
    pending: Vec<(Destination, GcsOutbound)>,
    last_poll_s: Option<f64>,
    gcs_last_seen_s: Option<f64>,
    link_clock_s: Option<f64>,
    comm_errors: u32,
    last_home: Option<[f64; 3]>,
}

impl GcsServices {
    /// Services with the configuration's identity, origin, rates and battery.
    pub fn new(cfg: &GcsConfig) -> Self {
        Self {
            system_id: cfg.system_id,
            component_id: cfg.component_id,
            streams: Streams::new(&cfg.streams),
            params: ParamsService::new(cfg.param_rate_hz, cfg.param_max_per_poll),
            battery: Battery::new(cfg.battery),
            telem: TelemetryBuilder {
                origin: cfg.origin,
                satellites: cfg.satellites,
            },
            out: Vec::with_capacity(64),
            pending: Vec::with_capacity(32),
            last_poll_s: None,
            gcs_last_seen_s: None,
            link_clock_s: None,
            comm_errors: 0,
            last_home: None,
        }
    }

    /// Link-clock time of the last message from any ground station (the commander's link
    /// monitor).
    pub fn gcs_last_seen_s(&self) -> Option<f64> {
        self.gcs_last_seen_s
    }

    /// The link clock (s, any origin: the wall clock in SITL) for what follows: the time of
    /// the last ground-station message and the mission protocol's timeouts count it. Until
    /// it is set, the clock passed to [`Self::on_message`] is the link clock.
    pub fn set_link_clock_s(&mut self, t: f64) {
        self.link_clock_s = t.is_finite().then_some(t);
    }

    /// The link clock at `now_s` (the services' clock when none was set).
    pub fn link_clock_s(&self, now_s: f64) -> f64 {
        self.link_clock_s.unwrap_or(now_s)
    }

    /// True (once) after an accepted PARAM_SET: persist the registry.
    pub fn take_params_changed(&mut self) -> bool {
        self.params.take_changed()
    }

    /// Hold PARAM_SET echoes until the shell reports the save ([`Self::params_saved`]).
    pub fn set_durable_param_echo(&mut self, on: bool) {
        self.params.set_durable_echo(on);
    }

    /// Accepted PARAM_SETs so far (a save taken now covers them all).
    pub fn params_generation(&self) -> u64 {
        self.params.generation()
    }

    /// The registry as of `generation` was saved, or not (`Err(why)`): the PARAM_VALUE
    /// echoes it covers (and a CRITICAL STATUSTEXT on failure), to send now.
    pub fn params_saved(
        &mut self,
        reg: &ParamRegistry,
        generation: u64,
        result: Result<(), &str>,
    ) -> std::vec::Drain<'_, (Destination, GcsOutbound)> {
        self.out.clear();
        let out = &mut self.out;
        self.params
            .saved(reg, generation, result, |d, m| out.push((d, m)));
        self.out.drain(..)
    }

    /// The simulated battery.
    pub fn battery(&self) -> &Battery {
        &self.battery
    }

    /// The battery, to take the simulator's readings.
    pub fn battery_mut(&mut self) -> &mut Battery {
        &mut self.battery
    }

    /// The stream scheduler (intervals).
    pub fn streams(&self) -> &Streams {
        &self.streams
    }

    /// Malformed frames counted by the codec (SYS_STATUS.errors_comm).
    pub fn set_comm_errors(&mut self, n: u32) {
        self.comm_errors = n;
    }

    /// Queue a STATUSTEXT to everyone (commander, navigator, failsafes).
    pub fn push_status(&mut self, t: StatusText) {
        self.pending
            .push((Destination::All, GcsOutbound::StatusText(t)));
    }

    /// Queue MISSION_ITEM_REACHED.
    pub fn item_reached(&mut self, seq: u16) {
        self.pending
            .push((Destination::All, GcsOutbound::MissionItemReached { seq }));
    }

    /// Queue the mission protocol's replies (e.g. from `MissionProtocol::poll`).
    pub fn forward_mission(&mut self, replies: &MissionReplies) {
        for r in replies.iter() {
            self.pending.push(mission_reply(r));
        }
    }

    fn ours(&self, target: Option<(u8, u8)>) -> bool {
        match target {
            None => true,
            Some((s, c)) => (s == 0 || s == self.system_id) && (c == 0 || c == self.component_id),
        }
    }

    /// Handle one inbound message; returns what to send now.
    pub fn on_message<C: VehicleContext + ?Sized>(
        &mut self,
        now_s: f64,
        frame: &InboundFrame,
        ctx: &mut C,
    ) -> std::vec::Drain<'_, (Destination, GcsOutbound)> {
        self.out.clear();
        let from = frame.from;
        let own = from.system == self.system_id && from.component == self.component_id;
        if own || !self.ours(frame.target) {
            return self.out.drain(..);
        }
        let link_now = self.link_clock_s(now_s);
        if link_now.is_finite() {
            self.gcs_last_seen_s = Some(link_now);
        }
        let out = &mut self.out;
        match frame.msg {
            GcsInbound::Heartbeat { .. } | GcsInbound::Other { .. } => {}
            GcsInbound::ParamRequestList => self.params.request_list(sim_us(now_s), from),
            GcsInbound::ParamRequestRead { name, index } => {
                self.params
                    .read(ctx.registry(), from, &name, index, |d, m| out.push((d, m)))
            }
            GcsInbound::ParamSet {
                name,
                value,
                param_type,
            } => self
                .params
                .set(ctx, &name, value, param_type, |d, m| out.push((d, m))),
            GcsInbound::Command(cmd) => self.command(now_s, from, &cmd, ctx),
            GcsInbound::SetMode {
                base_mode,
                custom_mode,
            } => {
                let main = ((custom_mode >> 16) & 0xff) as f32;
                let sub = ((custom_mode >> 24) & 0xff) as f32;
                let mut cmd = Command::long(
                    mav_cmd::DO_SET_MODE,
                    [f32::from(base_mode), main, sub, 0.0, 0.0, 0.0, 0.0],
                );
                cmd.source_system = from.system;
                cmd.source_component = from.component;
                if let Some(t) = ctx.handle_command(now_s, &cmd).text() {
                    out.push((Destination::All, GcsOutbound::StatusText(*t)));
                }
            }
            GcsInbound::Mission(m) => {
                // The mission protocol's retries and timeouts count the link clock.
                let replies = ctx.handle_mission(link_now, from, &m);
                for r in replies.iter() {
                    out.push(mission_reply(r));
                }
            }
            GcsInbound::SetPositionTarget { frame, setpoint } => {
                if frame == OFFBOARD_FRAME_LOCAL_NED {
                    ctx.handle_offboard(now_s, setpoint);
                }
            }
            GcsInbound::Timesync { tc1, ts1 } => {
                if tc1 == 0 {
                    out.push((
                        Destination::Peer(from),
                        GcsOutbound::Timesync {
                            tc1: sim_us(now_s).saturating_mul(1000),
                            ts1,
                        },
                    ));
                }
            }
        }
        self.out.drain(..)
    }

    fn ack(&mut self, from: PeerId, command: u16, result: u8) {
        self.out.push((
            Destination::Peer(from),
            GcsOutbound::CommandAck {
                command,
                result,
                target_system: from.system,
                target_component: from.component,
            },
        ));
    }

    fn command<C: VehicleContext + ?Sized>(
        &mut self,
        now_s: f64,
        from: PeerId,
        cmd: &Command,
        ctx: &mut C,
    ) {
        let deny = |s: &mut Self, why: core::fmt::Arguments<'_>| {
            s.out.push((
                Destination::All,
                GcsOutbound::StatusText(StatusText::fmt(severity::WARNING, why)),
            ));
            mav_result::DENIED
        };
        let result = match cmd.command {
            mav_cmd::SET_MESSAGE_INTERVAL => match msg_id_param(cmd.param(1)) {
                Some(id) => match self.streams.set_interval(id, cmd.param(2)) {
                    Ok(()) => mav_result::ACCEPTED,
                    Err(e) => deny(self, format_args!("Set interval {id}: {e}")),
                },
                None => deny(self, format_args!("Set interval: bad message id")),
            },
            CMD_GET_MESSAGE_INTERVAL => match msg_id_param(cmd.param(1)) {
                Some(id) => {
                    let interval_us = self.streams.interval_us(id).unwrap_or(0);
                    self.out.push((
                        Destination::Peer(from),
                        GcsOutbound::MessageInterval {
                            message_id: id.min(u32::from(u16::MAX)) as u16,
                            interval_us,
                        },
                    ));
                    mav_result::ACCEPTED
                }
                None => mav_result::DENIED,
            },
            mav_cmd::REQUEST_MESSAGE => match msg_id_param(cmd.param(1)) {
                Some(id) => match self.streams.request_once(id) {
                    Ok(()) => mav_result::ACCEPTED,
                    Err(e) => deny(self, format_args!("Request message: {e}")),
                },
                None => deny(self, format_args!("Request message: bad message id")),
            },
            mav_cmd::REQUEST_AUTOPILOT_CAPABILITIES => {
                if cmd.param(1) == 1.0 {
                    let _ = self.streams.request_once(msg_id::AUTOPILOT_VERSION);
                }
                mav_result::ACCEPTED
            }
            mav_cmd::GET_HOME_POSITION => {
                let _ = self.streams.request_once(msg_id::HOME_POSITION);
                mav_result::ACCEPTED
            }
            _ => match ctx.handle_command(now_s, cmd) {
                CommandOutcome::Ack { result, text } => {
                    if let Some(t) = text {
                        self.out
                            .push((Destination::All, GcsOutbound::StatusText(t)));
                    }
                    result
                }
                CommandOutcome::Delegate => mav_result::UNSUPPORTED,
            },
        };
        self.ack(from, cmd.command, result);
    }

    /// Once per control tick: due telemetry, queued messages, parameter list pacing; the
    /// stand-in battery drains over the time since the last tick.
    pub fn poll(
        &mut self,
        now_s: f64,
        snap: &VehicleSnapshot,
        reg: &ParamRegistry,
    ) -> std::vec::Drain<'_, (Destination, GcsOutbound)> {
        if let Some(last) = self.last_poll_s {
            let dt = now_s - last;
            if dt > 0.0 && dt < 1.0 {
                self.battery.step(dt, &snap.rotor_thrust_n);
            }
        }
        if now_s.is_finite() {
            self.last_poll_s = Some(now_s);
        }
        self.poll_idle(now_s, snap, reg)
    }

    /// [`Self::poll`] between control ticks (the simulator stalled; `now_s` is the shell's
    /// extrapolated clock): telemetry only, the battery model does not move.
    pub fn poll_idle(
        &mut self,
        now_s: f64,
        snap: &VehicleSnapshot,
        reg: &ParamRegistry,
    ) -> std::vec::Drain<'_, (Destination, GcsOutbound)> {
        self.out.clear();
        let now_us = sim_us(now_s);
        self.out.append(&mut self.pending);
        let mut home_sent = false;
        if snap.home_m != self.last_home {
            self.last_home = snap.home_m;
            if let Some(h) = identity::home_position(snap, &self.telem.origin) {
                self.out.push((Destination::All, h));
                home_sent = true;
            }
        }
        let out = &mut self.out;
        self.params.poll(now_us, reg, |d, m| out.push((d, m)));
        let mut ids = [0u32; 32];
        let mut n = 0;
        self.streams.due(now_us, |id| {
            if n < ids.len() {
                ids[n] = id;
                n += 1;
            }
        });
        for &id in &ids[..n] {
            // A home change was just announced: no second copy from the stream.
            if !(home_sent && id == msg_id::HOME_POSITION) {
                self.emit(id, snap);
            }
        }
        self.out.drain(..)
    }

    fn emit(&mut self, id: u32, s: &VehicleSnapshot) {
        let t = &self.telem;
        let all = Destination::All;
        let m = match id {
            msg_id::HEARTBEAT => identity::heartbeat(s),
            msg_id::SYS_STATUS => identity::sys_status(s, &self.battery, self.comm_errors),
            msg_id::EXTENDED_SYS_STATE => identity::extended_sys_state(s),
            msg_id::HOME_POSITION => match identity::home_position(s, &t.origin) {
                Some(m) => m,
                None => return,
            },
            msg_id::AUTOPILOT_VERSION => identity::autopilot_version(self.system_id),
            // The estimate's messages only while there is one (see
            // `TelemetryBuilder::estimate_reportable`).
            msg_id::ATTITUDE
            | msg_id::ATTITUDE_QUATERNION
            | msg_id::LOCAL_POSITION_NED
            | msg_id::GLOBAL_POSITION_INT
                if !TelemetryBuilder::estimate_reportable(s) =>
            {
                return
            }
            msg_id::ATTITUDE => t.attitude(s),
            msg_id::ATTITUDE_QUATERNION => t.attitude_quaternion(s),
            msg_id::LOCAL_POSITION_NED => t.local_position(s),
            msg_id::POSITION_TARGET_LOCAL_NED => match t.position_target(s) {
                Some(m) => m,
                None => return,
            },
            msg_id::ATTITUDE_TARGET => match t.attitude_target(s) {
                Some(m) => m,
                None => return,
            },
            msg_id::ESTIMATOR_STATUS => match t.estimator_status(s) {
                Some(m) => m,
                None => return,
            },
            msg_id::GLOBAL_POSITION_INT => t.global_position(s),
            msg_id::GPS_RAW_INT => t.gps_raw(s),
            msg_id::VFR_HUD => t.vfr_hud(s),
            msg_id::SERVO_OUTPUT_RAW => t.servo_output(s),
            msg_id::BATTERY_STATUS => {
                let b = &self.battery;
                GcsOutbound::BatteryStatus(super::messages::BatteryStatus {
                    voltage_mv: (b.voltage_v() * 1e3).round().clamp(0.0, 65534.0) as u16,
                    current_ca: (b.current_a() * 100.0).round().clamp(0.0, 32767.0) as i16,
                    consumed_mah: b.consumed_mah().round().clamp(0.0, 2e9) as i32,
                    energy_hj: (b.energy_j() / 100.0).round().clamp(0.0, 2e9) as i32,
                    remaining_pct: b.remaining_pct().round().clamp(0.0, 100.0) as i8,
                })
            }
            msg_id::SYSTEM_TIME => GcsOutbound::SystemTime {
                time_unix_usec: s.unix_time_us,
                time_boot_ms: boot_ms(s.time_s),
            },
            msg_id::MISSION_CURRENT => GcsOutbound::MissionCurrent {
                seq: s.mission_seq,
                total: s.mission_total,
                mission_state: s.mission_state,
            },
            msg_id::NAMED_VALUE_FLOAT => {
                let out = &mut self.out;
                t.slung_named_values(s, |m| out.push((all, m)));
                return;
            }
            msg_id::DEBUG_VECT => {
                let out = &mut self.out;
                t.slung_debug_vects(s, |m| out.push((all, m)));
                return;
            }
            _ => return,
        };
        self.out.push((all, m));
    }
}

/// Map one mission-protocol reply to a message and its destination.
fn mission_reply(r: &MissionReply) -> (Destination, GcsOutbound) {
    let to = |p: &PeerId| (p.system, p.component);
    match *r {
        MissionReply::RequestInt {
            peer,
            seq,
            mission_type,
        } => (
            Destination::Peer(peer),
            GcsOutbound::MissionRequestInt {
                seq,
                mission_type,
                target: to(&peer),
            },
        ),
        MissionReply::Count {
            peer,
            count,
            mission_type,
        } => (
            Destination::Peer(peer),
            GcsOutbound::MissionCount {
                count,
                mission_type,
                target: to(&peer),
            },
        ),
        MissionReply::Item { peer, item } => (
            Destination::Peer(peer),
            GcsOutbound::MissionItemInt {
                item,
                target: to(&peer),
            },
        ),
        MissionReply::Ack {
            peer,
            result,
            mission_type,
        } => (
            Destination::Peer(peer),
            GcsOutbound::MissionAck {
                result,
                mission_type,
                target: to(&peer),
            },
        ),
        MissionReply::Current { seq, total } => (
            Destination::All,
            GcsOutbound::MissionCurrent {
                seq,
                total,
                mission_state: 0,
            },
        ),
        MissionReply::Status(t) => (Destination::All, GcsOutbound::StatusText(t)),
    }
}
