//! EKF behaviour on synthetic flights with seeded sensor noise (harness in `ekf_common`):
//! observability, bias convergence, delayed GNSS, dropout and dead-reckoning, gating of a
//! glitch, bad input, motion capture, covariance health, ESTIMATOR_STATUS, 1 kHz IMU.
//!
//! Figures are printed (`--nocapture`) so the closing note can quote them.

#![allow(clippy::needless_range_loop)] // index loops read like the vector equations

use crate::ekf_common;

use autopilot::estimation::ekf::health::estimator_flags as flags;
use autopilot::estimation::ekf::math;
use autopilot::estimation::ekf::state::{idx, N};
use autopilot::estimation::ekf::{Ekf, EkfParams};
use ekf_common::*;

const TURN_ON_GYRO: [f64; 3] = [0.0087, -0.006, 0.005]; // ≈ 0.5°/s, Gazebo's σ
const TURN_ON_ACCEL: [f64; 3] = [0.2, -0.15, 0.1]; // ≈ 20 mg

/// An EKF matched to `sensors`, initialised near the truth at t = 0 and told it is flying.
fn flying_ekf<T: Trajectory>(world: &World<T>, params: &EkfParams) -> Ekf {
    let mut ekf = Ekf::new(params).expect("params");
    ekf.set_in_air(true);
    let t0 = world.traj.truth(0.0);
    initialise_near_truth(&mut ekf, &t0, [0.5, -0.5, 0.3], 0.05, &usual_initial_std());
    ekf
}

fn state_errors(ekf: &Ekf, w: &World<impl Trajectory>) -> ([f64; N], [f64; N]) {
    let td = ekf.delayed_time_s().expect("running");
    let truth = w.traj.truth(td);
    let (bg, ba, bb) = w.biases_at(td);
    let e = error_state(ekf.delayed_state().expect("running"), &truth, bg, ba, bb);
    let p = ekf.covariance().expect("running").matrix();
    let sd = std::array::from_fn(|i| p[i][i].sqrt());
    (e, sd)
}

#[test]
fn given_gps_baro_mag_on_a_manoeuvring_flight_when_flown_then_every_state_converges() {
    let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    let mut w = World::new(Manoeuvre::figure_eight(), sensors, 11);
    let mut ekf = flying_ekf(&w, &sensors.matched_params());
    for _ in 0..(120.0 * 250.0) as usize {
        w.step(&mut ekf);
    }
    let (e, sd) = state_errors(&ekf, &w);
    println!("errors {:?}\nstd {:?}", e, sd);
    // Every error within 3.5σ (16 states: P(any > 3.5σ) ≈ 0.7 %).
    for i in 0..N {
        assert!(
            e[i].abs() <= 3.5 * sd[i],
            "state {i}: error {} vs σ {}",
            e[i],
            sd[i]
        );
    }
    // And every σ has shrunk far below its prior: each state is observed.
    let max_sd = [
        (idx::POS, 0.5),
        (idx::VEL, 0.1),
        (idx::ATT, 0.3f64.to_radians()),
        (idx::GYRO_BIAS, 0.01f64.to_radians()),
        (idx::ACCEL_BIAS, 0.03),
    ];
    for (start, lim) in max_sd {
        for k in 0..3 {
            assert!(
                sd[start + k] <= lim,
                "σ of state {} = {} > {lim}",
                start + k,
                sd[start + k]
            );
        }
    }
    assert!(
        sd[idx::BARO_BIAS] <= 0.5,
        "baro-bias σ {}",
        sd[idx::BARO_BIAS]
    );
}

