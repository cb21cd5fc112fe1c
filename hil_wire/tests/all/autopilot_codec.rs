//! The autopilot → simulator direction and the command round trip beyond the golden frames:
//! value handling (clamping, non-finite), senders, forwarded commands and acks, and malformed
//! input, which must give typed errors, never panics.

use crate::common;

use common::*;
use hil_wire::{
    decode_autopilot_datagram, decode_command, ActuatorEncoder, ActuatorFrame, AutopilotMessage,
    CommandAck, HilDecodeError, SensorDecoder, SensorEncoder, SimCommand,
};
use mavlink::dialects::common::{
    HilActuatorControlsFlags, MavCmd, MavMessage, MavModeFlag, MavResult, COMMAND_ACK_DATA,
    COMMAND_LONG_DATA, HEARTBEAT_DATA, HIL_ACTUATOR_CONTROLS_DATA, SYS_STATUS_DATA,
};
use mavlink::{MavHeader, MavlinkVersion, Message, MessageData};

fn encode_msg(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut v = Vec::new();
    mavlink::write_v2_msg(&mut v, header, msg).expect("write to vec");
    v
}

fn header(system: u8, component: u8, seq: u8) -> MavHeader {
    MavHeader {
        system_id: u32::from(system),
        component_id: component,
        sequence: seq,
    }
}

fn decode_all(bytes: &[u8]) -> Vec<Result<AutopilotMessage, HilDecodeError>> {
    decode_autopilot_datagram(bytes).collect()
}

/// Parse one frame with rust-mavlink's own parser (an independent check of our layout).
fn parse_with_rust_mavlink(bytes: &[u8]) -> MavMessage {
    let len = bytes[1] as usize;
    let id = u32::from_le_bytes([bytes[7], bytes[8], bytes[9], 0]);
    MavMessage::parse(MavlinkVersion::V2, id, &bytes[10..10 + len]).expect("parses")
}

fn actuator_bytes(controls4: [f32; 4], mode: MavModeFlag) -> Vec<u8> {
    let mut controls = [0.0f32; 16];
    controls[..4].copy_from_slice(&controls4);
    encode_msg(
        header(1, 1, 0),
        &MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
            time_usec: 4000,
            flags: HilActuatorControlsFlags::empty(),
            controls,
            mode,
        }),
    )
}

// ---- actuator values ----

#[test]
fn out_of_range_commands_are_clamped_and_flags_read() {
    let msgs = decode_all(&actuator_bytes(
        [1.5, -0.2, 0.5, 1.0],
        MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED,
    ));
    let Ok(AutopilotMessage::Actuator { frame: a, .. }) = msgs[0] else {
        panic!("expected actuator frame, got {msgs:?}");
    };
    assert_eq!(a.rotor_command, [1.0, 0.0, 0.5, 1.0]);
    assert!(!a.armed);
    assert!(!a.lockstep);
}

#[test]
fn non_finite_commands_are_rejected() {
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let msgs = decode_all(&actuator_bytes(
            [0.5, bad, 0.5, 0.5],
            MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
        ));
        assert_eq!(msgs, vec![Err(HilDecodeError::NonFinite { msg_id: 93 })]);
    }
}

#[test]
fn non_finite_or_out_of_range_commands_never_reach_the_wire() {
    let mut enc = ActuatorEncoder::new(0);
    let bytes = enc
        .encode_actuator(&ActuatorFrame {
            time_usec: 4000,
            rotor_command: [f64::NAN, 1.5, -0.5, f64::INFINITY],
            armed: true,
            lockstep: true,
        })
        .to_vec();
    let MavMessage::HIL_ACTUATOR_CONTROLS(m) = parse_with_rust_mavlink(&bytes) else {
        panic!("not HIL_ACTUATOR_CONTROLS");
    };
    assert_eq!(&m.controls[..4], &[0.0, 1.0, 0.0, 0.0]);
}

