//! Scenario files: the shipped ones parse to the paper's cases; broken ones give an error
//! naming the file and the field (never a panic), and the CLI exits with code 2 for them.

use std::process::Command;

use autopilot::profile::SetpointProfile;
use mission::scenario::{Controller, Model, Scenario};
use sim_bridge::model::ModelKind;

#[test]
fn shipped_case1_is_the_paper_case() {
    let s = Scenario::find_and_load("case1").unwrap();
    assert_eq!(s.meta.name, "case1");
    assert_eq!(s.meta.duration_s, 60.0);
    assert_eq!(s.meta.model, Model::Full);
    assert_eq!(s.meta.controller, Controller::Adrc);
    assert!(!s.meta.noise);
    assert!(!s.plant.config.sensors.noise_enabled);
    assert_eq!(s.plant.config.rotor.motor_time_constant_s, 0.0);
    assert_eq!(s.plant.model, ModelKind::Full);
    assert_eq!(s.plant.initial.position_m, [0.0, 0.0, 10.0]);
    assert!((s.plant.initial.swing_rad[1] - 30f64.to_radians()).abs() < 1e-15);
    assert_eq!(s.plant.initial.swing_rate_rad_s, [0.0, 0.0]);
    assert!(!s.plant.initial.on_ground);
    assert_eq!(s.setpoint.sample(42.0).position_m, [0.0, 0.0, 10.0]);
    assert_eq!(s.windows.len(), 1);
    assert_eq!(
        (
            s.windows[0].name.as_str(),
            s.windows[0].start_s,
            s.windows[0].end_s
        ),
        ("all", 0.0, 60.0)
    );
}

#[test]
fn shipped_case2_is_the_paper_case() {
    let s = Scenario::find_and_load("case2").unwrap();
    assert_eq!(s.meta.duration_s, 100.0);
    assert!(matches!(s.setpoint, SetpointProfile::Ramp { .. }));
    assert_eq!(s.setpoint.sample(10.0).position_m, [30.0, 0.0, 10.0]);
    assert_eq!(s.setpoint.sample(10.0).velocity_m_s, [3.0, 0.0, 0.0]);
    assert_eq!(s.setpoint.sample(80.0).position_m, [150.0, 0.0, 10.0]);
    assert_eq!(s.plant.initial.swing_rad, [0.0, 0.0]);
    let names: Vec<_> = s
        .windows
        .iter()
        .map(|w| (w.name.as_str(), w.start_s, w.end_s))
        .collect();
    assert_eq!(names, [("cruise", 0.0, 50.0), ("stop", 50.0, 100.0)]);
}

const GOOD: &str = r#"
[scenario]
name = "t"
duration_s = 10.0
[initial]
position_m = [0.0, 0.0, 10.0]
[setpoint]
kind = "hold"
position_m = [0.0, 0.0, 10.0]
[params]
ESO_METHOD = 1
ADRC_KP_X = 2.5
[[metrics.window]]
name = "all"
start_s = 0.0
end_s = 10.0
"#;

#[test]
fn a_minimal_file_parses() {
    let s = Scenario::from_toml_str(GOOD, "good.toml").unwrap();
    assert_eq!(
        s.params,
        vec![
            ("ADRC_KP_X".to_string(), 2.5),
            ("ESO_METHOD".to_string(), 1.0)
        ]
    );
    // Without [[metrics.window]] there is one window over the whole run.
    let no_windows = GOOD.split("[[metrics.window]]").next().unwrap();
    let s = Scenario::from_toml_str(no_windows, "good.toml").unwrap();
    assert_eq!(s.windows.len(), 1);
    assert_eq!(s.windows[0].end_s, 10.0);
}

