//! # MAVLink 2 message signing on the ground-station links (pure state machine)
//!
//! Inputs: every complete inbound frame's bytes (CRC already checked by `gcs_codec`), every
//! outbound frame, SETUP_SIGNING requests, whether the vehicle is armed and whether the link
//! is trusted, and the signing clock `now` (10 µs ticks since 2015-01-01 00:00 UTC, the
//! spec's timestamp unit; the shell reads the wall clock). Outputs: a [`Verdict`] per
//! inbound frame, signed outbound frames, key changes to persist ([`KeyRecord`]).
//! No sockets, clocks or files: `link::signing_store` keeps the key file, `link::gcs_socket`
//! calls this.
//!
//! Behaviour (mavlink.io "Message Signing"; PX4 v1.18 `mavlink_sign_control`; ArduPilot
//! `GCS_Signing`):
//! - **No key**: everything is accepted, nothing is signed (signing off, the default).
//! - **Key set**: an unsigned frame (MAVLink 1 included) is accepted only if its message is
//!   on the allow-list [`UNSIGNED_ALLOWED`] (HEARTBEAT, RADIO_STATUS); a signed frame only if
//!   its SHA-256/48 signature over key ‖ frame ‖ link id ‖ timestamp matches, and its
//!   timestamp is newer than the last one accepted on its stream (link id, system,
//!   component) — a replay is refused — and, for a stream not seen yet, not more than
//!   [`REPLAY_WINDOW`] (60 s) behind our own timestamp (a frame recorded in an earlier run).
//!   Our timestamp follows the wall clock, every valid incoming timestamp and +1 per frame
//!   we sign. Every outbound frame is signed (link id [`SigningState::link_id`]).
//! - **SETUP_SIGNING** (id 256; a non-zero key sets it, an all-zero key and timestamp
//!   disables signing): accepted unsigned only while no key is set (trust on first use, as
//!   PX4), or on a trusted link; once a key is set only when signed with it; never while
//!   armed. Only if addressed to us or broadcast; never forwarded.
//! - **Across runs**: the stored timestamp is a floor — no frame whose timestamp is not
//!   above it is ever accepted again, so every frame of a previous run fails. At shutdown
//!   the exact timestamp is saved ([`SigningState::record`]): a ground station whose clock
//!   follows the wall clock carries on at once after a restart. While running, the shell
//!   saves it every few seconds *ahead* by twice the save period
//!   ([`SigningState::record_ahead`]), a promise that covers what is accepted until the
//!   next save, so even after a crash (no shutdown save) a recorded frame fails; the price
//!   is that right after a crash a ground station's frames are refused until the wall clock
//!   passes the promise (≤ 2 save periods). (ArduPilot resumes a fixed 60 s ahead of a value
//!   saved every 30 s, against the 60 s new-stream window: after a quick restart its own
//!   timestamp is ahead of the wall clock and fresh ground-station frames fall outside the
//!   window; a floor avoids that.) We start at the wall clock or just past the floor.
//!
//! Crypto: rust-mavlink's `MAVLinkV2MessageRaw::calculate_signature` (feature
//! `mav2-message-signing`). What rust-mavlink 0.21 lacks and this module adds: its
//! `SigningData` keeps its clock inside (`SystemTime`), accepts unsigned frames all or
//! nothing (no allow-list), has no SETUP_SIGNING handling, no key or timestamp persistence,
//! and an unbounded stream table.

use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, Message};

/// Messages accepted unsigned while a key is set: HEARTBEAT (0), RADIO_STATUS (109).
pub const UNSIGNED_ALLOWED: [u32; 2] = [0, 109];
/// SETUP_SIGNING message id.
pub const SETUP_SIGNING_ID: u32 = 256;
/// A new stream may be at most this far behind our timestamp, ticks (60 s).
pub const REPLAY_WINDOW: u64 = 6_000_000;
/// Streams remembered (the oldest is forgotten beyond; it then counts as new, and the
/// window still refuses old frames).
pub const MAX_STREAMS: usize = 64;
/// Signature trailer length: link id, 48-bit timestamp, 48-bit signature.
pub const SIGNATURE_LEN: usize = 13;
/// 2015-01-01 00:00:00 UTC in Unix seconds (the timestamp epoch).
pub const EPOCH_2015_UNIX_S: u64 = 1_420_070_400;

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const IFLAG_SIGNED: u8 = 0x01;

