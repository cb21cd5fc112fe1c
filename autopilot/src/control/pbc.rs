//! # Passivity-based outer loop (paper 3.1, eqs. 29–35 corrected per ERRATA)
//!
//! Inputs: measured [`VehicleState`] (inertial position m, velocity m/s, yaw rad), a
//! [`SwingEstimate`] (swing angles rad, usually measured, and rates rad/s, usually from the
//! CDKF), a [`PositionSetpoint`]. Output: [`AttitudeSetpoint`] (u1 N, φ_d, θ_d, ψ_d rad).
//! Frames: paper inertial (x fwd, y left, z up); swing angles as eq. 1–2 (φ_l > 0 puts the
//! payload at −x, θ_l > 0 at +y).
//!
//! PD laws: u_i = −k_p,i(p_i − p_d,i) − k_d,i(v_i − v_d,i) + a_d,i (measured velocity).
//! With r = m_l/(2m_Q), M = m_Q + m_l:
//! - eq. 34 (corrected: factor l on the φ̇_l² term, pitch effectiveness with 1 + cos 2φ_l):
//!   θ_x = [u_x + m_l l sin φ_l φ̇_l²/M + g r sin 2φ_l] / (g[1 + r(1 + cos 2φ_l)])
//! - lateral by symmetry (y' = −y, θ_l ↔ φ_l, roll ↔ pitch; positive roll accelerates to −y):
//!   φ_y = [−u_y + m_l l sin θ_l θ̇_l²/M + g r sin 2θ_l] / (g[1 + r(1 + cos 2θ_l)])
//! - (θ_x, φ_y) are tilts about inertial axes; they are rotated into the heading frame
//!   ([`tilt_from_horizontal`]), limited, and rotated back for eq. 35.
//! - eq. 35 (corrected: factor l), the two swing planes superposed:
//!   u1 = M(g + u_z + m_l l(cos φ_l φ̇_l² + cos θ_l θ̇_l²)/M) / D, with
//!   D = 1 + r(1 − cos 2φ_l − θ_x sin 2φ_l) + r(1 − cos 2θ_l − φ_y sin 2θ_l)
//!
//! In the small-pitch model (eqs. 31–32 corrected) this gives z̈_Q = u_z exactly and
//! ẍ_Q = u_x + (u1/(Mg) − 1)(u_x + m_l l sin φ_l φ̇_l²/M): exact only when u1 = Mg, the
//! hover assumption of eq. 33.
//!
//! [`PbcLaw::ExactThrustVector`] (option) inverts the full point-mass model instead: with
//! e the unit cable vector and |ė|² = θ̇_l² + cos²θ_l φ̇_l², the thrust vector
//! F = m_Q w + m_l (w·e) e, w = u + g ẑ − (m_l l |ė|²/M) e, gives p̈_Q = u exactly (any
//! angle, 3-D), given the attitude is tracked.
//!
//! Limits: tilt magnitude ≤ `tilt_limit_rad`, thrust in [0, `max_thrust_n`]. Non-finite
//! inputs hold the last command; the output is always finite.

use serde::{Deserialize, Serialize};

use crate::control::adrc::{horizontal_from_tilt, limit_tilt, tilt_from_horizontal};
use crate::types::{AttitudeSetpoint, ConfigError, PositionSetpoint, VehicleState};

/// Swing angles and rates the PBC feeds back (eq. 2 convention).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SwingEstimate {
    /// Lateral swing θ_l, rad.
    pub theta_l_rad: f64,
    /// Lateral swing rate θ̇_l, rad/s.
    pub theta_l_rate_rad_s: f64,
    /// Longitudinal swing φ_l, rad.
    pub phi_l_rad: f64,
    /// Longitudinal swing rate φ̇_l, rad/s.
    pub phi_l_rate_rad_s: f64,
}

/// Which feedback-linearising law the PBC uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PbcLaw {
    /// Eqs. 34–35 as corrected by the ERRATA, lateral by symmetry. Default.
    #[default]
    Paper,
    /// Exact inversion of the point-mass model for the thrust vector (3-D, any angle).
    ExactThrustVector,
}

