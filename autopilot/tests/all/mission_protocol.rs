//! Mission protocol: upload / download round trip, retries, and every broken upload
//! leaving the stored mission untouched (Given / When / Then).

use autopilot::commander::{mav_cmd, mav_frame, mav_result};
use autopilot::mission::{
    mav_mission_result as res, mav_mission_type as mtype, MissionItem, MissionMsg, MissionProtocol,
    MissionProtocolParams, MissionReplies, MissionReply, PeerId,
};
use autopilot::navigator::GeoOrigin;
use rand::{RngExt, SeedableRng};

const GCS: PeerId = PeerId {
    system: 255,
    component: 190,
    link: 0,
};
const OTHER: PeerId = PeerId {
    system: 245,
    component: 190,
    link: 1,
};

fn wp(seq: u16, north_e7: i32, z: f32) -> MissionItem {
    MissionItem {
        seq,
        frame: mav_frame::GLOBAL_RELATIVE_ALT_INT,
        command: mav_cmd::NAV_WAYPOINT,
        current: u8::from(seq == 0),
        autocontinue: 1,
        param1: 0.0,
        param2: 1.0,
        param3: 0.0,
        param4: f32::NAN,
        x: 473_977_420i32.wrapping_add(north_e7),
        y: 85_455_940,
        z,
        mission_type: mtype::MISSION,
    }
}

fn mission(n: u16) -> Vec<MissionItem> {
    (0..n)
        .map(|i| wp(i, i32::from(i) * 100, 5.0 + f32::from(i)))
        .collect()
}

fn replies(r: &MissionReplies) -> Vec<MissionReply> {
    r.iter().copied().collect()
}

fn acks(r: &MissionReplies) -> Vec<u8> {
    r.iter()
        .filter_map(|m| match m {
            MissionReply::Ack { result, .. } => Some(*result),
            _ => None,
        })
        .collect()
}

fn requested(r: &MissionReplies) -> Option<u16> {
    r.iter().find_map(|m| match m {
        MissionReply::RequestInt { seq, .. } => Some(*seq),
        _ => None,
    })
}

/// Upload `items` as a well-behaved client would; returns the final replies.
fn upload(p: &mut MissionProtocol, t: &mut f64, items: &[MissionItem]) -> MissionReplies {
    let mut r = p.on_message(
        *t,
        GCS,
        &MissionMsg::Count {
            count: items.len() as u16,
            mission_type: mtype::MISSION,
        },
    );
    while let Some(seq) = requested(&r) {
        *t += 0.01;
        r = p.on_message(*t, GCS, &MissionMsg::Item(items[usize::from(seq)]));
    }
    r
}

fn same_fields(a: &MissionItem, b: &MissionItem) -> bool {
    a.seq == b.seq
        && a.frame == b.frame
        && a.command == b.command
        && a.x == b.x
        && a.y == b.y
        && a.z == b.z
        && a.param1 == b.param1
        && a.param2 == b.param2
        && a.autocontinue == b.autocontinue
}

