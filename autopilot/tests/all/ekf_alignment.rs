//! Ground alignment: from still IMU data (tilt from gravity, gyro bias from the mean rate,
//! heading from the magnetometer) and from a 10° attitude error with the configured
//! turn-on biases, the EKF converges within 10 s; a moving vehicle is not aligned.
//!
//! On a still vehicle a horizontal accelerometer bias b_a and a tilt error of −b_a/g give
//! the same specific force: no estimator can separate them until the vehicle rotates or
//! changes thrust. "Converged" therefore means: the predicted specific force matches the
//! measured one within 0.05 m/s² (0.3°: tilt and bias consistent), the remaining tilt
//! error is that ambiguity (≤ |b_a,h|/g + 0.5°: the filter splits the initial error between
//! tilt and bias by their prior uncertainties), heading within 2°, gyro bias within
//! 0.15°/s (from 0.5°/s), and the readiness checks pass. With no horizontal bias the tilt
//! itself converges within 0.5°.

#![allow(clippy::needless_range_loop)] // index loops read like the vector equations

use crate::ekf_common;

use autopilot::estimation::ekf::health::estimator_flags as flags;
use autopilot::estimation::ekf::math::{self, Vec3};
use autopilot::estimation::ekf::predict::GRAVITY_M_S2;
use autopilot::estimation::ekf::state::NominalState;
use autopilot::estimation::ekf::{Ekf, EkfParams, InitialStd};
use ekf_common::*;

const TURN_ON_GYRO: Vec3 = [0.0087, -0.006, 0.005];
const TURN_ON_ACCEL: Vec3 = [0.2, -0.15, 0.1];

fn ground() -> Still {
    Still {
        p: [0.0, 0.0, 0.0],
        euler: [2f64.to_radians(), -1.5f64.to_radians(), 40f64.to_radians()],
    }
}

/// GNSS usable after 1 s of good checks (PX4's default wait, 10 s, would be the whole test).
fn ground_params(s: &Sensors) -> EkfParams {
    let mut p = s.matched_params();
    p.req_gps_h = 1.0;
    p
}

/// Predicted minus true specific force (body), m/s²: how well tilt and accel bias agree.
fn specific_force_residual(
    e: &autopilot::estimation::ekf::EkfEstimate,
    truth: &Truth,
    ba: Vec3,
) -> f64 {
    let g = [0.0, 0.0, GRAVITY_M_S2];
    let pred = math::add(
        math::mat_t_vec(&math::quat_to_rotation(e.attitude), g),
        e.accel_bias_m_s2,
    );
    let real = math::add(math::mat_t_vec(&truth.r, g), ba);
    math::norm(math::sub(pred, real))
}

struct Outcome {
    tilt_deg: f64,
    yaw_deg: f64,
    gyro_bias_err_deg_s: f64,
    force_residual: f64,
    converged_at_s: Option<f64>,
    flags: u16,
}

fn fly_ground(mut ekf: Ekf, sensors: Sensors, seed: u64, until_s: f64) -> Outcome {
    let mut w = World::new(ground(), sensors, seed);
    let mut converged_at = None;
    let mut last = None;
    for _ in 0..(until_s * 250.0) as usize {
        let tick = w.step(&mut ekf);
        if converged_at.is_none() && ekf.readiness().converged {
            converged_at = Some(tick.truth.t);
        }
        last = Some(tick);
    }
    let tick = last.expect("ran");
    let e = ekf.estimate();
    let gb = (0..3)
        .map(|i| (e.gyro_bias_rad_s[i] - tick.gyro_bias[i]).abs())
        .fold(0.0, f64::max);
    Outcome {
        tilt_deg: tilt_error(e.attitude, &tick.truth).to_degrees(),
        yaw_deg: yaw_error(e.attitude, &tick.truth).to_degrees(),
        gyro_bias_err_deg_s: gb.to_degrees(),
        force_residual: specific_force_residual(&e, &tick.truth, tick.accel_bias),
        converged_at_s: converged_at,
        flags: ekf.report().flags,
    }
}

fn ambiguity_deg(accel_bias: Vec3) -> f64 {
    (accel_bias[0].hypot(accel_bias[1]) / GRAVITY_M_S2).to_degrees()
}

fn assert_converged(label: &str, o: &Outcome, accel_bias: Vec3) {
    println!(
        "{label}: tilt error {:.3}° (ambiguity {:.3}°), yaw error {:.3}°, gyro-bias error {:.4}°/s, \
         specific-force residual {:.4} m/s², ready at {:?} s",
        o.tilt_deg, ambiguity_deg(accel_bias), o.yaw_deg, o.gyro_bias_err_deg_s, o.force_residual, o.converged_at_s
    );
    assert!(
        o.tilt_deg <= ambiguity_deg(accel_bias) + 0.5,
        "{label}: tilt"
    );
    assert!(o.yaw_deg.abs() <= 2.0, "{label}: yaw");
    assert!(o.gyro_bias_err_deg_s <= 0.15, "{label}: gyro bias");
    assert!(
        o.force_residual <= 0.05,
        "{label}: tilt and accel bias disagree"
    );
    assert!(
        o.converged_at_s.is_some_and(|t| t <= 10.0),
        "{label}: not ready within 10 s"
    );
    let want = flags::ATTITUDE | flags::POS_HORIZ_ABS | flags::POS_VERT_ABS | flags::VELOCITY_HORIZ;
    assert_eq!(o.flags & want, want, "{label}: flags {:#x}", o.flags);
}

