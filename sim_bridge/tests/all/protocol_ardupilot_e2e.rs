//! End to end, ArduPilot's SITL JSON interface (issue 14): the real `sim_bridge --protocol
//! ardupilot` serves an ArduPilot stand-in written here from `libraries/SITL/SIM_JSON.cpp`
//! (servo packets laid out by hand: magic, frame_rate, frame_count, pwm[16|32]; answers
//! read with ArduPilot's own framing and `strstr`/`sscanf` parser, `protocol_common::
//! ardupilot_parser`, and as standard JSON).
//!
//! Checked: the first answer and its fields in ArduPilot's frames and units, nothing sent
//! unprompted, lockstep on the frame count (a repeated count answered but not stepped, an
//! older one dropped, a frame-rate change), the hover PWM holding altitude in open loop,
//! ArduCopter's quad X motor order on the plant, malformed datagrams dropped and counted,
//! a restarted ArduPilot (new port, count back to 1) restarting the plant, 32 channels.

use crate::protocol_common;

use std::net::UdpSocket;
use std::time::Duration;

use protocol_common::ardupilot_parser::recv_fdm;
use protocol_common::*;

/// ArduPilot's stand-in: its own UDP socket (a new port per instance, as after a restart).
struct ArduPilot {
    socket: UdpSocket,
    sim: String,
}

/// One parsed answer: ArduPilot's values by key.
type State = std::collections::HashMap<&'static str, Vec<f64>>;

impl ArduPilot {
    fn new(port: u16) -> ArduPilot {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        ArduPilot {
            socket,
            sim: format!("127.0.0.1:{port}"),
        }
    }

    /// `servo_packet_16` / `_32` as ArduPilot's `output_servos` sends it.
    fn packet(count: u32, rate: u16, pwm: &[u16]) -> Vec<u8> {
        let magic: u16 = if pwm.len() == 32 { 29569 } else { 18458 };
        let mut v = Vec::new();
        v.extend_from_slice(&magic.to_le_bytes());
        v.extend_from_slice(&rate.to_le_bytes());
        v.extend_from_slice(&count.to_le_bytes());
        for p in pwm {
            v.extend_from_slice(&p.to_le_bytes());
        }
        v
    }

    fn send(&self, bytes: &[u8]) {
        self.socket.send_to(bytes, &self.sim).unwrap();
    }

    /// The raw answer, `None` after `timeout`.
    fn answer_raw(&self, timeout: Duration) -> Option<Vec<u8>> {
        self.socket.set_read_timeout(Some(timeout)).unwrap();
        let mut buf = [0u8; 4096];
        match self.socket.recv_from(&mut buf) {
            Ok((n, from)) => {
                assert_eq!(
                    from.to_string(),
                    self.sim,
                    "answers come from the JSON port"
                );
                Some(buf[..n].to_vec())
            }
            Err(_) => None,
        }
    }

    /// Send frame `count` (motors 1..4 at `motors`, 16 channels) and parse the answer as
    /// ArduPilot does.
    fn frame(&self, count: u32, rate: u16, motors: [u16; 4]) -> State {
        let mut pwm = [1000u16; 16];
        pwm[..4].copy_from_slice(&motors);
        self.send(&Self::packet(count, rate, &pwm));
        let raw = self.answer_raw(HUNG).expect("an answer");
        parse(&raw)
    }
}

/// ArduPilot's reading of one answer, also checked to be standard JSON.
fn parse(raw: &[u8]) -> State {
    let text = std::str::from_utf8(raw).expect("ASCII");
    let _: serde_json::Value = serde_json::from_str(text.trim()).expect("standard JSON too");
    recv_fdm(raw)
        .expect("framed by newlines")
        .expect("ArduPilot parses it")
        .values
}

fn start(args: &[&str]) -> (Sim, u16) {
    let port = free_udp_port();
    let bind = format!("127.0.0.1:{port}");
    let mut all = vec!["--protocol", "ardupilot", "--bind", &bind];
    all.extend_from_slice(args);
    let mut sim = Sim::start(&all);
    sim.wait_for("waiting for ArduPilot");
    (sim, port)
}

