//! Scenarios that reference a mission plan (`[mission] plan = "../plans/…"`): the shipped
//! `survey` and `delivery` parse with their plan, payload, kicks and wind; broken ones (a
//! missing plan, a wrong relative path, a bad plan, an airborne start, a `[setpoint]` beside
//! the plan) give errors naming the scenario file and the field (and the plan file with the
//! plan reader's own error); `survey` flown in-process (`mission::plan_run`, the whole
//! vehicle core) with both controllers completes deterministically with bounded metrics and
//! a visible kick, and `mission run delivery --controller both` writes both runs and a
//! comparison; and `survey` flown through `mission fly --controller both` (against the real
//! binaries from `$SLUNG_BIN_DIR`, else built by `mission::binaries`) lands, disarms, gives
//! bounded metrics for both controllers and a comparison report.

use std::path::{Path, PathBuf};
use std::process::Command;

use mission::inprocess::RunOptions;
use mission::plan_run;
use mission::scenario::{Controller, Scenario};
use sim_bridge::disturbance::GustModel;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// A fresh scratch directory with `scenarios/` and `plans/` (the shipped survey plan
/// copied in), as the shipped tree is laid out.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mission-plan-scn-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("scenarios")).unwrap();
    std::fs::create_dir_all(d.join("plans")).unwrap();
    std::fs::copy(
        workspace().join("mission/plans/square_survey.plan"),
        d.join("plans/square_survey.plan"),
    )
    .unwrap();
    d
}

const GOOD: &str = r#"
[scenario]
name = "t"
duration_s = 300.0
controller = "pbc"
[mission]
plan = "../plans/square_survey.plan"
[initial]
on_ground = true
[plant.physical]
payload_mass_kg = 0.6
[[plant.disturbance.swing_kicks]]
time_s = 40.0
delta_rate_rad_s = [0.5, 0.0]
[params]
PAY_MASS = 0.6
"#;

#[test]
fn shipped_plan_scenarios_carry_plan_payload_and_disturbances() {
    // Given the shipped survey and delivery scenarios, When loaded by name, Then each has
    // its shipped plan (takeoff … land), starts on the ground, and has the disturbances and
    // the payload parameters its comments describe.
    let s = Scenario::find_and_load("survey").unwrap();
    let p = s.plan.as_ref().expect("survey has a plan");
    assert!(p.path.ends_with("plans/square_survey.plan"), "{:?}", p.path);
    let cmds: Vec<u16> = p.plan.items.iter().map(|i| i.command).collect();
    assert_eq!(cmds, [22, 16, 16, 16, 16, 21]); // takeoff, 4 waypoints, land
    assert!(s.plant.initial.on_ground);
    assert!(s.windows.is_empty(), "no windows unless given");
    let d = &s.plant.config.disturbance;
    assert_eq!(d.swing_kicks.len(), 1);
    assert_eq!(d.swing_kicks[0].time_s, 40.0);
    assert!(
        d.wind.vehicle_drag_n_s2_m2 > 0.0,
        "wind without drag does nothing"
    );
    let mean = d.wind.mean_velocity_m_s;
    assert!(
        (mean[0].hypot(mean[1]) - 1.5).abs() < 0.05,
        "light wind {mean:?}"
    );
    assert_eq!(s.meta.controller, Controller::Adrc);

    let s = Scenario::find_and_load("delivery").unwrap();
    let p = s.plan.as_ref().expect("delivery has a plan");
    assert!(
        p.path.ends_with("plans/delivery_lower.plan"),
        "{:?}",
        p.path
    );
    // The hover-and-lower: a waypoint below the cruise altitude with a hold time.
    assert!(
        p.plan
            .items
            .iter()
            .any(|i| i.command == 16 && i.z_m < 15.0 && i.param1 > 0.0),
        "no hover-and-lower item"
    );
    let w = &s.plant.config.disturbance.wind;
    assert_eq!(w.gust_model, GustModel::Random);
    assert!(w.gust_amplitude_m_s[0] > 0.0 && w.payload_drag_n_s2_m2 > 0.0);
    let pay = s.plant.config.physical.payload_mass_kg;
    assert!(
        s.params.contains(&("PAY_MASS".to_string(), pay)),
        "{:?}",
        s.params
    );
}

