//! # Lockstep / real-time pacing of the HIL exchange (pure state machine)
//!
//! Decides, given the wall-clock time passed in (µs, monotonic, any origin) and the replies
//! seen, what the simulator shell does next: step the plant and send the next sensor frame,
//! resend the current frame, or wait. No sockets, clocks or logging here; the shell
//! (`main.rs`, [`crate::link::socket`]) turns [`Action`]s into I/O and [`LinkState`] changes
//! into log lines.
//!
//! Frame k carries `time_usec = k × exchange_period_us` (the frame counter, see the wire
//! protocol in [`crate::link`]). The autopilot answers frame k with an actuator frame that
//! carries the same `time_usec`.
//!
//! **Lockstep** ([`Pacing::Lockstep`], `--speed 0`): send frame k, wait for the reply for k.
//! A reply for an older frame is late or duplicated: counted and dropped. No reply within
//! `reply_timeout_us` → resend frame k unchanged (counted). No reply at all for
//! `lost_after_us` → [`LinkState::AutopilotLost`]: keep resending every
//! `lost_resend_interval_us` (never exit, never hang); the matching reply → `Running`.
//! The simulation clock does not advance without a reply, so runs are reproducible.
//!
//! **Real time** ([`Pacing::RealTime`], `--speed N`, N > 0): frame k is due at
//! `anchor + (k − k_anchor) × period / N` on the wall clock. The plant steps at that rate
//! whatever the autopilot does, holding the newest command it has (a reply for frame k that
//! arrives after frame k+1 went out is still applied if it is newer than the command in use);
//! a frame that got no reply before the next one is due is counted as `missed`. If the
//! simulator falls more than `max_lag_us` behind the wall clock it re-anchors (counted as an
//! overrun) instead of sending a burst. After `lost_after_us` without any reply it pauses the
//! clock in `AutopilotLost`, resending the current frame slowly, and re-anchors when the
//! autopilot answers again.
//!
//! **Paced lockstep** ([`Pacing::PacedLockstep`], `--speed N`, N > 0, the default there, as
//! PX4's lockstep SITL): lockstep, with frame k + 1 not sent before it is due on the wall
//! clock (as in real time). A late reply delays the next frame instead of letting the plant
//! run on a held command: a loaded machine slows the run below N × real time (re-anchoring
//! when more than `max_lag_us` behind, counted as an overrun) but never changes it. Resends
//! and the lost state as in lockstep.
//!
//! Before any autopilot has been heard ([`LinkState::WaitingForAutopilot`]) nothing is sent:
//! the autopilot speaks first (HEARTBEAT) so the shell knows where to send.

/// How the exchange is paced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// Wait for every reply (`--speed 0`): as fast as the two processes go.
    Lockstep,
    /// Step at `speed` × real time on the wall clock, holding the last command.
    RealTime {
        /// Wall-clock speed-up factor, > 0 (1 = real time).
        speed: f64,
    },
    /// Wait for every reply, and send no frame before it is due at `speed` × real time.
    PacedLockstep {
        /// Wall-clock speed-up factor, > 0 (1 = real time).
        speed: f64,
    },
}

impl Pacing {
    /// The wall-clock speed-up the exchange aims at (None: as fast as possible).
    pub fn speed(&self) -> Option<f64> {
        match *self {
            Self::Lockstep => None,
            Self::RealTime { speed } | Self::PacedLockstep { speed } => Some(speed),
        }
    }

    /// True when every frame waits for its reply (lockstep, paced or not).
    pub fn waits_for_replies(&self) -> bool {
        !matches!(self, Self::RealTime { .. })
    }
}

