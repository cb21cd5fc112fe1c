//! # Design tool for the swing controller's weights (not part of the test suite)
//!
//! Flies Case 1 and a shortened Case 2 (the 3 m/s ramp stops at 15 s instead of 50 s; the
//! figures of both windows are the same once the cruise is steady) in-process with the
//! swing controller, over the nominal payload and the 4 × 4 robustness grid of
//! `mission/tests/swing_controller.rs` (0.25–1 kg × 0.5–1.5 m: the true payload changed
//! through appended `[plant.physical]` tables and `PAY_MASS`, `PAY_CABLE_LEN` set to it),
//! and searches at random (seeded, deterministic) the reference tolerances and the
//! exponents of the payload rule of `SwingWeights::scaled_for`:
//! position, velocity × (l/l0)^A, velocity also × (ω/ω0)^D, swing angle and rate ×
//! (μ/μ0)^B (l/l0)^E, rate also × ω/ω0, tilt × (l/l0)^C.
//! The candidate rule is applied by dividing out the built-in one, so the search does not
//! need a rebuild; put the result into `swing_design.rs` and the table defaults.
//!
//! Objective: the worst ratio of a grid figure to its nominal value (swing < 2° and
//! < 0.5°, x settle in every window, Case 1 x peak), plus penalties when the nominal
//! figures leave the targets (1.2 s, 0.15 m, 2.5 s) with a margin.
//!
//! - `swing_tune grid SEED ITERS [START=v,v,...]`: the search (prints each improvement).
//! - `swing_tune check v,v,...`: every figure of one candidate.
//!
//! Run: `cargo run --profile ci -p mission --example swing_tune -- check 0.328,...`.
use autopilot::control::swing_design::{SwingPlant, SwingWeights, REFERENCE_PAYLOAD};
use mission::inprocess::{run, RunOptions};
use mission::metrics::WindowMetrics;
use mission::scenario::{Controller, Scenario};

const MASSES: [f64; 4] = [0.25, 0.5, 0.75, 1.0];
const LENGTHS: [f64; 4] = [0.5, 0.5 + 1.0 / 3.0, 0.5 + 2.0 / 3.0, 1.5];

/// Scenario text with the true payload replaced.
fn load(name: &str, payload: Option<(f64, f64)>, short: bool) -> Scenario {
    let path = mission::scenario::resolve(name).unwrap();
    let mut text = std::fs::read_to_string(&path).unwrap();
    if short {
        text = text
            .replace("until_s = 50.0", "until_s = 15.0")
            .replace("end_s = 50.0", "end_s = 15.0")
            .replace("duration_s = 100.0", "duration_s = 15.0");
        // The stop window mirrors the cruise start (same figures to 1 ms): cruise only.
        if let Some(i) = text.find("[[metrics.window]]\nname = \"stop\"") {
            text.truncate(i);
        }
    }
    if let Some((m, l)) = payload {
        text.push_str(&format!(
            "\n[plant.physical]\npayload_mass_kg = {m:?}\ncable_length_m = {l:?}\n"
        ));
    }
    let dir = path.parent().unwrap().to_path_buf();
    Scenario::from_toml_str_in(&text, &path.display().to_string(), &dir).unwrap()
}

/// The candidate: 5 reference tolerances, exponents A, B, C, D, E.
type Cand = [f64; 17];

