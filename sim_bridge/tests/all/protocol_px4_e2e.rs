//! End to end, PX4's simulator interface (issue 14): the real `sim_bridge --protocol px4`
//! serves a PX4 stand-in written here from PX4's `simulator_mavlink` behaviour (TCP client,
//! HEARTBEAT first, SET_MESSAGE_INTERVAL for HIL_STATE_QUATERNION, HIL_ACTUATOR_CONTROLS with
//! the lockstep flag and `time_usec` = the last HIL_SENSOR's, MAVLink 1 or 2), encoded and
//! decoded with rust-mavlink (an implementation independent of `hil_wire`).
//!
//! Checked: the handshake and frame 0 (reset bit, full groups, hPa), the ack and the ground
//! truth, lockstep (a frame not answered is not stepped, repeated answers do not step
//! twice), the hover command holding altitude in open loop, PX4's x motor order on the
//! plant, zero thrust while disarmed, malformed bytes skipped and counted, and a new
//! session (frame 0 again, a new trace file) when PX4 reconnects.

use crate::protocol_common;

use std::io::Write;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use mavlink::dialects::common::*;
use mavlink::{MavHeader, MavlinkReader, MavlinkVersion};
use protocol_common::*;

/// PX4's stand-in: a TCP client speaking as MAV_SYS_ID 1 / MAV_COMP_ID 1.
struct Px4 {
    out: TcpStream,
    reader: MavlinkReader<TcpStream>,
    seq: u8,
    /// Messages other than HIL_SENSOR received while waiting for one.
    others: Vec<MavMessage>,
}

impl Px4 {
    fn connect(port: u16) -> Px4 {
        let end = Instant::now() + HUNG;
        let stream = loop {
            match TcpStream::connect(("127.0.0.1", port)) {
                Ok(s) => break s,
                Err(e) if Instant::now() < end => {
                    let _ = e;
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(e) => panic!("connect: {e}"),
            }
        };
        stream.set_nodelay(true).unwrap();
        let out = stream.try_clone().unwrap();
        Px4 {
            out,
            reader: MavlinkReader::new(stream),
            seq: 0,
            others: Vec::new(),
        }
    }

    fn header(&mut self) -> MavHeader {
        self.seq = self.seq.wrapping_add(1);
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: self.seq,
        }
    }

    fn send(&mut self, msg: &MavMessage) {
        let h = self.header();
        let mut buf = Vec::new();
        mavlink::write_v2_msg(&mut buf, h, msg).unwrap();
        self.out.write_all(&buf).unwrap();
    }

    fn send_v1(&mut self, msg: &MavMessage) {
        let h = self.header();
        let mut buf = Vec::new();
        mavlink::write_v1_msg(&mut buf, h, msg).unwrap();
        self.out.write_all(&buf).unwrap();
    }

    fn send_raw(&mut self, bytes: &[u8]) {
        self.out.write_all(bytes).unwrap();
    }

