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
//! ## Other layouts (the PX4 and ArduPilot interfaces, `sim_bridge --frame`)
//! [`RotorParams::layout`] and [`RotorParams::rotor1_spin`] place the same four rotors (arm
//! length L, same k_Q, same lag) in another airframe geometry so that an autopilot's own
//! mixer flies the plant it was configured for, motor for motor (`crate::protocol::airframe`
//! maps its motor numbers onto these rotors). Rotors are numbered clockwise seen from above,
//! starting at the front (`plus`) or front-right (`x`), and alternate in spin:
//!
//! | layout | rotor 1 | rotor 2 | rotor 3 | rotor 4 |
//! |---|---|---|---|---|
//! | `plus` | front (+L, 0) | right (0, −L) | back (−L, 0) | left (0, +L) |
//! | `x` | front-right (+a, −a) | back-right (−a, −a) | back-left (−a, +a) | front-left (+a, +a) |
//!
//! with a = L/√2 (each rotor axis stays L from the centre of mass: the x layout has the lever
//! arm L/√2 about both roll and pitch). Rotor 1 spins `rotor1_spin` (`ccw` by default, the
//! paper's), rotor 2 the other way, and so on. The wrench is then τ = Σ r_i × (f_i ẑ) −
//! k_Q Σ spin_i f_i ẑ: u1 = Σ f_i, τx = Σ y_i f_i, τy = −Σ x_i f_i, τz = −k_Q Σ spin_i f_i.
//! The default (`plus`, `ccw`) is the paper's layout above and keeps eqs. 16–19 as written
//! (bit for bit); masses, inertia and the cable attachment do not depend on the layout.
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
    /// Airframe geometry: `plus` (the paper's, default) or `x` (see the module docs).
    pub layout: RotorLayout,
    /// Spin of rotor 1 seen from above (the others alternate): `ccw` (the paper's, default)
    /// or `cw`.
    pub rotor1_spin: SpinDirection,
}

/// Where the four rotors sit (see the module docs' table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RotorLayout {
    /// Front, right, back, left at distance L (the paper's).
    #[default]
    Plus,
    /// Front-right, back-right, back-left, front-left at distance L (45° from the axes).
    X,
}

/// A rotor's spin direction seen from above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpinDirection {
    /// Counter-clockwise (angular velocity +ẑ body): the body feels −Q ẑ.
    #[default]
    Ccw,
    /// Clockwise: the body feels +Q ẑ.
    Cw,
}

impl SpinDirection {
    /// +1 counter-clockwise, −1 clockwise (the sign convention of [`SPIN_DIRECTION`]).
    pub fn sign(self) -> f64 {
        match self {
            SpinDirection::Ccw => 1.0,
            SpinDirection::Cw => -1.0,
        }
    }
}

impl RotorParams {
    /// True for the paper's layout (`plus`, rotor 1 `ccw`): eqs. 16–19 exactly, the mixer of
    /// the in-house autopilot.
    pub fn is_paper_layout(&self) -> bool {
        self.layout == RotorLayout::Plus && self.rotor1_spin == SpinDirection::Ccw
    }

    /// Rotor positions in the body frame (x fwd, y left, z up), m, rotors 1..4.
    pub fn positions_m(&self) -> [[f64; 3]; 4] {
        let l = self.arm_length_m;
        match self.layout {
            RotorLayout::Plus => [[l, 0.0, 0.0], [0.0, -l, 0.0], [-l, 0.0, 0.0], [0.0, l, 0.0]],
            RotorLayout::X => {
                let a = l * std::f64::consts::FRAC_1_SQRT_2;
                [[a, -a, 0.0], [-a, -a, 0.0], [-a, a, 0.0], [a, a, 0.0]]
            }
        }
    }

    /// Spin of rotors 1..4 seen from above: +1 counter-clockwise, −1 clockwise.
    pub fn spin_signs(&self) -> [f64; 4] {
        let s = self.rotor1_spin.sign();
        [s, -s, s, -s]
    }
}

impl Default for RotorParams {
    fn default() -> Self {
        Self {
            arm_length_m: 0.225,
            thrust_max_n: 10.0,
            torque_coefficient_m: 0.016,
            motor_time_constant_s: 0.0,
            layout: RotorLayout::Plus,
            rotor1_spin: SpinDirection::Ccw,
        }
    }
}

/// Spin direction of each rotor of the paper's layout seen from above: +1 counter-clockwise
/// (angular velocity +ẑ body), −1 clockwise. The yaw reaction on the body is −spin·Q_i
/// (eq. 19). Other layouts: [`RotorParams::spin_signs`].
pub const SPIN_DIRECTION: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

/// The four rotors' state: actual thrusts after limits and lag.
#[derive(Debug, Clone)]
pub struct RotorSet {
    params: RotorParams,
    thrust_n: [f64; 4],
    /// The paper's layout: eqs. 16–19 as written.
    paper_layout: bool,
    positions: [[f64; 3]; 4],
    spins: [f64; 4],
}

impl RotorSet {
    /// Rotors at rest (zero thrust).
    pub fn new(p: &RotorParams) -> Self {
        Self {
            params: *p,
            thrust_n: [0.0; 4],
            paper_layout: p.is_paper_layout(),
            positions: p.positions_m(),
            spins: p.spin_signs(),
        }
    }

    /// The constants in use.
    pub fn params(&self) -> &RotorParams {
        &self.params
    }

    /// Rotor positions in the body frame (x fwd, y left, z up), m, rotors 1..4 (see the
    /// module tables).
    pub fn positions_m(&self) -> [[f64; 3]; 4] {
        self.params.positions_m()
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
        if !self.paper_layout {
            return self.wrench_of_layout(thrust_n);
        }
        let l = self.params.arm_length_m;
        let k_q = self.params.torque_coefficient_m;
        let [f1, f2, f3, f4] = *thrust_n;
        let u1 = f1 + f2 + f3 + f4; // eq. 16
        let tau_x = l * (f4 - f2); // eq. 17
        let tau_y = l * (f3 - f1); // eq. 18
        let tau_z = k_q * (-f1 + f2 - f3 + f4); // eq. 19 with Q_i = k_Q f_i
        (u1, [tau_x, tau_y, tau_z])
    }

    /// The wrench of a layout other than the paper's: Σ r_i × (f_i ẑ) − k_Q Σ spin_i f_i ẑ
    /// (module docs).
    fn wrench_of_layout(&self, thrust_n: &[f64; 4]) -> (f64, [f64; 3]) {
        let k_q = self.params.torque_coefficient_m;
        let (mut u1, mut tau_x, mut tau_y, mut spin_sum) = (0.0, 0.0, 0.0, 0.0);
        for ((r, s), &f) in self.positions.iter().zip(self.spins).zip(thrust_n) {
            u1 += f;
            tau_x += r[1] * f;
            tau_y -= r[0] * f;
            spin_sum += s * f;
        }
        (u1, [tau_x, tau_y, -k_q * spin_sum])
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
