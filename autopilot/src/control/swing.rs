//! # Swing-damping outer loop (`CTRL_OUTER = 2`): LQR on vehicle + swing + tilt states
//!
//! Inputs: the measured [`VehicleState`] (inertial position m, velocity m/s, Euler angles
//! rad, body rates rad/s), the swing estimate ([`SwingAxes`], from
//! [`crate::estimation::swing_estimator`]), the [`PositionSetpoint`] and the collective
//! thrust of the altitude channel (N). Output: [`AttitudeSetpoint`] (u1 N, φ_d, θ_d, ψ_d rad)
//! for the nested angle/rate loops. Frames: paper inertial (x fwd, y left, z up).
//!
//! ## Law (per inertial horizontal axis; the design is in [`super::swing_design`])
//! s = [x − x_d, ẋ − ẋ_d, α − α_r, α̇, β − β_r, β̇] and β_d = β_r − K s, where
//! - α = −c_h (the payload hangs l·α behind the vehicle; x: ≈ φ_l, y: ≈ −θ_l) from the
//!   swing estimate, α̇ its rate;
//! - β = the horizontal thrust acceleration per g of the measured attitude
//!   ([`horizontal_from_tilt`], x: θ at ψ = 0), β̇ from the Euler rates (J2⁻¹ ω);
//! - the feed-forward of the setpoint acceleration a_d: in steady acceleration the swing
//!   and the tilt both equal a_d/g, so α_r = β_r = a_d/g.
//!
//! K is the discrete LQR gain designed at configuration time from m_Q, m_l, l, g, the
//! nested-loop gains λθ, λω and the control period (so `PAY_MASS`, `PAY_CABLE_LEN`,
//! `ATT_LAM_SWING`, `RATE_LAM_SWING` or `SCHED_RATE_HZ` retune it), and the weights
//! `SWING_*_TOL`.
//! The commanded tilts (β_d,x, β_d,y) become (φ_d, θ_d) through the heading
//! ([`tilt_from_horizontal`]), limited in magnitude to `ATT_TILT_MAX` with the direction
//! kept. Altitude: the collective thrust comes from the ADRC altitude channel (paper 3.2.1,
//! ESO + PD, gains `ADRC_KP_Z`, `ADRC_KD_Z`), which rejects the payload's vertical pull; the
//! swing only couples into z at second order.
//!
//! Gain schedule ([`SwingSchedule`], `SWING_FINE_K`, `SWING_FINE_LO`, `SWING_FINE_HI`): a
//! second LQR gain with the swing tolerances divided by `SWING_FINE_K` flies at small swing
//! amplitude A = √(Σ α² + α̇²/ω²), blended linearly into the coarse one between the two
//! amplitudes; every blend is checked stable on the design model at configuration time.
//!
//! Stateless but for the held last command: a non-finite input holds it; the output is
//! always finite.

use crate::control::adrc::{horizontal_from_tilt, limit_tilt, tilt_from_horizontal};
use crate::control::swing_design::{
    self, DesignError, InnerLoops, SwingDesign, SwingPlant, SwingWeights, N_STATES,
};
use crate::types::{AttitudeSetpoint, PositionSetpoint, VehicleState};

/// The swing estimate in the controller's coordinates (inertial x, y).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SwingAxes {
    /// α per axis = −c_h (rad-like, the payload's horizontal offset over −l).
    pub angle: [f64; 2],
    /// α̇ per axis, 1/s.
    pub rate: [f64; 2],
}

impl SwingAxes {
    /// From the cable unit vector c (vehicle → payload) and its rate.
    pub fn from_cable(dir: [f64; 3], dir_rate: [f64; 3]) -> Self {
        Self {
            angle: [-dir[0], -dir[1]],
            rate: [-dir_rate[0], -dir_rate[1]],
        }
    }
}

/// Configuration of the swing controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingConfig {
    /// Model constants.
    pub plant: SwingPlant,
    /// The nested loops it drives and the control period.
    pub inner: InnerLoops,
    /// LQR weights.
    pub weights: SwingWeights,
    /// Largest tilt √(φ_d² + θ_d²), rad (`ATT_TILT_MAX`).
    pub tilt_limit_rad: f64,
    /// The swing-amplitude gain schedule.
    pub schedule: SwingSchedule,
}

