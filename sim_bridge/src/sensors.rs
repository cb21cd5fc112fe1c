//! # Sensors: true state → measurements, each on its own rate with seeded noise
//!
//! Input: the true plant state [`Truth`] after a physics step (paper frames: inertial x fwd,
//! y left, z up; body x fwd, y left, z up; SI units). Output: [`SensorReadings`], whose fields
//! are `Some` only when that sensor is due at `truth.time_s`:
//!
//! - **state** ("mocap-like", what the paper assumes measured): vehicle position and velocity
//!   (inertial, m, m/s), Euler angles [φ, θ, ψ] (rad, R = Rz(ψ)·Ry(θ)·Rx(φ), ERRATA eq. 15) and
//!   body rates ω (body, rad/s, eq. 7). Default 250 Hz.
//! - **imu** (what HIL_SENSOR carries): specific force f = Rᵀ(a − g⃗), g⃗ = [0, 0, −g]
//!   (body, m/s²; at rest level it reads [0, 0, +g]) and angular rate ω (body, rad/s).
//!   Default 250 Hz.
//! - **swing**: payload swing angles [θ_l, φ_l] (rad, eq. 2 convention), default 100 Hz with
//!   noise variance 0.01 rad² (paper Table 2, the CDKF's measurement noise).
//!
//! ## Noise
//! Additive zero-mean Gaussian, independent per component and per sample, drawn from one
//! [`NoiseStream`] per sensor (ids `noise::STREAM_*`), so a sensor's samples depend only on
//! the seed and on that sensor's own settings. Noise is applied when the global
//! `noise_enabled` **and** the sensor's own `noise_enabled` are true. The global default is
//! `true` (realism); a scenario reproducing the paper's cases 1 and 2 should switch it off
//! in its own configuration (or keep only the swing sensor's, which the paper models).
//!
//! ## When a sensor is due
//! Sensor k-th sample instants are t_k = k / rate_hz on the simulation clock (absolute time,
//! first at t = 0). A sensor is due at the first call whose time is ≥ t_k − 1 µs; after a
//! sample the next index is the first k with t_k > t + 1 µs. The 1 µs tolerance absorbs
//! floating-point round-off in accumulated sim time (≪ 1 µs over days) and is far below
//! the shortest physics step (10 µs, the 100 kHz limit), so at most one sample is taken per
//! call and a 250 Hz sensor at 1 kHz physics fires on exactly every 4th step. A rate of 0
//! disables the sensor. If time goes backwards (a new run on the same suite), the schedule
//! restarts from the new time.

use serde::{Deserialize, Serialize};

use crate::noise::{NoiseStream, STREAM_IMU, STREAM_STATE, STREAM_SWING};
use crate::truth::Truth;

/// Standard gravity used by [`SensorSuite::new`], m/s² (paper Table 1 value).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.81;

/// Due-time tolerance on the simulation clock, s (see the module header).
const DUE_TOLERANCE_S: f64 = 1e-6;

/// All sensor settings. Unknown keys are rejected; missing keys take the defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorParams {
    /// Global noise switch: false makes every sensor return the exact truth. Default true.
    pub noise_enabled: bool,
    /// The "mocap-like" vehicle state sensor.
    pub state: StateSensorParams,
    /// The inertial measurement unit.
    pub imu: ImuParams,
    /// The payload swing-angle sensor.
    pub swing: SwingSensorParams,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            noise_enabled: true,
            state: StateSensorParams::default(),
            imu: ImuParams::default(),
            swing: SwingSensorParams::default(),
        }
    }
}

