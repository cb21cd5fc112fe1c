//! # Mixer: collective thrust and body torques → four rotor thrusts (inverse of eqs. 16–19)
//!
//! Inputs: collective thrust u1 (N, along body +z) and body torques [τ_x, τ_y, τ_z] (N·m).
//! Outputs: rotor thrusts f1..f4 (N, each in [0, f_max]), normalised commands f_i/f_max in
//! [0, 1] (what HIL_ACTUATOR_CONTROLS carries), the wrench actually produced and saturation
//! flags.
//!
//! Rotor layout (body x fwd, y left, z up; "+" configuration): 1 front (+L, 0), 2 right
//! (0, −L), 3 back (−L, 0), 4 left (0, +L). Rotors 1 and 3 react a yaw moment −k_Q f, rotors 2
//! and 4 +k_Q f. Forward map (eqs. 16–19, Q_i = k_Q f_i):
//! u1 = Σf, τ_x = L(f4 − f2), τ_y = L(f3 − f1), τ_z = k_Q(−f1 + f2 − f3 + f4).
//! Inverse, with c = u1/4, p = τ_y/(2L), r = τ_x/(2L), t = τ_z/(4k_Q):
//! f1 = c − t − p, f2 = c + t − r, f3 = c − t + p, f4 = c + t + r.
//!
//! ## Saturation (priority: roll/pitch > collective > yaw)
//! 1. If the roll/pitch differentials alone do not fit (2|p| or 2|r| > f_max), p and r are
//!    scaled by one common factor (torque direction kept) — the last resort.
//! 2. The collective c is moved as little as possible so that some yaw t between 0 and the
//!    requested t fits (yaw is never increased nor reversed to gain collective).
//! 3. The yaw t is then reduced (towards 0) as little as needed at that collective.
//!
//! So when only yaw is infeasible, yaw alone is reduced; the collective moves only when no
//! yaw reduction makes it fit (down from a demand above the ceiling, or up from near-zero
//! thrust so that the roll/pitch torque is still produced — "air mode"; the scheduler's
//! fault path bypasses the mixer and commands true zero). Non-finite input gives all-zero output with `invalid_input`;
//! the output is never non-finite.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Mixer geometry and limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MixerConfig {
    /// Arm length L (centre to rotor), m. Default 0.225 (Table 1).
    pub arm_length_m: f64,
    /// Rotor yaw-moment coefficient k_Q = Q_i / f_i, m. Default 0.016.
    pub yaw_moment_coeff_m: f64,
    /// Maximum thrust per rotor f_max, N. Default 10.
    pub max_thrust_n: f64,
}

impl Default for MixerConfig {
    fn default() -> Self {
        Self {
            arm_length_m: 0.225,
            yaw_moment_coeff_m: 0.016,
            max_thrust_n: 10.0,
        }
    }
}

/// A mixer configuration that cannot work.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum MixerError {
    /// Arm length, k_Q or f_max not finite and positive.
    #[error("mixer {field} must be finite and > 0, got {value}")]
    NotPositive {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

/// What the mixer had to give up.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SaturationFlags {
    /// Yaw torque reduced.
    pub yaw: bool,
    /// Collective thrust moved.
    pub collective: bool,
    /// Roll/pitch torques scaled down.
    pub roll_pitch: bool,
    /// Input was NaN/inf: output is all zero.
    pub invalid_input: bool,
}

impl SaturationFlags {
    /// True when anything was limited or the input was invalid.
    pub fn any(&self) -> bool {
        self.yaw || self.collective || self.roll_pitch || self.invalid_input
    }
}

/// One mixing result.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MixerOutput {
    /// Rotor thrusts [f1, f2, f3, f4], N, each in [0, f_max].
    pub rotor_thrust_n: [f64; 4],
    /// Normalised commands f_i / f_max, each in [0, 1].
    pub rotor_command: [f64; 4],
    /// Collective thrust produced, Σ f_i, N.
    pub thrust_n: f64,
    /// Body torques produced (eqs. 17–19), N·m.
    pub torque_nm: [f64; 3],
    /// Saturation flags.
    pub saturation: SaturationFlags,
}

/// The "+" quadrotor mixer.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    cfg: MixerConfig,
}

