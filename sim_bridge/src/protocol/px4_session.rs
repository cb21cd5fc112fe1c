//! # PX4's simulator interface: one PX4 connection as a pure state machine
//!
//! Inputs: PX4's decoded messages ([`hil_wire::Px4Message`]) and the wall-clock time passed
//! in (µs, any origin). Outputs: [`Px4Action`]s for the shell (step the plant and send frame
//! k, or wait), the rotor commands to apply (plant numbering, 0..1), COMMAND_ACKs to send,
//! and whether `HIL_STATE_QUATERNION` is due. No sockets, clocks or logging
//! (`crate::protocol::px4_shell` owns those). Everything follows PX4-Autopilot
//! `src/modules/simulation/simulator_mavlink/SimulatorMavlink.cpp` (what PX4 expects) and
//! PX4-SITL_gazebo-classic `src/gazebo_mavlink_interface.cpp` / `mavlink_interface.cpp`
//! (what its reference simulator does):
//!
//! 1. **Start.** PX4 connects (TCP) and sends HEARTBEAT first (`send_heartbeat`: "without
//!    this, we get stuck"): the session waits for it ([`Px4Phase::WaitingForHeartbeat`]),
//!    then sends frame 0 at once, `time_usec` 0 and HIL_SENSOR_UPDATED_RESET.
//! 2. **Boot** ([`Px4Phase::Booting`]). PX4 sets its clock only from HIL_SENSOR with id 0
//!    (`handle_message_hil_sensor`) and sends no actuator message until its mixer runs, so
//!    until the first `HIL_ACTUATOR_CONTROLS` frames go out paced on the wall clock at
//!    `boot_speed` × real time (as Gazebo, which waits for actuators only once
//!    `received_first_actuator_`), with zero thrust.
//! 3. **Lockstep** ([`Px4Phase::Lockstep`], the first actuator message has the lockstep flag).
//!    PX4 answers with `time_usec` = its clock = the `time_usec` of the last HIL_SENSOR it
//!    processed, so a message with `time_usec` ≥ the current frame's answers it: the first
//!    such message is accepted (its commands used for the next step) and releases frame
//!    k + 1; later ones for the same frame only refresh the commands (counted `duplicates`,
//!    never a second step); older ones are PX4's answers to earlier frames still in the
//!    pipe (counted `stale`, ignored: after the boot phase PX4 works through a backlog of
//!    frames). A frame not answered is not stepped: the plant waits (after `lost_after_us`
//!    without a message the session reports itself lost, keeps waiting and never resends:
//!    TCP delivers, and a repeated HIL_SENSOR would feed PX4's IMU a sample with dt = 0).
//!    With `max_speed = Some(s)` the lockstep is also held back to s × real time
//!    (`PX4_SIM_SPEED_FACTOR` in Gazebo); `None` runs as fast as PX4 answers.
//! 4. **Free running** ([`Px4Phase::FreeRunning`], actuators without the lockstep flag: a
//!    PX4 built without lockstep): frames paced at `max_speed` (1 if `None`) × real time,
//!    the newest commands held.
//!
//! **Commands.** Outputs 1..4 (`PWM_MAIN_FUNC1..4` = Motor 1..4 in the SITL airframes) are
//! the motor commands, 0..1 (`pwm_out_sim` scales motors to [0, 1]); the airframe's
//! [`MotorMap`] takes them to the plant's rotors; clamped to 0..1; a non-finite motor
//! command rejects the message (counted `rejected`). PX4 zeroes the controls while disarmed;
//! the session also applies zero thrust whenever `mode` lacks the armed flag.
//!
//! **HIL_STATE_QUATERNION.** Only on request: `MAV_CMD_SET_MESSAGE_INTERVAL` with param1 =
//! 115 (PX4's `request_hil_state_quaternion` asks for 5000 µs): param2 > 0 = that interval
//! (at most one per frame), 0 = every frame, −1 = stop; ACCEPTED. Any other value DENIED,
//! any other message id or command UNSUPPORTED. Each command is answered with a COMMAND_ACK
//! to its sender (PX4 ignores them; MAVLink's command protocol asks for them).

use hil_wire::constants::{HIL_STATE_QUATERNION_ID, MAV_CMD_SET_MESSAGE_INTERVAL};
use hil_wire::{CommandAck, OdometrySource, Px4Actuators, Px4Message, SensorFrame, SimCommand};

use super::airframe::MotorMap;

