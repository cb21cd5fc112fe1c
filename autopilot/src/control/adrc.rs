//! # ESO-based active disturbance rejection outer loop (paper 3.2.1, 3.2.2; ERRATA)
//!
//! Inputs: measured [`VehicleState`] (inertial position m, velocity m/s, Euler angles rad) and
//! a [`PositionSetpoint`]. Output: [`AttitudeSetpoint`] (collective thrust u1 N, φ_d, θ_d,
//! ψ_d rad). Frames: paper inertial (x fwd, y left, z up), R = Rz(ψ)Ry(θ)Rx(φ).
//!
//! One observer per inertial axis, each on ÿ = y3 + b·u, of the structure
//! [`AdrcConfig::eso_structure`] says:
//! - [`EsoStructure::Full`] (default, the paper): the third-order [`Eso`] fed the measured
//!   position; it reconstructs ẏ and y3. Right on an exact state (sensing `ideal`).
//! - [`EsoStructure::Reduced`]: the second-order [`ReducedEso`] fed the measured velocity;
//!   it estimates only y3. For a state estimate: the position noise is not differentiated
//!   twice (measured choice and numbers: `params/config.rs`, `ESO_MODE`).
//!
//! Bandwidth per axis ([`AdrcConfig::eso_bandwidth_rad_s`], [x, y, z]). Optionally a
//! first-order low-pass on the disturbance feed-forward ([`AdrcConfig::td_filter_hz`], 0 =
//! off): the law uses the filtered ŷ3, the telemetry ([`Adrc::total_disturbance`]) the
//! observer's own.
//!
//! The axes:
//! - z (3.2.1): b·u = u1/(m_Q + m_l); u1 = (u_z0 − ẑ3)(m_Q + m_l). In hover ẑ3 → −g.
//! - x (3.2.2): ẍ ≈ g·θ + x3. The ESO input is g·θ **measured** (ERRATA: the printed g·θ_d
//!   makes the loop diverge; [`XInput::DesiredPitch`] keeps it only for a test);
//!   θ_d = (u_x0 − x̂3)/g.
//! - y (same construction): positive roll tilts thrust toward −y (Rx(φ)[0,0,1] =
//!   [0, −sin φ, cos φ]), so ÿ ≈ −g·φ + y3, input −g·φ measured, φ_d = −(u_y0 − ŷ3)/g.
//! - Heading ψ ≠ 0: with R = Rz Ry Rx the small-angle horizontal thrust acceleration is
//!   a = g·[cψ θ + sψ φ, sψ θ − cψ φ] ([`horizontal_from_tilt`]); the ESO inputs use it and
//!   the commanded inertial accelerations are turned into (φ_d, θ_d) by its inverse
//!   ([`tilt_from_horizontal`]). At ψ = 0 this is exactly the paper's form.
//! - PD law (eq. after 45): u_0 = −k_p(y − y_d) − k_d(ẏ − ẏ_d) + ÿ_d with ẏ the **measured**
//!   velocity (the paper writes ż_1, a measured state), or ŷ2 if chosen in [`AdrcConfig`].
//!
//! Limits: tilt magnitude √(φ_d² + θ_d²) ≤ `tilt_limit_rad` (direction kept), thrust in
//! [0, `max_thrust_n`]. Non-finite inputs hold the last command; the output is always finite.
//!
//! Per tick: `step` (ESO correction with the measured positions or velocities, control law),
//! then, after the mixer, `commit` with the thrust actually applied (ESO prediction).

use serde::{Deserialize, Serialize};

use crate::estimation::eso::{Eso, EsoDiscretisation, EsoStructure};
use crate::estimation::eso_reduced::ReducedEso;
use crate::types::{AttitudeSetpoint, ConfigError, PositionSetpoint, VehicleState};

/// Horizontal small-angle thrust acceleration per unit g produced by roll φ and pitch θ at
/// heading ψ (inertial x, y): [cψ θ + sψ φ, sψ θ − cψ φ]. From R = Rz(ψ)Ry(θ)Rx(φ).
pub fn horizontal_from_tilt(roll: f64, pitch: f64, yaw: f64) -> [f64; 2] {
    horizontal_from_tilt_trig(roll, pitch, yaw.sin_cos())
}

#[inline]
fn horizontal_from_tilt_trig(roll: f64, pitch: f64, (s, c): (f64, f64)) -> [f64; 2] {
    [c * pitch + s * roll, s * pitch - c * roll]
}

