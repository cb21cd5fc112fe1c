//! # Target: the whole ground-station path of the vehicle (codec → router → services)
//!
//! Input: a session — datagrams from up to three ground stations on two links (valid
//! protocol sequences: mission uploads and downloads, parameter sets and reads, commands,
//! interleaved at random, with hostile frames mixed in), simulator frames and GCS polls as
//! the simulated clock advances (mission retries and timeouts fire). Each datagram is
//! decoded by [`GcsCodec`] and every frame handed to [`Vehicle::on_gcs_message`].
//!
//! Invariants after every frame and tick, against a model:
//! - parameters: only a PARAM_SET changes one, only the one it names, to a value its
//!   definition accepts, and the PARAM_VALUE sent back carries the stored value; nothing
//!   else (ticks included) changes a parameter;
//! - mission: the stored items change only when the sender gets MISSION_ACK(ACCEPTED) for
//!   this message (the last item of its upload, a count of 0, MISSION_CLEAR_ALL); an upload
//!   stores exactly the count its MISSION_COUNT announced, and every stored item is one
//!   that sender sent with that seq since that count; ticks never change the items;
//! - bounded output: at most 16 messages per inbound frame.

use crate::frames::{self, Request, WireFrame};
use crate::{run, Budget, Progress, Report};
use autopilot::gcs::messages::GcsOutbound;
use autopilot::gcs::params_service::encode_value;
use autopilot::gcs::{Destination, GcsInbound};
use autopilot::link::gcs_codec::GcsCodec;
use autopilot::mission::{MissionItem, MissionMsg, PeerId};
use autopilot::params::ParamRegistry;
use autopilot::types::VehicleState;
use autopilot::vehicle::{Vehicle, VehicleConfig};
use proptest::collection::vec;
use proptest::prelude::*;
use std::collections::HashMap;

/// One step of a session.
#[derive(Debug, Clone)]
pub enum Step {
    /// A datagram from ground station `gcs` (0..3) on `link`.
    Datagram { link: u16, bytes: Vec<u8> },
    /// Advance the clock by `dt_ms`, one simulator frame (state on the ground or hovering)
    /// and a GCS poll.
    Tick { dt_ms: u16, airborne: bool },
}

const GCS: [(u8, u8); 3] = [(255, 190), (245, 190), (250, 1)];

fn upload_script(gcs: usize) -> impl Strategy<Value = Vec<WireFrame>> {
    (0u16..5, vec(frames::mission_item(), 4), any::<bool>()).prop_map(move |(count, items, int)| {
        let mut out = vec![wire(
            gcs,
            Request::MissionCount {
                target: (1, 1),
                count,
                mission_type: 0,
            },
        )];
        for (seq, mut item) in items.into_iter().take(usize::from(count)).enumerate() {
            item.seq = seq as u16;
            item.mission_type = 0;
            out.push(wire(
                gcs,
                Request::MissionItem {
                    target: (1, 1),
                    int,
                    item,
                },
            ));
        }
        out
    })
}

fn download_script(gcs: usize) -> impl Strategy<Value = Vec<WireFrame>> {
    (0u16..5).prop_map(move |n| {
        let mut out = vec![wire(
            gcs,
            Request::MissionRequestList {
                target: (1, 1),
                mission_type: 0,
            },
        )];
        for seq in 0..n {
            out.push(wire(
                gcs,
                Request::MissionRequest {
                    target: (1, 1),
                    int: true,
                    seq,
                    mission_type: 0,
                },
            ));
        }
        out.push(wire(
            gcs,
            Request::MissionAck {
                target: (1, 1),
                result: 0,
                mission_type: 0,
            },
        ));
        out
    })
}

fn wire(gcs: usize, request: Request) -> WireFrame {
    WireFrame {
        request,
        sender: GCS[gcs],
        seq: 0,
        v2: true,
        signature: None,
        damage: frames::Damage::None,
    }
}

fn hostile(gcs: usize) -> impl Strategy<Value = Vec<WireFrame>> {
    vec(frames::wire_frame(), 1..4).prop_map(move |mut v| {
        for f in v.iter_mut() {
            if f.sender.0 > 200 {
                f.sender = GCS[gcs];
            }
        }
        v
    })
}

fn script() -> impl Strategy<Value = (usize, Vec<WireFrame>)> {
    (
        0usize..3,
        0u32..7,
        upload_script(0),
        download_script(0),
        hostile(0),
    )
        .prop_map(|(gcs, k, u, d, h)| {
            let mut s = match k {
                0..=2 => u,
                3 => d,
                _ => h,
            };
            for f in s.iter_mut() {
                if f.sender == GCS[0] {
                    f.sender = GCS[gcs];
                }
            }
            (gcs, s)
        })
}

