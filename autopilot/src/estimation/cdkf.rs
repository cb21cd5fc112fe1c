//! # Continuous–discrete Kalman filter for one swing angle (paper 3.1, Table 2, ERRATA)
//!
//! Model (paper 3.1): Δφ̈ = −ω₀²·Δφ + w(t), w white with spectral density q_c
//! (rad²/s⁴·s, "0.25" of Table 2 — a density, ERRATA), measurement Δφ̃ = Δφ + v, var R
//! (0.01 rad², Table 2). State x = [Δφ, Δφ̇] (rad, rad/s), here deviations from the hanging
//! equilibrium, so Δφ = φ. One filter per swing angle (φ_l longitudinal, θ_l lateral).
//!
//! - `propagate(dt)`: exact solution of ẋ = Ax, Ṗ = AP + PAᵀ + G q_c Gᵀ over dt, A =
//!   [[0, 1], [−ω₀², 0]], G = [0, 1]ᵀ: Φ = e^{A dt} = [[c, s/ω₀], [−ω₀ s, c]] with
//!   c = cos ω₀dt, s = sin ω₀dt, and Q_d = ∫₀^dt Φ(τ) G q_c Gᵀ Φ(τ)ᵀ dτ in closed form.
//!   Call it at any rate (e.g. every control tick); the result does not depend on how the
//!   interval is split. Φ and Q_d are cached and reused while dt stays the same up to a
//!   relative 1e-9 (a fixed-rate caller's dt jitters by round-off only).
//! - `update(φ̃)`: discrete Kalman update at each measurement (100 Hz by default), Joseph
//!   form so that P stays symmetric positive definite.
//! - Outputs: `angle()` rad, `rate()` rad/s, `covariance()`.
//!
//! ω₀: [`PendulumModel::FixedPivot`] (paper default, ω₀² = g/l, 3.74 rad/s) or
//! [`PendulumModel::FreeVehicle`], the small-swing frequency with the vehicle free,
//! ω₀² = (g/l)(m_Q + m_l)/m_Q (4.46 rad/s, ERRATA) — an allowed improvement.

use serde::{Deserialize, Serialize};

use crate::types::ConfigError;

/// Which natural frequency the filter's pendulum model uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PendulumModel {
    /// Fixed pivot, ω₀² = g/l (the paper's model). Default.
    #[default]
    FixedPivot,
    /// Vehicle free to move, ω₀² = (g/l)(m_Q + m_l)/m_Q.
    FreeVehicle,
}

/// Parameters of the swing CDKF.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CdkfParams {
    /// Measurement noise variance R, rad². Default 0.01 (Table 2). Range (0, 10].
    pub measurement_variance_rad2: f64,
    /// Process-noise spectral density q_c, rad²/s³ (Table 2's 0.25). Default 0.25. Range [0, 1e4].
    pub process_noise_density: f64,
    /// Gravity g, m/s². Default 9.81. Range (0, 100].
    pub gravity_m_s2: f64,
    /// Cable length l, m. Default 0.7 (Table 1). Range (0, 100].
    pub cable_length_m: f64,
    /// Vehicle mass m_Q, kg, used only by [`PendulumModel::FreeVehicle`]. Default 1.2.
    pub vehicle_mass_kg: f64,
    /// Payload mass m_l, kg, used only by [`PendulumModel::FreeVehicle`]. Default 0.5.
    pub payload_mass_kg: f64,
    /// Pendulum model. Default [`PendulumModel::FixedPivot`].
    pub model: PendulumModel,
    /// Initial rate variance after `reset`, rad²/s². Default 1.0. Range (0, 1e6].
    pub initial_rate_variance_rad2_s2: f64,
}

impl Default for CdkfParams {
    fn default() -> Self {
        Self {
            measurement_variance_rad2: 0.01,
            process_noise_density: 0.25,
            gravity_m_s2: 9.81,
            cable_length_m: 0.7,
            vehicle_mass_kg: 1.2,
            payload_mass_kg: 0.5,
            model: PendulumModel::FixedPivot,
            initial_rate_variance_rad2_s2: 1.0,
        }
    }
}

impl CdkfParams {
    /// Check every field against its documented range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ConfigError::check(
            "measurement_variance_rad2",
            self.measurement_variance_rad2,
            1e-12,
            10.0,
        )?;
        ConfigError::check(
            "process_noise_density",
            self.process_noise_density,
            0.0,
            1e4,
        )?;
        ConfigError::check("gravity_m_s2", self.gravity_m_s2, 1e-6, 100.0)?;
        ConfigError::check("cable_length_m", self.cable_length_m, 1e-6, 100.0)?;
        ConfigError::check("vehicle_mass_kg", self.vehicle_mass_kg, 1e-6, 1e4)?;
        ConfigError::check("payload_mass_kg", self.payload_mass_kg, 0.0, 1e4)?;
        ConfigError::check(
            "initial_rate_variance_rad2_s2",
            self.initial_rate_variance_rad2_s2,
            1e-12,
            1e6,
        )
    }

    /// Natural frequency ω₀ of the filter model, rad/s.
    pub fn natural_frequency_rad_s(&self) -> f64 {
        let w2 = self.gravity_m_s2 / self.cable_length_m;
        match self.model {
            PendulumModel::FixedPivot => w2.sqrt(),
            PendulumModel::FreeVehicle => {
                (w2 * (self.vehicle_mass_kg + self.payload_mass_kg) / self.vehicle_mass_kg).sqrt()
            }
        }
    }
}

