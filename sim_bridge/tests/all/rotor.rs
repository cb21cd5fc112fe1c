//! Rotor tests: eqs. 16–19 wrench, geometry from r × f, thrust limits, motor lag.

use sim_bridge::rotor::{RotorParams, RotorSet, SPIN_DIRECTION};

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[test]
fn wrench_matches_eqs_16_to_19() {
    // Given the paper's L = 0.225 m and k_Q = 0.016 m, and distinct rotor thrusts
    let rotors = RotorSet::new(&RotorParams::default());
    let f = [1.0, 2.0, 3.5, 4.25];
    // When the wrench is computed
    let (u1, tau) = rotors.wrench(&f);
    // Then u1 = Σf (16), τx = L(f4 − f2) (17), τy = L(f3 − f1) (18), τz = k_Q(−f1+f2−f3+f4) (19)
    assert!((u1 - 10.75).abs() < 1e-12);
    assert!((tau[0] - 0.225 * (4.25 - 2.0)).abs() < 1e-12);
    assert!((tau[1] - 0.225 * (3.5 - 1.0)).abs() < 1e-12);
    assert!((tau[2] - 0.016 * (-1.0 + 2.0 - 3.5 + 4.25)).abs() < 1e-12);
}

#[test]
fn wrench_equals_sum_of_r_cross_f_plus_spin_reactions() {
    // Given the documented rotor positions and spin directions
    let p = RotorParams {
        arm_length_m: 0.3,
        torque_coefficient_m: 0.02,
        ..RotorParams::default()
    };
    let rotors = RotorSet::new(&p);
    let f = [2.0, 0.5, 1.25, 3.0];
    // When the torques are summed from first principles: r_i × (f_i ẑ) − spin_i·k_Q·f_i ẑ
    let mut tau = [0.0; 3];
    for (i, r) in rotors.positions_m().iter().enumerate() {
        let m = cross(*r, [0.0, 0.0, f[i]]);
        for k in 0..3 {
            tau[k] += m[k];
        }
        tau[2] -= SPIN_DIRECTION[i] * p.torque_coefficient_m * f[i];
    }
    // Then they equal eqs. 17–19
    let (_, w) = rotors.wrench(&f);
    for k in 0..3 {
        assert!((tau[k] - w[k]).abs() < 1e-12, "axis {k}: {tau:?} vs {w:?}");
    }
    // And the layout is front, right, back, left (body x fwd, y left)
    let pos = rotors.positions_m();
    assert_eq!(pos[0], [0.3, 0.0, 0.0]);
    assert_eq!(pos[1], [0.0, -0.3, 0.0]);
    assert_eq!(pos[2], [-0.3, 0.0, 0.0]);
    assert_eq!(pos[3], [0.0, 0.3, 0.0]);
}

#[test]
fn back_rotor_pitches_positive_and_left_rotor_rolls_positive() {
    // Positive τy must come from the back rotor (tilts thrust toward +x, eq. 25);
    // positive τx from the left rotor.
    let rotors = RotorSet::new(&RotorParams::default());
    let (_, t) = rotors.wrench(&[0.0, 0.0, 1.0, 0.0]);
    assert!(t[1] > 0.0 && t[0] == 0.0);
    let (_, t) = rotors.wrench(&[0.0, 0.0, 0.0, 1.0]);
    assert!(t[0] > 0.0 && t[1] == 0.0);
}

#[test]
fn ideal_rotors_clamp_commands_and_map_nan_to_zero() {
    // Given ideal rotors (τ_m = 0) with f_max = 10 N
    let mut rotors = RotorSet::new(&RotorParams::default());
    // When commanded out of range and NaN
    let f = rotors.step(&[-0.5, 1.7, f64::NAN, 0.25], 0.001);
    // Then thrusts are limited to [0, f_max], NaN → 0, and follow at once
    assert_eq!(f, [0.0, 10.0, 0.0, 2.5]);
    assert_eq!(rotors.thrusts(), f);
    let f = rotors.step(&[f64::INFINITY, f64::NEG_INFINITY, 0.5, 1.0], 0.001);
    assert_eq!(f, [10.0, 0.0, 5.0, 10.0]);
}

#[test]
fn lagged_rotor_step_response_is_exponential() {
    // Given τ_m = 0.05 s, rotors at rest
    let tau = 0.05;
    let p = RotorParams {
        motor_time_constant_s: tau,
        ..RotorParams::default()
    };
    let mut rotors = RotorSet::new(&p);
    // When a full step command is held at 1 kHz for 0.2 s
    let dt = 0.001;
    for k in 1..=200 {
        let f = rotors.step(&[1.0, 0.5, 0.0, 1.0], dt);
        let t = k as f64 * dt;
        // Then f(t) = f*(1 − e^(−t/τ)) to round-off (exact discretisation)
        let expected = 10.0 * (1.0 - (-t / tau).exp());
        assert!(
            (f[0] - expected).abs() < 1e-9,
            "t={t}: {} vs {expected}",
            f[0]
        );
        assert!((f[1] - 0.5 * expected).abs() < 1e-9);
        assert_eq!(f[2], 0.0);
    }
    // And at t = τ it has reached 63.2 %
    let mut r = RotorSet::new(&p);
    for _ in 0..50 {
        r.step(&[1.0; 4], dt);
    }
    assert!((r.thrusts()[0] / 10.0 - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
}

#[test]
fn lag_is_independent_of_step_splitting() {
    // One 10 ms step equals ten 1 ms steps for a held command (exact discretisation).
    let p = RotorParams {
        motor_time_constant_s: 0.03,
        ..RotorParams::default()
    };
    let mut a = RotorSet::new(&p);
    let mut b = RotorSet::new(&p);
    a.reset([2.0, 4.0, 6.0, 8.0]);
    b.reset([2.0, 4.0, 6.0, 8.0]);
    let cmd = [0.9, 0.1, 0.5, 0.0];
    let fa = a.step(&cmd, 0.01);
    let mut fb = [0.0; 4];
    for _ in 0..10 {
        fb = b.step(&cmd, 0.001);
    }
    for i in 0..4 {
        assert!((fa[i] - fb[i]).abs() < 1e-12);
    }
    // And a zero or invalid dt leaves the lagged state unchanged
    let before = a.thrusts();
    assert_eq!(a.step(&[1.0; 4], 0.0), before);
    assert_eq!(a.step(&[1.0; 4], f64::NAN), before);
}

#[test]
fn reset_sets_and_clamps_thrusts() {
    let mut r = RotorSet::new(&RotorParams::default());
    r.reset([4.17, -1.0, 12.0, f64::NAN]);
    assert_eq!(r.thrusts(), [4.17, 0.0, 10.0, 0.0]);
}

#[test]
fn hover_thrusts_give_pure_lift() {
    // Equal thrusts: u1 = weight, zero torque.
    let r = RotorSet::new(&RotorParams::default());
    let w = (1.2 + 0.5) * 9.81 / 4.0;
    let (u1, tau) = r.wrench(&[w; 4]);
    assert!((u1 - 1.7 * 9.81).abs() < 1e-12);
    assert_eq!(tau, [0.0, 0.0, 0.0]);
}
