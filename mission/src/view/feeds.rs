//! # What feeds the live view (shell): the simulator's truth stream and a passive MAVLink tap
//!
//! - [`spawn_truth_receiver`]: a UDP socket on 127.0.0.1 (its port goes to
//!   `sim_bridge --truth-udp`), one thread parsing each datagram
//!   ([`super::model::parse_truth`]) into the model; a bad datagram is counted, never fatal.
//! - [`spawn_mavlink_tap`]: a UDP socket the autopilot sends its telemetry to (one more
//!   `--gcs-udp` endpoint). It only listens — it never sends, so the vehicle does not count it
//!   as a ground station (no effect on the GCS-loss failsafe, no stream requests). It takes
//!   the vehicle's HEARTBEAT (armed, PX4 mode) and, when the vehicle streams it,
//!   POSITION_TARGET_LOCAL_NED (the setpoint, NED → paper frame).
//!
//! Both threads end when the stop flag rises (checked every 200 ms).

use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mavlink::dialects::common::MavMessage;
use mavlink::{MavlinkVersion, Message};

use super::model::{parse_truth, px4_mode_name, Status, ViewState};

/// Locks the model (a panic elsewhere poisons nothing we cannot still read).
pub(crate) fn lock(m: &Mutex<ViewState>) -> std::sync::MutexGuard<'_, ViewState> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Receives truth datagrams on `socket` into `state` until `stop`.
pub fn spawn_truth_receiver(
    socket: UdpSocket,
    state: Arc<Mutex<ViewState>>,
    origin: Instant,
    stop: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<()>> {
    socket.set_read_timeout(Some(Duration::from_millis(200)))?;
    std::thread::Builder::new()
        .name("view-truth".into())
        .spawn(move || {
            let mut buf = [0u8; 2048];
            while !stop.load(Ordering::Relaxed) {
                let Ok((n, _)) = socket.recv_from(&mut buf) else {
                    continue;
                };
                let parsed = parse_truth(&buf[..n]);
                let wall = origin.elapsed().as_secs_f64();
                let mut st = lock(&state);
                match parsed {
                    Ok(s) => st.push_truth(s, wall),
                    Err(_) => st.reject(),
                }
            }
        })
}

/// The MAVLink 2 / 1 frames of a datagram, CRC-checked: (system, component, message).
fn messages(bytes: &[u8]) -> Vec<(u8, u8, MavMessage)> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let rest = &bytes[at..];
        let Ok(n) = crate::tlog::frame_len(rest) else {
            at += 1;
            continue;
        };
        let f = &rest[..n];
        let (version, hdr, sys, comp, id) = if f[0] == mavlink::MAV_STX {
            (MavlinkVersion::V1, 6, f[3], f[4], u32::from(f[5]))
        } else {
            let id = u32::from_le_bytes([f[7], f[8], f[9], 0]);
            (MavlinkVersion::V2, 10, f[5], f[6], id)
        };
        let len = usize::from(f[1]);
        let crc_at = hdr + len;
        let want = u16::from_le_bytes([f[crc_at], f[crc_at + 1]]);
        let ok = MavMessage::default_message_from_id(id).is_some()
            && mavlink::calculate_crc(&f[1..crc_at], MavMessage::extra_crc(id)) == want;
        if ok {
            if let Ok(m) = MavMessage::parse(version, id, &f[hdr..crc_at]) {
                out.push((sys, comp, m));
            }
            at += n;
        } else {
            at += 1;
        }
    }
    out
}

/// Listens to the vehicle's telemetry on `socket` (never sends) until `stop`.
pub fn spawn_mavlink_tap(
    socket: UdpSocket,
    state: Arc<Mutex<ViewState>>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<()>> {
    socket.set_read_timeout(Some(Duration::from_millis(200)))?;
    std::thread::Builder::new()
        .name("view-mavlink".into())
        .spawn(move || {
            let mut buf = [0u8; 4096];
            while !stop.load(Ordering::Relaxed) {
                let Ok((n, _)) = socket.recv_from(&mut buf) else {
                    continue;
                };
                for (sys, comp, m) in messages(&buf[..n]) {
                    if (sys, comp) != (1, 1) {
                        continue;
                    }
                    match m {
                        MavMessage::HEARTBEAT(h) => {
                            let armed = h.base_mode.contains(
                                mavlink::dialects::common::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
                            );
                            lock(&state).set_status(Status {
                                armed: Some(armed),
                                mode: px4_mode_name(h.custom_mode).to_string(),
                                source: "HEARTBEAT".into(),
                            });
                        }
                        MavMessage::POSITION_TARGET_LOCAL_NED(p) => {
                            // Bits 0–2 of type_mask: x, y, z ignored.
                            let sp = (p.type_mask.bits() & 0b111 == 0)
                                .then(|| [f64::from(p.x), -f64::from(p.y), -f64::from(p.z)])
                                .filter(|v| v.iter().all(|c| c.is_finite()));
                            lock(&state).set_live_setpoint(sp);
                        }
                        _ => {}
                    }
                }
            }
        })
}
