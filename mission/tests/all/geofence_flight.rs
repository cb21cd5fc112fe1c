//! Geofence in flight, in-process (`mission::plan_run`: the whole vehicle core on the
//! plant): a QGroundControl `.plan` whose mission crosses an exclusion zone, with the
//! plan's geofence and a rally point uploaded as FENCE and RALLY plans. With `GF_ACTION` 3
//! (return) the breach is reported, the mission never reaches the far waypoint, and the
//! vehicle returns to the closest safe point (the rally point, nearer than home) and lands;
//! with `GF_ACTION` 5 (land) it lands at the zone's edge; with 0 it flies through; with
//! `GF_PREDICT` 0 (position only) it stops well inside the zone (the slung-load brake).

use std::path::PathBuf;

use hil_wire::GeoOrigin;
use mission::inprocess::RunOptions;
use mission::plan_run::{self, PlanRun};
use mission::scenario::Scenario;

/// (lat, lon) degrees of a local (north, east) offset from the default origin (home).
fn ll(north: f64, east: f64) -> (f64, f64) {
    GeoOrigin::default().to_global(north, -east)
}

fn item(command: u16, north: f64, east: f64, alt: f64) -> String {
    let (lat, lon) = ll(north, east);
    format!(
        r#"{{ "autoContinue": true, "command": {command}, "frame": 3, "type": "SimpleItem",
             "params": [0, 0, 0, null, {lat}, {lon}, {alt}] }}"#
    )
}

/// Take off to 8 m, fly 50 m north, land there; an exclusion square north 20..30 m,
/// east −10..10 m across the leg; a rally point 10 m north of home.
fn plan_json() -> String {
    let items = [
        item(22, 0.0, 0.0, 8.0),
        item(16, 50.0, 0.0, 8.0),
        item(21, 50.0, 0.0, 0.0),
    ]
    .join(",");
    let zone: Vec<String> = [(20.0, -10.0), (30.0, -10.0), (30.0, 10.0), (20.0, 10.0)]
        .iter()
        .map(|&(n, e)| {
            let (lat, lon) = ll(n, e);
            format!("[{lat}, {lon}]")
        })
        .collect();
    let (rlat, rlon) = ll(10.0, 0.0);
    let (hlat, hlon) = ll(0.0, 0.0);
    format!(
        r#"{{ "fileType": "Plan", "version": 1, "groundStation": "test",
  "mission": {{ "version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 15,
    "hoverSpeed": 3, "plannedHomePosition": [{hlat}, {hlon}, 488], "items": [{items}] }},
  "geoFence": {{ "version": 2, "circles": [],
    "polygons": [ {{ "inclusion": false, "version": 1, "polygon": [{}] }} ] }},
  "rallyPoints": {{ "version": 2, "points": [[{rlat}, {rlon}, 8]] }} }}"#,
        zone.join(", ")
    )
}

fn fly(gf_action: u8, name: &str) -> PlanRun {
    fly_with(gf_action, 1, name)
}

fn fly_with(gf_action: u8, gf_predict: u8, name: &str) -> PlanRun {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("mission-geofence-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("plans")).unwrap();
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    std::fs::write(dir.join("plans/crossing.plan"), plan_json()).unwrap();
    let scn = format!(
        r#"
[scenario]
name = "geofence-{name}"
duration_s = 150.0
controller = "adrc"
[mission]
plan = "../plans/crossing.plan"
[initial]
on_ground = true
[params]
GF_ACTION = {gf_action}
GF_PREDICT = {gf_predict}
"#
    );
    let path = dir.join("scenarios/geofence.toml");
    std::fs::write(&path, scn).unwrap();
    let scenario = Scenario::load(&path).expect("scenario");
    let run = plan_run::run_plan(&scenario, &RunOptions::default()).expect("flight");
    let _ = std::fs::remove_dir_all(&dir);
    run
}

fn breach_texts(run: &PlanRun) -> Vec<&str> {
    run.texts
        .iter()
        .filter(|(_, t)| t.starts_with("Geofence breached"))
        .map(|(_, t)| t.as_str())
        .collect()
}

fn max_north(run: &PlanRun) -> f64 {
    run.output
        .trace
        .iter()
        .map(|r| r.position_m[0])
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn crossing_an_exclusion_zone_returns_to_the_rally_point() {
    // Given GF_ACTION 3 (return), When the mission flies into the exclusion zone.
    let run = fly(3, "rtl");
    // Then the breach is reported once, CRITICAL, naming the zone (its first item, 0).
    let texts = breach_texts(&run);
    assert_eq!(
        texts,
        vec!["Geofence breached: in exclusion zone 0, returning"],
        "{:?}",
        run.texts
    );
    assert!(run
        .texts
        .iter()
        .any(|(s, t)| *s == 2 && t.starts_with("Geofence")));
    // The far waypoint is never reached; with GF_PREDICT (default 1) the action starts when
    // the slung-load brake (~8 m at 3 m/s) would end in the zone, so the vehicle stops at
    // its edge instead of 8 m inside.
    assert_eq!(run.items_reached, vec![0], "{:?}", run.items_reached);
    let north = max_north(&run);
    assert!((15.0..20.5).contains(&north), "max north {north:.2} m");
    // It returns to the closest safe point, the rally point 10 m north, and lands there.
    assert!(run.completed, "not landed and disarmed: {:?}", run.texts);
    let end = run.output.trace.last().unwrap().position_m;
    assert!(
        (end[0] - 10.0).abs() < 1.5 && end[1].abs() < 1.5 && end[2] < 0.2,
        "landed at {end:?}"
    );
}

#[test]
fn land_action_lands_at_the_zone_and_none_flies_through() {
    // GF_ACTION 5: lands where it stopped, at the zone's edge.
    let run = fly(5, "land");
    assert_eq!(
        breach_texts(&run),
        vec!["Geofence breached: in exclusion zone 0, landing"]
    );
    assert!(run.completed, "{:?}", run.texts);
    let end = run.output.trace.last().unwrap().position_m;
    assert!((15.0..20.5).contains(&end[0]) && end[2] < 0.2, "{end:?}");
    assert_eq!(run.items_reached, vec![0]);

    // GF_ACTION 0: no action, the mission runs to its end through the zone.
    let run = fly(0, "none");
    assert!(breach_texts(&run).is_empty(), "{:?}", run.texts);
    assert_eq!(run.items_reached, vec![0, 1, 2]);
    assert!(max_north(&run) > 49.0);
}

#[test]
fn without_prediction_the_brake_ends_inside_the_zone() {
    // GF_PREDICT 0: acted on only once inside; at 3 m/s the brake runs on ~8 m.
    let run = fly_with(2, 0, "nopredict");
    assert_eq!(
        breach_texts(&run),
        vec!["Geofence breached: in exclusion zone 0, holding"]
    );
    let north = max_north(&run);
    assert!((24.0..30.0).contains(&north), "max north {north:.2} m");
}
