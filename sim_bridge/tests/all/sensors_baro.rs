//! Barometer: ISA troposphere pressure and temperature against the U.S. Standard
//! Atmosphere 1976 table, the pressure-altitude inverse, white noise and drift statistics.

use sim_bridge::sensors::baro::{isa_pressure_altitude_m, isa_pressure_pa, isa_temperature_k};
use sim_bridge::sensors::{BaroParams, SensingProfile, SensorParams, SensorSuite};
use sim_bridge::truth::Truth;

/// U.S. Standard Atmosphere 1976 (NOAA/NASA/USAF, Table I, geopotential altitude): altitude
/// m, pressure Pa, temperature K (the ICAO standard atmosphere below 32 km).
const STANDARD_ATMOSPHERE: [(f64, f64, f64); 7] = [
    (0.0, 101_325.0, 288.15),
    (1_000.0, 89_874.6, 281.65),
    (2_000.0, 79_495.2, 275.15),
    (3_000.0, 70_108.5, 268.65),
    (5_000.0, 54_019.9, 255.65),
    (8_000.0, 35_599.8, 236.15),
    (11_000.0, 22_632.1, 216.65),
];

#[test]
fn isa_matches_the_standard_atmosphere_table() {
    for (h, p, t) in STANDARD_ATMOSPHERE {
        // The table is rounded to 0.1 Pa; the model's constants give it to < 0.1 Pa.
        let model = isa_pressure_pa(h);
        assert!((model - p).abs() < 0.1, "{h} m: {model} Pa vs {p}");
        assert!((isa_temperature_k(h) - t).abs() < 1e-9, "{h} m");
        // And the pressure altitude of that pressure is the altitude back
        assert!((isa_pressure_altitude_m(model) - h).abs() < 1e-6, "{h} m");
    }
    // Roughly 12 Pa per metre near the ground (how baro noise maps to height)
    let per_m = isa_pressure_pa(488.0) - isa_pressure_pa(489.0);
    assert!((per_m - 11.46).abs() < 0.01, "{per_m}");
}

fn baro_only(baro: BaroParams) -> SensorParams {
    let mut p = SensorParams::default();
    p.state.rate_hz = 0.0;
    p.imu.rate_hz = 0.0;
    p.swing.rate_hz = 0.0;
    p.baro = baro;
    p
}

#[test]
fn noiseless_barometer_reads_isa_at_home_altitude_plus_z() {
    // Given home at 488 m MSL (PX4's) and the vehicle 12 m up, noise off
    let mut p = baro_only(BaroParams {
        rate_hz: 50.0,
        noise_enabled: false,
        offset_pa: 0.0,
        ..BaroParams::default()
    });
    p.home.altitude_msl_m = 488.0;
    let mut s = SensorSuite::new(&p, 0);
    let mut truth = Truth::default();
    truth.vehicle.position_m[2] = 12.0;
    let b = s.sample(&truth).baro.unwrap();
    // Then the pressure is ISA(500 m), the pressure altitude 500 m, the temperature ISA's
    assert_eq!(b.pressure_pa, isa_pressure_pa(500.0));
    assert!((b.pressure_altitude_m - 500.0).abs() < 1e-6);
    assert!((b.pressure_hpa() - isa_pressure_pa(500.0) / 100.0).abs() < 1e-12);
    assert!((b.temperature_c - (288.15 - 0.0065 * 500.0 - 273.15)).abs() < 1e-9);
}

#[test]
fn white_noise_and_drift_have_their_sigmas() {
    // Given white noise 1.2 Pa and a drift σ 5 Pa with τ = 2 s (short, to measure it)
    let p = baro_only(BaroParams {
        rate_hz: 50.0,
        noise_std_pa: 1.2,
        drift_std_pa: 5.0,
        drift_correlation_time_s: 2.0,
        ..BaroParams::default()
    });
    let mut s = SensorSuite::new(&p, 3);
    let p0 = isa_pressure_pa(p.home.altitude_msl_m);
    let (mut total, mut drift, mut white) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..200_000u64 {
        let truth = Truth {
            time_s: k as f64 * 0.02,
            ..Truth::default()
        };
        let b = s.sample(&truth).baro.unwrap();
        let d = s.errors().baro_pa;
        total.push(b.pressure_pa - p0);
        drift.push(d);
        white.push(b.pressure_pa - p0 - d);
    }
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    // Then (4000 s = 2000 τ: ≈ 3 % error on the drift σ)
    let (w, d, t) = (rms(&white), rms(&drift), rms(&total));
    println!("baro white σ {w:.3} Pa (1.2), drift σ {d:.3} Pa (5.0), total {t:.3} Pa");
    assert!((w / 1.2 - 1.0).abs() < 0.02, "{w}");
    assert!((d / 5.0 - 1.0).abs() < 0.08, "{d}");
    assert!(
        (t / (1.2f64.powi(2) + 25.0).sqrt() - 1.0).abs() < 0.08,
        "{t}"
    );
}

#[test]
fn gps_profile_barometer_is_on_at_fifty_hertz() {
    let p = SensingProfile::Gps.sensor_params().unwrap();
    let mut s = SensorSuite::new(&p, 0);
    let n = (0..=250u64)
        .filter(|k| {
            let truth = Truth {
                time_s: *k as f64 * 0.004,
                ..Truth::default()
            };
            s.sample(&truth).baro.is_some()
        })
        .count();
    assert_eq!(n, 51);
}
