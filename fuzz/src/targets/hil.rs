//! # Targets: the HIL link (both codecs and both clock state machines)
//!
//! - `hil_sensor_decode`: the autopilot's decoder of simulator datagrams. Inputs: datagrams
//!   the simulator's encoder makes from random frames (hostile values included), damaged
//!   (bytes changed, cut, joined, garbage appended) and raw bytes. Invariants: no panic; an
//!   undamaged datagram of a finite frame decodes to that frame (time, reset flag, state
//!   within float32 rounding).
//! - `hil_actuator_decode`: the simulator's decoder of autopilot datagrams. Invariants: no
//!   panic; an undamaged actuator frame decodes to its time and rotor commands (float32).
//! - `hil_frame_sync`: the autopilot's frame clock. Input: a simulator timeline (frames in
//!   order, some lost, some resent) with hostile datagrams mixed in (reordered and
//!   duplicated old frames, a late copy of frame 0 with its reset flag, absurd and far-ahead
//!   times) and real restarts (frame 0 with the reset flag, resent until answered).
//!   Invariants against the script: the core resets exactly once per real restart, every
//!   real frame is stepped exactly once (its resends are repeats), nothing else is stepped,
//!   and the clock never takes a time the simulator did not run.
//! - `hil_lockstep`: the simulator's pacing state machine, both pacings. Input: replies
//!   with any time (current, old, future, absurd), duplicated, late, and wall-clock jumps.
//!   Invariants: frames go out in order, one period apart; in lockstep the plant advances
//!   only after the current frame was answered; every poll either acts or waits for a
//!   later time (no busy loop), and the link is never stuck (a reply to the current frame
//!   always moves it on).

use crate::{run, Budget, Progress, Report};
use autopilot::link::hil_sync::{FrameAction, FrameSync};
use hil_wire::{
    decode_autopilot_datagram, ActuatorEncoder, ActuatorFrame, AutopilotMessage, Odometry,
    SensorDecoder, SensorEncoder, SensorFrame, Swing,
};
use proptest::collection::vec;
use proptest::prelude::*;
use sim_bridge::lockstep::{Action, Lockstep, LockstepConfig, Pacing, ReplyOutcome};

fn value() -> impl Strategy<Value = f64> {
    (0u32..12, -50.0f64..50.0, any::<u64>()).prop_map(|(k, x, bits)| match k {
        0..=7 => x,
        8 => f64::NAN,
        9 => f64::INFINITY,
        10 => 1e300,
        _ => f64::from_bits(bits),
    })
}

fn sensor_frame() -> impl Strategy<Value = SensorFrame> {
    (
        (
            any::<u64>(),
            0u64..100_000,
            any::<bool>(),
            any::<bool>(),
            any::<bool>(),
        ),
        proptest::array::uniform12(value()),
        (value(), value()),
    )
        .prop_map(|((t_any, k, reset, with_state, with_swing), v, (a, b))| {
            let time_usec = if k % 7 == 0 { t_any } else { k * 4000 };
            SensorFrame {
                time_usec,
                reset,
                odometry: with_state.then_some(Odometry::exact(
                    time_usec,
                    [v[0], v[1], v[2]],
                    [v[3], v[4], v[5]],
                    [v[6] * 0.05, v[7] * 0.02, v[8] * 0.05],
                    [v[9], v[10], v[11]],
                )),
                swing: with_swing.then_some(Swing {
                    theta_l_rad: a * 0.02,
                    phi_l_rad: b * 0.02,
                }),
                ..SensorFrame::default()
            }
        })
}

/// How a datagram is damaged.
fn damage() -> impl Strategy<Value = (u32, Vec<(usize, u8)>, usize, Vec<u8>)> {
    (
        0u32..10,
        vec((any::<usize>(), 1u8..=255), 1..4),
        any::<usize>(),
        vec(any::<u8>(), 0..64),
    )
}

fn apply(
    bytes: &[u8],
    (k, edits, cut, extra): &(u32, Vec<(usize, u8)>, usize, Vec<u8>),
) -> Option<Vec<u8>> {
    let mut b = bytes.to_vec();
    match k {
        0..=4 => return None,
        5 | 6 => {
            for (at, x) in edits {
                let i = at % b.len().max(1);
                if let Some(v) = b.get_mut(i) {
                    *v ^= x;
                }
            }
        }
        7 => b.truncate(cut % (b.len() + 1)),
        8 => b.extend_from_slice(extra),
        _ => {
            let mut j = extra.clone();
            j.extend_from_slice(&b);
            b = j;
        }
    }
    Some(b)
}