/// Timing of the exchange. Every field is in microseconds of wall clock unless it says
/// otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LockstepConfig {
    /// Simulated time per exchange, µs of simulation time. Default 4000 (250 Hz).
    pub exchange_period_us: u64,
    /// Pacing mode. Default lockstep.
    pub pacing: Pacing,
    /// Lockstep: resend the frame if no reply within this, µs. Default 20 000.
    pub reply_timeout_us: u64,
    /// No reply for this long → autopilot lost, µs. Default 1 000 000.
    pub lost_after_us: u64,
    /// Resend interval while the autopilot is lost, µs. Default 500 000.
    pub lost_resend_interval_us: u64,
    /// Real time: re-anchor the clock when this far behind, µs. Default 100 000.
    pub max_lag_us: u64,
}

impl Default for LockstepConfig {
    fn default() -> Self {
        Self {
            exchange_period_us: 4000,
            pacing: Pacing::Lockstep,
            reply_timeout_us: 20_000,
            lost_after_us: 1_000_000,
            lost_resend_interval_us: 500_000,
            max_lag_us: 100_000,
        }
    }
}

/// Link state as the simulator sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkState {
    /// No autopilot heard yet: nothing is sent.
    WaitingForAutopilot,
    /// Frames flow.
    Running,
    /// No reply for `lost_after_us`: resending slowly, clock paused.
    AutopilotLost,
}

/// What the shell must do now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Step the plant one exchange if `advance` (not for frame 0), sample the sensors and
    /// send frame `frame` (its `time_usec` given).
    SendFrame {
        frame: u64,
        time_usec: u64,
        advance: bool,
    },
    /// Send the current frame again, unchanged.
    Resend { frame: u64, time_usec: u64 },
    /// Nothing to do before wall time `until_us`, unless a datagram arrives.
    Wait { until_us: u64 },
}

/// What a reply from the autopilot means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplyOutcome {
    /// The reply to the current frame: use its command.
    Accepted,
    /// Real time only: a reply to an older frame that is still newer than the command in
    /// use: use its command.
    AcceptedLate,
    /// A reply already seen, or (lockstep) a reply to an older frame: drop it.
    Duplicate,
    /// A reply to a frame that was never sent (e.g. from before a simulator restart): drop.
    Unexpected,
}

/// Counters of the exchange, for logs and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LockstepCounters {
    /// New frames sent.
    pub frames_sent: u64,
    /// Frames sent again.
    pub resent: u64,
    /// Replies accepted (including late ones applied in real time).
    pub accepted: u64,
    /// Late replies applied in real time.
    pub late_applied: u64,
    /// Duplicate or late replies dropped.
    pub duplicates: u64,
    /// Replies for frames never sent.
    pub unexpected: u64,
    /// Real time: frames that got no reply before the next one was due.
    pub missed: u64,
    /// Times the link went to `AutopilotLost`.
    pub lost_events: u64,
    /// Real time: re-anchors because the simulator fell behind the wall clock.
    pub overruns: u64,
}

/// The pacing state machine. See the module docs.
#[derive(Debug, Clone)]
pub struct Lockstep {
    config: LockstepConfig,
    state: LinkState,
    /// Index of the frame last sent (None before frame 0).
    frame: Option<u64>,
    /// The reply for `frame` has arrived.
    replied: bool,
    /// `time_usec` of the newest command accepted.
    newest_applied: Option<u64>,
    /// Wall time of the last (re)send of `frame`.
    last_send_us: u64,
    /// Wall time of the last reply (or of first contact).
    last_heard_us: u64,
    /// Real time: wall time at which `anchor_frame` was due.
    anchor_wall_us: u64,
    anchor_frame: u64,
    /// Resend at the next poll (a new autopilot announced itself).
    resend_now: bool,
    counters: LockstepCounters,
}

