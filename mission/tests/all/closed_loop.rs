//! Closed-loop acceptance checks of issue 3 (in-process, not timed): Case 1 and Case 2 fly
//! and settle with both controllers on both models, ADRC's z total disturbance converges to
//! −g in hover, ADRC settles the swing faster than PBC at 1 kHz, in-plane full and
//! longitudinal runs agree, and the paper's printed x-observer input and a forward-Euler ESO
//! at 250 Hz diverge.

use mission::inprocess::{self, RunOptions, RunOutput};
use mission::metrics::swing_angle_rad;
use mission::scenario::{Controller, Model, Scenario};
use mission::trace::TraceRow;

fn scenario(name: &str) -> Scenario {
    Scenario::find_and_load(name).unwrap_or_else(|e| panic!("{e}"))
}

fn fly(scn: &Scenario, controller: Controller, model: Model, rate_hz: f64) -> RunOutput {
    let opt = RunOptions {
        controller: Some(controller),
        model: Some(model),
        rate_hz: Some(rate_hz),
        ..Default::default()
    };
    inprocess::run(scn, &opt).unwrap_or_else(|e| panic!("{e}"))
}

/// Largest swing angle (deg) and position error (m, 3-D) in [from, to).
fn worst_in(rows: &[TraceRow], from: f64, to: f64) -> (f64, f64) {
    let mut swing: f64 = 0.0;
    let mut err: f64 = 0.0;
    for r in rows.iter().filter(|r| r.time_s >= from && r.time_s < to) {
        swing = swing.max(swing_angle_rad(r.swing_rad[0], r.swing_rad[1]).to_degrees());
        let e: f64 = (0..3)
            .map(|i| (r.position_m[i] - r.setpoint_m[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        err = err.max(e);
    }
    (swing, err)
}

/// Every window settles: in its last 10 s the swing stays below 2° and the position error
/// below 10 cm.
fn assert_settles(case: &str, controller: Controller) {
    let scn = scenario(case);
    for model in [Model::Full, Model::Longitudinal] {
        let o = fly(&scn, controller, model, 250.0);
        assert_eq!(
            o.stopped_at_s, None,
            "{case} {controller:?} {model:?} stopped"
        );
        assert_eq!(o.trace.len() as u64, o.spec.ticks);
        for w in &scn.windows {
            let (swing, err) = worst_in(&o.trace, w.end_s - 10.0, w.end_s);
            assert!(
                swing < 2.0 && err < 0.10,
                "{case} {controller:?} {model:?} window {}: last 10 s max swing {swing:.3}° \
                 (< 2), max position error {err:.4} m (< 0.10)",
                w.name
            );
        }
    }
}

#[test]
fn case1_settles_with_adrc_on_both_models() {
    assert_settles("case1", Controller::Adrc);
}

#[test]
fn case1_settles_with_pbc_on_both_models() {
    assert_settles("case1", Controller::Pbc);
}

#[test]
fn case2_settles_with_adrc_on_both_models() {
    assert_settles("case2", Controller::Adrc);
}

#[test]
fn case2_settles_with_pbc_on_both_models() {
    assert_settles("case2", Controller::Pbc);
}

#[test]
fn adrc_total_disturbance_converges_to_minus_g_in_hover() {
    // Given Case 1 with ADRC, When the swing has died out, Then TD_z → −9.81 ± 0.02 m/s²
    // (ERRATA 3.2.1) and TD_x → 0, on both models.
    let scn = scenario("case1");
    for model in [Model::Full, Model::Longitudinal] {
        let o = fly(&scn, Controller::Adrc, model, 250.0);
        let w = &o.metrics.windows[0];
        let td_z = w.td_z_final.expect("td_z_final");
        assert!((td_z + 9.81).abs() <= 0.02, "{model:?}: TD_z final {td_z}");
        let tail: Vec<f64> = o
            .trace
            .iter()
            .filter(|r| r.time_s >= w.end_s - 5.0)
            .map(|r| r.total_disturbance_m_s2[0])
            .collect();
        let td_x = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!(td_x.abs() <= 0.02, "{model:?}: TD_x final {td_x}");
    }
}

#[test]
fn adrc_settles_the_swing_faster_than_pbc_at_1khz() {
    // Given the default choices at 1 kHz control, When both controllers fly each case,
    // Then ADRC's swing angle settles below 2° sooner than PBC's in every window.
    for case in ["case1", "case2"] {
        let scn = scenario(case);
        for model in [Model::Full, Model::Longitudinal] {
            let adrc = fly(&scn, Controller::Adrc, model, 1000.0);
            let pbc = fly(&scn, Controller::Pbc, model, 1000.0);
            for (a, p) in adrc.metrics.windows.iter().zip(&pbc.metrics.windows) {
                let ta = a.swing_settle_2deg_s.expect("ADRC settles");
                let tp = p.swing_settle_2deg_s.expect("PBC settles");
                assert!(
                    ta < tp,
                    "{case} {model:?} window {}: ADRC swing settles in {ta:.3} s, PBC in {tp:.3} s",
                    a.name
                );
            }
        }
    }
}

#[test]
fn in_plane_full_and_longitudinal_runs_agree() {
    // Given an in-plane scenario (y = θ_l = φ = ψ = 0 initially, x–z setpoints), When flown on
    // both models, Then x, z, φ_l, θ agree to 1e-6 at every tick (ERRATA: the x–z plane is an
    // invariant manifold of the full model).
    for case in ["case1", "case2"] {
        let scn = scenario(case);
        for controller in [Controller::Adrc, Controller::Pbc] {
            let full = fly(&scn, controller, Model::Full, 250.0);
            let lon = fly(&scn, controller, Model::Longitudinal, 250.0);
            assert_eq!(full.trace.len(), lon.trace.len());
            let mut worst: f64 = 0.0;
            let mut at = 0.0;
            for (a, b) in full.trace.iter().zip(&lon.trace) {
                let d = [
                    a.position_m[0] - b.position_m[0],
                    a.position_m[2] - b.position_m[2],
                    a.swing_rad[1] - b.swing_rad[1],
                    a.euler_rad[1] - b.euler_rad[1],
                ]
                .iter()
                .fold(0.0_f64, |m, v| m.max(v.abs()));
                if d > worst {
                    worst = d;
                    at = a.time_s;
                }
                // The full model stays in the plane.
                assert!(a.position_m[1].abs() < 1e-9 && a.swing_rad[0].abs() < 1e-9);
            }
            assert!(
                worst < 1e-6,
                "{case} {controller:?}: full vs longitudinal differ by {worst:e} at t = {at} s"
            );
        }
    }
}

/// The commanded-tilt limit the outer loops saturate at (ATT_TILT_MAX), rad.
fn tilt_limit(scn: &Scenario) -> f64 {
    let mut reg = autopilot::params::ParamRegistry::new();
    for (k, v) in &scn.params {
        reg.set(k, *v).unwrap();
    }
    reg.value("ATT_TILT_MAX").unwrap()
}

/// Runaway test for a loop that is unstable but held by the actuator limits: the commanded
/// pitch θ_d is driven to the tilt limit within the first second and is still hitting it in
/// the run's last 10 s (a stable loop would have decayed; Case 1's default loop peaks at
/// about 0.18 rad). Returns (diverged, evidence).
fn runs_away(o: &RunOutput, limit: f64) -> (bool, String) {
    if let Some(t) = o.stopped_at_s {
        return (true, format!("plant stopped at {t} s"));
    }
    let end = o.trace.last().map_or(0.0, |r| r.time_s);
    let at_limit = |r: &&TraceRow| r.attitude_sp_rad[1].abs() >= 0.99 * limit;
    let first = o.trace.iter().find(at_limit).map(|r| r.time_s);
    let late = o
        .trace
        .iter()
        .filter(|r| r.time_s >= end - 10.0)
        .filter(at_limit)
        .count();
    let why = format!(
        "θ_d first at the tilt limit {limit:.4} rad at {first:?} s; {late} ticks at the limit in the last 10 s"
    );
    (first.is_some_and(|t| t < 1.0) && late > 0, why)
}

/// A settled run: θ_d stays well inside the tilt limit and the pitch has decayed (RMS over
/// the last 10 s below 0.01°).
fn settles_inside_limits(o: &RunOutput, limit: f64) -> (bool, String) {
    let end = o.trace.last().map_or(0.0, |r| r.time_s);
    let peak = o
        .trace
        .iter()
        .fold(0.0_f64, |m, r| m.max(r.attitude_sp_rad[1].abs()));
    let tail: Vec<f64> = o
        .trace
        .iter()
        .filter(|r| r.time_s >= end - 10.0)
        .map(|r| r.euler_rad[1].to_degrees())
        .collect();
    let rms = (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt();
    (
        o.stopped_at_s.is_none() && peak < 0.5 * limit && rms < 0.01,
        format!("max |θ_d| {peak:.4} rad (limit {limit:.4}), pitch RMS last 10 s {rms:.2e}°"),
    )
}

fn with_params(name: &str, params: &[(&str, f64)]) -> Scenario {
    let mut scn = scenario(name);
    for (k, v) in params {
        scn.params.push((k.to_string(), *v));
    }
    scn
}

#[test]
fn printed_x_observer_input_diverges() {
    // Given Case 1 with ADRC, When the x ESO is fed the printed g·θ_d (ADRC_X_INPUT = 1),
    // Then θ_d runs away to the tilt limit at once and keeps hitting it to the end (the
    // loop is unstable, bounded only by the limit: a sustained limit cycle), at 250 Hz and
    // 1 kHz; with the measured pitch (default) the loop settles well inside the limits.
    let scn = scenario("case1");
    let limit = tilt_limit(&scn);
    for rate in [250.0, 1000.0] {
        let good = fly(&scn, Controller::Adrc, Model::Full, rate);
        let (ok, why) = settles_inside_limits(&good, limit);
        assert!(ok, "default ADRC at {rate} Hz: {why}");
        let bad_scn = with_params("case1", &[("ADRC_X_INPUT", 1.0)]);
        let bad = fly(&bad_scn, Controller::Adrc, Model::Full, rate);
        let (d, why) = runs_away(&bad, tilt_limit(&bad_scn));
        assert!(d, "ADRC_X_INPUT = 1 at {rate} Hz did not diverge: {why}");
    }
}

#[test]
fn forward_euler_eso_diverges_at_250hz() {
    // Given Case 1 with ADRC at 250 Hz, When the ESO is discretised by forward Euler
    // (ESO_METHOD = 2), Then the loop diverges (θ_d runs to the tilt limit, the observer's
    // estimates blow up); at 1 kHz Euler is stable (ERRATA: above ≈ 954 Hz).
    let scn = with_params("case1", &[("ESO_METHOD", 2.0)]);
    let limit = tilt_limit(&scn);
    let bad = fly(&scn, Controller::Adrc, Model::Full, 250.0);
    let (d, why) = runs_away(&bad, limit);
    assert!(d, "forward-Euler ESO at 250 Hz did not diverge: {why}");
    let td_peak = bad
        .trace
        .iter()
        .fold(0.0_f64, |m, r| m.max(r.total_disturbance_m_s2[2].abs()));
    assert!(td_peak > 1e3, "TD_z peak only {td_peak}");
    let ok = fly(&scn, Controller::Adrc, Model::Full, 1000.0);
    let (s, why) = settles_inside_limits(&ok, limit);
    assert!(s, "forward-Euler ESO at 1 kHz: {why}");
}

#[test]
fn runs_are_deterministic() {
    // Same scenario and options → bit-identical traces (noise on, to include the streams).
    let scn = scenario("case1");
    let opt = RunOptions {
        rate_hz: Some(250.0),
        noise: Some(true),
        duration_s: Some(5.0),
        ..Default::default()
    };
    let a = inprocess::run(&scn, &opt).unwrap();
    let b = inprocess::run(&scn, &opt).unwrap();
    assert_eq!(a.trace.len(), 1250);
    for (x, y) in a.trace.iter().zip(&b.trace) {
        assert_eq!(format!("{x:?}"), format!("{y:?}"));
    }
}

#[test]
fn control_rate_must_divide_the_physics_rate() {
    let scn = scenario("case1");
    let opt = RunOptions {
        rate_hz: Some(300.0),
        ..Default::default()
    };
    let e = inprocess::run(&scn, &opt).unwrap_err().to_string();
    assert!(
        e.contains("not an integer multiple") && e.contains("300"),
        "{e}"
    );
    // A rate outside SCHED_RATE_HZ's range is refused by the parameter registry.
    for bad in [0.0, -250.0, f64::NAN, 250.5] {
        let opt = RunOptions {
            rate_hz: Some(bad),
            ..Default::default()
        };
        let e = inprocess::run(&scn, &opt).unwrap_err().to_string();
        assert!(e.contains("SCHED_RATE_HZ"), "{bad}: {e}");
    }
    // 500 Hz divides 1 kHz: 2 substeps.
    let opt = RunOptions {
        rate_hz: Some(500.0),
        duration_s: Some(0.1),
        ..Default::default()
    };
    let o = inprocess::run(&scn, &opt).unwrap();
    assert_eq!(o.spec.substeps, 2);
    assert_eq!(o.trace.len(), 50);
}