/// MAV_RESULT_ACCEPTED.
const MAV_RESULT_ACCEPTED: u8 = 0;
/// MAV_RESULT_DENIED.
const MAV_RESULT_DENIED: u8 = 2;
/// MAV_RESULT_UNSUPPORTED.
const MAV_RESULT_UNSUPPORTED: u8 = 3;
/// How far the paced modes may fall behind the wall clock before re-anchoring, µs.
const MAX_LAG_US: u64 = 100_000;
/// Poll interval while nothing is due, µs.
const IDLE_POLL_US: u64 = 100_000;

/// Timing of a PX4 session.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Px4SessionConfig {
    /// Simulated time per frame, µs (PX4 SITL expects 4000: `IMU_INTEG_RATE` 250 Hz).
    pub exchange_period_us: u64,
    /// Wall-clock speed of the boot phase, × real time (> 0).
    pub boot_speed: f64,
    /// Lockstep: `None` = as fast as PX4 answers, `Some(s)` = no faster than s × real time.
    /// Free running: the pace (`None` = real time).
    pub max_speed: Option<f64>,
    /// No message for this long → lost (reported, waits on), µs of wall time.
    pub lost_after_us: u64,
    /// PX4 motor k → plant rotor.
    pub motor_map: MotorMap,
}

/// Where the session is (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Px4Phase {
    /// Connected, no HEARTBEAT yet: nothing sent.
    WaitingForHeartbeat,
    /// Frames paced on the wall clock until PX4's first actuator message.
    Booting,
    /// One step per answered frame.
    Lockstep,
    /// PX4 without lockstep: paced frames, newest commands held.
    FreeRunning,
}

/// What the shell does next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Px4Action {
    /// Step the plant one exchange if `advance` (never for frame 0), sample the sensors and
    /// send frame `frame` at `time_usec`.
    SendFrame {
        /// Frame index (0 after the connection).
        frame: u64,
        /// Its `time_usec`.
        time_usec: u64,
        /// Step the plant first.
        advance: bool,
    },
    /// Nothing due before wall time `until_us` unless PX4 sends something.
    Wait {
        /// Wall time, µs.
        until_us: u64,
    },
}

/// What an actuator message meant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActuatorOutcome {
    /// The answer to the current frame (or, boot/free running, the newest commands).
    Accepted,
    /// Another answer to a frame already answered: commands refreshed, no step.
    Duplicate,
    /// An answer to an earlier frame: ignored.
    Stale,
    /// A non-finite motor command, or no frame sent yet: ignored.
    Rejected,
}

/// Counters of a session (for the `counters:` log line and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Px4Counters {
    /// Frames sent.
    pub frames_sent: u64,
    /// HEARTBEATs received.
    pub heartbeats: u64,
    /// Actuator messages accepted.
    pub accepted: u64,
    /// Repeated answers to an answered frame (commands refreshed, not stepped).
    pub duplicates: u64,
    /// Answers to earlier frames (ignored).
    pub stale: u64,
    /// Accepted answers whose `time_usec` was later than the frame's (PX4's clock ahead).
    pub clock_ahead: u64,
    /// Actuator messages rejected (non-finite motor command, before the first frame).
    pub rejected: u64,
    /// Commands received (each answered).
    pub commands: u64,
    /// Other valid messages (ignored).
    pub other: u64,
    /// Times the session went lost (no message for `lost_after_us`).
    pub lost_events: u64,
    /// HIL_STATE_QUATERNION messages due.
    pub ground_truth_sent: u64,
}

/// One PX4 connection (module docs).
#[derive(Debug, Clone)]
pub struct Px4Session {
    config: Px4SessionConfig,
    phase: Px4Phase,
    frame: Option<u64>,
    answered: bool,
    newest_applied: Option<u64>,
    last_heard_us: u64,
    anchor_wall_us: u64,
    anchor_frame: u64,
    command: [f64; 4],
    armed: bool,
    lost: bool,
    ground_truth_interval_us: Option<u64>,
    next_ground_truth_us: u64,
    counters: Px4Counters,
}

impl Px4Session {
    /// A session for a connection made at wall time `now_us`. A non-positive boot or
    /// maximum speed falls back to real time; a zero period is raised to 1 µs.
    pub fn new(mut config: Px4SessionConfig, now_us: u64) -> Self {
        if !(config.boot_speed.is_finite() && config.boot_speed > 0.0) {
            config.boot_speed = 1.0;
        }
        if let Some(s) = config.max_speed {
            if !(s.is_finite() && s > 0.0) {
                config.max_speed = None;
            }
        }
        config.exchange_period_us = config.exchange_period_us.max(1);
        Self {
            config,
            phase: Px4Phase::WaitingForHeartbeat,
            frame: None,
            answered: false,
            newest_applied: None,
            last_heard_us: now_us,
            anchor_wall_us: now_us,
            anchor_frame: 0,
            command: [0.0; 4],
            armed: false,
            lost: false,
            ground_truth_interval_us: None,
            next_ground_truth_us: 0,
            counters: Px4Counters::default(),
        }
    }

