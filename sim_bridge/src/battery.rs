//! # The flight battery (part of the plant)
//!
//! Inputs: the four actual rotor thrusts f_i (N, after limits and motor lag: what the
//! motors really produce) and the physics step dt (s, simulation clock). Outputs
//! ([`BatteryTruth`]): pack voltage under load (V), current (A), charge drawn (mAh), energy
//! drawn (J), remaining charge (fraction 0..1). The power-module sensor
//! (`crate::sensors::battery`) reports them to the autopilot as BATTERY_STATUS.
//!
//! Model (no paper equation; a plausible LiPo pack):
//! - electrical power from momentum theory, P = I_idle·V + Σ f_i^{3/2} / (η·√(2ρA))
//!   (ideal induced power of a rotor of disc area A = πr² is f^{3/2}/√(2ρA); η = figure of
//!   merit × motor and ESC efficiency);
//! - open-circuit voltage linear in the state of charge s:
//!   V_oc = n·(V_empty + s·(V_full − V_empty));
//! - sag with current through the internal resistance: V = V_oc − I·R with I = P / V, V
//!   taken from the previous step (stable at the physics step of ≤ 10 ms);
//! - charge integrates on the simulation clock: Q += I·dt; s = initial − Q / capacity.
//!
//! **Floor (`min_remaining`):** like PX4 SITL's simulated battery (`SIM_BAT_MIN_PCT`,
//! default 50 %), the charge never falls below `min_remaining` (default 0.5), so normal runs
//! — hour-long soaks included — never reach a low-battery level; set it to 0 (and a small
//! `capacity_mah` or `initial_remaining`) to test the battery failsafe.
//!
//! With the defaults a 1.7 kg vehicle + payload hovers at ≈ 14 A from a 4S 5000 mAh pack.
//! Never produces a non-finite value: bad thrusts count as zero.

use serde::{Deserialize, Serialize};

/// Battery parameters (`[battery]` of the plant configuration).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BatteryParams {
    /// Capacity, mAh (> 0). Default 5000.
    pub capacity_mah: f64,
    /// Cells in series (1..=14). Default 4.
    pub cells: u8,
    /// Cell voltage when full, V. Default 4.2.
    pub cell_full_v: f64,
    /// Cell voltage when empty, V (< `cell_full_v`). Default 3.5.
    pub cell_empty_v: f64,
    /// Pack internal resistance, Ω (≥ 0). Default 0.03.
    pub internal_resistance_ohm: f64,
    /// Rotor radius, m (> 0). Default 0.12.
    pub rotor_radius_m: f64,
    /// Air density, kg/m³ (> 0). Default 1.225.
    pub air_density_kg_m3: f64,
    /// Figure of merit × motor/ESC efficiency, in (0, 1]. Default 0.48.
    pub efficiency: f64,
    /// Current drawn by the electronics, A (≥ 0). Default 0.5.
    pub idle_current_a: f64,
    /// Charge at the start, fraction in (0, 1]. Default 1 (full).
    pub initial_remaining: f64,
    /// The charge never falls below this, fraction in [0, 1]. Default 0.5 (PX4 SITL's
    /// `SIM_BAT_MIN_PCT`): normal runs never trigger a battery failsafe.
    pub min_remaining: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        Self {
            capacity_mah: 5000.0,
            cells: 4,
            cell_full_v: 4.2,
            cell_empty_v: 3.5,
            internal_resistance_ohm: 0.03,
            rotor_radius_m: 0.12,
            air_density_kg_m3: 1.225,
            efficiency: 0.48,
            idle_current_a: 0.5,
            initial_remaining: 1.0,
            min_remaining: 0.5,
        }
    }
}