type Mat2 = [[f64; 2]; 2];

/// A·B
fn mul2(a: &Mat2, b: &Mat2) -> Mat2 {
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
}

/// A·Bᵀ
fn mul_abt(a: &Mat2, b: &Mat2) -> Mat2 {
    mul2(a, &[[b[0][0], b[1][0]], [b[0][1], b[1][1]]])
}

/// A + B
fn add2(a: &Mat2, b: &Mat2) -> Mat2 {
    [
        [a[0][0] + b[0][0], a[0][1] + b[0][1]],
        [a[1][0] + b[1][0], a[1][1] + b[1][1]],
    ]
}

/// Linear continuous–discrete Kalman filter for one swing angle and its rate.
#[derive(Debug, Clone)]
pub struct Cdkf {
    params: CdkfParams,
    w0: f64,
    x: [f64; 2],
    p: [[f64; 2]; 2],
    /// Transition Φ and process noise Q_d of the last `propagate`, and the dt they are for
    /// (NaN: none yet). A fixed-rate caller passes the same dt up to round-off every tick.
    disc: Discretisation,
}

/// Φ(dt) and Q_d(dt) of the pendulum model.
#[derive(Debug, Clone, Copy)]
struct Discretisation {
    dt_s: f64,
    phi: [[f64; 2]; 2],
    qd: [[f64; 2]; 2],
}

/// Relative dt change below which `propagate` reuses the cached Φ and Q_d (the jitter of
/// t_k − t_{k−1} on a fixed-rate clock is ~1e-12 relative: the model is then the same up
/// to round-off).
const DT_REUSE_REL_TOL: f64 = 1e-9;

impl Cdkf {
    /// Filter with `p`; invalid fields are replaced by their defaults (use
    /// [`CdkfParams::validate`] first to report them). Starts at rest, hanging straight.
    pub fn new(p: &CdkfParams) -> Self {
        let params = if p.validate().is_ok() {
            *p
        } else {
            CdkfParams::default()
        };
        let mut f = Self {
            w0: params.natural_frequency_rad_s(),
            params,
            x: [0.0; 2],
            p: [[0.0; 2]; 2],
            disc: Discretisation {
                dt_s: f64::NAN,
                phi: [[0.0; 2]; 2],
                qd: [[0.0; 2]; 2],
            },
        };
        f.reset(0.0);
        f
    }

    /// Like [`Cdkf::new`] but rejects invalid parameters.
    pub fn try_new(p: &CdkfParams) -> Result<Self, ConfigError> {
        p.validate()?;
        Ok(Self::new(p))
    }

    /// Restart at `angle` (rad) with zero rate; P = diag(R, initial rate variance).
    pub fn reset(&mut self, angle: f64) {
        self.x = [if angle.is_finite() { angle } else { 0.0 }, 0.0];
        self.p = [
            [self.params.measurement_variance_rad2, 0.0],
            [0.0, self.params.initial_rate_variance_rad2_s2],
        ];
    }

    /// Propagate state and covariance exactly over `dt_s` seconds. Non-finite or
    /// non-positive `dt_s` is ignored.
    pub fn propagate(&mut self, dt_s: f64) {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        // False while no dt is cached yet (NaN).
        let reuse = (dt_s - self.disc.dt_s).abs() <= DT_REUSE_REL_TOL * self.disc.dt_s;
        if !reuse {
            self.disc = self.discretise(dt_s);
        }
        let Discretisation { phi, qd, .. } = self.disc;
        self.x = [
            phi[0][0] * self.x[0] + phi[0][1] * self.x[1],
            phi[1][0] * self.x[0] + phi[1][1] * self.x[1],
        ];
        // P ← Φ P Φᵀ + Q_d
        let np = add2(&mul_abt(&mul2(&phi, &self.p), &phi), &qd);
        self.set_p_symmetric(np);
    }

    /// Φ and Q_d for a step of `dt_s` (> 0).
    fn discretise(&self, dt_s: f64) -> Discretisation {
        let w = self.w0;
        let x = w * dt_s;
        let (s, c) = x.sin_cos();
        let phi = [[c, s / w], [-w * s, c]];
        let q = self.params.process_noise_density;
        // ∫ sin²(wτ)/w² dτ = (x − sin x cos x)/(2w³); series for small x avoids cancellation.
        let sin2_int = if x < 1e-3 {
            dt_s * dt_s * dt_s * (1.0 / 3.0 - x * x / 15.0)
        } else {
            (x - s * c) / (2.0 * w * w * w)
        };
        let qd = [
            [q * sin2_int, q * s * s / (2.0 * w * w)],
            [q * s * s / (2.0 * w * w), q * (x + s * c) / (2.0 * w)],
        ];
        Discretisation { dt_s, phi, qd }
    }

