//! # Linear third-order extended state observer (paper 3.2, eqs. 36–40)
//!
//! Plant seen by the observer (eq. 37): ẏ1 = y2, ẏ2 = y3 + b·u, ẏ3 = G(t), y = y1, where
//! y3 is the "total disturbance". Continuous observer (eq. 38 with s_i = e1 for every i, ERRATA):
//! x̂̇ = A x̂ + B b·u + L (y − x̂1), L = [3Ω, 3Ω², Ω³] (Table 3, all poles at −Ω).
//!
//! - Inputs: the measured output y_k (`update`, unit of y, e.g. m) and the input actually
//!   applied over the step, already multiplied by b (`predict`, unit of ÿ, e.g. m/s²).
//! - Outputs: [ŷ1, ŷ2, ŷ3] (`estimate`): output, its rate, total disturbance (unit of ÿ).
//! - Frames: none (one scalar axis); the caller decides what the axis is.
//!
//! The observer is sampled at T. How it is discretised decides whether the closed loop is
//! stable (ERRATA, "Discretising the ESO"):
//! - [`EsoDiscretisation::Current`] (default): the "current" discrete ESO of Miklosovic,
//!   Radke and Gao (2006). Predict x̄ₖ₊₁ = Φx̂ₖ + Γ·(b·uₖ), Φ = [[1,T,T²/2],[0,1,T],[0,0,1]],
//!   Γ = [T²/2, T, 0]; correct x̂ₖ = x̄ₖ + L_c(yₖ − x̄ₖ,₁), β = e^(−ΩT),
//!   L_c = [1 − β³, 3(1−β)²(1+β)/(2T), (1−β)³/T²]. Error poles: e^(−ΩT), triple, at any T.
//! - [`EsoDiscretisation::Tustin`]: bilinear transform of the continuous observer, with the
//!   measurement trapezoidal over the step and the input held (it is held by the ZOH). Error
//!   poles: (1 − ΩT/2)/(1 + ΩT/2), triple. Implemented in the same "current" form: the
//!   correction with yₖ₊₁ enters directly (feed-through K = (I − T/2·F)⁻¹·T/2·L).
//! - [`EsoDiscretisation::ForwardEuler`]: x̂ₖ₊₁ = x̂ₖ + T(Ax̂ₖ + B·b·uₖ + L(yₖ − x̂ₖ,₁)).
//!   Error poles 1 − ΩT: the observer alone is unstable for T > 2/Ω, and with Ω = 1000 rad/s
//!   the closed loop needs ≳ 954 Hz. Kept only so tests can show it fails at 250 Hz.
//!
//! Calling order per control tick k: `update(y_k)` → controller reads the estimate →
//! `predict(b·u_k)` with the input really applied at k. A `predict` without a preceding
//! `update` (a missed measurement) propagates open loop.

use serde::{Deserialize, Serialize};

use crate::types::ConfigError;

/// Smallest accepted observer bandwidth Ω, rad/s.
pub const OMEGA_MIN_RAD_S: f64 = 1e-3;
/// Largest accepted observer bandwidth Ω, rad/s.
pub const OMEGA_MAX_RAD_S: f64 = 1e5;
/// Smallest accepted sample time T, s.
pub const SAMPLE_TIME_MIN_S: f64 = 1e-5;
/// Largest accepted sample time T, s.
pub const SAMPLE_TIME_MAX_S: f64 = 1.0;

/// How the continuous observer is turned into a sampled one.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum EsoDiscretisation {
    /// "Current" discrete ESO (Miklosovic, Radke, Gao 2006): exact separation, stable at
    /// 250 Hz, 500 Hz and 1 kHz with Ω = 1000 rad/s. Default.
    #[default]
    Current,
    /// Bilinear (Tustin) transform of the continuous observer.
    Tustin,
    /// Forward Euler: unstable below ≈ 954 Hz in closed loop with Ω = 1000 rad/s.
    ForwardEuler,
}

