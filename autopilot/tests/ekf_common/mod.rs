//! Shared harness of the EKF tests: analytic trajectories (truth), seeded sensor models
//! (IMU with white noise, turn-on biases and random walks; GNSS with latency; baro with a
//! drifting bias; magnetometer; motion capture), a runner that feeds an [`Ekf`] the way the
//! autopilot will, and the error / NEES / χ² helpers.
//!
//! Frames as in the autopilot: inertial x north, y west, z up; body x fwd, y left, z up;
//! SI units. Everything random comes from one `ChaCha8Rng` seeded by the test.

#![allow(dead_code)] // each test binary uses a different subset
#![allow(clippy::needless_range_loop)] // index loops read like the vector equations
#![allow(clippy::field_reassign_with_default)] // parameters derived field by field
#![allow(clippy::excessive_precision)] // published coefficients quoted in full

use std::collections::VecDeque;

use autopilot::estimation::ekf::math::{self, Mat3, Quat, Vec3};
use autopilot::estimation::ekf::predict::GRAVITY_M_S2;
use autopilot::estimation::ekf::state::{idx, NominalState, N};
use autopilot::estimation::ekf::{
    BaroSample, Ekf, EkfParams, GpsSample, ImuSample, InitialStd, MagSample, MocapSample,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The true kinematic state at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    pub t: f64,
    pub p: Vec3,
    pub v: Vec3,
    pub r: Mat3,
    pub q: Quat,
    /// Body rate, rad/s.
    pub omega: Vec3,
    /// Specific force, body, m/s².
    pub f: Vec3,
}

/// A trajectory: position, velocity, acceleration and attitude as functions of time.
pub trait Trajectory {
    /// Position, velocity, acceleration (inertial) and attitude at `t`.
    fn kinematics(&self, t: f64) -> (Vec3, Vec3, Vec3, Mat3);

    /// The full truth, the body rate from a central difference of the attitude.
    fn truth(&self, t: f64) -> Truth {
        let (p, v, a, r) = self.kinematics(t);
        let h = 1e-5;
        let rp = self.kinematics(t + h).3;
        let rm = self.kinematics(t - h).3;
        // Ω× = Rᵀ·Ṙ
        let mut rdot = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                rdot[i][j] = (rp[i][j] - rm[i][j]) / (2.0 * h);
            }
        }
        let w = math::mat_mul(&math::transpose(&r), &rdot);
        let omega = [
            0.5 * (w[2][1] - w[1][2]),
            0.5 * (w[0][2] - w[2][0]),
            0.5 * (w[1][0] - w[0][1]),
        ];
        let mut acc = a;
        acc[2] += GRAVITY_M_S2;
        let f = math::mat_t_vec(&r, acc);
        Truth {
            t,
            p,
            v,
            r,
            q: quat_from_rotation(&r),
            omega,
            f,
        }
    }
}

/// A unit quaternion of a rotation matrix (Shepperd's method).
pub fn quat_from_rotation(r: &Mat3) -> Quat {
    let tr = r[0][0] + r[1][1] + r[2][2];
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [
            0.25 * s,
            (r[2][1] - r[1][2]) / s,
            (r[0][2] - r[2][0]) / s,
            (r[1][0] - r[0][1]) / s,
        ]
    } else if r[0][0] > r[1][1] && r[0][0] > r[2][2] {
        let s = (1.0 + r[0][0] - r[1][1] - r[2][2]).sqrt() * 2.0;
        [
            (r[2][1] - r[1][2]) / s,
            0.25 * s,
            (r[0][1] + r[1][0]) / s,
            (r[0][2] + r[2][0]) / s,
        ]
    } else if r[1][1] > r[2][2] {
        let s = (1.0 + r[1][1] - r[0][0] - r[2][2]).sqrt() * 2.0;
        [
            (r[0][2] - r[2][0]) / s,
            (r[0][1] + r[1][0]) / s,
            0.25 * s,
            (r[1][2] + r[2][1]) / s,
        ]
    } else {
        let s = (1.0 + r[2][2] - r[0][0] - r[1][1]).sqrt() * 2.0;
        [
            (r[1][0] - r[0][1]) / s,
            (r[0][2] + r[2][0]) / s,
            (r[1][2] + r[2][1]) / s,
            0.25 * s,
        ]
    };
    math::quat_normalise(q)
}