    /// PX4's `send_heartbeat`: autopilot 12 (PX4), type 0, armed bit clear.
    fn heartbeat(&mut self) {
        self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GENERIC,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_UNINIT,
            mavlink_version: 3,
        }));
    }

    /// PX4's `request_hil_state_quaternion`: 115 every 5000 µs, target 0/0.
    fn request_ground_truth(&mut self) {
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: 115.0,
            param2: 5000.0,
            command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            ..Default::default()
        }));
    }

    fn actuators_msg(time_usec: u64, motors: [f32; 4], armed: bool) -> MavMessage {
        let mut controls = [0.0f32; 16];
        controls[..4].copy_from_slice(&motors);
        let mut mode = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if armed {
            mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
            time_usec,
            controls,
            mode,
            flags: HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP,
        })
    }

    /// PX4's `send_controls` in lockstep.
    fn actuators(&mut self, time_usec: u64, motors: [f32; 4], armed: bool) {
        self.send(&Self::actuators_msg(time_usec, motors, armed));
    }

    /// The next message, `None` after `timeout` without one.
    fn recv(&mut self, timeout: Duration) -> Option<MavMessage> {
        self.reader
            .get_ref()
            .set_read_timeout(Some(timeout))
            .unwrap();
        match self.reader.read_any_message::<MavMessage>() {
            Ok((_, m)) => Some(m),
            // A timeout, or the simulator closed the connection (its run ended).
            Err(mavlink::error::MessageReadError::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::UnexpectedEof
                ) =>
            {
                None
            }
            Err(e) => panic!("read: {e}"),
        }
    }

    /// The next HIL_SENSOR (others kept in `others`), `None` after `timeout` of silence.
    fn sensor(&mut self, timeout: Duration) -> Option<HIL_SENSOR_DATA> {
        loop {
            match self.recv(timeout)? {
                MavMessage::HIL_SENSOR(s) => return Some(s),
                m => self.others.push(m),
            }
        }
    }

    /// Answer every frame until the simulator has logged that it is in lockstep and `n`
    /// further frames have been answered; returns the first frame left unanswered.
    fn fly_into_lockstep(
        &mut self,
        sim: &mut Sim,
        n: usize,
        motors: [f32; 4],
        armed: bool,
    ) -> HIL_SENSOR_DATA {
        let mut after = 0;
        loop {
            let f = self.sensor(HUNG).expect("frames flow");
            if sim.saw("answers in lockstep") {
                if after == n {
                    return f;
                }
                after += 1;
            }
            self.actuators(f.time_usec, motors, armed);
        }
    }
}

fn start(args: &[&str]) -> (Sim, u16) {
    let port = free_tcp_port();
    let bind = format!("127.0.0.1:{port}");
    let mut all = vec!["--protocol", "px4", "--bind", &bind];
    all.extend_from_slice(args);
    let mut sim = Sim::start(&all);
    sim.wait_for("waiting for PX4 on tcp://");
    (sim, port)
}

const RESET: u32 = 1 << 31;
/// Accel + gyro + mag + abs_pressure + pressure_alt + temperature.
const FULL_GROUPS: u32 = 0b111_111_111 | (1 << 9) | (1 << 11) | (1 << 12);