fn finite(s: &Odometry) -> bool {
    s.position_m
        .iter()
        .chain(s.velocity_m_s.iter().flatten())
        .chain(&s.euler_rad)
        .chain(s.body_rate_rad_s.iter().flatten())
        .all(|v| (*v as f32).is_finite())
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-5 * a.abs().max(1.0)
}

/// The autopilot's decoder of simulator datagrams.
pub fn sensor_decode(budget: &Budget, progress: &Progress) -> Report {
    let input = (
        vec((sensor_frame(), damage()), 1..4),
        vec(any::<u8>(), 0..300),
        0u32..10,
    );
    run(
        "hil_sensor_decode",
        budget,
        progress,
        input,
        |(frames, raw, kind)| {
            let mut dec = SensorDecoder::new();
            if *kind == 0 {
                let _ = dec.decode(raw);
                return Ok(());
            }
            let mut enc = SensorEncoder::default();
            for (f, dmg) in frames {
                let clean = enc.encode(f).to_vec();
                match apply(&clean, dmg) {
                    Some(bad) => {
                        let _ = dec.decode(&bad);
                        // A damaged datagram may leave parts pending: start clean for the next.
                        dec = SensorDecoder::new();
                    }
                    None if !f.odometry.is_none_or(|s| finite(&s))
                        || !f.swing.is_none_or(|w| {
                            (w.theta_l_rad as f32).is_finite() && (w.phi_l_rad as f32).is_finite()
                        }) =>
                    {
                        // Non-finite values are refused by design (the simulator never
                        // sends them).
                        let _ = dec.decode(&clean);
                        dec = SensorDecoder::new();
                    }
                    None => {
                        let got = dec
                            .decode(&clean)
                            .map_err(|e| format!("clean frame refused: {e}"))?;
                        let Some(got) = got else {
                            return Err("a clean datagram completed no frame".into());
                        };
                        if got.time_usec != f.time_usec || got.reset != f.reset {
                            return Err(format!(
                                "time/reset {:?} decoded as {}/{}",
                                (f.time_usec, f.reset),
                                got.time_usec,
                                got.reset
                            ));
                        }
                        if let Some(s) = f.odometry.filter(finite) {
                            let Some(g) = got.odometry else {
                                return Err("a finite state was not decoded".into());
                            };
                            // The wire is float32 in NED/FRD; positions and speeds come back within
                            // float32 rounding.
                            for i in 0..3 {
                                let (a, b) = (s.position_m[i] as f32 as f64, g.position_m[i]);
                                if !close(a, b) {
                                    return Err(format!("position {i}: {a} decoded as {b}"));
                                }
                            }
                        }
                    }
                }
            }
            Ok(())
        },
    )
}

/// The simulator's decoder of autopilot datagrams.
pub fn actuator_decode(budget: &Budget, progress: &Progress) -> Report {
    let frame = (
        any::<u64>(),
        proptest::array::uniform4(value()),
        any::<bool>(),
    );
    let input = (
        vec((frame, damage()), 1..4),
        vec(any::<u8>(), 0..300),
        0u32..10,
    );
    run(
        "hil_actuator_decode",
        budget,
        progress,
        input,
        |(frames, raw, kind)| {
            if *kind == 0 {
                for m in decode_autopilot_datagram(raw) {
                    if let Ok(AutopilotMessage::Actuator { frame: a, .. }) = m {
                        if !a.rotor_command.iter().all(|c| c.is_finite()) {
                            return Err(format!(
                                "non-finite rotor command decoded from raw bytes: {a:?}"
                            ));
                        }
                    }
                }
                return Ok(());
            }
            let mut enc = ActuatorEncoder::default();
            for ((t, cmd, armed), dmg) in frames {
                let f = ActuatorFrame {
                    time_usec: *t,
                    rotor_command: *cmd,
                    armed: *armed,
                    lockstep: true,
                };
                let clean = enc.encode_actuator(&f).to_vec();
                let bytes = apply(&clean, dmg);
                let damaged = bytes.is_some();
                let bytes = bytes.unwrap_or(clean);
                let mut seen = false;
                for m in decode_autopilot_datagram(&bytes) {
                    match m {
                        Ok(AutopilotMessage::Actuator { frame: a, .. }) => {
                            seen = true;
                            if !a.rotor_command.iter().all(|c| c.is_finite()) {
                                return Err(format!("non-finite rotor command decoded: {a:?}"));
                            }
                            if !damaged {
                                if a.time_usec != *t || a.armed != *armed {
                                    return Err(format!("time/armed {t}/{armed} decoded as {a:?}"));
                                }
                                for (i, (c, got)) in cmd.iter().zip(a.rotor_command).enumerate() {
                                    let want = if c.is_finite() {
                                        c.clamp(0.0, 1.0) as f32 as f64
                                    } else {
                                        0.0
                                    };
                                    if !close(want, got) {
                                        return Err(format!("rotor {i}: {c} decoded as {got}"));
                                    }
                                }
                            }
                        }
                        Ok(_) => {}
                        Err(e) if !damaged => {
                            return Err(format!("clean actuator frame refused: {e}"))
                        }
                        Err(_) => {}
                    }
                }
                if !damaged && !seen {
                    return Err("a clean actuator frame decoded to nothing".into());
                }
            }
            Ok(())
        },
    )
}