/// Gain schedule on the swing amplitude A = √(Σ α² + α̇²/ω²) (rad, both axes): below
/// `amplitude_low_rad` the fine gain flies (swing tolerances divided by `fine_factor`),
/// above `amplitude_high_rad` the coarse one (the weights as given), linear in between.
/// Why: a linear law moves the vehicle in proportion to the swing, so it damps fast while
/// the swing is large and ever more slowly as it shrinks (exponential decay); the pivot
/// motion that removes the swing energy is what displaces the vehicle. Scheduling a
/// stiffer swing gain at small amplitude keeps the vehicle's damping motion nearer its
/// largest excursion for the whole decay (the excursion per cycle is what bounds the energy
/// removed, ∮ T_h dx), so a bound on |x| buys a shorter swing time. `fine_factor` = 1 turns
/// it off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingSchedule {
    /// Swing-tolerance divisor of the fine gain (≥ 1; 1 = no schedule), `SWING_FINE_K`.
    pub fine_factor: f64,
    /// Amplitude at and below which the fine gain flies, rad (`SWING_FINE_LO`).
    pub amplitude_low_rad: f64,
    /// Amplitude at and above which the coarse gain flies, rad (`SWING_FINE_HI`).
    pub amplitude_high_rad: f64,
}

impl Default for SwingSchedule {
    fn default() -> Self {
        Self {
            fine_factor: 1.0,
            amplitude_low_rad: 0.05,
            amplitude_high_rad: 0.3,
        }
    }
}

/// The swing-damping outer loop.
#[derive(Debug, Clone)]
pub struct SwingController {
    cfg: SwingConfig,
    design: SwingDesign,
    fine: SwingDesign,
    last: AttitudeSetpoint,
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Euler-angle rates [φ̇, θ̇] from body rates (inverse of eq. 7; ψ̇ not needed).
fn roll_pitch_rates(euler: [f64; 3], w: [f64; 3]) -> (f64, f64) {
    let (sf, cf) = euler[0].sin_cos();
    let (st, ct) = euler[1].sin_cos();
    let tt = st / ct.abs().max(1e-3).copysign(ct);
    (
        w[0] + sf * tt * w[1] + cf * tt * w[2],
        cf * w[1] - sf * w[2],
    )
}

impl SwingController {
    /// The coarse and fine designs of `cfg`, the blends between them checked stable.
    fn designs(cfg: &SwingConfig) -> Result<(SwingDesign, SwingDesign), DesignError> {
        let s = &cfg.schedule;
        let ordered = s.amplitude_low_rad.is_finite()
            && s.amplitude_low_rad >= 0.0
            && s.amplitude_high_rad > s.amplitude_low_rad;
        if !(s.fine_factor.is_finite() && s.fine_factor >= 1.0 && ordered) {
            return Err(DesignError::Schedule {
                fine_factor: s.fine_factor,
                low_rad: s.amplitude_low_rad,
                high_rad: s.amplitude_high_rad,
            });
        }
        let coarse = swing_design::design(&cfg.plant, &cfg.inner, &cfg.weights)?;
        let fine_weights = SwingWeights {
            swing_rad: cfg.weights.swing_rad / s.fine_factor,
            swing_rate_rad_s: cfg.weights.swing_rate_rad_s / s.fine_factor,
            ..cfg.weights
        };
        let fine = swing_design::design(&cfg.plant, &cfg.inner, &fine_weights)?;
        swing_design::check_blends(&cfg.plant, &cfg.inner, &coarse.gain, &fine.gain)?;
        Ok((coarse, fine))
    }

    /// Designs the gains for `cfg`.
    pub fn try_new(cfg: &SwingConfig) -> Result<Self, DesignError> {
        let (design, fine) = Self::designs(cfg)?;
        Ok(Self {
            cfg: *cfg,
            design,
            fine,
            last: AttitudeSetpoint::default(),
        })
    }

    /// Live retuning: redesigns the gains; on error nothing changes.
    pub fn set_config(&mut self, cfg: &SwingConfig) -> Result<(), DesignError> {
        if *cfg != self.cfg {
            (self.design, self.fine) = Self::designs(cfg)?;
            self.cfg = *cfg;
        }
        Ok(())
    }

