//! Plan files: QGroundControl `.plan` JSON and `QGC WPL 110` text. Files written by the
//! ground stations parse; read → write → read keeps the Plan; our own files round-trip byte for
//! byte; broken files give errors that name the line or the JSON field; shipped plans are sane.

use std::path::{Path, PathBuf};

use mission::plan::{
    qgc_plan, wpl, GeoPoint, Plan, PlanError, PlanFormat, PlanItem, MAV_CMD_DO_JUMP,
    MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT,
};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/plans")
        .join(name)
}

fn text(name: &str) -> String {
    std::fs::read_to_string(data(name)).unwrap()
}

fn err_of(name: &str) -> String {
    match Plan::read_file(&data(name)) {
        Ok(p) => panic!("{name} should not parse, got {p:?}"),
        Err(e) => e.to_string(),
    }
}

// ---------------------------------------------------------------- .plan

#[test]
fn qgc_written_plan_parses() {
    // Given a plan as QGroundControl 4.x saves it (extra keys, null yaw, fence, rally)
    let p = Plan::read_file(&data("qgc_written.plan")).unwrap();
    // Then items, params, home, fence and rally points are read
    assert_eq!(p.items.len(), 5);
    assert_eq!(p.items[0].command, MAV_CMD_NAV_TAKEOFF);
    assert_eq!(p.items[0].frame, MAV_FRAME_GLOBAL_RELATIVE_ALT);
    assert!(p.items[0].param4.is_nan(), "null param → NaN");
    assert_eq!(p.items[1].param1, 2.5);
    assert_eq!(p.items[1].x_lat_deg, 47.3985099);
    assert_eq!(p.items[1].y_lon_deg, 8.5451002);
    assert_eq!(p.items[1].z_m, 15.0);
    assert_eq!(p.items[2].command, 178);
    assert_eq!(p.items[2].param2, 3.5);
    // DO_JUMP to doJumpId 2 = the item at index 1
    assert_eq!(p.items[3].command, MAV_CMD_DO_JUMP);
    assert_eq!((p.items[3].param1, p.items[3].param2), (1.0, 1.0));
    assert_eq!(p.items[4].command, MAV_CMD_NAV_LAND);
    assert!(p.items.iter().all(|i| i.autocontinue && !i.current));
    assert_eq!(
        p.home,
        Some(GeoPoint {
            lat_deg: 47.3977419,
            lon_deg: 8.545594,
            alt_m: 487.989
        })
    );
    assert_eq!(p.geofence.circles.len(), 1);
    assert_eq!(p.geofence.circles[0].radius_m, 150.5);
    assert!(!p.geofence.polygons[0].inclusion);
    assert_eq!(p.geofence.polygons[0].vertices.len(), 3);
    assert_eq!(p.rally_points.len(), 1);
    assert_eq!(p.rally_points[0].alt_m, 20.0);
    assert_eq!(p.firmware_type, 12);
    assert_eq!(p.vehicle_type, 2);
}

#[test]
fn plan_round_trip_is_stable_and_byte_identical_for_our_files() {
    // Given a foreign plan
    let p1 = qgc_plan::from_str(&text("qgc_written.plan")).unwrap();
    // When written and read back
    let out1 = qgc_plan::to_string(&p1).unwrap();
    let p2 = qgc_plan::from_str(&out1).unwrap();
    // Then the Plan is unchanged (NaN params included) and writing again is byte-identical
    assert_eq!(p1, p2);
    assert_eq!(qgc_plan::to_string(&p2).unwrap(), out1);
    // And the output is a valid QGC plan file
    let v: serde_json::Value = serde_json::from_str(&out1).unwrap();
    assert_eq!(v["fileType"], "Plan");
    assert_eq!(v["version"], 1);
    assert_eq!(v["mission"]["version"], 2);
    assert_eq!(v["mission"]["items"][0]["type"], "SimpleItem");
    assert_eq!(
        v["mission"]["items"][0]["params"].as_array().unwrap().len(),
        7
    );
    assert!(v["mission"]["items"][0]["params"][3].is_null());
    assert_eq!(v["mission"]["items"][1]["params"][0], 2.5);
    assert_eq!(v["mission"]["items"][3]["doJumpId"], 4);
    assert_eq!(
        v["mission"]["items"][3]["params"][0], 2,
        "DO_JUMP names its target's doJumpId"
    );
    assert_eq!(v["mission"]["plannedHomePosition"][2], 487.989);
}

