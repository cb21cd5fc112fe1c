//! # The live view's model: a bounded history of truth samples and the vehicle's status
//!
//! Inputs: [`TruthSample`]s from the simulator's truth stream (paper frames: x north, y west,
//! z up; SI; rad), the vehicle's status (armed, mode) and setpoint from the ground-station
//! side, and the wall clock passed in (no clock inside). Output: the JSON messages the page
//! gets over its WebSocket:
//!
//! - `hello` (on connect): the scenario, the column names, and the history (at most
//!   [`HELLO_SAMPLES`] samples, evenly thinned);
//! - `frame` (30–60 per second per client): the status and the samples newer than the
//!   client's cursor, thinned to at most the client's budget (always keeping the newest).
//!
//! A sample row is `[t, x, y, z, roll, pitch, yaw, px, py, pz, theta_l, phi_l, c1, c2, c3,
//! c4, spx, spy, spz, armed, taut]` (payload position p*, setpoint sp* — `null` when no
//! setpoint is known). Everything is bounded: the history ring keeps [`HISTORY`] samples
//! (one minute at the default 50 Hz stream), a frame at most its budget, so neither a fast
//! simulation nor a slow browser grows memory, and a client that falls behind simply gets a
//! thinner next frame.

use std::collections::VecDeque;
use std::fmt::Write as _;

use autopilot::profile::SetpointProfile;

/// Samples kept.
pub const HISTORY: usize = 3000;
/// Samples in a `hello`.
pub const HELLO_SAMPLES: usize = 1500;
/// Column names of a sample row.
pub const COLUMNS: [&str; 21] = [
    "t", "x", "y", "z", "roll", "pitch", "yaw", "px", "py", "pz", "theta_l", "phi_l", "c1", "c2",
    "c3", "c4", "spx", "spy", "spz", "armed", "taut",
];

/// One sample of the simulator's truth stream.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TruthSample {
    /// Simulation time, s.
    pub time_s: f64,
    /// Vehicle position, m.
    pub position_m: [f64; 3],
    /// Vehicle attitude [φ, θ, ψ], rad.
    pub euler_rad: [f64; 3],
    /// Payload position, m.
    pub payload_m: [f64; 3],
    /// Swing [θ_l, φ_l], rad.
    pub swing_rad: [f64; 2],
    /// Rotor commands 0..1.
    pub cmd: [f64; 4],
    /// The autopilot's armed flag (from its actuator frames).
    pub armed: bool,
    /// Cable taut.
    pub taut: bool,
}

/// Parses one truth datagram (`sim_bridge::link::truth_udp`, version 1); `null` becomes NaN.
pub fn parse_truth(bytes: &[u8]) -> Result<TruthSample, String> {
    let v: serde_json::Value =
        serde_json::from_slice(bytes).map_err(|e| format!("not JSON: {e}"))?;
    if v.get("v").and_then(|x| x.as_u64()) != Some(1) {
        return Err("not a version 1 truth datagram".into());
    }
    let num = |x: Option<&serde_json::Value>| x.and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
    fn arr<const N: usize>(v: &serde_json::Value, key: &str) -> Result<[f64; N], String> {
        let a = v
            .get(key)
            .and_then(|a| a.as_array())
            .filter(|a| a.len() == N)
            .ok_or_else(|| format!("`{key}`: expected {N} numbers"))?;
        let mut out = [f64::NAN; N];
        for (o, x) in out.iter_mut().zip(a) {
            *o = x.as_f64().unwrap_or(f64::NAN);
        }
        Ok(out)
    }
    let t = num(v.get("t"));
    if !t.is_finite() {
        return Err("`t` is not a number".into());
    }
    Ok(TruthSample {
        time_s: t,
        position_m: arr(&v, "pos")?,
        euler_rad: arr(&v, "euler")?,
        payload_m: arr(&v, "payload")?,
        swing_rad: arr(&v, "swing")?,
        cmd: arr(&v, "cmd")?,
        armed: v.get("armed").and_then(|x| x.as_bool()).unwrap_or(false),
        taut: v.get("taut").and_then(|x| x.as_bool()).unwrap_or(false),
    })
}

