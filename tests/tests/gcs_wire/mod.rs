//! A few MAVLink frames and a tiny UDP ground station for the trust tests (issue 12): built
//! from the common.xml byte layouts with the `mavlink` crate's CRCs, so any field value
//! can be sent, and parsed back without the crate's enums.

#![allow(dead_code)]

use mavlink::dialects::common::MavMessage;
use mavlink::Message;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// Message ids used here.
pub mod id {
    pub const HEARTBEAT: u32 = 0;
    pub const PARAM_REQUEST_READ: u32 = 20;
    pub const PARAM_VALUE: u32 = 22;
    pub const PARAM_SET: u32 = 23;
    pub const ATTITUDE: u32 = 30;
    pub const MISSION_COUNT: u32 = 44;
    pub const MISSION_ACK: u32 = 47;
    pub const MISSION_REQUEST_INT: u32 = 51;
    pub const MISSION_ITEM_INT: u32 = 73;
    pub const COMMAND_LONG: u32 = 76;
    pub const COMMAND_ACK: u32 = 77;
    pub const STATUSTEXT: u32 = 253;
}

/// One MAVLink 2 frame from `sys`/`comp` (payload zero-trimmed, unsigned).
pub fn frame_v2(sys: u8, comp: u8, seq: u8, msg_id: u32, payload: &[u8]) -> Vec<u8> {
    let mut len = payload.len();
    while len > 1 && payload[len - 1] == 0 {
        len -= 1;
    }
    let id = msg_id.to_le_bytes();
    let mut b = vec![0xFD, len as u8, 0, 0, seq, sys, comp, id[0], id[1], id[2]];
    b.extend_from_slice(&payload[..len]);
    let crc = mavlink::calculate_crc(&b[1..], MavMessage::extra_crc(msg_id));
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// A ground station's HEARTBEAT (type GCS, autopilot INVALID): 21 bytes.
pub fn heartbeat(seq: u8) -> Vec<u8> {
    // custom_mode u32, type, autopilot, base_mode, system_status, mavlink_version
    frame_v2(255, 190, seq, id::HEARTBEAT, &[0, 0, 0, 0, 6, 8, 0, 4, 3])
}

/// PARAM_SET of `name` to 1/1.
pub fn param_set(seq: u8, name: &str, value: f32, param_type: u8) -> Vec<u8> {
    let mut p = Vec::with_capacity(23);
    p.extend_from_slice(&value.to_le_bytes());
    p.extend_from_slice(&[1, 1]);
    let mut n = [0u8; 16];
    n[..name.len()].copy_from_slice(name.as_bytes());
    p.extend_from_slice(&n);
    p.push(param_type);
    frame_v2(255, 190, seq, id::PARAM_SET, &p)
}

/// PARAM_REQUEST_READ of `name` (index −1) to 1/1.
pub fn param_request_read(seq: u8, name: &str) -> Vec<u8> {
    let mut p = Vec::with_capacity(20);
    p.extend_from_slice(&(-1i16).to_le_bytes());
    p.extend_from_slice(&[1, 1]);
    let mut n = [0u8; 16];
    n[..name.len()].copy_from_slice(name.as_bytes());
    p.extend_from_slice(&n);
    frame_v2(255, 190, seq, id::PARAM_REQUEST_READ, &p)
}

/// COMMAND_LONG to 1/1.
pub fn command_long(seq: u8, command: u16, params: [f32; 7]) -> Vec<u8> {
    let mut p = Vec::with_capacity(33);
    for v in params {
        p.extend_from_slice(&v.to_le_bytes());
    }
    p.extend_from_slice(&command.to_le_bytes());
    p.extend_from_slice(&[1, 1, 0]);
    frame_v2(255, 190, seq, id::COMMAND_LONG, &p)
}

/// MISSION_COUNT (mission type 0) to 1/1.
pub fn mission_count(seq: u8, count: u16) -> Vec<u8> {
    let c = count.to_le_bytes();
    frame_v2(255, 190, seq, id::MISSION_COUNT, &[c[0], c[1], 1, 1, 0])
}

/// MISSION_ITEM_INT: a NAV_WAYPOINT (16) in GLOBAL_RELATIVE_ALT_INT (6) to 1/1.
pub fn mission_waypoint(seq: u8, item: u16, lat_e7: i32, lon_e7: i32, alt_m: f32) -> Vec<u8> {
    let mut p = vec![0u8; 38];
    p[16..20].copy_from_slice(&lat_e7.to_le_bytes());
    p[20..24].copy_from_slice(&lon_e7.to_le_bytes());
    p[24..28].copy_from_slice(&alt_m.to_le_bytes());
    p[28..30].copy_from_slice(&item.to_le_bytes());
    p[30..32].copy_from_slice(&16u16.to_le_bytes());
    p[32] = 1;
    p[33] = 1;
    p[34] = 6;
    p[35] = 0;
    p[36] = 1;
    frame_v2(255, 190, seq, id::MISSION_ITEM_INT, &p)
}

/// A frame found in a datagram.
#[derive(Debug, Clone)]
pub struct Frame {
    pub msg_id: u32,
    pub sys: u8,
    pub comp: u8,
    pub signed: bool,
    /// Payload, zero-extended to 255 bytes (MAVLink 2 trims trailing zeros).
    pub payload: Vec<u8>,
    /// The whole frame.
    pub raw: Vec<u8>,
}

impl Frame {
    /// PARAM_VALUE: (name, value).
    pub fn param_value(&self) -> Option<(String, f32)> {
        (self.msg_id == id::PARAM_VALUE).then(|| {
            let p = &self.payload;
            let v = f32::from_le_bytes([p[0], p[1], p[2], p[3]]);
            (cstr(&p[8..24]), v)
        })
    }

    /// STATUSTEXT text.
    pub fn statustext(&self) -> Option<String> {
        (self.msg_id == id::STATUSTEXT).then(|| cstr(&self.payload[1..51]))
    }

    /// MISSION_REQUEST_INT: the item requested.
    pub fn mission_request(&self) -> Option<u16> {
        (self.msg_id == id::MISSION_REQUEST_INT)
            .then(|| u16::from_le_bytes([self.payload[0], self.payload[1]]))
    }

    /// MISSION_ACK: the result.
    pub fn mission_ack(&self) -> Option<u8> {
        (self.msg_id == id::MISSION_ACK).then(|| self.payload[2])
    }

    /// ATTITUDE: time_boot_ms (the vehicle's clock: simulated time while frames flow).
    pub fn attitude_time_ms(&self) -> Option<u32> {
        (self.msg_id == id::ATTITUDE).then(|| {
            u32::from_le_bytes([
                self.payload[0],
                self.payload[1],
                self.payload[2],
                self.payload[3],
            ])
        })
    }

    /// COMMAND_ACK: (command, result).
    pub fn command_ack(&self) -> Option<(u16, u8)> {
        (self.msg_id == id::COMMAND_ACK).then(|| {
            (
                u16::from_le_bytes([self.payload[0], self.payload[1]]),
                self.payload[2],
            )
        })
    }
}

fn cstr(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

/// Every MAVLink 2 frame of a datagram (CRC not checked: the tests read the vehicle).
pub fn frames(mut d: &[u8]) -> Vec<Frame> {
    let mut out = Vec::new();
    while d.len() >= 12 && d[0] == 0xFD {
        let len = d[1] as usize;
        let signed = d[2] & 1 != 0;
        let total = 12 + len + if signed { 13 } else { 0 };
        if d.len() < total {
            break;
        }
        let mut payload = d[10..10 + len].to_vec();
        payload.resize(255, 0);
        out.push(Frame {
            msg_id: u32::from_le_bytes([d[7], d[8], d[9], 0]),
            sys: d[5],
            comp: d[6],
            signed,
            payload,
            raw: d[..total].to_vec(),
        });
        d = &d[total..];
    }
    out
}

/// A UDP ground station: one socket, the vehicle's address once heard.
pub struct Gcs {
    pub socket: UdpSocket,
    pub vehicle: Option<SocketAddr>,
    seq: std::cell::Cell<u8>,
}

impl Gcs {
    /// A socket on an ephemeral port of 127.0.0.1 (50 ms read timeout).
    pub fn bind() -> Gcs {
        let socket = UdpSocket::bind("127.0.0.1:0").expect("gcs socket");
        socket
            .set_read_timeout(Some(Duration::from_millis(50)))
            .expect("timeout");
        Gcs {
            socket,
            vehicle: None,
            seq: std::cell::Cell::new(0),
        }
    }

    /// A second ground station on its own port, talking to the vehicle `self` found: the
    /// autopilot answers it as a peer (replies, and broadcast traffic in proportion to what
    /// it sends), not as its default remote.
    pub fn peer(&self) -> Gcs {
        let mut g = Gcs::bind();
        g.vehicle = self.vehicle;
        g
    }

    /// This socket's address (give it to the autopilot as `--gcs-udp`).
    pub fn addr(&self) -> SocketAddr {
        self.socket.local_addr().expect("addr")
    }

    /// The next sequence number.
    pub fn seq(&self) -> u8 {
        self.seq.set(self.seq.get().wrapping_add(1));
        self.seq.get()
    }

    /// Send bytes to the vehicle (after [`Gcs::wait_vehicle`]).
    pub fn send(&self, bytes: &[u8]) {
        let to = self.vehicle.expect("vehicle address known");
        self.socket.send_to(bytes, to).expect("send");
    }

    /// Wait for a HEARTBEAT from 1/1; remember its source address. What was queued before
    /// the call is dropped first (e.g. from an autopilot that was just stopped).
    pub fn wait_vehicle(&mut self, timeout: Duration) -> SocketAddr {
        let mut buf = [0u8; 4096];
        self.socket.set_nonblocking(true).expect("nonblocking");
        while self.socket.recv_from(&mut buf).is_ok() {}
        self.socket.set_nonblocking(false).expect("blocking");
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Ok((n, src)) = self.socket.recv_from(&mut buf) {
                if frames(&buf[..n])
                    .iter()
                    .any(|f| f.msg_id == id::HEARTBEAT && f.sys == 1 && f.comp == 1)
                {
                    self.vehicle = Some(src);
                    return src;
                }
            }
        }
        panic!("no HEARTBEAT from the vehicle within {timeout:?}");
    }

    /// Receive frames until `want` returns `Some` or `timeout` passes.
    pub fn wait_for<T>(
        &self,
        timeout: Duration,
        mut want: impl FnMut(&Frame) -> Option<T>,
    ) -> Option<T> {
        let mut buf = [0u8; 65536];
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Ok((n, _)) = self.socket.recv_from(&mut buf) {
                for f in frames(&buf[..n]) {
                    if let Some(t) = want(&f) {
                        return Some(t);
                    }
                }
            }
        }
        None
    }

    /// Every frame received during `d`.
    pub fn collect(&self, d: Duration) -> Vec<Frame> {
        let mut out = Vec::new();
        let mut buf = [0u8; 65536];
        let end = Instant::now() + d;
        while Instant::now() < end {
            if let Ok((n, _)) = self.socket.recv_from(&mut buf) {
                out.extend(frames(&buf[..n]));
            }
        }
        out
    }
}