impl BatteryParams {
    /// `Err((field, reason))` for the first value out of range (field relative to
    /// `[battery]`).
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((name, format!("must be > 0, got {v}")))
            }
        };
        let non_neg = |name: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err((name, format!("must be >= 0, got {v}")))
            }
        };
        pos("capacity_mah", self.capacity_mah)?;
        if !(1..=14).contains(&self.cells) {
            return Err(("cells", format!("must be in 1..=14, got {}", self.cells)));
        }
        pos("cell_empty_v", self.cell_empty_v)?;
        pos("cell_full_v", self.cell_full_v)?;
        if self.cell_full_v <= self.cell_empty_v {
            return Err((
                "cell_full_v",
                format!(
                    "must be above cell_empty_v = {}, got {}",
                    self.cell_empty_v, self.cell_full_v
                ),
            ));
        }
        non_neg("internal_resistance_ohm", self.internal_resistance_ohm)?;
        pos("rotor_radius_m", self.rotor_radius_m)?;
        pos("air_density_kg_m3", self.air_density_kg_m3)?;
        if !(self.efficiency.is_finite() && self.efficiency > 0.0 && self.efficiency <= 1.0) {
            return Err((
                "efficiency",
                format!("must be in (0, 1], got {}", self.efficiency),
            ));
        }
        non_neg("idle_current_a", self.idle_current_a)?;
        let r = self.initial_remaining;
        if !(r.is_finite() && r > 0.0 && r <= 1.0) {
            return Err(("initial_remaining", format!("must be in (0, 1], got {r}")));
        }
        let m = self.min_remaining;
        if !(m.is_finite() && (0.0..=1.0).contains(&m)) {
            return Err(("min_remaining", format!("must be in [0, 1], got {m}")));
        }
        Ok(())
    }
}

/// The battery's physical state after a step (part of [`crate::truth::Truth`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BatteryTruth {
    /// Pack voltage under load, V.
    pub voltage_v: f64,
    /// Current, A.
    pub current_a: f64,
    /// Charge drawn since the start, mAh.
    pub consumed_mah: f64,
    /// Energy drawn since the start, J.
    pub energy_j: f64,
    /// Remaining charge, fraction 0..1.
    pub remaining: f64,
}

/// The battery of one run.
#[derive(Debug, Clone, Copy)]
pub struct Battery {
    p: BatteryParams,
    /// √(2ρA)·η: induced power per rotor is f^{3/2} / this.
    power_divisor: f64,
    state: BatteryTruth,
}

impl Battery {
    /// A battery at `initial_remaining`, at rest.
    pub fn new(p: &BatteryParams) -> Self {
        let area = core::f64::consts::PI * p.rotor_radius_m.powi(2);
        let mut b = Self {
            p: *p,
            power_divisor: ((2.0 * p.air_density_kg_m3 * area).sqrt() * p.efficiency).max(1e-9),
            state: BatteryTruth {
                remaining: p.initial_remaining.clamp(0.0, 1.0),
                ..Default::default()
            },
        };
        b.state.voltage_v = b.open_circuit_v();
        b
    }

    fn open_circuit_v(&self) -> f64 {
        let n = f64::from(self.p.cells);
        n * (self.p.cell_empty_v
            + self.state.remaining * (self.p.cell_full_v - self.p.cell_empty_v))
    }

    /// Advance by `dt_s` with the actual rotor thrusts `thrust_n` (N).
    pub fn step(&mut self, dt_s: f64, thrust_n: &[f64; 4]) {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let rotor_w: f64 = thrust_n
            .iter()
            .map(|&f| {
                if f.is_finite() && f > 0.0 {
                    f.powf(1.5)
                } else {
                    0.0
                }
            })
            .sum::<f64>()
            / self.power_divisor;
        let v_prev = self
            .state
            .voltage_v
            .max(0.5 * self.open_circuit_v())
            .max(1e-3);
        let current = self.p.idle_current_a + rotor_w / v_prev;
        let current = if current.is_finite() { current } else { 0.0 };
        let drawn_mah = current * dt_s / 3.6;
        let s = &mut self.state;
        s.consumed_mah += drawn_mah;
        s.remaining = (s.remaining - drawn_mah / self.p.capacity_mah)
            .max(self.p.min_remaining)
            .clamp(0.0, 1.0);
        let v = (self.open_circuit_v() - current * self.p.internal_resistance_ohm).max(0.0);
        let s = &mut self.state;
        s.energy_j += v * current * dt_s;
        s.current_a = current;
        s.voltage_v = v;
    }