    /// The phase.
    pub fn phase(&self) -> Px4Phase {
        self.phase
    }

    /// Counters so far.
    pub fn counters(&self) -> &Px4Counters {
        &self.counters
    }

    /// Index of the frame last sent.
    pub fn current_frame(&self) -> Option<u64> {
        self.frame
    }

    /// True once the current frame has been answered (lockstep).
    pub fn current_frame_answered(&self) -> bool {
        self.frame.is_some() && self.answered
    }

    /// The plant's rotor commands to step with (0..1; zero while disarmed).
    pub fn command(&self) -> [f64; 4] {
        if self.armed {
            self.command
        } else {
            [0.0; 4]
        }
    }

    /// PX4's armed flag from its last accepted actuator message.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// True while PX4 has not been heard for `lost_after_us`.
    pub fn lost(&self) -> bool {
        self.lost
    }

    fn time_usec_of(&self, frame: u64) -> u64 {
        frame.saturating_mul(self.config.exchange_period_us)
    }

    /// Take a message from PX4 received at wall time `now_us`; returns the COMMAND_ACK to
    /// send for a command.
    pub fn on_message(&mut self, msg: &Px4Message, now_us: u64) -> Option<CommandAck> {
        self.last_heard_us = now_us;
        self.lost = false;
        match msg {
            Px4Message::Heartbeat { .. } => {
                self.counters.heartbeats += 1;
                if self.phase == Px4Phase::WaitingForHeartbeat {
                    self.phase = Px4Phase::Booting;
                    self.anchor_wall_us = now_us;
                    self.anchor_frame = 0;
                }
                None
            }
            Px4Message::Actuators { actuators, .. } => {
                self.on_actuators(actuators, now_us);
                None
            }
            Px4Message::Command { sender, command } => {
                self.counters.commands += 1;
                Some(self.on_command(command, *sender))
            }
            Px4Message::Other { .. } => {
                self.counters.other += 1;
                None
            }
        }
    }

    /// Take PX4's actuator message (see the module docs for what each outcome means).
    pub fn on_actuators(&mut self, a: &Px4Actuators, now_us: u64) -> ActuatorOutcome {
        self.last_heard_us = now_us;
        self.lost = false;
        let motors = [0, 1, 2, 3].map(|k| f64::from(a.controls[k]));
        let Some(k) = self.frame else {
            self.counters.rejected += 1;
            return ActuatorOutcome::Rejected;
        };
        if motors.iter().any(|c| !c.is_finite()) {
            self.counters.rejected += 1;
            return ActuatorOutcome::Rejected;
        }
        let plant = self
            .config
            .motor_map
            .plant_commands(motors.map(|c| c.clamp(0.0, 1.0)));
        if self.phase == Px4Phase::Booting {
            // The first actuator message decides how the rest of the session is paced.
            self.phase = if a.lockstep {
                Px4Phase::Lockstep
            } else {
                Px4Phase::FreeRunning
            };
            self.anchor_wall_us = now_us;
            self.anchor_frame = k;
        }
        let current = self.time_usec_of(k);
        let outcome = match self.phase {
            Px4Phase::Lockstep if a.time_usec >= current => {
                if self.answered {
                    self.counters.duplicates += 1;
                    ActuatorOutcome::Duplicate
                } else {
                    self.answered = true;
                    self.counters.accepted += 1;
                    if a.time_usec > current {
                        self.counters.clock_ahead += 1;
                    }
                    ActuatorOutcome::Accepted
                }
            }
            Px4Phase::FreeRunning if self.newest_applied.is_none_or(|t| a.time_usec >= t) => {
                self.counters.accepted += 1;
                ActuatorOutcome::Accepted
            }
            _ => {
                self.counters.stale += 1;
                ActuatorOutcome::Stale
            }
        };
        if matches!(
            outcome,
            ActuatorOutcome::Accepted | ActuatorOutcome::Duplicate
        ) {
            self.command = plant;
            self.armed = a.armed;
            self.newest_applied = Some(a.time_usec);
        }
        outcome
    }

