//! Scratch study (printing table) — to be turned into assertions.
mod noisy_closed_loop_support;
use mission::scenario::{Controller, Scenario};
use noisy_closed_loop_support::*;

fn s(v: Option<f64>) -> String {
    v.map_or("  -  ".into(), |v| format!("{v:5.2}"))
}

fn noise(name: &str) -> EstimateError {
    match name {
        "none" => EstimateError::none(),
        "mocap1" => EstimateError::mocap(0.001, 0.5),
        "mocap2" => EstimateError::mocap(0.002, 0.35),
        "mocap5" => EstimateError::mocap(0.005, 0.5),
        "gps1" => EstimateError::gps(1.0, 0.1, 0.5),
        "gps5" => EstimateError::gps(5.0, 0.1, 0.5),
        "gps5w05" => EstimateError::gps(5.0, 0.05, 0.5),
        "gpsP" => EstimateError {
            velocity_white_m_s: [0.0; 3],
            euler_gm: None,
            rate_white_rad_s: [0.0; 3],
            ..EstimateError::gps(5.0, 0.05, 0.5)
        },
        "gpsV" => EstimateError {
            position_gm: None,
            euler_gm: None,
            rate_white_rad_s: [0.0; 3],
            ..EstimateError::gps(5.0, 0.05, 0.5)
        },
        "gpsA" => EstimateError {
            position_gm: None,
            velocity_white_m_s: [0.0; 3],
            ..EstimateError::gps(5.0, 0.05, 0.5)
        },
        "gpsA2" => EstimateError {
            position_gm: None,
            velocity_white_m_s: [0.0; 3],
            ..EstimateError::gps(5.0, 0.05, 0.2)
        },
        "vw10" => EstimateError {
            velocity_white_m_s: [0.1; 3],
            ..EstimateError::none()
        },
        _ => panic!("{name}"),
    }
}

#[test]
fn study() {
    let c1 = Scenario::find_and_load("case1").unwrap();
    let c2 = Scenario::find_and_load("case2").unwrap();
    let env = |k: &str, d: &str| std::env::var(k).unwrap_or(d.to_string());
    let noises: Vec<String> = env("ONLY", "none,mocap5")
        .split(',')
        .map(String::from)
        .collect();
    // configs: "NAME=VAL;NAME=VAL" separated by '|'
    let configs: Vec<String> = env("CFG", "ESO_MODE=2")
        .split('|')
        .map(String::from)
        .collect();
    let ctrl = if std::env::var("PBC").is_ok() {
        Controller::Pbc
    } else {
        Controller::Adrc
    };
    let swn = std::env::var("SWN").is_ok();
    let seeds: Vec<u64> = env("SEEDS", "1")
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let cases = env("CASES", "1,2");
    for (scn, name) in [(&c1, "case1"), (&c2, "case2")] {
        let mut sp = RunSpec::new(scn, ctrl, EstimateError::none());
        sp.exact_source = true;
        let r = fly(&sp);
        let w: Vec<String> = r
            .metrics
            .windows
            .iter()
            .map(|w| s(w.swing_settle_2deg_s))
            .collect();
        println!("IDEAL {name}: swing settle {w:?}");
    }
    let mut jobs = vec![];
    for cfg in &configs {
        for nn in &noises {
            for &seed in &seeds {
                jobs.push((cfg.clone(), nn.clone(), seed));
            }
        }
    }
    let results: Vec<String> = std::thread::scope(|sc| {
        let handles: Vec<_> = jobs
            .chunks(jobs.len().div_ceil(2).max(1))
            .map(|chunk| {
                let (c1, c2, cases) = (&c1, &c2, &cases);
                sc.spawn(move || {
                    let mut out = vec![];
                    for (cfg, nn, seed) in chunk {
                        let params: Vec<(&str, f64)> = cfg
                            .split(';')
                            .filter(|t| !t.is_empty())
                            .map(|t| {
                                let (k, v) = t.split_once('=').unwrap();
                                (k, v.parse().unwrap())
                            })
                            .collect();
                        let mut line = format!("{cfg:40} {nn:8} s{seed:<3}");
                        if cases.contains('1') {
                            let mut sp = RunSpec::new(c1, ctrl, noise(nn));
                            sp.params = params.clone();
                            sp.seed = *seed;
                            sp.swing_noise = swn;
                            let r = fly(&sp);
                            let h = hover_figures(&r, 20.0, 60.0, 9.81);
                            line += &format!(
                                "| c1 settle {} TDx {:6.3} TDz {:6.3} tilt {:5.2}° swmax {:5.2} pos {:6.3} {:?}",
                                s(r.metrics.windows[0].swing_settle_2deg_s),
                                h.td_x_rms, h.td_z_rms, h.tilt_cmd_rms_deg, h.swing_max_deg,
                                h.position_rms_unbiased_m,
                                h.position_rms_axis_m.map(|v| (v * 1000.0).round() / 1000.0)
                            );
                        }
                        if cases.contains('2') {
                            let mut sp = RunSpec::new(c2, ctrl, noise(nn));
                            sp.params = params.clone();
                            sp.seed = *seed;
                            sp.swing_noise = swn;
                            let r = fly(&sp);
                            let h = hover_figures(&r, 80.0, 100.0, 9.81);
                            let w: Vec<String> =
                                r.metrics.windows.iter().map(|w| s(w.swing_settle_2deg_s)).collect();
                            line += &format!(
                                "| c2 settle {} {} swmax {:5.2} pos {:6.3}",
                                w[0], w[1], h.swing_max_deg, h.position_rms_unbiased_m
                            );
                        }
                        out.push(line);
                    }
                    out
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    for l in results {
        println!("{l}");
    }
}
