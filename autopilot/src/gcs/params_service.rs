//! # The MAVLink parameter protocol (vehicle side), pure
//!
//! Inputs: PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET (typed), the sim-clock time,
//! and a [`ParamHost`] (the registry plus the hook that applies a change to the running
//! controllers). Outputs: PARAM_VALUE and STATUSTEXT messages with their destination.
//!
//! Behaviour (mavlink.io "Parameter Protocol", PX4 `mavlink_parameters.cpp`):
//! - PARAM_REQUEST_LIST: every parameter, in index order, with `param_index` = its stable
//!   index and `param_count` = the registry size, to the requesting link, paced at
//!   `rate_hz` on the simulation clock (at most `max_per_poll` per poll). A new request from
//!   the same link restarts its list; several links may download at once.
//! - PARAM_REQUEST_READ: `param_index` ≥ 0 reads by index, −1 by name; the answer always
//!   carries the real index (never 65535, see DESIGN.md). Unknown → STATUSTEXT.
//! - PARAM_SET: the new value is echoed to every link as PARAM_VALUE. With a parameter file
//!   ([`ParamsService::set_durable_echo`]) the echo is an acknowledgement that the value is
//!   stored: it is held until the shell reports the atomic, fsync'd save of that change
//!   ([`ParamsService::saved`]; each accepted set bumps [`ParamsService::generation`], a
//!   newer held echo of the same parameter replaces the older one), so a crash after the
//!   echo never loses the value; a failed save releases the echoes with a CRITICAL
//!   STATUSTEXT (the value is live but not stored). Refused (nothing changes, STATUSTEXT
//!   with the reason, the OLD value echoed at once): unknown name (text only),
//!   NaN/inf, outside [min, max], non-integer for an integer parameter, a wire type that
//!   does not match the parameter (REAL32 for an integer parameter or an integer type for a
//!   real one, as PX4 does), or a value the running controllers reject
//!   ([`ParamHost::apply_param_change`] returns an error: the old value is restored).
//! - Types: real parameters travel as MAV_PARAM_TYPE_REAL32, integer ones as
//!   MAV_PARAM_TYPE_INT32 with PARAM_ENCODE_BYTEWISE (the int's bytes in the float field),
//!   as AUTOPILOT_VERSION advertises. On PARAM_SET an integer type is decoded bytewise;
//!   if that value is not acceptable but the float itself is an acceptable integer (a
//!   client using C-cast encoding, e.g. pymavlink's plain `param_set_send`), the float is
//!   used. The two cannot be confused for our ranges: a bytewise int of magnitude < 2^23 is
//!   a subnormal float, while a C-cast int ≥ 1 has bits ≥ 0x3f80_0000.
//! - Live tuning: every accepted set is applied at once through the host (the outer
//!   controller CTRL_OUTER switches bumplessly: both outer loops and the ESOs always run, see
//!   `scheduler`). [`ParamsService::take_changed`] tells the shell to persist.

use super::messages::{param_type, Destination, GcsOutbound, ParamName, ParamValue};
use crate::commander::status::{severity, StatusText};
use crate::mission::PeerId;
use crate::params::{widen_f32, ParamChange, ParamDef, ParamError, ParamKind, ParamRegistry};

/// What the parameter service needs from the vehicle.
pub trait ParamHost {
    /// The registry.
    fn registry(&self) -> &ParamRegistry;
    /// The registry, to store a set.
    fn registry_mut(&mut self) -> &mut ParamRegistry;
    /// A set was stored: apply it to the running stack. An error refuses the set (the
    /// service restores `change.old`) and its text goes to the ground station.
    fn apply_param_change(&mut self, change: &ParamChange) -> Result<(), StatusText>;
}

/// Wire encoding of a value: (float field, MAV_PARAM_TYPE).
pub fn encode_value(def: &ParamDef, value: f64) -> (f32, u8) {
    match def.kind {
        ParamKind::Float => (value as f32, param_type::REAL32),
        ParamKind::Int => {
            let i = if value.is_finite() {
                value
                    .round()
                    .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
            } else {
                0
            };
            (f32::from_bits(i as u32), param_type::INT32)
        }
    }
}

/// Why a PARAM_SET value could not even be decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WrongType {
    /// The parameter's wire type.
    pub expected: u8,
    /// The type the client sent.
    pub got: u8,
}

