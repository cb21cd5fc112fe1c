//! # A MAVLink ground-station client over UDP (what `mission fly` flies the vehicle with)
//!
//! Inputs: datagrams from the autopilot (any MAVLink 1/2 frames), calls from the flight
//! script (set a parameter, upload a mission, arm, change mode). Outputs: datagrams to the
//! autopilot, a [`VehicleView`] (armed, mode, landed state, mission progress, simulated
//! time), the slung-load [`Telemetry`] series keyed by simulated time, and every received
//! frame recorded raw in a tlog ([`crate::tlog::TlogWriter`], wall-clock receive time).
//!
//! Transport: one std UDP socket we own (DESIGN.md: rust-mavlink's `udpin` answers only the
//! last sender and its async send drops packets before the first one arrives). The client
//! binds a port (the autopilot is started with that port as its ground-station remote, or
//! we talk first to the autopilot's port and it answers the peer). Frames are decoded with
//! the `mavlink` crate's `common` dialect after a CRC check; frames we send are encoded by
//! hand from the common.xml payload layouts (field order by size) with the crate's CRC —
//! so an id the crate's enums do not know (e.g. a new `MAV_CMD`) can still be sent.
//!
//! Threads: one receiver thread decodes, records, updates the shared view and forwards the
//! protocol replies (PARAM_VALUE, COMMAND_ACK, MISSION_REQUEST[_INT], MISSION_ACK) over a
//! channel to the calling thread, which runs the request/answer exchanges with wall-clock
//! timeouts and retries.
//!
//! Clock: the newest `time_boot_ms`/`time_usec` of the telemetry is the simulated time. A
//! stamp that jumps back (the simulator started or restarted: before its first frame the
//! vehicle stamps telemetry with a clock following the wall clock) clears the telemetry
//! series, so they hold one simulation run.
//!
//! Heartbeat: 1 Hz of *simulated* time and at least 1 Hz of wall time (a paused or slow
//! simulation). The vehicle's GCS-loss failsafe counts `FS_GCS_TIMEOUT` in wall seconds, so
//! the wall-clock beat is what keeps the link; the simulated-time beat keeps the tlog's
//! heartbeat density what a real-time client's would be. The
//! simulated time is the newest `time_boot_ms`/`time_usec` seen in the vehicle's telemetry.
//!
//! Parameters: a PARAM_SET carries the wire type the vehicle announced for that name in a
//! PARAM_VALUE (read first): INT32 values bytewise in the float field, REAL32 as floats. The
//! echo must carry the value asked for, else [`GcsError::ParamRefused`] (the vehicle echoes
//! the old value when it refuses one).

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use mavlink::dialects::common::MavMessage;
use mavlink::{MavlinkVersion, Message};

use crate::plan::PlanItem;
use crate::tlog::{self, TlogWriter};

/// Message ids (common.xml) the client sends or reacts to.
pub mod id {
    /// HEARTBEAT.
    pub const HEARTBEAT: u32 = 0;
    /// PARAM_REQUEST_READ.
    pub const PARAM_REQUEST_READ: u32 = 20;
    /// PARAM_SET.
    pub const PARAM_SET: u32 = 23;
    /// MISSION_COUNT.
    pub const MISSION_COUNT: u32 = 44;
    /// MISSION_ACK.
    pub const MISSION_ACK: u32 = 47;
    /// MISSION_ITEM_INT.
    pub const MISSION_ITEM_INT: u32 = 73;
    /// COMMAND_LONG.
    pub const COMMAND_LONG: u32 = 76;
}

/// `MAV_CMD` values used here.
pub mod cmd {
    /// MAV_CMD_DO_SET_MODE (param1 base mode, param2 PX4 main mode, param3 PX4 sub mode).
    pub const DO_SET_MODE: u16 = 176;
    /// MAV_CMD_MISSION_START (param1 first item, param2 last item).
    pub const MISSION_START: u16 = 300;
    /// MAV_CMD_COMPONENT_ARM_DISARM (param1 1 arm / 0 disarm).
    pub const COMPONENT_ARM_DISARM: u16 = 400;
    /// MAV_CMD_SET_MESSAGE_INTERVAL (param1 message id, param2 interval µs).
    pub const SET_MESSAGE_INTERVAL: u16 = 511;
}

/// `MAV_PARAM_TYPE_INT32`.
pub const PARAM_TYPE_INT32: u8 = 6;
/// `MAV_PARAM_TYPE_REAL32`.
pub const PARAM_TYPE_REAL32: u8 = 9;
/// `MAV_MODE_FLAG_SAFETY_ARMED`.
pub const MODE_FLAG_ARMED: u8 = 128;
/// `MAV_LANDED_STATE_ON_GROUND`.
pub const LANDED_ON_GROUND: u8 = 1;
/// `MAV_LANDED_STATE_IN_AIR`.
pub const LANDED_IN_AIR: u8 = 2;

/// Client configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct GcsClientConfig {
    /// Local UDP address to bind (port 0 = any). Default 127.0.0.1:0.
    pub bind: SocketAddr,
    /// The autopilot's ground-station UDP address, if known (we talk first); else we wait
    /// for the vehicle to send to `bind` and answer it. Default None.
    pub vehicle: Option<SocketAddr>,
    /// Our system id. Default 255 (QGroundControl's).
    pub system_id: u8,
    /// Our component id. Default 190 (`MAV_COMP_ID_MISSIONPLANNER`).
    pub component_id: u8,
    /// The vehicle's (system, component). Default (1, 1).
    pub target: (u8, u8),
    /// Heartbeat period in simulated time, s. Default 1.
    pub heartbeat_sim_period_s: f64,
    /// Where to record every received frame (tlog). Default None.
    pub tlog: Option<PathBuf>,
}

impl Default for GcsClientConfig {
    fn default() -> Self {
        Self {
            bind: SocketAddr::from(([127, 0, 0, 1], 0)),
            vehicle: None,
            system_id: 255,
            component_id: 190,
            target: (1, 1),
            heartbeat_sim_period_s: 1.0,
            tlog: None,
        }
    }
}

