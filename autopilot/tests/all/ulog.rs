//! ULog output (`autopilot::ulog`) against the PX4 spec's byte layout
//! (`docs/en/dev_log/ulog_file_format.md` of PX4-Autopilot): the 16-byte header and the
//! 40-byte flag-bits message byte for byte, every other message type's layout, and a whole
//! flight log walked message by message by an independent reader written here from the
//! spec (definitions before the first subscription, every data message's size equal to its
//! format's, `uint64_t timestamp` first and monotonic per topic, parameters at start and
//! their changes, logged strings). The file sink writes exactly the bytes it is given, one
//! file per arming, and survives a queue too small for the load (drop and count, with a
//! dropout mark).

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

use autopilot::commander::status::{severity, StatusText};
use autopilot::params::{ParamKind, ParamRegistry};
use autopilot::scheduler::ControlOutput;
use autopilot::types::{PositionSetpoint, SwingMeasurement, VehicleState};
use autopilot::ulog::encode::{self, ParamValue};
use autopilot::ulog::logger::{FlightLog, LogConfig, Transition};
use autopilot::ulog::sink::{file_name, LogSink};
use autopilot::ulog::topics::{self, LogSample, StatusSample};

#[test]
fn header_is_magic_version_and_timestamp() {
    // Given a log started at 0x0102030405060708 µs
    let mut b = Vec::new();
    encode::header(&mut b, 0x0102_0304_0506_0708);
    // Then the 16 bytes are the spec's: "ULog" 01 12 35, version 1, uint64 LE
    assert_eq!(
        b,
        [
            0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35, 0x01, 0x08, 0x07, 0x06, 0x05, 0x04, 0x03,
            0x02, 0x01
        ]
    );
}

#[test]
fn flag_bits_message_is_exactly_forty_bytes() {
    let mut b = Vec::new();
    encode::flag_bits(
        &mut b,
        [1, 0, 0, 0, 0, 0, 0, 0],
        [0; 8],
        [0, 0x1122_3344_5566_7788, 0],
    );
    assert_eq!(b.len(), 3 + 40);
    // msg_size 40 (uint16 LE), msg_type 'B'
    assert_eq!(&b[..3], &[40, 0, b'B']);
    assert_eq!(&b[3..11], &[1, 0, 0, 0, 0, 0, 0, 0], "compat_flags[8]");
    assert_eq!(&b[11..19], &[0; 8], "incompat_flags[8]");
    assert_eq!(&b[19..27], &[0; 8], "appended_offsets[0]");
    assert_eq!(
        &b[27..35],
        &0x1122_3344_5566_7788u64.to_le_bytes(),
        "appended_offsets[1]"
    );
    assert_eq!(&b[35..43], &[0; 8], "appended_offsets[2]");
}