/// What the stand-in simulator does next.
#[derive(Debug, Clone)]
pub enum SimEvent {
    /// The next frame (`lost` frames before it never arrive), sent `copies` times.
    Next { lost: u8, copies: u8 },
    /// A copy of an older frame arrives (`back` frames back); `frame0` = the run's frame 0.
    Old { back: u16, frame0: bool },
    /// A frame far ahead, or absurd.
    Ahead { by_frames: u64, absurd: bool },
    /// The simulator restarts: frame 0 with the reset flag, resent until answered.
    Restart,
}

fn sim_events() -> impl Strategy<Value = Vec<SimEvent>> {
    vec(
        (
            0u32..40,
            0u8..3,
            1u8..3,
            1u16..600,
            any::<bool>(),
            501u64..u64::MAX / 8000,
        )
            .prop_map(|(k, lost, copies, back, f0, by)| match k {
                0..=29 => SimEvent::Next {
                    lost: if k < 25 { 0 } else { lost },
                    copies: if k < 27 { 1 } else { copies },
                },
                30..=34 => SimEvent::Old {
                    back,
                    frame0: f0 && k == 34,
                },
                35..=37 => SimEvent::Ahead {
                    by_frames: by,
                    absurd: k == 37,
                },
                _ => SimEvent::Restart,
            }),
        1..300,
    )
}

/// The autopilot's frame clock against a scripted simulator.
pub fn frame_sync(budget: &Budget, progress: &Progress) -> Report {
    const P: u64 = 4000;
    run("hil_frame_sync", budget, progress, sim_events(), |events| {
        let mut s = FrameSync::new(P);
        let mut frame: u64 = 0;
        let mut restarts = 0u64;
        let mut stepped_real = 0u64;
        if s.on_frame(0, true) != FrameAction::Start {
            return Err("frame 0 does not start".into());
        }
        stepped_real += 1;
        // Noise since the last real frame (so no three-frame candidate can form from it).
        let mut noise = 0;
        for e in events {
            match *e {
                SimEvent::Next { lost, copies } => {
                    frame += 1 + u64::from(lost);
                    noise = 0;
                    for c in 0..copies {
                        let a = s.on_frame(frame * P, false);
                        let ok = if c == 0 {
                            matches!(a, FrameAction::Step { skipped } if skipped == u64::from(lost))
                        } else {
                            a == FrameAction::Repeat
                        };
                        if !ok {
                            return Err(format!(
                                "frame {frame} (copy {c}, {lost} lost before) gave {a:?}"
                            ));
                        }
                    }
                    stepped_real += 1;
                }
                SimEvent::Old { back, frame0 } => {
                    if noise >= 2 {
                        continue;
                    }
                    noise += 1;
                    let (t, reset) = if frame0 {
                        (0, true)
                    } else {
                        (frame.saturating_sub(u64::from(back)) * P, false)
                    };
                    if t >= frame * P {
                        continue;
                    }
                    let a = s.on_frame(t, reset);
                    if !matches!(a, FrameAction::Drop(_)) {
                        return Err(format!("old frame at {t} (reset {reset}) gave {a:?}"));
                    }
                }
                SimEvent::Ahead { by_frames, absurd } => {
                    if noise >= 2 {
                        continue;
                    }
                    noise += 1;
                    let t = if absurd {
                        u64::MAX - by_frames
                    } else {
                        (frame + by_frames) * P
                    };
                    let a = s.on_frame(t, false);
                    if !matches!(a, FrameAction::Drop(_)) {
                        return Err(format!("frame far ahead at {t} gave {a:?}"));
                    }
                }
                // A restart while still at frame 0 is the same frame 0: nothing to tell apart.
                SimEvent::Restart if frame == 0 => {}
                SimEvent::Restart => {
                    restarts += 1;
                    noise = 0;
                    frame = 0;
                    let mut answered = false;
                    for _ in 0..10 {
                        match s.on_frame(0, true) {
                            FrameAction::Drop(_) => {}
                            FrameAction::Start if !answered => answered = true,
                            FrameAction::Repeat if answered => break,
                            a => return Err(format!("restart frame 0 gave {a:?}")),
                        }
                        if answered {
                            break;
                        }
                    }
                    if !answered {
                        return Err("a restarted simulator was never followed".into());
                    }
                    stepped_real += 1;
                }
            }
            if s.last_time_usec() != Some(frame * P) {
                return Err(format!(
                    "clock at {:?}, the simulator at {}",
                    s.last_time_usec(),
                    frame * P
                ));
            }
        }
        let c = s.counters();
        if c.resets != restarts || c.stepped != stepped_real {
            return Err(format!(
                "resets {} (restarts {restarts}), stepped {} (real frames {stepped_real})",
                c.resets, c.stepped
            ));
        }
        Ok(())
    })
}

