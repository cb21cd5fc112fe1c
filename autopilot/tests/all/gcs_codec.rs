//! GCS codec: golden frames (from pymavlink), round trips of every message, bad input.
// The deprecated MISSION_REQUEST / MISSION_SET_CURRENT and frame 6 are what clients still
// send; the tests build them on purpose.
#![allow(deprecated)]
// `..Default::default()` keeps the literals valid with or without the crate's
// `mav2-message-extensions` feature.
#![allow(clippy::needless_update)]

use autopilot::commander::command::CommandCoords;
use autopilot::commander::status::{severity, StatusText};
use autopilot::gcs::messages::*;
use autopilot::link::gcs_codec::{CodecStats, DecodeError, DecodedFrame, GcsCodec};
use autopilot::mission::{MissionItem, MissionMsg};
use mavlink::dialects::common::*;
use mavlink::{MavHeader, MavlinkReader, MavlinkVersion, Message};

fn encode_one(msg: &GcsOutbound) -> Vec<u8> {
    GcsCodec::new(1, 1).encode(msg).to_vec()
}

fn parse_with_crate(bytes: &[u8]) -> MavMessage {
    let mut r = MavlinkReader::new(bytes);
    let (h, m) = r.read_any_message::<MavMessage>().expect("valid frame");
    assert_eq!((h.system_id, h.component_id), (1, 1));
    m
}

fn decode(bytes: &[u8]) -> Vec<Result<DecodedFrame, DecodeError>> {
    let mut c = GcsCodec::new(1, 1);
    let mut out = Vec::new();
    c.decode_datagram(bytes, |r| out.push(r));
    out
}

fn decode_one(bytes: &[u8]) -> DecodedFrame {
    let mut v = decode(bytes);
    assert_eq!(v.len(), 1);
    v.remove(0).expect("decodes")
}

fn from_gcs(msg: &MavMessage, v1: bool) -> Vec<u8> {
    let h = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 7,
    };
    let mut b = Vec::new();
    if v1 {
        mavlink::write_v1_msg(&mut b, h, msg).expect("v1");
    } else {
        mavlink::write_v2_msg(&mut b, h, msg).expect("v2");
    }
    b
}

