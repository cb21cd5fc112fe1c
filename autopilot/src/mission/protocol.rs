//! # The MAVLink mission protocol (vehicle side), as a pure state machine
//!
//! Inputs: [`MissionMsg`]s decoded by the shell, each with the link-clock time and the
//! [`PeerId`] that sent it; [`MissionProtocol::poll`] every tick for timeouts. Time is only
//! used for retries and timeouts, which wait for a peer: in SITL the caller passes the wall
//! clock (a client uploading at wall-clock pace is never timed out by a simulation racing
//! at `--speed 0`), in-process runs and tests any monotonic clock.
//! Outputs: [`MissionReply`]s to send (MISSION_REQUEST_INT, MISSION_COUNT,
//! MISSION_ITEM_INT, MISSION_ACK to one peer; MISSION_CURRENT and STATUSTEXT to all), in a
//! fixed-size [`MissionReplies`] outbox (no allocation).
//!
//! Behaviour (mavlink.io "Mission Protocol", PX4 `mavlink_mission.cpp`):
//! - Upload: MISSION_COUNT → we request item 0 with MISSION_REQUEST_INT → MISSION_ITEM_INT
//!   → request 1 … → after the last item MISSION_ACK(ACCEPTED). Items go to a staging
//!   buffer; the stored mission is replaced ONLY when the last item arrives and every item
//!   validated. A count above the capacity → NO_SPACE; count 0 clears the mission
//!   (ACCEPTED). An item out of sequence is dropped and the expected one requested again
//!   (recoverable, as the guide says); beyond `MIS_RETRIES` such items in a row →
//!   INVALID_SEQUENCE and the upload ends. An invalid item → its MAV_MISSION_RESULT and
//!   the upload ends. No item for `MIS_RETRY_T` (250 ms, the guide's item timeout) → the
//!   request is re-sent, up to `MIS_RETRIES` (5) times; then, or after
//!   `MIS_TIMEOUT` without progress, OPERATION_CANCELLED. A client MISSION_ACK during an
//!   upload cancels it. A new MISSION_COUNT from the same peer restarts the upload; one
//!   from another peer while an upload runs → DENIED (busy). If the client re-sends the
//!   last item because our ACK was lost, the ACK is re-sent.
//! - Download: MISSION_REQUEST_LIST → MISSION_COUNT; each MISSION_REQUEST_INT (or the
//!   deprecated MISSION_REQUEST: still answered, with MISSION_ITEM_INT) → that item;
//!   a request beyond the count → INVALID_SEQUENCE; the client's MISSION_ACK ends it.
//! - MISSION_CLEAR_ALL (MISSION, FENCE, RALLY, or ALL for the three) → cleared, ACCEPTED.
//!   MISSION_SET_CURRENT → current item set, MISSION_CURRENT (out of range → STATUSTEXT and
//!   the unchanged current). MAV_CMD_DO_SET_MISSION_CURRENT goes through
//!   [`MissionProtocol::set_current_command`] (param1 seq or −1, param2 1 = reset the jump
//!   counters; out of range → MAV_RESULT_FAILED, as the command's definition says), its
//!   MISSION_CURRENT sent with the next [`MissionProtocol::poll`].
//! - Mission types (PX4 `mavlink_mission.cpp`, ArduPilot `MissionItemProtocol_*`): MISSION,
//!   FENCE and RALLY each have their own store and the same upload/download/clear
//!   exchange; every message carries its type and is answered in it. One transfer runs at a
//!   time, whatever its type (PX4 does the same). An item whose type is not the type of
//!   its sender's upload is dropped (the request is re-sent by the retry). An upload is
//!   checked item by item ([`MissionItem::validate`]) and, once complete, as a whole
//!   ([`super::item::validate_plan`]: DO_JUMP targets; each fence polygon's vertices
//!   together, as many as announced, and the polygon simple): a refusal ends the upload with
//!   its MAV_MISSION_RESULT and a STATUSTEXT, and the stored plan of that type is unchanged.
//!   Any other type → MAV_MISSION_UNSUPPORTED.
//! - Plan ids: [`MissionStore::opaque_id`] is what MISSION_ACK (accepted upload) and
//!   MISSION_COUNT carry as `opaque_id` and MISSION_CURRENT as `mission_id` (0 = empty);
//!   the shell fills those fields from it.
//!
//! Item 0 is an ordinary item (PX4 style). Mission items use lat/lon int 1e7 deg.