#[test]
fn given_still_vehicle_with_turn_on_biases_when_aligned_from_imu_then_converged_within_10s() {
    for seed in 0..5 {
        let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
        let ekf = Ekf::new(&ground_params(&sensors)).expect("params");
        let o = fly_ground(ekf, sensors, 200 + seed, 10.0);
        assert_converged(&format!("coarse alignment, seed {seed}"), &o, TURN_ON_ACCEL);
    }
}

/// An EKF started on the ground with a 10° attitude error (a rotation of 10° about an
/// oblique axis: roll, pitch and yaw all wrong) and zero biases.
fn ekf_with_10deg_error(sensors: &Sensors, truth: &Truth) -> Ekf {
    let mut ekf = Ekf::new(&ground_params(sensors)).expect("params");
    let axis = [1.0, -1.0, 0.8];
    let err = math::scale(axis, 10f64.to_radians() / math::norm(axis));
    let x = NominalState {
        position_m: truth.p,
        attitude: math::quat_mul(math::quat_from_rotation_vector(err), truth.q),
        ..NominalState::default()
    };
    let std = InitialStd {
        position_m: 2.0,
        velocity_m_s: 0.5,
        tilt_rad: 0.2,
        yaw_rad: 0.3,
        gyro_bias_rad_s: 0.02,
        accel_bias_m_s2: 0.3,
        baro_bias_m: 5.0,
    };
    assert!(ekf.initialise_at(truth.t, &x, &std));
    ekf
}

#[test]
fn given_10deg_attitude_error_and_turn_on_biases_when_on_ground_then_converged_within_10s() {
    for seed in 0..5 {
        let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
        let ekf = ekf_with_10deg_error(&sensors, &ground().truth(0.0));
        let o = fly_ground(ekf, sensors, 300 + seed, 10.0);
        assert_converged(&format!("10° error, seed {seed}"), &o, TURN_ON_ACCEL);
    }
}

#[test]
fn given_10deg_attitude_error_and_no_horizontal_accel_bias_then_tilt_within_half_degree_in_10s() {
    let accel = [0.0, 0.0, 0.1];
    let sensors = Sensors::gps_suite(TURN_ON_GYRO, accel);
    let ekf = ekf_with_10deg_error(&sensors, &ground().truth(0.0));
    let o = fly_ground(ekf, sensors, 400, 10.0);
    assert_converged("10° error, no horizontal bias", &o, accel);
    assert!(o.tilt_deg <= 0.5);
}

#[test]
fn given_moving_vehicle_when_aligning_then_filter_does_not_start() {
    let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    let mut ekf = Ekf::new(&ground_params(&sensors)).expect("params");
    // Accelerating around (several m/s²): the mean specific force is not gravity alone.
    let shaking = Manoeuvre {
        terms: [
            vec![(0.3, 6.0, 0.0)],
            vec![(0.3, 7.0, 1.0)],
            vec![(0.2, 5.0, 0.0)],
        ],
        centre: [0.0, 0.0, 0.5],
        yaw: (0.0, 0.0, 0.5, 3.0),
    };
    let mut w = World::new(shaking, sensors, 500);
    for _ in 0..(5.0 * 250.0) as usize {
        w.step(&mut ekf);
    }
    assert!(!ekf.is_running());
    assert!(!ekf.estimate().valid);
    assert_eq!(ekf.report().flags, 0);
    assert!(!ekf.readiness().converged);
}

#[test]
fn given_ground_alignment_before_gnss_when_waiting_then_constant_position_mode_is_reported() {
    let sensors = Sensors::gps_suite(TURN_ON_GYRO, TURN_ON_ACCEL);
    let mut p = sensors.matched_params();
    p.req_gps_h = 10.0; // PX4's wait
    let mut ekf = Ekf::new(&p).expect("params");
    let mut w = World::new(ground(), sensors, 600);
    let mut seen_const = false;
    for k in 0..(12.0 * 250.0) as usize {
        w.step(&mut ekf);
        let t = k as f64 / 250.0;
        if (2.0..9.0).contains(&t) {
            let f = ekf.report().flags;
            seen_const |= f & flags::CONST_POS_MODE != 0;
            assert_eq!(
                f & flags::POS_HORIZ_ABS,
                0,
                "no absolute position before GNSS is used"
            );
            assert!(!ekf.readiness().converged);
        }
    }
    assert!(seen_const);
    assert!(
        ekf.status().control.gps_pos,
        "GNSS in use after EKF2_REQ_GPS_H"
    );
}
