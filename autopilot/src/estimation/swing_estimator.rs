//! # Swing estimator: cable direction and rate from the vehicle's own motion (+ swing sensor)
//!
//! Inputs per control tick ([`SwingEstimatorInput`]): the step dt (s), the measured Euler
//! angles [φ, θ, ψ] (rad, R = Rz(ψ)Ry(θ)Rx(φ)), the collective thrust u1 applied over the
//! last period (N, what the mixer produced at the previous tick: in lockstep the IMU sample
//! of this tick was taken under it), the IMU sample (specific force f_b, body frame, m/s²)
//! when one came, and a swing-sensor measurement (θ_l, φ_l, rad) when one came. On the
//! EKF's estimate the sample arrives with the EKF's accelerometer and gyro biases removed
//! ([`bias_corrected`], applied by the vehicle and the in-process runner): measured on
//! `mocap`, the raw MEMS sample's turn-on bias put the Case 1 swing < 2° at 1.55–1.59 s on
//! 2 of 4 seeds (ideal 1.14 s) and kept the Case 2 x error out of its 2 % band; corrected,
//! every figure is within 1.04 × ideal (`mission/tests/swing_controller.rs`).
//! Output ([`SwingObservation`]): the cable's unit vector c (vehicle → payload, inertial,
//! paper frame z up), its rate, the paper's swing angles θ_l, φ_l and their rates, and
//! which measurements were used ([`SourceUsed`]).
//!
//! ## Physics (massless taut cable, point payload; exact, not linearised)
//! - Vehicle: m_Q a_Q = u1 b3 + T c + m_Q g⃗ (b3 = R e3 the thrust axis, T ≥ 0 the tension),
//!   so the accelerometer's specific force, rotated to inertial axes, is
//!   R f_b = (u1 b3 + T c)/m_Q. Hence **d = R f_b − (u1/m_Q) b3 = (T/m_Q) c**: minus the
//!   known thrust, the specific force points along the cable, whatever the vehicle does.
//!   c = d/|d| is a measurement of the cable direction with no swing sensor
//!   (accelerometer noise σ_a gives σ_c ≈ σ_a/|d|; it loses observability as T → 0, so it
//!   is used only while m_Q|d| ≥ `min_tension_n`).
//! - Cable: l c̈ = a_l − a_Q projected across the cable, with a_l = g⃗ − (T/m_l) c:
//!   **c̈ = −(I − ccᵀ) R f_b / l − |ċ|² c** (the tension term is along c and drops out). With
//!   an IMU sample this needs only l; without one, R f_b is replaced by (u1/m_Q) b3, which
//!   the projection makes exact too (the form the paper's CDKF lacks: its fixed pivot gives
//!   3.74 rad/s where the free-vehicle swing is at 4.46 rad/s, ERRATA).
//!
//! ## Filter
//! State s = [c_x, c_y, ċ_x, ċ_y] (horizontal components; the payload hangs below,
//! c_z = −√(1 − c_x² − c_y²)). Prediction: the cable equation integrated over dt by the
//! midpoint rule with the input held; covariance with the linearisation
//! c̈_h ≈ −ω_e² c_h, ω_e² = −c·R f_b / l − |ċ|², and white process noise of density
//! `process_psd` on c̈_h (cable stretch, drag, thrust errors). Updates, both linear in s
//! (H = [I 0]): the accelerometer direction d_h/|d| (R = (σ_a/|d|)² I) and the swing
//! sensor's c_h(θ_l, φ_l) = (−cos θ_l sin φ_l, sin θ_l) (R = J R_angles Jᵀ), each used only
//! when [`SwingSource`] selects it. A measurement whose innovation exceeds a 5σ gate
//! (χ², 2 dof) is discarded.
//! While the cable is slack (only known with an IMU: m_Q|d| < `min_tension_n` for
//! longer than 0.2 s) the state is held at hanging and at rest, with its covariance reset.
//! Deterministic; no allocation.

use nalgebra::{Matrix2, Matrix4, Matrix4x2, Vector2, Vector4};
use serde::{Deserialize, Serialize};