impl Mixer {
    /// A mixer; refuses non-positive or non-finite geometry.
    pub fn new(cfg: &MixerConfig) -> Result<Self, MixerError> {
        for (field, value) in [
            ("arm_length_m", cfg.arm_length_m),
            ("yaw_moment_coeff_m", cfg.yaw_moment_coeff_m),
            ("max_thrust_n", cfg.max_thrust_n),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(MixerError::NotPositive { field, value });
            }
        }
        Ok(Self { cfg: *cfg })
    }

    /// Current settings.
    pub fn config(&self) -> &MixerConfig {
        &self.cfg
    }

    /// The forward map eqs. 16–19: rotor thrusts → (u1, [τ_x, τ_y, τ_z]).
    pub fn wrench(&self, f: [f64; 4]) -> (f64, [f64; 3]) {
        let l = self.cfg.arm_length_m;
        let kq = self.cfg.yaw_moment_coeff_m;
        (
            f[0] + f[1] + f[2] + f[3],
            [
                l * (f[3] - f[1]),
                l * (f[2] - f[0]),
                kq * (-f[0] + f[1] - f[2] + f[3]),
            ],
        )
    }

    /// Mix u1 (N) and τ (N·m) into rotor thrusts with attitude-first saturation.
    pub fn mix(&self, thrust_n: f64, torque_nm: [f64; 3]) -> MixerOutput {
        let mut flags = SaturationFlags::default();
        if !thrust_n.is_finite() || torque_nm.iter().any(|t| !t.is_finite()) {
            flags.invalid_input = true;
            return MixerOutput {
                saturation: flags,
                ..MixerOutput::default()
            };
        }
        let fmax = self.cfg.max_thrust_n;
        let l = self.cfg.arm_length_m;
        let kq = self.cfg.yaw_moment_coeff_m;
        let c0 = 0.25 * thrust_n;
        let mut p = torque_nm[1] / (2.0 * l);
        let mut r = torque_nm[0] / (2.0 * l);
        let t0 = torque_nm[2] / (4.0 * kq);

        // 1. Roll/pitch alone must fit in [0, f_max]: spread 2|p|, 2|r| ≤ f_max.
        let half_spread = p.abs().max(r.abs());
        if 2.0 * half_spread > fmax {
            let k = 0.5 * fmax / half_spread;
            p *= k;
            r *= k;
            flags.roll_pitch = true;
        }
        // Pair 1/3 sees s = c − t, pair 2/4 sees d = c + t: need s ∈ [|p|, f_max − |p|],
        // d ∈ [|r|, f_max − |r|], and t between 0 and t0.
        let (lo13, hi13) = (p.abs(), fmax - p.abs());
        let (lo24, hi24) = (r.abs(), fmax - r.abs());
        let (tmin, tmax) = (t0.min(0.0), t0.max(0.0));

        // 2. Collective range over admissible yaw: [min_t max(lo13+t, lo24−t),
        //    max_t min(hi13+t, hi24−t)], extremes where the two lines cross (clamped).
        let t_lo = (0.5 * (lo24 - lo13)).clamp(tmin, tmax);
        let c_min = (lo13 + t_lo).max(lo24 - t_lo);
        let t_hi = (0.5 * (hi24 - hi13)).clamp(tmin, tmax);
        let c_max = (hi13 + t_hi).min(hi24 - t_hi);
        let c = if c_min <= c_max {
            c0.clamp(c_min, c_max)
        } else {
            // Only reachable through round-off: take the middle.
            0.5 * (c_min + c_max)
        };
        if c != c0 {
            flags.collective = true;
        }

        // 3. Yaw range at that collective, then reduce yaw as little as needed.
        let ty_lo = (c - hi13).max(lo24 - c).max(tmin);
        let ty_hi = (c - lo13).min(hi24 - c).min(tmax);
        let t = if ty_lo <= ty_hi {
            t0.clamp(ty_lo, ty_hi)
        } else {
            0.5 * (ty_lo + ty_hi)
        };
        if t != t0 {
            flags.yaw = true;
        }

        // Round-off guard: the clamp never moves a value by more than a few ulps.
        let f = [c - t - p, c + t - r, c - t + p, c + t + r].map(|v| v.clamp(0.0, fmax));
        let (u1, tau) = self.wrench(f);
        MixerOutput {
            rotor_thrust_n: f,
            rotor_command: f.map(|v| v / fmax),
            thrust_n: u1,
            torque_nm: tau,
            saturation: flags,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_geometry() {
        let cfg = MixerConfig {
            arm_length_m: 0.0,
            ..MixerConfig::default()
        };
        assert!(Mixer::new(&cfg).is_err());
        let cfg = MixerConfig {
            max_thrust_n: f64::NAN,
            ..MixerConfig::default()
        };
        assert!(Mixer::new(&cfg).is_err());
    }

    #[test]
    fn layout_matches_eqs_17_18() {
        // Given only rotor 4 (left, +y) thrusting, Then τ_x > 0; only rotor 3 (back) → τ_y > 0.
        let m = Mixer::new(&MixerConfig::default()).unwrap();
        assert!(m.wrench([0.0, 0.0, 0.0, 1.0]).1[0] > 0.0);
        assert!(m.wrench([0.0, 0.0, 1.0, 0.0]).1[1] > 0.0);
        assert!(m.wrench([0.0, 1.0, 0.0, 0.0]).1[2] > 0.0);
    }
}
