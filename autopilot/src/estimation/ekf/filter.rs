//! # The filter core at the delayed horizon: predict, gated sequential fusion, resets
//!
//! Holds the nominal state, its error covariance and the horizon time. Every operation
//! either completes with a finite state and a symmetric positive-definite covariance or
//! changes nothing:
//! - [`FilterCore::predict`] integrates one IMU step; a non-finite result is discarded;
//! - [`FilterCore::fuse`] gates a group of scalar observations with the prior covariance
//!   (test ratio y²/(gate²·S) ≤ 1 for every component, else the group is rejected whole),
//!   then fuses them one by one with the **Joseph form** written for a scalar
//!   measurement, P ← (I − K·H)·P·(I − K·H)ᵀ + K·R·Kᵀ = P − K·hᵀ − h·Kᵀ + S·K·Kᵀ
//!   (h = P·Hᵀ, S = H·h + R; O(n²) per scalar), accumulating the error correction δx
//!   (later components see the earlier ones through y − H·δx). The gain is the optimal
//!   h/S unless a [`GainMask`] restricts it (heading-only fusion, a Schmidt "consider"
//!   update); the Joseph form keeps P positive-definite for any gain (a congruence plus
//!   K·R·Kᵀ). A variance that would not stay positive or a non-finite correction undoes
//!   the whole group; then δx is injected into the nominal state and P is re-referenced
//!   (G·P·Gᵀ). The full Cholesky test (≈ 8 000 instructions, more than the fusion itself)
//!   is not run per group but once per [`PD_CHECK_PERIOD_S`] by the estimator, which
//!   restarts the covariance if it ever fails (counted as a numerical reset);
//! - resets move a block of states to a measurement and give it the measurement's
//!   variance, uncorrelated.

use super::fusion::{FusionStatus, GainMask, GroupOutcome, Scalar};
use super::math::{self, Vec3};
use super::predict::{self, ImuStep, ProcessNoise};
use super::state::{idx, Covariance, ErrorVector, Matrix, NominalState, N};

/// Interval of the full positive-definiteness (Cholesky) check of P, s of filter time.
pub const PD_CHECK_PERIOD_S: f64 = 1.0;

/// Time constant of the decay of the horizontal-acceleration peak hold, s.
pub const ACCEL_PEAK_TAU_S: f64 = 5.0;

/// Limits applied after every update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateLimits {
    /// |b_g| per axis, rad/s.
    pub gyro_bias: f64,
    /// |b_a| per axis, m/s².
    pub accel_bias: f64,
    /// |v| per axis, m/s.
    pub velocity: f64,
}

/// State, covariance and time at the delayed horizon.
#[derive(Debug, Clone)]
pub struct FilterCore {
    /// Nominal state.
    pub x: NominalState,
    /// Error covariance.
    pub p: Covariance,
    /// Time of the state, s.
    pub time_s: f64,
    noise: ProcessNoise,
    limits: StateLimits,
    spare: Box<Matrix>,
    /// State resets so far (a jump the output predictor must follow at once).
    resets: u64,
    /// Recent peak of |horizontal inertial acceleration|, m/s².
    horizontal_accel_m_s2: f64,
    /// Bias-corrected specific force of the last step, body, m/s².
    specific_force_m_s2: Vec3,
    /// Bias-corrected mean rate of the last step, body, rad/s.
    rate_rad_s: Vec3,
    /// Inertial acceleration of the last step, m/s².
    acceleration_m_s2: Vec3,
}

impl FilterCore {
    /// A filter at `x` with covariance `p` at `time_s`.
    pub fn new(
        x: NominalState,
        p: Covariance,
        time_s: f64,
        noise: ProcessNoise,
        limits: StateLimits,
    ) -> Self {
        Self {
            x,
            p,
            time_s,
            noise,
            limits,
            spare: Box::new([[0.0; N]; N]),
            resets: 0,
            horizontal_accel_m_s2: 0.0,
            specific_force_m_s2: [0.0, 0.0, predict::GRAVITY_M_S2],
            rate_rad_s: [0.0; 3],
            acceleration_m_s2: [0.0; 3],
        }
    }

    /// Replace the process noise and limits (live parameter change).
    pub fn set_tuning(&mut self, noise: ProcessNoise, limits: StateLimits) {
        self.noise = noise;
        self.limits = limits;
    }

