//! # Reduced-order extended state observer on a measured velocity
//!
//! The paper's ESO ([`super::eso`]) is fed the position and reconstructs velocity and total
//! disturbance from it: a double differentiation. That is right when the position is exact
//! (the paper's assumption, sensing `ideal`), but with an estimated, noisy position its
//! disturbance channel amplifies the noise ≈ Ω^2.5 (`anchors.md` §2). When the vehicle flies
//! on a state estimate (an EKF fusing an IMU with mocap or GNSS) the velocity is available,
//! filtered, and the only unknown left is the total disturbance. This observer estimates
//! only that, from the velocity and the known input: one differentiation instead of two.
//!
//! Plant seen by the observer: v̇ = d + b·u, ḋ = G(t), measured v (the same y3 = d of eq. 37,
//! with y2 = v measured instead of y1 = position). Continuous observer, both poles at −Ω:
//! x̂ = [v̂, d̂], x̂̇ = [[0, 1], [0, 0]] x̂ + [1, 0]ᵀ b·u + L (v − v̂), L = [2Ω, Ω²].
//!
//! - Inputs: the measured velocity v_k (`update`, unit of ẏ, e.g. m/s) and the input actually
//!   applied over the step, already multiplied by b (`predict`, unit of ÿ, e.g. m/s²).
//! - Outputs: [v̂, d̂] (`estimate`): velocity and total disturbance (unit of ÿ).
//! - Frames: none (one scalar axis); the caller decides what the axis is.
//!
//! Discretisations (same choices and reasons as [`super::eso`], ERRATA "Discretising the
//! ESO"; the sampled-data closed-loop check is in `autopilot/tests/eso_stability.rs`):
//! - [`EsoDiscretisation::Current`] (default): predict x̄ₖ₊₁ = Φx̂ₖ + Γ·(b·uₖ),
//!   Φ = [[1, T], [0, 1]], Γ = [T, 0]; correct x̂ₖ = x̄ₖ + L_c(vₖ − x̄ₖ,₁) with β = e^(−ΩT),
//!   L_c = [1 − β², (1 − β)²/T]. Error matrix (I − L_c C)Φ: trace 2β, determinant β², so both
//!   error poles sit at e^(−ΩT) at any T (exact separation, as for the third-order form).
//! - [`EsoDiscretisation::Tustin`]: bilinear transform of the continuous observer, input
//!   held, measurement trapezoidal; error poles (1 − ΩT/2)/(1 + ΩT/2), double.
//! - [`EsoDiscretisation::ForwardEuler`]: x̂ₖ₊₁ = x̂ₖ + T(Ax̂ₖ + B·b·uₖ + L(vₖ − v̂ₖ)); error
//!   poles 1 − ΩT, double: the observer alone is unstable for ΩT > 2.
//!
//! ## Why this structure on an estimate (measured; `mission/tests/noisy_closed_loop_eso_choice.rs`)
//!
//! ADRC, Case 1 and Case 2, full model, 250 Hz, estimate error injected (white: pose σ per
//! axis and angle, velocity 0.01 m/s; GNSS-like: Gauss–Markov position error σ 0.5/0.5/0.3 m,
//! τ 60 s, its derivative in the velocity, plus white velocity noise and a 0.5° tilt error).
//! TD_x and commanded-tilt RMS in hover; swing settle below 2° (ideal: 3.31 s; Case 2
//! 17.65 / 17.65 s); position RMS in hover (estimator bias removed).
//!
//! | structure | Ω rad/s | error | TD_x RMS m/s² | tilt cmd RMS ° | settle Case 1 s | Case 2 s | pos RMS m |
//! |---|---|---|---|---|---|---|---|
//! | full (paper) | 1000 | mocap 1 mm | 137 | 35 (limit) | never | never | 17 |
//! | full | 100 | mocap 5 mm | 13.2 | 34 | 60.0 | 49.4 / never | 0.91 |
//! | full | 30 | mocap 5 mm | 0.685 | 5.66 | 3.02 | 17.76 / 17.76 | 0.002 |
//! | reduced | 50 | mocap 5 mm | 0.113 | 1.00 | 3.21 | 17.70 / 17.69 | 0.002 |
//! | **reduced** | **20** | mocap 5 mm | **0.031** | **0.32** | **3.00** | 17.78 / 17.75 | 0.002 |
//! | reduced | 10 | mocap 5 mm | 0.014 | 0.19 | 3.94 | 19.68 / 19.62 | 0.003 |
//! | reduced + TD LPF 5 Hz | 20 | mocap 5 mm | 0.031 | 0.22 | 2.90 | 17.81 / 19.49 | 0.003 |
//! | full | 30 | GNSS-like, v 0.05 | 0.095 | 0.91 | 3.02 | 17.56 / 17.72 | 0.249 |
//! | **reduced** | **20** | GNSS-like, v 0.05 | 0.167 | 1.64 | 3.04 | 17.57 / 21.18 | 0.250 |
//! | reduced | 20 | GNSS-like, v 0.1 | 0.293 | 2.98 | 5.88 | 17.59 / 27.38 | 0.249 |
//!
//! - The position-fed ESO's disturbance channel grows ≈ Ω^2.5 with position noise: the
//!   paper's Ω = 1000 loses the vehicle on 1 mm; it needs Ω ≲ 30 on mocap, and even then
//!   commands 5.7° RMS of tilt noise on 5 mm. Fed the velocity, the same disturbance
//!   estimate is 22× quieter at the same settle time and position error.
//! - Ω = 20 rad/s: the fastest swing settle of the sweep (3.0 s, below the paper's 3.31 s)
//!   at < 0.1 m/s² of TD noise. Below ≈ 4 rad/s (full: 7–10) the x/y loop goes unstable:
//!   the payload's pull is then rejected too slowly to damp the swing
//!   (`autopilot/tests/eso_stability.rs`), hence `ESO_OMEGA_XY` ≥ 10.
//! - The feed-forward low-pass (`ESO_TD_LPF`) removes a third of the tilt noise but adds
//!   lag: Case 2 settles 1.7 s later. Off by default, kept as an option.
//! - On a GNSS-fed estimate with white velocity noise the velocity-fed ESO passes that
//!   noise (≈ 2.9× more TD noise than the full ESO at Ω 30 with 0.05 m/s); an EKF's
//!   velocity is the integral of the IMU between fusions and much smoother than white
//!   noise, which the closed-loop tests on the EKF check.
//!
//! Calling order per control tick k, as for [`super::eso::Eso`]: `update(v_k)` → controller
//! reads the estimate → `predict(b·u_k)`. A `predict` without a preceding `update` (missed
//! measurement) propagates open loop; a non-finite measurement counts as missed.

