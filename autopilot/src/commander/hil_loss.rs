//! # HIL-link loss failsafe monitor
//!
//! Input per stepped simulator frame: sim-clock time and how many sensor frames were lost
//! just before it (the frame counter's gap, [`crate::link::hil_sync`]); each commander step:
//! the time, whether the vehicle is flying, and the parameters. Output: a [`HilLossEvent`] on
//! each transition: the share of frames lost over the last `HIL_LOSS_WIN` seconds reaches
//! `HIL_LOSS_THR` → the commander holds (and says so); still degraded `HIL_LOSS_LAND_T`
//! after that → it lands; the share back under half the threshold → it reports it and
//! stays in its current mode (as the GCS-loss failsafe does).
//!
//! Frames are lost only with real-time pacing (`--speed N > 0`), where the simulator steps
//! on the wall clock whether or not the autopilot heard the frame; in lockstep every frame
//! is resent until answered, so loss only slows the simulation and never degrades control
//! (no failsafe). The share is counted in ten buckets over the window (no allocation).

use serde::{Deserialize, Serialize};

/// Parameters of the HIL-loss failsafe.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HilLossParams {
    /// `HIL_LOSS_THR`: share of sensor frames lost over the window that triggers the
    /// failsafe (hold). Default 0.2, range 0.01..1 (1 = never).
    pub threshold: f64,
    /// `HIL_LOSS_WIN`: the window, s (sim clock). Default 2, range 0.2..30.
    pub window_s: f64,
    /// `HIL_LOSS_LAND_T`: land if the link is still degraded this long after the hold, s.
    /// Default 5, range 0..120.
    pub land_after_s: f64,
}

impl Default for HilLossParams {
    fn default() -> Self {
        Self {
            threshold: 0.2,
            window_s: 2.0,
            land_after_s: 5.0,
        }
    }
}

/// What the monitor asks the commander to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HilLossEvent {
    /// The link just degraded (share lost, 0..1): hold.
    Degraded(f64),
    /// Still degraded after `HIL_LOSS_LAND_T`: land.
    Land(f64),
    /// The link recovered.
    Recovered,
}

const BUCKETS: usize = 10;
/// Below this many frames in the window the share is not judged (start of a run).
const MIN_FRAMES: u64 = 50;

/// Tracks the share of lost frames.
#[derive(Debug, Clone, Copy, Default)]
pub struct HilLossMonitor {
    /// (received, lost) per bucket; `head` is the bucket of `head_index`.
    buckets: [(u64, u64); BUCKETS],
    head: usize,
    head_index: i64,
    degraded_since_s: Option<f64>,
    landed_on_loss: bool,
}

impl HilLossMonitor {
    /// True while the failsafe is latched.
    pub fn active(&self) -> bool {
        self.degraded_since_s.is_some()
    }

    fn advance(&mut self, now_s: f64, p: &HilLossParams) {
        let width = (p.window_s / BUCKETS as f64).max(1e-3);
        let index = if now_s.is_finite() {
            (now_s / width).floor() as i64
        } else {
            self.head_index
        };
        if index < self.head_index {
            // Time went back (a new simulator run): start counting again.
            self.buckets = [(0, 0); BUCKETS];
        } else {
            let steps = (index - self.head_index).min(BUCKETS as i64);
            for _ in 0..steps {
                self.head = (self.head + 1) % BUCKETS;
                self.buckets[self.head] = (0, 0);
            }
        }
        self.head_index = index;
    }

    /// One stepped frame at `now_s`, `lost` frames missing before it.
    pub fn on_frame(&mut self, now_s: f64, lost: u64, p: &HilLossParams) {
        self.advance(now_s, p);
        let b = &mut self.buckets[self.head];
        b.0 += 1;
        b.1 = b.1.saturating_add(lost);
    }

