//! # Target: the mission protocol state machine (vehicle side)
//!
//! Input: messages from three peers (uploads with duplicated, skipped and reordered items,
//! downloads, acks, clears, set-current, DO_SET_MISSION_CURRENT, mission, fence and rally
//! types and foreign ones; fence and rally items shaped so that they often validate)
//! interleaved with polls as the clock advances (retries, timeouts). Invariants against a
//! model, for each of the three stores (mission, fence, rally):
//! - the stored items change only with a MISSION_ACK(ACCEPTED) of that type to the sender
//!   of this message (a clear of ALL: of type ALL); an upload stores exactly the count
//!   announced for that type, each item one the sender sent with that seq and type since
//!   its MISSION_COUNT; a poll or a command never changes the items;
//! - every stored item validates and every stored plan passes the whole-plan check
//!   (DO_JUMP targets, fence polygons);
//! - replies to a message go to its sender (MISSION_CURRENT and STATUSTEXT to all); a
//!   poll's requests go to the peer uploading; requested seqs are below the count being
//!   uploaded, in the upload's type; items sent are in the store of their type;
//! - the current item is within the mission (or 0 when empty).

use crate::frames;
use crate::{run, Budget, Progress, Report};
use autopilot::mission::{
    validate_plan, MissionItem, MissionMsg, MissionProtocol, MissionProtocolParams, MissionReply,
    PeerId,
};
use proptest::collection::vec;
use proptest::prelude::*;
use std::collections::HashMap;

/// One step.
#[derive(Debug, Clone)]
pub enum Step {
    /// A message from peer `peer` (0..3).
    Msg { peer: u8, msg: MissionMsg },
    /// Advance the clock by `dt_ms` and poll.
    Poll { dt_ms: u16 },
    /// MAV_CMD_DO_SET_MISSION_CURRENT(param1, param2).
    SetCurrentCommand { param1: f32, param2: f32 },
}

fn msg() -> impl Strategy<Value = MissionMsg> {
    (
        0u32..18,
        frames::mission_item(),
        frames::mission_type(),
        (0u32..8, any::<u16>()),
        any::<u8>(),
    )
        .prop_map(|(kind, mut item, mission_type, (ks, wide), result)| {
            let seq = if ks < 7 { ks as u16 } else { wide };
            match kind {
                0..=2 => MissionMsg::Count {
                    count: if ks == 7 && result % 2 == 0 {
                        u16::MAX
                    } else {
                        seq
                    },
                    mission_type,
                },
                3..=10 => {
                    item.seq = seq;
                    item.mission_type = mission_type;
                    frames::shape_plan_item(&mut item, mission_type, result);
                    MissionMsg::Item(item)
                }
                11 | 12 => MissionMsg::RequestInt { seq, mission_type },
                13 => MissionMsg::Request { seq, mission_type },
                14 => MissionMsg::RequestList { mission_type },
                15 => MissionMsg::Ack {
                    result,
                    mission_type,
                },
                16 => MissionMsg::ClearAll { mission_type },
                _ => MissionMsg::SetCurrent { seq },
            }
        })
}

fn steps() -> impl Strategy<Value = (u16, Vec<Step>)> {
    (
        (0u32..4, 1u16..10).prop_map(|(k, c)| if k == 0 { c } else { 500 }),
        vec(
            (
                0u32..11,
                0u8..3,
                msg(),
                (any::<bool>(), 0u16..300, 0u16..7000),
            )
                .prop_map(|(k, peer, msg, (long, a, b))| {
                    if k < 8 {
                        Step::Msg { peer, msg }
                    } else if k == 10 {
                        Step::SetCurrentCommand {
                            param1: f32::from(a % 12) - 1.0,
                            param2: f32::from(b % 3),
                        }
                    } else {
                        Step::Poll {
                            dt_ms: if long { b } else { a },
                        }
                    }
                }),
            1..40,
        ),
    )
}

fn peer(i: u8) -> PeerId {
    PeerId {
        system: 255 - i,
        component: 190,
        link: u16::from(i % 2),
    }
}

fn same(a: &MissionItem, b: &MissionItem) -> bool {
    let f = |m: &MissionItem| {
        (
            m.frame,
            m.command,
            m.autocontinue,
            [m.param1, m.param2, m.param3, m.param4, m.z].map(f32::to_bits),
            m.x,
            m.y,
        )
    };
    f(a) == f(b)
}

#[derive(Default)]
struct Upload {
    count: u16,
    sent: HashMap<u16, Vec<MissionItem>>,
}

/// The three plan types with a store.
const TYPES: [u8; 3] = [0, 1, 2];

fn reply_peer(r: &MissionReply) -> Option<PeerId> {
    match *r {
        MissionReply::RequestInt { peer, .. }
        | MissionReply::Count { peer, .. }
        | MissionReply::Item { peer, .. }
        | MissionReply::Ack { peer, .. } => Some(peer),
        MissionReply::Current { .. } | MissionReply::Status(_) => None,
    }
}

fn items_of(p: &MissionProtocol, ty: u8) -> Vec<MissionItem> {
    p.store_of(ty)
        .map(|s| s.items().to_vec())
        .unwrap_or_default()
}

