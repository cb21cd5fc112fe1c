//! Sensor tests: rates on the simulation clock, seeded noise, truth pass-through, IMU
//! specific force.

use sim_bridge::sensors::{inertial_to_body, SensorParams, SensorSuite, STANDARD_GRAVITY_M_S2};
use sim_bridge::truth::Truth;

fn moving_truth(t: f64) -> Truth {
    let mut truth = Truth {
        time_s: t,
        ..Truth::default()
    };
    truth.vehicle.position_m = [1.0 + t, -2.0, 10.0 + 0.1 * t];
    truth.vehicle.velocity_m_s = [1.0, 0.0, 0.1];
    truth.vehicle.acceleration_m_s2 = [0.2, -0.1, 0.3];
    truth.vehicle.euler_rad = [0.05, -0.1, 0.3];
    truth.vehicle.body_rate_rad_s = [0.01, 0.02, -0.03];
    truth.payload.swing_rad = [0.1 * t.sin(), 0.5 * t.cos()];
    truth
}

fn noiseless() -> SensorParams {
    SensorParams {
        noise_enabled: false,
        ..SensorParams::default()
    }
}

#[test]
fn rates_respected_over_ten_seconds_at_1khz() {
    // Given default rates (state 250, IMU 250, swing 100 Hz) and time accumulated by
    // repeated addition of 1 ms (round-off included)
    let mut s = SensorSuite::new(&SensorParams::default(), 1);
    let (mut n_state, mut n_imu, mut n_swing) = (0, 0, 0);
    let mut t = 0.0;
    let mut state_steps = Vec::new();
    // When sampled at every physics step t = 0, 0.001, …, 10.000
    for step in 0..=10_000 {
        let r = s.sample(&moving_truth(t));
        if r.state.is_some() {
            n_state += 1;
            state_steps.push(step);
        }
        n_imu += usize::from(r.imu.is_some());
        n_swing += usize::from(r.swing.is_some());
        t += 0.001;
    }
    // Then the counts are exact (first samples at t = 0) and spacing is every 4th step
    assert_eq!(n_state, 2501);
    assert_eq!(n_imu, 2501);
    assert_eq!(n_swing, 1001);
    assert!(state_steps.windows(2).all(|w| w[1] - w[0] == 4));
}

#[test]
fn non_dividing_rate_keeps_exact_average_count() {
    // Given a 300 Hz sensor at 1 kHz (period 3.33 ms, not a multiple of the step)
    let mut p = noiseless();
    p.swing.rate_hz = 300.0;
    let mut s = SensorSuite::new(&p, 0);
    // When stepping 10 s
    let count = (0..=10_000)
        .filter(|&k| s.sample(&moving_truth(k as f64 * 1e-3)).swing.is_some())
        .count();
    // Then every instant k/300 ≤ 10 s was sampled once (no drift)
    assert_eq!(count, 3001);
}

#[test]
fn sample_time_stamps_are_the_truth_time() {
    let mut s = SensorSuite::new(&noiseless(), 0);
    let r = s.sample(&moving_truth(0.0));
    assert_eq!(r.state.unwrap().time_s, 0.0);
    assert_eq!(r.imu.unwrap().time_s, 0.0);
    assert_eq!(r.swing.unwrap().time_s, 0.0);
    assert!(s.sample(&moving_truth(0.001)).state.is_none());
}

#[test]
fn noise_off_gives_exact_truth() {
    // Given the global noise switch off
    let mut s = SensorSuite::new(&noiseless(), 99);
    for k in 0..=100 {
        let truth = moving_truth(k as f64 * 0.01);
        // When sampled at 100 Hz (all three sensors due)
        let r = s.sample(&truth);
        // Then every field equals the truth bit for bit
        let st = r.state.expect("state due");
        assert_eq!(st.position_m, truth.vehicle.position_m);
        assert_eq!(st.velocity_m_s, truth.vehicle.velocity_m_s);
        assert_eq!(st.euler_rad, truth.vehicle.euler_rad);
        assert_eq!(st.body_rate_rad_s, truth.vehicle.body_rate_rad_s);
        let imu = r.imu.expect("imu due");
        assert_eq!(imu.angular_rate_rad_s, truth.vehicle.body_rate_rad_s);
        let a = truth.vehicle.acceleration_m_s2;
        let expected = inertial_to_body(
            truth.vehicle.euler_rad,
            [a[0], a[1], a[2] + STANDARD_GRAVITY_M_S2],
        );
        assert_eq!(imu.specific_force_m_s2, expected);
        assert_eq!(
            r.swing.expect("swing due").swing_rad,
            truth.payload.swing_rad
        );
    }
}

#[test]
fn per_sensor_switch_turns_only_that_sensor_noise_off() {
    let mut p = SensorParams::default();
    p.state.noise_enabled = true; // off by default (see StateSensorParams)
    p.swing.noise_enabled = false;
    let mut s = SensorSuite::new(&p, 5);
    let truth = moving_truth(0.0);
    let r = s.sample(&truth);
    assert_eq!(r.swing.unwrap().swing_rad, truth.payload.swing_rad);
    assert_ne!(r.state.unwrap().position_m, truth.vehicle.position_m);
}

