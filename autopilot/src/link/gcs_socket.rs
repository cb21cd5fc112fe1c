//! # GCS sockets (tokio): UDP to 14550 / 14540 with a peer table, and a TCP server on 5760
//!
//! Inputs: datagrams and TCP bytes from ground stations and scripts; typed messages to
//! send with a [`Destination`]. Outputs: [`InboundFrame`]s (from [`GcsLink::recv`] /
//! [`GcsLink::try_recv`]), each tagged with the link id of the peer or connection it came
//! from, so replies go back the same way.
//!
//! Why not rust-mavlink's `udpin`: it answers only the last sender, and its async `send`
//! silently sends nothing before the first packet arrives (DESIGN.md). Like PX4's mavlink
//! module, each UDP endpoint here
//! - sends to its default remote from the start (127.0.0.1:14550 for ground stations —
//!   QGroundControl waits for the vehicle to speak first — and 127.0.0.1:14540 for MAVSDK /
//!   offboard), and
//! - answers every peer that talks to it: a peer table ([`super::gcs_peers`]: address →
//!   link id, per-peer byte budgets and datagram rates, a cap on peers, silent ones
//!   forgotten; wall clock: this is a network concern, not simulation) holds several peers
//!   at once. Broadcasts go to the default remote and to every peer with the budget for
//!   them (once, if a peer is also the default remote); replies go to the one peer.
//!
//! MAVLink 2 signing ([`super::signing`], when [`GcsLink::start_signed`] was given a
//! [`LinkSigning`]): every decoded frame is checked with the frame's bytes before it is
//! queued (refused ones are dropped, counted, and reported by a STATUSTEXT at most every
//! [`REJECT_REPORT_PERIOD_S`]); SETUP_SIGNING is handled here and never queued; every frame
//! sent is signed once a key is set. A datagram none of whose frames is accepted does not
//! make its sender a peer.
//!
//! The TCP server (127.0.0.1:5760, for MAVProxy and pymavlink `tcp:`) gives every
//! connection its own link id and its own [`FrameStream`], so a MAVLink frame split across
//! TCP reads is reassembled. Every address and port is configurable; port 0 binds an
//! ephemeral port (tests). Sending never blocks: UDP uses `try_send_to`, TCP queues to a
//! per-connection writer task (a connection that cannot keep up loses messages, counted).

use std::io;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use tokio::net::{TcpListener, UdpSocket};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::gcs_codec::{DecodeError, DecodedFrame, FrameStream, GcsCodec};
use super::gcs_peers::{PeerCounters, PeerLimits, PeerTable};
use super::signing::{
    frame_ids, KeyChange, KeyRecord, Reject, RejectReport, SetupSigning, SigningCounters,
    SigningState, Verdict, SETUP_SIGNING_ID,
};
use super::signing_store;
use crate::commander::status::{severity, StatusText};
use crate::gcs::messages::{Destination, GcsInbound, GcsOutbound, InboundFrame};

/// One UDP endpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct UdpEndpoint {
    /// Local address to bind.
    pub bind: SocketAddr,
    /// Where to send before (and besides) any peer talks to us.
    pub default_remote: Option<SocketAddr>,
}

/// Socket configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GcsLinkConfig {
    /// UDP endpoints. Default: bind 127.0.0.1:18570 → 127.0.0.1:14550 (ground stations)
    /// and bind 127.0.0.1:14580 → 127.0.0.1:14540 (MAVSDK / offboard), PX4's SITL ports.
    pub udp: Vec<UdpEndpoint>,
    /// TCP server address (None = no server). Default 127.0.0.1:5760.
    pub tcp_listen: Option<SocketAddr>,
    /// Drop a UDP peer silent for this long, s (wall clock). Default 10.
    pub peer_timeout_s: f64,
    /// Budgets and limits of the UDP peer table (`peer_timeout_s` overrides its
    /// `timeout_s`).
    pub peers: PeerLimits,
    /// Most TCP connections at once. Default 16.
    pub max_tcp: usize,
    /// Inbound queue length, messages. Default 1024.
    pub inbound_capacity: usize,
}

fn addr(s: &str) -> SocketAddr {
    // Literal addresses below; parsing cannot fail.
    s.parse()
        .unwrap_or_else(|_| SocketAddr::from(([127, 0, 0, 1], 0)))
}

