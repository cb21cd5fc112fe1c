//! Codec tests of the simulator's HIL link, without sockets (as rust-mavlink tests itself):
//! golden frames from an independent implementation, the frame-conversion mirror, and
//! malformed input (random bytes, truncation, bit flips, wrong ids) that must give errors,
//! never panics.
//!
//! The golden hex below is the output of `tools/golden/make_golden_frames.py` (pymavlink
//! 2.4.50, MAVLink 2, common dialect); regenerate with
//! `/tmp/golden-venv/bin/python tools/golden/make_golden_frames.py`.

use mavlink::dialects::common::{
    HilActuatorControlsFlags, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType,
    HEARTBEAT_DATA, HIL_ACTUATOR_CONTROLS_DATA, SYS_STATUS_DATA,
};
use mavlink::MavHeader;
use sim_bridge::link::frames::*;
use sim_bridge::link::hil::*;
use std::f64::consts::FRAC_PI_2;

// ---- golden frames (tools/golden/make_golden_frames.py) ----
const GOLDEN_ODOMETRY: &str = "fde600000a01334b0100804f1200000000000000c03f00001040000040c00000803f0000000000000000000000000000003f000040bf0000003e0000803e000000bf0000403f0000c07f00000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000c07f00000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000101a92c";
const GOLDEN_DEBUG_VECT_SWING: &str =
    "fd1900000b0133fa0000804f1200000000000000803d000040be000000005357494e47f99e";
const GOLDEN_HIL_SENSOR: &str = "fd3d00000c01336b0000804f1200000000000000003f0000803e00001cc10000003e0000803d000000bd000000000000000000000000000000000000000000000000000000003f7020";
const GOLDEN_HIL_SENSOR_FRAME0_RESET: &str = "fd4000000001336b00000000000000000000000000000000000000001dc1000000000000000000000000000000000000000000000000000000000000000000000000000000003f000080bfb8";
const GOLDEN_HIL_ACTUATOR_CONTROLS: &str = "fd5100000701015d0000804f12000000000001000000000000000000003f0000203f0000c03e0000403f000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000a039dd";
const GOLDEN_HEARTBEAT: &str = "fd09000008010100000000000000020c2103039ff2";

fn hex(s: &str) -> Vec<u8> {
    assert!(s.len() % 2 == 0);
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}

/// The typed frame behind the golden sensor datagram (see the script's docstring).
fn frame_300() -> SensorFrame {
    SensorFrame {
        time_usec: 1_200_000,
        reset: false,
        imu: Some(ImuData {
            specific_force_m_s2: [0.5, -0.25, 9.75],
            gyro_rad_s: [0.125, -0.0625, 0.03125],
        }),
        state: Some(StateData {
            position_m: [1.5, -2.25, 3.0],
            velocity_m_s: [0.5, 0.75, -0.125],
            euler_rad: [0.0, 0.0, 0.0],
            body_rate_rad_s: [0.25, 0.5, -0.75],
        }),
        swing_rad: Some([0.0625, -0.1875]),
    }
}

fn decode_all(bytes: &[u8]) -> Vec<Result<AutopilotMessage, HilDecodeError>> {
    decode_autopilot_datagram(bytes).collect()
}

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

/// Deterministic pseudo-random bytes (SplitMix64), so failures reproduce.
struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

// ---- golden encode ----

#[test]
fn sensor_datagram_matches_pymavlink_golden() {
    // Given the typed frame 300 and an encoder whose next sequence number is 10
    let mut enc = SensorEncoder::new(10);
    // When it is encoded
    let bytes = enc.encode(&frame_300()).to_vec();
    // Then the datagram is ODOMETRY, DEBUG_VECT "SWING", HIL_SENSOR, byte for byte as pymavlink.
    let expected = [
        hex(GOLDEN_ODOMETRY),
        hex(GOLDEN_DEBUG_VECT_SWING),
        hex(GOLDEN_HIL_SENSOR),
    ]
    .concat();
    assert_eq!(bytes, expected);
}

