//! Sensing profiles: every profile parses and validates, says where each number comes from,
//! combines with a configuration as documented (profile base, explicit keys override,
//! legacy noise switch in `ideal` only); bad sensor settings are refused naming the key;
//! runs are deterministic by seed and the sensors' streams independent.

use sim_bridge::params::{ConfigError, PlantConfig};
use sim_bridge::scenario::plant_setup_from_str;
use sim_bridge::sensors::{GpsFixType, SensingProfile, SensorParams, SensorSuite};
use sim_bridge::truth::Truth;

#[test]
fn every_profile_parses_validates_and_has_its_sensors() {
    for p in SensingProfile::ALL {
        let sensors = p.sensor_params().unwrap_or_else(|e| panic!("{p}: {e}"));
        let cfg = PlantConfig {
            sensors,
            ..PlantConfig::default()
        };
        cfg.validate().unwrap_or_else(|e| panic!("{p}: {e}"));
        assert_eq!(p.name().parse::<SensingProfile>().unwrap(), p);
        let s = &cfg.sensors;
        let on = |r: f64| r > 0.0;
        // (state, imu, mag, baro, gps, mocap, swing)
        let set = (
            on(s.state.rate_hz),
            on(s.imu.rate_hz),
            on(s.mag.rate_hz),
            on(s.baro.rate_hz),
            on(s.gps.rate_hz),
            on(s.mocap.rate_hz),
            on(s.swing.rate_hz),
        );
        let expected = match p {
            SensingProfile::Ideal => (true, true, false, false, false, false, true),
            SensingProfile::Mocap => (false, true, false, false, false, true, true),
            SensingProfile::Gps | SensingProfile::Rtk => {
                (false, true, true, true, true, false, true)
            }
        };
        assert_eq!(set, expected, "{p}");
        if !p.is_ideal() {
            assert!(s.noise_enabled && s.imu.accel_noise_density_m_s2_rt_hz > 0.0);
        }
    }
    let gps = SensingProfile::Gps.sensor_params().unwrap().gps;
    assert_eq!(
        (
            gps.rate_hz,
            gps.latency_s,
            gps.horizontal_std_m,
            gps.vertical_std_m
        ),
        (10.0, 0.1, 0.5, 0.8)
    );
    let rtk = SensingProfile::Rtk.sensor_params().unwrap().gps;
    assert_eq!(rtk.fix_type, GpsFixType::RtkFixed);
    assert!(rtk.horizontal_std_m < 0.05);
    let mocap = SensingProfile::Mocap.sensor_params().unwrap().mocap;
    assert!((0.001..=0.005).contains(&mocap.position_std_m));
    assert!((100.0..=250.0).contains(&mocap.rate_hz));
}

#[test]
fn every_number_in_a_profile_says_where_it_comes_from() {
    for p in SensingProfile::ALL {
        for (n, line) in p.toml_text().lines().enumerate() {
            let code = line.split('#').next().unwrap_or("");
            if code.contains('=') && code.chars().any(|c| c.is_ascii_digit()) {
                let comment = line.split_once('#').map(|(_, c)| c.trim()).unwrap_or("");
                assert!(
                    comment.len() >= 4,
                    "{}:{}: a number without its source: {line}",
                    p.origin(),
                    n + 1
                );
            }
        }
    }
}

#[test]
fn unknown_profile_names_are_refused_listing_the_valid_ones() {
    let e = "lidar".parse::<SensingProfile>().unwrap_err().to_string();
    assert!(
        e.contains("lidar") && e.contains("ideal") && e.contains("rtk"),
        "{e}"
    );
    let e = plant_setup_from_str("[scenario]\nsensing = \"lidar\"\n", "s.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.toml") && e.contains("lidar"), "{e}");
}

#[test]
fn a_configuration_overrides_only_the_keys_it_writes() {
    // Given the gps profile and a file that tunes two GPS keys and the swing rate
    let text =
        "[sensors.gps]\nlatency_s = 0.15\nsatellites = 14\n[sensors.swing]\nrate_hz = 50.0\n";
    let c =
        PlantConfig::from_toml_str_with_sensing(text, "tune.toml", SensingProfile::Gps).unwrap();
    let gps = SensingProfile::Gps.sensor_params().unwrap();
    // Then those keys are the file's and every other key the profile's
    assert_eq!(c.sensors.gps.latency_s, 0.15);
    assert_eq!(c.sensors.gps.satellites, 14);
    assert_eq!(c.sensors.swing.rate_hz, 50.0);
    assert_eq!(c.sensors.gps.horizontal_std_m, gps.gps.horizontal_std_m);
    assert_eq!(c.sensors.imu, gps.imu);
    assert_eq!(c.sensors.state.rate_hz, 0.0);
    // And the shipped plant.toml on top of a profile keeps the profile's sensors
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/plant.toml");
    for p in SensingProfile::ALL {
        let c = PlantConfig::load_with_sensing(&shipped, p).unwrap();
        assert_eq!(c.sensors, p.sensor_params().unwrap(), "{p}");
    }
}