    /// Kalman update with a measured angle (rad); a non-finite measurement is ignored.
    pub fn update(&mut self, measured_angle_rad: f64) {
        if !measured_angle_rad.is_finite() {
            return;
        }
        let r = self.params.measurement_variance_rad2;
        let s = self.p[0][0] + r;
        let k = [self.p[0][0] / s, self.p[1][0] / s];
        let innov = measured_angle_rad - self.x[0];
        self.x[0] += k[0] * innov;
        self.x[1] += k[1] * innov;
        // Joseph form: P ← (I − KH) P (I − KH)ᵀ + K R Kᵀ, H = [1, 0]
        let a = [[1.0 - k[0], 0.0], [-k[1], 1.0]];
        let krk = [
            [k[0] * r * k[0], k[0] * r * k[1]],
            [k[1] * r * k[0], k[1] * r * k[1]],
        ];
        let np = add2(&mul_abt(&mul2(&a, &self.p), &a), &krk);
        self.set_p_symmetric(np);
    }

    fn set_p_symmetric(&mut self, np: [[f64; 2]; 2]) {
        let off = 0.5 * (np[0][1] + np[1][0]);
        let p = [[np[0][0], off], [off, np[1][1]]];
        if p.iter().flatten().all(|v| v.is_finite()) && self.x.iter().all(|v| v.is_finite()) {
            self.p = p;
        } else {
            self.reset(0.0);
        }
    }

    /// Estimated swing angle, rad.
    pub fn angle(&self) -> f64 {
        self.x[0]
    }

    /// Estimated swing rate, rad/s.
    pub fn rate(&self) -> f64 {
        self.x[1]
    }

    /// Error covariance P of [angle, rate].
    pub fn covariance(&self) -> [[f64; 2]; 2] {
        self.p
    }

    /// Natural frequency ω₀ of the model, rad/s.
    pub fn natural_frequency_rad_s(&self) -> f64 {
        self.w0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_frequencies_match_errata() {
        let p = CdkfParams::default();
        assert!((p.natural_frequency_rad_s() - 3.7436).abs() < 1e-3);
        let free = CdkfParams {
            model: PendulumModel::FreeVehicle,
            ..p
        };
        assert!((free.natural_frequency_rad_s() - 4.4557).abs() < 1e-3);
    }

    #[test]
    fn propagation_is_exact_and_split_invariant() {
        // Given a filter at 0.1 rad, rate 0, without process noise
        let p = CdkfParams {
            process_noise_density: 0.0,
            ..CdkfParams::default()
        };
        let mut a = Cdkf::new(&p);
        a.reset(0.1);
        let mut b = a.clone();
        // When propagated over 1 s in one step or 250 steps
        a.propagate(1.0);
        for _ in 0..250 {
            b.propagate(0.004);
        }
        // Then both equal the analytic pendulum solution
        let w = p.natural_frequency_rad_s();
        assert!((a.angle() - 0.1 * w.cos()).abs() < 1e-12);
        assert!((a.rate() + 0.1 * w * w.sin()).abs() < 1e-12);
        assert!((a.angle() - b.angle()).abs() < 1e-12);
        for i in 0..2 {
            for j in 0..2 {
                assert!((a.covariance()[i][j] - b.covariance()[i][j]).abs() < 1e-10);
            }
        }
    }

    #[test]
    fn process_noise_covariance_is_split_invariant() {
        let p = CdkfParams::default();
        let mut a = Cdkf::new(&p);
        let mut b = a.clone();
        a.propagate(0.01);
        for _ in 0..10 {
            b.propagate(0.001);
        }
        let (pa, pb) = (a.covariance(), b.covariance());
        for i in 0..2 {
            for j in 0..2 {
                assert!((pa[i][j] - pb[i][j]).abs() < 1e-12, "{pa:?} {pb:?}");
            }
        }
    }

    #[test]
    fn bad_inputs_are_ignored() {
        let mut f = Cdkf::new(&CdkfParams::default());
        f.reset(0.2);
        f.update(f64::NAN);
        f.propagate(f64::INFINITY);
        f.propagate(-1.0);
        assert_eq!(f.angle(), 0.2);
        assert!(CdkfParams {
            cable_length_m: 0.0,
            ..CdkfParams::default()
        }
        .validate()
        .is_err());
    }

    #[test]
    fn params_serde_round_trip() {
        let p = CdkfParams {
            model: PendulumModel::FreeVehicle,
            ..CdkfParams::default()
        };
        let json = serde_json::to_string(&p).expect("serialise");
        assert_eq!(serde_json::from_str::<CdkfParams>(&json).expect("parse"), p);
        let partial: CdkfParams = serde_json::from_str("{}").expect("parse");
        assert_eq!(partial, CdkfParams::default());
    }
}
