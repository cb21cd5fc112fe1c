//! # UDP shell of the simulator's HIL link (tokio)
//!
//! Owns the UDP socket bound on `--bind` (default 127.0.0.1:4560) and the autopilot's address
//! (learned from a valid HEARTBEAT from system 1 / component 1, moved by a HEARTBEAT from a
//! new address, e.g. a restarted autopilot; actuator messages from any other address are
//! counted as `foreign` and dropped). rust-mavlink's `udpin` is
//! deliberately not used (it answers only the last sender and silently drops sends before
//! the first packet, `DESIGN.md`). Datagrams are decoded by [`super::hil`]; malformed ones
//! are counted and dropped here.
//!
//! Waiting: an optional short busy-poll (`spin`) with non-blocking `recv_from` syscalls on a
//! duplicate of the socket before falling back to an awaited tokio `recv_from` with a
//! deadline. In lockstep the reply usually arrives within tens of µs, so spinning saves the
//! epoll/wake-up latency that otherwise dominates the exchange. (tokio's own `try_recv_from`
//! consults its readiness cache, which only the reactor refreshes, so it cannot spin.)
//! Spinning is off by default: on a loaded 2-core machine two spinning processes starve each
//! other (measured 12× instead of 277× real time for Case 1).

use super::hil::{decode_autopilot_datagram, AutopilotMessage, HilDecodeError};
use std::io;
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;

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
    /// Non-blocking duplicate of `socket` for syscalls that bypass tokio's readiness cache.
    raw: std::net::UdpSocket,
    peer: Option<SocketAddr>,
    rx: Vec<u8>,
    counters: SocketCounters,
    last_error: Option<HilDecodeError>,
    /// Sequence number expected next from the peer.
    next_seq: Option<u8>,
}

impl SimSocket {
    /// Bind the simulator's socket.
    pub async fn bind(addr: SocketAddr) -> io::Result<Self> {
        let std_socket = std::net::UdpSocket::bind(addr)?;
        std_socket.set_nonblocking(true)?;
        let raw = std_socket.try_clone()?;
        let socket = UdpSocket::from_std(std_socket)?;
        Ok(Self {
            socket,
            raw,
            peer: None,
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
        self.peer
    }

    /// Counters so far.
    pub fn counters(&self) -> &SocketCounters {
        &self.counters
    }

    /// The most recent decode error (for debug logs).
    pub fn last_error(&self) -> Option<HilDecodeError> {
        self.last_error
    }

    /// Send one datagram to the autopilot; nothing (and `Ok(false)`) before it is known.
    /// Send errors are counted, not returned: a vanished autopilot is the lockstep's
    /// business, not a reason to stop.
    pub async fn send(&mut self, datagram: &[u8]) -> bool {
        let Some(peer) = self.peer else {
            return false;
        };
        let result = match self.raw.send_to(datagram, peer) {
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                self.socket.send_to(datagram, peer).await
            }
            other => other,
        };
        match result {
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
    /// `precise`: wake up within ~0.1 ms of `deadline` instead of tokio's 1 ms timer
    /// granularity (real-time pacing): the last millisecond is waited in short `nanosleep`s
    /// between non-blocking reads, which blocks the runtime thread for at most 0.2 ms at a time.
    pub async fn recv_until(
        &mut self,
        deadline: Instant,
        spin: Duration,
        precise: bool,
        on_message: &mut impl FnMut(AutopilotMessage, SocketAddr),
    ) -> bool {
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
        loop {
            let now = Instant::now();
            if now >= deadline {
                return false;
            }
            let remaining = deadline - now;
            if precise && remaining <= Duration::from_micros(1500) {
                std::thread::sleep(remaining.min(Duration::from_micros(200)));
                if self.try_recv(on_message) {
                    return true;
                }
                continue;
            }
            // tokio rounds timers up to whole milliseconds: stop 1 ms early when precise.
            let wake = if precise {
                deadline - Duration::from_millis(1)
            } else {
                deadline
            };
            let wake = tokio::time::Instant::from_std(wake);
            match tokio::time::timeout_at(wake, self.socket.recv_from(&mut self.rx)).await {
                Ok(Ok((n, src))) => {
                    self.handle(n, src, on_message);
                    return true;
                }
                // Connection-refused style errors: keep waiting.
                Ok(Err(_)) => {}
                Err(_) => {
                    if !precise {
                        return false;
                    }
                }
            }
        }
    }

    /// One non-blocking read; true if a datagram was handled.
    fn try_recv(&mut self, on_message: &mut impl FnMut(AutopilotMessage, SocketAddr)) -> bool {
        match self.raw.recv_from(&mut self.rx) {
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
        for item in decode_autopilot_datagram(&self.rx[..n]) {
            match item {
                Ok(msg @ AutopilotMessage::Heartbeat { seq, .. }) => {
                    // Only a HEARTBEAT moves the peer: a restarted autopilot announces
                    // itself first, and a stray actuator message cannot hijack the link.
                    if self.peer != Some(src) {
                        self.peer = Some(src);
                        self.counters.peer_changes += 1;
                        self.next_seq = None;
                    }
                    count_seq(&mut self.next_seq, &mut self.counters.seq_gaps, seq);
                    on_message(msg, src);
                }
                Ok(msg @ AutopilotMessage::Actuator(a)) => {
                    if self.peer == Some(src) {
                        count_seq(&mut self.next_seq, &mut self.counters.seq_gaps, a.seq);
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
