//! Estimator tests against simulated physics: the swing CDKF on a noisy pendulum
//! (paper 3.1, Table 2: R = 0.01 rad², q_c = 0.25, 100 Hz updates) and the ESO on a
//! double integrator with an unknown, time-varying disturbance (paper 3.2).

use autopilot::estimation::cdkf::{Cdkf, CdkfParams};
use autopilot::estimation::eso::{Eso, EsoDiscretisation};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const G: f64 = 9.81;
const L: f64 = 0.7;

fn assert_spd(p: &[[f64; 2]; 2], step: usize) {
    assert_eq!(p[0][1], p[1][0], "P not symmetric at step {step}: {p:?}");
    let det = p[0][0] * p[1][1] - p[0][1] * p[1][0];
    assert!(p[0][0] > 0.0 && det > 0.0, "P not PD at step {step}: {p:?}");
}

/// Pendulum φ̈ = −(g/l) sin φ + w (or −(g/l) φ + w if `linear`), RK4 over `h`, w held.
fn pendulum_step(x: [f64; 2], w: f64, h: f64, linear: bool) -> [f64; 2] {
    let f = |s: [f64; 2]| {
        let restoring = if linear { s[0] } else { s[0].sin() };
        [s[1], -(G / L) * restoring + w]
    };
    let add = |a: [f64; 2], k: [f64; 2], c: f64| [a[0] + c * k[0], a[1] + c * k[1]];
    let k1 = f(x);
    let k2 = f(add(x, k1, h / 2.0));
    let k3 = f(add(x, k2, h / 2.0));
    let k4 = f(add(x, k3, h));
    [
        x[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        x[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
    ]
}

/// Run 10⁴ updates at 100 Hz (propagating at the 250 Hz-like split 4+4+2 ms, to exercise
/// arbitrary propagation intervals). With `process_noise` the truth is the filter's own
/// linear model driven by white noise of density q_c (an undamped oscillator so driven
/// grows without bound, which would make the nonlinear pendulum leave the small-angle
/// range); without it, the nonlinear pendulum swings freely. Returns (rate RMS error after 10 s, mean P_rate after
/// 10 s, angle RMS error after 10 s).
fn run_cdkf(seed: u64, amplitude_rad: f64, process_noise: bool) -> (f64, f64, f64) {
    let params = CdkfParams::default();
    let mut f = Cdkf::try_new(&params).expect("valid params");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let meas = Normal::new(0.0, params.measurement_variance_rad2.sqrt()).expect("sigma");
    // truth process noise of density q_c, held over 1 ms: variance q_c / h
    let h = 1e-3;
    let w_dist = Normal::new(0.0, (params.process_noise_density / h).sqrt()).expect("sigma");
    let mut x = [amplitude_rad, 0.0];
    f.reset(0.0);
    let (mut se_rate, mut se_angle, mut sum_p, mut n) = (0.0, 0.0, 0.0, 0usize);
    for k in 0..10_000 {
        for _ in 0..10 {
            let w = if process_noise {
                w_dist.sample(&mut rng)
            } else {
                0.0
            };
            x = pendulum_step(x, w, h, process_noise);
        }
        for dt in [0.004, 0.004, 0.002] {
            f.propagate(dt);
        }
        assert_spd(&f.covariance(), k);
        f.update(x[0] + meas.sample(&mut rng));
        assert_spd(&f.covariance(), k);
        if k >= 1000 {
            se_rate += (f.rate() - x[1]).powi(2);
            se_angle += (f.angle() - x[0]).powi(2);
            sum_p += f.covariance()[1][1];
            n += 1;
        }
    }
    let n = n as f64;
    ((se_rate / n).sqrt(), sum_p / n, (se_angle / n).sqrt())
}

#[test]
fn cdkf_tracks_noisy_5_degree_swing_rate() {
    // Given a free 5° swing (rate amplitude 0.33 rad/s) measured with σ = 0.1 rad at 100 Hz
    for seed in [1, 2, 3] {
        let (rate_rms, p_rate, angle_rms) = run_cdkf(seed, 5f64.to_radians(), false);
        println!(
            "seed {seed}: rate RMS {rate_rms:.4} rad/s, √P₂₂ {:.4}, angle RMS {angle_rms:.4} rad",
            p_rate.sqrt()
        );
        // Then after 10 s the rate error RMS is below 0.12 rad/s, about a third of the
        // 0.33 rad/s rate amplitude and far better than differencing the measurements
        // (σ·√2·100 Hz ≈ 14 rad/s)
        assert!(rate_rms < 0.12, "seed {seed}: {rate_rms}");
        // and the angle error is below the raw measurement noise 0.1 rad
        assert!(angle_rms < 0.05, "seed {seed}: {angle_rms}");
        // and the filter's covariance bounds the error (conservative here: the truth has no
        // process noise while the filter assumes q_c = 0.25)
        assert!(
            rate_rms < 0.75 * p_rate.sqrt(),
            "seed {seed}: {rate_rms} vs {}",
            p_rate.sqrt()
        );
    }
}

#[test]
fn cdkf_is_consistent_when_truth_matches_its_noise_model() {
    // Given a truth driven by white noise of the filter's own density q_c = 0.25
    let (rate_rms, p_rate, _) = run_cdkf(11, 0.0, true);
    let ratio = rate_rms * rate_rms / p_rate;
    println!("consistency: error²/P₂₂ = {ratio:.3}");
    // Then the mean squared rate error matches the filter's covariance (NEES-like ≈ 1)
    assert!((0.6..1.5).contains(&ratio), "{ratio}");
}

#[test]
fn eso_estimates_time_varying_disturbance_at_all_rates() {
    // Given ÿ = d(t) + b·u with d(t) = 2 sin(2π·0.5 t) (like a swinging payload's pull),
    // simulated finely (1 µs Euler sub-steps), sampled at 250, 500, 1000 Hz
    for (method, rate) in [
        (EsoDiscretisation::Current, 250),
        (EsoDiscretisation::Current, 500),
        (EsoDiscretisation::Current, 1000),
        (EsoDiscretisation::Tustin, 250),
    ] {
        let t_s = 1.0 / rate as f64;
        let mut eso = Eso::try_new(1000.0, t_s, method).expect("valid");
        eso.reset(0.0, 0.0, 0.0);
        let (mut y, mut v) = (0.0_f64, 0.0_f64);
        let mut t = 0.0_f64;
        let mut worst = 0.0_f64;
        let sub = 1000 / rate * 1000;
        let h = t_s / sub as f64;
        let d = |t: f64| 2.0 * (std::f64::consts::PI * t).sin();
        for k in 0..(5 * rate) {
            let est = eso.update(y);
            if k > rate {
                worst = worst.max((est[2] - d(t)).abs());
            }
            let bu = -0.5 * y - 0.5 * v;
            for _ in 0..sub {
                v += h * (d(t) + bu);
                y += h * v;
                t += h;
            }
            eso.predict(bu);
        }
        // Then the disturbance error is a small fraction of its 2 m/s² amplitude:
        // |ḋ| ≤ 2π m/s³ times the observer lag ≈ (3/Ω + T) plus sampling
        let bound = 2.0 * std::f64::consts::PI * (3.0 / 1000.0 + 2.0 * t_s);
        println!("{method:?} {rate} Hz: worst TD error {worst:.4} (bound {bound:.4})");
        assert!(worst < bound, "{method:?} {rate} Hz: {worst} ≥ {bound}");
    }
}