#[test]
fn frame_zero_imu_only_sets_reset_bit_and_matches_golden() {
    // Given frame 0 of a run, IMU at rest (specific force +9.8125 up), no state, no swing
    let frame = SensorFrame {
        time_usec: 0,
        reset: true,
        imu: Some(ImuData {
            specific_force_m_s2: [0.0, 0.0, 9.8125],
            gyro_rad_s: [0.0; 3],
        }),
        state: None,
        swing_rad: None,
    };
    // Then only HIL_SENSOR is sent, zacc = −9.8125 (FRD), fields 0x3F | bit 31.
    let mut enc = SensorEncoder::new(0);
    assert_eq!(
        enc.encode(&frame),
        hex(GOLDEN_HIL_SENSOR_FRAME0_RESET).as_slice()
    );
}

#[test]
fn encoder_reuses_its_buffer_and_counts_sequence() {
    let mut enc = SensorEncoder::new(254);
    let a = enc.encode(&frame_300()).to_vec();
    let b = enc.encode(&frame_300()).to_vec();
    assert_eq!(a.len(), b.len());
    // seq 254, 255, 0 then 1, 2, 3: the first message of the second datagram has seq 1.
    assert_eq!(a[4], 254);
    assert_eq!(b[4], 1);
}

// ---- golden decode ----

#[test]
fn golden_actuator_controls_decode_to_the_typed_frame() {
    let msgs = decode_all(&hex(GOLDEN_HIL_ACTUATOR_CONTROLS));
    assert_eq!(
        msgs,
        vec![Ok(AutopilotMessage::Actuator(ActuatorFrame {
            time_usec: 1_200_000,
            rotor_command: [0.5, 0.625, 0.375, 0.75],
            armed: true,
            lockstep: true,
            seq: 7,
        }))]
    );
}

#[test]
fn golden_heartbeat_decodes_disarmed() {
    let msgs = decode_all(&hex(GOLDEN_HEARTBEAT));
    assert_eq!(
        msgs,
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
    assert!(matches!(msgs[0], Ok(AutopilotMessage::Actuator(_))));
    assert!(matches!(msgs[1], Ok(AutopilotMessage::Heartbeat { .. })));
}

#[test]
fn rust_mavlink_encodes_the_same_actuator_bytes_as_pymavlink() {
    // The autopilot encodes with rust-mavlink: check the crate agrees with pymavlink here too.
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

// ---- value handling ----

fn actuator_bytes(controls4: [f32; 4], mode: MavModeFlag) -> Vec<u8> {
    let mut controls = [0.0f32; 16];
    controls[..4].copy_from_slice(&controls4);
    encode_msg(
        ap_header(0),
        &MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
            time_usec: 4000,
            flags: HilActuatorControlsFlags::empty(),
            controls,
            mode,
        }),
    )
}