use crate::estimation::eso::{
    clamp_or, EsoDiscretisation, OMEGA_MAX_RAD_S, OMEGA_MIN_RAD_S, SAMPLE_TIME_MAX_S,
    SAMPLE_TIME_MIN_S,
};
use crate::types::ConfigError;

type Vec2 = [f64; 2];
type Mat2 = [[f64; 2]; 2];

/// Precomputed matrices of the Tustin form.
#[derive(Debug, Clone, Copy, Default)]
struct TustinMatrices {
    /// (I − T/2 F)⁻¹ (I + T/2 F), F = A − L C.
    ad: Mat2,
    /// (I − T/2 F)⁻¹ T B, B = [1, 0]ᵀ: gain of the held input b·u.
    bu: Vec2,
    /// (I − T/2 F)⁻¹ T/2 L: gain of each of the two end-point measurements.
    k: Vec2,
}

/// A linear second-order (reduced-order) extended state observer for one axis.
#[derive(Debug, Clone)]
pub struct ReducedEso {
    method: EsoDiscretisation,
    omega: f64,
    t: f64,
    /// Continuous gains L = [2Ω, Ω²].
    l: Vec2,
    /// Current-form correction gains L_c.
    lc: Vec2,
    tustin: TustinMatrices,
    /// Latest corrected estimate x̂ₖ = [v̂, d̂].
    xhat: Vec2,
    /// What `update` corrects: x̄ₖ (Current, Euler) or the Tustin partial sum.
    prior: Vec2,
    /// Measurement of the latest `update` (Euler and Tustin use it in `predict`).
    last_v: f64,
    /// An `update` happened since the last `predict`.
    fresh: bool,
}

impl ReducedEso {
    /// Observer with bandwidth `omega_rad_s` (Ω, continuous gains 2Ω, Ω²) sampled every
    /// `sample_time_s` (T). Out-of-range values are clamped into [`OMEGA_MIN_RAD_S`],
    /// [`OMEGA_MAX_RAD_S`]] and [[`SAMPLE_TIME_MIN_S`], [`SAMPLE_TIME_MAX_S`]], non-finite
    /// ones replaced by 20 rad/s and 0.004 s; [`ReducedEso::try_new`] reports them instead.
    /// State starts at zero.
    pub fn new(omega_rad_s: f64, sample_time_s: f64, method: EsoDiscretisation) -> Self {
        let omega = clamp_or(omega_rad_s, OMEGA_MIN_RAD_S, OMEGA_MAX_RAD_S, 20.0);
        let t = clamp_or(sample_time_s, SAMPLE_TIME_MIN_S, SAMPLE_TIME_MAX_S, 0.004);
        let mut eso = Self {
            method,
            omega,
            t,
            l: [0.0; 2],
            lc: [0.0; 2],
            tustin: TustinMatrices::default(),
            xhat: [0.0; 2],
            prior: [0.0; 2],
            last_v: 0.0,
            fresh: false,
        };
        eso.retune();
        eso
    }