impl Lockstep {
    /// A state machine waiting for the first autopilot contact. A non-positive or
    /// non-finite real-time speed falls back to lockstep; a zero period is raised to 1 µs.
    pub fn new(mut config: LockstepConfig) -> Self {
        if let Some(speed) = config.pacing.speed() {
            if !(speed.is_finite() && speed > 0.0) {
                config.pacing = Pacing::Lockstep;
            }
        }
        config.exchange_period_us = config.exchange_period_us.max(1);
        Self {
            config,
            state: LinkState::WaitingForAutopilot,
            frame: None,
            replied: false,
            newest_applied: None,
            last_send_us: 0,
            last_heard_us: 0,
            anchor_wall_us: 0,
            anchor_frame: 0,
            resend_now: false,
            counters: LockstepCounters::default(),
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &LockstepConfig {
        &self.config
    }

    /// Current link state.
    pub fn state(&self) -> LinkState {
        self.state
    }

    /// Counters so far.
    pub fn counters(&self) -> &LockstepCounters {
        &self.counters
    }

    /// Index of the frame last sent.
    pub fn current_frame(&self) -> Option<u64> {
        self.frame
    }

    /// True once the reply for the current frame has arrived.
    pub fn current_frame_answered(&self) -> bool {
        self.frame.is_some() && self.replied
    }

    /// `time_usec` of frame `k`.
    pub fn time_usec_of(&self, frame: u64) -> u64 {
        frame.saturating_mul(self.config.exchange_period_us)
    }

    /// The autopilot announced itself (HEARTBEAT or any valid message): start, or, when it
    /// is lost, resend at once instead of waiting for the slow resend timer.
    pub fn on_autopilot_heard(&mut self, now_us: u64) {
        match self.state {
            LinkState::WaitingForAutopilot => {
                self.state = LinkState::Running;
                self.last_heard_us = now_us;
            }
            LinkState::AutopilotLost => self.resend_now = true,
            LinkState::Running => {}
        }
    }

    /// Wall time at which real-time frame `frame` is due.
    fn due_us(&self, frame: u64, speed: f64) -> u64 {
        let n = frame.saturating_sub(self.anchor_frame) as f64;
        self.anchor_wall_us + (n * self.config.exchange_period_us as f64 / speed) as u64
    }

    fn send_next(&mut self, now_us: u64) -> Action {
        let (next, advance) = match self.frame {
            None => (0, false),
            Some(k) => (k + 1, true),
        };
        self.frame = Some(next);
        self.replied = false;
        self.last_send_us = now_us;
        self.counters.frames_sent += 1;
        Action::SendFrame {
            frame: next,
            time_usec: self.time_usec_of(next),
            advance,
        }
    }

    fn resend(&mut self, now_us: u64) -> Action {
        let frame = self.frame.unwrap_or(0);
        self.last_send_us = now_us;
        self.resend_now = false;
        self.counters.resent += 1;
        Action::Resend {
            frame,
            time_usec: self.time_usec_of(frame),
        }
    }

    fn go_lost(&mut self, now_us: u64) -> Action {
        self.state = LinkState::AutopilotLost;
        self.counters.lost_events += 1;
        self.resend(now_us)
    }

    /// What to do at wall time `now_us`. Call again after performing the action, and after
    /// every received datagram.
    pub fn poll(&mut self, now_us: u64) -> Action {
        match self.state {
            LinkState::WaitingForAutopilot => Action::Wait {
                until_us: now_us.saturating_add(self.config.lost_resend_interval_us),
            },
            LinkState::AutopilotLost => {
                let next = self
                    .last_send_us
                    .saturating_add(self.config.lost_resend_interval_us);
                if self.resend_now || now_us >= next {
                    self.resend(now_us)
                } else {
                    Action::Wait { until_us: next }
                }
            }
            LinkState::Running => match self.config.pacing {
                Pacing::Lockstep => self.poll_lockstep(now_us),
                Pacing::RealTime { speed } => self.poll_real_time(now_us, speed),
                Pacing::PacedLockstep { speed } => self.poll_paced(now_us, speed),
            },
        }
    }

    fn poll_lockstep(&mut self, now_us: u64) -> Action {
        if self.frame.is_none() || self.replied {
            return self.send_next(now_us);
        }
        let lost_at = self.last_heard_us.saturating_add(self.config.lost_after_us);
        if now_us >= lost_at {
            return self.go_lost(now_us);
        }
        let resend_at = self
            .last_send_us
            .saturating_add(self.config.reply_timeout_us);
        if now_us >= resend_at {
            return self.resend(now_us);
        }
        Action::Wait {
            until_us: resend_at.min(lost_at),
        }
    }

    fn poll_paced(&mut self, now_us: u64, speed: f64) -> Action {
        let Some(k) = self.frame else {
            self.anchor_wall_us = now_us;
            self.anchor_frame = 0;
            return self.send_next(now_us);
        };
        if !self.replied {
            // Waiting for the reply, as in lockstep (resend, lost).
            return self.poll_lockstep(now_us);
        }
        let due = self.due_us(k + 1, speed);
        if now_us < due {
            return Action::Wait { until_us: due };
        }
        if now_us - due > self.config.max_lag_us {
            // A late reply (a loaded machine) put us behind: go on from here, no burst.
            self.counters.overruns += 1;
            self.anchor_wall_us = now_us;
            self.anchor_frame = k + 1;
        }
        self.send_next(now_us)
    }

    fn poll_real_time(&mut self, now_us: u64, speed: f64) -> Action {
        let Some(k) = self.frame else {
            self.anchor_wall_us = now_us;
            self.anchor_frame = 0;
            return self.send_next(now_us);
        };
        let lost_at = self.last_heard_us.saturating_add(self.config.lost_after_us);
        if now_us >= lost_at {
            return self.go_lost(now_us);
        }
        let due = self.due_us(k + 1, speed);
        if now_us < due {
            return Action::Wait {
                until_us: due.min(lost_at),
            };
        }
        if now_us - due > self.config.max_lag_us {
            // Too far behind the wall clock: restart the schedule here, no burst.
            self.counters.overruns += 1;
            self.anchor_wall_us = now_us;
            self.anchor_frame = k + 1;
        }
        if !self.replied {
            self.counters.missed += 1;
        }
        self.send_next(now_us)
    }

    /// A reply for the frame with `time_usec` arrived at wall time `now_us`.
    pub fn on_reply(&mut self, time_usec: u64, now_us: u64) -> ReplyOutcome {
        let Some(k) = self.frame else {
            self.counters.unexpected += 1;
            return ReplyOutcome::Unexpected;
        };
        let current = self.time_usec_of(k);
        if time_usec > current {
            self.counters.unexpected += 1;
            return ReplyOutcome::Unexpected;
        }
        // Any reply to a frame we sent proves the autopilot is alive.
        self.last_heard_us = now_us;
        if time_usec == current {
            // Any answer to the current frame ends a loss, even a repeated one (real time
            // can declare the link lost after the reply came, if the simulator stalled).
            if self.state == LinkState::AutopilotLost {
                self.state = LinkState::Running;
                self.resend_now = false;
                // Paced: the next frame is due one period from now.
                self.anchor_wall_us = now_us;
                self.anchor_frame = k;
            }
            if self.replied {
                self.counters.duplicates += 1;
                return ReplyOutcome::Duplicate;
            }
            self.replied = true;
            self.newest_applied = Some(time_usec);
            self.counters.accepted += 1;
            return ReplyOutcome::Accepted;
        }
        // An older frame.
        let newer = self.newest_applied.is_none_or(|t| time_usec > t);
        if matches!(self.config.pacing, Pacing::RealTime { .. })
            && newer
            && self.state == LinkState::Running
        {
            self.newest_applied = Some(time_usec);
            self.counters.accepted += 1;
            self.counters.late_applied += 1;
            return ReplyOutcome::AcceptedLate;
        }
        self.counters.duplicates += 1;
        ReplyOutcome::Duplicate
    }
}