#[test]
fn a_plan_path_is_relative_to_the_scenario_file() {
    // Given a scenario in DIR/scenarios naming ../plans/square_survey.plan, When loaded
    // from another working directory, Then the plan is found beside it.
    let d = scratch("relative");
    let path = d.join("scenarios/t.toml");
    std::fs::write(&path, GOOD).unwrap();
    let s = Scenario::load(&path).unwrap();
    let p = s.plan.expect("plan");
    assert_eq!(p.plan.items.len(), 6);
    assert!(p.path.starts_with(d.join("scenarios")), "{:?}", p.path);
    assert_eq!(s.meta.controller, Controller::Pbc);
    assert_eq!(s.plant.config.disturbance.swing_kicks.len(), 1);
    // The setpoint of a plan scenario is a hold at the start, not flown.
    assert_eq!(s.setpoint.sample(10.0).position_m, [0.0, 0.0, 0.0]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn broken_plan_scenarios_name_the_file_and_the_field() {
    let d = scratch("broken");
    std::fs::write(
        d.join("plans/bad.plan"),
        "{\"fileType\": \"Plan\", \"mission\": 3}",
    )
    .unwrap();
    // (replace this, with that, the error must mention each of these)
    let cases: &[(&str, &str, &[&str])] = &[
        // missing plan file
        (
            "../plans/square_survey.plan",
            "../plans/nope.plan",
            &["mission.plan", "nope.plan", "not found"],
        ),
        // a path written relative to the wrong directory (the mission/ dir, not scenarios/)
        (
            "../plans/square_survey.plan",
            "plans/square_survey.plan",
            &[
                "mission.plan",
                "scenarios/plans/square_survey.plan",
                "not found",
            ],
        ),
        // a plan the reader refuses: its own field, and the plan file
        (
            "../plans/square_survey.plan",
            "../plans/bad.plan",
            &["mission.plan", "bad.plan", "mission"],
        ),
        // empty path
        ("\"../plans/square_survey.plan\"", "\"\"", &["mission.plan"]),
        // a plan with an airborne start
        (
            "on_ground = true",
            "on_ground = false",
            &["initial.on_ground"],
        ),
        // a plan and a [setpoint]
        (
            "[params]",
            "[setpoint]\nkind = \"hold\"\nposition_m = [0.0, 0.0, 5.0]\n[params]",
            &["setpoint", "remove"],
        ),
        // unknown key in [mission]
        ("[mission]", "[mission]\nspeed_m_s = 3.0", &["speed_m_s"]),
    ];
    for (from, to, needles) in cases {
        assert!(GOOD.contains(from), "{from}");
        let path = d.join("scenarios/broken.toml");
        std::fs::write(&path, GOOD.replacen(from, to, 1)).unwrap();
        let e = match Scenario::load(&path) {
            Ok(_) => panic!("accepted a broken file ({to})"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("broken.toml"), "no scenario file in: {e}");
        for n in *needles {
            assert!(e.contains(n), "`{n}` not in: {e}");
        }
    }
    // Without [mission] a scenario still needs a [setpoint].
    let text = GOOD.replacen("[mission]\nplan = \"../plans/square_survey.plan\"\n", "", 1);
    let e = Scenario::from_toml_str(&text, "noref.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("noref.toml") && e.contains("[setpoint]"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Swing magnitude of a row, degrees.
fn swing_deg(r: &mission::trace::TraceRow) -> f64 {
    r.swing_rad[0].hypot(r.swing_rad[1]).to_degrees()
}

#[test]
fn survey_flies_in_process_with_both_controllers() {
    // Given the survey scenario, When its plan is flown in-process through the vehicle core
    // (commander, navigator, mission store, flight control) with each controller, Then
    // every item is reached in order, the vehicle lands at home and disarms, the airborne
    // metrics are finite and bounded, the kick at 40 s shows in the swing, the rotors stay
    // within their limits, and a rerun gives the identical trace.
    let scn = Scenario::find_and_load("survey").unwrap();
    for c in [Controller::Adrc, Controller::Pbc] {
        let opt = RunOptions {
            controller: Some(c),
            ..RunOptions::default()
        };
        let r = plan_run::run_plan(&scn, &opt).unwrap();
        assert!(r.completed, "{c:?}: not finished; texts {:?}", r.texts);
        assert_eq!(r.items_reached, [0, 1, 2, 3, 4, 5], "{c:?}");
        assert!(r.output.stopped_at_s.is_none());
        let tr = &r.output.trace;
        let end = tr.last().unwrap();
        assert!(
            (60.0..200.0).contains(&end.time_s),
            "{c:?}: {} s",
            end.time_s
        );
        assert!(end.position_m[2] < 0.1 && end.position_m[0].hypot(end.position_m[1]) < 1.0);
        // The square's far corner is reached: x ≈ 20 m, y ≈ -20 m (paper y is west).
        let xmax = tr.iter().map(|r| r.position_m[0]).fold(f64::MIN, f64::max);
        let ymin = tr.iter().map(|r| r.position_m[1]).fold(f64::MAX, f64::min);
        assert!(
            (xmax - 20.0).abs() < 0.5 && (ymin + 20.0).abs() < 0.5,
            "{xmax} {ymin}"
        );
        let w = r
            .output
            .metrics
            .windows
            .iter()
            .find(|w| w.name == "airborne")
            .expect("airborne window");
        let swing = w.swing_peak_deg.expect("swing peak");
        assert!((1.0..30.0).contains(&swing), "{c:?}: swing peak {swing}°");
        let pitch = w.pitch_peak_deg.expect("pitch peak");
        assert!(pitch < 20.0, "{c:?}: pitch {pitch}°");
        // The kick (Δ[θ̇_l, φ̇_l] = [0.6, 0.4] rad/s ≈ 0.72 rad/s; ω = √(g/l) = 3.74 rad/s
        // for l = 0.7 m, so ≈ 0.19 rad ≈ 11° added in quadrature to the leg's swing) raises
        // the swing after 40 s above what the leg had before it.
        let peak = |a: f64, b: f64| {
            tr.iter()
                .filter(|r| r.time_s >= a && r.time_s < b)
                .map(swing_deg)
                .fold(0.0, f64::max)
        };
        let (before, after) = (peak(34.0, 40.0), peak(40.0, 44.0));
        assert!(
            after > before + 2.0,
            "{c:?}: swing {before}° before the kick, {after}° after"
        );
        assert!(after < 25.0, "{c:?}: {after}°");
        // Rotor thrusts within [0, f_max] and finite in flight.
        let fmax = scn.plant.config.rotor.thrust_max_n;
        for row in tr.iter().filter(|r| r.position_m[2] > 1.0) {
            assert!(
                row.rotor_thrust_n
                    .iter()
                    .all(|f| f.is_finite() && (0.0..=fmax + 1e-9).contains(f)),
                "{c:?} at {} s: {:?}",
                row.time_s,
                row.rotor_thrust_n
            );
        }
        let again = plan_run::run_plan(&scn, &opt).unwrap();
        assert_eq!(again.output.trace.len(), tr.len());
        assert!(
            again
                .output
                .trace
                .iter()
                .zip(tr)
                .all(|(a, b)| a.position_m == b.position_m && a.swing_rad == b.swing_rad),
            "{c:?}: not deterministic"
        );
    }
}

#[test]
fn mission_run_flies_a_plan_scenario_with_both_controllers() {
    // Given the shipped delivery, When `mission run delivery --controller both`, Then both
    // run directories and the comparison report are written and the CLI says the plan was
    // flown to the landing.
    let out = std::env::temp_dir().join(format!("mission-run-delivery-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_mission"))
        .args(["run", "delivery", "--controller", "both", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(stdout.matches("landed and disarmed").count(), 2, "{stdout}");
    for c in ["adrc", "pbc"] {
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(c).join("metrics.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(m["scenario"], "delivery");
        let w = window(&m, "airborne");
        let swing = w["swing_peak_deg"].as_f64().expect("finite swing peak");
        assert!((1.0..30.0).contains(&swing), "{c}: swing {swing}°");
    }
    assert!(out.join("report.html").is_file());
    let _ = std::fs::remove_dir_all(&out);
}

/// The metrics of `window` in `m`.
fn window<'a>(m: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    m["windows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["name"] == name)
        .unwrap_or_else(|| panic!("no window {name} in {m}"))
}

/// PBC lands the survey on the `gps` estimate. It did not (this was an ignored reproducer):
/// the hanging-payload law (eqs. 34–35) commands (m_Q + m_l)(g + u_z) with the payload
/// already on the ground, which stays above m_Q·g, so after touchdown the vehicle lifted off
/// again, hopped, and never settled for the land detector (plan not finished in 400 s).
/// It passes since the impulse-aware IMU came back (the IMU reports the plant's touchdown
/// impulse, so the EKF's height no longer runs into the ground after touchdown); the
/// takeoff gate's idle-once-landed is not what fixed it (the test passes with that
/// transition disabled). Not isolated further.
#[test]
fn pbc_lands_the_survey_on_gps() {
    let scn = Scenario::find_and_load("survey").unwrap();
    let opt = RunOptions {
        controller: Some(Controller::Pbc),
        sensing: Some(sim_bridge::sensors::SensingProfile::Gps),
        ..RunOptions::default()
    };
    let r = plan_run::run_plan(&scn, &opt).unwrap();
    assert!(r.completed, "not finished; texts {:?}", r.texts);
    let end = r.output.trace.last().unwrap();
    assert!(
        end.position_m[2] < 0.1,
        "ends at z = {} m",
        end.position_m[2]
    );
}

#[test]
fn survey_flies_with_both_controllers_over_mavlink() {
    // Given the survey scenario (square plan, light wind, a payload kick at 45 s), When flown
    // through `mission fly --controller both` in lockstep, Then each controller's flight
    // reaches every item, lands and disarms (the CLI succeeds only then), its metrics are
    // finite and physically bounded, and DIR/report.html compares the two.
    // `$SLUNG_BIN_DIR`, else built in this test's profile; never skipped.
    let bins = mission::binaries::find_or_build().unwrap_or_else(|e| panic!("{e}"));
    let out = std::env::temp_dir().join(format!("mission-fly-survey-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_mission"))
        .args([
            "fly",
            "survey",
            "--controller",
            "both",
            // The exact state, as the in-process twin above (PBC's landing on `gps` is
            // `pbc_lands_the_survey_on_gps`, in-process; ADRC on `gps` over MAVLink is flown
            // by fly_vs_run's shipped-plan test).
            "--sensing",
            "ideal",
            "--speed",
            "0",
            "--no-progress",
            "--out",
        ])
        .arg(&out)
        .env("SLUNG_BIN_DIR", &bins)
        .output()
        .expect("run mission fly");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "mission fly survey failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for c in ["adrc", "pbc"] {
        let dir = out.join(c);
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap())
                .unwrap();
        assert_eq!(m["scenario"], "survey");
        assert_eq!(m["controller"], c);
        // Every item before the landing reached (the landing itself ends disarmed).
        assert!(
            stdout.contains("mission items reached [0, 1, 2, 3, 4, 5]"),
            "{stdout}"
        );
        let flight = window(&m, "flight");
        let t_end = flight["end_s"].as_f64().unwrap();
        assert!((60.0..400.0).contains(&t_end), "{c}: flight {t_end} s");
        let w = window(&m, "airborne");
        let (t0, t1) = (w["start_s"].as_f64().unwrap(), w["end_s"].as_f64().unwrap());
        assert!(
            t0 < 40.0 && t1 > 60.0,
            "{c}: airborne {t0}..{t1} s, kick at 40 s"
        );
        // Bounded: a 0.7 m cable kicked by ~0.7 rad/s swings ~10°, the lift-off and
        // touchdown of the slack cable add transients; the vehicle tilts moderately and
        // holds 15 m.
        let swing = w["swing_peak_deg"].as_f64().expect("finite swing peak");
        assert!(swing > 1.0 && swing < 45.0, "{c}: swing peak {swing}°");
        let pitch = w["pitch_peak_deg"].as_f64().expect("finite pitch peak");
        assert!(pitch < 30.0, "{c}: pitch {pitch}°");
        let z = w["z_peak_err_m"].as_f64().expect("finite z error");
        assert!(z <= 15.5, "{c}: z error {z} m");
        // Ends landed at home.
        let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
        let last: Vec<f64> = trace
            .lines()
            .last()
            .unwrap()
            .split(',')
            .take(4)
            .map(|v| v.parse().unwrap())
            .collect();
        assert!(last[3].abs() < 0.3, "{c}: ends at z = {} m", last[3]);
        assert!(last[1].hypot(last[2]) < 2.0, "{c}: ends away from home");
    }
    let html = std::fs::read_to_string(out.join("report.html")).expect("comparison report");
    for id in mission::report::plots::expected_ids(2) {
        assert!(
            html.contains(&format!("<svg id=\"plot-{id}\"")),
            "plot {id}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