#[test]
fn given_no_magnetometer_in_hover_when_flown_then_yaw_drifts_while_tilt_holds() {
    // Hover, constant heading: nothing observes yaw, and the gyro's z bias integrates. The
    // tilt is observable only together with the accelerometer bias expressed in the
    // inertial frame, so once yaw is lost it holds to the accel-bias uncertainty over g:
    // a calibrated IMU (accel-bias σ 0.03 m/s² ⇒ 0.18°) shows it holding.
    let mut sensors = Sensors::gps_suite([0.001, -0.001, 0.005], [0.02, -0.02, 0.1]);
    sensors.mag = None;
    let mut w = World::new(Manoeuvre::hover(), sensors, 12);
    let mut ekf = Ekf::new(&sensors.matched_params()).expect("params");
    ekf.set_in_air(true);
    let std = autopilot::estimation::ekf::InitialStd {
        accel_bias_m_s2: 0.03,
        ..usual_initial_std()
    };
    initialise_near_truth(&mut ekf, &w.traj.truth(0.0), [0.5, -0.5, 0.3], 0.05, &std);
    let yaw_sd0 = ekf.estimate().attitude_std_rad[2];
    let (mut tilt_max, mut yaw_end, mut tilt_sd_end) = (0.0f64, 0.0, 0.0);
    for k in 0..(60.0 * 250.0) as usize {
        let tick = w.step(&mut ekf);
        let e = ekf.estimate();
        if tick.truth.t > 10.0 {
            tilt_max = tilt_max.max(tilt_error(e.attitude, &tick.truth));
        }
        if k + 1 == 60 * 250 {
            yaw_end = yaw_error(e.attitude, &tick.truth);
            tilt_sd_end = e.attitude_std_rad[0].max(e.attitude_std_rad[1]);
        }
    }
    let yaw_sd_end = ekf.estimate().attitude_std_rad[2];
    println!(
        "yaw error {:.2}°, yaw σ {:.2}° → {:.2}°, max tilt error {:.3}°, tilt σ {:.3}°",
        yaw_end.to_degrees(),
        yaw_sd0.to_degrees(),
        yaw_sd_end.to_degrees(),
        tilt_max.to_degrees(),
        tilt_sd_end.to_degrees()
    );
    assert!(
        yaw_end.abs() > 5f64.to_radians(),
        "yaw should drift (0.005 rad/s × 60 s ≈ 17°)"
    );
    assert!(yaw_sd_end > yaw_sd0, "yaw uncertainty should grow");
    assert!(tilt_max < 0.5f64.to_radians(), "tilt must hold: {tilt_max}");
    assert!(tilt_sd_end < 0.5f64.to_radians());
}

#[test]
fn given_turn_on_biases_when_manoeuvring_then_biases_are_estimated_within_stated_times() {
    // Stated: gyro bias within 0.05°/s per axis after 30 s; accel bias within 0.05 m/s²
    // per axis after 60 s; 5 seeds.
    let mut worst_g = 0.0f64;
    let mut worst_a = 0.0f64;
    for seed in 0..5 {
        let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
        let mut w = World::new(Manoeuvre::figure_eight(), sensors, 100 + seed);
        let mut ekf = flying_ekf(&w, &sensors.matched_params());
        for k in 0..(60.0 * 250.0) as usize {
            let tick = w.step(&mut ekf);
            let e = ekf.estimate();
            let t = tick.truth.t;
            if t >= 30.0 {
                for i in 0..3 {
                    worst_g = worst_g.max((e.gyro_bias_rad_s[i] - tick.gyro_bias[i]).abs());
                }
            }
            if k + 1 == 60 * 250 {
                for i in 0..3 {
                    worst_a = worst_a.max((e.accel_bias_m_s2[i] - tick.accel_bias[i]).abs());
                }
            }
        }
    }
    println!(
        "worst gyro-bias error after 30 s {:.4}°/s, worst accel-bias error at 60 s {:.4} m/s²",
        worst_g.to_degrees(),
        worst_a
    );
    assert!(worst_g < 0.05f64.to_radians());
    assert!(worst_a < 0.05);
}

/// Position and velocity RMS after 20 s, and the mean NEES of position+velocity.
fn delayed_gps_run(told_delay_ms: f64, seed: u64) -> (f64, f64, f64) {
    let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    let mut params = sensors.matched_params();
    params.gps_delay = told_delay_ms;
    let mut w = World::new(Manoeuvre::figure_eight(), sensors, seed);
    let mut ekf = flying_ekf(&w, &params);
    let (mut ep, mut ev, mut nz, mut n) = (Vec::new(), Vec::new(), 0.0, 0);
    let pv: Vec<usize> = (0..6).collect();
    for k in 0..(90.0 * 250.0) as usize {
        let tick = w.step(&mut ekf);
        if tick.truth.t > 20.0 {
            let e = ekf.estimate();
            ep.push(math::norm(math::sub(e.position_m, tick.truth.p)));
            ev.push(math::norm(math::sub(e.velocity_m_s, tick.truth.v)));
            if k % 25 == 0 {
                let td = ekf.delayed_time_s().expect("running");
                let tr = w.traj.truth(td);
                let (bg, ba, bb) = w.biases_at(td);
                let err = error_state(ekf.delayed_state().expect("running"), &tr, bg, ba, bb);
                nz += nees(ekf.covariance().expect("running").matrix(), &err, &pv);
                n += 1;
            }
        }
    }
    (rms(&ep), rms(&ev), nz / n as f64)
}