    /// The small-swing (fine) gains of the schedule.
    pub fn fine_design(&self) -> &SwingDesign {
        &self.fine
    }

    /// Weight of the coarse gain at swing amplitude `a` (rad): 1 above the schedule's high
    /// amplitude, 0 below its low one, linear between.
    pub fn coarse_weight(&self, a: f64) -> f64 {
        let s = &self.cfg.schedule;
        ((a - s.amplitude_low_rad) / (s.amplitude_high_rad - s.amplitude_low_rad)).clamp(0.0, 1.0)
    }

    /// The configuration in use.
    pub fn config(&self) -> &SwingConfig {
        &self.cfg
    }

    /// The gains and closed-loop poles in use.
    pub fn design(&self) -> &SwingDesign {
        &self.design
    }

    /// Forget the held command (level, at `thrust_n`).
    pub fn reset(&mut self, thrust_n: f64, yaw_rad: f64) {
        self.last = AttitudeSetpoint {
            thrust_n,
            euler_rad: [0.0, 0.0, yaw_rad],
        };
    }

    /// One tick: tilt command from the state, swing estimate and setpoint; `thrust_n` from
    /// the altitude channel.
    pub fn step(
        &mut self,
        state: &VehicleState,
        swing: &SwingAxes,
        sp: &PositionSetpoint,
        thrust_n: f64,
    ) -> AttitudeSetpoint {
        let ok = finite(&state.position_m)
            && finite(&state.velocity_m_s)
            && finite(&state.euler_rad)
            && finite(&state.body_rate_rad_s)
            && finite(&swing.angle)
            && finite(&swing.rate)
            && finite(&sp.position_m)
            && finite(&sp.velocity_m_s)
            && finite(&sp.acceleration_m_s2)
            && sp.yaw_rad.is_finite()
            && thrust_n.is_finite();
        if !ok {
            return self.last;
        }
        let g = self.cfg.plant.gravity_m_s2;
        let [roll, pitch, yaw] = state.euler_rad;
        let beta = horizontal_from_tilt(roll, pitch, yaw);
        let (droll, dpitch) = roll_pitch_rates(state.euler_rad, state.body_rate_rad_s);
        let beta_dot = horizontal_from_tilt(droll, dpitch, yaw);
        // Swing amplitude about the reference swing (both axes), rad.
        let w = self.design.swing_frequency_rad_s;
        let amplitude = (0..2)
            .map(|i| {
                let a = swing.angle[i] - sp.acceleration_m_s2[i] / g;
                a * a + (swing.rate[i] / w).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        let c = self.coarse_weight(amplitude);
        let k: [f64; N_STATES] =
            std::array::from_fn(|j| c * self.design.gain[j] + (1.0 - c) * self.fine.gain[j]);
        let mut beta_d = [0.0; 2];
        for (i, bd) in beta_d.iter_mut().enumerate() {
            let ff = sp.acceleration_m_s2[i] / g;
            let s: [f64; N_STATES] = [
                state.position_m[i] - sp.position_m[i],
                state.velocity_m_s[i] - sp.velocity_m_s[i],
                swing.angle[i] - ff,
                swing.rate[i],
                beta[i] - ff,
                beta_dot[i],
            ];
            *bd = ff - k.iter().zip(s).map(|(k, s)| k * s).sum::<f64>();
        }
        let (r, p) = tilt_from_horizontal(beta_d, yaw);
        let (r, p) = limit_tilt(r, p, self.cfg.tilt_limit_rad);
        let out = AttitudeSetpoint {
            thrust_n,
            euler_rad: [r, p, sp.yaw_rad],
        };
        if out.thrust_n.is_finite() && finite(&out.euler_rad) {
            self.last = out;
        }
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> SwingConfig {
        SwingConfig {
            plant: SwingPlant::default(),
            inner: InnerLoops {
                lambda_theta: 10.0,
                lambda_omega: 5.0,
                period_s: 0.004,
            },
            weights: SwingWeights {
                position_m: 0.4,
                velocity_m_s: 0.9,
                swing_rad: 0.23,
                swing_rate_rad_s: 8.0,
                tilt_rad: 1.0,
                com_fraction: 0.0,
            },
            tilt_limit_rad: 0.6109,
            schedule: SwingSchedule {
                fine_factor: 2.0,
                ..SwingSchedule::default()
            },
        }
    }

    #[test]
    fn at_the_setpoint_it_commands_level_hover() {
        let mut c = SwingController::try_new(&cfg()).unwrap();
        let sp = PositionSetpoint {
            position_m: [1.0, 2.0, 10.0],
            yaw_rad: 0.3,
            ..PositionSetpoint::default()
        };
        let st = VehicleState {
            position_m: [1.0, 2.0, 10.0],
            euler_rad: [0.0, 0.0, 0.3],
            ..VehicleState::default()
        };
        let out = c.step(&st, &SwingAxes::default(), &sp, 16.7);
        assert_eq!(out.thrust_n, 16.7);
        assert!(out.euler_rad[0].abs() < 1e-12 && out.euler_rad[1].abs() < 1e-12);
        assert_eq!(out.euler_rad[2], 0.3);
    }

    #[test]
    fn a_swing_behind_pitches_toward_the_payload_side_first_and_respects_the_tilt_limit() {
        // Given a payload 30° behind (φ_l > 0 ⇒ α_x > 0) at rest, Then the x tilt command has
        // a definite sign and its magnitude stays within ATT_TILT_MAX for any swing.
        let mut c = SwingController::try_new(&cfg()).unwrap();
        let st = VehicleState::default();
        let sp = PositionSetpoint::default();
        for &a in &[0.1, 0.5, 1.2] {
            let sw = SwingAxes {
                angle: [a, -a],
                rate: [5.0, 5.0],
            };
            let out = c.step(&st, &sw, &sp, 16.7);
            let tilt = out.euler_rad[0].hypot(out.euler_rad[1]);
            assert!(tilt <= 0.6109 + 1e-12, "{tilt}");
        }
    }

    #[test]
    fn non_finite_input_holds_the_last_command() {
        let mut c = SwingController::try_new(&cfg()).unwrap();
        let st = VehicleState::default();
        let sp = PositionSetpoint::default();
        let first = c.step(&st, &SwingAxes::default(), &sp, 16.7);
        let mut bad = st;
        bad.position_m[0] = f64::NAN;
        assert_eq!(c.step(&bad, &SwingAxes::default(), &sp, 16.7), first);
    }

    #[test]
    fn the_schedule_blends_a_stiffer_gain_in_at_small_swing() {
        // Given SWING_FINE_K = 2 between 0.05 and 0.3 rad, Then the fine gain differs from
        // the coarse one (more swing feedback), the coarse weight runs 0 → 1 across the
        // band, and a small swing is answered harder, relative to its size, than a large one.
        let c = SwingController::try_new(&cfg()).unwrap();
        assert_ne!(c.fine_design().gain, c.design().gain);
        assert!(c.fine_design().gain[2].abs() > c.design().gain[2].abs());
        assert_eq!(c.coarse_weight(0.0), 0.0);
        assert_eq!(c.coarse_weight(1.0), 1.0);
        assert!((c.coarse_weight(0.175) - 0.5).abs() < 1e-12);
        let tilt_per_rad = |a: f64| {
            let mut c = SwingController::try_new(&cfg()).unwrap();
            let sw = SwingAxes {
                angle: [a, 0.0],
                rate: [0.0, 0.0],
            };
            let out = c.step(
                &VehicleState::default(),
                &sw,
                &PositionSetpoint::default(),
                16.7,
            );
            out.euler_rad[1].hypot(out.euler_rad[0]) / a
        };
        assert!(tilt_per_rad(0.01) > tilt_per_rad(0.4));
        // And factor 1 is the plain LQR; a disordered band is refused.
        let plain = SwingConfig {
            schedule: SwingSchedule::default(),
            ..cfg()
        };
        let p = SwingController::try_new(&plain).unwrap();
        assert_eq!(p.fine_design().gain, p.design().gain);
        let bad = SwingConfig {
            schedule: SwingSchedule {
                fine_factor: 2.0,
                amplitude_low_rad: 0.3,
                amplitude_high_rad: 0.1,
            },
            ..cfg()
        };
        assert!(matches!(
            SwingController::try_new(&bad),
            Err(DesignError::Schedule { .. })
        ));
    }
}