#[test]
fn upload_then_download_round_trip_with_both_request_flavours() {
    // Given an empty vehicle.
    let mut p = MissionProtocol::new(MissionProtocolParams::default());
    let mut t = 0.0;
    let items = mission(6);
    // When a client uploads 6 items: Then each is requested with MISSION_REQUEST_INT in
    // order and the upload ends with ACCEPTED and a MISSION_CURRENT.
    let mut seen = Vec::new();
    let mut r = p.on_message(
        t,
        GCS,
        &MissionMsg::Count {
            count: 6,
            mission_type: mtype::MISSION,
        },
    );
    while let Some(seq) = requested(&r) {
        seen.push(seq);
        t += 0.01;
        r = p.on_message(t, GCS, &MissionMsg::Item(items[usize::from(seq)]));
    }
    assert_eq!(seen, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(acks(&r), vec![res::ACCEPTED]);
    assert!(replies(&r).contains(&MissionReply::Current { seq: 0, total: 6 }));
    // The plan id the shell puts in MISSION_ACK / MISSION_COUNT / MISSION_CURRENT.
    let id = p.store().opaque_id();
    assert_ne!(id, 0);
    assert_eq!(p.store().count(), 6);
    assert_eq!(p.store().generation(), 1);

    // When the client downloads: Then MISSION_COUNT 6, each item comes back identical
    // (item 0 is an ordinary item), for MISSION_REQUEST_INT and the deprecated REQUEST.
    let r = p.on_message(
        t,
        OTHER,
        &MissionMsg::RequestList {
            mission_type: mtype::MISSION,
        },
    );
    assert_eq!(
        replies(&r),
        vec![MissionReply::Count {
            peer: OTHER,
            count: 6,
            mission_type: mtype::MISSION
        }]
    );
    assert!(p.download_in_progress());
    for seq in 0..6u16 {
        let msg = if seq % 2 == 0 {
            MissionMsg::RequestInt {
                seq,
                mission_type: mtype::MISSION,
            }
        } else {
            MissionMsg::Request {
                seq,
                mission_type: mtype::MISSION,
            }
        };
        let r = p.on_message(t, OTHER, &msg);
        match replies(&r).as_slice() {
            [MissionReply::Item { peer, item }] => {
                assert_eq!(*peer, OTHER);
                assert!(same_fields(item, &items[usize::from(seq)]), "{item:?}");
                assert_eq!(item.current, u8::from(seq == 0));
            }
            other => panic!("{other:?}"),
        }
    }
    // A request beyond the count → INVALID_SEQUENCE.
    let r = p.on_message(
        t,
        OTHER,
        &MissionMsg::RequestInt {
            seq: 6,
            mission_type: mtype::MISSION,
        },
    );
    assert_eq!(acks(&r), vec![res::INVALID_SEQUENCE]);
    // The client's ACK ends the download.
    p.on_message(
        t,
        OTHER,
        &MissionMsg::RequestList {
            mission_type: mtype::MISSION,
        },
    );
    p.on_message(
        t,
        OTHER,
        &MissionMsg::Ack {
            result: res::ACCEPTED,
            mission_type: mtype::MISSION,
        },
    );
    assert!(!p.download_in_progress());
}

/// Given a stored 3-item mission, run `broken` and check the store is exactly as before.
fn assert_store_untouched(broken: impl FnOnce(&mut MissionProtocol, &mut f64)) {
    let mut p = MissionProtocol::new(MissionProtocolParams::default());
    let mut t = 0.0;
    let original = mission(3);
    assert_eq!(
        acks(&upload(&mut p, &mut t, &original)),
        vec![res::ACCEPTED]
    );
    let gen = p.store().generation();
    broken(&mut p, &mut t);
    assert_eq!(p.store().generation(), gen, "store replaced");
    assert_eq!(p.store().count(), 3);
    for (a, b) in p.store().items().iter().zip(&original) {
        assert!(same_fields(a, b));
    }
    assert!(!p.upload_in_progress());
}

#[test]
fn one_out_of_sequence_item_is_re_requested_and_the_upload_recovers() {
    // Given an upload of 4 items with item 0 received.
    let mut p = MissionProtocol::new(MissionProtocolParams::default());
    let new = mission(4);
    p.on_message(
        0.0,
        GCS,
        &MissionMsg::Count {
            count: 4,
            mission_type: mtype::MISSION,
        },
    );
    p.on_message(0.0, GCS, &MissionMsg::Item(new[0]));
    // When item 3 arrives while item 1 is expected: Then it is dropped, 1 re-requested.
    let r = p.on_message(0.01, GCS, &MissionMsg::Item(new[3]));
    assert_eq!(requested(&r), Some(1));
    assert!(acks(&r).is_empty());
    assert_eq!(p.store().count(), 0);
    // And the upload completes normally afterwards.
    for it in &new[1..] {
        let r = p.on_message(0.02, GCS, &MissionMsg::Item(*it));
        if it.seq == 3 {
            assert_eq!(acks(&r), vec![res::ACCEPTED]);
        }
    }
    assert_eq!(p.store().count(), 4);
}

#[test]
fn persistent_out_of_sequence_items_are_refused_and_store_kept() {
    assert_store_untouched(|p, t| {
        let new = mission(5);
        p.on_message(
            *t,
            GCS,
            &MissionMsg::Count {
                count: 5,
                mission_type: mtype::MISSION,
            },
        );
        p.on_message(*t, GCS, &MissionMsg::Item(new[0]));
        // When the client keeps sending item 3 instead of 1: Then after MIS_RETRIES (5)
        // re-requests the upload is refused with INVALID_SEQUENCE.
        let mut rerequests = 0;
        let mut refused = false;
        for _ in 0..10 {
            let r = p.on_message(*t, GCS, &MissionMsg::Item(new[3]));
            if requested(&r) == Some(1) {
                rerequests += 1;
            }
            if acks(&r) == vec![res::INVALID_SEQUENCE] {
                refused = true;
                break;
            }
        }
        assert_eq!(rerequests, 5);
        assert!(refused);
    });
}

#[test]
fn timeout_resends_requests_then_cancels_and_store_kept() {
    assert_store_untouched(|p, t| {
        let new = mission(4);
        p.on_message(
            *t,
            GCS,
            &MissionMsg::Count {
                count: 4,
                mission_type: mtype::MISSION,
            },
        );
        p.on_message(*t, GCS, &MissionMsg::Item(new[0]));
        // When the client goes silent: Then item 1 is re-requested every 250 ms, 5 times,
        // then the upload is cancelled with OPERATION_CANCELLED.
        let mut resent = 0;
        let mut cancelled = false;
        for _ in 0..1000 {
            *t += 0.01;
            let r = p.poll(*t);
            if let Some(seq) = requested(&r) {
                assert_eq!(seq, 1);
                resent += 1;
            }
            if acks(&r) == vec![res::OPERATION_CANCELLED] {
                cancelled = true;
                break;
            }
        }
        assert_eq!(resent, 5);
        assert!(cancelled);
    });
}

#[test]
fn count_beyond_capacity_is_no_space_and_store_kept() {
    assert_store_untouched(|p, t| {
        let r = p.on_message(
            *t,
            GCS,
            &MissionMsg::Count {
                count: 501,
                mission_type: mtype::MISSION,
            },
        );
        assert_eq!(acks(&r), vec![res::NO_SPACE]);
        let r = p.on_message(
            *t,
            GCS,
            &MissionMsg::Count {
                count: u16::MAX,
                mission_type: mtype::MISSION,
            },
        );
        assert_eq!(acks(&r), vec![res::NO_SPACE]);
    });
}

/// A FENCE item: `command` at (north, east) m from the origin, param1/param2 as given.
fn fence_item(seq: u16, command: u16, north_m: f64, east_m: f64, p1: f32, p2: f32) -> MissionItem {
    let (x, y) = GeoOrigin::default().to_global_e7(north_m, -east_m);
    MissionItem {
        seq,
        frame: mav_frame::GLOBAL,
        command,
        current: 0,
        autocontinue: 1,
        param1: p1,
        param2: p2,
        param3: 0.0,
        param4: 0.0,
        x,
        y,
        z: 0.0,
        mission_type: mtype::FENCE,
    }
}

/// An inclusion square (±50 m), an exclusion square (north 10..20, east −5..5) and an
/// exclusion circle (r 3 m at 30 m north), 9 items.
fn fence_plan() -> Vec<MissionItem> {
    let inc = mav_cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION;
    let exc = mav_cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION;
    let mut v = Vec::new();
    for (n, e) in [(-50.0, -50.0), (50.0, -50.0), (50.0, 50.0), (-50.0, 50.0)] {
        v.push(fence_item(0, inc, n, e, 4.0, 0.0));
    }
    for (n, e) in [(10.0, -5.0), (20.0, -5.0), (20.0, 5.0), (10.0, 5.0)] {
        v.push(fence_item(0, exc, n, e, 4.0, 0.0));
    }
    v.push(fence_item(
        0,
        mav_cmd::NAV_FENCE_CIRCLE_EXCLUSION,
        30.0,
        0.0,
        3.0,
        0.0,
    ));
    for (i, it) in v.iter_mut().enumerate() {
        it.seq = i as u16;
    }
    v
}

fn rally_point(seq: u16, north_m: f64, z: f32) -> MissionItem {
    let (x, y) = GeoOrigin::default().to_global_e7(north_m, 0.0);
    MissionItem {
        seq,
        frame: mav_frame::GLOBAL_RELATIVE_ALT_INT,
        command: mav_cmd::NAV_RALLY_POINT,
        current: 0,
        autocontinue: 1,
        param1: 0.0,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        x,
        y,
        z,
        mission_type: mtype::RALLY,
    }
}

/// Upload `items` of `ty` as a well-behaved client would; the final replies.
fn upload_typed(
    p: &mut MissionProtocol,
    t: &mut f64,
    items: &[MissionItem],
    ty: u8,
) -> MissionReplies {
    let mut r = p.on_message(
        *t,
        GCS,
        &MissionMsg::Count {
            count: items.len() as u16,
            mission_type: ty,
        },
    );
    while let Some(seq) = requested(&r) {
        assert!(r.iter().all(
            |m| !matches!(m, MissionReply::RequestInt { mission_type, .. } if *mission_type != ty)
        ));
        *t += 0.01;
        r = p.on_message(*t, GCS, &MissionMsg::Item(items[usize::from(seq)]));
    }
    r
}

fn download_typed(p: &mut MissionProtocol, t: f64, ty: u8) -> Vec<MissionItem> {
    let r = p.on_message(t, OTHER, &MissionMsg::RequestList { mission_type: ty });
    let count = r
        .iter()
        .find_map(|m| match m {
            MissionReply::Count {
                count,
                mission_type,
                ..
            } if *mission_type == ty => Some(*count),
            _ => None,
        })
        .expect("MISSION_COUNT of that type");
    let mut got = Vec::new();
    for seq in 0..count {
        let r = p.on_message(
            t,
            OTHER,
            &MissionMsg::RequestInt {
                seq,
                mission_type: ty,
            },
        );
        let first = r.iter().next().copied();
        match first {
            Some(MissionReply::Item { item, .. }) => {
                assert_eq!(item.mission_type, ty);
                got.push(item);
            }
            other => panic!("item {seq}: {other:?}"),
        }
    }
    let _ = p.on_message(
        t,
        OTHER,
        &MissionMsg::Ack {
            result: res::ACCEPTED,
            mission_type: ty,
        },
    );
    got
}

#[test]
fn fence_and_rally_round_trip_in_their_own_stores() {
    // Given a vehicle with a 3-item mission.
    let mut p = MissionProtocol::new(MissionProtocolParams::default());
    let mut t = 0.0;
    assert_eq!(
        acks(&upload(&mut p, &mut t, &mission(3))),
        vec![res::ACCEPTED]
    );
    let mission_gen = p.store().generation();
    // When a fence plan and two rally points are uploaded.
    let fence = fence_plan();
    let r = upload_typed(&mut p, &mut t, &fence, mtype::FENCE);
    // Then each is ACCEPTED in its type, with no MISSION_CURRENT (that is the mission's).
    assert!(replies(&r).contains(&MissionReply::Ack {
        peer: GCS,
        result: res::ACCEPTED,
        mission_type: mtype::FENCE
    }));
    assert!(!r.iter().any(|m| matches!(m, MissionReply::Current { .. })));
    let rally = vec![rally_point(0, 15.0, 10.0), rally_point(1, -20.0, 12.0)];
    let r = upload_typed(&mut p, &mut t, &rally, mtype::RALLY);
    assert_eq!(acks(&r), vec![res::ACCEPTED]);
    // And the mission store is untouched; each plan downloads back field for field.
    assert_eq!(p.store().generation(), mission_gen);
    assert_eq!(p.store().count(), 3);
    assert_eq!(p.fence_store().count(), 9);
    assert_eq!(p.rally_store().count(), 2);
    for (ty, want) in [(mtype::FENCE, &fence), (mtype::RALLY, &rally)] {
        let got = download_typed(&mut p, t, ty);
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want.iter()) {
            assert!(same_fields(g, w), "{g:?} != {w:?}");
            assert_eq!(g.current, 0);
        }
    }
    assert_eq!(download_typed(&mut p, t, mtype::MISSION).len(), 3);
    // When the fence alone is cleared: Then rally and mission stay.
    let r = p.on_message(
        t,
        GCS,
        &MissionMsg::ClearAll {
            mission_type: mtype::FENCE,
        },
    );
    assert_eq!(acks(&r), vec![res::ACCEPTED]);
    assert_eq!(
        (
            p.fence_store().count(),
            p.rally_store().count(),
            p.store().count()
        ),
        (0, 2, 3)
    );
    // When ALL is cleared: Then every store is empty.
    let r = p.on_message(
        t,
        GCS,
        &MissionMsg::ClearAll {
            mission_type: mtype::ALL,
        },
    );
    assert_eq!(acks(&r), vec![res::ACCEPTED]);
    assert_eq!(
        (
            p.fence_store().count(),
            p.rally_store().count(),
            p.store().count()
        ),
        (0, 0, 0)
    );
}