    fn on_command(&mut self, c: &SimCommand, sender: (u8, u8)) -> CommandAck {
        let result = if c.command != MAV_CMD_SET_MESSAGE_INTERVAL
            || c.params[0] != HIL_STATE_QUATERNION_ID as f32
        {
            MAV_RESULT_UNSUPPORTED
        } else {
            let interval = c.params[1];
            if interval == -1.0 {
                self.ground_truth_interval_us = None;
                MAV_RESULT_ACCEPTED
            } else if interval == 0.0 {
                self.ground_truth_interval_us = Some(self.config.exchange_period_us);
                MAV_RESULT_ACCEPTED
            } else if interval.is_finite() && interval > 0.0 {
                self.ground_truth_interval_us = Some(f64::from(interval).round() as u64);
                MAV_RESULT_ACCEPTED
            } else {
                MAV_RESULT_DENIED
            }
        };
        CommandAck {
            command: c.command,
            result,
            target_system: sender.0,
            target_component: sender.1,
        }
    }

    /// Whether HIL_STATE_QUATERNION goes with the frame at `time_usec` (call once per frame
    /// sent).
    pub fn ground_truth_due(&mut self, time_usec: u64) -> bool {
        let Some(interval) = self.ground_truth_interval_us else {
            return false;
        };
        if time_usec < self.next_ground_truth_us {
            return false;
        }
        self.next_ground_truth_us = time_usec.saturating_add(interval);
        self.counters.ground_truth_sent += 1;
        true
    }

    fn send_next(&mut self) -> Px4Action {
        let (next, advance) = match self.frame {
            None => (0, false),
            Some(k) => (k + 1, true),
        };
        self.frame = Some(next);
        self.answered = false;
        self.counters.frames_sent += 1;
        Px4Action::SendFrame {
            frame: next,
            time_usec: self.time_usec_of(next),
            advance,
        }
    }

    /// Wall time frame `frame` is due at `speed` × real time.
    fn due_us(&self, frame: u64, speed: f64) -> u64 {
        let n = frame.saturating_sub(self.anchor_frame) as f64;
        self.anchor_wall_us + (n * self.config.exchange_period_us as f64 / speed) as u64
    }

    /// Send the next frame when it is due at `speed`, re-anchoring when far behind.
    fn paced(&mut self, now_us: u64, speed: f64) -> Px4Action {
        let next = self.frame.map_or(0, |k| k + 1);
        let due = self.due_us(next, speed);
        if now_us < due {
            return Px4Action::Wait { until_us: due };
        }
        if now_us - due > MAX_LAG_US {
            self.anchor_wall_us = now_us;
            self.anchor_frame = next;
        }
        self.send_next()
    }

    /// What to do at wall time `now_us` (call after every action and every message).
    pub fn poll(&mut self, now_us: u64) -> Px4Action {
        match self.phase {
            Px4Phase::WaitingForHeartbeat => Px4Action::Wait {
                until_us: now_us.saturating_add(IDLE_POLL_US),
            },
            Px4Phase::Booting => {
                let speed = self.config.boot_speed;
                self.paced(now_us, speed)
            }
            Px4Phase::FreeRunning => {
                let speed = self.config.max_speed.unwrap_or(1.0);
                self.paced(now_us, speed)
            }
            Px4Phase::Lockstep => {
                if self.answered {
                    return match self.config.max_speed {
                        None => self.send_next(),
                        Some(s) => self.paced(now_us, s),
                    };
                }
                let lost_at = self.last_heard_us.saturating_add(self.config.lost_after_us);
                if now_us >= lost_at {
                    if !self.lost {
                        self.lost = true;
                        self.counters.lost_events += 1;
                    }
                    return Px4Action::Wait {
                        until_us: now_us.saturating_add(IDLE_POLL_US),
                    };
                }
                Px4Action::Wait { until_us: lost_at }
            }
        }
    }
}

/// What PX4 is sent of a sensor frame: HIL_SENSOR (IMU, mag, baro), HIL_GPS, and a
/// motion-capture ODOMETRY (PX4's `handle_message_odometry` routes MAV_ESTIMATOR_TYPE_MOCAP
/// to its mocap input). Not the exact-state ODOMETRY of `ideal` (PX4 would take it for
/// visual odometry: its ground truth is HIL_STATE_QUATERNION) and not DEBUG_VECT "SWING"
/// (PX4 has no use for it: the payload goes to `--payload-telemetry`).
pub fn px4_sensor_frame(mut frame: SensorFrame) -> SensorFrame {
    frame.swing = None;
    if frame
        .odometry
        .is_some_and(|o| o.source != OdometrySource::Mocap)
    {
        frame.odometry = None;
    }
    frame
}
