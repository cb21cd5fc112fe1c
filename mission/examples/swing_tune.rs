//! # Design tool for the swing controller's weights (not part of the test suite)
//!
//! Flies Case 1 and Case 2 in-process with the swing controller and searches its LQR
//! tolerances at random (seeded, deterministic):
//! - `swing_tune SEED ITERS [NAME=VALUE ...]`: nominal payload, objective
//!   max(case1 swing<2° / 1.2 s, case2 swing<2° / 2.5 s) + a penalty above |x| 0.14 m;
//! - `swing_tune grid SEED ITERS`: the 4 × 4 robustness grid too, searching the tolerances
//!   and extra exponents A, B applied per payload on top of the built-in
//!   `SwingWeights::scaled_for` rule (lengths × (l/l0)^A, rates × ω/ω0, swing × (μ/μ0)^B;
//!   A = B = 0 and the rates' ω/ω0 removed would be neutral — the built-in exponents
//!   were found with this mode before the rule moved into the design);
//! - `swing_tune check [NAME=VALUE ...]`: prints every figure (sources, grid, 30 % errors).
//!
//! Run: `cargo run --profile ci -p mission --example swing_tune -- check`.
//!
//! Known limit: the grid modes change the true payload through `plant.config`, which the
//! in-process runner stopped reading when sensing profiles arrived (it re-resolves the
//! scenario's `[plant]` text); until ported to appended `[plant.physical]` tables (as
//! `mission/tests/swing_controller.rs` does) their off-nominal true payload is Table 1's.
use mission::inprocess::{run, RunOptions};
use mission::scenario::{Controller, Scenario};

fn eval(base1: &Scenario, base2: &Scenario, p: &[(&str, f64)]) -> Option<(f64, [f64; 6])> {
    let mut s1 = base1.clone();
    let mut s2 = base2.clone();
    for (n, v) in p {
        s1.params.push((n.to_string(), *v));
        s2.params.push((n.to_string(), *v));
    }
    let o1 = run(
        &s1,
        &RunOptions {
            controller: Some(Controller::Swing),
            duration_s: Some(6.0),
            ..Default::default()
        },
    )
    .ok()?;
    let w1 = &o1.metrics.windows[0];
    let o2 = run(
        &s2,
        &RunOptions {
            controller: Some(Controller::Swing),
            duration_s: Some(10.0),
            ..Default::default()
        },
    )
    .ok()?;
    let w2 = &o2.metrics.windows[0];
    let (a, b, x) = (
        w1.swing_settle_2deg_s?,
        w2.swing_settle_2deg_s?,
        w1.x_peak_err_m?,
    );
    let c = (a / 1.2).max(b / 2.5) + 20.0 * (x - 0.14).max(0.0);
    Some((
        c,
        [
            a,
            w1.swing_settle_0p5deg_s.unwrap_or(99.0),
            x,
            b,
            w2.swing_peak_deg.unwrap_or(0.0),
            w1.pitch_peak_deg.unwrap_or(0.0),
        ],
    ))
}

/// (swing < 2°, swing < 0.5°, x peak, x 2 % settle, swing peak) of the first window.
type Figures = (
    Option<f64>,
    Option<f64>,
    Option<f64>,
    Option<f64>,
    Option<f64>,
);

fn metrics(
    scn: &Scenario,
    dur: f64,
    extra: &[(String, f64)],
    plant_ml: Option<f64>,
    plant_l: Option<f64>,
) -> Figures {
    let mut s = scn.clone();
    s.params.extend(extra.iter().cloned());
    if let Some(m) = plant_ml {
        s.plant.config.physical.payload_mass_kg = m;
    }
    if let Some(l) = plant_l {
        s.plant.config.physical.cable_length_m = l;
    }
    let o = run(
        &s,
        &RunOptions {
            controller: Some(Controller::Swing),
            duration_s: Some(dur),
            ..Default::default()
        },
    )
    .unwrap();
    let w = &o.metrics.windows[0];
    (
        w.swing_settle_2deg_s,
        w.swing_settle_0p5deg_s,
        w.x_peak_err_m,
        w.x_settle_2pct_s,
        w.swing_peak_deg,
    )
}

