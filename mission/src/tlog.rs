//! # tlog — the standard MAVLink telemetry log (`.tlog`)
//!
//! The format QGroundControl and MAVProxy record and pymavlink's `mavutil.mavlogfile` (used by
//! `mavlogdump.py`) reads: a plain sequence of records, each
//!
//! ```text
//! [ 8 bytes: u64 big-endian, microseconds since the Unix epoch ][ one raw MAVLink frame ]
//! ```
//!
//! with no file header. pymavlink reads the stamp with `struct.unpack('>Q', ...)`, then parses
//! exactly one MAVLink 1 (0xFE) or MAVLink 2 (0xFD) frame; it also uses the two low bits of the
//! stamp as a link id (`_link = tusec & 3`), harmless for a single-link log.
//!
//! Inputs: raw frame bytes as produced by `mavlink::write_v2_msg` (or received from the wire)
//! plus a timestamp chosen by the caller (e.g. wall-clock start + simulated time, see
//! [`stamp_usec`]). Outputs: the file bytes. [`read_records`] is the minimal reader the tests
//! use; it walks the frames by their header lengths (it does not check CRCs, which needs the
//! dialect: decode a frame with the `mavlink` crate for that).
//!
//! The writer checks that each frame is one complete MAVLink frame (start byte and length agree)
//! so a bad frame cannot desynchronise the log for every reader after it.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use mavlink::consts;

/// Errors writing or reading a tlog.
#[derive(Debug, thiserror::Error)]
pub enum TlogError {
    /// The file could not be created, written or read.
    #[error("tlog {path}: {source}")]
    Io {
        /// The file (or "<writer>" for a generic writer).
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A byte that should start a frame is neither 0xFE (v1) nor 0xFD (v2).
    #[error("byte offset {offset}: 0x{byte:02X} is not a MAVLink start byte (0xFE or 0xFD)")]
    BadStart {
        /// Offset in the log (reader) or in the frame (writer: 0).
        offset: usize,
        /// The byte found.
        byte: u8,
    },
    /// A record or frame ends early.
    #[error("byte offset {offset}: truncated record ({needed} bytes needed, {available} left)")]
    Truncated {
        /// Offset of the record or frame.
        offset: usize,
        /// Bytes the record needs.
        needed: usize,
        /// Bytes available.
        available: usize,
    },
    /// A frame handed to the writer is longer than its header says (more than one frame, or
    /// trailing garbage).
    #[error("frame is {actual} bytes but its header describes {expected}")]
    LengthMismatch {
        /// Length computed from the header.
        expected: usize,
        /// Length given.
        actual: usize,
    },
    /// A MAVLink 2 frame with incompatibility flags this reader does not know.
    #[error("byte offset {offset}: unknown MAVLink 2 incompatibility flags 0x{flags:02X}")]
    UnknownFlags {
        /// Offset of the frame.
        offset: usize,
        /// The flags byte.
        flags: u8,
    },
}

/// Length in bytes of the MAVLink frame starting at `buf[0]` (from its start byte, payload
/// length and, for MAVLink 2, incompatibility flags). Errors if `buf` is too short to tell or to
/// hold the whole frame.
pub fn frame_len(buf: &[u8]) -> Result<usize, TlogError> {
    let truncated = |needed: usize| TlogError::Truncated {
        offset: 0,
        needed,
        available: buf.len(),
    };
    let (&stx, rest) = buf.split_first().ok_or_else(|| truncated(1))?;
    let len = match stx {
        mavlink::MAV_STX => {
            let payload = *rest.first().ok_or_else(|| truncated(2))? as usize;
            consts::STX_SIZE + consts::v1::HEADER_SIZE + payload + consts::CHECKSUM_SIZE
        }
        mavlink::MAV_STX_V2 => {
            if buf.len() < 3 {
                return Err(truncated(3));
            }
            let payload = buf[consts::PAYLOAD_LEN_OFFSET] as usize;
            let flags = buf[consts::v2::INCOMPAT_FLAGS_OFFSET];
            if flags & !consts::v2::SUPPORTED_IFLAGS != 0 {
                return Err(TlogError::UnknownFlags { offset: 0, flags });
            }
            let mut header = consts::v2::MIN_HEADER_SIZE;
            if flags & consts::v2::IFLAG_SYSID32 != 0 {
                header += consts::v2::SYSID32_EXTRA_HEADER_SIZE;
            }
            let mut n = consts::STX_SIZE + header + payload + consts::CHECKSUM_SIZE;
            if flags & consts::v2::IFLAG_SIGNED != 0 {
                n += consts::v2::SIGNATURE_SIZE;
            }
            n
        }
        byte => return Err(TlogError::BadStart { offset: 0, byte }),
    };
    if buf.len() < len {
        return Err(truncated(len));
    }
    Ok(len)
}

/// Timestamp for a record: `epoch_usec` (wall-clock time of sim time 0, µs since the Unix
/// epoch) plus `sim_time_s` seconds of simulated time. Negative or non-finite sim times map to
/// `epoch_usec`.
pub fn stamp_usec(epoch_usec: u64, sim_time_s: f64) -> u64 {
    if sim_time_s.is_finite() && sim_time_s > 0.0 {
        epoch_usec.saturating_add((sim_time_s * 1e6).round() as u64)
    } else {
        epoch_usec
    }
}

/// Writes tlog records to any `Write`. Buffer it (see [`TlogWriter::create`]); one record is
/// two `write_all` calls and no allocation.
#[derive(Debug)]
pub struct TlogWriter<W: Write> {
    out: W,
    records: u64,
    name: String,
}

impl TlogWriter<BufWriter<File>> {
    /// Create (truncate) a tlog file.
    pub fn create(path: &Path) -> Result<Self, TlogError> {
        let f = File::create(path).map_err(|source| TlogError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Ok(Self {
            out: BufWriter::new(f),
            records: 0,
            name: path.display().to_string(),
        })
    }
}

impl<W: Write> TlogWriter<W> {
    /// Wrap a writer.
    pub fn new(out: W) -> Self {
        Self {
            out,
            records: 0,
            name: "<writer>".into(),
        }
    }