/// A hand-made MAVLink 2 frame (for ids the crate's enums cannot express).
fn raw_v2(msg_id: u32, payload: &[u8]) -> Vec<u8> {
    let id = msg_id.to_le_bytes();
    let mut b = vec![
        0xFD,
        payload.len() as u8,
        0,
        0,
        0,
        255,
        190,
        id[0],
        id[1],
        id[2],
    ];
    b.extend_from_slice(payload);
    let crc = mavlink::calculate_crc(&b[1..], MavMessage::extra_crc(msg_id));
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn golden_frames_match_pymavlink() {
    // Given the bytes pymavlink 2.x packs for the same messages (sys 1, comp 1, seq 0).
    let hb = encode_one(&GcsOutbound::Heartbeat {
        base_mode: 29,
        custom_mode: 0x0304_0000,
        system_status: 3,
    });
    assert_eq!(
        hb,
        [253, 9, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0, 4, 3, 2, 12, 29, 3, 3, 45, 199]
    );
    // COMMAND_ACK of an id outside the crate's MavCmd, with the target extension.
    let ack = encode_one(&GcsOutbound::CommandAck {
        command: 31999,
        result: 3,
        target_system: 255,
        target_component: 190,
    });
    assert_eq!(
        ack,
        [253, 10, 0, 0, 0, 1, 1, 77, 0, 0, 255, 124, 3, 0, 0, 0, 0, 0, 255, 190, 160, 108]
    );
    let mc = encode_one(&GcsOutbound::MissionCurrent {
        seq: 2,
        total: 5,
        mission_state: 3,
    });
    assert_eq!(
        mc,
        [253, 5, 0, 0, 0, 1, 1, 42, 0, 0, 2, 0, 5, 0, 3, 218, 95]
    );
    let ma = encode_one(&GcsOutbound::MissionAck {
        result: 3,
        mission_type: 1,
        target: (255, 190),
    });
    assert_eq!(
        ma,
        [253, 4, 0, 0, 0, 1, 1, 47, 0, 0, 255, 190, 3, 1, 196, 6]
    );
}

#[test]
fn sequence_numbers_increase_and_wrap() {
    let mut c = GcsCodec::new(1, 1);
    let m = GcsOutbound::ExtendedSysState { landed_state: 1 };
    for i in 0..300u32 {
        assert_eq!(c.encode(&m)[4], (i % 256) as u8);
    }
}

type Check = Box<dyn Fn(&MavMessage) -> bool>;

#[test]
fn every_outbound_message_parses_in_the_crate() {
    // Given one of every typed outbound message, When encoded, Then rust-mavlink's own
    // reader parses it back with the same fields.
    let t = StatusText::new(severity::WARNING, "Param refused");
    let cases: Vec<(GcsOutbound, Check)> = vec![
        (
            GcsOutbound::AutopilotVersion {
                capabilities: 8348,
                flight_sw_version: 0x10000,
                uid: 42,
            },
            Box::new(
                |m| matches!(m, MavMessage::AUTOPILOT_VERSION(a) if a.capabilities.bits() == 8348 && a.uid == 42 && a.flight_sw_version == 0x10000),
            ),
        ),
        (
            GcsOutbound::SysStatus(SysStatus {
                present: 0x1220_fc27,
                enabled: 0x1220_0027,
                health: 0x0220_fc27,
                voltage_mv: 16000,
                current_ca: 1400,
                battery_remaining: 97,
                errors_comm: 3,
                ..Default::default()
            }),
            Box::new(
                |m| matches!(m, MavMessage::SYS_STATUS(s) if s.onboard_control_sensors_present.bits() == 0x1220_fc27 && s.onboard_control_sensors_enabled.bits() == 0x1220_0027 && s.onboard_control_sensors_health.bits() == 0x0220_fc27 && s.voltage_battery == 16000 && s.current_battery == 1400 && s.battery_remaining == 97 && s.errors_comm == 3),
            ),
        ),
        (
            GcsOutbound::ExtendedSysState { landed_state: 2 },
            Box::new(
                |m| matches!(m, MavMessage::EXTENDED_SYS_STATE(s) if s.landed_state == MavLandedState::MAV_LANDED_STATE_IN_AIR),
            ),
        ),
        (
            GcsOutbound::HomePosition(HomePosition {
                lat_e7: 473_977_420,
                lon_e7: 85_455_940,
                alt_mm: 488_000,
                ned_m: [1.0, -2.0, -0.5],
            }),
            Box::new(
                |m| matches!(m, MavMessage::HOME_POSITION(h) if h.latitude == 473_977_420 && h.longitude == 85_455_940 && h.altitude == 488_000 && h.y == -2.0 && h.q == [1.0, 0.0, 0.0, 0.0]),
            ),
        ),
        (
            GcsOutbound::StatusText(t),
            Box::new(
                |m| matches!(m, MavMessage::STATUSTEXT(s) if s.severity == MavSeverity::MAV_SEVERITY_WARNING && s.text.to_str() == Ok("Param refused")),
            ),
        ),
        (
            GcsOutbound::Attitude(Attitude {
                time_boot_ms: 1234,
                euler_rad: [0.1, -0.2, 0.3],
                rates_rad_s: [0.01, 0.02, -0.03],
            }),
            Box::new(
                |m| matches!(m, MavMessage::ATTITUDE(a) if a.time_boot_ms == 1234 && a.roll == 0.1 && a.pitch == -0.2 && a.yaw == 0.3 && a.yawspeed == -0.03),
            ),
        ),
        (
            GcsOutbound::AttitudeQuaternion(AttitudeQuaternion {
                time_boot_ms: 5,
                q: [0.5, 0.5, -0.5, 0.5],
                rates_rad_s: [1.0, 2.0, 3.0],
            }),
            Box::new(
                |m| matches!(m, MavMessage::ATTITUDE_QUATERNION(a) if a.q1 == 0.5 && a.q3 == -0.5 && a.pitchspeed == 2.0),
            ),
        ),
        (
            GcsOutbound::LocalPositionNed(LocalPositionNed {
                time_boot_ms: 9,
                position_m: [1.0, 2.0, -3.0],
                velocity_m_s: [0.1, 0.2, -0.3],
            }),
            Box::new(
                |m| matches!(m, MavMessage::LOCAL_POSITION_NED(l) if l.z == -3.0 && l.vy == 0.2),
            ),
        ),
        (
            GcsOutbound::GlobalPositionInt(GlobalPositionInt {
                time_boot_ms: 10,
                lat_e7: 1,
                lon_e7: -2,
                alt_mm: 488_500,
                relative_alt_mm: 500,
                velocity_cm_s: [10, -20, 30],
                hdg_cdeg: 9000,
            }),
            Box::new(
                |m| matches!(m, MavMessage::GLOBAL_POSITION_INT(g) if g.lon == -2 && g.relative_alt == 500 && g.vy == -20 && g.hdg == 9000),
            ),
        ),
        (
            GcsOutbound::GpsRawInt(GpsRawInt {
                time_usec: 77,
                fix_type: 3,
                lat_e7: 5,
                lon_e7: 6,
                alt_mm: 7,
                eph: 80,
                epv: 120,
                vel_cm_s: 150,
                cog_cdeg: 18000,
                satellites: 12,
            }),
            Box::new(
                |m| matches!(m, MavMessage::GPS_RAW_INT(g) if g.fix_type == GpsFixType::GPS_FIX_TYPE_3D_FIX && g.satellites_visible == 12 && g.cog == 18000 && g.vel == 150),
            ),
        ),
        (
            GcsOutbound::VfrHud(VfrHud {
                airspeed: 1.5,
                groundspeed: 1.5,
                alt_m: 490.0,
                climb_m_s: 0.5,
                heading_deg: 270,
                throttle_pct: 44,
            }),
            Box::new(
                |m| matches!(m, MavMessage::VFR_HUD(v) if v.heading == 270 && v.throttle == 44 && v.climb == 0.5),
            ),
        ),
        (
            GcsOutbound::BatteryStatus(BatteryStatus {
                voltage_mv: 15800,
                current_ca: 1350,
                consumed_mah: 120,
                energy_hj: 64,
                remaining_pct: 97,
            }),
            Box::new(
                |m| matches!(m, MavMessage::BATTERY_STATUS(b) if b.voltages[0] == 15800 && b.voltages[1] == u16::MAX && b.current_consumed == 120 && b.battery_remaining == 97 && b.current_battery == 1350),
            ),
        ),
        (
            GcsOutbound::SystemTime {
                time_unix_usec: 1_700_000_000_000_000,
                time_boot_ms: 3000,
            },
            Box::new(
                |m| matches!(m, MavMessage::SYSTEM_TIME(s) if s.time_boot_ms == 3000 && s.time_unix_usec == 1_700_000_000_000_000),
            ),
        ),
        (
            GcsOutbound::Timesync {
                tc1: 5_000,
                ts1: 17,
            },
            Box::new(|m| matches!(m, MavMessage::TIMESYNC(t) if t.tc1 == 5_000 && t.ts1 == 17)),
        ),
        (
            GcsOutbound::ServoOutputRaw {
                time_usec: 99,
                servo_us: [1000, 1500, 1750, 2000],
            },
            Box::new(
                |m| matches!(m, MavMessage::SERVO_OUTPUT_RAW(s) if s.servo1_raw == 1000 && s.servo4_raw == 2000 && s.servo5_raw == 0),
            ),
        ),
        (
            GcsOutbound::NamedValueFloat {
                time_boot_ms: 1,
                name: ShortName::new("SW_THD_E"),
                value: -0.25,
            },
            Box::new(
                |m| matches!(m, MavMessage::NAMED_VALUE_FLOAT(n) if n.name.to_str() == Ok("SW_THD_E") && n.value == -0.25),
            ),
        ),
        (
            GcsOutbound::DebugVect {
                time_usec: 2,
                name: ShortName::new("TD_NED"),
                xyz: [0.1, 0.2, 0.3],
            },
            Box::new(
                |m| matches!(m, MavMessage::DEBUG_VECT(d) if d.name.to_str() == Ok("TD_NED") && d.z == 0.3),
            ),
        ),
        (
            GcsOutbound::ParamValue(ParamValue {
                name: ParamName::new("CTRL_OUTER"),
                value: f32::from_bits(1),
                param_type: param_type::INT32,
                count: 41,
                index: 0,
            }),
            Box::new(
                |m| matches!(m, MavMessage::PARAM_VALUE(p) if p.param_id.to_str() == Ok("CTRL_OUTER") && p.param_value.to_bits() == 1 && p.param_type == MavParamType::MAV_PARAM_TYPE_INT32 && p.param_count == 41),
            ),
        ),
        (
            GcsOutbound::MessageInterval {
                message_id: 30,
                interval_us: 100_000,
            },
            Box::new(
                |m| matches!(m, MavMessage::MESSAGE_INTERVAL(i) if i.message_id == 30 && i.interval_us == 100_000),
            ),
        ),
        (
            GcsOutbound::MissionItemReached { seq: 4 },
            Box::new(|m| matches!(m, MavMessage::MISSION_ITEM_REACHED(r) if r.seq == 4)),
        ),
        (
            GcsOutbound::PositionTargetLocalNed(autopilot::gcs::messages::PositionTargetLocalNed {
                time_boot_ms: 1234,
                position_m: [1.0, -2.0, -3.0],
                velocity_m_s: [0.5, 0.25, -0.125],
                acceleration_m_s2: [0.1, 0.2, 0.3],
                yaw_rad: 0.75,
            }),
            Box::new(|m| {
                matches!(m, MavMessage::POSITION_TARGET_LOCAL_NED(p)
                if p.time_boot_ms == 1234 && p.x == 1.0 && p.y == -2.0 && p.z == -3.0
                    && p.vx == 0.5 && p.vz == -0.125 && p.afz == 0.3 && p.yaw == 0.75
                    && p.coordinate_frame == mavlink::dialects::common::MavFrame::MAV_FRAME_LOCAL_NED
                    && p.type_mask.bits() == 2048)
            }),
        ),
        (
            GcsOutbound::AttitudeTarget(autopilot::gcs::messages::AttitudeTarget {
                time_boot_ms: 99,
                q: [0.5, 0.5, -0.5, 0.5],
                body_rates_rad_s: [0.1, -0.2, 0.3],
                thrust: 0.42,
            }),
            Box::new(|m| {
                matches!(m, MavMessage::ATTITUDE_TARGET(a)
                if a.time_boot_ms == 99 && a.q == [0.5, 0.5, -0.5, 0.5]
                    && a.body_pitch_rate == -0.2 && a.thrust == 0.42 && a.type_mask.bits() == 0)
            }),
        ),
        (
            GcsOutbound::CommandAck {
                command: 400,
                result: 0,
                target_system: 255,
                target_component: 190,
            },
            Box::new(
                |m| matches!(m, MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM && a.result == MavResult::MAV_RESULT_ACCEPTED),
            ),
        ),
    ];
    for (msg, check) in &cases {
        let parsed = parse_with_crate(&encode_one(msg));
        assert!(check(&parsed), "{msg:?} parsed as {parsed:?}");
    }
}

#[test]
fn mission_messages_round_trip_through_our_decoder() {
    // The vehicle's outbound mission messages are the client's inbound ones: encoding
    // then decoding must give the same fields, mission_type extension included.
    let item = MissionItem {
        seq: 3,
        frame: 6,
        command: 16,
        current: 1,
        autocontinue: 1,
        param1: 2.0,
        param2: 0.5,
        param3: 0.0,
        param4: f32::NAN,
        x: 473_977_420,
        y: 85_455_940,
        z: 10.0,
        mission_type: 0,
    };
    let target = (255, 190);
    let cases = [
        (
            GcsOutbound::MissionItemInt { item, target },
            MissionMsg::Item(item),
        ),
        (
            GcsOutbound::MissionCount {
                count: 7,
                mission_type: 1,
                target,
            },
            MissionMsg::Count {
                count: 7,
                mission_type: 1,
            },
        ),
        (
            GcsOutbound::MissionRequestInt {
                seq: 9,
                mission_type: 2,
                target,
            },
            MissionMsg::RequestInt {
                seq: 9,
                mission_type: 2,
            },
        ),
        (
            GcsOutbound::MissionAck {
                result: 13,
                mission_type: 0,
                target,
            },
            MissionMsg::Ack {
                result: 13,
                mission_type: 0,
            },
        ),
    ];
    for (out, want) in cases {
        let f = decode_one(&encode_one(&out));
        assert_eq!(f.target, Some(target));
        match (f.msg, want) {
            (GcsInbound::Mission(MissionMsg::Item(a)), MissionMsg::Item(b)) => {
                // NaN ≠ NaN: compare bits.
                assert_eq!(a.param4.to_bits(), b.param4.to_bits());
                assert_eq!(
                    MissionItem { param4: 0.0, ..a },
                    MissionItem { param4: 0.0, ..b }
                );
            }
            (GcsInbound::Mission(a), b) => assert_eq!(a, b),
            (other, _) => panic!("decoded as {other:?}"),
        }
    }
}

#[test]
fn inbound_messages_decode_from_v1_and_v2() {
    let cl = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 1.0,
        param2: 21196.0,
        param7: 7.0,
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    let ci = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        param1: -1.0,
        x: 473_977_420,
        y: 85_455_940,
        z: 20.0,
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        ..Default::default()
    });
    for v1 in [false, true] {
        let f = decode_one(&from_gcs(&cl, v1));
        assert_eq!(
            f.version,
            if v1 {
                MavlinkVersion::V1
            } else {
                MavlinkVersion::V2
            }
        );
        assert_eq!((f.system, f.component, f.target), (255, 190, Some((1, 1))));
        let GcsInbound::Command(c) = f.msg else {
            panic!("{:?}", f.msg)
        };
        assert_eq!(
            (c.command, c.param(1), c.param(2), c.param(7)),
            (400, 1.0, 21196.0, 7.0)
        );
        assert_eq!((c.source_system, c.source_component), (255, 190));
        let GcsInbound::Command(c) = decode_one(&from_gcs(&ci, v1)).msg else {
            panic!()
        };
        assert_eq!(c.command, 192);
        assert_eq!(
            c.coords,
            CommandCoords::Int {
                x: 473_977_420,
                y: 85_455_940,
                frame: 6
            }
        );
        assert_eq!(c.param7, 20.0);
    }
    let cases: Vec<(MavMessage, GcsInbound)> = vec![
        (
            MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: -1,
                target_system: 1,
                target_component: 1,
                param_id: "ADRC_KP_X".into(),
            }),
            GcsInbound::ParamRequestRead {
                name: ParamName::new("ADRC_KP_X"),
                index: -1,
            },
        ),
        (
            MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 0,
            }),
            GcsInbound::ParamRequestList,
        ),
        (
            MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_value: 2.5,
                target_system: 1,
                target_component: 1,
                param_id: "ADRC_KP_X".into(),
                param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            }),
            GcsInbound::ParamSet {
                name: ParamName::new("ADRC_KP_X"),
                value: 2.5,
                param_type: 9,
            },
        ),
        (
            MavMessage::TIMESYNC(TIMESYNC_DATA {
                tc1: 0,
                ts1: 123,
                ..Default::default()
            }),
            GcsInbound::Timesync { tc1: 0, ts1: 123 },
        ),
        (
            MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
            GcsInbound::Mission(MissionMsg::RequestList { mission_type: 0 }),
        ),
        (
            MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
            GcsInbound::Mission(MissionMsg::ClearAll { mission_type: 0 }),
        ),
        (
            MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
                seq: 2,
                target_system: 1,
                target_component: 1,
            }),
            GcsInbound::Mission(MissionMsg::SetCurrent { seq: 2 }),
        ),
        (
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq: 4,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
            GcsInbound::Mission(MissionMsg::Request {
                seq: 4,
                mission_type: 0,
            }),
        ),
    ];
    for (m, want) in cases {
        for v1 in [false, true] {
            assert_eq!(decode_one(&from_gcs(&m, v1)).msg, want, "{m:?} v1={v1}");
        }
    }
}