fn check(fixed: &[(String, f64)]) {
    let s1 = Scenario::find_and_load("case1").unwrap();
    let s2 = Scenario::find_and_load("case2").unwrap();
    let f = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.3}"));
    for src in [2.0, 0.0, 1.0] {
        let mut p = fixed.to_vec();
        p.push(("SWING_SRC".into(), src));
        let a = metrics(&s1, 8.0, &p, None, None);
        let b = metrics(&s2, 12.0, &p, None, None);
        println!(
            "SRC={src}: c1 s2={} s05={} xpk={} | c2 s2={} s05={} xset={} pk={}",
            f(a.0),
            f(a.1),
            f(a.2),
            f(b.0),
            f(b.1),
            f(b.3),
            f(b.4)
        );
    }
    let alpha: f64 = std::env::var("SCALE_A")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    let wexp: f64 = std::env::var("SCALE_W")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    for ml in [0.25f64, 0.5, 0.75, 1.0] {
        for l in [0.5, 0.5 + 1.0 / 3.0, 0.5 + 2.0 / 3.0, 1.5] {
            let mut p = fixed.to_vec();
            let w: f64 = ((1.2f64 + ml) / (1.2 * l) / (1.7 / (1.2 * 0.7))).sqrt();
            let lr: f64 = l / 0.7;
            for (n, v) in p.iter_mut() {
                match n.as_str() {
                    "SWING_POS_TOL" => *v *= lr.powf(alpha),
                    "SWING_VEL_TOL" => *v *= lr.powf(alpha) * w.powf(wexp),
                    "SWING_RATE_TOL" => *v *= w.powf(wexp),
                    _ => {}
                }
            }
            p.push(("PAY_MASS".into(), ml));
            p.push(("PAY_CABLE_LEN".into(), l));
            let a = metrics(&s1, 10.0, &p, Some(ml), Some(l));
            let b = metrics(&s2, 14.0, &p, Some(ml), Some(l));
            println!(
                "grid m={ml} l={l:.3}: c1 s2={} s05={} xpk={} | c2 s2={} s05={} xset={}",
                f(a.0),
                f(a.1),
                f(a.2),
                f(b.0),
                f(b.1),
                f(b.3)
            );
        }
    }
    for (fm, fl) in [(1.3, 1.3), (0.7, 0.7), (1.3, 0.7), (0.7, 1.3)] {
        let mut p = fixed.to_vec();
        p.push(("PAY_MASS".into(), 0.5 * fm));
        p.push(("PAY_CABLE_LEN".into(), 0.7 * fl));
        let a = metrics(&s1, 10.0, &p, None, None);
        let b = metrics(&s2, 14.0, &p, None, None);
        println!(
            "err m x{fm} l x{fl}: c1 s2={} s05={} xpk={} | c2 s2={} s05={} xset={}",
            f(a.0),
            f(a.1),
            f(a.2),
            f(b.0),
            f(b.1),
            f(b.3)
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("grid") {
        grid_search(args[2].parse().unwrap(), args[3].parse().unwrap());
        return;
    }
    if args.get(1).map(String::as_str) == Some("check") {
        let fixed: Vec<(String, f64)> = args[2..]
            .iter()
            .filter_map(|a| {
                a.split_once('=')
                    .map(|(n, v)| (n.to_string(), v.parse().unwrap()))
            })
            .collect();
        check(&fixed);
        return;
    }
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let iters: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let fixed: Vec<(String, f64)> = args[3.min(args.len())..]
        .iter()
        .filter_map(|a| {
            a.split_once('=')
                .map(|(n, v)| (n.to_string(), v.parse().unwrap()))
        })
        .collect();
    let s1 = Scenario::find_and_load("case1").unwrap();
    let s2 = Scenario::find_and_load("case2").unwrap();
    let names = [
        "SWING_POS_TOL",
        "SWING_VEL_TOL",
        "SWING_ANG_TOL",
        "SWING_RATE_TOL",
        "SWING_TILT_TOL",
        "ATT_LAM_SWING",
        "RATE_LAM_SWING",
    ];
    let lo = [0.02, 0.05, 0.01, 0.05, 0.05, 3.0, 3.0];
    let hi = [10.0, 20.0, 5.0, 100.0, 10.0, 40.0, 60.0];
    let mut cur: Vec<f64> = vec![0.4, 0.9, 0.23, 8.0, 1.0, 10.0, 5.0];
    for (i, n) in names.iter().enumerate() {
        if let Some((_, v)) = fixed.iter().find(|(f, _)| f == n) {
            cur[i] = *v;
        }
    }
    let free: Vec<bool> = names
        .iter()
        .map(|n| !fixed.iter().any(|(f, _)| f == n))
        .collect();
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64) / ((1u64 << 53) as f64)
    };
    let pairs =
        |v: &[f64]| -> Vec<(&str, f64)> { names.iter().zip(v).map(|(n, x)| (*n, *x)).collect() };
    let mut best = eval(&s1, &s2, &pairs(&cur)).map(|r| r.0).unwrap_or(1e9);
    println!("start {best:.3} {cur:?}");
    for it in 0..iters {
        let step = if it < iters / 2 { 0.6 } else { 0.25 };
        let mut cand = cur.clone();
        for i in 0..cand.len() {
            if free[i] && rnd() < 0.5 {
                let z = (rnd() + rnd() + rnd() - 1.5) * 2.0;
                cand[i] = (cand[i] * (step * z).exp()).clamp(lo[i], hi[i]);
                if i >= 5 {
                    cand[i] = (cand[i] * 10.0).round() / 10.0;
                }
            }
        }
        if let Some((c, m)) = eval(&s1, &s2, &pairs(&cand)) {
            if c < best {
                best = c;
                cur = cand.clone();
                println!("{it} {c:.3} c1 s2={:.2} s05={:.2} xpk={:.3} pitch={:.1} | c2 s2={:.2} pk={:.1} | {:?}", m[0], m[1], m[2], m[5], m[3], m[4], cand.iter().map(|v| (v * 1000.0).round() / 1000.0).collect::<Vec<_>>());
            }
        }
    }
}