/// Inverse of [`horizontal_from_tilt`]: (roll φ, pitch θ) giving the horizontal acceleration
/// per unit g `h` (inertial x, y) at heading ψ.
pub fn tilt_from_horizontal(h: [f64; 2], yaw: f64) -> (f64, f64) {
    tilt_from_horizontal_trig(h, yaw.sin_cos())
}

#[inline]
fn tilt_from_horizontal_trig(h: [f64; 2], (s, c): (f64, f64)) -> (f64, f64) {
    (s * h[0] - c * h[1], c * h[0] + s * h[1])
}

/// Scale (φ, θ) so that √(φ² + θ²) ≤ `limit`, keeping the direction.
pub fn limit_tilt(roll: f64, pitch: f64, limit: f64) -> (f64, f64) {
    let mag = roll.hypot(pitch);
    if mag > limit && mag > 0.0 {
        let k = limit / mag;
        (roll * k, pitch * k)
    } else {
        (roll, pitch)
    }
}

/// What the x and y ESOs take as their input.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum XInput {
    /// g times the measured pitch/roll (ERRATA). Default.
    #[default]
    MeasuredPitch,
    /// g times the commanded θ_d/φ_d, as printed in 3.2.2: diverges (kept for a test).
    DesiredPitch,
}

/// Which velocity the PD law uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum VelocitySource {
    /// The measured velocity of [`VehicleState`] (the paper's ż_1). Default.
    #[default]
    Measured,
    /// The ESO's ŷ2.
    Observer,
}

/// PD gains of the three axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AdrcGains {
    /// k_p per axis [x, y, z], 1/s². Default [2, 2, 2] (Table 5). Range [0, 1e3].
    pub kp: [f64; 3],
    /// k_d per axis [x, y, z], 1/s. Default [1, 1, 1] (Table 5). Range [0, 1e3].
    pub kd: [f64; 3],
}

impl Default for AdrcGains {
    fn default() -> Self {
        Self {
            kp: [2.0; 3],
            kd: [1.0; 3],
        }
    }
}

/// Configuration of the ADRC outer loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AdrcConfig {
    /// PD gains (Table 5).
    pub gains: AdrcGains,
    /// ESO bandwidth Ω per axis [x, y, z], rad/s (full: gains 3Ω, 3Ω², Ω³; reduced: 2Ω,
    /// Ω²). Default [1000; 3] (Table 3). Range [1e-3, 1e5].
    pub eso_bandwidth_rad_s: [f64; 3],
    /// ESO discretisation. Default [`EsoDiscretisation::Current`].
    pub eso_discretisation: EsoDiscretisation,
    /// Observer structure (all axes). Default [`EsoStructure::Full`] (the paper's).
    pub eso_structure: EsoStructure,
    /// Cut-off of a first-order low-pass on the disturbance feed-forward, Hz; 0 = off.
    /// Default 0. Range [0, 1e4].
    pub td_filter_hz: f64,
    /// m_Q + m_l, kg. Default 1.7 (Table 1). Range (0, 1e4].
    pub total_mass_kg: f64,
    /// g, m/s². Default 9.81. Range (0, 100].
    pub gravity_m_s2: f64,
    /// Outer-loop sample time T, s. Default 0.004 (250 Hz). Range [1e-5, 1].
    pub sample_time_s: f64,
    /// Largest tilt √(φ_d² + θ_d²), rad. Default 35° = 0.6109. Range (0, 1.5].
    pub tilt_limit_rad: f64,
    /// Largest collective thrust, N. Default 40 (≈ 2.4 × hover). Range (0, 1e5].
    pub max_thrust_n: f64,
    /// Input of the x/y ESOs. Default [`XInput::MeasuredPitch`].
    pub x_input: XInput,
    /// Velocity used by the PD law. Default [`VelocitySource::Measured`].
    pub velocity_source: VelocitySource,
}

impl Default for AdrcConfig {
    fn default() -> Self {
        Self {
            gains: AdrcGains::default(),
            eso_bandwidth_rad_s: [1000.0; 3],
            eso_discretisation: EsoDiscretisation::Current,
            eso_structure: EsoStructure::Full,
            td_filter_hz: 0.0,
            total_mass_kg: 1.7,
            gravity_m_s2: 9.81,
            sample_time_s: 0.004,
            tilt_limit_rad: 35f64.to_radians(),
            max_thrust_n: 40.0,
            x_input: XInput::MeasuredPitch,
            velocity_source: VelocitySource::Measured,
        }
    }
}