    /// One prediction step. Returns false (and changes nothing) if the result would not be
    /// finite.
    pub fn predict(&mut self, step: &ImuStep) -> bool {
        let (x_next, r_half) = predict::propagate_nominal(&self.x, step);
        if !x_next.is_finite() {
            return false;
        }
        let x_before = self.x;
        if !predict::propagate_covariance(
            self.p.matrix_mut(),
            &x_before,
            step,
            &r_half,
            &self.noise,
        ) {
            return false;
        }
        self.p.constrain();
        let dt = step.dt_s.max(1e-9);
        let dv = math::sub(x_next.velocity_m_s, self.x.velocity_m_s);
        let a = dv[0].hypot(dv[1]) / dt;
        // Peak hold with an exponential decay (time constant ACCEL_PEAK_TAU_S).
        let decayed = self.horizontal_accel_m_s2 * (-dt / ACCEL_PEAK_TAU_S).exp();
        self.horizontal_accel_m_s2 = a.max(decayed);
        self.specific_force_m_s2 = math::sub(step.accel_m_s2, self.x.accel_bias_m_s2);
        self.rate_rad_s = math::sub(step.gyro_rad_s, self.x.gyro_bias_rad_s);
        self.acceleration_m_s2 = math::scale(dv, 1.0 / dt);
        self.x = x_next;
        self.clamp_velocity();
        self.time_s = step.sample.time_s;
        true
    }

    fn clamp_velocity(&mut self) {
        let lim = self.limits.velocity;
        for v in &mut self.x.velocity_m_s {
            *v = v.clamp(-lim, lim);
        }
    }

    /// Recent peak of the horizontal inertial acceleration (peak hold decaying with
    /// [`ACCEL_PEAK_TAU_S`]), m/s²: how well GNSS velocity has lately observed yaw.
    pub fn horizontal_accel_m_s2(&self) -> f64 {
        self.horizontal_accel_m_s2
    }

    /// Bias-corrected specific force of the last prediction step, body, m/s².
    pub fn specific_force_m_s2(&self) -> Vec3 {
        self.specific_force_m_s2
    }

    /// The nominal state carried from the core's time to `t_s` (a measurement's time of
    /// validity, within a filter-update interval of it) at the last step's rate and
    /// acceleration, for computing innovations: the core steps at ≈ 100 Hz
    /// (`downsample`), so a measurement is fused up to half an interval (≈ 6 ms) from its
    /// time of validity — at 1 m/s a 6 mm position error, as large as a motion-capture σ,
    /// without this. The Jacobians stay those at the core's time (the offset's effect on
    /// them is second order).
    pub fn state_at(&self, t_s: f64) -> NominalState {
        let dt = t_s - self.time_s;
        if !dt.is_finite() || dt == 0.0 || dt.abs() > 0.05 {
            return self.x;
        }
        let mut x = self.x;
        let a = self.acceleration_m_s2;
        for k in 0..3 {
            x.position_m[k] += (self.x.velocity_m_s[k] + 0.5 * a[k] * dt) * dt;
            x.velocity_m_s[k] += a[k] * dt;
        }
        x.attitude = math::quat_mul(
            x.attitude,
            math::quat_from_rotation_vector(math::scale(self.rate_rad_s, dt)),
        );
        x
    }

    /// Innovation variance S = H·P·Hᵀ + R of one observation.
    pub fn innovation_variance(&self, obs: &Scalar) -> f64 {
        let p = self.p.matrix();
        let mut s = obs.variance;
        for &(i, hi) in obs.entries() {
            for &(j, hj) in obs.entries() {
                s += hi * p[i][j] * hj;
            }
        }
        s
    }

    /// Gate and fuse a group of (at most 3) observations with the optimal gain.
    pub fn fuse(&mut self, obs: &[Scalar], gate_sd: f64) -> GroupOutcome {
        self.fuse_masked(obs, gate_sd, &GainMask::All)
    }