/// The attitude of a multicopter producing acceleration `a` with heading `yaw`: body z
/// along the thrust a + g·e_z, body x as close to the heading as that allows.
pub fn multicopter_attitude(a: Vec3, yaw: f64) -> Mat3 {
    let mut t = a;
    t[2] += GRAVITY_M_S2;
    let zb = math::scale(t, 1.0 / math::norm(t));
    let xc = [yaw.cos(), yaw.sin(), 0.0];
    let yb = math::cross(zb, xc);
    let yb = math::scale(yb, 1.0 / math::norm(yb));
    let xb = math::cross(yb, zb);
    [
        [xb[0], yb[0], zb[0]],
        [xb[1], yb[1], zb[1]],
        [xb[2], yb[2], zb[2]],
    ]
}

/// Sums of sines per axis plus a yaw profile: a flying multicopter that accelerates in
/// every direction and turns, so every state is excited.
#[derive(Debug, Clone)]
pub struct Manoeuvre {
    /// Per axis: (amplitude m, angular frequency rad/s, phase rad) terms.
    pub terms: [Vec<(f64, f64, f64)>; 3],
    /// Mean position, m.
    pub centre: Vec3,
    /// Yaw: ψ0 + rate·t + amp·sin(freq·t).
    pub yaw: (f64, f64, f64, f64),
}

impl Manoeuvre {
    /// A figure-of-eight-like flight around (0, 0, 10 m), ±8 m, turning slowly.
    pub fn figure_eight() -> Self {
        Self {
            terms: [
                vec![(8.0, 0.25, 0.0), (1.5, 0.9, 0.3)],
                vec![(6.0, 0.5, 0.0), (1.0, 1.3, 1.0)],
                vec![(2.0, 0.35, 0.5), (0.5, 1.7, 0.0)],
            ],
            centre: [0.0, 0.0, 10.0],
            yaw: (0.3, 0.05, 1.2, 0.2),
        }
    }

    /// A near-hover: millimetre-scale motion, constant heading (yaw unobservable without a
    /// heading sensor).
    pub fn hover() -> Self {
        Self {
            terms: [
                vec![(0.02, 0.3, 0.0)],
                vec![(0.02, 0.4, 1.0)],
                vec![(0.02, 0.5, 0.0)],
            ],
            centre: [0.0, 0.0, 10.0],
            yaw: (0.5, 0.0, 0.0, 0.0),
        }
    }
}

impl Trajectory for Manoeuvre {
    fn kinematics(&self, t: f64) -> (Vec3, Vec3, Vec3, Mat3) {
        let mut p = self.centre;
        let mut v = [0.0; 3];
        let mut a = [0.0; 3];
        for k in 0..3 {
            for &(amp, w, ph) in &self.terms[k] {
                let (s, c) = (w * t + ph).sin_cos();
                p[k] += amp * s;
                v[k] += amp * w * c;
                a[k] -= amp * w * w * s;
            }
        }
        let (y0, rate, amp, w) = self.yaw;
        let yaw = y0 + rate * t + amp * (w * t).sin();
        (p, v, a, multicopter_attitude(a, yaw))
    }
}

/// Standing still at a pose.
#[derive(Debug, Clone, Copy)]
pub struct Still {
    pub p: Vec3,
    pub euler: Vec3,
}

impl Trajectory for Still {
    fn kinematics(&self, _t: f64) -> (Vec3, Vec3, Vec3, Mat3) {
        (
            self.p,
            [0.0; 3],
            [0.0; 3],
            math::quat_to_rotation(math::quat_from_euler(self.euler)),
        )
    }
}

/// IMU model.
#[derive(Debug, Clone, Copy)]
pub struct ImuConfig {
    pub rate_hz: f64,
    /// White-noise densities.
    pub gyro_nd: f64,
    pub accel_nd: f64,
    /// Bias random-walk densities.
    pub gyro_rw: f64,
    pub accel_rw: f64,
    /// Turn-on biases.
    pub gyro_bias0: Vec3,
    pub accel_bias0: Vec3,
}