/// The target.
pub fn protocol(budget: &Budget, progress: &Progress) -> Report {
    run(
        "mission_protocol",
        budget,
        progress,
        steps(),
        |(capacity, steps)| {
            let mut p = MissionProtocol::new(MissionProtocolParams {
                capacity: *capacity,
                ..Default::default()
            });
            let mut now = 0.0f64;
            // Per (peer, type): the announced count and what was sent since.
            let mut uploads: HashMap<(PeerId, u8), Upload> = HashMap::new();
            let mut uploading: Option<PeerId> = None;
            for step in steps {
                let before: Vec<Vec<MissionItem>> =
                    TYPES.iter().map(|&t| items_of(&p, t)).collect();
                let (from, replies) = match step {
                    Step::Msg { peer: i, msg } => {
                        let from = peer(*i);
                        match msg {
                            MissionMsg::Count {
                                count,
                                mission_type,
                            } => {
                                uploads.insert(
                                    (from, *mission_type),
                                    Upload {
                                        count: *count,
                                        sent: HashMap::new(),
                                    },
                                );
                            }
                            MissionMsg::Item(it) => {
                                uploads
                                    .entry((from, it.mission_type))
                                    .or_default()
                                    .sent
                                    .entry(it.seq)
                                    .or_default()
                                    .push(*it);
                            }
                            _ => {}
                        }
                        (Some(from), p.on_message(now, from, msg))
                    }
                    Step::Poll { dt_ms } => {
                        now += f64::from(*dt_ms) * 1e-3;
                        (None, p.poll(now))
                    }
                    Step::SetCurrentCommand { param1, param2 } => {
                        let _ = p.set_current_command(*param1, *param2);
                        let store = p.store();
                        if store.count() > 0 && store.current() >= store.count() {
                            return Err("DO_SET_MISSION_CURRENT set an item out of range".into());
                        }
                        (None, p.poll(now))
                    }
                };
                let store = p.store();
                if store.current() != 0 && store.current() >= store.count() {
                    return Err(format!(
                        "current {} outside the {} items",
                        store.current(),
                        store.count()
                    ));
                }
                for r in replies.iter() {
                    if let (Some(f), Some(to)) = (from, reply_peer(r)) {
                        if to != f {
                            return Err(format!("reply {r:?} to a message from {f:?}"));
                        }
                    }
                    if let MissionReply::RequestInt {
                        peer,
                        seq,
                        mission_type,
                    } = r
                    {
                        let Some(u) = uploads.get(&(*peer, *mission_type)) else {
                            return Err(format!(
                                "request to {peer:?} which never sent a count of type \
                                 {mission_type}"
                            ));
                        };
                        if *seq >= u.count {
                            return Err(format!(
                                "request for item {seq} of an upload of {}",
                                u.count
                            ));
                        }
                        if from.is_none() && uploading.is_some_and(|u| u != *peer) {
                            return Err("poll request to a peer that is not uploading".into());
                        }
                        uploading = Some(*peer);
                    }
                    if let MissionReply::Item { item, .. } = r {
                        match p.store_of(item.mission_type).and_then(|s| s.item(item.seq)) {
                            Some(s) if same(s, item) => {}
                            _ => {
                                return Err(format!(
                                    "sent item {} of type {} not in its store",
                                    item.seq, item.mission_type
                                ))
                            }
                        }
                    }
                }
                if !p.upload_in_progress() {
                    uploading = None;
                }
                for (k, &ty) in TYPES.iter().enumerate() {
                    let after = items_of(&p, ty);
                    let changed = after.len() != before[k].len()
                        || after.iter().zip(&before[k]).any(|(a, b)| !same(a, b));
                    if !changed {
                        continue;
                    }
                    let Some(f) = from else {
                        return Err(format!("a poll or command changed the type-{ty} plan"));
                    };
                    let acked = replies.iter().any(|r| {
                        matches!(r, MissionReply::Ack { peer, result: 0, mission_type }
                            if *peer == f && (*mission_type == ty || *mission_type == 255))
                    });
                    if !acked {
                        return Err(format!(
                            "{step:?} changed the type-{ty} plan without ACCEPTED"
                        ));
                    }
                    if after.is_empty() {
                        continue;
                    }
                    let u = uploads
                        .get(&(f, ty))
                        .ok_or("stored without a count of that type")?;
                    if after.len() != usize::from(u.count) {
                        return Err(format!(
                            "stored {} items of type {ty}, count was {}",
                            after.len(),
                            u.count
                        ));
                    }
                    for (s, it) in after.iter().enumerate() {
                        let sent = u.sent.get(&(s as u16)).map(Vec::as_slice).unwrap_or(&[]);
                        if !sent.iter().any(|x| same(x, it)) {
                            return Err(format!("stored item {s} never sent with that seq"));
                        }
                        if it.mission_type != ty {
                            return Err(format!(
                                "a type-{} item in the type-{ty} store",
                                it.mission_type
                            ));
                        }
                        it.validate()
                            .map_err(|r| format!("stored item {s} does not validate ({r})"))?;
                    }
                    validate_plan(&after, ty).map_err(|(seq, r)| {
                        format!("stored type-{ty} plan fails its check at {seq} ({r})")
                    })?;
                }
            }
            Ok(())
        },
    )
}