fn bytewise_int(value: f32, ptype: u8) -> Option<f64> {
    let b = value.to_bits();
    Some(match ptype {
        param_type::UINT8 => f64::from(b as u8),
        param_type::INT8 => f64::from(b as u8 as i8),
        param_type::UINT16 => f64::from(b as u16),
        param_type::INT16 => f64::from(b as u16 as i16),
        param_type::UINT32 => f64::from(b),
        param_type::INT32 => f64::from(b as i32),
        _ => return None,
    })
}

/// Decode a PARAM_SET value for `def` (see the module doc for the integer rule).
pub fn decode_value(def: &ParamDef, value: f32, ptype: u8) -> Result<f64, WrongType> {
    let wrong = |expected| WrongType {
        expected,
        got: ptype,
    };
    match def.kind {
        ParamKind::Float => {
            if ptype == param_type::REAL32 {
                Ok(widen_f32(value))
            } else {
                Err(wrong(param_type::REAL32))
            }
        }
        ParamKind::Int => {
            let v = bytewise_int(value, ptype).ok_or(wrong(param_type::INT32))?;
            let c_cast = f64::from(value);
            if def.check(v).is_err() && c_cast.is_finite() && def.check(c_cast).is_ok() {
                Ok(c_cast)
            } else {
                Ok(v)
            }
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct ListTransfer {
    peer: PeerId,
    next: usize,
    started_us: i64,
}

/// An echo held until its change is saved.
#[derive(Debug, Clone, Copy)]
struct HeldEcho {
    generation: u64,
    index: usize,
}

/// The parameter protocol state: the running list transfers, the echoes awaiting a save.
#[derive(Debug, Clone)]
pub struct ParamsService {
    lists: Vec<ListTransfer>,
    rate_hz: f64,
    max_per_poll: usize,
    changed: bool,
    durable_echo: bool,
    generation: u64,
    held: Vec<HeldEcho>,
}

fn param_value(reg: &ParamRegistry, index: usize) -> Option<GcsOutbound> {
    let (def, v) = reg.by_index(index)?;
    let (value, ptype) = encode_value(def, v);
    Some(GcsOutbound::ParamValue(ParamValue {
        name: ParamName::new(def.name),
        value,
        param_type: ptype,
        count: reg.len().min(usize::from(u16::MAX)) as u16,
        index: index as u16,
    }))
}

impl ParamsService {
    /// At most this many list transfers at once (one per link); more replace the oldest.
    pub const MAX_LISTS: usize = 8;

    /// A service streaming lists at `rate_hz` (sim clock), `max_per_poll` per poll.
    pub fn new(rate_hz: f64, max_per_poll: usize) -> Self {
        Self {
            lists: Vec::with_capacity(Self::MAX_LISTS),
            rate_hz: if rate_hz.is_finite() && rate_hz > 0.0 {
                rate_hz
            } else {
                250.0
            },
            max_per_poll: max_per_poll.max(1),
            changed: false,
            durable_echo: false,
            generation: 0,
            held: Vec::new(),
        }
    }

    /// True (once) after an accepted set: the shell should persist the registry (as of
    /// [`Self::generation`]).
    pub fn take_changed(&mut self) -> bool {
        core::mem::take(&mut self.changed)
    }

    /// Hold every accepted set's echo until [`Self::saved`] reports its save (the shell
    /// persists the registry). Off by default (no parameter file: echo at once).
    pub fn set_durable_echo(&mut self, on: bool) {
        self.durable_echo = on;
    }

    /// Number of accepted sets so far: a save of the registry taken now covers every set
    /// up to this generation.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Echoes waiting for a save.
    pub fn held_echoes(&self) -> usize {
        self.held.len()
    }

    /// The registry as of `generation` was saved (`Ok`) or could not be (`Err(why)`):
    /// release the echoes of the sets it covers (current values, to every link); a failure
    /// adds a CRITICAL STATUSTEXT.
    pub fn saved(
        &mut self,
        reg: &ParamRegistry,
        generation: u64,
        result: Result<(), &str>,
        mut out: impl FnMut(Destination, GcsOutbound),
    ) {
        let mut released = false;
        self.held.retain(|h| {
            if h.generation <= generation {
                if let Some(m) = param_value(reg, h.index) {
                    out(Destination::All, m);
                }
                released = true;
                false
            } else {
                true
            }
        });
        if let Err(why) = result {
            if released {
                out(
                    Destination::All,
                    GcsOutbound::StatusText(StatusText::fmt(
                        severity::CRITICAL,
                        format_args!("Parameters not saved: {why}"),
                    )),
                );
            }
        }
    }

    /// True while a list is being streamed.
    pub fn list_in_progress(&self) -> bool {
        !self.lists.is_empty()
    }

    /// PARAM_REQUEST_LIST from `peer` at `now_us`.
    pub fn request_list(&mut self, now_us: i64, peer: PeerId) {
        self.lists.retain(|l| l.peer.link != peer.link);
        if self.lists.len() >= Self::MAX_LISTS {
            self.lists.remove(0);
        }
        self.lists.push(ListTransfer {
            peer,
            next: 0,
            started_us: now_us,
        });
    }

    /// Stream the due part of every running list.
    pub fn poll(
        &mut self,
        now_us: i64,
        reg: &ParamRegistry,
        mut out: impl FnMut(Destination, GcsOutbound),
    ) {
        let n = reg.len();
        for l in &mut self.lists {
            if now_us < l.started_us {
                l.started_us = now_us;
            }
            // One immediately, then `rate_hz` per simulated second (the epsilon keeps
            // exact multiples of the period from rounding down).
            let due = (now_us - l.started_us) as f64 * self.rate_hz / 1e6;
            let allowed = ((due + 1e-9).floor() as usize + 1).min(n);
            let mut budget = self.max_per_poll;
            while l.next < allowed && budget > 0 {
                if let Some(m) = param_value(reg, l.next) {
                    out(Destination::Peer(l.peer), m);
                }
                l.next += 1;
                budget -= 1;
            }
        }
        self.lists.retain(|l| l.next < n);
    }

    /// PARAM_REQUEST_READ.
    pub fn read(
        &self,
        reg: &ParamRegistry,
        peer: PeerId,
        name: &ParamName,
        index: i16,
        mut out: impl FnMut(Destination, GcsOutbound),
    ) {
        let found = if index >= 0 {
            Some(index as usize).filter(|&i| i < reg.len())
        } else {
            ParamRegistry::index_of(name.as_str())
        };
        match found.and_then(|i| param_value(reg, i)) {
            Some(m) => out(Destination::Peer(peer), m),
            None => out(
                Destination::Peer(peer),
                GcsOutbound::StatusText(if index >= 0 {
                    StatusText::fmt(
                        severity::WARNING,
                        format_args!("Param read: no parameter at index {index}"),
                    )
                } else {
                    StatusText::fmt(
                        severity::WARNING,
                        format_args!("Param read: unknown parameter {}", name.as_str()),
                    )
                }),
            ),
        }
    }

    /// PARAM_SET.
    pub fn set<H: ParamHost + ?Sized>(
        &mut self,
        host: &mut H,
        name: &ParamName,
        value: f32,
        ptype: u8,
        mut out: impl FnMut(Destination, GcsOutbound),
    ) {
        let Some((index, def, _)) = host.registry().by_name(name.as_str()) else {
            out(
                Destination::All,
                GcsOutbound::StatusText(StatusText::fmt(
                    severity::WARNING,
                    format_args!("Param set refused: unknown {}", name.as_str()),
                )),
            );
            return;
        };
        let refusal = match decode_value(def, value, ptype) {
            Err(w) => Some(StatusText::fmt(
                severity::WARNING,
                format_args!(
                    "Param {} refused: type {} (expects {})",
                    def.name, w.got, w.expected
                ),
            )),
            Ok(v) => match host.registry_mut().set_index(index, v) {
                Err(e) => Some(refusal_text(&e)),
                Ok(change) => match host.apply_param_change(&change) {
                    Ok(()) => {
                        self.changed = true;
                        self.generation += 1;
                        if self.durable_echo {
                            // Acknowledged once stored; a newer set of the same parameter
                            // supersedes an older held echo.
                            self.held.retain(|h| h.index != index);
                            self.held.push(HeldEcho {
                                generation: self.generation,
                                index,
                            });
                            return;
                        }
                        None
                    }
                    Err(text) => {
                        // Restore the old value; it passed the checks before.
                        let _ = host.registry_mut().set_index(index, change.old);
                        Some(text)
                    }
                },
            },
        };
        if let Some(t) = refusal {
            out(Destination::All, GcsOutbound::StatusText(t));
        }
        if let Some(m) = param_value(host.registry(), index) {
            out(Destination::All, m);
        }
    }
}

fn refusal_text(e: &ParamError) -> StatusText {
    StatusText::fmt(severity::WARNING, format_args!("{e}"))
}
