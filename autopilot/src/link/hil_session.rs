//! # One HIL session: sensor frame in, actuator frame out (pure)
//!
//! Input per call: a decoded [`SensorFrame`] (paper frames, `time_usec` = simulation clock).
//! Output: the [`ActuatorFrame`] to send back (normalised rotor commands 0..1, armed flag,
//! the answered frame's `time_usec`). Wraps the control core ([`FlightControl`]) with the
//! simulator-clock rules of [`super::hil_sync`]: the core ticks exactly once per new frame
//! (`time_s = time_usec · 1e-6`); a repeated frame gets the same answer again; a restarted
//! simulator (a confirmed new timeline, see `hil_sync`) gets a fresh core; reordered or absurd
//! frames are dropped (`FrameAction::Drop`), not answered, so a rerun from the same seed
//! repeats the same flight.
//!
//! Setpoint source, until a commander exists ([`SetpointSource`]):
//! - `None`: disarmed, rotor commands 0 (the vehicle stays where the simulator put it);
//! - `HoldAtStart`: armed from the first frame, holding the first measured position and yaw
//!   (`--hold-at-start`);
//! - `Profile`: armed from the first frame, tracking a scenario's `[setpoint]` profile
//!   sampled on the simulation clock (what the in-process runner does).
//!
//! Until the first state measurement arrives, the answer is zero thrust, disarmed. The state
//! is held between ODOMETRY messages (a pose without velocity and rates is not a state this
//! core can fly on: it needs the estimator). No clock, no I/O, no allocation per frame.

use super::hil_sync::{FrameAction, FrameSync, SyncCounters};
use crate::params::ControlConfig;
use crate::profile::SetpointProfile;
use crate::scheduler::{ControlInput, ControlOutput, FlightControl, FlightControlError};
use crate::types::{ImuSample, PositionSetpoint, SwingMeasurement, VehicleState};
use hil_wire::{ActuatorFrame, SensorFrame};

/// Where the setpoint comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SetpointSource {
    /// Disarmed: no setpoint, zero commands.
    None,
    /// Arm on the first frame and hold the first measured position and yaw.
    HoldAtStart,
    /// Arm on the first frame and track this profile on the simulation clock.
    Profile(SetpointProfile),
}

/// Counters of the session.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SessionCounters {
    /// Frame-clock counters (stepped, repeats, resets, skipped).
    pub sync: SyncCounters,
    /// Control ticks run (armed frames with a state).
    pub ticks: u64,
    /// Ticks whose output was flagged as a fault by the core (zero thrust sent).
    pub faults: u64,
}

/// The autopilot's side of a HIL run.
#[derive(Debug, Clone)]
pub struct HilSession {
    config: ControlConfig,
    control: FlightControl,
    sync: FrameSync,
    source: SetpointSource,
    hold: Option<PositionSetpoint>,
    state: Option<VehicleState>,
    last_reply: ActuatorFrame,
    last_output: Option<ControlOutput>,
    ticks: u64,
    faults: u64,
}

impl HilSession {
    /// A session flying `config` with setpoints from `source`.
    pub fn new(config: &ControlConfig, source: SetpointSource) -> Result<Self, FlightControlError> {
        let control = FlightControl::new(config)?;
        let period_us = (control.nominal_period_s() * 1e6).round().max(1.0) as u64;
        Ok(Self {
            config: *config,
            control,
            sync: FrameSync::new(period_us),
            source,
            hold: None,
            state: None,
            last_reply: ActuatorFrame::default(),
            last_output: None,
            ticks: 0,
            faults: 0,
        })
    }

    /// Counters so far.
    pub fn counters(&self) -> SessionCounters {
        SessionCounters {
            sync: *self.sync.counters(),
            ticks: self.ticks,
            faults: self.faults,
        }
    }

    /// The control output of the last tick (telemetry), if any.
    pub fn last_output(&self) -> Option<&ControlOutput> {
        self.last_output.as_ref()
    }

    /// The last measured state, if any.
    pub fn state(&self) -> Option<&VehicleState> {
        self.state.as_ref()
    }

    /// The held position setpoint (`HoldAtStart`), once latched.
    pub fn hold_setpoint(&self) -> Option<&PositionSetpoint> {
        self.hold.as_ref()
    }

    /// The answer to `frame` and what was done with it.
    pub fn on_frame(&mut self, frame: &SensorFrame) -> (FrameAction, ActuatorFrame) {
        let action = self.sync.on_frame(frame.time_usec, frame.reset);
        match action {
            // A dropped frame gets no answer; the last one is returned for the caller's sake.
            FrameAction::Repeat | FrameAction::Drop(_) => return (action, self.last_reply),
            FrameAction::Start => self.restart(),
            FrameAction::Step { .. } => {}
        }
        if let Some(s) = frame
            .odometry
            .as_ref()
            .and_then(VehicleState::from_odometry)
        {
            self.state = Some(s);
        }
        let time_s = frame.time_usec as f64 * 1e-6;
        let mut reply = ActuatorFrame {
            time_usec: frame.time_usec,
            rotor_command: [0.0; 4],
            armed: false,
            lockstep: true,
        };
        if let (Some(state), Some(setpoint)) = (self.state, self.setpoint(time_s)) {
            let out = self.control.tick(&ControlInput {
                time_s,
                state,
                swing: frame.swing.map(SwingMeasurement::from),
                setpoint,
                imu: frame.imu.map(ImuSample::from),
            });
            self.ticks += 1;
            if out.telemetry.fault {
                self.faults += 1;
            }
            let finite = out.rotor_command.iter().all(|c| c.is_finite());
            reply.rotor_command = if finite {
                out.rotor_command.map(|c| c.clamp(0.0, 1.0))
            } else {
                [0.0; 4]
            };
            reply.armed = true;
            self.last_output = Some(out);
        }
        self.last_reply = reply;
        (action, reply)
    }

    fn restart(&mut self) {
        // A fresh core (not `reset`): a rerun then repeats the first run exactly.
        if let Ok(c) = FlightControl::new(&self.config) {
            self.control = c;
        }
        self.hold = None;
        self.state = None;
        self.last_output = None;
    }

    fn setpoint(&mut self, time_s: f64) -> Option<PositionSetpoint> {
        match self.source {
            SetpointSource::None => None,
            SetpointSource::Profile(p) => Some(p.sample(time_s)),
            SetpointSource::HoldAtStart => {
                let state = self.state?;
                Some(*self.hold.get_or_insert(PositionSetpoint {
                    position_m: state.position_m,
                    yaw_rad: state.euler_rad[2],
                    ..PositionSetpoint::default()
                }))
            }
        }
    }
}
