//! # The UDP peer table with per-peer budgets (pure)
//!
//! Inputs: every datagram's (socket index, source address, length) and the wall-clock
//! time in s (any origin; the shell passes a monotonic clock: peers live in wall time);
//! every broadcast frame's length. Outputs: the link id of an admitted peer (or why it was
//! refused), and which peers a broadcast frame goes to.
//!
//! Why: UDP source addresses can be spoofed, and a vehicle that streams its telemetry to
//! every address that ever sent it a datagram is an amplifier (issue 12: 300 spoofed ports,
//! one 21-byte HEARTBEAT each, got ~900× the bytes back). Rules, so that a peer gets
//! telemetry in proportion to what it sent, and no more:
//! - **Budget**: each peer has a byte credit for broadcast traffic (telemetry, HEARTBEAT,
//!   STATUSTEXT); every datagram it sends adds `ratio × its length`, every broadcast frame
//!   sent to it costs its length; the credit is capped at [`PeerLimits::max_credit`]. A peer
//!   without enough credit for a frame does not get it. Replies addressed to the peer (an
//!   answer to its own request: COMMAND_ACK, PARAM_VALUE, MISSION_*) are not budgeted:
//!   they are what it asked for, one answer per request (with signing on, unsigned requests
//!   are not answered at all).
//! - **Probation**: a new peer's ratio is 1 (it gets at most the bytes it sent: one
//!   HEARTBEAT for a HEARTBEAT) until it has talked over at least
//!   [`PeerLimits::confirm_after_s`] — a ground station heartbeats at 1 Hz — then
//!   [`PeerLimits::ratio`] (512: a 21-byte heartbeat per second earns ~10 kB/s, over three
//!   times the default telemetry). A spoofer must keep sending from every address for as
//!   long as it wants the telemetry, which a real client does anyway.
//! - **Limits**: at most [`PeerLimits::max_peers`] peers. A newcomer to a full table
//!   replaces a peer on probation or one silent for [`PeerLimits::evictable_after_s`], the
//!   longest silent first; otherwise it is refused — a flood of new addresses cannot push
//!   out a ground station that keeps talking. Peers on probation are forgotten after
//!   [`PeerLimits::probation_timeout_s`] of silence, others after
//!   [`PeerLimits::timeout_s`]. Each peer may send at most [`PeerLimits::max_rate_hz`]
//!   datagrams per second (burst [`PeerLimits::max_burst`]); more are dropped before they
//!   are decoded.
//!
//! The configured default remotes (14550, 14540) are not peers: the operator chose them,
//! they always get the broadcast stream. TCP connections are not budgeted (a TCP peer
//! completed a handshake, its address is real).

use serde::{Deserialize, Serialize};
use std::net::SocketAddr;

/// Limits of the peer table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PeerLimits {
    /// Most UDP peers at once (all endpoints). Default 32.
    pub max_peers: usize,
    /// Broadcast bytes earned per byte received once confirmed. Default 512.
    pub ratio: f64,
    /// Broadcast bytes earned per byte received on probation. Default 1.
    pub probation_ratio: f64,
    /// Credit cap, bytes. Default 16384 (~5 s of the default telemetry).
    pub max_credit: f64,
    /// A peer is confirmed once its datagrams span this long, s. Default 0.5.
    pub confirm_after_s: f64,
    /// A peer on probation silent this long is forgotten, s. Default 3.
    pub probation_timeout_s: f64,
    /// A confirmed peer silent this long is forgotten, s. Default 10.
    pub timeout_s: f64,
    /// A peer silent this long may be replaced by a newcomer when the table is full, s.
    /// Default 3.
    pub evictable_after_s: f64,
    /// Datagrams per second a peer may send (sustained). Default 1000.
    pub max_rate_hz: f64,
    /// Datagrams a peer may send in a burst. Default 2000.
    pub max_burst: f64,
}

impl Default for PeerLimits {
    fn default() -> Self {
        Self {
            max_peers: 32,
            ratio: 512.0,
            probation_ratio: 1.0,
            max_credit: 16384.0,
            confirm_after_s: 0.5,
            probation_timeout_s: 3.0,
            timeout_s: 10.0,
            evictable_after_s: 3.0,
            max_rate_hz: 1000.0,
            max_burst: 2000.0,
        }
    }
}

/// One UDP peer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peer {
    /// Link id (never 0; also used for TCP connections, from the same counter).
    pub link: u16,
    /// Index of the UDP endpoint it talks to.
    pub socket: usize,
    /// Its address.
    pub addr: SocketAddr,
    first_seen_s: f64,
    last_seen_s: f64,
    credit: f64,
    tokens: f64,
    refilled_s: f64,
    confirmed: bool,
}

impl Peer {
    /// True once it has talked for long enough to earn the full ratio.
    pub fn confirmed(&self) -> bool {
        self.confirmed
    }

    /// Broadcast bytes it may still receive.
    pub fn credit(&self) -> f64 {
        self.credit
    }
}

/// Why a datagram was not admitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// The peer exceeds its datagram rate.
    RateLimited,
    /// The table is full of peers that keep talking.
    TableFull,
}

