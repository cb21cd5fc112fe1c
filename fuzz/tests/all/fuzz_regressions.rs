//! Regression tests for the bugs the fuzz targets found, each the shrunk input that failed
//! before the fix.

use autopilot::gcs::GcsInbound;
use autopilot::link::gcs_codec::GcsCodec;
use slung_fuzz::frames::{frame, Request};

fn heartbeat() -> Vec<u8> {
    let (id, payload) = Request::Heartbeat.payload();
    frame(true, (0, 255, 190), id, &payload, true, None)
}

fn decode(bytes: &[u8]) -> Vec<GcsInbound> {
    let mut codec = GcsCodec::new(1, 1);
    let mut out = Vec::new();
    codec.decode_datagram(bytes, |r| {
        if let Ok(f) = r {
            out.push(f.msg);
        }
    });
    out
}

/// Found by `gcs_codec_datagram`: a lone MAVLink 2 start byte (or a start byte and a
/// length) before a real frame announced a frame longer than the datagram, and the decoder
/// dropped the rest of the datagram as "truncated", real frame included.
#[test]
fn a_false_start_byte_before_a_frame_does_not_hide_it() {
    for prefix in [
        &[0xFDu8][..],
        &[0xFD, 0xFF],
        &[0xFE, 0xC8],
        &[0x00, 0xFD, 13],
    ] {
        let mut d = prefix.to_vec();
        d.extend(heartbeat());
        let got = decode(&d);
        assert!(
            matches!(got.as_slice(), [GcsInbound::Heartbeat { .. }]),
            "prefix {prefix:02x?}: decoded {got:?}"
        );
    }
    // A truncated frame at the very end is still garbage, and nothing is invented.
    let mut d = heartbeat();
    d.extend(&heartbeat()[..7]);
    assert_eq!(decode(&d).len(), 1);
}

/// Found by `plan_wpl`: a DO_JUMP to a row that does not exist (param1 1e20) was accepted
/// by the WPL reader, giving a plan its own validation refuses (and the writer cannot
/// write). Now refused with the line of the DO_JUMP.
#[test]
fn a_wpl_do_jump_to_a_missing_row_is_refused_with_its_line() {
    let text = "QGC WPL 110\n\
        0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n\
        1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t15\t1\n\
        2\t0\t2\t177\t99999999999999999999\t1\t0\t0\t0\t0\t0\t1\n";
    let err = mission::plan::Plan::parse(text).expect_err("jump target row does not exist");
    let msg = err.to_string();
    assert!(
        msg.contains("WPL line 4") && msg.contains("DO_JUMP"),
        "{msg}"
    );
    // A jump to an existing row is still fine.
    let ok = text.replace("99999999999999999999", "1");
    let plan = mission::plan::Plan::parse(&ok).expect("valid jump");
    plan.validate().expect("valid plan");
}

/// Found by `gcs_router` in the long run (overflow checks on): SET_MESSAGE_INTERVAL with
/// an interval of f32::MAX µs (3.4·10³⁸, saturated to i64::MAX) was accepted, and the next
/// due time of the stream overflowed ("attempt to add with overflow" in `streams`; in a
/// release build it wrapped: a schedule in the past). Now an interval a MESSAGE_INTERVAL
/// cannot report (> i32::MAX µs) is refused, and the schedule saturates.
#[test]
fn a_huge_message_interval_is_refused_and_never_overflows_the_schedule() {
    use autopilot::params::ParamRegistry;
    use autopilot::vehicle::{Vehicle, VehicleConfig};
    let tick = |v: &mut Vehicle, t: f64| {
        let frame = hil_wire::SensorFrame {
            time_usec: (t * 1e6) as u64,
            odometry: Some(hil_wire::Odometry::exact(
                (t * 1e6) as u64,
                [0.0; 3],
                [0.0; 3],
                [0.0; 3],
                [0.0; 3],
            )),
            ..hil_wire::SensorFrame::default()
        };
        let _ = v.on_sensor_frame(t, &frame);
        let now = v.clock_s();
        v.poll_gcs(now)
            .filter(|(_, m)| matches!(m, autopilot::gcs::GcsOutbound::Heartbeat { .. }))
            .count()
    };
    for interval in [f32::MAX, 3.0e9, f32::INFINITY] {
        let mut v = Vehicle::new(ParamRegistry::new(), &VehicleConfig::default()).expect("vehicle");
        let mut t = 0.0f64;
        tick(&mut v, t);
        while t < 0.181 {
            t = (t + 0.1).min(0.181);
            tick(&mut v, t);
        }
        // SET_MESSAGE_INTERVAL(HEARTBEAT, interval) from 255/190
        let (id, payload) = Request::CommandLong {
            target: (1, 1),
            command: 511,
            params: [0.0, interval, 0.0, 0.0, 0.0, 0.0, 0.0],
            confirmation: 0,
        }
        .payload();
        let bytes = frame(true, (7, 255, 190), id, &payload, true, None);
        let mut codec = GcsCodec::new(1, 1);
        let mut frames = Vec::new();
        codec.decode_datagram(&bytes, |r| frames.extend(r.ok()));
        assert_eq!(frames.len(), 1, "the frame decodes");
        let now = v.clock_s();
        let acks: Vec<u8> = v
            .on_gcs_message(now, &frames[0].on_link(0))
            .filter_map(|(_, m)| match m {
                autopilot::gcs::GcsOutbound::CommandAck { result, .. } => Some(result),
                _ => None,
            })
            .collect();
        assert_eq!(acks.len(), 1, "interval {interval}: one COMMAND_ACK");
        assert_ne!(acks[0], 0, "interval {interval}: refused");
        // HEARTBEATs go on at their 1 Hz (before: overflow, or a wrapped schedule)
        let mut heartbeats = 0;
        let end = t + 6.0;
        while t < end {
            t = (t + 0.1).min(end);
            heartbeats += tick(&mut v, t);
        }
        assert!(
            (5..=7).contains(&heartbeats),
            "interval {interval}: {heartbeats} HEARTBEATs in 6 s"
        );
    }
}
