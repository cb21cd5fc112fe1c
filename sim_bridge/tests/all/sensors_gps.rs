//! GPS receiver: Gauss–Markov position error (stationary σ, correlation time), white
//! velocity noise, exact latency through the delay buffer, scheduled dropouts, geodetic
//! output consistent with the autopilot's projection, course over ground.

use sim_bridge::disturbance::GpsDropout;
use sim_bridge::params::PlantConfig;
use sim_bridge::sensors::geodetic::EARTH_RADIUS_M;
use sim_bridge::sensors::{
    GpsFixType, GpsParams, GpsSample, SensingProfile, SensorParams, SensorSuite,
};
use sim_bridge::truth::Truth;

/// Only a GPS with these settings.
fn gps_only(gps: GpsParams) -> SensorParams {
    let mut p = SensorParams::default();
    p.state.rate_hz = 0.0;
    p.imu.rate_hz = 0.0;
    p.swing.rate_hz = 0.0;
    p.gps = gps;
    p
}

/// Readings over `seconds` of a vehicle at rest at the origin, sampled every `call_dt`.
fn readings(p: &SensorParams, seed: u64, seconds: f64, call_dt: f64) -> Vec<GpsSample> {
    let mut s = SensorSuite::new(p, seed);
    let n = (seconds / call_dt).round() as u64;
    (0..=n)
        .filter_map(|k| {
            let truth = Truth {
                time_s: k as f64 * call_dt,
                ..Truth::default()
            };
            s.sample(&truth).gps
        })
        .collect()
}

fn std_dev(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt()
}

/// Sample autocorrelation at `lag`.
fn autocorrelation(x: &[f64], lag: usize) -> f64 {
    let n = x.len();
    let m = x.iter().sum::<f64>() / n as f64;
    let var: f64 = x.iter().map(|v| (v - m).powi(2)).sum();
    let cov: f64 = (0..n - lag).map(|i| (x[i] - m) * (x[i + lag] - m)).sum();
    cov / var
}

fn report(what: &str, measured: f64, expected: f64, tolerance: f64) {
    let rel = measured / expected - 1.0;
    println!(
        "{what}: measured {measured:.4}, configured {expected:.4} ({:+.1} %)",
        100.0 * rel
    );
    assert!(rel.abs() <= tolerance, "{what}: {measured} vs {expected}");
}

#[test]
fn gauss_markov_error_has_its_sigma_and_correlation_time() {
    // Given σ_h = 0.5 m, σ_v = 0.8 m, τ = 5 s, 10 Hz, no latency, 40 000 s (8000 τ)
    let gps = GpsParams {
        rate_hz: 10.0,
        latency_s: 0.0,
        position_correlation_time_s: 5.0,
        ..GpsParams::default()
    };
    let r = readings(&gps_only(gps), 17, 40_000.0, 0.1);
    assert_eq!(r.len(), 400_001);
    let axis = |i: usize| r.iter().map(|g| g.position_m[i]).collect::<Vec<_>>();
    let (x, y, z) = (axis(0), axis(1), axis(2));
    // Then each horizontal axis has σ_h, the vertical σ_v (≈ √(2τ/T) = 1.6 % error)
    report("north σ", std_dev(&x), 0.5, 0.06);
    report("west σ", std_dev(&y), 0.5, 0.06);
    report("up σ", std_dev(&z), 0.8, 0.06);
    // And the horizontal radial RMS is √2·σ_h
    let radial =
        (x.iter().zip(&y).map(|(a, b)| a * a + b * b).sum::<f64>() / x.len() as f64).sqrt();
    report("horizontal radial RMS", radial, 0.5 * 2f64.sqrt(), 0.06);
    // And the autocorrelation is e^(−Δt/τ): τ from lag 1, and ρ(τ) = e^(−1)
    for (name, v) in [("north", &x), ("up", &z)] {
        let rho1 = autocorrelation(v, 1);
        report(&format!("{name} τ from lag 1"), -0.1 / rho1.ln(), 5.0, 0.10);
        let rho_tau = autocorrelation(v, 50);
        assert!(
            (rho_tau - (-1f64).exp()).abs() < 0.04,
            "{name}: ρ(τ) = {rho_tau}"
        );
    }
}