/// What went wrong talking to the vehicle.
#[derive(Debug, thiserror::Error)]
pub enum GcsError {
    /// A socket or file error.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The tlog could not be written.
    #[error(transparent)]
    Tlog(#[from] tlog::TlogError),
    /// No answer in time.
    #[error("timed out after {timeout_s:.1} s waiting for {what}")]
    Timeout {
        /// What we waited for.
        what: String,
        /// How long, s (wall clock).
        timeout_s: f64,
    },
    /// A parameter name longer than 16 characters or not ASCII.
    #[error("parameter name {0:?} is not 1..16 ASCII characters")]
    BadParamName(String),
    /// The vehicle echoed another value than the one set.
    #[error("vehicle refused {name} = {wanted}: it still reports {got}")]
    ParamRefused {
        /// Parameter.
        name: String,
        /// Value asked for.
        wanted: f64,
        /// Value echoed.
        got: f64,
    },
    /// A COMMAND_ACK with a result other than ACCEPTED.
    #[error("command {command} refused: MAV_RESULT {result} ({})", mav_result_name(*.result))]
    CommandRefused {
        /// `MAV_CMD`.
        command: u16,
        /// `MAV_RESULT`.
        result: u8,
    },
    /// The mission upload ended with another result than ACCEPTED.
    #[error("mission upload refused: MAV_MISSION_RESULT {0}")]
    MissionRefused(u8),
    /// A mission has more than 65535 items.
    #[error("mission has {0} items (at most 65535)")]
    MissionTooLong(usize),
}

fn mav_result_name(r: u8) -> &'static str {
    match r {
        0 => "ACCEPTED",
        1 => "TEMPORARILY_REJECTED",
        2 => "DENIED",
        3 => "UNSUPPORTED",
        4 => "FAILED",
        5 => "IN_PROGRESS",
        6 => "CANCELLED",
        _ => "unknown",
    }
}

/// What the client knows of the vehicle's state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VehicleView {
    /// Heartbeats received from the target.
    pub heartbeats: u64,
    /// Wall-clock time of the last heartbeat from the target.
    pub last_heartbeat: Option<Instant>,
    /// HEARTBEAT.base_mode.
    pub base_mode: u8,
    /// HEARTBEAT.custom_mode (PX4 layout: main mode byte 2, sub mode byte 3).
    pub custom_mode: u32,
    /// HEARTBEAT.system_status (`MAV_STATE`).
    pub system_status: u8,
    /// Armed flag of the last heartbeat.
    pub armed: bool,
    /// `MAV_LANDED_STATE` of the last EXTENDED_SYS_STATE.
    pub landed_state: Option<u8>,
    /// The pre-arm checks pass (SYS_STATUS health bit `MAV_SYS_STATUS_PREARM_CHECK`, what
    /// QGroundControl and MAVSDK call "ready to arm"); None before a SYS_STATUS.
    pub prearm_ok: Option<bool>,
    /// Newest simulated time seen in telemetry, s.
    pub sim_time_s: f64,
    /// MISSION_CURRENT: (seq, total, mission_state).
    pub mission_current: Option<(u16, u16, u8)>,
    /// Every MISSION_ITEM_REACHED seq, in arrival order.
    pub items_reached: Vec<u16>,
    /// STATUSTEXTs received (text only).
    pub status_texts: Vec<String>,
    /// True once the vehicle has reported `IN_AIR` (or later airborne states).
    pub has_flown: bool,
    /// Time-stamped telemetry messages seen (the clock below).
    pub stamped: u64,
    /// Times the telemetry clock went back (a simulator (re)start; before the first frame
    /// the vehicle stamps telemetry with a wall-clock-driven clock). Each one clears the
    /// [`Telemetry`] series, which then hold one simulation run only.
    pub clock_resets: u32,
}

/// How far back a telemetry stamp must jump to count as a new clock, s (stamps of one tick
/// differ by the ms truncation of `time_boot_ms`).
pub const CLOCK_RESET_S: f64 = 3e-3;

/// Advances the view's simulated time to `t`, or starts a new run when `t` jumps back.
fn stamp(st: &mut SharedState, t: f64) -> f64 {
    st.view.stamped += 1;
    if t + CLOCK_RESET_S < st.view.sim_time_s {
        st.view.clock_resets += 1;
        st.view.sim_time_s = t;
        st.telemetry = Telemetry::default();
    } else if t > st.view.sim_time_s {
        st.view.sim_time_s = t;
    }
    t
}

/// The slung-load telemetry (NAMED_VALUE_FLOAT, DEBUG_VECT, MISSION_CURRENT) keyed by
/// simulated time (s), in arrival order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Telemetry {
    /// NAMED_VALUE_FLOAT by name: (time_boot_ms as s, value).
    pub named: BTreeMap<String, Vec<(f64, f32)>>,
    /// DEBUG_VECT by name: (time_usec as s, [x, y, z]).
    pub vects: BTreeMap<String, Vec<(f64, [f32; 3])>>,
    /// MISSION_CURRENT seq at the newest simulated time seen when it arrived.
    pub mission_seq: Vec<(f64, u16)>,
    /// ATTITUDE_TARGET: (time_boot_ms as s, FRD→NED quaternion [w, x, y, z]).
    pub attitude_target: Vec<(f64, [f32; 4])>,
}

/// Counters of the link.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GcsStats {
    /// Datagrams received.
    pub datagrams: u64,
    /// Frames with a valid CRC.
    pub frames: u64,
    /// Bytes that were not a valid frame (bad start byte, bad CRC, truncated).
    pub garbage_bytes: u64,
    /// Valid frames the crate could not decode (e.g. an enum value it does not know).
    pub undecoded: u64,
    /// Frames recorded in the tlog.
    pub recorded: u64,
    /// Datagrams sent.
    pub sent: u64,
    /// Heartbeats sent.
    pub heartbeats_sent: u64,
}