/// Grid-aware search (mode `grid SEED ITERS`): tolerances at the nominal payload, scaled per
/// grid point by (l/l0)^A for lengths, (ω/ω0) for rates, (μ/μ0)^B for the swing tolerance.
pub fn grid_search(seed: u64, iters: usize) {
    let s1 = Scenario::find_and_load("case1").unwrap();
    let s2 = Scenario::find_and_load("case2").unwrap();
    let eval = |v: &[f64]| -> Option<(f64, String)> {
        let (a_exp, b_exp) = (v[5], v[6]);
        let pts: Vec<(f64, f64)> = [0.5f64, 0.25, 0.75, 1.0]
            .iter()
            .flat_map(|&m| {
                [0.7f64, 0.5, 0.5 + 1.0 / 3.0, 0.5 + 2.0 / 3.0, 1.5].map(move |l| (m, l))
            })
            .filter(|&(m, l)| (m == 0.5 && l == 0.7) || l != 0.7)
            .collect();
        let run_pt = |&(ml, l): &(f64, f64)| {
            let w = ((1.2 + ml) / (1.2 * l) / (1.7 / (1.2 * 0.7))).sqrt();
            let lr = l / 0.7;
            let mu = (ml / (1.2 + ml)) / (0.5 / 1.7);
            let p = vec![
                ("SWING_POS_TOL".to_string(), v[0] * lr.powf(a_exp)),
                ("SWING_VEL_TOL".to_string(), v[1] * lr.powf(a_exp) * w),
                ("SWING_ANG_TOL".to_string(), v[2] * mu.powf(b_exp)),
                ("SWING_RATE_TOL".to_string(), v[3] * w * mu.powf(b_exp)),
                ("SWING_TILT_TOL".to_string(), v[4]),
                ("ATT_LAM_SWING".to_string(), 15.0),
                ("RATE_LAM_SWING".to_string(), 25.0),
                ("PAY_MASS".to_string(), ml),
                ("PAY_CABLE_LEN".to_string(), l),
            ];
            let a = metrics(&s1, 8.0, &p, Some(ml), Some(l));
            let b = metrics(&s2, 12.0, &p, Some(ml), Some(l));
            (a, b)
        };
        let res: Vec<_> = std::thread::scope(|sc| {
            let (h1, h2) = pts.split_at(pts.len() / 2);
            let t = sc.spawn(|| h1.iter().map(run_pt).collect::<Vec<_>>());
            let mut r2: Vec<_> = h2.iter().map(run_pt).collect();
            let mut r = t.join().unwrap();
            r.append(&mut r2);
            r
        });
        let (n1, n2) = res[0];
        let (ns2, ns05, nx) = (n1.0?, n1.1?, n1.2?);
        let (cs2, cxs) = (n2.0?, n2.3?);
        let pen = 10.0 * ((ns2 - 1.15).max(0.0) + (cs2 - 2.42).max(0.0) + (nx - 0.145).max(0.0));
        let mut worst = 0.0f64;
        let mut arg = String::from("nominal");
        for (i, (a, b)) in res.iter().enumerate().skip(1) {
            let r = [
                a.0? / (2.0 * ns2),
                a.1? / (2.0 * ns05),
                a.2? / (2.0 * nx),
                b.0? / (2.0 * cs2),
                b.3? / (2.0 * cxs),
            ];
            for (j, x) in r.iter().enumerate() {
                if *x > worst {
                    worst = *x;
                    arg = format!("pt {:?} fig {j}", pts[i]);
                }
            }
        }
        Some((worst + pen, format!("{arg} w={worst:.3} | nominal c1 s2={ns2:.3} s05={ns05:.3} xpk={nx:.3} c2 s2={cs2:.3} xset={cxs:.2}")))
    };
    let mut cur: Vec<f64> = std::env::var("START")
        .ok()
        .map(|v| v.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![0.328, 2.898, 0.232, 3.467, 0.3, 0.0, 0.0]);
    let lo = [0.02, 0.05, 0.01, 0.05, 0.05, 0.0, -1.5];
    let hi = [10.0, 20.0, 5.0, 100.0, 10.0, 1.5, 1.5];
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64) / ((1u64 << 53) as f64)
    };
    let mut best = eval(&cur).map(|r| r.0).unwrap_or(1e9);
    println!("start {best:.3} {cur:?}");
    for it in 0..iters {
        let step = if it < iters / 2 { 0.5 } else { 0.2 };
        let mut cand = cur.clone();
        for i in 0..cand.len() {
            if rnd() < 0.4 {
                let z = (rnd() + rnd() + rnd() - 1.5) * 2.0;
                cand[i] = if i >= 5 {
                    cand[i] + 0.5 * step * z
                } else {
                    cand[i] * (step * z).exp()
                };
                cand[i] = cand[i].clamp(lo[i], hi[i]);
            }
        }
        if let Some((c, info)) = eval(&cand) {
            if c < best {
                best = c;
                cur = cand.clone();
                println!(
                    "{it} {c:.3} {info} | {:?}",
                    cand.iter()
                        .map(|v| (v * 1000.0).round() / 1000.0)
                        .collect::<Vec<_>>()
                );
            }
        }
    }
}
