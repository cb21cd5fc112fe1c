//! PX4's simulator interface and the payload telemetry, checked against pymavlink's golden
//! frames (`tools/golden/make_golden_frames.py`: `px4_frames()`, `telemetry_frames()`):
//! HIL_STATE_QUATERNION in PX4's units, PX4's own HEARTBEAT / MAVLink 1 HIL_ACTUATOR_CONTROLS /
//! SET_MESSAGE_INTERVAL decoded from any sender, the TCP stream reassembly (split reads,
//! garbage, false start bytes, bad CRCs), and the telemetry encoder.

use crate::common;

use common::*;
use hil_wire::constants::MAV_CMD_SET_MESSAGE_INTERVAL;
use hil_wire::{
    decode_ground_truth, decode_px4_frame, CommandLocation, GroundTruth, HilDecodeError,
    Px4Message, Px4StreamDecoder, SensorEncoder, TelemetryEncoder,
};

/// The ground truth behind the golden HIL_STATE_QUATERNION (see the script).
fn truth_300() -> GroundTruth {
    GroundTruth {
        time_usec: FRAME_300_USEC,
        euler_rad: [0.0; 3],
        body_rate_rad_s: [0.25, 0.5, -0.75],
        lat_deg: 47.397742,
        lon_deg: 8.545594,
        alt_amsl_m: 488.25,
        velocity_m_s: [1.25, -0.5, 0.25],
        acceleration_m_s2: [0.5, -0.25, 1.0],
        airspeed_m_s: 1.5,
    }
}

#[test]
fn ground_truth_encodes_as_pymavlink_in_px4s_units() {
    // Given frame 300's truth and an encoder whose next sequence number is 30
    let mut enc = SensorEncoder::new(30);
    // When it is encoded as HIL_STATE_QUATERNION
    let bytes = enc.encode_ground_truth(&truth_300()).to_vec();
    // Then it is pymavlink's frame: FRD rates, NED cm/s, NED mm/s², degE7, mm
    assert_eq!(bytes, hex(GOLDEN_HIL_STATE_QUATERNION));
}

#[test]
fn ground_truth_decodes_back_within_its_quantisation() {
    // Given pymavlink's HIL_STATE_QUATERNION
    let g = decode_ground_truth(&hex(GOLDEN_HIL_STATE_QUATERNION)).expect("decodes");
    // Then the paper-frame values come back (integers are exact here)
    let t = truth_300();
    assert_eq!(g.time_usec, t.time_usec);
    assert_eq!(g.velocity_m_s, t.velocity_m_s);
    assert_eq!(g.acceleration_m_s2, t.acceleration_m_s2);
    assert_eq!(g.body_rate_rad_s, t.body_rate_rad_s);
    assert!((g.lat_deg - t.lat_deg).abs() < 1e-9 && (g.lon_deg - t.lon_deg).abs() < 1e-9);
    assert!((g.alt_amsl_m - 488.25).abs() < 1e-9 && (g.airspeed_m_s - 1.5).abs() < 1e-12);
    assert!(g.euler_rad.iter().all(|a| a.abs() < 1e-12));
}

#[test]
fn ground_truth_saturates_instead_of_wrapping() {
    // Given a truth beyond int16 cm/s and mm/s² and a negative airspeed
    let t = GroundTruth {
        velocity_m_s: [400.0, -400.0, 0.0],
        acceleration_m_s2: [0.0, 0.0, -50.0],
        airspeed_m_s: -3.0,
        lat_deg: 47.0,
        ..GroundTruth::default()
    };
    let g = decode_ground_truth(SensorEncoder::new(0).encode_ground_truth(&t)).unwrap();
    // Then each saturates at its limit with the right sign (z up → D positive)
    assert_eq!(g.velocity_m_s[0], 327.67);
    assert_eq!(g.velocity_m_s[1], -327.67);
    assert_eq!(g.acceleration_m_s2[2], -32.767);
    assert_eq!(g.airspeed_m_s, 0.0);
}

#[test]
fn px4s_heartbeat_actuators_in_mavlink1_and_interval_request_decode_from_its_system_id() {
    // Given PX4 instance 1's messages (system 2)
    // Then its heartbeat is armed
    assert_eq!(
        decode_px4_frame(&hex(GOLDEN_PX4_HEARTBEAT)),
        Ok(Px4Message::Heartbeat {
            sender: (2, 1),
            armed: true
        })
    );
    // And its MAVLink 1 HIL_ACTUATOR_CONTROLS carry the controls, armed and lockstep
    let Ok(Px4Message::Actuators { sender, actuators }) =
        decode_px4_frame(&hex(GOLDEN_PX4_HIL_ACTUATOR_CONTROLS_V1))
    else {
        panic!("actuators expected");
    };
    assert_eq!(sender, (2, 1));
    assert_eq!(actuators.time_usec, FRAME_300_USEC);
    assert_eq!(&actuators.controls[..4], &[0.5, 0.625, 0.375, 0.75]);
    assert!(actuators.controls[4..].iter().all(|&c| c == 0.0));
    assert!(actuators.armed && actuators.lockstep);
    // And its request for HIL_STATE_QUATERNION every 5 ms
    let Ok(Px4Message::Command { sender, command }) =
        decode_px4_frame(&hex(GOLDEN_PX4_SET_MESSAGE_INTERVAL))
    else {
        panic!("command expected");
    };
    assert_eq!(sender, (2, 1));
    assert_eq!(command.command, MAV_CMD_SET_MESSAGE_INTERVAL);
    assert_eq!(command.params[..2], [115.0, 5000.0]);
    assert!(matches!(command.location, CommandLocation::Long { .. }));
    assert_eq!((command.target_system, command.target_component), (0, 0));
}

