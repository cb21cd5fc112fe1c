//! # The physics state ArduPilot's SITL JSON backend reads, and a writer it can parse
//!
//! Inputs: the plant's [`Truth`] (paper frames, SI) and g. Output: one line of text per
//! answered frame. Fields (ArduPilot `libraries/SITL/examples/JSON/readme.md`, keys and
//! types of the `keytable` in `libraries/SITL/SIM_JSON.h`):
//!
//! | key | ArduPilot type | value, unit, frame |
//! |---|---|---|
//! | `timestamp` | double | simulation time, **s** (absolute physics time; 0 at each (re)start) |
//! | `imu.gyro` | Vector3f | body rates, rad/s, body FRD |
//! | `imu.accel_body` | Vector3f | specific force a − g⃗, m/s², body FRD (−9.81 on z at rest) |
//! | `position` | Vector3d | m, NED, from ArduPilot's home (its `--home`) |
//! | `velocity` | Vector3f | m/s, NED |
//! | `quaternion` | Quaternion | body FRD → NED, [w, x, y, z] (used when present) |
//! | `attitude` | Vector3f | [roll, pitch, yaw], rad, NED ZYX (for versions without `quaternion`) |
//!
//! No optional field is sent: no `rng_*` (no rangefinder is simulated here), no
//! `velocity_wind`/`windvane`/`airspeed` (the wind model is a force, its air velocity is not
//! exposed), no `battery` (until the plant has one), no `no_lockstep`.
//!
//! **How ArduPilot reads it** (`JSON::recv_fdm` and `JSON::parse_sensors`, SIM_JSON.cpp): not
//! a JSON parser. It turns every `\n` of the received bytes into a NUL and parses the text
//! between the last two NULs, so a reply must be framed by newlines: we send `"\n{…}\n"`
//! (the leading newline makes the first reply parse too). For each key it `strstr`s the
//! section name (`""` = the top level, then skips one character), `strstr`s the key after it
//! and skips `strlen(key) + 2` characters (the key's closing quote and the colon): the value
//! must follow the colon at once, no space (`atof` would skip one, but `sscanf("[%f, %f,
//! %f]")` needs the `[` right there). Vectors are `[a,b,c]` (the format's `", "` matches a
//! comma followed by any or no white space). A key must not occur earlier as a substring of
//! another key (`velocity_wind` before `velocity` would break `velocity`): we send only the
//! keys above, in this order. Numbers are written with Rust's shortest round-trip `f64`
//! formatting, which never uses an exponent (`atof`/`%f` read either); a non-finite value is
//! never written ([`NonFiniteState`]: the frame is not answered, the plant never produces
//! one).

use std::fmt::Write as _;

use hil_wire::frames::{
    frd_from_paper_body, ned_euler_from_paper, ned_from_paper, ned_quaternion_from_paper_euler,
};

use crate::sensors::inertial_to_body;
use crate::truth::Truth;

/// The state of one answered frame, in ArduPilot's frames and units.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JsonState {
    /// Simulation time, s.
    pub timestamp_s: f64,
    /// Body rates, FRD, rad/s.
    pub gyro_rad_s: [f64; 3],
    /// Specific force, FRD, m/s².
    pub accel_body_m_s2: [f64; 3],
    /// Position NED from home, m.
    pub position_m: [f64; 3],
    /// Velocity NED, m/s.
    pub velocity_m_s: [f64; 3],
    /// Attitude quaternion body FRD → NED, [w, x, y, z].
    pub quaternion: [f64; 4],
    /// Euler angles [roll, pitch, yaw], NED ZYX, rad.
    pub attitude_rad: [f64; 3],
}

/// The JSON state of `truth` with gravity `gravity_m_s2` (the plant's g).
pub fn json_state(truth: &Truth, gravity_m_s2: f64) -> JsonState {
    let v = &truth.vehicle;
    let a = v.acceleration_m_s2;
    // Specific force f = Rᵀ(a − g⃗), g⃗ = (0, 0, −g) in the paper's inertial frame (z up).
    let specific_force = inertial_to_body(v.euler_rad, [a[0], a[1], a[2] + gravity_m_s2]);
    JsonState {
        timestamp_s: truth.time_s,
        gyro_rad_s: frd_from_paper_body(v.body_rate_rad_s),
        accel_body_m_s2: frd_from_paper_body(specific_force),
        position_m: ned_from_paper(v.position_m),
        velocity_m_s: ned_from_paper(v.velocity_m_s),
        quaternion: ned_quaternion_from_paper_euler(v.euler_rad),
        attitude_rad: ned_euler_from_paper(v.euler_rad),
    }
}

/// A state with a NaN or infinite value (not written).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("physics state has a non-finite {0}: not sent")]
pub struct NonFiniteState(pub &'static str);

fn vector(out: &mut String, key: &'static str, v: &[f64]) -> Result<(), NonFiniteState> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(NonFiniteState(key));
    }
    let _ = write!(out, "\"{key}\":[");
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        let _ = write!(out, "{x}");
    }
    out.push(']');
    Ok(())
}

/// Write `s` as ArduPilot's reply line `"\n{…}\n"` into `out` (cleared first; reused
/// buffer). On a non-finite value `out` is left empty.
pub fn write_json(s: &JsonState, out: &mut String) -> Result<(), NonFiniteState> {
    out.clear();
    let result = write_fields(s, out);
    if result.is_err() {
        out.clear();
    }
    result
}

fn write_fields(s: &JsonState, out: &mut String) -> Result<(), NonFiniteState> {
    if !s.timestamp_s.is_finite() {
        return Err(NonFiniteState("timestamp"));
    }
    let _ = write!(out, "\n{{\"timestamp\":{},\"imu\":{{", s.timestamp_s);
    vector(out, "gyro", &s.gyro_rad_s)?;
    out.push(',');
    vector(out, "accel_body", &s.accel_body_m_s2)?;
    out.push_str("},");
    vector(out, "position", &s.position_m)?;
    out.push(',');
    vector(out, "velocity", &s.velocity_m_s)?;
    out.push(',');
    vector(out, "quaternion", &s.quaternion)?;
    out.push(',');
    vector(out, "attitude", &s.attitude_rad)?;
    out.push_str("}\n");
    Ok(())
}