#[test]
fn handshake_frame_zero_ack_ground_truth_and_gps() {
    let (mut sim, port) = start(&[]);
    let mut px4 = Px4::connect(port);
    sim.wait_for("waiting for its HEARTBEAT");
    // Given a connection without a HEARTBEAT: nothing is sent
    assert!(px4.recv(Duration::from_millis(300)).is_none());
    // When PX4 says hello and asks for its ground truth
    px4.heartbeat();
    px4.request_ground_truth();
    // Then frame 0 comes: time 0, the reset bit, all of the gps profile's groups
    let f0 = px4.sensor(HUNG).expect("frame 0");
    assert_eq!(f0.time_usec, 0);
    let bits = f0.fields_updated.bits();
    assert_eq!(bits & RESET, RESET, "{bits:#x}");
    assert_eq!(bits & FULL_GROUPS, FULL_GROUPS, "{bits:#x}");
    // And the barometer is in hPa (home 488 m MSL: ~955 hPa), the IMU in m/s² FRD at rest
    assert!(
        (940.0..970.0).contains(&f0.abs_pressure),
        "{}",
        f0.abs_pressure
    );
    assert!((f0.zacc + 9.81).abs() < 1.0, "zacc {}", f0.zacc);
    // When PX4 answers frames for 0.2 s
    let mut ground_truth = None;
    let mut gps = None;
    let mut ack = None;
    let mut t = f0.time_usec;
    while t < 200_000 {
        px4.actuators(t, [0.0; 4], false);
        t = px4.sensor(HUNG).expect("frames").time_usec;
        for m in px4.others.drain(..) {
            match m {
                MavMessage::HIL_STATE_QUATERNION(g) => ground_truth = Some(g),
                MavMessage::HIL_GPS(g) => gps = Some(g),
                MavMessage::COMMAND_ACK(a) => ack = Some(a),
                _ => {}
            }
        }
    }
    // Then SET_MESSAGE_INTERVAL was accepted (rust-mavlink 0.21 has no extension fields:
    // the ack's target is checked with pymavlink in tests/python)
    let ack = ack.expect("COMMAND_ACK");
    assert_eq!(ack.command, MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL);
    assert_eq!(ack.result, MavResult::MAV_RESULT_ACCEPTED);
    // And the ground truth is the landed vehicle at home: level, 488 m, at rest
    let g = ground_truth.expect("HIL_STATE_QUATERNION");
    assert_eq!((g.lat, g.lon), (473977420, 85455940));
    assert!((g.alt - 488_000).abs() <= 1, "alt {} mm", g.alt);
    assert!((g.attitude_quaternion[0] - 1.0).abs() < 1e-6);
    // And the GPS has a 3-D fix near home with its accuracy in cm
    let gps = gps.expect("HIL_GPS");
    assert_eq!(gps.fix_type, GpsFixType::GPS_FIX_TYPE_3D_FIX as u8);
    assert!((gps.lat - 473977420).abs() < 200 && (gps.lon - 85455940).abs() < 300);
    assert_eq!(gps.eph, 50, "0.5 m");
    let log = sim.stop();
    let c = counters(&log);
    assert_eq!(counter(&c, "heartbeats"), 1);
    assert_eq!(counter(&c, "commands"), 1);
    assert_eq!(counter(&c, "malformed"), 0);
}

#[test]
fn a_frame_not_answered_is_not_stepped_and_repeated_answers_step_once() {
    let dir = scratch("px4-lockstep");
    let trace = dir.join("trace.csv");
    let (mut sim, port) = start(&["--trace", trace.to_str().unwrap()]);
    let mut px4 = Px4::connect(port);
    px4.heartbeat();
    // Given the simulator in lockstep with frame K sent and not answered
    let k = px4.fly_into_lockstep(&mut sim, 10, [0.0; 4], false);
    // Then no further frame comes, however long PX4 takes
    assert!(
        px4.sensor(Duration::from_millis(500)).is_none(),
        "a frame was stepped without an answer"
    );
    // When PX4 answers frame K three times (once in MAVLink 1, as its channel may speak)
    px4.send_v1(&Px4::actuators_msg(k.time_usec, [0.0; 4], false));
    px4.actuators(k.time_usec, [0.0; 4], false);
    px4.actuators(k.time_usec, [0.0; 4], false);
    // Then exactly one frame follows
    let next = px4.sensor(HUNG).expect("frame K+1");
    assert_eq!(next.time_usec, k.time_usec + 4000);
    assert!(
        px4.sensor(Duration::from_millis(500)).is_none(),
        "a repeated answer stepped again"
    );
    // And answering it releases the next
    px4.actuators(next.time_usec, [0.0; 4], false);
    assert_eq!(px4.sensor(HUNG).unwrap().time_usec, next.time_usec + 4000);
    let log = sim.stop();
    let c = counters(&log);
    // The two repeats are counted, never stepped: `duplicates` when they arrive before frame
    // K+1 is sent, `stale` (an answer to an earlier frame) after it; which one depends on how
    // TCP delivers the three messages, so only their sum is fixed
    assert!(
        counter(&c, "duplicates") + counter(&c, "stale") >= 2,
        "{c:?}"
    );
    // And the trace has one row per frame sent, up to the last one
    let rows = read_trace(&trace);
    assert_eq!(rows.len() as u64, counter(&c, "frames_sent"));
    let last = rows.last().unwrap()["time_s"];
    assert!(
        (last - (next.time_usec + 4000) as f64 * 1e-6).abs() < 1e-9,
        "{last}"
    );
}

