//! # ULog encoder: messages as bytes, per the PX4 ULog file-format spec
//!
//! Input: what each message carries (timestamps in µs, names, values). Output: the message's
//! bytes appended to a `Vec<u8>`, little-endian throughout, laid out as the spec
//! (`docs/en/dev_log/ulog_file_format.md` of PX4-Autopilot) defines them:
//!
//! - file header, 16 B: magic `55 4C 6F 67 01 12 35`, version `01`, `uint64` start timestamp;
//! - every message: `uint16 msg_size` (bytes after this 3-byte header), `uint8 msg_type`;
//! - 'B' flag bits (first message, `msg_size` exactly 40: compat[8], incompat[8],
//!   appended_offsets[3] as `uint64`), 'F' format (`name:type field;…`), 'I' info
//!   (`uint8 key_len`, key `type name`, value bytes), 'P' parameter (same layout, `int32_t` or
//!   `float` only), 'Q' default parameter (`uint8 default_types` first), 'A' subscription
//!   (`uint8 multi_id, uint16 msg_id, name`), 'D' data (`uint16 msg_id`, payload), 'L'
//!   logged string (`uint8 log_level` as the ASCII digit '0'..'7', `uint64 timestamp`, text),
//!   'O' dropout (`uint16 duration` ms), 'S' sync (8 magic bytes).
//!
//! Strings carry no terminating NUL. A message longer than a `uint16` allows is never
//! produced: texts are cut (at a UTF-8 boundary) to fit. Pure: no I/O, no clock.

/// The file magic: "ULog" and the bytes 0x01 0x12 0x35.
pub const MAGIC: [u8; 7] = [0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35];
/// The file-format version written in the header.
pub const VERSION: u8 = 1;
/// Size of the file header, bytes.
pub const HEADER_LEN: usize = 16;
/// Size of a message header (`msg_size`, `msg_type`), bytes.
pub const MSG_HEADER_LEN: usize = 3;
/// `msg_size` of the flag-bits message ('B').
pub const FLAG_BITS_LEN: usize = 40;
/// The sync message's magic bytes.
pub const SYNC_MAGIC: [u8; 8] = [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12];
/// `compat_flags[0]` bit 0: the log contains default-parameter ('Q') messages.
pub const COMPAT_DEFAULT_PARAMETERS: u8 = 1;
/// Largest message body (`msg_size` is a `uint16`).
pub const MAX_MSG_SIZE: usize = u16::MAX as usize;

/// Message types (the byte after `msg_size`).
pub mod msg_type {
    /// Flag bits.
    pub const FLAG_BITS: u8 = b'B';
    /// Format definition.
    pub const FORMAT: u8 = b'F';
    /// Information.
    pub const INFO: u8 = b'I';
    /// Parameter (value at start in the definitions, a change in the data section).
    pub const PARAMETER: u8 = b'P';
    /// Default parameter.
    pub const PARAMETER_DEFAULT: u8 = b'Q';
    /// Subscription.
    pub const ADD_LOGGED: u8 = b'A';
    /// Logged data.
    pub const DATA: u8 = b'D';
    /// Logged string.
    pub const LOGGING: u8 = b'L';
    /// Dropout mark.
    pub const DROPOUT: u8 = b'O';
    /// Synchronisation.
    pub const SYNC: u8 = b'S';
}

/// Appends the 16-byte file header.
pub fn header(out: &mut Vec<u8>, start_timestamp_us: u64) {
    out.extend_from_slice(&MAGIC);
    out.push(VERSION);
    out.extend_from_slice(&start_timestamp_us.to_le_bytes());
}

/// Starts a message of `kind`; returns the offset of its size field for [`finish`].
fn begin(out: &mut Vec<u8>, kind: u8) -> usize {
    let at = out.len();
    out.extend_from_slice(&[0, 0, kind]);
    at
}

/// Writes the size of the message begun at `at` (everything after its 3-byte header).
fn finish(out: &mut [u8], at: usize) {
    let size = out.len() - at - MSG_HEADER_LEN;
    debug_assert!(size <= MAX_MSG_SIZE);
    let size = size.min(MAX_MSG_SIZE) as u16;
    out[at..at + 2].copy_from_slice(&size.to_le_bytes());
}