/// Signing timestamp (10 µs ticks since 2015-01-01) of a Unix time in µs.
pub fn ticks_from_unix_us(unix_us: u64) -> u64 {
    unix_us.saturating_sub(EPOCH_2015_UNIX_S * 1_000_000) / 10
}

/// A 32-byte secret key (its `Debug` never shows it).
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct SecretKey(pub [u8; 32]);

impl core::fmt::Debug for SecretKey {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("SecretKey(..)")
    }
}

impl SecretKey {
    /// The key MAVProxy's `signing setup PASSPHRASE` derives: SHA-256 of the passphrase.
    pub fn from_passphrase(passphrase: &str) -> Self {
        use sha2::{Digest, Sha256};
        let mut k = [0u8; 32];
        k.copy_from_slice(&Sha256::digest(passphrase.as_bytes()));
        Self(k)
    }

    /// All zero (SETUP_SIGNING's "disable").
    pub fn is_zero(&self) -> bool {
        self.0.iter().all(|&b| b == 0)
    }

    /// Lower-case hex.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// The persisted key: PX4 v1.18's `mavlink-signing-key.bin` layout, 40 bytes: the key, then
/// the timestamp as a little-endian u64.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeyRecord {
    /// The key.
    pub key: SecretKey,
    /// The last timestamp used or seen, ticks.
    pub timestamp: u64,
}

/// A key file that cannot be read as a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a signing key file holds 40 bytes (key + timestamp), found {0}")]
pub struct BadKeyRecord(pub usize);

impl KeyRecord {
    /// The 40-byte file contents.
    pub fn to_bytes(&self) -> [u8; 40] {
        let mut b = [0u8; 40];
        b[..32].copy_from_slice(&self.key.0);
        b[32..].copy_from_slice(&self.timestamp.to_le_bytes());
        b
    }

    /// From the 40-byte file contents.
    pub fn from_bytes(b: &[u8]) -> Result<Self, BadKeyRecord> {
        if b.len() != 40 {
            return Err(BadKeyRecord(b.len()));
        }
        let mut key = [0u8; 32];
        key.copy_from_slice(&b[..32]);
        let mut ts = [0u8; 8];
        ts.copy_from_slice(&b[32..]);
        Ok(Self {
            key: SecretKey(key),
            timestamp: u64::from_le_bytes(ts),
        })
    }
}

/// Why an inbound frame was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// Unsigned (or MAVLink 1) and not on the allow-list.
    Unsigned,
    /// The signature does not match our key.
    BadSignature,
    /// The timestamp is not newer than the last one of its stream (a replay).
    Replayed,
    /// A new stream more than [`REPLAY_WINDOW`] behind our timestamp (an old recording),
    /// or not above the stored floor (a frame of an earlier run).
    TooOld,
    /// Not a complete frame.
    Malformed,
}

impl Reject {
    /// Short text for STATUSTEXT and logs.
    pub fn as_str(&self) -> &'static str {
        match self {
            Reject::Unsigned => "unsigned",
            Reject::BadSignature => "bad signature",
            Reject::Replayed => "replayed",
            Reject::TooOld => "too old",
            Reject::Malformed => "malformed",
        }
    }
}

/// What to do with an inbound frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Use it; `signed`: it carried a valid signature with our key.
    Accept {
        /// Verified signature.
        signed: bool,
    },
    /// Drop it.
    Reject(Reject),
}

/// A SETUP_SIGNING message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SetupSigning {
    /// Addressee system (0 = broadcast).
    pub target_system: u8,
    /// Addressee component (0 = broadcast).
    pub target_component: u8,
    /// The new key (all zero with a zero timestamp: disable).
    pub key: SecretKey,
    /// The initial timestamp, ticks.
    pub initial_timestamp: u64,
}

impl SetupSigning {
    /// From its MAVLink 2 payload (common.xml: initial_timestamp u64, target_system,
    /// target_component, secret_key[32]; trailing zeros may be trimmed).
    pub fn from_payload(p: &[u8]) -> Self {
        let at = |i: usize| p.get(i).copied().unwrap_or(0);
        let mut ts = [0u8; 8];
        for (k, b) in ts.iter_mut().enumerate() {
            *b = at(k);
        }
        let mut key = [0u8; 32];
        for (k, b) in key.iter_mut().enumerate() {
            *b = at(10 + k);
        }
        Self {
            target_system: at(8),
            target_component: at(9),
            key: SecretKey(key),
            initial_timestamp: u64::from_le_bytes(ts),
        }
    }

