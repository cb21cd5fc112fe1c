//! # ArduPilot's servo packet (SITL JSON backend → physics), and PWM → rotor command
//!
//! ArduPilot `libraries/SITL/SIM_JSON.h` (`servo_packet_16`, `servo_packet_32`) and
//! `SIM_JSON.cpp` (`output_servos`), `libraries/SITL/examples/JSON/readme.md`: one UDP
//! datagram per ArduPilot frame, the C struct as it is in memory (little-endian on every
//! SITL host, naturally aligned, no padding):
//!
//! | bytes | field |
//! |---|---|
//! | 0–1 | `magic` u16: 18458 (16 channels) or 29569 (32 channels, `SERVO_32_ENABLE` = 1) |
//! | 2–3 | `frame_rate` u16, Hz (`SIM_RATE_HZ`; the physics may ignore it) |
//! | 4–7 | `frame_count` u32 (+1 per answered frame; back to 0 when ArduPilot restarts; the same value again when ArduPilot resends after ~1 s without an answer) |
//! | 8– | `pwm` u16 × 16 (40 bytes in all) or × 32 (72 bytes), µs |
//!
//! A datagram of another length, a magic that does not match its length, or a frame rate of
//! 0 is rejected ([`ServoPacketError`]). PWM → rotor command: c = (pwm − 1000) / 1000
//! clamped to 0..1 (MOT_PWM_MIN/MAX = 1000/2000 µs; 0 = output off → 0). ArduCopter's
//! motors 1..4 are servo outputs 1..4 (its default `SERVOn_FUNCTION` 33..36).

/// `magic` of the 16-channel packet.
pub const MAGIC_16: u16 = 18458;
/// `magic` of the 32-channel packet.
pub const MAGIC_32: u16 = 29569;
/// Length of the 16-channel packet, bytes.
pub const PACKET_16_LEN: usize = 8 + 2 * 16;
/// Length of the 32-channel packet, bytes.
pub const PACKET_32_LEN: usize = 8 + 2 * 32;

/// One decoded servo packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServoPacket {
    /// ArduPilot's frame rate, Hz (> 0).
    pub frame_rate_hz: u16,
    /// ArduPilot's frame counter.
    pub frame_count: u32,
    /// PWM per channel, µs (channels beyond `channels` are 0).
    pub pwm: [u16; 32],
    /// 16 or 32.
    pub channels: u8,
}

/// Why a datagram is not a servo packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ServoPacketError {
    /// Neither 40 nor 72 bytes.
    #[error("servo packet of {0} bytes (expected 40 or 72)")]
    Length(usize),
    /// The magic does not match the length.
    #[error("servo packet magic {magic} does not match its {len} bytes (18458 = 40, 29569 = 72)")]
    Magic {
        /// The magic received.
        magic: u16,
        /// The datagram's length.
        len: usize,
    },
    /// `frame_rate` is 0.
    #[error("servo packet with frame rate 0")]
    FrameRate,
}

fn u16_at(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}

/// Decode a datagram from ArduPilot.
pub fn decode_servo_packet(bytes: &[u8]) -> Result<ServoPacket, ServoPacketError> {
    let (expected_magic, channels) = match bytes.len() {
        PACKET_16_LEN => (MAGIC_16, 16),
        PACKET_32_LEN => (MAGIC_32, 32),
        n => return Err(ServoPacketError::Length(n)),
    };
    let magic = u16_at(bytes, 0);
    if magic != expected_magic {
        return Err(ServoPacketError::Magic {
            magic,
            len: bytes.len(),
        });
    }
    let frame_rate_hz = u16_at(bytes, 2);
    if frame_rate_hz == 0 {
        return Err(ServoPacketError::FrameRate);
    }
    let frame_count = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    let mut pwm = [0u16; 32];
    for (k, p) in pwm.iter_mut().take(channels).enumerate() {
        *p = u16_at(bytes, 8 + 2 * k);
    }
    Ok(ServoPacket {
        frame_rate_hz,
        frame_count,
        pwm,
        channels: channels as u8,
    })
}

/// Encode a packet the way ArduPilot does (for test clients and tools).
pub fn encode_servo_packet(p: &ServoPacket) -> Vec<u8> {
    let channels = if p.channels == 32 { 32 } else { 16 };
    let magic = if channels == 32 { MAGIC_32 } else { MAGIC_16 };
    let mut v = Vec::with_capacity(8 + 2 * channels);
    v.extend_from_slice(&magic.to_le_bytes());
    v.extend_from_slice(&p.frame_rate_hz.to_le_bytes());
    v.extend_from_slice(&p.frame_count.to_le_bytes());
    for pwm in &p.pwm[..channels] {
        v.extend_from_slice(&pwm.to_le_bytes());
    }
    v
}

/// Rotor command of a PWM width: (pwm − 1000) / 1000 clamped to 0..1.
pub fn pwm_to_command(pwm_us: u16) -> f64 {
    ((f64::from(pwm_us) - 1000.0) / 1000.0).clamp(0.0, 1.0)
}

/// The PWM width of a rotor command (the inverse, rounded; for test clients).
pub fn command_to_pwm(command: f64) -> u16 {
    let c = if command.is_nan() {
        0.0
    } else {
        command.clamp(0.0, 1.0)
    };
    (1000.0 + 1000.0 * c).round() as u16
}

/// ArduCopter motors 1..4 (servo outputs 1..4) as rotor commands.
pub fn motor_commands(p: &ServoPacket) -> [f64; 4] {
    [0, 1, 2, 3].map(|k| pwm_to_command(p.pwm[k]))
}
