//! `SensorFrame::quantised` is exactly what the wire does: for many seeded random frames
//! (every group present or not, measurements of various ages, unknown fields),
//! `decode(encode(f)) == f.quantised()`, the rounding stays within the wire's resolution, and
//! a frame the decoder rejects is an error from `quantised` too.

use crate::common;

use common::SplitMix;
use hil_wire::constants::MAX_MEASUREMENT_AGE_US;
use hil_wire::{
    Baro, Gps, HilDecodeError, Imu, Mag, Odometry, OdometrySource, PoseCovariance, SensorDecoder,
    SensorEncoder, SensorFrame, Swing,
};

fn random_frame(rng: &mut SplitMix, k: u64) -> SensorFrame {
    let t = k * 4000;
    let age = |rng: &mut SplitMix| match rng.next() % 4 {
        0 => 0,
        1 => rng.next() % 200_000,
        2 => MAX_MEASUREMENT_AGE_US + 1 + rng.next() % 1000, // too old: dropped
        _ => rng.next() % 5000,
    };
    let maybe = |rng: &mut SplitMix, lo: f64, hi: f64| {
        let x = rng.uniform(lo, hi);
        rng.coin().then_some(x)
    };
    let odometry = rng.coin().then(|| {
        let a = age(rng);
        let mocap = rng.coin();
        Odometry {
            time_usec: t.saturating_sub(a),
            position_m: rng.vec3(500.0),
            euler_rad: [
                rng.uniform(-3.1, 3.1),
                rng.uniform(-1.5, 1.5),
                rng.uniform(-3.1, 3.1),
            ],
            velocity_m_s: (!mocap).then(|| rng.vec3(20.0)),
            body_rate_rad_s: (!mocap).then(|| rng.vec3(5.0)),
            pose_covariance: rng
                .coin()
                .then(|| PoseCovariance::from_std(rng.uniform(0.0, 0.01), rng.uniform(0.0, 0.01))),
            source: if mocap {
                OdometrySource::Mocap
            } else {
                OdometrySource::Unknown
            },
        }
    });
    let gps = rng.coin().then(|| {
        let a = age(rng);
        Gps {
            time_usec: t.saturating_sub(a),
            fix_type: (rng.next() % 7) as u8,
            lat_deg: rng.uniform(-90.0, 90.0),
            lon_deg: rng.uniform(-180.0, 180.0),
            alt_amsl_m: rng.uniform(-400.0, 9000.0),
            eph_m: maybe(rng, 0.0, 600.0),
            epv_m: maybe(rng, 0.0, 600.0),
            velocity_m_s: rng.vec3(30.0),
            satellites_visible: rng.coin().then(|| (rng.next() % 40) as u8),
            id: 0,
            yaw_rad: maybe(rng, -3.2, 3.2),
        }
    });
    let battery = rng.coin().then(|| hil_wire::Battery {
        voltage_v: rng.uniform(0.0, 100.0),
        current_a: maybe(rng, -5.0, 200.0),
        consumed_mah: maybe(rng, 0.0, 30_000.0),
        energy_j: maybe(rng, 0.0, 2e6),
        remaining: maybe(rng, 0.0, 1.0),
    });
    SensorFrame {
        time_usec: t,
        reset: k == 0,
        battery,
        imu: rng.coin().then(|| Imu {
            specific_force_m_s2: rng.vec3(40.0),
            gyro_rad_s: rng.vec3(10.0),
        }),
        mag: rng.coin().then(|| Mag {
            field_gauss: rng.vec3(0.6),
        }),
        baro: rng.coin().then(|| Baro {
            pressure_pa: rng.uniform(70_000.0, 105_000.0),
            pressure_altitude_m: rng.uniform(-400.0, 3000.0),
            temperature_degc: rng.uniform(-30.0, 45.0),
        }),
        gps,
        odometry,
        swing: rng.coin().then(|| Swing {
            theta_l_rad: rng.uniform(-1.0, 1.0),
            phi_l_rad: rng.uniform(-1.0, 1.0),
        }),
    }
}

fn over_the_wire(f: &SensorFrame) -> Result<Option<SensorFrame>, HilDecodeError> {
    let bytes = SensorEncoder::new(0).encode(f).to_vec();
    SensorDecoder::new().decode(&bytes)
}

