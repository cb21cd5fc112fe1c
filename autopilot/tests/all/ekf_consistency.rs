//! EKF consistency: the normalised estimation error squared (NEES, eᵀP⁻¹e over all 16
//! error states, e = truth ⊖ estimate at the delayed horizon) averaged over 20 seeded
//! Monte Carlo runs must lie within its two-sided 95 % χ² bounds — the filter's covariance
//! is neither optimistic nor pessimistic. Manoeuvring flight (every state excited), GNSS
//! with 100 ms latency, baro with drift, magnetometer (and a run without it), turn-on
//! biases, the filter's noise parameters matched to the simulated sensors.

#![allow(clippy::needless_range_loop)] // index loops read like the vector equations

use crate::ekf_common;

use autopilot::estimation::ekf::state::N;
use autopilot::estimation::ekf::Ekf;
use ekf_common::*;

const SEEDS: u64 = 20;
const DURATION_S: f64 = 90.0;
const SETTLE_S: f64 = 20.0;
const SAMPLE_EVERY: usize = 125; // 0.5 s at 250 Hz

/// NEES samples (all states, and per block) of one run.
fn run(sensors: Sensors, seed: u64) -> Vec<[f64; 7]> {
    let mut w = World::new(Manoeuvre::figure_eight(), sensors, 1000 + seed);
    let mut ekf = Ekf::new(&sensors.matched_params()).expect("params");
    ekf.set_in_air(true);
    initialise_near_truth(
        &mut ekf,
        &w.traj.truth(0.0),
        [0.5, -0.5, 0.3],
        0.05,
        &usual_initial_std(),
    );
    let all: Vec<usize> = (0..N).collect();
    let blocks: [Vec<usize>; 6] = [
        (0..3).collect(),
        (3..6).collect(),
        (6..9).collect(),
        (9..12).collect(),
        (12..15).collect(),
        vec![15],
    ];
    let mut out = Vec::new();
    for k in 0..(DURATION_S * 250.0) as usize {
        let tick = w.step(&mut ekf);
        if tick.truth.t >= SETTLE_S && k % SAMPLE_EVERY == 0 {
            let td = ekf.delayed_time_s().expect("running");
            let truth = w.traj.truth(td);
            let (bg, ba, bb) = w.biases_at(td);
            let e = error_state(ekf.delayed_state().expect("running"), &truth, bg, ba, bb);
            let p = ekf.covariance().expect("running").matrix();
            let mut row = [0.0; 7];
            row[0] = nees(p, &e, &all);
            for (b, st) in blocks.iter().enumerate() {
                row[b + 1] = nees(p, &e, st);
            }
            out.push(row);
        }
    }
    out
}

/// `min_inside`: fraction of time steps whose ANEES must lie inside the bounds; at most 5 %
/// may lie above (an optimistic filter is the dangerous one).
fn check(label: &str, sensors: Sensors, min_inside: f64) {
    let runs: Vec<Vec<[f64; 7]>> = (0..SEEDS).map(|s| run(sensors, s)).collect();
    let steps = runs[0].len();
    let m = SEEDS as f64;
    let dof = N as f64;
    let (lo, hi) = (
        chi2_quantile(dof * m, 0.025) / m,
        chi2_quantile(dof * m, 0.975) / m,
    );
    let mut inside = 0;
    let mut above = 0;
    let mut total = [0.0; 7];
    for k in 0..steps {
        let anees = runs.iter().map(|r| r[k][0]).sum::<f64>() / m;
        if (lo..=hi).contains(&anees) {
            inside += 1;
        } else if anees > hi {
            above += 1;
        }
        for (i, t) in total.iter_mut().enumerate() {
            *t += runs.iter().map(|r| r[k][i]).sum::<f64>() / m / steps as f64;
        }
    }
    let frac = inside as f64 / steps as f64;
    let frac_above = above as f64 / steps as f64;
    // The run-and-time average: SEEDS·steps samples, correlated in time; its bounds are taken
    // as those of one Monte Carlo average (conservative for a time average).
    println!(
        "{label}: ANEES {:.2} (16 expected; per-step 95 % bounds [{lo:.2}, {hi:.2}], {:.0} % of {steps} steps inside, {:.0} % above); \
         blocks p {:.2} v {:.2} att {:.2} bg {:.2} ba {:.2} (3 each) bb {:.2} (1)",
        total[0], 100.0 * frac, 100.0 * frac_above, total[1], total[2], total[3], total[4], total[5], total[6]
    );
    assert!(
        (lo..=hi).contains(&total[0]),
        "{label}: mean ANEES {} outside [{lo}, {hi}]",
        total[0]
    );
    assert!(
        frac >= min_inside,
        "{label}: only {:.0} % of steps inside the 95 % bounds",
        100.0 * frac
    );
    assert!(
        frac_above <= 0.05,
        "{label}: optimistic at {:.0} % of steps",
        100.0 * frac_above
    );
}

#[test]
fn given_gps_baro_mag_when_monte_carlo_then_nees_within_95_percent_bounds() {
    check(
        "gps+baro+mag",
        Sensors::gps_suite([0.0087, -0.006, 0.005], [0.2, -0.15, 0.1]),
        0.9,
    );
}

#[test]
fn given_gps_baro_without_mag_when_monte_carlo_then_nees_within_95_percent_bounds() {
    let mut s = Sensors::gps_suite([0.0087, -0.006, 0.005], [0.2, -0.15, 0.1]);
    s.mag = None;
    // Without a heading source the filter declines the weak yaw information of low-
    // acceleration phases (the `NoYaw` consider update), so it is slightly pessimistic
    // there: the time average stays in bounds, fewer single steps do.
    check("gps+baro", s, 0.6);
}