impl Default for GcsLinkConfig {
    fn default() -> Self {
        Self {
            udp: vec![
                UdpEndpoint {
                    bind: addr("127.0.0.1:18570"),
                    default_remote: Some(addr("127.0.0.1:14550")),
                },
                UdpEndpoint {
                    bind: addr("127.0.0.1:14580"),
                    default_remote: Some(addr("127.0.0.1:14540")),
                },
            ],
            tcp_listen: Some(addr("127.0.0.1:5760")),
            peer_timeout_s: 10.0,
            peers: PeerLimits::default(),
            max_tcp: 16,
            inbound_capacity: 1024,
        }
    }
}

#[derive(Debug)]
struct TcpConn {
    link: u16,
    /// Broadcast telemetry: dropped when a slow reader lets this fill.
    tx: mpsc::Sender<Vec<u8>>,
    /// Replies addressed to this connection and broadcast one-shot events
    /// ([`GcsOutbound::is_event`]), written before any telemetry frame: a reader
    /// that lags behind the telemetry still gets its answers (the soak's TCP clients once
    /// lost COMMAND_ACKs and PARAM_VALUEs queued behind 256 telemetry frames).
    replies: mpsc::Sender<Vec<u8>>,
}

/// Frames queued per TCP connection: broadcast, and replies.
const TCP_BROADCAST_QUEUE: usize = 256;
const TCP_REPLY_QUEUE: usize = 1024;

#[derive(Debug)]
struct Tables {
    udp: PeerTable,
    tcp: Vec<TcpConn>,
    next_link: u16,
}

impl Tables {
    fn new_link(next_link: &mut u16) -> u16 {
        *next_link = next_link.wrapping_add(1).max(1);
        *next_link
    }
}

/// Refused frames are reported at most this often, s.
pub const REJECT_REPORT_PERIOD_S: f64 = 5.0;

/// Signing on the link: the state, and what the link needs from the vehicle.
pub struct LinkSigning {
    /// The state (key, timestamps).
    pub state: SigningState,
    /// TCP connections are trusted: an unsigned SETUP_SIGNING is accepted there even once
    /// a key is set (like ArduPilot's USB port).
    pub trusted_tcp: bool,
    /// The vehicle is armed (SETUP_SIGNING is refused then).
    pub armed: Arc<std::sync::atomic::AtomicBool>,
    /// Persist a key change (`None`: signing disabled, remove the key).
    pub on_key_change: Box<dyn Fn(Option<KeyRecord>) + Send + Sync>,
}

impl std::fmt::Debug for LinkSigning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinkSigning")
            .field("state", &self.state)
            .field("trusted_tcp", &self.trusted_tcp)
            .finish_non_exhaustive()
    }
}

#[derive(Debug)]
struct Signing {
    link: LinkSigning,
    report: RejectReport,
    /// STATUSTEXTs to send (reports, SETUP_SIGNING results).
    texts: Vec<StatusText>,
    system: u8,
    component: u8,
}

#[derive(Debug, Default)]
struct Counters {
    decode_errors: AtomicU64,
    tcp_dropped: AtomicU64,
    udp_send_errors: AtomicU64,
}

#[derive(Debug)]
struct Shared {
    sockets: Vec<(Arc<UdpSocket>, Option<SocketAddr>)>,
    tables: Mutex<Tables>,
    counters: Counters,
    max_tcp: usize,
    /// Origin of the wall clock given to the peer table.
    origin: Instant,
    signing: Option<Mutex<Signing>>,
}

impl Shared {
    fn tables(&self) -> MutexGuard<'_, Tables> {
        // A panicking holder cannot leave the tables inconsistent: recover them.
        self.tables.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn now_s(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }

    fn signing(&self) -> Option<MutexGuard<'_, Signing>> {
        self.signing
            .as_ref()
            .map(|m| m.lock().unwrap_or_else(|e| e.into_inner()))
    }

    /// Signing's verdict on one decoded frame (`raw` its bytes) from a `trusted` link:
    /// the frame to queue, or `None` (refused, or a SETUP_SIGNING handled here).
    fn admit(&self, raw: &[u8], f: &DecodedFrame, trusted: bool) -> Option<DecodedFrame> {
        let Some(mut sg) = self.signing() else {
            return Some(*f);
        };
        let now = signing_store::now_ticks();
        let verdict = sg.link.state.check(raw, now);
        let setup =
            matches!(f.msg, GcsInbound::Other { message_id } if message_id == SETUP_SIGNING_ID);
        if setup {
            let signed = match verdict {
                Verdict::Accept { signed } => signed,
                Verdict::Reject(Reject::Unsigned) if trusted => false,
                Verdict::Reject(why) => {
                    self.report_reject(&mut sg, raw, why);
                    return None;
                }
            };
            let hdr = if raw.first() == Some(&0xFD) { 10 } else { 6 };
            let len = usize::from(raw.get(1).copied().unwrap_or(0));
            let payload = raw.get(hdr..hdr + len).unwrap_or(&[]);
            let req = SetupSigning::from_payload(payload);
            let armed = sg.link.armed.load(Ordering::Relaxed);
            let ids = (sg.system, sg.component);
            let result = sg.link.state.setup(&req, signed, trusted, armed, ids);
            let text = match result {
                Ok(KeyChange::Set(rec)) => {
                    (sg.link.on_key_change)(Some(rec));
                    StatusText::new(severity::NOTICE, "Signing: key set, signing on")
                }
                Ok(KeyChange::Disabled) => {
                    (sg.link.on_key_change)(None);
                    StatusText::new(severity::NOTICE, "Signing: disabled")
                }
                Err(super::signing::SetupRefused::NotForUs) => return None,
                Err(e) => StatusText::fmt(
                    severity::WARNING,
                    format_args!("Signing: SETUP_SIGNING {e}"),
                ),
            };
            tracing::info!(
                "SETUP_SIGNING from {}/{}: {}",
                f.system,
                f.component,
                text.as_str()
            );
            sg.texts.push(text);
            return None;
        }
        match verdict {
            Verdict::Accept { .. } => Some(*f),
            Verdict::Reject(why) => {
                self.report_reject(&mut sg, raw, why);
                None
            }
        }
    }

    fn report_reject(&self, sg: &mut Signing, raw: &[u8], why: Reject) {
        let (id, s, c) = frame_ids(raw).unwrap_or((0, 0, 0));
        tracing::debug!("signing: refused msg {id} from {s}/{c}: {}", why.as_str());
        if let Some(t) = sg.report.on_reject(self.now_s(), why, id, s, c) {
            tracing::warn!("{t}");
            sg.texts.push(StatusText::new(severity::WARNING, &t));
        }
    }

    fn is_default_remote(&self, socket: usize, addr: SocketAddr) -> bool {
        self.sockets
            .get(socket)
            .is_some_and(|(_, r)| *r == Some(addr))
    }
}

/// The link's counters, readable from any thread.
#[derive(Debug, Clone)]
pub struct GcsLinkStats {
    shared: Arc<Shared>,
}

impl GcsLinkStats {
    /// Number of live UDP peers plus TCP connections.
    pub fn peer_count(&self) -> usize {
        let t = self.shared.tables();
        t.udp.peers().len() + t.tcp.len()
    }

    /// Malformed frames received so far (all links).
    pub fn decode_errors(&self) -> u64 {
        self.shared.counters.decode_errors.load(Ordering::Relaxed)
    }

    /// Messages dropped because a TCP client could not keep up.
    pub fn tcp_dropped(&self) -> u64 {
        self.shared.counters.tcp_dropped.load(Ordering::Relaxed)
    }

    /// The UDP peer table's counters (rate-limited, refused, evicted, over budget).
    pub fn peer_counters(&self) -> PeerCounters {
        self.shared.tables().udp.counters()
    }

    /// Signing's counters (None: no signing on this link).
    pub fn signing_counters(&self) -> Option<SigningCounters> {
        self.shared.signing().map(|s| s.link.state.counters())
    }

    /// A key is set (frames are checked and signed).
    pub fn signing_enabled(&self) -> bool {
        self.shared
            .signing()
            .is_some_and(|s| s.link.state.enabled())
    }
}

/// The running GCS link: sockets, peer table, reader tasks.
#[derive(Debug)]
pub struct GcsLink {
    shared: Arc<Shared>,
    rx: mpsc::Receiver<InboundFrame>,
    codec: GcsCodec,
    tasks: Vec<JoinHandle<()>>,
    udp_addrs: Vec<SocketAddr>,
    tcp_addr: Option<SocketAddr>,
    scratch: Vec<(usize, SocketAddr)>,
    signed: Vec<u8>,
}

