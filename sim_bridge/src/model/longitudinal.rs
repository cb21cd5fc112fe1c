//! # The longitudinal (x–z plane) model
//!
//! States q = [x_Q, z_Q, φ_l, θ] (m, rad) and their rates; the invariant manifold
//! y_Q = θ_l = φ = ψ = 0 of the full model (ERRATA "Closed form of the longitudinal model",
//! paper eqs. 21–25 corrected). Inputs from [`BodyInput`]: thrust u1, pitch torque τ_y
//! (`torque_body_nm[1]`), and the x and z components of the external forces (the y
//! components and τ_x, τ_z are ignored: they would leave the plane).
//!
//! Without external forces the equations are exactly the ERRATA closed form:
//! - ẍ_Q = [u1 sin θ + (m_l/m_Q) u1 sin(θ − φ_l) cos φ_l − m_l l φ̇_l² sin φ_l] / (m_Q + m_l)
//! - z̈_Q = [u1 cos θ − (m_l/m_Q) u1 sin(θ − φ_l) sin φ_l − m_l l φ̇_l² cos φ_l] / (m_Q + m_l) − g
//! - φ̈_l = −u1 sin(φ_l − θ) / (m_Q l)
//! - θ̈ = τ_y / I_yy
//!
//! External forces add their constraint-consistent terms (same Schur-complement elimination
//! as [`super::full`]): with n = [−sin φ_l, −cos φ_l] (vehicle → payload),
//! e = [−cos φ_l, sin φ_l], T_ext = μ(n·F_l/m_l − n·F_Q/m_Q): Ẍ_Q += (F_Q + T_ext n)/m_Q,
//! φ̈_l += (e·F_l/m_l − e·F_Q/m_Q)/l. Frames: x fwd, z up, gravity −z; φ_l > 0 puts the
//! payload at −x of the vehicle.

use super::full::{idx, FullState};
use super::{BodyInput, PhysicalParams};
use crate::integrator::OdeState;

/// Index of each coordinate in [`LongitudinalState::q`].
pub mod lidx {
    /// x_Q, m.
    pub const X: usize = 0;
    /// z_Q (up), m.
    pub const Z: usize = 1;
    /// φ_l, rad.
    pub const PHI_L: usize = 2;
    /// θ (pitch), rad.
    pub const PITCH: usize = 3;
}

/// State of the longitudinal model; also used for its derivative.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LongitudinalState {
    /// q = [x_Q, z_Q, φ_l, θ]; for a derivative: q̇.
    pub q: [f64; 4],
    /// q̇ = [ẋ_Q, ż_Q, φ̇_l, θ̇]; for a derivative: q̈.
    pub qd: [f64; 4],
}

impl LongitudinalState {
    /// From the 8-vector [x_Q, z_Q, φ_l, θ, ẋ_Q, ż_Q, φ̇_l, θ̇] (reference `state_order`).
    pub fn from_array(a: &[f64; 8]) -> Self {
        Self {
            q: [a[0], a[1], a[2], a[3]],
            qd: [a[4], a[5], a[6], a[7]],
        }
    }

    /// The 8-vector [q, q̇].
    pub fn to_array(&self) -> [f64; 8] {
        let (q, d) = (self.q, self.qd);
        [q[0], q[1], q[2], q[3], d[0], d[1], d[2], d[3]]
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|v| v.is_finite())
    }

    /// Embeds the state in the full model (y_Q = θ_l = φ = ψ = 0 and their rates 0). Exact.
    pub fn to_full(&self) -> FullState {
        let mut f = FullState::default();
        f.q[idx::X] = self.q[lidx::X];
        f.q[idx::Z] = self.q[lidx::Z];
        f.q[idx::PHI_L] = self.q[lidx::PHI_L];
        f.q[idx::PITCH] = self.q[lidx::PITCH];
        f.qd[idx::X] = self.qd[lidx::X];
        f.qd[idx::Z] = self.qd[lidx::Z];
        f.qd[idx::PHI_L] = self.qd[lidx::PHI_L];
        f.qd[idx::PITCH] = self.qd[lidx::PITCH];
        f
    }

    /// Restricts a full state to the plane (drops y_Q, θ_l, φ, ψ and their rates).
    pub fn from_full(f: &FullState) -> Self {
        Self {
            q: [f.q[idx::X], f.q[idx::Z], f.q[idx::PHI_L], f.q[idx::PITCH]],
            qd: [
                f.qd[idx::X],
                f.qd[idx::Z],
                f.qd[idx::PHI_L],
                f.qd[idx::PITCH],
            ],
        }
    }
}

impl OdeState for LongitudinalState {
    #[inline(always)]
    fn add_scaled(&self, h: f64, d: &Self) -> Self {
        let mut out = *self;
        for i in 0..4 {
            out.q[i] += h * d.q[i];
            out.qd[i] += h * d.qd[i];
        }
        out
    }
}

/// Derivative and cable tension of one evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LongitudinalEval {
    /// d/dt of the state.
    pub derivative: LongitudinalState,
    /// Cable tension, N.
    pub tension_n: f64,
    /// Payload acceleration [ẍ_l, z̈_l], m/s².
    pub payload_acceleration_m_s2: [f64; 2],
}