/// GNSS model (white errors, so that the filter's model is the truth's).
#[derive(Debug, Clone, Copy)]
pub struct GpsConfig {
    pub rate_hz: f64,
    pub delay_s: f64,
    pub sigma_h: f64,
    pub sigma_v: f64,
    pub sigma_vel: f64,
}

/// Barometer model.
#[derive(Debug, Clone, Copy)]
pub struct BaroConfig {
    pub rate_hz: f64,
    pub sigma: f64,
    pub bias0: f64,
    pub bias_rw: f64,
}

/// Magnetometer model.
#[derive(Debug, Clone, Copy)]
pub struct MagConfig {
    pub rate_hz: f64,
    /// Per-axis vector noise, same unit as the field.
    pub sigma: f64,
    pub strength: f64,
    pub inclination_rad: f64,
    pub declination_rad: f64,
}

impl MagConfig {
    /// The earth field in the paper frame.
    pub fn earth_field(&self) -> Vec3 {
        let (si, ci) = self.inclination_rad.sin_cos();
        let (sd, cd) = self.declination_rad.sin_cos();
        math::scale([ci * cd, -ci * sd, -si], self.strength)
    }

    /// Heading noise equivalent to the vector noise, rad.
    pub fn heading_sigma(&self) -> f64 {
        self.sigma / (self.strength * self.inclination_rad.cos())
    }
}

/// Motion-capture model.
#[derive(Debug, Clone, Copy)]
pub struct MocapConfig {
    pub rate_hz: f64,
    pub delay_s: f64,
    pub sigma_pos: f64,
    pub sigma_ang: f64,
}

/// The whole suite.
#[derive(Debug, Clone, Copy)]
pub struct Sensors {
    pub imu: ImuConfig,
    pub gps: Option<GpsConfig>,
    pub baro: Option<BaroConfig>,
    pub mag: Option<MagConfig>,
    pub mocap: Option<MocapConfig>,
}

impl Sensors {
    /// A GNSS/baro/mag suite at realistic levels (Gazebo's ADIS16448 IMU densities, consumer
    /// GNSS σ 0.5 m / 0.8 m / 0.1 m/s at 10 Hz with 100 ms latency, baro 0.3 m at 50 Hz,
    /// magnetometer 50 Hz), white errors, with the given turn-on biases.
    pub fn gps_suite(gyro_bias0: Vec3, accel_bias0: Vec3) -> Self {
        Self {
            imu: ImuConfig {
                rate_hz: 250.0,
                gyro_nd: 3.39e-4,
                accel_nd: 4.0e-3,
                gyro_rw: 3.88e-5,
                accel_rw: 6.0e-4,
                gyro_bias0,
                accel_bias0,
            },
            gps: Some(GpsConfig {
                rate_hz: 10.0,
                delay_s: 0.1,
                sigma_h: 0.5,
                sigma_v: 0.8,
                sigma_vel: 0.1,
            }),
            baro: Some(BaroConfig {
                rate_hz: 50.0,
                sigma: 0.3,
                bias0: 3.0,
                bias_rw: 0.005,
            }),
            mag: Some(MagConfig {
                rate_hz: 50.0,
                sigma: 0.005,
                strength: 0.5,
                inclination_rad: 60f64.to_radians(),
                declination_rad: 5f64.to_radians(),
            }),
            mocap: None,
        }
    }

    /// The EKF parameters that match this suite exactly (a consistent filter).
    pub fn matched_params(&self) -> EkfParams {
        let mut p = EkfParams::default();
        p.gyr_noise = self.imu.gyro_nd;
        p.acc_noise = self.imu.accel_nd;
        p.gyr_b_noise = self.imu.gyro_rw.max(1e-7);
        p.acc_b_noise = self.imu.accel_rw.max(1e-7);
        p.req_gps_h = 0.1;
        if let Some(g) = self.gps {
            p.gps_delay = g.delay_s * 1e3;
            p.gps_p_noise = g.sigma_h;
            p.gps_v_noise = g.sigma_vel;
        } else {
            p.gps_ctrl = 0.0;
        }
        if let Some(b) = self.baro {
            p.baro_noise = b.sigma;
            p.baro_b_noise = b.bias_rw.max(1e-6);
        } else {
            p.baro_ctrl = 0.0;
        }
        if let Some(m) = self.mag {
            p.head_noise = m.heading_sigma().max(0.01);
            p.mag_decl = m.declination_rad.to_degrees();
        } else {
            p.mag_type = 5.0;
        }
        if let Some(m) = self.mocap {
            p.ev_delay = m.delay_s * 1e3;
            p.evp_noise = m.sigma_pos;
            p.eva_noise = m.sigma_ang;
        } else {
            p.ev_ctrl = 0.0;
        }
        p
    }
}