use super::item::{mav_mission_result as res, mav_mission_type, validate_plan, MissionItem};
use super::store::MissionStore;
use crate::commander::command::mav_result;
use crate::commander::status::{severity, Outbox, StatusText};
use serde::{Deserialize, Serialize};

/// Who sent a message: MAVLink system/component id and the shell's link index (which
/// socket or TCP connection), so the reply goes back the same way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct PeerId {
    /// Sender system id.
    pub system: u8,
    /// Sender component id.
    pub component: u8,
    /// Shell-defined link / connection index.
    pub link: u16,
}

/// Mission-protocol messages from a ground station.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissionMsg {
    /// MISSION_COUNT: start an upload of `count` items.
    Count {
        /// Number of items.
        count: u16,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
    },
    /// MISSION_ITEM_INT (or MISSION_ITEM converted by the shell).
    Item(MissionItem),
    /// MISSION_REQUEST_INT during a download.
    RequestInt {
        /// Requested item.
        seq: u16,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
    },
    /// MISSION_REQUEST (deprecated) during a download; answered with MISSION_ITEM_INT.
    Request {
        /// Requested item.
        seq: u16,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
    },
    /// MISSION_REQUEST_LIST: start a download.
    RequestList {
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
    },
    /// MISSION_ACK from the client (ends a download, cancels an upload).
    Ack {
        /// `MAV_MISSION_RESULT`.
        result: u8,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
    },
    /// MISSION_CLEAR_ALL.
    ClearAll {
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
    },
    /// MISSION_SET_CURRENT.
    SetCurrent {
        /// New current item.
        seq: u16,
    },
}

/// What to send.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissionReply {
    /// MISSION_REQUEST_INT to `peer`.
    RequestInt {
        /// Destination.
        peer: PeerId,
        /// Requested item.
        seq: u16,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
    },
    /// MISSION_COUNT to `peer`.
    Count {
        /// Destination.
        peer: PeerId,
        /// Number of items.
        count: u16,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
    },
    /// MISSION_ITEM_INT to `peer`.
    Item {
        /// Destination.
        peer: PeerId,
        /// The item (seq set, `current` flagged for the current item).
        item: MissionItem,
    },
    /// MISSION_ACK to `peer`.
    Ack {
        /// Destination.
        peer: PeerId,
        /// `MAV_MISSION_RESULT`.
        result: u8,
        /// `MAV_MISSION_TYPE`.
        mission_type: u8,
    },
    /// MISSION_CURRENT to everyone (the shell adds `mission_state` from the navigator and
    /// `mission_id` from [`MissionStore::opaque_id`]).
    Current {
        /// Current item.
        seq: u16,
        /// Number of items.
        total: u16,
    },
    /// STATUSTEXT to everyone.
    Status(StatusText),
}

/// The replies to one message or poll.
pub type MissionReplies = Outbox<MissionReply, 4>;

/// Mission-protocol parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MissionProtocolParams {
    /// `MIS_CAPACITY`: most items the store holds. Default 500, range 1..65535 (fixed at
    /// start: the store reserves its memory then).
    pub capacity: u16,
    /// `MIS_RETRY_T`: re-send a request after this long without the item, s. Default 0.25
    /// (PX4's 250 ms), range 0.05..5.
    pub retry_timeout_s: f64,
    /// `MIS_RETRIES`: re-sends before the upload is cancelled (the guide's maximum of 5).
    /// Default 5, range 0..50.
    pub max_retries: u8,
    /// `MIS_TIMEOUT`: cancel a transfer after this long without progress, s. Default 5
    /// (PX4), range 0.5..60.
    pub transfer_timeout_s: f64,
}