/// Vehicle state sensor (position, velocity, attitude, body rates).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StateSensorParams {
    /// Sample rate, Hz (0 = off; at most the physics rate). Default 250.
    pub rate_hz: f64,
    /// This sensor's noise switch (ANDed with the global one). Default **false**: the paper
    /// assumes the vehicle state is measured (mocap-like), and the ADRC's ESO at its default
    /// bandwidth Ω = 1000 rad/s turns millimetres of position noise into tens of m/s² of
    /// "disturbance" (its gain on y is (1 − e^(−ΩT))³/T² ≈ 6·10⁴ s⁻² at 250 Hz). Switch it on
    /// for robustness studies together with a lower `ESO_OMEGA`.
    pub noise_enabled: bool,
    /// Position noise standard deviation per axis, m. Default 0.005.
    pub position_std_m: f64,
    /// Velocity noise standard deviation per axis, m/s. Default 0.01.
    pub velocity_std_m_s: f64,
    /// Euler-angle noise standard deviation per angle, rad. Default 0.002.
    pub attitude_std_rad: f64,
    /// Body-rate noise standard deviation per axis, rad/s. Default 0.005.
    pub body_rate_std_rad_s: f64,
}

impl Default for StateSensorParams {
    fn default() -> Self {
        Self {
            rate_hz: 250.0,
            noise_enabled: false,
            position_std_m: 0.005,
            velocity_std_m_s: 0.01,
            attitude_std_rad: 0.002,
            body_rate_std_rad_s: 0.005,
        }
    }
}

/// Inertial measurement unit (accelerometer + gyroscope, body frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuParams {
    /// Sample rate, Hz (0 = off; at most the physics rate). Default 250 (PX4's HIL_SENSOR rate).
    pub rate_hz: f64,
    /// This sensor's noise switch (ANDed with the global one). Default true.
    pub noise_enabled: bool,
    /// Specific-force noise standard deviation per axis, m/s². Default 0.05.
    pub accel_std_m_s2: f64,
    /// Angular-rate noise standard deviation per axis, rad/s. Default 0.005.
    pub gyro_std_rad_s: f64,
}

impl Default for ImuParams {
    fn default() -> Self {
        Self {
            rate_hz: 250.0,
            noise_enabled: true,
            accel_std_m_s2: 0.05,
            gyro_std_rad_s: 0.005,
        }
    }
}

/// Payload swing-angle sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SwingSensorParams {
    /// Sample rate, Hz (0 = off; at most the physics rate). Default 100 (paper: every 0.01 s).
    pub rate_hz: f64,
    /// This sensor's noise switch (ANDed with the global one). Default true.
    pub noise_enabled: bool,
    /// Noise variance per angle, rad² (a variance, as the paper gives it). Default 0.01
    /// (paper Table 2, i.e. σ = 0.1 rad).
    pub angle_variance_rad2: f64,
}

impl Default for SwingSensorParams {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            noise_enabled: true,
            angle_variance_rad2: 0.01,
        }
    }
}

/// One IMU sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImuSample {
    /// Simulation time of the sample, s.
    pub time_s: f64,
    /// Specific force Rᵀ(a − g⃗), g⃗ = [0, 0, −g], body frame (x fwd, y left, z up), m/s².
    pub specific_force_m_s2: [f64; 3],
    /// Angular rate ω, body frame, rad/s.
    pub angular_rate_rad_s: [f64; 3],
}

/// One "mocap-like" vehicle state sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StateSample {
    /// Simulation time of the sample, s.
    pub time_s: f64,
    /// Vehicle position, inertial (x fwd, y left, z up), m.
    pub position_m: [f64; 3],
    /// Vehicle velocity, inertial, m/s.
    pub velocity_m_s: [f64; 3],
    /// Euler angles [φ roll, θ pitch, ψ yaw], rad, R = Rz(ψ)·Ry(θ)·Rx(φ).
    pub euler_rad: [f64; 3],
    /// Body angular rates ω, body frame, rad/s.
    pub body_rate_rad_s: [f64; 3],
}

/// One payload swing-angle sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SwingSample {
    /// Simulation time of the sample, s.
    pub time_s: f64,
    /// Swing angles [θ_l, φ_l], rad (eq. 2 convention).
    pub swing_rad: [f64; 2],
}