impl AdrcConfig {
    /// Check every field against its documented range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for i in 0..3 {
            ConfigError::check("gains.kp", self.gains.kp[i], 0.0, 1e3)?;
            ConfigError::check("gains.kd", self.gains.kd[i], 0.0, 1e3)?;
        }
        for w in self.eso_bandwidth_rad_s {
            ConfigError::check("eso_bandwidth_rad_s", w, 1e-3, 1e5)?;
        }
        ConfigError::check("td_filter_hz", self.td_filter_hz, 0.0, 1e4)?;
        ConfigError::check("total_mass_kg", self.total_mass_kg, 1e-6, 1e4)?;
        ConfigError::check("gravity_m_s2", self.gravity_m_s2, 1e-6, 100.0)?;
        ConfigError::check("sample_time_s", self.sample_time_s, 1e-5, 1.0)?;
        ConfigError::check("tilt_limit_rad", self.tilt_limit_rad, 1e-6, 1.5)?;
        ConfigError::check("max_thrust_n", self.max_thrust_n, 1e-6, 1e5)
    }
}

/// The ADRC outer loop: three ESOs and three PD laws.
#[derive(Debug, Clone)]
pub struct Adrc {
    cfg: AdrcConfig,
    /// Position-fed observers ([`EsoStructure::Full`]); run only when that is the structure.
    eso: [Eso; 3],
    /// Velocity-fed observers ([`EsoStructure::Reduced`]); run only when that is the structure.
    reduced: [ReducedEso; 3],
    /// Last finite measured position per axis (the reduced observer's ŷ1, and where a switch
    /// back to the full observer restarts).
    last_position: [f64; 3],
    /// Low-passed disturbance feed-forward per axis (equals ŷ3 when the filter is off).
    td_filtered: [f64; 3],
    /// Last command (held when an input is non-finite).
    last: AttitudeSetpoint,
    /// (ψ, (sin ψ, cos ψ)) of the last heading used: `step` and `commit` of one tick see
    /// the same measured ψ, so its sine and cosine are computed once.
    yaw_trig: (f64, (f64, f64)),
}

fn finite_state(s: &VehicleState) -> bool {
    s.position_m
        .iter()
        .chain(&s.velocity_m_s)
        .chain(&s.euler_rad)
        .all(|v| v.is_finite())
}

fn finite_setpoint(sp: &PositionSetpoint) -> bool {
    sp.position_m
        .iter()
        .chain(&sp.velocity_m_s)
        .chain(&sp.acceleration_m_s2)
        .all(|v| v.is_finite())
        && sp.yaw_rad.is_finite()
}

impl Adrc {
    /// Outer loop with `cfg`; invalid configurations fall back to [`AdrcConfig::default`]
    /// (call [`AdrcConfig::validate`] or [`Adrc::try_new`] to report them). Call
    /// [`Adrc::reset`] with the current state before the first `step`.
    pub fn new(cfg: &AdrcConfig) -> Self {
        let cfg = if cfg.validate().is_ok() {
            *cfg
        } else {
            AdrcConfig::default()
        };
        let w = cfg.eso_bandwidth_rad_s;
        let (t, m) = (cfg.sample_time_s, cfg.eso_discretisation);
        let mut adrc = Self {
            cfg,
            eso: w.map(|w| Eso::new(w, t, m)),
            reduced: w.map(|w| ReducedEso::new(w, t, m)),
            last_position: [0.0; 3],
            td_filtered: [0.0; 3],
            last: AttitudeSetpoint::default(),
            yaw_trig: (0.0, (0.0, 1.0)),
        };
        adrc.reset(&VehicleState::default());
        adrc
    }