impl Default for MissionProtocolParams {
    fn default() -> Self {
        Self {
            capacity: 500,
            retry_timeout_s: 0.25,
            max_retries: 5,
            transfer_timeout_s: 5.0,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Upload {
    peer: PeerId,
    mission_type: u8,
    count: u16,
    expected: u16,
    last_request_s: f64,
    last_progress_s: f64,
    retries: u8,
}

#[derive(Debug, Clone, Copy)]
struct Download {
    peer: PeerId,
    mission_type: u8,
    last_activity_s: f64,
}

#[derive(Debug, Clone, Copy)]
struct Completed {
    peer: PeerId,
    mission_type: u8,
    last_seq: u16,
    at_s: f64,
}

/// The vehicle side of the mission protocol; owns the [`MissionStore`]s (mission, fence,
/// rally).
#[derive(Debug, Clone)]
pub struct MissionProtocol {
    params: MissionProtocolParams,
    store: MissionStore,
    fence: MissionStore,
    rally: MissionStore,
    staging: Vec<MissionItem>,
    upload: Option<Upload>,
    download: Option<Download>,
    completed: Option<Completed>,
    pending: MissionReplies,
}

/// The name of a mission type in status texts.
fn type_name(mission_type: u8) -> &'static str {
    match mission_type {
        mav_mission_type::FENCE => "Fence",
        mav_mission_type::RALLY => "Rally",
        _ => "Mission",
    }
}

/// True for the types with a store.
fn known_type(mission_type: u8) -> bool {
    matches!(
        mission_type,
        mav_mission_type::MISSION | mav_mission_type::FENCE | mav_mission_type::RALLY
    )
}

fn ack(peer: PeerId, result: u8, mission_type: u8) -> MissionReply {
    MissionReply::Ack {
        peer,
        result,
        mission_type,
    }
}

impl MissionProtocol {
    /// An idle protocol with an empty store of `params.capacity` items.
    pub fn new(params: MissionProtocolParams) -> Self {
        Self {
            params,
            store: MissionStore::new(params.capacity),
            fence: MissionStore::new(params.capacity),
            rally: MissionStore::new(params.capacity),
            staging: Vec::with_capacity(usize::from(params.capacity)),
            upload: None,
            download: None,
            completed: None,
            pending: MissionReplies::new(),
        }
    }

    /// The stored geofence plan (FENCE items).
    pub fn fence_store(&self) -> &MissionStore {
        &self.fence
    }

    /// The stored rally points (RALLY items).
    pub fn rally_store(&self) -> &MissionStore {
        &self.rally
    }

    /// The store of `mission_type` (`None` for types without one).
    pub fn store_of(&self, mission_type: u8) -> Option<&MissionStore> {
        match mission_type {
            mav_mission_type::MISSION => Some(&self.store),
            mav_mission_type::FENCE => Some(&self.fence),
            mav_mission_type::RALLY => Some(&self.rally),
            _ => None,
        }
    }

    fn store_of_mut(&mut self, mission_type: u8) -> Option<&mut MissionStore> {
        match mission_type {
            mav_mission_type::MISSION => Some(&mut self.store),
            mav_mission_type::FENCE => Some(&mut self.fence),
            mav_mission_type::RALLY => Some(&mut self.rally),
            _ => None,
        }
    }

    /// MAV_CMD_DO_SET_MISSION_CURRENT: `param1` the new current item (−1: keep it), `param2`
    /// 1 to reset the DO_JUMP counters (0 or NaN: keep them). Returns the COMMAND_ACK
    /// `MAV_RESULT`: FAILED for an item out of range (also with no mission), DENIED for a
    /// malformed param; the MISSION_CURRENT goes out with the next [`Self::poll`].
    pub fn set_current_command(&mut self, param1: f32, param2: f32) -> u8 {
        let reset = if param2.is_nan() || param2 == 0.0 {
            false
        } else if param2 == 1.0 {
            true
        } else {
            return mav_result::DENIED;
        };
        if param1 != -1.0 {
            let in_range = param1.is_finite()
                && param1 >= 0.0
                && param1.fract() == 0.0
                && param1 < f32::from(self.store.count());
            if !in_range {
                return mav_result::FAILED;
            }
        }
        if reset {
            self.store.reset_jumps();
        }
        if param1 != -1.0 {
            self.store.set_current(param1 as u16);
        }
        let current = self.current_reply();
        self.pending.push(current);
        mav_result::ACCEPTED
    }

    /// The stored mission.
    pub fn store(&self) -> &MissionStore {
        &self.store
    }

    /// The stored mission, for the navigator (advances the current item) and loaders.
    pub fn store_mut(&mut self) -> &mut MissionStore {
        &mut self.store
    }

    /// Update the timing parameters (the capacity stays what it was at construction).
    pub fn set_params(&mut self, params: MissionProtocolParams) {
        self.params = MissionProtocolParams {
            capacity: self.params.capacity,
            ..params
        };
    }

    /// True while an upload is in progress.
    pub fn upload_in_progress(&self) -> bool {
        self.upload.is_some()
    }

    /// True while a download is in progress.
    pub fn download_in_progress(&self) -> bool {
        self.download.is_some()
    }

    fn current_reply(&self) -> MissionReply {
        MissionReply::Current {
            seq: self.store.current(),
            total: self.store.count(),
        }
    }

    fn request(&mut self, now_s: f64, out: &mut MissionReplies) {
        if let Some(u) = self.upload.as_mut() {
            u.last_request_s = now_s;
            out.push(MissionReply::RequestInt {
                peer: u.peer,
                seq: u.expected,
                mission_type: u.mission_type,
            });
        }
    }

    fn abort_upload(&mut self, result: u8, why: &str, out: &mut MissionReplies) {
        if let Some(u) = self.upload.take() {
            self.staging.clear();
            out.push(ack(u.peer, result, u.mission_type));
            out.push(MissionReply::Status(StatusText::fmt(
                severity::WARNING,
                format_args!("{} {why}", type_name(u.mission_type)),
            )));
        }
    }

    /// Handle one message from `peer` at link-clock time `now_s`.
    pub fn on_message(&mut self, now_s: f64, peer: PeerId, msg: &MissionMsg) -> MissionReplies {
        let mut out = MissionReplies::new();
        let now_s = if now_s.is_finite() { now_s } else { 0.0 };
        match *msg {
            MissionMsg::Count {
                count,
                mission_type,
            } => self.on_count(now_s, peer, count, mission_type, &mut out),
            MissionMsg::Item(item) => self.on_item(now_s, peer, &item, &mut out),
            MissionMsg::RequestInt { seq, mission_type }
            | MissionMsg::Request { seq, mission_type } => {
                self.on_request(now_s, peer, seq, mission_type, &mut out)
            }
            MissionMsg::RequestList { mission_type } => match self.store_of(mission_type) {
                None => out.push(ack(peer, res::UNSUPPORTED, mission_type)),
                Some(store) => {
                    let count = store.count();
                    if self.upload.is_some_and(|u| u.peer == peer) {
                        self.upload = None;
                        self.staging.clear();
                    }
                    self.download = Some(Download {
                        peer,
                        mission_type,
                        last_activity_s: now_s,
                    });
                    out.push(MissionReply::Count {
                        peer,
                        count,
                        mission_type,
                    });
                }
            },
            MissionMsg::Ack { mission_type, .. } => {
                if self
                    .download
                    .is_some_and(|d| d.peer == peer && d.mission_type == mission_type)
                {
                    self.download = None;
                }
                if self
                    .upload
                    .is_some_and(|u| u.peer == peer && u.mission_type == mission_type)
                {
                    self.upload = None;
                    self.staging.clear();
                    out.push(MissionReply::Status(StatusText::fmt(
                        severity::WARNING,
                        format_args!("{} upload cancelled by GCS", type_name(mission_type)),
                    )));
                }
            }
            MissionMsg::ClearAll { mission_type } => {
                let all = mission_type == mav_mission_type::ALL;
                if all || known_type(mission_type) {
                    if self
                        .upload
                        .is_some_and(|u| u.peer == peer && (all || u.mission_type == mission_type))
                    {
                        self.upload = None;
                        self.staging.clear();
                    }
                    for t in [
                        mav_mission_type::MISSION,
                        mav_mission_type::FENCE,
                        mav_mission_type::RALLY,
                    ] {
                        if all || t == mission_type {
                            if let Some(store) = self.store_of_mut(t) {
                                store.clear();
                            }
                        }
                    }
                    out.push(ack(peer, res::ACCEPTED, mission_type));
                    if all || mission_type == mav_mission_type::MISSION {
                        out.push(self.current_reply());
                    }
                } else {
                    out.push(ack(peer, res::UNSUPPORTED, mission_type));
                }
            }
            MissionMsg::SetCurrent { seq } => {
                if !self.store.set_current(seq) {
                    out.push(MissionReply::Status(StatusText::fmt(
                        severity::WARNING,
                        format_args!("Set current: item {seq} out of range"),
                    )));
                }
                out.push(self.current_reply());
            }
        }
        out
    }

    fn on_count(
        &mut self,
        now_s: f64,
        peer: PeerId,
        count: u16,
        mission_type: u8,
        out: &mut MissionReplies,
    ) {
        if !known_type(mission_type) {
            out.push(ack(peer, res::UNSUPPORTED, mission_type));
            return;
        }
        if let Some(u) = self.upload {
            if u.peer != peer {
                out.push(ack(peer, res::DENIED, mission_type));
                out.push(MissionReply::Status(StatusText::fmt(
                    severity::WARNING,
                    format_args!("{} upload refused: busy", type_name(mission_type)),
                )));
                return;
            }
        }
        self.upload = None;
        self.staging.clear();
        if self.download.is_some_and(|d| d.peer == peer) {
            self.download = None;
        }
        if count > self.params.capacity {
            out.push(ack(peer, res::NO_SPACE, mission_type));
            out.push(MissionReply::Status(StatusText::fmt(
                severity::WARNING,
                format_args!(
                    "{} refused: {count} > {} items",
                    type_name(mission_type),
                    self.params.capacity
                ),
            )));
            return;
        }
        if count == 0 {
            if let Some(store) = self.store_of_mut(mission_type) {
                store.clear();
            }
            out.push(ack(peer, res::ACCEPTED, mission_type));
            if mission_type == mav_mission_type::MISSION {
                out.push(self.current_reply());
            }
            return;
        }
        self.upload = Some(Upload {
            peer,
            mission_type,
            count,
            expected: 0,
            last_request_s: now_s,
            last_progress_s: now_s,
            retries: 0,
        });
        self.request(now_s, out);
    }

    fn on_item(&mut self, now_s: f64, peer: PeerId, item: &MissionItem, out: &mut MissionReplies) {
        if !known_type(item.mission_type) {
            out.push(ack(peer, res::UNSUPPORTED, item.mission_type));
            return;
        }
        let Some(u) = self
            .upload
            .filter(|u| u.peer == peer && u.mission_type == item.mission_type)
        else {
            // Our final ACK may have been lost: the client re-sends the last item.
            if let Some(c) = self.completed {
                if c.peer == peer
                    && c.mission_type == item.mission_type
                    && self.upload.is_none_or(|u| u.peer != peer)
                    && item.seq == c.last_seq
                    && now_s - c.at_s <= self.params.transfer_timeout_s
                {
                    out.push(ack(peer, res::ACCEPTED, c.mission_type));
                }
            }
            return;
        };
        if item.seq < u.expected {
            // A duplicate: the client did not get our request; ask again.
            self.request(now_s, out);
            return;
        }
        if item.seq > u.expected {
            // Out of sequence: recoverable per the guide — drop it and re-request the
            // expected item; a client that keeps doing it exhausts MIS_RETRIES.
            if u.retries >= self.params.max_retries {
                self.abort_upload(
                    res::INVALID_SEQUENCE,
                    "upload failed: items out of sequence",
                    out,
                );
            } else {
                if let Some(up) = self.upload.as_mut() {
                    up.retries += 1;
                }
                self.request(now_s, out);
            }
            return;
        }
        let kind = type_name(u.mission_type);
        if let Err(result) = item.validate() {
            let seq = item.seq;
            if let Some(u) = self.upload.take() {
                self.staging.clear();
                out.push(ack(u.peer, result, u.mission_type));
                out.push(MissionReply::Status(StatusText::fmt(
                    severity::WARNING,
                    format_args!("{kind} item {seq} rejected (result {result})"),
                )));
            }
            return;
        }
        self.staging.push(*item);
        if u.expected + 1 >= u.count {
            self.upload = None;
            if let Err((seq, result)) = validate_plan(&self.staging, u.mission_type) {
                self.staging.clear();
                out.push(ack(peer, result, u.mission_type));
                out.push(MissionReply::Status(StatusText::fmt(
                    severity::WARNING,
                    format_args!("{kind} refused: item {seq} (result {result})"),
                )));
                return;
            }
            if let Some(store) = match u.mission_type {
                mav_mission_type::MISSION => Some(&mut self.store),
                mav_mission_type::FENCE => Some(&mut self.fence),
                mav_mission_type::RALLY => Some(&mut self.rally),
                _ => None,
            } {
                store.replace(&mut self.staging);
            }
            self.completed = Some(Completed {
                peer,
                mission_type: u.mission_type,
                last_seq: item.seq,
                at_s: now_s,
            });
            out.push(ack(peer, res::ACCEPTED, u.mission_type));
            if u.mission_type == mav_mission_type::MISSION {
                out.push(self.current_reply());
            }
        } else if let Some(up) = self.upload.as_mut() {
            up.expected += 1;
            up.retries = 0;
            up.last_progress_s = now_s;
            self.request(now_s, out);
        }
    }

    fn on_request(
        &mut self,
        now_s: f64,
        peer: PeerId,
        seq: u16,
        mission_type: u8,
        out: &mut MissionReplies,
    ) {
        let Some(store) = self.store_of(mission_type) else {
            out.push(ack(peer, res::UNSUPPORTED, mission_type));
            return;
        };
        let found = store.item(seq).copied().map(|mut item| {
            item.seq = seq;
            item.mission_type = mission_type;
            item.current =
                u8::from(mission_type == mav_mission_type::MISSION && seq == self.store.current());
            item
        });
        if let Some(d) = self.download.as_mut() {
            if d.peer == peer {
                d.last_activity_s = now_s;
            }
        }
        match found {
            Some(item) => {
                out.push(MissionReply::Item { peer, item });
            }
            None => {
                if self.download.is_some_and(|d| d.peer == peer) {
                    self.download = None;
                }
                out.push(ack(peer, res::INVALID_SEQUENCE, mission_type));
            }
        }
    }

    /// Timeouts at link-clock time `now_s`: re-send requests, cancel stalled transfers.
    /// Call every tick.
    pub fn poll(&mut self, now_s: f64) -> MissionReplies {
        let mut out = core::mem::take(&mut self.pending);
        if !now_s.is_finite() {
            return out;
        }
        if let Some(u) = self.upload {
            if now_s - u.last_progress_s > self.params.transfer_timeout_s {
                self.abort_upload(res::OPERATION_CANCELLED, "upload timed out", &mut out);
            } else if now_s - u.last_request_s >= self.params.retry_timeout_s {
                if u.retries >= self.params.max_retries {
                    self.abort_upload(res::OPERATION_CANCELLED, "upload timed out", &mut out);
                } else {
                    if let Some(up) = self.upload.as_mut() {
                        up.retries += 1;
                    }
                    self.request(now_s, &mut out);
                }
            }
        }
        if let Some(d) = self.download {
            if now_s - d.last_activity_s > self.params.transfer_timeout_s {
                self.download = None;
            }
        }
        out
    }
}