fn count_error(shared: &Shared, r: &Result<DecodedFrame, DecodeError>) {
    if matches!(
        r,
        Err(DecodeError::BadCrc { .. }
            | DecodeError::BadPayload { .. }
            | DecodeError::IncompatFlags(_))
    ) {
        shared
            .counters
            .decode_errors
            .fetch_add(1, Ordering::Relaxed);
    }
}

impl GcsLink {
    /// Bind every socket and start the reader tasks (needs a tokio runtime). No signing.
    pub async fn start(cfg: &GcsLinkConfig, system_id: u8, component_id: u8) -> io::Result<Self> {
        Self::start_signed(cfg, system_id, component_id, None).await
    }

    /// As [`Self::start`], with MAVLink 2 signing (see the module docs).
    pub async fn start_signed(
        cfg: &GcsLinkConfig,
        system_id: u8,
        component_id: u8,
        signing: Option<LinkSigning>,
    ) -> io::Result<Self> {
        let mut sockets = Vec::with_capacity(cfg.udp.len());
        let mut udp_addrs = Vec::with_capacity(cfg.udp.len());
        for ep in &cfg.udp {
            let s = UdpSocket::bind(ep.bind).await?;
            udp_addrs.push(s.local_addr()?);
            sockets.push((Arc::new(s), ep.default_remote));
        }
        let listener = match cfg.tcp_listen {
            Some(a) => Some(TcpListener::bind(a).await?),
            None => None,
        };
        let tcp_addr = match &listener {
            Some(l) => Some(l.local_addr()?),
            None => None,
        };
        let mut limits = cfg.peers;
        if cfg.peer_timeout_s.is_finite() && cfg.peer_timeout_s > 0.0 {
            limits.timeout_s = cfg.peer_timeout_s;
            limits.probation_timeout_s = limits.probation_timeout_s.min(cfg.peer_timeout_s);
        }
        let shared = Arc::new(Shared {
            sockets,
            tables: Mutex::new(Tables {
                udp: PeerTable::new(limits),
                tcp: Vec::new(),
                next_link: 0,
            }),
            counters: Counters::default(),
            max_tcp: cfg.max_tcp.max(1),
            origin: Instant::now(),
            signing: signing.map(|link| {
                Mutex::new(Signing {
                    link,
                    report: RejectReport::new(REJECT_REPORT_PERIOD_S),
                    texts: Vec::new(),
                    system: system_id,
                    component: component_id,
                })
            }),
        });
        let (tx, rx) = mpsc::channel(cfg.inbound_capacity.max(16));
        let mut tasks = Vec::new();
        for i in 0..shared.sockets.len() {
            tasks.push(tokio::spawn(udp_reader(shared.clone(), i, tx.clone())));
        }
        if let Some(l) = listener {
            tasks.push(tokio::spawn(tcp_acceptor(shared.clone(), l, tx.clone())));
        }
        Ok(Self {
            shared,
            rx,
            codec: GcsCodec::new(system_id, component_id),
            tasks,
            udp_addrs,
            tcp_addr,
            scratch: Vec::with_capacity(16),
            signed: Vec::with_capacity(super::gcs_codec::MAX_FRAME_LEN),
        })
    }

    /// Local addresses of the UDP endpoints (in configuration order).
    pub fn udp_addrs(&self) -> &[SocketAddr] {
        &self.udp_addrs
    }

    /// Local address of the TCP server.
    pub fn tcp_addr(&self) -> Option<SocketAddr> {
        self.tcp_addr
    }

    /// Number of live UDP peers plus TCP connections.
    pub fn peer_count(&self) -> usize {
        self.stats().peer_count()
    }

    /// Malformed frames received so far (all links).
    pub fn decode_errors(&self) -> u64 {
        self.shared.counters.decode_errors.load(Ordering::Relaxed)
    }

    /// Messages dropped because a TCP client could not keep up.
    pub fn tcp_dropped(&self) -> u64 {
        self.shared.counters.tcp_dropped.load(Ordering::Relaxed)
    }

    /// A handle on the counters, for another thread.
    pub fn stats(&self) -> GcsLinkStats {
        GcsLinkStats {
            shared: self.shared.clone(),
        }
    }

