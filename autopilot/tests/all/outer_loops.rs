//! Closed-loop sanity tests of the outer loops (ADRC, PBC + CDKF) on a small longitudinal
//! plant written here, independent of `sim_bridge`: the ERRATA closed-form x–z model
//! (states x_Q, z_Q, φ_l, θ), RK4 at 1 kHz, and the paper's nested pitch loop (3.3) with the
//! "kinematic" feed-forward (ERRATA): ω_d = −λθ(θ − θ_d), ω̇_d = −λθ·θ̇,
//! τ = I_yy(−λω(θ̇ − ω_d) + ω̇_d), evaluated at the control rate and held.
//!
//! Case 1 (ERRATA "What to expect"): hover at z = 10 m, payload released from φ_l = 30° at
//! rest, 60 s.

use autopilot::control::adrc::{Adrc, AdrcConfig, XInput};
use autopilot::control::pbc::{Pbc, PbcConfig, SwingEstimate};
use autopilot::estimation::cdkf::{Cdkf, CdkfParams};
use autopilot::estimation::eso::{EsoDiscretisation, EsoStructure};
use autopilot::types::{PositionSetpoint, VehicleState};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const MQ: f64 = 1.2;
const ML: f64 = 0.5;
const L: f64 = 0.7;
const G: f64 = 9.81;
const IYY: f64 = 1.367e-2;
const PHYSICS_HZ: usize = 1000;

/// [x, z, φ_l, θ, ẋ, ż, φ̇_l, θ̇]
type State = [f64; 8];

/// ERRATA closed form of the longitudinal model.
fn deriv(s: &State, u1: f64, tau: f64) -> State {
    let (phi, th, phid) = (s[2], s[3], s[6]);
    let m = MQ + ML;
    let xdd = (u1 * th.sin() + ML / MQ * u1 * (th - phi).sin() * phi.cos()
        - ML * L * phid * phid * phi.sin())
        / m;
    let zdd = (u1 * th.cos()
        - ML / MQ * u1 * (th - phi).sin() * phi.sin()
        - ML * L * phid * phid * phi.cos())
        / m
        - G;
    let phidd = -u1 * (phi - th).sin() / (MQ * L);
    [s[4], s[5], s[6], s[7], xdd, zdd, phidd, tau / IYY]
}