use crate::estimation::ekf::estimator::EkfEstimate;
use crate::types::{ConfigError, ImuSample, SwingMeasurement};

/// The IMU sample `imu` with the EKF's accelerometer and gyro bias estimates removed (when
/// the filter runs), for the control core when it flies the EKF's estimate. Why: the
/// accelerometer direction this estimator reads is d = R f_b − (u1/m_Q) b3 = (T/m_Q) c, and
/// a MEMS accelerometer's turn-on bias (σ ≈ 0.2 m/s², the `mocap`/`gps` profiles) against
/// the cable pull T/m_Q ≈ m_l g / m_Q ≈ 4 m/s² (Table 1) would read as a ≈ 3° swing.
pub fn bias_corrected(imu: ImuSample, estimate: &EkfEstimate) -> ImuSample {
    if !estimate.valid {
        return imu;
    }
    ImuSample {
        specific_force_m_s2: std::array::from_fn(|k| {
            imu.specific_force_m_s2[k] - estimate.accel_bias_m_s2[k]
        }),
        gyro_rad_s: std::array::from_fn(|k| imu.gyro_rad_s[k] - estimate.gyro_bias_rad_s[k]),
    }
}

/// Which measurements the swing estimate uses (`SWING_SRC`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SwingSource {
    /// 0: the swing sensor only (angles; rates from the cable model).
    Sensor,
    /// 1: the vehicle's own accelerometer only (no swing sensor needed).
    Estimated,
    /// 2: both. Default.
    #[default]
    Fused,
}

impl SwingSource {
    /// From the `SWING_SRC` value.
    pub fn from_index(i: i64) -> Option<Self> {
        match i {
            0 => Some(Self::Sensor),
            1 => Some(Self::Estimated),
            2 => Some(Self::Fused),
            _ => None,
        }
    }

    /// The `SWING_SRC` value.
    pub fn index(self) -> i64 {
        match self {
            Self::Sensor => 0,
            Self::Estimated => 1,
            Self::Fused => 2,
        }
    }

    fn uses_sensor(self) -> bool {
        matches!(self, Self::Sensor | Self::Fused)
    }

    fn uses_accel(self) -> bool {
        matches!(self, Self::Estimated | Self::Fused)
    }
}

/// What the estimate rested on recently (telemetry `SW_SRC`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SourceUsed {
    /// 0: swing-sensor measurements only.
    Sensor,
    /// 1: accelerometer directions only.
    Estimated,
    /// 2: both.
    Fused,
    /// 3: no measurement within the last 0.5 s: model prediction only.
    #[default]
    Prediction,
    /// 4: the cable is slack: no swing (state held at hanging).
    Slack,
}

impl SourceUsed {
    /// The telemetry code.
    pub fn code(self) -> u8 {
        match self {
            Self::Sensor => 0,
            Self::Estimated => 1,
            Self::Fused => 2,
            Self::Prediction => 3,
            Self::Slack => 4,
        }
    }
}

/// Estimator settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SwingEstimatorConfig {
    /// Which measurements to use. Default fused.
    pub source: SwingSource,
    /// Cable length l, m (`PAY_CABLE_LEN`). Range (0, 1e3].
    pub cable_length_m: f64,
    /// Vehicle mass m_Q, kg (`VEH_MASS`). Range (0, 1e4].
    pub quad_mass_kg: f64,
    /// g, m/s². Range (0, 100].
    pub gravity_m_s2: f64,
    /// Swing-sensor angle variance, rad² (`SWE_R_SENS`). Default 0.01 (paper Table 2).
    pub sensor_variance_rad2: f64,
    /// Accelerometer noise σ per axis, m/s² (`SWE_ACC_STD`). Default 0.05.
    pub accel_std_m_s2: f64,
    /// Process noise density on c̈_h, 1/s³ (`SWE_Q`). Default 1.
    pub process_psd: f64,
    /// Smallest cable tension m_Q|d| at which the accelerometer direction is used, N
    /// (`SWE_T_MIN`). Default 0.5.
    pub min_tension_n: f64,
}

