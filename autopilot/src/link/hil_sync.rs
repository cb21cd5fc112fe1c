//! # Following the simulator's clock (pure)
//!
//! Input per sensor frame: its `time_usec` and the simulator's reset flag. Output: what the
//! shell does with the frame ([`FrameAction`]): start a (new) run, step the control core
//! once, answer a repeated frame again without stepping, or drop it. No clock is read here;
//! the simulator's `time_usec` is the only time.
//!
//! Rules (the wire protocol is the `hil_wire` crate; frame k has `time_usec = k·T`):
//! - the first frame starts a run;
//! - a `time_usec` equal to the last one is a resend by the simulator (its reply was lost or
//!   late): answer it again with the same command, do not step (the core steps exactly once
//!   per frame);
//! - a `time_usec` ahead of the last one by at most [`SyncLimits::max_jump_us`] is the next
//!   frame: step once, counting the frames lost in between (real-time mode);
//! - anything else is **off the timeline** and dropped without an answer: an older frame
//!   (a reordered or duplicated datagram: `stale`), or a frame far ahead (`implausible`).
//!   A `time_usec` beyond [`SyncLimits::max_time_usec`] (e.g. 9·10¹⁸ µs) is always dropped:
//!   one absurd frame must never become the clock (it would stall every stream scheduled on
//!   it, for good);
//! - a **restart** of the simulator is the only way back in time, and it is recognised by
//!   what it sends, never by one datagram: off-timeline frames that follow each other
//!   (each at or after the previous, within `max_jump_us`) form a candidate timeline,
//!   adopted as a new run (`Start`, the core is reset) after
//!   [`SyncLimits::confirm_with_reset`] frames when one of them carries the reset flag (a
//!   restarted simulator's frame 0, resent every 20 ms in lockstep until answered, or frames
//!   0, 1, 2 in real time), or after [`SyncLimits::confirm_without_reset`] frames without
//!   one (frame 0 lost). Any frame accepted on the current timeline discards the candidate.
//!   So reordering and duplicates (isolated old frames) never reset the core.

/// What to do with a sensor frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameAction {
    /// First frame of a run, or the simulator restarted: (re)initialise the core, then step.
    Start,
    /// A new frame: step the core once. `skipped` frames were lost before it.
    Step { skipped: u64 },
    /// The frame was answered already: send the same answer again, do not step.
    Repeat,
    /// Off the timeline: no step, no answer (counted).
    Drop(DropReason),
}

/// Why a frame was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropReason {
    /// Older than the last frame (reordered or duplicated datagram), or a restart not yet
    /// confirmed.
    Stale,
    /// Too far ahead of the last frame, or beyond any plausible simulation time.
    Implausible,
}

/// Counters of the simulator clock as seen by the autopilot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SyncCounters {
    /// Frames stepped (Start + Step).
    pub stepped: u64,
    /// Repeated frames answered again.
    pub repeats: u64,
    /// Restarts of the simulator detected (a confirmed new timeline), not counting the
    /// first start.
    pub resets: u64,
    /// Frames lost in forward jumps.
    pub skipped: u64,
    /// Frames dropped as older than the last one (reordering, duplicates).
    pub stale: u64,
    /// Frames dropped as too far ahead or absurd.
    pub implausible: u64,
}

/// Plausibility limits of the frame clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyncLimits {
    /// Largest forward step accepted as the next frame, µs of sim time. Default 2 s (500
    /// frames at 250 Hz: far more than real-time loss produces; the simulator pauses its
    /// clock when it loses the autopilot).
    pub max_jump_us: u64,
    /// No simulation runs longer: a frame beyond is always dropped. Default 10¹⁴ µs
    /// (3 years).
    pub max_time_usec: u64,
    /// Frames of a candidate timeline with a reset flag needed to adopt it. Default 3.
    pub confirm_with_reset: u32,
    /// Frames of a candidate timeline without a reset flag needed to adopt it. Default 250
    /// (1 s at 250 Hz: no reordering delivers that many old frames in a row).
    pub confirm_without_reset: u32,
}

