//! End-to-end tests of the `gps` sensing profile over UDP (issue 9): the real `sim_bridge`
//! (raw IMU, magnetometer, barometer, GNSS) and `autopilot` (its EKF flies the vehicle)
//! binaries in lockstep, and a ground station on MAVLink.
//!
//! - On the ground: arming is refused with PX4's `Preflight Fail: …` STATUSTEXT while the
//!   estimate is not good (here: no GNSS fix, a dropout from t = 0); SYS_STATUS marks the
//!   GPS present but unhealthy and the pre-arm check failing; GPS_RAW_INT carries the
//!   receiver's no-fix. With GNSS: the pre-arm check passes once the EKF has converged,
//!   SYS_STATUS reports GPS, gyro, accelerometer, magnetometer, barometer and AHRS healthy
//!   (MAVSDK's "global position ok"), ESTIMATOR_STATUS carries the EKF's solution flags,
//!   HOME_POSITION and GLOBAL_POSITION_INT sit at the `--home` given, and the arm is
//!   accepted.
//! - In flight (an airborne hover, the autopilot flying the scenario's profile on its EKF):
//!   a 10 s GNSS dropout. The estimate dead-reckons (announced), the position-loss failsafe
//!   fires after `EKF2_NOAID_TOUT` + `COM_POS_FS_DELAY` with `COM_POS_FS_ACT` = hold
//!   (announced), the vehicle holds on dead-reckoning without a NaN and stays airborne, and
//!   the estimate is regained when the receiver comes back.
//!
//! Everything waits on the vehicle's state (simulated time), never on wall-clock luck: the
//! wall-clock bounds are generous limits for a loaded machine, not part of the check.

use crate::common;

use common::*;
use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavState, MavType, COMMAND_LONG_DATA,
    HEARTBEAT_DATA,
};
use mavlink::{MavHeader, MavlinkVersion, Message};
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::time::{Duration, Instant};

/// `MAV_SYS_STATUS_SENSOR` bits the tests look at.
const GYRO: u32 = 1;
const ACCEL: u32 = 2;
const MAG: u32 = 4;
const BARO: u32 = 8;
const GPS: u32 = 32;
const AHRS: u32 = 0x20_0000;
const PREARM_CHECK: u32 = 0x1000_0000;
/// `ESTIMATOR_STATUS_FLAGS`: attitude, horizontal velocity, horizontal absolute position.
const EST_ATTITUDE: u16 = 1;
const EST_VEL_HORIZ: u16 = 2;
const EST_POS_HORIZ_ABS: u16 = 16;

/// The home given to the autopilot (and the simulator's default `[sensors.home]`).
const HOME: (f64, f64, f64) = (47.397742, 8.545594, 488.0);

/// A ground station on one UDP port: decodes everything the vehicle sends, sends commands
/// back to the vehicle's address.
struct Station {
    socket: UdpSocket,
    vehicle: Option<SocketAddr>,
    seq: u8,
    texts: Vec<String>,
    last: std::collections::HashMap<u32, MavMessage>,
    acks: Vec<(u16, u8)>,
    /// Newest simulated time stamped on the vehicle's telemetry, s.
    sim_time_s: f64,
}

impl Station {
    fn bind() -> Station {
        let socket = UdpSocket::bind("127.0.0.1:0").expect("gcs socket");
        socket
            .set_read_timeout(Some(Duration::from_millis(20)))
            .expect("timeout");
        Station {
            socket,
            vehicle: None,
            seq: 0,
            texts: Vec::new(),
            last: Default::default(),
            acks: Vec::new(),
            sim_time_s: 0.0,
        }
    }

    fn port(&self) -> u16 {
        self.socket.local_addr().expect("addr").port()
    }