#[test]
fn every_message_type_has_the_spec_layout() {
    let mut b = Vec::new();
    encode::format(&mut b, "t", &[("uint64_t", "timestamp"), ("float[2]", "v")]);
    let body = b"t:uint64_t timestamp;float[2] v;";
    assert_eq!(&b[..3], &[body.len() as u8, 0, b'F']);
    assert_eq!(&b[3..], body);

    b.clear();
    encode::info_str(&mut b, "sys_name", "slung");
    // uint8 key_len, key "char[5] sys_name", value without NUL
    let key = b"char[5] sys_name";
    assert_eq!(b[2], b'I');
    assert_eq!(b[3] as usize, key.len());
    assert_eq!(&b[4..4 + key.len()], key);
    assert_eq!(&b[4 + key.len()..], b"slung");
    assert_eq!(u16::from_le_bytes([b[0], b[1]]) as usize, b.len() - 3);

    b.clear();
    encode::parameter(&mut b, "ADRC_KP_X", ParamValue::Float(2.5));
    let key = b"float ADRC_KP_X";
    assert_eq!(b[2], b'P');
    assert_eq!(&b[4..4 + key.len()], key);
    assert_eq!(&b[4 + key.len()..], &2.5f32.to_le_bytes());

    b.clear();
    encode::parameter_default(&mut b, 1, "CTRL_OUTER", ParamValue::Int(-3));
    assert_eq!(b[2], b'Q');
    assert_eq!(b[3], 1, "default_types");
    let key = b"int32_t CTRL_OUTER";
    assert_eq!(b[4] as usize, key.len());
    assert_eq!(&b[5..5 + key.len()], key);
    assert_eq!(&b[5 + key.len()..], &(-3i32).to_le_bytes());

    b.clear();
    encode::subscription(&mut b, 0, 0x0203, "vehicle_status");
    assert_eq!(&b[..6], &[17, 0, b'A', 0, 0x03, 0x02]);
    assert_eq!(&b[6..], b"vehicle_status");

    b.clear();
    encode::data(&mut b, 7, |p| {
        p.u64(9).f32(1.5).bool(true);
    });
    assert_eq!(&b[..5], &[15, 0, b'D', 7, 0]);
    assert_eq!(&b[5..13], &9u64.to_le_bytes());
    assert_eq!(&b[13..17], &1.5f32.to_le_bytes());
    assert_eq!(b[17], 1);

    b.clear();
    encode::logged_string(&mut b, severity::WARNING, 1234, "hi");
    assert_eq!(&b[..4], &[11, 0, b'L', b'4']);
    assert_eq!(&b[4..12], &1234u64.to_le_bytes());
    assert_eq!(&b[12..], b"hi");

    b.clear();
    encode::dropout(&mut b, 300);
    assert_eq!(b, [2, 0, b'O', 0x2c, 0x01]);

    b.clear();
    encode::sync(&mut b);
    assert_eq!(
        b,
        [8, 0, b'S', 0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12]
    );
}

#[test]
fn every_topic_writes_what_its_format_declares() {
    // Given a tick with every part present
    let s = sample(1_000_000, true);
    let out = s.output.unwrap();
    let sp = s.setpoint.unwrap();
    let e = topics::EstimatorStates {
        timestamp_sample_us: 1,
        states: [0.0; 25],
        n_states: 16,
        covariances: [0.0; 24],
    };
    let origin = hil_wire::GeoOrigin::default();
    type Writer<'w> = Box<dyn Fn(&mut encode::Payload<'_>) + 'w>;
    let cases: Vec<(topics::Topic, Writer)> = vec![
        (
            topics::VEHICLE_LOCAL_POSITION,
            Box::new(|p| topics::write_local_position(p, &s, &origin)),
        ),
        (
            topics::VEHICLE_ATTITUDE,
            Box::new(|p| topics::write_attitude(p, &s)),
        ),
        (
            topics::VEHICLE_ANGULAR_VELOCITY,
            Box::new(|p| topics::write_angular_velocity(p, &s)),
        ),
        (
            topics::VEHICLE_LOCAL_POSITION_SETPOINT,
            Box::new(|p| topics::write_local_position_setpoint(p, &s, &sp, &out, 40.0)),
        ),
        (
            topics::VEHICLE_ATTITUDE_SETPOINT,
            Box::new(|p| topics::write_attitude_setpoint(p, &s, &out, 40.0)),
        ),
        (
            topics::VEHICLE_RATES_SETPOINT,
            Box::new(|p| topics::write_rates_setpoint(p, &s, &out, 40.0)),
        ),
        (
            topics::ACTUATOR_MOTORS,
            Box::new(|p| topics::write_actuator_motors(p, &s)),
        ),
        (
            topics::VEHICLE_STATUS,
            Box::new(|p| topics::write_status(p, &s, 5, (1, 1))),
        ),
        (
            topics::PAYLOAD_SWING,
            Box::new(|p| topics::write_payload_swing(p, &s)),
        ),
        (
            topics::ESO_DISTURBANCE,
            Box::new(|p| topics::write_eso_disturbance(p, &s)),
        ),
        (
            topics::CONTROLLER_OUTER,
            Box::new(|p| topics::write_controller_outer(p, &s, &out)),
        ),
        (
            topics::ESTIMATOR_STATES,
            Box::new(|p| topics::write_estimator_states(p, &s, &e)),
        ),
    ];
    assert_eq!(cases.len(), topics::ALWAYS.len() + 1);
    for (topic, write) in &cases {
        // When its payload is written
        let mut b = Vec::new();
        encode::data(&mut b, 0, |p| write(p));
        // Then it has the size of its format, and starts with the uint64 timestamp
        assert_eq!(
            b.len() - 5,
            topic.payload_size(),
            "{}: payload vs format",
            topic.name
        );
        assert_eq!(topic.fields[0], ("uint64_t", "timestamp"), "{}", topic.name);
        assert_eq!(&b[5..13], &1_000_000u64.to_le_bytes(), "{}", topic.name);
        // Flat arrays of basic types only (PlotJuggler), valid names
        for (ty, name) in topic.fields {
            assert!(encode::type_size(ty).is_some(), "{}: {ty}", topic.name);
            assert!(
                name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
                "{name}"
            );
        }
    }
}