/// The longest prefix of `s` of at most `max` bytes that ends on a UTF-8 boundary.
fn cut(s: &str, max: usize) -> &str {
    if s.len() <= max {
        return s;
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

/// Appends the flag-bits message ('B', `msg_size` 40).
pub fn flag_bits(out: &mut Vec<u8>, compat: [u8; 8], incompat: [u8; 8], appended: [u64; 3]) {
    let at = begin(out, msg_type::FLAG_BITS);
    out.extend_from_slice(&compat);
    out.extend_from_slice(&incompat);
    for o in appended {
        out.extend_from_slice(&o.to_le_bytes());
    }
    finish(out, at);
}

/// Appends a format message ('F'): `name:type field;type field;…` from `(type, field)`
/// pairs, e.g. `("uint64_t", "timestamp")`, `("float[4]", "q")`.
pub fn format(out: &mut Vec<u8>, name: &str, fields: &[(&str, &str)]) {
    let at = begin(out, msg_type::FORMAT);
    out.extend_from_slice(name.as_bytes());
    out.push(b':');
    for (ty, field) in fields {
        out.extend_from_slice(ty.as_bytes());
        out.push(b' ');
        out.extend_from_slice(field.as_bytes());
        out.push(b';');
    }
    finish(out, at);
}

/// A key/value message body: `uint8 key_len`, key `type name`, value.
fn key_value(out: &mut Vec<u8>, kind: u8, prefix: Option<u8>, key: &str, value: &[u8]) {
    let at = begin(out, kind);
    if let Some(p) = prefix {
        out.push(p);
    }
    let key = cut(key, u8::MAX as usize);
    out.push(key.len() as u8);
    out.extend_from_slice(key.as_bytes());
    let room = MAX_MSG_SIZE - (out.len() - at - MSG_HEADER_LEN);
    out.extend_from_slice(&value[..value.len().min(room)]);
    finish(out, at);
}

/// Appends an information message ('I') with a string value (`char[len] name`).
pub fn info_str(out: &mut Vec<u8>, name: &str, value: &str) {
    let value = cut(value, MAX_MSG_SIZE - 300);
    let key = format!("char[{}] {name}", value.len());
    key_value(out, msg_type::INFO, None, &key, value.as_bytes());
}

/// Appends an information message ('I') with a `uint32_t` value.
pub fn info_u32(out: &mut Vec<u8>, name: &str, value: u32) {
    key_value(
        out,
        msg_type::INFO,
        None,
        &format!("uint32_t {name}"),
        &value.to_le_bytes(),
    );
}

/// Appends an information message ('I') with an `int32_t` value.
pub fn info_i32(out: &mut Vec<u8>, name: &str, value: i32) {
    key_value(
        out,
        msg_type::INFO,
        None,
        &format!("int32_t {name}"),
        &value.to_le_bytes(),
    );
}

/// A parameter value as ULog stores it (`int32_t` or `float` only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamValue {
    /// `int32_t`.
    Int(i32),
    /// `float`.
    Float(f32),
}

impl ParamValue {
    fn key(self, name: &str) -> String {
        match self {
            ParamValue::Int(_) => format!("int32_t {name}"),
            ParamValue::Float(_) => format!("float {name}"),
        }
    }

    fn bytes(self) -> [u8; 4] {
        match self {
            ParamValue::Int(v) => v.to_le_bytes(),
            ParamValue::Float(v) => v.to_le_bytes(),
        }
    }
}

/// Appends a parameter message ('P'): the value at start in the definitions section, a
/// change in the data section.
pub fn parameter(out: &mut Vec<u8>, name: &str, value: ParamValue) {
    key_value(
        out,
        msg_type::PARAMETER,
        None,
        &value.key(name),
        &value.bytes(),
    );
}

/// Appends a default-parameter message ('Q'); `default_types` bit 0 = system-wide default,
/// bit 1 = default of the current configuration.
pub fn parameter_default(out: &mut Vec<u8>, default_types: u8, name: &str, value: ParamValue) {
    key_value(
        out,
        msg_type::PARAMETER_DEFAULT,
        Some(default_types),
        &value.key(name),
        &value.bytes(),
    );
}

/// Appends a subscription message ('A').
pub fn subscription(out: &mut Vec<u8>, multi_id: u8, msg_id: u16, name: &str) {
    let at = begin(out, msg_type::ADD_LOGGED);
    out.push(multi_id);
    out.extend_from_slice(&msg_id.to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    finish(out, at);
}

/// Appends a logged-data message ('D'): `msg_id` then the payload `write` appends (the
/// topic's fields in format order, `uint64_t timestamp` first).
pub fn data(out: &mut Vec<u8>, msg_id: u16, write: impl FnOnce(&mut Payload<'_>)) {
    let at = begin(out, msg_type::DATA);
    out.extend_from_slice(&msg_id.to_le_bytes());
    write(&mut Payload { out });
    finish(out, at);
}

/// Appends a logged-string message ('L'); `level` is the syslog/MAVLink severity 0..7
/// (0 emergency … 7 debug), stored as the ASCII digit the spec's table gives.
pub fn logged_string(out: &mut Vec<u8>, level: u8, timestamp_us: u64, text: &str) {
    let at = begin(out, msg_type::LOGGING);
    out.push(b'0' + level.min(7));
    out.extend_from_slice(&timestamp_us.to_le_bytes());
    out.extend_from_slice(cut(text, MAX_MSG_SIZE - 9).as_bytes());
    finish(out, at);
}

/// Appends a dropout mark ('O'): messages lost over `duration_ms`.
pub fn dropout(out: &mut Vec<u8>, duration_ms: u16) {
    let at = begin(out, msg_type::DROPOUT);
    out.extend_from_slice(&duration_ms.to_le_bytes());
    finish(out, at);
}

/// Appends a synchronisation message ('S').
pub fn sync(out: &mut Vec<u8>) {
    let at = begin(out, msg_type::SYNC);
    out.extend_from_slice(&SYNC_MAGIC);
    finish(out, at);
}

/// The payload of a data message being written: typed little-endian appends.
#[derive(Debug)]
pub struct Payload<'a> {
    out: &'a mut Vec<u8>,
}

impl Payload<'_> {
    /// `uint64_t`.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.out.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// `uint32_t`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.out.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// `uint16_t`.
    pub fn u16(&mut self, v: u16) -> &mut Self {
        self.out.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// `uint8_t`.
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.out.push(v);
        self
    }
    /// `bool` (one byte, 0 or 1).
    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.out.push(u8::from(v));
        self
    }
    /// `float` from an f64 (rounded to the nearest f32; NaN stays NaN).
    pub fn f32(&mut self, v: f64) -> &mut Self {
        self.out.extend_from_slice(&(v as f32).to_le_bytes());
        self
    }
    /// `float[N]`.
    pub fn f32s(&mut self, v: &[f64]) -> &mut Self {
        for &x in v {
            self.f32(x);
        }
        self
    }
    /// `double`.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.out.extend_from_slice(&v.to_le_bytes());
        self
    }
}