    /// The state after the last step.
    pub fn truth(&self) -> BatteryTruth {
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HOVER: [f64; 4] = [4.17; 4]; // 1.7 kg · 9.81 / 4

    #[test]
    fn hover_draws_a_plausible_current_and_the_voltage_sags_with_it() {
        let mut b = Battery::new(&BatteryParams::default());
        let v_rest = b.truth().voltage_v;
        assert!((v_rest - 16.8).abs() < 1e-12, "full 4S at rest: {v_rest}");
        b.step(0.001, &HOVER);
        let t = b.truth();
        // ≈ 14 A at hover (module docs); the sag is exactly I·R below the open-circuit voltage
        assert!((10.0..18.0).contains(&t.current_a), "{t:?}");
        assert!(
            (v_rest - t.current_a * 0.03 - t.voltage_v).abs() < 1e-3,
            "{t:?}"
        );
        // Twice the thrust per rotor draws 2^1.5 ≈ 2.8× the rotor power: more current, more sag
        let mut hard = Battery::new(&BatteryParams::default());
        hard.step(0.001, &HOVER.map(|f| 2.0 * f));
        assert!(hard.truth().current_a > 2.5 * (t.current_a - 0.5));
        assert!(hard.truth().voltage_v < t.voltage_v);
    }

    #[test]
    fn charge_integrates_on_the_simulation_clock_down_to_the_floor() {
        // 60 s of hover from a 1000 mAh pack with no floor: Q = ∫I dt, remaining = 1 − Q/C
        let p = BatteryParams {
            capacity_mah: 1000.0,
            min_remaining: 0.0,
            ..Default::default()
        };
        let mut b = Battery::new(&p);
        let mut q = 0.0;
        for _ in 0..60_000 {
            b.step(0.001, &HOVER);
            q += b.truth().current_a * 0.001 / 3.6;
        }
        let t = b.truth();
        assert!((t.consumed_mah - q).abs() < 1e-9);
        assert!((t.remaining - (1.0 - q / 1000.0)).abs() < 1e-9, "{t:?}");
        assert!(t.remaining < 0.8 && t.energy_j > 0.0);
        // With the default floor the same pack stops at 50 %
        let mut floored = Battery::new(&BatteryParams {
            capacity_mah: 100.0,
            ..Default::default()
        });
        for _ in 0..60_000 {
            floored.step(0.001, &HOVER);
        }
        assert_eq!(floored.truth().remaining, 0.5);
        // Idle on the ground (no thrust) draws only the electronics
        let mut idle = Battery::new(&BatteryParams::default());
        idle.step(1.0, &[0.0, f64::NAN, -1.0, f64::INFINITY]);
        assert!((idle.truth().current_a - 0.5).abs() < 1e-12);
    }

    #[test]
    fn bad_parameters_are_named() {
        let bad = [
            (
                BatteryParams {
                    capacity_mah: 0.0,
                    ..Default::default()
                },
                "capacity_mah",
            ),
            (
                BatteryParams {
                    cells: 0,
                    ..Default::default()
                },
                "cells",
            ),
            (
                BatteryParams {
                    cell_full_v: 3.0,
                    ..Default::default()
                },
                "cell_full_v",
            ),
            (
                BatteryParams {
                    efficiency: 1.5,
                    ..Default::default()
                },
                "efficiency",
            ),
            (
                BatteryParams {
                    initial_remaining: 0.0,
                    ..Default::default()
                },
                "initial_remaining",
            ),
            (
                BatteryParams {
                    min_remaining: f64::NAN,
                    ..Default::default()
                },
                "min_remaining",
            ),
        ];
        for (p, field) in bad {
            assert_eq!(p.check().unwrap_err().0, field);
        }
        assert!(BatteryParams::default().check().is_ok());
    }
}
