//! `mission fly` (over MAVLink, against the real `sim_bridge` and `autopilot` binaries,
//! lockstep at `--speed 0`) against `mission run` (in-process): the same numbers both ways,
//! and a shipped plan flown end to end with its tlog, metrics and report checked.
//!
//! The binaries come from `$SLUNG_BIN_DIR` (`tools/test.sh` sets it to `target/ci` after
//! building them); without it they are built in the test's own profile
//! (`mission::binaries`), and a failure to build fails the tests. The `mission` CLI under
//! test is this crate's own binary.
//!
//! Tolerances, and why: the simulator integrates in f64 and writes its truth exactly, but
//! the state the autopilot receives and the rotor commands it sends are float32 on the wire
//! (relative error ≤ 6e-8 per message); in a stable closed loop these perturbations stay
//! small, so the trajectories agree to ~1e-6 m, and a settle time can move by at most a
//! sample or two where a signal crosses its bound slowly. Hence: settle times ±0.05 s
//! (12 control ticks), peaks, IAE and RMS ±1 % (relative, plus 1e-4 absolute for values
//! near zero), TD_z final ±0.01 m/s² (the ESO estimate is float32 telemetry, sampled every
//! control tick).
//!
//! One metric is noise-limited over the wire: the ESO (Ω = 1000 rad/s, a third-order
//! observer on the measured position) turns the float32 quantisation of z ≈ 10 m (~1e-6 m)
//! into ±0.05 m/s² of TD_z noise, half the width of the 1 % band of `td_z_settle_1pct_s`
//! (0.098 m/s²). That settle time then marks the last noise excursion, not the transient:
//! it is checked to be no earlier than in-process, and the TD_z series itself to agree
//! within 0.05 m/s² RMS after the first 5 s (trace columns).

use std::path::{Path, PathBuf};
use std::process::Command;

use mission::inprocess::{self, RunOptions};
use mission::scenario::{Controller, Scenario};
use mission::tlog;

