//! End-to-end regression tests of the ground-station findings of issue 12, with the real
//! `autopilot` (and `sim_bridge`) binaries over UDP. Each reproduces its finding against the
//! code before the fix:
//!
//! - the peer table amplified: hundreds of spoofed source ports, one 21-byte HEARTBEAT each,
//!   got ~2000× the bytes back in telemetry; now no peer gets more than it asked for, and a
//!   ground station that keeps talking still gets its telemetry;
//! - a parameter save shared the control loop's thread: a save that blocks (here the
//!   temporary file is a FIFO nobody reads) stalled the replies to the simulator; and the
//!   PARAM_SET was echoed before the value was durable;
//! - acknowledged values were lost when the autopilot was killed right after the echo.

use crate::common;
use crate::gcs_wire;

use common::*;
use gcs_wire::{frames, heartbeat, id, param_request_read, param_set, Gcs};
use std::net::UdpSocket;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const REAL32: u8 = 9;

/// The autopilot alone (no simulator: it keeps serving ground stations on its wall-clock
/// fallback clock), sending to `gcs` and bound on an ephemeral port.
fn autopilot_alone(gcs: &Gcs, data_dir: &Path, extra: &[&str]) -> Proc {
    let remote = gcs.addr().to_string();
    let data = data_dir.to_str().expect("utf-8");
    let mut args = vec![
        "--gcs-udp",
        remote.as_str(),
        "--gcs-bind",
        "127.0.0.1:0",
        "--no-tcp",
        "--data-dir",
        data,
    ];
    args.extend_from_slice(extra);
    start_autopilot(free_udp_port(), &args)
}