fn tolerances(v: &Cand, m: f64, l: f64) -> Vec<(String, f64)> {
    let plant = SwingPlant {
        payload_mass_kg: m,
        cable_length_m: l,
        ..REFERENCE_PAYLOAD
    };
    let mu = |p: &SwingPlant| p.payload_mass_kg / p.total_mass_kg();
    let lr = l / REFERENCE_PAYLOAD.cable_length_m;
    let wr = plant.swing_frequency_rad_s() / REFERENCE_PAYLOAD.swing_frequency_rad_s();
    let mr = mu(&plant) / mu(&REFERENCE_PAYLOAD);
    let (a, b, c, d, e) = (v[5], v[6], v[7], v[8], v[9]);
    let builtin = SwingWeights {
        position_m: 1.0,
        velocity_m_s: 1.0,
        swing_rad: 1.0,
        swing_rate_rad_s: 1.0,
        tilt_rad: 1.0,
        com_fraction: 0.0,
    }
    .scaled_for(&plant);
    vec![
        (
            "SWING_POS_TOL".into(),
            v[0] * lr.powf(a) * mr.powf(v[14]) / builtin.position_m,
        ),
        (
            "SWING_VEL_TOL".into(),
            v[1] * lr.powf(a) * wr.powf(d) * mr.powf(v[15]) / builtin.velocity_m_s,
        ),
        (
            "SWING_ANG_TOL".into(),
            v[2] * mr.powf(b) * lr.powf(e) / builtin.swing_rad,
        ),
        (
            "SWING_RATE_TOL".into(),
            v[3] * wr * mr.powf(b) * lr.powf(e) / builtin.swing_rate_rad_s,
        ),
        (
            "SWING_TILT_TOL".into(),
            v[4] * lr.powf(c) * mr.powf(v[16]) / builtin.tilt_rad,
        ),
        ("SWING_POS_COM".into(), v[10]),
        ("SWING_FINE_K".into(), v[11]),
        ("SWING_FINE_LO".into(), v[12]),
        ("SWING_FINE_HI".into(), v[13]),
        ("PAY_MASS".into(), m),
        ("PAY_CABLE_LEN".into(), l),
    ]
    .into_iter()
    .chain(extra_params())
    .collect()
}