/// PD gains of the three axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PbcGains {
    /// k_p per axis [x, y, z], 1/s². Default [1, 1, 5] (Table 4, y = x). Range [0, 1e3].
    pub kp: [f64; 3],
    /// k_d per axis [x, y, z], 1/s. Default [0.6, 0.6, 1.7] (Table 4, y = x). Range [0, 1e3].
    pub kd: [f64; 3],
}

impl Default for PbcGains {
    fn default() -> Self {
        Self {
            kp: [1.0, 1.0, 5.0],
            kd: [0.6, 0.6, 1.7],
        }
    }
}

/// Configuration of the PBC outer loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PbcConfig {
    /// PD gains (Table 4).
    pub gains: PbcGains,
    /// m_Q, kg. Default 1.2 (Table 1). Range (0, 1e4].
    pub vehicle_mass_kg: f64,
    /// m_l, kg. Default 0.5 (Table 1). Range [0, 1e4].
    pub payload_mass_kg: f64,
    /// l, m. Default 0.7 (Table 1). Range (0, 100].
    pub cable_length_m: f64,
    /// g, m/s². Default 9.81. Range (0, 100].
    pub gravity_m_s2: f64,
    /// Largest tilt √(φ_d² + θ_d²), rad. Default 35° = 0.6109. Range (0, 1.5].
    pub tilt_limit_rad: f64,
    /// Largest collective thrust, N. Default 40. Range (0, 1e5].
    pub max_thrust_n: f64,
    /// Control law. Default [`PbcLaw::Paper`].
    pub law: PbcLaw,
}

impl Default for PbcConfig {
    fn default() -> Self {
        Self {
            gains: PbcGains::default(),
            vehicle_mass_kg: 1.2,
            payload_mass_kg: 0.5,
            cable_length_m: 0.7,
            gravity_m_s2: 9.81,
            tilt_limit_rad: 35f64.to_radians(),
            max_thrust_n: 40.0,
            law: PbcLaw::Paper,
        }
    }
}

impl PbcConfig {
    /// Check every field against its documented range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for i in 0..3 {
            ConfigError::check("gains.kp", self.gains.kp[i], 0.0, 1e3)?;
            ConfigError::check("gains.kd", self.gains.kd[i], 0.0, 1e3)?;
        }
        ConfigError::check("vehicle_mass_kg", self.vehicle_mass_kg, 1e-6, 1e4)?;
        ConfigError::check("payload_mass_kg", self.payload_mass_kg, 0.0, 1e4)?;
        ConfigError::check("cable_length_m", self.cable_length_m, 1e-6, 100.0)?;
        ConfigError::check("gravity_m_s2", self.gravity_m_s2, 1e-6, 100.0)?;
        ConfigError::check("tilt_limit_rad", self.tilt_limit_rad, 1e-6, 1.5)?;
        ConfigError::check("max_thrust_n", self.max_thrust_n, 1e-6, 1e5)
    }
}

/// The passivity-based outer loop.
#[derive(Debug, Clone)]
pub struct Pbc {
    cfg: PbcConfig,
    last: AttitudeSetpoint,
}

impl Pbc {
    /// Outer loop with `cfg`; an invalid configuration falls back to
    /// [`PbcConfig::default`] (use [`Pbc::try_new`] to report it).
    pub fn new(cfg: &PbcConfig) -> Self {
        let cfg = if cfg.validate().is_ok() {
            *cfg
        } else {
            PbcConfig::default()
        };
        let m = cfg.vehicle_mass_kg + cfg.payload_mass_kg;
        Self {
            cfg,
            last: AttitudeSetpoint {
                thrust_n: (m * cfg.gravity_m_s2).min(cfg.max_thrust_n),
                euler_rad: [0.0; 3],
            },
        }
    }

