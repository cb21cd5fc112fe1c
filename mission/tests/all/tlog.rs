//! tlog writer/reader: real MAVLink frames in, the same bytes and messages out, in the layout
//! pymavlink's `mavlogfile` reads (8-byte big-endian µs stamp, then one frame).

use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, ATTITUDE_DATA, HEARTBEAT_DATA,
    NAMED_VALUE_FLOAT_DATA,
};
use mavlink::{MavHeader, MavlinkReader};
use mission::tlog::{frame_len, read_file, read_records, stamp_usec, TlogError, TlogWriter};

fn header(seq: u8) -> MavHeader {
    MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: seq,
    }
}

fn messages() -> Vec<MavMessage> {
    vec![
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 4 << 16,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }),
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 1234,
            roll: 0.01,
            pitch: -0.2,
            yaw: 1.5,
            rollspeed: 0.0,
            pitchspeed: 0.3,
            yawspeed: 0.0,
        }),
        MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
            time_boot_ms: 1240,
            value: 0.125,
            name: "PHI_L".into(),
        }),
    ]
}

fn encode(seq: u8, msg: &MavMessage) -> Vec<u8> {
    let mut buf = Vec::new();
    mavlink::write_v2_msg(&mut buf, header(seq), msg).expect("encode");
    buf
}

#[test]
fn frames_round_trip_bytes_stamps_and_messages() {
    // Given three real MAVLink 2 frames stamped 4 ms apart from a wall-clock epoch
    let epoch = 1_765_000_000_000_000u64;
    let msgs = messages();
    let frames: Vec<Vec<u8>> = msgs
        .iter()
        .enumerate()
        .map(|(i, m)| encode(i as u8, m))
        .collect();
    let mut w = TlogWriter::new(Vec::new());
    for (i, f) in frames.iter().enumerate() {
        w.write_frame(stamp_usec(epoch, i as f64 * 0.004), f)
            .unwrap();
    }
    assert_eq!(w.records(), 3);
    let bytes = w.into_inner().unwrap();

    // Then the file is exactly stamp(BE) ‖ frame, record after record
    let mut expected = Vec::new();
    for (i, f) in frames.iter().enumerate() {
        expected.extend_from_slice(&(epoch + i as u64 * 4000).to_be_bytes());
        expected.extend_from_slice(f);
    }
    assert_eq!(bytes, expected);
    assert_eq!(bytes[8], 0xFD, "frame starts right after the 8-byte stamp");

    // And reading it back gives the same stamps, bytes and decoded messages
    let recs = read_records(&bytes).unwrap();
    assert_eq!(recs.len(), 3);
    for (i, r) in recs.iter().enumerate() {
        assert_eq!(r.time_usec, epoch + i as u64 * 4000);
        assert_eq!(r.frame, frames[i]);
        let (h, m) = MavlinkReader::new(&r.frame[..])
            .read_any_message::<MavMessage>()
            .expect("CRC-valid frame");
        assert_eq!(h.system_id, 1);
        assert_eq!(h.sequence, i as u8);
        assert_eq!(m, msgs[i]);
    }
}

#[test]
fn file_round_trip() {
    let dir = std::env::temp_dir().join(format!("tlog-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("flight.tlog");
    let frames: Vec<Vec<u8>> = messages().iter().map(|m| encode(7, m)).collect();
    let mut w = TlogWriter::create(&path).unwrap();
    for f in &frames {
        w.write_frame(42, f).unwrap();
    }
    w.flush().unwrap();
    drop(w);
    let recs = read_file(&path).unwrap();
    assert_eq!(
        recs.iter().map(|r| r.frame.clone()).collect::<Vec<_>>(),
        frames
    );
    assert!(recs.iter().all(|r| r.time_usec == 42));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn v1_frame_length_is_known() {
    let mut buf = Vec::new();
    mavlink::write_v1_msg(&mut buf, header(0), &messages()[0]).unwrap();
    // HEARTBEAT payload is 9 bytes: 6 header + 9 + 2 CRC
    assert_eq!(frame_len(&buf).unwrap(), 17);
    assert_eq!(buf.len(), 17);
}

#[test]
fn writer_rejects_bad_frames() {
    let good = encode(0, &messages()[1]);
    let mut w = TlogWriter::new(Vec::new());
    // Not a start byte
    assert!(matches!(
        w.write_frame(0, &[0x55, 1, 2]),
        Err(TlogError::BadStart { byte: 0x55, .. })
    ));
    // Cut short
    assert!(matches!(
        w.write_frame(0, &good[..good.len() - 1]),
        Err(TlogError::Truncated { .. })
    ));
    // Two frames in one call
    let mut two = good.clone();
    two.extend_from_slice(&good);
    assert!(matches!(
        w.write_frame(0, &two),
        Err(TlogError::LengthMismatch { .. })
    ));
    assert!(matches!(
        w.write_frame(0, &[]),
        Err(TlogError::Truncated { .. })
    ));
    assert_eq!(w.records(), 0);
    assert!(
        w.into_inner().unwrap().is_empty(),
        "nothing written for bad frames"
    );
}

#[test]
fn reader_reports_offsets_of_broken_logs() {
    let f = encode(0, &messages()[0]);
    let mut log = Vec::new();
    log.extend_from_slice(&1u64.to_be_bytes());
    log.extend_from_slice(&f);
    // A truncated second record
    let mut cut = log.clone();
    cut.extend_from_slice(&2u64.to_be_bytes());
    cut.extend_from_slice(&f[..5]);
    match read_records(&cut) {
        Err(TlogError::Truncated { offset, .. }) => assert_eq!(offset, log.len() + 8),
        other => panic!("expected truncation, got {other:?}"),
    }
    // Garbage where a frame should start
    let mut bad = log.clone();
    bad.extend_from_slice(&2u64.to_be_bytes());
    bad.push(0x00);
    let e = read_records(&bad).unwrap_err();
    assert!(
        e.to_string().contains(&format!("offset {}", log.len() + 8)),
        "{e}"
    );
    // A dangling partial stamp
    let mut stub = log.clone();
    stub.extend_from_slice(&[0, 1, 2]);
    assert!(matches!(
        read_records(&stub),
        Err(TlogError::Truncated { needed: 8, .. })
    ));
    // An empty log is fine
    assert!(read_records(&[]).unwrap().is_empty());
}

#[test]
fn stamps_add_sim_time() {
    assert_eq!(stamp_usec(1_000_000, 1.5), 2_500_000);
    assert_eq!(stamp_usec(1_000_000, -3.0), 1_000_000);
    assert_eq!(stamp_usec(1_000_000, f64::NAN), 1_000_000);
}
