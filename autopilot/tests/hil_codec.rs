//! Codec tests of the autopilot's HIL link, without sockets: golden frames from an
//! independent implementation (pymavlink), frame assembly, conversions to the paper's
//! frames, and malformed input that must give typed errors, never panics.
//!
//! The golden hex is the output of `tools/golden/make_golden_frames.py` (pymavlink 2.4.50,
//! MAVLink 2, common dialect); regenerate with
//! `/tmp/golden-venv/bin/python tools/golden/make_golden_frames.py`.

use autopilot::frames::{ned_from_paper, ned_quaternion_from_paper_euler};
use autopilot::link::hil::*;
use autopilot::types::{SwingMeasurement, VehicleState};
use mavlink::dialects::common::{
    HilSensorUpdatedFlags, MavFrame, MavMessage, DEBUG_VECT_DATA, HIL_SENSOR_DATA, ODOMETRY_DATA,
    SYS_STATUS_DATA,
};
use mavlink::MavHeader;

// ---- golden frames (tools/golden/make_golden_frames.py) ----
const GOLDEN_ODOMETRY: &str = "fde600000a01334b0100804f1200000000000000c03f00001040000040c00000803f0000000000000000000000000000003f000040bf0000003e0000803e000000bf0000403f0000c07f00000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000c07f00000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000101a92c";
const GOLDEN_DEBUG_VECT_SWING: &str =
    "fd1900000b0133fa0000804f1200000000000000803d000040be000000005357494e47f99e";
const GOLDEN_HIL_SENSOR: &str = "fd3d00000c01336b0000804f1200000000000000003f0000803e00001cc10000003e0000803d000000bd000000000000000000000000000000000000000000000000000000003f7020";
const GOLDEN_HIL_SENSOR_FRAME0_RESET: &str = "fd4000000001336b00000000000000000000000000000000000000001dc1000000000000000000000000000000000000000000000000000000000000000000000000000000003f000080bfb8";
const GOLDEN_HIL_ACTUATOR_CONTROLS: &str = "fd5100000701015d0000804f12000000000001000000000000000000003f0000203f0000c03e0000403f000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000a039dd";
const GOLDEN_HEARTBEAT: &str = "fd09000008010100000000000000020c2103039ff2";

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}

fn golden_sensor_datagram() -> Vec<u8> {
    [
        hex(GOLDEN_ODOMETRY),
        hex(GOLDEN_DEBUG_VECT_SWING),
        hex(GOLDEN_HIL_SENSOR),
    ]
    .concat()
}

/// The frame the golden datagram means, in the paper's frames (see the script).
fn expected_frame_300() -> SensorFrame {
    SensorFrame {
        time_usec: 1_200_000,
        reset: false,
        imu: Some(ImuMeasurement {
            specific_force_m_s2: [0.5, -0.25, 9.75],
            gyro_rad_s: [0.125, -0.0625, 0.03125],
        }),
        state: Some(VehicleState {
            position_m: [1.5, -2.25, 3.0],
            velocity_m_s: [0.5, 0.75, -0.125],
            euler_rad: [0.0, 0.0, 0.0],
            body_rate_rad_s: [0.25, 0.5, -0.75],
        }),
        swing: Some(SwingMeasurement {
            theta_l_rad: 0.0625,
            phi_l_rad: -0.1875,
        }),
        seq: 12,
    }
}

fn sim_header(seq: u8) -> MavHeader {
    MavHeader {
        system_id: 1,
        component_id: 51,
        sequence: seq,
    }
}

fn encode(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut v = Vec::new();
    mavlink::write_v2_msg(&mut v, header, msg).expect("write to vec");
    v
}

fn odometry(time_usec: u64, child: MavFrame, v: [f32; 3], q: [f32; 4]) -> Vec<u8> {
    encode(
        sim_header(0),
        &MavMessage::ODOMETRY(ODOMETRY_DATA {
            time_usec,
            q,
            vx: v[0],
            vy: v[1],
            vz: v[2],
            frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
            child_frame_id: child,
            ..Default::default()
        }),
    )
}

fn hil_sensor(time_usec: u64, bits: u32) -> Vec<u8> {
    encode(
        sim_header(1),
        &MavMessage::HIL_SENSOR(HIL_SENSOR_DATA {
            time_usec,
            zacc: -9.81,
            fields_updated: HilSensorUpdatedFlags::from_bits_retain(bits),
            ..Default::default()
        }),
    )
}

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

// ---- golden decode ----

#[test]
fn golden_sensor_datagram_decodes_to_the_paper_frame_values() {
    // Given the pymavlink datagram ODOMETRY + DEBUG_VECT "SWING" + HIL_SENSOR of frame 300
    let mut dec = SensorDecoder::new();
    // When decoded
    let frame = dec.decode(&golden_sensor_datagram()).expect("valid");
    // Then every NED/FRD value is back in the paper's frames (all values exact in f32).
    assert_eq!(frame, Some(expected_frame_300()));
}

