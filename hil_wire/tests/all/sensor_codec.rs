//! The simulator → autopilot codec beyond the golden frames: assembly by time, which groups
//! a HIL_SENSOR carries, unknown quantities, and malformed input, which must give typed
//! errors, never panics.

use crate::common;

use common::*;
use hil_wire::constants::{
    BARO_FIELDS, GYRO_FIELDS, IMU_FIELDS, MAG_FIELDS, MAX_MEASUREMENT_AGE_US, RESET_FIELD,
};
use hil_wire::frames::ned_quaternion_from_paper_euler;
use hil_wire::{HilDecodeError, SensorDecoder, SensorEncoder, SensorFrame};
use mavlink::dialects::common::{
    HilSensorUpdatedFlags, MavFrame, MavMessage, DEBUG_VECT_DATA, HIL_GPS_DATA, HIL_SENSOR_DATA,
    ODOMETRY_DATA, SYS_STATUS_DATA,
};
use mavlink::MavHeader;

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
            abs_pressure: 1013.25,
            fields_updated: HilSensorUpdatedFlags::from_bits_retain(bits),
            ..Default::default()
        }),
    )
}

fn swing(time_usec: u64) -> Vec<u8> {
    encode(
        sim_header(2),
        &MavMessage::DEBUG_VECT(DEBUG_VECT_DATA {
            time_usec,
            x: 0.1,
            y: 0.2,
            name: "SWING".into(),
            ..Default::default()
        }),
    )
}

// ---- assembly ----

#[test]
fn a_swing_of_another_frame_is_not_attached() {
    // Given a SWING for t = 4000 and a HIL_SENSOR for t = 8000 (frame 4000's was lost)
    let mut dec = SensorDecoder::new();
    assert_eq!(dec.decode(&swing(4000)), Ok(None));
    let frame = dec
        .decode(&hil_sensor(8000, IMU_FIELDS))
        .expect("valid")
        .expect("complete");
    // Then the frame has no swing (the controller holds the last one).
    assert_eq!(frame.swing, None);
    assert_eq!(frame.time_usec, 8000);
}

#[test]
fn measurements_are_attached_by_their_instant_within_the_age_window() {
    let q = [1.0, 0.0, 0.0, 0.0];
    let odo = |t| odometry(t, MavFrame::MAV_FRAME_LOCAL_NED, [0.0; 3], q);
    let close = |dec: &mut SensorDecoder, t| {
        dec.decode(&hil_sensor(t, IMU_FIELDS))
            .expect("valid")
            .expect("complete")
    };
    let mut dec = SensorDecoder::new();
    // An ODOMETRY measured one frame earlier (latency, or its HIL_SENSOR lost) is attached,
    // carrying its own instant …
    dec.decode(&odo(4000)).unwrap();
    let f = close(&mut dec, 8000);
    assert_eq!(f.odometry.map(|o| o.time_usec), Some(4000));
    // … and consumed: the next frame has none.
    assert_eq!(close(&mut dec, 12_000).odometry, None);
    // One from the future (e.g. from before a simulator restart) is dropped …
    dec.decode(&odo(1_000_000)).unwrap();
    assert_eq!(close(&mut dec, 0).odometry, None);
    // … and so is one older than the window.
    let t = 2 * MAX_MEASUREMENT_AGE_US;
    dec.decode(&odo(t - MAX_MEASUREMENT_AGE_US - 1)).unwrap();
    assert_eq!(close(&mut dec, t).odometry, None);
    dec.decode(&odo(t - MAX_MEASUREMENT_AGE_US)).unwrap();
    assert!(close(&mut dec, t).odometry.is_some());
}

#[test]
fn a_gps_fix_follows_the_same_window() {
    let gps = |t| {
        encode(
            sim_header(3),
            &MavMessage::HIL_GPS(HIL_GPS_DATA {
                time_usec: t,
                fix_type: 3,
                ..Default::default()
            }),
        )
    };
    let mut dec = SensorDecoder::new();
    dec.decode(&gps(900_000)).unwrap();
    let f = dec.decode(&hil_sensor(1_000_000, 0)).unwrap().unwrap();
    assert_eq!(f.gps.map(|g| g.time_usec), Some(900_000));
    dec.decode(&gps(1_000_004)).unwrap();
    let f = dec.decode(&hil_sensor(1_000_000, 0)).unwrap().unwrap();
    assert_eq!(f.gps, None);
}

// ---- HIL_SENSOR groups ----