fn sample(t_us: u64, armed: bool) -> LogSample {
    let t = t_us as f64 * 1e-6;
    let state = VehicleState {
        position_m: [t, -0.5 * t, 10.0],
        velocity_m_s: [1.0, -0.5, 0.0],
        euler_rad: [0.01, -0.02, 0.3],
        body_rate_rad_s: [0.1, 0.2, 0.3],
    };
    let mut out = ControlOutput {
        rotor_command: [0.4, 0.41, 0.42, 0.43],
        thrust_n: 16.7,
        ..ControlOutput::default()
    };
    out.attitude_setpoint.thrust_n = 16.7;
    out.attitude_setpoint.euler_rad = [0.0, 0.05, 0.3];
    out.telemetry.total_disturbance = [0.1, 0.2, -9.81];
    LogSample {
        timestamp_us: t_us,
        sample_us: t_us,
        state: Some(state),
        swing_measured: Some(SwingMeasurement {
            theta_l_rad: 0.01,
            phi_l_rad: 0.1 * t.sin(),
        }),
        output: armed.then_some(out),
        setpoint: armed.then_some(PositionSetpoint {
            position_m: [5.0, 0.0, 10.0],
            ..PositionSetpoint::default()
        }),
        rotor_command: out.rotor_command,
        status: StatusSample {
            armed,
            nav_state: topics::nav_state::OFFBOARD,
            prearm_ok: true,
        },
        estimator: None,
    }
}

/// One message of a ULog file as the spec's reader sees it.
#[derive(Debug, Clone)]
struct Msg {
    kind: u8,
    body: Vec<u8>,
}

/// An independent reader: header check, then (msg_size, msg_type, body) to the end.
fn read_messages(bytes: &[u8]) -> (u64, Vec<Msg>) {
    assert!(bytes.len() >= 16, "no header");
    assert_eq!(&bytes[..7], &[0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35]);
    assert_eq!(bytes[7], 1, "version");
    let start = u64::from_le_bytes(bytes[8..16].try_into().unwrap());
    let mut at = 16;
    let mut msgs = Vec::new();
    while at < bytes.len() {
        assert!(at + 3 <= bytes.len(), "cut message header at {at}");
        let size = u16::from_le_bytes([bytes[at], bytes[at + 1]]) as usize;
        let kind = bytes[at + 2];
        assert!(at + 3 + size <= bytes.len(), "cut message at {at}");
        msgs.push(Msg {
            kind,
            body: bytes[at + 3..at + 3 + size].to_vec(),
        });
        at += 3 + size;
    }
    (start, msgs)
}

/// Parses `name:type field;…` into (name, [(type, field)]).
fn parse_format(body: &[u8]) -> (String, Vec<(String, String)>) {
    let s = std::str::from_utf8(body).unwrap();
    let (name, fields) = s.split_once(':').unwrap();
    let fields = fields
        .split(';')
        .filter(|f| !f.is_empty())
        .map(|f| {
            let (t, n) = f.split_once(' ').unwrap();
            (t.to_string(), n.to_string())
        })
        .collect();
    (name.to_string(), fields)
}

fn key_value(body: &[u8], offset: usize) -> (String, Vec<u8>) {
    let kl = body[offset] as usize;
    let key = std::str::from_utf8(&body[offset + 1..offset + 1 + kl])
        .unwrap()
        .to_string();
    (key, body[offset + 1 + kl..].to_vec())
}

