//! The HTML report: from run directories (trace.csv written by `mission::trace`, metrics.json
//! from `mission::metrics`, params.json) to one self-contained page with every plot, the
//! metrics table and the parameters; broken inputs give errors.

use std::path::{Path, PathBuf};

use mission::metrics::{self, MetricOptions, RunLabel, Window};
use mission::report::{self, plots, ReportError, RunData, MAX_POINTS};
use mission::trace::{self, TraceRow};

const G: f64 = 9.81;

/// A synthetic but physically shaped run: a 2 m step in x at 5 s, a damped payload swing
/// excited by it, pitch following the swing, TD_z settling at −g, hover thrust m·g/4.
fn synthetic_rows(damping: f64, seconds: f64) -> Vec<TraceRow> {
    let dt = 0.004;
    let n = (seconds / dt) as usize;
    let wn = (G / 1.0f64).sqrt(); // 1 m cable
    (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            let ts = (t - 5.0).max(0.0);
            let step = if t >= 5.0 { 2.0 } else { 0.0 };
            let x = if t >= 5.0 {
                let a = 1.2 * (0.5 + damping);
                2.0 * (1.0 - (-a * ts).exp() * (1.0 + a * ts))
            } else {
                0.0
            };
            let env = if t >= 5.0 { (-damping * ts).exp() } else { 0.0 };
            let phi = 0.15 * env * (wn * ts).sin();
            let phi_rate = 0.15 * env * (wn * (wn * ts).cos() - damping * (wn * ts).sin());
            let theta = 0.02 * env * (wn * ts).cos();
            let pitch = -0.5 * phi;
            let hover = 1.8 * G / 4.0;
            TraceRow {
                time_s: t,
                position_m: [x, 0.0, 10.0],
                setpoint_m: [step, 0.0, 10.0],
                swing_rad: [theta, phi],
                swing_est_rad: [theta, phi],
                swing_rate_rad_s: [0.0, phi_rate],
                swing_rate_est_rad_s: [
                    if t < 0.01 { f64::NAN } else { 0.0 },
                    phi_rate * 1.05 + 0.01 * (37.0 * t).sin(),
                ],
                euler_rad: [0.0, pitch, 0.0],
                attitude_sp_rad: [0.0, 1.2 * pitch, 0.0],
                total_disturbance_m_s2: [3.0 * phi, 0.0, -G + 2.0 * env * (wn * ts).cos()],
                thrust_n: 4.0 * hover,
                torque_nm: [0.0, 0.01 * phi, 0.0],
                rotor_thrust_n: [hover + phi, hover - phi, hover + phi, hover - phi],
                tension_n: 0.8 * G,
                taut: true,
                saturated: false,
                // Body rates, and columns added to the trace later, are 0.
                ..TraceRow::default()
            }
        })
        .collect()
}

