//! Fault tests of the HIL link with the real binaries (issue 12, items 3 and 4): each
//! finding reproduced first, then checked fixed.
//!
//! - HIL datagrams reordered and duplicated (jitter, no loss): never taken as a simulator
//!   restart (no control-core reset), and — lockstep — the very same flight as a clean one;
//! - 10 % and 30 % loss with reordering: the same flight too (lockstep resends), in both
//!   directions, the relay seeded;
//! - one sensor frame with an absurd time (9·10¹⁸ µs) from the simulator: dropped and
//!   counted; the ground station keeps its telemetry (HEARTBEAT included), also after the
//!   simulator restarts;
//! - another local process claiming to be the autopilot (HEARTBEAT from system 1/1 on
//!   another port): refused and reported by the simulator while the autopilot is alive;
//!   accepted only once the autopilot has been silent.
//!
//! Every wait is on simulated progress (trace rows, frames answered) or generous.

use crate::common;
use crate::faults;

use common::*;
use faults::relay::{Faults, Relay};
use hil_wire::{Odometry, SensorEncoder, SensorFrame, Swing};
use mavlink::dialects::common::{MavMessage, HEARTBEAT_DATA};
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::time::{Duration, Instant};

fn case1() -> String {
    scenario("case1").to_str().expect("utf-8 path").to_string()
}

/// Fly Case 1 for `duration` s (lockstep), the autopilot talking to `via` (a relay) or to
/// the simulator; returns the trace and both processes' counters.
fn fly(
    duration: &str,
    trace: &Path,
    relay: Option<(Faults, u64)>,
) -> (
    Vec<TraceRow>,
    Proc,
    Proc,
    Option<faults::relay::RelayCounts>,
) {
    fly_with(duration, trace, relay, &[])
}

/// [`fly`] with more autopilot arguments.
fn fly_with(
    duration: &str,
    trace: &Path,
    relay: Option<(Faults, u64)>,
    autopilot_args: &[&str],
) -> (
    Vec<TraceRow>,
    Proc,
    Proc,
    Option<faults::relay::RelayCounts>,
) {
    let port = free_udp_port();
    let c1 = case1();
    let mut sim = start_sim(
        port,
        &[
            "--scenario",
            &c1,
            "--duration",
            duration,
            "--trace",
            trace.to_str().expect("utf-8"),
        ],
    );
    let r = relay.map(|(f, seed)| Relay::start(port, f, seed));
    let mut args = vec!["--scenario", c1.as_str()];
    args.extend_from_slice(autopilot_args);
    let mut ap = start_autopilot(r.as_ref().map_or(port, |r| r.port), &args);
    let sim_ok = sim.wait_exit(Duration::from_secs(600));
    let ap_ok = ap.interrupt();
    let counts = r.map(Relay::stop);
    assert_eq!(sim_ok, Some(true), "sim_bridge log:\n{}", sim.log());
    assert!(ap_ok, "autopilot log:\n{}", ap.log());
    (read_trace(trace), sim, ap, counts)
}

