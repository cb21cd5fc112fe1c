//! # The stored mission
//!
//! Holds the validated items of the last completed upload (or of [`MissionStore::load`]),
//! the current item, and two counters the navigator watches: `generation` (bumped when the
//! mission is replaced or cleared) and `current_revision` (bumped when a ground station
//! sets the current item). The navigator advances the current item itself with
//! [`MissionStore::advance_to`], which does not bump the revision.
//! DO_JUMP repeat counters live beside the items (as PX4 keeps them in its stored items):
//! [`MissionStore::jumps_done`] per item, zeroed when the mission is replaced or cleared
//! and by [`MissionStore::reset_jumps`] (MAV_CMD_DO_SET_MISSION_CURRENT param2 = 1, or a
//! mission started again from its beginning), which bumps `reset_revision`.
//! The same store holds the FENCE and RALLY plans (one store per `MAV_MISSION_TYPE`; the
//! current item and the jump counters then go unused).
//! Capacity is fixed at construction (`MIS_CAPACITY`), so uploads never reallocate.

use super::item::MissionItem;

/// Why [`MissionStore::load`] refused a mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum MissionLoadError {
    /// More items than the store holds.
    #[error("mission has {count} items, the store holds {capacity}")]
    NoSpace {
        /// Items offered.
        count: usize,
        /// Store capacity.
        capacity: u16,
    },
    /// An item cannot be flown.
    #[error("mission item {seq} rejected (MAV_MISSION_RESULT {result})")]
    Item {
        /// Index of the item.
        seq: usize,
        /// `MAV_MISSION_RESULT`.
        result: u8,
    },
}

/// The stored mission.
#[derive(Debug, Clone)]
pub struct MissionStore {
    items: Vec<MissionItem>,
    capacity: u16,
    current: u16,
    generation: u32,
    current_revision: u32,
    reset_revision: u32,
    opaque_id: u32,
    jumps_done: Vec<u16>,
}

/// FNV-1a over the items' fields: the plan id MISSION_ACK / MISSION_COUNT / MISSION_CURRENT
/// carry (`opaque_id`, `mission_id`) so a client can tell whether it has the same plan.
/// Never 0 for a non-empty mission (0 means "no plan").
fn plan_id(items: &[MissionItem]) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= u32::from(*b);
            h = h.wrapping_mul(0x0100_0193);
        }
    };
    for it in items {
        eat(&it.seq.to_le_bytes());
        eat(&[it.frame, it.autocontinue]);
        eat(&it.command.to_le_bytes());
        for p in [it.param1, it.param2, it.param3, it.param4, it.z] {
            eat(&p.to_bits().to_le_bytes());
        }
        eat(&it.x.to_le_bytes());
        eat(&it.y.to_le_bytes());
    }
    if items.is_empty() {
        0
    } else {
        h.max(1)
    }
}

impl MissionStore {
    /// An empty store for up to `capacity` items (memory reserved now).
    pub fn new(capacity: u16) -> Self {
        Self {
            items: Vec::with_capacity(usize::from(capacity)),
            capacity,
            current: 0,
            generation: 0,
            current_revision: 0,
            reset_revision: 0,
            opaque_id: 0,
            jumps_done: Vec::with_capacity(usize::from(capacity)),
        }
    }

    /// The plan id (`opaque_id` / `mission_id`), 0 when empty.
    pub fn opaque_id(&self) -> u32 {
        self.opaque_id
    }

    /// The items (seq = index).
    pub fn items(&self) -> &[MissionItem] {
        &self.items
    }

    /// Item `seq`.
    pub fn item(&self, seq: u16) -> Option<&MissionItem> {
        self.items.get(usize::from(seq))
    }

    /// Number of items.
    pub fn count(&self) -> u16 {
        self.items.len() as u16
    }

    /// Capacity (`MIS_CAPACITY`).
    pub fn capacity(&self) -> u16 {
        self.capacity
    }

    /// Current item.
    pub fn current(&self) -> u16 {
        self.current
    }