#[test]
fn a_group_is_present_only_when_all_its_bits_are_set() {
    let mut dec = SensorDecoder::new();
    for (bits, imu) in [
        (IMU_FIELDS, true),
        (0x07, false),
        (GYRO_FIELDS, false),
        (IMU_FIELDS & !0x10, false),
        (0, false),
    ] {
        let f = dec.decode(&hil_sensor(0, bits)).unwrap().unwrap();
        assert_eq!(f.imu.is_some(), imu, "bits {bits:#x}");
    }
    for (bits, mag) in [(MAG_FIELDS, true), (0b011_000_000, false)] {
        let f = dec.decode(&hil_sensor(0, bits)).unwrap().unwrap();
        assert_eq!(f.mag.is_some(), mag, "bits {bits:#x}");
    }
    for (bits, baro) in [
        (BARO_FIELDS, true),
        (1 << 9, false),
        ((1 << 9) | (1 << 11), false),
        (BARO_FIELDS | (1 << 10), true),
    ] {
        let f = dec.decode(&hil_sensor(0, bits)).unwrap().unwrap();
        assert_eq!(f.baro.is_some(), baro, "bits {bits:#x}");
    }
    // The barometer's hPa come back in Pa.
    let f = dec.decode(&hil_sensor(0, BARO_FIELDS)).unwrap().unwrap();
    assert!((f.baro.unwrap().pressure_pa - 101_325.0).abs() < 0.01);
}

#[test]
fn the_encoder_sets_exactly_the_bits_of_the_groups_present() {
    let bits_of = |frame: &SensorFrame| {
        let bytes = SensorEncoder::new(0).encode(frame).to_vec();
        SensorDecoder::new().decode(&bytes).unwrap().unwrap()
    };
    let full = sensing_frame_300();
    let back = bits_of(&full);
    assert!(back.imu.is_some() && back.mag.is_some() && back.baro.is_some());
    let imu_only = SensorFrame {
        mag: None,
        baro: None,
        ..full
    };
    let back = bits_of(&imu_only);
    assert!(back.imu.is_some() && back.mag.is_none() && back.baro.is_none());
    // And on the wire: 0x3F for the IMU alone (today's `ideal`), 0x1BFF with mag and baro.
    let wire_bits = |frame: &SensorFrame| {
        let bytes = SensorEncoder::new(0).encode(frame).to_vec();
        let mut rest = &bytes[..];
        let mut bits = None;
        while !rest.is_empty() {
            let len = rest[1] as usize;
            let id = u32::from_le_bytes([rest[7], rest[8], rest[9], 0]);
            if id == 107 {
                let mut p = [0u8; 64];
                p[..len.min(64)].copy_from_slice(&rest[10..10 + len.min(64)]);
                bits = Some(u32::from_le_bytes([p[60], p[61], p[62], p[63]]));
            }
            rest = &rest[12 + len..];
        }
        bits.expect("a HIL_SENSOR")
    };
    assert_eq!(wire_bits(&imu_only), 0x3F);
    assert_eq!(wire_bits(&full), 0x1BFF);
    assert_eq!(
        wire_bits(&SensorFrame {
            reset: true,
            ..full
        }),
        0x1BFF | RESET_FIELD
    );
    assert_eq!(wire_bits(&SensorFrame::default()), 0);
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
    let f = dec.decode(&hil_sensor(0, IMU_FIELDS)).unwrap().unwrap();
    let v = f
        .odometry
        .expect("odometry")
        .velocity_m_s
        .expect("velocity");
    // Then the paper velocity is +y (west) 2 m/s.
    assert!(
        (v[0]).abs() < 1e-6 && (v[1] - 2.0).abs() < 1e-6 && v[2].abs() < 1e-6,
        "{v:?}"
    );
}

#[test]
fn all_nan_velocity_and_rates_mean_unknown_but_a_partial_nan_is_an_error() {
    let q = [1.0, 0.0, 0.0, 0.0];
    let mut dec = SensorDecoder::new();
    let mut m = ODOMETRY_DATA {
        q,
        vx: f32::NAN,
        vy: f32::NAN,
        vz: f32::NAN,
        rollspeed: f32::NAN,
        pitchspeed: f32::NAN,
        yawspeed: f32::NAN,
        frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    };
    m.pose_covariance[0] = f32::NAN;
    dec.decode(&encode(sim_header(0), &MavMessage::ODOMETRY(m.clone())))
        .unwrap();
    let o = dec
        .decode(&hil_sensor(0, 0))
        .unwrap()
        .unwrap()
        .odometry
        .expect("pose");
    assert_eq!(
        (o.velocity_m_s, o.body_rate_rad_s, o.pose_covariance),
        (None, None, None)
    );
    m.vy = 1.0;
    assert_eq!(
        dec.decode(&encode(sim_header(0), &MavMessage::ODOMETRY(m.clone()))),
        Err(HilDecodeError::NonFinite { msg_id: 331 })
    );
    m.vy = f32::NAN;
    m.pose_covariance[0] = -1.0;
    assert_eq!(
        dec.decode(&encode(sim_header(0), &MavMessage::ODOMETRY(m))),
        Err(HilDecodeError::OutOfRange {
            msg_id: 331,
            field: "pose_covariance"
        })
    );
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
    for field in 0..3 {
        let mut m = HIL_SENSOR_DATA {
            fields_updated: HilSensorUpdatedFlags::from_bits_retain(
                IMU_FIELDS | MAG_FIELDS | BARO_FIELDS,
            ),
            ..Default::default()
        };
        match field {
            0 => m.xacc = f32::NAN,
            1 => m.zmag = f32::INFINITY,
            _ => m.temperature = f32::NAN,
        }
        assert_eq!(
            dec.decode(&encode(sim_header(0), &MavMessage::HIL_SENSOR(m))),
            Err(HilDecodeError::NonFinite { msg_id: 107 }),
            "field {field}"
        );
    }
    // A NaN in a group that is not flagged is not read.
    let m = HIL_SENSOR_DATA {
        xmag: f32::NAN,
        fields_updated: HilSensorUpdatedFlags::from_bits_retain(IMU_FIELDS),
        ..Default::default()
    };
    assert!(dec
        .decode(&encode(sim_header(0), &MavMessage::HIL_SENSOR(m)))
        .is_ok());
}

