//! ArduPilot's reader of the physics state, re-implemented with C's semantics from
//! `JSON::recv_fdm` and `JSON::parse_sensors` (ArduPilot `libraries/SITL/SIM_JSON.cpp`) and
//! its `keytable` (`SIM_JSON.h`): newline framing, `strstr` for sections and keys, `atof`,
//! `sscanf("[%f, %f, %f]")`. What it accepts is what ArduPilot accepts.

#![allow(dead_code)]

/// C `isspace`.
fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c)
}

/// C `strstr` on a NUL-free slice: offset of the first occurrence (`""` → 0).
fn strstr(h: &[u8], n: &[u8]) -> Option<usize> {
    if n.is_empty() {
        return Some(0);
    }
    h.windows(n.len()).position(|w| w == n)
}

/// C `strtod`: skip white space, the longest prefix that is a decimal float; (value, bytes
/// consumed), 0 consumed when there is none.
fn strtod(s: &[u8]) -> (f64, usize) {
    let mut i = 0;
    while i < s.len() && is_space(s[i]) {
        i += 1;
    }
    let start = i;
    if i < s.len() && (s[i] == b'+' || s[i] == b'-') {
        i += 1;
    }
    let digits_start = i;
    while i < s.len() && s[i].is_ascii_digit() {
        i += 1;
    }
    let mut any = i > digits_start;
    if i < s.len() && s[i] == b'.' {
        i += 1;
        let f = i;
        while i < s.len() && s[i].is_ascii_digit() {
            i += 1;
        }
        any |= i > f;
    }
    if !any {
        return (0.0, 0);
    }
    // Exponent only if complete.
    if i < s.len() && (s[i] == b'e' || s[i] == b'E') {
        let mut j = i + 1;
        if j < s.len() && (s[j] == b'+' || s[j] == b'-') {
            j += 1;
        }
        let e = j;
        while j < s.len() && s[j].is_ascii_digit() {
            j += 1;
        }
        if j > e {
            i = j;
        }
    }
    let text = std::str::from_utf8(&s[start..i]).unwrap();
    (text.parse().unwrap(), i)
}

/// C `atof`.
fn atof(s: &[u8]) -> f64 {
    strtod(s).0
}

/// C `sscanf(p, "[%f, %f, …]")` with `n` conversions: the number converted and the values
/// (float precision for `%f`). A literal in the format must match the input byte (no
/// white-space skipping), a space matches any amount of white space, `%f` skips leading
/// white space.
fn sscanf_vector(p: &[u8], n: usize, double: bool) -> (usize, Vec<f64>) {
    let mut fmt = String::from("[");
    for k in 0..n {
        if k > 0 {
            fmt.push_str(", ");
        }
        fmt.push('F');
    }
    fmt.push(']');
    let (mut i, mut got) = (0usize, Vec::new());
    for c in fmt.bytes() {
        match c {
            b'F' => {
                let (v, used) = strtod(&p[i.min(p.len())..]);
                if used == 0 {
                    return (got.len(), got);
                }
                got.push(if double { v } else { f64::from(v as f32) });
                i += used;
            }
            b' ' => {
                while i < p.len() && is_space(p[i]) {
                    i += 1;
                }
            }
            lit => {
                if i >= p.len() || p[i] != lit {
                    return (got.len(), got);
                }
                i += 1;
            }
        }
    }
    (got.len(), got)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum KeyType {
    Double,
    Vec3f,
    Vec3d,
    Quaternion,
}

/// ArduPilot's `keytable` (SIM_JSON.h), the entries this interface can send or collide with.
const KEYTABLE: [(&str, &str, KeyType, bool); 9] = [
    ("", "timestamp", KeyType::Double, true),
    ("imu", "gyro", KeyType::Vec3f, true),
    ("imu", "accel_body", KeyType::Vec3f, true),
    ("", "position", KeyType::Vec3d, false),
    ("", "attitude", KeyType::Vec3f, false),
    ("", "quaternion", KeyType::Quaternion, false),
    ("", "velocity", KeyType::Vec3f, true),
    ("", "rng_1", KeyType::Double, false),
    ("", "velocity_wind", KeyType::Vec3f, false),
];

/// What ArduPilot's `parse_sensors` stores, by key.
#[derive(Debug, Default)]
pub struct Parsed {
    pub values: std::collections::HashMap<&'static str, Vec<f64>>,
}

/// `JSON::parse_sensors` on one NUL-free line: `Err` where ArduPilot returns 0 (a required
/// field missing) or stops at a vector it cannot scan.
pub fn parse_sensors(json: &[u8]) -> Result<Parsed, String> {
    let mut out = Parsed::default();
    for (section, key, ty, required) in KEYTABLE {
        let Some(s) = strstr(json, section.as_bytes()) else {
            if required {
                return Err(format!("failed to find {section}"));
            }
            continue;
        };
        let mut p = s + section.len() + 1;
        let Some(k) = strstr(&json[p.min(json.len())..], key.as_bytes()) else {
            if required {
                return Err(format!("failed to find key {section}/{key}"));
            }
            continue;
        };
        p += k + key.len() + 2;
        let rest = &json[p.min(json.len())..];
        let v = match ty {
            KeyType::Double => vec![atof(rest)],
            KeyType::Vec3f | KeyType::Vec3d => {
                let (n, v) = sscanf_vector(rest, 3, ty == KeyType::Vec3d);
                if n != 3 {
                    return Err(format!("failed to parse Vector3f for {section}/{key}"));
                }
                v
            }
            KeyType::Quaternion => {
                let (n, v) = sscanf_vector(rest, 4, false);
                if n != 4 {
                    return Err(format!("failed to parse Vector4f for {section}/{key}"));
                }
                v
            }
        };
        out.values.insert(key, v);
    }
    if !out.values.contains_key("attitude") && !out.values.contains_key("quaternion") {
        return Err("did not receive attitude or quaternion".into());
    }
    Ok(out)
}

/// `JSON::recv_fdm`'s framing over the bytes received so far: `\n` → NUL, parse between the
/// last two NULs (`None` when there are not two).
pub fn recv_fdm(buffer: &[u8]) -> Option<Result<Parsed, String>> {
    let b: Vec<u8> = buffer
        .iter()
        .map(|&c| if c == b'\n' { 0 } else { c })
        .collect();
    let p2 = b.iter().rposition(|&c| c == 0)?;
    if p2 == 0 {
        return None;
    }
    let p1 = b[..p2].iter().rposition(|&c| c == 0)?;
    Some(parse_sensors(&b[p1 + 1..p2]))
}