#[test]
fn golden_frame_zero_carries_the_reset_flag_and_no_state() {
    let mut dec = SensorDecoder::new();
    let frame = dec
        .decode(&hex(GOLDEN_HIL_SENSOR_FRAME0_RESET))
        .expect("valid")
        .expect("complete");
    assert_eq!(frame.time_usec, 0);
    assert!(frame.reset);
    assert_eq!(
        frame.imu,
        Some(ImuMeasurement {
            specific_force_m_s2: [0.0, 0.0, 9.8125],
            gyro_rad_s: [0.0; 3],
        })
    );
    assert_eq!(frame.state, None);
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
        Ok(Some(expected_frame_300()))
    );
}

#[test]
fn parts_of_another_frame_are_not_attached() {
    // Given an ODOMETRY for t = 4000 and a HIL_SENSOR for t = 8000 (the state was lost)
    let mut dec = SensorDecoder::new();
    let q = [1.0, 0.0, 0.0, 0.0];
    assert_eq!(
        dec.decode(&odometry(4000, MavFrame::MAV_FRAME_LOCAL_NED, [0.0; 3], q)),
        Ok(None)
    );
    let frame = dec
        .decode(&hil_sensor(8000, 0x3F))
        .expect("valid")
        .expect("complete");
    // Then the frame has no state (the controller holds the last one).
    assert_eq!(frame.state, None);
    assert_eq!(frame.time_usec, 8000);
}

#[test]
fn imu_is_present_only_when_both_groups_are_flagged() {
    let mut dec = SensorDecoder::new();
    for (bits, present) in [(0x3F, true), (0x07, false), (0x38, false), (0, false)] {
        let f = dec.decode(&hil_sensor(0, bits)).unwrap().unwrap();
        assert_eq!(f.imu.is_some(), present, "bits {bits:#x}");
    }
}