#[test]
fn f32_params_are_written_by_their_shortest_decimal() {
    let p = Plan {
        items: vec![PlanItem {
            param1: 0.1,
            param2: 1e-3,
            z_m: 12.3,
            ..PlanItem::global_rel(MAV_CMD_NAV_WAYPOINT, 47.5, 8.5, 12.3)
        }],
        home: Some(GeoPoint {
            lat_deg: 47.5,
            lon_deg: 8.5,
            alt_m: 400.0,
        }),
        ..Plan::default()
    };
    let s = qgc_plan::to_string(&p).unwrap();
    assert!(
        s.contains("0.1,") && s.contains("0.001,") && s.contains("12.3\n"),
        "{s}"
    );
    assert_eq!(qgc_plan::from_str(&s).unwrap(), p);
}

#[test]
fn broken_plan_files_name_the_field() {
    let cases = [
        ("unknown_filetype.plan", "`fileType`", "\"Survey\""),
        ("missing_mission.plan", "`mission`", "missing"),
        (
            "wrong_type_command.plan",
            "`mission.items[1].command`",
            "a string",
        ),
        (
            "wrong_type_params.plan",
            "`mission.items[2].params`",
            "expected an array",
        ),
        (
            "six_params.plan",
            "`mission.items[1].params`",
            "expected 7 params",
        ),
        (
            "bad_longitude.plan",
            "`mission.items[3].params[5]`",
            "longitude 200",
        ),
        (
            "null_latitude.plan",
            "`mission.items[1].params[4]`",
            "must be a number",
        ),
        ("complex_item.plan", "`mission.items[1].type`", "survey"),
        (
            "short_home.plan",
            "`mission.plannedHomePosition`",
            "expected 3 numbers",
        ),
        (
            "bad_rally.plan",
            "`rallyPoints.points[0][0]`",
            "latitude -91",
        ),
        ("non_finite.plan", "line 74", "number out of range"),
        ("truncated.plan", "syntax error", "line"),
        (
            "bad_jump.plan",
            "`mission.items[3].params[0]`",
            "doJumpId 9",
        ),
    ];
    for (file, field, detail) in cases {
        let e = err_of(file);
        assert!(
            e.contains(field) && e.contains(detail),
            "{file}: error `{e}` should mention {field} and {detail}"
        );
    }
}

#[test]
fn plan_errors_for_structural_junk_do_not_panic() {
    for junk in [
        "",
        "null",
        "[]",
        "42",
        "{\"fileType\": 3}",
        "{\"fileType\": \"Plan\", \"version\": 1, \"mission\": []}",
        "{\"fileType\": \"Plan\", \"version\": 2, \"mission\": {}}",
        "{\"fileType\": \"Plan\", \"version\": 1, \"mission\": {\"version\": 2}}",
        "{\"fileType\": \"Plan\", \"version\": 1, \"mission\": {\"version\": 2, \"items\": [1]}}",
        "{\"fileType\": \"Plan\", \"version\": 1.5, \"mission\": {\"version\": 2, \"items\": []}}",
    ] {
        assert!(qgc_plan::from_str(junk).is_err(), "{junk:?} should fail");
    }
    // An empty mission is a valid (if useless) plan
    let ok =
        "{\"fileType\": \"Plan\", \"version\": 1, \"mission\": {\"version\": 2, \"items\": []}}";
    assert!(qgc_plan::from_str(ok).unwrap().items.is_empty());
}