/// Broken variants of GOOD: (replace this, with that, the error must mention this).
const BROKEN: &[(&str, &str, &str)] = &[
    // unknown top-level table
    ("[params]", "[parms]", "parms"),
    // unknown key in [scenario]
    ("duration_s = 10.0", "duration_s = 10.0\nspeed = 3", "speed"),
    // missing required key
    ("duration_s = 10.0", "", "duration_s"),
    // wrong type
    ("duration_s = 10.0", "duration_s = \"ten\"", "duration_s"),
    // out of range
    (
        "duration_s = 10.0",
        "duration_s = -1.0",
        "scenario.duration_s",
    ),
    // unknown controller
    ("name = \"t\"", "name = \"t\"\ncontroller = \"lqr\"", "lqr"),
    // unknown key in [initial] (the simulator's table)
    (
        "position_m = [0.0, 0.0, 10.0]\n[setpoint]",
        "postion_m = [0.0, 0.0, 10.0]\n[setpoint]",
        "postion_m",
    ),
    // bad [plant] value
    (
        "[setpoint]",
        "[plant.physical]\nquad_mass_kg = -1.0\n[setpoint]",
        "plant.physical.quad_mass_kg",
    ),
    // unknown setpoint kind
    ("kind = \"hold\"", "kind = \"circle\"", "circle"),
    // unknown parameter
    ("ESO_METHOD = 1", "ESO_METHODE = 1", "params.ESO_METHODE"),
    // parameter out of range
    ("ESO_METHOD = 1", "ESO_METHOD = 7", "params.ESO_METHOD"),
    // parameter not a number
    (
        "ESO_METHOD = 1",
        "ESO_METHOD = \"tustin\"",
        "params.ESO_METHOD",
    ),
    // window beyond the duration
    ("end_s = 10.0", "end_s = 20.0", "metrics.window[0]"),
    // unknown key in a window
    ("end_s = 10.0", "end_s = 10.0\nstep = 1", "step"),
    // not TOML at all
    ("[scenario]", "[scenario", "TOML"),
];

#[test]
fn broken_files_name_file_and_field() {
    for (from, to, needle) in BROKEN {
        assert!(GOOD.contains(from), "{from}");
        let text = GOOD.replacen(from, to, 1);
        let e = match Scenario::from_toml_str(&text, "broken.toml") {
            Ok(_) => panic!("accepted a broken file ({needle}):\n{text}"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("broken.toml"), "no file name in: {e}");
        assert!(e.contains(needle), "`{needle}` not in: {e}");
    }
}

#[test]
fn missing_scenario_name_lists_where_it_looked() {
    let e = Scenario::find_and_load("no_such_case")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no_such_case") && e.contains("scenarios"), "{e}");
}

#[test]
fn cli_exits_with_2_and_names_the_field_for_a_broken_file() {
    let dir = std::env::temp_dir().join(format!("mission-cli-broken-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.toml");
    std::fs::write(&path, GOOD.replacen("ESO_METHOD = 1", "ESO_METHOD = 7", 1)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mission"))
        .args(["run", path.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains("broken.toml") && stderr.contains("ESO_METHOD"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_runs_a_scenario_and_writes_trace_and_metrics() {
    // Given the shipped case1 shortened by a [scenario] override file, When run from the
    // CLI, Then trace.csv has a header and one row per tick and metrics.json parses.
    let dir = std::env::temp_dir().join(format!("mission-cli-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("short.toml");
    let text = GOOD
        .replacen("duration_s = 10.0", "duration_s = 2.0", 1)
        .replacen("end_s = 10.0", "end_s = 2.0", 1);
    std::fs::write(&path, text).unwrap();
    let out_dir = dir.join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_mission"))
        .args([
            "run",
            path.to_str().unwrap(),
            "--controller",
            "pbc",
            "--out",
        ])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(out_dir.join("trace.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], mission::trace::HEADER);
    assert_eq!(lines.len(), 1 + 500); // 2 s at 250 Hz
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("metrics.json")).unwrap())
            .unwrap();
    assert_eq!(json["scenario"], "t");
    assert_eq!(json["controller"], "pbc");
    assert_eq!(json["model"], "full");
    assert_eq!(json["rate_hz"], 250.0);
    assert!(json["windows"][0]["td_z_final"].is_null());
    assert!(json["windows"][0]["swing_peak_deg"].is_number());
    let params: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("params.json")).unwrap())
            .unwrap();
    assert_eq!(params["CTRL_OUTER"], 1.0);
    assert_eq!(params["ESO_METHOD"], 1.0);
    assert_eq!(params["ADRC_KP_X"], 2.5);
    let _ = std::fs::remove_dir_all(&dir);
}