#[test]
fn an_encoded_actuator_frame_decodes_back_with_its_sequence() {
    let mut enc = ActuatorEncoder::new(41);
    let sent = ActuatorFrame {
        time_usec: 8000,
        rotor_command: [0.25, 0.5, 0.75, 1.0],
        armed: true,
        lockstep: true,
    };
    let bytes = enc.encode_actuator(&sent).to_vec();
    assert_eq!(
        decode_all(&bytes),
        vec![Ok(AutopilotMessage::Actuator {
            frame: sent,
            seq: 41
        })]
    );
    let hb = enc.encode_heartbeat(true).to_vec();
    let msgs = decode_all(&hb);
    assert_eq!(
        msgs,
        vec![Ok(AutopilotMessage::Heartbeat {
            armed: true,
            seq: 42
        })]
    );
    assert_eq!(msgs[0].as_ref().map(|m| m.seq()), Ok(42));
}

#[test]
fn messages_from_other_senders_or_of_other_ids_are_rejected() {
    // Given a GCS heartbeat (system 255) and a SYS_STATUS from the autopilot
    let mut act = actuator_bytes([0.5; 4], MavModeFlag::empty());
    let hb = encode_msg(
        header(255, 190, 0),
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
    );
    let status = encode_msg(
        header(1, 1, 1),
        &MavMessage::SYS_STATUS(SYS_STATUS_DATA::default()),
    );
    // Then they are typed errors.
    assert_eq!(
        decode_all(&hb),
        vec![Err(HilDecodeError::WrongSender {
            msg_id: 0,
            system: 255,
            component: 190
        })]
    );
    assert_eq!(
        decode_all(&status),
        vec![Err(HilDecodeError::UnexpectedMessage(1))]
    );
    // And an actuator frame whose sender byte is changed fails its CRC (the header is covered).
    act[5] = 2;
    assert_eq!(
        decode_all(&act),
        vec![Err(HilDecodeError::BadCrc { msg_id: 93 })]
    );
}

// ---- malformed input: errors, never panics ----

#[test]
fn an_empty_datagram_is_an_error() {
    assert_eq!(decode_all(&[]), vec![Err(HilDecodeError::Empty)]);
}

#[test]
fn every_truncation_of_a_valid_frame_is_an_error() {
    for golden in [
        GOLDEN_HIL_ACTUATOR_CONTROLS,
        GOLDEN_HEARTBEAT,
        GOLDEN_COMMAND_LONG_KICK,
        GOLDEN_COMMAND_INT,
    ] {
        let full = hex(golden);
        for n in 0..full.len() {
            let msgs = decode_all(&full[..n]);
            assert_eq!(msgs.len(), 1, "prefix {n}");
            assert!(msgs[0].is_err(), "prefix {n} decoded: {:?}", msgs[0]);
        }
    }
}

#[test]
fn every_single_bit_flip_is_detected() {
    for golden in [GOLDEN_HIL_ACTUATOR_CONTROLS, GOLDEN_COMMAND_LONG_KICK] {
        let full = hex(golden);
        for byte in 0..full.len() {
            for bit in 0..8 {
                let mut b = full.clone();
                b[byte] ^= 1 << bit;
                let msgs = decode_all(&b);
                assert!(
                    msgs.first().is_some_and(|m| m.is_err()),
                    "flip byte {byte} bit {bit} decoded: {msgs:?}"
                );
            }
        }
    }
}

#[test]
fn random_bytes_never_decode_and_never_panic() {
    let mut rng = SplitMix(42);
    let mut buf = [0u8; 300];
    for i in 0..20_000 {
        let len = (rng.next() % 300) as usize;
        for b in buf.iter_mut().take(len) {
            *b = rng.next() as u8;
        }
        // Half of them start with the MAVLink 2 marker to get past the first check.
        if i % 2 == 0 && len > 0 {
            buf[0] = 0xFD;
        }
        for m in decode_autopilot_datagram(&buf[..len]) {
            assert!(m.is_err(), "random datagram {i} decoded: {m:?}");
        }
        assert!(decode_command(&buf[..len]).is_err());
    }
}

#[test]
fn garbage_after_a_valid_frame_yields_the_frame_then_an_error() {
    let mut bytes = hex(GOLDEN_HEARTBEAT);
    bytes.extend_from_slice(&[0xFD, 0x09, 0x00]);
    let msgs = decode_all(&bytes);
    assert_eq!(msgs.len(), 2);
    assert!(msgs[0].is_ok());
    assert!(matches!(msgs[1], Err(HilDecodeError::Truncated { .. })));
}

