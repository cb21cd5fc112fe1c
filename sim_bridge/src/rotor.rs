//! # Rotors: commands → thrusts → body wrench (paper eqs. 16–19)
//!
//! Inputs: four normalised rotor commands (0..1 of `thrust_max_n`, one per rotor, in the
//! paper's numbering) and the step `dt` (s). Outputs: the actual rotor thrusts f_i (N) after
//! the per-rotor limits [0, f_max] and a first-order motor lag, and the wrench they produce:
//! collective thrust u1 (N, along body +z) and body torques τ = [τx, τy, τz] (N·m, body
//! frame x fwd, y left, z up).
//!
//! ## Geometry (the paper's "+" layout), verified from τ = Σ r_i × (f_i ẑ)
//! With r = (r_x, r_y, 0): r × (0, 0, f) = (r_y f, −r_x f, 0). Matching eqs. 17–18:
//!
//! | rotor | position (body) | where | τx = r_y f | τy = −r_x f | spin seen from above | yaw reaction |
//! |---|---|---|---|---|---|---|
//! | 1 | (+L, 0, 0) | front | 0 | −L f1 | counter-clockwise | −Q1 |
//! | 2 | (0, −L, 0) | right | −L f2 | 0 | clockwise | +Q2 |
//! | 3 | (−L, 0, 0) | back | 0 | +L f3 | counter-clockwise | −Q3 |
//! | 4 | (0, +L, 0) | left | +L f4 | 0 | clockwise | +Q4 |
//!
//! giving eq. 16 u1 = f1 + f2 + f3 + f4, eq. 17 τx = L(f4 − f2), eq. 18 τy = L(f3 − f1),
//! eq. 19 τz = −Q1 + Q2 − Q3 + Q4. The reaction torque on the airframe opposes the rotor's
//! spin: a rotor spinning counter-clockwise seen from above (angular velocity +ẑ) pushes the
//! body with −Q ẑ, hence rotors 1 and 3 spin CCW and 2 and 4 spin CW. A positive τy (back
//! rotor stronger) pitches the nose down and tilts the thrust toward +x, as eq. 25 requires.
//! The rotor moment is modelled as proportional to thrust, Q_i = k_Q·f_i (k_Q in m).
//!
//! ## Motor lag
//! Each rotor follows its (clamped) thrust target f* through a first-order lag of time
//! constant τ_m, discretised exactly for a target held over the step:
//! f ← f* + (f − f*)·e^(−dt/τ_m). τ_m = 0 gives the paper's ideal rotors (f = f* at once).

use serde::{Deserialize, Serialize};

/// Rotor constants. Every field has a default; unknown keys are rejected in the TOML.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RotorParams {
    /// Arm length L: distance from the centre of mass to each rotor axis, m.
    /// Default 0.225 (paper Table 1).
    pub arm_length_m: f64,
    /// Maximum thrust of one rotor f_max, N (a command of 1.0 asks for this). Default 10.0.
    pub thrust_max_n: f64,
    /// Rotor moment per unit thrust k_Q (Q_i = k_Q·f_i, eq. 19), m. Default 0.016.
    pub torque_coefficient_m: f64,
    /// First-order motor time constant τ_m, s; 0 = ideal rotors as in the paper. Default 0.
    pub motor_time_constant_s: f64,
}

impl Default for RotorParams {
    fn default() -> Self {
        Self {
            arm_length_m: 0.225,
            thrust_max_n: 10.0,
            torque_coefficient_m: 0.016,
            motor_time_constant_s: 0.0,
        }
    }
}

/// Spin direction of each rotor seen from above: +1 counter-clockwise (angular velocity +ẑ
/// body), −1 clockwise. The yaw reaction on the body is −spin·Q_i (eq. 19).
pub const SPIN_DIRECTION: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

/// The four rotors' state: actual thrusts after limits and lag.
#[derive(Debug, Clone)]
pub struct RotorSet {
    params: RotorParams,
    thrust_n: [f64; 4],
}

impl RotorSet {
    /// Rotors at rest (zero thrust).
    pub fn new(p: &RotorParams) -> Self {
        Self {
            params: *p,
            thrust_n: [0.0; 4],
        }
    }

    /// The constants in use.
    pub fn params(&self) -> &RotorParams {
        &self.params
    }

    /// Rotor positions in the body frame (x fwd, y left, z up), m, rotors 1..4 (see the
    /// module table).
    pub fn positions_m(&self) -> [[f64; 3]; 4] {
        let l = self.params.arm_length_m;
        [[l, 0.0, 0.0], [0.0, -l, 0.0], [-l, 0.0, 0.0], [0.0, l, 0.0]]
    }

    /// Advances the rotors by `dt_s` towards `command` (normalised 0..1 of `thrust_max_n`,
    /// clamped; NaN counts as 0) and returns the actual thrusts, N. A non-positive or
    /// non-finite `dt_s` leaves lagged rotors where they are.
    pub fn step(&mut self, command: &[f64; 4], dt_s: f64) -> [f64; 4] {
        let f_max = self.params.thrust_max_n;
        let tau = self.params.motor_time_constant_s;
        // Exact discretisation of ḟ = (f* − f)/τ_m with f* held over the step.
        let decay = if tau > 0.0 {
            if dt_s.is_finite() && dt_s > 0.0 {
                (-dt_s / tau).exp()
            } else {
                1.0
            }
        } else {
            0.0
        };
        for (f, &c) in self.thrust_n.iter_mut().zip(command.iter()) {
            // `clamp` keeps NaN, so map it to 0 first (a dead command means no thrust).
            let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
            let target = c * f_max;
            *f = target + (*f - target) * decay;
        }
        self.thrust_n
    }

    /// Collective thrust u1 (N, body +z) and body torques [τx, τy, τz] (N·m) produced by
    /// `thrust_n` (eqs. 16–19). The thrusts are used as given (no limits applied here).
    pub fn wrench(&self, thrust_n: &[f64; 4]) -> (f64, [f64; 3]) {
        let l = self.params.arm_length_m;
        let k_q = self.params.torque_coefficient_m;
        let [f1, f2, f3, f4] = *thrust_n;
        let u1 = f1 + f2 + f3 + f4; // eq. 16
        let tau_x = l * (f4 - f2); // eq. 17
        let tau_y = l * (f3 - f1); // eq. 18
        let tau_z = k_q * (-f1 + f2 - f3 + f4); // eq. 19 with Q_i = k_Q f_i
        (u1, [tau_x, tau_y, tau_z])
    }

    /// The current actual thrusts [f1, f2, f3, f4], N.
    pub fn thrusts(&self) -> [f64; 4] {
        self.thrust_n
    }

    /// Sets the actual thrusts (e.g. to start a run in trimmed hover), N, each clamped to
    /// [0, thrust_max_n] (NaN → 0).
    pub fn reset(&mut self, thrust_n: [f64; 4]) {
        let f_max = self.params.thrust_max_n;
        for (f, t) in self.thrust_n.iter_mut().zip(thrust_n) {
            *f = if t.is_nan() { 0.0 } else { t.clamp(0.0, f_max) };
        }
    }
}