/// A protocol reply forwarded to the calling thread.
#[derive(Debug, Clone, PartialEq)]
enum Reply {
    ParamValue { name: String, value: f32, ptype: u8 },
    CommandAck { command: u16, result: u8 },
    MissionRequest { seq: u16, mission_type: u8 },
    MissionAck { result: u8, mission_type: u8 },
}

/// The MAVLink 2 frame encoder (sequence numbers shared by both threads).
#[derive(Debug)]
struct Encoder {
    system: u8,
    component: u8,
    seq: u8,
    buf: Vec<u8>,
}

impl Encoder {
    /// One MAVLink 2 frame of `msg_id` with `payload` (full length, untruncated).
    fn frame(&mut self, msg_id: u32, payload: &[u8]) -> &[u8] {
        let id = msg_id.to_le_bytes();
        self.buf.clear();
        self.buf.extend_from_slice(&[
            mavlink::MAV_STX_V2,
            payload.len() as u8,
            0,
            0,
            self.seq,
            self.system,
            self.component,
            id[0],
            id[1],
            id[2],
        ]);
        self.seq = self.seq.wrapping_add(1);
        self.buf.extend_from_slice(payload);
        let crc = mavlink::calculate_crc(&self.buf[1..], MavMessage::extra_crc(msg_id));
        self.buf.extend_from_slice(&crc.to_le_bytes());
        &self.buf
    }
}

/// Payload of our HEARTBEAT: a GCS (type 6), no autopilot (8), active (4).
fn heartbeat_payload() -> [u8; 9] {
    [0, 0, 0, 0, 6, 8, 0, 4, 3]
}

#[derive(Debug)]
struct SharedState {
    view: VehicleView,
    telemetry: Telemetry,
    stats: GcsStats,
    peer: Option<SocketAddr>,
    tlog: Option<TlogWriter<BufWriter<std::fs::File>>>,
    tlog_error: Option<String>,
}

