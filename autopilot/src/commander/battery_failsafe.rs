//! # Battery failsafe monitor (PX4's `BAT_*_THR` levels and `COM_LOW_BAT_ACT`)
//!
//! Input each commander step: the battery's remaining charge (fraction 0..1, `None` when
//! unknown), whether the vehicle is flying, and the parameters. Output: a [`BatteryEvent`]
//! when the charge falls through a level (each level reported once per flight, levels only
//! go down): low (`BAT_LOW_THR`) → a warning; critical (`BAT_CRIT_THR`) → return or land
//! (`COM_LOW_BAT_ACT`); emergency (`BAT_EMERGEN_THR`) → land (action 3) or warning. A
//! reading that jumps back up (a new battery, a new run) resets the levels.

use serde::{Deserialize, Serialize};

/// `COM_LOW_BAT_ACT`: what a critical / emergency battery does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LowBatteryAction {
    /// 0: warnings only.
    Warn,
    /// 1: return at the critical level.
    Return,
    /// 2: land at the critical level.
    Land,
    /// 3: return at the critical level, land at the emergency level (PX4's safest).
    #[default]
    ReturnThenLand,
}

impl LowBatteryAction {
    /// From the parameter's integer value.
    pub fn from_index(i: u8) -> Option<Self> {
        Some(match i {
            0 => Self::Warn,
            1 => Self::Return,
            2 => Self::Land,
            3 => Self::ReturnThenLand,
            _ => return None,
        })
    }
}

/// Battery failsafe parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BatteryFailsafeParams {
    /// `BAT_LOW_THR`: remaining fraction that warns. Default 0.15 (PX4), range 0.05..0.5.
    pub low: f64,
    /// `BAT_CRIT_THR`: remaining fraction that acts. Default 0.07 (PX4), range 0.05..0.5.
    pub critical: f64,
    /// `BAT_EMERGEN_THR`: remaining fraction that lands. Default 0.05 (PX4), range 0.03..0.5.
    pub emergency: f64,
    /// `COM_LOW_BAT_ACT`. Default 3 (return at critical, land at emergency).
    pub action: LowBatteryAction,
}

impl Default for BatteryFailsafeParams {
    fn default() -> Self {
        Self {
            low: 0.15,
            critical: 0.07,
            emergency: 0.05,
            action: LowBatteryAction::ReturnThenLand,
        }
    }
}

/// A battery level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum BatteryLevel {
    /// Above `BAT_LOW_THR`.
    Ok,
    /// At or below `BAT_LOW_THR`.
    Low,
    /// At or below `BAT_CRIT_THR`.
    Critical,
    /// At or below `BAT_EMERGEN_THR`.
    Emergency,
}

/// What the monitor asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BatteryEvent {
    /// Just reached `level` with `remaining` (0..1): warn only.
    Warn { level: BatteryLevel, remaining: f64 },
    /// Just reached `level`: return to launch.
    Return { level: BatteryLevel, remaining: f64 },
    /// Just reached `level`: land here.
    Land { level: BatteryLevel, remaining: f64 },
}

/// Tracks the level reached.
#[derive(Debug, Clone, Copy)]
pub struct BatteryMonitor {
    level: BatteryLevel,
    last_remaining: Option<f64>,
}

impl Default for BatteryMonitor {
    fn default() -> Self {
        Self {
            level: BatteryLevel::Ok,
            last_remaining: None,
        }
    }
}

impl BatteryMonitor {
    /// The level reached so far.
    pub fn level(&self) -> BatteryLevel {
        self.level
    }

    /// Update; returns at most one event (the deepest level newly reached).
    pub fn update(
        &mut self,
        remaining: Option<f64>,
        flying: bool,
        p: &BatteryFailsafeParams,
    ) -> Option<BatteryEvent> {
        let r = remaining.filter(|r| r.is_finite())?;
        if self.last_remaining.is_some_and(|last| r > last + 0.2) {
            // A fresh battery (or a new run): start over.
            self.level = BatteryLevel::Ok;
        }
        self.last_remaining = Some(r);
        let level = if r <= p.emergency {
            BatteryLevel::Emergency
        } else if r <= p.critical {
            BatteryLevel::Critical
        } else if r <= p.low {
            BatteryLevel::Low
        } else {
            BatteryLevel::Ok
        };
        if level <= self.level {
            return None;
        }
        self.level = level;
        use BatteryLevel as L;
        use LowBatteryAction as A;
        let ev = match (level, p.action) {
            (L::Ok, _) => return None,
            (L::Low, _) | (_, A::Warn) => BatteryEvent::Warn {
                level,
                remaining: r,
            },
            (L::Critical | L::Emergency, A::Land) | (L::Emergency, A::ReturnThenLand) => {
                BatteryEvent::Land {
                    level,
                    remaining: r,
                }
            }
            (L::Critical, A::Return | A::ReturnThenLand) | (L::Emergency, A::Return) => {
                BatteryEvent::Return {
                    level,
                    remaining: r,
                }
            }
        };
        // On the ground the action is moot (arming is refused instead): warn only.
        Some(match ev {
            BatteryEvent::Return { .. } | BatteryEvent::Land { .. } if !flying => {
                BatteryEvent::Warn {
                    level,
                    remaining: r,
                }
            }
            e => e,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_are_reported_once_each_with_the_action_of_com_low_bat_act() {
        let p = BatteryFailsafeParams::default();
        let mut m = BatteryMonitor::default();
        let mut events = Vec::new();
        for k in 0..=1000 {
            let r = 1.0 - f64::from(k) * 0.001;
            if let Some(e) = m.update(Some(r), true, &p) {
                events.push(e);
            }
        }
        assert!(
            matches!(events[0], BatteryEvent::Warn { level: BatteryLevel::Low, remaining } if (remaining - 0.15).abs() < 1e-3)
        );
        assert!(matches!(
            events[1],
            BatteryEvent::Return {
                level: BatteryLevel::Critical,
                ..
            }
        ));
        assert!(matches!(
            events[2],
            BatteryEvent::Land {
                level: BatteryLevel::Emergency,
                ..
            }
        ));
        assert_eq!(events.len(), 3);
        // Action 2 lands at critical; action 0 only warns
        for (action, want_land) in [
            (LowBatteryAction::Land, true),
            (LowBatteryAction::Warn, false),
        ] {
            let p = BatteryFailsafeParams { action, ..p };
            let mut m = BatteryMonitor::default();
            let e = m.update(Some(0.06), true, &p).expect("event");
            assert_eq!(matches!(e, BatteryEvent::Land { .. }), want_land, "{e:?}");
        }
        // A fresh battery starts over; unknown readings change nothing
        assert_eq!(m.update(None, true, &p), None);
        assert!(m.update(Some(1.0), true, &p).is_none());
        assert!(matches!(
            m.update(Some(0.1), true, &p),
            Some(BatteryEvent::Warn { .. })
        ));
    }
}
