//! Disturbance tests: kick scheduling boundaries, constant wind/drag forces, gust models.

use sim_bridge::disturbance::{DisturbanceParams, Disturbances, GustModel, SwingKick, WindParams};

fn kicks() -> DisturbanceParams {
    DisturbanceParams {
        swing_kicks: vec![
            SwingKick {
                time_s: 2.0,
                delta_rate_rad_s: [0.0, 0.5],
            },
            SwingKick {
                time_s: 1.0,
                delta_rate_rad_s: [0.1, 0.0],
            },
            SwingKick {
                time_s: 2.0,
                delta_rate_rad_s: [0.0, -0.25],
            },
        ],
        wind: WindParams::default(),
        gps_dropouts: vec![],
    }
}

#[test]
fn kicks_between_uses_open_closed_interval() {
    let d = Disturbances::new(&kicks(), 0);
    // t0 < t ≤ t1: a kick at exactly t1 is included, at exactly t0 excluded
    assert_eq!(
        d.kicks_between(0.999, 1.0).collect::<Vec<_>>(),
        vec![[0.1, 0.0]]
    );
    assert_eq!(d.kicks_between(1.0, 1.5).count(), 0);
    assert_eq!(
        d.kicks_between(1.5, 2.0).collect::<Vec<_>>(),
        vec![[0.0, 0.5], [0.0, -0.25]]
    );
    assert_eq!(d.kicks_between(2.0, 100.0).count(), 0);
    assert_eq!(d.kicks_between(0.0, 10.0).count(), 3);
}

#[test]
fn stepping_applies_each_kick_exactly_once() {
    // Given 1 kHz steps with accumulated time, When asking per step, Then 3 kicks total
    let d = Disturbances::new(&kicks(), 0);
    let (mut t, dt) = (0.0f64, 0.001);
    let mut total = [0.0; 2];
    let mut n = 0;
    for _ in 0..3000 {
        for k in d.kicks_between(t, t + dt) {
            total[0] += k[0];
            total[1] += k[1];
            n += 1;
        }
        t += dt;
    }
    assert_eq!(n, 3);
    assert!((total[0] - 0.1).abs() < 1e-15 && (total[1] - 0.25).abs() < 1e-15);
}

#[test]
fn no_wind_by_default() {
    let mut d = Disturbances::new(&DisturbanceParams::default(), 0);
    let (fv, fp) = d.wind_forces(3.0, [2.0, 1.0, 0.0], [2.0, 1.0, -1.0]);
    assert_eq!(fv, [0.0; 3]);
    assert_eq!(fp, [0.0; 3]);
}

#[test]
fn constant_wind_gives_quadratic_drag_and_constant_forces() {
    // Given a 5 m/s wind along +x, drag c_v = 0.03, c_p = 0.01 N/(m/s)², plus constant forces
    let p = DisturbanceParams {
        swing_kicks: vec![],
        wind: WindParams {
            mean_velocity_m_s: [5.0, 0.0, 0.0],
            vehicle_drag_n_s2_m2: 0.03,
            payload_drag_n_s2_m2: 0.01,
            vehicle_force_n: [0.0, 0.5, 0.0],
            payload_force_n: [0.0, 0.0, -0.2],
            ..WindParams::default()
        },
        gps_dropouts: vec![],
    };
    let mut d = Disturbances::new(&p, 0);
    // When the vehicle hovers and the payload moves at 1 m/s along +x
    let (fv, fp) = d.wind_forces(1.0, [0.0; 3], [1.0, 0.0, 0.0]);
    // Then F = F_const + c |w − v| (w − v)
    assert!((fv[0] - 0.03 * 25.0).abs() < 1e-12);
    assert!((fv[1] - 0.5).abs() < 1e-12 && fv[2] == 0.0);
    assert!((fp[0] - 0.01 * 16.0).abs() < 1e-12);
    assert!((fp[2] + 0.2).abs() < 1e-12);
    // And the same at any time (no gusts), and zero when moving with the wind
    let (fv2, _) = d.wind_forces(50.0, [5.0, 0.0, 0.0], [0.0; 3]);
    assert_eq!(fv2, [0.0, 0.5, 0.0]);
}

#[test]
fn drag_opposes_motion_in_still_air() {
    let p = DisturbanceParams {
        swing_kicks: vec![],
        wind: WindParams {
            vehicle_drag_n_s2_m2: 0.04,
            ..WindParams::default()
        },
        gps_dropouts: vec![],
    };
    let mut d = Disturbances::new(&p, 0);
    let (fv, _) = d.wind_forces(0.0, [3.0, 4.0, 0.0], [0.0; 3]);
    // |v| = 5: F = −0.04·5·v
    assert!((fv[0] + 0.6).abs() < 1e-12 && (fv[1] + 0.8).abs() < 1e-12);
}

