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
