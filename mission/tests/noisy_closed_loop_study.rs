//! Scratch study (printing table) — to be turned into assertions.
mod noisy_closed_loop_support;
use mission::scenario::{Controller, Scenario};
use noisy_closed_loop_support::*;

fn s(v: Option<f64>) -> String {
    v.map_or("  -  ".into(), |v| format!("{v:5.2}"))
}

#[test]
fn study() {
    let c1 = Scenario::find_and_load("case1").unwrap();
    let c2 = Scenario::find_and_load("case2").unwrap();
    let noises: Vec<(&str, EstimateError)> = vec![
        ("none", EstimateError::none()),
        ("mocap1mm", EstimateError::mocap(0.001, 0.5)),
        ("mocap5mm", EstimateError::mocap(0.005, 0.5)),
        ("gps_s1_w05", EstimateError::gps(1.0, 0.05, 0.5)),
        ("gps_s1_w10", EstimateError::gps(1.0, 0.1, 0.5)),
        ("gps_s0.3_w10", EstimateError::gps(0.3, 0.1, 0.5)),
        ("gps_s3_w10", EstimateError::gps(3.0, 0.1, 0.5)),
        ("gps_s0_w10", EstimateError::gps(0.0, 0.1, 0.5)),
        (
            "velwhite10",
            EstimateError {
                velocity_white_m_s: [0.1; 3],
                ..EstimateError::none()
            },
        ),
        (
            "velgm05",
            EstimateError {
                velocity_gm: Some(GaussMarkov {
                    sigma: [0.1; 3],
                    tau_s: 0.5,
                    smoothing_s: 0.0,
                }),
                ..EstimateError::none()
            },
        ),
        (
            "velgm05s",
            EstimateError {
                velocity_gm: Some(GaussMarkov {
                    sigma: [0.1; 3],
                    tau_s: 0.5,
                    smoothing_s: 0.2,
                }),
                ..EstimateError::none()
            },
        ),
        (
            "velgm5",
            EstimateError {
                velocity_gm: Some(GaussMarkov {
                    sigma: [0.1; 3],
                    tau_s: 5.0,
                    smoothing_s: 0.0,
                }),
                ..EstimateError::none()
            },
        ),
    ];
    let only: Option<String> = std::env::var("ONLY").ok();
    let noises: Vec<_> = noises
        .into_iter()
        .filter(|(n, _)| only.as_ref().is_none_or(|o| o.split(',').any(|x| x == *n)))
        .collect();
    let mut structs: Vec<(f64, f64)> = vec![];
    let env = std::env::var("STUDY").unwrap_or_default();
    for tok in env.split(',').filter(|t| !t.is_empty()) {
        let (m, w) = tok.split_once(':').unwrap();
        structs.push((m.parse().unwrap(), w.parse().unwrap()));
    }
    let ctrl = if std::env::var("PBC").is_ok() {
        Controller::Pbc
    } else {
        Controller::Adrc
    };
    let lpf: f64 = std::env::var("LPF")
        .ok()
        .map_or(0.0, |v| v.parse().unwrap());
    let seed: u64 = std::env::var("SEED").ok().map_or(1, |v| v.parse().unwrap());
    // ideal reference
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
    for (mode, w) in &structs {
        for (nn, err) in &noises {
            let params = vec![
                ("ESO_MODE", *mode),
                ("ESO_OMEGA_XY", *w),
                ("ESO_OMEGA_Z", *w),
                ("ESO_TD_LPF", lpf),
            ];
            let mut sp = RunSpec::new(&c1, ctrl, *err);
            sp.params = params.clone();
            sp.seed = seed;
            let r1 = fly(&sp);
            let h = hover_figures(&r1, 30.0, 60.0, 9.81);
            let maxsw = r1
                .trace
                .iter()
                .filter(|r| r.time_s > 30.0)
                .map(|r| {
                    mission::metrics::swing_angle_rad(r.swing_rad[0], r.swing_rad[1]).to_degrees()
                })
                .fold(0.0, f64::max);
            let rmssw = (r1
                .trace
                .iter()
                .filter(|r| r.time_s > 30.0)
                .map(|r| {
                    mission::metrics::swing_angle_rad(r.swing_rad[0], r.swing_rad[1])
                        .to_degrees()
                        .powi(2)
                })
                .sum::<f64>()
                / 7500.0)
                .sqrt();
            println!("   c1 tail swing max {maxsw:.2} rms {rmssw:.2} deg");
            let mut sp2 = RunSpec::new(&c2, ctrl, *err);
            sp2.params = params;
            sp2.seed = seed;
            let r2 = fly(&sp2);
            let h2 = hover_figures(&r2, 70.0, 100.0, 9.81);
            let w2: Vec<String> = r2
                .metrics
                .windows
                .iter()
                .map(|w| s(w.swing_settle_2deg_s))
                .collect();
            println!(
                "mode {mode} w {w:6.1} {nn:9}: TDx {:8.3} TDz {:8.3} | c1 settle {} posRMS {:7.4} unb {:7.4} stop {:?} | c2 settle {:?} posRMS {:7.4} unb {:7.4} stop {:?}",
                h.td_x_rms, h.td_z_rms, s(r1.metrics.windows[0].swing_settle_2deg_s), h.position_rms_m, h.position_rms_unbiased_m, r1.stopped_at_s,
                w2, h2.position_rms_m, h2.position_rms_unbiased_m, r2.stopped_at_s
            );
        }
    }
}
