//! Nested attitude/rate loops on a rigid body, and the mixer.
//!
//! The closed loop of paper 3.3 with the kinematic feed-forward (ERRATA) on I θ̈ = τ is
//! ë + (λθ + λω) ė + λθ λω e = 0: poles −λθ, −λω, no overshoot. The tests fly the discrete
//! loops (torque held over each control period, the plant integrated exactly) and compare.

use autopilot::control::attitude::{
    euler_rate_to_body, wrap_pi, AttitudeConfig, AttitudeController, FeedForward,
};
use autopilot::control::mixer::{Mixer, MixerConfig};
use autopilot::control::rate::{RateConfig, RateController};
use std::f64::consts::PI;

const RATES_HZ: [f64; 3] = [250.0, 500.0, 1000.0];
const I: [f64; 3] = [1.367e-2, 1.367e-2, 2.586e-2];

fn loops(lam_t: f64, lam_w: f64, ff: FeedForward) -> (AttitudeController, RateController) {
    let a = AttitudeController::new(&AttitudeConfig {
        lambda_theta: lam_t,
        feed_forward: ff,
        ..AttitudeConfig::default()
    });
    let r = RateController::new(&RateConfig {
        lambda_omega: lam_w,
        inertia_kg_m2: I,
    });
    (a, r)
}

/// Single-axis rigid body I θ̈ = τ under the nested loops; returns the error history.
fn fly_axis(
    axis: usize,
    lam: (f64, f64),
    ff: FeedForward,
    rate_hz: f64,
    start: f64,
    sp: f64,
    t_end: f64,
) -> Vec<(f64, f64, f64)> {
    let (mut att, rate) = loops(lam.0, lam.1, ff);
    let dt = 1.0 / rate_hz;
    let mut eta = [0.0; 3];
    let mut w = [0.0; 3];
    eta[axis] = start;
    att.reset(eta);
    let mut setpoint = [0.0; 3];
    setpoint[axis] = sp;
    let n = (t_end * rate_hz).round() as usize;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let o = att.step(setpoint, eta, w, dt);
        let tau = rate.step(w, o.rate_setpoint_rad_s, o.rate_setpoint_dot_rad_s2);
        // Sample before integrating: (t_k, η_k, reference used at t_k).
        out.push((k as f64 * dt, eta[axis], o.reference_rad[axis]));
        let acc = tau[axis] / I[axis];
        // Exact for a torque held over the period.
        eta[axis] += w[axis] * dt + 0.5 * acc * dt * dt;
        w[axis] += acc * dt;
        if axis == 2 {
            eta[2] = wrap_pi(eta[2]);
        }
    }
    out
}

fn analytic_error(e0: f64, lt: f64, lw: f64, t: f64) -> f64 {
    e0 * (lt * (-lw * t).exp() - lw * (-lt * t).exp()) / (lt - lw)
}

#[test]
fn step_response_matches_nested_design_at_all_rates() {
    // Given the Table 4 and Table 5 gains and each control rate, When a 0.3 rad step is
    // commanded on each axis, Then the error follows the two-pole response within a few
    // per cent, never overshoots by more than 0.5 %, and has decayed as e^(−λω t).
    let e0: f64 = -0.3;
    for lam in [(10.0, 5.0), (12.0, 5.0)] {
        for rate_hz in RATES_HZ {
            for axis in 0..3 {
                let h = fly_axis(axis, lam, FeedForward::Kinematic, rate_hz, 0.0, 0.3, 3.0);
                let tol = 0.012 * (250.0 / rate_hz) * e0.abs() + 1e-6;
                for &(t, eta, _) in &h {
                    let e = eta - 0.3;
                    let ea = analytic_error(e0, lam.0, lam.1, t);
                    assert!(
                        (e - ea).abs() < tol,
                        "λ{lam:?} {rate_hz} Hz axis {axis} t {t}: e {e} vs {ea}"
                    );
                    assert!(e < 0.005 * e0.abs(), "overshoot {e} at t {t}");
                }
                let e_end = h.last().unwrap().1 - 0.3;
                let bound = 1.1 * analytic_error(e0, lam.0, lam.1, 3.0).abs() + 1e-6;
                assert!(e_end.abs() < bound, "{e_end} vs {bound}");
            }
        }
    }
}