#[test]
fn the_stream_decoder_reassembles_frames_split_at_every_byte() {
    // Given PX4's three messages back to back, as TCP might deliver them
    let stream = [
        hex(GOLDEN_PX4_HEARTBEAT),
        hex(GOLDEN_PX4_SET_MESSAGE_INTERVAL),
        hex(GOLDEN_PX4_HIL_ACTUATOR_CONTROLS_V1),
    ]
    .concat();
    // When they arrive one byte per read
    let mut d = Px4StreamDecoder::new();
    let mut got = Vec::new();
    for b in &stream {
        d.push(std::slice::from_ref(b));
        while let Some(m) = d.next() {
            got.push(m.expect("no error in a clean stream"));
        }
    }
    // Then exactly the three messages come out, in order, nothing left over
    assert_eq!(got.len(), 3);
    assert!(matches!(got[0], Px4Message::Heartbeat { .. }));
    assert!(matches!(got[1], Px4Message::Command { .. }));
    assert!(matches!(got[2], Px4Message::Actuators { .. }));
    assert_eq!(d.pending(), 0);
}

#[test]
fn garbage_false_start_bytes_and_bad_crcs_are_skipped_and_the_real_frames_survive() {
    // Given garbage, a false MAVLink 2 start byte claiming a long frame, a corrupted frame
    // and then a valid actuator message
    let mut corrupted = hex(GOLDEN_PX4_HEARTBEAT);
    corrupted[12] ^= 0xff;
    let stream = [
        vec![0x00, 0x11, 0x22],
        vec![0xfd, 0x40, 0x00],
        corrupted,
        hex(GOLDEN_PX4_HIL_ACTUATOR_CONTROLS_V1),
        hex(GOLDEN_PX4_HEARTBEAT),
    ]
    .concat();
    let mut d = Px4StreamDecoder::new();
    d.push(&stream);
    let mut ok = Vec::new();
    let mut errors = 0;
    while let Some(m) = d.next() {
        match m {
            Ok(m) => ok.push(m),
            Err(_) => errors += 1,
        }
    }
    // Then the two valid messages after the mess are decoded and the mess is counted
    assert!(errors >= 2, "errors {errors}");
    let kinds: Vec<_> = ok
        .iter()
        .map(|m| matches!(m, Px4Message::Actuators { .. }))
        .collect();
    assert_eq!(kinds, [true, false], "{ok:?}");
}

#[test]
fn a_valid_message_the_simulator_does_not_use_is_other_and_an_unknown_id_is_an_error() {
    // Given the in-house COMMAND_ACK golden frame (a valid common message) and a frame with
    // an id outside the dialect
    assert_eq!(
        decode_px4_frame(&hex(GOLDEN_COMMAND_ACK)),
        Ok(Px4Message::Other {
            sender: (1, 51),
            msg_id: 77
        })
    );
    let mut unknown = hex(GOLDEN_PX4_HEARTBEAT);
    unknown[7] = 0xee;
    unknown[8] = 0xee;
    assert_eq!(
        decode_px4_frame(&unknown),
        Err(HilDecodeError::UnexpectedMessage(0xeeee))
    );
}

#[test]
fn telemetry_frames_match_pymavlink() {
    // Given the telemetry identity 51/51
    let mut t = TelemetryEncoder::new(51, 51);
    // When a heartbeat, the swing and the tension are appended
    t.heartbeat();
    t.debug_vect("SWING", FRAME_300_USEC, [0.0625, -0.1875, 0.0])
        .unwrap();
    t.named_value_float("TENSION", FRAME_300_USEC, 8.375)
        .unwrap();
    // Then the datagram is pymavlink's three frames
    let expected = [
        hex(GOLDEN_TELEMETRY_HEARTBEAT),
        hex(GOLDEN_TELEMETRY_SWING),
        hex(GOLDEN_TELEMETRY_TENSION),
    ]
    .concat();
    assert_eq!(t.datagram(), expected.as_slice());
    t.clear();
    assert!(t.datagram().is_empty());
}

#[test]
fn telemetry_names_that_mavlink_cannot_carry_are_refused() {
    let mut t = TelemetryEncoder::new(51, 51);
    assert!(t.debug_vect("ELEVEN_CHRS", 0, [0.0; 3]).is_err());
    assert!(t.named_value_float("", 0, 1.0).is_err());
    assert!(t.named_value_float("ΘL", 0, 1.0).is_err());
    assert!(t.datagram().is_empty());
}