/// Where the world's samples go: an [`Ekf`], or a recording to replay (benchmarks).
pub trait Sink {
    fn imu(&mut self, s: &ImuSample);
    fn gps(&mut self, t: f64, s: &GpsSample);
    fn baro(&mut self, t: f64, s: &BaroSample);
    fn mag(&mut self, t: f64, s: &MagSample);
    fn mocap(&mut self, t: f64, s: &MocapSample);
}

impl Sink for Ekf {
    fn imu(&mut self, s: &ImuSample) {
        self.push_imu(s);
    }
    fn gps(&mut self, t: f64, s: &GpsSample) {
        self.push_gps(t, s);
    }
    fn baro(&mut self, t: f64, s: &BaroSample) {
        self.push_baro(t, s);
    }
    fn mag(&mut self, t: f64, s: &MagSample) {
        self.push_mag(t, s);
    }
    fn mocap(&mut self, t: f64, s: &MocapSample) {
        self.push_mocap(t, s);
    }
}

/// One recorded input.
#[derive(Debug, Clone, Copy)]
pub enum Input {
    Imu(ImuSample),
    Gps(f64, GpsSample),
    Baro(f64, BaroSample),
    Mag(f64, MagSample),
    Mocap(f64, MocapSample),
}

impl Input {
    /// Push into an EKF.
    pub fn apply(&self, ekf: &mut Ekf) {
        match self {
            Input::Imu(s) => ekf.imu(s),
            Input::Gps(t, s) => ekf.gps(*t, s),
            Input::Baro(t, s) => ekf.baro(*t, s),
            Input::Mag(t, s) => ekf.mag(*t, s),
            Input::Mocap(t, s) => ekf.mocap(*t, s),
        }
    }
}

impl Sink for Vec<Input> {
    fn imu(&mut self, s: &ImuSample) {
        self.push(Input::Imu(*s));
    }
    fn gps(&mut self, t: f64, s: &GpsSample) {
        self.push(Input::Gps(t, *s));
    }
    fn baro(&mut self, t: f64, s: &BaroSample) {
        self.push(Input::Baro(t, *s));
    }
    fn mag(&mut self, t: f64, s: &MagSample) {
        self.push(Input::Mag(t, *s));
    }
    fn mocap(&mut self, t: f64, s: &MocapSample) {
        self.push(Input::Mocap(t, *s));
    }
}

/// One measurement waiting for its arrival time.
#[derive(Debug, Clone, Copy)]
pub enum Pending {
    Gps(GpsSample),
    Mocap(MocapSample),
}

/// What the runner hands the observer at every IMU tick.
#[derive(Debug, Clone, Copy)]
pub struct Tick {
    pub truth: Truth,
    pub gyro_bias: Vec3,
    pub accel_bias: Vec3,
    pub baro_bias: f64,
}

/// The simulated world: a trajectory and a sensor suite with their random state.
pub struct World<T: Trajectory> {
    pub traj: T,
    pub sensors: Sensors,
    rng: ChaCha8Rng,
    pub gyro_bias: Vec3,
    pub accel_bias: Vec3,
    pub baro_bias: f64,
    pending: VecDeque<(f64, Pending)>,
    k: u64,
    /// Recent truth bias history (t, gyro, accel, baro) for evaluating a delayed state.
    history: VecDeque<(f64, Vec3, Vec3, f64)>,
    /// GNSS samples are dropped while `t` is in one of these windows.
    pub gps_outages: Vec<(f64, f64)>,
    /// A GNSS position offset applied while `t` is in a window.
    pub gps_glitches: Vec<(f64, f64, Vec3)>,
    /// Corrupt inputs pushed at these times (non-finite values of every kind).
    pub corrupt_at: Vec<f64>,
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

impl<T: Trajectory> World<T> {
    pub fn new(traj: T, sensors: Sensors, seed: u64) -> Self {
        Self {
            traj,
            sensors,
            rng: ChaCha8Rng::seed_from_u64(seed),
            gyro_bias: sensors.imu.gyro_bias0,
            accel_bias: sensors.imu.accel_bias0,
            baro_bias: sensors.baro.map_or(0.0, |b| b.bias0),
            pending: VecDeque::new(),
            k: 0,
            history: VecDeque::new(),
            gps_outages: Vec::new(),
            gps_glitches: Vec::new(),
            corrupt_at: Vec::new(),
        }
    }

