//! # The flight log: one ULog per arming, as bytes (no file, no clock)
//!
//! Inputs, once per control tick: a [`LogSample`] (vehicle clock in µs, paper frames inside)
//! with the parameter registry and the wall-clock unix time (for the log's info only);
//! parameter changes ([`FlightLog::params_changed`]) and STATUSTEXTs
//! ([`FlightLog::status_text`]) as they happen. Output: the log's bytes, taken in chunks
//! ([`FlightLog::take_chunk`]) that always end on a message boundary, and a [`Transition`]
//! when a log starts (arming) or ends (the tick after disarming, so the disarm's STATUSTEXT
//! is in it). The shell writes the chunks to a file ([`super::sink`]).
//!
//! A log: the 16-byte header (start timestamp = the arming tick), 'B' flag bits (compat bit
//! DEFAULT_PARAMETERS: the log carries 'Q' defaults), one 'F' per topic
//! ([`super::topics`], `estimator_states` included), 'I' infos (`sys_name`, `ver_sw`,
//! `ver_sw_release`, `ver_hw`, `sys_os_name`, `sys_toolchain`, `time_ref_utc`, and
//! `log_start_utc`), every parameter's value at arming ('P', `int32_t` or `float` by its
//! MAVLink type) and default ('Q'), the subscriptions ('A', multi_id 0), the STATUSTEXTs of
//! the second before arming, then data: the control-rate topics every `interval_us`
//! (0 = every tick), `vehicle_status` every `status_interval_us`, a 'P' for each parameter
//! that changed, an 'L' per STATUSTEXT (its MAVLink severity as the level), an 'S' sync
//! every second, and a last `vehicle_status` (disarmed) at the disarm.
//!
//! Timestamps are the vehicle clock (simulation time; monotonic, also across a simulator
//! restart), so a log of a lockstep flight reads exactly like one flown in real time.

use std::collections::VecDeque;

use super::encode::{self, ParamValue};
use super::topics::{self, id, LogSample};
use crate::commander::status::StatusText;
use crate::params::{ParamKind, ParamRegistry};
use hil_wire::GeoOrigin;

/// Flush a chunk when it holds this many bytes.
pub const CHUNK_BYTES: usize = 32 * 1024;
/// ... or when it spans this much vehicle time, µs.
pub const CHUNK_SPAN_US: u64 = 250_000;
/// STATUSTEXTs kept while no log is open, written at the next arming if at most this old, µs.
const PRE_ARM_TEXT_US: u64 = 1_000_000;
/// At most this many of them.
const PRE_ARM_TEXTS: usize = 16;
/// A topic is due this close before its time, µs (rounding of the µs clock).
const DUE_SLACK_US: u64 = 10;
/// A sync message every this long, µs.
const SYNC_EVERY_US: u64 = 1_000_000;

/// How the log is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogConfig {
    /// Interval of the control-rate topics, µs; 0 = every control tick.
    pub interval_us: u64,
    /// Interval of `vehicle_status`, µs. Default 200 000 (5 Hz).
    pub status_interval_us: u64,
    /// The local origin (`vehicle_local_position.ref_*`).
    pub origin: GeoOrigin,
    /// Our MAVLink system and component ids (`vehicle_status`).
    pub ids: (u8, u8),
}

impl Default for LogConfig {
    fn default() -> Self {
        Self {
            interval_us: 0,
            status_interval_us: 200_000,
            origin: GeoOrigin::default(),
            ids: (1, 1),
        }
    }
}

/// What a tick did to the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// Nothing new.
    None,
    /// A log started (its header is in the buffer): open a file.
    Opened,
    /// The log ended (its last bytes are in the buffer): write them and close the file.
    Closed,
}

/// Bytes of the log, ending on a message boundary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunk {
    /// The bytes.
    pub bytes: Vec<u8>,
    /// Vehicle time covered, µs (first and last tick written into it).
    pub span_us: (u64, u64),
}

/// Counters of the logger.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LogCounters {
    /// Logs started.
    pub logs: u64,
    /// Data messages ('D') written.
    pub data_messages: u64,
    /// Parameter changes written.
    pub param_changes: u64,
    /// Logged strings written.
    pub strings: u64,
}

#[derive(Debug, Clone)]
struct OpenLog {
    armed_time_us: u64,
    next_due_us: u64,
    next_status_us: u64,
    next_sync_us: u64,
    last_us: u64,
    /// The parameter values last written.
    params: Vec<f64>,
    max_collective_n: f64,
    estimator_subscribed: bool,
    /// Disarmed: closes at the next tick.
    closing: bool,
}