/// Where the setpoint drawn and used for the position error comes from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum SetpointSource {
    /// Unknown (nothing on the link says it).
    #[default]
    None,
    /// The scenario's profile, sampled at each sample's time (the autopilot flies it).
    Profile(SetpointProfile),
    /// The newest value the ground-station side reported (paper frame, m).
    Live(Option<[f64; 3]>),
}

/// The vehicle's status as the page shows it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Status {
    /// Armed per the vehicle's HEARTBEAT (None before one came).
    pub armed: Option<bool>,
    /// Flight mode name (PX4's), e.g. `TAKEOFF`.
    pub mode: String,
    /// Where the status comes from, e.g. `HEARTBEAT`.
    pub source: String,
}

#[derive(Debug, Clone, Copy)]
struct Row {
    seq: u64,
    s: TruthSample,
    sp: Option<[f64; 3]>,
}

/// The model.
#[derive(Debug)]
pub struct ViewState {
    title: String,
    rows: VecDeque<Row>,
    next_seq: u64,
    status: Status,
    setpoint: SetpointSource,
    received: u64,
    rejected: u64,
    /// (wall s, sim s) of the first and the newest sample, for the real-time factor.
    first: Option<(f64, f64)>,
    newest: Option<(f64, f64)>,
}

fn num(out: &mut String, v: f64) {
    if v.is_finite() {
        // Millimetre / milliradian resolution is plenty for drawing; keeps frames small.
        let _ = write!(out, "{}", (v * 1e4).round() / 1e4);
    } else {
        out.push_str("null");
    }
}

fn json_str(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

/// PX4's name of a `custom_mode` (main mode byte 2, sub mode byte 3).
pub fn px4_mode_name(custom_mode: u32) -> &'static str {
    let main = (custom_mode >> 16) & 0xff;
    let sub = (custom_mode >> 24) & 0xff;
    match (main, sub) {
        (1, _) => "MANUAL",
        (2, _) => "ALTCTL",
        (3, _) => "POSCTL",
        (4, 2) => "TAKEOFF",
        (4, 3) => "HOLD",
        (4, 4) => "MISSION",
        (4, 5) => "RETURN",
        (4, 6) => "LAND",
        (4, _) => "AUTO",
        (5, _) => "ACRO",
        (6, _) => "OFFBOARD",
        (7, _) => "STABILIZED",
        _ => "UNKNOWN",
    }
}

impl ViewState {
    /// An empty model; `title` names the run (scenario, controller).
    pub fn new(title: &str, setpoint: SetpointSource) -> Self {
        Self {
            title: title.to_string(),
            rows: VecDeque::with_capacity(HISTORY),
            next_seq: 1,
            status: Status::default(),
            setpoint,
            received: 0,
            rejected: 0,
            first: None,
            newest: None,
        }
    }

    /// A truth sample arrived at wall time `wall_s`.
    pub fn push_truth(&mut self, s: TruthSample, wall_s: f64) {
        if let Some(last) = self.rows.back() {
            if s.time_s + 1e-9 < last.s.time_s {
                // The simulator restarted: a new run.
                self.rows.clear();
                self.first = None;
            }
        }
        let sp = match &self.setpoint {
            SetpointSource::None => None,
            SetpointSource::Profile(p) => Some(p.sample(s.time_s).position_m),
            SetpointSource::Live(v) => *v,
        };
        if self.rows.len() == HISTORY {
            self.rows.pop_front();
        }
        self.rows.push_back(Row {
            seq: self.next_seq,
            s,
            sp,
        });
        self.next_seq += 1;
        self.received += 1;
        if self.first.is_none() {
            self.first = Some((wall_s, s.time_s));
        }
        self.newest = Some((wall_s, s.time_s));
    }

    /// A new run: new title and setpoint source, empty history and status.
    pub fn reset(&mut self, title: &str, setpoint: SetpointSource) {
        self.title = title.to_string();
        self.setpoint = setpoint;
        self.rows.clear();
        self.status = Status::default();
        self.first = None;
        self.newest = None;
    }

    /// A datagram that could not be read.
    pub fn reject(&mut self) {
        self.rejected += 1;
    }

