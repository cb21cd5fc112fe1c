//! # Free bodies: the vehicle and the payload while the cable is slack
//!
//! Inputs: [`BodyInput`] (thrust, body torques, inertial external forces) and the ground
//! contact flags [`Contacts`]. State [`FreeState`]: vehicle position/velocity (inertial, m,
//! m/s), Euler angles/rates (rad, rad/s, R = Rz(ψ)Ry(θ)Rx(φ)), payload position/velocity.
//! Outputs: the time derivative, and exact conversions to/from the taut 8-DOF coordinates.
//!
//! Equations: vehicle m_Q Ẍ_Q = R·[0, 0, u1] + F_Q − m_Q g e_z (eq. 15), attitude by Euler's
//! equations through [`full::euler_accel`] (ERRATA eq. 14); payload m_l Ẍ_l = F_l − m_l g e_z.
//! A body resting on the ground is held still (its derivative is zero): see [`super::hybrid`].

use super::full::{self, idx, CableFrame, FullState, SINGULAR_COS};
use super::{BodyInput, ModelError, PhysicalParams};
use crate::integrator::OdeState;

/// Which bodies rest on the ground (z = 0) and are held there.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Contacts {
    /// The vehicle rests on the ground: held level at z = 0 with zero velocity.
    pub vehicle_on_ground: bool,
    /// The payload rests on the ground: held at z = 0 with zero velocity (no sliding).
    pub payload_on_ground: bool,
}

/// State of the two separate bodies; also used for its derivative.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FreeState {
    /// Vehicle position X_Q, inertial, m.
    pub vehicle_position_m: [f64; 3],
    /// Vehicle velocity, inertial, m/s.
    pub vehicle_velocity_m_s: [f64; 3],
    /// Euler angles [φ, θ, ψ], rad.
    pub euler_rad: [f64; 3],
    /// Euler angle rates [φ̇, θ̇, ψ̇], rad/s.
    pub euler_rate_rad_s: [f64; 3],
    /// Payload position X_l, inertial, m.
    pub payload_position_m: [f64; 3],
    /// Payload velocity, inertial, m/s.
    pub payload_velocity_m_s: [f64; 3],
}

#[inline(always)]
fn axpy3(a: &[f64; 3], h: f64, d: &[f64; 3]) -> [f64; 3] {
    [a[0] + h * d[0], a[1] + h * d[1], a[2] + h * d[2]]
}

impl OdeState for FreeState {
    #[inline(always)]
    fn add_scaled(&self, h: f64, d: &Self) -> Self {
        Self {
            vehicle_position_m: axpy3(&self.vehicle_position_m, h, &d.vehicle_position_m),
            vehicle_velocity_m_s: axpy3(&self.vehicle_velocity_m_s, h, &d.vehicle_velocity_m_s),
            euler_rad: axpy3(&self.euler_rad, h, &d.euler_rad),
            euler_rate_rad_s: axpy3(&self.euler_rate_rad_s, h, &d.euler_rate_rad_s),
            payload_position_m: axpy3(&self.payload_position_m, h, &d.payload_position_m),
            payload_velocity_m_s: axpy3(&self.payload_velocity_m_s, h, &d.payload_velocity_m_s),
        }
    }
}

/// d/dt of the free bodies. A body on the ground has a zero derivative (held).
pub fn derivative(
    p: &PhysicalParams,
    s: &FreeState,
    u: &BodyInput,
    c: Contacts,
) -> Result<FreeState, ModelError> {
    let g = p.gravity_m_s2;
    let mut d = FreeState::default();
    if !c.vehicle_on_ground {
        let b3 = full::thrust_axis(&s.euler_rad);
        let inv_m = 1.0 / p.quad_mass_kg;
        let f = &u.force_vehicle_n;
        d.vehicle_position_m = s.vehicle_velocity_m_s;
        d.vehicle_velocity_m_s = [
            (u.thrust_n * b3[0] + f[0]) * inv_m,
            (u.thrust_n * b3[1] + f[1]) * inv_m,
            (u.thrust_n * b3[2] + f[2]) * inv_m - g,
        ];
        d.euler_rad = s.euler_rate_rad_s;
        d.euler_rate_rad_s =
            full::euler_accel(p, &s.euler_rad, &s.euler_rate_rad_s, &u.torque_body_nm)?;
    }
    if !c.payload_on_ground {
        let inv_m = 1.0 / p.payload_mass_kg;
        let f = &u.force_payload_n;
        d.payload_position_m = s.payload_velocity_m_s;
        d.payload_velocity_m_s = [f[0] * inv_m, f[1] * inv_m, f[2] * inv_m - g];
    }
    Ok(d)
}

