//! # MAVLink 2 framing (pure: bytes ↔ one frame's header, payload and CRC)
//!
//! Decoding checks the frame structure and CRC here, then parses the payload with the
//! message's generated `MessageData::deser` (rust-mavlink: the common.xml layout) or by
//! hand for the messages rust-mavlink cannot hold (a command id it does not know). The
//! generated types of rust-mavlink 0.21 have no MAVLink 2 extension fields, so extensions
//! (ODOMETRY `estimator_type`, HIL_GPS `id`/`yaw`, HIL_SENSOR `id`) are read and written
//! here, after the base fields, per common.xml; CRC_EXTRA covers the base fields only, as
//! the MAVLink specification defines it.
//!
//! Encoding appends unsigned MAVLink 2 frames (trailing zero bytes of the payload
//! truncated, as MAVLink 2 senders do; at least one byte stays) to a buffer the caller owns
//! and reuses. Nothing here panics on any input.

use crate::error::HilDecodeError;
use mavlink::{MavlinkVersion, MessageData};

const HEADER_LEN: usize = 10; // STX + 9
const CRC_LEN: usize = 2;
const SIGNATURE_LEN: usize = 13;
const IFLAG_SIGNED: u8 = 0x01;
/// Largest MAVLink 2 payload.
pub(crate) const MAX_PAYLOAD: usize = 255;

/// Who sends a frame and its sequence number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Header {
    pub(crate) seq: u8,
    pub(crate) system: u8,
    pub(crate) component: u8,
}

/// One MAVLink 2 (or, from [`split_frame_v1_or_v2`], MAVLink 1) frame cut out of a
/// datagram or stream, CRC not yet checked.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RawFrame<'a> {
    pub(crate) header: Header,
    /// A MAVLink 1 frame (start byte 0xFE: 8-bit message id, no truncation, no extensions).
    pub(crate) v1: bool,
    pub(crate) msg_id: u32,
    pub(crate) payload: &'a [u8],
    /// Bytes covered by the CRC (length byte … end of payload).
    crc_span: &'a [u8],
    crc: u16,
}

impl RawFrame<'_> {
    /// `Err(BadCrc)` unless the CRC matches with this message's CRC_EXTRA.
    pub(crate) fn check_crc(&self, extra_crc: u8) -> Result<(), HilDecodeError> {
        if mavlink::calculate_crc(self.crc_span, extra_crc) == self.crc {
            Ok(())
        } else {
            Err(HilDecodeError::BadCrc {
                msg_id: self.msg_id,
            })
        }
    }

    /// `Err(WrongSender)` unless the frame comes from `(system, component)`.
    pub(crate) fn check_sender(&self, system: u8, component: u8) -> Result<(), HilDecodeError> {
        if (self.header.system, self.header.component) == (system, component) {
            Ok(())
        } else {
            Err(HilDecodeError::WrongSender {
                msg_id: self.msg_id,
                system: self.header.system,
                component: self.header.component,
            })
        }
    }

    /// The payload zero-extended to `N` bytes (MAVLink 2 truncates trailing zeros), after
    /// checking the CRC with `extra_crc`; `Err(PayloadTooLong)` beyond `N`.
    pub(crate) fn padded<const N: usize>(&self, extra_crc: u8) -> Result<[u8; N], HilDecodeError> {
        self.check_crc(extra_crc)?;
        if self.payload.len() > N {
            return Err(HilDecodeError::PayloadTooLong {
                msg_id: self.msg_id,
                len: self.payload.len(),
            });
        }
        let mut p = [0u8; N];
        p[..self.payload.len()].copy_from_slice(self.payload);
        Ok(p)
    }

    /// Check the CRC and parse the payload as message type `D` followed by `E` bytes of
    /// MAVLink 2 extension fields (zero when truncated).
    pub(crate) fn parse<D: MessageData, const E: usize>(
        &self,
    ) -> Result<(D, [u8; E]), HilDecodeError> {
        self.check_crc(D::EXTRA_CRC)?;
        let len = self.payload.len();
        if self.v1 && len != D::ENCODED_LEN {
            // MAVLink 1 payloads are never truncated and have no extensions.
            return Err(HilDecodeError::BadPayload {
                msg_id: self.msg_id,
            });
        }
        if len > D::ENCODED_LEN + E {
            return Err(HilDecodeError::PayloadTooLong {
                msg_id: self.msg_id,
                len,
            });
        }
        let data =
            D::deser(MavlinkVersion::V2, self.payload).map_err(|_| HilDecodeError::BadPayload {
                msg_id: self.msg_id,
            })?;
        let mut ext = [0u8; E];
        if len > D::ENCODED_LEN {
            ext[..len - D::ENCODED_LEN].copy_from_slice(&self.payload[D::ENCODED_LEN..]);
        }
        Ok((data, ext))
    }
}