#[test]
fn same_seed_same_samples_different_seed_different() {
    let run = |seed| {
        let mut s = SensorSuite::new(&SensorParams::default(), seed);
        (0..=1000)
            .map(|k| s.sample(&moving_truth(k as f64 * 1e-3)))
            .collect::<Vec<_>>()
    };
    let a = run(7);
    assert_eq!(a, run(7));
    assert_ne!(a, run(8));
}

#[test]
fn sensor_streams_are_independent() {
    // Given two suites with one seed, When the IMU is switched off in one,
    // Then the swing and state samples are unchanged (each sensor has its own stream).
    let mut p_off = SensorParams::default();
    p_off.imu.rate_hz = 0.0;
    let mut a = SensorSuite::new(&SensorParams::default(), 3);
    let mut b = SensorSuite::new(&p_off, 3);
    for k in 0..=500 {
        let truth = moving_truth(k as f64 * 1e-3);
        let (ra, rb) = (a.sample(&truth), b.sample(&truth));
        assert!(rb.imu.is_none());
        assert_eq!(ra.swing, rb.swing);
        assert_eq!(ra.state, rb.state);
    }
}

#[test]
fn swing_noise_has_the_paper_variance() {
    // Given the default swing sensor (variance 0.01 rad², Table 2) and a swinging payload
    let mut s = SensorSuite::new(&SensorParams::default(), 2024);
    let mut errs = Vec::new();
    // When 40 000 samples are taken (400 s at 100 Hz)
    for k in 0..=400_000u64 {
        let truth = moving_truth(k as f64 * 1e-3);
        if let Some(sw) = s.sample(&truth).swing {
            for i in 0..2 {
                errs.push(sw.swing_rad[i] - truth.payload.swing_rad[i]);
            }
        }
    }
    let n = errs.len() as f64;
    assert_eq!(errs.len(), 2 * 40_001);
    let mean = errs.iter().sum::<f64>() / n;
    let var = errs.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // Then mean ≈ 0 and variance ≈ 0.01: standard errors 3.5e-4 (mean) and 5.0e-5
    // (variance, √(2/n)·σ²); bounds at ≈ 5 standard errors.
    assert!(mean.abs() < 1.8e-3, "mean {mean}");
    assert!((var - 0.01).abs() < 2.5e-4, "variance {var}");
}

#[test]
fn imu_reads_plus_g_at_hover_rest() {
    // Given the vehicle level and at rest (a = 0)
    let mut s = SensorSuite::with_gravity(&noiseless(), 0, 9.81);
    let truth = Truth::default();
    // When the IMU is sampled
    let imu = s.sample(&truth).imu.unwrap();
    // Then it reads the specific force [0, 0, +g] (body z up) and no rotation
    assert_eq!(imu.specific_force_m_s2, [0.0, 0.0, 9.81]);
    assert_eq!(imu.angular_rate_rad_s, [0.0; 3]);
}

#[test]
fn imu_specific_force_tilted_and_free_fall() {
    let mut s = SensorSuite::with_gravity(&noiseless(), 0, 9.81);
    // Given pitch θ > 0 (nose down, thrust toward +x) at rest
    let th: f64 = 0.2;
    let mut truth = Truth::default();
    truth.vehicle.euler_rad = [0.0, th, 0.7];
    // Then f_body = g·[−sin θ, 0, cos θ] whatever the yaw
    let f = s.sample(&truth).imu.unwrap().specific_force_m_s2;
    assert!((f[0] + 9.81 * th.sin()).abs() < 1e-12);
    assert!(f[1].abs() < 1e-12);
    assert!((f[2] - 9.81 * th.cos()).abs() < 1e-12);
    // Given roll φ > 0 (left side up) at rest
    let ph: f64 = 0.3;
    truth.time_s = 0.004;
    truth.vehicle.euler_rad = [ph, 0.0, 0.0];
    let f = s.sample(&truth).imu.unwrap().specific_force_m_s2;
    assert!(f[0].abs() < 1e-12);
    assert!((f[1] - 9.81 * ph.sin()).abs() < 1e-12);
    assert!((f[2] - 9.81 * ph.cos()).abs() < 1e-12);
    // Given free fall (a = [0, 0, −g]), Then the accelerometer reads zero
    truth.time_s = 0.008;
    truth.vehicle.acceleration_m_s2 = [0.0, 0.0, -9.81];
    let f = s.sample(&truth).imu.unwrap().specific_force_m_s2;
    assert!(f.iter().all(|v| v.abs() < 1e-12));
}

#[test]
fn inertial_to_body_inverts_rotation() {
    // Rᵀ applied to R's columns gives the unit vectors: R·e_z = [sθ cφ cψ + sψ sφ, …]
    let e = [0.3f64, -0.4, 1.1];
    let (sf, cf) = e[0].sin_cos();
    let (st, ct) = e[1].sin_cos();
    let (sp, cp) = e[2].sin_cos();
    let body_z_in_inertial = [cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf];
    let b = inertial_to_body(e, body_z_in_inertial);
    assert!((b[0]).abs() < 1e-12 && (b[1]).abs() < 1e-12 && (b[2] - 1.0).abs() < 1e-12);
}