    /// Like [`ReducedEso::new`] but rejects out-of-range or non-finite Ω and T.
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
        self.l = [2.0 * w, w * w];
        // 1 − β with β = e^(−ΩT), without cancellation for small ΩT.
        let one_minus_beta = -(-w * t).exp_m1();
        let beta = 1.0 - one_minus_beta;
        self.lc = [
            // 1 − β² = (1 − β)(1 + β)
            one_minus_beta * (1.0 + beta),
            one_minus_beta * one_minus_beta / t,
        ];
        // Tustin: F = A − L C = [[−2Ω, 1], [−Ω², 0]]; M = I − h F, P = I + h F.
        let h = 0.5 * t;
        let f = [[-self.l[0], 1.0], [-self.l[1], 0.0]];
        let minus = [
            [1.0 - h * f[0][0], -h * f[0][1]],
            [-h * f[1][0], 1.0 - h * f[1][1]],
        ];
        let plus = [
            [1.0 + h * f[0][0], h * f[0][1]],
            [h * f[1][0], 1.0 + h * f[1][1]],
        ];
        // det(I − hF) = (1 + hΩ)² > 0
        let det = minus[0][0] * minus[1][1] - minus[0][1] * minus[1][0];
        let inv = [
            [minus[1][1] / det, -minus[0][1] / det],
            [-minus[1][0] / det, minus[0][0] / det],
        ];
        let mul = |a: &Mat2, b: &Mat2| -> Mat2 {
            [
                [
                    a[0][0] * b[0][0] + a[0][1] * b[1][0],
                    a[0][0] * b[0][1] + a[0][1] * b[1][1],
                ],
                [
                    a[1][0] * b[0][0] + a[1][1] * b[1][0],
                    a[1][0] * b[0][1] + a[1][1] * b[1][1],
                ],
            ]
        };
        let hl = [h * self.l[0], h * self.l[1]];
        self.tustin = TustinMatrices {
            ad: mul(&inv, &plus),
            bu: [inv[0][0] * t, inv[1][0] * t],
            k: [
                inv[0][0] * hl[0] + inv[0][1] * hl[1],
                inv[1][0] * hl[0] + inv[1][1] * hl[1],
            ],
        };
    }

    /// Set the estimate to [v, disturbance] at the current instant; the next `update` with
    /// measurement `v` leaves it unchanged (bumpless start). Non-finite values are ignored.
    pub fn reset(&mut self, v: f64, disturbance: f64) {
        let x0 = [v, disturbance];
        if x0.iter().any(|x| !x.is_finite()) {
            return;
        }
        self.xhat = x0;
        self.last_v = v;
        self.fresh = false;
        self.prior = match self.method {
            EsoDiscretisation::Current | EsoDiscretisation::ForwardEuler => x0,
            EsoDiscretisation::Tustin => {
                let k = self.tustin.k;
                [x0[0] - k[0] * v, x0[1] - k[1] * v]
            }
        };
    }

    /// Correct with the velocity v_k measured at this tick; returns x̂_k = [v̂, d̂]. A
    /// non-finite measurement is treated as missing (no correction).
    pub fn update(&mut self, v_measured: f64) -> [f64; 2] {
        let v = if v_measured.is_finite() {
            v_measured
        } else {
            self.predicted_output()
        };
        match self.method {
            EsoDiscretisation::Current => {
                let innov = v - self.prior[0];
                self.xhat = [
                    self.prior[0] + self.lc[0] * innov,
                    self.prior[1] + self.lc[1] * innov,
                ];
            }
            EsoDiscretisation::Tustin => {
                self.xhat = [
                    self.prior[0] + self.tustin.k[0] * v,
                    self.prior[1] + self.tustin.k[1] * v,
                ];
            }
            EsoDiscretisation::ForwardEuler => self.xhat = self.prior,
        }
        self.last_v = v;
        self.fresh = true;
        self.xhat
    }

    /// The velocity the observer expects at this tick: with it as the measurement,
    /// `update` applies no correction.
    fn predicted_output(&self) -> f64 {
        match self.method {
            EsoDiscretisation::Current | EsoDiscretisation::ForwardEuler => self.prior[0],
            // v = p1 + k1·v  ⇒  v = p1 / (1 − k1)
            EsoDiscretisation::Tustin => self.prior[0] / (1.0 - self.tustin.k[0]),
        }
    }

    /// Advance to the next tick with `b_u` = b·u_k, the input actually applied over this
    /// step. A non-finite input is taken as zero.
    pub fn predict(&mut self, b_u: f64) {
        if !self.fresh {
            let v = self.predicted_output();
            self.update(v);
        }
        let bu = if b_u.is_finite() { b_u } else { 0.0 };
        let t = self.t;
        let x = self.xhat;
        self.prior = match self.method {
            EsoDiscretisation::Current => [x[0] + t * (x[1] + bu), x[1]],
            EsoDiscretisation::Tustin => {
                let (a, b, k) = (&self.tustin.ad, self.tustin.bu, self.tustin.k);
                [
                    a[0][0] * x[0] + a[0][1] * x[1] + b[0] * bu + k[0] * self.last_v,
                    a[1][0] * x[0] + a[1][1] * x[1] + b[1] * bu + k[1] * self.last_v,
                ]
            }
            EsoDiscretisation::ForwardEuler => {
                let e = self.last_v - x[0];
                [
                    x[0] + t * (x[1] + bu + self.l[0] * e),
                    x[1] + t * (self.l[1] * e),
                ]
            }
        };
        self.fresh = false;
    }

    /// The latest corrected estimate [v̂, d̂ = total disturbance].
    pub fn estimate(&self) -> [f64; 2] {
        self.xhat
    }

    /// The observer's prediction for the coming tick: the estimate `update` would return if
    /// the measured velocity equalled the predicted one. With the configuration it is the
    /// observer's whole memory between ticks; [`ReducedEso::reset`] sets it.
    pub fn prediction(&self) -> [f64; 2] {
        match self.method {
            EsoDiscretisation::Current | EsoDiscretisation::ForwardEuler => self.prior,
            EsoDiscretisation::Tustin => {
                let v = self.predicted_output();
                let k = self.tustin.k;
                [self.prior[0] + k[0] * v, self.prior[1] + k[1] * v]
            }
        }
    }

    /// Change T (live tuning), keeping the state; out-of-range values are clamped,
    /// non-finite ones ignored.
    pub fn set_sample_time(&mut self, sample_time_s: f64) {
        let t = clamp_or(sample_time_s, SAMPLE_TIME_MIN_S, SAMPLE_TIME_MAX_S, self.t);
        if t != self.t {
            self.t = t;
            self.retune();
        }
    }

    /// Change Ω (live tuning), keeping the state; out-of-range values are clamped,
    /// non-finite ones ignored.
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
            let [v, d] = self.xhat;
            let last_v = self.last_v;
            self.reset(v, d);
            self.last_v = last_v;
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
    pub fn error_transition(&self) -> [[f64; 2]; 2] {
        let t = self.t;
        match self.method {
            EsoDiscretisation::Current => {
                // rows: Φ_i − L_c,i Φ_0 with Φ = [[1, T], [0, 1]]
                [
                    [1.0 - self.lc[0], t - self.lc[0] * t],
                    [-self.lc[1], 1.0 - self.lc[1] * t],
                ]
            }
            EsoDiscretisation::Tustin => self.tustin.ad,
            EsoDiscretisation::ForwardEuler => [[1.0 - t * self.l[0], t], [-t * self.l[1], 1.0]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (trace, determinant) of a 2×2 matrix: z² − tr z + det.
    fn tr_det(m: &Mat2) -> (f64, f64) {
        (m[0][0] + m[1][1], m[0][0] * m[1][1] - m[0][1] * m[1][0])
    }

    fn assert_double_pole(m: &Mat2, p: f64) {
        let (tr, det) = tr_det(m);
        assert!(
            (tr - 2.0 * p).abs() < 1e-12 && (det - p * p).abs() < 1e-12,
            "tr {tr} det {det}, want double pole {p}"
        );
    }

    #[test]
    fn error_poles_of_each_discretisation() {
        for rate in [250.0, 500.0, 1000.0] {
            let t = 1.0 / rate;
            for w in [5.0, 20.0, 100.0, 1000.0] {
                let c = ReducedEso::new(w, t, EsoDiscretisation::Current);
                assert_double_pole(&c.error_transition(), (-w * t).exp());
                let tu = ReducedEso::new(w, t, EsoDiscretisation::Tustin);
                assert_double_pole(
                    &tu.error_transition(),
                    (1.0 - w * t / 2.0) / (1.0 + w * t / 2.0),
                );
                let e = ReducedEso::new(w, t, EsoDiscretisation::ForwardEuler);
                assert_double_pole(&e.error_transition(), 1.0 - w * t);
            }
        }
    }

    /// v̇ = d(t) + b·u integrated exactly; worst [v, d] errors over the last quarter.
    fn run_known_plant(method: EsoDiscretisation, w: f64, t: f64, n: usize, ramp: f64) -> [f64; 2] {
        let mut eso = ReducedEso::new(w, t, method);
        eso.reset(0.0, 0.0);
        let (mut v, mut d) = (0.0_f64, -9.81_f64);
        let mut worst = [0.0_f64; 2];
        for k in 0..n {
            let est = eso.update(v);
            if k >= 3 * n / 4 {
                worst[0] = worst[0].max((est[0] - v).abs());
                worst[1] = worst[1].max((est[1] - d).abs());
            }
            let bu = 9.81 + (k as f64 * t).sin();
            v += (d + bu) * t + 0.5 * ramp * t * t;
            d += ramp * t;
            eso.predict(bu);
        }
        worst
    }

    #[test]
    fn converges_to_constant_disturbance_for_every_discretisation() {
        for m in [EsoDiscretisation::Current, EsoDiscretisation::Tustin] {
            let worst = run_known_plant(m, 20.0, 0.004, 5000, 0.0);
            assert!(worst[0] < 1e-9 && worst[1] < 1e-7, "{m:?}: {worst:?}");
        }
        let worst = run_known_plant(EsoDiscretisation::ForwardEuler, 20.0, 0.004, 5000, 0.0);
        assert!(worst[0] < 1e-9 && worst[1] < 1e-7, "Euler: {worst:?}");
    }

    #[test]
    fn ramping_disturbance_lags_by_about_two_over_omega() {
        // A type-1 observer of d lags a ramp r by ≈ 2r/Ω in d̂ (second-order error poles).
        for rate in [250.0, 1000.0] {
            let worst = run_known_plant(EsoDiscretisation::Current, 20.0, 1.0 / rate, 20_000, 1.0);
            let expected = 2.0 / 20.0;
            assert!(
                (worst[1] - expected).abs() < 0.2 * expected,
                "rate {rate}: {worst:?} vs {expected}"
            );
        }
    }

    #[test]
    fn reset_then_update_with_same_measurement_is_bumpless() {
        for m in [
            EsoDiscretisation::Current,
            EsoDiscretisation::Tustin,
            EsoDiscretisation::ForwardEuler,
        ] {
            let mut eso = ReducedEso::new(20.0, 0.004, m);
            eso.reset(0.5, -9.81);
            let est = eso.update(0.5);
            assert!((est[0] - 0.5).abs() < 1e-12, "{m:?} {est:?}");
            assert!((est[1] + 9.81).abs() < 1e-12, "{m:?} {est:?}");
        }
    }

    #[test]
    fn missed_or_bad_measurements_propagate_open_loop_and_stay_finite() {
        let mut eso = ReducedEso::new(20.0, 0.004, EsoDiscretisation::Current);
        eso.reset(1.0, 0.5);
        eso.update(1.0);
        eso.predict(0.0);
        eso.predict(f64::INFINITY); // no update in between, bad input taken as zero
        eso.update(f64::NAN);
        let est = eso.estimate();
        assert!((est[0] - (1.0 + 0.5 * 0.008)).abs() < 1e-12, "{est:?}");
        assert!((est[1] - 0.5).abs() < 1e-12, "{est:?}");
    }

    #[test]
    fn retuning_keeps_state_and_clamps() {
        let mut eso = ReducedEso::new(20.0, 0.004, EsoDiscretisation::Current);
        eso.reset(3.0, 1.0);
        eso.set_bandwidth(50.0);
        eso.set_sample_time(f64::NAN);
        eso.set_method(EsoDiscretisation::Tustin);
        assert_eq!(eso.estimate(), [3.0, 1.0]);
        assert_eq!(eso.sample_time(), 0.004);
        assert_eq!(eso.bandwidth(), 50.0);
        assert_eq!(eso.method(), EsoDiscretisation::Tustin);
        eso.set_bandwidth(1e9);
        assert_eq!(eso.bandwidth(), OMEGA_MAX_RAD_S);
        assert!(ReducedEso::try_new(0.0, 0.004, EsoDiscretisation::Current).is_err());
        assert!(ReducedEso::try_new(20.0, f64::NAN, EsoDiscretisation::Current).is_err());
    }
}