#[test]
fn the_hover_command_holds_altitude_in_open_loop() {
    let dir = scratch("px4-hover");
    let trace = dir.join("trace.csv");
    // Given the vehicle in the air at 10 m, the x frame
    let (sim, port) = start(&["--altitude", "10", "--trace", trace.to_str().unwrap()]);
    let mut px4 = Px4::connect(port);
    px4.heartbeat();
    // When PX4 commands the hover thrust on every motor for 2 s: (m_Q + m_l) g / (4 f_max)
    let hover = (1.7 * 9.81 / 40.0) as f32;
    let mut f = px4.sensor(HUNG).unwrap();
    while f.time_usec < 2_600_000 {
        px4.actuators(f.time_usec, [hover; 4], true);
        f = px4.sensor(HUNG).unwrap();
    }
    sim.stop();
    // Then from the first step at hover thrust on, the vertical velocity does not change and
    // the altitude follows it (zero net force); boot frames before PX4's first answer had
    // no thrust, which is all the initial velocity can come from
    let rows = read_trace(&trace);
    let first = rows
        .iter()
        .position(|r| (r["cmd1"] - f64::from(hover)).abs() < 1e-9)
        .expect("hover rows");
    let r0 = &rows[first];
    let r1 = rows
        .iter()
        .find(|r| r["time_s"] >= r0["time_s"] + 2.0 - 1e-9)
        .expect("2 s later");
    let dt = r1["time_s"] - r0["time_s"];
    assert!(
        (r1["vz_m_s"] - r0["vz_m_s"]).abs() < 1e-4,
        "vz {} → {}",
        r0["vz_m_s"],
        r1["vz_m_s"]
    );
    let drift = r1["z_m"] - (r0["z_m"] + r0["vz_m_s"] * dt);
    assert!(drift.abs() < 1e-3, "altitude off by {drift} m");
    // And the payload hangs still below (no swing from a symmetric command)
    assert!(r1["theta_l_rad"].abs() < 1e-9 && r1["phi_l_rad"].abs() < 1e-9);
    assert_eq!(r1["taut"], 1.0);
    assert!(
        (r1["tension_n"] - 0.5 * 9.81).abs() < 1e-3,
        "tension {}",
        r1["tension_n"]
    );
    // And the vehicle started within a few boot frames of 10 m
    assert!(
        (r0["z_m"] - 10.0).abs() < 0.05,
        "z at first hover frame {}",
        r0["z_m"]
    );
}

#[test]
fn px4s_motor_one_is_the_front_right_ccw_rotor_of_the_x_frame() {
    // Given the vehicle in the air, PX4's quad x, ground truth requested
    let (mut sim, port) = start(&["--altitude", "10"]);
    let mut px4 = Px4::connect(port);
    px4.heartbeat();
    px4.request_ground_truth();
    // When motor 1 gets more than hover, the others hover, for 0.2 s
    let hover = (1.7 * 9.81 / 40.0) as f32;
    let k = px4.fly_into_lockstep(&mut sim, 0, [hover; 4], true);
    let mut t = k.time_usec;
    let end = t + 200_000;
    let mut last = None;
    while t < end {
        px4.actuators(t, [hover + 0.05, hover, hover, hover], true);
        t = px4.sensor(HUNG).unwrap().time_usec;
        for m in px4.others.drain(..) {
            if let MavMessage::HIL_STATE_QUATERNION(g) = m {
                last = Some(g);
            }
        }
    }
    sim.stop();
    // Then the vehicle rolls left (front-right pushes up), pitches up, and yaws clockwise
    // seen from above (the CCW rotor's reaction): FRD rates −, +, +
    let g = last.expect("ground truth");
    assert!(g.rollspeed < -0.01, "roll rate {}", g.rollspeed);
    assert!(g.pitchspeed > 0.01, "pitch rate {}", g.pitchspeed);
    assert!(g.yawspeed > 0.0001, "yaw rate {}", g.yawspeed);
    // And roll and pitch nearly mirror each other (a 45° rotor on a square frame, Ixx =
    // Iyy; the yaw it also causes couples them by a little)
    assert!(
        (g.rollspeed + g.pitchspeed).abs() < 0.02 * g.pitchspeed.abs(),
        "{g:?}"
    );
}

