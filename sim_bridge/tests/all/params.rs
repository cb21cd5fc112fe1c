//! Plant configuration tests: the shipped file, defaults, and every kind of broken file.

use std::path::Path;

use sim_bridge::disturbance::GustModel;
use sim_bridge::params::{ConfigError, PlantConfig, IN_MEMORY_ORIGIN};

const FILE: &str = "broken_plant.toml";

fn shipped_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/plant.toml")
}

/// Asserts `text` is rejected at parse time and the message names the file and `key`.
fn assert_parse_error(text: &str, key: &str) {
    match PlantConfig::from_toml_str(text, FILE) {
        Err(e @ ConfigError::Parse { .. }) => {
            let ConfigError::Parse { file, message } = &e else {
                unreachable!()
            };
            assert_eq!(file, FILE);
            assert!(
                message.contains(key),
                "message does not name `{key}`: {message}"
            );
            let shown = e.to_string();
            assert!(shown.contains(FILE), "{shown}");
        }
        other => panic!("expected a parse error naming {key}, got {other:?}"),
    }
}

/// Asserts `text` parses but fails validation on `field`, and the message names the file.
fn assert_invalid(text: &str, field: &str) {
    match PlantConfig::from_toml_str(text, FILE) {
        Err(e @ ConfigError::Invalid { .. }) => {
            let ConfigError::Invalid { file, field: f, .. } = &e else {
                unreachable!()
            };
            assert_eq!(file, FILE);
            assert_eq!(f, field);
            let shown = e.to_string();
            assert!(shown.contains(FILE) && shown.contains(field), "{shown}");
        }
        other => panic!("expected invalid `{field}`, got {other:?}"),
    }
}

#[test]
fn shipped_plant_toml_is_exactly_the_default() {
    // Given the documented config shipped with the crate, When loaded, Then it equals Default
    let cfg = PlantConfig::load(&shipped_path()).expect("shipped plant.toml loads");
    assert_eq!(cfg, PlantConfig::default());
}

#[test]
fn defaults_are_the_paper_values_and_valid() {
    let c = PlantConfig::default();
    c.validate().expect("default is valid");
    assert_eq!(c.physical.quad_mass_kg, 1.2);
    assert_eq!(c.physical.payload_mass_kg, 0.5);
    assert_eq!(c.physical.cable_length_m, 0.7);
    assert_eq!(c.physical.inertia_kg_m2, [1.367e-2, 1.367e-2, 2.586e-2]);
    assert_eq!(c.physical.gravity_m_s2, 9.81);
    assert_eq!(c.rotor.arm_length_m, 0.225);
    assert_eq!(c.physics_rate_hz, 1000.0);
    assert_eq!(c.physics_dt_s(), 1e-3);
    assert_eq!(c.sensors.swing.rate_hz, 100.0);
    assert_eq!(c.sensors.swing.angle_variance_rad2, 0.01);
    assert_eq!(c.sensors.imu.rate_hz, 250.0);
    assert_eq!(c.sensors.state.rate_hz, 250.0);
    assert!(c.sensors.noise_enabled);
}

#[test]
fn empty_file_and_partial_tables_take_defaults() {
    assert_eq!(
        PlantConfig::from_toml_str("", FILE).unwrap(),
        PlantConfig::default()
    );
    let c = PlantConfig::from_toml_str(
        "seed = 42\n[physical]\npayload_mass_kg = 0.8\n[sensors.swing]\nrate_hz = 50.0\n\
         [disturbance.wind]\ngust_model = \"random\"\n[[disturbance.swing_kicks]]\n\
         time_s = 3.0\ndelta_rate_rad_s = [0.0, 1.0]\n",
        FILE,
    )
    .unwrap();
    assert_eq!(c.seed, 42);
    assert_eq!(c.physical.payload_mass_kg, 0.8);
    assert_eq!(c.physical.quad_mass_kg, 1.2);
    assert_eq!(c.sensors.swing.rate_hz, 50.0);
    assert_eq!(c.sensors.swing.angle_variance_rad2, 0.01);
    assert_eq!(c.disturbance.wind.gust_model, GustModel::Random);
    assert_eq!(c.disturbance.swing_kicks.len(), 1);
    assert_eq!(c.disturbance.swing_kicks[0].delta_rate_rad_s, [0.0, 1.0]);
}