const RATE: u16 = 1200;

#[test]
fn the_first_answer_has_every_field_in_ardupilots_frames_and_units() {
    let (sim, port) = start(&[]);
    let ap = ArduPilot::new(port);
    // Given ArduPilot's first frame (count 0), the vehicle landed at home
    let s = ap.frame(0, RATE, [1000; 4]);
    // Then: time 0 s, at rest: gyro 0 rad/s, accel_body = −g on FRD z (m/s²), at the NED
    // origin, level (quaternion identity, attitude 0), not moving
    assert_eq!(s["timestamp"], vec![0.0]);
    assert_eq!(s["gyro"], vec![0.0; 3]);
    assert!((s["accel_body"][2] + 9.81).abs() < 1e-5 && s["accel_body"][0] == 0.0);
    assert_eq!(s["position"], vec![0.0; 3]);
    assert_eq!(s["quaternion"], vec![1.0, 0.0, 0.0, 0.0]);
    assert_eq!(s["attitude"], vec![0.0; 3]);
    assert_eq!(s["velocity"], vec![0.0; 3]);
    // And the next frame is 1/1200 s later
    let s = ap.frame(1, RATE, [1000; 4]);
    assert!((s["timestamp"][0] - 1.0 / 1200.0).abs() < 1e-12);
    drop(sim);
}

#[test]
fn nothing_is_sent_unprompted_and_a_repeated_count_is_answered_without_a_step() {
    let (sim, port) = start(&[]);
    let ap = ArduPilot::new(port);
    for k in 0..5 {
        ap.frame(k, RATE, [1000; 4]);
    }
    // Given frame 4 answered: no further answer comes without a packet
    assert!(ap.answer_raw(Duration::from_millis(300)).is_none());
    // When ArduPilot resends frame 4 (it did not get our answer)
    let again = ap.frame(4, RATE, [1000; 4]);
    // Then the same instant is answered again: not stepped twice
    assert!((again["timestamp"][0] - 4.0 / 1200.0).abs() < 1e-12);
    // And an older count is dropped, unanswered
    ap.send(&ArduPilot::packet(2, RATE, &[1000; 16]));
    assert!(ap.answer_raw(Duration::from_millis(300)).is_none());
    // And the next count steps once
    let next = ap.frame(5, RATE, [1000; 4]);
    assert!((next["timestamp"][0] - 5.0 / 1200.0).abs() < 1e-12);
    let c = counters(&sim.stop());
    assert_eq!((counter(&c, "repeats"), counter(&c, "stale")), (1, 1));
    assert_eq!(counter(&c, "frames"), 5);
}

#[test]
fn the_hover_pwm_holds_altitude_in_open_loop() {
    // Given the vehicle in the air at 10 m (NED down −10)
    let (sim, port) = start(&["--altitude", "10"]);
    let ap = ArduPilot::new(port);
    let s0 = ap.frame(0, RATE, [1000; 4]);
    assert!((s0["position"][2] + 10.0).abs() < 1e-12);
    // When ArduPilot holds every motor at the hover PWM for 2 s: 1000 + 1000 ·
    // (m_Q + m_l) g / (4 f_max) = 1416.9 → 1417 µs
    let pwm = 1417u16;
    let mut s = s0;
    for k in 1..=2400 {
        s = ap.frame(k, RATE, [pwm; 4]);
    }
    drop(sim);
    // Then after 2 s the altitude moved only by the PWM's rounding: the combined mass
    // accelerates at a = (4 · 0.417 · 10 − 1.7 · 9.81) / 1.7 and z(2 s) = ½ a t²
    let t = s["timestamp"][0];
    assert!((t - 2.0).abs() < 1e-9, "{t}");
    let a = (4.0 * 0.417 * 10.0 - 1.7 * 9.81) / 1.7;
    let climbed = -(s["position"][2] + 10.0);
    assert!(
        (climbed - 0.5 * a * t * t).abs() < 1e-4,
        "climbed {climbed} m, expected {}",
        0.5 * a * t * t
    );
    assert!(
        climbed.abs() < 0.01,
        "hover holds within 1 cm over 2 s: {climbed}"
    );
    // And the vehicle stayed level with no rotation (a symmetric command)
    assert!(s["gyro"].iter().all(|w| w.abs() < 1e-6), "{:?}", s["gyro"]);
}