#[test]
fn gps_profile_error_is_slow_with_sixty_second_correlation() {
    // Given the `gps` profile's receiver (σ_h 0.5 m, σ_v 0.8 m, τ 60 s), 60 000 s at 10 Hz
    let mut gps = SensingProfile::Gps.sensor_params().unwrap().gps;
    gps.latency_s = 0.0;
    assert_eq!(gps.position_correlation_time_s, 60.0);
    let r = readings(&gps_only(gps), 2, 60_000.0, 0.1);
    let x: Vec<f64> = r.iter().map(|g| g.position_m[0]).collect();
    let z: Vec<f64> = r.iter().map(|g| g.position_m[2]).collect();
    // Then σ and τ are recovered (1000 τ: ≈ 4.5 % σ error)
    report("gps profile north σ", std_dev(&x), 0.5, 0.12);
    report("gps profile up σ", std_dev(&z), 0.8, 0.12);
    report(
        "gps profile τ from lag 1",
        -0.1 / autocorrelation(&x, 1).ln(),
        60.0,
        0.15,
    );
    // And the reading reports eph = σ_h, epv = σ_v, a 3-D fix with 10 satellites
    let g = r[10];
    assert_eq!((g.eph_m, g.epv_m, g.speed_accuracy_m_s), (0.5, 0.8, 0.1));
    assert_eq!((g.fix_type, g.satellites), (GpsFixType::Fix3d, 10));
    assert_eq!(g.fix_type.mavlink_value(), 3);
}

#[test]
fn velocity_noise_is_white_with_its_sigma() {
    let gps = GpsParams {
        rate_hz: 10.0,
        latency_s: 0.0,
        ..GpsParams::default()
    };
    let r = readings(&gps_only(gps), 8, 5_000.0, 0.1);
    let vx: Vec<f64> = r.iter().map(|g| g.velocity_m_s[0]).collect();
    let vz: Vec<f64> = r.iter().map(|g| g.velocity_m_s[2]).collect();
    report("velocity north σ", std_dev(&vx), 0.1, 0.03);
    report("velocity up σ", std_dev(&vz), 0.12, 0.03);
    assert!(autocorrelation(&vx, 1).abs() < 0.01);
}

/// A vehicle that steps from x = 0 to x = 1 m at `step_s` and drifts along y at 1 m/s.
fn stepping_truth(t: f64, step_s: f64) -> Truth {
    let mut tr = Truth {
        time_s: t,
        ..Truth::default()
    };
    tr.vehicle.position_m = [if t >= step_s { 1.0 } else { 0.0 }, t, 5.0];
    tr.vehicle.velocity_m_s = [0.0, 1.0, 0.0];
    tr
}

#[test]
fn latency_delays_a_step_by_exactly_the_latency() {
    // Given a noiseless GPS at 10 Hz with 100 ms latency, called every 4 ms
    let gps = GpsParams {
        rate_hz: 10.0,
        noise_enabled: false,
        latency_s: 0.1,
        ..GpsParams::default()
    };
    let mut s = SensorSuite::new(&gps_only(gps), 0);
    let mut out = Vec::new();
    for k in 0..=1000u64 {
        let t = k as f64 * 0.004;
        if let Some(g) = s.sample(&stepping_truth(t, 1.0)).gps {
            out.push(g);
        }
    }
    // Then nothing is published before t = L, and each reading is the truth of t − L
    assert!(
        (out[0].time_s - 0.1).abs() < 1e-9,
        "first at {}",
        out[0].time_s
    );
    assert_eq!(out.len(), 40);
    for g in &out {
        assert!((g.time_s - g.sample_time_s - 0.1).abs() < 1e-12);
        // y is the ramp y = t: the reading's y is the recorded truth at t − L (the
        // instants differ from sample_time_s only by float round-off)
        assert!(
            (g.position_m[1] - g.sample_time_s).abs() < 1e-12,
            "at {}",
            g.time_s
        );
    }
    // And the step at 1.0 s shows first in the reading published at 1.1 s
    let first_high = out.iter().find(|g| g.position_m[0] == 1.0).unwrap();
    assert!(
        (first_high.time_s - 1.1).abs() < 1e-9,
        "{}",
        first_high.time_s
    );
    assert!((first_high.sample_time_s - 1.0).abs() < 1e-9);
}