/// What the sensors produced at one instant; `None` = that sensor was not due.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorReadings {
    /// IMU sample, when due.
    pub imu: Option<ImuSample>,
    /// Vehicle state sample, when due.
    pub state: Option<StateSample>,
    /// Swing-angle sample, when due.
    pub swing: Option<SwingSample>,
}

/// Sample instants t_k = k / rate on the simulation clock (see the module header).
#[derive(Debug, Clone, Copy)]
struct RateSchedule {
    rate_hz: f64,
    /// Index of the next sample instant; `None` until the first call.
    next_k: Option<u64>,
    last_time_s: f64,
}

impl RateSchedule {
    fn new(rate_hz: f64) -> Self {
        Self {
            rate_hz,
            next_k: None,
            last_time_s: f64::NEG_INFINITY,
        }
    }

    fn reset(&mut self) {
        self.next_k = None;
        self.last_time_s = f64::NEG_INFINITY;
    }

    /// True (and the schedule advances) when a sample is due at `time_s`.
    fn due(&mut self, time_s: f64) -> bool {
        if !(self.rate_hz > 0.0 && self.rate_hz.is_finite() && time_s.is_finite()) {
            return false;
        }
        if time_s + DUE_TOLERANCE_S < self.last_time_s {
            self.next_k = None; // time went backwards: a new run
        }
        self.last_time_s = time_s;
        let k = match self.next_k {
            Some(k) => k,
            // First k with t_k ≥ t − tol (negative times wait for t_0 = 0).
            None => ((time_s - DUE_TOLERANCE_S) * self.rate_hz).ceil().max(0.0) as u64,
        };
        self.next_k = Some(k);
        let t_k = k as f64 / self.rate_hz;
        if time_s + DUE_TOLERANCE_S >= t_k {
            // First k with t_k > t + tol; also skips instants missed by a jump in time.
            let next = ((time_s + DUE_TOLERANCE_S) * self.rate_hz).floor() as u64 + 1;
            self.next_k = Some(next.max(k + 1));
            true
        } else {
            false
        }
    }
}

/// The sensor set of one run: schedules and noise streams.
#[derive(Debug, Clone)]
pub struct SensorSuite {
    params: SensorParams,
    gravity_m_s2: f64,
    state_schedule: RateSchedule,
    imu_schedule: RateSchedule,
    swing_schedule: RateSchedule,
    state_noise: NoiseStream,
    imu_noise: NoiseStream,
    swing_noise: NoiseStream,
}

impl SensorSuite {
    /// Sensors for a run seeded with `seed`, with g = [`STANDARD_GRAVITY_M_S2`] for the IMU.
    /// Use [`SensorSuite::with_gravity`] (or `PlantConfig::sensor_suite`) when the plant's g
    /// differs.
    pub fn new(p: &SensorParams, seed: u64) -> Self {
        Self::with_gravity(p, seed, STANDARD_GRAVITY_M_S2)
    }

    /// Sensors whose IMU uses gravity `gravity_m_s2` (m/s², the plant's g).
    pub fn with_gravity(p: &SensorParams, seed: u64, gravity_m_s2: f64) -> Self {
        Self {
            params: *p,
            gravity_m_s2,
            state_schedule: RateSchedule::new(p.state.rate_hz),
            imu_schedule: RateSchedule::new(p.imu.rate_hz),
            swing_schedule: RateSchedule::new(p.swing.rate_hz),
            state_noise: NoiseStream::new(seed, STREAM_STATE),
            imu_noise: NoiseStream::new(seed, STREAM_IMU),
            swing_noise: NoiseStream::new(seed, STREAM_SWING),
        }
    }

    /// The settings in use.
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// Restarts every schedule (the next call samples every sensor whose instant it is).
    /// The noise streams continue.
    pub fn reset_schedules(&mut self) {
        self.state_schedule.reset();
        self.imu_schedule.reset();
        self.swing_schedule.reset();
    }

