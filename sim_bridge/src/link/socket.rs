//! # UDP shell of the simulator's HIL link (blocking `std::net`, no async runtime)
//!
//! Owns the UDP socket bound on `--bind` (default 127.0.0.1:4560) and the autopilot's address,
//! bound by [`PeerBinding`]: learned from the first valid HEARTBEAT from system 1 /
//! component 1; a HEARTBEAT from another address (another process claiming to be the
//! autopilot) is refused and counted (`claims_refused`) while the bound autopilot is alive,
//! and moves the link only once the bound one has been silent for [`PEER_SILENCE`] of wall
//! clock (a restarted autopilot on a new port). Actuator messages and commands from any other
//! address are counted as `foreign` and dropped. rust-mavlink's `udpin` is
//! deliberately not used (it answers only the last sender and silently drops sends before
//! the first packet, `DESIGN.md`). Datagrams are decoded by `hil_wire`; malformed ones
//! are counted and dropped here.
//!
//! Waiting is the hot path of lockstep (one wait per exchange, ≤ 16 µs per exchange all-in
//! for 250× real time), so it costs one system call: a blocking `recvfrom` on a socket whose
//! read timeout (`SO_RCVTIMEO`, [`RECV_SLICE`]) bounds every call; the deadline is checked
//! between calls. No reactor, no readiness cache, no `epoll_wait` + retry, no peek. The
//! kernel rounds the read timeout up to whole scheduler ticks (4 ms at HZ = 250), so a
//! lockstep deadline (resend after 20 ms) may pass up to ~8 ms late, which only delays a
//! resend.
//!
//! Real-time pacing (`precise`) needs to wake within ~0.1 ms of the frame's due time, finer
//! than ticks: there the socket is switched to non-blocking once and the wait is short
//! `nanosleep`s (hrtimer-precise) between non-blocking reads: 1 ms naps, 0.2 ms in the last
//! 1.5 ms. An optional busy-poll (`spin`, off by default: on a loaded 2-core machine two
//! spinning processes starve each other, measured 12× instead of 277× real time for Case 1)
//! also uses non-blocking reads. The O_NONBLOCK state is tracked so it is only switched when
//! the waiting style changes.

use hil_wire::{decode_autopilot_datagram, AutopilotMessage, HilDecodeError};
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// Longest a single blocking read may take (`SO_RCVTIMEO`; the kernel rounds it up to
/// whole ticks). Bounds how late a lockstep deadline (resend, Ctrl-C check) is noticed.
pub const RECV_SLICE: Duration = Duration::from_millis(2);

/// A new autopilot address is accepted only after the bound one has sent nothing for this
/// long (wall clock; the lockstep's `lost_after_us` default, when the simulator reports the
/// autopilot lost anyway).
pub const PEER_SILENCE: Duration = Duration::from_secs(1);

/// What a HEARTBEAT claiming to be the autopilot does to the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Claim {
    /// From the bound autopilot (or the first one): the link stays (or becomes) bound to it.
    Bound,
    /// From a new address after the bound one fell silent: the link moves there.
    Moved,
    /// From another address while the bound autopilot is alive: refused.
    Refused,
}

/// The HIL link's binding to one autopilot address (pure; times in µs of wall clock, any
/// origin, passed in by the shell).
#[derive(Debug, Clone)]
pub struct PeerBinding {
    peer: Option<SocketAddr>,
    last_heard_us: u64,
    silence_us: u64,
}

impl PeerBinding {
    /// Unbound; a new address is accepted after `silence` without traffic from the bound one.
    pub fn new(silence: Duration) -> Self {
        Self {
            peer: None,
            last_heard_us: 0,
            silence_us: silence.as_micros().min(u128::from(u64::MAX)) as u64,
        }
    }

    /// The bound address.
    pub fn peer(&self) -> Option<SocketAddr> {
        self.peer
    }

    /// A HEARTBEAT from system 1 / component 1 at `src`.
    pub fn on_claim(&mut self, src: SocketAddr, now_us: u64) -> Claim {
        match self.peer {
            None => {
                self.peer = Some(src);
                self.last_heard_us = now_us;
                Claim::Moved
            }
            Some(p) if p == src => {
                self.last_heard_us = now_us;
                Claim::Bound
            }
            Some(_) if now_us.saturating_sub(self.last_heard_us) >= self.silence_us => {
                self.peer = Some(src);
                self.last_heard_us = now_us;
                Claim::Moved
            }
            Some(_) => Claim::Refused,
        }
    }

