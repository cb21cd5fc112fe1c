//! # UDP shell of the autopilot's HIL link (tokio)
//!
//! Owns a UDP socket bound on `--hil-bind` (default 127.0.0.1, ephemeral port) and sends to
//! the simulator at `--sim` (default 127.0.0.1:4560): HEARTBEAT so the simulator learns our
//! address, then one HIL_ACTUATOR_CONTROLS per sensor frame. Only datagrams from the
//! simulator's address are decoded (others are counted as `foreign` and dropped); decode
//! errors are counted as `malformed` and dropped. rust-mavlink's `udpin` is not used
//! (`DESIGN.md`). The codec is [`super::hil`].
//!
//! Waiting: an optional busy-poll (`spin`) with non-blocking `recv_from` syscalls on a
//! duplicate of the socket, then an awaited tokio `recv_from` with a deadline (tokio's own
//! `try_recv_from` trusts its readiness cache, which only the reactor refreshes).

use super::hil::{HilDecodeError, SensorDecoder, SensorFrame};
use std::io;
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;

/// Datagram counters of the socket.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SocketCounters {
    /// Datagrams sent.
    pub sent: u64,
    /// Datagrams received from the simulator's address.
    pub received: u64,
    /// Datagrams from the simulator that did not decode.
    pub malformed: u64,
    /// Datagrams from any other address.
    pub foreign: u64,
    /// Sends that failed (e.g. port unreachable while the simulator is down).
    pub send_errors: u64,
}

/// The autopilot's end of the HIL link.
#[derive(Debug)]
pub struct HilSocket {
    socket: UdpSocket,
    raw: std::net::UdpSocket,
    sim: SocketAddr,
    decoder: SensorDecoder,
    rx: Vec<u8>,
    counters: SocketCounters,
    last_error: Option<HilDecodeError>,
}

impl HilSocket {
    /// Bind on `bind` and talk to the simulator at `sim`.
    pub fn bind(bind: SocketAddr, sim: SocketAddr) -> io::Result<Self> {
        let std_socket = std::net::UdpSocket::bind(bind)?;
        std_socket.set_nonblocking(true)?;
        let raw = std_socket.try_clone()?;
        let socket = UdpSocket::from_std(std_socket)?;
        Ok(Self {
            socket,
            raw,
            sim,
            decoder: SensorDecoder::new(),
            rx: vec![0; 65_536],
            counters: SocketCounters::default(),
            last_error: None,
        })
    }

    /// Address actually bound.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// The simulator's address.
    pub fn sim_addr(&self) -> SocketAddr {
        self.sim
    }

    /// Counters so far.
    pub fn counters(&self) -> &SocketCounters {
        &self.counters
    }

    /// The most recent decode error (for debug logs).
    pub fn last_error(&self) -> Option<HilDecodeError> {
        self.last_error
    }

    /// Send one datagram to the simulator. Failures are counted, not returned: a vanished
    /// simulator is reported by the caller's link-loss timer.
    pub async fn send(&mut self, datagram: &[u8]) -> bool {
        let result = match self.raw.send_to(datagram, self.sim) {
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                self.socket.send_to(datagram, self.sim).await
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

    /// Wait until a complete sensor frame arrives or `deadline` passes (busy-polling for up
    /// to `spin` first). Malformed and foreign datagrams are counted and skipped.
    pub async fn recv_frame(&mut self, deadline: Instant, spin: Duration) -> Option<SensorFrame> {
        let spin_end = Instant::now() + spin;
        loop {
            match self.raw.recv_from(&mut self.rx) {
                Ok((n, src)) => {
                    if let Some(frame) = self.handle(n, src) {
                        return Some(frame);
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    if Instant::now() >= spin_end {
                        break;
                    }
                    std::hint::spin_loop();
                }
                // ICMP "port unreachable" from an earlier send: ignore.
                Err(_) => {}
            }
        }
        let tokio_deadline = tokio::time::Instant::from_std(deadline);
        loop {
            match tokio::time::timeout_at(tokio_deadline, self.socket.recv_from(&mut self.rx)).await
            {
                Ok(Ok((n, src))) => {
                    if let Some(frame) = self.handle(n, src) {
                        return Some(frame);
                    }
                }
                Ok(Err(_)) => {
                    if Instant::now() >= deadline {
                        return None;
                    }
                }
                Err(_) => return None,
            }
        }
    }

    fn handle(&mut self, n: usize, src: SocketAddr) -> Option<SensorFrame> {
        if src != self.sim {
            self.counters.foreign += 1;
            return None;
        }
        self.counters.received += 1;
        match self.decoder.decode(&self.rx[..n]) {
            Ok(frame) => frame,
            Err(e) => {
                self.counters.malformed += 1;
                self.last_error = Some(e);
                None
            }
        }
    }
}
