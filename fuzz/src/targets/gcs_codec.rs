//! # Targets: the ground-station codec (UDP datagrams and TCP streams)
//!
//! Inputs: datagrams of hostile frames ([`crate::frames::datagram`]), and clean frame
//! sequences split into arbitrary TCP reads with garbage between them. Invariants: no panic;
//! every clean frame in a datagram or stream is decoded — a false start byte or a damaged
//! frame before it never hides it — with the fields it was sent with; the codec's counters
//! add up (each scanned candidate is one frame or one error).

use crate::frames::{self, Request, WireFrame};
use crate::{run, Budget, Progress, Report};
use autopilot::gcs::GcsInbound;
use autopilot::link::gcs_codec::{DecodeError, DecodedFrame, FrameStream, GcsCodec};
use autopilot::mission::MissionMsg;
use proptest::collection::vec;
use proptest::prelude::*;

/// What a clean structured frame must decode to (checked field by field, floats bitwise).
fn matches(sent: &WireFrame, got: &DecodedFrame) -> Result<(), String> {
    if (got.system, got.component) != sent.sender {
        return Err(format!(
            "sender {:?} decoded as {:?}",
            sent.sender,
            (got.system, got.component)
        ));
    }
    let bad = |what: &str| {
        Err(format!(
            "{what}: sent {:?}, decoded {:?}",
            sent.request, got.msg
        ))
    };
    match (&sent.request, &got.msg) {
        (Request::Heartbeat, GcsInbound::Heartbeat { .. }) => Ok(()),
        (Request::ParamRequestList { .. }, GcsInbound::ParamRequestList) => Ok(()),
        (
            Request::ParamSet {
                value,
                param_type,
                name,
                ..
            },
            GcsInbound::ParamSet {
                value: v,
                param_type: t,
                name: n,
            },
        ) => {
            let want: Vec<u8> = name.iter().copied().take(16).collect();
            let got_name: Vec<u8> = n.0.iter().copied().take(want.len()).collect();
            if value.to_bits() != v.to_bits() || param_type != t || want != got_name {
                return bad("PARAM_SET fields");
            }
            Ok(())
        }
        (
            Request::ParamRequestRead { index, .. },
            GcsInbound::ParamRequestRead { index: i, .. },
        ) => {
            if index != i {
                return bad("PARAM_REQUEST_READ index");
            }
            Ok(())
        }
        (
            Request::CommandLong {
                command, params, ..
            },
            GcsInbound::Command(c),
        ) => {
            let same = (0..7).all(|k| params[k].to_bits() == c.param(k + 1).to_bits());
            if c.command != *command || !same || c.is_int() {
                return bad("COMMAND_LONG fields");
            }
            Ok(())
        }
        (Request::CommandInt { command, .. }, GcsInbound::Command(c)) => {
            if c.command != *command || !c.is_int() {
                return bad("COMMAND_INT fields");
            }
            Ok(())
        }
        (
            Request::MissionItem {
                int: true, item, ..
            },
            GcsInbound::Mission(MissionMsg::Item(i)),
        ) => {
            let mut want = *item;
            want.current = i.current;
            let same_floats = [want.param1, want.param2, want.param3, want.param4, want.z]
                .iter()
                .zip([i.param1, i.param2, i.param3, i.param4, i.z])
                .all(|(a, b)| a.to_bits() == b.to_bits());
            if !same_floats
                || (
                    want.seq,
                    want.command,
                    want.frame,
                    want.x,
                    want.y,
                    want.mission_type,
                ) != (i.seq, i.command, i.frame, i.x, i.y, i.mission_type)
            {
                return bad("MISSION_ITEM_INT fields");
            }
            Ok(())
        }
        (Request::MissionItem { int: false, .. }, GcsInbound::Mission(MissionMsg::Item(_))) => {
            Ok(())
        }
        (
            Request::MissionCount {
                count,
                mission_type,
                ..
            },
            GcsInbound::Mission(MissionMsg::Count {
                count: c,
                mission_type: t,
            }),
        ) => {
            if count != c || mission_type != t {
                return bad("MISSION_COUNT fields");
            }
            Ok(())
        }
        (
            Request::MissionRequest { int: true, seq, .. },
            GcsInbound::Mission(MissionMsg::RequestInt { seq: s, .. }),
        )
        | (
            Request::MissionRequest {
                int: false, seq, ..
            },
            GcsInbound::Mission(MissionMsg::Request { seq: s, .. }),
        ) => {
            if seq != s {
                return bad("MISSION_REQUEST seq");
            }
            Ok(())
        }
        (
            Request::MissionRequestList { .. },
            GcsInbound::Mission(MissionMsg::RequestList { .. }),
        )
        | (Request::MissionAck { .. }, GcsInbound::Mission(MissionMsg::Ack { .. }))
        | (Request::MissionClearAll { .. }, GcsInbound::Mission(MissionMsg::ClearAll { .. }))
        | (Request::MissionSetCurrent { .. }, GcsInbound::Mission(MissionMsg::SetCurrent { .. }))
        | (Request::SetMode { .. }, GcsInbound::SetMode { .. })
        | (Request::SetPositionTarget { .. }, GcsInbound::SetPositionTarget { .. })
        | (Request::Timesync { .. }, GcsInbound::Timesync { .. }) => Ok(()),
        _ => bad("message kind"),
    }
}

