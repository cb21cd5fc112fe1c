//! End-to-end acceptance tests of SITL (issue 4): the real `sim_bridge` and `autopilot`
//! binaries over UDP in lockstep at full speed.
//!
//! - Case 1 settles over UDP with the in-process bounds (last 10 s: swing < 2°, position
//!   error < 10 cm) and follows the in-process trajectory from the same seed to within what
//!   the float32 wire format allows.
//! - 5 % of the HIL datagrams dropped in each direction (the fault relay between the two): no
//!   crash, no hang, resends counted, and — lockstep — the very same trajectory.
//! - Thousands of malformed datagrams sent to both ports: counted, ignored, same trajectory.
//! - Killing and restarting `sim_bridge` mid-run: the autopilot reports it, resets on the
//!   new run's time and flies it; killing and restarting the autopilot: the simulator waits.

use crate::common;

use crate::faults::relay::{Faults, Relay, RelayCounts, SplitMix};
use common::*;
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::thread::JoinHandle;
use std::time::Duration;

const HOVER: [f64; 3] = [0.0, 0.0, 10.0];

fn case1() -> String {
    scenario("case1").to_str().expect("utf-8 path").to_string()
}

/// Fly Case 1 for `duration` s over UDP (`sim_args`/`ap_args` extra), optionally through a
/// proxy (`via`: the port the autopilot talks to instead of the simulator's). Returns the
/// trace and both processes (exited).
fn fly_sitl(
    sim_port: u16,
    via: Option<u16>,
    duration: &str,
    trace: &Path,
    sim_args: &[&str],
    ap_args: &[&str],
) -> (Vec<TraceRow>, Proc, Proc) {
    let c1 = case1();
    let mut args = vec![
        "--scenario",
        c1.as_str(),
        "--duration",
        duration,
        "--trace",
        trace.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(sim_args);
    let mut sim = start_sim(sim_port, &args);
    let mut a = vec!["--scenario", c1.as_str()];
    a.extend_from_slice(ap_args);
    let mut ap = start_autopilot(via.unwrap_or(sim_port), &a);
    let sim_ok = sim.wait_exit(Duration::from_secs(300));
    let ap_ok = ap.interrupt();
    assert_eq!(sim_ok, Some(true), "sim_bridge log:\n{}", sim.log());
    assert!(ap_ok, "autopilot log:\n{}", ap.log());
    (read_trace(trace), sim, ap)
}

fn max_position_difference(a: &[TraceRow], b: &[TraceRow]) -> f64 {
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| {
            assert_eq!(x.time_s, y.time_s);
            (0..3)
                .map(|i| (x.position_m[i] - y.position_m[i]).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

#[test]
fn case1_over_udp_settles_and_matches_in_process() {
    // Given Case 1 (ADRC, full model, ideal sensors) flown for 60 s over UDP in lockstep
    let dir = scratch_dir("case1");
    let trace = dir.join("trace.csv");
    let (rows, sim, ap) = fly_sitl(free_udp_port(), None, "60", &trace, &[], &[]);
    assert_eq!(rows.len(), 15_001);
    let s = sim.counters();
    assert_eq!(s["accepted"], 15_001.0);
    assert_eq!(ap.counters()["ticks"], 15_001.0);

    // Then it settles with the in-process bounds: last 10 s swing < 2°, error < 10 cm
    let (swing, err) = worst_in(&rows, HOVER, 50.0, 60.0);
    assert!(
        swing < 2.0 && err < 0.10,
        "last 10 s: max swing {swing:.3}° (< 2), max position error {err:.4} m (< 0.10)"
    );

    // And it follows the in-process run of the same scenario and seed. The only differences
    // are the float32 wire values (state ≈ 6e-8 relative, ~1 µm at 10 m; swing and angles
    // ~3e-8 rad) and the µs clock, which the stable closed loop keeps small. Measured:
    // 8.6e-7 m and 2.6e-5°; bound 2e-5 m and 2e-3° of swing over the whole 60 s.
    let scn = mission::scenario::Scenario::load(&scenario("case1")).expect("case1");
    let out = mission::inprocess::run(&scn, &mission::inprocess::RunOptions::default())
        .expect("in-process run");
    assert_eq!(out.trace.len(), 15_000);
    let mut max_dp: f64 = 0.0;
    let mut max_dswing: f64 = 0.0;
    for (a, b) in rows.iter().zip(out.trace.iter()) {
        assert!((a.time_s - b.time_s).abs() < 1e-9);
        for i in 0..3 {
            max_dp = max_dp.max((a.position_m[i] - b.position_m[i]).abs());
        }
        for i in 0..2 {
            max_dswing = max_dswing.max((a.swing_rad[i] - b.swing_rad[i]).abs());
        }
    }
    eprintln!(
        "SITL vs in-process: max |Δposition| = {max_dp:.3e} m, max |Δswing| = {:.3e}°",
        max_dswing.to_degrees()
    );
    assert!(max_dp < 2e-5, "max position difference {max_dp:e} m");
    assert!(
        max_dswing.to_degrees() < 2e-3,
        "max swing difference {:e}°",
        max_dswing.to_degrees()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn five_percent_datagram_loss_neither_hangs_nor_changes_the_flight() {
    let dir = scratch_dir("loss");
    // Given a clean 20 s reference flight
    let (clean, _, _) = fly_sitl(
        free_udp_port(),
        None,
        "20",
        &dir.join("clean.csv"),
        &[],
        &[],
    );
    // When the same flight goes through a proxy dropping 5 % of the datagrams each way
    // (resend timeout 2 ms so the test stays short)
    let sim_port = free_udp_port();
    let proxy = Relay::start(
        sim_port,
        Faults {
            loss: 50,
            ..Faults::default()
        },
        0xD50F,
    );
    let (lossy, sim, ap) = fly_sitl(
        sim_port,
        Some(proxy.port),
        "20",
        &dir.join("lossy.csv"),
        &["--reply-timeout-ms", "2"],
        &[],
    );
    let RelayCounts {
        dropped, forwarded, ..
    } = proxy.stop();
    // Then datagrams were really lost, the simulator resent frames, the autopilot answered
    // repeats without stepping twice, and every frame was stepped exactly once
    let s = sim.counters();
    let a = ap.counters();
    assert!(dropped > 300, "only {dropped} of {forwarded} dropped");
    assert!(s["resent"] > 100.0, "sim: {s:?}");
    assert!(s["seq_gaps"] > 50.0, "sim: {s:?}"); // replies lost, seen in the MAVLink seq
    assert!(a["repeats"] > 50.0, "autopilot: {a:?}");
    assert_eq!(s["accepted"], 5001.0, "sim: {s:?}");
    assert_eq!(a["frames_stepped"], 5001.0, "autopilot: {a:?}");
    assert_eq!(s["lost_events"], 0.0);
    // And, lockstep, the flight is the very same as without loss.
    assert_eq!(lossy.len(), clean.len());
    assert_eq!(max_position_difference(&clean, &lossy), 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- malformed floods ----

/// Golden frames (tools/golden/make_golden_frames.py).
const GOLDEN_HIL_SENSOR: &str = "fd3d00000c01336b0000804f1200000000000000003f0000803e00001cc10000003e0000803d000000bd000000000000000000000000000000000000000000000000000000003f7020";
const GOLDEN_HEARTBEAT: &str = "fd09000008010100000000000000020c2103039ff2";
const GOLDEN_HIL_ACTUATOR_CONTROLS: &str = "fd5100000701015d0000804f12000000000001000000000000000000003f0000203f0000c03e0000403f000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000a039dd";

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}

/// Datagram `i` of a flood: random bytes, MAVLink-2-looking garbage, truncated frames, bad
/// CRCs, bit flips, valid frames of ids the link does not take, empty datagrams.
fn flood_datagram(i: u64, rng: &mut SplitMix, valid: &[u8], unexpected: &[u8]) -> Vec<u8> {
    match i % 7 {
        0 => (0..1 + rng.next() % 280)
            .map(|_| rng.next() as u8)
            .collect(),
        1 => {
            let mut v: Vec<u8> = (0..12 + rng.next() % 200)
                .map(|_| rng.next() as u8)
                .collect();
            v[0] = 0xFD;
            v
        }
        2 => valid[..(rng.next() as usize % valid.len())].to_vec(),
        3 => {
            let mut v = valid.to_vec();
            let n = v.len();
            v[n - 1] ^= 0x5A;
            v
        }
        4 => {
            let mut v = valid.to_vec();
            let at = 1 + rng.next() as usize % (v.len() - 1);
            v[at] ^= 1 << (rng.next() % 8);
            v
        }
        5 => unexpected.to_vec(),
        _ => Vec::new(),
    }
}

fn flood(target: SocketAddr, count: u64, valid: Vec<u8>, unexpected: Vec<u8>) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let sock = UdpSocket::bind("127.0.0.1:0").expect("bind flood");
        let mut rng = SplitMix(target.port() as u64);
        for i in 0..count {
            let d = flood_datagram(i, &mut rng, &valid, &unexpected);
            let _ = sock.send_to(&d, target);
            // ~3 datagrams per ms: thousands during the flight, without overflowing the
            // receivers' socket buffers (≈ 250 datagrams) if a receiver stalls for 80 ms.
            if i % 3 == 2 {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    })
}

#[test]
fn malformed_floods_to_both_ports_are_counted_and_ignored() {
    let dir = scratch_dir("flood");
    // Given a flight in progress (lockstep, no set duration: stopped with Ctrl-C below)
    let sim_port = free_udp_port();
    let ap_port = free_udp_port();
    let ap_bind = format!("127.0.0.1:{ap_port}");
    let trace = dir.join("flooded.csv");
    let c1 = case1();
    let mut sim = start_sim(
        sim_port,
        &[
            "--scenario",
            &c1,
            "--trace",
            trace.to_str().expect("utf-8 path"),
        ],
    );
    let mut ap = start_autopilot(sim_port, &["--scenario", &c1, "--hil-bind", &ap_bind]);
    assert!(
        wait_for_trace(&trace, 100, Duration::from_secs(60)),
        "the flight does not start"
    );
    // When a third party sends 2000 malformed datagrams to each of the two HIL ports
    let n = 2000;
    let a = flood(
        format!("127.0.0.1:{sim_port}").parse().expect("addr"),
        n,
        hex(GOLDEN_HIL_ACTUATOR_CONTROLS),
        hex(GOLDEN_HIL_SENSOR),
    );
    let b = flood(
        ap_bind.parse().expect("addr"),
        n,
        hex(GOLDEN_HIL_SENSOR),
        hex(GOLDEN_HEARTBEAT),
    );
    let _ = a.join();
    let _ = b.join();
    std::thread::sleep(Duration::from_millis(200));
    assert!(
        sim.running() && ap.running(),
        "a process exited during the flood"
    );
    let sim_ok = sim.interrupt();
    let ap_ok = ap.interrupt();
    assert!(sim_ok, "sim_bridge log:\n{}", sim.log());
    assert!(ap_ok, "autopilot log:\n{}", ap.log());
    let s = sim.counters();
    let a = ap.counters();
    // Then both counted them (the simulator decodes and rejects every one; the autopilot
    // drops datagrams that do not come from the simulator) and ignored them
    let at_least = 0.95 * n as f64; // the kernel may drop a few under load
    assert!(
        s["malformed"] >= at_least && s["malformed"] <= n as f64,
        "sim: {s:?}"
    );
    assert!(
        a["foreign"] >= at_least && a["foreign"] <= n as f64,
        "autopilot: {a:?}"
    );
    assert_eq!(a["malformed"], 0.0, "autopilot: {a:?}");
    // And the flight continued: exactly the flight of a clean run over the same time.
    let flooded = read_trace(&trace);
    assert!(flooded.len() > 250, "only {} frames flown", flooded.len());
    let secs = format!("{}", (flooded.len() as f64 * 0.004).ceil());
    let (clean, _, _) = fly_sitl(
        free_udp_port(),
        None,
        &secs,
        &dir.join("clean.csv"),
        &[],
        &[],
    );
    assert!(clean.len() >= flooded.len());
    assert_eq!(max_position_difference(&clean, &flooded), 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killing_and_restarting_the_simulator_mid_run_resynchronises_the_autopilot() {
    let dir = scratch_dir("sim-restart");
    // A clean 10 s flight: what a fresh simulator + fresh autopilot fly
    let (clean, _, _) = fly_sitl(
        free_udp_port(),
        None,
        "10",
        &dir.join("clean.csv"),
        &[],
        &[],
    );
    // Given a flight in progress
    let port = free_udp_port();
    let c1 = case1();
    let first_trace = dir.join("first.csv");
    let mut sim = start_sim(
        port,
        &[
            "--scenario",
            &c1,
            "--trace",
            first_trace.to_str().expect("utf-8"),
        ],
    );
    let mut ap = start_autopilot(port, &["--scenario", &c1]);
    assert!(
        wait_for_trace(&first_trace, 500, Duration::from_secs(60)),
        "the first run does not fly"
    );
    // When the simulator is killed, stays away for 1.5 s and comes back on the same port
    sim.kill();
    std::thread::sleep(Duration::from_millis(1500));
    assert!(ap.running(), "the autopilot exited without its simulator");
    let trace = dir.join("second.csv");
    let mut sim2 = start_sim(
        port,
        &[
            "--scenario",
            &c1,
            "--duration",
            "10",
            "--trace",
            trace.to_str().expect("utf-8"),
        ],
    );
    let sim2_ok = sim2.wait_exit(Duration::from_secs(120));
    // Then the autopilot survived, said so, reset on the new run's clock
    assert!(ap.running(), "the autopilot exited");
    let ap_ok = ap.interrupt();
    assert_eq!(
        sim2_ok,
        Some(true),
        "second sim_bridge log:\n{}",
        sim2.log()
    );
    assert!(ap_ok, "autopilot log:\n{}", ap.log());
    let a = ap.counters();
    assert_eq!(a["resets"], 1.0, "autopilot: {a:?}");
    assert!(
        ap.log().contains("simulator not responding"),
        "{}",
        ap.log()
    );
    assert!(
        ap.log().contains("restarted, control reset"),
        "{}",
        ap.log()
    );
    let first = read_trace(&first_trace);
    assert!(
        first.len() > 100,
        "the first run flew only {} frames",
        first.len()
    );
    // And flew the new run exactly as a fresh pair would.
    let second = read_trace(&trace);
    assert_eq!(second.len(), clean.len());
    assert_eq!(max_position_difference(&clean, &second), 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killing_and_restarting_the_autopilot_makes_the_simulator_wait_then_continue() {
    let dir = scratch_dir("ap-restart");
    let port = free_udp_port();
    let c1 = case1();
    let trace = dir.join("trace.csv");
    // Given a flight in progress (lockstep, stopped with Ctrl-C below)
    let mut sim = start_sim(
        port,
        &["--scenario", &c1, "--trace", trace.to_str().expect("utf-8")],
    );
    let mut ap = start_autopilot(port, &["--scenario", &c1]);
    assert!(
        wait_for_trace(&trace, 500, Duration::from_secs(60)),
        "the flight does not start"
    );
    // When the autopilot is killed and a new one starts 1.5 s later
    ap.kill();
    std::thread::sleep(Duration::from_millis(1500));
    assert!(sim.running(), "the simulator exited without its autopilot");
    let mut ap2 = start_autopilot(port, &["--scenario", &c1]);
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        sim.running() && ap2.running(),
        "a process exited after the restart"
    );
    let sim_ok = sim.interrupt();
    let ap2_ok = ap2.interrupt();
    assert!(sim_ok, "sim_bridge log:\n{}", sim.log());
    assert!(ap2_ok, "autopilot log:\n{}", ap2.log());
    // Then the simulator said so and waited (lockstep: its clock stopped)
    let s = sim.counters();
    assert!(s["lost_events"] >= 1.0, "sim: {s:?}");
    assert!(
        sim.log().contains("autopilot not responding, waiting"),
        "{}",
        sim.log()
    );
    // And the new autopilot picked the flight up where it stood: frames continued, the
    // vehicle stayed up and armed.
    let a = ap2.counters();
    assert!(a["frames_stepped"] > 50.0, "autopilot 2: {a:?}");
    let rows = read_trace(&trace);
    for w in rows.windows(2) {
        assert!(
            (w[1].time_s - w[0].time_s - 0.004).abs() < 1e-9,
            "gap at {}",
            w[0].time_s
        );
    }
    for r in &rows[1..] {
        assert!(r.armed, "disarmed at t = {}", r.time_s);
        assert!(
            (r.position_m[2] - 10.0).abs() < 1.0 && r.position_m[0].abs() < 2.0,
            "left the hover at t = {}: {:?}",
            r.time_s,
            r.position_m
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
