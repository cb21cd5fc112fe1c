//! Golden frames of the HIL link, checked once for both binaries: every message our codec
//! writes must equal pymavlink's bytes (an independent implementation), and every golden
//! frame must decode to the typed values behind it. The frames and the typed values are in
//! `common/mod.rs` (from `tools/golden/make_golden_frames.py`).

use crate::common;

use common::*;
use hil_wire::frames::ned_from_paper;
use hil_wire::{
    decode_autopilot_datagram, decode_command, ActuatorEncoder, ActuatorFrame, AutopilotMessage,
    CommandAck, Imu, SensorDecoder, SensorEncoder, SensorFrame, SimCommand,
};
use mavlink::dialects::common::{
    HilActuatorControlsFlags, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType,
    HEARTBEAT_DATA, HIL_ACTUATOR_CONTROLS_DATA,
};
use mavlink::MavHeader;

fn encode_msg(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut v = Vec::new();
    mavlink::write_v2_msg(&mut v, header, msg).expect("write to vec");
    v
}

fn ap_header(seq: u8) -> MavHeader {
    MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: seq,
    }
}

fn kick() -> SimCommand {
    SimCommand::long(31010, [0.25, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0], (1, 51))
}

// ---- simulator → autopilot: encode ----

#[test]
fn the_ideal_datagram_matches_pymavlink() {
    // Given the typed frame 300 of the `ideal` profile and an encoder whose next seq is 10
    let mut enc = SensorEncoder::new(10);
    // When it is encoded
    let bytes = enc.encode(&ideal_frame_300()).to_vec();
    // Then the datagram is ODOMETRY, DEBUG_VECT "SWING", HIL_SENSOR, byte for byte as pymavlink.
    assert_eq!(bytes, golden_ideal_datagram());
}

#[test]
fn frame_zero_imu_only_sets_the_reset_bit_and_matches_pymavlink() {
    // Given frame 0 of a run, IMU at rest (specific force +9.8125 up), nothing else
    let frame = SensorFrame {
        time_usec: 0,
        reset: true,
        imu: Some(Imu {
            specific_force_m_s2: [0.0, 0.0, 9.8125],
            gyro_rad_s: [0.0; 3],
        }),
        ..Default::default()
    };
    // Then only HIL_SENSOR is sent, zacc = −9.8125 (FRD), fields 0x3F | bit 31.
    let mut enc = SensorEncoder::new(0);
    assert_eq!(
        enc.encode(&frame),
        hex(GOLDEN_HIL_SENSOR_FRAME0_RESET).as_slice()
    );
}

#[test]
fn the_sensing_datagram_mocap_gps_full_hil_sensor_matches_pymavlink() {
    // Given frame 300 with a mocap pose 4 ms old, a GPS fix 100 ms old, IMU, mag and baro
    let mut enc = SensorEncoder::new(20);
    // When encoded
    let bytes = enc.encode(&sensing_frame_300()).to_vec();
    // Then ODOMETRY (MOCAP, NaN velocity/rates, covariance diagonal), HIL_GPS (with the
    // id/yaw extensions) and the full HIL_SENSOR (fields 0x1BFF) are pymavlink's bytes.
    assert_eq!(bytes, golden_sensing_datagram());
}

#[test]
fn the_encoder_reuses_its_buffer_and_counts_the_sequence() {
    let mut enc = SensorEncoder::new(254);
    let a = enc.encode(&ideal_frame_300()).to_vec();
    let b = enc.encode(&ideal_frame_300()).to_vec();
    assert_eq!(a.len(), b.len());
    // seq 254, 255, 0 then 1, 2, 3: the first message of the second datagram has seq 1.
    assert_eq!(a[4], 254);
    assert_eq!(b[4], 1);
}

#[test]
fn the_command_ack_matches_pymavlink() {
    let mut enc = SensorEncoder::new(3);
    let bytes = enc.encode_command_ack(&CommandAck {
        command: 31010,
        result: 4,
        target_system: 1,
        target_component: 1,
    });
    assert_eq!(bytes, hex(GOLDEN_COMMAND_ACK).as_slice());
}

// ---- simulator → autopilot: decode ----

#[test]
fn the_ideal_datagram_decodes_to_the_paper_frame_values() {
    // Given pymavlink's ODOMETRY + DEBUG_VECT "SWING" + HIL_SENSOR of frame 300
    let mut dec = SensorDecoder::new();
    // When decoded
    let frame = dec.decode(&golden_ideal_datagram()).expect("valid");
    // Then every NED/FRD value is back in the paper's frames (all values exact in f32),
    // and the frame was closed by the HIL_SENSOR with seq 12.
    assert_eq!(frame, Some(ideal_frame_300()));
    assert_eq!(dec.last_seq(), Some(12));
}