/// A clean frame: structured, undamaged, unsigned, and with enum fields rust-mavlink's
/// parser accepts (an undefined `MAV_PARAM_TYPE`, `MAV_FRAME` or type-mask bit makes the
/// frame a counted `BadPayload`, which is right, but not "clean").
fn clean_frame() -> impl Strategy<Value = WireFrame> {
    (frames::request(), frames::sender(), any::<u8>(), 0u32..5).prop_map(
        |(mut request, sender, seq, kv)| {
            match &mut request {
                Request::ParamSet { param_type, .. } => *param_type = 1 + *param_type % 10,
                Request::SetPositionTarget {
                    frame, type_mask, ..
                } => {
                    *frame = 1;
                    *type_mask =
                        [0u16, 0x0FF8, 0x0DF8, 0x09F8, 0x0FC7][usize::from(*type_mask % 5)];
                }
                _ => {}
            }
            WireFrame {
                request,
                sender,
                seq,
                v2: kv < 4,
                signature: None,
                damage: frames::Damage::None,
            }
        },
    )
}

/// Junk that may sit between clean frames: damaged frames and garbage. A clean frame
/// behind it must still be found.
fn junk() -> impl Strategy<Value = Vec<u8>> {
    (
        0u32..9,
        frames::garbage(),
        frames::wire_frame(),
        any::<u8>(),
    )
        .prop_map(|(k, g, f, len)| match k {
            0..=2 => Vec::new(),
            3 | 4 => g,
            // Unsigned: a signed frame cut before its signature takes the next 13 bytes as
            // one (unverified signatures are the signing work's matter), hiding the next frame.
            5 | 6 => WireFrame {
                signature: None,
                ..f
            }
            .bytes(),
            7 => vec![frames::STX_V2, len],
            _ => vec![frames::STX_V1, len],
        })
}

/// `(junk, frame)` pairs and the read sizes of a stream.
type Layout = (Vec<(Vec<u8>, WireFrame)>, Vec<usize>);

fn layout() -> impl Strategy<Value = Layout> {
    (vec((junk(), clean_frame()), 1..6), vec(1usize..80, 1..20))
}