    /// Its payload (for clients and tests).
    pub fn to_payload(&self) -> [u8; 42] {
        let mut p = [0u8; 42];
        p[..8].copy_from_slice(&self.initial_timestamp.to_le_bytes());
        p[8] = self.target_system;
        p[9] = self.target_component;
        p[10..].copy_from_slice(&self.key.0);
        p
    }

    /// The all-zero "disable signing" request.
    pub fn disables(&self) -> bool {
        self.key.is_zero() && self.initial_timestamp == 0
    }
}

/// What an accepted SETUP_SIGNING changed (persist it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyChange {
    /// A new key (or the same key with a new timestamp).
    Set(KeyRecord),
    /// Signing is off; the stored key must be removed.
    Disabled,
}

/// Why a SETUP_SIGNING was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SetupRefused {
    /// The vehicle is armed.
    #[error("refused while armed")]
    Armed,
    /// A key is set and the request was not signed with it (on an untrusted link).
    #[error("refused: not signed")]
    NotSigned,
    /// Addressed to another system or component.
    #[error("addressed to another system")]
    NotForUs,
}

/// Counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SigningCounters {
    /// Signed frames accepted.
    pub accepted_signed: u64,
    /// Unsigned frames accepted (allow-list, or no key).
    pub accepted_unsigned: u64,
    /// Frames refused, by reason: unsigned, bad signature, replayed, too old, malformed.
    pub rejected_unsigned: u64,
    /// Bad signatures.
    pub rejected_bad_signature: u64,
    /// Replays (timestamp not newer than the stream's).
    pub rejected_replayed: u64,
    /// New streams older than the window.
    pub rejected_too_old: u64,
    /// Frames signed on the way out.
    pub signed_out: u64,
}

#[derive(Debug, Clone, Copy)]
struct Stream {
    link_id: u8,
    system: u8,
    component: u8,
    timestamp: u64,
    /// Order of last use (for forgetting the oldest).
    used: u64,
}

/// The signing state of the vehicle's ground-station links.
#[derive(Debug, Clone)]
pub struct SigningState {
    key: Option<SecretKey>,
    timestamp: u64,
    /// New streams must be above this (the timestamp stored by earlier runs).
    floor: u64,
    link_id: u8,
    streams: Vec<Stream>,
    uses: u64,
    counters: SigningCounters,
}

/// Header fields of a frame: (version 2?, flags, system, component, message id,
/// payload length, header length).
fn header(frame: &[u8]) -> Option<(bool, u8, u8, u8, u32, usize, usize)> {
    match *frame.first()? {
        STX_V2 if frame.len() >= 12 => {
            let len = usize::from(frame[1]);
            let id = u32::from_le_bytes([frame[7], frame[8], frame[9], 0]);
            Some((true, frame[2], frame[5], frame[6], id, len, 10))
        }
        STX_V1 if frame.len() >= 8 => {
            let len = usize::from(frame[1]);
            Some((false, 0, frame[3], frame[4], u32::from(frame[5]), len, 6))
        }
        _ => None,
    }
}

/// SHA-256/48 of key ‖ frame (header to CRC) ‖ link id ‖ timestamp, for a signed MAVLink 2
/// frame laid out in `frame` (its trailer's link id and timestamp already written).
fn signature_of(key: &SecretKey, frame: &[u8]) -> Option<[u8; 6]> {
    if frame.len() > mavlink::consts::MAX_FRAME_SIZE {
        return None;
    }
    let mut buf = [0u8; mavlink::consts::MAX_FRAME_SIZE];
    buf[..frame.len()].copy_from_slice(frame);
    let raw = MAVLinkV2MessageRaw::from_bytes_unparsed(buf);
    let mut sig = [0u8; 6];
    raw.calculate_signature(&key.0, &mut sig);
    Some(sig)
}