#[test]
fn legacy_noise_switch_applies_to_ideal_only() {
    let scenario = |sensing: &str, noise: bool| {
        format!("[scenario]\nsensing = \"{sensing}\"\nnoise = {noise}\n")
    };
    // `ideal` keeps the old meaning: noise = false silences every sensor
    let s = plant_setup_from_str(&scenario("ideal", false), "a.toml").unwrap();
    assert!(!s.config.sensors.noise_enabled);
    assert_eq!(s.sensing, Some(SensingProfile::Ideal));
    let s = plant_setup_from_str(&scenario("ideal", true), "a.toml").unwrap();
    assert!(s.config.sensors.noise_enabled);
    // The other profiles are noisy by definition
    for p in ["mocap", "gps", "rtk"] {
        let s = plant_setup_from_str(&scenario(p, false), "a.toml").unwrap();
        assert!(s.config.sensors.noise_enabled, "{p}");
    }
    // A sensor's own switch still silences it in any profile
    let text = "[scenario]\nsensing = \"gps\"\n[plant.sensors.gps]\nnoise_enabled = false\n";
    let s = plant_setup_from_str(text, "b.toml").unwrap();
    assert!(!s.config.sensors.gps.noise_enabled && s.config.sensors.imu.noise_enabled);
    // And a caller may resolve the same scenario with another profile
    let c = s.config_for(SensingProfile::Rtk, Some(false)).unwrap();
    assert_eq!(c.sensors.gps.fix_type, GpsFixType::RtkFixed);
    assert!(
        !c.sensors.gps.noise_enabled,
        "the scenario's own key still applies"
    );
    // A scenario without `sensing` is `ideal` (and says it named none)
    let s = plant_setup_from_str("", "c.toml").unwrap();
    assert_eq!(s.sensing, None);
    assert_eq!(s.config, PlantConfig::default());
}

/// Asserts `text` on profile `sensing` is refused on `field`, naming the file.
fn assert_invalid(text: &str, sensing: SensingProfile, field: &str) {
    match PlantConfig::from_toml_str_with_sensing(text, "bad.toml", sensing) {
        Err(e @ ConfigError::Invalid { .. }) => {
            let shown = e.to_string();
            assert!(
                shown.contains("bad.toml") && shown.contains(field),
                "{shown}"
            );
            let ConfigError::Invalid { field: f, .. } = e else {
                unreachable!()
            };
            assert_eq!(f, field);
        }
        other => panic!("expected invalid `{field}` for {text:?}, got {other:?}"),
    }
}

#[test]
fn bad_sensor_settings_are_refused_naming_the_key() {
    use SensingProfile::{Gps, Ideal, Mocap};
    let cases = [
        (
            "[sensors.gps]\nlatency_s = 0.3\n",
            Gps,
            "sensors.gps.latency_s",
        ),
        (
            "[sensors.gps]\nlatency_s = -0.01\n",
            Gps,
            "sensors.gps.latency_s",
        ),
        (
            "[sensors.gps]\nhorizontal_std_m = -1.0\n",
            Gps,
            "sensors.gps.horizontal_std_m",
        ),
        (
            "[sensors.gps]\nfix_type = \"no_fix\"\n",
            Gps,
            "sensors.gps.fix_type",
        ),
        (
            "[sensors.gps]\nsatellites = 60\n",
            Gps,
            "sensors.gps.satellites",
        ),
        (
            "[sensors.gps]\nrate_hz = 5000.0\n",
            Gps,
            "sensors.gps.rate_hz",
        ),
        (
            "[sensors.imu]\nrate_hz = 300.0\n",
            Ideal,
            "sensors.imu.rate_hz",
        ),
        (
            "[sensors.imu]\ngyro_noise_density_rad_s_rt_hz = -1e-4\n",
            Gps,
            "sensors.imu.gyro_noise_density_rad_s_rt_hz",
        ),
        (
            "[sensors.imu]\naccel_bias_correlation_time_s = -3.0\n",
            Gps,
            "sensors.imu.accel_bias_correlation_time_s",
        ),
        (
            "[sensors.mag]\ninclination_deg = 95.0\n",
            Gps,
            "sensors.mag.inclination_deg",
        ),
        (
            "[sensors.mag]\nfield_intensity_gauss = 0.0\n",
            Gps,
            "sensors.mag.field_intensity_gauss",
        ),
        (
            "[sensors.mag]\nnoise_std_gauss = [0.02, -0.02, 0.03]\n",
            Gps,
            "sensors.mag.noise_std_gauss[1]",
        ),
        (
            "[sensors.baro]\ndrift_std_pa = -5.0\n",
            Gps,
            "sensors.baro.drift_std_pa",
        ),
        (
            "[sensors.home]\nlatitude_deg = 91.0\n",
            Gps,
            "sensors.home.latitude_deg",
        ),
        (
            "[sensors.home]\naltitude_msl_m = 20000.0\n",
            Gps,
            "sensors.home.altitude_msl_m",
        ),
        (
            "[sensors.mocap]\nlatency_s = 0.5\n",
            Mocap,
            "sensors.mocap.latency_s",
        ),
        (
            "[sensors.mocap]\nposition_std_m = -0.001\n",
            Mocap,
            "sensors.mocap.position_std_m",
        ),
        (
            "[[disturbance.gps_dropouts]]\nstart_s = 5.0\nduration_s = 0.0\n",
            Gps,
            "disturbance.gps_dropouts[0].duration_s",
        ),
        (
            "[[disturbance.gps_dropouts]]\nstart_s = -1.0\nduration_s = 2.0\n",
            Gps,
            "disturbance.gps_dropouts[0].start_s",
        ),
    ];
    for (text, sensing, field) in cases {
        assert_invalid(text, sensing, field);
    }
}

