//! # ArduPilot's SITL JSON interface: lockstep on the frame count, as a pure state machine
//!
//! Input: each datagram received on the JSON port with its source address. Output: a
//! [`PacketOutcome`] telling the shell (`crate::protocol::ardupilot_shell`) to (re)start the
//! plant, step it some physics steps, answer without stepping, or drop the datagram; and the
//! rotor commands (plant numbering) from the packet's PWM. No sockets, clocks or logging.
//!
//! ArduPilot is the client (`JSON::update` in `libraries/SITL/SIM_JSON.cpp`): each of its
//! frames sends one servo packet to port 9002 and blocks until a state line comes back,
//! resending the *same* packet (same `frame_count`) after ~1 s without one; its
//! `frame_counter` advances only when a state is received and starts at 0 when ArduPilot
//! starts. The physics "should reply to the IP and port the messages were received from"
//! (`examples/JSON/readme.md`). Hence, per datagram:
//!
//! | datagram | outcome |
//! |---|---|
//! | not a servo packet | [`PacketOutcome::Malformed`]: dropped, counted, not answered |
//! | the first ever, any count | [`PacketOutcome::Start`]: its sender is the peer |
//! | from another address, count ≤ 1 | [`PacketOutcome::Start`]: a restarted ArduPilot (new socket, new port, count back to 0/1) becomes the peer; the plant restarts |
//! | from another address, count > 1 | [`PacketOutcome::Foreign`]: a second ArduPilot on the same port, dropped |
//! | peer, count = last + n, n ≥ 1 | [`PacketOutcome::Step`]: the new frame, stepped once (n > 1 is counted as a gap) |
//! | peer, count = last | [`PacketOutcome::Repeat`]: ArduPilot did not get our answer; answered again, **not** stepped again |
//! | peer, count < last, count ≤ 1 | [`PacketOutcome::Start`]: ArduPilot restarted on the same port |
//! | peer, count < last, count > 1 | [`PacketOutcome::Stale`]: out of order, dropped |
//!
//! **Time.** ArduPilot's clock follows our `timestamp` (it adds the difference between
//! successive timestamps), and it adapts its frame rate to those steps, so the physics rate
//! is ours to choose: at each start the plant's physics rate is the smallest multiple of the
//! packet's `frame_rate` not below the configured rate ([`physics_rate_for`]: 1200 Hz for
//! ArduCopter's default SIM_RATE_HZ 1200, 1200 Hz for 400, 1000 Hz for 50), and every frame
//! steps exactly physics/frame steps. If ArduPilot changes its frame rate during a run
//! (`SIM_RATE_HZ` set live), frames step the accumulated time rounded to whole physics steps,
//! at least one (counted `rate_changes`); the next start matches the new rate again.

use std::net::SocketAddr;

use super::airframe::MotorMap;
use super::ardupilot_servo::{decode_servo_packet, motor_commands, ServoPacket, ServoPacketError};
use crate::params::{PHYSICS_RATE_MAX_HZ, PHYSICS_RATE_MIN_HZ};

/// Frame counts at or below this, after a higher one or from a new address, mean a
/// (re)started ArduPilot (its `frame_counter` starts at 0; 1 once the first state arrived).
pub const RESTART_FRAME_COUNT_MAX: u32 = 1;

/// What the shell does with a datagram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PacketOutcome {
    /// (Re)start: rebuild the plant at `physics_rate_hz` (t = 0), answer with its state
    /// without stepping.
    Start {
        /// The plant's physics rate for this run, Hz.
        physics_rate_hz: f64,
    },
    /// Step the plant `steps` physics steps with [`ArduPilotSession::command`], then answer.
    Step {
        /// Physics steps (≥ 1).
        steps: u32,
    },
    /// Answer with the current state, no step.
    Repeat,
    /// An out-of-order count: drop.
    Stale,
    /// Another sender: drop.
    Foreign,
    /// Not a servo packet (or a frame rate the physics cannot take): drop.
    Malformed(ServoPacketError),
}

/// Counters (for the `counters:` log line and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ArduPilotCounters {
    /// Datagrams received.
    pub packets: u64,
    /// (Re)starts.
    pub starts: u64,
    /// Frames stepped.
    pub frames: u64,
    /// Repeated frame counts answered without stepping.
    pub repeats: u64,
    /// Frame counts that skipped ahead (stepped once).
    pub gaps: u64,
    /// Out-of-order counts dropped.
    pub stale: u64,
    /// Datagrams from another sender dropped.
    pub foreign: u64,
    /// Datagrams that are not servo packets.
    pub malformed: u64,
    /// Frame-rate changes during a run.
    pub rate_changes: u64,
}

