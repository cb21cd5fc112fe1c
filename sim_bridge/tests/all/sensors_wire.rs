//! End to end, per sensing profile: the real `sim_bridge` binary (`--sensing P`) serves a
//! minimal lockstep autopilot made of `hil_wire`'s own encoder and decoder, and the frames
//! it receives carry exactly the profile's groups: `ideal` the exact ODOMETRY + IMU +
//! swing (today's wire), `mocap` a pose-only ODOMETRY measured 4 ms earlier, `gps`/`rtk`
//! HIL_GPS (measured 100 ms earlier) and the full HIL_SENSOR (mag, baro), no ODOMETRY.
//! No wall-clock bound is tight: the simulator waits for every reply (lockstep).

use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hil_wire::{ActuatorEncoder, ActuatorFrame, OdometrySource, SensorDecoder, SensorFrame};
use sim_bridge::sensors::SensingProfile;

/// Flies `profile` for 0.3 s of simulated time and returns every decoded frame.
fn frames_of(profile: SensingProfile) -> Vec<SensorFrame> {
    let me = UdpSocket::bind("127.0.0.1:0").unwrap();
    let sim_port = {
        let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
        probe.local_addr().unwrap().port()
    };
    let sim_addr = format!("127.0.0.1:{sim_port}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_sim_bridge"))
        .args([
            "--sensing",
            profile.name(),
            "--bind",
            &sim_addr,
            "--duration",
            "0.3",
            "--cpu",
            "none",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start sim_bridge");
    me.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let mut enc = ActuatorEncoder::default();
    let mut dec = SensorDecoder::new();
    let mut frames: Vec<SensorFrame> = Vec::new();
    let mut buf = [0u8; 2048];
    // Generous: only a hung simulator takes this long (each exchange is µs of work).
    let give_up = Instant::now() + Duration::from_secs(120);
    while Instant::now() < give_up {
        if frames.is_empty() {
            let _ = me.send_to(enc.encode_heartbeat(false), &sim_addr);
        }
        let n = match me.recv_from(&mut buf) {
            Ok((n, _)) => n,
            Err(_) => {
                if child.try_wait().unwrap().is_some() {
                    break;
                }
                continue;
            }
        };
        if let Ok(Some(f)) = dec.decode(&buf[..n]) {
            if frames.last().is_none_or(|l| l.time_usec < f.time_usec) {
                frames.push(f);
            }
            let reply = ActuatorFrame {
                time_usec: f.time_usec,
                rotor_command: [0.0; 4],
                armed: false,
                lockstep: true,
            };
            let _ = me.send_to(enc.encode_actuator(&reply), &sim_addr);
        }
        if frames.last().is_some_and(|f| f.time_usec >= 300_000) {
            break;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        frames.last().is_some_and(|f| f.time_usec >= 300_000),
        "{profile}: only {} frames received",
        frames.len()
    );
    frames
}

fn count<T>(frames: &[SensorFrame], get: impl Fn(&SensorFrame) -> Option<T>) -> usize {
    frames.iter().filter(|f| get(f).is_some()).count()
}

#[test]
fn ideal_sends_the_exact_state_imu_and_swing_only() {
    let f = frames_of(SensingProfile::Ideal);
    assert!(f.iter().all(|f| f.imu.is_some()));
    for fr in &f {
        let o = fr.odometry.expect("ODOMETRY every frame");
        assert_eq!(o.source, OdometrySource::Unknown);
        assert!(o.velocity_m_s.is_some() && o.body_rate_rad_s.is_some());
        assert_eq!(o.time_usec, fr.time_usec);
    }
    assert_eq!(count(&f, |f| f.swing), 31); // 100 Hz over [0, 0.3]
    assert_eq!(
        count(&f, |f| f.gps) + count(&f, |f| f.mag) + count(&f, |f| f.baro),
        0
    );
}

#[test]
fn mocap_sends_a_pose_only_odometry_measured_four_ms_earlier() {
    let f = frames_of(SensingProfile::Mocap);
    let poses: Vec<_> = f
        .iter()
        .filter_map(|fr| fr.odometry.map(|o| (fr.time_usec, o)))
        .collect();
    assert_eq!(poses.len(), f.len() - 1, "every frame after the first");
    for (t, o) in poses {
        assert_eq!(o.source, OdometrySource::Mocap);
        assert_eq!(o.time_usec + 4_000, t);
        assert!(o.velocity_m_s.is_none() && o.body_rate_rad_s.is_none());
        let c = o.pose_covariance.expect("pose covariance");
        assert!((c.position_m2[0].sqrt() - 0.002).abs() < 1e-6);
    }
    assert!(f.iter().all(|f| f.imu.is_some()));
    assert_eq!(
        count(&f, |f| f.gps) + count(&f, |f| f.mag) + count(&f, |f| f.baro),
        0
    );
}

fn assert_gnss_frames(profile: SensingProfile, fix_type: u8, eph_m: f64) {
    let f = frames_of(profile);
    assert_eq!(count(&f, |f| f.odometry), 0, "no exact state on the wire");
    assert!(f.iter().all(|f| f.imu.is_some()));
    assert_eq!(count(&f, |f| f.mag), 16); // 50 Hz over [0, 0.3]
    assert_eq!(count(&f, |f| f.baro), 16);
    let gps: Vec<_> = f
        .iter()
        .filter_map(|fr| fr.gps.map(|g| (fr.time_usec, g)))
        .collect();
    // 10 Hz, first fix at 0.1 s (the sample of t = 0): fixes at 0.1, 0.2, 0.3 s
    assert_eq!(gps.len(), 3, "{profile}");
    for (t, g) in gps {
        assert_eq!(g.time_usec + 100_000, t, "latency 100 ms");
        assert_eq!(g.fix_type, fix_type);
        assert_eq!(g.satellites_visible, Some(10));
        assert!((g.eph_m.unwrap() - eph_m).abs() < 0.011);
        // Near PX4's home (Zürich): within a few metres
        assert!((g.lat_deg - 47.397742).abs() < 1e-4 && (g.lon_deg - 8.545594).abs() < 1e-4);
    }
    let b = f.iter().find_map(|f| f.baro).unwrap();
    assert!(
        (b.pressure_pa - 95_598.0).abs() < 200.0,
        "{}",
        b.pressure_pa
    );
    let m = f.iter().find_map(|f| f.mag).unwrap();
    let norm = m.field_gauss.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((norm - 0.4822).abs() < 0.15, "{norm}");
}

#[test]
fn gps_sends_hil_gps_and_the_full_hil_sensor_without_odometry() {
    assert_gnss_frames(SensingProfile::Gps, 3, 0.5);
}

#[test]
fn rtk_sends_an_rtk_fixed_hil_gps() {
    assert_gnss_frames(SensingProfile::Rtk, 6, 0.025);
}