#[test]
fn latency_off_the_call_grid_interpolates_the_truth() {
    // Given a 6 ms latency with calls every 4 ms (between two recorded states)
    let gps = GpsParams {
        rate_hz: 10.0,
        noise_enabled: false,
        latency_s: 0.006,
        ..GpsParams::default()
    };
    let mut s = SensorSuite::new(&gps_only(gps), 0);
    let mut n = 0;
    for k in 0..=500u64 {
        let t = k as f64 * 0.004;
        if let Some(g) = s.sample(&stepping_truth(t, 100.0)).gps {
            // Then y (a ramp) is the ramp at t − 6 ms
            assert!((g.position_m[1] - (g.time_s - 0.006)).abs() < 1e-12);
            n += 1;
        }
    }
    assert_eq!(n, 20);
}

#[test]
fn dropouts_drop_the_fix_for_their_window_then_the_error_continues() {
    // Given a dropout of GPS samples in [2.0, 5.0) s, 100 ms latency
    let p = gps_only(SensingProfile::Gps.sensor_params().unwrap().gps);
    let dropouts = [GpsDropout {
        start_s: 2.0,
        duration_s: 3.0,
    }];
    let mut s = SensorSuite::with_dropouts(&p, 4, 9.81, &dropouts);
    let mut held = None;
    let (mut lost, mut fixed) = (0, 0);
    for k in 0..=2500u64 {
        let t = k as f64 * 0.004;
        let Some(g) = s.sample(&stepping_truth(t, 100.0)).gps else {
            continue;
        };
        let in_window = g.sample_time_s >= 2.0 - 1e-9 && g.sample_time_s < 5.0 - 1e-9;
        if in_window {
            // Then the receiver keeps publishing without a fix, holding the last position
            assert_eq!(g.fix_type, GpsFixType::NoFix, "at {}", g.sample_time_s);
            assert_eq!(g.fix_type.mavlink_value(), 1);
            assert_eq!(g.satellites, 0);
            assert_eq!((g.eph_m, g.epv_m), (100.0, 100.0));
            assert_eq!(g.velocity_m_s, [0.0; 3]);
            assert_eq!(Some(g.position_m), held);
            lost += 1;
        } else {
            assert_eq!(g.fix_type, GpsFixType::Fix3d, "at {}", g.sample_time_s);
            assert_eq!(g.satellites, 10);
            held = Some(g.position_m);
            fixed += 1;
        }
    }
    assert_eq!(lost, 30);
    assert_eq!(fixed, 70);
}

#[test]
fn dropouts_come_from_the_disturbance_table() {
    let text = "[[disturbance.gps_dropouts]]\nstart_s = 1.0\nduration_s = 0.5\n";
    let cfg =
        PlantConfig::from_toml_str_with_sensing(text, "drop.toml", SensingProfile::Gps).unwrap();
    assert_eq!(cfg.disturbance.gps_dropouts.len(), 1);
    let mut s = cfg.sensor_suite();
    let fixes: Vec<(f64, GpsFixType)> = (0..=500u64)
        .filter_map(|k| {
            let truth = Truth {
                time_s: k as f64 * 0.004,
                ..Truth::default()
            };
            s.sample(&truth).gps.map(|g| (g.sample_time_s, g.fix_type))
        })
        .collect();
    for (ts, fix) in fixes {
        let expected = if (1.0 - 1e-9..1.5 - 1e-9).contains(&ts) {
            GpsFixType::NoFix
        } else {
            GpsFixType::Fix3d
        };
        assert_eq!(fix, expected, "sample at {ts}");
    }
}