/// Given a stored mission, fence and rally plan, run `broken` on a FENCE upload and check
/// that all three stores are exactly as before and the refusal carried `expected`.
fn assert_fence_refused(items: &[MissionItem], expected: u8) {
    let mut p = MissionProtocol::new(MissionProtocolParams::default());
    let mut t = 0.0;
    assert_eq!(
        acks(&upload(&mut p, &mut t, &mission(3))),
        vec![res::ACCEPTED]
    );
    let fence = fence_plan();
    assert_eq!(
        acks(&upload_typed(&mut p, &mut t, &fence, mtype::FENCE)),
        vec![res::ACCEPTED]
    );
    let gens = (
        p.store().generation(),
        p.fence_store().generation(),
        p.rally_store().generation(),
    );
    let r = upload_typed(&mut p, &mut t, items, mtype::FENCE);
    assert_eq!(acks(&r), vec![expected], "{items:?}");
    assert!(r.iter().any(
        |m| matches!(m, MissionReply::Ack { mission_type, .. } if *mission_type == mtype::FENCE)
    ));
    assert!(
        r.iter().any(|m| matches!(m, MissionReply::Status(_))),
        "no STATUSTEXT"
    );
    assert_eq!(
        (
            p.store().generation(),
            p.fence_store().generation(),
            p.rally_store().generation()
        ),
        gens,
        "a store was replaced"
    );
    assert_eq!(p.fence_store().count(), 9);
    for (a, b) in p.fence_store().items().iter().zip(&fence) {
        assert!(same_fields(a, b));
    }
    assert!(!p.upload_in_progress());
}