#[test]
fn writers_refuse_invalid_plans() {
    let mut p = Plan {
        items: vec![PlanItem::global_rel(MAV_CMD_NAV_WAYPOINT, 47.0, 8.0, 10.0)],
        ..Plan::default()
    };
    p.items[0].x_lat_deg = f64::NAN;
    for e in [
        qgc_plan::to_string(&p).unwrap_err(),
        wpl::to_string(&p).unwrap_err(),
    ] {
        assert!(
            matches!(e, PlanError::Invalid { ref what, .. } if what == "items[0]"),
            "{e}"
        );
    }
    p.items[0].x_lat_deg = 91.0;
    assert!(qgc_plan::to_string(&p)
        .unwrap_err()
        .to_string()
        .contains("latitude 91"));
    p.items[0].x_lat_deg = 47.0;
    p.items[0].param3 = f32::INFINITY;
    assert!(wpl::to_string(&p)
        .unwrap_err()
        .to_string()
        .contains("param3"));
    p.items[0].param3 = 0.0;
    // QGroundControl cannot load a .plan without plannedHomePosition
    let e = qgc_plan::to_string(&p).unwrap_err();
    assert!(
        matches!(e, PlanError::Invalid { ref what, .. } if what == "home"),
        "{e}"
    );
    assert!(
        wpl::to_string(&p).is_ok(),
        "WPL writes an all-zero home row"
    );
    // A DO_JUMP must target an item
    p.items.push(PlanItem {
        command: MAV_CMD_DO_JUMP,
        frame: 2,
        param1: 5.0,
        ..PlanItem::default()
    });
    assert!(wpl::to_string(&p)
        .unwrap_err()
        .to_string()
        .contains("DO_JUMP target 5"));
}

// ---------------------------------------------------------------- WPL

#[test]
fn mavwp_written_file_parses_with_row0_as_home() {
    // Given a WPL file as mavwp saves it (%f numbers, a comment, a blank line, space separators)
    let p = Plan::read_file(&data("mavwp_written.waypoints")).unwrap();
    // Then row 0 is home and the rest are items 0..
    assert_eq!(
        p.home,
        Some(GeoPoint {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_m: 488.0
        })
    );
    assert_eq!(p.items.len(), 5);
    assert_eq!(p.items[0].command, MAV_CMD_NAV_TAKEOFF);
    assert!(
        p.items[0].param4.is_nan(),
        "`nan` (mavwp's %f of NaN) reads as NaN"
    );
    assert_eq!(p.items[1].param1, 3.0);
    assert_eq!(p.items[2].param1, 0.15);
    assert_eq!(p.items[2].y_lon_deg, 8.545859);
    // DO_JUMP to row 2 = item index 1
    assert_eq!(p.items[3].command, MAV_CMD_DO_JUMP);
    assert_eq!(p.items[3].param1, 1.0);
    assert_eq!(p.items[4].command, MAV_CMD_NAV_LAND);
    assert!(p.items.iter().all(|i| !i.current));
}

#[test]
fn wpl_round_trip_is_stable_and_byte_identical_for_our_files() {
    let p1 = wpl::from_str(&text("mavwp_written.waypoints")).unwrap();
    let out = wpl::to_string(&p1).unwrap();
    let p2 = wpl::from_str(&out).unwrap();
    assert_eq!(p1, p2);
    assert_eq!(wpl::to_string(&p2).unwrap(), out);
    // Row 0 is home, item i is row i+1, tab separated with 12 fields
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "QGC WPL 110");
    assert_eq!(
        lines[1],
        "0\t0\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1"
    );
    assert_eq!(lines.len(), 2 + p1.items.len());
    for (i, l) in lines[2..].iter().enumerate() {
        let f: Vec<&str> = l.split('\t').collect();
        assert_eq!(f.len(), 12);
        assert_eq!(f[0], (i + 1).to_string());
    }
    // The DO_JUMP row names the target's row again
    assert!(lines[5].starts_with("4\t0\t2\t177\t2\t1\t"), "{}", lines[5]);
}

#[test]
fn plan_without_home_round_trips_through_wpl() {
    let p = Plan {
        items: vec![
            PlanItem::global_rel(MAV_CMD_NAV_TAKEOFF, 47.3, 8.5, 12.0),
            PlanItem {
                command: MAV_CMD_DO_JUMP,
                frame: 2,
                param1: 0.0,
                param2: 2.0,
                ..PlanItem::default()
            },
            PlanItem::global_rel(MAV_CMD_NAV_LAND, 47.3, 8.5, 0.0),
        ],
        ..Plan::default()
    };
    let s = wpl::to_string(&p).unwrap();
    assert_eq!(wpl::from_str(&s).unwrap(), p);
    // An empty WPL (header only) is an empty plan
    let e = wpl::from_str("QGC WPL 110\n").unwrap();
    assert!(e.items.is_empty() && e.home.is_none());
}