#[test]
fn body_frd_velocity_is_rotated_to_the_inertial_frame() {
    // Given a vehicle yawed to paper ψ = +90° (nose west) flying forward at 2 m/s, sent as
    // a body-FRD velocity (ODOMETRY's other convention)
    let q = ned_quaternion_from_paper_euler([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
    let qf = q.map(|c| c as f32);
    let mut dec = SensorDecoder::new();
    dec.decode(&odometry(
        0,
        MavFrame::MAV_FRAME_BODY_FRD,
        [2.0, 0.0, 0.0],
        qf,
    ))
    .unwrap();
    let f = dec.decode(&hil_sensor(0, 0x3F)).unwrap().unwrap();
    let v = f.state.expect("state").velocity_m_s;
    // Then the paper velocity is +y (west) 2 m/s.
    assert!(
        (v[0]).abs() < 1e-6 && (v[1] - 2.0).abs() < 1e-6 && v[2].abs() < 1e-6,
        "{v:?}"
    );
}

// ---- golden encode ----

#[test]
fn actuator_frame_encodes_to_the_pymavlink_golden() {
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
fn heartbeat_encodes_to_the_pymavlink_golden() {
    let mut enc = ActuatorEncoder::new(8);
    assert_eq!(
        enc.encode_heartbeat(false),
        hex(GOLDEN_HEARTBEAT).as_slice()
    );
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
    let payload = &bytes[10..10 + bytes[1] as usize];
    let Ok(MavMessage::HIL_ACTUATOR_CONTROLS(m)) =
        <MavMessage as mavlink::Message>::parse(mavlink::MavlinkVersion::V2, 93, payload)
    else {
        panic!("does not decode");
    };
    assert_eq!(&m.controls[..4], &[0.0, 1.0, 0.0, 0.0]);
}

// ---- malformed input ----

#[test]
fn values_that_are_not_finite_are_rejected() {
    let mut dec = SensorDecoder::new();
    let nan_q = odometry(
        0,
        MavFrame::MAV_FRAME_LOCAL_NED,
        [0.0; 3],
        [f32::NAN, 0.0, 0.0, 0.0],
    );
    assert_eq!(
        dec.decode(&nan_q),
        Err(HilDecodeError::NonFinite { msg_id: 331 })
    );
    let zero_q = odometry(0, MavFrame::MAV_FRAME_LOCAL_NED, [0.0; 3], [0.0; 4]);
    assert_eq!(dec.decode(&zero_q), Err(HilDecodeError::BadQuaternion));
    let inf_v = odometry(
        0,
        MavFrame::MAV_FRAME_LOCAL_NED,
        [f32::INFINITY, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(
        dec.decode(&inf_v),
        Err(HilDecodeError::NonFinite { msg_id: 331 })
    );
    let nan_acc = encode(
        sim_header(0),
        &MavMessage::HIL_SENSOR(HIL_SENSOR_DATA {
            xacc: f32::NAN,
            fields_updated: HilSensorUpdatedFlags::from_bits_retain(0x3F),
            ..Default::default()
        }),
    );
    assert_eq!(
        dec.decode(&nan_acc),
        Err(HilDecodeError::NonFinite { msg_id: 107 })
    );
}

#[test]
fn unsupported_frames_names_and_ids_are_rejected() {
    let mut dec = SensorDecoder::new();
    let q = [1.0, 0.0, 0.0, 0.0];
    let mut odo = ODOMETRY_DATA {
        q,
        frame_id: MavFrame::MAV_FRAME_GLOBAL,
        child_frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    };
    let bytes = encode(sim_header(0), &MavMessage::ODOMETRY(odo.clone()));
    assert_eq!(
        dec.decode(&bytes),
        Err(HilDecodeError::UnsupportedFrame {
            frame_id: 0,
            child_frame_id: 1
        })
    );
    odo.frame_id = MavFrame::MAV_FRAME_LOCAL_NED;
    odo.child_frame_id = MavFrame::MAV_FRAME_GLOBAL;
    let bytes = encode(sim_header(0), &MavMessage::ODOMETRY(odo));
    assert!(matches!(
        dec.decode(&bytes),
        Err(HilDecodeError::UnsupportedFrame { .. })
    ));
    let other_name = encode(
        sim_header(0),
        &MavMessage::DEBUG_VECT(DEBUG_VECT_DATA {
            name: "WIND".into(),
            ..Default::default()
        }),
    );
    assert_eq!(
        dec.decode(&other_name),
        Err(HilDecodeError::UnexpectedMessage(250))
    );
    let status = encode(
        sim_header(0),
        &MavMessage::SYS_STATUS(SYS_STATUS_DATA::default()),
    );
    assert_eq!(
        dec.decode(&status),
        Err(HilDecodeError::UnexpectedMessage(1))
    );
    // Our own actuator message echoed back is not a sensor message either.
    assert_eq!(
        dec.decode(&hex(GOLDEN_HIL_ACTUATOR_CONTROLS)),
        Err(HilDecodeError::UnexpectedMessage(93))
    );
    assert_eq!(dec.decode(&[]), Err(HilDecodeError::Empty));
}

#[test]
fn every_truncation_of_the_golden_datagram_fails_or_waits_for_more() {
    // A prefix that ends exactly after ODOMETRY or DEBUG_VECT is a valid partial frame
    // (Ok(None)); every other prefix is an error; none yields a frame.
    let full = golden_sensor_datagram();
    let odo_len = hex(GOLDEN_ODOMETRY).len();
    let dbg_len = odo_len + hex(GOLDEN_DEBUG_VECT_SWING).len();
    for n in 0..full.len() {
        let mut dec = SensorDecoder::new();
        let r = dec.decode(&full[..n]);
        if n == odo_len || n == dbg_len {
            assert_eq!(r, Ok(None), "prefix {n}");
        } else {
            assert!(r.is_err(), "prefix {n}: {r:?}");
        }
    }
}

#[test]
fn every_single_bit_flip_in_hil_sensor_is_detected() {
    let full = hex(GOLDEN_HIL_SENSOR);
    for byte in 0..full.len() {
        for bit in 0..8 {
            let mut b = full.clone();
            b[byte] ^= 1 << bit;
            let mut dec = SensorDecoder::new();
            let r = dec.decode(&b);
            assert!(r.is_err(), "flip byte {byte} bit {bit}: {r:?}");
        }
    }
}

#[test]
fn random_bytes_never_decode_and_never_panic() {
    let mut rng = SplitMix(7);
    let mut buf = [0u8; 300];
    let mut dec = SensorDecoder::new();
    for i in 0..20_000 {
        let len = (rng.next() % 300) as usize;
        for b in buf.iter_mut().take(len) {
            *b = rng.next() as u8;
        }
        if i % 2 == 0 && len > 0 {
            buf[0] = 0xFD;
        }
        let r = dec.decode(&buf[..len]);
        assert!(r.is_err(), "random datagram {i}: {r:?}");
    }
    // And the decoder still works afterwards.
    assert_eq!(
        dec.decode(&golden_sensor_datagram()),
        Ok(Some(expected_frame_300()))
    );
}

#[test]
fn golden_state_values_match_the_frames_module() {
    // The golden ODOMETRY position is the frames-module image of the paper position.
    assert_eq!(ned_from_paper([1.5, -2.25, 3.0]), [1.5, 2.25, -3.0]);
}