#[test]
fn set_position_target_is_converted_to_the_paper_frame() {
    // Given: MAVSDK-style position setpoint 1 m north, 2 m east, 3 m up, yaw 90° (east).
    let m = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        x: 1.0,
        y: 2.0,
        z: -3.0,
        yaw: core::f32::consts::FRAC_PI_2,
        type_mask: PositionTargetTypemask::from_bits_retain(0b0000_1011_1111_1000),
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    let f = decode_one(&from_gcs(&m, false));
    let GcsInbound::SetPositionTarget { frame, setpoint } = f.msg else {
        panic!("{:?}", f.msg)
    };
    // Then: x = N, y = −E, z = −D, ψ = −yaw; velocities ignored by the mask.
    assert_eq!(frame, 1);
    assert_eq!(setpoint.position_m, [Some(1.0), Some(-2.0), Some(3.0)]);
    assert_eq!(setpoint.velocity_m_s, [None, None, None]);
    let yaw = setpoint.yaw_rad.expect("yaw");
    assert!((yaw + core::f64::consts::FRAC_PI_2).abs() < 1e-6);
}

#[test]
fn unknown_command_ids_still_decode() {
    // A COMMAND_LONG with id 31999 (not in the crate's MavCmd): params 1..7, command,
    // target 1/1, confirmation 0.
    let mut p = vec![0u8; 33];
    p[0..4].copy_from_slice(&3.5f32.to_le_bytes());
    p[28..30].copy_from_slice(&31999u16.to_le_bytes());
    p[30] = 1;
    p[31] = 1;
    let f = decode_one(&raw_v2(76, &p));
    let GcsInbound::Command(c) = f.msg else {
        panic!()
    };
    assert_eq!((c.command, c.param(1)), (31999, 3.5));
    // A mission item with an unknown command also decodes (the protocol refuses it).
    let mut q = vec![0u8; 38];
    q[30..32].copy_from_slice(&50000u16.to_le_bytes());
    let f = decode_one(&raw_v2(73, &q));
    assert!(matches!(f.msg, GcsInbound::Mission(MissionMsg::Item(i)) if i.command == 50000));
}