#[test]
fn geodetic_position_inverts_to_the_local_reading_with_the_autopilots_projection() {
    // Given a noisy reading at a position 300 m north-west of home, 40 m up
    let p = gps_only(GpsParams {
        rate_hz: 10.0,
        latency_s: 0.0,
        ..GpsParams::default()
    });
    let mut s = SensorSuite::new(&p, 1);
    let mut truth = Truth::default();
    truth.vehicle.position_m = [300.0, 250.0, 40.0];
    let g = s.sample(&truth).gps.unwrap();
    // When converted back as the autopilot does (equirectangular about home, R = 6371 km)
    let h = p.home;
    let north = EARTH_RADIUS_M * (g.latitude_deg - h.latitude_deg).to_radians();
    let east = EARTH_RADIUS_M
        * h.latitude_deg.to_radians().cos()
        * (g.longitude_deg - h.longitude_deg).to_radians();
    // Then it is the reading's local position (error included), to well below a millimetre
    assert!((north - g.position_m[0]).abs() < 1e-6, "{north}");
    assert!((-east - g.position_m[1]).abs() < 1e-6, "{east}");
    assert!((g.altitude_msl_m - (h.altitude_msl_m + g.position_m[2])).abs() < 1e-9);
    assert!(g.position_m[0] != 300.0, "noise applied");
}

#[test]
fn course_over_ground_is_clockwise_from_north() {
    let p = gps_only(GpsParams {
        rate_hz: 10.0,
        latency_s: 0.0,
        noise_enabled: false,
        ..GpsParams::default()
    });
    let deg = std::f64::consts::PI / 180.0;
    // Paper frame: x north, y west. East = −y.
    for (v, course, speed) in [
        ([1.0, 0.0], 0.0, 1.0),
        ([0.0, -2.0], 90.0 * deg, 2.0),
        ([-1.0, 0.0], 180.0 * deg, 1.0),
        ([0.0, 1.0], 270.0 * deg, 1.0),
        ([1.0, 1.0], 315.0 * deg, 2f64.sqrt()),
    ] {
        let mut s = SensorSuite::new(&p, 0);
        let mut truth = Truth::default();
        truth.vehicle.velocity_m_s = [v[0], v[1], 0.3];
        let g = s.sample(&truth).gps.unwrap();
        assert!(
            (g.course_rad - course).abs() < 1e-12,
            "{v:?}: {}",
            g.course_rad
        );
        assert!((g.ground_speed_m_s - speed).abs() < 1e-12);
        assert_eq!(g.velocity_m_s, truth.vehicle.velocity_m_s);
    }
}

#[test]
fn rtk_profile_is_centimetre_level_with_an_rtk_fix() {
    let mut gps = SensingProfile::Rtk.sensor_params().unwrap().gps;
    gps.latency_s = 0.0;
    let r = readings(&gps_only(gps), 6, 2_000.0, 0.1);
    let x: Vec<f64> = r.iter().map(|g| g.position_m[0]).collect();
    report("rtk north σ", std_dev(&x), 0.025, 0.06);
    assert_eq!(r[0].fix_type, GpsFixType::RtkFixed);
    assert_eq!(r[0].fix_type.mavlink_value(), 6);
}

#[test]
fn a_dropout_from_the_start_reports_home_not_the_truth() {
    let p = gps_only(GpsParams {
        rate_hz: 10.0,
        latency_s: 0.0,
        ..GpsParams::default()
    });
    let dropouts = [GpsDropout {
        start_s: 0.0,
        duration_s: 1.0,
    }];
    let mut s = SensorSuite::with_dropouts(&p, 0, 9.81, &dropouts);
    let mut truth = Truth::default();
    truth.vehicle.position_m = [50.0, -20.0, 3.0];
    let g = s.sample(&truth).gps.unwrap();
    assert_eq!(g.fix_type, GpsFixType::NoFix);
    assert_eq!(g.position_m, [0.0; 3]);
    assert_eq!(
        (g.latitude_deg, g.longitude_deg),
        (p.home.latitude_deg, p.home.longitude_deg)
    );
}