#[test]
fn disarmed_means_no_thrust_and_malformed_bytes_are_skipped_and_counted() {
    let dir = scratch("px4-malformed");
    let trace = dir.join("trace.csv");
    let (sim, port) = start(&["--trace", trace.to_str().unwrap(), "--duration", "0.4"]);
    let mut px4 = Px4::connect(port);
    px4.heartbeat();
    // Given PX4 disarmed but with non-zero outputs (PX4 zeroes them; the simulator does too),
    // and garbage and a corrupted frame on the stream now and then
    let mut corrupt = Vec::new();
    mavlink::write_v2_msg(
        &mut corrupt,
        MavHeader::default(),
        &Px4::actuators_msg(0, [1.0; 4], true),
    )
    .unwrap();
    let n = corrupt.len();
    corrupt[n - 1] ^= 0x55;
    let mut k = 0u32;
    while let Some(f) = px4.sensor(Duration::from_secs(10)) {
        if k % 25 == 0 {
            px4.send_raw(&[0x01, 0x02, 0xfd, 0x03]);
            px4.send_raw(&corrupt);
        }
        px4.actuators(f.time_usec, [0.9; 4], false);
        k += 1;
    }
    // Then the run reaches its duration (bad bytes never stopped it)
    let log = sim.wait_exit();
    let c = counters(&log);
    assert!(counter(&c, "malformed") >= 4, "{c:?}");
    assert!(log.iter().any(|l| l.contains("duration reached")));
    // And the vehicle never had thrust: it stayed on the ground
    let rows = read_trace(&trace);
    assert!(rows.len() >= 100);
    assert!(rows
        .iter()
        .all(|r| r["cmd1"] == 0.0 && r["armed"] == 0.0 && r["z_m"].abs() < 1e-9));
}

#[test]
fn a_reconnecting_px4_gets_a_fresh_session_from_frame_zero() {
    let dir = scratch("px4-reconnect");
    let trace = dir.join("run.csv");
    let (mut sim, port) = start(&["--trace", trace.to_str().unwrap()]);
    // Given a PX4 that flew a few frames, then exited
    {
        let mut px4 = Px4::connect(port);
        px4.heartbeat();
        let k = px4.fly_into_lockstep(&mut sim, 5, [0.0; 4], false);
        assert!(k.time_usec > 0);
    }
    sim.wait_for("closed the connection");
    // When PX4 starts again and connects
    let mut px4 = Px4::connect(port);
    px4.heartbeat();
    // Then it gets frame 0 again: time 0, reset bit
    let f0 = px4.sensor(HUNG).unwrap();
    assert_eq!(f0.time_usec, 0);
    assert_eq!(f0.fields_updated.bits() & RESET, RESET);
    px4.actuators(0, [0.0; 4], false);
    assert_eq!(px4.sensor(HUNG).unwrap().time_usec, 4000);
    sim.wait_for("session 2");
    drop(px4);
    sim.wait_for("closed the connection");
    let log = sim.stop();
    // And the second session has a trace of its own starting at t = 0
    let second = read_trace(&dir.join("run-2.csv"));
    assert_eq!(second[0]["time_s"], 0.0);
    assert!(read_trace(&trace).len() > second.len());
    assert!(log.iter().any(|l| l.contains("session=2")));
}