/// Relative position r = X_l − X_Q and velocity ṙ.
pub fn relative(s: &FreeState) -> ([f64; 3], [f64; 3]) {
    let a = &s.payload_position_m;
    let b = &s.vehicle_position_m;
    let va = &s.payload_velocity_m_s;
    let vb = &s.vehicle_velocity_m_s;
    (
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]],
        [va[0] - vb[0], va[1] - vb[1], va[2] - vb[2]],
    )
}

/// Euclidean norm.
#[inline]
pub fn norm3(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[inline]
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Swing angles (θ_l, φ_l) of the direction vehicle → payload `r` (eq. 2 inverted):
/// θ_l = atan2(r_y, √(r_x² + r_z²)) ∈ [−90°, 90°], φ_l = atan2(−r_x, −r_z) ∈ (−180°, 180°].
/// Returns (0, 0) for a zero vector.
pub fn direction_angles(r: &[f64; 3]) -> (f64, f64) {
    if norm3(r) == 0.0 {
        return (0.0, 0.0);
    }
    let theta_l = r[1].atan2(r[0].hypot(r[2]));
    let phi_l = (-r[0]).atan2(-r[2]);
    (theta_l, phi_l)
}

/// Swing angles and their rates for a vehicle → payload offset `r` (length d > 0) moving at
/// `rd`: r = d·n(θ_l, φ_l) gives θ̇_l = e_θ·ṙ/d and φ̇_l = e_φ·ṙ/(d cos θ_l).
/// Zero offset or a singular direction gives zero rates.
pub fn swing_of(r: &[f64; 3], rd: &[f64; 3]) -> ([f64; 2], [f64; 2]) {
    let d = norm3(r);
    let (tl, pl) = direction_angles(r);
    if d < 1e-12 {
        return ([tl, pl], [0.0, 0.0]);
    }
    let cf = CableFrame::new(tl, pl);
    let ctl = tl.cos();
    let tld = dot(&cf.e_theta, rd) / d;
    let pld = if ctl.abs() < SINGULAR_COS {
        0.0
    } else {
        dot(&cf.e_phi, rd) / (d * ctl)
    };
    ([tl, pl], [tld, pld])
}

impl FreeState {
    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        [
            &self.vehicle_position_m,
            &self.vehicle_velocity_m_s,
            &self.euler_rad,
            &self.euler_rate_rad_s,
            &self.payload_position_m,
            &self.payload_velocity_m_s,
        ]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
    }

    /// The two bodies of a taut 8-DOF state (exact: eq. 2–4).
    pub fn from_full(p: &PhysicalParams, s: &FullState) -> Self {
        let tl = s.q[idx::THETA_L];
        let cf = CableFrame::new(tl, s.q[idx::PHI_L]);
        Self::from_full_cf(p, s, &cf, tl.cos())
    }

    /// [`FreeState::from_full`] with the sines and cosines of `s`'s angles already computed
    /// (`trig` = [`full::FullTrig::of`]`(s)`; bit-identical result).
    #[inline]
    pub fn from_full_trig(p: &PhysicalParams, s: &FullState, trig: &full::FullTrig) -> Self {
        Self::from_full_cf(p, s, &trig.cable_frame(), trig.swing_lat.1)
    }

    #[inline(always)]
    fn from_full_cf(p: &PhysicalParams, s: &FullState, cf: &CableFrame, ctl: f64) -> Self {
        Self {
            vehicle_position_m: [s.q[idx::X], s.q[idx::Y], s.q[idx::Z]],
            vehicle_velocity_m_s: [s.qd[idx::X], s.qd[idx::Y], s.qd[idx::Z]],
            euler_rad: [s.q[idx::ROLL], s.q[idx::PITCH], s.q[idx::YAW]],
            euler_rate_rad_s: [s.qd[idx::ROLL], s.qd[idx::PITCH], s.qd[idx::YAW]],
            payload_position_m: full::payload_position_cf(p, s, cf),
            payload_velocity_m_s: full::payload_velocity_cf(p, s, cf, ctl),
        }
    }

    /// The taut 8-DOF coordinates of the two bodies. Requires |X_l − X_Q| = l (the caller
    /// projects first); the swing rates are the tangential relative velocity over l, the
    /// radial relative velocity (zero after a snap) is dropped.
    pub fn to_full(&self, p: &PhysicalParams) -> Result<FullState, ModelError> {
        let (r, rd) = relative(self);
        let (tl, pl) = direction_angles(&r);
        let ctl = tl.cos();
        if ctl.abs() < SINGULAR_COS {
            return Err(ModelError::SwingSingular);
        }
        let cf = CableFrame::new(tl, pl);
        let l = p.cable_length_m;
        let x = &self.vehicle_position_m;
        let v = &self.vehicle_velocity_m_s;
        let e = &self.euler_rad;
        let ed = &self.euler_rate_rad_s;
        Ok(FullState {
            q: [x[0], x[1], x[2], tl, pl, e[0], e[1], e[2]],
            qd: [
                v[0],
                v[1],
                v[2],
                dot(&cf.e_theta, &rd) / l,
                dot(&cf.e_phi, &rd) / (l * ctl),
                ed[0],
                ed[1],
                ed[2],
            ],
        })
    }

    /// Total linear momentum m_Q Ẋ_Q + m_l Ẋ_l, kg·m/s.
    pub fn linear_momentum(&self, p: &PhysicalParams) -> [f64; 3] {
        let a = &self.vehicle_velocity_m_s;
        let b = &self.payload_velocity_m_s;
        let (mq, ml) = (p.quad_mass_kg, p.payload_mass_kg);
        [
            mq * a[0] + ml * b[0],
            mq * a[1] + ml * b[1],
            mq * a[2] + ml * b[2],
        ]
    }

    /// Total mechanical energy (translational + rotational kinetic + potential), J.
    pub fn total_energy(&self, p: &PhysicalParams) -> f64 {
        let vq = &self.vehicle_velocity_m_s;
        let vl = &self.payload_velocity_m_s;
        let w = full::body_rates(&self.euler_rad, &self.euler_rate_rad_s);
        let i = &p.inertia_kg_m2;
        0.5 * p.quad_mass_kg * dot(vq, vq)
            + 0.5 * p.payload_mass_kg * dot(vl, vl)
            + 0.5 * (i[0] * w[0] * w[0] + i[1] * w[1] * w[1] + i[2] * w[2] * w[2])
            + p.gravity_m_s2
                * (p.quad_mass_kg * self.vehicle_position_m[2]
                    + p.payload_mass_kg * self.payload_position_m[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_to_free_and_back_is_exact() {
        // Given a taut state with a 3-D swing
        let p = PhysicalParams::default();
        let s = FullState {
            q: [1.0, -2.0, 6.0, 0.4, -2.5, 0.1, -0.2, 0.3],
            qd: [0.3, 0.1, -0.4, 0.9, -1.2, 0.2, 0.1, -0.3],
        };
        // When converted to free bodies and back
        let back = FreeState::from_full(&p, &s).to_full(&p).unwrap();
        // Then every coordinate is recovered to round-off
        for i in 0..8 {
            assert!((back.q[i] - s.q[i]).abs() < 1e-13, "q[{i}]");
            assert!((back.qd[i] - s.qd[i]).abs() < 1e-13, "qd[{i}]");
        }
        // and the energies agree
        let e1 = full::total_energy(&p, &s);
        let e2 = FreeState::from_full(&p, &s).total_energy(&p);
        assert!((e1 - e2).abs() < 1e-12);
    }
}