    /// Like [`Pbc::new`] but rejects an invalid configuration.
    pub fn try_new(cfg: &PbcConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self::new(cfg))
    }

    /// Live retuning.
    pub fn set_config(&mut self, cfg: &PbcConfig) -> Result<(), ConfigError> {
        cfg.validate()?;
        self.cfg = *cfg;
        Ok(())
    }

    /// The configuration in use.
    pub fn config(&self) -> &PbcConfig {
        &self.cfg
    }

    /// One outer-loop tick → (u1, φ_d, θ_d, ψ_d = `sp.yaw_rad`).
    pub fn step(
        &mut self,
        state: &VehicleState,
        swing: &SwingEstimate,
        sp: &PositionSetpoint,
    ) -> AttitudeSetpoint {
        let inputs_finite = state
            .position_m
            .iter()
            .chain(&state.velocity_m_s)
            .chain(&state.euler_rad)
            .chain(&sp.position_m)
            .chain(&sp.velocity_m_s)
            .chain(&sp.acceleration_m_s2)
            .chain(&[
                sp.yaw_rad,
                swing.theta_l_rad,
                swing.theta_l_rate_rad_s,
                swing.phi_l_rad,
                swing.phi_l_rate_rad_s,
            ])
            .all(|v| v.is_finite());
        if !inputs_finite {
            return self.last;
        }
        let mut u = [0.0; 3];
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = -self.cfg.gains.kp[i] * (state.position_m[i] - sp.position_m[i])
                - self.cfg.gains.kd[i] * (state.velocity_m_s[i] - sp.velocity_m_s[i])
                + sp.acceleration_m_s2[i];
        }
        let yaw = state.euler_rad[2];
        let (thrust, roll, pitch) = match self.cfg.law {
            PbcLaw::Paper => self.paper_law(&u, swing, yaw),
            PbcLaw::ExactThrustVector => self.exact_law(&u, swing, yaw),
        };
        let out = AttitudeSetpoint {
            thrust_n: thrust,
            euler_rad: [roll, pitch, sp.yaw_rad],
        };
        if out.thrust_n.is_finite() && out.euler_rad.iter().all(|v| v.is_finite()) {
            self.last = out;
            out
        } else {
            self.last
        }
    }

    /// Eqs. 34–35 corrected, lateral by symmetry. Returns (u1, φ_d, θ_d).
    fn paper_law(&self, u: &[f64; 3], s: &SwingEstimate, yaw: f64) -> (f64, f64, f64) {
        let c = &self.cfg;
        let (g, mq, ml, l) = (
            c.gravity_m_s2,
            c.vehicle_mass_kg,
            c.payload_mass_kg,
            c.cable_length_m,
        );
        let m = mq + ml;
        let r = ml / (2.0 * mq);
        let cl = ml * l / m;
        let (pl, pl_rate) = (s.phi_l_rad, s.phi_l_rate_rad_s);
        let (tl, tl_rate) = (s.theta_l_rad, s.theta_l_rate_rad_s);
        // eq. 34 (corrected) and its lateral twin, as tilts about inertial axes
        let theta_x = (u[0] + cl * pl.sin() * pl_rate * pl_rate + g * r * (2.0 * pl).sin())
            / (g * (1.0 + r * (1.0 + (2.0 * pl).cos())));
        let phi_y = (-u[1] + cl * tl.sin() * tl_rate * tl_rate + g * r * (2.0 * tl).sin())
            / (g * (1.0 + r * (1.0 + (2.0 * tl).cos())));
        // horizontal thrust direction [θ_x, −φ_y] → heading frame, limited
        let (roll, pitch) = tilt_from_horizontal([theta_x, -phi_y], yaw);
        let (roll, pitch) = limit_tilt(roll, pitch, c.tilt_limit_rad);
        let h = horizontal_from_tilt(roll, pitch, yaw);
        let (theta_x, phi_y) = (h[0], -h[1]);
        // eq. 35 (corrected), both swing planes
        let den = 1.0
            + r * (1.0 - (2.0 * pl).cos() - theta_x * (2.0 * pl).sin())
            + r * (1.0 - (2.0 * tl).cos() - phi_y * (2.0 * tl).sin());
        let num =
            m * (g + u[2]) + ml * l * (pl.cos() * pl_rate * pl_rate + tl.cos() * tl_rate * tl_rate);
        let thrust = (num / den.max(0.1)).clamp(0.0, c.max_thrust_n);
        (thrust, roll, pitch)
    }

    /// Exact thrust-vector inversion. Returns (u1, φ_d, θ_d).
    fn exact_law(&self, u: &[f64; 3], s: &SwingEstimate, yaw: f64) -> (f64, f64, f64) {
        let c = &self.cfg;
        let (g, mq, ml, l) = (
            c.gravity_m_s2,
            c.vehicle_mass_kg,
            c.payload_mass_kg,
            c.cable_length_m,
        );
        let m = mq + ml;
        let (st, ct) = s.theta_l_rad.sin_cos();
        let (sp, cp) = s.phi_l_rad.sin_cos();
        // unit vector vehicle → payload (eq. 1–2)
        let e = [-ct * sp, st, -ct * cp];
        let edot2 = s.theta_l_rate_rad_s.powi(2) + ct * ct * s.phi_l_rate_rad_s.powi(2);
        let k = ml * l * edot2 / m;
        let w = [u[0] - k * e[0], u[1] - k * e[1], u[2] + g - k * e[2]];
        let we = w[0] * e[0] + w[1] * e[1] + w[2] * e[2];
        let f = [
            mq * w[0] + ml * we * e[0],
            mq * w[1] + ml * we * e[1],
            mq * w[2] + ml * we * e[2],
        ];
        if f[2] <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        // into the heading frame: f' = Rz(−ψ) F = |F|·[sθ cφ, −sφ, cθ cφ]
        let (sy, cy) = yaw.sin_cos();
        let fx = cy * f[0] + sy * f[1];
        let fy = -sy * f[0] + cy * f[1];
        let pitch = fx.atan2(f[2]);
        let roll = (-fy).atan2(fx.hypot(f[2]));
        let (roll2, pitch2) = limit_tilt(roll, pitch, c.tilt_limit_rad);
        let thrust = if (roll2, pitch2) == (roll, pitch) {
            (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()
        } else {
            // tilt limited: keep the vertical component
            f[2] / (roll2.cos() * pitch2.cos())
        };
        (thrust.clamp(0.0, c.max_thrust_n), roll2, pitch2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MQ: f64 = 1.2;
    const ML: f64 = 0.5;
    const L: f64 = 0.7;
    const G: f64 = 9.81;

    /// ERRATA closed-form longitudinal model, full trigonometry: (ẍ_Q, z̈_Q).
    fn plant_full(u1: f64, theta: f64, phi: f64, phi_rate: f64) -> (f64, f64) {
        let m = MQ + ML;
        let xdd = (u1 * theta.sin() + ML / MQ * u1 * (theta - phi).sin() * phi.cos()
            - ML * L * phi_rate * phi_rate * phi.sin())
            / m;
        let zdd = (u1 * theta.cos()
            - ML / MQ * u1 * (theta - phi).sin() * phi.sin()
            - ML * L * phi_rate * phi_rate * phi.cos())
            / m
            - G;
        (xdd, zdd)
    }

    /// Same model with sin θ ≈ θ, cos θ ≈ 1 (eqs. 31–32 corrected, exact in φ_l).
    fn plant_small_pitch(u1: f64, theta: f64, phi: f64, phi_rate: f64) -> (f64, f64) {
        let m = MQ + ML;
        let r = ML / (2.0 * MQ);
        let (s, c) = (2.0 * phi).sin_cos();
        let a = u1 / m;
        let xdd = a * (theta * (1.0 + r * (1.0 + c)) - r * s)
            - ML * L * phi.sin() * phi_rate * phi_rate / m;
        let zdd = a * (1.0 + r * (1.0 - c - theta * s))
            - G
            - ML * L * phi.cos() * phi_rate * phi_rate / m;
        (xdd, zdd)
    }

    /// A grid of longitudinal situations: (x error, vx, z error, vz, φ_l, φ̇_l).
    fn cases() -> Vec<[f64; 6]> {
        let mut v = Vec::new();
        for &phi in &[-0.5, -0.2, 0.0, 0.1, 0.52] {
            for &rate in &[-1.5, 0.0, 0.8] {
                for &(ex, vx, ez, vz) in &[
                    (0.0, 0.0, 0.0, 0.0),
                    (0.5, -0.3, 0.2, 0.1),
                    (-1.0, 0.4, -0.5, -0.2),
                ] {
                    v.push([ex, vx, ez, vz, phi, rate]);
                }
            }
        }
        v
    }

    fn run(law: PbcLaw, c: &[f64; 6]) -> (AttitudeSetpoint, f64, f64) {
        let cfg = PbcConfig {
            law,
            ..PbcConfig::default()
        };
        let mut pbc = Pbc::new(&cfg);
        let state = VehicleState {
            position_m: [c[0], 0.0, 10.0 + c[2]],
            velocity_m_s: [c[1], 0.0, c[3]],
            ..VehicleState::default()
        };
        let sp = PositionSetpoint {
            position_m: [0.0, 0.0, 10.0],
            ..PositionSetpoint::default()
        };
        let swing = SwingEstimate {
            phi_l_rad: c[4],
            phi_l_rate_rad_s: c[5],
            ..SwingEstimate::default()
        };
        let out = pbc.step(&state, &swing, &sp);
        let ux = -cfg.gains.kp[0] * c[0] - cfg.gains.kd[0] * c[1];
        let uz = -cfg.gains.kp[2] * c[2] - cfg.gains.kd[2] * c[3];
        (out, ux, uz)
    }

    #[test]
    fn corrected_eq35_gives_exact_altitude_decoupling_in_small_pitch_model() {
        for c in cases() {
            let (out, _ux, uz) = run(PbcLaw::Paper, &c);
            let (_, zdd) = plant_small_pitch(out.thrust_n, out.euler_rad[1], c[4], c[5]);
            assert!((zdd - uz).abs() < 1e-12, "{c:?}: z̈ {zdd} vs u_z {uz}");
        }
    }

    #[test]
    fn corrected_eq34_is_exact_up_to_the_hover_thrust_assumption() {
        // ẍ − u_x = (u1/(Mg) − 1)(u_x + m_l l sin φ φ̇²/M): zero when u1 = Mg (eq. 33)
        let m = MQ + ML;
        for c in cases() {
            let (out, ux, _) = run(PbcLaw::Paper, &c);
            let (xdd, _) = plant_small_pitch(out.thrust_n, out.euler_rad[1], c[4], c[5]);
            let cx = ML * L * c[4].sin() * c[5] * c[5] / m;
            let predicted = (out.thrust_n / (m * G) - 1.0) * (ux + cx);
            assert!((xdd - ux - predicted).abs() < 1e-12, "{c:?}");
        }
        // and in hover with the payload swinging but no position error, u1 = Mg holds
        // only when the swing terms cancel in eq. 35; at φ_l = 0 it is exact:
        let (out, ux, _) = run(PbcLaw::Paper, &[0.5, -0.3, 0.0, 0.0, 0.0, 0.0]);
        let (xdd, _) = plant_small_pitch(out.thrust_n, out.euler_rad[1], 0.0, 0.0);
        assert!((out.thrust_n - m * G).abs() < 1e-12 && (xdd - ux).abs() < 1e-12);
    }

    #[test]
    fn paper_law_on_full_trig_plant_is_within_small_angle_bound() {
        // The full model differs from the small-pitch one by sin θ − θ and cos θ − 1 only.
        let m = MQ + ML;
        let r = ML / (2.0 * MQ);
        let mut worst_ratio: f64 = 0.0;
        for c in cases() {
            let (out, _, _) = run(PbcLaw::Paper, &c);
            let th = out.euler_rad[1];
            let (s, cc) = (2.0 * c[4]).sin_cos();
            let a = out.thrust_n / m;
            let (x_full, z_full) = plant_full(out.thrust_n, th, c[4], c[5]);
            let (x_sa, z_sa) = plant_small_pitch(out.thrust_n, th, c[4], c[5]);
            let bx =
                a * (th.abs().powi(3) / 6.0 * (1.0 + r * (1.0 + cc)) + r * s.abs() * th * th / 2.0);
            let bz =
                a * (th * th / 2.0 * (1.0 + r * (1.0 - cc)) + r * s.abs() * th.abs().powi(3) / 6.0);
            assert!((x_full - x_sa).abs() <= bx + 1e-12, "{c:?}");
            assert!((z_full - z_sa).abs() <= bz + 1e-12, "{c:?}");
            if bz > 1e-6 {
                worst_ratio = worst_ratio.max((z_full - z_sa).abs() / bz);
            }
        }
        // the bound is not vacuous: it is reached to within a factor of two somewhere
        assert!(worst_ratio > 0.5, "{worst_ratio}");
    }

    #[test]
    fn exact_law_decouples_full_trig_plant() {
        for c in cases() {
            let (out, ux, uz) = run(PbcLaw::ExactThrustVector, &c);
            let (xdd, zdd) = plant_full(out.thrust_n, out.euler_rad[1], c[4], c[5]);
            assert!(
                (xdd - ux).abs() < 1e-12 && (zdd - uz).abs() < 1e-12,
                "{c:?}"
            );
            assert!(out.euler_rad[0].abs() < 1e-15);
        }
    }

    #[test]
    fn lateral_axis_mirrors_longitudinal() {
        // A lateral swing θ_l (payload at +y) mirrors φ_l (payload at −x) with y' = −y and
        // roll in place of pitch.
        let mut pbc = Pbc::new(&PbcConfig::default());
        let s0 = VehicleState {
            position_m: [0.3, 0.0, 10.0],
            ..VehicleState::default()
        };
        let s1 = VehicleState {
            position_m: [0.0, -0.3, 10.0],
            ..VehicleState::default()
        };
        let sp = PositionSetpoint {
            position_m: [0.0, 0.0, 10.0],
            ..PositionSetpoint::default()
        };
        let lon = pbc.step(
            &s0,
            &SwingEstimate {
                phi_l_rad: 0.2,
                phi_l_rate_rad_s: 0.5,
                ..SwingEstimate::default()
            },
            &sp,
        );
        let lat = pbc.step(
            &s1,
            &SwingEstimate {
                theta_l_rad: 0.2,
                theta_l_rate_rad_s: 0.5,
                ..SwingEstimate::default()
            },
            &sp,
        );
        assert!((lon.euler_rad[1] - lat.euler_rad[0]).abs() < 1e-15);
        assert!((lon.thrust_n - lat.thrust_n).abs() < 1e-12);
        // and the exact law agrees with the mirrored paper law to first order
        let mut exact = Pbc::new(&PbcConfig {
            law: PbcLaw::ExactThrustVector,
            ..PbcConfig::default()
        });
        let small = SwingEstimate {
            theta_l_rad: 0.01,
            ..SwingEstimate::default()
        };
        let a = pbc.step(&s1, &small, &sp);
        let b = exact.step(&s1, &small, &sp);
        assert!(
            (a.euler_rad[0] - b.euler_rad[0]).abs() < 5e-3,
            "{a:?} {b:?}"
        );
    }

    #[test]
    fn limits_and_non_finite_inputs() {
        let mut pbc = Pbc::new(&PbcConfig::default());
        let s = VehicleState {
            position_m: [-100.0, 50.0, 0.0],
            ..VehicleState::default()
        };
        let sp = PositionSetpoint {
            position_m: [0.0, 0.0, 10.0],
            ..PositionSetpoint::default()
        };
        let out = pbc.step(&s, &SwingEstimate::default(), &sp);
        assert!((out.euler_rad[0].hypot(out.euler_rad[1]) - 35f64.to_radians()).abs() < 1e-12);
        assert_eq!(out.thrust_n, 40.0);
        let bad = SwingEstimate {
            phi_l_rate_rad_s: f64::NAN,
            ..SwingEstimate::default()
        };
        assert_eq!(pbc.step(&s, &bad, &sp), out);
    }

    #[test]
    fn config_serde_round_trip() {
        let cfg = PbcConfig {
            law: PbcLaw::ExactThrustVector,
            ..PbcConfig::default()
        };
        let json = serde_json::to_string(&cfg).expect("serialise");
        assert_eq!(
            serde_json::from_str::<PbcConfig>(&json).expect("parse"),
            cfg
        );
        let partial: PbcConfig = serde_json::from_str(r#"{"cable_length_m": 1.0}"#).expect("parse");
        assert_eq!(partial.gains, PbcGains::default());
        assert_eq!(partial.cable_length_m, 1.0);
    }
}