#[test]
fn the_protocol_flags_are_checked() {
    // --frame belongs to px4/ardupilot, --payload-telemetry too
    for args in [
        vec!["--frame", "plus"],
        vec!["--payload-telemetry", "127.0.0.1:14551"],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_sim_bridge"))
            .args(&args)
            .args(["--bind", "127.0.0.1:0"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("px4|ardupilot"));
    }
    let _ = MavlinkVersion::V2;
}

#[test]
fn the_payload_is_on_record_in_the_trace_and_the_telemetry_stream_alike() {
    use std::net::UdpSocket;
    let dir = scratch("px4-payload");
    let trace = dir.join("trace.csv");
    // Given a ground station's port, the vehicle in the air with the payload swung 10° to
    // the side, a trace, and PX4 hovering for 0.3 s
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let gcs_addr = gcs.local_addr().unwrap().to_string();
    let (sim, port) = start(&[
        "--altitude",
        "10",
        "--initial-swing-deg",
        "0",
        "10",
        "--payload-telemetry",
        &gcs_addr,
        "--trace",
        trace.to_str().unwrap(),
    ]);
    let mut px4 = Px4::connect(port);
    px4.heartbeat();
    let hover = (1.7 * 9.81 / 40.0) as f32;
    let mut f = px4.sensor(HUNG).unwrap();
    while f.time_usec < 300_000 {
        px4.actuators(f.time_usec, [hover; 4], true);
        f = px4.sensor(HUNG).unwrap();
    }
    sim.stop();
    // When the ground station reads what reached it (all datagrams are queued by now)
    gcs.set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let mut swing = Vec::new();
    let mut tension = Vec::new();
    let mut buf = [0u8; 2048];
    while let Ok((n, _)) = gcs.recv_from(&mut buf) {
        let mut r = mavlink::MavlinkReader::new(&buf[..n]);
        while let Ok((h, m)) = r.read_any_message::<MavMessage>() {
            // Then everything comes from system 51 / component 51, never the vehicle's id
            assert_eq!((h.system_id, h.component_id), (51, 51));
            match m {
                MavMessage::DEBUG_VECT(d) if d.name.to_str() == Ok("SWING") => swing.push(d),
                MavMessage::NAMED_VALUE_FLOAT(v) if v.name.to_str() == Ok("TENSION") => {
                    tension.push(v)
                }
                _ => {}
            }
        }
    }
    // And at 50 Hz of simulated time: 0.3 s → 15 or 16 samples of each
    assert!((15..=16).contains(&swing.len()), "{} SWING", swing.len());
    assert_eq!(swing.len(), tension.len());
    // And each sample is the trace's row at its instant (float32 on the wire)
    let rows = read_trace(&trace);
    let row_at = |t_s: f64| {
        rows.iter()
            .find(|r| (r["time_s"] - t_s).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no trace row at {t_s} s"))
    };
    for s in &swing {
        let r = row_at(s.time_usec as f64 * 1e-6);
        assert!(
            (f64::from(s.x) - r["theta_l_rad"]).abs() < 1e-6,
            "{s:?} vs {r:?}"
        );
        assert!(
            (f64::from(s.y) - r["phi_l_rad"]).abs() < 1e-6,
            "{s:?} vs {r:?}"
        );
    }
    for v in &tension {
        let r = row_at(f64::from(v.time_boot_ms) * 1e-3);
        assert!(
            (f64::from(v.value) - r["tension_n"]).abs() < 1e-5 * r["tension_n"].max(1.0),
            "{v:?} vs {r:?}"
        );
    }
    // And the payload really swings: φ_l starts at 10° and falls back towards the vertical
    // (a 0.7 m pendulum, period ≈ 1.7 s: 0.3 s is well before the first zero crossing)
    assert!((f64::from(swing[0].y) - 10f64.to_radians()).abs() < 1e-6);
    let last = swing.last().unwrap();
    assert!(
        f64::from(last.y) < 0.9 * 10f64.to_radians() && last.y > 0.0,
        "φ_l {}",
        last.y
    );
}