#[test]
fn out_of_range_commands_are_clamped_and_flags_read() {
    let msgs = decode_all(&actuator_bytes(
        [1.5, -0.2, 0.5, 1.0],
        MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED,
    ));
    let Ok(AutopilotMessage::Actuator(a)) = msgs[0] else {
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
fn messages_from_other_senders_or_of_other_ids_are_rejected() {
    // Given a GCS heartbeat (system 255) and a SYS_STATUS from the autopilot
    let mut gcs = actuator_bytes([0.5; 4], MavModeFlag::empty());
    let hb = encode_msg(
        MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        },
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
    );
    let status = encode_msg(
        ap_header(1),
        &MavMessage::SYS_STATUS(SYS_STATUS_DATA::default()),
    );
    // Then they are typed errors.
    assert_eq!(
        decode_all(&hb),
        vec![Err(HilDecodeError::WrongSender {
            system: 255,
            component: 190
        })]
    );
    assert_eq!(
        decode_all(&status),
        vec![Err(HilDecodeError::UnexpectedMessage(1))]
    );
    // And an actuator frame whose sender byte is changed fails its CRC (the header is covered).
    gcs[5] = 2;
    assert_eq!(
        decode_all(&gcs),
        vec![Err(HilDecodeError::BadCrc { msg_id: 93 })]
    );
}

// ---- malformed input: errors, never panics ----

#[test]
fn empty_datagram_is_an_error() {
    assert_eq!(decode_all(&[]), vec![Err(HilDecodeError::Empty)]);
}

#[test]
fn every_truncation_of_a_valid_frame_is_an_error() {
    let full = hex(GOLDEN_HIL_ACTUATOR_CONTROLS);
    for n in 0..full.len() {
        let msgs = decode_all(&full[..n]);
        assert_eq!(msgs.len(), 1, "prefix {n}");
        assert!(msgs[0].is_err(), "prefix {n} decoded: {:?}", msgs[0]);
    }
}

#[test]
fn every_single_bit_flip_is_detected() {
    let full = hex(GOLDEN_HIL_ACTUATOR_CONTROLS);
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

// ---- frames mirror: the same known values as autopilot/tests/frames.rs ----

fn mat_vec_q(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    rotate_by_quaternion(q, v)
}

fn close3(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    a.iter().zip(b.iter()).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn mirror_vector_maps() {
    assert_eq!(ned_from_paper([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0]);
    assert_eq!(paper_from_ned([1.0, -2.0, -3.0]), [1.0, 2.0, 3.0]);
    assert_eq!(frd_from_paper_body([0.0, 0.0, 9.81]), [0.0, 0.0, -9.81]);
    assert_eq!(paper_body_from_frd([0.1, -0.2, -0.3]), [0.1, 0.2, 0.3]);
    assert_eq!(ned_euler_from_paper([0.1, 0.2, 0.3]), [0.1, -0.2, -0.3]);
    assert_eq!(paper_euler_from_ned([0.1, -0.2, -0.3]), [0.1, 0.2, 0.3]);
}

#[test]
fn mirror_positive_pitch_tilts_thrust_north_and_is_nose_down() {
    let q = ned_quaternion_from_paper_euler([0.0, 0.3, 0.0]);
    let thrust = mat_vec_q(q, [0.0, 0.0, -1.0]);
    assert!(close3(thrust, [0.3f64.sin(), 0.0, -(0.3f64.cos())], 1e-12));
}

#[test]
fn mirror_positive_roll_tilts_thrust_east_and_yaw_heads_west() {
    let q = ned_quaternion_from_paper_euler([0.2, 0.0, 0.0]);
    assert!(mat_vec_q(q, [0.0, 0.0, -1.0])[1] > 0.19);
    let q = ned_quaternion_from_paper_euler([0.0, 0.0, FRAC_PI_2]);
    assert!(close3(
        mat_vec_q(q, [1.0, 0.0, 0.0]),
        [0.0, -1.0, 0.0],
        1e-12
    ));
}

#[test]
fn mirror_quaternion_round_trip() {
    for i in 0..9 {
        for j in 0..9 {
            for k in 0..9 {
                let e = [
                    -2.8 + 0.7 * i as f64,
                    -1.4 + 0.35 * j as f64,
                    -3.0 + 0.75 * k as f64,
                ];
                let back = paper_euler_from_ned_quaternion(ned_quaternion_from_paper_euler(e))
                    .expect("valid");
                let d = |a: f64, b: f64| {
                    let x = (a - b).rem_euclid(2.0 * std::f64::consts::PI);
                    x.min(2.0 * std::f64::consts::PI - x)
                };
                assert!(d(back[0], e[0]) < 1e-9 && (back[1] - e[1]).abs() < 1e-9);
                assert!(d(back[2], e[2]) < 1e-9, "{e:?} {back:?}");
            }
        }
    }
    assert!(paper_euler_from_ned_quaternion([0.0; 4]).is_none());
    assert!(paper_euler_from_ned_quaternion([f64::NAN, 1.0, 0.0, 0.0]).is_none());
}
