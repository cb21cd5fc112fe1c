//! # Angle loop: Euler-angle errors → body-rate setpoint (paper 3.3)
//!
//! Inputs: desired Euler angles η_d = [φ_d, θ_d, ψ_d] (rad, from the outer loop), measured
//! Euler angles η (rad) and body rates ω = [ω_x, ω_y, ω_z] (rad/s, body frame x fwd, y left,
//! z up), the step dt (s).
//! Outputs: body-rate setpoint ω_d (rad/s) and its feed-forward derivative ω̇_d (rad/s²) for
//! the rate loop ([`crate::control::rate`]).
//!
//! Paper 3.3, per axis: e_θ = θ − θ_d, ω_yd = −λθ e_θ + θ̇_d. Applied to all three axes on the
//! Euler angles: η̇_d = −λθ e_η + η̇_ff, with the yaw error wrapped to (−π, π].
//!
//! ## Mapping Euler errors to body rates
//! The Euler-rate command is mapped to body rates with the kinematics of eq. 7,
//! ω_d = J2(φ, θ)·η̇_d (J2 from eq. 8). At small angles J2 ≈ I, so roll/pitch use ω_x, ω_y and
//! yaw uses ω_z as the paper's single-axis design assumes; in the x–z plane (φ = 0) the pitch
//! row is exactly ω_yd = θ̇_d, so the paper's longitudinal loop is reproduced exactly.
//! The derivative ω̇_d = J2·η̈_d neglects J̇2·η̇_d (second order in the rates).
//!
//! ## Feed-forward θ̇_d, ω̇_d ([`FeedForward`], ERRATA "Pitch loop")
//! - `Kinematic` (default): η̇_ff = 0 and ω̇_d = d/dt(−λθ e) with θ̇_d = 0, i.e. ω̇_d = −λθ·ω
//!   (J2·J2⁻¹ cancels). With it the nested loops give ë + (λθ + λω)ė + λθλω e = 0, poles
//!   −λθ and −λω: no overshoot for a step in θ_d.
//! - `None`: η̇_ff = 0, ω̇_d = 0 (ë + λω ė + λθλω e = 0, under-damped for Table 4/5 gains).
//! - `CommandFilter`: η_d passes through a second-order filter
//!   (ẍ_f = ω_n²(η_d − x_f) − 2ζω_n ẋ_f, Tustin-discretised, so stable at any dt) whose state
//!   gives analytic η̇_f, η̈_f (η̈_f averaged over the step with the trapezoid rule, which is
//!   the acceleration the Tustin step applies); the loops then track x_f exactly:
//!   ω_d = J2(−λθ(η − x_f) + ẋ_f), ω̇_d = −λθ(ω − J2 ẋ_f) + J2 ẍ_f.
//!
//! The setpoint is never numerically differentiated (ERRATA: that gives 10–40 N·m spikes).
//! The filters run in every mode so switching the mode at run time is bumpless.
//! Roll and pitch setpoints are clamped to ±`tilt_max_rad` before use.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Wrap an angle to (−π, π]. Non-finite input is returned unchanged.
pub fn wrap_pi(angle_rad: f64) -> f64 {
    if !angle_rad.is_finite() {
        return angle_rad;
    }
    // (π − a) mod 2π ∈ [0, 2π) ⇒ π − that ∈ (−π, π].
    let mut w = PI - (PI - angle_rad).rem_euclid(2.0 * PI);
    if w <= -PI {
        // rem_euclid may round up to exactly 2π.
        w += 2.0 * PI;
    }
    w
}

/// The Euler-rate → body-rate matrix J2(φ, θ) of eq. 8: ω = J2·η̇.
pub fn euler_rate_to_body(roll_rad: f64, pitch_rad: f64, euler_rate: [f64; 3]) -> [f64; 3] {
    euler_rate_to_body_trig(roll_rad.sin_cos(), pitch_rad.sin_cos(), euler_rate)
}

/// [`euler_rate_to_body`] from (sin φ, cos φ) and (sin θ, cos θ) already computed.
#[inline]
fn euler_rate_to_body_trig(
    (sp, cp): (f64, f64),
    (st, ct): (f64, f64),
    euler_rate: [f64; 3],
) -> [f64; 3] {
    let [dphi, dtheta, dpsi] = euler_rate;
    [
        dphi - st * dpsi,
        cp * dtheta + ct * sp * dpsi,
        -sp * dtheta + ct * cp * dpsi,
    ]
}

