//! ArduPilot's SITL JSON interface (issue 14), the pure parts: the servo packet codec and
//! the PWM mapping, the session's lockstep on the frame count (start, step, repeat, stale,
//! foreign, restart on a new port with count 0/1, gaps, frame-rate changes), and the state
//! line — parsed here **the way ArduPilot parses it** (`JSON::recv_fdm` / `parse_sensors` in
//! `libraries/SITL/SIM_JSON.cpp`: newline framing, `strstr`, `atof`, `sscanf("[%f, %f, %f]")`,
//! re-implemented below with C's semantics) and checked in ArduPilot's frames and units
//! (NED, FRD, m/s², rad/s, s).

use std::net::SocketAddr;

use sim_bridge::protocol::airframe::{Frame, MotorMap};
use sim_bridge::protocol::ardupilot_json::{json_state, write_json, JsonState};
use sim_bridge::protocol::ardupilot_servo::{
    command_to_pwm, decode_servo_packet, encode_servo_packet, motor_commands, pwm_to_command,
    ServoPacket, ServoPacketError, MAGIC_16, MAGIC_32,
};
use sim_bridge::protocol::ardupilot_session::{physics_rate_for, ArduPilotSession, PacketOutcome};
use sim_bridge::truth::Truth;

use crate::protocol_common;
use protocol_common::ardupilot_parser::{parse_sensors, recv_fdm};

fn line_of(s: &JsonState) -> String {
    let mut out = String::new();
    write_json(s, &mut out).expect("finite state");
    out
}

// ---- the state line ----

fn truth_in_flight() -> Truth {
    let mut t = Truth {
        time_s: 12.345,
        ..Truth::default()
    };
    t.vehicle.position_m = [3.0, 4.0, 10.0];
    t.vehicle.velocity_m_s = [1.0, 2.0, 0.5];
    t.vehicle.euler_rad = [0.1, 0.2, 0.3];
    t.vehicle.body_rate_rad_s = [0.01, 0.02, 0.03];
    t
}

#[test]
fn ardupilot_parses_every_field_of_our_first_reply_as_sent() {
    // Given a state and its reply line
    let s = json_state(&truth_in_flight(), 9.81);
    let line = line_of(&s);
    // Then it is framed by newlines and ArduPilot's framing finds it even as the very
    // first bytes it receives
    assert!(line.starts_with("\n{") && line.ends_with("}\n"), "{line:?}");
    let parsed = recv_fdm(line.as_bytes()).expect("framed").expect("parses");
    let v = &parsed.values;
    // And every field reads back as written (float precision for ArduPilot's floats)
    let close = |got: &[f64], want: &[f64], tol: f64| {
        got.len() == want.len() && got.iter().zip(want).all(|(a, b)| (a - b).abs() <= tol)
    };
    assert_eq!(v["timestamp"], vec![12.345]);
    assert!(close(&v["gyro"], &s.gyro_rad_s, 1e-7));
    assert!(close(&v["accel_body"], &s.accel_body_m_s2, 1e-6));
    assert!(
        close(&v["position"], &s.position_m, 0.0),
        "position is a double"
    );
    assert!(close(&v["velocity"], &s.velocity_m_s, 1e-7));
    assert!(close(&v["quaternion"], &s.quaternion, 1e-7));
    assert!(close(&v["attitude"], &s.attitude_rad, 1e-7));
    // And nothing we send is mistaken for another key (no rng, no velocity_wind)
    assert!(!v.contains_key("rng_1") && !v.contains_key("velocity_wind"));
}

#[test]
fn the_fields_are_in_ned_frd_si_units() {
    // Given the vehicle at x north 3, y west 4, z up 10; moving north 1, west 2, up 0.5;
    // rolled 0.1, pitched 0.2 (paper: nose down toward +x), yawed 0.3 (paper: toward west)
    let s = json_state(&truth_in_flight(), 9.81);
    // Then position and velocity are NED: north, east = −west, down = −up
    assert_eq!(s.position_m, [3.0, -4.0, -10.0]);
    assert_eq!(s.velocity_m_s, [1.0, -2.0, -0.5]);
    // And the attitude is NED ZYX (roll, pitch = −θ, yaw = −ψ), gyro FRD
    assert_eq!(s.attitude_rad, [0.1, -0.2, -0.3]);
    assert_eq!(s.gyro_rad_s, [0.01, -0.02, -0.03]);
    // And the quaternion rotates body FRD into NED with that attitude
    let [w, x, y, z] = s.quaternion;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    for (a, b) in [roll, pitch, yaw].iter().zip([0.1, -0.2, -0.3]) {
        assert!((a - b).abs() < 1e-12);
    }
    assert_eq!(s.timestamp_s, 12.345, "seconds");
}