    /// Like [`Adrc::new`] but rejects an invalid configuration.
    pub fn try_new(cfg: &AdrcConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self::new(cfg))
    }

    /// Live retuning: takes the new gains, limits and ESO settings, keeping the ESO states.
    /// A change of structure is bumpless: the new observers start from the old ones'
    /// velocity and disturbance estimates (and the last measured position).
    pub fn set_config(&mut self, cfg: &AdrcConfig) -> Result<(), ConfigError> {
        cfg.validate()?;
        if cfg.eso_structure != self.cfg.eso_structure {
            let est = self.eso_estimates();
            for ((full, reduced), [y, y_dot, d]) in
                self.eso.iter_mut().zip(&mut self.reduced).zip(est)
            {
                match cfg.eso_structure {
                    EsoStructure::Full => full.reset(y, y_dot, d),
                    EsoStructure::Reduced => reduced.reset(y_dot, d),
                }
            }
        }
        self.cfg = *cfg;
        for (i, e) in self.eso.iter_mut().enumerate() {
            e.set_bandwidth(cfg.eso_bandwidth_rad_s[i]);
            e.set_sample_time(cfg.sample_time_s);
            e.set_method(cfg.eso_discretisation);
        }
        for (i, e) in self.reduced.iter_mut().enumerate() {
            e.set_bandwidth(cfg.eso_bandwidth_rad_s[i]);
            e.set_sample_time(cfg.sample_time_s);
            e.set_method(cfg.eso_discretisation);
        }
        Ok(())
    }

    /// The configuration in use.
    pub fn config(&self) -> &AdrcConfig {
        &self.cfg
    }

    /// (sin ψ, cos ψ), reusing the last one for a bit-identical ψ.
    #[inline]
    fn yaw_sin_cos(&mut self, yaw: f64) -> (f64, f64) {
        if yaw.to_bits() != self.yaw_trig.0.to_bits() {
            self.yaw_trig = (yaw, yaw.sin_cos());
        }
        self.yaw_trig.1
    }

    /// Restart the observers at the measured position and velocity, with the hover
    /// disturbances (TD_x = TD_y = 0, TD_z = −g), and the held command at level hover.
    pub fn reset(&mut self, state: &VehicleState) {
        if !finite_state(state) {
            return;
        }
        let g = self.cfg.gravity_m_s2;
        for i in 0..3 {
            let d = if i == 2 { -g } else { 0.0 };
            self.eso[i].reset(state.position_m[i], state.velocity_m_s[i], d);
            self.reduced[i].reset(state.velocity_m_s[i], d);
            self.td_filtered[i] = d;
        }
        self.last_position = state.position_m;
        self.last = AttitudeSetpoint {
            thrust_n: (self.cfg.total_mass_kg * g).min(self.cfg.max_thrust_n),
            euler_rad: [0.0, 0.0, state.euler_rad[2]],
        };
    }

    /// One outer-loop tick: correct the ESOs with the measured position (full) or velocity
    /// (reduced), then compute u1, φ_d, θ_d (yaw_d = `sp.yaw_rad`).
    pub fn step(&mut self, state: &VehicleState, sp: &PositionSetpoint) -> AttitudeSetpoint {
        if !finite_state(state) || !finite_setpoint(sp) {
            return self.last;
        }
        let (g, m) = (self.cfg.gravity_m_s2, self.cfg.total_mass_kg);
        let mut u0 = [0.0; 3];
        let mut td = [0.0; 3];
        // First-order low-pass weight of the feed-forward filter (None = no filter, ŷ3 used
        // as is, bit for bit).
        let alpha = (self.cfg.td_filter_hz > 0.0).then(|| {
            -(-2.0 * std::f64::consts::PI * self.cfg.td_filter_hz * self.cfg.sample_time_s).exp_m1()
        });
        self.last_position = state.position_m;
        for i in 0..3 {
            let (v_hat, d_hat) = match self.cfg.eso_structure {
                EsoStructure::Full => {
                    let est = self.eso[i].update(state.position_m[i]);
                    (est[1], est[2])
                }
                EsoStructure::Reduced => {
                    let est = self.reduced[i].update(state.velocity_m_s[i]);
                    (est[0], est[1])
                }
            };
            let v = match self.cfg.velocity_source {
                VelocitySource::Measured => state.velocity_m_s[i],
                VelocitySource::Observer => v_hat,
            };
            u0[i] = -self.cfg.gains.kp[i] * (state.position_m[i] - sp.position_m[i])
                - self.cfg.gains.kd[i] * (v - sp.velocity_m_s[i])
                + sp.acceleration_m_s2[i];
            self.td_filtered[i] = match alpha {
                Some(a) => self.td_filtered[i] + a * (d_hat - self.td_filtered[i]),
                None => d_hat,
            };
            td[i] = self.td_filtered[i];
        }
        // 3.2.1: u1 = (u_z0 − ẑ3)(m_Q + m_l)
        let thrust = ((u0[2] - td[2]) * m).clamp(0.0, self.cfg.max_thrust_n);
        // 3.2.2 and its lateral twin, rotated into the heading frame.
        let h = [(u0[0] - td[0]) / g, (u0[1] - td[1]) / g];
        let yaw = self.yaw_sin_cos(state.euler_rad[2]);
        let (roll, pitch) = tilt_from_horizontal_trig(h, yaw);
        let (roll, pitch) = limit_tilt(roll, pitch, self.cfg.tilt_limit_rad);
        let out = AttitudeSetpoint {
            thrust_n: thrust,
            euler_rad: [roll, pitch, sp.yaw_rad],
        };
        if out.thrust_n.is_finite() && out.euler_rad.iter().all(|v| v.is_finite()) {
            self.last = out;
            out
        } else {
            // Cannot happen with finite inputs and valid config; recover rather than emit NaN.
            let held = self.last;
            self.reset(state);
            self.last = held;
            held
        }
    }

    /// Finish the tick: ESO prediction with the inputs actually applied (thrust after mixer
    /// saturation, N; measured roll/pitch from `state`, or the commanded ones with
    /// [`XInput::DesiredPitch`]).
    pub fn commit(&mut self, applied_thrust_n: f64, state: &VehicleState) {
        let (g, m) = (self.cfg.gravity_m_s2, self.cfg.total_mass_kg);
        let (roll, pitch) = match self.cfg.x_input {
            XInput::MeasuredPitch => (state.euler_rad[0], state.euler_rad[1]),
            XInput::DesiredPitch => (self.last.euler_rad[0], self.last.euler_rad[1]),
        };
        let yaw = self.yaw_sin_cos(state.euler_rad[2]);
        let h = horizontal_from_tilt_trig(roll, pitch, yaw);
        let thrust = if applied_thrust_n.is_finite() {
            applied_thrust_n
        } else {
            self.last.thrust_n
        };
        let b_u = [g * h[0], g * h[1], thrust / m];
        match self.cfg.eso_structure {
            EsoStructure::Full => {
                for (e, bu) in self.eso.iter_mut().zip(b_u) {
                    e.predict(bu);
                }
            }
            EsoStructure::Reduced => {
                for (e, bu) in self.reduced.iter_mut().zip(b_u) {
                    e.predict(bu);
                }
            }
        }
    }

    /// Total-disturbance estimates [TD_x, TD_y, TD_z], m/s² (TD_z → −g in hover), as the
    /// observer has them (before the optional feed-forward filter).
    pub fn total_disturbance(&self) -> [f64; 3] {
        self.eso_estimates().map(|e| e[2])
    }

    /// Observer estimates per axis [x, y, z] of [ŷ1, ŷ2, ŷ3] (output, rate, total
    /// disturbance). With the reduced structure ŷ1 is the last measured position.
    pub fn eso_estimates(&self) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| match self.cfg.eso_structure {
            EsoStructure::Full => self.eso[i].estimate(),
            EsoStructure::Reduced => {
                let [v, d] = self.reduced[i].estimate();
                [self.last_position[i], v, d]
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_maps_are_inverse_and_match_rotation_matrix() {
        for &(roll, pitch, yaw) in &[(0.01, 0.02, 0.0), (-0.02, 0.01, 1.0), (0.015, -0.03, -2.5)] {
            let h = horizontal_from_tilt(roll, pitch, yaw);
            let (r2, p2) = tilt_from_horizontal(h, yaw);
            assert!((r2 - roll).abs() < 1e-15 && (p2 - pitch).abs() < 1e-15);
            // exact thrust direction R[0,0,1] with R = Rz Ry Rx
            let (sr, cr) = f64::sin_cos(roll);
            let sp = pitch.sin();
            let (sy, cy) = f64::sin_cos(yaw);
            let exact = [cy * sp * cr + sy * sr, sy * sp * cr - cy * sr];
            for i in 0..2 {
                // small-angle error is second order in the tilt
                assert!((h[i] - exact[i]).abs() < 1e-3, "{h:?} {exact:?}");
            }
        }
    }

    fn hover_state(z: f64) -> VehicleState {
        VehicleState {
            position_m: [0.0, 0.0, z],
            ..VehicleState::default()
        }
    }

    #[test]
    fn hover_at_setpoint_commands_weight_and_level() {
        // Given a vehicle resting exactly at the setpoint
        let cfg = AdrcConfig::default();
        let mut adrc = Adrc::new(&cfg);
        let s = hover_state(10.0);
        adrc.reset(&s);
        let sp = PositionSetpoint {
            position_m: [0.0, 0.0, 10.0],
            yaw_rad: 0.3,
            ..PositionSetpoint::default()
        };
        // When it steps
        let out = adrc.step(&s, &sp);
        // Then it commands the weight, level attitude and the setpoint yaw
        assert!((out.thrust_n - 1.7 * 9.81).abs() < 1e-9);
        assert_eq!(out.euler_rad, [0.0, 0.0, 0.3]);
        assert_eq!(adrc.total_disturbance(), [0.0, 0.0, -9.81]);
    }

    #[test]
    fn position_errors_give_paper_signs_and_limits() {
        let mut adrc = Adrc::new(&AdrcConfig::default());
        let s = hover_state(10.0);
        adrc.reset(&s);
        // setpoint 1 m ahead (+x) and 1 m to the left (+y)
        let sp = PositionSetpoint {
            position_m: [1.0, 1.0, 10.0],
            ..PositionSetpoint::default()
        };
        let out = adrc.step(&s, &sp);
        // +x needs positive pitch; +y needs negative roll (roll > 0 accelerates to −y)
        let k = 2.0 / 9.81;
        assert!((out.euler_rad[1] - k).abs() < 1e-12);
        assert!((out.euler_rad[0] + k).abs() < 1e-12);
        // a huge error saturates tilt at the limit, thrust at [0, max]
        let far = PositionSetpoint {
            position_m: [100.0, -100.0, 1000.0],
            ..PositionSetpoint::default()
        };
        let out = adrc.step(&s, &far);
        let tilt = out.euler_rad[0].hypot(out.euler_rad[1]);
        assert!((tilt - 35f64.to_radians()).abs() < 1e-12);
        assert_eq!(out.thrust_n, 40.0);
    }

    #[test]
    fn heading_rotation_keeps_inertial_direction() {
        // At ψ = 90° (nose to +y), accelerating to +x needs a roll (φ > 0 → thrust to +x)
        let mut adrc = Adrc::new(&AdrcConfig::default());
        let mut s = hover_state(10.0);
        s.euler_rad[2] = std::f64::consts::FRAC_PI_2;
        adrc.reset(&s);
        let sp = PositionSetpoint {
            position_m: [1.0, 0.0, 10.0],
            yaw_rad: std::f64::consts::FRAC_PI_2,
            ..PositionSetpoint::default()
        };
        let out = adrc.step(&s, &sp);
        assert!(
            out.euler_rad[0] > 0.2 && out.euler_rad[1].abs() < 1e-12,
            "{out:?}"
        );
    }

    #[test]
    fn non_finite_input_holds_last_finite_command() {
        let mut adrc = Adrc::new(&AdrcConfig::default());
        let s = hover_state(10.0);
        adrc.reset(&s);
        let sp = PositionSetpoint {
            position_m: [0.0, 0.0, 10.0],
            ..PositionSetpoint::default()
        };
        let good = adrc.step(&s, &sp);
        adrc.commit(good.thrust_n, &s);
        let mut bad = s;
        bad.position_m[0] = f64::NAN;
        let out = adrc.step(&bad, &sp);
        assert_eq!(out, good);
        adrc.commit(f64::NAN, &bad);
        let out = adrc.step(&s, &sp);
        assert!(out.thrust_n.is_finite() && out.euler_rad.iter().all(|v| v.is_finite()));
        assert!(AdrcConfig {
            tilt_limit_rad: f64::NAN,
            ..AdrcConfig::default()
        }
        .validate()
        .is_err());
    }

    #[test]
    fn config_serde_round_trip_and_defaults() {
        let cfg = AdrcConfig {
            x_input: XInput::DesiredPitch,
            eso_discretisation: EsoDiscretisation::Tustin,
            ..AdrcConfig::default()
        };
        let json = serde_json::to_string(&cfg).expect("serialise");
        let back: AdrcConfig = serde_json::from_str(&json).expect("deserialise");
        assert_eq!(back, cfg);
        // missing fields take their documented defaults
        let partial: AdrcConfig =
            serde_json::from_str(r#"{"gains": {"kp": [3.0, 3.0, 3.0]}}"#).expect("partial");
        assert_eq!(partial.gains.kp, [3.0; 3]);
        assert_eq!(partial.gains.kd, [1.0; 3]);
        assert_eq!(partial.eso_bandwidth_rad_s, [1000.0; 3]);
        assert_eq!(partial.eso_structure, EsoStructure::Full);
        assert_eq!(partial.td_filter_hz, 0.0);
    }
}