#[test]
fn converting_between_formats_keeps_the_mission() {
    // .plan → WPL → Plan keeps items and home (fence/rally have no place in WPL)
    let p = Plan::read_file(&data("qgc_written.plan")).unwrap();
    let back = wpl::from_str(&wpl::to_string(&p).unwrap()).unwrap();
    assert_eq!(back.items, p.items);
    assert_eq!(back.home, p.home);
    // WPL → .plan → Plan keeps items (except `current`, which .plan does not store) and home
    let w = Plan::read_file(&data("mavwp_written.waypoints")).unwrap();
    let back = qgc_plan::from_str(&qgc_plan::to_string(&w).unwrap()).unwrap();
    assert_eq!(back.items, w.items);
    assert_eq!(back.home, w.home);
}

#[test]
fn broken_wpl_files_name_the_line() {
    let cases = [
        ("bad_header.waypoints", "line 1", "QGC WPL 100"),
        (
            "wrong_columns.waypoints",
            "line 3",
            "expected 12 tab-separated fields, found 11",
        ),
        ("non_numeric.waypoints", "line 4", "PARAM1"),
        ("bad_latitude.waypoints", "line 3", "latitude 95"),
        ("non_finite.waypoints", "line 3", "z/altitude is not finite"),
        ("bad_flag.waypoints", "line 3", "CURRENT_WP"),
        ("bad_command.waypoints", "line 3", "COMMAND"),
        ("bad_jump.waypoints", "line 8", "DO_JUMP target row 0"),
    ];
    for (file, line, detail) in cases {
        let e = err_of(file);
        assert!(
            e.contains(line) && e.contains(detail),
            "{file}: error `{e}` should mention {line} and {detail}"
        );
    }
    assert!(wpl::from_str("")
        .unwrap_err()
        .to_string()
        .contains("line 1"));
}

#[test]
fn format_is_detected_from_content() {
    assert_eq!(Plan::detect_format("QGC WPL 110\n"), PlanFormat::Wpl);
    assert_eq!(Plan::detect_format("{}"), PlanFormat::QgcPlan);
}

