//! IMU error model: the configured noise density, bias random walk, bias correlation time
//! and turn-on bias are recovered from long sample runs (Allan deviation, IEEE Std 952
//! overlapping estimator), and the error terms draw from independent streams.

use sim_bridge::sensors::{ImuParams, SensingProfile, SensorParams, SensorSuite};
use sim_bridge::truth::Truth;

const G: f64 = 9.81;

/// Only the IMU, at `rate_hz`, with the given error terms.
fn imu_only(imu: ImuParams) -> SensorParams {
    let mut p = SensorParams::default();
    p.state.rate_hz = 0.0;
    p.swing.rate_hz = 0.0;
    p.imu = imu;
    p
}

fn quiet_imu(rate_hz: f64) -> ImuParams {
    ImuParams {
        rate_hz,
        accel_std_m_s2: 0.0,
        gyro_std_rad_s: 0.0,
        ..ImuParams::default()
    }
}

/// `seconds` of samples at rest, level: per axis the accelerometer error (f − [0, 0, g]) and
/// the gyroscope error (ω).
fn record(p: &SensorParams, seed: u64, seconds: f64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let rate = p.imu.rate_hz;
    let n = (seconds * rate).round() as u64;
    let mut s = SensorSuite::with_gravity(p, seed, G);
    let (mut acc, mut gyr) = (
        Vec::with_capacity(n as usize),
        Vec::with_capacity(n as usize),
    );
    for k in 0..n {
        let truth = Truth {
            time_s: k as f64 / rate,
            ..Truth::default()
        };
        let imu = s.sample(&truth).imu.expect("due every call");
        let f = imu.specific_force_m_s2;
        acc.push([f[0], f[1], f[2] - G]);
        gyr.push(imu.angular_rate_rad_s);
    }
    (acc, gyr)
}

/// Overlapping Allan deviation at cluster time `tau_s` of a rate signal sampled at `rate`.
fn allan_deviation(x: &[f64], rate: f64, tau_s: f64) -> f64 {
    let m = (tau_s * rate).round() as usize;
    let dt = 1.0 / rate;
    // θ_k = Σ x·dt (the integrated signal), θ_0 = 0.
    let mut theta = Vec::with_capacity(x.len() + 1);
    theta.push(0.0);
    let mut acc = 0.0;
    for v in x {
        acc += v * dt;
        theta.push(acc);
    }
    let n = theta.len();
    let terms = n - 2 * m;
    let sum: f64 = (0..terms)
        .map(|k| (theta[k + 2 * m] - 2.0 * theta[k + m] + theta[k]).powi(2))
        .sum();
    let tau = m as f64 * dt;
    (sum / (2.0 * tau * tau * terms as f64)).sqrt()
}

/// The mean over the three axes of the Allan deviation at `tau_s`.
fn allan_3(samples: &[[f64; 3]], rate: f64, tau_s: f64) -> f64 {
    (0..3)
        .map(|i| {
            let axis: Vec<f64> = samples.iter().map(|v| v[i]).collect();
            allan_deviation(&axis, rate, tau_s)
        })
        .sum::<f64>()
        / 3.0
}

fn within(measured: f64, expected: f64, tolerance: f64, what: &str) {
    let rel = measured / expected - 1.0;
    assert!(
        rel.abs() <= tolerance,
        "{what}: measured {measured:.4e}, configured {expected:.4e} ({:+.1} %)",
        100.0 * rel
    );
    println!(
        "{what}: measured {measured:.4e}, configured {expected:.4e} ({:+.1} %)",
        100.0 * rel
    );
}