    /// A valid message from `src`: true if it is the bound autopilot (its liveness is
    /// refreshed).
    pub fn on_traffic(&mut self, src: SocketAddr, now_us: u64) -> bool {
        if self.peer == Some(src) {
            self.last_heard_us = now_us;
            true
        } else {
            false
        }
    }
}

/// Real-time waits: nap length while the deadline is far, and near it.
const NAP_FAR: Duration = Duration::from_millis(1);
const NAP_NEAR: Duration = Duration::from_micros(200);
const NEAR: Duration = Duration::from_micros(1500);

/// Datagram counters of the socket.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SocketCounters {
    /// Datagrams sent.
    pub sent: u64,
    /// Datagrams received.
    pub received: u64,
    /// Datagrams rejected by the decoder (malformed, wrong id, wrong sender, bad CRC, …).
    pub malformed: u64,
    /// Sends that failed (e.g. ICMP port unreachable while the autopilot is down).
    pub send_errors: u64,
    /// Times the autopilot's address was learned or changed (by a HEARTBEAT).
    pub peer_changes: u64,
    /// HEARTBEATs claiming to be the autopilot from another address while the bound one
    /// was alive (refused: the link stays with the bound autopilot).
    pub claims_refused: u64,
    /// Datagrams with actuator messages from an address that is not the peer (dropped).
    pub foreign: u64,
    /// Messages from the autopilot missing by its MAVLink sequence numbers (lost on the way
    /// or dropped by the kernel).
    pub seq_gaps: u64,
}

/// The simulator's end of the HIL link.
#[derive(Debug)]
pub struct SimSocket {
    socket: UdpSocket,
    /// Current O_NONBLOCK state of `socket`.
    nonblocking: bool,
    binding: PeerBinding,
    /// Wall-clock origin of the binding's times.
    origin: Instant,
    /// The address of the last refused claimant (for the log).
    last_refused: Option<SocketAddr>,
    /// Receive buffer, allocated once (the largest UDP payload).
    rx: Vec<u8>,
    counters: SocketCounters,
    last_error: Option<HilDecodeError>,
    /// Sequence number expected next from the peer.
    next_seq: Option<u8>,
}

