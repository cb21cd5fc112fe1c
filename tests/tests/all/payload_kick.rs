//! End-to-end test of the payload kick (issue 5 item 8): a ground station sends
//! COMMAND_LONG MAV_CMD_USER_1 (31010) to system 1 / component 51 over the autopilot's
//! ground-station UDP link; the autopilot forwards it on the HIL link, the simulator adds
//! (Δθ̇_l, Δφ̇_l) to the swing rates and its COMMAND_ACK comes back to the ground station.
//!
//! Checked: the ACK is MAV_RESULT_ACCEPTED for command 31010, and the simulator's `--trace`
//! shows the swing rates (finite differences of θ_l, φ_l at the 250 Hz exchange rate) jump
//! by the kicked amounts at one exchange, after the send and with no jump that size
//! anywhere else; a kick of 11 rad/s is refused with MAV_RESULT_FAILED.

use crate::common;

use common::*;
use mavlink::dialects::common::{MavCmd, MavMessage, COMMAND_ACK_DATA, COMMAND_LONG_DATA};
use mavlink::{MavHeader, MessageData};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

const KICK: u16 = 31010;
const D_THETA: f32 = 0.3;
const D_PHI: f32 = -0.4;

fn command_long(seq: u8, d_theta: f32, d_phi: f32) -> Vec<u8> {
    let mut buf = Vec::new();
    let header = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: seq,
    };
    let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: d_theta,
        param2: d_phi,
        command: MavCmd::MAV_CMD_USER_1,
        target_system: 1,
        target_component: 51,
        ..Default::default()
    });
    mavlink::write_v2_msg(&mut buf, header, &msg).expect("encode");
    buf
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

/// Send the kick until a COMMAND_ACK for it arrives (3 tries, 1 s each); its MAV_RESULT.
fn kick(gcs: &UdpSocket, vehicle: SocketAddr, d_theta: f32, d_phi: f32) -> u8 {
    let mut buf = [0u8; 2048];
    for attempt in 0..3u8 {
        gcs.send_to(&command_long(attempt, d_theta, d_phi), vehicle)
            .expect("send");
        let end = Instant::now() + Duration::from_secs(1);
        while Instant::now() < end {
            let Ok((n, _)) = gcs.recv_from(&mut buf) else {
                continue;
            };
            for (id, sys, mut p) in frames(&buf[..n]) {
                if id == COMMAND_ACK_DATA::ID && sys == 1 {
                    p.resize(10, 0);
                    if u16::from_le_bytes([p[0], p[1]]) == KICK {
                        return p[2];
                    }
                }
            }
        }
    }
    panic!("no COMMAND_ACK for the kick");
}

#[test]
fn a_ground_station_kick_reaches_the_simulator_and_jumps_the_swing_rates() {
    // Given Case 1 flying over UDP (real time × 2, 9 s) and a ground station on port P
    let dir = scratch_dir("payload-kick");
    let trace = dir.join("trace.csv");
    let gcs = UdpSocket::bind("127.0.0.1:0").expect("gcs socket");
    gcs.set_read_timeout(Some(Duration::from_millis(50)))
        .expect("timeout");
    let gcs_port = gcs.local_addr().expect("addr").port();
    let sim_port = free_udp_port();
    let c1 = scenario("case1");
    let c1 = c1.to_str().expect("utf-8");
    let tr = trace.to_str().expect("utf-8");
    let mut sim = start_sim(
        sim_port,
        &[
            "--scenario",
            c1,
            "--duration",
            "9",
            "--speed",
            "2",
            "--trace",
            tr,
        ],
    );
    let gcs_udp = format!("127.0.0.1:{gcs_port}");
    let data = dir.to_str().expect("utf-8");
    let mut ap = start_autopilot(
        sim_port,
        &[
            "--scenario",
            c1,
            "--gcs-udp",
            &gcs_udp,
            "--gcs-bind",
            "127.0.0.1:0",
            "--no-tcp",
            "--data-dir",
            data,
        ],
    );
    // The vehicle's address: the source of its first HEARTBEAT to us.
    let mut buf = [0u8; 2048];
    let end = Instant::now() + Duration::from_secs(10);
    let vehicle = loop {
        assert!(Instant::now() < end, "no heartbeat; {}", ap.log());
        if let Ok((n, src)) = gcs.recv_from(&mut buf) {
            if frames(&buf[..n]).iter().any(|f| f.0 == 0 && f.1 == 1) {
                break src;
            }
        }
    };
    // ~5 s of flight (1250 exchanges at 250 Hz; the trace is written buffered).
    assert!(
        wait_for_trace(&trace, 1250, Duration::from_secs(15)),
        "{}",
        sim.log()
    );
    let sent_after_s = read_trace(&trace).last().expect("rows").time_s;

    // When it sends the kick (Δθ̇_l = 0.3, Δφ̇_l = −0.4 rad/s), and then one of 11 rad/s
    let accepted = kick(&gcs, vehicle, D_THETA, D_PHI);
    let refused = kick(&gcs, vehicle, 0.0, 11.0);

    // Then the simulator accepted the first and refused the second as invalid
    assert_eq!(accepted, 0, "MAV_RESULT_ACCEPTED; sim log:\n{}", sim.log());
    assert_eq!(refused, 4, "MAV_RESULT_FAILED");
    assert_eq!(sim.wait_exit(Duration::from_secs(30)), Some(true));
    assert!(ap.interrupt(), "{}", ap.log());
    assert!(sim.log().contains("command 31010"), "{}", sim.log());

    // And the trace shows the swing rates jumping by the kick at a single exchange
    let rows = read_trace(&trace);
    let rate = |k: usize, i: usize| {
        (rows[k + 1].swing_rad[i] - rows[k].swing_rad[i]) / (rows[k + 1].time_s - rows[k].time_s)
    };
    let jump = |k: usize, i: usize| rate(k, i) - rate(k - 1, i);
    let (k_kick, _) = (1..rows.len() - 1)
        .map(|k| (k, jump(k, 0).hypot(jump(k, 1))))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("rows");
    let t_kick = rows[k_kick].time_s;
    let (jt, jp) = (jump(k_kick, 0), jump(k_kick, 1));
    eprintln!(
        "kick at t = {t_kick:.3} s (sent after {sent_after_s:.3} s): Δθ̇_l {jt:.4}, Δφ̇_l {jp:.4} rad/s"
    );
    assert!(t_kick >= sent_after_s && t_kick < 8.9, "kick at {t_kick} s");
    assert!(
        (jt - f64::from(D_THETA)).abs() < 0.02 && (jp - f64::from(D_PHI)).abs() < 0.02,
        "jump ({jt}, {jp}) rad/s, kicked ({D_THETA}, {D_PHI})"
    );
    // No other exchange shows a jump of even a fifth of it (0.5 rad/s): the swing's own rate
    // change over one 4 ms exchange is (g/l)·sin θ·dt ≈ 0.03 rad/s at Case 1's 30°, and a
    // reply late in real time (loaded machine) holds the previous command for an exchange,
    // so the next step of the command shows as up to ≈ 0.06 rad/s (measured 0.058).
    let others = (1..rows.len() - 1)
        .filter(|&k| k.abs_diff(k_kick) > 1)
        .map(|k| jump(k, 0).hypot(jump(k, 1)))
        .fold(0.0, f64::max);
    assert!(others < 0.1, "largest other jump {others} rad/s");
}
