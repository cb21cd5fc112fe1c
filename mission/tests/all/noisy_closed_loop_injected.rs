//! Closed loop on a noisy state estimate without an estimator: both controllers fly Case 1
//! and Case 2 in-process (full model, 250 Hz) on the truth plus an injected estimate error
//! (`noisy_closed_loop_support`), with the swing sensor's paper noise (σ 0.1 rad, 100 Hz)
//! as every sensing profile but `ideal` has it. The flight control is told its state is
//! an estimate, so it runs its defaults for real sensing (reduced-order ESO at 20 rad/s,
//! CDKF_QC_EST); nothing is tuned per test.
//!
//! Bounds (issue 9's closed-loop Done-when, applied to injected errors): every run settles
//! (swing below 2° to the end of its window), within 1.3 × the `ideal` settle time (exact
//! state, paper observer, exact swing sensor); hover position RMS (truth about the setpoint,
//! Case 1 from 20 s, Case 2 from 80 s; the estimator's mean error over that interval
//! removed) ≤ 0.1 m on a mocap-like estimate, ≤ 0.5 m on a GNSS-like one.
//!
//! Error models: mocap-like = white 5 mm per axis, 0.5° per angle, 0.01 m/s, 0.005 rad/s
//! (the worst of the 1–5 mm range); GNSS-like = a slow Gauss–Markov position error (σ 0.5 m
//! horizontal, 0.3 m vertical, τ 60 s, taken in over 5 s as an estimator would) whose
//! derivative enters the velocity, plus 0.05 m/s white velocity noise and a 0.5° tilt error
//! (τ 5 s). The GNSS-like case is flown by ADRC only: PBC has no disturbance estimate, and
//! a 0.5° tilt error is an unrejected 0.09 m/s² force that keeps its swing above 2° (its
//! figures are printed by `pbc_on_a_gnss_like_estimate_is_reported`).

use crate::noisy_closed_loop_support;

use mission::scenario::{Controller, Scenario};
use noisy_closed_loop_support::{fly, hover_figures, EstimateError, NoisyRun, RunSpec};

const SEEDS: std::ops::RangeInclusive<u64> = 1..=5;

fn scenario(name: &str) -> Scenario {
    Scenario::find_and_load(name).unwrap_or_else(|e| panic!("{e}"))
}

/// Swing settle times of every window of an ideal run (exact state, exact swing sensor).
fn ideal_settle(scn: &Scenario, controller: Controller) -> Vec<f64> {
    let mut spec = RunSpec::new(scn, controller, EstimateError::none());
    spec.exact_source = true;
    fly(&spec)
        .metrics
        .windows
        .iter()
        .map(|w| w.swing_settle_2deg_s.expect("ideal run settles"))
        .collect()
}

/// Hover interval of a case: after the released swing (Case 1) or the stop (Case 2).
fn hover_interval(scn: &Scenario) -> (f64, f64) {
    match scn.meta.name.as_str() {
        "case1" => (20.0, scn.meta.duration_s),
        _ => (80.0, scn.meta.duration_s),
    }
}

/// What one run gave: settle per window, hover position RMS (bias removed), swing peak in
/// the hover interval.
#[derive(Debug)]
struct Figures {
    settle_s: Vec<Option<f64>>,
    position_rms_m: f64,
    hover_swing_max_deg: f64,
}

fn figures(scn: &Scenario, r: &NoisyRun) -> Figures {
    let (from, to) = hover_interval(scn);
    let h = hover_figures(r, from, to, 9.81);
    Figures {
        settle_s: r
            .metrics
            .windows
            .iter()
            .map(|w| w.swing_settle_2deg_s)
            .collect(),
        position_rms_m: h.position_rms_unbiased_m,
        hover_swing_max_deg: h.swing_max_deg,
    }
}