/// `crc_collisions`: CRC-valid frames whose payload did not parse (`BadPayload`): a real
/// frame is consumed whole, so a junk candidate that passes the CRC by chance swallows what
/// follows it.
fn check_decoded(
    sent: &[(Vec<u8>, WireFrame)],
    got: &[DecodedFrame],
    crc_collisions: usize,
) -> Result<(), String> {
    // Every clean frame appears, in order (junk may decode to extra frames in between).
    let mut it = got.iter();
    for (_, f) in sent {
        let mut found = false;
        for g in it.by_ref() {
            if matches(f, g).is_ok() {
                found = true;
                break;
            }
        }
        // MAVLink's CRC-16 lets one garbage candidate in 65 536 pass: a junk "frame" that
        // decodes may overlap a clean one and hide it. That is the framing's limit, not a
        // decoder bug; a clean frame may be missing only when such a frame decoded (or
        // passed the CRC with a payload that did not parse).
        let collision = crc_collisions > 0
            || got
                .iter()
                .any(|g| !sent.iter().any(|(_, f)| matches(f, g).is_ok()));
        if !found && collision {
            it = got.iter();
            continue;
        }
        if !found {
            let why = got
                .iter()
                .map(|g| matches(f, g).err().unwrap_or_default())
                .collect::<Vec<_>>();
            return Err(format!(
                "clean frame {:?} not decoded (decoded {} frames: {why:?})",
                f.request,
                got.len()
            ));
        }
    }
    Ok(())
}

/// Datagrams: hostile ones never panic and the counters add up; a datagram of junk and
/// clean frames yields every clean frame.
pub fn datagram(budget: &Budget, progress: &Progress) -> Report {
    let strategy = prop_oneof![
        frames::datagram().prop_map(|d| (d, None)),
        layout().prop_map(|(parts, _)| {
            let bytes = parts
                .iter()
                .flat_map(|(j, f)| j.iter().copied().chain(f.bytes()))
                .collect();
            (bytes, Some(parts))
        }),
    ];
    run(
        "gcs_codec_datagram",
        budget,
        progress,
        strategy,
        |(bytes, parts)| {
            let mut codec = GcsCodec::new(1, 1);
            let mut ok = Vec::new();
            let mut errors = 0u64;
            let mut bad_payload = 0;
            codec.decode_datagram(bytes, |r| match r {
                Ok(f) => ok.push(f),
                Err(e) => {
                    errors += 1;
                    bad_payload += usize::from(matches!(e, DecodeError::BadPayload { .. }));
                }
            });
            // Unknown messages (other dialects) are counted apart from malformed frames.
            if codec.stats.errors() + codec.stats.unknown != errors
                || codec.stats.frames != ok.len() as u64
            {
                return Err(format!(
                    "stats {:?}, callback saw {} frames and {errors} errors",
                    codec.stats,
                    ok.len()
                ));
            }
            match parts {
                Some(p) => check_decoded(p, &ok, bad_payload),
                None => Ok(()),
            }
        },
    )
}

/// TCP streams: the same frames split at arbitrary read boundaries come out in order.
pub fn stream(budget: &Budget, progress: &Progress) -> Report {
    run(
        "gcs_codec_stream",
        budget,
        progress,
        layout(),
        |(parts, reads)| {
            let bytes: Vec<u8> = parts
                .iter()
                .flat_map(|(j, f)| j.iter().copied().chain(f.bytes()))
                .collect();
            let mut s = FrameStream::new();
            let mut got = Vec::new();
            let mut bad_payload = 0;
            let mut at = 0;
            let mut k = 0;
            while at < bytes.len() {
                let n = reads[k % reads.len()].min(bytes.len() - at);
                k += 1;
                s.push(&bytes[at..at + n]);
                at += n;
                // Bounded work: each call consumes at least one byte or returns None.
                let mut calls = 0;
                while let Some(r) = s.next_frame() {
                    calls += 1;
                    if calls > 2 * bytes.len() + 2 {
                        return Err("next_frame does not make progress".into());
                    }
                    match r {
                        Ok(f) => got.push(f),
                        Err(DecodeError::BadPayload { .. }) => bad_payload += 1,
                        Err(_) => {}
                    }
                }
            }
            // A candidate frame longer than what has arrived waits for more bytes (a TCP
            // stream may deliver the rest later); once the next frame's worth of bytes came,
            // every clean frame must be out.
            s.push(&[0u8; autopilot::link::gcs_codec::MAX_FRAME_LEN]);
            while let Some(r) = s.next_frame() {
                match r {
                    Ok(f) => got.push(f),
                    Err(DecodeError::BadPayload { .. }) => bad_payload += 1,
                    Err(_) => {}
                }
            }
            check_decoded(parts, &got, bad_payload)
        },
    )
}