#[test]
fn arducopter_quad_x_motor_one_is_the_front_right_ccw_rotor() {
    let (sim, port) = start(&["--altitude", "10"]);
    let ap = ArduPilot::new(port);
    ap.frame(0, RATE, [1417; 4]);
    // When motor 1 (servo 1) runs above hover for 0.2 s
    let mut s = ap.frame(1, RATE, [1467, 1417, 1417, 1417]);
    for k in 2..=240 {
        s = ap.frame(k, RATE, [1467, 1417, 1417, 1417]);
    }
    drop(sim);
    // Then (FRD gyro) the vehicle rolls left, pitches up, yaws clockwise seen from above
    let g = &s["gyro"];
    assert!(g[0] < -0.01 && g[1] > 0.01 && g[2] > 1e-4, "{g:?}");
}

#[test]
fn malformed_datagrams_are_dropped_unanswered_and_counted() {
    let (sim, port) = start(&[]);
    let ap = ArduPilot::new(port);
    ap.frame(0, RATE, [1000; 4]);
    // Given a datagram of the wrong length, one with the 32-channel magic in 40 bytes, and
    // one with frame rate 0
    ap.send(b"not a servo packet");
    let mut wrong_magic = ArduPilot::packet(1, RATE, &[1000; 16]);
    wrong_magic[..2].copy_from_slice(&29569u16.to_le_bytes());
    ap.send(&wrong_magic);
    ap.send(&ArduPilot::packet(1, 0, &[1000; 16]));
    // Then none is answered
    assert!(ap.answer_raw(Duration::from_millis(300)).is_none());
    // And the link goes on: frame 1 is answered, 1/1200 s on
    let s = ap.frame(1, RATE, [1000; 4]);
    assert!((s["timestamp"][0] - 1.0 / 1200.0).abs() < 1e-12);
    let c = counters(&sim.stop());
    assert_eq!(counter(&c, "malformed"), 3);
}

#[test]
fn a_restarted_ardupilot_on_a_new_port_restarts_the_plant() {
    let dir = scratch("ardupilot-restart");
    let trace = dir.join("run.csv");
    let (mut sim, port) = start(&["--altitude", "10", "--trace", trace.to_str().unwrap()]);
    // Given an ArduPilot that flew 0.5 s with no thrust (the vehicle fell)
    let first = ArduPilot::new(port);
    let mut s = first.frame(0, RATE, [1000; 4]);
    for k in 1..=600 {
        s = first.frame(k, RATE, [1000; 4]);
    }
    assert!(s["position"][2] > -10.0 + 1.0, "fell: {:?}", s["position"]);
    // When ArduPilot restarts: a new socket, frame count back to 1
    let second = ArduPilot::new(port);
    let s = second.frame(1, RATE, [1000; 4]);
    // Then the plant starts over: t = 0 at 10 m
    assert_eq!(s["timestamp"], vec![0.0]);
    assert!((s["position"][2] + 10.0).abs() < 1e-12);
    sim.wait_for("session 2");
    // And the old instance is no longer answered
    first.send(&ArduPilot::packet(601, RATE, &[1000; 16]));
    assert!(first.answer_raw(Duration::from_millis(300)).is_none());
    let c = counters(&sim.stop());
    assert_eq!((counter(&c, "starts"), counter(&c, "foreign")), (2, 1));
    // And each session has its own trace from t = 0
    assert_eq!(read_trace(&trace).len(), 601);
    assert_eq!(read_trace(&dir.join("run-2.csv"))[0]["time_s"], 0.0);
}