/// Interleave scripts of several ground stations (each keeps its own order), with ticks.
fn session() -> impl Strategy<Value = Vec<Step>> {
    (
        vec(script(), 1..5),
        vec(any::<u8>(), 32),
        vec((0u16..400, any::<bool>()), 16),
    )
        .prop_map(|(scripts, picks, ticks)| {
            let mut queues: Vec<(usize, std::collections::VecDeque<WireFrame>)> =
                scripts.into_iter().map(|(g, s)| (g, s.into())).collect();
            let mut steps = Vec::new();
            let mut k = 0;
            while queues.iter().any(|(_, q)| !q.is_empty()) {
                let pick = usize::from(picks[k % picks.len()]);
                k += 1;
                if pick % 5 == 0 {
                    let (dt_ms, airborne) = ticks[k % ticks.len()];
                    steps.push(Step::Tick { dt_ms, airborne });
                    continue;
                }
                let live: Vec<usize> = (0..queues.len())
                    .filter(|&i| !queues[i].1.is_empty())
                    .collect();
                let i = live[pick % live.len()];
                let (gcs, q) = &mut queues[i];
                if let Some(f) = q.pop_front() {
                    steps.push(Step::Datagram {
                        link: (*gcs % 2) as u16,
                        bytes: f.bytes(),
                    });
                }
            }
            steps.push(Step::Tick {
                dt_ms: 6000,
                airborne: false,
            });
            steps
        })
}

#[derive(Debug, Default)]
struct UploadModel {
    count: u16,
    sent: HashMap<u16, Vec<MissionItem>>,
}

fn params_of(v: &Vehicle) -> Vec<f64> {
    v.registry().iter().map(|(_, _, x)| x).collect()
}

fn items_of(v: &Vehicle) -> Vec<MissionItem> {
    v.mission().store().items().to_vec()
}

fn same_item(a: &MissionItem, b: &MissionItem) -> bool {
    let f = |m: &MissionItem| {
        (
            m.frame,
            m.command,
            m.autocontinue,
            [m.param1, m.param2, m.param3, m.param4, m.z].map(f32::to_bits),
            m.x,
            m.y,
        )
    };
    f(a) == f(b)
}

fn check_frame(
    v: &mut Vehicle,
    now_s: f64,
    link: u16,
    frame: &autopilot::link::gcs_codec::DecodedFrame,
    uploads: &mut HashMap<PeerId, UploadModel>,
) -> Result<(), String> {
    let inbound = frame.on_link(link);
    let from = inbound.from;
    let before_params = params_of(v);
    let before_items = items_of(v);
    // The model sees every mission message addressed to us (the router drops the rest).
    let for_us = inbound
        .target
        .is_none_or(|(s, c)| (s == 0 || s == 1) && (c == 0 || c == 1))
        && (from.system, from.component) != (1, 1);
    match inbound.msg {
        _ if !for_us => {}
        GcsInbound::Mission(MissionMsg::Count {
            count,
            mission_type: 0,
        }) => {
            uploads.insert(
                from,
                UploadModel {
                    count,
                    sent: HashMap::new(),
                },
            );
        }
        GcsInbound::Mission(MissionMsg::Item(it)) if it.mission_type == 0 => {
            uploads
                .entry(from)
                .or_default()
                .sent
                .entry(it.seq)
                .or_default()
                .push(it);
        }
        _ => {}
    }
    let out: Vec<(Destination, GcsOutbound)> = v.on_gcs_message(now_s, &inbound).collect();
    if out.len() > 16 {
        return Err(format!(
            "{} replies to one frame {:?}",
            out.len(),
            inbound.msg
        ));
    }
    // Parameters.
    let after_params = params_of(v);
    let changed: Vec<usize> = (0..after_params.len())
        .filter(|&i| after_params[i].to_bits() != before_params[i].to_bits())
        .collect();
    if !changed.is_empty() {
        let GcsInbound::ParamSet { name, .. } = inbound.msg else {
            return Err(format!("{:?} changed parameters {changed:?}", inbound.msg));
        };
        let reg = v.registry();
        let Some((idx, def, value)) = reg.by_name(name.as_str()) else {
            return Err(format!(
                "PARAM_SET of unknown {:?} changed {changed:?}",
                name.as_str()
            ));
        };
        if changed != [idx] {
            return Err(format!("PARAM_SET {} changed {changed:?}", def.name));
        }
        def.check(value)
            .map_err(|e| format!("stored value refused by its definition: {e}"))?;
        let (wire, _) = encode_value(def, value);
        let echoed = out.iter().any(|(_, m)| {
            matches!(m, GcsOutbound::ParamValue(p) if p.name.as_str() == def.name && p.value.to_bits() == wire.to_bits())
        });
        if !echoed {
            return Err(format!(
                "PARAM_SET {} stored {value} but no PARAM_VALUE carries it",
                def.name
            ));
        }
    }
    // Mission.
    let after_items = items_of(v);
    let items_changed = after_items.len() != before_items.len()
        || after_items
            .iter()
            .zip(&before_items)
            .any(|(a, b)| !same_item(a, b));
    if items_changed {
        let acked = out.iter().any(|(d, m)| {
            matches!(m, GcsOutbound::MissionAck { result: 0, .. })
                && matches!(d, Destination::Peer(p) if *p == from)
        });
        if !acked {
            return Err(format!(
                "{:?} changed the mission without MISSION_ACK(ACCEPTED)",
                inbound.msg
            ));
        }
        match inbound.msg {
            GcsInbound::Mission(MissionMsg::Item(_)) => {
                let Some(m) = uploads.get(&from) else {
                    return Err("mission stored from a sender that sent no MISSION_COUNT".into());
                };
                if after_items.len() != usize::from(m.count) {
                    return Err(format!(
                        "stored {} items, MISSION_COUNT said {}",
                        after_items.len(),
                        m.count
                    ));
                }
                for (seq, it) in after_items.iter().enumerate() {
                    let sent = m.sent.get(&(seq as u16)).map(Vec::as_slice).unwrap_or(&[]);
                    if !sent.iter().any(|s| same_item(s, it)) {
                        return Err(format!(
                            "stored item {seq} {it:?} was never sent with that seq"
                        ));
                    }
                }
            }
            GcsInbound::Mission(MissionMsg::ClearAll { .. })
            | GcsInbound::Mission(MissionMsg::Count { count: 0, .. }) => {
                if !after_items.is_empty() {
                    return Err("clear left items".into());
                }
            }
            ref m => return Err(format!("{m:?} changed the mission")),
        }
    }
    Ok(())
}