#[test]
fn decode_of_encode_is_quantised_for_random_frames() {
    let mut rng = SplitMix(2024);
    for k in 0..3000 {
        let f = random_frame(&mut rng, k);
        let q = f.quantised().expect("finite frame");
        assert_eq!(over_the_wire(&f), Ok(Some(q)), "frame {k}: {f:?}");
    }
}

#[test]
fn the_rounding_stays_within_the_wires_resolution() {
    let mut rng = SplitMix(99);
    let close = |a: &[f64], b: &[f64], tol: f64| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol);
    for k in 0..2000 {
        let f = random_frame(&mut rng, k);
        let q = f.quantised().unwrap();
        if let (Some(a), Some(b)) = (f.imu, q.imu) {
            // float32: 2^-24 relative (|f| ≤ 40 → ≤ 3e-6 absolute).
            assert!(close(&a.specific_force_m_s2, &b.specific_force_m_s2, 3e-6));
            assert!(close(&a.gyro_rad_s, &b.gyro_rad_s, 1e-6));
        }
        if let (Some(a), Some(b)) = (f.baro, q.baro) {
            assert!((a.pressure_pa - b.pressure_pa).abs() <= 0.01);
        }
        if let (Some(a), Some(b)) = (f.gps, q.gps) {
            // 1e-7° → ≤ 5e-8° after rounding; mm; cm/s; cm; 0.01°.
            assert!((a.lat_deg - b.lat_deg).abs() <= 5.1e-8);
            assert!((a.lon_deg - b.lon_deg).abs() <= 5.1e-8);
            assert!((a.alt_amsl_m - b.alt_amsl_m).abs() <= 5e-4 + 1e-9);
            assert!(close(&a.velocity_m_s, &b.velocity_m_s, 5e-3 + 1e-9));
            if let (Some(x), Some(y)) = (a.eph_m, b.eph_m) {
                assert!((x - y).abs() <= 5e-3 + 1e-9);
            }
            match (a.yaw_rad, b.yaw_rad) {
                (Some(x), Some(y)) => {
                    let d = (x - y).rem_euclid(std::f64::consts::TAU);
                    assert!(d.min(std::f64::consts::TAU - d) <= (0.005f64).to_radians() + 1e-9);
                }
                (None, None) => {}
                other => panic!("yaw presence changed: {other:?}"),
            }
        }
        if let (Some(a), Some(b)) = (f.odometry, q.odometry) {
            assert!(close(&a.position_m, &b.position_m, 500.0 * 6e-8));
            assert_eq!(a.velocity_m_s.is_some(), b.velocity_m_s.is_some());
            assert_eq!(a.source, b.source);
            assert_eq!(a.time_usec, b.time_usec);
        }
        // A measurement outside its frame's window is dropped, one inside is kept.
        let kept = |sample: u64| f.time_usec - sample <= MAX_MEASUREMENT_AGE_US;
        assert_eq!(
            q.odometry.is_some(),
            f.odometry.is_some_and(|o| kept(o.time_usec))
        );
        assert_eq!(q.gps.is_some(), f.gps.is_some_and(|g| kept(g.time_usec)));
        assert_eq!(
            (
                q.imu.is_some(),
                q.mag.is_some(),
                q.baro.is_some(),
                q.swing.is_some()
            ),
            (
                f.imu.is_some(),
                f.mag.is_some(),
                f.baro.is_some(),
                f.swing.is_some()
            )
        );
    }
}