#[test]
fn mavlink1_and_unsupported_flags_are_rejected() {
    let mut b = hex(GOLDEN_HEARTBEAT);
    b[0] = 0xFE;
    assert_eq!(decode_all(&b), vec![Err(HilDecodeError::NotMavlink2(0xFE))]);
    let mut b = hex(GOLDEN_HEARTBEAT);
    b[2] = 0x02;
    assert_eq!(
        decode_all(&b),
        vec![Err(HilDecodeError::UnsupportedFlags(0x02))]
    );
}

// ---- commands ----

fn command_long_from(system: u8, component: u8, cmd: COMMAND_LONG_DATA) -> Vec<u8> {
    encode_msg(header(system, component, 7), &MavMessage::COMMAND_LONG(cmd))
}

fn kick(d_theta: f32, d_phi: f32) -> COMMAND_LONG_DATA {
    COMMAND_LONG_DATA {
        param1: d_theta,
        param2: d_phi,
        command: MavCmd::MAV_CMD_USER_1,
        target_system: 1,
        target_component: 51,
        ..Default::default()
    }
}

#[test]
fn a_command_long_encoded_by_rust_mavlink_decodes_with_its_params_and_target() {
    let bytes = command_long_from(1, 1, kick(0.25, -0.5));
    let c = decode_command(&bytes).unwrap();
    assert_eq!(c.command, 31010);
    assert_eq!(c.all_params(), [0.25, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!((c.target_system, c.target_component), (1, 51));
    assert!(matches!(
        decode_all(&bytes)[..],
        [Ok(AutopilotMessage::Command { seq: 7, .. })]
    ));
}

#[test]
fn a_command_id_unknown_to_the_dialect_still_decodes() {
    // Patch the command field (payload offset 28) to 60000 and fix the CRC.
    let mut bytes = command_long_from(1, 1, kick(0.1, 0.0));
    let len = bytes[1] as usize;
    assert!(len >= 30);
    bytes[10 + 28..10 + 30].copy_from_slice(&60000u16.to_le_bytes());
    let crc = mavlink::calculate_crc(&bytes[1..10 + len], COMMAND_LONG_DATA::EXTRA_CRC);
    bytes[10 + len..10 + len + 2].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(decode_command(&bytes).unwrap().command, 60000);
}

#[test]
fn commands_from_others_or_damaged_are_typed_errors_never_panics() {
    let bytes = command_long_from(255, 190, kick(0.1, 0.0));
    assert!(matches!(
        decode_command(&bytes),
        Err(HilDecodeError::WrongSender { system: 255, .. })
    ));
    let good = command_long_from(1, 1, kick(0.1, 0.2));
    let mut bad_crc = good.clone();
    let n = bad_crc.len();
    bad_crc[n - 1] ^= 0xff;
    assert!(matches!(
        decode_command(&bad_crc),
        Err(HilDecodeError::BadCrc { .. })
    ));
    for cut in 0..good.len() {
        assert!(decode_command(&good[..cut]).is_err());
    }
    // A payload longer than COMMAND_LONG's 33 bytes.
    let mut long = good[..10].to_vec();
    long[1] = 40;
    long.extend_from_slice(&[1u8; 40]);
    let crc = mavlink::calculate_crc(&long[1..], COMMAND_LONG_DATA::EXTRA_CRC);
    long.extend_from_slice(&crc.to_le_bytes());
    assert!(matches!(
        decode_command(&long),
        Err(HilDecodeError::PayloadTooLong { len: 40, .. })
    ));
    // Not a command at all.
    assert_eq!(
        decode_command(&hex(GOLDEN_HEARTBEAT)),
        Err(HilDecodeError::UnexpectedMessage(0))
    );
}

#[test]
fn a_forwarded_command_long_parses_as_rust_mavlinks_command_long() {
    let cmd = SimCommand::long(31010, [0.25, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0], (1, 51));
    let mut enc = ActuatorEncoder::new(9);
    let bytes = enc.encode_command(&cmd).to_vec();
    assert_eq!((bytes[4], bytes[5], bytes[6]), (9, 1, 1));
    let MavMessage::COMMAND_LONG(m) = parse_with_rust_mavlink(&bytes) else {
        panic!("not COMMAND_LONG");
    };
    assert_eq!(m.command, MavCmd::MAV_CMD_USER_1);
    assert_eq!((m.param1, m.param2, m.param7), (0.25, -0.5, 0.0));
    assert_eq!((m.target_system, m.target_component), (1, 51));
    // And the simulator decodes it back to the same command.
    assert_eq!(decode_command(&bytes), Ok(cmd));
}

#[test]
fn a_forwarded_command_int_keeps_its_int_coordinates_and_frame() {
    let cmd = command_int();
    let mut enc = ActuatorEncoder::new(0);
    let bytes = enc.encode_command(&cmd).to_vec();
    let MavMessage::COMMAND_INT(m) = parse_with_rust_mavlink(&bytes) else {
        panic!("not COMMAND_INT");
    };
    assert_eq!((m.x, m.y, m.z, m.param1), (123, -456, 7.5, 0.1));
    assert_eq!(m.frame as u8, 6);
    assert_eq!(m.command, MavCmd::MAV_CMD_USER_1);
    assert_eq!(decode_command(&bytes), Ok(cmd));
}

fn ack_from(system: u8, component: u8, command: u16, result: u8) -> Vec<u8> {
    let c = command.to_le_bytes();
    let payload = [c[0], c[1], result, 0, 0, 0, 0, 0, 1, 1];
    let mut buf = vec![
        0xFD,
        payload.len() as u8,
        0,
        0,
        0,
        system,
        component,
        77,
        0,
        0,
    ];
    buf.extend_from_slice(&payload);
    let crc = mavlink::calculate_crc(&buf[1..], COMMAND_ACK_DATA::EXTRA_CRC);
    buf.extend_from_slice(&crc.to_le_bytes());
    buf
}

#[test]
fn the_command_ack_parses_with_rust_mavlinks_own_layout_and_crc() {
    let mut enc = SensorEncoder::new(3);
    let bytes = enc
        .encode_command_ack(&CommandAck {
            command: 31010,
            result: 4,
            target_system: 1,
            target_component: 1,
        })
        .to_vec();
    assert_eq!((bytes[4], bytes[5], bytes[6]), (3, 1, 51));
    let MavMessage::COMMAND_ACK(ack) = parse_with_rust_mavlink(&bytes) else {
        panic!("not COMMAND_ACK");
    };
    assert_eq!(ack.command, MavCmd::MAV_CMD_USER_1);
    assert_eq!(ack.result, MavResult::MAV_RESULT_FAILED);
    assert_eq!(&bytes[10 + 8..10 + 10], &[1, 1]);
}

#[test]
fn the_simulators_ack_is_kept_until_taken_even_beside_a_sensor_frame() {
    let mut d = SensorDecoder::new();
    // An ACK alone completes no frame.
    assert_eq!(d.decode(&ack_from(1, 51, 31010, 0)), Ok(None));
    assert_eq!(
        d.take_command_ack(),
        Some(CommandAck {
            command: 31010,
            result: 0,
            target_system: 1,
            target_component: 1
        })
    );
    assert_eq!(d.take_command_ack(), None);
    // More than PENDING_ACKS: the oldest are kept, in order.
    for r in 0..6u8 {
        assert_eq!(d.decode(&ack_from(1, 51, 400, r)), Ok(None));
    }
    for r in 0..hil_wire::constants::PENDING_ACKS as u8 {
        assert_eq!(d.take_command_ack().map(|a| a.result), Some(r));
    }
    assert_eq!(d.take_command_ack(), None);
    // An ACK in front of a sensor frame is kept and the frame still completes.
    let bytes = [ack_from(1, 51, 31010, 2), golden_ideal_datagram()].concat();
    assert_eq!(d.decode(&bytes), Ok(Some(ideal_frame_300())));
    assert_eq!(d.take_command_ack().map(|a| a.result), Some(2));
}

#[test]
fn acks_from_others_or_damaged_are_typed_errors() {
    let mut d = SensorDecoder::new();
    assert!(matches!(
        d.decode(&ack_from(1, 1, 31010, 0)),
        Err(HilDecodeError::WrongSender { component: 1, .. })
    ));
    let mut bad = ack_from(1, 51, 31010, 0);
    let n = bad.len();
    bad[n - 2] ^= 0x55;
    assert!(matches!(d.decode(&bad), Err(HilDecodeError::BadCrc { .. })));
    let good = ack_from(1, 51, 31010, 0);
    for cut in 1..good.len() {
        assert!(d.decode(&good[..cut]).is_err());
    }
    assert_eq!(d.take_command_ack(), None);
}