    /// Measures `truth`; each field is `Some` only when that sensor is due at
    /// `truth.time_s`. Call once per physics step, with non-decreasing time.
    pub fn sample(&mut self, truth: &Truth) -> SensorReadings {
        let t = truth.time_s;
        let p = &self.params;
        let v = &truth.vehicle;
        let mut out = SensorReadings::default();

        if self.state_schedule.due(t) {
            let mut s = StateSample {
                time_s: t,
                position_m: v.position_m,
                velocity_m_s: v.velocity_m_s,
                euler_rad: v.euler_rad,
                body_rate_rad_s: v.body_rate_rad_s,
            };
            if p.noise_enabled && p.state.noise_enabled {
                let n = &mut self.state_noise;
                s.position_m = n.perturb(s.position_m, p.state.position_std_m);
                s.velocity_m_s = n.perturb(s.velocity_m_s, p.state.velocity_std_m_s);
                s.euler_rad = n.perturb(s.euler_rad, p.state.attitude_std_rad);
                s.body_rate_rad_s = n.perturb(s.body_rate_rad_s, p.state.body_rate_std_rad_s);
            }
            out.state = Some(s);
        }

        if self.imu_schedule.due(t) {
            let a = v.acceleration_m_s2;
            // a − g⃗ with g⃗ = [0, 0, −g], then into the body frame.
            let inertial = [a[0], a[1], a[2] + self.gravity_m_s2];
            let mut s = ImuSample {
                time_s: t,
                specific_force_m_s2: inertial_to_body(v.euler_rad, inertial),
                angular_rate_rad_s: v.body_rate_rad_s,
            };
            if p.noise_enabled && p.imu.noise_enabled {
                let n = &mut self.imu_noise;
                s.specific_force_m_s2 = n.perturb(s.specific_force_m_s2, p.imu.accel_std_m_s2);
                s.angular_rate_rad_s = n.perturb(s.angular_rate_rad_s, p.imu.gyro_std_rad_s);
            }
            out.imu = Some(s);
        }

        if self.swing_schedule.due(t) {
            let mut s = SwingSample {
                time_s: t,
                swing_rad: truth.payload.swing_rad,
            };
            if p.noise_enabled && p.swing.noise_enabled {
                let std = p.swing.angle_variance_rad2.max(0.0).sqrt();
                s.swing_rad = self.swing_noise.perturb(s.swing_rad, std);
            }
            out.swing = Some(s);
        }

        out
    }
}

/// Rᵀ·v with R = Rz(ψ)·Ry(θ)·Rx(φ) (body → inertial), i.e. an inertial vector in body axes.
pub fn inertial_to_body(euler_rad: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    let (sf, cf) = euler_rad[0].sin_cos();
    let (st, ct) = euler_rad[1].sin_cos();
    let (sp, cp) = euler_rad[2].sin_cos();
    let r = [
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ];
    let mut out = [0.0; 3];
    for (j, o) in out.iter_mut().enumerate() {
        *o = r[0][j] * v[0] + r[1][j] * v[1] + r[2][j] * v[2];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_first_sample_at_zero_then_every_period() {
        let mut s = RateSchedule::new(250.0);
        let fired: Vec<usize> = (0..=20)
            .filter(|&n| s.due(n as f64 * 1e-3))
            .collect::<Vec<_>>();
        assert_eq!(fired, vec![0, 4, 8, 12, 16, 20]);
    }

    #[test]
    fn schedule_restarts_when_time_goes_back() {
        let mut s = RateSchedule::new(100.0);
        assert!(s.due(0.0));
        assert!(!s.due(0.005));
        assert!(s.due(0.01));
        assert!(s.due(0.0)); // new run
        assert!(!s.due(0.001));
    }

    #[test]
    fn schedule_starting_late_waits_for_next_instant() {
        let mut s = RateSchedule::new(100.0);
        assert!(!s.due(0.0055));
        assert!(!s.due(0.0095));
        assert!(s.due(0.01));
    }

    #[test]
    fn zero_rate_never_fires() {
        let mut s = RateSchedule::new(0.0);
        assert!((0..100).all(|n| !s.due(n as f64 * 1e-3)));
    }
}