    pub fn dt(&self) -> f64 {
        1.0 / self.sensors.imu.rate_hz
    }

    /// Time of tick `k`.
    pub fn time(&self, k: u64) -> f64 {
        k as f64 * self.dt()
    }

    /// Truth biases at (the tick nearest) time `t` within the last second.
    pub fn biases_at(&self, t: f64) -> (Vec3, Vec3, f64) {
        let mut best = (self.gyro_bias, self.accel_bias, self.baro_bias);
        let mut best_d = f64::INFINITY;
        for &(th, g, a, b) in &self.history {
            let d = (th - t).abs();
            if d < best_d {
                best_d = d;
                best = (g, a, b);
            }
        }
        best
    }

    fn due(&self, k: u64, rate_hz: f64) -> bool {
        let every = (self.sensors.imu.rate_hz / rate_hz).round().max(1.0) as u64;
        k % every == 0
    }

    /// Advance one IMU tick: sample every sensor due, push into `ekf` (IMU first, then
    /// what has arrived), and return the tick's truth.
    pub fn step<S: Sink>(&mut self, ekf: &mut S) -> Tick {
        let k = self.k;
        self.k += 1;
        let dt = self.dt();
        let t = self.time(k);
        let truth = self.traj.truth(t);
        let imu = self.sensors.imu;
        // Bias random walks (per tick).
        for i in 0..3 {
            self.gyro_bias[i] += imu.gyro_rw * dt.sqrt() * gauss(&mut self.rng);
            self.accel_bias[i] += imu.accel_rw * dt.sqrt() * gauss(&mut self.rng);
        }
        let sg = imu.gyro_nd / dt.sqrt();
        let sa = imu.accel_nd / dt.sqrt();
        let mut gyro = [0.0; 3];
        let mut accel = [0.0; 3];
        for i in 0..3 {
            gyro[i] = truth.omega[i] + self.gyro_bias[i] + sg * gauss(&mut self.rng);
            accel[i] = truth.f[i] + self.accel_bias[i] + sa * gauss(&mut self.rng);
        }
        ekf.imu(&ImuSample {
            time_s: t,
            gyro_rad_s: gyro,
            accel_m_s2: accel,
        });
        if self.corrupt_at.iter().any(|&c| (c - t).abs() < 0.5 * dt) {
            push_corrupt(ekf, t);
        }
        if let Some(b) = self.sensors.baro {
            self.baro_bias += b.bias_rw * dt.sqrt() * gauss(&mut self.rng);
            if self.due(k, b.rate_hz) {
                let h = truth.p[2] + self.baro_bias + b.sigma * gauss(&mut self.rng);
                ekf.baro(t, &BaroSample { height_m: h });
            }
        }
        if let Some(m) = self.sensors.mag {
            if self.due(k, m.rate_hz) {
                let mut field = math::mat_t_vec(&truth.r, m.earth_field());
                for c in &mut field {
                    *c += m.sigma * gauss(&mut self.rng);
                }
                ekf.mag(t, &MagSample { field_body: field });
            }
        }
        if let Some(g) = self.sensors.gps {
            if self.due(k, g.rate_hz) && !self.gps_outages.iter().any(|&(a, b)| t >= a && t < b) {
                let mut pos = truth.p;
                pos[0] += g.sigma_h * gauss(&mut self.rng);
                pos[1] += g.sigma_h * gauss(&mut self.rng);
                pos[2] += g.sigma_v * gauss(&mut self.rng);
                for &(a, b, off) in &self.gps_glitches {
                    if t >= a && t < b {
                        pos = math::add(pos, off);
                    }
                }
                let mut vel = truth.v;
                for c in &mut vel {
                    *c += g.sigma_vel * gauss(&mut self.rng);
                }
                let s = GpsSample {
                    position_m: pos,
                    velocity_m_s: vel,
                    fix_type: 3,
                    satellites: 12,
                    eph_m: Some(g.sigma_h),
                    epv_m: Some(g.sigma_v),
                    sacc_m_s: Some(g.sigma_vel),
                };
                self.pending.push_back((t + g.delay_s, Pending::Gps(s)));
            }
        }
        if let Some(m) = self.sensors.mocap {
            if self.due(k, m.rate_hz) {
                let mut pos = truth.p;
                for c in &mut pos {
                    *c += m.sigma_pos * gauss(&mut self.rng);
                }
                let dtheta = [0, 1, 2].map(|_| m.sigma_ang * gauss(&mut self.rng));
                let q = math::quat_mul(truth.q, math::quat_from_rotation_vector(dtheta));
                let s = MocapSample {
                    position_m: pos,
                    attitude: q,
                    position_std_m: None,
                    angle_std_rad: None,
                };
                self.pending.push_back((t + m.delay_s, Pending::Mocap(s)));
            }
        }
        // Deliver what has arrived (the delays are multiples of the tick up to round-off).
        while self.pending.front().is_some_and(|(at, _)| *at <= t + 1e-9) {
            if let Some((_, m)) = self.pending.pop_front() {
                match m {
                    Pending::Gps(s) => ekf.gps(t, &s),
                    Pending::Mocap(s) => ekf.mocap(t, &s),
                }
            }
        }
        self.history
            .push_back((t, self.gyro_bias, self.accel_bias, self.baro_bias));
        while self.history.front().is_some_and(|h| t - h.0 > 1.0) {
            self.history.pop_front();
        }
        Tick {
            truth,
            gyro_bias: self.gyro_bias,
            accel_bias: self.accel_bias,
            baro_bias: self.baro_bias,
        }
    }
}

/// Push one non-finite sample of every kind.
pub fn push_corrupt<S: Sink>(ekf: &mut S, t: f64) {
    let nan = f64::NAN;
    ekf.imu(&ImuSample {
        time_s: t + 1e-6,
        gyro_rad_s: [nan, 0.0, 0.0],
        accel_m_s2: [0.0, 0.0, 9.81],
    });
    ekf.imu(&ImuSample {
        time_s: t + 1e-6,
        gyro_rad_s: [0.0; 3],
        accel_m_s2: [0.0, f64::INFINITY, 9.81],
    });
    ekf.gps(
        t,
        &GpsSample {
            position_m: [nan, 0.0, 0.0],
            fix_type: 3,
            satellites: 12,
            ..GpsSample::default()
        },
    );
    ekf.gps(
        t,
        &GpsSample {
            eph_m: Some(nan),
            fix_type: 3,
            satellites: 12,
            ..GpsSample::default()
        },
    );
    ekf.baro(
        t,
        &BaroSample {
            height_m: f64::INFINITY,
        },
    );
    ekf.mag(
        t,
        &MagSample {
            field_body: [0.0, nan, 0.0],
        },
    );
    ekf.mag(
        t,
        &MagSample {
            field_body: [0.0; 3],
        },
    );
    ekf.mocap(
        t,
        &MocapSample {
            attitude: [nan, 0.0, 0.0, 0.0],
            ..MocapSample::default()
        },
    );
    ekf.mocap(
        t,
        &MocapSample {
            attitude: [0.0; 4],
            ..MocapSample::default()
        },
    );
    ekf.baro(nan, &BaroSample { height_m: 1.0 });
}

/// Initialise `ekf` at the truth of `traj` at `t` (with the given errors added to the
/// position and yaw), biases zero, and the usual initial uncertainties.
pub fn initialise_near_truth(
    ekf: &mut Ekf,
    truth: &Truth,
    pos_err: Vec3,
    yaw_err: f64,
    std: &InitialStd,
) {
    let q = math::quat_mul(math::quat_about_z(yaw_err), truth.q);
    let x = NominalState {
        position_m: math::add(truth.p, pos_err),
        velocity_m_s: truth.v,
        attitude: q,
        ..NominalState::default()
    };
    assert!(ekf.initialise_at(truth.t, &x, std));
}

/// Initial uncertainties of a vehicle aligned on the ground before take-off.
pub fn usual_initial_std() -> InitialStd {
    InitialStd {
        position_m: 1.0,
        velocity_m_s: 0.5,
        tilt_rad: 0.05,
        yaw_rad: 0.2,
        gyro_bias_rad_s: 0.02,
        accel_bias_m_s2: 0.3,
        baro_bias_m: 5.0,
    }
}

/// The error state truth ⊖ estimate (delayed horizon) and its NEES, if the filter runs.
pub fn error_state(x: &NominalState, truth: &Truth, bg: Vec3, ba: Vec3, bb: f64) -> [f64; N] {
    let mut e = [0.0; N];
    let dtheta =
        math::rotation_vector_from_quat(math::quat_mul(math::quat_conj(x.attitude), truth.q));
    for k in 0..3 {
        e[idx::POS + k] = truth.p[k] - x.position_m[k];
        e[idx::VEL + k] = truth.v[k] - x.velocity_m_s[k];
        e[idx::ATT + k] = dtheta[k];
        e[idx::GYRO_BIAS + k] = bg[k] - x.gyro_bias_rad_s[k];
        e[idx::ACCEL_BIAS + k] = ba[k] - x.accel_bias_m_s2[k];
    }
    e[idx::BARO_BIAS] = bb - x.baro_bias_m;
    e
}

/// eᵀ·P⁻¹·e over the states in `states` (a Cholesky solve of that sub-block).
pub fn nees(p: &[[f64; N]; N], e: &[f64; N], states: &[usize]) -> f64 {
    let n = states.len();
    let mut a = vec![vec![0.0; n]; n];
    for (i, &si) in states.iter().enumerate() {
        for (j, &sj) in states.iter().enumerate() {
            a[i][j] = p[si][sj];
        }
    }
    // Cholesky L·Lᵀ = A.
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                assert!(s > 0.0, "covariance not positive-definite");
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    // Solve L·y = e; NEES = |y|².
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = e[states[i]];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    y.iter().map(|v| v * v).sum()
}

/// χ²_k quantile for probability `p` (Wilson–Hilferty; relative error < 1 % for k ≥ 10).
pub fn chi2_quantile(k: f64, p: f64) -> f64 {
    let z = normal_quantile(p);
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Standard normal quantile (Acklam's rational approximation, |error| < 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    let a = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383577518672690e2,
        -3.066479806614716e1,
        2.506628277459239e0,
    ];
    let b = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    let c = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838e0,
        -2.549732539343734e0,
        4.374664141464968e0,
        2.938163982698783e0,
    ];
    let d = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996e0,
        3.754408661907416e0,
    ];
    let pl = 0.02425;
    if p < pl {
        let q = (-2.0 * p.ln()).sqrt();
        (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5])
            / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0)
    } else if p <= 1.0 - pl {
        let q = p - 0.5;
        let r = q * q;
        (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q
            / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0)
    } else {
        -normal_quantile(1.0 - p)
    }
}

/// Tilt error: the angle between the estimated and true directions of the vertical in the
/// body frame (Rᵀ·e_z, the third row of R), rad — a heading error does not enter it.
pub fn tilt_error(q_est: Quat, truth: &Truth) -> f64 {
    let re = math::quat_to_rotation(q_est);
    let c = re[2][0] * truth.r[2][0] + re[2][1] * truth.r[2][1] + re[2][2] * truth.r[2][2];
    c.clamp(-1.0, 1.0).acos()
}

/// Yaw error (estimate − truth), wrapped, rad.
pub fn yaw_error(q_est: Quat, truth: &Truth) -> f64 {
    math::wrap_pi(math::yaw_of(&math::quat_to_rotation(q_est)) - math::yaw_of(&truth.r))
}

/// Root mean square.
pub fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Horizontal distance.
pub fn horiz(a: Vec3, b: Vec3) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