/// Size in bytes of a ULog field type such as `float`, `uint64_t` or `float[4]` (basic types
/// only; `None` for anything else, e.g. a nested message type).
pub fn type_size(ty: &str) -> Option<usize> {
    let (base, count) = match ty.split_once('[') {
        Some((b, rest)) => (b, rest.strip_suffix(']')?.parse::<usize>().ok()?),
        None => (ty, 1),
    };
    let one = match base {
        "int8_t" | "uint8_t" | "bool" | "char" => 1,
        "int16_t" | "uint16_t" => 2,
        "int32_t" | "uint32_t" | "float" => 4,
        "int64_t" | "uint64_t" | "double" => 8,
        _ => return None,
    };
    Some(one * count)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texts_are_cut_on_character_boundaries() {
        assert_eq!(cut("abc", 5), "abc");
        assert_eq!(cut("aé", 2), "a");
        let mut out = Vec::new();
        let long = "é".repeat(40_000);
        logged_string(&mut out, 6, 0, &long);
        let size = u16::from_le_bytes([out[0], out[1]]) as usize;
        assert_eq!(size + 3, out.len());
        assert!(std::str::from_utf8(&out[12..]).is_ok());
    }

    #[test]
    fn type_sizes() {
        assert_eq!(type_size("uint64_t"), Some(8));
        assert_eq!(type_size("float[4]"), Some(16));
        assert_eq!(type_size("bool"), Some(1));
        assert_eq!(type_size("double"), Some(8));
        assert_eq!(type_size("my_type"), None);
        assert_eq!(type_size("float[x]"), None);
    }
}