#[test]
fn sinusoidal_gust_follows_its_formula() {
    let p = DisturbanceParams {
        swing_kicks: vec![],
        wind: WindParams {
            mean_velocity_m_s: [1.0, 0.0, 0.0],
            gust_model: GustModel::Sinusoid,
            gust_amplitude_m_s: [2.0, 1.0, 0.0],
            gust_period_s: 4.0,
            ..WindParams::default()
        },
        gps_dropouts: vec![],
    };
    let mut d = Disturbances::new(&p, 0);
    let w = d.wind_velocity(1.0); // quarter period: sin = 1
    assert!((w[0] - 3.0).abs() < 1e-12 && (w[1] - 1.0).abs() < 1e-12);
    let w = d.wind_velocity(3.0); // three quarters: sin = −1
    assert!((w[0] + 1.0).abs() < 1e-12 && (w[1] + 1.0).abs() < 1e-12);
}

fn random_gust(seed: u64) -> Disturbances {
    let p = DisturbanceParams {
        swing_kicks: vec![],
        wind: WindParams {
            gust_model: GustModel::Random,
            gust_amplitude_m_s: [1.5, 0.5, 0.0],
            gust_time_constant_s: 1.0,
            gust_update_period_s: 0.01,
            ..WindParams::default()
        },
        gps_dropouts: vec![],
    };
    Disturbances::new(&p, seed)
}

#[test]
fn random_gust_is_deterministic_and_independent_of_call_pattern() {
    // Given two processes with one seed
    let mut a = random_gust(11);
    let mut b = random_gust(11);
    // When one is evaluated at every RK4 stage time and the other only at 10 ms marks
    let mut wa = Vec::new();
    for k in 0..1000 {
        let t = k as f64 * 1e-3;
        a.wind_velocity(t);
        a.wind_velocity(t + 5e-4);
        a.wind_velocity(t + 5e-4);
        if k % 10 == 0 {
            wa.push(a.wind_velocity(t));
        }
    }
    let wb: Vec<_> = (0..100).map(|k| b.wind_velocity(k as f64 * 0.01)).collect();
    // Then the values agree (a function of time only)
    for (x, y) in wa.iter().zip(&wb) {
        for i in 0..3 {
            assert!((x[i] - y[i]).abs() < 1e-12);
        }
    }
    // And going back in time regenerates the same values
    let w_early = b.wind_velocity(0.37);
    let mut c = random_gust(11);
    assert!((c.wind_velocity(0.37)[0] - w_early[0]).abs() < 1e-12);
    // And another seed differs
    let mut d = random_gust(12);
    assert_ne!(d.wind_velocity(0.5), random_gust(11).wind_velocity(0.5));
    // And an axis with zero amplitude stays calm
    assert_eq!(wb.iter().map(|w| w[2].abs()).fold(0.0, f64::max), 0.0);
}

#[test]
fn random_gust_has_its_stationary_statistics() {
    // Given a Gauss–Markov gust with σ = 1.5 m/s, T = 1 s (x axis), sampled every 1 s over 4000 s
    let mut d = random_gust(5);
    let xs: Vec<f64> = (0..4000).map(|k| d.wind_velocity(k as f64)[0]).collect();
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // Lag-1 (1 s) autocorrelation should be e^(−1) ≈ 0.368
    let cov1 = xs
        .windows(2)
        .map(|w| (w[0] - mean) * (w[1] - mean))
        .sum::<f64>()
        / (n - 1.0);
    let rho = cov1 / var;
    // Then mean ≈ 0, σ² ≈ 2.25, ρ(1 s) ≈ 0.368. With ρ = 0.37 the effective sample count
    // is ≈ 4000·(1−ρ)/(1+ρ) ≈ 1840: s.e.(mean) ≈ 0.035, s.e.(var) ≈ 0.08, s.e.(ρ) ≈ 0.015.
    assert!(mean.abs() < 0.18, "mean {mean}");
    assert!((var - 2.25).abs() < 0.4, "var {var}");
    assert!((rho - (-1.0f64).exp()).abs() < 0.08, "rho {rho}");
}

#[test]
fn random_gust_is_continuous_between_grid_points() {
    let mut d = random_gust(9);
    let mut prev = d.wind_velocity(0.0);
    for k in 1..20_000 {
        let w = d.wind_velocity(k as f64 * 1e-4);
        // A fresh draw per call would jump by ~σ√(2h/T) ≈ 0.2; interpolated, a 0.1 ms move is
        // 1/100 of one cell increment.
        assert!((w[0] - prev[0]).abs() < 0.02, "jump at k={k}");
        prev = w;
    }
}