/// Evaluates the longitudinal equations of motion (never singular).
#[inline]
pub fn evaluate(p: &PhysicalParams, s: &LongitudinalState, u: &BodyInput) -> LongitudinalEval {
    let mq = p.quad_mass_kg;
    let ml = p.payload_mass_kg;
    let l = p.cable_length_m;
    let g = p.gravity_m_s2;
    let m = mq + ml;
    let mu = mq * ml / m;
    let phl = s.q[lidx::PHI_L];
    let th = s.q[lidx::PITCH];
    let phld = s.qd[lidx::PHI_L];
    let (spl, cpl) = phl.sin_cos();
    let (sth, cth) = th.sin_cos();
    let u1 = u.thrust_n;
    // sin(θ − φ_l) and cos(θ − φ_l) from the shared sines/cosines.
    let s_tp = sth * cpl - cth * spl;
    let c_tp = cth * cpl + sth * spl;
    let ratio = ml / mq;

    // ERRATA closed form.
    let mut xdd = (u1 * sth + ratio * u1 * s_tp * cpl - ml * l * phld * phld * spl) / m;
    let mut zdd = (u1 * cth - ratio * u1 * s_tp * spl - ml * l * phld * phld * cpl) / m - g;
    let mut phldd = u1 * s_tp / (mq * l); // = −u1 sin(φ_l − θ)/(m_Q l)
    let thdd = u.torque_body_nm[1] / p.inertia_kg_m2[1];
    let mut tension = mu * (u1 * c_tp / mq + l * phld * phld);

    // External in-plane forces (zero in the paper's model).
    let fq = [u.force_vehicle_n[0], u.force_vehicle_n[2]];
    let fl = [u.force_payload_n[0], u.force_payload_n[2]];
    if fq != [0.0, 0.0] || fl != [0.0, 0.0] {
        let n = [-spl, -cpl];
        let e = [-cpl, spl];
        let t_ext = mu * ((n[0] * fl[0] + n[1] * fl[1]) / ml - (n[0] * fq[0] + n[1] * fq[1]) / mq);
        xdd += (fq[0] + t_ext * n[0]) / mq;
        zdd += (fq[1] + t_ext * n[1]) / mq;
        phldd += ((e[0] * fl[0] + e[1] * fl[1]) / ml - (e[0] * fq[0] + e[1] * fq[1]) / mq) / l;
        tension += t_ext;
    }

    // r = l·[−sin φ_l, −cos φ_l] ⇒ r̈ = l·[sin φ_l φ̇_l² − cos φ_l φ̈_l, cos φ_l φ̇_l² + sin φ_l φ̈_l].
    let w2 = phld * phld;
    LongitudinalEval {
        derivative: LongitudinalState {
            q: s.qd,
            qd: [xdd, zdd, phldd, thdd],
        },
        tension_n: tension,
        payload_acceleration_m_s2: [
            xdd + l * (spl * w2 - cpl * phldd),
            zdd + l * (cpl * w2 + spl * phldd),
        ],
    }
}

/// d/dt [q, q̇] of the longitudinal model.
#[inline]
pub fn derivative(p: &PhysicalParams, s: &LongitudinalState, u: &BodyInput) -> LongitudinalState {
    evaluate(p, s, u).derivative
}

/// Cable tension, N.
pub fn tension(p: &PhysicalParams, s: &LongitudinalState, u: &BodyInput) -> f64 {
    evaluate(p, s, u).tension_n
}

/// Payload position [x_l, z_l] (eq. 2 with θ_l = 0), m.
pub fn payload_position(p: &PhysicalParams, s: &LongitudinalState) -> [f64; 2] {
    let (spl, cpl) = s.q[lidx::PHI_L].sin_cos();
    let l = p.cable_length_m;
    [s.q[lidx::X] - l * spl, s.q[lidx::Z] - l * cpl]
}

/// Payload velocity [ẋ_l, ż_l], m/s.
pub fn payload_velocity(p: &PhysicalParams, s: &LongitudinalState) -> [f64; 2] {
    let (spl, cpl) = s.q[lidx::PHI_L].sin_cos();
    let a = p.cable_length_m * s.qd[lidx::PHI_L];
    [s.qd[lidx::X] - a * cpl, s.qd[lidx::Z] + a * spl]
}

/// Kinetic and potential energy (T, V), J.
pub fn energy(p: &PhysicalParams, s: &LongitudinalState) -> (f64, f64) {
    let vl = payload_velocity(p, s);
    let xl = payload_position(p, s);
    let (vx, vz) = (s.qd[lidx::X], s.qd[lidx::Z]);
    let thd = s.qd[lidx::PITCH];
    let t = 0.5 * p.quad_mass_kg * (vx * vx + vz * vz)
        + 0.5 * p.payload_mass_kg * (vl[0] * vl[0] + vl[1] * vl[1])
        + 0.5 * p.inertia_kg_m2[1] * thd * thd;
    let v = p.gravity_m_s2 * (p.quad_mass_kg * s.q[lidx::Z] + p.payload_mass_kg * xl[1]);
    (t, v)
}

/// Total mechanical energy, J.
pub fn total_energy(p: &PhysicalParams, s: &LongitudinalState) -> f64 {
    let (t, v) = energy(p, s);
    t + v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::full;

    #[test]
    fn agrees_with_full_model_in_plane_with_external_forces() {
        // Given an in-plane state and in-plane inputs including wind on both bodies
        let p = PhysicalParams::default();
        let s = LongitudinalState {
            q: [1.0, 4.0, 0.6, -0.3],
            qd: [0.4, -0.2, 1.3, 0.8],
        };
        let u = BodyInput {
            thrust_n: 19.0,
            torque_body_nm: [0.0, 0.05, 0.0],
            force_vehicle_n: [0.7, 0.0, -0.3],
            force_payload_n: [-0.4, 0.0, 0.2],
        };
        // When both models are evaluated
        let lon = evaluate(&p, &s, &u);
        let fe = full::evaluate(&p, &s.to_full(), &u).unwrap();
        // Then derivatives and tensions agree to round-off
        let back = LongitudinalState::from_full(&fe.derivative);
        for (a, b) in lon.derivative.to_array().iter().zip(back.to_array().iter()) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        assert!((lon.tension_n - fe.tension_n).abs() < 1e-12);
    }
}