#[test]
fn golden_frame_zero_carries_the_reset_flag_and_nothing_but_the_imu() {
    let mut dec = SensorDecoder::new();
    let frame = dec
        .decode(&hex(GOLDEN_HIL_SENSOR_FRAME0_RESET))
        .expect("valid")
        .expect("complete");
    assert_eq!(frame.time_usec, 0);
    assert!(frame.reset);
    assert_eq!(
        frame.imu,
        Some(Imu {
            specific_force_m_s2: [0.0, 0.0, 9.8125],
            gyro_rad_s: [0.0; 3],
        })
    );
    assert_eq!(frame.odometry, None);
    assert_eq!(frame.swing, None);
    assert_eq!((frame.mag, frame.baro, frame.gps), (None, None, None));
}

#[test]
fn the_sensing_datagram_decodes_to_the_typed_groups() {
    // Given pymavlink's mocap ODOMETRY + HIL_GPS + full HIL_SENSOR of frame 300
    let mut dec = SensorDecoder::new();
    let frame = dec
        .decode(&golden_sensing_datagram())
        .expect("valid")
        .expect("complete");
    let want = sensing_frame_300();
    // Then IMU, magnetometer, barometer and the mocap pose are exact (dyadic values) …
    assert_eq!(frame.time_usec, FRAME_300_USEC);
    assert_eq!(
        (frame.imu, frame.mag, frame.baro),
        (want.imu, want.mag, want.baro)
    );
    let o = frame.odometry.expect("mocap pose");
    assert_eq!(o, mocap_300());
    assert!(is_mocap(&o));
    assert_eq!((o.velocity_m_s, o.body_rate_rad_s), (None, None));
    assert_eq!(o.time_usec, FRAME_300_USEC - 4000);
    // … and the GPS fix is the typed one to the wire's resolution (1e-7°, mm, cm, cdeg).
    let g = frame.gps.expect("gps");
    let w = gps_300();
    assert_eq!((g.time_usec, g.fix_type, g.id), (w.time_usec, 3, 0));
    assert!((g.lat_deg - w.lat_deg).abs() < 1e-9 && (g.lon_deg - w.lon_deg).abs() < 1e-9);
    assert_eq!(
        (g.alt_amsl_m, g.eph_m, g.epv_m),
        (488.25, Some(0.5), Some(0.8))
    );
    assert_eq!(g.velocity_m_s, [1.25, -0.5, 0.25]);
    assert_eq!(g.satellites_visible, Some(10));
    assert_eq!(g.yaw_rad, Some((-30f64).to_radians()));
    // And it is exactly what `quantised` predicts.
    assert_eq!(Ok(frame), want.quantised());
    assert_eq!(frame.swing, None);
}

#[test]
fn frame_parts_in_separate_datagrams_are_assembled() {
    // Given the same three messages sent one per datagram (another simulator's style)
    let mut dec = SensorDecoder::new();
    assert_eq!(dec.decode(&hex(GOLDEN_ODOMETRY)), Ok(None));
    assert_eq!(dec.decode(&hex(GOLDEN_DEBUG_VECT_SWING)), Ok(None));
    // Then HIL_SENSOR closes the same frame.
    assert_eq!(
        dec.decode(&hex(GOLDEN_HIL_SENSOR)),
        Ok(Some(ideal_frame_300()))
    );
}

#[test]
fn the_golden_command_ack_is_kept_by_the_autopilots_decoder() {
    let mut dec = SensorDecoder::new();
    assert_eq!(dec.decode(&hex(GOLDEN_COMMAND_ACK)), Ok(None));
    assert_eq!(
        dec.take_command_ack(),
        Some(CommandAck {
            command: 31010,
            result: 4,
            target_system: 1,
            target_component: 1
        })
    );
}

// ---- autopilot → simulator: encode ----

#[test]
fn the_actuator_frame_encodes_to_pymavlinks_bytes() {
    let mut enc = ActuatorEncoder::new(7);
    let bytes = enc.encode_actuator(&ActuatorFrame {
        time_usec: 1_200_000,
        rotor_command: [0.5, 0.625, 0.375, 0.75],
        armed: true,
        lockstep: true,
    });
    assert_eq!(bytes, hex(GOLDEN_HIL_ACTUATOR_CONTROLS).as_slice());
}