/// How θ̇_d and ω̇_d are obtained (parameter `ATT_FF`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum FeedForward {
    /// `ATT_FF = 0`: θ̇_d = 0, ω̇_d = −λθ·ω (ERRATA default).
    #[default]
    Kinematic,
    /// `ATT_FF = 1`: θ̇_d = 0, ω̇_d = 0.
    None,
    /// `ATT_FF = 2`: second-order command filter on η_d, analytic derivatives.
    CommandFilter,
}

impl FeedForward {
    /// From the `ATT_FF` parameter value (0, 1, 2).
    pub fn from_index(index: i64) -> Option<Self> {
        match index {
            0 => Some(Self::Kinematic),
            1 => Some(Self::None),
            2 => Some(Self::CommandFilter),
            _ => None,
        }
    }

    /// The `ATT_FF` parameter value.
    pub fn index(self) -> i64 {
        match self {
            Self::Kinematic => 0,
            Self::None => 1,
            Self::CommandFilter => 2,
        }
    }
}

/// Angle-loop settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AttitudeConfig {
    /// Angle-error decay rate λθ, 1/s. Default 10 (Table 5, ADRC); PBC uses 12 (Table 4).
    pub lambda_theta: f64,
    /// Feed-forward mode. Default [`FeedForward::Kinematic`].
    pub feed_forward: FeedForward,
    /// Command-filter natural frequency ω_n, rad/s. Default 20.
    pub filter_natural_freq_rad_s: f64,
    /// Command-filter damping ratio ζ, dimensionless. Default 1 (critically damped).
    pub filter_damping: f64,
    /// Limit on |φ_d| and |θ_d|, rad. Default 35° = 0.6109 (`ATT_TILT_MAX`).
    pub tilt_max_rad: f64,
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        Self {
            lambda_theta: 10.0,
            feed_forward: FeedForward::Kinematic,
            filter_natural_freq_rad_s: 20.0,
            filter_damping: 1.0,
            tilt_max_rad: 0.6109,
        }
    }
}

/// One step's result of the angle loop.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AttitudeOutput {
    /// Body-rate setpoint ω_d, body frame, rad/s.
    pub rate_setpoint_rad_s: [f64; 3],
    /// Feed-forward ω̇_d, body frame, rad/s².
    pub rate_setpoint_dot_rad_s2: [f64; 3],
    /// The Euler angles actually tracked (after tilt clamp; filter output in filter mode), rad.
    pub reference_rad: [f64; 3],
    /// Angle errors e = η − reference (yaw wrapped), rad.
    pub error_rad: [f64; 3],
    /// True when φ_d or θ_d was clamped to the tilt limit.
    pub tilt_limited: bool,
}

/// Second-order command filter x_f'' = ω_n²(u − x_f) − 2ζω_n x_f', Tustin-discretised with the
/// input held over the step (A-stable: stable for every ω_n·dt).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct CommandFilter {
    pos: f64,
    vel: f64,
}

impl CommandFilter {
    fn reset(&mut self, pos: f64) {
        *self = Self { pos, vel: 0.0 };
    }

    fn step(&mut self, input: f64, wn: f64, zeta: f64, dt: f64) {
        // (I − A T/2) x⁺ = (I + A T/2) x + B T u, A = [[0, 1], [−ω², −2ζω]], B = [0, ω²].
        let w2 = wn * wn;
        let h = 0.5 * dt;
        let r0 = self.pos + h * self.vel;
        let r1 = -w2 * h * self.pos + (1.0 - 2.0 * zeta * wn * h) * self.vel + w2 * dt * input;
        let m11 = 1.0 + 2.0 * zeta * wn * h;
        let det = m11 + w2 * h * h;
        let pos = (m11 * r0 + h * r1) / det;
        let vel = (-w2 * h * r0 + r1) / det;
        self.pos = pos;
        self.vel = vel;
    }

