//! Motion capture: pose of t − latency (exact on the call grid), position and attitude
//! noise with their σ (the attitude error as a rotation vector about body axes).

use sim_bridge::sensors::attitude::rotation_matrix;
use sim_bridge::sensors::{MocapParams, SensingProfile, SensorParams, SensorSuite};
use sim_bridge::truth::Truth;

fn mocap_only(mocap: MocapParams) -> SensorParams {
    let mut p = SensorParams::default();
    p.state.rate_hz = 0.0;
    p.imu.rate_hz = 0.0;
    p.swing.rate_hz = 0.0;
    p.mocap = mocap;
    p
}

fn moving(t: f64) -> Truth {
    let mut tr = Truth {
        time_s: t,
        ..Truth::default()
    };
    tr.vehicle.position_m = [t, 2.0 * t, 10.0];
    tr.vehicle.euler_rad = [0.1, -0.2, 0.5 * t];
    tr
}

#[test]
fn pose_is_the_truth_of_t_minus_latency() {
    // Given the `mocap` profile's tracker with noise off (250 Hz, 4 ms), calls every 4 ms
    let mut m = SensingProfile::Mocap.sensor_params().unwrap().mocap;
    m.noise_enabled = false;
    let mut s = SensorSuite::new(&mocap_only(m), 0);
    let mut n = 0;
    for k in 0..=1000u64 {
        let t = k as f64 * 0.004;
        if let Some(p) = s.sample(&moving(t)).mocap {
            // Then the first pose comes one call late and each is the state 4 ms earlier
            assert!(t >= 0.004 - 1e-12);
            assert!((p.sample_time_s - (t - 0.004)).abs() < 1e-12);
            assert!((p.position_m[0] - (t - 0.004)).abs() < 1e-12, "at {t}");
            assert!((p.euler_rad[2] - 0.5 * (t - 0.004)).abs() < 1e-12);
            n += 1;
        }
    }
    assert_eq!(n, 1000);
}

#[test]
fn position_and_attitude_noise_have_their_sigmas() {
    let m = MocapParams {
        rate_hz: 250.0,
        latency_s: 0.0,
        position_std_m: 0.002,
        attitude_std_rad: 0.006,
        ..MocapParams::default()
    };
    let mut s = SensorSuite::new(&mocap_only(m), 5);
    let n = 40_000u64;
    let (mut pos_sq, mut att_sq) = ([0.0; 3], [0.0; 3]);
    for k in 0..n {
        let truth = moving(k as f64 * 0.004);
        let p = s.sample(&truth).mocap.unwrap();
        assert_eq!((p.position_std_m, p.attitude_std_rad), (0.002, 0.006));
        for (sq, (m, t)) in pos_sq
            .iter_mut()
            .zip(p.position_m.iter().zip(truth.vehicle.position_m))
        {
            *sq += (m - t).powi(2);
        }
        // δ = log(Rᵀ R_meas): for small angles the skew part of Rᵀ R_meas
        let r = rotation_matrix(truth.vehicle.euler_rad);
        let q = rotation_matrix(p.euler_rad);
        let mut e = [[0.0; 3]; 3];
        for (a, row) in e.iter_mut().enumerate() {
            for (b, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|c| r[c][a] * q[c][b]).sum();
            }
        }
        let delta = [
            (e[2][1] - e[1][2]) / 2.0,
            (e[0][2] - e[2][0]) / 2.0,
            (e[1][0] - e[0][1]) / 2.0,
        ];
        for (sq, d) in att_sq.iter_mut().zip(delta) {
            *sq += d * d;
        }
    }
    for i in 0..3 {
        let sp = (pos_sq[i] / n as f64).sqrt();
        let sa = (att_sq[i] / n as f64).sqrt();
        assert!((sp / 0.002 - 1.0).abs() < 0.02, "position axis {i}: {sp}");
        assert!((sa / 0.006 - 1.0).abs() < 0.02, "attitude axis {i}: {sa}");
    }
}