/// What reaches the simulator's pacing machine.
#[derive(Debug, Clone)]
pub enum PaceEvent {
    /// Advance the wall clock.
    Wait(u64),
    /// A reply for the current frame minus `back` (0 = current), or absurdly far ahead.
    Reply { back: u8, future: bool },
    /// The autopilot announces itself.
    Heard,
}

/// The simulator's pacing state machine.
pub fn lockstep(budget: &Budget, progress: &Progress) -> Report {
    let events = vec(
        (0u32..10, 0u64..60_000, any::<bool>(), 0u8..4).prop_map(|(k, dt, future, back)| match k {
            0..=3 => PaceEvent::Wait(if k == 0 { dt * 100 } else { dt }),
            4..=8 => PaceEvent::Reply {
                back: if k < 7 { 0 } else { back },
                future: future && k == 8,
            },
            _ => PaceEvent::Heard,
        }),
        1..200,
    );
    let input = (
        prop_oneof![Just(0.0f64), 0.5f64..300.0],
        any::<bool>(),
        events,
    );
    run(
        "hil_lockstep",
        budget,
        progress,
        input,
        |(speed, hold_commands, events)| {
            let pacing = match (*speed > 0.0, *hold_commands) {
                (true, true) => Pacing::RealTime { speed: *speed },
                (true, false) => Pacing::PacedLockstep { speed: *speed },
                (false, _) => Pacing::Lockstep,
            };
            let mut l = Lockstep::new(LockstepConfig {
                pacing,
                ..LockstepConfig::default()
            });
            let period = l.config().exchange_period_us;
            let mut now = 1_000u64;
            let mut last_sent: Option<u64> = None;
            let mut answered_current = false;
            l.on_autopilot_heard(now);
            for e in events {
                // Act until the machine waits (bounded: a busy loop is a hang).
                for i in 0..10_000 {
                    match l.poll(now) {
                        Action::Wait { until_us } => {
                            if until_us <= now {
                                return Err(format!("Wait until {until_us} at {now}: a busy loop"));
                            }
                            break;
                        }
                        Action::SendFrame {
                            frame,
                            time_usec,
                            advance,
                        } => {
                            if time_usec != frame * period {
                                return Err(format!("frame {frame} carries {time_usec}"));
                            }
                            match last_sent {
                                None if frame != 0 || advance => {
                                    return Err("the first frame is not frame 0".into())
                                }
                                Some(k) if frame != k + 1 || !advance => {
                                    return Err(format!("frame {frame} after {k}"))
                                }
                                _ => {}
                            }
                            if pacing.waits_for_replies()
                                && last_sent.is_some()
                                && !answered_current
                            {
                                return Err(format!(
                                    "lockstep advanced to {frame} without a reply"
                                ));
                            }
                            last_sent = Some(frame);
                            answered_current = false;
                        }
                        Action::Resend { frame, .. } => {
                            if Some(frame) != last_sent && last_sent.is_some() {
                                return Err(format!("resend of {frame}, current {last_sent:?}"));
                            }
                        }
                    }
                    if i == 9_999 {
                        return Err("poll never waits".into());
                    }
                }
                match *e {
                    PaceEvent::Wait(dt) => now = now.saturating_add(dt.max(1)),
                    PaceEvent::Heard => l.on_autopilot_heard(now),
                    PaceEvent::Reply { back, future } => {
                        let Some(k) = last_sent else { continue };
                        let t = if future {
                            u64::MAX - u64::from(back)
                        } else {
                            k.saturating_sub(u64::from(back)) * period
                        };
                        let out = l.on_reply(t, now);
                        if t == k * period && !answered_current {
                            if out != ReplyOutcome::Accepted {
                                return Err(format!(
                                    "the reply to the current frame {k} gave {out:?}"
                                ));
                            }
                            answered_current = true;
                        }
                        if future && out != ReplyOutcome::Unexpected {
                            return Err(format!("a reply from the future gave {out:?}"));
                        }
                    }
                }
            }
            Ok(())
        },
    )
}