#[test]
fn round_trips_through_toml_text() {
    let mut c = PlantConfig {
        seed: 77,
        ..PlantConfig::default()
    };
    c.rotor.motor_time_constant_s = 0.02;
    c.disturbance.wind.gust_model = GustModel::Sinusoid;
    c.disturbance
        .swing_kicks
        .push(sim_bridge::disturbance::SwingKick {
            time_s: 4.5,
            delta_rate_rad_s: [0.2, -0.1],
        });
    let text = c.to_toml_string().unwrap();
    assert_eq!(PlantConfig::from_toml_str(&text, "roundtrip").unwrap(), c);
}

#[test]
fn unknown_keys_are_rejected_with_their_name() {
    assert_parse_error("[physical]\nquad_mass = 1.2\n", "quad_mass");
    assert_parse_error("physics_rate = 500.0\n", "physics_rate");
    assert_parse_error("[sensors.imu]\nrate = 200.0\n", "rate");
    assert_parse_error("[rotors]\narm_length_m = 0.2\n", "rotors");
    assert_parse_error(
        "[[disturbance.swing_kicks]]\ntime_s = 1.0\ndelta_rate_rad_s = [0.0, 1.0]\nphase = 2\n",
        "phase",
    );
}

#[test]
fn wrong_types_are_rejected_with_the_key() {
    assert_parse_error("[physical]\nquad_mass_kg = \"heavy\"\n", "quad_mass_kg");
    assert_parse_error("[sensors]\nnoise_enabled = 1\n", "noise_enabled");
    assert_parse_error(
        "[physical]\ninertia_kg_m2 = [0.01, 0.01]\n",
        "inertia_kg_m2",
    );
    assert_parse_error("seed = -3\n", "seed");
    assert_parse_error(
        "[disturbance.wind]\ngust_model = \"tornado\"\n",
        "gust_model",
    );
    // a kick missing a required field
    assert_parse_error(
        "[[disturbance.swing_kicks]]\ntime_s = 1.0\n",
        "delta_rate_rad_s",
    );
}

#[test]
fn malformed_toml_is_a_parse_error_naming_the_file_and_line() {
    let err = PlantConfig::from_toml_str("[physical\nquad_mass_kg = 1.2\n", FILE).unwrap_err();
    match &err {
        ConfigError::Parse { file, message } => {
            assert_eq!(file, FILE);
            assert!(
                message.contains("line 1") || message.contains("1 |"),
                "{message}"
            );
        }
        other => panic!("expected parse error, got {other:?}"),
    }
    let err = PlantConfig::from_toml_str("seed = = 3", FILE).unwrap_err();
    assert!(matches!(err, ConfigError::Parse { .. }));
}

#[test]
fn non_positive_physical_values_are_invalid() {
    assert_invalid("[physical]\nquad_mass_kg = -1.2\n", "physical.quad_mass_kg");
    assert_invalid(
        "[physical]\npayload_mass_kg = 0.0\n",
        "physical.payload_mass_kg",
    );
    assert_invalid(
        "[physical]\ncable_length_m = 0.0\n",
        "physical.cable_length_m",
    );
    assert_invalid(
        "[physical]\ncable_length_m = -0.7\n",
        "physical.cable_length_m",
    );
    assert_invalid(
        "[physical]\ninertia_kg_m2 = [0.01, 0.0, 0.02]\n",
        "physical.inertia_kg_m2[1]",
    );
    assert_invalid(
        "[physical]\ngravity_m_s2 = -9.81\n",
        "physical.gravity_m_s2",
    );
}

#[test]
fn non_finite_values_are_invalid() {
    assert_invalid("[physical]\nquad_mass_kg = nan\n", "physical.quad_mass_kg");
    assert_invalid(
        "[physical]\ncable_length_m = inf\n",
        "physical.cable_length_m",
    );
    assert_invalid(
        "[rotor]\nmotor_time_constant_s = inf\n",
        "rotor.motor_time_constant_s",
    );
    assert_invalid(
        "[disturbance.wind]\nvehicle_force_n = [0.0, -inf, 0.0]\n",
        "disturbance.wind.vehicle_force_n[1]",
    );
    assert_invalid(
        "[[disturbance.swing_kicks]]\ntime_s = 1.0\ndelta_rate_rad_s = [nan, 0.0]\n",
        "disturbance.swing_kicks[0].delta_rate_rad_s[0]",
    );
}

