//! # The signing key on disk (shell)
//!
//! Inputs: the data directory, `--signing-key FILE`, key changes from the GCS thread.
//! Outputs: the [`KeyRecord`] to start with, the key file written.
//!
//! The store is `<data-dir>/`[`KEY_FILE`], PX4 v1.18's layout (40 bytes: the 32-byte key,
//! then the timestamp as a little-endian u64), mode 0600, written atomically
//! (`gcs::persist::write_atomic_private`); a directory it has to create is made 0700. An
//! accepted SETUP_SIGNING writes it (an all-zero key removes it); the GCS thread saves the
//! timestamp every [`SAVE_PERIOD_S`] (ahead by twice that, see `link::signing`: a floor that
//! covers a crash) and exactly at shutdown. A missing file means signing off; a
//! file of the wrong size is an error at start-up (the autopilot will not silently run
//! unsigned when the operator meant it signed).
//!
//! `--signing-key FILE` provisions the store at start: FILE is a PX4 key file (40 bytes),
//! a raw 32-byte key, or a text file holding a passphrase (the key is its SHA-256, as
//! MAVProxy's `signing setup PASSPHRASE` derives it, so one passphrase serves pymavlink,
//! MAVProxy and the autopilot). Given the key already stored, its timestamp is kept.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use super::signing::{ticks_from_unix_us, KeyRecord, SecretKey};
use crate::gcs::persist;

/// The key file's name in the data directory (PX4's).
pub const KEY_FILE: &str = "mavlink-signing-key.bin";
/// The timestamp is saved this often while it advances, s.
pub const SAVE_PERIOD_S: f64 = 10.0;

/// The signing clock now: 10 µs ticks since 2015-01-01 UTC (wall clock).
pub fn now_ticks() -> u64 {
    let us = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros().min(u128::from(u64::MAX)) as u64);
    ticks_from_unix_us(us)
}

/// The store in `data_dir`.
pub fn store_path(data_dir: &Path) -> PathBuf {
    data_dir.join(KEY_FILE)
}

/// The stored record (None: no file, signing off).
pub fn load(path: &Path) -> Result<Option<KeyRecord>, String> {
    match std::fs::read(path) {
        Ok(b) => KeyRecord::from_bytes(&b)
            .map(Some)
            .map_err(|e| format!("{}: {e}", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: {e}", path.display())),
    }
}

/// Write `record` to `path` (mode 0600, atomically), or remove the file for `None`.
pub fn save(path: &Path, record: Option<KeyRecord>) -> Result<(), String> {
    match record {
        Some(r) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                if !dir.exists() {
                    let mut b = std::fs::DirBuilder::new();
                    b.recursive(true);
                    #[cfg(unix)]
                    {
                        use std::os::unix::fs::DirBuilderExt;
                        b.mode(0o700);
                    }
                    b.create(dir)
                        .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
                }
            }
            persist::write_atomic_private(path, &r.to_bytes()).map_err(|e| e.to_string())
        }
        None => match std::fs::remove_file(path) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(format!("{}: {e}", path.display())),
        },
    }
}

/// The key in a `--signing-key` file: a 40-byte PX4 key file, a raw 32-byte key, or a
/// passphrase (text; surrounding white space ignored).
pub fn read_key_file(path: &Path) -> Result<SecretKey, String> {
    let b = std::fs::read(path).map_err(|e| format!("--signing-key {}: {e}", path.display()))?;
    match b.len() {
        40 => Ok(KeyRecord::from_bytes(&b)
            .map_err(|e| format!("--signing-key {}: {e}", path.display()))?
            .key),
        32 if std::str::from_utf8(&b).is_err() => {
            let mut k = [0u8; 32];
            k.copy_from_slice(&b);
            Ok(SecretKey(k))
        }
        _ => {
            let text = std::str::from_utf8(&b)
                .map_err(|_| {
                    format!(
                        "--signing-key {}: neither a 32/40-byte key file nor a text passphrase",
                        path.display()
                    )
                })?
                .trim();
            if text.is_empty() {
                return Err(format!(
                    "--signing-key {}: empty passphrase",
                    path.display()
                ));
            }
            Ok(SecretKey::from_passphrase(text))
        }
    }
}

/// The record to start with: the stored one, replaced by `provisioned` (keeping the stored
/// timestamp when the key is the same); `changed` when the store must be rewritten.
pub fn start_record(
    stored: Option<KeyRecord>,
    provisioned: Option<SecretKey>,
    now: u64,
) -> (Option<KeyRecord>, bool) {
    match (stored, provisioned) {
        (s, None) => (s, false),
        (Some(s), Some(k)) if s.key == k => (Some(s), false),
        (s, Some(k)) => (
            Some(KeyRecord {
                key: k,
                timestamp: now.max(s.map_or(0, |r| r.timestamp)),
            }),
            true,
        ),
    }
}