impl SimSocket {
    /// Bind the simulator's socket (blocking, read timeout [`RECV_SLICE`]).
    pub fn bind(addr: SocketAddr) -> io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_read_timeout(Some(RECV_SLICE))?;
        Ok(Self {
            socket,
            nonblocking: false,
            binding: PeerBinding::new(PEER_SILENCE),
            origin: Instant::now(),
            last_refused: None,
            rx: vec![0; 65_536],
            counters: SocketCounters::default(),
            last_error: None,
            next_seq: None,
        })
    }

    /// Address actually bound.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// The autopilot's address, once heard.
    pub fn peer(&self) -> Option<SocketAddr> {
        self.binding.peer()
    }

    /// The last address whose claim to be the autopilot was refused.
    pub fn last_refused(&self) -> Option<SocketAddr> {
        self.last_refused
    }

    /// Counters so far.
    pub fn counters(&self) -> &SocketCounters {
        &self.counters
    }

    /// The most recent decode error (for debug logs).
    pub fn last_error(&self) -> Option<HilDecodeError> {
        self.last_error
    }

    /// Send one datagram to the autopilot; nothing (and `false`) before it is known.
    /// Send errors are counted, not returned: a vanished autopilot is the lockstep's
    /// business, not a reason to stop. (A UDP send on loopback does not block.)
    pub fn send(&mut self, datagram: &[u8]) -> bool {
        let Some(peer) = self.binding.peer() else {
            return false;
        };
        match self.socket.send_to(datagram, peer) {
            Ok(_) => {
                self.counters.sent += 1;
                true
            }
            Err(_) => {
                self.counters.send_errors += 1;
                false
            }
        }
    }

    /// Wait for datagrams until `deadline` (busy-polling for up to `spin` first), decode the
    /// first one that arrives and hand each of its messages to `on_message`. Returns whether
    /// a datagram arrived (valid or not); `false` means the deadline passed.
    ///
    /// `precise`: real-time pacing, return within ~0.1 ms after `deadline` (naps between
    /// non-blocking reads, see the module docs); otherwise one blocking read per datagram,
    /// and the deadline may be noticed up to a few scheduler ticks late.
    pub fn recv_until(
        &mut self,
        deadline: Instant,
        spin: Duration,
        precise: bool,
        on_message: &mut impl FnMut(AutopilotMessage, SocketAddr),
    ) -> bool {
        if precise {
            return self.recv_napping(deadline, on_message);
        }
        if !spin.is_zero() {
            self.set_nonblocking(true);
            let spin_end = Instant::now() + spin;
            loop {
                if self.try_recv(on_message) {
                    return true;
                }
                if Instant::now() >= spin_end {
                    break;
                }
                std::hint::spin_loop();
            }
        }
        self.set_nonblocking(false);
        loop {
            match self.socket.recv_from(&mut self.rx) {
                Ok((n, src)) => {
                    self.handle(n, src, on_message);
                    return true;
                }
                // Read timeout (WouldBlock / TimedOut), or an ICMP error from an earlier
                // send (the autopilot is gone): keep waiting until the deadline.
                Err(_) => {
                    if Instant::now() >= deadline {
                        return false;
                    }
                }
            }
        }
    }

    /// Real-time wait: non-blocking reads between hrtimer naps, up to `deadline`.
    fn recv_napping(
        &mut self,
        deadline: Instant,
        on_message: &mut impl FnMut(AutopilotMessage, SocketAddr),
    ) -> bool {
        self.set_nonblocking(true);
        loop {
            if self.try_recv(on_message) {
                return true;
            }
            let now = Instant::now();
            if now >= deadline {
                return false;
            }
            let remaining = deadline - now;
            let nap = if remaining > NEAR {
                (remaining - NEAR).clamp(NAP_NEAR, NAP_FAR)
            } else {
                remaining.min(NAP_NEAR)
            };
            std::thread::sleep(nap);
        }
    }

    /// Switch O_NONBLOCK only when it changes (one `ioctl`). A failure leaves the socket
    /// as it was: blocking reads still end at the read timeout, non-blocking ones at once.
    fn set_nonblocking(&mut self, on: bool) {
        if self.nonblocking != on && self.socket.set_nonblocking(on).is_ok() {
            self.nonblocking = on;
        }
    }

    /// One read without waiting (socket in non-blocking mode); true if a datagram was
    /// handled.
    fn try_recv(&mut self, on_message: &mut impl FnMut(AutopilotMessage, SocketAddr)) -> bool {
        match self.socket.recv_from(&mut self.rx) {
            Ok((n, src)) => {
                self.handle(n, src, on_message);
                true
            }
            // WouldBlock, or an ICMP error from an earlier send: nothing to read.
            Err(_) => false,
        }
    }

    fn handle(
        &mut self,
        n: usize,
        src: SocketAddr,
        on_message: &mut impl FnMut(AutopilotMessage, SocketAddr),
    ) {
        self.counters.received += 1;
        let mut bad = false;
        let mut foreign = false;
        let now_us = self.origin.elapsed().as_micros().min(u128::from(u64::MAX)) as u64;
        for item in decode_autopilot_datagram(&self.rx[..n]) {
            match item {
                Ok(msg @ AutopilotMessage::Heartbeat { seq, .. }) => {
                    // Only a HEARTBEAT binds or moves the link, and only while the bound
                    // autopilot is silent: a stray or hostile process cannot take it over.
                    match self.binding.on_claim(src, now_us) {
                        Claim::Refused => {
                            self.counters.claims_refused += 1;
                            self.last_refused = Some(src);
                            continue;
                        }
                        Claim::Moved => {
                            self.counters.peer_changes += 1;
                            self.next_seq = None;
                        }
                        Claim::Bound => {}
                    }
                    count_seq(&mut self.next_seq, &mut self.counters.seq_gaps, seq);
                    on_message(msg, src);
                }
                // Actuator frames and forwarded commands count only from the bound peer.
                Ok(
                    msg @ (AutopilotMessage::Actuator { .. } | AutopilotMessage::Command { .. }),
                ) => {
                    if self.binding.on_traffic(src, now_us) {
                        let seq = match msg {
                            AutopilotMessage::Actuator { seq, .. }
                            | AutopilotMessage::Command { seq, .. }
                            | AutopilotMessage::Heartbeat { seq, .. } => seq,
                        };
                        count_seq(&mut self.next_seq, &mut self.counters.seq_gaps, seq);
                        on_message(msg, src);
                    } else {
                        foreign = true;
                    }
                }
                Err(e) => {
                    bad = true;
                    self.last_error = Some(e);
                }
            }
        }
        if bad {
            self.counters.malformed += 1;
        }
        if foreign {
            self.counters.foreign += 1;
        }
    }
}