    /// Hand the inbound queue to another thread (the control loop); [`Self::recv`] and
    /// [`Self::try_recv`] then see nothing.
    pub fn take_inbound(&mut self) -> mpsc::Receiver<InboundFrame> {
        let (_, closed) = mpsc::channel(1);
        std::mem::replace(&mut self.rx, closed)
    }

    /// Wait for the next inbound message (`None` when every reader has stopped).
    pub async fn recv(&mut self) -> Option<InboundFrame> {
        self.rx.recv().await
    }

    /// The next inbound message if one is waiting.
    pub fn try_recv(&mut self) -> Option<InboundFrame> {
        self.rx.try_recv().ok()
    }

    /// Signing's counters (None: no signing on this link).
    pub fn signing_counters(&self) -> Option<SigningCounters> {
        self.shared.signing().map(|s| s.link.state.counters())
    }

    /// The key record to persist at shutdown (None: no signing, or no key).
    pub fn signing_record(&self) -> Option<KeyRecord> {
        self.shared.signing().and_then(|s| s.link.state.record())
    }

    /// The key record to persist while running, its timestamp `ahead` ticks ahead.
    pub fn signing_record_ahead(&self, ahead: u64) -> Option<KeyRecord> {
        self.shared
            .signing()
            .and_then(|s| s.link.state.record_ahead(ahead))
    }

    /// Send the STATUSTEXTs signing queued (refusal reports, SETUP_SIGNING results).
    pub fn send_signing_texts(&mut self) {
        let texts = match self.shared.signing() {
            Some(mut s) if !s.texts.is_empty() => std::mem::take(&mut s.texts),
            _ => return,
        };
        for t in texts {
            self.send(Destination::All, &GcsOutbound::StatusText(t));
        }
    }