/// The directory of `sim_bridge` and `autopilot`: `$SLUNG_BIN_DIR`, else built in this
/// test's profile (`mission::binaries`). Panics with the command to run when neither works:
/// these tests never pass without flying.
fn bin_dir() -> PathBuf {
    mission::binaries::find_or_build().unwrap_or_else(|e| panic!("{e}"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mission-fly-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// Runs `mission fly ARGS` and returns the parsed metrics.json of DIR.
fn fly(bins: &Path, args: &[&str], out: &Path) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_mission"))
        .arg("fly")
        .args(args)
        .arg("--out")
        .arg(out)
        .arg("--no-progress")
        .env("SLUNG_BIN_DIR", bins)
        .output()
        .expect("run mission fly");
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let logs = ["autopilot.log", "sim_bridge.log"]
        .iter()
        .map(|l| {
            let t = std::fs::read_to_string(out.join(l)).unwrap_or_default();
            let tail: Vec<&str> = t.lines().rev().take(15).collect();
            format!(
                "--- {l} (tail)\n{}",
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            )
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(
        o.status.success(),
        "mission fly {args:?} failed:\n{text}\n{logs}"
    );
    let m = std::fs::read_to_string(out.join("metrics.json")).expect("metrics.json");
    serde_json::from_str(&m).expect("metrics.json parses")
}

fn num(v: &serde_json::Value) -> Option<f64> {
    v.as_f64()
}

/// Compares every window's metrics of `sitl` (JSON) with the in-process run's.
fn assert_same_numbers(case: &str, controller: Controller, sitl: &serde_json::Value, dir: &Path) {
    let scn = Scenario::find_and_load(case).unwrap();
    let run = inprocess::run(
        &scn,
        &RunOptions {
            controller: Some(controller),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let inproc = serde_json::to_value(&run.metrics).unwrap();
    let (a, b) = (
        inproc["windows"].as_array().unwrap(),
        sitl["windows"].as_array().unwrap(),
    );
    assert_eq!(a.len(), b.len(), "{case}: window count");
    assert_eq!(sitl["controller"], controller.name());
    let mut report = Vec::new();
    for (wa, wb) in a.iter().zip(b) {
        let w = wa["name"].as_str().unwrap();
        for (key, va) in wa.as_object().unwrap() {
            let vb = &wb[key];
            if matches!(key.as_str(), "name" | "start_s" | "end_s") {
                assert_eq!(va, vb, "{case}/{w}: {key}");
                continue;
            }
            let (x, y) = (num(va), num(vb));
            let (x, y) = match (x, y) {
                (None, None) => continue,
                (Some(x), Some(y)) => (x, y),
                _ => panic!("{case}/{w}: {key}: in-process {va} vs SITL {vb} (one is null)"),
            };
            if key == "td_z_settle_1pct_s" {
                // Not comparable sample for sample: see the module doc. Noise can only
                // delay the last exit from the band, never advance it.
                report.push(format!(
                    "{case}/{w}: {key}: run {x:.3} fly {y:.3} (noise-limited)"
                ));
                assert!(
                    y >= x - 0.05,
                    "{case}/{w}: {key}: SITL settles before the in-process run ({y} < {x})"
                );
                continue;
            }
            let tol = if key.ends_with("_s") && key.contains("settle") {
                0.05
            } else if key == "td_z_final" {
                0.01
            } else {
                0.01 * x.abs().max(y.abs()) + 1e-4
            };
            report.push(format!(
                "{case}/{w}: {key}: run {x:.5} fly {y:.5} (±{tol:.4})"
            ));
            assert!(
                (x - y).abs() <= tol,
                "{case}/{w}: {key}: in-process {x} vs SITL {y} differ by more than {tol}\n{}",
                report.join("\n")
            );
        }
    }
    eprintln!("{}", report.join("\n"));

    // The traces row by row: the same tick times, the truth within float32 effects, TD_z
    // within its quantisation noise.
    let text = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), mission::trace::HEADER);
    let mut n = 0;
    let (mut max_dx, mut max_dsw, mut td_sq, mut td_n) = (0.0f64, 0.0f64, 0.0, 0);
    for (line, r) in lines.zip(&run.trace) {
        let f: Vec<f64> = line
            .split(',')
            .map(|v| v.parse().unwrap_or(f64::NAN))
            .collect();
        assert!(
            (f[0] - r.time_s).abs() < 1e-9,
            "row {n}: t {} vs {}",
            f[0],
            r.time_s
        );
        for i in 0..3 {
            max_dx = max_dx.max((f[1 + i] - r.position_m[i]).abs());
        }
        max_dsw = max_dsw.max((f[8] - r.swing_rad[1]).abs());
        if controller == Controller::Adrc && r.time_s >= 5.0 {
            let d = f[26] - r.total_disturbance_m_s2[2];
            td_sq += d * d;
            td_n += 1;
        }
        n += 1;
    }
    assert!(n + 1 >= run.trace.len(), "{case}: only {n} SITL rows");
    eprintln!("{case}: max |Δposition| {max_dx:.2e} m, max |Δφ_l| {max_dsw:.2e} rad");
    assert!(max_dx < 1e-3, "{case}: positions differ by {max_dx} m");
    assert!(max_dsw < 1e-3, "{case}: swing differs by {max_dsw} rad");
    if td_n > 0 {
        let rms = (td_sq / td_n as f64).sqrt();
        eprintln!("{case}: TD_z RMS difference after 5 s {rms:.4} m/s²");
        assert!(rms < 0.05, "{case}: TD_z differs by {rms} m/s² RMS");
    }
}

#[test]
fn case1_over_mavlink_gives_the_in_process_numbers() {
    // Given case 1 (hover at 10 m, payload released from φ_l = 30°) flown over MAVLink in
    // lockstep, When its metrics are compared with the in-process run's, Then every value
    // agrees within the float32 tolerances above.
    let bins = bin_dir();
    let out = scratch("case1-adrc");
    let m = fly(
        &bins,
        &["case1", "--controller", "adrc", "--speed", "0"],
        &out,
    );
    assert_same_numbers("case1", Controller::Adrc, &m, &out);
    let _ = std::fs::remove_dir_all(&out); // kept for inspection only when a check fails
}

#[test]
fn case2_over_mavlink_gives_the_in_process_numbers() {
    let bins = bin_dir();
    let out = scratch("case2-pbc");
    let m = fly(
        &bins,
        &["case2", "--controller", "pbc", "--speed", "0"],
        &out,
    );
    assert_same_numbers("case2", Controller::Pbc, &m, &out);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_shipped_plan_flies_with_a_readable_tlog_bounded_metrics_and_a_full_report() {
    // Given the square survey plan (takeoff to 15 m, four 20 m legs with 3 s stops, land),
    // When flown from the ground through `mission fly`, Then the tlog parses frame by frame
    // with valid CRCs and holds the vehicle's mission progress, the metrics are within
    // physical bounds, and the report has every plot.
    let bins = bin_dir();
    let out = scratch("square");
    let plan = workspace().join("mission/plans/square_survey.plan");
    let m = fly(&bins, &[plan.to_str().unwrap(), "--speed", "0"], &out);

    // tlog: our reader walks every record; each frame decodes with the mavlink crate.
    let recs = tlog::read_file(&out.join("flight.tlog")).expect("tlog parses");
    assert!(recs.len() > 100, "only {} records", recs.len());
    let mut ids = std::collections::BTreeSet::new();
    let mut reached = std::collections::BTreeSet::new();
    let mut prev = 0;
    for r in &recs {
        assert!(r.time_usec >= prev, "timestamps go back");
        prev = r.time_usec;
        let f = &r.frame;
        let (hdr, id) = if f[0] == 0xFD {
            (10, u32::from_le_bytes([f[7], f[8], f[9], 0]))
        } else {
            (6, u32::from(f[5]))
        };
        let len = usize::from(f[1]);
        use mavlink::Message;
        let crc = mavlink::calculate_crc(
            &f[1..hdr + len],
            mavlink::dialects::common::MavMessage::extra_crc(id),
        );
        assert_eq!(crc, u16::from_le_bytes([f[hdr + len], f[hdr + len + 1]]));
        ids.insert(id);
        if id == 46 {
            // MAVLink 2 drops trailing zero bytes of the payload.
            let b = |i: usize| if i < len { f[hdr + i] } else { 0 };
            reached.insert(u16::from_le_bytes([b(0), b(1)]));
        }
    }
    for (id, name) in [
        (0, "HEARTBEAT"),
        (245, "EXTENDED_SYS_STATE"),
        (250, "DEBUG_VECT"),
        (251, "NAMED_VALUE_FLOAT"),
    ] {
        assert!(ids.contains(&id), "no {name} in the tlog ({ids:?})");
    }
    // Takeoff, five waypoints and land: every item before the landing reports reached
    // (the landing ends with the vehicle landed and disarmed, which `mission fly` waited for).
    for seq in 0..6u16 {
        assert!(
            reached.contains(&seq),
            "item {seq} not reached: {reached:?}"
        );
    }

    // Metrics over the airborne part (payload lifted): a 15 m survey with a 1 m cable at
    // mission speeds swings a few degrees and tilts the vehicle moderately.
    let windows = m["windows"].as_array().unwrap();
    let w = windows
        .iter()
        .find(|w| w["name"] == "airborne")
        .expect("an airborne window");
    let (t0, t1) = (w["start_s"].as_f64().unwrap(), w["end_s"].as_f64().unwrap());
    assert!(t1 - t0 > 30.0, "airborne only {t0}..{t1} s");
    let swing_pk = w["swing_peak_deg"].as_f64().expect("swing peak");
    assert!((0.0..25.0).contains(&swing_pk), "swing peak {swing_pk}°");
    let z_pk = w["z_peak_err_m"].as_f64().expect("z peak");
    // The peak is where the landing's setpoint steps to the ground: the 15 m flight height
    // plus the estimate's vertical error (`mission fly` defaults to `gps`: the receiver's
    // vertical Gauss–Markov error σ 0.8 m, sim_bridge/config/sensing/gps.toml; 3σ).
    assert!(z_pk <= 15.0 + 3.0 * 0.8, "z error {z_pk} m");
    let pitch = w["pitch_peak_deg"].as_f64().expect("pitch peak");
    assert!(pitch < 35.0, "pitch {pitch}°");
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let last: Vec<f64> = trace
        .lines()
        .last()
        .unwrap()
        .split(',')
        .take(4)
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(last[3].abs() < 0.3, "ends at z = {} m", last[3]);
    assert!(
        last[1].hypot(last[2]) < 2.0,
        "ends {} m from home",
        last[1].hypot(last[2])
    );

    // Report: every plot, drawn.
    let html = std::fs::read_to_string(out.join("report.html")).expect("report.html");
    for id in mission::report::plots::expected_ids(1) {
        assert!(
            html.contains(&format!("<svg id=\"plot-{id}\"")),
            "plot {id}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