#[test]
fn what_the_decoder_rejects_quantised_rejects_too() {
    let mut rng = SplitMix(5);
    let base = random_frame(&mut rng, 10);
    let nan_imu = SensorFrame {
        imu: Some(Imu {
            specific_force_m_s2: [f64::NAN, 0.0, 0.0],
            gyro_rad_s: [0.0; 3],
        }),
        ..base
    };
    let half_known_velocity = SensorFrame {
        odometry: Some(Odometry {
            velocity_m_s: Some([1.0, f64::NAN, 0.0]),
            ..Odometry::default()
        }),
        ..base
    };
    let nan_swing = SensorFrame {
        swing: Some(Swing {
            theta_l_rad: f64::INFINITY,
            phi_l_rad: 0.0,
        }),
        ..base
    };
    for f in [nan_imu, half_known_velocity, nan_swing] {
        let q = f.quantised();
        assert!(q.is_err(), "{f:?}");
        assert_eq!(over_the_wire(&f).map(|_| ()), q.map(|_| ()));
    }
    // A GPS fix integers cannot carry is not sent, and `quantised` drops it the same way.
    let bad_gps = SensorFrame {
        gps: Some(Gps {
            lat_deg: f64::NAN,
            time_usec: base.time_usec,
            ..Gps::default()
        }),
        ..base
    };
    let q = bad_gps.quantised().expect("the rest is fine");
    assert_eq!(q.gps, None);
    assert_eq!(over_the_wire(&bad_gps), Ok(Some(q)));
}

#[test]
fn the_ideal_profiles_exact_state_keeps_float32_precision() {
    // What the paper's `ideal` flights see: every value only rounded to float32 (the
    // attitude through the quaternion), nothing else lost.
    let f = SensorFrame {
        time_usec: 4000,
        odometry: Some(Odometry::exact(
            4000,
            [1.234_567_89, -9.876_543_21, 3.3],
            [0.1, -0.2, 0.3],
            [0.01, -0.02, 1.5],
            [0.4, 0.5, -0.6],
        )),
        ..SensorFrame::default()
    };
    let o = f.quantised().unwrap().odometry.unwrap();
    let want = f.odometry.unwrap();
    let f32_of = |v: [f64; 3]| v.map(|c| f64::from(c as f32));
    assert_eq!(o.position_m, f32_of(want.position_m));
    assert_eq!(o.velocity_m_s, want.velocity_m_s.map(f32_of));
    assert_eq!(o.body_rate_rad_s, want.body_rate_rad_s.map(f32_of));
    for (a, b) in o.euler_rad.iter().zip(want.euler_rad) {
        assert!((a - b).abs() < 2e-7, "{a} vs {b}");
    }
}

#[test]
fn extreme_values_never_panic_and_quantised_still_predicts_the_wire() {
    // Non-finite, huge and out-of-range values in every group: the encoder must not panic,
    // and `quantised` must give exactly what the decoder gives (the same frame, or the same
    // error).
    let specials = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e40,
        -1e40,
        1e6,
        -0.0,
        f64::MIN_POSITIVE,
    ];
    let mut rng = SplitMix(77);
    let pick = |rng: &mut SplitMix, normal: f64| {
        if rng.next() % 3 == 0 {
            specials[(rng.next() % specials.len() as u64) as usize]
        } else {
            normal
        }
    };
    for k in 0..5000 {
        let mut f = random_frame(&mut rng, k + 1);
        if let Some(imu) = f.imu.as_mut() {
            imu.gyro_rad_s[1] = pick(&mut rng, imu.gyro_rad_s[1]);
        }
        if let Some(b) = f.baro.as_mut() {
            b.pressure_pa = pick(&mut rng, b.pressure_pa);
        }
        if let Some(g) = f.gps.as_mut() {
            g.lat_deg = pick(&mut rng, g.lat_deg);
            g.alt_amsl_m = pick(&mut rng, g.alt_amsl_m);
            g.velocity_m_s[0] = pick(&mut rng, g.velocity_m_s[0]);
            g.eph_m = g.eph_m.map(|e| pick(&mut rng, e));
            g.yaw_rad = g.yaw_rad.map(|y| pick(&mut rng, y));
        }
        if let Some(o) = f.odometry.as_mut() {
            o.position_m[2] = pick(&mut rng, o.position_m[2]);
            o.euler_rad[0] = pick(&mut rng, o.euler_rad[0]);
            if let Some(c) = o.pose_covariance.as_mut() {
                c.attitude_rad2[2] = pick(&mut rng, c.attitude_rad2[2]);
            }
        }
        if let Some(s) = f.swing.as_mut() {
            s.phi_l_rad = pick(&mut rng, s.phi_l_rad);
        }
        let wire = over_the_wire(&f).map(|o| o.expect("HIL_SENSOR closes the frame"));
        assert_eq!(wire, f.quantised(), "frame {k}: {f:?}");
    }
}