fn max_position_difference(a: &[TraceRow], b: &[TraceRow]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..3).map(move |i| (x.position_m[i] - y.position_m[i]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn reordered_and_duplicated_hil_frames_never_reset_the_control_core() {
    let dir = scratch_dir("hil-reorder");
    let (clean, _, _, _) = fly("6", &dir.join("clean.csv"), None);
    // Given 20 % of the datagrams arriving late (after a newer one) and 5 % twice
    let faults = Faults {
        loss: 0,
        reorder: 200,
        duplicate: 50,
    };
    let (rows, _sim, ap, counts) = fly("6", &dir.join("jitter.csv"), Some((faults, 7)));
    let counts = counts.expect("relay");
    assert!(
        counts.reordered > 100 && counts.duplicated > 20,
        "{counts:?}"
    );
    // Then no frame is taken for a simulator restart (before the fix: hundreds of resets)
    let a = ap.counters();
    assert_eq!(a["resets"], 0.0, "autopilot: {a:?}");
    // (A late frame is dropped as stale, or, when the simulator's resend of the same frame
    // overtook it, answered again as a repeat: which one depends on timing, not on the code.)
    assert!(
        a["stale"] + a["repeats"] > 0.0,
        "reordered and duplicated frames are dropped or re-answered, and counted: {a:?}"
    );
    // And, lockstep, the flight is the clean one, frame for frame
    assert_eq!(rows.len(), clean.len());
    assert_eq!(max_position_difference(&clean, &rows), 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ten_and_thirty_percent_loss_with_reordering_fly_the_same_flight_in_lockstep() {
    let dir = scratch_dir("hil-loss");
    let (clean, _, _, _) = fly("4", &dir.join("clean.csv"), None);
    for (loss, seed) in [(100u64, 11u64), (300, 12)] {
        let faults = Faults {
            loss,
            reorder: 50,
            duplicate: 20,
        };
        let (rows, sim, ap, counts) = fly(
            "4",
            &dir.join(format!("loss{loss}.csv")),
            Some((faults, seed)),
        );
        let counts = counts.expect("relay");
        let share = counts.dropped as f64 / (counts.dropped + counts.forwarded) as f64;
        assert!(
            (share - loss as f64 / 1000.0).abs() < 0.05,
            "loss {loss}‰: dropped share {share:.3} {counts:?}"
        );
        let s = sim.counters();
        assert!(s["resent"] > 0.0, "lost frames are resent: {s:?}");
        assert_eq!(
            ap.counters()["resets"],
            0.0,
            "loss {loss}‰: {:?}",
            ap.counters()
        );
        assert_eq!(
            rows.len(),
            clean.len(),
            "loss {loss}‰: the trace is complete"
        );
        assert_eq!(max_position_difference(&clean, &rows), 0.0, "loss {loss}‰");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_simulator_declared_lost_in_wall_time_does_not_change_a_lockstep_flight() {
    // The lockstep flight must not depend on wall time. Under heavy CPU load, resend storms
    // (30 % loss, 20 ms resend timer) and a descheduled simulator or relay can leave the
    // autopilot without any frame for its `--sim-timeout-ms` (1 s): it declares the
    // simulator lost. Before the fix that cut the motors for good in the commander, or
    // (external source) rebuilt the control core at the next frame, so the trajectory
    // differed (3.2 mm once in three runs at load 12). A 25 ms timeout makes every pair of
    // consecutive losses such an event, so this reproduces it on an idle machine.
    let dir = scratch_dir("hil-lost-lockstep");
    let (clean, _, _, _) = fly("4", &dir.join("clean.csv"), None);
    let faults = Faults {
        loss: 300,
        reorder: 50,
        duplicate: 20,
    };
    let (rows, _sim, ap, _) = fly_with(
        "4",
        &dir.join("lost.csv"),
        Some((faults, 12)),
        &["--sim-timeout-ms", "25"],
    );
    // Given the simulator declared lost (and back) during the flight
    let log = ap.log();
    assert!(
        log.contains("simulator not responding") && log.contains("simulator back"),
        "the loss path is exercised: {log}"
    );
    // Then the flight is the clean one, frame for frame
    assert_eq!(ap.counters()["resets"], 0.0, "{:?}", ap.counters());
    assert_eq!(rows.len(), clean.len(), "the trace is complete");
    assert_eq!(max_position_difference(&clean, &rows), 0.0);
    assert!(
        rows.iter()
            .zip(&clean)
            .all(|(r, c)| r.armed == c.armed && r.command == c.command),
        "the same commands reached the plant, the motors never went off"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A stand-in simulator: answers nothing itself, sends frames to the autopilot that talks to
/// it, waits for each reply (lockstep).
struct FakeSim {
    socket: UdpSocket,
    autopilot: SocketAddr,
    encoder: SensorEncoder,
}

impl FakeSim {
    fn start() -> (FakeSim, u16) {
        let socket = UdpSocket::bind("127.0.0.1:0").expect("bind");
        let port = socket.local_addr().expect("addr").port();
        socket
            .set_read_timeout(Some(Duration::from_millis(50)))
            .expect("timeout");
        let placeholder: SocketAddr = "127.0.0.1:9".parse().expect("addr");
        (
            FakeSim {
                socket,
                autopilot: placeholder,
                encoder: SensorEncoder::default(),
            },
            port,
        )
    }

    /// Wait for the autopilot's first datagram (its HEARTBEAT).
    fn wait_autopilot(&mut self) {
        let end = Instant::now() + Duration::from_secs(60);
        let mut buf = [0u8; 512];
        while Instant::now() < end {
            if let Ok((_, src)) = self.socket.recv_from(&mut buf) {
                self.autopilot = src;
                return;
            }
        }
        panic!("no datagram from the autopilot");
    }

    /// Send the frame at `time_usec` and wait for the reply that names it (resending every
    /// 50 ms, as the real simulator does); returns whether it was answered within `patience`.
    fn exchange(&mut self, time_usec: u64, reset: bool, patience: Duration) -> bool {
        let frame = SensorFrame {
            time_usec,
            reset,
            odometry: Some(Odometry::exact(
                time_usec, [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3],
            )),
            swing: Some(Swing::default()),
            ..SensorFrame::default()
        };
        let bytes = self.encoder.encode(&frame).to_vec();
        let end = Instant::now() + patience;
        let mut buf = [0u8; 2048];
        while Instant::now() < end {
            let _ = self.socket.send_to(&bytes, self.autopilot);
            let until = Instant::now() + Duration::from_millis(50);
            while Instant::now() < until {
                let Ok((n, _)) = self.socket.recv_from(&mut buf) else {
                    break;
                };
                for m in hil_wire::decode_autopilot_datagram(&buf[..n]).flatten() {
                    if let hil_wire::AutopilotMessage::Actuator { frame: a, .. } = m {
                        if a.time_usec == time_usec {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

/// Counts the autopilot's HEARTBEATs arriving at a ground-station socket.
fn count_heartbeats(gcs: &UdpSocket, for_how_long: Duration) -> usize {
    let end = Instant::now() + for_how_long;
    let mut buf = [0u8; 2048];
    let mut n = 0;
    while Instant::now() < end {
        if let Ok((len, _)) = gcs.recv_from(&mut buf) {
            // MAVLink 2 frames from system 1 / component 1, message id 0
            let mut at = 0;
            while at + 12 <= len {
                if buf[at] != 0xFD {
                    at += 1;
                    continue;
                }
                let plen = usize::from(buf[at + 1]);
                let id = u32::from_le_bytes([buf[at + 7], buf[at + 8], buf[at + 9], 0]);
                if id == 0 && buf[at + 5] == 1 && buf[at + 6] == 1 {
                    n += 1;
                }
                at += 12 + plen + if buf[at + 2] & 1 != 0 { 13 } else { 0 };
            }
        }
    }
    n
}

#[test]
fn an_absurd_frame_time_does_not_silence_the_ground_station() {
    // Given an autopilot flying from a (stand-in) simulator, telemetry to our GCS socket
    let gcs = UdpSocket::bind("127.0.0.1:0").expect("bind gcs");
    gcs.set_read_timeout(Some(Duration::from_millis(20)))
        .expect("timeout");
    let gcs_addr = gcs.local_addr().expect("addr");
    let (mut sim, sim_port) = FakeSim::start();
    let mut ap = start_autopilot(sim_port, &["--gcs-udp", &gcs_addr.to_string(), "--no-tcp"]);
    sim.wait_autopilot();
    const P: u64 = 4000;
    for k in 0..500 {
        assert!(
            sim.exchange(k * P, k == 0, Duration::from_secs(30)),
            "frame {k} not answered"
        );
    }
    assert!(
        count_heartbeats(&gcs, Duration::from_millis(1500)) >= 1,
        "no telemetry before"
    );
    // When one frame claims time_usec 9·10¹⁸ µs
    let answered = sim.exchange(9_000_000_000_000_000_000, false, Duration::from_millis(300));
    assert!(!answered, "an absurd frame is not answered");
    // Then the next frames are answered, and HEARTBEATs keep coming (1 Hz, sim clock and,
    // between frames, the wall clock)
    for k in 500..1500 {
        assert!(
            sim.exchange(k * P, false, Duration::from_secs(30)),
            "frame {k} not answered after the absurd one"
        );
    }
    let after = count_heartbeats(&gcs, Duration::from_secs(3));
    assert!(
        after >= 2,
        "{after} HEARTBEATs in 3 s after the absurd frame"
    );
    // And after the simulator restarts (frame 0 with the reset flag, resent until answered)
    assert!(
        sim.exchange(0, true, Duration::from_secs(30)),
        "the restarted run is answered"
    );
    for k in 1..500 {
        assert!(
            sim.exchange(k * P, false, Duration::from_secs(30)),
            "new run frame {k}"
        );
    }
    let restarted = count_heartbeats(&gcs, Duration::from_secs(3));
    assert!(
        restarted >= 2,
        "{restarted} HEARTBEATs in 3 s after the restart"
    );
    assert!(ap.interrupt(), "autopilot log:\n{}", ap.log());
    let c = ap.counters();
    assert!(
        c["implausible"] >= 1.0,
        "every copy of the absurd frame is dropped: {c:?}"
    );
    assert_eq!(c["resets"], 1.0, "{c:?}");
}

fn heartbeat_as_autopilot(seq: u8) -> Vec<u8> {
    let mut buf = Vec::new();
    let header = mavlink::MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: seq,
    };
    mavlink::write_v2_msg(
        &mut buf,
        header,
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
    )
    .expect("encode");
    buf
}

#[test]
fn another_process_claiming_to_be_the_autopilot_cannot_take_the_hil_link() {
    let dir = scratch_dir("hil-hijack");
    let port = free_udp_port();
    let c1 = case1();
    let trace = dir.join("trace.csv");
    let mut sim = start_sim(
        port,
        &["--scenario", &c1, "--trace", trace.to_str().expect("utf-8")],
    );
    let mut ap = start_autopilot(port, &["--scenario", &c1]);
    assert!(
        wait_for_trace(&trace, 250, Duration::from_secs(60)),
        "the flight does not start"
    );
    // Given a local process sending HEARTBEATs as system 1 / component 1 to the simulator
    let thief = UdpSocket::bind("127.0.0.1:0").expect("bind");
    thief
        .set_read_timeout(Some(Duration::from_millis(10)))
        .expect("timeout");
    let sim_addr: SocketAddr = format!("127.0.0.1:{port}").parse().expect("addr");
    let mut buf = [0u8; 2048];
    let mut stolen = 0;
    let rows_before = read_trace(&trace).len();
    let end = Instant::now() + Duration::from_secs(2);
    let mut seq = 0u8;
    while Instant::now() < end {
        thief
            .send_to(&heartbeat_as_autopilot(seq), sim_addr)
            .expect("send");
        seq = seq.wrapping_add(1);
        while thief.recv_from(&mut buf).is_ok() {
            stolen += 1;
        }
    }
    // Then it gets no frame, and the flight goes on with the real autopilot
    assert_eq!(stolen, 0, "the claimant received {stolen} datagrams");
    assert!(
        wait_for_trace(&trace, rows_before + 250, Duration::from_secs(60)),
        "the flight stopped"
    );
    // And once the real autopilot is gone (silent for 1 s), a new one may take the link
    ap.kill();
    let end = Instant::now() + Duration::from_secs(20);
    while Instant::now() < end && stolen == 0 {
        thief
            .send_to(&heartbeat_as_autopilot(seq), sim_addr)
            .expect("send");
        seq = seq.wrapping_add(1);
        std::thread::sleep(Duration::from_millis(50));
        while thief.recv_from(&mut buf).is_ok() {
            stolen += 1;
        }
    }
    assert!(
        stolen > 0,
        "a new autopilot is accepted after the old one fell silent"
    );
    assert!(sim.interrupt(), "sim_bridge log:\n{}", sim.log());
    let s = sim.counters();
    assert!(s["claims_refused"] >= 10.0, "{s:?}");
    assert!(
        sim.log().contains("claiming to be the autopilot"),
        "{}",
        sim.log()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
