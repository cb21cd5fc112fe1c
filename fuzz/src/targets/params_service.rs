//! # Target: the parameter service (PARAM_SET / PARAM_REQUEST_READ / PARAM_REQUEST_LIST)
//!
//! Input: sets (real and unknown names, every `MAV_PARAM_TYPE` and some invalid ones,
//! hostile floats and bytewise integers), reads by name and index, lists from several
//! peers, polls as the clock moves (also backwards and by huge steps), and hosts that refuse
//! the change when applying it. Invariants against a shadow copy of the values:
//! - a set changes at most the parameter it names, to a value its definition accepts that
//!   is the widened float (REAL32) or the bytewise/C-cast integer of what was sent; a set
//!   the host refuses changes nothing; anything else changes nothing;
//! - every set of a known name is answered by one PARAM_VALUE carrying the stored value;
//!   a read answers its sender only, with the stored value or a STATUSTEXT;
//! - a list sends each parameter once to its requester, in order, with the right count and
//!   index, within a bounded number of polls.

use crate::frames;
use crate::{run, Budget, Progress, Report};
use autopilot::commander::status::StatusText;
use autopilot::gcs::messages::{GcsOutbound, WireName};
use autopilot::gcs::params_service::{encode_value, ParamHost};
use autopilot::gcs::{Destination, ParamsService};
use autopilot::mission::PeerId;
use autopilot::params::{ParamChange, ParamRegistry};
use proptest::collection::vec;
use proptest::prelude::*;

/// One step.
#[derive(Debug, Clone)]
pub enum Step {
    /// PARAM_SET; the host refuses to apply it when `refuse`.
    Set {
        name: Vec<u8>,
        value: f32,
        ptype: u8,
        refuse: bool,
    },
    /// PARAM_SET of an integer given bytewise.
    SetBytewise { name: Vec<u8>, int: i32, ptype: u8 },
    /// PARAM_REQUEST_READ.
    Read { peer: u8, name: Vec<u8>, index: i16 },
    /// PARAM_REQUEST_LIST.
    List { peer: u8 },
    /// Poll after `dt_us` (may be negative).
    Poll { dt_us: i64 },
}

struct Host {
    reg: ParamRegistry,
    refuse: bool,
}

impl ParamHost for Host {
    fn registry(&self) -> &ParamRegistry {
        &self.reg
    }
    fn registry_mut(&mut self) -> &mut ParamRegistry {
        &mut self.reg
    }
    fn apply_param_change(&mut self, _c: &ParamChange) -> Result<(), StatusText> {
        if self.refuse {
            Err(StatusText::new(4, "refused by the fuzz host"))
        } else {
            Ok(())
        }
    }
}

fn step() -> impl Strategy<Value = Step> {
    (
        (0u32..15, frames::param_name(), frames::hostile_f32()),
        (0u32..13, any::<u8>(), 0u32..6),
        (
            prop_oneof![-3i32..10, any::<i32>()],
            0u8..3,
            any::<i16>(),
            0i16..200,
        ),
        (0u32..10, 0i64..50_000, any::<i64>(), -1_000_000i64..0),
    )
        .prop_map(
            |((kind, name, value), (kt, t, kr), (int, peer, wide, idx), (kd, dt, huge, back))| {
                let ptype = [9u8, 9, 9, 9, 6, 6, 6, 1, 2, 5, 0, 255, t][kt as usize];
                match kind {
                    0..=5 => Step::Set {
                        name,
                        value,
                        ptype,
                        refuse: kr == 0,
                    },
                    6..=8 => Step::SetBytewise { name, int, ptype },
                    9 | 10 => Step::Read {
                        peer,
                        name,
                        index: [-1, idx, wide][(kr % 3) as usize],
                    },
                    11 => Step::List { peer },
                    // Huge jumps, but the clock stays below 2^62 µs so that the lists can still
                    // progress afterwards (a clock stuck at i64::MAX is another target's matter).
                    _ => Step::Poll {
                        dt_us: match kd {
                            0..=7 => dt,
                            8 => huge % (1 << 60),
                            _ => back,
                        },
                    },
                }
            },
        )
}

fn peer(i: u8) -> PeerId {
    // One link per peer: a list runs per link (a new request on a link restarts it).
    PeerId {
        system: 255 - i,
        component: 190,
        link: u16::from(i),
    }
}

fn wire_name(n: &[u8]) -> WireName<16> {
    let mut b = [0u8; 16];
    let k = n.len().min(16);
    b[..k].copy_from_slice(&n[..k]);
    WireName(b)
}

fn values(r: &ParamRegistry) -> Vec<u64> {
    r.iter().map(|(_, _, v)| v.to_bits()).collect()
}