#[test]
fn the_heartbeat_encodes_to_pymavlinks_bytes() {
    let mut enc = ActuatorEncoder::new(8);
    assert_eq!(
        enc.encode_heartbeat(false),
        hex(GOLDEN_HEARTBEAT).as_slice()
    );
}

#[test]
fn forwarded_commands_encode_to_pymavlinks_bytes() {
    let mut enc = ActuatorEncoder::new(9);
    assert_eq!(
        enc.encode_command(&kick()),
        hex(GOLDEN_COMMAND_LONG_KICK).as_slice()
    );
    assert_eq!(
        enc.encode_command(&command_int()),
        hex(GOLDEN_COMMAND_INT).as_slice()
    );
}

#[test]
fn rust_mavlink_encodes_the_same_actuator_bytes_as_pymavlink() {
    // The generated types we build on agree with pymavlink too.
    let mut controls = [0.0f32; 16];
    controls[..4].copy_from_slice(&[0.5, 0.625, 0.375, 0.75]);
    let msg = MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
        time_usec: 1_200_000,
        flags: HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP,
        controls,
        mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED | MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED,
    });
    assert_eq!(
        encode_msg(ap_header(7), &msg),
        hex(GOLDEN_HIL_ACTUATOR_CONTROLS)
    );
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        system_status: MavState::MAV_STATE_STANDBY,
        mavlink_version: 3,
    });
    assert_eq!(encode_msg(ap_header(8), &hb), hex(GOLDEN_HEARTBEAT));
}

// ---- autopilot → simulator: decode ----

fn decode_all(bytes: &[u8]) -> Vec<Result<AutopilotMessage, hil_wire::HilDecodeError>> {
    decode_autopilot_datagram(bytes).collect()
}

#[test]
fn golden_actuator_controls_decode_to_the_typed_frame() {
    assert_eq!(
        decode_all(&hex(GOLDEN_HIL_ACTUATOR_CONTROLS)),
        vec![Ok(AutopilotMessage::Actuator {
            frame: ActuatorFrame {
                time_usec: 1_200_000,
                rotor_command: [0.5, 0.625, 0.375, 0.75],
                armed: true,
                lockstep: true,
            },
            seq: 7,
        })]
    );
}

#[test]
fn golden_heartbeat_decodes_disarmed() {
    assert_eq!(
        decode_all(&hex(GOLDEN_HEARTBEAT)),
        vec![Ok(AutopilotMessage::Heartbeat {
            armed: false,
            seq: 8
        })]
    );
}

#[test]
fn two_messages_in_one_datagram_both_decode() {
    let bytes = [hex(GOLDEN_HIL_ACTUATOR_CONTROLS), hex(GOLDEN_HEARTBEAT)].concat();
    let msgs = decode_all(&bytes);
    assert_eq!(msgs.len(), 2);
    assert!(matches!(msgs[0], Ok(AutopilotMessage::Actuator { .. })));
    assert!(matches!(msgs[1], Ok(AutopilotMessage::Heartbeat { .. })));
}

