//! Magnetometer: the earth field from intensity, inclination and declination, rotated into
//! the body frame; heading and dip recovered from the samples; offset and noise.

use sim_bridge::sensors::attitude::rotation_matrix;
use sim_bridge::sensors::{MagParams, SensingProfile, SensorParams, SensorSuite};
use sim_bridge::truth::Truth;

fn mag_only(mag: MagParams) -> SensorParams {
    let mut p = SensorParams::default();
    p.state.rate_hz = 0.0;
    p.imu.rate_hz = 0.0;
    p.swing.rate_hz = 0.0;
    p.mag = mag;
    p
}

fn noiseless(incl: f64, decl: f64) -> SensorParams {
    mag_only(MagParams {
        rate_hz: 50.0,
        noise_enabled: false,
        field_intensity_gauss: 0.5,
        inclination_deg: incl,
        declination_deg: decl,
        ..MagParams::default()
    })
}

fn field_at(p: &SensorParams, euler: [f64; 3]) -> [f64; 3] {
    let mut s = SensorSuite::new(p, 0);
    let mut truth = Truth::default();
    truth.vehicle.euler_rad = euler;
    s.sample(&truth).mag.unwrap().field_gauss
}

#[test]
fn level_north_facing_reads_the_field_in_paper_axes() {
    // Given I = 60°, D = +10° (east), level, yaw 0 (nose north)
    let m = field_at(&noiseless(60.0, 10.0), [0.0; 3]);
    let (i, d) = (60f64.to_radians(), 10f64.to_radians());
    // Then x = F cos I cos D (north), y = −F cos I sin D (west axis: an east field is −y),
    // z = −F sin I (the field dips down, z is up)
    assert!((m[0] - 0.5 * i.cos() * d.cos()).abs() < 1e-15);
    assert!((m[1] + 0.5 * i.cos() * d.sin()).abs() < 1e-15);
    assert!((m[2] + 0.5 * i.sin()).abs() < 1e-15);
}

#[test]
fn heading_and_dip_come_back_from_the_body_field() {
    let p = noiseless(63.15, 3.33);
    for yaw_deg in [-170.0f64, -45.0, 0.0, 30.0, 120.0] {
        let yaw = yaw_deg.to_radians();
        let m = field_at(&p, [0.0, 0.0, yaw]);
        // Level: the field's azimuth in body axes is −D − ψ (ψ counter-clockwise from
        // north, seen from above), so ψ = −D − atan2(m_y, m_x)
        let psi = -3.33f64.to_radians() - m[1].atan2(m[0]);
        let err = (psi - yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(err.abs() < 1e-12, "yaw {yaw_deg}: {}", psi.to_degrees());
        let dip = (-m[2]).atan2(m[0].hypot(m[1]));
        assert!((dip - 63.15f64.to_radians()).abs() < 1e-12);
    }
    // Tilted: R·m_body is the earth field again and |m| = F
    let e = [0.3, -0.2, 2.0];
    let m = field_at(&p, e);
    let r = rotation_matrix(e);
    let inertial: Vec<f64> = (0..3)
        .map(|i| (0..3).map(|j| r[i][j] * m[j]).sum())
        .collect();
    let expect = p.mag.earth_field_gauss();
    for i in 0..3 {
        assert!((inertial[i] - expect[i]).abs() < 1e-15);
    }
    let norm = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
    assert!((norm - 0.5).abs() < 1e-15);
}

#[test]
fn offset_and_noise_sigma_per_axis() {
    let p = mag_only(MagParams {
        rate_hz: 50.0,
        noise_std_gauss: [0.02, 0.02, 0.03],
        offset_gauss: [0.1, -0.05, 0.0],
        ..MagParams::default()
    });
    let clean = p.mag.earth_field_gauss();
    let mut s = SensorSuite::new(&p, 12);
    let mut sum = [0.0; 3];
    let mut sq = [0.0; 3];
    let n = 50_000u64;
    for k in 0..n {
        let truth = Truth {
            time_s: k as f64 * 0.02,
            ..Truth::default()
        };
        let m = s.sample(&truth).mag.unwrap().field_gauss;
        for i in 0..3 {
            let e = m[i] - clean[i];
            sum[i] += e;
            sq[i] += e * e;
        }
    }
    for (i, (o, sd)) in [(0.1, 0.02), (-0.05, 0.02), (0.0, 0.03)]
        .into_iter()
        .enumerate()
    {
        let mean = sum[i] / n as f64;
        let std = (sq[i] / n as f64 - mean * mean).sqrt();
        assert!((mean - o).abs() < 5e-4, "axis {i}: mean {mean}");
        assert!((std / sd - 1.0).abs() < 0.02, "axis {i}: σ {std}");
    }
}

#[test]
fn gps_profile_magnetometer_is_on_at_fifty_hertz_with_the_home_field() {
    let p = SensingProfile::Gps.sensor_params().unwrap();
    assert_eq!(p.mag.rate_hz, 50.0);
    assert_eq!(
        p.mag.field_intensity_gauss,
        MagParams::default().field_intensity_gauss
    );
    assert!(SensingProfile::Mocap.sensor_params().unwrap().mag.rate_hz == 0.0);
}