    /// Bumped whenever the mission is replaced or cleared.
    pub fn generation(&self) -> u32 {
        self.generation
    }

    /// Bumped whenever a ground station sets the current item.
    pub fn current_revision(&self) -> u32 {
        self.current_revision
    }

    /// Bumped by [`Self::reset_jumps`].
    pub fn reset_revision(&self) -> u32 {
        self.reset_revision
    }

    /// How many times the DO_JUMP at `seq` has jumped since the last reset.
    pub fn jumps_done(&self, seq: u16) -> u16 {
        self.jumps_done.get(usize::from(seq)).copied().unwrap_or(0)
    }

    /// The DO_JUMP at `seq` jumped once more.
    pub fn note_jump(&mut self, seq: u16) {
        if let Some(n) = self.jumps_done.get_mut(usize::from(seq)) {
            *n = n.saturating_add(1);
        }
    }

    /// Every DO_JUMP counter back to zero.
    pub fn reset_jumps(&mut self) {
        self.jumps_done.iter_mut().for_each(|n| *n = 0);
        self.reset_revision = self.reset_revision.wrapping_add(1);
    }

    /// Replace the mission by `items` after validating every one, and the whole plan (for
    /// in-process runs and plan files). On error the store is unchanged.
    pub fn load(&mut self, items: &[MissionItem]) -> Result<(), MissionLoadError> {
        if items.len() > usize::from(self.capacity) {
            return Err(MissionLoadError::NoSpace {
                count: items.len(),
                capacity: self.capacity,
            });
        }
        for (seq, it) in items.iter().enumerate() {
            it.validate()
                .map_err(|result| MissionLoadError::Item { seq, result })?;
        }
        if let Some(first) = items.first() {
            super::item::validate_plan(items, first.mission_type).map_err(|(seq, result)| {
                MissionLoadError::Item {
                    seq: usize::from(seq),
                    result,
                }
            })?;
            if items.iter().any(|it| it.mission_type != first.mission_type) {
                return Err(MissionLoadError::Item {
                    seq: items
                        .iter()
                        .position(|it| it.mission_type != first.mission_type)
                        .unwrap_or(0),
                    result: super::item::mav_mission_result::UNSUPPORTED,
                });
            }
        }
        let mut staged = Vec::with_capacity(usize::from(self.capacity));
        staged.extend_from_slice(items);
        self.replace(&mut staged);
        Ok(())
    }

    /// Swap in a fully received, validated mission (the protocol's staging buffer; the old
    /// items end up in `staged` so its allocation is reused). Renumbers seq, picks the
    /// current item (the one flagged `current`, else 0).
    pub(crate) fn replace(&mut self, staged: &mut Vec<MissionItem>) {
        core::mem::swap(&mut self.items, staged);
        staged.clear();
        let mut current = 0;
        for (i, it) in self.items.iter_mut().enumerate() {
            it.seq = i as u16;
            if it.current != 0 {
                current = i as u16;
            }
            it.current = 0;
        }
        self.current = current;
        self.opaque_id = plan_id(&self.items);
        self.generation = self.generation.wrapping_add(1);
        self.jumps_done.clear();
        self.jumps_done.resize(self.items.len(), 0);
    }

    /// Remove every item.
    pub fn clear(&mut self) {
        self.items.clear();
        self.jumps_done.clear();
        self.current = 0;
        self.opaque_id = 0;
        self.generation = self.generation.wrapping_add(1);
    }

    /// A ground station sets the current item; false if `seq` is out of range.
    pub fn set_current(&mut self, seq: u16) -> bool {
        if seq < self.count() {
            self.current = seq;
            self.current_revision = self.current_revision.wrapping_add(1);
            true
        } else {
            false
        }
    }

    /// The navigator moves on to `seq` (clamped to the last item).
    pub fn advance_to(&mut self, seq: u16) {
        if self.items.is_empty() {
            self.current = 0;
        } else {
            self.current = seq.min(self.count() - 1);
        }
    }
}