#[derive(Debug)]
struct Shared {
    state: Mutex<SharedState>,
    encoder: Mutex<Encoder>,
    socket: UdpSocket,
    stop: AtomicBool,
    heartbeat_sim_period_s: f64,
    target_system: u8,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panicking holder leaves plain data behind; keep using it.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Shared {
    /// Sends one frame to the vehicle (the configured address or the learned peer).
    fn send(&self, msg_id: u32, payload: &[u8]) -> bool {
        let Some(peer) = lock(&self.state).peer else {
            return false;
        };
        let mut enc = lock(&self.encoder);
        let frame = enc.frame(msg_id, payload);
        let ok = self.socket.send_to(frame, peer).is_ok();
        drop(enc);
        if ok {
            lock(&self.state).stats.sent += 1;
        }
        ok
    }

    fn send_heartbeat(&self) {
        if self.send(id::HEARTBEAT, &heartbeat_payload()) {
            lock(&self.state).stats.heartbeats_sent += 1;
        }
    }
}

/// A connected ground-station client. Dropping it stops the receiver thread and flushes
/// the tlog (call [`GcsClient::close`] to see errors).
#[derive(Debug)]
pub struct GcsClient {
    shared: Arc<Shared>,
    replies: Receiver<Reply>,
    thread: Option<JoinHandle<()>>,
    target: (u8, u8),
    param_types: Mutex<BTreeMap<String, u8>>,
    local: SocketAddr,
}

fn now_unix_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

fn name_of(chars: &[u8]) -> String {
    let end = chars.iter().position(|&c| c == 0).unwrap_or(chars.len());
    String::from_utf8_lossy(&chars[..end]).into_owned()
}

/// Splits a datagram into CRC-checked frames: (raw frame, version, sysid, compid, msg id).
fn frames(bytes: &[u8], mut f: impl FnMut(&[u8], MavlinkVersion, u8, u32), garbage: &mut u64) {
    let mut at = 0;
    while at < bytes.len() {
        let rest = &bytes[at..];
        let Ok(n) = tlog::frame_len(rest) else {
            // Not a frame here: resynchronise on the next start byte.
            let skip = rest[1..]
                .iter()
                .position(|&b| b == mavlink::MAV_STX_V2 || b == mavlink::MAV_STX)
                .map_or(rest.len(), |p| p + 1);
            *garbage += skip as u64;
            at += skip;
            continue;
        };
        let frame = &rest[..n];
        let (version, hdr, sys, msg_id) = if frame[0] == mavlink::MAV_STX {
            (MavlinkVersion::V1, 6, frame[3], u32::from(frame[5]))
        } else {
            let sys = frame[5];
            let id = u32::from_le_bytes([frame[7], frame[8], frame[9], 0]);
            (MavlinkVersion::V2, 10, sys, id)
        };
        let len = usize::from(frame[1]);
        let crc_at = hdr + len;
        let want = u16::from_le_bytes([frame[crc_at], frame[crc_at + 1]]);
        let known = MavMessage::default_message_from_id(msg_id).is_some();
        if known && mavlink::calculate_crc(&frame[1..crc_at], MavMessage::extra_crc(msg_id)) == want
        {
            f(frame, version, sys, msg_id);
            at += n;
        } else if known {
            *garbage += 1;
            at += 1;
        } else {
            // A valid-looking frame of a dialect we do not know: keep it for the log.
            f(frame, version, sys, msg_id);
            at += n;
        }
    }
}

/// Handles one decoded message in the receiver thread.
/// Byte `i` of a (possibly truncated) MAVLink 2 payload: trailing zeros are not sent.
fn byte(payload: &[u8], i: usize) -> u8 {
    payload.get(i).copied().unwrap_or(0)
}

/// Handles one decoded message (`payload`: its raw bytes) in the receiver thread.
fn on_message(
    st: &mut SharedState,
    msg: &MavMessage,
    payload: &[u8],
    from_target: bool,
) -> Option<Reply> {
    let sim_ms = |st: &mut SharedState, ms: u32| stamp(st, f64::from(ms) * 1e-3);
    match msg {
        MavMessage::HEARTBEAT(h) if from_target => {
            let v = &mut st.view;
            v.heartbeats += 1;
            v.last_heartbeat = Some(Instant::now());
            v.base_mode = h.base_mode.bits();
            v.custom_mode = h.custom_mode;
            v.system_status = h.system_status as u8;
            v.armed = v.base_mode & MODE_FLAG_ARMED != 0;
            None
        }
        MavMessage::EXTENDED_SYS_STATE(e) => {
            let ls = e.landed_state as u8;
            st.view.landed_state = Some(ls);
            // IN_AIR, TAKEOFF (3), LANDING (4).
            if (2..=4).contains(&ls) {
                st.view.has_flown = true;
            }
            None
        }
        MavMessage::SYS_STATUS(s) if from_target => {
            // MAV_SYS_STATUS_PREARM_CHECK.
            const PREARM_CHECK: u32 = 0x1000_0000;
            st.view.prearm_ok = Some(s.onboard_control_sensors_health.bits() & PREARM_CHECK != 0);
            None
        }
        MavMessage::ATTITUDE(a) => {
            sim_ms(st, a.time_boot_ms);
            None
        }
        MavMessage::LOCAL_POSITION_NED(l) => {
            sim_ms(st, l.time_boot_ms);
            None
        }
        MavMessage::GLOBAL_POSITION_INT(g) => {
            sim_ms(st, g.time_boot_ms);
            None
        }
        MavMessage::NAMED_VALUE_FLOAT(n) => {
            let t = sim_ms(st, n.time_boot_ms);
            st.telemetry
                .named
                .entry(name_of(&n.name[..]))
                .or_default()
                .push((t, n.value));
            None
        }
        MavMessage::ATTITUDE_TARGET(a) => {
            let t = sim_ms(st, a.time_boot_ms);
            st.telemetry.attitude_target.push((t, a.q));
            None
        }
        MavMessage::DEBUG_VECT(d) => {
            let t = stamp(st, d.time_usec as f64 * 1e-6);
            st.telemetry
                .vects
                .entry(name_of(&d.name[..]))
                .or_default()
                .push((t, [d.x, d.y, d.z]));
            None
        }
        MavMessage::MISSION_CURRENT(m) => {
            // `total` and `mission_state` are MAVLink 2 extensions (read from the payload:
            // the crate is built without its extension fields).
            let total = u16::from_le_bytes([byte(payload, 2), byte(payload, 3)]);
            st.view.mission_current = Some((m.seq, total, byte(payload, 4)));
            let t = st.view.sim_time_s;
            st.telemetry.mission_seq.push((t, m.seq));
            None
        }
        MavMessage::MISSION_ITEM_REACHED(m) => {
            st.view.items_reached.push(m.seq);
            None
        }
        MavMessage::STATUSTEXT(s) => {
            st.view.status_texts.push(name_of(&s.text[..]));
            None
        }
        MavMessage::PARAM_VALUE(p) => Some(Reply::ParamValue {
            name: name_of(&p.param_id[..]),
            value: p.param_value,
            ptype: p.param_type as u8,
        }),
        MavMessage::COMMAND_ACK(a) => Some(Reply::CommandAck {
            command: a.command as u32 as u16,
            result: a.result as u8,
        }),
        // The mission protocol's `mission_type` is an extension: read it from the payload
        // (seq u16, target system, target component, mission_type).
        MavMessage::MISSION_REQUEST_INT(r) => Some(Reply::MissionRequest {
            seq: r.seq,
            mission_type: byte(payload, 4),
        }),
        #[allow(deprecated)]
        MavMessage::MISSION_REQUEST(r) => Some(Reply::MissionRequest {
            seq: r.seq,
            mission_type: byte(payload, 4),
        }),
        // target system, target component, type, mission_type.
        MavMessage::MISSION_ACK(_) => Some(Reply::MissionAck {
            result: byte(payload, 2),
            mission_type: byte(payload, 3),
        }),
        _ => None,
    }
}

fn receiver(shared: Arc<Shared>, replies: Sender<Reply>) {
    let mut buf = [0u8; 2048];
    let mut next_wall_hb = Instant::now();
    let mut next_sim_hb = 0.0_f64;
    let mut next_flush = Instant::now() + Duration::from_secs(1);
    while !shared.stop.load(Ordering::Relaxed) {
        let got = shared.socket.recv_from(&mut buf);
        let now_us = now_unix_us();
        let mut sim_t = None;
        if let Ok((n, src)) = got {
            let mut st = lock(&shared.state);
            st.stats.datagrams += 1;
            let mut garbage = 0;
            let mut out: Vec<Reply> = Vec::new();
            let target = shared.target_system;
            frames(
                &buf[..n],
                |frame, version, sys, msg_id| {
                    if st.peer.is_none() && u32::from(sys) == u32::from(target) {
                        st.peer = Some(src);
                    }
                    if let Some(w) = st.tlog.as_mut() {
                        match w.write_frame(now_us, frame) {
                            Ok(()) => st.stats.recorded += 1,
                            Err(e) => {
                                st.tlog_error = Some(e.to_string());
                                st.tlog = None;
                            }
                        }
                    }
                    st.stats.frames += 1;
                    let hdr = if version == MavlinkVersion::V1 { 6 } else { 10 };
                    let payload = &frame[hdr..hdr + usize::from(frame[1])];
                    match MavMessage::parse(version, msg_id, payload) {
                        Ok(m) => {
                            if let Some(r) = on_message(&mut st, &m, payload, sys == target) {
                                out.push(r);
                            }
                        }
                        Err(_) => st.stats.undecoded += 1,
                    }
                },
                &mut garbage,
            );
            st.stats.garbage_bytes += garbage;
            sim_t = Some(st.view.sim_time_s);
            drop(st);
            for r in out {
                // The caller may have gone; the view still updates.
                let _ = replies.send(r);
            }
        }
        let wall = Instant::now();
        let sim_due = sim_t.is_some_and(|t| t >= next_sim_hb);
        if wall >= next_wall_hb || sim_due {
            shared.send_heartbeat();
            next_wall_hb = wall + Duration::from_secs(1);
            if let Some(t) = sim_t {
                next_sim_hb = t + shared.heartbeat_sim_period_s;
            }
        }
        if wall >= next_flush {
            next_flush = wall + Duration::from_secs(1);
            let mut st = lock(&shared.state);
            if let Some(w) = st.tlog.as_mut() {
                if let Err(e) = w.flush() {
                    st.tlog_error = Some(e.to_string());
                }
            }
        }
    }
}

/// Receive buffer asked for, bytes: at `--speed 0` the vehicle streams a few hundred
/// telemetry messages per simulated second at ~250 simulated seconds per wall second, so
/// the default (≈ 200 kB, a few hundred datagrams) would overflow on any scheduling hiccup.
/// The kernel caps it at `net.core.rmem_max`.
pub const RECV_BUFFER_BYTES: usize = 8 << 20;

/// A UDP socket bound to `addr` with a large receive buffer.
fn bind_udp(addr: SocketAddr) -> std::io::Result<UdpSocket> {
    use socket2::{Domain, Protocol, Socket, Type};
    let s = Socket::new(Domain::for_address(addr), Type::DGRAM, Some(Protocol::UDP))?;
    // Best effort: a smaller buffer only risks lost telemetry, which is counted.
    let _ = s.set_recv_buffer_size(RECV_BUFFER_BYTES);
    s.bind(&addr.into())?;
    Ok(s.into())
}

/// Encodes `name` as a MAVLink `char[16]` parameter id.
fn param_id(name: &str) -> Result<[u8; 16], GcsError> {
    if name.is_empty() || name.len() > 16 || !name.is_ascii() {
        return Err(GcsError::BadParamName(name.to_string()));
    }
    let mut id = [0u8; 16];
    id[..name.len()].copy_from_slice(name.as_bytes());
    Ok(id)
}

/// The wire float of `value` for a parameter of type `ptype` (INT32: the i32's bytes).
pub fn encode_param(value: f64, ptype: u8) -> f32 {
    if ptype == PARAM_TYPE_INT32 {
        f32::from_bits(value.round() as i32 as u32)
    } else {
        value as f32
    }
}

/// The value a PARAM_VALUE's float field carries for type `ptype`.
pub fn decode_param(wire: f32, ptype: u8) -> f64 {
    if ptype == PARAM_TYPE_INT32 {
        f64::from(wire.to_bits() as i32)
    } else {
        f64::from(wire)
    }
}

/// MISSION_ITEM_INT payload (common.xml order: param1..4, x, y, z, seq, command,
/// target_system, target_component, frame, current, autocontinue, mission_type).
fn mission_item_payload(seq: u16, it: &PlanItem, target: (u8, u8), mission_type: u8) -> [u8; 38] {
    let mut p = [0u8; 38];
    for (i, v) in [it.param1, it.param2, it.param3, it.param4]
        .iter()
        .enumerate()
    {
        p[4 * i..4 * i + 4].copy_from_slice(&v.to_le_bytes());
    }
    let (x, y) = if crate::plan::is_global_frame(it.frame) {
        (it.x_e7(), it.y_e7())
    } else {
        // Local frames carry metres ×1e4 in MISSION_ITEM_INT.
        (
            (it.x_lat_deg * 1e4).round() as i32,
            (it.y_lon_deg * 1e4).round() as i32,
        )
    };
    p[16..20].copy_from_slice(&x.to_le_bytes());
    p[20..24].copy_from_slice(&y.to_le_bytes());
    p[24..28].copy_from_slice(&it.z_m.to_le_bytes());
    p[28..30].copy_from_slice(&seq.to_le_bytes());
    p[30..32].copy_from_slice(&it.command.to_le_bytes());
    p[32] = target.0;
    p[33] = target.1;
    p[34] = it.frame;
    p[35] = u8::from(it.current);
    p[36] = u8::from(it.autocontinue);
    p[37] = mission_type;
    p
}

impl GcsClient {
    /// Binds the socket, opens the tlog and starts the receiver thread.
    pub fn connect(cfg: &GcsClientConfig) -> Result<Self, GcsError> {
        let socket = bind_udp(cfg.bind).map_err(|source| GcsError::Io {
            what: format!("bind udp {}", cfg.bind),
            source,
        })?;
        let local = socket.local_addr().map_err(|source| GcsError::Io {
            what: "local address".into(),
            source,
        })?;
        socket
            .set_read_timeout(Some(Duration::from_millis(20)))
            .map_err(|source| GcsError::Io {
                what: "socket timeout".into(),
                source,
            })?;
        let tlog = match &cfg.tlog {
            Some(p) => Some(TlogWriter::create(p)?),
            None => None,
        };
        let shared = Arc::new(Shared {
            state: Mutex::new(SharedState {
                view: VehicleView::default(),
                telemetry: Telemetry::default(),
                stats: GcsStats::default(),
                peer: cfg.vehicle,
                tlog,
                tlog_error: None,
            }),
            encoder: Mutex::new(Encoder {
                system: cfg.system_id,
                component: cfg.component_id,
                seq: 0,
                buf: Vec::with_capacity(300),
            }),
            socket,
            stop: AtomicBool::new(false),
            heartbeat_sim_period_s: cfg.heartbeat_sim_period_s.max(1e-3),
            target_system: cfg.target.0,
        });
        let (tx, rx) = mpsc::channel();
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("gcs-rx".into())
            .spawn(move || receiver(s, tx))
            .map_err(|source| GcsError::Io {
                what: "spawn the receiver thread".into(),
                source,
            })?;
        Ok(Self {
            shared,
            replies: rx,
            thread: Some(thread),
            target: cfg.target,
            param_types: Mutex::new(BTreeMap::new()),
            local,
        })
    }