    /// Analytic second derivative from the filter's own equation.
    fn accel(&self, input: f64, wn: f64, zeta: f64) -> f64 {
        wn * wn * (input - self.pos) - 2.0 * zeta * wn * self.vel
    }
}

/// The angle loop for roll, pitch and yaw.
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeController {
    cfg: AttitudeConfig,
    filters: [CommandFilter; 3],
}

impl AttitudeController {
    /// A controller with the given settings; the command filters start at zero attitude
    /// (call [`Self::reset`] with the measured attitude before the first step).
    pub fn new(cfg: &AttitudeConfig) -> Self {
        Self {
            cfg: *cfg,
            filters: [CommandFilter::default(); 3],
        }
    }

    /// Current settings.
    pub fn config(&self) -> &AttitudeConfig {
        &self.cfg
    }

    /// Replace the settings (live tuning); the filter state is kept, so there is no jump.
    pub fn set_config(&mut self, cfg: &AttitudeConfig) {
        self.cfg = *cfg;
    }

    /// Set only λθ (the scheduler picks it per outer controller).
    pub fn set_lambda_theta(&mut self, lambda_theta: f64) {
        self.cfg.lambda_theta = lambda_theta;
    }

    /// Start the command filters at the given attitude, at rest.
    pub fn reset(&mut self, euler_rad: [f64; 3]) {
        for (f, a) in self.filters.iter_mut().zip(euler_rad) {
            f.reset(a);
        }
        self.filters[2].pos = wrap_pi(self.filters[2].pos);
    }

    /// One step: setpoint η_d, measured η and ω, step dt (s, > 0).
    pub fn step(
        &mut self,
        euler_sp_rad: [f64; 3],
        euler_rad: [f64; 3],
        body_rate_rad_s: [f64; 3],
        dt_s: f64,
    ) -> AttitudeOutput {
        let c = &self.cfg;
        let tilt = c.tilt_max_rad.abs();
        let roll_sp = euler_sp_rad[0].clamp(-tilt, tilt);
        let pitch_sp = euler_sp_rad[1].clamp(-tilt, tilt);
        let tilt_limited = roll_sp != euler_sp_rad[0] || pitch_sp != euler_sp_rad[1];
        let yaw_sp = wrap_pi(euler_sp_rad[2]);

        // Filter inputs; the yaw input is unwrapped relative to the filter state so the
        // filter takes the short way round.
        let inputs = [
            roll_sp,
            pitch_sp,
            self.filters[2].pos + wrap_pi(yaw_sp - self.filters[2].pos),
        ];
        let wn = c.filter_natural_freq_rad_s;
        let zeta = c.filter_damping;
        // The filter state at this instant t_k gives the reference and its rate. The
        // acceleration fed forward is the mean of the analytic accelerations at t_k and
        // t_k + dt, i.e. exactly the one the Tustin filter applies over the step, so a rigid
        // body driven by a torque held over the step follows the filter without drift.
        let mut filt_pos = [0.0; 3];
        let mut filt_vel = [0.0; 3];
        let mut filt_acc = [0.0; 3];
        for (i, (f, u)) in self.filters.iter_mut().zip(inputs).enumerate() {
            filt_pos[i] = f.pos;
            filt_vel[i] = f.vel;
            let a0 = f.accel(u, wn, zeta);
            // Advance to t_k + dt. The filters run in every mode, so switching the mode at
            // run time is bumpless.
            f.step(u, wn, zeta, dt_s);
            filt_acc[i] = 0.5 * (a0 + f.accel(u, wn, zeta));
        }
        self.filters[2].pos = wrap_pi(self.filters[2].pos);
        let (reference, eta_dot_ff, eta_ddot_ff) = match c.feed_forward {
            FeedForward::CommandFilter => (filt_pos, filt_vel, filt_acc),
            FeedForward::Kinematic | FeedForward::None => {
                ([roll_sp, pitch_sp, yaw_sp], [0.0; 3], [0.0; 3])
            }
        };

        // Paper 3.3: e = η − η_d, η̇_d = −λθ e + η̇_ff; yaw error wrapped.
        let error = [
            euler_rad[0] - reference[0],
            euler_rad[1] - reference[1],
            wrap_pi(euler_rad[2] - reference[2]),
        ];
        let lam = c.lambda_theta;
        let eta_dot_d = [
            -lam * error[0] + eta_dot_ff[0],
            -lam * error[1] + eta_dot_ff[1],
            -lam * error[2] + eta_dot_ff[2],
        ];
        // J2 at the measured attitude (its sines and cosines computed once).
        let (roll, pitch) = (euler_rad[0].sin_cos(), euler_rad[1].sin_cos());
        let j2 = |rate: [f64; 3]| euler_rate_to_body_trig(roll, pitch, rate);
        // eq. 7: ω_d = J2·η̇_d.
        let rate_sp = j2(eta_dot_d);
        let rate_sp_dot = match c.feed_forward {
            // ERRATA: ω̇_d = d/dt(−λθ e) with θ̇_d = 0 → −λθ ω.
            FeedForward::Kinematic => body_rate_rad_s.map(|w| -lam * w),
            FeedForward::None => [0.0; 3],
            FeedForward::CommandFilter => {
                let ff_rate = j2(eta_dot_ff);
                let ff_acc = j2(eta_ddot_ff);
                [
                    -lam * (body_rate_rad_s[0] - ff_rate[0]) + ff_acc[0],
                    -lam * (body_rate_rad_s[1] - ff_rate[1]) + ff_acc[1],
                    -lam * (body_rate_rad_s[2] - ff_rate[2]) + ff_acc[2],
                ]
            }
        };
        AttitudeOutput {
            rate_setpoint_rad_s: rate_sp,
            rate_setpoint_dot_rad_s2: rate_sp_dot,
            reference_rad: reference,
            error_rad: error,
            tilt_limited,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_maps_into_half_open_interval() {
        // Given angles all around the circle, When wrapped, Then they land in (−π, π].
        assert_eq!(wrap_pi(PI), PI);
        assert_eq!(wrap_pi(-PI), PI);
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(0.5 + 4.0 * PI) - 0.5).abs() < 1e-12);
        assert!((wrap_pi(-0.5 - 6.0 * PI) + 0.5).abs() < 1e-12);
        for k in -100..=100 {
            let a = f64::from(k) * 0.37;
            let w = wrap_pi(a);
            assert!(w > -PI && w <= PI, "{a} → {w}");
            let turns = (a - w) / (2.0 * PI);
            assert!((turns - turns.round()).abs() < 1e-9);
        }
    }