/// Which observer structure runs on an axis (chosen per run by `ESO_MODE`, see
/// `params/config.rs`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum EsoStructure {
    /// The paper's third-order ESO fed the position ([`Eso`], eqs. 36–40): reconstructs
    /// velocity and total disturbance. Default; the right choice on an exact state.
    #[default]
    Full,
    /// The reduced-order ESO fed the velocity ([`super::eso_reduced::ReducedEso`]):
    /// estimates only the total disturbance. For a state estimate (noisy position).
    Reduced,
}

type Vec3 = [f64; 3];
type Mat3 = [[f64; 3]; 3];

/// Precomputed matrices of the Tustin form.
#[derive(Debug, Clone, Copy, Default)]
struct TustinMatrices {
    /// (I − T/2 F)⁻¹ (I + T/2 F), F = A − L C.
    ad: Mat3,
    /// (I − T/2 F)⁻¹ T B, B = [0, 1, 0]ᵀ: gain of the held input b·u.
    bu: Vec3,
    /// (I − T/2 F)⁻¹ T/2 L: gain of each of the two end-point measurements.
    k: Vec3,
}

/// A linear third-order extended state observer for one axis.
#[derive(Debug, Clone)]
pub struct Eso {
    method: EsoDiscretisation,
    omega: f64,
    t: f64,
    /// Continuous gains L = [3Ω, 3Ω², Ω³].
    l: Vec3,
    /// Current-form correction gains L_c.
    lc: Vec3,
    tustin: TustinMatrices,
    /// Latest corrected estimate x̂ₖ.
    xhat: Vec3,
    /// What `update` corrects: x̄ₖ (Current, Euler) or the Tustin partial sum.
    prior: Vec3,
    /// Measurement of the latest `update` (Euler and Tustin use it in `predict`).
    last_y: f64,
    /// An `update` happened since the last `predict`.
    fresh: bool,
}

/// `value` clamped into [min, max], or `fallback` if it is not finite (the observers'
/// forgiving constructors; also used by the reduced-order ESO).
pub(crate) fn clamp_or(value: f64, min: f64, max: f64, fallback: f64) -> f64 {
    if value.is_finite() {
        value.clamp(min, max)
    } else {
        fallback
    }
}

fn mat_vec(m: &Mat3, v: &Vec3) -> Vec3 {
    let mut out = [0.0; 3];
    for (o, row) in out.iter_mut().zip(m.iter()) {
        *o = row[0] * v[0] + row[1] * v[1] + row[2] * v[2];
    }
    out
}

fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, o) in row.iter_mut().enumerate() {
            *o = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

/// Inverse of a 3×3 matrix by cofactors (callers only pass well-conditioned matrices).
fn mat_inv(m: &Mat3) -> Mat3 {
    let c = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            // adjugate = transpose of the cofactor matrix
            *v = c(j, i) / det;
        }
    }
    inv
}

impl Eso {
    /// Observer with bandwidth `omega_rad_s` (Ω, gains 3Ω, 3Ω², Ω³, Table 3; default 1000)
    /// sampled every `sample_time_s` (T). Values outside [`OMEGA_MIN_RAD_S`,
    /// [`OMEGA_MAX_RAD_S`]] and [`SAMPLE_TIME_MIN_S`], [`SAMPLE_TIME_MAX_S`]] are clamped
    /// into range, non-finite ones replaced by 1000 rad/s and 0.004 s; use
    /// [`Eso::try_new`] to get an error instead. State starts at zero.
    pub fn new(omega_rad_s: f64, sample_time_s: f64, method: EsoDiscretisation) -> Self {
        let omega = clamp_or(omega_rad_s, OMEGA_MIN_RAD_S, OMEGA_MAX_RAD_S, 1000.0);
        let t = clamp_or(sample_time_s, SAMPLE_TIME_MIN_S, SAMPLE_TIME_MAX_S, 0.004);
        let mut eso = Self {
            method,
            omega,
            t,
            l: [0.0; 3],
            lc: [0.0; 3],
            tustin: TustinMatrices::default(),
            xhat: [0.0; 3],
            prior: [0.0; 3],
            last_y: 0.0,
            fresh: false,
        };
        eso.retune();
        eso
    }

