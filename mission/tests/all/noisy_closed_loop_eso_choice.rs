//! The measured reasons for the ESO structure on a state estimate (issue 9 part 4): ADRC
//! flown in-process on Case 1 and Case 2 (full model, 250 Hz) with estimate errors injected
//! between the truth and the flight control (`noisy_closed_loop_support`), for each
//! observer structure and bandwidth.
//!
//! Figures per run: TD_x RMS (m/s², hover 20–60 s of Case 1: the "disturbance" the noise
//! makes), commanded-tilt RMS (deg, same interval: actuator activity), swing settle below 2°
//! (s, Case 1; Case 2 cruise / stop), truth position RMS about the setpoint (m, 3-D, Case 1
//! hover, the estimator's mean error over the interval removed).
//!
//! The suite test checks the claims the choice rests on with a few runs; the full table
//! (`eso_choice_table`, ignored: ~70 runs) is regenerated with
//! `cargo test -p mission --profile ci --test all noisy_closed_loop_eso_choice:: -- --ignored --nocapture`.

use crate::noisy_closed_loop_support;

use mission::scenario::{Controller, Scenario};
use noisy_closed_loop_support::{fly, hover_figures, EstimateError, RunSpec};

/// One row of the table.
#[derive(Debug, Clone, Copy)]
struct Row {
    td_x_rms: f64,
    tilt_cmd_rms_deg: f64,
    case1_settle_s: Option<f64>,
    case2_settle_s: Option<[Option<f64>; 2]>,
    position_rms_m: f64,
}

/// An observer configuration (parameter overrides on an estimated state).
#[derive(Debug, Clone, Copy)]
struct Structure {
    name: &'static str,
    mode: f64,
    omega: f64,
    td_lpf_hz: f64,
}

const fn structure(name: &'static str, mode: f64, omega: f64, td_lpf_hz: f64) -> Structure {
    Structure {
        name,
        mode,
        omega,
        td_lpf_hz,
    }
}

const FULL_1000: Structure = structure("full (paper)", 1.0, 1000.0, 0.0);
const FULL_100: Structure = structure("full", 1.0, 100.0, 0.0);
const FULL_30: Structure = structure("full", 1.0, 30.0, 0.0);
const REDUCED_50: Structure = structure("reduced", 2.0, 50.0, 0.0);
const REDUCED_20: Structure = structure("reduced (default)", 2.0, 20.0, 0.0);
const REDUCED_10: Structure = structure("reduced", 2.0, 10.0, 0.0);
const REDUCED_20_LPF: Structure = structure("reduced + TD LPF 5 Hz", 2.0, 20.0, 5.0);