#[test]
fn rates_and_noise_out_of_range_are_invalid() {
    assert_invalid("physics_rate_hz = 50.0\n", "physics_rate_hz");
    assert_invalid("physics_rate_hz = 200000.0\n", "physics_rate_hz");
    assert_invalid("[sensors.imu]\nrate_hz = 2000.0\n", "sensors.imu.rate_hz");
    assert_invalid("[sensors.state]\nrate_hz = -1.0\n", "sensors.state.rate_hz");
    assert_invalid(
        "[sensors.swing]\nangle_variance_rad2 = -0.01\n",
        "sensors.swing.angle_variance_rad2",
    );
    assert_invalid(
        "[sensors.imu]\ngyro_std_rad_s = -1e-3\n",
        "sensors.imu.gyro_std_rad_s",
    );
    assert_invalid("[rotor]\nthrust_max_n = 0.0\n", "rotor.thrust_max_n");
    assert_invalid("[rotor]\narm_length_m = -0.225\n", "rotor.arm_length_m");
    assert_invalid(
        "[disturbance.wind]\npayload_drag_n_s2_m2 = -0.1\n",
        "disturbance.wind.payload_drag_n_s2_m2",
    );
    assert_invalid(
        "[disturbance.wind]\ngust_time_constant_s = 0.0\n",
        "disturbance.wind.gust_time_constant_s",
    );
    assert_invalid(
        "[[disturbance.swing_kicks]]\ntime_s = -1.0\ndelta_rate_rad_s = [0.0, 1.0]\n",
        "disturbance.swing_kicks[0].time_s",
    );
    // 0 Hz (sensor off) and a sensor at the physics rate are accepted
    PlantConfig::from_toml_str(
        "[sensors.swing]\nrate_hz = 0.0\n[sensors.imu]\nrate_hz = 1000.0\n",
        FILE,
    )
    .unwrap();
}

#[test]
fn validate_in_memory_names_the_field() {
    let mut c = PlantConfig::default();
    c.physical.cable_length_m = 0.0;
    match c.validate() {
        Err(ConfigError::Invalid {
            file,
            field,
            reason,
        }) => {
            assert_eq!(file, IN_MEMORY_ORIGIN);
            assert_eq!(field, "physical.cable_length_m");
            assert!(reason.contains('0'), "{reason}");
        }
        other => panic!("expected invalid, got {other:?}"),
    }
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let err = PlantConfig::load(Path::new("/nonexistent/dir/plant.toml")).unwrap_err();
    assert!(matches!(err, ConfigError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/dir/plant.toml"));
}

#[test]
fn broken_file_on_disk_names_its_path() {
    // Given a file with a negative mass written to a temp dir, When loaded,
    // Then the error carries that path and the field
    let dir = std::env::temp_dir().join(format!("sim_bridge_params_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("neg_mass.toml");
    std::fs::write(&path, "[physical]\nquad_mass_kg = -1.0\n").unwrap();
    let err = PlantConfig::load(&path).unwrap_err();
    std::fs::remove_dir_all(&dir).ok();
    match err {
        ConfigError::Invalid { file, field, .. } => {
            assert_eq!(file, path.display().to_string());
            assert_eq!(field, "physical.quad_mass_kg");
        }
        other => panic!("expected invalid, got {other:?}"),
    }
}

#[test]
fn builders_use_the_config() {
    let mut c = PlantConfig::default();
    c.rotor.thrust_max_n = 8.0;
    let mut r = c.rotor_set();
    assert_eq!(r.step(&[1.0; 4], c.physics_dt_s()), [8.0; 4]);
    c.physical.gravity_m_s2 = 9.80665;
    c.sensors.noise_enabled = false;
    let mut s = c.sensor_suite();
    let imu = s.sample(&sim_bridge::truth::Truth::default()).imu.unwrap();
    assert_eq!(imu.specific_force_m_s2, [0.0, 0.0, 9.80665]);
    let d = c.disturbances();
    assert_eq!(d.kicks_between(0.0, 1e9).count(), 0);
}
