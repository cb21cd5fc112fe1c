//! # Delay buffers: fixed-capacity FIFO rings for the delayed fusion horizon
//!
//! The filter runs at the **delayed horizon** t_h = t_now − d, d the largest configured
//! delay of the aiding sources in use (EKF2's scheme). Two kinds of buffers hold what lies
//! between t_h and now:
//! - the IMU ring: every sample newer than t_h, in time order; the filter consumes the
//!   oldest once it is older than t_now − d, and the output state (`output`) is the filter
//!   state carried through the rest;
//! - one measurement ring per aiding source, each entry stamped with its time of validity
//!   (arrival − the source's delay); an entry is fused when the filter reaches that time.
//!
//! [`Ring`] allocates its storage once (at construction) and never again: pushing onto a
//! full ring drops the oldest entry and says so, so a burst of input cannot grow memory.

/// A fixed-capacity FIFO ring.
#[derive(Debug, Clone)]
pub struct Ring<T> {
    slots: Vec<T>,
    head: usize,
    len: usize,
}

impl<T: Copy + Default> Ring<T> {
    /// A ring holding up to `capacity` (≥ 1) entries.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            slots: vec![T::default(); capacity.max(1)],
            head: 0,
            len: 0,
        }
    }

    /// Maximum number of entries.
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Append at the newest end; returns the dropped oldest entry when the ring was full.
    pub fn push(&mut self, value: T) -> Option<T> {
        let cap = self.slots.len();
        if self.len == cap {
            let dropped = self.slots[self.head];
            self.slots[self.head] = value;
            self.head = (self.head + 1) % cap;
            Some(dropped)
        } else {
            let tail = (self.head + self.len) % cap;
            self.slots[tail] = value;
            self.len += 1;
            None
        }
    }

    /// The oldest entry.
    pub fn front(&self) -> Option<&T> {
        (self.len > 0).then(|| &self.slots[self.head])
    }

    /// The newest entry.
    pub fn back(&self) -> Option<&T> {
        (self.len > 0).then(|| &self.slots[(self.head + self.len - 1) % self.slots.len()])
    }

    /// Remove and return the oldest entry.
    pub fn pop_front(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        let v = self.slots[self.head];
        self.head = (self.head + 1) % self.slots.len();
        self.len -= 1;
        Some(v)
    }

    /// Remove every entry (the storage stays).
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// The `k`-th entry from the oldest.
    pub fn get(&self, k: usize) -> Option<&T> {
        (k < self.len).then(|| &self.slots[(self.head + k) % self.slots.len()])
    }

    /// Remove the `n` oldest entries (all of them if fewer).
    pub fn drop_front(&mut self, n: usize) {
        let n = n.min(self.len);
        self.head = (self.head + n) % self.slots.len();
        self.len -= n;
    }

    /// The entries, oldest first, mutable.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = &mut T> + '_ {
        let (head, len) = (self.head, self.len);
        let (a, b) = self.slots.split_at_mut(head);
        // Oldest first: slots[head..] then the wrapped part slots[..head].
        let wrapped = len.saturating_sub(b.len());
        let first = len.min(b.len());
        b[..first].iter_mut().chain(a[..wrapped].iter_mut())
    }

    /// The entries, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &T> + '_ {
        let cap = self.slots.len();
        (0..self.len).map(move |k| &self.slots[(self.head + k) % cap])
    }
}

/// A measurement stamped with its time of validity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timed<T> {
    /// Time of validity, s: arrival time − the source's delay.
    pub valid_time_s: f64,
    /// The measurement.
    pub value: T,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn given_full_ring_when_pushed_then_oldest_dropped_in_fifo_order() {
        let mut r = Ring::<u32>::with_capacity(3);
        assert!(r.push(1).is_none());
        r.push(2);
        r.push(3);
        assert_eq!(r.push(4), Some(1));
        assert_eq!(r.iter().copied().collect::<Vec<_>>(), vec![2, 3, 4]);
        assert_eq!(r.front(), Some(&2));
        assert_eq!(r.back(), Some(&4));
        assert_eq!(r.get(1), Some(&3));
        for v in r.iter_mut() {
            *v += 10;
        }
        assert_eq!(r.iter().copied().collect::<Vec<_>>(), vec![12, 13, 14]);
        r.drop_front(1);
        assert_eq!(r.front(), Some(&13));
        r.push(15);
        r.push(16);
        assert_eq!(r.iter().copied().collect::<Vec<_>>(), vec![14, 15, 16]);
        assert_eq!(r.pop_front(), Some(14));
        r.clear();
        r.push(2);
        r.push(3);
        r.push(4);
        assert_eq!(r.pop_front(), Some(2));
        assert_eq!(r.len(), 2);
        r.clear();
        assert!(r.is_empty() && r.pop_front().is_none());
    }
}
