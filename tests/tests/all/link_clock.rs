//! Link timeouts count the wall clock (issue 12 item 5, issue 13 item 3): at `--speed 0`
//! the simulation races (a simulated second lasts a few wall milliseconds) while a ground
//! station talks at wall-clock pace. Real binaries, lockstep, the `ground` scenario.
//!
//! - A ground station heartbeating once per wall second while the vehicle hovers: no
//!   GCS-loss failsafe (`FS_GCS_TIMEOUT` = 5 s counts wall seconds), although tens of
//!   simulated seconds pass between heartbeats.
//! - A mission upload whose client answers each request after 0.2 s of wall time (tens of
//!   simulated seconds, far beyond `MIS_RETRY_T` = 0.25 s and `MIS_TIMEOUT` = 5 s of
//!   simulated time) completes.
//!
//! Both reproduce the sim-clock timeouts of the code before the fix.

use crate::common;
use crate::gcs_wire;

use common::*;
use gcs_wire::{command_long, heartbeat, mission_count, mission_waypoint, Gcs};
use std::time::{Duration, Instant};

/// Lockstep ground stack; returns (sim, autopilot, ground station with the vehicle known).
fn ground_stack(name: &str) -> (Proc, Proc, Gcs, std::path::PathBuf) {
    let dir = scratch_dir(name);
    let sim_port = free_udp_port();
    let ground = scenario("ground");
    let mut sim = start_sim(
        sim_port,
        &[
            "--scenario",
            ground.to_str().expect("utf-8"),
            "--speed",
            "0",
            "--duration",
            "100000",
        ],
    );
    let mut gcs = Gcs::bind();
    let remote = gcs.addr().to_string();
    let ap = start_autopilot(
        sim_port,
        &[
            "--gcs-udp",
            &remote,
            "--gcs-bind",
            "127.0.0.1:0",
            "--no-tcp",
            "--data-dir",
            dir.to_str().expect("utf-8"),
        ],
    );
    gcs.wait_vehicle(Duration::from_secs(20));
    assert!(sim.running(), "{}", sim.log());
    (sim, ap, gcs, dir)
}

/// Send COMMAND_LONG until its ACK is ACCEPTED (retries for pre-arm checks); panics after
/// `timeout`.
fn command_accepted(gcs: &mut Gcs, command: u16, params: [f32; 7], timeout: Duration) {
    let end = Instant::now() + timeout;
    loop {
        let seq = gcs.seq();
        gcs.send(&heartbeat(seq));
        let seq = gcs.seq();
        gcs.send(&command_long(seq, command, params));
        let r = gcs.wait_for(Duration::from_millis(500), |f| {
            f.command_ack()
                .filter(|(c, _)| *c == command)
                .map(|(_, r)| r)
        });
        if r == Some(0) {
            return;
        }
        assert!(Instant::now() < end, "command {command}: last result {r:?}");
    }
}