    /// Append one record: `time_usec` (µs since the Unix epoch) and one complete raw MAVLink
    /// frame.
    pub fn write_frame(&mut self, time_usec: u64, frame: &[u8]) -> Result<(), TlogError> {
        let expected = frame_len(frame)?;
        if expected != frame.len() {
            return Err(TlogError::LengthMismatch {
                expected,
                actual: frame.len(),
            });
        }
        let io = |source| TlogError::Io {
            path: self.name.clone(),
            source,
        };
        self.out.write_all(&time_usec.to_be_bytes()).map_err(io)?;
        self.out.write_all(frame).map_err(io)?;
        self.records += 1;
        Ok(())
    }

    /// Records written so far.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Flush buffered records to the underlying writer (call before exit; also on Ctrl-C so
    /// partial logs are kept).
    pub fn flush(&mut self) -> Result<(), TlogError> {
        self.out.flush().map_err(|source| TlogError::Io {
            path: self.name.clone(),
            source,
        })
    }

    /// Flush and return the underlying writer.
    pub fn into_inner(mut self) -> Result<W, TlogError> {
        self.flush()?;
        Ok(self.out)
    }
}

/// One record read back from a tlog.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlogRecord {
    /// Microseconds since the Unix epoch.
    pub time_usec: u64,
    /// The raw MAVLink frame.
    pub frame: Vec<u8>,
}

/// Split tlog bytes into records. Errors name the byte offset of the bad record.
pub fn read_records(bytes: &[u8]) -> Result<Vec<TlogRecord>, TlogError> {
    let mut out = Vec::new();
    let mut pos = 0;
    while pos < bytes.len() {
        let rest = &bytes[pos..];
        if rest.len() < 8 {
            return Err(TlogError::Truncated {
                offset: pos,
                needed: 8,
                available: rest.len(),
            });
        }
        let mut stamp = [0u8; 8];
        stamp.copy_from_slice(&rest[..8]);
        let frame_at = pos + 8;
        let n = frame_len(&rest[8..]).map_err(|e| match e {
            TlogError::BadStart { byte, .. } => TlogError::BadStart {
                offset: frame_at,
                byte,
            },
            TlogError::Truncated {
                needed, available, ..
            } => TlogError::Truncated {
                offset: frame_at,
                needed,
                available,
            },
            TlogError::UnknownFlags { flags, .. } => TlogError::UnknownFlags {
                offset: frame_at,
                flags,
            },
            other => other,
        })?;
        out.push(TlogRecord {
            time_usec: u64::from_be_bytes(stamp),
            frame: rest[8..8 + n].to_vec(),
        });
        pos = frame_at + n;
    }
    Ok(out)
}

/// Read a tlog file into records.
pub fn read_file(path: &Path) -> Result<Vec<TlogRecord>, TlogError> {
    let bytes = std::fs::read(path).map_err(|source| TlogError::Io {
        path: path.display().to_string(),
        source,
    })?;
    read_records(&bytes)
}