fn noises() -> [(&'static str, EstimateError); 5] {
    [
        ("none", EstimateError::none()),
        ("mocap 1 mm, 0.5°", EstimateError::mocap(0.001, 0.5)),
        ("mocap 5 mm, 0.5°", EstimateError::mocap(0.005, 0.5)),
        ("gps-like, v 0.05", EstimateError::gps(5.0, 0.05, 0.5)),
        ("gps-like, v 0.1", EstimateError::gps(5.0, 0.1, 0.5)),
    ]
}

fn scenario(name: &str) -> Scenario {
    Scenario::find_and_load(name).unwrap_or_else(|e| panic!("{e}"))
}

/// Flies Case 1 (and Case 2 if `case2`) with `s` on an estimate with `error`.
fn row(s: Structure, error: EstimateError, case1_s: f64, case2: bool) -> Row {
    let params = vec![
        ("ESO_MODE", s.mode),
        ("ESO_OMEGA_XY", s.omega),
        ("ESO_OMEGA_Z", s.omega),
        ("ESO_TD_LPF", s.td_lpf_hz),
    ];
    let c1 = scenario("case1");
    let mut spec = RunSpec::new(&c1, Controller::Adrc, error);
    spec.params = params.clone();
    spec.duration_s = Some(case1_s);
    let r1 = fly(&spec);
    // hover: from 20 s (the released swing has settled) or the second half of a short run
    let h = hover_figures(&r1, (case1_s / 2.0).min(20.0), case1_s, 9.81);
    let settle = |r: &noisy_closed_loop_support::NoisyRun, i: usize| {
        r.metrics.windows.get(i).and_then(|w| w.swing_settle_2deg_s)
    };
    let case2_settle_s = case2.then(|| {
        let c2 = scenario("case2");
        let mut spec = RunSpec::new(&c2, Controller::Adrc, error);
        spec.params = params;
        let r2 = fly(&spec);
        [settle(&r2, 0), settle(&r2, 1)]
    });
    Row {
        td_x_rms: h.td_x_rms,
        tilt_cmd_rms_deg: h.tilt_cmd_rms_deg,
        case1_settle_s: if case1_s >= 60.0 {
            settle(&r1, 0)
        } else {
            // a shortened run has no complete window; settle over the run itself
            settle_in(&r1)
        },
        case2_settle_s,
        position_rms_m: h.position_rms_unbiased_m,
    }
}

/// Swing settle below 2° over the whole trace of a run (for shortened runs).
fn settle_in(r: &noisy_closed_loop_support::NoisyRun) -> Option<f64> {
    let t: Vec<f64> = r.trace.iter().map(|r| r.time_s).collect();
    let v: Vec<f64> = r
        .trace
        .iter()
        .map(|r| mission::metrics::swing_angle_rad(r.swing_rad[0], r.swing_rad[1]).to_degrees())
        .collect();
    mission::metrics::settle_time(&t, &v, 2.0, 0.0)
}

/// The ideal (exact state, paper observer) swing settle times: Case 1, Case 2 windows.
fn ideal_settle() -> (f64, [f64; 2]) {
    let c1 = scenario("case1");
    let c2 = scenario("case2");
    let mut s1 = RunSpec::new(&c1, Controller::Adrc, EstimateError::none());
    s1.exact_source = true;
    let mut s2 = RunSpec::new(&c2, Controller::Adrc, EstimateError::none());
    s2.exact_source = true;
    let r1 = fly(&s1);
    let r2 = fly(&s2);
    let w = |r: &noisy_closed_loop_support::NoisyRun, i: usize| {
        r.metrics.windows[i]
            .swing_settle_2deg_s
            .expect("ideal settles")
    };
    (w(&r1, 0), [w(&r2, 0), w(&r2, 1)])
}

#[test]
fn the_paper_eso_cannot_fly_on_mocap_noise_and_the_reduced_eso_beats_a_slow_full_one() {
    let (ideal1, _) = ideal_settle();
    let bound = 1.3 * ideal1;
    // Given 1 mm of position noise, When the paper's observer (full, Ω = 1000) flies
    // Case 1, Then the swing never settles and the vehicle is lost
    let paper = row(FULL_1000, EstimateError::mocap(0.001, 0.5), 20.0, false);
    println!("paper ESO, mocap 1 mm: {paper:?}");
    assert!(paper.case1_settle_s.is_none() && paper.position_rms_m > 1.0);

    // Given 5 mm and 0.5°, When a full ESO slowed to Ω = 30 and the reduced ESO at its
    // default Ω = 20 fly Case 1
    let mocap5 = EstimateError::mocap(0.005, 0.5);
    let full = row(FULL_30, mocap5, 60.0, false);
    let reduced = row(REDUCED_20, mocap5, 60.0, false);
    println!("full Ω 30, mocap 5 mm: {full:?}\nreduced Ω 20, mocap 5 mm: {reduced:?}");
    // Then both settle within 1.3 × the ideal time and hold position within 1 cm,
    for r in [&full, &reduced] {
        assert!(
            r.case1_settle_s.is_some_and(|t| t <= bound),
            "{r:?}, bound {bound}"
        );
        assert!(r.position_rms_m < 0.01, "{r:?}");
    }
    // but the reduced ESO's disturbance estimate is > 10× quieter and it commands > 4×
    // less tilt noise (no double differentiation of the position noise)
    assert!(
        reduced.td_x_rms < 0.1 * full.td_x_rms,
        "{reduced:?} vs {full:?}"
    );
    assert!(
        reduced.tilt_cmd_rms_deg < 0.25 * full.tilt_cmd_rms_deg,
        "{reduced:?} vs {full:?}"
    );
}

#[test]
#[ignore = "the full ESO-choice table (~70 runs); run with --ignored --nocapture"]
fn eso_choice_table() {
    let (ideal1, ideal2) = ideal_settle();
    println!(
        "ideal (exact state, full ESO Ω = 1000): Case 1 settle {ideal1:.2} s, Case 2 {:.2} / {:.2} s",
        ideal2[0], ideal2[1]
    );
    println!("| structure | Ω rad/s | estimate error | TD_x RMS m/s² | tilt cmd RMS ° | Case 1 settle s | Case 2 settle s (cruise / stop) | position RMS m |");
    println!("|---|---|---|---|---|---|---|---|");
    let fmt = |v: Option<f64>| v.map_or("never".to_string(), |v| format!("{v:.2}"));
    let structures = [
        FULL_1000,
        FULL_100,
        FULL_30,
        REDUCED_50,
        REDUCED_20,
        REDUCED_10,
        REDUCED_20_LPF,
    ];
    let jobs: Vec<(Structure, &str, EstimateError)> = structures
        .iter()
        .flat_map(|s| noises().map(|(n, e)| (*s, n, e)))
        .collect();
    let rows: Vec<Row> = std::thread::scope(|scope| {
        let half = jobs.len().div_ceil(2);
        let handles: Vec<_> = jobs
            .chunks(half)
            .map(|chunk| {
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|(s, _, e)| row(*s, *e, 60.0, true))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("runs"))
            .collect()
    });
    for ((s, n, _), r) in jobs.iter().zip(&rows) {
        let c2 = r.case2_settle_s.unwrap_or([None, None]);
        println!(
            "| {} | {} | {n} | {:.3} | {:.2} | {} | {} / {} | {:.3} |",
            s.name,
            s.omega,
            r.td_x_rms,
            r.tilt_cmd_rms_deg,
            fmt(r.case1_settle_s),
            fmt(c2[0]),
            fmt(c2[1]),
            r.position_rms_m
        );
    }
    // The default on an estimate meets the closed-loop bounds on every mocap level.
    for ((s, n, _), r) in jobs.iter().zip(&rows) {
        if s.name == REDUCED_20.name && n.starts_with("mocap") {
            let c2 = r.case2_settle_s.unwrap_or([None, None]);
            assert!(
                r.case1_settle_s.is_some_and(|t| t <= 1.3 * ideal1),
                "{n}: {r:?}"
            );
            for (t, i) in c2.iter().zip(ideal2) {
                assert!(t.is_some_and(|t| t <= 1.3 * i), "{n}: {r:?}");
            }
            assert!(r.position_rms_m <= 0.1, "{n}: {r:?}");
        }
    }
}
