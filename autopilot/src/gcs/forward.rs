//! # Forwarding ground-station commands to the simulator component (pure routing)
//!
//! Inputs: a decoded ground-station [`InboundFrame`] (and the link-clock time, s: the wall
//! clock in SITL, so the wait for an ACK is never cut short by a racing simulation); the
//! simulator's COMMAND_ACK ([`CommandAck`], decoded by `hil_wire`). Outputs: the command to
//! send on the HIL link ([`sim_command`], as the wire's [`SimCommand`] by [`hil_command`]),
//! and the COMMAND_ACK for the ground station that asked
//! ([`PendingForwards::resolve`]).
//!
//! Standard MAVLink routing, as PX4's mavlink module forwards to the other components of
//! its system: a COMMAND_LONG / COMMAND_INT addressed to our system (or broadcast) and to
//! component [`SIM_COMPONENT_ID`] (51, the simulator) is forwarded on the HIL link, where
//! that component lives; the simulator's ACK goes back to the link and peer the command
//! came from. Everything else addressed to another component stays ignored
//! (`gcs::router`). The autopilot re-encodes the command from itself (1/1) — the HIL link
//! accepts only the autopilot as a sender — and so remembers who asked
//! ([`PendingForwards`], fixed size, no allocation); the ACK is sent from our GCS identity
//! (1/1), carrying the command id and the simulator's result.

use super::messages::{Destination, GcsInbound, GcsOutbound, InboundFrame};
use crate::commander::command::Command;
use crate::commander::command::CommandCoords;
use crate::mission::PeerId;
use hil_wire::constants::SIM_COMPONENT_ID;
use hil_wire::{CommandAck, CommandLocation, SimCommand};

/// Forwarded commands remembered at once (a further one replaces the oldest).
pub const MAX_PENDING: usize = 8;
/// A forwarded command is forgotten after this long without an ACK, s (link clock).
pub const PENDING_TIMEOUT_S: f64 = 10.0;

/// The command in `frame` if it is one for the simulator: COMMAND_LONG / COMMAND_INT with
/// target_system ∈ {0, `system_id`} and target_component = [`SIM_COMPONENT_ID`]. A
/// broadcast component (0) is not forwarded: the autopilot answers those itself.
pub fn sim_command(frame: &InboundFrame, system_id: u8) -> Option<&Command> {
    match (&frame.msg, frame.target) {
        (GcsInbound::Command(cmd), Some((s, c)))
            if (s == 0 || s == system_id) && c == SIM_COMPONENT_ID =>
        {
            Some(cmd)
        }
        _ => None,
    }
}