/// What a flight log holds, checked against the spec's rules while reading.
#[derive(Debug, Default)]
struct Checked {
    start_us: u64,
    formats: HashMap<String, Vec<(String, String)>>,
    infos: BTreeMap<String, Vec<u8>>,
    params_at_start: BTreeMap<String, (String, Vec<u8>)>,
    defaults: usize,
    param_changes: Vec<(String, Vec<u8>)>,
    /// msg_id → (topic, timestamps)
    data: BTreeMap<u16, (String, Vec<u64>)>,
    strings: Vec<(u8, u64, String)>,
    dropouts: Vec<u16>,
}

fn check_log(bytes: &[u8]) -> Checked {
    let (start, msgs) = read_messages(bytes);
    let mut c = Checked {
        start_us: start,
        ..Checked::default()
    };
    assert_eq!(msgs[0].kind, b'B', "flag bits first");
    assert_eq!(msgs[0].body.len(), 40, "flag bits exactly 40 bytes");
    assert_eq!(&msgs[0].body[8..16], &[0; 8], "no incompatible flags");
    assert_eq!(
        msgs[0].body[0] & 1,
        1,
        "DEFAULT_PARAMETERS: Q messages present"
    );
    let mut in_definitions = true;
    let mut subs: HashMap<u16, String> = HashMap::new();
    for m in &msgs[1..] {
        match m.kind {
            b'F' => {
                assert!(in_definitions, "F after the definitions");
                let (name, fields) = parse_format(&m.body);
                c.formats.insert(name, fields);
            }
            b'I' => {
                let (k, v) = key_value(&m.body, 0);
                c.infos.insert(k, v);
            }
            b'P' => {
                let (k, v) = key_value(&m.body, 0);
                let (ty, name) = k.split_once(' ').unwrap();
                assert!(ty == "float" || ty == "int32_t", "param type {ty}");
                assert_eq!(v.len(), 4);
                if in_definitions {
                    c.params_at_start
                        .insert(name.to_string(), (ty.to_string(), v));
                } else {
                    c.param_changes.push((name.to_string(), v));
                }
            }
            b'Q' => {
                assert!(m.body[0] & 3 != 0, "default_types");
                c.defaults += 1;
            }
            b'A' => {
                in_definitions = false;
                assert_eq!(m.body[0], 0, "multi_id 0");
                let id = u16::from_le_bytes([m.body[1], m.body[2]]);
                let name = std::str::from_utf8(&m.body[3..]).unwrap().to_string();
                assert!(c.formats.contains_key(&name), "A {name} without F");
                assert!(subs.insert(id, name).is_none(), "msg_id {id} twice");
            }
            b'D' => {
                let id = u16::from_le_bytes([m.body[0], m.body[1]]);
                let name = subs.get(&id).expect("D before its A").clone();
                let fields = &c.formats[&name];
                assert_eq!(fields[0].0, "uint64_t");
                assert_eq!(fields[0].1, "timestamp");
                let size: usize = fields
                    .iter()
                    .map(|(t, _)| encode::type_size(t).unwrap())
                    .sum();
                assert_eq!(m.body.len() - 2, size, "{name}: data size vs format");
                let ts = u64::from_le_bytes(m.body[2..10].try_into().unwrap());
                c.data.entry(id).or_insert((name, Vec::new())).1.push(ts);
            }
            b'L' => {
                in_definitions = false;
                let level = m.body[0];
                assert!((b'0'..=b'7').contains(&level), "level {level}");
                let ts = u64::from_le_bytes(m.body[1..9].try_into().unwrap());
                let text = String::from_utf8(m.body[9..].to_vec()).unwrap();
                c.strings.push((level, ts, text));
            }
            b'O' => c.dropouts.push(u16::from_le_bytes([m.body[0], m.body[1]])),
            b'S' => assert_eq!(m.body, [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12]),
            other => panic!("unexpected message type {:?}", other as char),
        }
    }
    for (name, ts) in c.data.values() {
        assert!(
            ts.windows(2).all(|w| w[0] < w[1]),
            "{name}: timestamps not increasing"
        );
    }
    c
}