    /// Gate and fuse a group of (at most 3) observations with the gain restricted by
    /// `mask`; see the module header.
    pub fn fuse_masked(&mut self, obs: &[Scalar], gate_sd: f64, mask: &GainMask) -> GroupOutcome {
        let mut out = GroupOutcome {
            status: FusionStatus::Rejected,
            test_ratio: 0.0,
            innovation: [0.0; 3],
            innovation_var: [0.0; 3],
        };
        let obs = &obs[..obs.len().min(3)];
        for (k, o) in obs.iter().enumerate() {
            if !o.is_finite() {
                out.status = FusionStatus::Numerical;
                return out;
            }
            let s = self.innovation_variance(o);
            out.innovation[k] = o.innovation;
            out.innovation_var[k] = s;
            // S < R means H·P·Hᵀ < 0: the covariance is broken.
            if !s.is_finite() || s < o.variance * (1.0 - 1e-9) {
                out.status = FusionStatus::Numerical;
                return out;
            }
            let ratio = o.innovation * o.innovation / (gate_sd * gate_sd * s);
            out.test_ratio = out.test_ratio.max(ratio);
        }
        if out.test_ratio > 1.0 {
            return out;
        }
        // Sequential Joseph updates, undone whole on any numerical trouble.
        *self.spare = *self.p.matrix();
        let mut dx: ErrorVector = [0.0; N];
        let mut h = [0.0; N];
        let mut k_gain = [0.0; N];
        for o in obs {
            let p = self.p.matrix_mut();
            for (r, hr) in h.iter_mut().enumerate() {
                *hr = o.entries().iter().map(|&(c, v)| p[r][c] * v).sum();
            }
            let s = o.variance + o.entries().iter().map(|&(c, v)| v * h[c]).sum::<f64>();
            if s.is_nan() || s <= 0.0 || !s.is_finite() {
                *self.p.matrix_mut() = *self.spare;
                out.status = FusionStatus::Numerical;
                return out;
            }
            let y = o.innovation - o.entries().iter().map(|&(c, v)| v * dx[c]).sum::<f64>();
            for r in 0..N {
                k_gain[r] = h[r] / s;
            }
            mask.apply(&mut k_gain);
            for r in 0..N {
                dx[r] += k_gain[r] * y;
            }
            // Row by row (vectorisable, no strided column writes); the terms are grouped
            // so that entry (r, c) and entry (c, r) round identically, so P stays exactly
            // symmetric without a pass to symmetrise it.
            for r in 0..N {
                let (kr, hr) = (k_gain[r], h[r]);
                for (c, x) in p[r].iter_mut().enumerate() {
                    *x = *x - (kr * h[c] + hr * k_gain[c]) + s * (kr * k_gain[c]);
                }
            }
            if (0..N).any(|i| p[i][i].is_nan() || p[i][i] <= 0.0) {
                *self.p.matrix_mut() = *self.spare;
                out.status = FusionStatus::Numerical;
                return out;
            }
        }
        if !dx.iter().all(|v| v.is_finite()) {
            *self.p.matrix_mut() = *self.spare;
            out.status = FusionStatus::Numerical;
            return out;
        }
        let mut x = self.x;
        x.inject(&dx, self.limits.gyro_bias, self.limits.accel_bias);
        if !x.is_finite() {
            *self.p.matrix_mut() = *self.spare;
            out.status = FusionStatus::Numerical;
            return out;
        }
        self.x = x;
        self.clamp_velocity();
        self.p
            .reset_attitude_reference([dx[idx::ATT], dx[idx::ATT + 1], dx[idx::ATT + 2]]);
        self.p.constrain();
        out.status = FusionStatus::Accepted;
        out
    }

    /// Reset the horizontal position to `xy` with variance `var` per axis.
    pub fn reset_horizontal_position(&mut self, xy: [f64; 2], var: f64) {
        self.resets += 1;
        self.x.position_m[0] = xy[0];
        self.x.position_m[1] = xy[1];
        self.p.reset_block(idx::POS..idx::POS + 2, var);
    }

    /// Reset the height to `z` with variance `var`; the baro bias keeps the baro reading
    /// consistent (b_b moves with the opposite sign).
    pub fn reset_height(&mut self, z: f64, var: f64) {
        self.resets += 1;
        let dz = z - self.x.position_m[2];
        self.x.position_m[2] = z;
        self.x.baro_bias_m -= dz;
        self.p.reset_block(idx::POS + 2..idx::POS + 3, var);
    }

    /// Reset the velocity to `v` with variance `var` per axis.
    pub fn reset_velocity(&mut self, v: Vec3, var: f64) {
        self.resets += 1;
        self.x.velocity_m_s = v;
        self.clamp_velocity();
        self.p.reset_block(idx::VEL..idx::VEL + 3, var);
    }

    /// Reset the baro bias to `b` with variance `var`.
    pub fn reset_baro_bias(&mut self, b: f64, var: f64) {
        self.x.baro_bias_m = b;
        self.p.reset_block(idx::BARO_BIAS..idx::BARO_BIAS + 1, var);
    }

    /// Rotate the attitude about the inertial vertical so that its yaw becomes `yaw_rad`
    /// (roll and pitch unchanged), with yaw variance `var`. Returns the yaw change.
    pub fn reset_yaw(&mut self, yaw_rad: f64, var: f64) -> f64 {
        self.resets += 1;
        let dyaw = math::wrap_pi(yaw_rad - math::yaw_of(&self.x.rotation()));
        self.x.attitude =
            math::quat_normalise(math::quat_mul(math::quat_about_z(dyaw), self.x.attitude));
        let r = self.x.rotation();
        self.p.reset_yaw(&r, var);
        dyaw
    }

    /// Reset the attitude to `q` (roll, pitch and yaw) with variance `var` per axis.
    pub fn reset_attitude(&mut self, q: math::Quat, var: f64) {
        self.resets += 1;
        self.x.attitude = math::quat_normalise(q);
        self.p.reset_block(idx::ATT..idx::ATT + 3, var);
    }

    /// State resets so far (position, height, velocity, yaw, attitude).
    pub fn resets(&self) -> u64 {
        self.resets
    }

    /// Replace the covariance (numerical recovery, initialisation).
    pub fn reset_covariance(&mut self, p: Covariance) {
        self.p = p;
    }
}