impl Default for SwingEstimatorConfig {
    fn default() -> Self {
        Self {
            source: SwingSource::Fused,
            cable_length_m: 0.7,
            quad_mass_kg: 1.2,
            gravity_m_s2: 9.81,
            sensor_variance_rad2: 0.01,
            accel_std_m_s2: 0.05,
            process_psd: 1.0,
            min_tension_n: 0.5,
        }
    }
}

impl SwingEstimatorConfig {
    /// Check every field against its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ConfigError::check("cable_length_m", self.cable_length_m, 1e-3, 1e3)?;
        ConfigError::check("quad_mass_kg", self.quad_mass_kg, 1e-6, 1e4)?;
        ConfigError::check("gravity_m_s2", self.gravity_m_s2, 1e-6, 100.0)?;
        ConfigError::check(
            "sensor_variance_rad2",
            self.sensor_variance_rad2,
            1e-12,
            10.0,
        )?;
        ConfigError::check("accel_std_m_s2", self.accel_std_m_s2, 1e-6, 100.0)?;
        ConfigError::check("process_psd", self.process_psd, 1e-9, 1e6)?;
        ConfigError::check("min_tension_n", self.min_tension_n, 0.0, 1e4)
    }
}

/// One tick's inputs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SwingEstimatorInput {
    /// Step since the last tick, s (> 0).
    pub dt_s: f64,
    /// Measured Euler angles [φ, θ, ψ], rad.
    pub euler_rad: [f64; 3],
    /// Collective thrust applied over the last period, N.
    pub thrust_n: f64,
    /// IMU sample of this tick, if any.
    pub imu: Option<ImuSample>,
    /// Swing-sensor measurement of this tick, if any.
    pub sensor: Option<SwingMeasurement>,
}

/// The estimate after a tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SwingObservation {
    /// Unit cable vector vehicle → payload, inertial (paper frame, z up).
    pub cable_dir: [f64; 3],
    /// Its rate, 1/s.
    pub cable_dir_rate: [f64; 3],
    /// Lateral swing θ_l, rad (eq. 2).
    pub theta_l_rad: f64,
    /// Longitudinal swing φ_l, rad.
    pub phi_l_rad: f64,
    /// θ̇_l, rad/s.
    pub theta_l_rate_rad_s: f64,
    /// φ̇_l, rad/s.
    pub phi_l_rate_rad_s: f64,
    /// What the estimate rests on.
    pub source_used: SourceUsed,
    /// An accelerometer direction was used this tick.
    pub accel_updated: bool,
    /// A swing-sensor measurement was used this tick.
    pub sensor_updated: bool,
}

/// Seconds without a measurement after which the estimate is "prediction only".
const STALE_S: f64 = 0.5;
/// Seconds of low tension after which the cable counts as slack.
const SLACK_S: f64 = 0.2;
/// χ² gate (2 dof) for 5σ.
const GATE_CHI2: f64 = 25.0;
/// Largest |c_h| kept (the payload stays below the vehicle: 84°).
const C_H_MAX: f64 = 0.995;

