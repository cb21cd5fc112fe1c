//! # The payload telemetry socket (`--payload-telemetry ADDR`), shared by the PX4 and
//! ArduPilot shells
//!
//! A UDP socket on an ephemeral port that sends [`PayloadTelemetry`]'s datagrams to the
//! ground station's address; nothing is read from it. A send that fails (nobody listening
//! yet: ICMP port unreachable) is counted, never fatal.

use std::net::{SocketAddr, UdpSocket};

use super::payload_telemetry::PayloadTelemetry;

/// Where the payload telemetry goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TelemetryTarget {
    /// Ground station address (UDP).
    pub addr: SocketAddr,
    /// Rate, Hz of simulated time.
    pub rate_hz: f64,
    /// MAVLink system id of the stream (component 51).
    pub system_id: u8,
}

/// The payload telemetry socket and schedule (shared by the PX4 and ArduPilot shells).
#[derive(Debug)]
pub struct TelemetryLink {
    socket: UdpSocket,
    target: SocketAddr,
    telemetry: PayloadTelemetry,
    /// Datagrams sent.
    pub sent: u64,
    /// Sends that failed (no ground station listening is fine on UDP; counted anyway).
    pub send_errors: u64,
}

impl TelemetryLink {
    /// A socket for `t` (bound to an ephemeral port).
    pub fn open(t: &TelemetryTarget) -> std::io::Result<Self> {
        let bind: SocketAddr = if t.addr.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        Ok(Self {
            socket: UdpSocket::bind(bind)?,
            target: t.addr,
            telemetry: PayloadTelemetry::new(
                t.rate_hz,
                t.system_id,
                hil_wire::telemetry::TELEMETRY_COMPONENT_ID,
            ),
            sent: 0,
            send_errors: 0,
        })
    }

    /// Simulation time restarts at 0.
    pub fn restart(&mut self) {
        self.telemetry.restart();
    }

    /// Send what is due for `truth`.
    pub fn on_state(&mut self, truth: &crate::truth::Truth) {
        if let Some(d) = self.telemetry.sample(truth) {
            match self.socket.send_to(d, self.target) {
                Ok(_) => self.sent += 1,
                Err(_) => self.send_errors += 1,
            }
        }
    }
}
