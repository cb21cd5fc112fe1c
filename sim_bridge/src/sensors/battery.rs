//! # Power module (battery voltage and current sensor)
//!
//! Input: the battery's state in [`Truth`] (`crate::battery`). Output: [`BatterySample`]
//! (voltage V, current A, charge drawn mAh, energy drawn J, remaining fraction) when due
//! (default 10 Hz, a typical power-module rate; 0 = off), exact: the wire rounds to mV, cA,
//! mAh, hJ and whole percent, which is coarser than any power module's noise.

use serde::{Deserialize, Serialize};

use super::schedule::RateSchedule;
use crate::truth::Truth;

/// Power module settings (`[sensors.battery]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BatterySensorParams {
    /// Report rate, Hz (0 = off; at most the physics rate). Default 10.
    pub rate_hz: f64,
}

impl Default for BatterySensorParams {
    fn default() -> Self {
        Self { rate_hz: 10.0 }
    }
}

/// One power-module reading.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BatterySample {
    /// Simulation time of the sample, s.
    pub time_s: f64,
    /// Pack voltage under load, V.
    pub voltage_v: f64,
    /// Current, A.
    pub current_a: f64,
    /// Charge drawn, mAh.
    pub consumed_mah: f64,
    /// Energy drawn, J.
    pub energy_j: f64,
    /// Remaining charge, fraction 0..1.
    pub remaining: f64,
}

/// The power module of one run.
#[derive(Debug, Clone)]
pub(crate) struct BatterySensor {
    schedule: RateSchedule,
}

impl BatterySensor {
    pub(crate) fn new(p: &BatterySensorParams) -> Self {
        Self {
            schedule: RateSchedule::new(p.rate_hz),
        }
    }

    pub(crate) fn reset_schedule(&mut self) {
        self.schedule.reset();
    }

    pub(crate) fn sample(&mut self, truth: &Truth) -> Option<BatterySample> {
        if !self.schedule.due(truth.time_s) {
            return None;
        }
        let b = &truth.battery;
        Some(BatterySample {
            time_s: truth.time_s,
            voltage_v: b.voltage_v,
            current_a: b.current_a,
            consumed_mah: b.consumed_mah,
            energy_j: b.energy_j,
            remaining: b.remaining,
        })
    }
}