/// The flight log.
#[derive(Debug)]
pub struct FlightLog {
    cfg: LogConfig,
    buf: Vec<u8>,
    open: Option<OpenLog>,
    chunk_first_us: Option<u64>,
    texts: VecDeque<(u64, StatusText)>,
    counters: LogCounters,
}

/// `YYYY-MM-DDTHH:MM:SSZ` of a unix time in µs (proleptic Gregorian, UTC).
pub fn utc_string(unix_us: u64) -> String {
    let (y, mo, d, h, mi, s) = utc_fields(unix_us);
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}Z")
}

/// (year, month, day, hour, minute, second) of a unix time in µs, UTC.
pub fn utc_fields(unix_us: u64) -> (i64, u32, u32, u32, u32, u32) {
    let secs = (unix_us / 1_000_000) as i64;
    let days = secs.div_euclid(86_400);
    let sod = secs.rem_euclid(86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (
        y,
        m,
        d,
        (sod / 3600) as u32,
        (sod / 60 % 60) as u32,
        (sod % 60) as u32,
    )
}

fn param_value(kind: ParamKind, v: f64) -> ParamValue {
    match kind {
        ParamKind::Int => {
            ParamValue::Int(v.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32)
        }
        ParamKind::Float => ParamValue::Float(v as f32),
    }
}

impl FlightLog {
    /// A logger that writes nothing until the vehicle arms.
    pub fn new(cfg: LogConfig) -> Self {
        Self {
            cfg,
            buf: Vec::with_capacity(2 * CHUNK_BYTES),
            open: None,
            chunk_first_us: None,
            texts: VecDeque::with_capacity(PRE_ARM_TEXTS),
            counters: LogCounters::default(),
        }
    }

    /// A log is being written.
    pub fn is_open(&self) -> bool {
        self.open.is_some()
    }

    /// Counters so far.
    pub fn counters(&self) -> LogCounters {
        self.counters
    }

    /// Bytes waiting in the buffer.
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// One control tick: opens a log at arming, writes the due topics, closes at the tick
    /// after disarming. `unix_us` (wall clock, 0 = unknown) only goes into the log's info.
    pub fn step(&mut self, s: &LogSample, reg: &ParamRegistry, unix_us: u64) -> Transition {
        if self.open.as_ref().is_some_and(|o| o.closing) {
            self.open = None;
            return Transition::Closed;
        }
        let armed = s.status.armed;
        match (armed, self.open.is_some()) {
            (true, false) => {
                self.start(s, reg, unix_us);
                self.write_due(s);
                Transition::Opened
            }
            (true, true) => {
                self.write_due(s);
                Transition::None
            }
            (false, true) => {
                // The last status says disarmed; the file closes at the next tick.
                self.write_status(s);
                if let Some(o) = self.open.as_mut() {
                    o.closing = true;
                }
                Transition::None
            }
            (false, false) => Transition::None,
        }
    }

    /// Ends the log now (process exit): true if one was open (its last bytes are in the
    /// buffer).
    pub fn close_now(&mut self) -> bool {
        self.open.take().is_some()
    }

    /// Writes a 'P' for every parameter whose value differs from the one last logged
    /// (call after an accepted PARAM_SET; `now_us` on the vehicle clock).
    pub fn params_changed(&mut self, now_us: u64, reg: &ParamRegistry) {
        let Some(o) = self.open.as_mut() else { return };
        let mut changed = 0;
        for (i, def, v) in reg.iter() {
            let Some(old) = o.params.get_mut(i) else {
                continue;
            };
            if *old != v {
                *old = v;
                encode::parameter(&mut self.buf, def.name, param_value(def.kind, v));
                changed += 1;
            }
        }
        if changed > 0 {
            self.counters.param_changes += changed;
            self.touch(now_us);
        }
    }

    /// A STATUSTEXT sent at `now_us` (vehicle clock): an 'L' in the open log, else kept for
    /// the next one (at most the second before it starts).
    pub fn status_text(&mut self, now_us: u64, text: &StatusText) {
        if self.open.is_some() {
            encode::logged_string(&mut self.buf, text.severity, now_us, text.as_str());
            self.counters.strings += 1;
            self.touch(now_us);
        } else {
            if self.texts.len() == PRE_ARM_TEXTS {
                self.texts.pop_front();
            }
            self.texts.push_back((now_us, *text));
        }
    }

    /// Whether the buffer should be handed to the file now (size or time since the chunk
    /// started).
    pub fn should_flush(&self, now_us: u64) -> bool {
        self.buf.len() >= CHUNK_BYTES
            || self
                .chunk_first_us
                .is_some_and(|t| now_us.saturating_sub(t) >= CHUNK_SPAN_US)
    }

    /// Takes the buffered bytes, leaving `spare` (cleared) as the new buffer.
    pub fn take_chunk(&mut self, mut spare: Vec<u8>) -> Chunk {
        spare.clear();
        let bytes = std::mem::replace(&mut self.buf, spare);
        let first = self.chunk_first_us.take().unwrap_or(0);
        let last = self.open.as_ref().map_or(first, |o| o.last_us.max(first));
        Chunk {
            bytes,
            span_us: (first, last),
        }
    }

    fn touch(&mut self, now_us: u64) {
        if self.chunk_first_us.is_none() {
            self.chunk_first_us = Some(now_us);
        }
        if let Some(o) = self.open.as_mut() {
            o.last_us = o.last_us.max(now_us);
        }
    }

    fn start(&mut self, s: &LogSample, reg: &ParamRegistry, unix_us: u64) {
        let t = s.timestamp_us;
        let b = &mut self.buf;
        encode::header(b, t);
        let mut compat = [0u8; 8];
        compat[0] = encode::COMPAT_DEFAULT_PARAMETERS;
        encode::flag_bits(b, compat, [0; 8], [0; 3]);
        for topic in topics::ALWAYS.iter().chain([&topics::ESTIMATOR_STATES]) {
            encode::format(b, topic.name, topic.fields);
        }
        encode::info_str(b, "sys_name", "slung-sitl");
        encode::info_str(b, "ver_hw", "SITL");
        encode::info_str(b, "ver_sw", env!("CARGO_PKG_VERSION"));
        encode::info_u32(b, "ver_sw_release", ver_sw_release());
        encode::info_str(b, "sys_os_name", std::env::consts::OS);
        encode::info_str(b, "sys_toolchain", "rustc");
        encode::info_i32(b, "time_ref_utc", 0);
        if unix_us > 0 {
            encode::info_str(b, "log_start_utc", &utc_string(unix_us));
        }
        let mut params = Vec::with_capacity(reg.len());
        for (_, def, v) in reg.iter() {
            encode::parameter(b, def.name, param_value(def.kind, v));
            params.push(v);
        }
        for (_, def, _) in reg.iter() {
            encode::parameter_default(b, 1, def.name, param_value(def.kind, def.default));
        }
        for (i, topic) in topics::ALWAYS.iter().enumerate() {
            encode::subscription(b, 0, i as u16, topic.name);
        }
        // STATUSTEXTs of the second before arming (the arming's own, pre-arm refusals).
        let texts = std::mem::take(&mut self.texts);
        for (at, text) in texts.iter().filter(|(at, _)| at + PRE_ARM_TEXT_US >= t) {
            encode::logged_string(b, text.severity, *at, text.as_str());
            self.counters.strings += 1;
        }
        self.texts = texts;
        self.texts.clear();
        self.open = Some(OpenLog {
            armed_time_us: t,
            next_due_us: t,
            next_status_us: t,
            next_sync_us: t + SYNC_EVERY_US,
            last_us: t,
            params,
            max_collective_n: reg.control_config().max_collective_n(),
            estimator_subscribed: false,
            closing: false,
        });
        self.counters.logs += 1;
        self.touch(t);
    }

    fn write_status(&mut self, s: &LogSample) {
        let Some(o) = self.open.as_ref() else { return };
        let (armed_time, ids) = (o.armed_time_us, self.cfg.ids);
        encode::data(&mut self.buf, id::STATUS, |p| {
            topics::write_status(p, s, armed_time, ids)
        });
        self.counters.data_messages += 1;
        self.touch(s.timestamp_us);
    }

    fn write_due(&mut self, s: &LogSample) {
        let t = s.timestamp_us;
        let Some(o) = self.open.as_mut() else { return };
        if t < o.last_us {
            return; // never: the vehicle clock is monotonic
        }
        let interval = self.cfg.interval_us;
        // A few µs of slack: the µs rounding of the clock never delays a sample by a tick.
        let due = interval == 0 || t + DUE_SLACK_US >= o.next_due_us;
        let status_due = t + DUE_SLACK_US >= o.next_status_us;
        if due {
            o.next_due_us = next(o.next_due_us, interval, t);
        }
        if status_due {
            o.next_status_us = next(o.next_status_us, self.cfg.status_interval_us, t);
        }
        let sync_due = t >= o.next_sync_us;
        if sync_due {
            o.next_sync_us = t + SYNC_EVERY_US;
        }
        let fmax = o.max_collective_n;
        let subscribe_estimator = s.estimator.is_some() && !o.estimator_subscribed;
        if subscribe_estimator {
            o.estimator_subscribed = true;
        }
        let origin = self.cfg.origin;
        let b = &mut self.buf;
        if sync_due {
            encode::sync(b);
        }
        let mut n = 0;
        if due {
            encode::data(b, id::LOCAL_POSITION, |p| {
                topics::write_local_position(p, s, &origin)
            });
            encode::data(b, id::ATTITUDE, |p| topics::write_attitude(p, s));
            encode::data(b, id::ANGULAR_VELOCITY, |p| {
                topics::write_angular_velocity(p, s)
            });
            n += 3;
            if let (Some(out), Some(sp)) = (&s.output, &s.setpoint) {
                encode::data(b, id::LOCAL_POSITION_SETPOINT, |p| {
                    topics::write_local_position_setpoint(p, s, sp, out, fmax)
                });
                n += 1;
            }
            if let Some(out) = &s.output {
                encode::data(b, id::ATTITUDE_SETPOINT, |p| {
                    topics::write_attitude_setpoint(p, s, out, fmax)
                });
                encode::data(b, id::RATES_SETPOINT, |p| {
                    topics::write_rates_setpoint(p, s, out, fmax)
                });
                n += 2;
            }
            encode::data(b, id::ACTUATOR_MOTORS, |p| {
                topics::write_actuator_motors(p, s)
            });
            encode::data(b, id::PAYLOAD_SWING, |p| topics::write_payload_swing(p, s));
            n += 2;
            if let Some(out) = &s.output {
                encode::data(b, id::ESO_DISTURBANCE, |p| {
                    topics::write_eso_disturbance(p, s)
                });
                encode::data(b, id::CONTROLLER_OUTER, |p| {
                    topics::write_controller_outer(p, s, out)
                });
                n += 2;
            }
            if let Some(e) = &s.estimator {
                if subscribe_estimator {
                    encode::subscription(b, 0, id::ESTIMATOR_STATES, topics::ESTIMATOR_STATES.name);
                }
                encode::data(b, id::ESTIMATOR_STATES, |p| {
                    topics::write_estimator_states(p, s, e)
                });
                n += 1;
            }
        }
        self.counters.data_messages += n;
        if status_due {
            self.write_status(s);
        }
        self.touch(t);
    }
}

/// The next due time after `due` for `interval`, never in the past of `now` (a clock jump
/// does not trigger a burst).
fn next(due: u64, interval: u64, now: u64) -> u64 {
    if interval == 0 {
        // Every sample: due again at once.
        return now;
    }
    let n = due.saturating_add(interval);
    if n + DUE_SLACK_US <= now {
        now + interval
    } else {
        n
    }
}

/// `ver_sw_release` (0xAABBCCTT: major, minor, patch, type 0 = development) of this crate.
fn ver_sw_release() -> u32 {
    let v: Vec<u32> = env!("CARGO_PKG_VERSION")
        .split(['.', '-'])
        .take(3)
        .map(|p| p.parse().unwrap_or(0).min(255))
        .collect();
    let at = |i: usize| v.get(i).copied().unwrap_or(0);
    (at(0) << 24) | (at(1) << 16) | (at(2) << 8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_dates() {
        assert_eq!(utc_string(0), "1970-01-01T00:00:00Z");
        // 2024-02-29T12:34:56Z = 1709210096 s
        assert_eq!(utc_string(1_709_210_096_000_000), "2024-02-29T12:34:56Z");
        // 2000-03-01T00:00:00Z = 951868800 s
        assert_eq!(utc_string(951_868_800_999_999), "2000-03-01T00:00:00Z");
    }

    #[test]
    fn release_number_is_major_minor_patch() {
        let r = ver_sw_release();
        let v = env!("CARGO_PKG_VERSION");
        let major: u32 = v.split('.').next().unwrap().parse().unwrap();
        assert_eq!(r >> 24, major);
        assert_eq!(r & 0xff, 0);
    }

    #[test]
    fn next_due_skips_ahead_after_a_jump() {
        assert_eq!(next(4000, 4000, 4000), 8000);
        assert_eq!(next(4000, 4000, 100_000), 104_000);
        assert_eq!(next(0, 0, 5), 5);
    }
}