#[test]
fn white_noise_density_is_the_allan_deviation_at_one_second() {
    // Given white noise only (ADIS16448 densities), 250 Hz, 2000 s at rest
    let imu = ImuParams {
        accel_noise_density_m_s2_rt_hz: 4.0e-3,
        gyro_noise_density_rad_s_rt_hz: 3.3937e-4,
        ..quiet_imu(250.0)
    };
    let (acc, gyr) = record(&imu_only(imu), 11, 2000.0);
    // Then σ_A(τ) = N/√τ: N at τ = 1 s, N/√10 at 10 s (estimator error ≈ 1.6 % and 5 %)
    within(allan_3(&acc, 250.0, 1.0), 4.0e-3, 0.10, "accel density");
    within(allan_3(&gyr, 250.0, 1.0), 3.3937e-4, 0.10, "gyro density");
    within(
        allan_3(&gyr, 250.0, 10.0),
        3.3937e-4 / 10f64.sqrt(),
        0.15,
        "gyro σ_A(10 s)",
    );
    // And the per-sample σ is N·√rate
    let n = acc.len() as f64;
    let var = acc.iter().map(|v| v[0] * v[0]).sum::<f64>() / n;
    within(
        var.sqrt(),
        4.0e-3 * 250f64.sqrt(),
        0.02,
        "accel per-sample σ",
    );
}

#[test]
fn bias_random_walk_is_the_allan_slope_k_sqrt_tau_over_3() {
    // Given a pure bias random walk (no white noise, no correlation time), 20 Hz, 40 000 s
    let imu = ImuParams {
        accel_bias_random_walk_m_s3_rt_hz: 6.0e-3,
        gyro_bias_random_walk_rad_s2_rt_hz: 3.8785e-5,
        ..quiet_imu(20.0)
    };
    let (acc, gyr) = record(&imu_only(imu), 5, 40_000.0);
    // Then σ_A(τ) = K·√(τ/3) (IEEE 952 rate random walk) at τ = 10 s and 100 s
    for tau in [10.0, 100.0] {
        let k = (tau / 3.0f64).sqrt();
        within(
            allan_3(&acc, 20.0, tau) / k,
            6.0e-3,
            0.15,
            &format!("accel bias random walk from τ = {tau} s"),
        );
        within(
            allan_3(&gyr, 20.0, tau) / k,
            3.8785e-5,
            0.15,
            &format!("gyro bias random walk from τ = {tau} s"),
        );
    }
}

#[test]
fn gps_profile_imu_allan_deviation_at_one_second() {
    // Given the `gps` profile's IMU (white + Gauss–Markov bias with T_c = 300 / 1000 s)
    let p = SensingProfile::Gps.sensor_params().unwrap();
    let i = p.imu;
    let (acc, gyr) = record(&imu_only(i), 3, 3000.0);
    // Then at τ = 1 s ≪ T_c: σ_A² = N² + K²/3
    let expect = |n: f64, k: f64| (n * n + k * k / 3.0).sqrt();
    within(
        allan_3(&acc, i.rate_hz, 1.0),
        expect(
            i.accel_noise_density_m_s2_rt_hz,
            i.accel_bias_random_walk_m_s3_rt_hz,
        ),
        0.10,
        "gps profile accel σ_A(1 s)",
    );
    within(
        allan_3(&gyr, i.rate_hz, 1.0),
        expect(
            i.gyro_noise_density_rad_s_rt_hz,
            i.gyro_bias_random_walk_rad_s2_rt_hz,
        ),
        0.10,
        "gps profile gyro σ_A(1 s)",
    );
}

#[test]
fn correlated_bias_settles_at_k_sqrt_tc_over_2() {
    // Given a Gauss–Markov bias with T_c = 10 s, K = 0.01 (stationary σ = K·√(T_c/2))
    let imu = ImuParams {
        gyro_bias_random_walk_rad_s2_rt_hz: 0.01,
        gyro_bias_correlation_time_s: 10.0,
        ..quiet_imu(10.0)
    };
    let (_, gyr) = record(&imu_only(imu), 9, 40_000.0);
    // When the first 100 s (the walk starts at 0) are dropped
    let tail: Vec<f64> = gyr[1000..].iter().flat_map(|v| *v).collect();
    let var = tail.iter().map(|b| b * b).sum::<f64>() / tail.len() as f64;
    // Then its σ is K·√(T_c/2) = 0.0224 (≈ 4000 correlation times: ≈ 2 % estimator error)
    within(var.sqrt(), 0.01 * 5f64.sqrt(), 0.08, "Gauss–Markov bias σ");
}