#[test]
fn given_gps_with_100ms_latency_when_filter_told_the_delay_then_it_beats_one_told_zero() {
    let (p_right, v_right, n_right) = delayed_gps_run(100.0, 21);
    let (p_zero, v_zero, n_zero) = delayed_gps_run(0.0, 21);
    println!(
        "told 100 ms: pos RMS {p_right:.3} m, vel RMS {v_right:.3} m/s, NEES(p,v) {n_right:.1}; \
         told 0: pos RMS {p_zero:.3} m, vel RMS {v_zero:.3} m/s, NEES(p,v) {n_zero:.1} (6 expected)"
    );
    assert!(p_right * 1.5 < p_zero, "position: {p_right} vs {p_zero}");
    assert!(v_right * 1.5 < v_zero, "velocity: {v_right} vs {v_zero}");
    assert!(n_right < 9.0 && n_zero > 2.0 * n_right);
}

#[test]
fn given_a_10s_gps_dropout_in_flight_when_dead_reckoning_then_no_nan_bounded_error_and_recovery() {
    let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    let mut w = World::new(Manoeuvre::figure_eight(), sensors, 31);
    w.gps_outages.push((60.0, 70.0));
    let mut ekf = flying_ekf(&w, &sensors.matched_params());
    let noaid = ekf.params().noaid_timeout_s();
    let (mut max_ratio, mut lost_max, mut saw_dr, mut saw_invalid) = (0.0f64, 0.0f64, false, false);
    let resets0 = ekf.status().resets;
    let mut err_end_of_outage = 0.0;
    for _ in 0..(90.0 * 250.0) as usize {
        let tick = w.step(&mut ekf);
        let e = ekf.estimate();
        let t = tick.truth.t;
        assert!(e
            .position_m
            .iter()
            .chain(&e.velocity_m_s)
            .chain(&e.attitude)
            .all(|v| v.is_finite()));
        let st = ekf.status();
        if (61.0..70.0).contains(&t) {
            let herr = horiz(e.position_m, tick.truth.p);
            let hsd = e.position_std_m[0].hypot(e.position_std_m[1]);
            // The error stays inside the covariance's prediction (3σ of the 2-D error).
            max_ratio = max_ratio.max(herr / hsd);
            saw_dr |= st.control.dead_reckoning;
            lost_max = lost_max.max(st.gps_lost_s.unwrap_or(0.0));
            if st.dead_reckoning_s > noaid + 0.5 {
                saw_invalid |=
                    !ekf.horizontal_valid() && ekf.report().flags & flags::POS_HORIZ_ABS == 0;
            }
            err_end_of_outage = herr;
        }
    }
    let st = ekf.status();
    println!(
        "dropout: max error/σ {max_ratio:.2}, error at end {err_end_of_outage:.2} m, gps lost {lost_max:.1} s, resets {:?} → {:?}",
        resets0, st.resets
    );
    assert!(saw_dr, "dead-reckoning flag during the outage");
    assert!(lost_max > 9.0, "GPS lost for ~10 s reported: {lost_max}");
    assert!(
        saw_invalid,
        "horizontal solution invalid past EKF2_NOAID_TOUT"
    );
    assert!(max_ratio < 3.0, "error beyond 3σ: {max_ratio}");
    assert!(err_end_of_outage < 10.0);
    // Back: GNSS fused again, dead-reckoning over, position reset to GNSS once (outage >
    // EKF2_NOAID_TOUT), the estimate accurate again.
    assert!(!st.control.dead_reckoning && st.control.gps_pos && ekf.horizontal_valid());
    assert_eq!(st.resets.pos_horiz, resets0.pos_horiz + 1);
    let e = ekf.estimate();
    let truth = w.traj.truth(e.time_s);
    assert!(horiz(e.position_m, truth.p) < 1.5);
}