/// Counters of the table.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PeerCounters {
    /// Datagrams dropped for exceeding a peer's rate.
    pub rate_limited: u64,
    /// Datagrams from newcomers refused because the table was full.
    pub refused: u64,
    /// Peers replaced by newcomers.
    pub evicted: u64,
    /// Broadcast frames not sent to a peer for lack of credit.
    pub over_budget: u64,
}

/// The peer table.
#[derive(Debug, Clone)]
pub struct PeerTable {
    limits: PeerLimits,
    peers: Vec<Peer>,
    counters: PeerCounters,
}

impl PeerTable {
    /// An empty table.
    pub fn new(limits: PeerLimits) -> Self {
        Self {
            limits,
            peers: Vec::with_capacity(limits.max_peers),
            counters: PeerCounters::default(),
        }
    }

    /// The peers.
    pub fn peers(&self) -> &[Peer] {
        &self.peers
    }

    /// Counters so far.
    pub fn counters(&self) -> PeerCounters {
        self.counters
    }

    /// The peer with link id `link`.
    pub fn by_link(&self, link: u16) -> Option<&Peer> {
        self.peers.iter().find(|p| p.link == link)
    }

    fn find(&mut self, socket: usize, addr: SocketAddr) -> Option<&mut Peer> {
        self.peers
            .iter_mut()
            .find(|p| p.socket == socket && p.addr == addr)
    }

    /// Before decoding: may this datagram from `addr` on `socket` be processed? Known
    /// peers spend one token of their rate (refill at `max_rate_hz`, up to `max_burst`).
    pub fn rate_check(
        &mut self,
        socket: usize,
        addr: SocketAddr,
        now_s: f64,
    ) -> Result<(), Refused> {
        let limits = self.limits;
        let Some(p) = self.find(socket, addr) else {
            return Ok(());
        };
        let dt = (now_s - p.refilled_s).max(0.0);
        p.refilled_s = p.refilled_s.max(now_s);
        p.tokens = (p.tokens + dt * limits.max_rate_hz).min(limits.max_burst);
        if p.tokens < 1.0 {
            self.counters.rate_limited += 1;
            return Err(Refused::RateLimited);
        }
        p.tokens -= 1.0;
        Ok(())
    }

    /// A datagram of `len` bytes holding at least one valid frame came from `addr` on
    /// `socket` at `now_s`: its peer's link id (a newcomer is added, see the module docs),
    /// or why not. `new_link` draws a link id for a newcomer.
    pub fn on_datagram(
        &mut self,
        socket: usize,
        addr: SocketAddr,
        len: usize,
        now_s: f64,
        new_link: impl FnOnce() -> u16,
    ) -> Result<u16, Refused> {
        let limits = self.limits;
        if let Some(p) = self.find(socket, addr) {
            p.last_seen_s = p.last_seen_s.max(now_s);
            if !p.confirmed && p.last_seen_s - p.first_seen_s >= limits.confirm_after_s {
                p.confirmed = true;
            }
            let ratio = if p.confirmed {
                limits.ratio
            } else {
                limits.probation_ratio
            };
            p.credit = (p.credit + ratio * len as f64).min(limits.max_credit);
            return Ok(p.link);
        }
        self.expire(now_s);
        if self.peers.len() >= limits.max_peers.max(1) {
            let evictable = self
                .peers
                .iter()
                .enumerate()
                .filter(|(_, p)| !p.confirmed || now_s - p.last_seen_s >= limits.evictable_after_s)
                .min_by(|a, b| a.1.last_seen_s.total_cmp(&b.1.last_seen_s))
                .map(|(i, _)| i);
            match evictable {
                Some(i) => {
                    self.peers.swap_remove(i);
                    self.counters.evicted += 1;
                }
                None => {
                    self.counters.refused += 1;
                    return Err(Refused::TableFull);
                }
            }
        }
        let link = new_link();
        self.peers.push(Peer {
            link,
            socket,
            addr,
            first_seen_s: now_s,
            last_seen_s: now_s,
            credit: (limits.probation_ratio * len as f64).min(limits.max_credit),
            tokens: limits.max_burst - 1.0,
            refilled_s: now_s,
            confirmed: false,
        });
        Ok(link)
    }

    /// Forget peers that have been silent too long.
    pub fn expire(&mut self, now_s: f64) {
        let l = self.limits;
        self.peers.retain(|p| {
            let silent = now_s - p.last_seen_s;
            let timeout = if p.confirmed {
                l.timeout_s
            } else {
                l.probation_timeout_s
            };
            silent <= timeout
        });
    }

    /// A broadcast frame of `len` bytes: call `send(socket, addr)` for every peer with
    /// the credit for it (which is spent), except those `skip` names (e.g. a peer that is
    /// also a configured default remote, which gets the frame anyway).
    pub fn broadcast(
        &mut self,
        len: usize,
        now_s: f64,
        skip: impl Fn(usize, SocketAddr) -> bool,
        mut send: impl FnMut(usize, SocketAddr),
    ) {
        self.expire(now_s);
        let cost = len as f64;
        for p in &mut self.peers {
            if skip(p.socket, p.addr) {
                continue;
            }
            if p.credit >= cost {
                p.credit -= cost;
                send(p.socket, p.addr);
            } else {
                self.counters.over_budget += 1;
            }
        }
    }
}