#[test]
fn accel_body_is_the_specific_force_in_frd() {
    // Given the vehicle level and unaccelerated (at rest or hovering)
    let mut t = Truth::default();
    let s = json_state(&t, 9.81);
    // Then the accelerometer reads −g on FRD z (the reaction to gravity, pointing up)
    assert_eq!(s.accel_body_m_s2, [0.0, 0.0, -9.81]);
    // Given an acceleration of 1 m/s² north and 2 m/s² up, level and facing north
    t.vehicle.acceleration_m_s2 = [1.0, 0.0, 2.0];
    let s = json_state(&t, 9.81);
    // Then FRD x = +1 (forward), z = −(g + 2)
    assert_eq!(s.accel_body_m_s2, [1.0, 0.0, -11.81]);
    // Given pitched nose up 90° in NED (paper θ = −π/2) at rest
    let mut t = Truth::default();
    t.vehicle.euler_rad = [0.0, -std::f64::consts::FRAC_PI_2, 0.0];
    let s = json_state(&t, 9.81);
    // Then gravity's reaction is along the body's +x (nose up: the forward axis points up)
    assert!((s.accel_body_m_s2[0] - 9.81).abs() < 1e-12 && s.accel_body_m_s2[2].abs() < 1e-12);
}

#[test]
fn tiny_and_large_numbers_are_written_without_exponents_that_sscanf_reads() {
    let s = JsonState {
        timestamp_s: 1e-7,
        gyro_rad_s: [1e-20, -3.5e-12, 0.0],
        accel_body_m_s2: [123456.5, -0.000001, -9.81],
        position_m: [-0.0, 1e6, 2.5e-9],
        velocity_m_s: [0.1, 0.2, 0.3],
        quaternion: [1.0, 0.0, 0.0, 0.0],
        attitude_rad: [0.0; 3],
    };
    let line = line_of(&s);
    let b = line.as_bytes();
    let exponent = b
        .windows(2)
        .any(|w| w[0].is_ascii_digit() && (w[1] == b'e' || w[1] == b'E'));
    assert!(!exponent, "{line}");
    let p = recv_fdm(line.as_bytes()).unwrap().unwrap();
    assert_eq!(p.values["position"], vec![0.0, 1e6, 2.5e-9]);
    assert_eq!(p.values["timestamp"], vec![1e-7]);
}

#[test]
fn a_space_after_a_colon_would_break_ardupilots_vectors_and_ours_has_none() {
    // ArduPilot's sscanf needs the '[' right after "key": — show the parser is that strict
    let spaced = br#"{"timestamp":1,"imu":{"gyro": [0,0,0],"accel_body":[0,0,0]},"position":[0,0,0],"attitude":[0,0,0],"velocity":[0,0,0]}"#;
    assert!(parse_sensors(spaced).is_err());
    // and that ours never writes one
    let line = line_of(&json_state(&truth_in_flight(), 9.81));
    assert!(!line.contains(": ") && !line.contains(", "), "{line}");
}

#[test]
fn a_non_finite_state_is_never_written() {
    let mut s = json_state(&Truth::default(), 9.81);
    s.velocity_m_s[1] = f64::NAN;
    let mut out = String::from("stale");
    assert!(write_json(&s, &mut out).is_err());
    assert!(out.is_empty());
}

// ---- servo packets ----

fn packet(count: u32, rate: u16, motors: [u16; 4]) -> ServoPacket {
    let mut pwm = [0u16; 32];
    pwm[..4].copy_from_slice(&motors);
    ServoPacket {
        frame_rate_hz: rate,
        frame_count: count,
        pwm,
        channels: 16,
    }
}

#[test]
fn servo_packets_of_16_and_32_channels_decode_as_ardupilot_lays_them_out() {
    // Given ArduPilot's struct, little-endian: magic, frame_rate, frame_count, pwm[16]
    let mut raw = Vec::new();
    raw.extend_from_slice(&18458u16.to_le_bytes());
    raw.extend_from_slice(&1200u16.to_le_bytes());
    raw.extend_from_slice(&77u32.to_le_bytes());
    for k in 0..16u16 {
        raw.extend_from_slice(&(1000 + 50 * k).to_le_bytes());
    }
    assert_eq!(raw.len(), 40);
    let p = decode_servo_packet(&raw).expect("decodes");
    assert_eq!((p.frame_rate_hz, p.frame_count, p.channels), (1200, 77, 16));
    assert_eq!(p.pwm[15], 1750);
    assert_eq!(encode_servo_packet(&p), raw);
    // And the 32-channel packet (SERVO_32_ENABLE) has its own magic
    let p32 = ServoPacket {
        channels: 32,
        ..packet(5, 400, [1100, 1200, 1300, 1400])
    };
    let raw32 = encode_servo_packet(&p32);
    assert_eq!(raw32.len(), 72);
    assert_eq!(u16::from_le_bytes([raw32[0], raw32[1]]), MAGIC_32);
    assert_eq!(decode_servo_packet(&raw32), Ok(p32));
}