#[test]
fn malformed_input_is_counted_never_panics() {
    // Given: a valid frame with one payload byte flipped.
    let mut bad = from_gcs(
        &MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
        }),
        false,
    );
    bad[10] ^= 0x40;
    let mut c = GcsCodec::new(1, 1);
    let mut n = 0;
    c.decode_datagram(&bad, |r| {
        assert!(r.is_err());
        n += 1;
    });
    assert!(n >= 1);
    assert!(c.stats.bad_crc >= 1);
    assert_eq!(c.stats.frames, 0);
    // And: 64 KiB of pseudo-random bytes (with many start bytes) decode to errors only.
    let mut x: u32 = 0x1234_5678;
    let junk: Vec<u8> = (0..65536)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            if x % 7 == 0 {
                0xFD
            } else {
                (x >> 8) as u8
            }
        })
        .collect();
    let mut c = GcsCodec::new(1, 1);
    let mut ok = 0;
    c.decode_datagram(&junk, |r| ok += usize::from(r.is_ok()));
    let s: CodecStats = c.stats;
    assert_eq!(ok as u64, s.frames);
    assert!(s.errors() + s.unknown > 0);
    // Truncated frames are garbage, not a panic.
    for cut in 0..bad.len() {
        let _ = decode(&bad[..cut]);
    }
}