    /// Receive and decode for `d` of wall time.
    fn pump(&mut self, d: Duration) {
        let end = Instant::now() + d;
        let mut buf = [0u8; 4096];
        while Instant::now() < end {
            let Ok((n, src)) = self.socket.recv_from(&mut buf) else {
                continue;
            };
            for (id, sys, payload) in frames(&buf[..n]) {
                if sys != 1 {
                    continue;
                }
                self.vehicle = Some(src);
                let Ok(m) = MavMessage::parse(MavlinkVersion::V2, id, &payload) else {
                    continue;
                };
                match &m {
                    MavMessage::STATUSTEXT(t) => self.texts.push(cstr(&t.text[..])),
                    MavMessage::COMMAND_ACK(a) => {
                        self.acks.push((a.command as u16, a.result as u8))
                    }
                    MavMessage::SYS_STATUS(_) | MavMessage::HEARTBEAT(_) => {}
                    other => {
                        if let Some(t) = time_s(other) {
                            self.sim_time_s = self.sim_time_s.max(t);
                        }
                    }
                }
                self.last.insert(id, m);
            }
        }
    }

    /// Pump until `cond` holds (checked after each 20 ms), or panic after `wall` with `what`.
    fn wait(&mut self, wall: Duration, what: &str, mut cond: impl FnMut(&Station) -> bool) {
        let end = Instant::now() + wall;
        loop {
            self.pump(Duration::from_millis(20));
            if cond(self) {
                return;
            }
            assert!(
                Instant::now() < end,
                "{what}: not within {wall:?}; texts {:?}; sys_status {:?}",
                self.texts,
                self.last.get(&1)
            );
        }
    }

    fn send(&mut self, msg: &MavMessage) {
        let Some(to) = self.vehicle else { return };
        let mut buf = Vec::new();
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        mavlink::write_v2_msg(&mut buf, header, msg).expect("encode");
        let _ = self.socket.send_to(&buf, to);
    }

    fn heartbeat(&mut self) {
        self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }));
    }

    /// COMPONENT_ARM_DISARM(1) until its COMMAND_ACK arrives; its MAV_RESULT.
    fn arm(&mut self) -> u8 {
        for _ in 0..5 {
            self.acks.clear();
            self.heartbeat();
            self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: 1.0,
                command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }));
            let end = Instant::now() + Duration::from_secs(2);
            while Instant::now() < end {
                self.pump(Duration::from_millis(20));
                if let Some(&(_, r)) = self.acks.iter().find(|a| a.0 == 400) {
                    return r;
                }
            }
        }
        panic!("no COMMAND_ACK for the arm; texts {:?}", self.texts);
    }

    fn sys_status(&self) -> Option<(u32, u32, u32)> {
        match self.last.get(&1) {
            Some(MavMessage::SYS_STATUS(s)) => Some((
                s.onboard_control_sensors_present.bits(),
                s.onboard_control_sensors_enabled.bits(),
                s.onboard_control_sensors_health.bits(),
            )),
            _ => None,
        }
    }
}

/// The simulated time a telemetry message carries, s.
fn time_s(m: &MavMessage) -> Option<f64> {
    match m {
        MavMessage::ATTITUDE(a) => Some(f64::from(a.time_boot_ms) * 1e-3),
        MavMessage::LOCAL_POSITION_NED(l) => Some(f64::from(l.time_boot_ms) * 1e-3),
        MavMessage::GLOBAL_POSITION_INT(g) => Some(f64::from(g.time_boot_ms) * 1e-3),
        MavMessage::GPS_RAW_INT(g) => Some(g.time_usec as f64 * 1e-6),
        _ => None,
    }
}