    /// The local UDP address (give it to the autopilot as its ground-station remote).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// A copy of the vehicle view.
    pub fn view(&self) -> VehicleView {
        lock(&self.shared.state).view.clone()
    }

    /// The link counters.
    pub fn stats(&self) -> GcsStats {
        lock(&self.shared.state).stats
    }

    /// A copy of the telemetry series so far.
    pub fn telemetry(&self) -> Telemetry {
        lock(&self.shared.state).telemetry.clone()
    }

    /// Waits (wall clock) until `pred` holds for the view; polls every 2 ms.
    pub fn wait_for(
        &self,
        what: &str,
        timeout: Duration,
        mut pred: impl FnMut(&VehicleView) -> bool,
    ) -> Result<VehicleView, GcsError> {
        let end = Instant::now() + timeout;
        loop {
            let v = self.view();
            if pred(&v) {
                return Ok(v);
            }
            if Instant::now() >= end {
                return Err(GcsError::Timeout {
                    what: what.to_string(),
                    timeout_s: timeout.as_secs_f64(),
                });
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Waits for the first heartbeat of the vehicle (and learns its address).
    pub fn wait_vehicle(&self, timeout: Duration) -> Result<VehicleView, GcsError> {
        self.wait_for("the vehicle's HEARTBEAT", timeout, |v| v.heartbeats > 0)
    }

    fn drain(&self) {
        while self.replies.try_recv().is_ok() {}
    }

    /// Waits for a reply accepted by `pick`, resending with `resend` every `retry`.
    fn exchange<T>(
        &self,
        what: &str,
        timeout: Duration,
        retry: Duration,
        mut resend: impl FnMut(),
        mut pick: impl FnMut(&Reply) -> Option<T>,
    ) -> Result<T, GcsError> {
        let end = Instant::now() + timeout;
        resend();
        let mut next = Instant::now() + retry;
        loop {
            let now = Instant::now();
            if now >= end {
                return Err(GcsError::Timeout {
                    what: what.to_string(),
                    timeout_s: timeout.as_secs_f64(),
                });
            }
            match self
                .replies
                .recv_timeout(next.min(end).saturating_duration_since(now))
            {
                Ok(r) => {
                    if let Some(v) = pick(&r) {
                        return Ok(v);
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    if Instant::now() >= next {
                        resend();
                        next = Instant::now() + retry;
                    }
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(GcsError::Timeout {
                        what: format!("{what} (receiver stopped)"),
                        timeout_s: 0.0,
                    })
                }
            }
        }
    }

    /// Reads a parameter by name: (value, wire type).
    pub fn param_read(&self, name: &str, timeout: Duration) -> Result<(f64, u8), GcsError> {
        let pid = param_id(name)?;
        let mut p = [0u8; 20];
        p[0..2].copy_from_slice(&(-1i16).to_le_bytes());
        p[2] = self.target.0;
        p[3] = self.target.1;
        p[4..20].copy_from_slice(&pid);
        self.drain();
        let shared = self.shared.clone();
        let (value, ptype) = self.exchange(
            &format!("PARAM_VALUE {name}"),
            timeout,
            Duration::from_millis(300),
            || {
                shared.send(id::PARAM_REQUEST_READ, &p);
            },
            |r| param_value_named(r, name),
        )?;
        lock(&self.param_types).insert(name.to_string(), ptype);
        Ok((decode_param(value, ptype), ptype))
    }

    /// Sets a parameter and checks the echo; returns the value the vehicle reports.
    pub fn param_set(&self, name: &str, value: f64, timeout: Duration) -> Result<f64, GcsError> {
        let known = lock(&self.param_types).get(name).copied();
        let ptype = match known {
            Some(t) => t,
            None => self.param_read(name, timeout)?.1,
        };
        let pid = param_id(name)?;
        let wire = encode_param(value, ptype);
        let mut p = [0u8; 23];
        p[0..4].copy_from_slice(&wire.to_le_bytes());
        p[4] = self.target.0;
        p[5] = self.target.1;
        p[6..22].copy_from_slice(&pid);
        p[22] = ptype;
        self.drain();
        let shared = self.shared.clone();
        let (got, gtype) = self.exchange(
            &format!("PARAM_VALUE echo of {name}"),
            timeout,
            Duration::from_millis(500),
            || {
                shared.send(id::PARAM_SET, &p);
            },
            |r| param_value_named(r, name),
        )?;
        let got = decode_param(got, gtype);
        let wanted = decode_param(wire, ptype);
        if got.to_bits() != wanted.to_bits() && got != wanted {
            return Err(GcsError::ParamRefused {
                name: name.to_string(),
                wanted: value,
                got,
            });
        }
        Ok(got)
    }

    /// Sends COMMAND_LONG and waits for its COMMAND_ACK (resent with `confirmation` + 1).
    pub fn command_long(
        &self,
        command: u16,
        params: [f32; 7],
        timeout: Duration,
    ) -> Result<(), GcsError> {
        let mut confirmation = 0u8;
        let target = self.target;
        self.drain();
        let shared = self.shared.clone();
        let result = self.exchange(
            &format!("COMMAND_ACK of command {command}"),
            timeout,
            Duration::from_millis(500),
            || {
                let mut p = [0u8; 33];
                for (i, v) in params.iter().enumerate() {
                    p[4 * i..4 * i + 4].copy_from_slice(&v.to_le_bytes());
                }
                p[28..30].copy_from_slice(&command.to_le_bytes());
                p[30] = target.0;
                p[31] = target.1;
                p[32] = confirmation;
                confirmation = confirmation.saturating_add(1);
                shared.send(id::COMMAND_LONG, &p);
            },
            |r| match r {
                // IN_PROGRESS (5) is not final.
                Reply::CommandAck { command: c, result } if *c == command && *result != 5 => {
                    Some(*result)
                }
                _ => None,
            },
        )?;
        if result == 0 {
            Ok(())
        } else {
            Err(GcsError::CommandRefused { command, result })
        }
    }

    /// Arms (`true`) or disarms the vehicle.
    pub fn arm(&self, arm: bool, timeout: Duration) -> Result<(), GcsError> {
        let p1 = if arm { 1.0 } else { 0.0 };
        self.command_long(
            cmd::COMPONENT_ARM_DISARM,
            [p1, 0., 0., 0., 0., 0., 0.],
            timeout,
        )
    }

    /// DO_SET_MODE to a PX4 (main, sub) mode.
    pub fn set_px4_mode(&self, main: u8, sub: u8, timeout: Duration) -> Result<(), GcsError> {
        self.command_long(
            cmd::DO_SET_MODE,
            [1.0, f32::from(main), f32::from(sub), 0., 0., 0., 0.],
            timeout,
        )
    }

    /// MISSION_START (0, 0): the whole mission from the first item.
    pub fn mission_start(&self, timeout: Duration) -> Result<(), GcsError> {
        self.command_long(cmd::MISSION_START, [0.0; 7], timeout)
    }

    /// SET_MESSAGE_INTERVAL: stream `msg_id` every `interval_us` (0 default, −1 off).
    pub fn set_message_interval(
        &self,
        msg_id: u32,
        interval_us: f32,
        timeout: Duration,
    ) -> Result<(), GcsError> {
        self.command_long(
            cmd::SET_MESSAGE_INTERVAL,
            [msg_id as f32, interval_us, 0., 0., 0., 0., 0.],
            timeout,
        )
    }

    /// Uploads `items` (MISSION_COUNT → MISSION_ITEM_INT per request → MISSION_ACK).
    pub fn upload_mission(&self, items: &[PlanItem], timeout: Duration) -> Result<(), GcsError> {
        self.upload_plan(items, 0, timeout)
    }

    /// Uploads `items` as a plan of `mission_type` (0 mission, 1 fence, 2 rally).
    pub fn upload_plan(
        &self,
        items: &[PlanItem],
        mission_type: u8,
        timeout: Duration,
    ) -> Result<(), GcsError> {
        let count =
            u16::try_from(items.len()).map_err(|_| GcsError::MissionTooLong(items.len()))?;
        let target = self.target;
        let mut count_p = [0u8; 5];
        count_p[0..2].copy_from_slice(&count.to_le_bytes());
        count_p[2] = target.0;
        count_p[3] = target.1;
        count_p[4] = mission_type;
        self.drain();
        let end = Instant::now() + timeout;
        let shared = self.shared.clone();
        let mut started = false;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            // Resend MISSION_COUNT until the first request arrives; after that the vehicle
            // drives the exchange (it re-requests items it did not get).
            let r = self.exchange(
                "MISSION_REQUEST_INT / MISSION_ACK",
                left,
                Duration::from_millis(if started { 3000 } else { 500 }),
                || {
                    if !started {
                        shared.send(id::MISSION_COUNT, &count_p);
                    }
                },
                |r| match r {
                    Reply::MissionRequest {
                        mission_type: t, ..
                    }
                    | Reply::MissionAck {
                        mission_type: t, ..
                    } if *t == mission_type => Some(r.clone()),
                    _ => None,
                },
            )?;
            match r {
                Reply::MissionRequest { seq, .. } => {
                    started = true;
                    if let Some(it) = items.get(usize::from(seq)) {
                        shared.send(
                            id::MISSION_ITEM_INT,
                            &mission_item_payload(seq, it, target, mission_type),
                        );
                    }
                }
                Reply::MissionAck { result: 0, .. } => return Ok(()),
                Reply::MissionAck { result, .. } => return Err(GcsError::MissionRefused(result)),
                _ => {}
            }
        }
    }

    /// Stops the receiver, flushes the tlog; returns the counters.
    pub fn close(mut self) -> Result<GcsStats, GcsError> {
        self.stop_thread();
        let mut st = lock(&self.shared.state);
        if let Some(w) = st.tlog.as_mut() {
            w.flush()?;
        }
        st.tlog = None;
        if let Some(e) = st.tlog_error.take() {
            return Err(GcsError::Io {
                what: "write the tlog".into(),
                source: std::io::Error::other(e),
            });
        }
        Ok(st.stats)
    }

    fn stop_thread(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for GcsClient {
    fn drop(&mut self) {
        self.stop_thread();
        if let Some(w) = lock(&self.shared.state).tlog.as_mut() {
            let _ = w.flush();
        }
    }
}

/// The tlog path inside an output directory.
pub fn tlog_path(dir: &Path) -> PathBuf {
    dir.join("flight.tlog")
}

/// The (wire value, type) of a PARAM_VALUE reply for parameter `name`, else `None`.
fn param_value_named(r: &Reply, name: &str) -> Option<(f32, u8)> {
    match r {
        Reply::ParamValue {
            name: n,
            value,
            ptype,
        } if n == name => Some((*value, *ptype)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn int32_params_travel_bytewise_and_reals_as_floats() {
        // Given an integer parameter value 2, When encoded as INT32, Then the float's bits
        // are the i32's (not 2.0), and decoding gives 2 back; REAL32 is a plain cast.
        let w = encode_param(2.0, PARAM_TYPE_INT32);
        assert_eq!(w.to_bits(), 2);
        assert_eq!(decode_param(w, PARAM_TYPE_INT32), 2.0);
        let w = encode_param(-7.0, PARAM_TYPE_INT32);
        assert_eq!(decode_param(w, PARAM_TYPE_INT32), -7.0);
        let w = encode_param(0.1, PARAM_TYPE_REAL32);
        assert_eq!(w, 0.1f32);
        assert_eq!(decode_param(w, PARAM_TYPE_REAL32), f64::from(0.1f32));
    }

    #[test]
    fn encoded_frames_decode_with_the_crate() {
        // Given our hand-built COMMAND_LONG and MISSION_ITEM_INT frames, When parsed by the
        // mavlink crate, Then every field reads back.
        let mut enc = Encoder {
            system: 255,
            component: 190,
            seq: 7,
            buf: Vec::new(),
        };
        let item = PlanItem::global_rel(16, 47.3979219, 8.5458597, 15.0);
        let frame = enc.frame(
            id::MISSION_ITEM_INT,
            &mission_item_payload(3, &item, (1, 1), 0),
        );
        let mut got = Vec::new();
        let mut garbage = 0;
        frames(
            frame,
            |f, v, s, m| got.push((f.to_vec(), v, s, m)),
            &mut garbage,
        );
        assert_eq!(garbage, 0);
        assert_eq!(got.len(), 1);
        let (f, v, s, m) = &got[0];
        assert_eq!((*s, *m), (255, id::MISSION_ITEM_INT));
        let msg = MavMessage::parse(*v, *m, &f[10..10 + usize::from(f[1])]).unwrap();
        let MavMessage::MISSION_ITEM_INT(mi) = msg else {
            panic!("{msg:?}")
        };
        assert_eq!(mi.seq, 3);
        assert_eq!(mi.x, 473979219);
        assert_eq!(mi.y, 85458597);
        assert_eq!(mi.z, 15.0);
        assert_eq!(mi.command as u32, 16);
        assert_eq!(mi.target_system, 1);
        assert_eq!(mi.autocontinue, 1);

        let mut p = [0u8; 33];
        p[0..4].copy_from_slice(&1.0f32.to_le_bytes());
        p[28..30].copy_from_slice(&cmd::COMPONENT_ARM_DISARM.to_le_bytes());
        p[30] = 1;
        p[31] = 1;
        let frame = enc.frame(id::COMMAND_LONG, &p).to_vec();
        let msg = MavMessage::parse(MavlinkVersion::V2, id::COMMAND_LONG, &frame[10..43]).unwrap();
        let MavMessage::COMMAND_LONG(c) = msg else {
            panic!("{msg:?}")
        };
        assert_eq!(c.command as u32, 400);
        assert_eq!(c.param1, 1.0);
        assert_eq!(frame[4], 8, "sequence numbers advance");
    }

    #[test]
    fn the_autopilot_decodes_what_we_send() {
        // Given every request this client sends, When fed to the autopilot's own GCS
        // decoder, Then it reads the same fields (a cross-check of the hand-built payloads).
        use autopilot::gcs::messages::GcsInbound;
        use autopilot::link::gcs_codec::GcsCodec;
        use autopilot::mission::MissionMsg;
        let mut enc = Encoder {
            system: 255,
            component: 190,
            seq: 0,
            buf: Vec::new(),
        };
        let decode = |frame: Vec<u8>| {
            let mut codec = GcsCodec::new(1, 1);
            let mut got = Vec::new();
            codec.decode_datagram(&frame, |r| got.push(r.expect("decodes")));
            assert_eq!(got.len(), 1);
            assert_eq!(got[0].system, 255);
            got.remove(0)
        };
        // PARAM_SET of an INT32 parameter: the value travels bytewise.
        let mut p = [0u8; 23];
        p[0..4].copy_from_slice(&encode_param(2.0, PARAM_TYPE_INT32).to_le_bytes());
        p[4] = 1;
        p[5] = 1;
        p[6..22].copy_from_slice(&param_id("ESO_METHOD").unwrap());
        p[22] = PARAM_TYPE_INT32;
        let d = decode(enc.frame(id::PARAM_SET, &p).to_vec());
        let GcsInbound::ParamSet {
            name,
            value,
            param_type,
        } = d.msg
        else {
            panic!("{:?}", d.msg)
        };
        assert_eq!(name.as_str(), "ESO_METHOD");
        assert_eq!(value.to_bits(), 2);
        assert_eq!(param_type, PARAM_TYPE_INT32);
        assert_eq!(d.target, Some((1, 1)));
        // MISSION_COUNT and MISSION_ITEM_INT.
        let d = decode(enc.frame(id::MISSION_COUNT, &[7, 0, 1, 1, 0]).to_vec());
        assert!(
            matches!(
                d.msg,
                GcsInbound::Mission(MissionMsg::Count {
                    count: 7,
                    mission_type: 0
                })
            ),
            "{:?}",
            d.msg
        );
        let item = PlanItem::global_rel(22, 47.397742, 8.545594, 15.0);
        let d = decode(
            enc.frame(
                id::MISSION_ITEM_INT,
                &mission_item_payload(0, &item, (1, 1), 0),
            )
            .to_vec(),
        );
        let GcsInbound::Mission(MissionMsg::Item(it)) = d.msg else {
            panic!("{:?}", d.msg)
        };
        assert_eq!((it.seq, it.command, it.frame), (0, 22, 3));
        assert_eq!((it.x, it.y, it.z), (473977420, 85455940, 15.0));
        // COMMAND_LONG arm.
        let mut p = [0u8; 33];
        p[0..4].copy_from_slice(&1.0f32.to_le_bytes());
        p[28..30].copy_from_slice(&cmd::COMPONENT_ARM_DISARM.to_le_bytes());
        p[30] = 1;
        p[31] = 1;
        let d = decode(enc.frame(id::COMMAND_LONG, &p).to_vec());
        let GcsInbound::Command(c) = d.msg else {
            panic!("{:?}", d.msg)
        };
        assert_eq!(c.command, 400);
        assert_eq!(c.params[0], 1.0);
        // Our HEARTBEAT: a ground station.
        let d = decode(enc.frame(id::HEARTBEAT, &heartbeat_payload()).to_vec());
        assert!(
            matches!(d.msg, GcsInbound::Heartbeat { mav_type: 6, .. }),
            "{:?}",
            d.msg
        );
    }

    #[test]
    fn garbage_and_bad_crc_are_skipped() {
        let mut enc = Encoder {
            system: 1,
            component: 1,
            seq: 0,
            buf: Vec::new(),
        };
        let good = enc.frame(id::HEARTBEAT, &heartbeat_payload()).to_vec();
        let mut bad = good.clone();
        let n = bad.len();
        bad[n - 1] ^= 0xFF;
        let mut bytes = vec![0x00, 0x12];
        bytes.extend_from_slice(&bad);
        bytes.extend_from_slice(&good);
        let mut got = 0;
        let mut garbage = 0;
        frames(&bytes, |_, _, _, _| got += 1, &mut garbage);
        assert_eq!(got, 1);
        assert!(garbage >= 2);
    }
}