    /// Like [`Eso::new`] but rejects out-of-range or non-finite Ω and T.
    pub fn try_new(
        omega_rad_s: f64,
        sample_time_s: f64,
        method: EsoDiscretisation,
    ) -> Result<Self, ConfigError> {
        ConfigError::check("omega_rad_s", omega_rad_s, OMEGA_MIN_RAD_S, OMEGA_MAX_RAD_S)?;
        ConfigError::check(
            "sample_time_s",
            sample_time_s,
            SAMPLE_TIME_MIN_S,
            SAMPLE_TIME_MAX_S,
        )?;
        Ok(Self::new(omega_rad_s, sample_time_s, method))
    }

    /// Recompute every gain from Ω, T and the method.
    fn retune(&mut self) {
        let (w, t) = (self.omega, self.t);
        self.l = [3.0 * w, 3.0 * w * w, w * w * w];
        // 1 − β with β = e^(−ΩT), without cancellation for small ΩT.
        let one_minus_beta = -(-w * t).exp_m1();
        let beta = 1.0 - one_minus_beta;
        self.lc = [
            1.0 - beta * beta * beta,
            3.0 * one_minus_beta * one_minus_beta * (1.0 + beta) / (2.0 * t),
            one_minus_beta.powi(3) / (t * t),
        ];
        // Tustin: F = A − L C.
        let f = [
            [-self.l[0], 1.0, 0.0],
            [-self.l[1], 0.0, 1.0],
            [-self.l[2], 0.0, 0.0],
        ];
        let h = 0.5 * t;
        let mut minus = [[0.0; 3]; 3];
        let mut plus = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let id = if i == j { 1.0 } else { 0.0 };
                minus[i][j] = id - h * f[i][j];
                plus[i][j] = id + h * f[i][j];
            }
        }
        let m = mat_inv(&minus);
        self.tustin = TustinMatrices {
            ad: mat_mul(&m, &plus),
            bu: [m[0][1] * t, m[1][1] * t, m[2][1] * t],
            k: mat_vec(&m, &[h * self.l[0], h * self.l[1], h * self.l[2]]),
        };
    }

    /// Set the estimate to [y, ẏ, disturbance] at the current instant; the next `update`
    /// with measurement `y` leaves it unchanged (bumpless start).
    pub fn reset(&mut self, y: f64, y_dot: f64, disturbance: f64) {
        let x0 = [y, y_dot, disturbance];
        if x0.iter().any(|v| !v.is_finite()) {
            return;
        }
        self.xhat = x0;
        self.last_y = y;
        self.fresh = false;
        self.prior = match self.method {
            EsoDiscretisation::Current | EsoDiscretisation::ForwardEuler => x0,
            EsoDiscretisation::Tustin => {
                let k = self.tustin.k;
                [x0[0] - k[0] * y, x0[1] - k[1] * y, x0[2] - k[2] * y]
            }
        };
    }

    /// Correct with the measurement y_k taken at this tick; returns x̂_k. A non-finite
    /// measurement is treated as missing (no correction).
    pub fn update(&mut self, y_measured: f64) -> [f64; 3] {
        let y = if y_measured.is_finite() {
            y_measured
        } else {
            self.predicted_output()
        };
        match self.method {
            EsoDiscretisation::Current => {
                let innov = y - self.prior[0];
                for i in 0..3 {
                    self.xhat[i] = self.prior[i] + self.lc[i] * innov;
                }
            }
            EsoDiscretisation::Tustin => {
                for i in 0..3 {
                    self.xhat[i] = self.prior[i] + self.tustin.k[i] * y;
                }
            }
            EsoDiscretisation::ForwardEuler => self.xhat = self.prior,
        }
        self.last_y = y;
        self.fresh = true;
        self.xhat
    }

    /// The output the observer expects at this tick without a measurement: with it as the
    /// measurement, `update` applies no correction.
    fn predicted_output(&self) -> f64 {
        match self.method {
            EsoDiscretisation::Current | EsoDiscretisation::ForwardEuler => self.prior[0],
            // x1 = p1 + k1·x1  ⇒  x1 = p1 / (1 − k1)
            EsoDiscretisation::Tustin => self.prior[0] / (1.0 - self.tustin.k[0]),
        }
    }

    /// Advance to the next tick with `b_u` = b·u_k, the input actually applied over this step.
    /// A non-finite input is taken as zero.
    pub fn predict(&mut self, b_u: f64) {
        if !self.fresh {
            // Missed measurement: correct with what the model expects (open loop).
            let y = self.predicted_output();
            self.update(y);
        }
        let bu = if b_u.is_finite() { b_u } else { 0.0 };
        let t = self.t;
        let x = self.xhat;
        self.prior = match self.method {
            EsoDiscretisation::Current => [
                x[0] + t * x[1] + 0.5 * t * t * (x[2] + bu),
                x[1] + t * (x[2] + bu),
                x[2],
            ],
            EsoDiscretisation::Tustin => {
                let ax = mat_vec(&self.tustin.ad, &x);
                let (b, k) = (self.tustin.bu, self.tustin.k);
                [
                    ax[0] + b[0] * bu + k[0] * self.last_y,
                    ax[1] + b[1] * bu + k[1] * self.last_y,
                    ax[2] + b[2] * bu + k[2] * self.last_y,
                ]
            }
            EsoDiscretisation::ForwardEuler => {
                let e = self.last_y - x[0];
                [
                    x[0] + t * (x[1] + self.l[0] * e),
                    x[1] + t * (x[2] + bu + self.l[1] * e),
                    x[2] + t * (self.l[2] * e),
                ]
            }
        };
        self.fresh = false;
    }

    /// The latest corrected estimate [ŷ1, ŷ2, ŷ3 = total disturbance].
    pub fn estimate(&self) -> [f64; 3] {
        self.xhat
    }

    /// The observer's prediction for the coming tick: the estimate `update` would return if
    /// the measurement equalled the predicted output. Together with the configuration it is
    /// the observer's whole memory between ticks; [`Eso::reset`] sets it. (Used to build the
    /// sampled-data closed-loop matrix in the stability tests.)
    pub fn prediction(&self) -> [f64; 3] {
        match self.method {
            EsoDiscretisation::Current | EsoDiscretisation::ForwardEuler => self.prior,
            EsoDiscretisation::Tustin => {
                let y = self.predicted_output();
                let k = self.tustin.k;
                [
                    self.prior[0] + k[0] * y,
                    self.prior[1] + k[1] * y,
                    self.prior[2] + k[2] * y,
                ]
            }
        }
    }

    /// Change T (live tuning), keeping the state; takes effect from the next `predict`.
    /// Out-of-range values are clamped, non-finite ones ignored.
    pub fn set_sample_time(&mut self, sample_time_s: f64) {
        let t = clamp_or(sample_time_s, SAMPLE_TIME_MIN_S, SAMPLE_TIME_MAX_S, self.t);
        // The gains are a function of (Ω, T, method) only: same T, same gains.
        if t != self.t {
            self.t = t;
            self.retune();
        }
    }

    /// Change Ω (live tuning), keeping the state; takes effect from the next `predict`.
    /// Out-of-range values are clamped, non-finite ones ignored.
    pub fn set_bandwidth(&mut self, omega_rad_s: f64) {
        let omega = clamp_or(omega_rad_s, OMEGA_MIN_RAD_S, OMEGA_MAX_RAD_S, self.omega);
        if omega != self.omega {
            self.omega = omega;
            self.retune();
        }
    }

    /// Change the discretisation, keeping the estimate; the next step restarts from it.
    pub fn set_method(&mut self, method: EsoDiscretisation) {
        if method != self.method {
            self.method = method;
            let [y, yd, d] = self.xhat;
            let last_y = self.last_y;
            self.reset(y, yd, d);
            self.last_y = last_y;
        }
    }

    /// Bandwidth Ω, rad/s.
    pub fn bandwidth(&self) -> f64 {
        self.omega
    }

    /// Sample time T, s.
    pub fn sample_time(&self) -> f64 {
        self.t
    }

    /// The discretisation in use.
    pub fn method(&self) -> EsoDiscretisation {
        self.method
    }

    /// Matrix of the discrete estimation-error recursion e_{k+1} = M e_k (undisturbed):
    /// (I − L_c C)Φ for Current, Ad for Tustin, I + T(A − LC) for forward Euler.
    /// Its eigenvalues are the observer poles; exposed for tests and diagnostics.
    pub fn error_transition(&self) -> [[f64; 3]; 3] {
        let t = self.t;
        match self.method {
            EsoDiscretisation::Current => {
                let phi = [[1.0, t, 0.5 * t * t], [0.0, 1.0, t], [0.0, 0.0, 1.0]];
                let mut m = [[0.0; 3]; 3];
                for i in 0..3 {
                    for j in 0..3 {
                        // (I − L_c C)Φ: row i = Φ_i − L_c,i Φ_0
                        m[i][j] = phi[i][j] - self.lc[i] * phi[0][j];
                    }
                }
                m
            }
            EsoDiscretisation::Tustin => self.tustin.ad,
            EsoDiscretisation::ForwardEuler => [
                [1.0 - t * self.l[0], t, 0.0],
                [-t * self.l[1], 1.0, t],
                [-t * self.l[2], 0.0, 1.0],
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Coefficients [c2, c1, c0] of det(zI − M) = z³ + c2 z² + c1 z + c0.
    fn char_poly(m: &Mat3) -> [f64; 3] {
        let tr = m[0][0] + m[1][1] + m[2][2];
        let minors = m[0][0] * m[1][1] - m[0][1] * m[1][0] + m[0][0] * m[2][2] - m[0][2] * m[2][0]
            + m[1][1] * m[2][2]
            - m[1][2] * m[2][1];
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        [-tr, minors, -det]
    }

    fn assert_triple_pole(m: &Mat3, p: f64, tol: f64) {
        let c = char_poly(m);
        let want = [-3.0 * p, 3.0 * p * p, -p * p * p];
        for (got, want) in c.iter().zip(want) {
            assert!(
                (got - want).abs() < tol,
                "char poly {c:?}, want {want:?} (p = {p})"
            );
        }
    }

    #[test]
    fn current_eso_poles_are_exp_minus_omega_t() {
        // Given Ω = 1000 rad/s at 250, 500 and 1000 Hz
        for rate in [250.0, 500.0, 1000.0] {
            let t = 1.0 / rate;
            let eso = Eso::new(1000.0, t, EsoDiscretisation::Current);
            // Then the error poles are e^(−ΩT), triple
            assert_triple_pole(&eso.error_transition(), (-1000.0 * t).exp(), 1e-9);
        }
    }

    #[test]
    fn tustin_poles_are_bilinear_map_of_minus_omega() {
        for rate in [250.0, 500.0, 1000.0] {
            let t = 1.0 / rate;
            let eso = Eso::new(1000.0, t, EsoDiscretisation::Tustin);
            let p = (1.0 - 500.0 * t) / (1.0 + 500.0 * t);
            assert_triple_pole(&eso.error_transition(), p, 1e-9);
        }
    }

    #[test]
    fn euler_poles_are_one_minus_omega_t() {
        let eso = Eso::new(1000.0, 0.004, EsoDiscretisation::ForwardEuler);
        assert_triple_pole(&eso.error_transition(), 1.0 - 4.0, 1e-9);
    }

    /// Simulate ÿ = d + b·u exactly (ZOH input, constant or slowly ramping d) and return the
    /// worst estimation errors over the last quarter of `n` steps.
    fn run_known_plant(method: EsoDiscretisation, t: f64, n: usize, ramp: f64) -> [f64; 3] {
        let mut eso = Eso::new(1000.0, t, method);
        eso.reset(0.0, 0.0, 0.0);
        let (mut y, mut v, mut d) = (0.0_f64, 0.0_f64, 2.5_f64);
        let mut worst = [0.0_f64; 3];
        for k in 0..n {
            let est = eso.update(y);
            if k >= 3 * n / 4 {
                for (w, e) in worst.iter_mut().zip([est[0] - y, est[1] - v, est[2] - d]) {
                    *w = w.max(e.abs());
                }
            }
            // a bounded input, as a controller would apply
            let bu = (k as f64 * t).sin();
            // exact integration of ÿ = d(t) + bu with d(t) = d + ramp·τ over the step
            let a = d + bu;
            y += v * t + 0.5 * a * t * t + ramp * t * t * t / 6.0;
            v += a * t + 0.5 * ramp * t * t;
            d += ramp * t;
            eso.predict(bu);
        }
        worst
    }

    #[test]
    fn current_eso_converges_to_constant_disturbance() {
        // Given a constant disturbance 2.5 m/s² and a known input
        let worst = run_known_plant(EsoDiscretisation::Current, 0.004, 1000, 0.0);
        // Then the estimates are exact to round-off once the transient has died
        assert!(
            worst[0] < 1e-9 && worst[1] < 1e-7 && worst[2] < 1e-5,
            "{worst:?}"
        );
    }

    #[test]
    fn tustin_eso_converges_to_constant_disturbance() {
        let worst = run_known_plant(EsoDiscretisation::Tustin, 0.004, 1000, 0.0);
        assert!(
            worst[0] < 1e-9 && worst[1] < 1e-7 && worst[2] < 1e-5,
            "{worst:?}"
        );
    }

    #[test]
    fn current_eso_tracks_ramping_disturbance_with_small_lag() {
        // Given d ramping at 1 m/s³: a type-2 observer lags by about ramp·3/Ω in ŷ3
        for rate in [250.0, 1000.0] {
            let worst = run_known_plant(EsoDiscretisation::Current, 1.0 / rate, 2000, 1.0);
            // Then the disturbance error stays within a few ramp·(3/Ω + T)
            let bound = 2.0 * (3.0 / 1000.0 + 1.0 / rate);
            assert!(worst[2] < bound, "rate {rate}: {worst:?} bound {bound}");
        }
    }

    #[test]
    fn reset_then_update_with_same_measurement_is_bumpless() {
        for m in [
            EsoDiscretisation::Current,
            EsoDiscretisation::Tustin,
            EsoDiscretisation::ForwardEuler,
        ] {
            let mut eso = Eso::new(1000.0, 0.004, m);
            eso.reset(10.0, 0.5, -9.81);
            let est = eso.update(10.0);
            assert!((est[0] - 10.0).abs() < 1e-12, "{m:?} {est:?}");
            assert!((est[1] - 0.5).abs() < 1e-9, "{m:?} {est:?}");
            assert!((est[2] + 9.81).abs() < 1e-9, "{m:?} {est:?}");
        }
    }

    #[test]
    fn missed_measurement_propagates_open_loop_and_stays_finite() {
        let mut eso = Eso::new(1000.0, 0.004, EsoDiscretisation::Current);
        eso.reset(1.0, 2.0, 0.0);
        eso.update(1.0);
        eso.predict(0.0);
        eso.predict(0.0); // no update in between
        eso.update(f64::NAN);
        let est = eso.estimate();
        assert!((est[0] - (1.0 + 2.0 * 0.008)).abs() < 1e-12, "{est:?}");
        assert!(est.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn retuning_keeps_state_and_clamps() {
        let mut eso = Eso::new(1000.0, 0.004, EsoDiscretisation::Current);
        eso.reset(3.0, 0.0, 1.0);
        eso.set_bandwidth(500.0);
        eso.set_sample_time(f64::NAN);
        assert_eq!(eso.estimate(), [3.0, 0.0, 1.0]);
        assert_eq!(eso.sample_time(), 0.004);
        assert_eq!(eso.bandwidth(), 500.0);
        eso.set_sample_time(-1.0);
        assert_eq!(eso.sample_time(), SAMPLE_TIME_MIN_S);
        assert!(Eso::try_new(0.0, 0.004, EsoDiscretisation::Current).is_err());
        assert!(Eso::try_new(1000.0, f64::INFINITY, EsoDiscretisation::Current).is_err());
    }
}
