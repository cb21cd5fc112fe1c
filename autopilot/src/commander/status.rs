//! # Status texts and a fixed-capacity outbox
//!
//! Inputs: none (value types). Outputs: [`StatusText`] (what the shell sends as a MAVLink
//! STATUSTEXT: a severity `MAV_SEVERITY_*` and at most 50 bytes of text) and [`Outbox`], a
//! small array-backed queue so the per-step outputs of the commander, the navigator and the
//! mission protocol never allocate.
//!
//! Texts longer than 50 bytes are cut at a character boundary (STATUSTEXT's `text` field
//! is `char[50]`).

use core::fmt;

/// `MAV_SEVERITY` values (common.xml).
pub mod severity {
    /// System is unusable.
    pub const EMERGENCY: u8 = 0;
    /// Action must be taken immediately.
    pub const ALERT: u8 = 1;
    /// Critical conditions.
    pub const CRITICAL: u8 = 2;
    /// Error conditions.
    pub const ERROR: u8 = 3;
    /// Warning conditions.
    pub const WARNING: u8 = 4;
    /// Normal but significant.
    pub const NOTICE: u8 = 5;
    /// Informational.
    pub const INFO: u8 = 6;
    /// Debug.
    pub const DEBUG: u8 = 7;
}

/// Capacity of a STATUSTEXT's text field, bytes.
pub const STATUS_TEXT_LEN: usize = 50;

/// One STATUSTEXT to send: severity and up to 50 bytes of UTF-8 text (no allocation).
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct StatusText {
    /// `MAV_SEVERITY_*` (see [`severity`]).
    pub severity: u8,
    len: u8,
    buf: [u8; STATUS_TEXT_LEN],
}

impl StatusText {
    /// An empty text with the given severity; append with `core::fmt::Write`.
    pub fn empty(severity: u8) -> Self {
        Self {
            severity,
            len: 0,
            buf: [0; STATUS_TEXT_LEN],
        }
    }

    /// A text from a string (cut to 50 bytes at a character boundary).
    pub fn new(severity: u8, text: &str) -> Self {
        let mut s = Self::empty(severity);
        s.push_str(text);
        s
    }

    /// A formatted text, e.g. `StatusText::fmt(severity::INFO, format_args!("alt {a:.1}"))`.
    pub fn fmt(severity: u8, args: fmt::Arguments<'_>) -> Self {
        let mut s = Self::empty(severity);
        // Writing into a truncating buffer cannot fail.
        let _ = fmt::Write::write_fmt(&mut s, args);
        s
    }

    /// The text.
    pub fn as_str(&self) -> &str {
        // Only whole characters are ever copied in, so this cannot fail; fall back to "".
        core::str::from_utf8(&self.buf[..self.len as usize]).unwrap_or("")
    }

    /// The raw bytes, zero-padded to 50 (as the STATUSTEXT field wants them).
    pub fn bytes(&self) -> &[u8; STATUS_TEXT_LEN] {
        &self.buf
    }

    fn push_str(&mut self, text: &str) {
        for ch in text.chars() {
            let mut tmp = [0u8; 4];
            let enc = ch.encode_utf8(&mut tmp).as_bytes();
            let at = self.len as usize;
            if at + enc.len() > STATUS_TEXT_LEN {
                return;
            }
            self.buf[at..at + enc.len()].copy_from_slice(enc);
            self.len += enc.len() as u8;
        }
    }
}

impl fmt::Write for StatusText {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.push_str(s);
        Ok(())
    }
}

impl fmt::Debug for StatusText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StatusText({}, {:?})", self.severity, self.as_str())
    }
}

impl fmt::Display for StatusText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A fixed-capacity queue of `N` values; pushing into a full outbox drops the oldest entry
/// (the newest message is the one that matters) and counts the drop.
#[derive(Debug, Clone, Copy)]
pub struct Outbox<T: Copy, const N: usize> {
    items: [Option<T>; N],
    len: usize,
    dropped: u32,
}

impl<T: Copy, const N: usize> Default for Outbox<T, N> {
    fn default() -> Self {
        Self {
            items: [None; N],
            len: 0,
            dropped: 0,
        }
    }
}

impl<T: Copy, const N: usize> Outbox<T, N> {
    /// An empty outbox.
    pub fn new() -> Self {
        Self::default()
    }

    /// Append; if full, the oldest entry is dropped.
    pub fn push(&mut self, value: T) {
        if N == 0 {
            self.dropped += 1;
            return;
        }
        if self.len == N {
            self.items.rotate_left(1);
            self.len -= 1;
            self.dropped += 1;
        }
        self.items[self.len] = Some(value);
        self.len += 1;
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// How many entries were dropped because the outbox was full.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    /// Entry `i` (oldest first).
    pub fn get(&self, i: usize) -> Option<&T> {
        if i < self.len {
            self.items[i].as_ref()
        } else {
            None
        }
    }

    /// The entries, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &T> + '_ {
        self.items[..self.len].iter().flatten()
    }

    /// Remove everything.
    pub fn clear(&mut self) {
        self.items = [None; N];
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_text_is_cut_at_char_boundary() {
        let t = StatusText::new(severity::INFO, &"é".repeat(40));
        assert_eq!(t.as_str().len(), 50);
        assert_eq!(t.as_str().chars().count(), 25);
    }

    #[test]
    fn outbox_drops_oldest() {
        let mut o: Outbox<u8, 2> = Outbox::new();
        o.push(1);
        o.push(2);
        o.push(3);
        assert_eq!(o.iter().copied().collect::<Vec<_>>(), vec![2, 3]);
        assert_eq!(o.dropped(), 1);
    }
}