#[test]
fn spoofed_heartbeats_get_no_more_than_they_asked_for() {
    // Given an autopilot, a ground station that heartbeats at 1 Hz from its own port, and
    // 300 sockets standing for spoofed source ports
    let dir = scratch_dir("amplification");
    let mut sink = Gcs::bind();
    let mut ap = autopilot_alone(&sink, &dir, &[]);
    let vehicle = sink.wait_vehicle(Duration::from_secs(20));
    let honest = UdpSocket::bind("127.0.0.1:0").expect("socket");
    honest.set_nonblocking(true).expect("nonblocking");
    let spoofed: Vec<UdpSocket> = (0..300)
        .map(|_| {
            let s = UdpSocket::bind("127.0.0.1:0").expect("socket");
            s.set_nonblocking(true).expect("nonblocking");
            s
        })
        .collect();

    // When each spoofed port sends one 21-byte HEARTBEAT and the honest one keeps talking
    let hb = heartbeat(0);
    assert_eq!(hb.len(), 21);
    for s in &spoofed {
        s.send_to(&hb, vehicle).expect("send");
    }
    let mut received = vec![0usize; spoofed.len()];
    let mut honest_bytes = 0usize;
    let mut honest_ids = std::collections::BTreeMap::<u32, usize>::new();
    let mut buf = [0u8; 65536];
    let start = Instant::now();
    let mut next_hb = start;
    while start.elapsed() < Duration::from_secs(6) {
        if Instant::now() >= next_hb {
            honest.send_to(&heartbeat(1), vehicle).expect("send");
            next_hb += Duration::from_secs(1);
        }
        // Only the vehicle's datagrams count: an ephemeral port here may have been another
        // test's ground-station port a moment ago, still streamed to by that test's stack
        // (seen once under the full suite: 1197 bytes at one "spoofed" port).
        for (i, s) in spoofed.iter().enumerate() {
            while let Ok((n, from)) = s.recv_from(&mut buf) {
                if from == vehicle {
                    received[i] += n;
                }
            }
        }
        while let Ok((n, from)) = honest.recv_from(&mut buf) {
            if from != vehicle {
                continue;
            }
            honest_bytes += n;
            for f in frames(&buf[..n]) {
                *honest_ids.entry(f.msg_id).or_default() += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(ap.interrupt(), "{}", ap.log());

    // Then no spoofed port got more bytes than it sent, the total amplification is ≤ 1
    let sent = spoofed.len() * hb.len();
    let total: usize = received.iter().sum();
    let worst = received.iter().copied().max().unwrap_or(0);
    eprintln!(
        "spoofed: {sent} bytes in, {total} bytes out (amplification {:.2}×, worst port {worst} bytes); \
         honest peer: {honest_bytes} bytes in 6 s, frames by message id {honest_ids:?}",
        total as f64 / sent as f64
    );
    assert!(
        worst <= hb.len(),
        "a spoofed port got {worst} bytes for a {}-byte HEARTBEAT (total {total} for {sent})",
        hb.len()
    );
    // And the ground station that keeps talking gets its telemetry at the stream rates (the
    // wall-clock fallback, no simulator: no estimate, so no ATTITUDE or position, as PX4;
    // SYS_STATUS at 1 Hz and SERVO_OUTPUT_RAW at 5 Hz over the last 4-5 s)
    let count = |id: u32| honest_ids.get(&id).copied().unwrap_or(0);
    assert!(
        count(1) >= 4 && count(36) >= 20,
        "honest peer: {honest_bytes} bytes, frames by message id {honest_ids:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_blocked_parameter_save_neither_stalls_the_simulator_nor_is_acknowledged_early() {
    // Given Case 1 flying in lockstep, the autopilot's parameter file in a scratch
    // directory whose temporary file is a FIFO nobody reads (a save blocks in open(2))
    let dir = scratch_dir("blocked-save");
    let params = dir.join("ap.params");
    let fifo = dir.join("ap.params.tmp");
    let _ = std::fs::remove_file(&fifo);
    let ok = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("run mkfifo")
        .success();
    assert!(ok, "mkfifo {}", fifo.display());
    let trace = dir.join("trace.csv");
    let sim_port = free_udp_port();
    let c1 = scenario("case1");
    let c1 = c1.to_str().expect("utf-8");
    let mut sim = start_sim(
        sim_port,
        &[
            "--scenario",
            c1,
            "--duration",
            "3600",
            "--speed",
            "0",
            "--trace",
            trace.to_str().expect("utf-8"),
        ],
    );
    let mut gcs = Gcs::bind();
    let remote = gcs.addr().to_string();
    let mut ap = start_autopilot(
        sim_port,
        &[
            "--scenario",
            c1,
            "--params-file",
            params.to_str().expect("utf-8"),
            "--gcs-udp",
            &remote,
            "--gcs-bind",
            "127.0.0.1:0",
            "--no-tcp",
        ],
    );
    gcs.wait_vehicle(Duration::from_secs(20));
    assert!(
        wait_for_trace(&trace, 500, Duration::from_secs(30)),
        "{}",
        sim.log()
    );

    // When a ground station sets ADRC_KP_X = 2.25
    let seq = gcs.seq();
    gcs.send(&param_set(seq, "ADRC_KP_X", 2.25, REAL32));

    // Then while the save is blocked the simulator keeps getting its replies (the trace
    // grows by thousands of exchanges) and the set is not acknowledged
    let echo = |f: &gcs_wire::Frame| {
        f.param_value()
            .filter(|(n, v)| n == "ADRC_KP_X" && *v == 2.25)
            .map(|_| ())
    };
    let early = gcs.wait_for(Duration::from_secs(2), echo);
    let rows = read_trace(&trace).len();
    let progressed = wait_for_trace(&trace, rows + 2500, Duration::from_secs(60));
    let early = early.or_else(|| gcs.wait_for(Duration::from_millis(200), echo));
    assert!(
        progressed,
        "the simulator got no replies while a parameter save was blocked (trace stuck at {rows} rows)"
    );
    assert!(
        early.is_none(),
        "PARAM_VALUE echoed before the value was saved"
    );

    // When the FIFO is read (the save goes on, and fails at fsync: a FIFO cannot be synced)
    let reader = std::thread::spawn({
        let fifo = fifo.clone();
        move || std::fs::read_to_string(&fifo).unwrap_or_default()
    });
    let written = reader.join().expect("reader");
    assert!(
        written.contains("ADRC_KP_X\t2.25"),
        "the save carried the new value: {written}"
    );

    // Then the value is echoed with a warning that it was not saved
    let mut warned = false;
    let echoed = gcs.wait_for(Duration::from_secs(20), |f| {
        if f.statustext().is_some_and(|t| t.contains("not saved")) {
            warned = true;
        }
        echo(f)
    });
    assert!(echoed.is_some(), "no PARAM_VALUE after the save ended");
    let warned = warned
        || gcs
            .wait_for(Duration::from_secs(2), |f| {
                f.statustext()
                    .filter(|t| t.contains("not saved"))
                    .map(|_| ())
            })
            .is_some();
    assert!(warned, "no STATUSTEXT about the failed save");
    assert!(ap.interrupt(), "{}", ap.log());
    sim.kill();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn acknowledged_parameters_survive_a_kill_right_after_the_echo() {
    // Given an autopilot with a parameter file in a scratch directory
    let dir = scratch_dir("kill-after-echo");
    let mut lost = Vec::new();
    let mut acknowledged: Option<f32> = None;
    for i in 0..20u8 {
        let mut gcs = Gcs::bind();
        let mut ap = autopilot_alone(&gcs, &dir, &[]);
        gcs.wait_vehicle(Duration::from_secs(20));
        // (the value acknowledged before the previous kill must be the one loaded)
        if let Some(want) = acknowledged {
            let mut got = None;
            for _ in 0..5 {
                let seq = gcs.seq();
                gcs.send(&param_request_read(seq, "ADRC_KP_X"));
                got = gcs.wait_for(Duration::from_secs(1), |f| {
                    f.param_value()
                        .filter(|(n, _)| n == "ADRC_KP_X")
                        .map(|(_, v)| v)
                });
                if got.is_some() {
                    break;
                }
            }
            let got = got.unwrap_or_else(|| panic!("no PARAM_VALUE; {}", ap.log()));
            if got != want {
                lost.push((i, want, got));
            }
        }
        // When a PARAM_SET is acknowledged and the process is killed (SIGKILL) at once
        let value = 1.0 + 0.05 * f32::from(i);
        let seq = gcs.seq();
        gcs.send(&param_set(seq, "ADRC_KP_X", value, REAL32));
        let echoed = gcs.wait_for(Duration::from_secs(10), |f| {
            f.param_value()
                .filter(|(n, v)| n == "ADRC_KP_X" && *v == value)
                .map(|_| ())
        });
        ap.kill();
        assert!(echoed.is_some(), "no echo of {value}; {}", ap.log());
        acknowledged = Some(value);
    }
    // Then every acknowledged value was there after the restart
    assert!(lost.is_empty(), "acknowledged values lost: {lost:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn heartbeat_frames_parse() {
    // The helper's own frames decode with the mavlink crate (guards the test's encoder).
    let hb = heartbeat(3);
    let mut r = mavlink::MavlinkReader::new(hb.as_slice());
    let (h, m) = r
        .read_any_message::<mavlink::dialects::common::MavMessage>()
        .expect("valid");
    assert_eq!((h.system_id, h.component_id), (255, 190));
    assert!(matches!(
        m,
        mavlink::dialects::common::MavMessage::HEARTBEAT(_)
    ));
    assert_eq!(frames(&hb)[0].msg_id, id::HEARTBEAT);
}

#[test]
fn a_corrupt_parameter_file_is_reported_by_line_and_its_good_values_kept() {
    // Given a parameter file with a good ADRC_KP_X, a renamed parameter and a broken line
    let dir = scratch_dir("corrupt-params");
    std::fs::write(
        dir.join("autopilot.params"),
        "# saved\n1\t1\tADRC_KP_X\t2.75\t9\n1\t1\tNO_LONGER_THERE\t1\t9\n1\t1\tgarbage\n",
    )
    .expect("write");
    // When the autopilot starts on it
    let mut gcs = Gcs::bind();
    let mut ap = autopilot_alone(&gcs, &dir, &[]);
    gcs.wait_vehicle(Duration::from_secs(20));
    // Then it runs with the good value
    let mut got = None;
    for _ in 0..5 {
        let seq = gcs.seq();
        gcs.send(&param_request_read(seq, "ADRC_KP_X"));
        got = gcs.wait_for(Duration::from_secs(1), |f| {
            f.param_value()
                .filter(|(n, _)| n == "ADRC_KP_X")
                .map(|(_, v)| v)
        });
        if got.is_some() {
            break;
        }
    }
    assert!(ap.interrupt(), "{}", ap.log());
    assert_eq!(got, Some(2.75), "{}", ap.log());
    // And its log names each bad line
    let log = ap.log();
    assert!(
        log.contains("line 3: unknown parameter \"NO_LONGER_THERE\""),
        "{log}"
    );
    assert!(
        log.contains("line 4: expected 5 tab-separated fields"),
        "{log}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