    /// Share of frames lost over the window, if enough frames were seen.
    pub fn share_lost(&self) -> Option<f64> {
        let (rx, lost) = self
            .buckets
            .iter()
            .fold((0u64, 0u64), |(a, b), (r, l)| (a + r, b.saturating_add(*l)));
        let total = rx.saturating_add(lost);
        (total >= MIN_FRAMES).then(|| lost as f64 / total as f64)
    }

    /// Update at a commander step; returns at most one event.
    pub fn update(&mut self, now_s: f64, flying: bool, p: &HilLossParams) -> Option<HilLossEvent> {
        self.advance(now_s, p);
        let share = self.share_lost().unwrap_or(0.0);
        match self.degraded_since_s {
            None if flying && p.threshold < 1.0 && share >= p.threshold => {
                self.degraded_since_s = Some(now_s);
                self.landed_on_loss = false;
                Some(HilLossEvent::Degraded(share))
            }
            None => None,
            Some(_) if share < 0.5 * p.threshold => {
                self.degraded_since_s = None;
                Some(HilLossEvent::Recovered)
            }
            Some(since) if flying && !self.landed_on_loss && now_s - since >= p.land_after_s => {
                self.landed_on_loss = true;
                Some(HilLossEvent::Land(share))
            }
            Some(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: f64 = 0.004;

    #[test]
    fn no_failsafe_without_loss_or_on_the_ground() {
        let p = HilLossParams::default();
        let mut m = HilLossMonitor::default();
        for k in 0..5000 {
            m.on_frame(k as f64 * T, 0, &p);
            assert_eq!(m.update(k as f64 * T, true, &p), None);
        }
        assert_eq!(m.share_lost(), Some(0.0));
        // Heavy loss while landed: no event
        let mut m = HilLossMonitor::default();
        for k in 0..5000 {
            m.on_frame(k as f64 * 2.0 * T, 1, &p);
            assert_eq!(m.update(k as f64 * 2.0 * T, false, &p), None);
        }
        assert!(m.share_lost().unwrap() > 0.4);
    }

    #[test]
    fn half_the_frames_lost_holds_then_lands_and_recovery_is_reported() {
        let p = HilLossParams::default();
        let mut m = HilLossMonitor::default();
        // 50 % loss: every other frame (each frame arrives with one lost before it)
        let mut events = Vec::new();
        for k in 0..3000 {
            let t = k as f64 * 2.0 * T;
            m.on_frame(t, 1, &p);
            if let Some(e) = m.update(t, true, &p) {
                events.push((t, e));
            }
        }
        assert!(
            matches!(events[0], (t, HilLossEvent::Degraded(s)) if t < 1.0 && (s - 0.5).abs() < 0.05),
            "{events:?}"
        );
        assert!(
            matches!(events[1], (t, HilLossEvent::Land(_)) if (t - events[0].0 - 5.0).abs() < 0.01),
            "{events:?}"
        );
        assert_eq!(events.len(), 2);
        // Clean frames again: recovered once the window forgets the loss
        let t0 = 3000.0 * 2.0 * T;
        let mut rec = None;
        for k in 0..1000 {
            let t = t0 + k as f64 * T;
            m.on_frame(t, 0, &p);
            if let Some(e) = m.update(t, true, &p) {
                rec = Some((t - t0, e));
                break;
            }
        }
        let (after, e) = rec.expect("recovered");
        assert_eq!(e, HilLossEvent::Recovered);
        assert!(after < 2.5, "recovered {after} s after the loss stopped");
    }

    #[test]
    fn ten_percent_loss_is_below_the_default_threshold() {
        let p = HilLossParams::default();
        let mut m = HilLossMonitor::default();
        for k in 0..5000u64 {
            let t = k as f64 * T;
            m.on_frame(t, u64::from(k % 9 == 0), &p);
            assert_eq!(m.update(t, true, &p), None);
        }
        let s = m.share_lost().unwrap();
        assert!((0.08..0.12).contains(&s), "{s}");
    }
}