fn cstr(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

/// (message id, source system, payload) of each MAVLink 2 frame of a datagram.
fn frames(mut d: &[u8]) -> Vec<(u32, u8, Vec<u8>)> {
    let mut out = Vec::new();
    while d.len() >= 12 && d[0] == 0xFD {
        let len = d[1] as usize;
        let total = 12 + len + if d[2] & 1 != 0 { 13 } else { 0 };
        if d.len() < total {
            break;
        }
        let id = u32::from_le_bytes([d[7], d[8], d[9], 0]);
        out.push((id, d[5], d[10..10 + len].to_vec()));
        d = &d[total..];
    }
    out
}

/// A scenario file: `base` (a shipped scenario) with GNSS dropouts appended.
fn scenario_with_dropouts(dir: &Path, base: &str, dropouts: &[(f64, f64)]) -> String {
    let mut text = std::fs::read_to_string(scenario(base)).expect("scenario");
    for (start, duration) in dropouts {
        text.push_str(&format!(
            "\n[[plant.disturbance.gps_dropouts]]\nstart_s = {start}\nduration_s = {duration}\n"
        ));
    }
    let path = dir.join(format!("{base}-dropouts.toml"));
    std::fs::write(&path, text).expect("write scenario");
    path.to_str().expect("utf-8").to_string()
}

/// Start the autopilot with a ground-station port and a scratch data directory.
fn autopilot_with_gcs(sim_port: u16, gcs_port: u16, dir: &Path, extra: &[&str]) -> Proc {
    let gcs = format!("127.0.0.1:{gcs_port}");
    let home = format!("{},{},{}", HOME.0, HOME.1, HOME.2);
    let mut a = vec![
        "--gcs-udp",
        gcs.as_str(),
        "--gcs-bind",
        "127.0.0.1:0",
        "--no-tcp",
        "--data-dir",
        dir.to_str().expect("utf-8"),
        "--home",
        home.as_str(),
    ];
    a.extend_from_slice(extra);
    start_autopilot(sim_port, &a)
}

#[test]
fn without_a_gnss_fix_arming_is_refused_with_a_preflight_text() {
    // Given the gps profile on the ground, the receiver without a fix from t = 0 (lockstep)
    let dir = scratch_dir("gps-no-fix");
    let scn = scenario_with_dropouts(&dir, "ground", &[(0.0, 10_000.0)]);
    let mut gcs = Station::bind();
    let sim_port = free_udp_port();
    let mut sim = start_sim(
        sim_port,
        &["--scenario", &scn, "--sensing", "gps", "--speed", "0"],
    );
    let mut ap = autopilot_with_gcs(sim_port, gcs.port(), &dir, &[]);

    // When the filter has run for a while (its attitude is reported) and a ground station arms
    gcs.wait(Duration::from_secs(60), "attitude from the EKF", |g| {
        g.sim_time_s > 20.0 && g.last.contains_key(&30)
    });
    let result = gcs.arm();
    gcs.pump(Duration::from_millis(300));

    // Then the arm is refused with PX4's preflight wording naming the GNSS fix
    assert_ne!(
        result, 0,
        "arm accepted without a fix; texts {:?}",
        gcs.texts
    );
    assert!(
        gcs.texts
            .iter()
            .any(|t| t == "Preflight Fail: GPS fix too low"),
        "texts {:?}",
        gcs.texts
    );
    // And SYS_STATUS: GPS present, not healthy; pre-arm check failing; IMU and AHRS healthy
    let (present, _, health) = gcs.sys_status().expect("SYS_STATUS");
    assert_eq!(present & GPS, GPS, "GPS present: {present:#x}");
    assert_eq!(health & GPS, 0, "GPS unhealthy: {health:#x}");
    assert_eq!(health & PREARM_CHECK, 0, "pre-arm failing: {health:#x}");
    assert_eq!(
        health & (GYRO | ACCEL | AHRS),
        GYRO | ACCEL | AHRS,
        "{health:#x}"
    );
    // And GPS_RAW_INT reports the receiver's no-fix; no position is reported as valid
    match gcs.last.get(&24) {
        Some(MavMessage::GPS_RAW_INT(g)) => {
            assert!((g.fix_type as u8) < 2, "fix {:?}", g.fix_type);
            assert_eq!(g.satellites_visible, 0);
        }
        other => panic!("GPS_RAW_INT: {other:?}"),
    }
    match gcs.last.get(&230) {
        Some(MavMessage::ESTIMATOR_STATUS(e)) => {
            assert_eq!(e.flags.bits() & EST_POS_HORIZ_ABS, 0, "{:?}", e.flags)
        }
        other => panic!("ESTIMATOR_STATUS: {other:?}"),
    }
    assert!(ap.interrupt(), "{}", ap.log());
    assert!(sim.interrupt(), "{}", sim.log());
}

#[test]
fn with_gnss_the_stack_reports_the_estimate_and_arms_once_converged() {
    // Given the gps profile on the ground (lockstep) and a ground station
    let dir = scratch_dir("gps-ready");
    let ground = scenario("ground");
    let mut gcs = Station::bind();
    let sim_port = free_udp_port();
    let mut sim = start_sim(
        sim_port,
        &[
            "--scenario",
            ground.to_str().expect("utf-8"),
            "--sensing",
            "gps",
            "--speed",
            "0",
        ],
    );
    let mut ap = autopilot_with_gcs(sim_port, gcs.port(), &dir, &[]);

    // When the pre-arm check passes (bounded by simulated time: the EKF's alignment and
    // convergence take seconds)
    gcs.wait(Duration::from_secs(90), "pre-arm check", |g| {
        g.sys_status().is_some_and(|s| s.2 & PREARM_CHECK != 0)
    });
    let ready_at = gcs.sim_time_s;
    assert!(ready_at < 60.0, "ready only at {ready_at} s");
    gcs.wait(Duration::from_secs(30), "home and estimator status", |g| {
        g.last.contains_key(&242) && g.last.contains_key(&230) && g.last.contains_key(&33)
    });

    // Then SYS_STATUS reports the gps profile's sensors present, enabled and healthy
    let (present, enabled, health) = gcs.sys_status().expect("SYS_STATUS");
    let sensors = GYRO | ACCEL | MAG | BARO | GPS | AHRS;
    assert_eq!(present & sensors, sensors, "present {present:#x}");
    assert_eq!(enabled & sensors, sensors, "enabled {enabled:#x}");
    assert_eq!(health & sensors, sensors, "health {health:#x}");
    // And no sensor the profile lacks is claimed (vision position, optical flow)
    assert_eq!(present & (128 | 64), 0, "present {present:#x}");
    // And ESTIMATOR_STATUS carries the EKF's solution with consistent innovations
    match gcs.last.get(&230) {
        Some(MavMessage::ESTIMATOR_STATUS(e)) => {
            let want = EST_ATTITUDE | EST_VEL_HORIZ | EST_POS_HORIZ_ABS;
            assert_eq!(e.flags.bits() & want, want, "{:?}", e.flags);
            assert!(e.pos_horiz_ratio < 1.0 && e.vel_ratio < 1.0, "{e:?}");
            assert!(
                e.pos_horiz_accuracy > 0.0 && e.pos_horiz_accuracy < 3.0,
                "{e:?}"
            );
        }
        other => panic!("ESTIMATOR_STATUS: {other:?}"),
    }
    // And HOME_POSITION and GLOBAL_POSITION_INT are at the home given (GNSS σ ≈ 0.5 m:
    // within 5 m = 4.5e-5° of latitude)
    let near = |lat_e7: i32, lon_e7: i32| {
        (f64::from(lat_e7) * 1e-7 - HOME.0).abs() < 4.5e-5
            && (f64::from(lon_e7) * 1e-7 - HOME.1).abs() < 6.7e-5
    };
    match gcs.last.get(&242) {
        Some(MavMessage::HOME_POSITION(h)) => {
            assert!(near(h.latitude, h.longitude), "{h:?}");
            assert!((f64::from(h.altitude) * 1e-3 - HOME.2).abs() < 5.0, "{h:?}");
        }
        other => panic!("HOME_POSITION: {other:?}"),
    }
    match gcs.last.get(&33) {
        Some(MavMessage::GLOBAL_POSITION_INT(g)) => {
            assert!(near(g.lat, g.lon), "{g:?}");
            assert!(g.relative_alt.abs() < 2000, "{g:?}");
        }
        other => panic!("GLOBAL_POSITION_INT: {other:?}"),
    }
    // And the arm is accepted
    assert_eq!(gcs.arm(), 0, "texts {:?}", gcs.texts);
    assert!(ap.interrupt(), "{}", ap.log());
    assert!(sim.interrupt(), "{}", sim.log());
}

/// Case 1's hover (the autopilot flies the scenario's profile on its EKF, gps profile) with
/// a 10 s GNSS dropout from t = 15 s, for `duration` s, autopilot `params`: the station's
/// STATUSTEXTs and the simulator's trace.
fn hover_with_dropout(test: &str, duration: &str, params: &[&str]) -> (Vec<String>, Vec<TraceRow>) {
    let dir = scratch_dir(test);
    let scn = scenario_with_dropouts(&dir, "case1", &[(15.0, 10.0)]);
    let trace = dir.join("trace.csv");
    let mut gcs = Station::bind();
    let sim_port = free_udp_port();
    let mut sim = start_sim(
        sim_port,
        &[
            "--scenario",
            &scn,
            "--sensing",
            "gps",
            "--speed",
            "0",
            "--duration",
            duration,
            "--trace",
            trace.to_str().expect("utf-8"),
        ],
    );
    let mut a = vec!["--scenario", scn.as_str()];
    for p in params {
        a.extend(["--param", p]);
    }
    let mut ap = autopilot_with_gcs(sim_port, gcs.port(), &dir, &a);
    // (the station listens for the whole flight: the STATUSTEXTs)
    let end = Instant::now() + Duration::from_secs(300);
    while sim.running() && Instant::now() < end {
        gcs.pump(Duration::from_millis(100));
    }
    assert_eq!(
        sim.wait_exit(Duration::from_secs(5)),
        Some(true),
        "{}",
        sim.log()
    );
    gcs.pump(Duration::from_millis(300));
    assert!(ap.interrupt(), "{}", ap.log());
    let rows = read_trace(&trace);
    for r in &rows {
        assert!(
            r.position_m
                .iter()
                .chain(&r.velocity_m_s)
                .all(|v| v.is_finite()),
            "{r:?}"
        );
    }
    (gcs.texts, rows)
}

/// The index of text `s` among `texts`.
fn said(texts: &[String], s: &str) -> Option<usize> {
    texts.iter().position(|t| t == s)
}

#[test]
fn a_gnss_dropout_in_flight_dead_reckons_and_fails_safe_by_holding() {
    // Given the hover with the dropout and COM_POS_FS_ACT = 1 (hold), for 40 s
    let (texts, rows) = hover_with_dropout("gps-dropout-hold", "40", &["COM_POS_FS_ACT=1"]);

    // Then the dead-reckoning, the failsafe and the recovery were announced, in order
    let dr = said(&texts, "Position aiding lost: dead-reckoning");
    let fs = said(&texts, "Position lost: failsafe, holding on dead-reckoning");
    let back = said(&texts, "Position estimate regained");
    assert!(
        dr.is_some() && fs.is_some() && back.is_some() && dr < fs && fs < back,
        "texts {texts:?}"
    );
    // And the flight (no NaN: checked) stays airborne and holds near the hover point
    assert!(rows.len() > 9_000, "{} rows", rows.len());
    let (_, worst_before) = worst_in(&rows, [0.0, 0.0, 10.0], 8.0, 15.0);
    let (_, worst_during) = worst_in(&rows, [0.0, 0.0, 10.0], 15.0, 25.0);
    let (_, worst_after) = worst_in(&rows, [0.0, 0.0, 10.0], 32.0, 40.0);
    let lowest = rows
        .iter()
        .map(|r| r.position_m[2])
        .fold(f64::MAX, f64::min);
    eprintln!(
        "hold: hover error before {worst_before:.2} m, dropout {worst_during:.2} m, after \
         {worst_after:.2} m; lowest z {lowest:.2} m"
    );
    assert!(lowest > 5.0, "lowest z {lowest} m");
    assert!(worst_before < 2.5, "before the dropout {worst_before} m");
    assert!(worst_during < 6.0, "dead-reckoning {worst_during} m");
    assert!(worst_after < 2.5, "after the dropout {worst_after} m");
}

#[test]
fn a_gnss_dropout_in_flight_fails_safe_by_landing_by_default() {
    // Given the hover with the dropout and the default COM_POS_FS_ACT = 0 (land), for 60 s
    let (texts, rows) = hover_with_dropout("gps-dropout-land", "60", &[]);

    // Then the failsafe landing was announced, and the touchdown
    let dr = said(&texts, "Position aiding lost: dead-reckoning");
    let fs = said(&texts, "Position lost: failsafe, landing");
    let down = said(&texts, "Landed (position-loss failsafe): motors off");
    assert!(
        dr.is_some() && fs.is_some() && down.is_some() && dr < fs && fs < down,
        "texts {texts:?}"
    );
    // And the vehicle is on the ground, motors off, near where it lost the position
    let last = rows.last().expect("rows");
    let hz = last.position_m[0].hypot(last.position_m[1]);
    eprintln!(
        "land: final z {:.2} m, {hz:.2} m from the hover point",
        last.position_m[2]
    );
    assert!(last.position_m[2] < 0.3, "final {last:?}");
    assert!(
        !last.armed || last.command.iter().all(|&u| u == 0.0),
        "motors {last:?}"
    );
    assert!(hz < 8.0, "landed {hz} m away");
}
