//! # Ground-station link-loss failsafe monitor
//!
//! Input each step: the vehicle-clock time, the link-clock time and the link-clock time the
//! last message from any ground station was received (`None` = never connected: no
//! failsafe, so an in-process run without a ground station flies undisturbed), whether the
//! vehicle is flying, and the parameters. Output: a [`GcsLossEvent`] on each transition:
//! lost → the commander holds; still lost after `FS_GCS_DELAY` → it returns or lands
//! (`FS_GCS_ACTION`); regained → it reports it and stays in its current mode (as PX4 does:
//! the pilot decides what next).
//!
//! Clocks: the link is judged on the **link clock** — the wall clock in SITL, because a
//! ground station lives in wall time: at `--speed 0` a simulated second lasts a few wall
//! milliseconds, and a client heartbeating at 1 Hz of wall time must never look lost
//! (`FS_GCS_TIMEOUT` counts wall seconds). Once lost, the hold before the action
//! (`FS_GCS_DELAY`) is a flight phase and counts vehicle-clock seconds, like every other
//! flight behaviour (reproducible in lockstep). In-process runs pass the vehicle clock as
//! the link clock (a simulated ground station lives in simulated time).

use super::params::{CommanderParams, GcsLossAction};

/// What the monitor asks the commander to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GcsLossEvent {
    /// The link has just been lost: hold.
    Lost,
    /// Still lost after the delay: run this action.
    Act(GcsLossAction),
    /// The link is back.
    Regained,
}

/// Tracks the ground-station link.
#[derive(Debug, Clone, Copy, Default)]
pub struct GcsLossMonitor {
    lost_since_s: Option<f64>,
    acted: bool,
}

impl GcsLossMonitor {
    /// True while the failsafe is latched (link lost while flying).
    pub fn active(&self) -> bool {
        self.lost_since_s.is_some()
    }

    /// Update at vehicle-clock `now_s` and link-clock `link_now_s`, with the link-clock
    /// time of the last ground-station message; returns at most one event.
    pub fn update(
        &mut self,
        now_s: f64,
        link_now_s: f64,
        gcs_last_seen_s: Option<f64>,
        flying: bool,
        p: &CommanderParams,
    ) -> Option<GcsLossEvent> {
        let lost = match gcs_last_seen_s {
            Some(t) if t.is_finite() => link_now_s - t > p.gcs_timeout_s,
            _ => false,
        };
        if !lost {
            if self.lost_since_s.take().is_some() {
                self.acted = false;
                return Some(GcsLossEvent::Regained);
            }
            return None;
        }
        if p.gcs_action == GcsLossAction::Disabled || !flying {
            return None;
        }
        match self.lost_since_s {
            None => {
                self.lost_since_s = Some(now_s);
                self.acted = false;
                Some(GcsLossEvent::Lost)
            }
            Some(since) if !self.acted && now_s - since >= p.gcs_action_delay_s => {
                self.acted = true;
                match p.gcs_action {
                    GcsLossAction::Return | GcsLossAction::Land => {
                        Some(GcsLossEvent::Act(p.gcs_action))
                    }
                    _ => None,
                }
            }
            Some(_) => None,
        }
    }

    /// Forget the loss (e.g. after disarming).
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}