#[test]
fn turn_on_bias_has_the_configured_spread_across_seeds() {
    // Given the `gps` profile, When 600 runs start (different seeds)
    let p = SensingProfile::Gps.sensor_params().unwrap();
    let mut acc = Vec::new();
    let mut gyr = Vec::new();
    for seed in 0..600 {
        let s = SensorSuite::new(&p, seed);
        let b = s.errors().imu_bias;
        acc.extend(b.accel_m_s2);
        gyr.extend(b.gyro_rad_s);
    }
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    // Then the turn-on biases spread with σ_on (1800 draws: ≈ 1.7 % estimator error)
    within(
        rms(&acc),
        p.imu.accel_turn_on_bias_std_m_s2,
        0.06,
        "accel turn-on σ",
    );
    within(
        rms(&gyr),
        p.imu.gyro_turn_on_bias_std_rad_s,
        0.06,
        "gyro turn-on σ",
    );
}

#[test]
fn bias_shows_in_the_samples_and_error_terms_use_their_own_streams() {
    // Given the gps IMU and the same IMU without bias walks, one seed
    let p = imu_only(SensingProfile::Gps.sensor_params().unwrap().imu);
    let mut no_walk = p;
    no_walk.imu.accel_bias_random_walk_m_s3_rt_hz = 0.0;
    no_walk.imu.gyro_bias_random_walk_rad_s2_rt_hz = 0.0;
    let mut a = SensorSuite::with_gravity(&p, 21, G);
    let mut b = SensorSuite::with_gravity(&no_walk, 21, G);
    for k in 0..2000u64 {
        let truth = Truth {
            time_s: k as f64 * 0.004,
            ..Truth::default()
        };
        let (ra, rb) = (a.sample(&truth).imu.unwrap(), b.sample(&truth).imu.unwrap());
        let (ba, bb) = (a.errors().imu_bias, b.errors().imu_bias);
        // Then the samples minus their biases (white noise + truth) are the same: the walk
        // draws on its own stream; the turn-on biases are the same draws too
        assert_eq!(bb.gyro_rad_s, b.errors().imu_bias.gyro_rad_s);
        for i in 0..3 {
            let wa = ra.angular_rate_rad_s[i] - ba.gyro_rad_s[i];
            let wb = rb.angular_rate_rad_s[i] - bb.gyro_rad_s[i];
            assert!((wa - wb).abs() < 1e-12, "step {k}: {wa} vs {wb}");
            let fa = ra.specific_force_m_s2[i] - ba.accel_m_s2[i];
            let fb = rb.specific_force_m_s2[i] - bb.accel_m_s2[i];
            assert!((fa - fb).abs() < 1e-12);
        }
        if k == 0 {
            assert_eq!(ba, bb, "turn-on biases differ");
        }
    }
    // And the walk moved the bias away from its turn-on value
    let moved = a.errors().imu_bias.accel_m_s2[0] - b.errors().imu_bias.accel_m_s2[0];
    assert!(moved.abs() > 1e-4, "{moved}");
}

#[test]
fn imu_noise_off_is_exact_even_with_biases_configured() {
    let mut p = imu_only(SensingProfile::Gps.sensor_params().unwrap().imu);
    p.imu.noise_enabled = false;
    let mut s = SensorSuite::with_gravity(&p, 4, G);
    for k in 0..100u64 {
        let truth = Truth {
            time_s: k as f64 * 0.004,
            ..Truth::default()
        };
        let imu = s.sample(&truth).imu.unwrap();
        assert_eq!(imu.specific_force_m_s2, [0.0, 0.0, G]);
        assert_eq!(imu.angular_rate_rad_s, [0.0; 3]);
    }
    assert_eq!(s.errors().imu_bias, Default::default());
}