/// `SWT_EXTRA="NAME=V,NAME=V"`: more autopilot parameters for every run (e.g. the nested
/// loop gains), to explore them without a rebuild.
fn extra_params() -> Vec<(String, f64)> {
    std::env::var("SWT_EXTRA")
        .ok()
        .map(|s| {
            s.split(',')
                .filter(|kv| !kv.is_empty())
                .map(|kv| {
                    let (k, v) = kv.split_once('=').expect("NAME=V");
                    (k.to_string(), v.parse().expect("number"))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The swing threshold of the margin figure, deg (`SWT_MARGIN_DEG`, default 1.7): a design
/// whose swing rebounds to just under 2° meets the 2° figure by luck of the threshold (any
/// sensor noise then lifts the rebound above it); the search scores the settle time below
/// this smaller band as well.
fn margin_deg() -> f64 {
    std::env::var("SWT_MARGIN_DEG")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.7)
}

fn fly(
    scn: &Scenario,
    p: &[(String, f64)],
    dur: Option<f64>,
) -> Option<(Vec<WindowMetrics>, Vec<f64>)> {
    let mut s = scn.clone();
    s.params.extend(p.iter().cloned());
    let o = run(
        &s,
        &RunOptions {
            controller: Some(Controller::Swing),
            duration_s: dur,
            ..Default::default()
        },
    )
    .ok()?;
    if o.stopped_at_s.is_some() {
        return None;
    }
    let band = margin_deg();
    let margin = o
        .metrics
        .windows
        .iter()
        .map(|w| {
            let sel: Vec<_> = o
                .trace
                .iter()
                .filter(|r| r.time_s >= w.start_s && r.time_s <= w.end_s)
                .collect();
            let t: Vec<f64> = sel.iter().map(|r| r.time_s).collect();
            let sw: Vec<f64> = sel
                .iter()
                .map(|r| {
                    mission::metrics::swing_angle_rad(r.swing_rad[0], r.swing_rad[1]).to_degrees()
                })
                .collect();
            mission::metrics::settle_time(&t, &sw, band, w.start_s).unwrap_or(f64::INFINITY)
        })
        .collect();
    Some((o.metrics.windows, margin))
}

/// [swing<2°, swing<0.5°, x settle, swing<margin] per window (case1, cruise, stop) and the
/// case1 x peak.
type Figs = ([[f64; 4]; 3], f64);

fn figures(v: &Cand, m: f64, l: f64) -> Option<Figs> {
    let p = tolerances(v, m, l);
    let (w1, m1) = fly(&load("case1", Some((m, l)), false), &p, Some(8.0))?;
    let (w2, m2) = fly(&load("case2", Some((m, l)), true), &p, None)?;
    let f = |w: &WindowMetrics, mg: f64| -> Option<[f64; 4]> {
        Some([
            w.swing_settle_2deg_s?,
            w.swing_settle_0p5deg_s?,
            w.x_settle_2pct_s?,
            mg,
        ])
    };
    let c = f(&w2[0], m2[0])?;
    Some(([f(&w1[0], m1[0])?, c, c], w1[0].x_peak_err_m?))
}

fn points() -> Vec<(f64, f64)> {
    let mut p = vec![(0.5, 0.7)];
    for m in MASSES {
        for l in LENGTHS {
            p.push((m, l));
        }
    }
    p
}

fn all_figures(v: &Cand) -> Vec<Option<Figs>> {
    let pts = points();
    std::thread::scope(|sc| {
        let (h1, h2) = pts.split_at(pts.len() / 2);
        let t = sc.spawn(|| {
            h1.iter()
                .map(|&(m, l)| figures(v, m, l))
                .collect::<Vec<_>>()
        });
        let mut r2: Vec<_> = h2.iter().map(|&(m, l)| figures(v, m, l)).collect();
        let mut r = t.join().unwrap();
        r.append(&mut r2);
        r
    })
}

fn score(res: &[Option<Figs>]) -> Option<(f64, String)> {
    let (n, nx) = res[0]?;
    // Nominal limits below the targets (1.2 s, 0.15 m, 2.5 s) by a margin;
    // `SWT_NOM="T1,X,T2"` overrides them.
    let lim: Vec<f64> = std::env::var("SWT_NOM")
        .unwrap_or_else(|_| "1.16,0.146,2.44".into())
        .split(',')
        .map(|x| x.parse().expect("number"))
        .collect();
    let pen = 20.0
        * ((n[0][3] - lim[0]).max(0.0)
            + (nx - lim[1]).max(0.0)
            + (n[1][0] - lim[2]).max(0.0)
            + (n[2][0] - lim[2]).max(0.0));
    let mut worst = 0.0f64;
    let mut arg = String::new();
    let pts = points();
    for (k, r) in res.iter().enumerate().skip(1) {
        let (f, x) = (*r)?;
        for w in 0..3 {
            for j in 0..4 {
                let q = f[w][j] / n[w][j];
                if q > worst {
                    worst = q;
                    arg = format!("{:?} win {w} fig {j}", pts[k]);
                }
            }
        }
        if x / nx > worst {
            worst = x / nx;
            arg = format!("{:?} x peak", pts[k]);
        }
    }
    Some((
        worst + pen,
        format!(
            "worst {worst:.3} at {arg} | nominal c1 {:.3}/{:.3} s (margin {:.3}) xpk {nx:.3} | cruise {:.3}/{:.3} xs {:.2} (margin {:.3})",
            n[0][0], n[0][1], n[0][3], n[1][0], n[1][1], n[1][2], n[1][3]
        ),
    ))
}

fn parse(s: &str) -> Cand {
    let v: Vec<f64> = s.split(',').map(|x| x.parse().unwrap()).collect();
    // The built-in defaults (params table, swing_design::SCALING).
    let mut c = [
        0.2438, 1.3084, 0.1993, 20.1795, 0.3549, -0.2028, 0.6435, -0.9776, 2.3321, -0.8303, 0.2344,
        2.8643, 0.0, 0.3702, 0.3404, -0.669, 0.1389,
    ];
    c[..v.len()].copy_from_slice(&v);
    c
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("check") => {
            let v = parse(args.get(2).map_or("0.2438", String::as_str));
            let res = all_figures(&v);
            for (p, r) in points().iter().zip(&res) {
                println!("{p:?}: {r:?}");
            }
            println!("{:?}", score(&res));
        }
        Some("sensing") => {
            // `sensing SEEDS [V,...]`: the nominal Case 1 / Case 2 figures with the ideal,
            // mocap and gps profiles (the EKF in the loop), swing sensor fused and off.
            let seeds: u64 = args[2].parse().unwrap();
            let v = parse(args.get(3).map_or("0.2438", String::as_str));
            let p = tolerances(&v, 0.5, 0.7);
            let sensors: Vec<bool> = match std::env::var("SWT_SENSOR").as_deref() {
                Ok("on") => vec![true],
                Ok("off") => vec![false],
                _ => vec![true, false],
            };
            let profiles: Vec<String> = std::env::var("SWT_PROFILES")
                .unwrap_or_else(|_| "ideal,mocap,gps".into())
                .split(',')
                .map(String::from)
                .collect();
            for &sensor in &sensors {
                for prof in profiles.iter().map(String::as_str) {
                    for seed in 0..seeds {
                        let load_s = |name: &str| {
                            let path = mission::scenario::resolve(name).unwrap();
                            let mut text = std::fs::read_to_string(&path).unwrap();
                            text =
                                text.replacen("\n[plant]", &format!("\n[plant]\nseed = {seed}"), 1);
                            if !sensor {
                                text.push_str("\n[plant.sensors.swing]\nrate_hz = 0.0\n");
                            }
                            let dir = path.parent().unwrap().to_path_buf();
                            Scenario::from_toml_str_in(&text, &path.display().to_string(), &dir)
                                .unwrap()
                        };
                        let mut pp = p.clone();
                        pp.insert(0, ("SWING_SRC".into(), if sensor { 2.0 } else { 1.0 }));
                        let run1 = |scn: &Scenario, dur: Option<f64>| {
                            let mut s = scn.clone();
                            s.params.extend(pp.iter().cloned());
                            run(
                                &s,
                                &RunOptions {
                                    controller: Some(Controller::Swing),
                                    duration_s: dur,
                                    sensing: Some(prof.parse().unwrap()),
                                    ..Default::default()
                                },
                            )
                            .unwrap()
                        };
                        let o1 = run1(&load_s("case1"), Some(15.0));
                        let o2 = run1(&load_s("case2"), None);
                        let w = |m: &WindowMetrics| {
                            format!(
                                "<2° {:?} <0.5° {:?} xpk {:.3?} xs {:?}",
                                m.swing_settle_2deg_s,
                                m.swing_settle_0p5deg_s,
                                m.x_peak_err_m,
                                m.x_settle_2pct_s
                            )
                        };
                        println!(
                            "sensor {sensor} {prof} seed {seed}: c1 {} | cruise {} | stop {}",
                            w(&o1.metrics.windows[0]),
                            w(&o2.metrics.windows[0]),
                            w(&o2.metrics.windows[1])
                        );
                    }
                }
            }
        }
        Some("trace") => {
            // `trace PROFILE SEED CASE DUR EVERY [V,...]`: a thinned trace of one nominal run
            // (t, swing truth/estimate deg, x truth/estimate/setpoint m, pitch setpoint deg).
            let prof: String = args[2].clone();
            let seed: u64 = args[3].parse().unwrap();
            let case = args[4].clone();
            let dur: f64 = args[5].parse().unwrap();
            let every: usize = args[6].parse().unwrap();
            let v = parse(args.get(7).map_or("0.2438", String::as_str));
            let path = mission::scenario::resolve(&case).unwrap();
            let text = std::fs::read_to_string(&path).unwrap().replacen(
                "\n[plant]",
                &format!("\n[plant]\nseed = {seed}"),
                1,
            );
            let dir = path.parent().unwrap().to_path_buf();
            let mut scn =
                Scenario::from_toml_str_in(&text, &path.display().to_string(), &dir).unwrap();
            scn.params.extend(tolerances(&v, 0.5, 0.7));
            let o = run(
                &scn,
                &RunOptions {
                    controller: Some(Controller::Swing),
                    duration_s: Some(dur),
                    sensing: Some(prof.parse().unwrap()),
                    ..Default::default()
                },
            )
            .unwrap();
            for r in o.trace.iter().step_by(every) {
                let sw = mission::metrics::swing_angle_rad(r.swing_rad[0], r.swing_rad[1]);
                let se = mission::metrics::swing_angle_rad(r.swing_est_rad[0], r.swing_est_rad[1]);
                let xe = r.estimate.as_ref().map_or(f64::NAN, |e| e.position_m[0]);
                println!(
                    "{:7.3} sw {:6.2} est {:6.2} | x {:7.3} xe {:7.3} sp {:7.3} | th_sp {:6.2} ph_sp {:6.2}",
                    r.time_s,
                    sw.to_degrees(),
                    se.to_degrees(),
                    r.position_m[0],
                    xe,
                    r.setpoint_m[0],
                    r.attitude_sp_rad[1].to_degrees(),
                    r.attitude_sp_rad[0].to_degrees()
                );
            }
        }
        Some("grid") => {
            let seed: u64 = args[2].parse().unwrap();
            let iters: usize = args[3].parse().unwrap();
            let mut cur = parse(args.get(4).map_or("0.2438", String::as_str));
            let lo = [
                0.02, 0.05, 0.01, 0.05, 0.05, -0.5, -1.0, -1.5, -1.0, -1.5, -1.5, 1.0, 0.0, 0.02,
                -3.0, -3.0, -3.0,
            ];
            let hi = [
                10.0, 20.0, 5.0, 100.0, 10.0, 1.5, 2.5, 1.5, 2.5, 1.5, 2.0, 30.0, 0.4, 1.2, 3.0,
                3.0, 3.0,
            ];
            // Which entries (the SWT_FREEZE list, comma-separated indices) stay fixed.
            let frozen: Vec<usize> = std::env::var("SWT_FREEZE")
                .ok()
                .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
                .unwrap_or_default();
            let mut state = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let mut rnd = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64) / ((1u64 << 53) as f64)
            };
            let mut best = score(&all_figures(&cur)).map_or(1e9, |r| {
                println!("start {:.3} {}", r.0, r.1);
                r.0
            });
            for it in 0..iters {
                let step = if it < iters / 2 { 0.3 } else { 0.12 };
                let mut cand = cur;
                for (i, c) in cand.iter_mut().enumerate() {
                    if rnd() < 0.35 && !frozen.contains(&i) {
                        let z = (rnd() + rnd() + rnd() - 1.5) * 2.0;
                        *c = if i >= 5 && i != 11 {
                            *c + step * z
                        } else {
                            *c * (step * z).exp()
                        }
                        .clamp(lo[i], hi[i]);
                    }
                }
                if let Some((c, info)) = score(&all_figures(&cand)) {
                    if c < best {
                        best = c;
                        cur = cand;
                        let r: Vec<String> = cand.iter().map(|v| format!("{v:.4}")).collect();
                        println!("{it} {c:.3} {info} | {}", r.join(","));
                    }
                }
            }
        }
        Some("nominal") => {
            // `nominal SEED ITERS XMAX [V,...]`: the reference tolerances minimising the
            // Case 1 swing < 2° time with |x| ≤ XMAX and Case 2 < 2° within 2.45 s.
            let seed: u64 = args[2].parse().unwrap();
            let iters: usize = args[3].parse().unwrap();
            let xmax: f64 = args[4].parse().unwrap();
            let mut cur = parse(args.get(5).map_or("0.2438", String::as_str));
            let cost = |v: &Cand| -> Option<(f64, String)> {
                let (f, x) = figures(v, 0.5, 0.7)?;
                let c = f[0][3]
                    + 50.0 * (x - xmax).max(0.0)
                    + 20.0 * (f[1][0] - 2.45).max(0.0)
                    + 0.05 * f[0][1];
                Some((c, format!("{f:.3?} x {x:.4}")))
            };
            let mut state = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let mut rnd = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64) / ((1u64 << 53) as f64)
            };
            let mut best = cost(&cur).map_or(1e9, |r| {
                println!("start {:.3} {}", r.0, r.1);
                r.0
            });
            for it in 0..iters {
                let step = if it < iters / 2 { 0.3 } else { 0.1 };
                let mut cand = cur;
                for c in cand.iter_mut().take(5) {
                    if rnd() < 0.5 {
                        *c *= (step * (rnd() + rnd() + rnd() - 1.5) * 2.0).exp();
                    }
                }
                if let Some((c, info)) = cost(&cand) {
                    if c < best {
                        best = c;
                        cur = cand;
                        let r: Vec<String> = cand.iter().map(|v| format!("{v:.4}")).collect();
                        println!("{it} {c:.3} {info} | {}", r.join(","));
                    }
                }
            }
        }
        Some("rule") => {
            // `rule SEED ITERS [P1..P5,Q1..Q5]`: search the power-law rule tolerance_i =
            // reference_i (l/l0)^P_i (μ/μ0)^Q_i (nominal unchanged) over the grid.
            let seed: u64 = args[2].parse().unwrap();
            let iters: usize = args[3].parse().unwrap();
            let mut cur = [0.0f64; 10];
            if let Some(a) = args.get(4) {
                for (c, x) in cur.iter_mut().zip(a.split(',')) {
                    *c = x.parse().unwrap();
                }
            }
            let base = parse("0.2438");
            let eval = |e: &[f64; 10]| -> Option<(f64, String)> {
                let pts = points();
                let run_pt = |&(m, l): &(f64, f64)| {
                    let lr: f64 = l / 0.7;
                    let mr: f64 = (m / (1.2 + m)) / (0.5 / 1.7);
                    let plant = SwingPlant {
                        payload_mass_kg: m,
                        cable_length_m: l,
                        ..REFERENCE_PAYLOAD
                    };
                    let wr =
                        plant.swing_frequency_rad_s() / REFERENCE_PAYLOAD.swing_frequency_rad_s();
                    let mu0 = (0.5f64 / 1.7).powf(0.0);
                    let _ = mu0;
                    // Undo the candidate-independent parts `tolerances` applies (A..E = 0
                    // except the rate's ω/ω0) so only the power law acts.
                    let mut c = base;
                    c[5] = 0.0;
                    c[6] = 0.0;
                    c[7] = 0.0;
                    c[8] = 0.0;
                    c[9] = 0.0;
                    for i in 0..5 {
                        c[i] *= lr.powf(e[i]) * mr.powf(e[5 + i]);
                    }
                    c[3] /= wr;
                    figures(&c, m, l)
                };
                let res: Vec<_> = std::thread::scope(|sc| {
                    let (h1, h2) = pts.split_at(pts.len() / 2);
                    let t = sc.spawn(|| h1.iter().map(run_pt).collect::<Vec<_>>());
                    let mut r2: Vec<_> = h2.iter().map(run_pt).collect();
                    let mut r = t.join().unwrap();
                    r.append(&mut r2);
                    r
                });
                score(&res)
            };
            let mut state = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let mut rnd = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64) / ((1u64 << 53) as f64)
            };
            let mut best = eval(&cur).map_or(1e9, |r| {
                println!("start {:.3} {}", r.0, r.1);
                r.0
            });
            for it in 0..iters {
                let step = if it < iters / 2 { 0.4 } else { 0.15 };
                let mut cand = cur;
                for c in cand.iter_mut() {
                    if rnd() < 0.3 {
                        *c += step * (rnd() + rnd() + rnd() - 1.5) * 2.0;
                    }
                }
                if let Some((c, info)) = eval(&cand) {
                    if c < best {
                        best = c;
                        cur = cand;
                        let r: Vec<String> = cand.iter().map(|v| format!("{v:.3}")).collect();
                        println!("{it} {c:.3} {info} | {}", r.join(","));
                    }
                }
            }
        }
        Some("psearch") => {
            // `psearch M L ITERS V,V,...`: random search of five tolerance multipliers at
            // one grid point, minimising the worst ratio to the candidate's nominal figures.
            let (m, l): (f64, f64) = (args[2].parse().unwrap(), args[3].parse().unwrap());
            let iters: usize = args[4].parse().unwrap();
            let v = parse(args.get(5).map_or("0.2438", String::as_str));
            let (n, nx) = figures(&v, 0.5, 0.7).unwrap();
            // k: five tolerance multipliers, then SWING_POS_COM, SWING_FINE_K, _LO, _HI.
            let ratio = |k: &[f64; 9]| -> Option<(f64, Vec<f64>)> {
                let mut c = v;
                for i in 0..5 {
                    c[i] *= k[i];
                }
                c[10] = k[5];
                c[11] = k[6].max(1.0);
                c[12] = k[7].max(0.0);
                c[13] = k[8];
                let (f, x) = figures(&c, m, l)?;
                let mut q: Vec<f64> = Vec::new();
                for w in 0..3 {
                    for j in 0..3 {
                        q.push(f[w][j] / n[w][j]);
                    }
                }
                q.push(x / nx);
                Some((q.iter().cloned().fold(0.0, f64::max), q))
            };
            let mut state = 7u64;
            let mut rnd = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64) / ((1u64 << 53) as f64)
            };
            let mut cur = [1.0, 1.0, 1.0, 1.0, 1.0, v[10], v[11], v[12], v[13]];
            let mut best = ratio(&cur).map_or(1e9, |r| r.0);
            for it in 0..iters {
                let mut cand = cur;
                for (i, c) in cand.iter_mut().enumerate() {
                    if rnd() < 0.5 {
                        let z = 0.4 * (rnd() + rnd() + rnd() - 1.5) * 2.0;
                        if i == 5 || i == 7 || i == 8 {
                            *c += 0.5 * z;
                        } else {
                            *c *= z.exp();
                        }
                    }
                }
                if let Some((r, q)) = ratio(&cand) {
                    if r < best {
                        best = r;
                        cur = cand;
                        println!(
                            "{it} {r:.3} k {:?} | {}",
                            cand.map(|x| (x * 1000.0).round() / 1000.0),
                            q.iter()
                                .map(|x| format!("{x:.2}"))
                                .collect::<Vec<_>>()
                                .join(" ")
                        );
                    }
                }
            }
        }
        Some("point") => {
            // `point M L V,V,...`: scan multipliers of the position and swing tolerances
            // at one grid point, ratios to the candidate's nominal figures.
            let (m, l): (f64, f64) = (args[2].parse().unwrap(), args[3].parse().unwrap());
            let v = parse(args.get(4).map_or("0.2438", String::as_str));
            let (n, nx) = figures(&v, 0.5, 0.7).unwrap();
            for kp in [0.4, 0.55, 0.7, 0.85, 1.0, 1.2] {
                for ks in [0.5, 0.7, 1.0, 1.4, 2.0] {
                    for kt in [0.7, 1.0, 1.4] {
                        let mut c = v;
                        c[0] *= kp;
                        c[1] *= kp;
                        c[2] *= ks;
                        c[3] *= ks;
                        c[4] *= kt;
                        let r = figures(&c, m, l).map(|(f, x)| {
                            let mut q: Vec<f64> = Vec::new();
                            for w in 0..3 {
                                for j in 0..3 {
                                    q.push(f[w][j] / n[w][j]);
                                }
                            }
                            q.push(x / nx);
                            q
                        });
                        match r {
                            Some(q) => println!(
                                "kp {kp} ks {ks} kt {kt}: max {:.3} | {}",
                                q.iter().cloned().fold(0.0, f64::max),
                                q.iter()
                                    .map(|x| format!("{x:.2}"))
                                    .collect::<Vec<_>>()
                                    .join(" ")
                            ),
                            None => println!("kp {kp} ks {ks} kt {kt}: unsettled"),
                        }
                    }
                }
            }
        }
        _ => eprintln!("usage: swing_tune check V,V,... | grid SEED ITERS [V,V,...]"),
    }
}
