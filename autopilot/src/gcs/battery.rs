//! # The battery the ground station sees (SYS_STATUS, BATTERY_STATUS) and the failsafe uses
//!
//! The simulator's plant has the battery (`sim_bridge::battery`) and reports it on the HIL
//! link (BATTERY_STATUS, `hil_wire::Battery`): once a reading arrives
//! ([`Battery::set_measured`]) the values are the plant's and the model below no longer
//! runs. Until then (a simulator that sends no battery) the model below stands in.
//!
//! Inputs: the four rotor thrusts f_i (N) the mixer commands and the step dt (s, sim clock).
//! Outputs: pack voltage (V), current (A), consumed charge (mAh), energy (J), remaining (%).
//!
//! Model (no paper equation; a plausible LiPo so ground-station battery displays move):
//! - electrical power from momentum theory, P = I_idle·V + Σ f_i^{3/2} / (η·√(2ρA))
//!   (ideal induced power per rotor f^{3/2}/√(2ρA), divided by η = figure of merit × motor
//!   and ESC efficiency);
//! - open-circuit voltage linear in state of charge, V_oc = n·(V_empty + soc·(V_full − V_empty));
//! - sag with current through the internal resistance, V = V_oc − I·R, I = P / V (solved
//!   from the previous step's V, which is stable for the small dt used);
//! - charge integrates on the simulation clock: Q += I·dt.
//!
//! With the defaults a 1.7 kg vehicle+payload hovers at ≈ 14 A from a 4S 5000 mAh pack,
//! ≈ 20 min to empty. Never returns a non-finite value: bad inputs count as zero thrust.

use serde::{Deserialize, Serialize};

/// Battery parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BatteryParams {
    /// Capacity, mAh. Default 5000.
    pub capacity_mah: f64,
    /// Cells in series. Default 4.
    pub cells: u8,
    /// Cell voltage when full, V. Default 4.2.
    pub cell_full_v: f64,
    /// Cell voltage when empty, V. Default 3.5.
    pub cell_empty_v: f64,
    /// Pack internal resistance, Ω. Default 0.03.
    pub internal_resistance_ohm: f64,
    /// Rotor radius, m. Default 0.12.
    pub rotor_radius_m: f64,
    /// Air density, kg/m³. Default 1.225.
    pub air_density_kg_m3: f64,
    /// Figure of merit × motor/ESC efficiency, 0..1. Default 0.48.
    pub efficiency: f64,
    /// Current drawn by the electronics, A. Default 0.5.
    pub idle_current_a: f64,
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
        }
    }
}

/// The battery state.
#[derive(Debug, Clone, Copy)]
pub struct Battery {
    p: BatteryParams,
    consumed_mah: f64,
    energy_j: f64,
    current_a: f64,
    voltage_v: f64,
    /// The last reading's remaining fraction (`Some` once a reading came, inner `None` when
    /// that reading did not know it).
    measured_remaining: Option<Option<f64>>,
}

impl Battery {
    /// A full battery.
    pub fn new(p: BatteryParams) -> Self {
        let mut b = Self {
            p,
            consumed_mah: 0.0,
            energy_j: 0.0,
            current_a: 0.0,
            voltage_v: 0.0,
            measured_remaining: None,
        };
        b.voltage_v = b.open_circuit_v();
        b
    }

    fn soc(&self) -> f64 {
        if self.p.capacity_mah > 0.0 {
            (1.0 - self.consumed_mah / self.p.capacity_mah).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    fn open_circuit_v(&self) -> f64 {
        let n = f64::from(self.p.cells);
        n * (self.p.cell_empty_v + self.soc() * (self.p.cell_full_v - self.p.cell_empty_v))
    }

    /// A reading from the simulator's power module: the values reported from now on (the
    /// model stops). Unknown or non-finite fields keep their last value.
    pub fn set_measured(&mut self, b: &hil_wire::Battery) {
        let finite = |v: Option<f64>| v.filter(|x| x.is_finite());
        if b.voltage_v.is_finite() {
            self.voltage_v = b.voltage_v.max(0.0);
        }
        if let Some(a) = finite(b.current_a) {
            self.current_a = a;
        }
        if let Some(q) = finite(b.consumed_mah) {
            self.consumed_mah = q.max(0.0);
        }
        if let Some(e) = finite(b.energy_j) {
            self.energy_j = e.max(0.0);
        }
        self.measured_remaining = Some(finite(b.remaining).map(|r| r.clamp(0.0, 1.0)));
    }

    /// True once the simulator has reported the battery.
    pub fn is_measured(&self) -> bool {
        self.measured_remaining.is_some()
    }

    /// Remaining charge, fraction 0..1; `None` when a measured battery does not report it.
    pub fn remaining(&self) -> Option<f64> {
        match self.measured_remaining {
            Some(m) => m,
            None => Some(self.soc()),
        }
    }

    /// Advance by `dt_s` with the rotor thrusts `thrust_n` (N) (the stand-in model only).
    pub fn step(&mut self, dt_s: f64, thrust_n: &[f64; 4]) {
        if self.measured_remaining.is_some() || !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let area = core::f64::consts::PI * self.p.rotor_radius_m.powi(2);
        let k = (2.0 * self.p.air_density_kg_m3 * area).sqrt() * self.p.efficiency;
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
            / k.max(1e-9);
        let v_prev = self.voltage_v.max(0.5 * self.open_circuit_v()).max(1e-3);
        let current = self.p.idle_current_a + rotor_w / v_prev;
        let current = if current.is_finite() { current } else { 0.0 };
        self.consumed_mah += current * dt_s / 3.6;
        let v = (self.open_circuit_v() - current * self.p.internal_resistance_ohm).max(0.0);
        self.energy_j += v * current * dt_s;
        self.current_a = current;
        self.voltage_v = v;
    }

    /// Pack voltage under load, V.
    pub fn voltage_v(&self) -> f64 {
        self.voltage_v
    }

    /// Current, A.
    pub fn current_a(&self) -> f64 {
        self.current_a
    }

    /// Charge drawn, mAh.
    pub fn consumed_mah(&self) -> f64 {
        self.consumed_mah
    }

    /// Energy drawn, J.
    pub fn energy_j(&self) -> f64 {
        self.energy_j
    }

    /// Remaining charge, % (0..100; 0 when a measured battery does not report it).
    pub fn remaining_pct(&self) -> f64 {
        100.0 * self.remaining().unwrap_or(0.0)
    }
}