#[test]
fn write_file_picks_the_format_from_the_extension() {
    let dir = std::env::temp_dir().join(format!("plans-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = Plan::read_file(&data("qgc_written.plan")).unwrap();
    p.write_file(&dir.join("a.plan")).unwrap();
    p.write_file(&dir.join("a.waypoints")).unwrap();
    assert!(std::fs::read_to_string(dir.join("a.plan"))
        .unwrap()
        .starts_with('{'));
    assert!(std::fs::read_to_string(dir.join("a.waypoints"))
        .unwrap()
        .starts_with("QGC WPL 110\n"));
    assert_eq!(Plan::read_file(&dir.join("a.plan")).unwrap(), p);
    assert!(matches!(
        Plan::read_file(&dir.join("missing.plan")),
        Err(PlanError::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------- shipped plans

/// Metres north/east of `home` (equirectangular; fine for a few hundred metres).
fn ne_m(home: &GeoPoint, lat: f64, lon: f64) -> (f64, f64) {
    let r = 6_371_000.0;
    let n = (lat - home.lat_deg).to_radians() * r;
    let e = (lon - home.lon_deg).to_radians() * r * home.lat_deg.to_radians().cos();
    (n, e)
}

#[test]
fn shipped_plans_are_sane_slung_load_missions() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("plans");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "plan"))
        .collect();
    names.sort();
    assert!(
        names.len() >= 2,
        "expected the survey and delivery plans, found {names:?}"
    );
    for path in names {
        let txt = std::fs::read_to_string(&path).unwrap();
        let p = qgc_plan::from_str(&txt).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let name = path.display();
        // Written by our writer: byte-identical round trip
        assert_eq!(
            qgc_plan::to_string(&p).unwrap(),
            txt,
            "{name} is not in canonical form"
        );
        // PX4 SITL default home, takeoff first, land last
        let home = p.home.expect("home");
        assert!((home.lat_deg - 47.397742).abs() < 1e-6 && (home.lon_deg - 8.545594).abs() < 1e-6);
        assert_eq!(home.alt_m, 488.0);
        assert_eq!(
            p.items.first().unwrap().command,
            MAV_CMD_NAV_TAKEOFF,
            "{name}"
        );
        assert_eq!(p.items.last().unwrap().command, MAV_CMD_NAV_LAND, "{name}");
        for (i, it) in p.items.iter().enumerate() {
            assert_eq!(it.frame, MAV_FRAME_GLOBAL_RELATIVE_ALT, "{name} item {i}");
            let (n, e) = ne_m(&home, it.x_lat_deg, it.y_lon_deg);
            assert!(
                n.hypot(e) < 100.0,
                "{name} item {i} is {n:.1} m N, {e:.1} m E of home"
            );
            if it.command == MAV_CMD_NAV_WAYPOINT || it.command == MAV_CMD_NAV_TAKEOFF {
                assert!(
                    (10.0..=20.0).contains(&it.z_m),
                    "{name} item {i} alt {}",
                    it.z_m
                );
            }
        }
        // Ends where it started
        let last = p.items.last().unwrap();
        let (n, e) = ne_m(&home, last.x_lat_deg, last.y_lon_deg);
        assert!(
            n.hypot(e) < 0.5,
            "{name} lands {n:.2} m N, {e:.2} m E of home"
        );
    }
}

#[test]
fn shipped_waypoints_files_match_their_plans() {
    // The .waypoints copies (for MAVProxy `wp load`) carry the same mission as the .plan files
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("plans");
    for name in ["square_survey", "delivery_lower"] {
        let plan = Plan::read_file(&dir.join(format!("{name}.plan"))).unwrap();
        let txt = std::fs::read_to_string(dir.join(format!("{name}.waypoints"))).unwrap();
        assert_eq!(
            wpl::to_string(&plan).unwrap(),
            txt,
            "{name}.waypoints is stale"
        );
        let w = wpl::from_str(&txt).unwrap();
        assert_eq!((w.items, w.home), (plan.items, plan.home));
    }
}

#[test]
fn survey_is_a_20m_square_with_stops() {
    let p =
        Plan::read_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("plans/square_survey.plan"))
            .unwrap();
    let home = p.home.unwrap();
    let corners: Vec<(f64, f64)> = p.items[1..p.items.len() - 1]
        .iter()
        .map(|i| ne_m(&home, i.x_lat_deg, i.y_lon_deg))
        .collect();
    let want = [(20.0, 0.0), (20.0, 20.0), (0.0, 20.0), (0.0, 0.0)];
    assert_eq!(corners.len(), want.len());
    for (c, w) in corners.iter().zip(want) {
        assert!(
            (c.0 - w.0).abs() < 0.05 && (c.1 - w.1).abs() < 0.05,
            "{c:?} vs {w:?}"
        );
    }
    assert!(
        p.items[1..5].iter().all(|i| i.param1 >= 2.0),
        "stops hold ≥ 2 s"
    );
}

#[test]
fn delivery_hovers_and_lowers_over_the_drop_point() {
    let p =
        Plan::read_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("plans/delivery_lower.plan"))
            .unwrap();
    let home = p.home.unwrap();
    // A hover at cruise altitude, then a lower segment at the same spot, then climb out
    let over: Vec<&PlanItem> = p
        .items
        .iter()
        .filter(|i| ne_m(&home, i.x_lat_deg, i.y_lon_deg).0 > 30.0)
        .collect();
    assert!(over.len() >= 3);
    let alts: Vec<f32> = over.iter().map(|i| i.z_m).collect();
    assert!(
        alts[1] < alts[0] && alts[2] > alts[1],
        "hover, lower, climb: {alts:?}"
    );
    assert!(
        over.iter().all(|i| i.param1 > 0.0),
        "every drop-point item holds"
    );
}