    /// Encode `msg` once (signed, once a key is set) and send it to `dest`. Never blocks.
    pub fn send(&mut self, dest: Destination, msg: &GcsOutbound) {
        let encoded = self.codec.encode(msg);
        let bytes: &[u8] = match self.shared.signing() {
            Some(mut sg) if sg.link.state.enabled() => {
                self.signed.clear();
                self.signed.extend_from_slice(encoded);
                sg.link
                    .state
                    .sign(&mut self.signed, signing_store::now_ticks());
                &self.signed
            }
            _ => encoded,
        };
        let shared = &self.shared;
        let now_s = shared.now_s();
        let targets = &mut self.scratch;
        targets.clear();
        let mut tcp_fail = 0u64;
        {
            let mut t = shared.tables();
            t.tcp.retain(|c| !c.tx.is_closed());
            match dest {
                Destination::All => {
                    for (i, (_, remote)) in shared.sockets.iter().enumerate() {
                        if let Some(r) = remote {
                            targets.push((i, *r));
                        }
                    }
                    t.udp.broadcast(
                        bytes.len(),
                        now_s,
                        |i, a| shared.is_default_remote(i, a),
                        |i, a| targets.push((i, a)),
                    );
                    // One-shot events (a PARAM_VALUE echo, MISSION_ITEM_REACHED, STATUSTEXT)
                    // share the replies' queue: a reader slow on telemetry loses samples,
                    // not the answer it waits for.
                    let event = msg.is_event();
                    for c in &t.tcp {
                        let queue = if event { &c.replies } else { &c.tx };
                        if queue.try_send(bytes.to_vec()).is_err() {
                            tcp_fail += 1;
                        }
                    }
                }
                Destination::Peer(peer) => {
                    t.udp.expire(now_s);
                    if let Some(p) = t.udp.by_link(peer.link) {
                        targets.push((p.socket, p.addr));
                    } else if let Some(c) = t.tcp.iter().find(|c| c.link == peer.link) {
                        if c.replies.try_send(bytes.to_vec()).is_err() {
                            tcp_fail += 1;
                        }
                    }
                }
            }
        }
        shared
            .counters
            .tcp_dropped
            .fetch_add(tcp_fail, Ordering::Relaxed);
        for &(i, a) in targets.iter() {
            if shared.sockets[i].0.try_send_to(bytes, a).is_err() {
                shared
                    .counters
                    .udp_send_errors
                    .fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

impl Drop for GcsLink {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

async fn udp_reader(shared: Arc<Shared>, index: usize, tx: mpsc::Sender<InboundFrame>) {
    let socket = shared.sockets[index].0.clone();
    let mut codec = GcsCodec::new(0, 0);
    let mut buf = vec![0u8; 65536];
    let mut frames: Vec<DecodedFrame> = Vec::with_capacity(8);
    loop {
        let (n, from) = match socket.recv_from(&mut buf).await {
            Ok(v) => v,
            // ICMP errors from earlier sends surface here on some systems: keep going,
            // without spinning if the error persists.
            Err(_) => {
                tokio::time::sleep(Duration::from_millis(1)).await;
                continue;
            }
        };
        // A known peer over its datagram rate is dropped before decoding.
        if shared
            .tables()
            .udp
            .rate_check(index, from, shared.now_s())
            .is_err()
        {
            continue;
        }
        frames.clear();
        codec.decode_datagram_raw(&buf[..n], |raw, r| {
            count_error(&shared, &r);
            if let Ok(f) = r {
                if let Some(f) = shared.admit(raw, &f, false) {
                    frames.push(f);
                }
            }
        });
        if frames.is_empty() {
            continue;
        }
        let admitted = {
            let mut t = shared.tables();
            let Tables { udp, next_link, .. } = &mut *t;
            udp.on_datagram(index, from, n, shared.now_s(), || {
                Tables::new_link(next_link)
            })
        };
        let Ok(link) = admitted else { continue };
        for f in &frames {
            if tx.send(f.on_link(link)).await.is_err() {
                return;
            }
        }
    }
}

async fn tcp_acceptor(shared: Arc<Shared>, listener: TcpListener, tx: mpsc::Sender<InboundFrame>) {
    loop {
        let Ok((stream, _)) = listener.accept().await else {
            // E.g. out of file descriptors: back off instead of spinning.
            tokio::time::sleep(Duration::from_millis(10)).await;
            continue;
        };
        let _ = stream.set_nodelay(true);
        let (rd, wr) = stream.into_split();
        let (wtx, mut wrx) = mpsc::channel::<Vec<u8>>(TCP_BROADCAST_QUEUE);
        let (rtx, mut rrx) = mpsc::channel::<Vec<u8>>(TCP_REPLY_QUEUE);
        let link = {
            let mut t = shared.tables();
            t.tcp.retain(|c| !c.tx.is_closed());
            if t.tcp.len() >= shared.max_tcp {
                // Dropping the stream closes the connection.
                continue;
            }
            let Tables { tcp, next_link, .. } = &mut *t;
            let link = Tables::new_link(next_link);
            tcp.push(TcpConn {
                link,
                tx: wtx,
                replies: rtx,
            });
            link
        };
        tokio::spawn(async move {
            // write_all by hand: the workspace's tokio has no `io-util`.
            'conn: loop {
                // Replies first (biased), then broadcast frames.
                let b = tokio::select! {
                    biased;
                    Some(b) = rrx.recv() => b,
                    Some(b) = wrx.recv() => b,
                    else => break 'conn,
                };
                let mut off = 0;
                while off < b.len() {
                    if wr.writable().await.is_err() {
                        break 'conn;
                    }
                    match wr.try_write(&b[off..]) {
                        Ok(n) => off += n,
                        Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                        Err(_) => break 'conn,
                    }
                }
            }
        });
        let shared2 = shared.clone();
        let tx2 = tx.clone();
        tokio::spawn(async move {
            let mut stream = FrameStream::new();
            let mut buf = vec![0u8; 4096];
            let mut raw = Vec::with_capacity(super::gcs_codec::MAX_FRAME_LEN);
            let trusted = shared2.signing().is_some_and(|s| s.link.trusted_tcp);
            loop {
                if rd.readable().await.is_err() {
                    break;
                }
                let n = match rd.try_read(&mut buf) {
                    Ok(0) => break,
                    Ok(n) => n,
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => continue,
                    Err(_) => break,
                };
                stream.push(&buf[..n]);
                while let Some(r) = stream.next_frame_raw(&mut raw) {
                    count_error(&shared2, &r);
                    let Ok(f) = r else { continue };
                    let Some(f) = shared2.admit(&raw, &f, trusted) else {
                        continue;
                    };
                    if tx2.send(f.on_link(link)).await.is_err() {
                        return;
                    }
                }
            }
            shared2.tables().tcp.retain(|c| c.link != link);
        });
    }
}