impl SigningState {
    /// Signing with `record` (None: off): its timestamp is the floor of every later frame;
    /// ours resumes at `now` or just past the floor, whichever is later. Our frames carry
    /// `link_id`.
    pub fn new(record: Option<KeyRecord>, now: u64, link_id: u8) -> Self {
        let floor = record.map_or(0, |r| r.timestamp);
        Self {
            key: record.map(|r| r.key),
            timestamp: now.max(floor.saturating_add(1)),
            floor,
            link_id,
            streams: Vec::with_capacity(MAX_STREAMS),
            uses: 0,
            counters: SigningCounters::default(),
        }
    }

    /// A key is set: inbound frames are checked, outbound ones signed.
    pub fn enabled(&self) -> bool {
        self.key.is_some()
    }

    /// The link id our frames carry.
    pub fn link_id(&self) -> u8 {
        self.link_id
    }

    /// Our timestamp, ticks.
    pub fn timestamp(&self) -> u64 {
        self.timestamp
    }

    /// What to persist at shutdown: the key and our exact timestamp (None: no key).
    pub fn record(&self) -> Option<KeyRecord> {
        self.key.map(|key| KeyRecord {
            key,
            timestamp: self.timestamp,
        })
    }

    /// What to persist while running: our timestamp `ahead` ticks ahead (twice the save
    /// period), a floor that covers what is accepted until the next save.
    pub fn record_ahead(&self, ahead: u64) -> Option<KeyRecord> {
        self.key.map(|key| KeyRecord {
            key,
            timestamp: self.timestamp.saturating_add(ahead),
        })
    }

    /// Counters so far.
    pub fn counters(&self) -> SigningCounters {
        self.counters
    }

    fn advance(&mut self, now: u64) {
        self.timestamp = self.timestamp.max(now);
    }

    /// Check one complete inbound frame at `now`.
    pub fn check(&mut self, frame: &[u8], now: u64) -> Verdict {
        self.advance(now);
        let Some((v2, flags, system, component, msg_id, len, hdr)) = header(frame) else {
            return self.reject(Reject::Malformed);
        };
        let signed = v2 && flags & IFLAG_SIGNED != 0;
        let Some(key) = self.key else {
            self.counters.accepted_unsigned += 1;
            return Verdict::Accept { signed: false };
        };
        if !signed {
            if UNSIGNED_ALLOWED.contains(&msg_id) {
                self.counters.accepted_unsigned += 1;
                return Verdict::Accept { signed: false };
            }
            return self.reject(Reject::Unsigned);
        }
        let end = hdr + len + 2;
        if frame.len() < end + SIGNATURE_LEN {
            return self.reject(Reject::Malformed);
        }
        let link_id = frame[end];
        let mut ts = [0u8; 8];
        ts[..6].copy_from_slice(&frame[end + 1..end + 7]);
        let ts = u64::from_le_bytes(ts);
        // Cheap checks first: a replay or an old recording is refused without hashing.
        let known = self
            .streams
            .iter()
            .position(|s| s.link_id == link_id && s.system == system && s.component == component);
        match known {
            Some(i) if ts <= self.streams[i].timestamp => return self.reject(Reject::Replayed),
            // A new stream: not from an earlier run (the floor), not an old recording.
            None if ts <= self.floor || ts.saturating_add(REPLAY_WINDOW) <= self.timestamp => {
                return self.reject(Reject::TooOld)
            }
            _ => {}
        }
        let sig = signature_of(&key, &frame[..end + SIGNATURE_LEN]);
        if sig.as_ref().map(|s| &s[..]) != Some(&frame[end + 7..end + SIGNATURE_LEN]) {
            return self.reject(Reject::BadSignature);
        }
        self.uses += 1;
        let stream = Stream {
            link_id,
            system,
            component,
            timestamp: ts,
            used: self.uses,
        };
        match known {
            Some(i) => self.streams[i] = stream,
            None if self.streams.len() < MAX_STREAMS => self.streams.push(stream),
            None => {
                if let Some(oldest) = self.streams.iter_mut().min_by_key(|s| s.used) {
                    *oldest = stream;
                }
            }
        }
        self.advance(ts);
        self.counters.accepted_signed += 1;
        Verdict::Accept { signed: true }
    }

    fn reject(&mut self, why: Reject) -> Verdict {
        let c = &mut self.counters;
        match why {
            Reject::Unsigned => c.rejected_unsigned += 1,
            Reject::BadSignature => c.rejected_bad_signature += 1,
            Reject::Replayed => c.rejected_replayed += 1,
            Reject::TooOld | Reject::Malformed => c.rejected_too_old += 1,
        }
        Verdict::Reject(why)
    }