fn rk4(s: &State, u1: f64, tau: f64, h: f64) -> State {
    let add = |a: &State, k: &State, f: f64| {
        let mut o = *a;
        for i in 0..8 {
            o[i] += f * k[i];
        }
        o
    };
    let k1 = deriv(s, u1, tau);
    let k2 = deriv(&add(s, &k1, h / 2.0), u1, tau);
    let k3 = deriv(&add(s, &k2, h / 2.0), u1, tau);
    let k4 = deriv(&add(s, &k3, h), u1, tau);
    let mut o = *s;
    for i in 0..8 {
        o[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    o
}

fn vehicle_state(s: &State) -> VehicleState {
    VehicleState {
        position_m: [s[0], 0.0, s[1]],
        velocity_m_s: [s[4], 0.0, s[5]],
        euler_rad: [0.0, s[3], 0.0],
        body_rate_rad_s: [0.0, s[7], 0.0],
    }
}

fn hover_setpoint() -> PositionSetpoint {
    PositionSetpoint {
        position_m: [0.0, 0.0, 10.0],
        ..PositionSetpoint::default()
    }
}

/// What one run produced.
#[derive(Debug)]
struct Outcome {
    /// The run left the bounds (|position error| > 50 m, |φ_l| > 90°) or went non-finite.
    diverged: bool,
    /// Time of divergence, s.
    diverged_at_s: f64,
    /// Largest |φ_l| over the last 10 s, deg.
    swing_last10_deg: f64,
    /// Largest position error over the last 10 s, m.
    pos_err_last10_m: f64,
    /// Largest |TD_z + g| over the last 10 s (ADRC only), m/s².
    tdz_err_last10: f64,
    /// Largest |φ_l| over the first 10 s, deg.
    swing_first10_deg: f64,
    /// Fraction of the ticks after t = 1 s with |θ_d| pinned at the tilt limit: a linearly
    /// unstable loop ends up chattering between the limits instead of growing without bound.
    pinned_after_1s: f64,
    /// Whether |θ_d| was pinned at the tilt limit at any tick of the last 10 s.
    pinned_last10: bool,
}

impl Outcome {
    /// "Diverges": non-finite, out of bounds, or the pitch command mostly pinned at the limit.
    fn lost(&self) -> bool {
        self.diverged || self.pinned_after_1s > 0.25
    }
}

/// Outer-loop controller under test: (state, time) → (u1, θ_d); `after` sees the applied u1.
trait Outer {
    fn step(&mut self, s: &State, t: f64) -> (f64, f64);
    fn after(&mut self, _applied_u1: f64, _s: &State) {}
    fn tdz(&self) -> f64 {
        -G
    }
}

fn fly(ctrl: &mut dyn Outer, rate_hz: usize, gains: (f64, f64), duration_s: f64) -> Outcome {
    let (lam_th, lam_w) = gains;
    let sub = PHYSICS_HZ / rate_hz;
    let h = 1.0 / PHYSICS_HZ as f64;
    let mut s: State = [0.0, 10.0, 30f64.to_radians(), 0.0, 0.0, 0.0, 0.0, 0.0];
    let ticks = (duration_s * rate_hz as f64) as usize;
    let mut out = Outcome {
        diverged: false,
        diverged_at_s: f64::NAN,
        swing_last10_deg: 0.0,
        pos_err_last10_m: 0.0,
        tdz_err_last10: 0.0,
        swing_first10_deg: 0.0,
        pinned_after_1s: 0.0,
        pinned_last10: false,
    };
    let tilt_limit = AdrcConfig::default().tilt_limit_rad;
    let mut pinned_ticks = 0usize;
    for k in 0..ticks {
        let t = k as f64 / rate_hz as f64;
        let (u1, th_d) = ctrl.step(&s, t);
        let pinned = th_d.abs() >= tilt_limit - 1e-9;
        if pinned && t >= 1.0 {
            pinned_ticks += 1;
        }
        if pinned && t >= duration_s - 10.0 {
            out.pinned_last10 = true;
        }
        // paper 3.3, nested pitch loop with kinematic feed-forward
        let w_d = -lam_th * (s[3] - th_d);
        let wdot_d = -lam_th * s[7];
        let tau = IYY * (-lam_w * (s[7] - w_d) + wdot_d);
        ctrl.after(u1, &s);
        for _ in 0..sub {
            s = rk4(&s, u1, tau, h);
        }
        let err = s[0].hypot(s[1] - 10.0);
        let swing = s[2].to_degrees().abs();
        if !s.iter().all(|v| v.is_finite()) || err > 50.0 || swing > 90.0 {
            out.diverged = true;
            out.diverged_at_s = t;
            return out;
        }
        if t < 10.0 {
            out.swing_first10_deg = out.swing_first10_deg.max(swing);
        }
        if t >= duration_s - 10.0 {
            out.swing_last10_deg = out.swing_last10_deg.max(swing);
            out.pos_err_last10_m = out.pos_err_last10_m.max(err);
            out.tdz_err_last10 = out.tdz_err_last10.max((ctrl.tdz() + G).abs());
        }
    }
    out.pinned_after_1s = pinned_ticks as f64 / (ticks - rate_hz) as f64;
    out
}

/// White noise on the state the controller is given (an estimate), σ per quantity.
#[derive(Debug, Clone, Copy)]
struct StateNoise {
    position_m: f64,
    velocity_m_s: f64,
    pitch_rad: f64,
}

struct AdrcLoop {
    adrc: Adrc,
    started: bool,
    noise: Option<(StateNoise, ChaCha8Rng)>,
    /// The state given to `step`, reused by `after` (as the scheduler does).
    measured: VehicleState,
}

impl AdrcLoop {
    fn new(rate_hz: usize, method: EsoDiscretisation, x_input: XInput) -> Self {
        let cfg = AdrcConfig {
            sample_time_s: 1.0 / rate_hz as f64,
            eso_discretisation: method,
            x_input,
            ..AdrcConfig::default()
        };
        Self {
            adrc: Adrc::try_new(&cfg).expect("valid config"),
            started: false,
            noise: None,
            measured: VehicleState::default(),
        }
    }

    /// The loop on an estimate: `structure` at `omega_rad_s` on every axis, with `noise`.
    fn on_estimate(
        rate_hz: usize,
        method: EsoDiscretisation,
        structure: EsoStructure,
        omega_rad_s: f64,
        noise: Option<StateNoise>,
        seed: u64,
    ) -> Self {
        let cfg = AdrcConfig {
            sample_time_s: 1.0 / rate_hz as f64,
            eso_discretisation: method,
            eso_structure: structure,
            eso_bandwidth_rad_s: [omega_rad_s; 3],
            ..AdrcConfig::default()
        };
        Self {
            adrc: Adrc::try_new(&cfg).expect("valid config"),
            started: false,
            noise: noise.map(|n| (n, ChaCha8Rng::seed_from_u64(seed))),
            measured: VehicleState::default(),
        }
    }

    fn measure(&mut self, s: &State) -> VehicleState {
        let mut vs = vehicle_state(s);
        if let Some((n, rng)) = &mut self.noise {
            let mut g = |sigma: f64| {
                let n: f64 = rand_distr::StandardNormal.sample(rng);
                sigma * n
            };
            vs.position_m[0] += g(n.position_m);
            vs.position_m[2] += g(n.position_m);
            vs.velocity_m_s[0] += g(n.velocity_m_s);
            vs.velocity_m_s[2] += g(n.velocity_m_s);
            vs.euler_rad[1] += g(n.pitch_rad);
        }
        vs
    }
}

impl Outer for AdrcLoop {
    fn step(&mut self, s: &State, _t: f64) -> (f64, f64) {
        let vs = self.measure(s);
        self.measured = vs;
        if !self.started {
            self.adrc.reset(&vs);
            self.started = true;
        }
        let out = self.adrc.step(&vs, &hover_setpoint());
        assert!(out.thrust_n.is_finite() && out.euler_rad.iter().all(|v| v.is_finite()));
        (out.thrust_n, out.euler_rad[1])
    }
    fn after(&mut self, applied_u1: f64, _s: &State) {
        self.adrc.commit(applied_u1, &self.measured);
    }
    fn tdz(&self) -> f64 {
        self.adrc.total_disturbance()[2]
    }
}

#[test]
fn adrc_case1_settles_at_250_500_1000_hz() {
    for rate in [250, 500, 1000] {
        // Given ADRC (Table 5 gains, current ESO, Ω = 1000 rad/s, measured-pitch x input)
        let mut c = AdrcLoop::new(rate, EsoDiscretisation::Current, XInput::MeasuredPitch);
        // When the payload is released from 30° in hover for 60 s
        let o = fly(&mut c, rate, (10.0, 5.0), 60.0);
        println!("ADRC {rate} Hz: {o:?}");
        // Then the swing and the position have settled and TD_z → −g
        assert!(!o.diverged, "{rate} Hz: {o:?}");
        assert!(o.swing_last10_deg < 2.0, "{rate} Hz: {o:?}");
        assert!(o.pos_err_last10_m < 0.10, "{rate} Hz: {o:?}");
        assert!(o.tdz_err_last10 < 0.02, "{rate} Hz: {o:?}");
        assert!(!o.pinned_last10 && !o.lost(), "{rate} Hz: {o:?}");
    }
}

#[test]
fn adrc_tustin_eso_case1_settles_at_250_hz() {
    let mut c = AdrcLoop::new(250, EsoDiscretisation::Tustin, XInput::MeasuredPitch);
    let o = fly(&mut c, 250, (10.0, 5.0), 60.0);
    println!("ADRC Tustin 250 Hz: {o:?}");
    assert!(
        !o.lost() && o.swing_last10_deg < 2.0 && o.pos_err_last10_m < 0.10,
        "{o:?}"
    );
}

#[test]
fn adrc_with_printed_desired_pitch_eso_input_diverges() {
    // Given the x-ESO fed with g·θ_d as printed in 3.2.2 (ERRATA: diverges within a second).
    // The ESO then sees ẍ − g·θ_d = f + g(θ − θ_d), and θ_d = (u_x0 − x̂3)/g becomes a
    // per-tick integrator of (u_x0 − ẍ)/g around the pitch loop: linearly unstable. With
    // the tilt limit the growth stops at ±35° and the command chatters between the limits.
    for rate in [250, 1000] {
        let mut c = AdrcLoop::new(rate, EsoDiscretisation::Current, XInput::DesiredPitch);
        let o = fly(&mut c, rate, (10.0, 5.0), 20.0);
        println!("ADRC θ_d input {rate} Hz: {o:?}");
        assert!(o.lost(), "{rate} Hz: {o:?}");
    }
}

#[test]
fn adrc_with_forward_euler_eso_at_250_hz_diverges() {
    let mut c = AdrcLoop::new(250, EsoDiscretisation::ForwardEuler, XInput::MeasuredPitch);
    let o = fly(&mut c, 250, (10.0, 5.0), 20.0);
    println!("ADRC Euler 250 Hz: {o:?}");
    assert!(o.lost(), "{o:?}");
}

#[test]
fn adrc_reduced_eso_case1_settles_at_250_500_1000_hz_on_exact_and_noisy_states() {
    // Given ADRC with the reduced-order ESO at its default bandwidth (20 rad/s), current and
    // Tustin forms, on the exact state and on a mocap-like estimate (5 mm, 0.01 m/s, 0.5°)
    let noisy = StateNoise {
        position_m: 0.005,
        velocity_m_s: 0.01,
        pitch_rad: 0.5f64.to_radians(),
    };
    for rate in [250, 500, 1000] {
        for method in [EsoDiscretisation::Current, EsoDiscretisation::Tustin] {
            for noise in [None, Some(noisy)] {
                let mut c = AdrcLoop::on_estimate(
                    rate,
                    method,
                    EsoStructure::Reduced,
                    20.0,
                    noise,
                    rate as u64,
                );
                // When the payload is released from 30° in hover for 40 s
                let o = fly(&mut c, rate, (10.0, 5.0), 40.0);
                let what = format!("{rate} Hz {method:?} noise {}: {o:?}", noise.is_some());
                println!("{what}");
                // Then it settles, holds position, and TD_z → −g (noise-free: to 0.02 m/s²)
                assert!(!o.lost() && !o.pinned_last10, "{what}");
                assert!(
                    o.swing_last10_deg < 2.0 && o.pos_err_last10_m < 0.10,
                    "{what}"
                );
                let tdz_bound = if noise.is_some() { 0.5 } else { 0.02 };
                assert!(o.tdz_err_last10 < tdz_bound, "{what}");
            }
        }
    }
}

#[test]
fn adrc_paper_eso_on_a_noisy_state_loses_the_vehicle() {
    // Given the paper's full ESO at Ω = 1000 rad/s fed a position with 1 mm of noise
    let noisy = StateNoise {
        position_m: 0.001,
        velocity_m_s: 0.0,
        pitch_rad: 0.0,
    };
    let mut c = AdrcLoop::on_estimate(
        250,
        EsoDiscretisation::Current,
        EsoStructure::Full,
        1000.0,
        Some(noisy),
        1,
    );
    // When it flies Case 1
    let o = fly(&mut c, 250, (10.0, 5.0), 20.0);
    println!("full ESO Ω = 1000, 1 mm noise: {o:?}");
    // Then the loop is lost (the ESO turns 1 mm into > 100 m/s² of "disturbance")
    assert!(o.lost() || o.pos_err_last10_m > 1.0, "{o:?}");
}

/// PBC fed with the noisy measured angle (var 0.01 rad², 100 Hz) and the CDKF rate.
struct PbcLoop {
    pbc: Pbc,
    cdkf: Cdkf,
    cdkf_time: f64,
    last_meas_time: f64,
    measured: f64,
    rng: ChaCha8Rng,
    noise: Normal<f64>,
    use_filtered_angle: bool,
}

impl PbcLoop {
    fn new(seed: u64, use_filtered_angle: bool) -> Self {
        Self {
            pbc: Pbc::try_new(&PbcConfig::default()).expect("valid config"),
            cdkf: Cdkf::try_new(&CdkfParams::default()).expect("valid params"),
            cdkf_time: 0.0,
            last_meas_time: -1.0,
            measured: 0.0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            noise: Normal::new(0.0, 0.1).expect("valid sigma"),
            use_filtered_angle,
        }
    }
}

impl Outer for PbcLoop {
    fn step(&mut self, s: &State, t: f64) -> (f64, f64) {
        // the 100 Hz swing sensor: newest sample time ≤ t (the plant state at the tick is
        // the state at the sample time when they coincide; otherwise use the tick state,
        // an at most 4 ms old sample, as a real sensor pipeline would)
        let meas_time = (t * 100.0 + 1e-9).floor() / 100.0;
        if meas_time > self.last_meas_time {
            if self.last_meas_time < 0.0 {
                self.cdkf.reset(s[2]);
            }
            self.last_meas_time = meas_time;
            self.measured = s[2] + self.noise.sample(&mut self.rng);
            self.cdkf.propagate(meas_time - self.cdkf_time);
            self.cdkf.update(self.measured);
            self.cdkf_time = meas_time;
        }
        self.cdkf.propagate(t - self.cdkf_time);
        self.cdkf_time = t;
        let swing = SwingEstimate {
            phi_l_rad: if self.use_filtered_angle {
                self.cdkf.angle()
            } else {
                self.measured
            },
            phi_l_rate_rad_s: self.cdkf.rate(),
            ..SwingEstimate::default()
        };
        let out = self.pbc.step(&vehicle_state(s), &swing, &hover_setpoint());
        assert!(out.thrust_n.is_finite() && out.euler_rad.iter().all(|v| v.is_finite()));
        (out.thrust_n, out.euler_rad[1])
    }
}

#[test]
fn pbc_with_cdkf_case1_settles() {
    for (seed, use_filtered) in [(7, false), (8, false), (9, true)] {
        // Given PBC (Table 4 gains) with the CDKF swing rate, at 250 Hz, and the noisy
        // measured (or the filtered) swing angle
        let mut c = PbcLoop::new(seed, use_filtered);
        // When the payload is released from 30°
        let o = fly(&mut c, 250, (12.0, 5.0), 60.0);
        println!("PBC filtered angle = {use_filtered}: {o:?}");
        // Then it does not diverge, the swing has decayed from 30° to the noise floor and
        // the vehicle holds position
        assert!(!o.lost(), "{o:?}");
        assert!(o.swing_last10_deg < 2.0, "{o:?}");
        assert!(o.pos_err_last10_m < 0.20, "{o:?}");
    }
}

/// A rigid vehicle (no payload) in 3-D with exact R = Rz(ψ)Ry(θ)Rx(φ) thrust direction and
/// the nested angle/rate loops on roll and pitch (small-angle Euler kinematics), yaw held.
/// Returns the position once per second and the roll/pitch at those instants.
fn fly_3d_rigid(
    yaw: f64,
    target: [f64; 3],
    duration_s: f64,
    use_pbc: bool,
) -> Vec<([f64; 3], [f64; 2])> {
    let rate_hz = 250;
    let sub = PHYSICS_HZ / rate_hz;
    let h = 1.0 / PHYSICS_HZ as f64;
    let m = MQ + ML;
    let mut adrc = Adrc::try_new(&AdrcConfig::default()).expect("valid config");
    let mut pbc = Pbc::try_new(&PbcConfig::default()).expect("valid config");
    // [x, y, z, vx, vy, vz], [φ, θ], [φ̇, θ̇]
    let mut p = [0.0, 0.0, 10.0, 0.0, 0.0, 0.0];
    let mut ang = [0.0; 2];
    let mut rate = [0.0; 2];
    let state = |p: &[f64; 6], ang: &[f64; 2], rate: &[f64; 2]| VehicleState {
        position_m: [p[0], p[1], p[2]],
        velocity_m_s: [p[3], p[4], p[5]],
        euler_rad: [ang[0], ang[1], yaw],
        body_rate_rad_s: [rate[0], rate[1], 0.0],
    };
    adrc.reset(&state(&p, &ang, &rate));
    let sp = PositionSetpoint {
        position_m: target,
        yaw_rad: yaw,
        ..PositionSetpoint::default()
    };
    let mut samples = Vec::new();
    let ticks = (duration_s * rate_hz as f64) as usize;
    for k in 0..ticks {
        if k % rate_hz == 0 {
            samples.push(([p[0], p[1], p[2]], ang));
        }
        let vs = state(&p, &ang, &rate);
        let cmd = if use_pbc {
            pbc.step(&vs, &SwingEstimate::default(), &sp)
        } else {
            adrc.step(&vs, &sp)
        };
        let mut acc = [0.0; 2];
        for i in 0..2 {
            let w_d = -10.0 * (ang[i] - cmd.euler_rad[i]);
            acc[i] = -5.0 * (rate[i] - w_d) - 10.0 * rate[i];
        }
        adrc.commit(cmd.thrust_n, &vs);
        for _ in 0..sub {
            // semi-implicit Euler at 1 kHz is ample for this smooth rigid-body check
            for i in 0..2 {
                rate[i] += h * acc[i];
                ang[i] += h * rate[i];
            }
            let (sr, cr) = ang[0].sin_cos();
            let (sp_, cp) = ang[1].sin_cos();
            let (sy, cy) = yaw.sin_cos();
            let n = [cy * sp_ * cr + sy * sr, sy * sp_ * cr - cy * sr, cp * cr];
            for i in 0..3 {
                let a = cmd.thrust_n / m * n[i] - if i == 2 { G } else { 0.0 };
                p[3 + i] += h * a;
                p[i] += h * p[3 + i];
            }
        }
    }
    samples.push(([p[0], p[1], p[2]], ang));
    samples
}

fn rotate_z(v: [f64; 3], yaw: f64) -> [f64; 3] {
    let (s, c) = yaw.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

#[test]
fn heading_rotation_is_consistent_in_3d() {
    for use_pbc in [false, true] {
        // Given a manoeuvre flown at yaw 0 (2 m forward, 1.5 m right, 1 m up)
        let base_target = [2.0, -1.5, 11.0];
        let base = fly_3d_rigid(0.0, base_target, 40.0, use_pbc);
        let (end, _) = base[base.len() - 1];
        let miss =
            ((end[0] - 2.0).powi(2) + (end[1] + 1.5).powi(2) + (end[2] - 11.0).powi(2)).sqrt();
        println!("PBC {use_pbc}, yaw 0: final miss {miss:.3} m");
        // (Table 5's kp = 2, kd = 1 are lightly damped, ζ ≈ 0.35, less with the pitch lag)
        assert!(miss < 0.1, "{miss}");
        for yaw in [1.0, -2.5] {
            // When the same manoeuvre is flown rotated by ψ about z, heading ψ
            let run = fly_3d_rigid(yaw, rotate_z(base_target, yaw), 40.0, use_pbc);
            // Then the trajectory is the rotated yaw-0 trajectory and the body roll/pitch
            // histories are identical: the heading-frame conversion of commands and ESO inputs
            // is exactly equivariant (a wrong rotation breaks this)
            let mut worst: f64 = 0.0;
            for ((p0, a0), (p1, a1)) in base.iter().zip(&run) {
                let r = rotate_z(*p0, yaw);
                for i in 0..3 {
                    worst = worst.max((r[i] - p1[i]).abs());
                }
                for i in 0..2 {
                    worst = worst.max((a0[i] - a1[i]).abs());
                }
            }
            println!("PBC {use_pbc}, yaw {yaw}: worst deviation from rotated run {worst:.2e}");
            assert!(worst < 1e-6, "yaw {yaw}: {worst}");
        }
    }
}
