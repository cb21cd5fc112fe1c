//! # The truth stream: the plant's true state as JSON datagrams over UDP, for live viewers
//!
//! Input: the plant's [`Truth`] at each exchange, the rotor commands applied and the
//! autopilot's armed flag. Output: one UDP datagram every `every` exchanges (default 50 Hz of
//! simulated time) to `--truth-udp ADDR`, a JSON object (version 1, paper frames: x north,
//! y west, z up; SI; rad):
//!
//! ```json
//! {"v":1,"t":12.344,"pos":[x,y,z],"vel":[vx,vy,vz],"euler":[roll,pitch,yaw],
//!  "payload":[x,y,z],"swing":[theta_l,phi_l],"swing_rate":[..],"taut":true,
//!  "tension":8.1,"cmd":[c1,c2,c3,c4],"armed":true,"on_ground":false}
//! ```
//!
//! (non-finite numbers are `null`). This is a side channel: the HIL link is untouched, the
//! socket is non-blocking and a send that fails (nobody listening, buffer full) is counted
//! and forgotten, so a viewer can never slow the simulation or change its results. One
//! reused buffer, no allocation per datagram.

use std::fmt::Write as _;
use std::net::{SocketAddr, UdpSocket};

use crate::truth::Truth;

/// Datagram format version.
pub const VERSION: u32 = 1;

fn num(out: &mut String, v: f64) {
    if v.is_finite() {
        let _ = write!(out, "{v}");
    } else {
        out.push_str("null");
    }
}

fn arr(out: &mut String, key: &str, v: &[f64]) {
    let _ = write!(out, ",\"{key}\":[");
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        num(out, *x);
    }
    out.push(']');
}

/// The JSON text of one truth sample (pure).
pub fn encode(out: &mut String, truth: &Truth, cmd: &[f64; 4], armed: bool) {
    out.clear();
    let _ = write!(out, "{{\"v\":{VERSION},\"t\":");
    num(out, truth.time_s);
    let v = &truth.vehicle;
    let p = &truth.payload;
    arr(out, "pos", &v.position_m);
    arr(out, "vel", &v.velocity_m_s);
    arr(out, "euler", &v.euler_rad);
    arr(out, "payload", &p.position_m);
    arr(out, "swing", &p.swing_rad);
    arr(out, "swing_rate", &p.swing_rate_rad_s);
    let _ = write!(out, ",\"taut\":{},\"tension\":", truth.cable.taut);
    num(out, truth.cable.tension_n);
    arr(out, "cmd", cmd);
    let _ = write!(
        out,
        ",\"armed\":{armed},\"on_ground\":{}}}",
        v.on_ground && p.on_ground
    );
}

/// Counters of the stream.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TruthCounters {
    /// Datagrams sent.
    pub sent: u64,
    /// Sends that failed (nobody listening, full buffer).
    pub failed: u64,
}

/// The sender.
#[derive(Debug)]
pub struct TruthStream {
    socket: UdpSocket,
    to: SocketAddr,
    every: u64,
    exchanges: u64,
    text: String,
    counters: TruthCounters,
}

impl TruthStream {
    /// A non-blocking socket sending to `to` every `every` exchanges (≥ 1).
    pub fn new(to: SocketAddr, every: u64) -> std::io::Result<Self> {
        let bind: SocketAddr = if to.is_ipv4() {
            ([127, 0, 0, 1], 0).into()
        } else {
            (std::net::Ipv6Addr::LOCALHOST, 0).into()
        };
        let socket = UdpSocket::bind(bind)?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            to,
            every: every.max(1),
            exchanges: 0,
            text: String::with_capacity(512),
            counters: TruthCounters::default(),
        })
    }

    /// Called at every exchange; sends every `every`-th.
    pub fn on_exchange(&mut self, truth: &Truth, cmd: &[f64; 4], armed: bool) {
        let k = self.exchanges;
        self.exchanges += 1;
        if k % self.every != 0 {
            return;
        }
        encode(&mut self.text, truth, cmd, armed);
        match self.socket.send_to(self.text.as_bytes(), self.to) {
            Ok(_) => self.counters.sent += 1,
            Err(_) => self.counters.failed += 1,
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> TruthCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodes_valid_json_with_nulls_for_non_finite() {
        let mut t = Truth {
            time_s: 1.5,
            ..Truth::default()
        };
        t.vehicle.position_m = [1.0, -2.0, 10.0];
        t.payload.position_m = [1.0, -2.0, 9.0];
        t.payload.swing_rad = [0.1, f64::NAN];
        t.cable.taut = true;
        let mut s = String::new();
        encode(&mut s, &t, &[0.5, 0.5, 0.5, 0.5], true);
        assert!(s.starts_with("{\"v\":1,\"t\":1.5,\"pos\":[1,-2,10]"), "{s}");
        assert!(s.contains("\"swing\":[0.1,null]"), "{s}");
        assert!(s.contains("\"armed\":true") && s.ends_with('}'), "{s}");
        assert!(!s.contains("NaN"));
    }
}