/// The smallest multiple of `frame_rate_hz` not below `configured_hz`, within the plant's
/// accepted physics rates; `None` when even one physics step per frame is too fast.
pub fn physics_rate_for(frame_rate_hz: u16, configured_hz: f64) -> Option<f64> {
    let f = f64::from(frame_rate_hz);
    if f <= 0.0 || f > PHYSICS_RATE_MAX_HZ {
        return None;
    }
    let n = (configured_hz.max(PHYSICS_RATE_MIN_HZ) / f).ceil().max(1.0);
    let rate = n * f;
    (rate <= PHYSICS_RATE_MAX_HZ).then_some(rate).or(Some(f))
}

/// One ArduPilot peer (module docs).
#[derive(Debug, Clone)]
pub struct ArduPilotSession {
    configured_physics_hz: f64,
    motor_map: MotorMap,
    peer: Option<SocketAddr>,
    last_count: u32,
    frame_rate_hz: u16,
    physics_rate_hz: f64,
    /// Physics steps the frames so far asked for (fractional after a rate change).
    target_steps: f64,
    /// Physics steps done since the start.
    done_steps: u64,
    command: [f64; 4],
    counters: ArduPilotCounters,
}

impl ArduPilotSession {
    /// A session with no peer; `configured_physics_hz` is the plant configuration's rate.
    pub fn new(configured_physics_hz: f64, motor_map: MotorMap) -> Self {
        Self {
            configured_physics_hz,
            motor_map,
            peer: None,
            last_count: 0,
            frame_rate_hz: 0,
            physics_rate_hz: configured_physics_hz,
            target_steps: 0.0,
            done_steps: 0,
            command: [0.0; 4],
            counters: ArduPilotCounters::default(),
        }
    }

    /// The peer's address (where answers go).
    pub fn peer(&self) -> Option<SocketAddr> {
        self.peer
    }

    /// The plant's rotor commands from the latest packet taken (0..1).
    pub fn command(&self) -> [f64; 4] {
        self.command
    }

    /// The physics rate of the current run, Hz.
    pub fn physics_rate_hz(&self) -> f64 {
        self.physics_rate_hz
    }

    /// ArduPilot's frame rate from the latest packet taken, Hz.
    pub fn frame_rate_hz(&self) -> u16 {
        self.frame_rate_hz
    }

    /// The frame count of the latest packet taken.
    pub fn last_frame_count(&self) -> u32 {
        self.last_count
    }

    /// Counters so far.
    pub fn counters(&self) -> &ArduPilotCounters {
        &self.counters
    }

    fn take(&mut self, p: &ServoPacket) {
        self.last_count = p.frame_count;
        self.command = self.motor_map.plant_commands(motor_commands(p));
    }

    fn start(&mut self, p: &ServoPacket, src: SocketAddr) -> PacketOutcome {
        let Some(rate) = physics_rate_for(p.frame_rate_hz, self.configured_physics_hz) else {
            self.counters.malformed += 1;
            return PacketOutcome::Malformed(ServoPacketError::FrameRate);
        };
        self.peer = Some(src);
        self.frame_rate_hz = p.frame_rate_hz;
        self.physics_rate_hz = rate;
        self.target_steps = 0.0;
        self.done_steps = 0;
        self.counters.starts += 1;
        self.take(p);
        PacketOutcome::Start {
            physics_rate_hz: rate,
        }
    }

    fn step(&mut self, p: &ServoPacket) -> PacketOutcome {
        if p.frame_count > self.last_count.saturating_add(1) {
            self.counters.gaps += 1;
        }
        if p.frame_rate_hz != self.frame_rate_hz {
            self.counters.rate_changes += 1;
            self.frame_rate_hz = p.frame_rate_hz;
        }
        self.target_steps += self.physics_rate_hz / f64::from(self.frame_rate_hz);
        let due = self.target_steps.round() as i128 - i128::from(self.done_steps);
        let steps = due.clamp(1, i128::from(u32::MAX)) as u32;
        self.done_steps += u64::from(steps);
        self.counters.frames += 1;
        self.take(p);
        PacketOutcome::Step { steps }
    }

    /// Take one datagram from `src`.
    pub fn on_datagram(&mut self, bytes: &[u8], src: SocketAddr) -> PacketOutcome {
        self.counters.packets += 1;
        let p = match decode_servo_packet(bytes) {
            Ok(p) => p,
            Err(e) => {
                self.counters.malformed += 1;
                return PacketOutcome::Malformed(e);
            }
        };
        let Some(peer) = self.peer else {
            return self.start(&p, src);
        };
        let count = p.frame_count;
        if src != peer {
            if count <= RESTART_FRAME_COUNT_MAX {
                return self.start(&p, src);
            }
            self.counters.foreign += 1;
            return PacketOutcome::Foreign;
        }
        if count == self.last_count {
            self.counters.repeats += 1;
            self.take(&p);
            PacketOutcome::Repeat
        } else if count > self.last_count {
            self.step(&p)
        } else if count <= RESTART_FRAME_COUNT_MAX {
            self.start(&p, src)
        } else {
            self.counters.stale += 1;
            PacketOutcome::Stale
        }
    }
}