#[test]
fn a_ground_station_heartbeating_at_wall_clock_pace_is_not_lost_at_speed_0() {
    // Given a vehicle taking off in lockstep, and a ground station that heartbeats once per
    // wall second (or every 20 simulated seconds, whichever comes first)
    let (mut sim, mut ap, mut gcs, dir) = ground_stack("gcs-loss-speed0");
    command_accepted(
        &mut gcs,
        400,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        Duration::from_secs(30),
    );
    // DO_SET_MODE: custom, PX4 AUTO (4) . TAKEOFF (2)
    command_accepted(
        &mut gcs,
        176,
        [1.0, 4.0, 2.0, 0.0, 0.0, 0.0, 0.0],
        Duration::from_secs(10),
    );

    // When 200 simulated seconds pass (or 40 s of wall time)
    let wall0 = Instant::now();
    let mut sim_ms: Option<u32> = None;
    let mut hb_sim_ms: Option<u32> = None;
    let mut hb_wall = Instant::now();
    let mut long_gaps = 0;
    let mut texts = Vec::new();
    let mut start_ms = None;
    let mut in_air = false;
    while wall0.elapsed() < Duration::from_secs(40) {
        let frames = gcs.collect(Duration::from_millis(20));
        for f in &frames {
            if let Some(t) = f.attitude_time_ms() {
                sim_ms = Some(sim_ms.map_or(t, |m| m.max(t)));
                start_ms.get_or_insert(t);
            }
            if let Some(t) = f.statustext() {
                texts.push(t);
            }
            // EXTENDED_SYS_STATE.landed_state (2 = in air)
            if f.msg_id == 245 && f.sys == 1 {
                in_air = f.payload[1] == 2;
            }
        }
        let now_ms = sim_ms.unwrap_or(0);
        let sim_gap_ms = now_ms.saturating_sub(hb_sim_ms.unwrap_or(now_ms));
        if hb_sim_ms.is_none()
            || sim_gap_ms >= 20_000
            || hb_wall.elapsed() >= Duration::from_secs(1)
        {
            if sim_gap_ms > 5_000 {
                long_gaps += 1;
            }
            let seq = gcs.seq();
            gcs.send(&heartbeat(seq));
            hb_sim_ms = Some(now_ms);
            hb_wall = Instant::now();
        }
        if now_ms.saturating_sub(start_ms.unwrap_or(now_ms)) > 200_000 {
            break;
        }
    }
    assert!(ap.interrupt(), "{}", ap.log());
    sim.kill();

    // Then (the simulation did race past FS_GCS_TIMEOUT between heartbeats) no link loss
    // was declared, and the vehicle is still in the air
    eprintln!(
        "{long_gaps} heartbeat gaps longer than 5 simulated seconds; simulated {:.1} s in {:.1} s of wall time",
        f64::from(sim_ms.unwrap_or(0).saturating_sub(start_ms.unwrap_or(0))) / 1e3,
        wall0.elapsed().as_secs_f64()
    );
    assert!(
        long_gaps >= 3,
        "the simulation did not race ({long_gaps} long gaps): the test proves nothing"
    );
    assert!(
        !texts.iter().any(|t| t.contains("GCS link lost")),
        "link declared lost: {texts:?}"
    );
    assert!(
        in_air,
        "the vehicle is not in the air at the end: {texts:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_mission_uploaded_at_wall_clock_pace_completes_at_speed_0() {
    // Given a vehicle on the ground in lockstep, and a client on its own port (the default
    // remote gets the telemetry at the racing simulation's pace)
    let (mut sim, mut ap, sink, dir) = ground_stack("mission-speed0");
    let gcs = sink.peer();
    let (lat, lon) = (473_977_420, 85_455_940);

    // When a client uploads 3 waypoints, answering each request after 0.2 s of wall time
    let seq = gcs.seq();
    gcs.send(&mission_count(seq, 3));
    let mut sent = Vec::new();
    let mut acks = Vec::new();
    // (the client keeps reading while it waits, as a real one does: its socket also gets
    // the broadcast telemetry its traffic earns)
    let mut due: Option<(Instant, u16)> = None;
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end && acks.is_empty() {
        for f in gcs.collect(Duration::from_millis(10)) {
            if let Some(r) = f.mission_request() {
                if due.is_none_or(|(_, item)| item != r) {
                    due = Some((Instant::now() + Duration::from_millis(200), r));
                }
            }
            if let Some(a) = f.mission_ack() {
                acks.push(a);
            }
        }
        if let Some((at, item)) = due {
            if Instant::now() >= at {
                let seq = gcs.seq();
                gcs.send(&mission_waypoint(
                    seq,
                    item,
                    lat + i32::from(item) * 100,
                    lon,
                    10.0,
                ));
                // (a re-request after a lost item is answered again, recorded once)
                if sent.last() != Some(&item) {
                    sent.push(item);
                }
                due = None;
            }
        }
    }
    assert!(ap.interrupt(), "{}", ap.log());
    sim.kill();
    let log = ap
        .log()
        .lines()
        .rev()
        .find(|l| l.contains("counters:"))
        .unwrap_or("")
        .to_string();

    // Then the upload completed: every item sent once in order, one ACK, ACCEPTED (0)
    assert_eq!(
        acks,
        vec![0],
        "MISSION_ACK results (items sent {sent:?}); {log}"
    );
    assert_eq!(sent, vec![0, 1, 2]);
    let _ = std::fs::remove_dir_all(&dir);
}