// ---- signed frames cut before their signature ----

/// `frame` (unsigned MAVLink 2) with the signed flag set and a 13-byte trailer
/// (`with_signature`) or none (cut before it). The CRC does not cover the flags' effect on
/// the trailer, so flipping the flag needs a new CRC: recomputed here.
fn flagged_signed(msg: &MavMessage, with_signature: bool) -> Vec<u8> {
    let mut b = from_gcs(msg, false);
    b[2] |= 0x01;
    let crc_at = b.len() - 2;
    let crc = mavlink::calculate_crc(&b[1..crc_at], MavMessage::extra_crc(msg.message_id()));
    b[crc_at..].copy_from_slice(&crc.to_le_bytes());
    if with_signature {
        b.extend_from_slice(&[1, 2, 3, 4, 5, 6, 7, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF]);
    }
    b
}

#[test]
fn a_signed_frame_cut_before_its_signature_does_not_eat_the_next_frame() {
    use autopilot::link::gcs_codec::FrameStream;
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
    let read = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 1,
        param_id: "MPC_XY_VEL_MAX".into(),
        ..Default::default()
    });
    let is_read = |f: &DecodedFrame| matches!(f.msg, GcsInbound::ParamRequestRead { .. });
    // Given a signed HEARTBEAT cut before its signature, then a whole PARAM_REQUEST_READ
    let mut bytes = flagged_signed(&hb, false);
    bytes.extend(from_gcs(&read, false));
    // Then, in one datagram, the request is decoded (before the fix its first 13 bytes
    // were taken as the heartbeat's signature)
    let got: Vec<DecodedFrame> = decode(&bytes).into_iter().filter_map(Result::ok).collect();
    assert_eq!(got.len(), 1, "{got:?}");
    assert!(is_read(&got[0]), "{got:?}");
    // And likewise from a stream, whatever the TCP reads' boundaries
    for cut in 0..bytes.len() {
        let mut s = FrameStream::new();
        let mut got = Vec::new();
        for part in [&bytes[..cut], &bytes[cut..]] {
            s.push(part);
            while let Some(r) = s.next_frame() {
                got.extend(r.ok());
            }
        }
        assert!(got.iter().any(is_read), "cut at {cut}: {got:?}");
    }
    // A complete signed frame followed by the request: both come out (the trailer skipped)
    let mut bytes = flagged_signed(&hb, true);
    bytes.extend(from_gcs(&read, false));
    let got: Vec<DecodedFrame> = decode(&bytes).into_iter().filter_map(Result::ok).collect();
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(
        matches!(got[0].msg, GcsInbound::Heartbeat { .. }) && is_read(&got[1]),
        "{got:?}"
    );
}
