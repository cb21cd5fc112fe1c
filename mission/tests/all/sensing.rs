//! Sensing-profile plumbing of the mission runner: `[scenario] sensing`, `--sensing` on
//! `mission run` (RunOptions) and on the SITL launcher (StackSpec → `sim_bridge --sensing`),
//! the legacy noise switch, and the defaults (case1/case2 `ideal`, SITL's default `gps`).

use mission::inprocess::{self, plant_config, RunOptions};
use mission::scenario::Scenario;
use mission::sitl::{StackSpec, DEFAULT_SITL_SENSING};
use sim_bridge::sensors::{GpsFixType, SensingProfile};

fn scenario(name: &str) -> Scenario {
    Scenario::find_and_load(name).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn paper_cases_say_ideal_and_the_ground_scenario_takes_the_sitl_default() {
    assert_eq!(scenario("case1").meta.sensing, Some(SensingProfile::Ideal));
    assert_eq!(scenario("case2").meta.sensing, Some(SensingProfile::Ideal));
    assert_eq!(scenario("ground").meta.sensing, None);
    // With the EKF in the loop (issue 9) SITL defaults to raw sensors, as PX4/ArduPilot SITL.
    assert_eq!(DEFAULT_SITL_SENSING, SensingProfile::Gps);
}

#[test]
fn ideal_run_keeps_the_earlier_plant_configuration() {
    // Given case1 (noise = false, sensing = "ideal") at 250 Hz
    let scn = scenario("case1");
    let p = plant_config(&scn, &RunOptions::default(), 250.0).unwrap();
    // Then the sensors are the earlier ones: exact state and IMU every tick, noise off
    assert_eq!(p.sensing, SensingProfile::Ideal);
    assert!(!p.config.sensors.noise_enabled);
    assert_eq!(p.config.sensors.state.rate_hz, 250.0);
    assert_eq!(p.config.sensors.imu.rate_hz, 250.0);
    assert_eq!(p.config.sensors.gps.rate_hz, 0.0);
    // And --noise switches the legacy noise on
    let opt = RunOptions {
        noise: Some(true),
        ..Default::default()
    };
    assert!(
        plant_config(&scn, &opt, 250.0)
            .unwrap()
            .config
            .sensors
            .noise_enabled
    );
}

#[test]
fn sensing_option_overrides_the_scenario_and_configures_the_plant() {
    // Given case1 flown with --sensing gps at 500 Hz
    let scn = scenario("case1");
    let opt = RunOptions {
        sensing: Some(SensingProfile::Gps),
        ..Default::default()
    };
    let p = plant_config(&scn, &opt, 500.0).unwrap();
    let s = &p.config.sensors;
    // Then the plant measures with the gps profile: no exact state, GPS/baro/mag on, noisy
    // (the scenario's legacy `noise = false` does not apply), IMU at the control rate
    assert_eq!(p.sensing, SensingProfile::Gps);
    assert!(s.noise_enabled);
    assert_eq!(s.state.rate_hz, 0.0);
    assert_eq!(
        (s.gps.rate_hz, s.baro.rate_hz, s.mag.rate_hz),
        (10.0, 50.0, 50.0)
    );
    assert_eq!(s.imu.rate_hz, 500.0);
    assert_eq!(p.substeps, 2);
    // And rtk the same way
    let opt = RunOptions {
        sensing: Some(SensingProfile::Rtk),
        ..Default::default()
    };
    let p = plant_config(&scn, &opt, 250.0).unwrap();
    assert_eq!(p.config.sensors.gps.fix_type, GpsFixType::RtkFixed);
}

#[test]
fn a_scenario_names_its_profile_and_plant_sensor_keys_tune_it() {
    let text = r#"
[scenario]
name = "indoor"
duration_s = 10.0
sensing = "mocap"
[initial]
position_m = [0.0, 0.0, 2.0]
[plant.sensors.mocap]
latency_s = 0.008
[setpoint]
kind = "hold"
position_m = [0.0, 0.0, 2.0]
"#;
    let scn = Scenario::from_toml_str(text, "indoor.toml").unwrap();
    assert_eq!(scn.meta.sensing, Some(SensingProfile::Mocap));
    let p = plant_config(&scn, &RunOptions::default(), 250.0).unwrap();
    assert_eq!(p.config.sensors.mocap.rate_hz, 250.0);
    assert_eq!(p.config.sensors.mocap.latency_s, 0.008);
    // A bad profile name is a scenario error naming the file
    let bad = text.replace("\"mocap\"", "\"sonar\"");
    let e = Scenario::from_toml_str(&bad, "indoor.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("indoor.toml") && e.contains("sonar"), "{e}");
}

#[test]
fn in_process_runs_fly_the_ekf_on_a_profile_without_the_exact_state() {
    let scn = scenario("case1");
    for sensing in [
        SensingProfile::Mocap,
        SensingProfile::Gps,
        SensingProfile::Rtk,
    ] {
        let opt = RunOptions {
            sensing: Some(sensing),
            duration_s: Some(2.0),
            ..Default::default()
        };
        let o = inprocess::run(&scn, &opt).unwrap();
        assert_eq!(o.spec.sensing, sensing);
        assert!(o.spec.noise);
        // Every row carries the estimate beside the truth; metrics.json gets the errors.
        assert!(o.trace.iter().all(|r| r.estimate.is_some()), "{sensing:?}");
        let e = o.metrics.estimation.expect("estimation metrics");
        assert_eq!(e.samples, o.trace.len());
        assert!(
            e.horizontal_position_rms_m.is_finite() && e.horizontal_position_rms_m < 1.0,
            "{sensing:?}: {e:?}"
        );
    }
    // `ideal` flies the exact state and says so in the run's spec; no estimate columns
    let opt = RunOptions {
        duration_s: Some(0.1),
        ..Default::default()
    };
    let o = inprocess::run(&scn, &opt).unwrap();
    assert_eq!(o.spec.sensing, SensingProfile::Ideal);
    assert!(!o.spec.noise);
    assert!(o.trace.iter().all(|r| r.estimate.is_none()));
    assert!(o.metrics.estimation.is_none());
}

#[test]
fn the_sitl_launcher_passes_the_profile_to_the_simulator() {
    let spec = StackSpec {
        sim_addr: "127.0.0.1:4999".parse().unwrap(),
        speed: 0.0,
        sensing: Some(SensingProfile::Gps),
        ..StackSpec::default()
    };
    let args = spec.sim_args().join(" ");
    assert!(args.contains("--sensing gps"), "{args}");
    let spec = StackSpec {
        sensing: None,
        ..spec
    };
    assert!(!spec.sim_args().join(" ").contains("--sensing"));
}