    /// Sign the MAVLink 2 frame in `frame` (unsigned, complete) in place when a key is set:
    /// set the signed flag, recompute the CRC (the flag is covered by it), append link id,
    /// timestamp and signature. Our timestamp advances by one per frame (and follows `now`).
    pub fn sign(&mut self, frame: &mut Vec<u8>, now: u64) {
        let Some(key) = self.key else { return };
        let Some((true, flags, _, _, msg_id, len, hdr)) = header(frame) else {
            return;
        };
        let end = hdr + len + 2;
        if flags & IFLAG_SIGNED != 0 || frame.len() != end {
            return;
        }
        frame[2] |= IFLAG_SIGNED;
        let crc = mavlink::calculate_crc(&frame[1..hdr + len], MavMessage::extra_crc(msg_id));
        frame[hdr + len..end].copy_from_slice(&crc.to_le_bytes());
        self.timestamp = self.timestamp.saturating_add(1).max(now);
        frame.push(self.link_id);
        frame.extend_from_slice(&self.timestamp.to_le_bytes()[..6]);
        frame.extend_from_slice(&[0; 6]);
        if let Some(sig) = signature_of(&key, frame) {
            let n = frame.len();
            frame[n - 6..].copy_from_slice(&sig);
        }
        self.counters.signed_out += 1;
    }

    /// A SETUP_SIGNING from a frame whose [`Verdict`] was `Accept { signed }`, on a link
    /// that is `trusted` or not, while the vehicle is `armed` or not, for our
    /// `system`/`component`.
    pub fn setup(
        &mut self,
        req: &SetupSigning,
        signed: bool,
        trusted: bool,
        armed: bool,
        (system, component): (u8, u8),
    ) -> Result<KeyChange, SetupRefused> {
        let for_us = (req.target_system == 0 || req.target_system == system)
            && (req.target_component == 0 || req.target_component == component);
        if !for_us {
            return Err(SetupRefused::NotForUs);
        }
        if armed {
            return Err(SetupRefused::Armed);
        }
        if self.key.is_some() && !signed && !trusted {
            return Err(SetupRefused::NotSigned);
        }
        if req.disables() {
            self.key = None;
            self.streams.clear();
            return Ok(KeyChange::Disabled);
        }
        self.key = Some(req.key);
        self.streams.clear();
        self.timestamp = self.timestamp.max(req.initial_timestamp);
        Ok(KeyChange::Set(KeyRecord {
            key: req.key,
            timestamp: self.timestamp,
        }))
    }

    /// Use `record` from now on (a ground station's own signer, tests).
    pub fn provision(&mut self, record: KeyRecord) {
        self.key = Some(record.key);
        self.streams.clear();
        self.timestamp = self.timestamp.max(record.timestamp);
    }
}

/// Rate-limits the STATUSTEXT about refused frames: at most one per `period_s` of the link
/// clock, counting the refusals since the last one.
#[derive(Debug, Clone, Copy)]
pub struct RejectReport {
    period_s: f64,
    last_s: Option<f64>,
    pending: u64,
}

impl RejectReport {
    /// At most one report per `period_s`.
    pub fn new(period_s: f64) -> Self {
        Self {
            period_s,
            last_s: None,
            pending: 0,
        }
    }

    /// A frame (message `msg_id` from `system`/`component`) was refused at `now_s`: the
    /// text to send now, if one is due.
    pub fn on_reject(
        &mut self,
        now_s: f64,
        why: Reject,
        msg_id: u32,
        system: u8,
        component: u8,
    ) -> Option<String> {
        self.pending += 1;
        if self.last_s.is_some_and(|t| now_s - t < self.period_s) {
            return None;
        }
        self.last_s = Some(now_s);
        let n = core::mem::take(&mut self.pending);
        // ≤ 50 characters (STATUSTEXT): "Signing refused 100: bad signature msg 76 255/190".
        Some(format!(
            "Signing refused {n}: {} msg {msg_id} {system}/{component}",
            why.as_str()
        ))
    }
}

/// The message id and sender of a frame (for reports).
pub fn frame_ids(frame: &[u8]) -> Option<(u32, u8, u8)> {
    header(frame).map(|(_, _, s, c, id, _, _)| (id, s, c))
}