#[test]
fn no_feed_forward_overshoots_kinematic_does_not() {
    // Given ATT_FF = none (ë + λω ė + λθλω e = 0, ζ ≈ 0.35 for 10/5), Then the step
    // overshoots by ≈ 30 %; the kinematic default does not (ERRATA "Pitch loop").
    let h = fly_axis(1, (10.0, 5.0), FeedForward::None, 250.0, 0.0, 0.3, 4.0);
    let peak = h.iter().map(|s| s.1).fold(f64::MIN, f64::max);
    let zeta: f64 = 5.0 / (2.0 * 50f64.sqrt());
    let os = (-PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
    assert!(
        ((peak - 0.3) / 0.3 - os).abs() < 0.05,
        "overshoot {} vs {os}",
        (peak - 0.3) / 0.3
    );
    assert!((h.last().unwrap().1 - 0.3).abs() < 0.01);
}

#[test]
fn command_filter_tracks_its_own_smooth_reference() {
    // Given the command filter (ω_n = 20, ζ = 1) started at the measured attitude, When a
    // step is commanded, Then the held-torque body follows the filter output to round-off
    // (analytic derivatives, trapezoid-mean acceleration, no differentiation) and settles at
    // the setpoint without overshoot.
    for rate_hz in RATES_HZ {
        let h = fly_axis(
            1,
            (12.0, 5.0),
            FeedForward::CommandFilter,
            rate_hz,
            0.0,
            0.3,
            3.0,
        );
        for &(t, eta, reference) in &h {
            assert!((eta - reference).abs() < 1e-9, "{rate_hz} Hz t {t}");
            assert!(eta < 0.3 * 1.005);
        }
        assert!((h.last().unwrap().1 - 0.3).abs() < 1e-4);
    }
}

#[test]
fn yaw_takes_the_short_way_across_pi() {
    // Given ψ = 3.0 rad and ψ_d = −3.0 rad, Then yaw rotates +0.28 rad through ±π
    // (never back through 0) and settles at −3.0.
    // Also through the command filter, whose state is unwrapped the same way.
    for ff in [FeedForward::Kinematic, FeedForward::CommandFilter] {
        for rate_hz in RATES_HZ {
            let h = fly_axis(2, (10.0, 5.0), ff, rate_hz, 3.0, -3.0, 3.0);
            for &(_, psi, reference) in &h {
                assert!(psi.abs() > 2.9, "{ff:?} went the long way: {psi}");
                assert!(reference.abs() > 2.9, "{ff:?} reference {reference}");
            }
            let end = h.last().unwrap().1;
            assert!(wrap_pi(end + 3.0).abs() < 1e-3, "{ff:?} {end}");
        }
    }
}

/// ω = J2 η̇ inverted (valid away from θ = ±90°).
fn body_to_euler_rate(eta: [f64; 3], w: [f64; 3]) -> [f64; 3] {
    let (sp, cp) = eta[0].sin_cos();
    let (st, ct) = eta[1].sin_cos();
    let dpsi = (sp * w[1] + cp * w[2]) / ct;
    let dtheta = cp * w[1] - sp * w[2];
    let dphi = w[0] + st * dpsi;
    [dphi, dtheta, dpsi]
}

#[test]
fn full_rigid_body_converges_from_a_large_combined_error() {
    // Given the full rotational dynamics I ω̇ + ω × Iω = τ with Euler kinematics (eq. 7),
    // When roll, pitch and yaw all start far from the setpoint, Then every angle converges.
    for rate_hz in RATES_HZ {
        let (mut att, rate) = loops(10.0, 5.0, FeedForward::Kinematic);
        let dt = 1.0 / rate_hz;
        let mut eta = [0.4, -0.3, 2.5];
        let mut w = [0.5, -0.2, 0.1];
        let sp = [-0.1, 0.2, -2.8];
        att.reset(eta);
        let sub = 10;
        let h = dt / f64::from(sub);
        for _ in 0..(4.0 * rate_hz) as usize {
            let o = att.step(sp, eta, w, dt);
            let tau = rate.step(w, o.rate_setpoint_rad_s, o.rate_setpoint_dot_rad_s2);
            for _ in 0..sub {
                let f = |w: [f64; 3]| {
                    let iw = [I[0] * w[0], I[1] * w[1], I[2] * w[2]];
                    let c = [
                        w[1] * iw[2] - w[2] * iw[1],
                        w[2] * iw[0] - w[0] * iw[2],
                        w[0] * iw[1] - w[1] * iw[0],
                    ];
                    [
                        (tau[0] - c[0]) / I[0],
                        (tau[1] - c[1]) / I[1],
                        (tau[2] - c[2]) / I[2],
                    ]
                };
                // Semi-implicit midpoint: enough at 10 substeps of ≤ 0.4 ms.
                let a1 = f(w);
                let wm = [0, 1, 2].map(|i| w[i] + 0.5 * h * a1[i]);
                let em = body_to_euler_rate(eta, wm);
                let a2 = f(wm);
                w = [0, 1, 2].map(|i| w[i] + h * a2[i]);
                eta = [0, 1, 2].map(|i| eta[i] + h * em[i]);
                eta[2] = wrap_pi(eta[2]);
            }
        }
        assert!((eta[0] - sp[0]).abs() < 1e-3, "{rate_hz}: {eta:?}");
        assert!((eta[1] - sp[1]).abs() < 1e-3, "{rate_hz}: {eta:?}");
        assert!(wrap_pi(eta[2] - sp[2]).abs() < 1e-3, "{rate_hz}: {eta:?}");
        assert!(w.iter().all(|x| x.abs() < 1e-2));
    }
}

#[test]
fn rate_setpoint_maps_euler_rates_through_j2() {
    // Given a pitched attitude and a pure yaw error, Then the body-rate setpoint is J2·η̇_d.
    let (mut att, _) = loops(10.0, 5.0, FeedForward::Kinematic);
    att.reset([0.0, 0.3, 0.0]);
    let o = att.step([0.0, 0.3, 0.1], [0.0, 0.3, 0.0], [0.0; 3], 0.004);
    let expect = euler_rate_to_body(0.0, 0.3, [0.0, 0.0, 1.0]);
    for (got, want) in o.rate_setpoint_rad_s.iter().zip(expect) {
        assert!((got - want).abs() < 1e-12);
    }
    // Roll rate −sin θ · ψ̇_d is needed to yaw about the inertial vertical when pitched.
    assert!(expect[0] < 0.0);
}

// ---------------------------------------------------------------- mixer

fn mixer() -> Mixer {
    Mixer::new(&MixerConfig::default()).unwrap()
}

/// Deterministic pseudo-random numbers in [−1, 1).
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn mixer_inverts_eqs_16_to_19_when_unsaturated() {
    // Given wrenches well inside the envelope, When mixed and mapped back through
    // eqs. 16–19, Then the wrench is reproduced to round-off and nothing is flagged.
    let m = mixer();
    let mut s = 7;
    for _ in 0..2000 {
        let u1 = 16.7 + 8.0 * lcg(&mut s);
        let tau = [0.3 * lcg(&mut s), 0.3 * lcg(&mut s), 0.05 * lcg(&mut s)];
        let o = m.mix(u1, tau);
        assert!(!o.saturation.any(), "{u1} {tau:?} {:?}", o.rotor_thrust_n);
        let (u, t) = m.wrench(o.rotor_thrust_n);
        assert!((u - u1).abs() < 1e-12 && (o.thrust_n - u1).abs() < 1e-12);
        for i in 0..3 {
            assert!((t[i] - tau[i]).abs() < 1e-12);
            assert!((o.torque_nm[i] - tau[i]).abs() < 1e-12);
        }
        for i in 0..4 {
            assert!((o.rotor_command[i] - o.rotor_thrust_n[i] / 10.0).abs() < 1e-15);
        }
    }
    // Hover: four equal thrusts.
    let o = m.mix(16.677, [0.0; 3]);
    assert!(o
        .rotor_thrust_n
        .iter()
        .all(|f| (f - 16.677 / 4.0).abs() < 1e-12));
}

#[test]
fn mixer_gives_up_yaw_first() {
    // Given hover thrust, a moderate pitch torque and a yaw torque beyond authority, Then
    // only yaw is reduced: thrust and pitch torque are exact.
    let m = mixer();
    let o = m.mix(16.7, [0.0, 0.4, 2.0]);
    assert!(o.saturation.yaw && !o.saturation.collective && !o.saturation.roll_pitch);
    assert!((o.thrust_n - 16.7).abs() < 1e-12);
    assert!((o.torque_nm[1] - 0.4).abs() < 1e-12 && o.torque_nm[0].abs() < 1e-12);
    assert!(o.torque_nm[2] > 0.0 && o.torque_nm[2] < 2.0);
    // The yaw kept is the most that fits: some rotor sits at a limit.
    assert!(o
        .rotor_thrust_n
        .iter()
        .any(|f| *f <= 1e-12 || *f >= 10.0 - 1e-12));
}

#[test]
fn mixer_moves_collective_before_roll_pitch() {
    // Given a thrust demand above the maximum with a roll torque, Then the roll torque is
    // kept and the collective is reduced; given zero thrust with a pitch torque, Then the
    // collective is raised just enough to produce the torque.
    let m = mixer();
    let o = m.mix(45.0, [0.5, 0.0, 0.0]);
    assert!(o.saturation.collective && !o.saturation.roll_pitch);
    assert!((o.torque_nm[0] - 0.5).abs() < 1e-12);
    assert!(o.thrust_n < 40.0);
    let o = m.mix(0.0, [0.0, -0.45, 0.0]);
    assert!(o.saturation.collective && !o.saturation.roll_pitch);
    assert!((o.torque_nm[1] + 0.45).abs() < 1e-12);
    assert!(o.rotor_thrust_n.iter().all(|f| *f >= 0.0));
    // Yaw is never created to gain collective.
    assert!(o.torque_nm[2].abs() < 1e-12);
}

#[test]
fn mixer_scales_roll_pitch_as_last_resort_keeping_direction() {
    // Given roll and pitch torques beyond what the arms can give, Then both are scaled by
    // one factor (direction kept) and the rotors span [0, f_max].
    let m = mixer();
    let tau = [3.0, -1.5, 0.1];
    let o = m.mix(16.7, tau);
    assert!(o.saturation.roll_pitch);
    let k = o.torque_nm[0] / tau[0];
    assert!(k > 0.0 && k < 1.0);
    assert!((o.torque_nm[1] / tau[1] - k).abs() < 1e-12);
    // Max roll torque = L·f_max.
    assert!((o.torque_nm[0] - 0.225 * 10.0).abs() < 1e-12);
}

#[test]
fn mixer_output_is_always_finite_and_in_range() {
    // Given NaN/inf inputs, Then the output is all zero and flagged; given wild finite
    // inputs, Then every rotor is in [0, f_max] and every command in [0, 1].
    let m = mixer();
    for bad in [
        (f64::NAN, [0.0; 3]),
        (10.0, [f64::INFINITY, 0.0, 0.0]),
        (10.0, [0.0, f64::NAN, 0.0]),
        (f64::NEG_INFINITY, [0.0, 0.0, 1.0]),
    ] {
        let o = m.mix(bad.0, bad.1);
        assert!(o.saturation.invalid_input);
        assert_eq!(o.rotor_thrust_n, [0.0; 4]);
        assert_eq!(o.rotor_command, [0.0; 4]);
        assert_eq!(o.thrust_n, 0.0);
    }
    let mut s = 11;
    for _ in 0..5000 {
        let scale = 10f64.powf(4.0 * lcg(&mut s));
        let u1 = 30.0 * scale * lcg(&mut s);
        let tau = [0, 1, 2].map(|_| scale * lcg(&mut s));
        let o = m.mix(u1, tau);
        for i in 0..4 {
            let f = o.rotor_thrust_n[i];
            assert!(f.is_finite() && (0.0..=10.0).contains(&f));
            assert!((0.0..=1.0).contains(&o.rotor_command[i]));
        }
        // Roll/pitch direction is never reversed.
        let eps = 1e-9 * (1.0 + scale + u1.abs());
        for i in 0..3 {
            assert!(
                o.torque_nm[i] * tau[i].signum() >= -eps,
                "{u1} {tau:?} → {:?}",
                o.torque_nm
            );
        }
    }
}
