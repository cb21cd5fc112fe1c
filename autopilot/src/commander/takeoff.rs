//! # Takeoff gate: an armed vehicle on the ground stays on the ground until asked to climb
//!
//! PX4's multicopter takeoff state machine (`TakeoffHandling`), without the spool-up wait
//! and the thrust ramp: arming on the ground does not fly the controllers; the motors idle
//! (zero collective thrust) until the position setpoint asks the vehicle to leave the
//! ground, and a vehicle that has landed goes back to idle.
//!
//! Why: the outer loops' thrust feed-forward is the hover thrust of vehicle *and* payload,
//! more than the vehicle alone weighs while the payload still rests on the ground. Flown at
//! once on arming, a hold at the current position hopped the vehicle off the ground until the
//! cable came taut (and the land detector then refused the disarm as "flying"); on an
//! estimated state, whose height on the ground wanders by tens of centimetres, the hold
//! setpoint is wherever the estimate is.
//!
//! Inputs each control tick: whether the motors may run (armed, a navigator task, a flyable
//! state), the land detector's verdict and the setpoint against the state (paper frame, z up,
//! m and m/s). Output: the [`TakeoffPhase`]; the shell flies the controllers only in
//! [`TakeoffPhase::Flight`].
//!
//! Takeoff is wanted (PX4's `FlightTask::_checkTakeoff`) when the position setpoint is more
//! than [`TAKEOFF_TRIGGER_HEIGHT_M`] above the vehicle or the velocity setpoint climbs faster
//! than [`TAKEOFF_TRIGGER_CLIMB_M_S`].

use crate::types::{PositionSetpoint, VehicleState};

/// Setpoint height above the vehicle that asks for a takeoff, m (PX4: 0.2 m).
pub const TAKEOFF_TRIGGER_HEIGHT_M: f64 = 0.2;

/// Setpoint climb rate that asks for a takeoff, m/s (PX4: 0.3 m/s).
pub const TAKEOFF_TRIGGER_CLIMB_M_S: f64 = 0.3;

/// Where the vehicle is in the takeoff sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TakeoffPhase {
    /// Motors off.
    #[default]
    Disarmed,
    /// Armed on the ground, motors idle, waiting for a setpoint that climbs.
    ReadyForTakeoff,
    /// The controllers fly the vehicle.
    Flight,
}

/// The takeoff state machine.
#[derive(Debug, Clone, Copy, Default)]
pub struct TakeoffGate {
    phase: TakeoffPhase,
}

/// Does `setpoint` ask a vehicle at `state` to leave the ground?
pub fn wants_takeoff(state: &VehicleState, setpoint: &PositionSetpoint) -> bool {
    let above = setpoint.position_m[2] - state.position_m[2];
    above > TAKEOFF_TRIGGER_HEIGHT_M || setpoint.velocity_m_s[2] > TAKEOFF_TRIGGER_CLIMB_M_S
}

impl TakeoffGate {
    /// One tick: `motors_may_run` (armed, a navigator task, a flyable state), `landed` (the
    /// land detector) and `want_takeoff` ([`wants_takeoff`]).
    pub fn step(&mut self, motors_may_run: bool, landed: bool, want_takeoff: bool) -> TakeoffPhase {
        self.phase = match (self.phase, motors_may_run) {
            (_, false) => TakeoffPhase::Disarmed,
            // Armed in the air (a simulator started airborne, a re-arm in flight): fly.
            (TakeoffPhase::Disarmed, true) if !landed => TakeoffPhase::Flight,
            (TakeoffPhase::Disarmed | TakeoffPhase::ReadyForTakeoff, true) => {
                if want_takeoff {
                    TakeoffPhase::Flight
                } else {
                    TakeoffPhase::ReadyForTakeoff
                }
            }
            (TakeoffPhase::Flight, true) if landed && !want_takeoff => {
                TakeoffPhase::ReadyForTakeoff
            }
            (TakeoffPhase::Flight, true) => TakeoffPhase::Flight,
        };
        self.phase
    }

    /// The current phase.
    pub fn phase(&self) -> TakeoffPhase {
        self.phase
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(z: f64) -> VehicleState {
        let mut s = VehicleState::default();
        s.position_m[2] = z;
        s
    }

    fn sp(z: f64, vz: f64) -> PositionSetpoint {
        PositionSetpoint {
            position_m: [0.0, 0.0, z],
            velocity_m_s: [0.0, 0.0, vz],
            ..PositionSetpoint::default()
        }
    }

    #[test]
    fn the_trigger_is_pxs_setpoint_rule() {
        assert!(
            !wants_takeoff(&at(0.84), &sp(0.84, 0.0)),
            "a hold where the estimate is"
        );
        assert!(!wants_takeoff(&at(0.0), &sp(0.19, 0.29)));
        assert!(wants_takeoff(&at(0.0), &sp(0.21, 0.0)));
        assert!(wants_takeoff(&at(0.0), &sp(0.0, 0.31)));
        assert!(
            !wants_takeoff(&at(1.0), &sp(0.5, -0.5)),
            "a landing reference"
        );
    }

    #[test]
    fn arming_on_the_ground_idles_until_a_climb_is_asked() {
        let mut g = TakeoffGate::default();
        assert_eq!(g.step(false, true, false), TakeoffPhase::Disarmed);
        assert_eq!(g.step(true, true, false), TakeoffPhase::ReadyForTakeoff);
        // The land detector flickering on the ground does not start the motors.
        assert_eq!(g.step(true, false, false), TakeoffPhase::ReadyForTakeoff);
        assert_eq!(g.step(true, true, true), TakeoffPhase::Flight);
        // Airborne: stays in flight while the detector says so.
        assert_eq!(g.step(true, false, false), TakeoffPhase::Flight);
        // Landed: idle again; a new climb takes off again.
        assert_eq!(g.step(true, true, false), TakeoffPhase::ReadyForTakeoff);
        assert_eq!(g.step(true, true, true), TakeoffPhase::Flight);
        assert_eq!(g.step(false, true, false), TakeoffPhase::Disarmed);
        assert_eq!(g.phase(), TakeoffPhase::Disarmed);
    }

    #[test]
    fn arming_in_the_air_flies_at_once() {
        let mut g = TakeoffGate::default();
        assert_eq!(g.step(true, false, false), TakeoffPhase::Flight);
    }
}