#[test]
fn malformed_servo_packets_are_rejected_with_the_reason() {
    let good = encode_servo_packet(&packet(1, 1200, [1500; 4]));
    assert_eq!(
        decode_servo_packet(&good[..39]),
        Err(ServoPacketError::Length(39))
    );
    assert_eq!(decode_servo_packet(&[]), Err(ServoPacketError::Length(0)));
    let mut wrong = good.clone();
    wrong[..2].copy_from_slice(&MAGIC_32.to_le_bytes());
    assert_eq!(
        decode_servo_packet(&wrong),
        Err(ServoPacketError::Magic {
            magic: MAGIC_32,
            len: 40
        })
    );
    let mut zero_rate = good;
    zero_rate[2..4].copy_from_slice(&0u16.to_le_bytes());
    assert_eq!(
        decode_servo_packet(&zero_rate),
        Err(ServoPacketError::FrameRate)
    );
    assert_eq!(MAGIC_16, 18458);
}

#[test]
fn pwm_1000_to_2000_maps_to_rotor_commands_0_to_1() {
    assert_eq!(pwm_to_command(1000), 0.0);
    assert_eq!(pwm_to_command(1500), 0.5);
    assert_eq!(pwm_to_command(2000), 1.0);
    assert_eq!(pwm_to_command(0), 0.0, "output off");
    assert_eq!(pwm_to_command(900), 0.0);
    assert_eq!(pwm_to_command(2200), 1.0);
    assert_eq!(command_to_pwm(0.416925), 1417);
    assert_eq!(
        motor_commands(&packet(0, 1200, [1100, 1200, 1300, 1400])),
        [0.1, 0.2, 0.3, 0.4].map(|c: f64| (c * 1000.0).round() / 1000.0)
    );
}

// ---- the session ----

fn addr(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}

fn feed(s: &mut ArduPilotSession, from: u16, p: ServoPacket) -> PacketOutcome {
    s.on_datagram(&encode_servo_packet(&p), addr(from))
}

#[test]
fn the_first_packet_starts_and_each_new_count_steps_once() {
    let mut s = ArduPilotSession::new(1000.0, MotorMap::of(Frame::X));
    // Given ArduPilot's first packet (count 0, SIM_RATE_HZ 1200)
    assert_eq!(
        feed(&mut s, 40000, packet(0, 1200, [1000; 4])),
        PacketOutcome::Start {
            physics_rate_hz: 1200.0
        }
    );
    assert_eq!(s.peer(), Some(addr(40000)));
    // Then each following count steps exactly one 1200 Hz physics step
    for k in 1..=3 {
        assert_eq!(
            feed(&mut s, 40000, packet(k, 1200, [1500; 4])),
            PacketOutcome::Step { steps: 1 }
        );
    }
    assert_eq!(s.counters().frames, 3);
}

#[test]
fn a_repeated_count_is_answered_but_not_stepped_and_an_older_one_is_dropped() {
    let mut s = ArduPilotSession::new(1000.0, MotorMap::of(Frame::X));
    feed(&mut s, 40000, packet(0, 1200, [1000; 4]));
    for k in 1..=6 {
        feed(&mut s, 40000, packet(k, 1200, [1500; 4]));
    }
    // ArduPilot resends frame 6 (our answer was lost): answered again, no step
    assert_eq!(
        feed(&mut s, 40000, packet(6, 1200, [1500; 4])),
        PacketOutcome::Repeat
    );
    // An out-of-order older count is dropped
    assert_eq!(
        feed(&mut s, 40000, packet(4, 1200, [1500; 4])),
        PacketOutcome::Stale
    );
    // A count that skips ahead steps once and is counted as a gap
    assert_eq!(
        feed(&mut s, 40000, packet(9, 1200, [1500; 4])),
        PacketOutcome::Step { steps: 1 }
    );
    let c = s.counters();
    assert_eq!((c.repeats, c.stale, c.gaps, c.frames), (1, 1, 1, 7));
}