#[test]
fn malformed_sensor_tables_are_parse_errors_naming_the_key() {
    for (text, key) in [
        ("[sensors.gps]\nfix_type = \"4d\"\n", "fix_type"),
        ("[sensors.gps]\nlatency = 0.1\n", "latency"),
        ("[sensors.baro]\nnoise_std_pa = \"loud\"\n", "noise_std_pa"),
        (
            "[[disturbance.gps_dropouts]]\nstart_s = 1.0\n",
            "duration_s",
        ),
    ] {
        for p in [SensingProfile::Ideal, SensingProfile::Gps] {
            match PlantConfig::from_toml_str_with_sensing(text, "bad.toml", p) {
                Err(ConfigError::Parse { file, message }) => {
                    assert_eq!(file, "bad.toml");
                    assert!(message.contains(key), "{key} not in: {message}");
                }
                other => panic!("{text:?} on {p}: expected a parse error, got {other:?}"),
            }
        }
    }
}

/// A truth that moves in every variable.
fn truth_at(k: u64) -> Truth {
    let t = k as f64 * 0.004;
    let mut tr = Truth {
        time_s: t,
        ..Truth::default()
    };
    tr.vehicle.position_m = [t.sin(), 0.5 * t, 3.0 + (0.7 * t).cos()];
    tr.vehicle.velocity_m_s = [t.cos(), 0.5, -0.7 * (0.7 * t).sin()];
    tr.vehicle.acceleration_m_s2 = [-t.sin(), 0.0, -0.49 * (0.7 * t).cos()];
    tr.vehicle.euler_rad = [0.1 * t.sin(), -0.05, 0.3 * t];
    tr.vehicle.body_rate_rad_s = [0.1 * t.cos(), 0.0, 0.3];
    tr.payload.swing_rad = [0.2 * (3.0 * t).sin(), 0.1];
    tr
}

fn run(p: &SensorParams, seed: u64, steps: u64) -> Vec<sim_bridge::sensors::SensorReadings> {
    let mut s = SensorSuite::new(p, seed);
    (0..steps).map(|k| s.sample(&truth_at(k))).collect()
}

#[test]
fn runs_are_deterministic_by_seed() {
    for profile in SensingProfile::ALL {
        let p = profile.sensor_params().unwrap();
        let a = run(&p, 42, 3000);
        assert_eq!(a, run(&p, 42, 3000), "{profile}");
        assert_ne!(a, run(&p, 43, 3000), "{profile}");
    }
}

#[test]
fn changing_the_gps_leaves_every_other_sensor_unchanged() {
    // Given the gps profile and variants that change only the GPS
    let base = SensingProfile::Gps.sensor_params().unwrap();
    let mut variants = Vec::new();
    let mut v = base;
    v.gps.horizontal_std_m = 2.0;
    v.gps.position_correlation_time_s = 5.0;
    variants.push(v);
    let mut v = base;
    v.gps.latency_s = 0.0;
    v.gps.rate_hz = 5.0;
    variants.push(v);
    let mut v = base;
    v.gps.rate_hz = 0.0;
    variants.push(v);
    let a = run(&base, 9, 5000);
    for (i, v) in variants.iter().enumerate() {
        let b = run(v, 9, 5000);
        // Then the IMU, magnetometer, barometer and swing samples are bit for bit the same
        for (k, (ra, rb)) in a.iter().zip(&b).enumerate() {
            assert_eq!(ra.imu, rb.imu, "variant {i}, step {k}");
            assert_eq!(ra.mag, rb.mag, "variant {i}, step {k}");
            assert_eq!(ra.baro, rb.baro, "variant {i}, step {k}");
            assert_eq!(ra.swing, rb.swing, "variant {i}, step {k}");
        }
        assert_ne!(
            a.iter().map(|r| r.gps).collect::<Vec<_>>(),
            b.iter().map(|r| r.gps).collect::<Vec<_>>()
        );
    }
    // And so does adding a motion-capture system
    let mut v = base;
    v.mocap.rate_hz = 250.0;
    let b = run(&v, 9, 5000);
    assert!(a
        .iter()
        .zip(&b)
        .all(|(x, y)| x.imu == y.imu && x.gps == y.gps));
    assert!(b.iter().any(|r| r.mocap.is_some()));
}
