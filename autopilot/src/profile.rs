//! # Setpoint profiles: the reference trajectory the outer loop tracks
//!
//! Input: the simulation time `time_s` (s). Output: a [`PositionSetpoint`] — desired
//! position (m), velocity feed-forward (m/s), acceleration feed-forward (m/s²) and yaw
//! (rad), in the paper's inertial frame (x forward, y left, z up). Pure: no clock is read,
//! `sample` is a function of its argument only, so a profile can be evaluated at any rate.
//!
//! Profiles (the paper's section 4 cases):
//! - [`SetpointProfile::Hold`]: a fixed position (Case 1: hover at z_d = 10 m).
//! - [`SetpointProfile::Ramp`]: x_d(t) = x₀ + v·t until `until_s`, then hold x₀ + v·until_s
//!   (Case 2: a velocity step 0 → 3 m/s along x, hold at 50 s). The velocity feed-forward
//!   steps (v, then 0); the acceleration feed-forward is 0 everywhere (the steps are
//!   impulses the profile does not pass on — the loops see them as a tracking error).
//!
//! Serde: scenario files give the profile as the `[setpoint]` table with a `kind` tag,
//! positions in m, velocities in m/s, times in s and yaw in **degrees** (`yaw_deg`, the
//! user-facing edge); inside, yaw is kept in radians. Unknown keys are rejected.
//!
//! ```toml
//! [setpoint]
//! kind = "ramp"
//! start_m = [0.0, 0.0, 10.0]
//! velocity_m_s = [3.0, 0.0, 0.0]
//! until_s = 50.0
//! yaw_deg = 0.0
//! ```

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::types::PositionSetpoint;

/// A reference trajectory, sampled by time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum SetpointProfile {
    /// Hold a fixed position and yaw.
    Hold {
        /// Desired position, inertial, m.
        position_m: [f64; 3],
        /// Desired yaw ψ_d, rad (`yaw_deg` in files, degrees). Default 0.
        #[serde(
            rename = "yaw_deg",
            default,
            deserialize_with = "deg_to_rad",
            serialize_with = "rad_to_deg"
        )]
        yaw_rad: f64,
    },
    /// Constant-velocity ramp from `start_m` until `until_s`, then hold where it got to.
    Ramp {
        /// Position at t = 0, inertial, m.
        start_m: [f64; 3],
        /// Constant velocity of the ramp, inertial, m/s.
        velocity_m_s: [f64; 3],
        /// Time at which the ramp stops and the hold begins, s (≥ 0).
        until_s: f64,
        /// Desired yaw ψ_d, rad (`yaw_deg` in files, degrees). Default 0.
        #[serde(
            rename = "yaw_deg",
            default,
            deserialize_with = "deg_to_rad",
            serialize_with = "rad_to_deg"
        )]
        yaw_rad: f64,
    },
}

/// Why a profile is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileError {
    /// A number is NaN or infinite.
    #[error("setpoint field `{0}` must be finite")]
    NotFinite(&'static str),
    /// The ramp's end time is negative.
    #[error("setpoint field `until_s` must be >= 0 (got {0})")]
    NegativeUntil(f64),
}

impl Default for SetpointProfile {
    /// Hold the origin at yaw 0.
    fn default() -> Self {
        SetpointProfile::Hold {
            position_m: [0.0; 3],
            yaw_rad: 0.0,
        }
    }
}

impl SetpointProfile {
    /// Checks every number is finite and the ramp's end time is non-negative.
    pub fn validate(&self) -> Result<(), ProfileError> {
        let finite3 = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
        match self {
            SetpointProfile::Hold {
                position_m,
                yaw_rad,
            } => {
                if !finite3(position_m) {
                    return Err(ProfileError::NotFinite("position_m"));
                }
                if !yaw_rad.is_finite() {
                    return Err(ProfileError::NotFinite("yaw_deg"));
                }
            }
            SetpointProfile::Ramp {
                start_m,
                velocity_m_s,
                until_s,
                yaw_rad,
            } => {
                if !finite3(start_m) {
                    return Err(ProfileError::NotFinite("start_m"));
                }
                if !finite3(velocity_m_s) {
                    return Err(ProfileError::NotFinite("velocity_m_s"));
                }
                if !until_s.is_finite() {
                    return Err(ProfileError::NotFinite("until_s"));
                }
                if *until_s < 0.0 {
                    return Err(ProfileError::NegativeUntil(*until_s));
                }
                if !yaw_rad.is_finite() {
                    return Err(ProfileError::NotFinite("yaw_deg"));
                }
            }
        }
        Ok(())
    }