/// `cmd` as the HIL link carries it to `target` (system, component): the same message
/// (COMMAND_LONG or COMMAND_INT), command id and params; re-sent from the autopilot.
pub fn hil_command(cmd: &Command, target: (u8, u8)) -> SimCommand {
    let location = match cmd.coords {
        CommandCoords::Float { param5, param6 } => CommandLocation::Long {
            param5,
            param6,
            confirmation: 0,
        },
        CommandCoords::Int { x, y, frame } => CommandLocation::Int { x, y, frame },
    };
    SimCommand {
        command: cmd.command,
        params: cmd.params,
        location,
        param7: cmd.param7,
        target_system: target.0,
        target_component: target.1,
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    peer: PeerId,
    command: u16,
    sent_s: f64,
}

/// Who asked for which forwarded command, to route the simulator's ACK back.
#[derive(Debug, Clone, Default)]
pub struct PendingForwards {
    slots: [Option<Pending>; MAX_PENDING],
}

impl PendingForwards {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Remember that `peer` sent `command` at `now_s` (a repeat from the same peer
    /// refreshes its entry; when full, the oldest entry is replaced).
    pub fn record(&mut self, now_s: f64, peer: PeerId, command: u16) {
        let entry = Pending {
            peer,
            command,
            sent_s: now_s,
        };
        let same = self
            .slots
            .iter()
            .position(|s| s.is_some_and(|p| p.peer == peer && p.command == command));
        let free = self.slots.iter().position(Option::is_none);
        let oldest = self
            .slots
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let t = |s: &Option<Pending>| s.map_or(f64::NEG_INFINITY, |p| p.sent_s);
                t(a.1).total_cmp(&t(b.1))
            })
            .map_or(0, |(i, _)| i);
        let i = same.or(free).unwrap_or(oldest);
        self.slots[i] = Some(entry);
    }

    /// The COMMAND_ACK for the ground station that sent the command `ack` answers (the
    /// earliest such request not older than [`PENDING_TIMEOUT_S`]), or `None` when nobody
    /// is waiting for it (a late or unsolicited ACK is dropped).
    pub fn resolve(&mut self, now_s: f64, ack: &CommandAck) -> Option<(Destination, GcsOutbound)> {
        for s in self.slots.iter_mut() {
            // Expired (or a non-finite clock): forget it.
            let expired = |p: Pending| {
                let age = now_s - p.sent_s;
                age.is_nan() || age > PENDING_TIMEOUT_S
            };
            if s.is_some_and(expired) {
                *s = None;
            }
        }
        let i = self
            .slots
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.filter(|p| p.command == ack.command).map(|p| (i, p)))
            .min_by(|a, b| a.1.sent_s.total_cmp(&b.1.sent_s))
            .map(|(i, _)| i)?;
        let p = self.slots[i].take()?;
        Some((
            Destination::Peer(p.peer),
            GcsOutbound::CommandAck {
                command: ack.command,
                result: ack.result,
                target_system: p.peer.system,
                target_component: p.peer.component,
            },
        ))
    }

    /// Requests waiting for an ACK.
    pub fn len(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }

    /// True when nobody waits for an ACK.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hil_command_keeps_the_message_kind_params_and_coordinates() {
        let p = [0.25, -0.5, 0.0, 0.0, 1.5, 2.5, 3.5];
        let long = hil_command(&Command::long(31010, p), (1, 51));
        assert_eq!(long.all_params(), p);
        assert!(matches!(
            long.location,
            CommandLocation::Long {
                confirmation: 0,
                ..
            }
        ));
        let cmd = Command::int(31010, 6, [0.1, 0.2, 0.0, 0.0], 123, -456, 7.5);
        let int = hil_command(&cmd, (1, 51));
        assert_eq!(
            int.location,
            CommandLocation::Int {
                x: 123,
                y: -456,
                frame: 6
            }
        );
        assert_eq!(int.params, [0.1, 0.2, 0.0, 0.0]);
        assert_eq!(
            (
                int.command,
                int.param7,
                int.target_system,
                int.target_component
            ),
            (31010, 7.5, 1, 51)
        );
    }

    fn peer(link: u8) -> PeerId {
        PeerId {
            system: 255,
            component: 190,
            link: u16::from(link),
        }
    }

    fn kick_frame(target: Option<(u8, u8)>) -> InboundFrame {
        let mut cmd = Command::long(31010, [0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        cmd.source_system = 255;
        cmd.source_component = 190;
        InboundFrame {
            from: peer(0),
            target,
            msg: GcsInbound::Command(cmd),
        }
    }

    fn ack(command: u16, result: u8) -> CommandAck {
        CommandAck {
            command,
            result,
            target_system: 1,
            target_component: 1,
        }
    }

    #[test]
    fn only_commands_addressed_to_the_simulator_component_are_forwarded() {
        assert!(sim_command(&kick_frame(Some((1, 51))), 1).is_some());
        assert!(sim_command(&kick_frame(Some((0, 51))), 1).is_some());
        // Ours, broadcast, another system, another component: not forwarded.
        for t in [
            Some((1, 1)),
            Some((1, 0)),
            Some((0, 0)),
            Some((2, 51)),
            Some((1, 52)),
        ] {
            assert!(sim_command(&kick_frame(t), 1).is_none(), "{t:?}");
        }
        let not_a_command = InboundFrame {
            from: peer(0),
            target: Some((1, 51)),
            msg: GcsInbound::ParamRequestList,
        };
        assert!(sim_command(&not_a_command, 1).is_none());
    }

    #[test]
    fn the_ack_goes_back_to_the_peer_that_asked_and_only_once() {
        let mut t = PendingForwards::new();
        t.record(1.0, peer(2), 31010);
        let (dest, msg) = t.resolve(1.1, &ack(31010, 0)).unwrap();
        assert_eq!(dest, Destination::Peer(peer(2)));
        assert_eq!(
            msg,
            GcsOutbound::CommandAck {
                command: 31010,
                result: 0,
                target_system: 255,
                target_component: 190
            }
        );
        assert!(t.resolve(1.2, &ack(31010, 0)).is_none());
        assert!(t.is_empty());
    }

    #[test]
    fn acks_match_their_command_the_earliest_asker_and_expire() {
        let mut t = PendingForwards::new();
        t.record(1.0, peer(1), 31010);
        t.record(2.0, peer(2), 31010);
        t.record(2.5, peer(3), 400);
        assert!(t.resolve(3.0, &ack(999, 3)).is_none());
        let (d, _) = t.resolve(3.0, &ack(31010, 0)).unwrap();
        assert_eq!(d, Destination::Peer(peer(1)));
        // peer 2's request (t = 2) is 9.5 s old at t = 11.5: still answered.
        let (d, _) = t.resolve(11.5, &ack(31010, 2)).unwrap();
        assert_eq!(d, Destination::Peer(peer(2)));
        // peer 3's request (t = 2.5) is more than 10 s old at t = 13: dropped.
        assert!(t.resolve(13.0, &ack(400, 0)).is_none());
        assert!(t.is_empty());
    }

    #[test]
    fn a_full_table_replaces_its_oldest_request_and_a_retry_refreshes_its_own() {
        let mut t = PendingForwards::new();
        for i in 0..MAX_PENDING as u8 {
            t.record(f64::from(i), peer(i), 31010);
        }
        t.record(8.0, peer(3), 31010); // retry: refreshes, does not add
        assert_eq!(t.len(), MAX_PENDING);
        t.record(20.0, peer(99), 31010); // replaces the oldest (peer 0 at t = 0)
        assert_eq!(t.len(), MAX_PENDING);
        let (d, _) = t.resolve(20.0, &ack(31010, 0)).unwrap();
        // Everything older than 10 s is gone; the earliest left is peer 99 at t = 20.
        assert_eq!(d, Destination::Peer(peer(99)));
        assert!(t.is_empty());
    }
}