fn write_run(dir: &Path, controller: &str, damping: f64) {
    std::fs::create_dir_all(dir).unwrap();
    let rows = synthetic_rows(damping, 30.0);
    trace::write_csv_file(&dir.join("trace.csv"), &rows).unwrap();
    let windows = [
        Window {
            name: "all".into(),
            start_s: 0.0,
            end_s: 30.0,
        },
        Window {
            name: "step".into(),
            start_s: 5.0,
            end_s: 30.0,
        },
    ];
    let label = RunLabel {
        scenario: "synthetic".into(),
        controller: controller.into(),
        model: "full".into(),
        rate_hz: 250.0,
    };
    let m = metrics::compute(
        &rows,
        &windows,
        &label,
        &MetricOptions {
            include_td: controller == "adrc",
            gravity_m_s2: G,
        },
    );
    std::fs::write(
        dir.join("metrics.json"),
        serde_json::to_string_pretty(&m).unwrap(),
    )
    .unwrap();
    std::fs::write(
        dir.join("params.json"),
        format!(r#"{{"CTRL_MODE": "{controller}", "ADRC_WC": 4.0, "SCHED_RATE_HZ": 250}}"#),
    )
    .unwrap();
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("report-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn count(hay: &str, needle: &str) -> usize {
    hay.matches(needle).count()
}

#[test]
fn comparison_report_has_every_plot_table_and_label() {
    // Given two run directories as `mission run`/`fly` leave them
    let root = tmp("compare");
    write_run(&root.join("adrc"), "adrc", 0.8);
    write_run(&root.join("pbc"), "pbc", 0.3);
    let runs = vec![
        RunData::load(&root.join("adrc")).unwrap(),
        RunData::load(&root.join("pbc")).unwrap(),
    ];
    assert_eq!(runs[0].label, "adrc");
    assert_eq!(runs[0].trace.rows(), 7500);

    // When the comparison report is written
    let out = root.join("report.html");
    report::write_comparison(&runs, &out).unwrap();
    let html = std::fs::read_to_string(&out).unwrap();

    // Then it is one self-contained page ...
    assert!(html.starts_with("<!DOCTYPE html>"));
    for external in ["<script", "src=\"http", "href=\"http", "@import", "url("] {
        assert!(!html.contains(external), "external resource: {external}");
    }
    // ... with one <svg> per expected plot id, none a placeholder
    let ids = plots::expected_ids(2);
    assert_eq!(count(&html, "<svg"), ids.len());
    for id in &ids {
        assert_eq!(
            count(&html, &format!("<svg id=\"plot-{id}\"")),
            1,
            "plot {id}"
        );
        assert!(
            html.contains(&format!("<figure id=\"fig-{id}\"")),
            "figure {id}"
        );
    }
    for id in [
        "x_position",
        "altitude",
        "swing_angle",
        "pitch",
        "eso_td_x",
        "eso_td_z",
        "cdkf_phi_rate",
        "rotor_thrusts_0",
        "rotor_thrusts_1",
    ] {
        assert!(ids.iter().any(|i| i == id), "{id} not expected");
    }
    assert!(!html.contains("no data"), "a plot had no data");
    assert!(
        !html.contains("missing column"),
        "the report misses trace columns"
    );
    // ... the legends name both runs, axes are labelled
    assert!(html.contains("\nadrc: x\n") && html.contains("\npbc: x\n"));
    assert!(
        html.contains("\nx setpoint\n") && !html.contains("adrc: x setpoint"),
        "a setpoint both runs share is drawn once"
    );
    assert!(html.contains("time (s)") && html.contains("TD_z (m/s²)"));
    // ... the metrics table shows every window, both runs, and PBC's null TD as "—"
    assert!(html.contains("id=\"metrics-table\""));
    assert!(html.contains("<th>adrc</th><th>pbc</th>"));
    for row in [
        "all · swing_peak_deg",
        "step · swing_settle_2deg_s",
        "step · td_z_final",
    ] {
        assert!(
            html.contains(&format!("<td>{row}</td>")),
            "metrics row {row}"
        );
    }
    // Rows keep metrics.json's field order (settle times before the peak), not alphabetical
    let pos = |row: &str| html.find(&format!("<td>{row}</td>")).unwrap();
    assert!(pos("all · swing_settle_2deg_s") < pos("all · swing_peak_deg"));
    assert!(pos("controller") < pos("all · swing_settle_2deg_s"));
    let td_row = html
        .lines()
        .find(|l| l.starts_with("<tr><td>step · td_z_final</td>"))
        .unwrap();
    assert!(
        td_row.ends_with("<td>—</td></tr>"),
        "PBC has no TD_z: {td_row}"
    );
    assert!(
        !td_row.contains("<td>—</td><td>—</td>"),
        "ADRC has TD_z: {td_row}"
    );
    // ... and the parameters of both runs
    assert!(html.contains("id=\"params-table\""));
    assert!(html.contains("<tr><td>CTRL_MODE</td><td>adrc</td><td>pbc</td></tr>"));

    // And long traces were decimated: no plot path has more than MAX_POINTS points
    for seg in html.split("<polyline").skip(1) {
        let pts = seg
            .split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        assert!(pts.split_whitespace().count() <= MAX_POINTS);
    }
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn single_run_report_colours_lines_and_checks_the_swing_angle() {
    let root = tmp("single");
    write_run(&root.join("run1"), "adrc", 0.5);
    let run = RunData::load(&root.join("run1")).unwrap();
    let out = root.join("report.html");
    report::write_report(&run, &out).unwrap();
    let html = std::fs::read_to_string(&out).unwrap();
    assert_eq!(count(&html, "<svg"), plots::expected_ids(1).len());
    // Single run: legends without the run prefix
    assert!(html.contains("\nx setpoint\n") && !html.contains("run1: x setpoint"));
    assert!(html.contains("run1"));
    // The swing peak in the table (metrics.rs, degrees) is the trace's largest cable angle
    let want = synthetic_rows(0.5, 30.0)
        .iter()
        .map(|r| {
            (r.swing_rad[0].cos() * r.swing_rad[1].cos())
                .acos()
                .to_degrees()
        })
        .fold(0.0, f64::max);
    let row = html
        .lines()
        .find(|l| l.starts_with("<tr><td>all · swing_peak_deg</td>"))
        .unwrap();
    let v: f64 = row
        .trim_start_matches("<tr><td>all · swing_peak_deg</td><td>")
        .trim_end_matches("</td></tr>")
        .parse()
        .unwrap();
    assert!(
        want > 5.0 && (v - want).abs() < 0.01,
        "table {v} vs trace {want}"
    );
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn missing_columns_are_reported_not_fatal() {
    // Given a trace with only time and x
    let csv = "time_s,x_m,x_sp_m\n0,0,1\n0.1,0.5,1\n0.2,0.9,1\n";
    let run = RunData::from_texts("partial", csv, "{\"windows\": []}", None).unwrap();
    let html = report::render_html(&[run]).unwrap();
    // Then every plot is still present, x is drawn, the others say what is missing
    assert_eq!(count(&html, "<svg"), plots::expected_ids(1).len());
    assert!(
        html.contains("missing columns td_x_m_s2") || html.contains("missing column td_x_m_s2")
    );
    assert!(html.contains("no data"));
    assert!(html.contains("No parameters recorded"));
}

#[test]
fn broken_inputs_are_errors() {
    let root = tmp("broken");
    // Missing directory / files
    assert!(matches!(
        RunData::load(&root.join("nope")),
        Err(ReportError::Io { .. })
    ));
    let d = root.join("bad_row");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("metrics.json"), "{}").unwrap();
    // trace.csv missing
    assert!(matches!(RunData::load(&d), Err(ReportError::Io { .. })));
    // A short row names file and line
    std::fs::write(d.join("trace.csv"), "time_s,x_m\n0,1\n0.1\n").unwrap();
    let e = RunData::load(&d).unwrap_err().to_string();
    assert!(e.contains("trace.csv") && e.contains("line 3"), "{e}");
    // A non-numeric field
    std::fs::write(d.join("trace.csv"), "time_s,x_m\n0,abc\n").unwrap();
    let e = RunData::load(&d).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("`x_m`"), "{e}");
    // No time column
    std::fs::write(d.join("trace.csv"), "x_m\n1\n").unwrap();
    let e = RunData::load(&d).unwrap_err();
    assert!(matches!(e, ReportError::MissingColumn { .. }), "{e}");
    // Empty CSV
    std::fs::write(d.join("trace.csv"), "").unwrap();
    assert!(matches!(RunData::load(&d), Err(ReportError::Csv { .. })));
    // Broken metrics.json
    std::fs::write(d.join("trace.csv"), "time_s\n0\n").unwrap();
    std::fs::write(d.join("metrics.json"), "{\"windows\": [").unwrap();
    let e = RunData::load(&d).unwrap_err().to_string();
    assert!(e.contains("metrics.json"), "{e}");
    // Broken params.json
    std::fs::write(d.join("metrics.json"), "{}").unwrap();
    std::fs::write(d.join("params.json"), "17").unwrap();
    let e = RunData::load(&d).unwrap_err().to_string();
    assert!(e.contains("params.json"), "{e}");
    // No runs at all
    assert!(matches!(
        report::render_html(&[]),
        Err(ReportError::Input(_))
    ));
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn different_setpoints_are_drawn_per_run() {
    let a = RunData::from_texts("a", "time_s,x_m,x_sp_m\n0,0,1\n1,1,1\n", "{}", None).unwrap();
    let b = RunData::from_texts("b", "time_s,x_m,x_sp_m\n0,0,2\n1,2,2\n", "{}", None).unwrap();
    let html = report::render_html(&[a, b]).unwrap();
    assert!(html.contains("\na: x setpoint\n") && html.contains("\nb: x setpoint\n"));
}

#[test]
fn plots_can_be_written_as_standalone_svg_files() {
    let root = tmp("svgs");
    write_run(&root.join("adrc"), "adrc", 0.8);
    let run = RunData::load(&root.join("adrc")).unwrap();
    let paths = report::write_svg_files(&[run], &root).unwrap();
    assert_eq!(paths.len(), plots::expected_ids(1).len());
    let svg = std::fs::read_to_string(root.join("x_position.svg")).unwrap();
    assert!(
        svg.starts_with("<svg id=\"plot-x_position\"")
            && svg.contains("xmlns=\"http://www.w3.org/2000/svg\"")
    );
    assert!(svg.trim_end().ends_with("</svg>"));
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn labels_are_html_escaped() {
    let run = RunData::from_texts(
        "<b>&run</b>",
        "time_s,x_m\n0,1\n1,2\n",
        "{\"note\": \"<i>\"}",
        None,
    )
    .unwrap();
    let html = report::render_html(&[run]).unwrap();
    assert!(html.contains("&lt;b&gt;&amp;run&lt;/b&gt;") && !html.contains("<b>&run</b>"));
    assert!(html.contains("&lt;i&gt;"));
}

#[test]
fn a_run_that_flew_an_estimate_gets_its_columns_and_the_estimation_plots() {
    // Given a run whose estimate is the truth offset by 0.2 m in x and 1° in yaw
    let mut rows = synthetic_rows(0.8, 20.0);
    for r in &mut rows {
        let mut p = r.position_m;
        p[0] += 0.2;
        let mut e = r.euler_rad;
        e[2] += 1f64.to_radians();
        r.estimate = Some(trace::EstimateRow {
            position_m: p,
            euler_rad: e,
            flags: 1,
            ..Default::default()
        });
    }
    let mut csv = Vec::new();
    trace::write_csv(&mut csv, &rows).unwrap();
    let csv = String::from_utf8(csv).unwrap();
    // Then the trace keeps the truth's columns and appends the estimate's, every line alike
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with(trace::HEADER) && header.ends_with(trace::ESTIMATE_HEADER));
    let columns = header.split(',').count();
    assert!(csv.lines().all(|l| l.split(',').count() == columns));
    // And the report draws estimate vs truth and the errors (x error 0.2 m, yaw error 1°)
    let run = RunData::from_texts("ekf", &csv, "{\"windows\": []}", None).unwrap();
    let x_err: Vec<f64> = run
        .trace
        .column("est_x_m")
        .unwrap()
        .iter()
        .zip(run.trace.column("x_m").unwrap())
        .map(|(e, t)| e - t)
        .collect();
    assert!(x_err.iter().all(|d| (d - 0.2).abs() < 1e-9));
    let html = report::render_html(std::slice::from_ref(&run)).unwrap();
    for id in [
        "est_position_0",
        "est_attitude_0",
        "est_error_position_0",
        "est_error_velocity_0",
        "est_error_attitude_0",
    ] {
        assert!(html.contains(&format!("id=\"plot-{id}\"")), "{id}");
    }
    // A run without an estimate has none of them
    let plain =
        RunData::from_texts("ideal", "time_s,x_m,x_sp_m\n0,0,1\n1,1,1\n", "{}", None).unwrap();
    assert!(!report::render_html(&[plain]).unwrap().contains("plot-est_"));
}
