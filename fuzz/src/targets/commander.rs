//! # Target: the commander's command handler (COMMAND_LONG / COMMAND_INT)
//!
//! Input: commands (known ids with hostile parameters, NaN, infinities, wrong frames,
//! unknown ids, both encodings) interleaved with commander steps in varied situations
//! (on the ground or flying, simulator link up or down, valid state or not, a mission
//! stored or not, the ground station seen or lost, battery charge and HIL frame loss of
//! any kind), on a clock that may jump. Invariants:
//! - every command gets an outcome: an ACK with a MAV_RESULT in 0..=9 or "delegate" (for the
//!   services' own commands only);
//! - a command not ACCEPTED changes nothing: armed state, flight mode and home as before;
//! - arming changes in a command only by COMPONENT_ARM_DISARM; a step's outputs are finite.

use crate::frames;
use crate::{run, Budget, Progress, Report};
use autopilot::commander::{Command, CommandOutcome, Commander, CommanderInputs, CommanderParams};
use autopilot::types::VehicleState;
use hil_wire::GeoOrigin;
use proptest::collection::vec;
use proptest::prelude::*;

/// One step.
#[derive(Debug, Clone)]
pub enum Step {
    /// A command.
    Command(Command),
    /// A commander step `dt_ms` later.
    Step {
        dt_ms: u32,
        altitude_m: f64,
        link: bool,
        valid: bool,
        mission: u16,
        gcs_seen: bool,
        /// Battery remaining fraction fed to the commander.
        battery: Option<f64>,
        /// HIL frames lost before this step's frame.
        lost: u64,
    },
}

fn command() -> impl Strategy<Value = Command> {
    (
        (
            0u32..7,
            frames::command_id(),
            proptest::array::uniform7(frames::hostile_f32()),
        ),
        (
            0u32..6,
            any::<bool>(),
            any::<u8>(),
            any::<i32>(),
            any::<i32>(),
        ),
        (
            473_977_420i32..473_987_420,
            85_455_940i32..85_465_940,
            0.0f32..600.0,
        ),
    )
        .prop_map(
            |((kind, c, p), (k1, force, f, x, y), (lat, lon, alt))| match kind {
                0..=2 => Command::long(c, p),
                // Arming as clients send it, sometimes forced.
                3 | 4 => {
                    let p1 = match k1 {
                        0 | 1 => 1.0,
                        2 | 3 => 0.0,
                        _ => p[0],
                    };
                    Command::long(
                        400,
                        [
                            p1,
                            if force { 21196.0 } else { 0.0 },
                            0.0,
                            0.0,
                            0.0,
                            0.0,
                            0.0,
                        ],
                    )
                }
                5 => Command::int(c, f, [p[0], p[1], p[2], p[3]], x, y, p[4]),
                _ => Command::int(
                    192,
                    [3u8, 6, 0][(k1 % 3) as usize],
                    [-1.0, 1.0, 0.0, f32::NAN],
                    lat,
                    lon,
                    alt,
                ),
            },
        )
}

fn step() -> impl Strategy<Value = Step> {
    (
        (0u32..7, command()),
        (0u32..3, 0u32..100, 0u32..20_000),
        (0u32..3, 0.0f64..30.0),
        (0u32..6, 0u32..6, 0u16..4, any::<bool>()),
        (0u32..5, 0.0f64..1.0, 0u64..4),
    )
        .prop_map(
            |(
                (kind, cmd),
                (kd, a, b),
                (ka, alt),
                (kl, kv, mission, gcs_seen),
                (kb, charge, lost),
            )| {
                if kind < 4 {
                    return Step::Command(cmd);
                }
                Step::Step {
                    dt_ms: [a, b, u32::MAX][kd as usize],
                    altitude_m: [0.0, alt, f64::NAN][ka as usize],
                    link: kl != 0,
                    valid: kv != 0,
                    mission,
                    gcs_seen,
                    battery: [
                        None,
                        Some(charge),
                        Some(charge * 0.1),
                        Some(f64::NAN),
                        Some(1.0),
                    ][kb as usize],
                    lost,
                }
            },
        )
}

/// The target.
pub fn handler(budget: &Budget, progress: &Progress) -> Report {
    run(
        "commander_command",
        budget,
        progress,
        vec(step(), 1..40),
        |steps| {
            let mut c = Commander::new(CommanderParams::default(), GeoOrigin::default());
            let mut now = 0.0f64;
            let mut gcs_last: Option<f64> = None;
            for s in steps {
                match s {
                    Step::Command(cmd) => {
                        let (armed, mode, home) = (c.armed(), c.mode(), c.home());
                        let out = c.handle_command(now, cmd);
                        match out {
                            CommandOutcome::Ack { result, .. } if result > 9 => {
                                return Err(format!("MAV_RESULT {result} for {cmd:?}"));
                            }
                            CommandOutcome::Delegate
                                if ![511u16, 512, 520, 410].contains(&cmd.command) =>
                            {
                                return Err(format!("command {} delegated", cmd.command));
                            }
                            _ => {}
                        }
                        let accepted = out.result() == Some(0);
                        let same_home = match (home, c.home()) {
                            (Some(a), Some(b)) => a.map(f64::to_bits) == b.map(f64::to_bits),
                            (a, b) => a.is_none() && b.is_none(),
                        };
                        if !accepted && (c.armed() != armed || c.mode() != mode || !same_home) {
                            return Err(format!(
                                "refused {cmd:?} ({out:?}) changed armed/mode/home"
                            ));
                        }
                        if c.armed() != armed && cmd.command != 400 {
                            return Err(format!("command {} changed the armed state", cmd.command));
                        }
                    }
                    Step::Step {
                        dt_ms,
                        altitude_m,
                        link,
                        valid,
                        mission,
                        gcs_seen,
                        battery,
                        lost,
                    } => {
                        now += f64::from(*dt_ms) * 1e-3;
                        c.note_hil_frame(now, *lost);
                        if *gcs_seen {
                            gcs_last = Some(now);
                        }
                        let inputs = CommanderInputs {
                            state: VehicleState {
                                position_m: [0.0, 0.0, *altitude_m],
                                ..VehicleState::default()
                            },
                            state_valid: *valid,
                            sim_link_alive: *link,
                            gcs_last_seen_s: gcs_last,
                            link_now_s: None,
                            mission_count: *mission,
                            nav: Default::default(),
                            battery_remaining: *battery,
                            thrust_fraction: None,
                        };
                        let o = c.step(now, &inputs);
                        if o.home_m.is_some_and(|h| !h.iter().all(|v| v.is_finite())) {
                            return Err(format!("non-finite home {:?}", o.home_m));
                        }
                        if o.motors_enabled && !o.armed {
                            return Err("motors enabled while disarmed".into());
                        }
                    }
                }
            }
            Ok(())
        },
    )
}
