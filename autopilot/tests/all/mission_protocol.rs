//! Mission protocol: upload / download round trip, retries, and every broken upload
//! leaving the stored mission untouched (Given / When / Then).

use autopilot::commander::{mav_cmd, mav_frame};
use autopilot::mission::{
    mav_mission_result as res, mav_mission_type as mtype, MissionItem, MissionMsg, MissionProtocol,
    MissionProtocolParams, MissionReplies, MissionReply, PeerId,
};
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

#[test]
fn fence_and_rally_are_unsupported_and_store_kept() {
    assert_store_untouched(|p, t| {
        for ty in [mtype::FENCE, mtype::RALLY] {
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
            let mut it = wp(0, 0, 1.0);
            it.mission_type = ty;
            let r = p.on_message(*t, GCS, &MissionMsg::Item(it));
            assert_eq!(acks(&r), vec![res::UNSUPPORTED]);
        }
    });
}

type Spoil = fn(&mut MissionItem);

#[test]
fn unflyable_items_get_their_result_and_store_kept() {
    let cases: [(Spoil, u8); 6] = [
        (|i| i.frame = mav_frame::LOCAL_NED, res::UNSUPPORTED_FRAME),
        (|i| i.command = mav_cmd::DO_JUMP, res::UNSUPPORTED),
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