#[test]
fn frame_rate_changes_and_32_channels() {
    let (sim, port) = start(&[]);
    let ap = ArduPilot::new(port);
    // Given 400 Hz frames (physics 1200 Hz: three steps per frame), 32 channels
    ap.send(&ArduPilot::packet(0, 400, &[1000; 32]));
    parse(&ap.answer_raw(HUNG).unwrap());
    ap.send(&ArduPilot::packet(1, 400, &[1000; 32]));
    let s = parse(&ap.answer_raw(HUNG).unwrap());
    assert!((s["timestamp"][0] - 1.0 / 400.0).abs() < 1e-12);
    // When SIM_RATE_HZ goes to 1200 in the run
    let s = ap.frame(2, 1200, [1000; 4]);
    // Then the next frame is one 1200 Hz step
    assert!((s["timestamp"][0] - (1.0 / 400.0 + 1.0 / 1200.0)).abs() < 1e-12);
    let c = counters(&sim.stop());
    assert_eq!(counter(&c, "rate_changes"), 1);
}

#[test]
fn the_payload_telemetry_streams_swing_and_tension_from_its_own_system_id() {
    use mavlink::dialects::common::MavMessage;
    // Given a ground station's port and the vehicle in the air with the payload swung 10°
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    gcs.set_read_timeout(Some(HUNG)).unwrap();
    let gcs_addr = gcs.local_addr().unwrap().to_string();
    let (sim, port) = start(&[
        "--altitude",
        "10",
        "--initial-swing-deg",
        "0",
        "10",
        "--payload-telemetry",
        &gcs_addr,
    ]);
    let ap = ArduPilot::new(port);
    // When ArduPilot flies 0.1 s (telemetry at 50 Hz of simulated time)
    for k in 0..=120 {
        ap.frame(k, RATE, [1417; 4]);
    }
    drop(sim);
    // Then the ground station gets MAVLink 2 from system 51 / component 51: a non-autopilot
    // HEARTBEAT, the swing (φ_l = 10° at first), its rate, the payload offset, the tension
    let mut swing = Vec::new();
    let (mut heartbeat, mut tension, mut taut, mut rel) = (None, None, None, None);
    let mut buf = [0u8; 2048];
    while swing.len() < 5 {
        let (n, _) = gcs.recv_from(&mut buf).expect("telemetry");
        let mut r = mavlink::MavlinkReader::new(&buf[..n]);
        while let Ok((h, m)) = r.read_any_message::<MavMessage>() {
            assert_eq!((h.system_id, h.component_id), (51, 51));
            match m {
                MavMessage::HEARTBEAT(hb) => heartbeat = Some(hb),
                MavMessage::DEBUG_VECT(d) if d.name.to_str() == Ok("SWING") => swing.push(d),
                MavMessage::DEBUG_VECT(d) if d.name.to_str() == Ok("PL_REL_NED") => rel = Some(d),
                MavMessage::NAMED_VALUE_FLOAT(v) if v.name.to_str() == Ok("TENSION") => {
                    tension = Some(v)
                }
                MavMessage::NAMED_VALUE_FLOAT(v) if v.name.to_str() == Ok("TAUT") => taut = Some(v),
                _ => {}
            }
        }
    }
    let hb = heartbeat.expect("HEARTBEAT");
    assert_eq!(
        hb.autopilot,
        mavlink::dialects::common::MavAutopilot::MAV_AUTOPILOT_INVALID
    );
    assert_eq!(swing[0].time_usec, 0);
    assert!(
        (f64::from(swing[0].y) - 10f64.to_radians()).abs() < 1e-6,
        "{:?}",
        swing[0]
    );
    assert!(swing
        .windows(2)
        .all(|w| w[1].time_usec == w[0].time_usec + 20_000));
    assert_eq!(taut.expect("TAUT").value, 1.0);
    assert!(tension.expect("TENSION").value > 4.0);
    // And the payload hangs 0.7 m below-behind the vehicle: NED down component > 0
    let rel = rel.expect("PL_REL_NED");
    let len = (rel.x.powi(2) + rel.y.powi(2) + rel.z.powi(2)).sqrt();
    assert!((len - 0.7).abs() < 1e-3 && rel.z > 0.6, "{rel:?}");
}