/// R = Rz(ψ)Ry(θ)Rx(φ) applied to a body vector.
fn body_to_inertial(euler: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    let (sf, cf) = euler[0].sin_cos();
    let (st, ct) = euler[1].sin_cos();
    let (sp, cp) = euler[2].sin_cos();
    let r = [
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ];
    [
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Full unit vector and its rate from the horizontal state.
fn full(s: &Vector4<f64>) -> ([f64; 3], [f64; 3]) {
    let (cx, cy) = (s[0], s[1]);
    let cz = -(1.0 - cx * cx - cy * cy).max(1e-4).sqrt();
    let vz = -(cx * s[2] + cy * s[3]) / cz;
    ([cx, cy, cz], [s[2], s[3], vz])
}

/// The paper's swing angles of a unit cable vector c = (−cos θ sin φ, sin θ, −cos θ cos φ).
pub fn angles_of(c: [f64; 3]) -> (f64, f64) {
    let theta = c[1].clamp(-1.0, 1.0).asin();
    let phi = (-c[0]).atan2(-c[2]);
    (theta, phi)
}

/// Horizontal cable components of the paper's swing angles.
pub fn horizontal_of(theta_l: f64, phi_l: f64) -> [f64; 2] {
    [-theta_l.cos() * phi_l.sin(), theta_l.sin()]
}

/// The swing estimator (one per vehicle).
#[derive(Debug, Clone, PartialEq)]
pub struct SwingEstimator {
    cfg: SwingEstimatorConfig,
    s: Vector4<f64>,
    p: Matrix4<f64>,
    since_sensor_s: f64,
    since_accel_s: f64,
    low_tension_s: f64,
    slack: bool,
    last: SwingObservation,
}

impl SwingEstimator {
    /// An estimator hanging at rest; invalid settings fall back to the defaults (use
    /// [`Self::try_new`] to report them).
    pub fn new(cfg: &SwingEstimatorConfig) -> Self {
        let cfg = if cfg.validate().is_ok() {
            *cfg
        } else {
            SwingEstimatorConfig::default()
        };
        let mut e = Self {
            cfg,
            s: Vector4::zeros(),
            p: Matrix4::identity(),
            since_sensor_s: f64::INFINITY,
            since_accel_s: f64::INFINITY,
            low_tension_s: 0.0,
            slack: false,
            last: SwingObservation::default(),
        };
        e.reset(None);
        e
    }

    /// Like [`Self::new`] but refuses invalid settings.
    pub fn try_new(cfg: &SwingEstimatorConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self::new(cfg))
    }

    /// The settings in use.
    pub fn config(&self) -> &SwingEstimatorConfig {
        &self.cfg
    }

    /// Live retuning; the state is kept.
    pub fn set_config(&mut self, cfg: &SwingEstimatorConfig) -> Result<(), ConfigError> {
        cfg.validate()?;
        self.cfg = *cfg;
        Ok(())
    }

    /// Restart at the given swing (at rest), or hanging when `None`.
    pub fn reset(&mut self, swing: Option<SwingMeasurement>) {
        let c = swing
            .filter(|m| m.theta_l_rad.is_finite() && m.phi_l_rad.is_finite())
            .map_or([0.0, 0.0], |m| horizontal_of(m.theta_l_rad, m.phi_l_rad));
        self.s = Vector4::new(c[0], c[1], 0.0, 0.0);
        // 0.1 rad on the direction, 1 rad/s on the rate.
        self.p = Matrix4::from_diagonal(&Vector4::new(0.01, 0.01, 1.0, 1.0));
        self.since_sensor_s = f64::INFINITY;
        self.since_accel_s = f64::INFINITY;
        self.low_tension_s = 0.0;
        self.slack = false;
        self.last = self.observation(false, false);
    }

    /// The last estimate.
    pub fn observation_last(&self) -> &SwingObservation {
        &self.last
    }

    /// Horizontal cable acceleration for state `s` under specific force `a` (inertial).
    fn accel(&self, s: &Vector4<f64>, a: [f64; 3]) -> Vector2<f64> {
        let (c, v) = full(s);
        let l = self.cfg.cable_length_m;
        let ca = dot(c, a);
        let v2 = dot(v, v);
        Vector2::new(
            -(a[0] - c[0] * ca) / l - v2 * c[0],
            -(a[1] - c[1] * ca) / l - v2 * c[1],
        )
    }

    fn predict(&mut self, dt: f64, a: [f64; 3]) {
        // Midpoint rule with the input held.
        let f = |s: &Vector4<f64>, acc: Vector2<f64>| Vector4::new(s[2], s[3], acc[0], acc[1]);
        let k1 = f(&self.s, self.accel(&self.s, a));
        let mid = self.s + k1 * (0.5 * dt);
        let k2 = f(&mid, self.accel(&mid, a));
        self.s += k2 * dt;
        // Keep the payload below the vehicle.
        let n = self.s[0].hypot(self.s[1]);
        if n > C_H_MAX {
            self.s[0] *= C_H_MAX / n;
            self.s[1] *= C_H_MAX / n;
        }
        let (c, v) = full(&self.s);
        let l = self.cfg.cable_length_m;
        let w2 = (-dot(c, a) / l - dot(v, v)).max(0.0);
        let mut fm = Matrix4::identity();
        fm[(0, 2)] = dt;
        fm[(1, 3)] = dt;
        fm[(2, 0)] = -w2 * dt;
        fm[(3, 1)] = -w2 * dt;
        let q = self.cfg.process_psd;
        let (q11, q12, q22) = (q * dt.powi(3) / 3.0, q * dt * dt / 2.0, q * dt);
        let mut qd = Matrix4::zeros();
        for i in 0..2 {
            qd[(i, i)] = q11;
            qd[(i, i + 2)] = q12;
            qd[(i + 2, i)] = q12;
            qd[(i + 2, i + 2)] = q22;
        }
        self.p = fm * self.p * fm.transpose() + qd;
    }

    /// Kalman update with z = c_h + noise (H = [I 0]); false if gated out or singular.
    fn update(&mut self, z: Vector2<f64>, r: Matrix2<f64>) -> bool {
        let h_s = Vector2::new(self.s[0], self.s[1]);
        let innov = z - h_s;
        let p_hh = self.p.fixed_view::<2, 2>(0, 0).into_owned();
        let s_mat = p_hh + r;
        let Some(s_inv) = s_mat.try_inverse() else {
            return false;
        };
        if (innov.transpose() * s_inv * innov)[0] > GATE_CHI2 {
            return false;
        }
        let p_xh: Matrix4x2<f64> = self.p.fixed_view::<4, 2>(0, 0).into_owned();
        let k = p_xh * s_inv;
        self.s += k * innov;
        // Joseph-free form with symmetrisation (the gain is optimal).
        self.p -= k * p_xh.transpose();
        self.p = 0.5 * (self.p + self.p.transpose());
        true
    }

    fn observation(&self, accel_updated: bool, sensor_updated: bool) -> SwingObservation {
        let (c, v) = full(&self.s);
        let (theta, phi) = angles_of(c);
        // θ = asin(c_y) → θ̇ = ċ_y / cos θ; φ = atan2(−c_x, −c_z) → φ̇ = (c_z ċ_x − c_x ċ_z)/(c_x² + c_z²).
        let ct = theta.cos().max(1e-6);
        let rho2 = (c[0] * c[0] + c[2] * c[2]).max(1e-12);
        let source_used = if self.slack {
            SourceUsed::Slack
        } else {
            match (
                self.since_sensor_s <= STALE_S,
                self.since_accel_s <= STALE_S,
            ) {
                (true, true) => SourceUsed::Fused,
                (true, false) => SourceUsed::Sensor,
                (false, true) => SourceUsed::Estimated,
                (false, false) => SourceUsed::Prediction,
            }
        };
        SwingObservation {
            cable_dir: c,
            cable_dir_rate: v,
            theta_l_rad: theta,
            phi_l_rad: phi,
            theta_l_rate_rad_s: v[1] / ct,
            phi_l_rate_rad_s: (c[2] * v[0] - c[0] * v[2]) / rho2,
            source_used,
            accel_updated,
            sensor_updated,
        }
    }

    /// One tick: predict over dt, then use the measurements [`SwingSource`] selects.
    pub fn step(&mut self, input: &SwingEstimatorInput) -> SwingObservation {
        let dt = input.dt_s;
        let e = input.euler_rad;
        if !(dt.is_finite() && dt > 0.0 && e.iter().all(|v| v.is_finite())) {
            return self.last;
        }
        let m_q = self.cfg.quad_mass_kg;
        let thrust = if input.thrust_n.is_finite() {
            input.thrust_n.max(0.0)
        } else {
            0.0
        };
        let b3 = body_to_inertial(e, [0.0, 0.0, 1.0]);
        let thrust_acc = b3.map(|c| c * thrust / m_q);
        let imu = input.imu.filter(|i| {
            i.specific_force_m_s2.iter().all(|v| v.is_finite())
                && i.gyro_rad_s.iter().all(|v| v.is_finite())
        });
        // The specific force in inertial axes: measured, or the thrust model.
        let (spec, d) = match imu {
            Some(i) => {
                let a = body_to_inertial(e, i.specific_force_m_s2);
                let d = [
                    a[0] - thrust_acc[0],
                    a[1] - thrust_acc[1],
                    a[2] - thrust_acc[2],
                ];
                (a, Some(d))
            }
            None => (thrust_acc, None),
        };

        // Slack detection (only observable with an IMU).
        if let Some(d) = d {
            let tension = m_q * dot(d, d).sqrt();
            if tension < self.cfg.min_tension_n {
                self.low_tension_s += dt;
            } else {
                self.low_tension_s = 0.0;
            }
            let slack = self.low_tension_s > SLACK_S;
            if slack && !self.slack {
                self.reset(None);
                self.low_tension_s = SLACK_S + dt;
            }
            self.slack = slack;
        }
        self.since_sensor_s += dt;
        self.since_accel_s += dt;
        if self.slack {
            self.last = self.observation(false, false);
            return self.last;
        }

        self.predict(dt, spec);

        let mut sensor_updated = false;
        if self.cfg.source.uses_sensor() {
            if let Some(m) = input
                .sensor
                .filter(|m| m.theta_l_rad.is_finite() && m.phi_l_rad.is_finite())
            {
                let (th, ph) = (m.theta_l_rad, m.phi_l_rad);
                let z = horizontal_of(th, ph);
                let (st, ct) = th.sin_cos();
                let (sp, cp) = ph.sin_cos();
                // ∂c_h/∂(θ_l, φ_l).
                let j = Matrix2::new(st * sp, -ct * cp, ct, 0.0);
                let r = j * j.transpose() * self.cfg.sensor_variance_rad2
                    + Matrix2::identity() * (1e-4 * self.cfg.sensor_variance_rad2);
                if self.update(Vector2::new(z[0], z[1]), r) {
                    sensor_updated = true;
                    self.since_sensor_s = 0.0;
                }
            }
        }
        let mut accel_updated = false;
        if self.cfg.source.uses_accel() {
            if let Some(d) = d {
                let n = dot(d, d).sqrt();
                if m_q * n >= self.cfg.min_tension_n && n > 0.0 {
                    let sigma = self.cfg.accel_std_m_s2 / n;
                    let r = Matrix2::identity() * (sigma * sigma);
                    if self.update(Vector2::new(d[0] / n, d[1] / n), r) {
                        accel_updated = true;
                        self.since_accel_s = 0.0;
                    }
                }
            }
        }
        if !self.s.iter().all(|v| v.is_finite()) || !self.p.iter().all(|v| v.is_finite()) {
            self.reset(None);
        }
        self.last = self.observation(accel_updated, sensor_updated);
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_round_trip() {
        for &(th, ph) in &[(0.0, 0.5), (0.3, -0.2), (-0.4, 0.1)] {
            let h = horizontal_of(th, ph);
            let cz = -(1.0 - h[0] * h[0] - h[1] * h[1]).sqrt();
            let (t2, p2) = angles_of([h[0], h[1], cz]);
            assert!((t2 - th).abs() < 1e-12 && (p2 - ph).abs() < 1e-12);
        }
    }

    /// The planar free vehicle with a level constant thrust u1 (exact): φ̈ = −u1 sin φ/(m_Q l)
    /// (ERRATA eq. 28 at θ = 0), tension T = μ(l φ̇² + (u1/m_Q) cos φ) with μ = m_l m_Q/M
    /// (the relative acceleration along the cable), accelerometer R f = (u1 e3 + T c)/m_Q.
    #[test]
    fn accelerometer_alone_recovers_the_swing() {
        // Given a 0.3 rad swing and an estimator fed only the accelerometer, Then it tracks
        // the angle and its rate.
        let (l, g, m_q, m_l) = (0.7, 9.81, 1.2, 0.5);
        let mu = m_l * m_q / (m_q + m_l);
        let u1 = (m_q + m_l) * g;
        let cfg = SwingEstimatorConfig {
            source: SwingSource::Estimated,
            ..SwingEstimatorConfig::default()
        };
        let mut est = SwingEstimator::new(&cfg);
        let (mut phi, mut rate) = (0.3_f64, 0.0_f64);
        let dt = 0.004;
        let mut worst = (0.0_f64, 0.0_f64);
        for k in 0..2500 {
            let c = [-phi.sin(), 0.0, -phi.cos()];
            let tension = mu * (l * rate * rate + (u1 / m_q) * phi.cos());
            let f = [tension * c[0] / m_q, 0.0, (u1 + tension * c[2]) / m_q];
            let o = est.step(&SwingEstimatorInput {
                dt_s: dt,
                euler_rad: [0.0; 3],
                thrust_n: u1,
                imu: Some(ImuSample {
                    specific_force_m_s2: f,
                    gyro_rad_s: [0.0; 3],
                }),
                sensor: None,
            });
            if k > 250 {
                worst.0 = worst.0.max((o.phi_l_rad - phi).abs());
                worst.1 = worst.1.max((o.phi_l_rate_rad_s - rate).abs());
            }
            assert_eq!(o.source_used, SourceUsed::Estimated);
            // Advance the truth by dt (small substeps).
            for _ in 0..40 {
                rate += -(u1 / (m_q * l)) * phi.sin() * dt / 40.0;
                phi += rate * dt / 40.0;
            }
        }
        assert!(worst.0 < 2e-3 && worst.1 < 0.05, "{worst:?}");
    }

    #[test]
    fn slack_cable_holds_the_estimate_at_hanging() {
        let mut est = SwingEstimator::new(&SwingEstimatorConfig::default());
        let mut o = SwingObservation::default();
        for _ in 0..100 {
            // Free fall of the vehicle with no thrust: specific force zero, no tension.
            o = est.step(&SwingEstimatorInput {
                dt_s: 0.004,
                euler_rad: [0.0; 3],
                thrust_n: 0.0,
                imu: Some(ImuSample::default()),
                sensor: Some(SwingMeasurement {
                    theta_l_rad: 0.0,
                    phi_l_rad: 1.0,
                }),
            });
        }
        assert_eq!(o.source_used, SourceUsed::Slack);
        assert_eq!(o.phi_l_rad, 0.0);
    }

    #[test]
    fn non_finite_input_keeps_the_last_estimate() {
        let mut est = SwingEstimator::new(&SwingEstimatorConfig::default());
        let before = *est.observation_last();
        let o = est.step(&SwingEstimatorInput {
            dt_s: f64::NAN,
            ..SwingEstimatorInput::default()
        });
        assert_eq!(o, before);
        let o = est.step(&SwingEstimatorInput {
            dt_s: 0.004,
            euler_rad: [0.0; 3],
            thrust_n: 16.0,
            imu: Some(ImuSample {
                specific_force_m_s2: [f64::NAN, 0.0, 9.81],
                gyro_rad_s: [0.0; 3],
            }),
            sensor: Some(SwingMeasurement {
                theta_l_rad: f64::INFINITY,
                phi_l_rad: 0.0,
            }),
        });
        assert!(o.phi_l_rad.is_finite() && o.theta_l_rad.is_finite());
    }

    #[test]
    fn the_ekf_biases_are_removed_only_from_a_running_filter() {
        // Given an IMU sample and an EKF estimate with biases, Then a valid estimate's
        // biases are subtracted and an invalid one leaves the sample as it came.
        let imu = ImuSample {
            specific_force_m_s2: [0.3, -0.2, 9.9],
            gyro_rad_s: [0.01, 0.02, 0.03],
        };
        let mut e = EkfEstimate {
            accel_bias_m_s2: [0.1, -0.2, 0.05],
            gyro_bias_rad_s: [0.01, 0.0, -0.01],
            ..EkfEstimate::default()
        };
        assert_eq!(bias_corrected(imu, &e), imu);
        e.valid = true;
        let c = bias_corrected(imu, &e);
        let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(c.specific_force_m_s2, [0.2, 0.0, 9.85]), "{c:?}");
        assert!(close(c.gyro_rad_s, [0.0, 0.02, 0.04]), "{c:?}");
    }
}