#[test]
fn a_restarted_ardupilot_on_a_new_port_restarts_the_plant_and_others_are_foreign() {
    let mut s = ArduPilotSession::new(1000.0, MotorMap::of(Frame::X));
    feed(&mut s, 40000, packet(0, 1200, [1000; 4]));
    for k in 1..=50 {
        feed(&mut s, 40000, packet(k, 1200, [1500; 4]));
    }
    // Given a second sender in mid-run (count 123): it is not the peer
    assert_eq!(
        feed(&mut s, 40001, packet(123, 1200, [1500; 4])),
        PacketOutcome::Foreign
    );
    // When ArduPilot restarts: new port, frame count back to 1 (or 0)
    assert_eq!(
        feed(&mut s, 40002, packet(1, 1200, [1000; 4])),
        PacketOutcome::Start {
            physics_rate_hz: 1200.0
        }
    );
    // Then it is the peer; the old port is now foreign
    assert_eq!(s.peer(), Some(addr(40002)));
    assert_eq!(
        feed(&mut s, 40000, packet(51, 1200, [1500; 4])),
        PacketOutcome::Foreign
    );
    assert_eq!(
        feed(&mut s, 40002, packet(2, 1200, [1500; 4])),
        PacketOutcome::Step { steps: 1 }
    );
    // And a restart on the same port (count back to 0 after higher counts) restarts too
    assert_eq!(
        feed(&mut s, 40002, packet(0, 1200, [1000; 4])),
        PacketOutcome::Start {
            physics_rate_hz: 1200.0
        }
    );
    assert_eq!(s.counters().starts, 3);
}

#[test]
fn malformed_datagrams_are_dropped_and_counted() {
    let mut s = ArduPilotSession::new(1000.0, MotorMap::of(Frame::X));
    assert!(matches!(
        s.on_datagram(b"hello", addr(1)),
        PacketOutcome::Malformed(_)
    ));
    assert!(matches!(
        s.on_datagram(&[0u8; 40], addr(1)),
        PacketOutcome::Malformed(_)
    ));
    assert_eq!(s.counters().malformed, 2);
    assert_eq!(s.peer(), None, "a malformed datagram makes nobody the peer");
}

#[test]
fn the_physics_rate_is_a_multiple_of_the_frame_rate_and_rate_changes_accumulate() {
    assert_eq!(physics_rate_for(1200, 1000.0), Some(1200.0));
    assert_eq!(physics_rate_for(400, 1000.0), Some(1200.0));
    assert_eq!(physics_rate_for(50, 1000.0), Some(1000.0));
    assert_eq!(physics_rate_for(1000, 1000.0), Some(1000.0));
    assert_eq!(physics_rate_for(0, 1000.0), None);
    // Given a run at 400 Hz frames (physics 1200 Hz: 3 steps per frame)
    let mut s = ArduPilotSession::new(1000.0, MotorMap::of(Frame::X));
    assert_eq!(
        feed(&mut s, 40000, packet(0, 400, [1000; 4])),
        PacketOutcome::Start {
            physics_rate_hz: 1200.0
        }
    );
    assert_eq!(
        feed(&mut s, 40000, packet(1, 400, [1000; 4])),
        PacketOutcome::Step { steps: 3 }
    );
    // When ArduPilot switches to 800 Hz frames (1.5 steps each)
    let steps: Vec<u32> = (2..6)
        .map(|k| match feed(&mut s, 40000, packet(k, 800, [1000; 4])) {
            PacketOutcome::Step { steps } => steps,
            o => panic!("{o:?}"),
        })
        .collect();
    // Then whole steps alternate so the time follows 1/800 s per frame on average
    assert_eq!(steps.iter().sum::<u32>(), 6);
    assert!(steps.iter().all(|&n| n == 1 || n == 2), "{steps:?}");
    assert_eq!(s.counters().rate_changes, 1);
}

#[test]
fn servo_outputs_drive_the_frames_rotors() {
    // Given ArduCopter quad X's motors 1..4 (FR, BL, FL, BR) at distinct PWMs
    let mut s = ArduPilotSession::new(1000.0, MotorMap::of(Frame::X));
    feed(&mut s, 40000, packet(0, 1200, [1100, 1200, 1300, 1400]));
    // Then the plant's rotors 1 FR, 2 BR, 3 BL, 4 FL get motors 1, 4, 2, 3
    let c = s.command();
    let want = [0.1, 0.4, 0.2, 0.3];
    for k in 0..4 {
        assert!((c[k] - want[k]).abs() < 1e-12, "{c:?}");
    }
}