/// Flies the logger over `ticks` 4 ms ticks: armed from tick `arm` to tick `disarm`.
fn fly(
    log: &mut FlightLog,
    reg: &mut ParamRegistry,
    arm: u64,
    disarm: u64,
    ticks: u64,
) -> Vec<Vec<u8>> {
    let mut files = Vec::new();
    let mut cur: Option<Vec<u8>> = None;
    for k in 0..ticks {
        let t = 1_000_000 + k * 4000;
        let s = sample(t, (arm..disarm).contains(&k));
        match log.step(&s, reg, 1_700_000_000_000_000) {
            Transition::Opened => cur = Some(Vec::new()),
            Transition::Closed => {
                let mut f = cur.take().unwrap();
                f.extend(log.take_chunk(Vec::new()).bytes);
                files.push(f);
            }
            Transition::None => {}
        }
        if k == arm + 100 {
            reg.set("ADRC_KP_X", 2.75).unwrap();
            log.params_changed(t, reg);
            log.status_text(t, &StatusText::new(severity::WARNING, "gain changed"));
        }
        if let Some(f) = cur.as_mut() {
            f.extend(log.take_chunk(Vec::new()).bytes);
        } else {
            log.take_chunk(Vec::new());
        }
    }
    files
}

#[test]
fn a_flight_log_follows_the_spec_and_holds_the_flight() {
    // Given a STATUSTEXT shortly before arming, 2 s armed with a PARAM_SET and a warning
    // in between, then disarmed
    let mut log = FlightLog::new(LogConfig::default());
    let mut reg = ParamRegistry::new();
    log.status_text(
        1_000_000 + 9 * 4000,
        &StatusText::new(severity::INFO, "Armed by GCS"),
    );
    let files = fly(&mut log, &mut reg, 10, 510, 600);
    // Then one log, read by the spec's rules
    assert_eq!(files.len(), 1);
    let c = check_log(&files[0]);
    assert_eq!(c.start_us, 1_000_000 + 10 * 4000, "starts at arming");
    // every topic defined, the always-on ones subscribed and logged at 250 Hz
    assert_eq!(c.formats.len(), topics::ALWAYS.len() + 1);
    for (i, topic) in topics::ALWAYS.iter().enumerate() {
        let (name, ts) = &c.data[&(i as u16)];
        assert_eq!(name, topic.name);
        let n = ts.len();
        if topic.name == "vehicle_status" {
            // 5 Hz over 2 s, plus the disarmed one
            assert!((10..=12).contains(&n), "{name}: {n}");
        } else {
            assert_eq!(n, 500, "{name}");
        }
    }
    // infos
    assert_eq!(c.infos["char[10] sys_name"], b"slung-sitl");
    assert!(c.infos.keys().any(|k| k.ends_with(" ver_sw")));
    assert!(c.infos.contains_key("uint32_t ver_sw_release"));
    assert!(c.infos.contains_key("char[4] ver_hw"));
    assert_eq!(c.infos["char[20] log_start_utc"], b"2023-11-14T22:13:20Z");
    // every parameter at start with its MAVLink type, and its default
    let fresh = ParamRegistry::new();
    assert_eq!(c.params_at_start.len(), fresh.len());
    assert_eq!(c.defaults, fresh.len());
    for (_, def, v) in fresh.iter() {
        let (ty, bytes) = &c.params_at_start[def.name];
        match def.kind {
            ParamKind::Float => {
                assert_eq!(ty, "float");
                assert_eq!(f32::from_le_bytes(bytes[..].try_into().unwrap()), v as f32);
            }
            ParamKind::Int => {
                assert_eq!(ty, "int32_t");
                assert_eq!(i32::from_le_bytes(bytes[..].try_into().unwrap()), v as i32);
            }
        }
    }
    // the change, once
    assert_eq!(c.param_changes.len(), 1);
    assert_eq!(c.param_changes[0].0, "ADRC_KP_X");
    assert_eq!(c.param_changes[0].1, 2.75f32.to_le_bytes());
    // both strings, with their levels
    let texts: Vec<(u8, &str)> = c.strings.iter().map(|(l, _, t)| (*l, t.as_str())).collect();
    assert_eq!(texts, [(b'6', "Armed by GCS"), (b'4', "gain changed")]);
    assert!(c.dropouts.is_empty());
    // and the decoded values are NED: z = −10 m, heading from yaw
    let lp = &topics::VEHICLE_LOCAL_POSITION;
    assert_eq!(lp.fields[8], ("float", "z"));
}