    #[test]
    fn j2_is_identity_at_level_attitude() {
        let w = euler_rate_to_body(0.0, 0.0, [0.1, -0.2, 0.3]);
        assert_eq!(w, [0.1, -0.2, 0.3]);
    }

    #[test]
    fn kinematic_feed_forward_is_minus_lambda_omega() {
        // Given the default loop, When the body rotates, Then ω̇_d = −λθ ω.
        let mut c = AttitudeController::new(&AttitudeConfig::default());
        c.reset([0.0; 3]);
        let out = c.step([0.0, 0.1, 0.0], [0.0; 3], [0.2, 0.4, -0.6], 0.004);
        assert_eq!(out.rate_setpoint_dot_rad_s2, [-2.0, -4.0, 6.0]);
        // ω_yd = −λθ (θ − θ_d) = 10 · 0.1.
        assert!((out.rate_setpoint_rad_s[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn command_filter_converges_and_is_stable_at_large_steps() {
        // Given ω_n·dt = 8 (far beyond explicit-Euler stability), Then the filter converges.
        let mut f = CommandFilter::default();
        for _ in 0..2000 {
            f.step(1.0, 200.0, 1.0, 0.04);
        }
        assert!((f.pos - 1.0).abs() < 1e-9 && f.vel.abs() < 1e-9);
        assert!(f.accel(1.0, 200.0, 1.0).abs() < 1e-6);
    }

    #[test]
    fn tilt_setpoint_is_clamped() {
        let mut c = AttitudeController::new(&AttitudeConfig::default());
        c.reset([0.0; 3]);
        let out = c.step([2.0, -2.0, 0.0], [0.0; 3], [0.0; 3], 0.004);
        assert!(out.tilt_limited);
        assert_eq!(out.reference_rad[0], 0.6109);
        assert_eq!(out.reference_rad[1], -0.6109);
    }
}