impl Default for SyncLimits {
    fn default() -> Self {
        Self {
            max_jump_us: 2_000_000,
            max_time_usec: 100_000_000_000_000,
            confirm_with_reset: 3,
            confirm_without_reset: 250,
        }
    }
}

/// A timeline seen off the current one, not adopted yet.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    last_time_usec: u64,
    frames: u32,
    reset_seen: bool,
}

/// Tracks the last frame's time.
#[derive(Debug, Clone)]
pub struct FrameSync {
    period_us: u64,
    limits: SyncLimits,
    last_time_usec: Option<u64>,
    candidate: Option<Candidate>,
    counters: SyncCounters,
}

impl FrameSync {
    /// A tracker for frames nominally `period_us` apart (≥ 1), default limits.
    pub fn new(period_us: u64) -> Self {
        Self::with_limits(period_us, SyncLimits::default())
    }

    /// A tracker with explicit limits.
    pub fn with_limits(period_us: u64, limits: SyncLimits) -> Self {
        Self {
            period_us: period_us.max(1),
            limits,
            last_time_usec: None,
            candidate: None,
            counters: SyncCounters::default(),
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> &SyncCounters {
        &self.counters
    }

    /// `time_usec` of the last frame stepped.
    pub fn last_time_usec(&self) -> Option<u64> {
        self.last_time_usec
    }

    /// Classify the frame at `time_usec` (with the simulator's `reset` flag).
    pub fn on_frame(&mut self, time_usec: u64, reset: bool) -> FrameAction {
        if time_usec > self.limits.max_time_usec {
            self.counters.implausible += 1;
            return FrameAction::Drop(DropReason::Implausible);
        }
        let action = match self.last_time_usec {
            None => FrameAction::Start,
            Some(last) if time_usec == last => FrameAction::Repeat,
            Some(last) if time_usec > last && time_usec - last <= self.limits.max_jump_us => {
                let skipped = ((time_usec - last) / self.period_us).saturating_sub(1);
                self.counters.skipped += skipped;
                FrameAction::Step { skipped }
            }
            Some(last) => return self.off_timeline(time_usec, reset, time_usec < last),
        };
        self.candidate = None;
        match action {
            FrameAction::Repeat => self.counters.repeats += 1,
            _ => {
                self.counters.stepped += 1;
                self.last_time_usec = Some(time_usec);
            }
        }
        action
    }

    /// A frame off the current timeline: extend or start the candidate timeline, adopt it
    /// once confirmed, else drop the frame.
    fn off_timeline(&mut self, time_usec: u64, reset: bool, older: bool) -> FrameAction {
        let max_jump = self.limits.max_jump_us;
        let c = match self.candidate {
            Some(c)
                if time_usec >= c.last_time_usec && time_usec - c.last_time_usec <= max_jump =>
            {
                Candidate {
                    last_time_usec: time_usec,
                    frames: c.frames.saturating_add(1),
                    reset_seen: c.reset_seen || reset,
                }
            }
            _ => Candidate {
                last_time_usec: time_usec,
                frames: 1,
                reset_seen: reset,
            },
        };
        let confirmed = if c.reset_seen {
            c.frames >= self.limits.confirm_with_reset
        } else {
            c.frames >= self.limits.confirm_without_reset
        };
        if confirmed {
            self.candidate = None;
            self.counters.resets += 1;
            self.counters.stepped += 1;
            self.last_time_usec = Some(time_usec);
            return FrameAction::Start;
        }
        self.candidate = Some(c);
        if older {
            self.counters.stale += 1;
            FrameAction::Drop(DropReason::Stale)
        } else {
            self.counters.implausible += 1;
            FrameAction::Drop(DropReason::Implausible)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 4000;

    fn run_to(s: &mut FrameSync, k: u64) {
        assert_eq!(s.on_frame(0, true), FrameAction::Start);
        for i in 1..=k {
            assert_eq!(s.on_frame(i * P, false), FrameAction::Step { skipped: 0 });
        }
    }

    #[test]
    fn an_absurd_time_is_dropped_and_never_becomes_the_clock() {
        // Given a run at frame 100
        let mut s = FrameSync::new(P);
        run_to(&mut s, 100);
        // When one frame claims 9·10¹⁸ µs (and one a year ahead)
        assert_eq!(
            s.on_frame(9_000_000_000_000_000_000, false),
            FrameAction::Drop(DropReason::Implausible)
        );
        assert_eq!(
            s.on_frame(101 * P + 31_536_000_000_000, false),
            FrameAction::Drop(DropReason::Implausible)
        );
        // Then the clock is still the run's, and the next real frame steps
        assert_eq!(s.last_time_usec(), Some(100 * P));
        assert_eq!(s.on_frame(101 * P, false), FrameAction::Step { skipped: 0 });
        assert_eq!(s.counters().implausible, 2);
        // Even as the very first frame, or repeated with the reset flag
        let mut s = FrameSync::new(P);
        for _ in 0..10 {
            assert_eq!(
                s.on_frame(u64::MAX, true),
                FrameAction::Drop(DropReason::Implausible)
            );
        }
        assert_eq!(s.on_frame(0, true), FrameAction::Start);
    }

    #[test]
    fn reordered_and_duplicated_frames_are_dropped_without_a_reset() {
        let mut s = FrameSync::new(P);
        run_to(&mut s, 50);
        // Jitter: frame 48 (and a late copy of frame 0, reset flag and all) after 50
        for old in [48 * P, 0, 49 * P, 12 * P] {
            let reset = old == 0;
            assert_eq!(s.on_frame(old, reset), FrameAction::Drop(DropReason::Stale));
            assert_eq!(
                s.on_frame(s.last_time_usec().unwrap() + P, false),
                FrameAction::Step { skipped: 0 }
            );
        }
        assert_eq!(s.counters().resets, 0);
        assert_eq!(s.counters().stale, 4);
    }

    #[test]
    fn a_restart_is_adopted_once_confirmed() {
        // Lockstep: the restarted simulator resends frame 0 (reset) until answered
        let mut s = FrameSync::new(P);
        run_to(&mut s, 500);
        assert_eq!(s.on_frame(0, true), FrameAction::Drop(DropReason::Stale));
        assert_eq!(s.on_frame(0, true), FrameAction::Drop(DropReason::Stale));
        assert_eq!(s.on_frame(0, true), FrameAction::Start);
        assert_eq!(s.counters().resets, 1);
        assert_eq!(s.on_frame(P, false), FrameAction::Step { skipped: 0 });
        // Real time: frames 0, 1, 2 of the new run
        let mut s = FrameSync::new(P);
        run_to(&mut s, 500);
        assert!(matches!(s.on_frame(0, true), FrameAction::Drop(_)));
        assert!(matches!(s.on_frame(P, false), FrameAction::Drop(_)));
        assert_eq!(s.on_frame(2 * P, false), FrameAction::Start);
        // Frame 0 lost: confirmed by a second of frames without the flag
        let mut s = FrameSync::new(P);
        run_to(&mut s, 5000);
        for k in 1..250 {
            assert!(matches!(
                s.on_frame(k * P, false),
                FrameAction::Drop(DropReason::Stale)
            ));
        }
        assert_eq!(s.on_frame(250 * P, false), FrameAction::Start);
    }

    #[test]
    fn a_frame_of_the_current_run_discards_a_candidate() {
        let mut s = FrameSync::new(P);
        run_to(&mut s, 100);
        for _ in 0..100 {
            assert!(matches!(s.on_frame(0, true), FrameAction::Drop(_)));
            assert!(matches!(s.on_frame(P, false), FrameAction::Drop(_)));
            let next = s.last_time_usec().unwrap() + P;
            assert_eq!(s.on_frame(next, false), FrameAction::Step { skipped: 0 });
        }
        assert_eq!(s.counters().resets, 0);
    }
}