/// Count the messages skipped by the peer's sequence numbers.
fn count_seq(next: &mut Option<u8>, gaps: &mut u64, seq: u8) {
    if let Some(expected) = *next {
        *gaps += u64::from(seq.wrapping_sub(expected));
    }
    *next = Some(seq.wrapping_add(1));
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{MavMessage, HEARTBEAT_DATA};
    use mavlink::MavHeader;

    fn heartbeat_from_autopilot() -> Vec<u8> {
        let mut buf = Vec::new();
        let header = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        mavlink::write_v2_msg(
            &mut buf,
            header,
            &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        )
        .expect("encode");
        buf
    }

    fn local() -> SocketAddr {
        "127.0.0.1:0".parse().unwrap()
    }

    fn addr(port: u16) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], port))
    }

    #[test]
    fn a_second_claimant_is_refused_while_the_bound_autopilot_is_alive() {
        // Given an autopilot bound at :5000, talking every 4 ms
        let mut b = PeerBinding::new(Duration::from_secs(1));
        assert_eq!(b.on_claim(addr(5000), 0), Claim::Moved);
        for t in (0..3_000_000).step_by(4000) {
            assert!(b.on_traffic(addr(5000), t));
            // When another process claims to be the autopilot
            assert_eq!(b.on_claim(addr(6000), t + 1), Claim::Refused);
            // Its traffic is not the peer's either
            assert!(!b.on_traffic(addr(6000), t + 2));
        }
        // Then the link stays bound
        assert_eq!(b.peer(), Some(addr(5000)));
        // And only after the bound autopilot is silent for 1 s does a new one take the link
        let last = 2_996_000; // its last datagram
        assert_eq!(b.on_claim(addr(7000), last + 999_999), Claim::Refused);
        assert_eq!(b.on_claim(addr(7000), last + 1_000_000), Claim::Moved);
        assert_eq!(b.peer(), Some(addr(7000)));
        assert_eq!(b.on_claim(addr(7000), last + 1_000_001), Claim::Bound);
    }

    #[test]
    fn a_wait_with_nothing_sent_ends_at_its_deadline_in_both_styles() {
        // Given a bound socket nobody talks to
        let mut s = SimSocket::bind(local()).expect("bind");
        let mut calls = 0;
        for precise in [false, true] {
            // When waiting a few ms (blocking reads, then real-time naps)
            let deadline = Instant::now() + Duration::from_millis(3);
            let got = s.recv_until(deadline, Duration::ZERO, precise, &mut |_, _| calls += 1);
            // Then the wait reports no datagram and has not returned early
            assert!(!got);
            assert!(Instant::now() >= deadline);
        }
        assert_eq!(calls, 0);
        assert_eq!(s.counters().received, 0);
    }

    #[test]
    fn a_heartbeat_makes_the_sender_the_peer_and_frames_reach_it() {
        // Given the simulator's socket and an autopilot-side socket
        let mut s = SimSocket::bind(local()).expect("bind");
        let ap = UdpSocket::bind(local()).expect("bind autopilot");
        ap.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        // Nothing is sent before the autopilot is known
        assert!(!s.send(b"early"));
        // When the autopilot sends a HEARTBEAT (also with a spin phase first)
        ap.send_to(&heartbeat_from_autopilot(), s.local_addr().unwrap())
            .unwrap();
        let mut heard = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(5);
        let got = s.recv_until(deadline, Duration::from_micros(50), false, &mut |m, src| {
            heard.push((m, src))
        });
        // Then it is the peer, and a frame sent now arrives at the autopilot's socket
        assert!(got);
        let ap_addr = ap.local_addr().unwrap();
        assert!(matches!(
            heard.as_slice(),
            [(AutopilotMessage::Heartbeat { .. }, src)] if *src == ap_addr
        ));
        assert_eq!(s.peer(), Some(ap_addr));
        assert!(s.send(b"frame"));
        let mut buf = [0u8; 16];
        let (n, from) = ap.recv_from(&mut buf).expect("frame arrives");
        assert_eq!(&buf[..n], b"frame");
        assert_eq!(from, s.local_addr().unwrap());
        // And a datagram of garbage is counted as malformed, not handed on
        ap.send_to(&[0x55; 7], s.local_addr().unwrap()).unwrap();
        let mut calls = 0;
        let deadline = Instant::now() + Duration::from_secs(5);
        assert!(s.recv_until(deadline, Duration::ZERO, false, &mut |_, _| calls += 1));
        assert_eq!(calls, 0);
        assert_eq!(s.counters().malformed, 1);
        assert_eq!(s.counters().received, 2);
        assert_eq!(s.counters().sent, 1);
    }
}