#[test]
fn given_a_20m_gps_glitch_when_fused_then_gate_rejects_it_and_the_estimate_holds() {
    let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    let mut w = World::new(Manoeuvre::figure_eight(), sensors, 41);
    w.gps_glitches.push((50.0, 52.0, [20.0, 0.0, 0.0]));
    let mut ekf = flying_ekf(&w, &sensors.matched_params());
    let mut worst = 0.0f64;
    let mut glitch_flag = false;
    let mut rejected_before = 0;
    for _ in 0..(60.0 * 250.0) as usize {
        let tick = w.step(&mut ekf);
        let t = tick.truth.t;
        if (49.9..50.0).contains(&t) {
            rejected_before = ekf.status().sources.gps_pos.rejected_gate;
        }
        if (50.2..52.2).contains(&t) {
            worst = worst.max(horiz(ekf.estimate().position_m, tick.truth.p));
            glitch_flag |= ekf.report().flags & flags::GPS_GLITCH != 0;
        }
    }
    let st = ekf.status();
    let rejected = st.sources.gps_pos.rejected_gate - rejected_before;
    println!("glitch: {rejected} samples rejected, worst horizontal error {worst:.2} m");
    assert!(rejected >= 18, "≈ 20 glitched samples rejected: {rejected}");
    assert!(worst < 1.0, "estimate must ignore the glitch: {worst}");
    assert!(glitch_flag, "GPS_GLITCH flag while rejecting");
    // After the glitch GNSS is fused again.
    assert!(st.control.gps_pos && !st.faults.reject_gps_pos);
}

#[test]
fn given_non_finite_inputs_when_pushed_then_rejected_counted_and_estimate_bit_identical() {
    let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    let mut clean = World::new(Manoeuvre::figure_eight(), sensors, 51);
    let mut dirty = World::new(Manoeuvre::figure_eight(), sensors, 51);
    dirty.corrupt_at = (1..40).map(|k| k as f64 * 0.75 + 0.001).collect();
    let params = sensors.matched_params();
    let mut a = flying_ekf(&clean, &params);
    let mut b = flying_ekf(&dirty, &params);
    for _ in 0..(30.0 * 250.0) as usize {
        clean.step(&mut a);
        dirty.step(&mut b);
    }
    let (ea, eb) = (a.estimate(), b.estimate());
    assert_eq!(ea, eb, "bad input must change nothing");
    let s = b.status();
    println!(
        "rejected: imu {} gps {} baro {} mag {} mocap {}",
        s.imu.rejected,
        s.sources.gps_pos.rejected_non_finite,
        s.sources.baro.rejected_non_finite,
        s.sources.mag.rejected_non_finite,
        s.sources.ev_pos.rejected_non_finite
    );
    assert_eq!(s.imu.rejected, 2 * 39);
    assert_eq!(s.sources.gps_pos.rejected_non_finite, 2 * 39);
    assert_eq!(s.sources.baro.rejected_non_finite, 2 * 39);
    assert_eq!(s.sources.mag.rejected_non_finite, 2 * 39);
    assert_eq!(s.sources.ev_pos.rejected_non_finite, 2 * 39);
}

#[test]
fn given_mocap_pose_when_fused_then_position_error_within_twice_mocap_sigma() {
    let mut sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    sensors.gps = None;
    sensors.baro = None;
    sensors.mag = None;
    sensors.mocap = Some(MocapConfig {
        rate_hz: 125.0,
        delay_s: 0.008,
        sigma_pos: 0.003,
        sigma_ang: 0.005,
    });
    let mut w = World::new(Manoeuvre::figure_eight(), sensors, 61);
    let mut ekf = flying_ekf(&w, &sensors.matched_params());
    let (mut ep, mut et, mut ey) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..(60.0 * 250.0) as usize {
        let tick = w.step(&mut ekf);
        if tick.truth.t > 5.0 {
            let e = ekf.estimate();
            ep.push(math::norm(math::sub(e.position_m, tick.truth.p)));
            et.push(tilt_error(e.attitude, &tick.truth));
            ey.push(yaw_error(e.attitude, &tick.truth));
        }
    }
    let (p, t, y) = (rms(&ep), rms(&et).to_degrees(), rms(&ey).to_degrees());
    println!(
        "mocap σ 3 mm: position RMS {:.2} mm, tilt RMS {t:.3}°, yaw RMS {y:.3}°",
        p * 1e3
    );
    assert!(p <= 2.0 * 0.003);
    assert!(t < 0.3 && y < 0.3);
    assert!(ekf.status().control.ev_pos && ekf.status().control.ev_att);
}

