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
    pub async fn recv_until(
        &mut self,
        deadline: Instant,
        spin: Duration,
        on_message: &mut impl FnMut(AutopilotMessage, SocketAddr),
    ) -> bool {
        let spin_end = Instant::now() + spin;
        loop {
            match self.raw.recv_from(&mut self.rx) {
                Ok((n, src)) => {
                    self.handle(n, src, on_message);
                    return true;
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    if Instant::now() >= spin_end {
                        break;
                    }
                    std::hint::spin_loop();
                }
                // ICMP errors from an earlier send surface here on some systems: ignore.
                Err(_) => {}
            }
        }
        let deadline = tokio::time::Instant::from_std(deadline);
        loop {
            match tokio::time::timeout_at(deadline, self.socket.recv_from(&mut self.rx)).await {
                Ok(Ok((n, src))) => {
                    self.handle(n, src, on_message);
                    return true;
                }
                // Connection-refused style errors: keep waiting until the deadline.
                Ok(Err(_)) => continue,
                Err(_) => return false,
            }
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
                Ok(msg @ AutopilotMessage::Heartbeat { .. }) => {
                    // Only a HEARTBEAT moves the peer: a restarted autopilot announces
                    // itself first, and a stray actuator message cannot hijack the link.
                    if self.peer != Some(src) {
                        self.peer = Some(src);
                        self.counters.peer_changes += 1;
                    }
                    on_message(msg, src);
                }
                Ok(msg @ AutopilotMessage::Actuator(_)) => {
                    if self.peer == Some(src) {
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
