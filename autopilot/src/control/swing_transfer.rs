//! # Bumpless transfer when the swing controller is switched in or out in flight
//!
//! Inputs: the attitude setpoint (u1 N, φ_d, θ_d, ψ_d rad) the outgoing outer loop gave at
//! the last tick, the one the incoming loop gives now, the step dt (s). Output: the
//! attitude setpoint to fly, equal to the outgoing one at the switch and converging to the
//! incoming one as exp(−t/τ), τ = [`TRANSFER_TIME_CONSTANT_S`].
//!
//! Why: the swing LQR is a static state feedback and ADRC's law is a function of its ESO
//! states, so at a `CTRL_OUTER` change mid-swing their tilt commands differ by up to the
//! tilt limit; stepping from one to the other would kick the attitude loop (a rate-setpoint
//! spike of λθ times the step). The offset between the two, held at the switch and decaying,
//! is the classical bumpless transfer of a controller change; to the closed loop it is a
//! decaying input disturbance, which the LQR's margins (gain margin [½, ∞)) absorb. τ = 0.1 s
//! is fast against the swing (period 2π/4.46 rad/s = 1.41 s for Table 1) and the position
//! loop, and slow against the attitude loop
//! (1/λθ = 67 ms with the swing gains), so the tilt command follows a smooth ramp the inner
//! loops track. The tilt limit is applied to the blended command. Non-finite inputs start
//! no transfer. Pure, no allocation.

use crate::control::adrc::limit_tilt;
use crate::types::AttitudeSetpoint;

/// Decay time constant of the transfer offset, s.
pub const TRANSFER_TIME_CONSTANT_S: f64 = 0.1;

/// Offsets below these are dropped (rad, N).
const NEGLIGIBLE_TILT_RAD: f64 = 1e-7;
const NEGLIGIBLE_THRUST_N: f64 = 1e-6;

/// The decaying offset between the outgoing and the incoming outer loop.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BumplessTransfer {
    /// [φ, θ] offset, rad.
    tilt_rad: [f64; 2],
    /// Collective-thrust offset, N.
    thrust_n: f64,
}

impl BumplessTransfer {
    /// Whether an offset is still being blended out.
    pub fn active(&self) -> bool {
        self.tilt_rad != [0.0; 2] || self.thrust_n != 0.0
    }

    /// Start a transfer at a controller switch: the next [`Self::apply`] outputs `outgoing`.
    pub fn start(&mut self, outgoing: &AttitudeSetpoint, incoming: &AttitudeSetpoint) {
        let d = [
            outgoing.euler_rad[0] - incoming.euler_rad[0],
            outgoing.euler_rad[1] - incoming.euler_rad[1],
            outgoing.thrust_n - incoming.thrust_n,
        ];
        if d.iter().all(|x| x.is_finite()) {
            self.tilt_rad = [d[0], d[1]];
            self.thrust_n = d[2];
        }
    }

    /// Forget any offset.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The setpoint to fly this tick: `incoming` plus the offset (tilt limited to
    /// `tilt_limit_rad`); then the offset decays over `dt_s`.
    pub fn apply(
        &mut self,
        incoming: AttitudeSetpoint,
        dt_s: f64,
        tilt_limit_rad: f64,
    ) -> AttitudeSetpoint {
        if !self.active() {
            return incoming;
        }
        let (r, p) = limit_tilt(
            incoming.euler_rad[0] + self.tilt_rad[0],
            incoming.euler_rad[1] + self.tilt_rad[1],
            tilt_limit_rad,
        );
        let out = AttitudeSetpoint {
            thrust_n: incoming.thrust_n + self.thrust_n,
            euler_rad: [r, p, incoming.euler_rad[2]],
        };
        let decay = if dt_s.is_finite() && dt_s > 0.0 {
            (-dt_s / TRANSFER_TIME_CONSTANT_S).exp()
        } else {
            1.0
        };
        for t in &mut self.tilt_rad {
            *t *= decay;
            if t.abs() < NEGLIGIBLE_TILT_RAD {
                *t = 0.0;
            }
        }
        self.thrust_n *= decay;
        if self.thrust_n.abs() < NEGLIGIBLE_THRUST_N {
            self.thrust_n = 0.0;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sp(thrust: f64, roll: f64, pitch: f64) -> AttitudeSetpoint {
        AttitudeSetpoint {
            thrust_n: thrust,
            euler_rad: [roll, pitch, 0.2],
        }
    }

    #[test]
    fn starts_at_the_outgoing_command_and_decays_to_the_incoming_one() {
        let mut t = BumplessTransfer::default();
        let old = sp(16.0, 0.0, 0.3);
        let new = sp(17.0, 0.1, -0.2);
        t.start(&old, &new);
        let first = t.apply(new, 0.004, 0.6);
        assert!((first.euler_rad[1] - 0.3).abs() < 1e-12 && (first.thrust_n - 16.0).abs() < 1e-12);
        assert_eq!(first.euler_rad[2], 0.2);
        // After one time constant the offset is e⁻¹ of the initial one.
        let mut last = first;
        for _ in 0..25 {
            last = t.apply(new, 0.004, 0.6);
        }
        let left = (last.euler_rad[1] - new.euler_rad[1]) / 0.5;
        assert!((left - (-0.1f64 / 0.1).exp()).abs() < 0.02, "{left}");
        for _ in 0..2000 {
            last = t.apply(new, 0.004, 0.6);
        }
        assert!(!t.active());
        assert_eq!(last, new);
    }

    #[test]
    fn the_blend_respects_the_tilt_limit_and_ignores_non_finite_commands() {
        let mut t = BumplessTransfer::default();
        t.start(&sp(16.0, 0.6, 0.0), &sp(16.0, -0.6, 0.5));
        let out = t.apply(sp(16.0, 0.4, 0.5), 0.004, 0.6);
        assert!(out.euler_rad[0].hypot(out.euler_rad[1]) <= 0.6 + 1e-12);
        let mut u = BumplessTransfer::default();
        u.start(&sp(f64::NAN, 0.0, 0.0), &sp(16.0, 0.0, 0.0));
        assert!(!u.active());
    }
}