    /// The vehicle's status changed.
    pub fn set_status(&mut self, status: Status) {
        self.status = status;
    }

    /// The live setpoint (paper frame, m) changed (used when the source is `Live`).
    pub fn set_live_setpoint(&mut self, sp: Option<[f64; 3]>) {
        if let SetpointSource::Live(v) = &mut self.setpoint {
            *v = sp;
        }
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// No sample yet.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Sequence number of the newest sample (0 = none yet).
    pub fn newest_seq(&self) -> u64 {
        self.rows.back().map_or(0, |r| r.seq)
    }

    fn row_json(out: &mut String, r: &Row) {
        let s = &r.s;
        out.push('[');
        num(out, s.time_s);
        for v in s
            .position_m
            .iter()
            .chain(&s.euler_rad)
            .chain(&s.payload_m)
            .chain(&s.swing_rad)
            .chain(&s.cmd)
        {
            out.push(',');
            num(out, *v);
        }
        for v in r.sp.unwrap_or([f64::NAN; 3]) {
            out.push(',');
            num(out, v);
        }
        let _ = write!(out, ",{},{}]", u8::from(s.armed), u8::from(s.taut));
    }

    /// Rows with seq > `cursor`, thinned to at most `budget` (evenly, the newest kept).
    fn rows_after(&self, cursor: u64, budget: usize) -> Vec<&Row> {
        let start = self.rows.partition_point(|r| r.seq <= cursor);
        let n = self.rows.len() - start;
        let budget = budget.max(1);
        if n <= budget {
            return self.rows.range(start..).collect();
        }
        // k = 1..=budget → index start + ceil(k·n/budget) − 1: evenly spread, ends on the last.
        (1..=budget)
            .map(|k| &self.rows[start + (k * n).div_ceil(budget) - 1])
            .collect()
    }

    fn status_json(&self, out: &mut String, wall_s: f64) {
        out.push_str("\"status\":{\"armed\":");
        match self.status.armed {
            Some(a) => out.push_str(if a { "true" } else { "false" }),
            None => out.push_str("null"),
        }
        out.push_str(",\"mode\":");
        json_str(out, &self.status.mode);
        out.push_str(",\"source\":");
        json_str(out, &self.status.source);
        let rtf = match (self.first, self.newest) {
            (Some((w0, s0)), Some((w1, s1))) if w1 - w0 > 0.5 => (s1 - s0) / (w1 - w0),
            _ => f64::NAN,
        };
        out.push_str(",\"real_time_factor\":");
        num(out, rtf);
        out.push_str(",\"stale_s\":");
        num(out, self.newest.map_or(f64::NAN, |(w, _)| wall_s - w));
        let _ = write!(
            out,
            ",\"received\":{},\"rejected\":{},\"setpoint\":",
            self.received, self.rejected
        );
        json_str(
            out,
            match self.setpoint {
                SetpointSource::None => "none",
                SetpointSource::Profile(_) => "scenario profile",
                SetpointSource::Live(_) => "vehicle",
            },
        );
        out.push('}');
    }

    /// The `hello` message and the cursor after it.
    pub fn hello(&self, wall_s: f64) -> (String, u64) {
        let mut out = String::with_capacity(64 * HELLO_SAMPLES);
        out.push_str("{\"type\":\"hello\",\"title\":");
        json_str(&mut out, &self.title);
        out.push_str(",\"columns\":[");
        for (i, c) in COLUMNS.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            json_str(&mut out, c);
        }
        out.push_str("],");
        self.status_json(&mut out, wall_s);
        out.push_str(",\"samples\":[");
        for (i, r) in self.rows_after(0, HELLO_SAMPLES).into_iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            Self::row_json(&mut out, r);
        }
        out.push_str("]}");
        (out, self.newest_seq())
    }

    /// A `frame` for a client at `cursor` (≤ `budget` samples) and its new cursor.
    pub fn frame(&self, cursor: u64, budget: usize, wall_s: f64) -> (String, u64) {
        let rows = self.rows_after(cursor, budget);
        let mut out = String::with_capacity(128 + 160 * rows.len());
        out.push_str("{\"type\":\"frame\",");
        self.status_json(&mut out, wall_s);
        out.push_str(",\"samples\":[");
        for (i, r) in rows.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            Self::row_json(&mut out, r);
        }
        out.push_str("]}");
        (out, self.newest_seq().max(cursor))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64) -> TruthSample {
        TruthSample {
            time_s: t,
            position_m: [t, 0.0, 10.0],
            payload_m: [t, 0.0, 9.0],
            ..TruthSample::default()
        }
    }

    #[test]
    fn parses_the_simulators_datagram() {
        let d = br#"{"v":1,"t":1.5,"pos":[1,-2,10],"vel":[0,0,0],"euler":[0,0.1,0],"payload":[1,-2,9],"swing":[0.1,null],"swing_rate":[0,0],"taut":true,"tension":8,"cmd":[0.5,0.5,0.5,0.5],"armed":true,"on_ground":false}"#;
        let s = parse_truth(d).unwrap();
        assert_eq!(s.time_s, 1.5);
        assert_eq!(s.position_m, [1.0, -2.0, 10.0]);
        assert!(s.swing_rad[1].is_nan());
        assert!(s.armed && s.taut);
        assert!(parse_truth(b"{\"v\":2,\"t\":0}").is_err());
        assert!(parse_truth(b"garbage").is_err());
        assert!(parse_truth(br#"{"v":1,"t":1,"pos":[1,2]}"#).is_err());
    }

    #[test]
    fn history_is_bounded_and_frames_thin_to_budget_keeping_the_newest() {
        let mut v = ViewState::new("t", SetpointSource::Live(Some([1.0, 2.0, 3.0])));
        for k in 0..(HISTORY + 500) {
            v.push_truth(sample(k as f64 * 0.02), k as f64 * 0.02);
        }
        assert_eq!(v.len(), HISTORY);
        let (hello, cursor) = v.hello(100.0);
        let parsed: serde_json::Value = serde_json::from_str(&hello).unwrap();
        assert_eq!(parsed["samples"].as_array().unwrap().len(), HELLO_SAMPLES);
        assert_eq!(cursor, (HISTORY + 500) as u64);
        // No new samples: an empty frame, cursor unchanged
        let (f, c) = v.frame(cursor, 10, 100.0);
        let p: serde_json::Value = serde_json::from_str(&f).unwrap();
        assert!(p["samples"].as_array().unwrap().is_empty());
        assert_eq!(c, cursor);
        // 100 new samples for a budget of 10: 10 of them, evenly, the newest last
        for k in 0..100 {
            v.push_truth(sample(1000.0 + k as f64), 200.0);
        }
        let (f, c) = v.frame(cursor, 10, 200.0);
        let p: serde_json::Value = serde_json::from_str(&f).unwrap();
        let rows = p["samples"].as_array().unwrap();
        assert_eq!(rows.len(), 10);
        assert_eq!(rows[9][0].as_f64(), Some(1099.0));
        assert_eq!(rows[0][0].as_f64(), Some(1009.0));
        assert_eq!(rows[0][16].as_f64(), Some(1.0), "setpoint column");
        assert_eq!(rows[0].as_array().unwrap().len(), COLUMNS.len());
        assert_eq!(c, cursor + 100);
        assert!(p["status"]["real_time_factor"].is_number());
    }

    #[test]
    fn a_restarted_simulator_starts_a_new_history() {
        let mut v = ViewState::new("t", SetpointSource::None);
        for k in 0..10 {
            v.push_truth(sample(5.0 + k as f64), 0.0);
        }
        v.push_truth(sample(0.0), 1.0);
        assert_eq!(v.len(), 1);
        let (f, _) = v.frame(0, 10, 1.0);
        assert!(f.contains("null"), "no setpoint known: {f}");
    }

    #[test]
    fn mode_names_are_px4s() {
        assert_eq!(px4_mode_name(4 << 16 | 2 << 24), "TAKEOFF");
        assert_eq!(px4_mode_name(6 << 16), "OFFBOARD");
        assert_eq!(px4_mode_name(4 << 16 | 3 << 24), "HOLD");
    }
}