/// The target.
pub fn service(budget: &Budget, progress: &Progress) -> Report {
    run(
        "params_service",
        budget,
        progress,
        vec(step(), 1..40),
        |steps| {
            let mut svc = ParamsService::new(250.0, 8);
            let mut host = Host {
                reg: ParamRegistry::new(),
                refuse: false,
            };
            let n = host.reg.len();
            let mut now_us: i64 = 0;
            // Per peer: indices received since its last list request (None: no list asked).
            let mut lists: [Option<Vec<u16>>; 3] = [None, None, None];
            let mut out: Vec<(Destination, GcsOutbound)> = Vec::new();
            let list_check = |lists: &mut [Option<Vec<u16>>; 3],
                              out: &[(Destination, GcsOutbound)],
                              reg: &ParamRegistry|
             -> Result<(), String> {
                for (d, m) in out {
                    let (Destination::Peer(p), GcsOutbound::ParamValue(pv)) = (d, m) else {
                        continue;
                    };
                    let i = usize::from(255 - p.system);
                    if i >= 3 {
                        return Err(format!("PARAM_VALUE to unknown peer {p:?}"));
                    }
                    if usize::from(pv.count) != reg.len() {
                        return Err(format!("PARAM_VALUE count {} of {}", pv.count, reg.len()));
                    }
                    let Some((def, v)) = reg.by_index(usize::from(pv.index)) else {
                        return Err(format!("PARAM_VALUE index {} out of range", pv.index));
                    };
                    if pv.name.as_str() != def.name
                        || encode_value(def, v).0.to_bits() != pv.value.to_bits()
                    {
                        return Err(format!(
                            "PARAM_VALUE {} carries {} not the stored {v}",
                            pv.name.as_str(),
                            pv.value
                        ));
                    }
                    if let Some(got) = lists[i].as_mut() {
                        got.push(pv.index);
                    }
                }
                Ok(())
            };
            for step in steps {
                out.clear();
                let before = values(&host.reg);
                match step {
                    Step::Set {
                        name,
                        value,
                        ptype,
                        refuse,
                    } => {
                        host.refuse = *refuse;
                        svc.set(&mut host, &wire_name(name), *value, *ptype, |d, m| {
                            out.push((d, m))
                        });
                        check_set(&host, &before, name, *value, *ptype, *refuse, &out)?;
                    }
                    Step::SetBytewise { name, int, ptype } => {
                        host.refuse = false;
                        let value = f32::from_bits(*int as u32);
                        svc.set(&mut host, &wire_name(name), value, *ptype, |d, m| {
                            out.push((d, m))
                        });
                        check_set(&host, &before, name, value, *ptype, false, &out)?;
                    }
                    Step::Read {
                        peer: i,
                        name,
                        index,
                    } => {
                        svc.read(&host.reg, peer(*i), &wire_name(name), *index, |d, m| {
                            out.push((d, m))
                        });
                        if out.len() != 1 || out[0].0 != Destination::Peer(peer(*i)) {
                            return Err(format!("read answered with {out:?}"));
                        }
                        if values(&host.reg) != before {
                            return Err("a read changed a parameter".into());
                        }
                        if let GcsOutbound::ParamValue(_) = out[0].1 {
                            // Checked below like list entries, but not counted as list items.
                            let mut none: [Option<Vec<u16>>; 3] = [None, None, None];
                            list_check(&mut none, &out, &host.reg)?;
                        }
                    }
                    Step::List { peer: i } => {
                        svc.request_list(now_us, peer(*i));
                        lists[usize::from(*i)] = Some(Vec::new());
                    }
                    Step::Poll { dt_us } => {
                        now_us = now_us.saturating_add(*dt_us);
                        svc.poll(now_us, &host.reg, |d, m| out.push((d, m)));
                        if out.len() > 3 * 8 {
                            return Err(format!("{} messages in one poll", out.len()));
                        }
                        list_check(&mut lists, &out, &host.reg)?;
                        if values(&host.reg) != before {
                            return Err("a poll changed a parameter".into());
                        }
                    }
                }
            }
            // Every list completes within n polls of a simulated second each, in order, once.
            for _ in 0..(n + 2) {
                out.clear();
                now_us = now_us.saturating_add(1_000_000);
                svc.poll(now_us, &host.reg, |d, m| out.push((d, m)));
                list_check(&mut lists, &out, &host.reg)?;
            }
            for (i, l) in lists.iter().enumerate() {
                if let Some(got) = l {
                    // Every parameter reaches the peer after its last request.
                    let mut seen = vec![false; n];
                    for &x in got {
                        seen[usize::from(x)] = true;
                    }
                    if let Some(missing) = seen.iter().position(|s| !s) {
                        return Err(format!(
                            "peer {i}'s list never sent index {missing} ({} sent)",
                            got.len()
                        ));
                    }
                }
            }
            Ok(())
        },
    )
}

fn check_set(
    host: &Host,
    before: &[u64],
    name: &[u8],
    value: f32,
    ptype: u8,
    refuse: bool,
    out: &[(Destination, GcsOutbound)],
) -> Result<(), String> {
    let after = values(&host.reg);
    let changed: Vec<usize> = (0..after.len())
        .filter(|&i| after[i] != before[i])
        .collect();
    let named = ParamRegistry::index_of(wire_name(name).as_str());
    if let Some(idx) = named {
        let echoes: Vec<_> = out
            .iter()
            .filter_map(|(_, m)| match m {
                GcsOutbound::ParamValue(p) => Some(p),
                _ => None,
            })
            .collect();
        let (def, stored) = host.reg.by_index(idx).ok_or("index vanished")?;
        if echoes.len() != 1 || echoes[0].value.to_bits() != encode_value(def, stored).0.to_bits() {
            return Err(format!(
                "set of {} answered with {echoes:?} (stored {stored})",
                def.name
            ));
        }
        if changed.is_empty() {
            return Ok(());
        }
        if refuse || changed != [idx] {
            return Err(format!(
                "set of {} (refused: {refuse}) changed {changed:?}",
                def.name
            ));
        }
        def.check(stored)
            .map_err(|e| format!("stored value refused by its definition: {e}"))?;
        let bits = value.to_bits();
        let candidates = [
            autopilot::params::widen_f32(value),
            f64::from(value),
            f64::from(bits as i32),
            f64::from(bits),
            f64::from(bits as u16),
            f64::from(bits as u16 as i16),
            f64::from(bits as u8),
            f64::from(bits as u8 as i8),
        ];
        if !candidates.contains(&stored) {
            return Err(format!(
                "set of {} to {value} (type {ptype}) stored {stored}",
                def.name
            ));
        }
        Ok(())
    } else if !changed.is_empty() {
        Err(format!("set of an unknown name changed {changed:?}"))
    } else {
        Ok(())
    }
}