    /// The setpoint at simulation time `time_s` (s). Times before 0 give the t = 0 value.
    pub fn sample(&self, time_s: f64) -> PositionSetpoint {
        match *self {
            SetpointProfile::Hold {
                position_m,
                yaw_rad,
            } => PositionSetpoint {
                position_m,
                velocity_m_s: [0.0; 3],
                acceleration_m_s2: [0.0; 3],
                yaw_rad,
            },
            SetpointProfile::Ramp {
                start_m,
                velocity_m_s,
                until_s,
                yaw_rad,
            } => {
                let t = time_s.max(0.0);
                // Ramp while t < until_s (x_d = x₀ + v t, ẋ_d = v); hold from until_s on.
                let (t_eff, moving) = if t < until_s {
                    (t, true)
                } else {
                    (until_s, false)
                };
                let mut position = [0.0; 3];
                let mut velocity = [0.0; 3];
                for i in 0..3 {
                    position[i] = start_m[i] + velocity_m_s[i] * t_eff;
                    velocity[i] = if moving { velocity_m_s[i] } else { 0.0 };
                }
                PositionSetpoint {
                    position_m: position,
                    velocity_m_s: velocity,
                    acceleration_m_s2: [0.0; 3],
                    yaw_rad,
                }
            }
        }
    }
}

fn deg_to_rad<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    f64::deserialize(d).map(f64::to_radians)
}

fn rad_to_deg<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(v.to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_is_constant_with_zero_feed_forward() {
        // Given a hold at (1, 2, 10) and yaw 90°, When sampled anywhere, Then constant.
        let p: SetpointProfile =
            toml::from_str("kind = \"hold\"\nposition_m = [1.0, 2.0, 10.0]\nyaw_deg = 90.0\n")
                .unwrap();
        for t in [0.0, 1.0, 123.4] {
            let s = p.sample(t);
            assert_eq!(s.position_m, [1.0, 2.0, 10.0]);
            assert_eq!(s.velocity_m_s, [0.0; 3]);
            assert_eq!(s.acceleration_m_s2, [0.0; 3]);
            assert!((s.yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        }
    }

    #[test]
    fn ramp_then_hold_matches_case2() {
        // Given x_d = 3t until 50 s from (0, 0, 10),
        let p = SetpointProfile::Ramp {
            start_m: [0.0, 0.0, 10.0],
            velocity_m_s: [3.0, 0.0, 0.0],
            until_s: 50.0,
            yaw_rad: 0.0,
        };
        p.validate().unwrap();
        // Then during the ramp x_d = 3t, ẋ_d = 3,
        let s = p.sample(20.0);
        assert_eq!(s.position_m, [60.0, 0.0, 10.0]);
        assert_eq!(s.velocity_m_s, [3.0, 0.0, 0.0]);
        // and from 50 s on the hold x_d = 150 with zero velocity.
        for t in [50.0, 75.0, 100.0] {
            let s = p.sample(t);
            assert_eq!(s.position_m, [150.0, 0.0, 10.0]);
            assert_eq!(s.velocity_m_s, [0.0; 3]);
        }
        // Times before 0 give the start.
        assert_eq!(p.sample(-1.0).position_m, [0.0, 0.0, 10.0]);
    }

    #[test]
    fn ramp_parses_and_round_trips() {
        let text = "kind = \"ramp\"\nstart_m = [0.0, 0.0, 10.0]\nvelocity_m_s = [3.0, 0.0, 0.0]\nuntil_s = 50.0\n";
        let p: SetpointProfile = toml::from_str(text).unwrap();
        assert_eq!(p.sample(10.0).position_m, [30.0, 0.0, 10.0]);
        let back: SetpointProfile = toml::from_str(&toml::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn unknown_kind_or_field_is_rejected() {
        assert!(toml::from_str::<SetpointProfile>("kind = \"circle\"\n").is_err());
        assert!(toml::from_str::<SetpointProfile>(
            "kind = \"hold\"\nposition_m = [0.0, 0.0, 1.0]\nspeed = 2.0\n"
        )
        .is_err());
        // A missing required field is an error too.
        assert!(toml::from_str::<SetpointProfile>("kind = \"ramp\"\nuntil_s = 1.0\n").is_err());
    }

    #[test]
    fn validate_rejects_negative_until() {
        let p = SetpointProfile::Ramp {
            start_m: [0.0; 3],
            velocity_m_s: [1.0, 0.0, 0.0],
            until_s: -1.0,
            yaw_rad: 0.0,
        };
        assert_eq!(p.validate(), Err(ProfileError::NegativeUntil(-1.0)));
    }
}