/// Cut the first MAVLink 2 frame off `buf`; returns it and the rest.
pub(crate) fn split_frame(buf: &[u8]) -> Result<(RawFrame<'_>, &[u8]), HilDecodeError> {
    let Some(&stx) = buf.first() else {
        return Err(HilDecodeError::Empty);
    };
    if stx != mavlink::MAV_STX_V2 {
        return Err(HilDecodeError::NotMavlink2(stx));
    }
    if buf.len() < HEADER_LEN + CRC_LEN {
        return Err(HilDecodeError::Truncated {
            needed: HEADER_LEN + CRC_LEN,
            got: buf.len(),
        });
    }
    let payload_len = buf[1] as usize;
    let incompat = buf[2];
    if incompat & !IFLAG_SIGNED != 0 {
        return Err(HilDecodeError::UnsupportedFlags(incompat));
    }
    let signature = if incompat & IFLAG_SIGNED != 0 {
        SIGNATURE_LEN
    } else {
        0
    };
    let total = HEADER_LEN + payload_len + CRC_LEN + signature;
    if buf.len() < total {
        return Err(HilDecodeError::Truncated {
            needed: total,
            got: buf.len(),
        });
    }
    let payload_end = HEADER_LEN + payload_len;
    let frame = RawFrame {
        header: Header {
            seq: buf[4],
            system: buf[5],
            component: buf[6],
        },
        v1: false,
        msg_id: u32::from_le_bytes([buf[7], buf[8], buf[9], 0]),
        payload: &buf[HEADER_LEN..payload_end],
        crc_span: &buf[1..payload_end],
        crc: u16::from_le_bytes([buf[payload_end], buf[payload_end + 1]]),
    };
    Ok((frame, &buf[total..]))
}

const V1_HEADER_LEN: usize = 6; // STX + len, seq, sys, comp, msgid
/// MAVLink 1 start byte.
pub(crate) const MAV_STX_V1: u8 = 0xFE;

/// Bytes the frame at the start of `buf` occupies, once its header is there: `Ok(None)` when
/// more bytes are needed to know, `Err` when `buf` does not start with a MAVLink 1 or 2 start
/// byte or has unsupported incompatibility flags. (For byte streams: TCP carries frames
/// split across reads.)
pub(crate) fn frame_len(buf: &[u8]) -> Result<Option<usize>, HilDecodeError> {
    match buf.first() {
        None => Ok(None),
        Some(&mavlink::MAV_STX_V2) => {
            if buf.len() < 3 {
                return Ok(None);
            }
            let incompat = buf[2];
            if incompat & !IFLAG_SIGNED != 0 {
                return Err(HilDecodeError::UnsupportedFlags(incompat));
            }
            let signature = if incompat & IFLAG_SIGNED != 0 {
                SIGNATURE_LEN
            } else {
                0
            };
            Ok(Some(HEADER_LEN + buf[1] as usize + CRC_LEN + signature))
        }
        Some(&MAV_STX_V1) => {
            if buf.len() < 2 {
                return Ok(None);
            }
            Ok(Some(V1_HEADER_LEN + buf[1] as usize + CRC_LEN))
        }
        Some(&b) => Err(HilDecodeError::NotMavlink2(b)),
    }
}