#[test]
fn golden_commands_decode_with_their_params_targets_and_seq() {
    assert_eq!(
        decode_all(&hex(GOLDEN_COMMAND_LONG_KICK)),
        vec![Ok(AutopilotMessage::Command {
            command: kick(),
            seq: 9
        })]
    );
    let c = decode_command(&hex(GOLDEN_COMMAND_LONG_KICK)).expect("valid");
    assert_eq!(c.command, 31010);
    assert_eq!(c.all_params(), [0.25, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!((c.target_system, c.target_component), (1, 51));
    let i = decode_command(&hex(GOLDEN_COMMAND_INT)).expect("valid");
    assert_eq!(i, command_int());
    assert_eq!(i.all_params(), [0.1, 0.0, 0.0, 0.0, 123.0, -456.0, 7.5]);
}

#[test]
fn golden_state_values_match_the_frames_module() {
    // The golden ODOMETRY position is the frames-module image of the paper position.
    assert_eq!(ned_from_paper([1.5, -2.25, 3.0]), [1.5, 2.25, -3.0]);
}

// ---- BATTERY_STATUS (the plant's battery) ----

fn battery_4s() -> hil_wire::Battery {
    hil_wire::Battery {
        voltage_v: 15.832,
        current_a: Some(14.25),
        consumed_mah: Some(1234.0),
        energy_j: Some(64_800.0),
        remaining: Some(0.73),
    }
}

#[test]
fn a_battery_reading_goes_before_hil_sensor_as_pymavlinks_battery_status() {
    // Given frame 0 (IMU only) with a battery reading, encoder at seq 255
    let frame = SensorFrame {
        time_usec: 0,
        reset: true,
        imu: Some(Imu {
            specific_force_m_s2: [0.0, 0.0, 9.8125],
            gyro_rad_s: [0.0; 3],
        }),
        battery: Some(battery_4s()),
        ..Default::default()
    };
    let mut enc = SensorEncoder::new(255);
    // Then the datagram is pymavlink's BATTERY_STATUS (seq 255) then its HIL_SENSOR (seq 0)
    let mut want = hex(GOLDEN_BATTERY_STATUS_4S);
    want.extend(hex(GOLDEN_HIL_SENSOR_FRAME0_RESET));
    assert_eq!(enc.encode(&frame), want.as_slice());
    // And decodes back to the frame, the battery in SI units
    let mut dec = SensorDecoder::new();
    let back = dec.decode(&want).expect("valid").expect("a frame");
    assert_eq!(back.battery, Some(battery_4s()));
    assert_eq!(back, frame.quantised().expect("finite"));
}

#[test]
fn a_battery_over_65_v_spans_two_cells_and_minus_one_is_unknown() {
    let b = hil_wire::Battery {
        voltage_v: 70.0,
        ..Default::default()
    };
    let frame = SensorFrame {
        time_usec: 0,
        reset: true,
        imu: Some(Imu {
            specific_force_m_s2: [0.0, 0.0, 9.8125],
            gyro_rad_s: [0.0; 3],
        }),
        battery: Some(b),
        ..Default::default()
    };
    let bytes = SensorEncoder::new(7).encode(&frame).to_vec();
    assert_eq!(&bytes[..48], hex(GOLDEN_BATTERY_STATUS_70V).as_slice());
    let back = SensorDecoder::new().decode(&bytes).unwrap().unwrap();
    assert_eq!(back.battery, Some(b));
}

#[test]
fn a_battery_status_attaches_only_to_the_hil_sensor_of_its_datagram() {
    // A BATTERY_STATUS alone is no frame, and is not carried into the next datagram's frame
    let mut dec = SensorDecoder::new();
    assert_eq!(dec.decode(&hex(GOLDEN_BATTERY_STATUS_4S)), Ok(None));
    let f = dec
        .decode(&hex(GOLDEN_HIL_SENSOR_FRAME0_RESET))
        .unwrap()
        .unwrap();
    assert_eq!(f.battery, None);
}

#[test]
fn a_bad_battery_status_is_rejected_and_changes_nothing() {
    use mavlink::dialects::common::{MavBatteryFunction, MavBatteryType, BATTERY_STATUS_DATA};
    let good = BATTERY_STATUS_DATA {
        current_consumed: 10,
        energy_consumed: 10,
        temperature: i16::MAX,
        voltages: [
            16000,
            u16::MAX,
            u16::MAX,
            u16::MAX,
            u16::MAX,
            u16::MAX,
            u16::MAX,
            u16::MAX,
            u16::MAX,
            u16::MAX,
        ],
        current_battery: 100,
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        battery_remaining: 50,
    };
    let sim = MavHeader {
        system_id: 1,
        component_id: 51,
        sequence: 0,
    };
    let bad = [
        BATTERY_STATUS_DATA {
            id: 1,
            ..good.clone()
        },
        BATTERY_STATUS_DATA {
            battery_remaining: 101,
            ..good.clone()
        },
        BATTERY_STATUS_DATA {
            battery_remaining: -2,
            ..good.clone()
        },
        BATTERY_STATUS_DATA {
            current_consumed: -5,
            ..good.clone()
        },
        BATTERY_STATUS_DATA {
            voltages: [u16::MAX; 10],
            ..good.clone()
        },
    ];
    for b in bad {
        let mut bytes = encode_msg(sim, &MavMessage::BATTERY_STATUS(b.clone()));
        bytes.extend(hex(GOLDEN_HIL_SENSOR_FRAME0_RESET));
        let mut dec = SensorDecoder::new();
        assert!(
            matches!(
                dec.decode(&bytes),
                Err(hil_wire::HilDecodeError::OutOfRange { msg_id: 147, .. })
            ),
            "{b:?}"
        );
    }
    let mut bytes = encode_msg(sim, &MavMessage::BATTERY_STATUS(good));
    bytes.extend(hex(GOLDEN_HIL_SENSOR_FRAME0_RESET));
    let f = SensorDecoder::new().decode(&bytes).unwrap().unwrap();
    let b = f.battery.expect("battery");
    assert_eq!(
        (b.voltage_v, b.current_a, b.remaining),
        (16.0, Some(1.0), Some(0.5))
    );
}
