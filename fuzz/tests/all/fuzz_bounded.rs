//! Bounded fuzz run of every target (part of the test command): a few hundred to a few
//! thousand inputs per target from fixed seeds, seconds in all. `tools/fuzz.sh` runs the
//! same targets for ≥ 10⁶ inputs each. A failure prints the shrunk input.

use slung_fuzz::{Budget, Progress, TARGETS};

/// Inputs per target: `SLUNG_FUZZ_INPUTS` or 300 (each target's inputs are sessions of
/// up to tens of messages, so this is thousands of frames per target).
fn inputs() -> u32 {
    std::env::var("SLUNG_FUZZ_INPUTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300)
}

fn run(name: &str) {
    let t = slung_fuzz::target(name).expect("target exists");
    let progress = Progress::default();
    for seed in [1u64, 2] {
        let r = (t.run)(&Budget::new(inputs(), seed), &progress);
        assert!(
            r.clean(),
            "{name} seed {seed}: {}",
            r.failure.unwrap_or_default()
        );
        assert_eq!(r.inputs, u64::from(inputs()), "{name}: every input ran");
    }
}

#[test]
fn every_target_is_covered_by_this_file() {
    let names: Vec<&str> = TARGETS.iter().map(|t| t.name).collect();
    let here = include_str!("fuzz_bounded.rs");
    for n in names {
        assert!(
            here.contains(&format!("run(\"{n}\")")),
            "target {n} has no bounded test"
        );
    }
}

#[test]
fn gcs_codec_datagram() {
    run("gcs_codec_datagram");
}

#[test]
fn gcs_codec_stream() {
    run("gcs_codec_stream");
}

#[test]
fn gcs_router() {
    run("gcs_router");
}

#[test]
fn mission_protocol() {
    run("mission_protocol");
}

#[test]
fn params_service() {
    run("params_service");
}

#[test]
fn commander_command() {
    run("commander_command");
}

#[test]
fn scenario_toml() {
    run("scenario_toml");
}

#[test]
fn plant_toml() {
    run("plant_toml");
}

#[test]
fn plan_json() {
    run("plan_json");
}

#[test]
fn plan_wpl() {
    run("plan_wpl");
}

#[test]
fn params_file() {
    run("params_file");
}

#[test]
fn hil_sensor_decode() {
    run("hil_sensor_decode");
}

#[test]
fn hil_actuator_decode() {
    run("hil_actuator_decode");
}

#[test]
fn hil_frame_sync() {
    run("hil_frame_sync");
}

#[test]
fn hil_lockstep() {
    run("hil_lockstep");
}