/// Cut the first MAVLink 1 or MAVLink 2 frame off `buf` (PX4's `simulator_mavlink` writes
/// MAVLink 1 while its channel's protocol is 1); returns it and the rest.
pub(crate) fn split_frame_v1_or_v2(buf: &[u8]) -> Result<(RawFrame<'_>, &[u8]), HilDecodeError> {
    if buf.first() != Some(&MAV_STX_V1) {
        return split_frame(buf);
    }
    if buf.len() < V1_HEADER_LEN + CRC_LEN {
        return Err(HilDecodeError::Truncated {
            needed: V1_HEADER_LEN + CRC_LEN,
            got: buf.len(),
        });
    }
    let payload_len = buf[1] as usize;
    let total = V1_HEADER_LEN + payload_len + CRC_LEN;
    if buf.len() < total {
        return Err(HilDecodeError::Truncated {
            needed: total,
            got: buf.len(),
        });
    }
    let payload_end = V1_HEADER_LEN + payload_len;
    let frame = RawFrame {
        header: Header {
            seq: buf[2],
            system: buf[3],
            component: buf[4],
        },
        v1: true,
        msg_id: u32::from(buf[5]),
        payload: &buf[V1_HEADER_LEN..payload_end],
        crc_span: &buf[1..payload_end],
        crc: u16::from_le_bytes([buf[payload_end], buf[payload_end + 1]]),
    };
    Ok((frame, &buf[total..]))
}

/// Append one unsigned MAVLink 2 frame (header, payload with trailing zeros truncated, CRC).
/// `payload` must be at most [`MAX_PAYLOAD`] bytes (all callers pass fixed layouts).
pub(crate) fn write_raw_v2(
    buf: &mut Vec<u8>,
    header: Header,
    msg_id: u32,
    extra_crc: u8,
    payload: &[u8],
) {
    let payload = &payload[..payload.len().min(MAX_PAYLOAD)];
    // MAVLink 2 drops trailing zero bytes of the payload (at least one byte stays).
    let len = payload
        .iter()
        .rposition(|&b| b != 0)
        .map_or(1, |i| i + 1)
        .min(payload.len());
    let start = buf.len();
    let id = msg_id.to_le_bytes();
    buf.extend_from_slice(&[
        mavlink::MAV_STX_V2,
        len as u8,
        0,
        0,
        header.seq,
        header.system,
        header.component,
        id[0],
        id[1],
        id[2],
    ]);
    buf.extend_from_slice(&payload[..len]);
    let crc = mavlink::calculate_crc(&buf[start + 1..], extra_crc);
    buf.extend_from_slice(&crc.to_le_bytes());
}

/// Append message `data` (rust-mavlink's layout of the base fields) followed by the
/// extension bytes `ext` as one frame.
pub(crate) fn write_message<D: MessageData>(
    buf: &mut Vec<u8>,
    header: Header,
    data: &D,
    ext: &[u8],
) {
    let mut payload = [0u8; MAX_PAYLOAD];
    let base = D::ENCODED_LEN;
    // `ser` writes all ENCODED_LEN bytes (it only reports a truncated length).
    data.ser(MavlinkVersion::V2, &mut payload[..base]);
    let end = (base + ext.len()).min(MAX_PAYLOAD);
    payload[base..end].copy_from_slice(&ext[..end - base]);
    write_raw_v2(buf, header, D::ID, D::EXTRA_CRC, &payload[..end]);
}

/// A sequence counter that stamps each frame a sender writes (wraps at 255).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sender {
    pub(crate) system: u8,
    pub(crate) component: u8,
    pub(crate) next_seq: u8,
}

impl Sender {
    /// The header of the next frame (advances the sequence number).
    pub(crate) fn next(&mut self) -> Header {
        let h = Header {
            seq: self.next_seq,
            system: self.system,
            component: self.component,
        };
        self.next_seq = self.next_seq.wrapping_add(1);
        h
    }
}

/// Little-endian readers on a fixed payload (the caller guarantees the length).
pub(crate) fn f32_at(p: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]])
}

/// See [`f32_at`].
pub(crate) fn i32_at(p: &[u8], i: usize) -> i32 {
    i32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]])
}

/// See [`f32_at`].
pub(crate) fn u16_at(p: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([p[i], p[i + 1]])
}