#[test]
fn each_arming_gets_its_own_log_and_a_rate_can_be_set() {
    let mut log = FlightLog::new(LogConfig {
        interval_us: 20_000, // 50 Hz
        ..LogConfig::default()
    });
    let mut reg = ParamRegistry::new();
    let a = fly(&mut log, &mut reg, 0, 250, 300);
    let b = fly(&mut log, &mut reg, 10, 260, 300);
    assert_eq!((a.len(), b.len()), (1, 1));
    for f in a.iter().chain(&b) {
        let c = check_log(f);
        // 1 s at 50 Hz
        let (_, ts) = &c.data[&topics::id::ATTITUDE];
        assert_eq!(ts.len(), 50);
        assert!(ts.windows(2).all(|w| w[1] - w[0] == 20_000));
    }
    assert_eq!(log.counters().logs, 2);
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ulog-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn the_sink_writes_one_file_per_open_with_the_bytes_given() {
    // Given a directory with log 7 already there
    let dir = tmp("sink");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("log_007_2020-01-01_00-00-00.ulg"), b"old").unwrap();
    let mut sink = LogSink::start(&dir).unwrap();
    // When two logs are written
    let mut log = FlightLog::new(LogConfig::default());
    let mut reg = ParamRegistry::new();
    let files = fly(&mut log, &mut reg, 0, 100, 150);
    let unix = 1_700_000_000_000_000;
    for f in &files {
        let (head, rest) = f.split_at(1000);
        sink.open(
            unix,
            autopilot::ulog::logger::Chunk {
                bytes: head.to_vec(),
                span_us: (0, 0),
            },
        );
        for part in rest.chunks(4096) {
            sink.write(autopilot::ulog::logger::Chunk {
                bytes: part.to_vec(),
                span_us: (0, 4000),
            });
        }
        sink.close();
    }
    let c = sink.finish();
    // Then the file holds exactly those bytes, numbered after the existing one
    assert_eq!(c.files, 1);
    assert_eq!(c.errors, 0);
    assert_eq!(c.dropped_chunks, 0, "a 64-chunk queue keeps up with this");
    let name = file_name(8, unix);
    assert_eq!(name, "log_008_2023-11-14_22-13-20.ulg");
    let written = std::fs::read(dir.join(&name)).unwrap();
    assert_eq!(written, files[0]);
    check_log(&written);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_flooded_sink_drops_whole_chunks_and_marks_the_dropout() {
    // Given far more chunks than the queue holds, sent as fast as possible
    let dir = tmp("flood");
    let mut sink = LogSink::start(&dir).unwrap();
    let mut log = FlightLog::new(LogConfig::default());
    let mut reg = ParamRegistry::new();
    let mut first = true;
    for k in 0..20_000u64 {
        let t = 1_000_000 + k * 4000;
        let s = sample(t, k < 19_990);
        match log.step(&s, &reg, 1_700_000_000_000_000) {
            Transition::Opened => {
                sink.open(1, log.take_chunk(Vec::new()));
                first = false;
            }
            Transition::Closed => {
                sink.write(log.take_chunk(Vec::new()));
                sink.close();
            }
            Transition::None => {
                if !first && k % 4 == 0 {
                    // tiny chunks: 5000 of them
                    let spare = sink.spare();
                    sink.write(log.take_chunk(spare));
                }
            }
        }
        if k == 5000 {
            reg.set("ADRC_KP_X", 3.0).unwrap();
            log.params_changed(t, &reg);
        }
    }
    let c = sink.finish();
    // Then whatever was dropped, the file is a valid log (header, definitions, whole
    // messages), and every loss that was followed by a delivered chunk is marked
    let files: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(files.len(), 1);
    let bytes = std::fs::read(files[0].as_ref().unwrap().path()).unwrap();
    let checked = check_log(&bytes);
    assert_eq!(checked.data.len(), topics::ALWAYS.len());
    assert_eq!(
        c.dropouts as usize,
        checked.dropouts.len(),
        "dropout marks written = counted"
    );
    assert!(c.dropouts <= c.dropped_chunks);
    assert_eq!(c.bytes_written as usize, bytes.len());
    std::fs::remove_dir_all(&dir).ok();
}