/// Flies every seed of (case, controller, error) on two threads; returns the worst figures
/// after checking each run against the bounds.
fn check(case: &str, controller: Controller, error: EstimateError, rms_bound_m: f64) {
    let scn = scenario(case);
    let ideal = ideal_settle(&scn, controller);
    let seeds: Vec<u64> = SEEDS.collect();
    let runs: Vec<(u64, Figures)> = std::thread::scope(|s| {
        let handles: Vec<_> = seeds
            .chunks(seeds.len().div_ceil(2))
            .map(|chunk| {
                let scn = &scn;
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|&seed| {
                            let mut spec = RunSpec::new(scn, controller, error);
                            spec.seed = seed;
                            spec.swing_noise = true;
                            let r = fly(&spec);
                            assert_eq!(r.stopped_at_s, None, "seed {seed}: plant stopped");
                            (seed, figures(scn, &r))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("runs"))
            .collect()
    });
    let mut worst_settle = vec![0.0_f64; ideal.len()];
    let (mut worst_rms, mut worst_swing) = (0.0_f64, 0.0_f64);
    for (seed, f) in &runs {
        for (i, (t, t_ideal)) in f.settle_s.iter().zip(&ideal).enumerate() {
            let t = t.unwrap_or_else(|| {
                panic!("{case} {controller:?} seed {seed} window {i}: never settles ({f:?})")
            });
            assert!(
                t <= 1.3 * t_ideal,
                "{case} {controller:?} seed {seed} window {i}: settles in {t:.2} s, ideal \
                 {t_ideal:.2} s (bound 1.3×)"
            );
            worst_settle[i] = worst_settle[i].max(t);
        }
        assert!(
            f.position_rms_m <= rms_bound_m,
            "{case} {controller:?} seed {seed}: hover position RMS {:.3} m > {rms_bound_m}",
            f.position_rms_m
        );
        worst_rms = worst_rms.max(f.position_rms_m);
        worst_swing = worst_swing.max(f.hover_swing_max_deg);
    }
    println!(
        "{case} {controller:?}: worst over {} seeds: settle {worst_settle:.2?} s (ideal \
         {ideal:.2?}), hover position RMS {worst_rms:.3} m, hover swing peak {worst_swing:.2}°",
        runs.len()
    );
}

fn mocap_like() -> EstimateError {
    EstimateError::mocap(0.005, 0.5)
}

fn gnss_like() -> EstimateError {
    EstimateError::gps(5.0, 0.05, 0.5)
}

#[test]
fn adrc_case1_on_a_mocap_like_estimate() {
    check("case1", Controller::Adrc, mocap_like(), 0.1);
}

#[test]
fn adrc_case2_on_a_mocap_like_estimate() {
    check("case2", Controller::Adrc, mocap_like(), 0.1);
}

#[test]
fn pbc_case1_on_a_mocap_like_estimate() {
    check("case1", Controller::Pbc, mocap_like(), 0.1);
}

#[test]
fn pbc_case2_on_a_mocap_like_estimate() {
    check("case2", Controller::Pbc, mocap_like(), 0.1);
}

#[test]
fn adrc_case1_on_a_gnss_like_estimate() {
    check("case1", Controller::Adrc, gnss_like(), 0.5);
}

#[test]
fn adrc_case2_on_a_gnss_like_estimate() {
    check("case2", Controller::Adrc, gnss_like(), 0.5);
}

#[test]
fn pbc_on_a_gnss_like_estimate_is_reported() {
    // Given PBC on the GNSS-like estimate (0.5° tilt error it cannot reject), When Case 2
    // is flown, Then it stays in the air and near the track (the swing bound is not met:
    // the figures are printed for the notes).
    let scn = scenario("case2");
    let mut spec = RunSpec::new(&scn, Controller::Pbc, gnss_like());
    spec.swing_noise = true;
    let r = fly(&spec);
    let f = figures(&scn, &r);
    println!("case2 Pbc on a GNSS-like estimate, seed 1: {f:?}");
    assert_eq!(r.stopped_at_s, None);
    assert!(f.position_rms_m < 1.0, "{f:?}");
}