#[test]
fn gps_fields_out_of_range_are_rejected() {
    let mut dec = SensorDecoder::new();
    let gps = |lat: i32, lon: i32| {
        encode(
            sim_header(0),
            &MavMessage::HIL_GPS(HIL_GPS_DATA {
                lat,
                lon,
                ..Default::default()
            }),
        )
    };
    assert_eq!(
        dec.decode(&gps(900_000_001, 0)),
        Err(HilDecodeError::OutOfRange {
            msg_id: 113,
            field: "lat"
        })
    );
    assert_eq!(
        dec.decode(&gps(0, -1_800_000_001)),
        Err(HilDecodeError::OutOfRange {
            msg_id: 113,
            field: "lon"
        })
    );
    // A yaw extension beyond 36000 cdeg: patch the golden HIL_GPS (yaw at payload 37..39).
    let mut b = hex(GOLDEN_HIL_GPS);
    b[10 + 37..10 + 39].copy_from_slice(&36001u16.to_le_bytes());
    let len = b[1] as usize;
    let crc = mavlink::calculate_crc(&b[1..10 + len], HIL_GPS_DATA_EXTRA_CRC);
    b[10 + len..10 + len + 2].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        dec.decode(&b),
        Err(HilDecodeError::OutOfRange {
            msg_id: 113,
            field: "yaw"
        })
    );
}

const HIL_GPS_DATA_EXTRA_CRC: u8 = <HIL_GPS_DATA as mavlink::MessageData>::EXTRA_CRC;

#[test]
fn a_second_sensor_instance_is_not_taken_for_ours() {
    // HIL_SENSOR id (extension byte 64) = 1.
    let mut b = hex(GOLDEN_HIL_SENSOR_FULL);
    let len = b[1] as usize;
    assert_eq!(len, 62);
    b[1] = 65;
    let mut payload = b[10..10 + len].to_vec();
    payload.resize(65, 0);
    payload[64] = 1;
    let mut frame = b[..10].to_vec();
    frame.extend_from_slice(&payload);
    let crc = mavlink::calculate_crc(
        &frame[1..],
        <HIL_SENSOR_DATA as mavlink::MessageData>::EXTRA_CRC,
    );
    frame.extend_from_slice(&crc.to_le_bytes());
    assert_eq!(
        SensorDecoder::new().decode(&frame),
        Err(HilDecodeError::OutOfRange {
            msg_id: 107,
            field: "id"
        })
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
fn every_truncation_of_a_golden_datagram_fails_or_waits_for_more() {
    // A prefix that ends exactly after a message before HIL_SENSOR is a valid partial frame
    // (Ok(None)); every other prefix is an error; none yields a frame.
    for (full, parts) in [
        (
            golden_ideal_datagram(),
            [GOLDEN_ODOMETRY, GOLDEN_DEBUG_VECT_SWING],
        ),
        (
            golden_sensing_datagram(),
            [GOLDEN_ODOMETRY_MOCAP, GOLDEN_HIL_GPS],
        ),
    ] {
        let first = hex(parts[0]).len();
        let second = first + hex(parts[1]).len();
        for n in 0..full.len() {
            let mut dec = SensorDecoder::new();
            let r = dec.decode(&full[..n]);
            if n == first || n == second {
                assert_eq!(r, Ok(None), "prefix {n}");
            } else {
                assert!(r.is_err(), "prefix {n}: {r:?}");
            }
        }
    }
}

#[test]
fn every_single_bit_flip_in_a_sensor_message_is_detected() {
    for golden in [
        GOLDEN_HIL_SENSOR,
        GOLDEN_HIL_SENSOR_FULL,
        GOLDEN_HIL_GPS,
        GOLDEN_ODOMETRY_MOCAP,
    ] {
        let full = hex(golden);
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
        dec.decode(&golden_ideal_datagram()),
        Ok(Some(ideal_frame_300()))
    );
}

#[test]
fn a_swing_that_is_not_finite_is_rejected() {
    let bytes = encode(
        sim_header(0),
        &MavMessage::DEBUG_VECT(DEBUG_VECT_DATA {
            x: f32::NAN,
            name: "SWING".into(),
            ..Default::default()
        }),
    );
    assert_eq!(
        SensorDecoder::new().decode(&bytes),
        Err(HilDecodeError::NonFinite { msg_id: 250 })
    );
}