#[test]
fn broken_fence_uploads_get_their_result_and_nothing_changes() {
    let inc = mav_cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION;
    let exc = mav_cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION;
    let square = |cmd: u16, n: f32| -> Vec<MissionItem> {
        [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
            .iter()
            .enumerate()
            .map(|(i, (a, b))| fence_item(i as u16, cmd, *a, *b, n, 0.0))
            .collect()
    };
    // A polygon announcing 5 vertices but sending 4 (the plan ends early).
    assert_fence_refused(&square(inc, 5.0), res::INVALID_PARAM1);
    // Fewer than 3 vertices.
    assert_fence_refused(&square(exc, 2.0)[..2], res::INVALID_PARAM1);
    // A vertex count that changes inside the polygon.
    let mut v = square(exc, 4.0);
    v[2].param1 = 3.0;
    assert_fence_refused(&v, res::INVALID_PARAM1);
    // Inclusion vertices of one polygon in two groups.
    let mut v = square(inc, 4.0);
    v[3].param2 = 1.0;
    assert_fence_refused(&v, res::INVALID_PARAM2);
    // A self-intersecting (bow-tie) polygon.
    let mut v = square(exc, 4.0);
    v.swap(1, 2);
    for (i, it) in v.iter_mut().enumerate() {
        it.seq = i as u16;
    }
    assert_fence_refused(&v, res::INVALID);
    // Circles: radius 0, NaN.
    for r in [0.0, f32::NAN, -4.0] {
        let c = fence_item(0, mav_cmd::NAV_FENCE_CIRCLE_INCLUSION, 0.0, 0.0, r, 0.0);
        assert_fence_refused(&[c], res::INVALID_PARAM1);
    }
    // A mission command in a fence plan; the breach return point (ArduPlane only).
    let mut w = wp(0, 0, 5.0);
    w.mission_type = mtype::FENCE;
    assert_fence_refused(&[w], res::UNSUPPORTED);
    let rp = fence_item(0, mav_cmd::NAV_FENCE_RETURN_POINT, 0.0, 0.0, 0.0, 0.0);
    assert_fence_refused(&[rp], res::UNSUPPORTED);
    // A local frame; no latitude.
    let mut c = fence_item(0, mav_cmd::NAV_FENCE_CIRCLE_EXCLUSION, 0.0, 0.0, 5.0, 0.0);
    c.frame = mav_frame::LOCAL_NED;
    assert_fence_refused(&[c], res::UNSUPPORTED_FRAME);
    let mut c = fence_item(0, mav_cmd::NAV_FENCE_CIRCLE_EXCLUSION, 0.0, 0.0, 5.0, 0.0);
    c.x = i32::MAX;
    assert_fence_refused(&[c], res::INVALID_PARAM5_X);
}

#[test]
fn broken_rally_points_and_unknown_types_are_refused() {
    assert_store_untouched(|p, t| {
        let mut bad = rally_point(0, 5.0, f32::NAN);
        let r = upload_typed(p, t, &[bad], mtype::RALLY);
        assert_eq!(acks(&r), vec![res::INVALID_PARAM7]);
        bad.z = 5.0;
        bad.command = mav_cmd::NAV_WAYPOINT;
        let r = upload_typed(p, t, &[bad], mtype::RALLY);
        assert_eq!(acks(&r), vec![res::UNSUPPORTED]);
        assert_eq!(p.rally_store().count(), 0);
        // A type that does not exist.
        for ty in [3u8, 7, 254] {
            let r = p.on_message(
                *t,
                GCS,
                &MissionMsg::Count {
                    count: 2,
                    mission_type: ty,
                },
            );
            assert_eq!(acks(&r), vec![res::UNSUPPORTED]);
            let r = p.on_message(*t, GCS, &MissionMsg::RequestList { mission_type: ty });
            assert_eq!(acks(&r), vec![res::UNSUPPORTED]);
            let r = p.on_message(*t, GCS, &MissionMsg::ClearAll { mission_type: ty });
            assert_eq!(acks(&r), vec![res::UNSUPPORTED]);
        }
        // A fence item sent during a mission upload is dropped, not stored as a mission item.
        let r = p.on_message(
            *t,
            GCS,
            &MissionMsg::Count {
                count: 1,
                mission_type: mtype::MISSION,
            },
        );
        assert_eq!(requested(&r), Some(0));
        let r = p.on_message(*t, GCS, &MissionMsg::Item(fence_plan()[8]));
        assert!(acks(&r).is_empty());
        let r = p.on_message(
            *t,
            GCS,
            &MissionMsg::Ack {
                result: res::OPERATION_CANCELLED,
                mission_type: mtype::MISSION,
            },
        );
        assert!(acks(&r).is_empty());
    });
}

#[test]
fn do_jump_targets_are_checked_over_the_whole_plan() {
    let jump = |seq: u16, target: f32, repeat: f32| MissionItem {
        seq,
        frame: mav_frame::MISSION,
        command: mav_cmd::DO_JUMP,
        current: 0,
        autocontinue: 1,
        param1: target,
        param2: repeat,
        param3: 0.0,
        param4: 0.0,
        x: 0,
        y: 0,
        z: 0.0,
        mission_type: mtype::MISSION,
    };
    // A valid loop is stored.
    let mut p = MissionProtocol::new(MissionProtocolParams::default());
    let mut t = 0.0;
    let mut items = mission(3);
    items.push(jump(3, 1.0, 2.0));
    assert_eq!(acks(&upload(&mut p, &mut t, &items)), vec![res::ACCEPTED]);
    assert_eq!(p.store().items()[3].jump(), Some((1, 2)));
    // Broken ones are refused, the stored mission kept.
    let cases: [(f32, f32, u8); 5] = [
        (4.0, 1.0, res::INVALID_PARAM1),  // beyond the plan
        (3.0, 1.0, res::INVALID_PARAM1),  // itself
        (1.5, 1.0, res::INVALID_PARAM1),  // not an item number
        (1.0, -1.0, res::INVALID_PARAM2), // negative repeat count
        (1.0, f32::NAN, res::INVALID_PARAM2),
    ];
    for (target, repeat, expected) in cases {
        assert_store_untouched(|p, t| {
            let mut items = mission(3);
            items.push(jump(3, target, repeat));
            assert_eq!(
                acks(&upload(p, t, &items)),
                vec![expected],
                "{target} {repeat}"
            );
        });
    }
}

#[test]
fn do_set_mission_current_command() {
    let mut p = MissionProtocol::new(MissionProtocolParams::default());
    let mut t = 0.0;
    // No mission: FAILED (the command's definition).
    assert_eq!(p.set_current_command(0.0, 0.0), mav_result::FAILED);
    assert_eq!(
        acks(&upload(&mut p, &mut t, &mission(4))),
        vec![res::ACCEPTED]
    );
    let _ = p.poll(t);
    let rev = p.store().current_revision();
    // In range: ACCEPTED, current set, MISSION_CURRENT with the next poll.
    assert_eq!(p.set_current_command(2.0, 0.0), mav_result::ACCEPTED);
    assert_eq!(p.store().current(), 2);
    assert_ne!(p.store().current_revision(), rev);
    assert!(replies(&p.poll(t)).contains(&MissionReply::Current { seq: 2, total: 4 }));
    // Out of range, fractional: FAILED, nothing changed.
    for bad in [4.0, 9.0, 1.5, f32::NAN, -2.0] {
        assert_eq!(p.set_current_command(bad, 0.0), mav_result::FAILED, "{bad}");
        assert_eq!(p.store().current(), 2);
    }
    // −1 with reset: the current item stays, the jump counters are reset.
    let reset = p.store().reset_revision();
    assert_eq!(p.set_current_command(-1.0, 1.0), mav_result::ACCEPTED);
    assert_eq!(p.store().current(), 2);
    assert_ne!(p.store().reset_revision(), reset);
    // A malformed reset flag: DENIED.
    assert_eq!(p.set_current_command(1.0, 0.5), mav_result::DENIED);
    assert_eq!(p.store().current(), 2);
}

type Spoil = fn(&mut MissionItem);

#[test]
fn unflyable_items_get_their_result_and_store_kept() {
    let cases: [(Spoil, u8); 6] = [
        (|i| i.frame = mav_frame::LOCAL_NED, res::UNSUPPORTED_FRAME),
        (|i| i.command = 183, res::UNSUPPORTED), // DO_SET_SERVO: no servo here
        (|i| i.x = 950_000_000, res::INVALID_PARAM5_X),
        (|i| i.y = i32::MAX, res::INVALID_PARAM6_Y),
        (|i| i.z = f32::NAN, res::INVALID_PARAM7),
        (|i| i.param1 = -3.0, res::INVALID_PARAM1),
    ];
    for (spoil, expected) in cases {
        assert_store_untouched(|p, t| {
            let mut new = mission(3);
            spoil(&mut new[1]);
            let r = upload(p, t, &new);
            assert_eq!(acks(&r), vec![expected]);
        });
    }
}

#[test]
fn client_cancel_and_busy_second_client_leave_store_kept() {
    assert_store_untouched(|p, t| {
        let new = mission(4);
        p.on_message(
            *t,
            GCS,
            &MissionMsg::Count {
                count: 4,
                mission_type: mtype::MISSION,
            },
        );
        p.on_message(*t, GCS, &MissionMsg::Item(new[0]));
        // A second client trying to upload meanwhile is told DENIED (busy).
        let r = p.on_message(
            *t,
            OTHER,
            &MissionMsg::Count {
                count: 2,
                mission_type: mtype::MISSION,
            },
        );
        assert_eq!(acks(&r), vec![res::DENIED]);
        assert!(p.upload_in_progress());
        // The first client cancels with a MISSION_ACK.
        p.on_message(
            *t,
            GCS,
            &MissionMsg::Ack {
                result: res::OPERATION_CANCELLED,
                mission_type: mtype::MISSION,
            },
        );
    });
}

#[test]
fn duplicate_item_is_re_requested_and_lost_request_recovered_by_retry() {
    // Given an upload in progress.
    let mut p = MissionProtocol::new(MissionProtocolParams::default());
    let items = mission(3);
    let r = p.on_message(
        0.0,
        GCS,
        &MissionMsg::Count {
            count: 3,
            mission_type: mtype::MISSION,
        },
    );
    assert_eq!(requested(&r), Some(0));
    let r = p.on_message(0.01, GCS, &MissionMsg::Item(items[0]));
    assert_eq!(requested(&r), Some(1));
    // When the client re-sends item 0 (it missed our request): Then item 1 is asked again.
    let r = p.on_message(0.02, GCS, &MissionMsg::Item(items[0]));
    assert_eq!(requested(&r), Some(1));
    // When our request is lost: Then after 250 ms it is re-sent, and the upload completes.
    assert_eq!(requested(&p.poll(0.2)), None);
    assert_eq!(requested(&p.poll(0.28)), Some(1));
    let r = p.on_message(0.3, GCS, &MissionMsg::Item(items[1]));
    assert_eq!(requested(&r), Some(2));
    let r = p.on_message(0.31, GCS, &MissionMsg::Item(items[2]));
    assert_eq!(acks(&r), vec![res::ACCEPTED]);
    assert_eq!(p.store().count(), 3);
    // When our ACK is lost and the client re-sends the last item: Then ACK again.
    let r = p.on_message(0.5, GCS, &MissionMsg::Item(items[2]));
    assert_eq!(acks(&r), vec![res::ACCEPTED]);
    assert_eq!(p.store().generation(), 1);
}

#[test]
fn clear_count_zero_and_set_current() {
    let mut p = MissionProtocol::new(MissionProtocolParams::default());
    let mut t = 0.0;
    upload(&mut p, &mut t, &mission(4));
    // MISSION_SET_CURRENT 2 → MISSION_CURRENT 2; out of range → text + unchanged.
    let r = p.on_message(t, GCS, &MissionMsg::SetCurrent { seq: 2 });
    assert_eq!(
        replies(&r),
        vec![MissionReply::Current { seq: 2, total: 4 }]
    );
    let rev = p.store().current_revision();
    let r = p.on_message(t, GCS, &MissionMsg::SetCurrent { seq: 9 });
    assert!(matches!(replies(&r)[0], MissionReply::Status(_)));
    assert!(replies(&r).contains(&MissionReply::Current { seq: 2, total: 4 }));
    assert_eq!(p.store().current_revision(), rev);
    // MISSION_CLEAR_ALL → ACCEPTED, empty.
    let r = p.on_message(
        t,
        GCS,
        &MissionMsg::ClearAll {
            mission_type: mtype::ALL,
        },
    );
    assert_eq!(acks(&r), vec![res::ACCEPTED]);
    assert_eq!(p.store().count(), 0);
    // Upload, then MISSION_COUNT 0 also clears (PX4).
    upload(&mut p, &mut t, &mission(2));
    let r = p.on_message(
        t,
        GCS,
        &MissionMsg::Count {
            count: 0,
            mission_type: mtype::MISSION,
        },
    );
    assert_eq!(acks(&r), vec![res::ACCEPTED]);
    assert_eq!(p.store().count(), 0);
    // The uploaded item flagged current becomes the current item (MAVSDK marks one).
    let mut items = mission(3);
    items[0].current = 0;
    items[2].current = 1;
    upload(&mut p, &mut t, &items);
    assert_eq!(p.store().current(), 2);
}

#[test]
fn full_capacity_upload_fits_and_random_garbage_never_panics() {
    // Given a small store: exactly capacity items fit.
    let params = MissionProtocolParams {
        capacity: 20,
        ..MissionProtocolParams::default()
    };
    let mut p = MissionProtocol::new(params);
    let mut t = 0.0;
    assert_eq!(
        acks(&upload(&mut p, &mut t, &mission(20))),
        vec![res::ACCEPTED]
    );
    // When random messages arrive from random peers: Then no panic, the store only ever
    // holds validated missions within capacity.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    for _ in 0..20_000 {
        t += rng.random_range(0.0..0.3);
        let peer = if rng.random_bool(0.5) { GCS } else { OTHER };
        let ty = [0u8, 0, 0, 1, 2, 255, 77][rng.random_range(0..7)];
        let seq = rng.random_range(0..25u16);
        let msg = match rng.random_range(0..8) {
            0 => MissionMsg::Count {
                count: rng.random_range(0..30),
                mission_type: ty,
            },
            1..=3 => {
                let mut it = wp(seq, rng.random(), rng.random_range(-10.0..50.0));
                if rng.random_bool(0.1) {
                    it.z = f32::NAN;
                }
                if rng.random_bool(0.1) {
                    it.x = rng.random();
                }
                it.mission_type = if rng.random_bool(0.9) { 0 } else { ty };
                MissionMsg::Item(it)
            }
            4 => MissionMsg::RequestInt {
                seq,
                mission_type: ty,
            },
            5 => MissionMsg::RequestList { mission_type: ty },
            6 => MissionMsg::Ack {
                result: rng.random_range(0..16),
                mission_type: ty,
            },
            _ => MissionMsg::SetCurrent { seq },
        };
        p.on_message(t, peer, &msg);
        p.poll(t);
        let s = p.store();
        assert!(s.count() <= 20);
        assert!(s.count() == 0 || s.current() < s.count());
        assert!(s.items().iter().all(|i| i.validate().is_ok()));
    }
}