fn tick(v: &mut Vehicle, t: f64, airborne: bool) -> Result<(), String> {
    let before_params = params_of(v);
    let before_items = items_of(v);
    let state = VehicleState {
        position_m: [0.0, 0.0, if airborne { 5.0 } else { 0.0 }],
        ..VehicleState::default()
    };
    let frame = hil_wire::SensorFrame {
        time_usec: (t * 1e6) as u64,
        odometry: Some(hil_wire::Odometry::exact(
            (t * 1e6) as u64,
            state.position_m,
            state.velocity_m_s,
            state.euler_rad,
            state.body_rate_rad_s,
        )),
        ..hil_wire::SensorFrame::default()
    };
    let d = v.on_sensor_frame(t, &frame);
    if !d
        .rotor_command
        .iter()
        .all(|c| c.is_finite() && (0.0..=1.0).contains(c))
    {
        return Err(format!("rotor commands out of 0..1: {:?}", d.rotor_command));
    }
    let now = v.clock_s();
    let n = v.poll_gcs(now).count();
    if n > 200 {
        return Err(format!("{n} messages in one poll"));
    }
    if params_of(v) != before_params {
        return Err("a tick changed parameters".into());
    }
    let after = items_of(v);
    if after.len() != before_items.len()
        || after
            .iter()
            .zip(&before_items)
            .any(|(a, b)| !same_item(a, b))
    {
        return Err("a tick changed the mission items".into());
    }
    Ok(())
}

/// The target.
pub fn router(budget: &Budget, progress: &Progress) -> Report {
    run("gcs_router", budget, progress, session(), |steps| {
        let mut v = Vehicle::new(ParamRegistry::new(), &VehicleConfig::default())
            .map_err(|e| format!("vehicle: {e}"))?;
        let mut codec = GcsCodec::new(1, 1);
        let mut uploads: HashMap<PeerId, UploadModel> = HashMap::new();
        let mut t = 0.0f64;
        tick(&mut v, t, false)?;
        for step in steps {
            match step {
                Step::Datagram { link, bytes } => {
                    let mut frames_ok = Vec::new();
                    codec.decode_datagram(bytes, |r| {
                        if let Ok(f) = r {
                            frames_ok.push(f);
                        }
                    });
                    let now = v.clock_s();
                    for f in &frames_ok {
                        check_frame(&mut v, now, *link, f, &mut uploads)?;
                    }
                }
                Step::Tick { dt_ms, airborne } => {
                    // Frames every 100 ms up to the new time (retries at 250 ms and timeouts fire).
                    let end = t + f64::from(*dt_ms) * 1e-3;
                    while t < end {
                        t = (t + 0.1).min(end);
                        tick(&mut v, t, *airborne)?;
                    }
                }
            }
        }
        Ok(())
    })
}