#[test]
fn given_every_fault_when_run_then_covariance_stays_symmetric_positive_definite() {
    let mut sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    sensors.mocap = Some(MocapConfig {
        rate_hz: 50.0,
        delay_s: 0.02,
        sigma_pos: 0.05,
        sigma_ang: 0.02,
    });
    let mut w = World::new(Manoeuvre::figure_eight(), sensors, 71);
    w.gps_outages.push((20.0, 32.0));
    w.gps_glitches.push((40.0, 41.0, [0.0, 30.0, 5.0]));
    w.corrupt_at = vec![10.0, 25.0, 45.0];
    let mut ekf = flying_ekf(&w, &sensors.matched_params());
    for k in 0..(60.0 * 250.0) as usize {
        w.step(&mut ekf);
        if k % 5 == 0 {
            let p = ekf.covariance().expect("running");
            let m = p.matrix();
            for i in 0..N {
                for j in 0..N {
                    assert_eq!(m[i][j], m[j][i], "asymmetric at step {k}");
                }
            }
            assert!(p.is_positive_definite(), "not PD at step {k}");
        }
    }
}

#[test]
fn given_normal_flight_when_reported_then_estimator_status_is_healthy_and_accurate() {
    let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    let mut w = World::new(Manoeuvre::figure_eight(), sensors, 81);
    let mut ekf = flying_ekf(&w, &sensors.matched_params());
    let mut worst_ratio = 0.0f64;
    for _ in 0..(60.0 * 250.0) as usize {
        let tick = w.step(&mut ekf);
        if tick.truth.t > 20.0 {
            let r = ekf.report();
            worst_ratio = worst_ratio.max(r.vel_ratio.max(r.pos_horiz_ratio).max(r.pos_vert_ratio));
        }
    }
    let r = ekf.report();
    println!("{r:?}, worst test ratio {worst_ratio:.2}");
    let want = flags::ATTITUDE
        | flags::VELOCITY_HORIZ
        | flags::VELOCITY_VERT
        | flags::POS_HORIZ_REL
        | flags::POS_HORIZ_ABS
        | flags::POS_VERT_ABS;
    assert_eq!(r.flags & want, want);
    assert_eq!(
        r.flags & (flags::GPS_GLITCH | flags::ACCEL_ERROR | flags::CONST_POS_MODE),
        0
    );
    assert!(r.pos_horiz_accuracy_m > 0.05 && r.pos_horiz_accuracy_m < 0.5);
    assert!(r.pos_vert_accuracy_m > 0.01 && r.pos_vert_accuracy_m < 0.5);
    assert!(worst_ratio <= 1.0, "a gate-passing run has every ratio ≤ 1");
    let ready = ekf.readiness();
    assert!(ready.converged, "{ready:?}");
}

#[test]
fn given_a_1khz_imu_when_flown_then_accuracy_matches_250hz() {
    let mut out = Vec::new();
    for rate in [250.0, 1000.0] {
        let mut sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
        sensors.imu.rate_hz = rate;
        let mut w = World::new(Manoeuvre::figure_eight(), sensors, 91);
        let mut ekf = flying_ekf(&w, &sensors.matched_params());
        let (mut ep, mut et) = (Vec::new(), Vec::new());
        for _ in 0..(60.0 * rate) as usize {
            let tick = w.step(&mut ekf);
            if tick.truth.t > 20.0 {
                let e = ekf.estimate();
                ep.push(horiz(e.position_m, tick.truth.p));
                et.push(tilt_error(e.attitude, &tick.truth));
            }
        }
        out.push((rms(&ep), rms(&et).to_degrees()));
        assert_eq!(ekf.status().imu.buffer_overruns, 0);
    }
    println!(
        "250 Hz: pos {:.3} m tilt {:.3}°; 1 kHz: pos {:.3} m tilt {:.3}°",
        out[0].0, out[0].1, out[1].0, out[1].1
    );
    assert!(out[1].0 < 0.3 && out[1].1 < 0.2);
    assert!(out[1].0 < 1.5 * out[0].0 && out[1].1 < 1.5 * out[0].1);
}
