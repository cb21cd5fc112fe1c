//! # The 8-DOF taut-cable model (quadcopter rigid body + point-mass payload)
//!
//! Generalised coordinates (paper §2): q = [x_Q, y_Q, z_Q, θ_l, φ_l, φ, θ, ψ], m and rad;
//! state = (q, q̇). Inputs: [`BodyInput`] (collective thrust u1 along body +z, body-frame
//! torques, inertial external forces on vehicle and payload). Frames: inertial x fwd, y left,
//! z up, gravity along −z; R = Rz(ψ)·Ry(θ)·Rx(φ) body → inertial (ERRATA eq. 15).
//!
//! Equations: the Lagrangian of eqs. 1–13 with the ERRATA corrections (M = blkdiag, eq. 12's
//! rotational block J2ᵀ I J2, body torques through J2ᵀ, thrust R·[0, 0, u1], eq. 15). The
//! payload force enters through J1ᵀ (eq. 3–4).
//!
//! ## How the equations are solved (closed form, no matrices)
//! The translation + swing block is [[(m_Q+m_l) I3, m_l J12], [m_l J12ᵀ, m_l J12ᵀJ12]] with
//! J12ᵀJ12 = diag(l², l² cos²θ_l) (eq. 6): its columns are orthogonal. Eliminating Ẍ_Q
//! (Schur complement) is the same as writing the two Newton equations with the cable tension
//! T as the constraint force, which gives T in closed form (μ = m_Q m_l/(m_Q+m_l)):
//!
//! T = μ·[n·F_l/m_l − n·F_Q/m_Q + l(θ̇_l² + cos²θ_l φ̇_l²)],
//!
//! with n the unit vector vehicle → payload (eq. 2), F_Q = R·[0, 0, u1] + external vehicle
//! force, F_l the external payload force. Then Ẍ_Q = (F_Q + T n)/m_Q − g e_z, and the swing
//! accelerations are the projections of the relative acceleration r̈ = Ẍ_l − Ẍ_Q on the
//! (orthogonal) columns of J12: e_θ·r̈ = l(θ̈_l + sinθ_l cosθ_l φ̇_l²) and
//! e_φ·r̈ = l(cosθ_l φ̈_l − 2 sinθ_l θ̇_l φ̇_l). This equals the Lagrangian's solution
//! (checked against the reference vectors to ~1e-14) and gives the tension for free.
//!
//! The rotation block decouples (suspension point at the centre of mass, ERRATA eq. 10): with
//! ω = J2·η̇ (eq. 7–8), I ω̇ + ω × I ω = τ (ERRATA eq. 14) and η̈ = J2⁻¹(ω̇ − J̇2 η̇).
//!
//! Cost: one evaluation needs five `sin_cos` ([`FullTrig`]); callers that already have them
//! pass them in ([`evaluate_with_trig`]), and [`rk4_step_shared_trig`] derives the RK4
//! stages' from the step start's by angle addition (equal up to round-off).
//!
//! Singularities: θ = ±90° (J2 singular, gimbal lock) and θ_l = ±90° (cable horizontal
//! along y: φ_l undefined) return a [`ModelError`] instead of non-finite numbers.

use super::{BodyInput, ModelError, PhysicalParams};
use crate::integrator::OdeState;

/// |cos| below which the Euler-angle or swing-angle kinematics count as singular.
pub const SINGULAR_COS: f64 = 1e-6;

/// Index of each generalised coordinate in [`FullState::q`] (and of its rate in `qd`).
pub mod idx {
    /// Vehicle x position, m.
    pub const X: usize = 0;
    /// Vehicle y position, m.
    pub const Y: usize = 1;
    /// Vehicle z position (up), m.
    pub const Z: usize = 2;
    /// Lateral swing angle θ_l, rad (eq. 2).
    pub const THETA_L: usize = 3;
    /// Longitudinal swing angle φ_l, rad (eq. 2; φ_l > 0 puts the payload at −x).
    pub const PHI_L: usize = 4;
    /// Roll φ, rad.
    pub const ROLL: usize = 5;
    /// Pitch θ, rad.
    pub const PITCH: usize = 6;
    /// Yaw ψ, rad.
    pub const YAW: usize = 7;
}

/// State (q, q̇) of the 8-DOF model. Also used for its time derivative (q̇, q̈).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FullState {
    /// q = [x_Q, y_Q, z_Q, θ_l, φ_l, φ, θ, ψ] (m, rad); for a derivative: q̇.
    pub q: [f64; 8],
    /// q̇ (m/s, rad/s); for a derivative: q̈.
    pub qd: [f64; 8],
}

impl FullState {
    /// Builds a state from the 16-vector [q, q̇] (the reference files' `state_order`).
    pub fn from_array(a: &[f64; 16]) -> Self {
        let mut s = Self::default();
        s.q.copy_from_slice(&a[..8]);
        s.qd.copy_from_slice(&a[8..]);
        s
    }

    /// The 16-vector [q, q̇].
    pub fn to_array(&self) -> [f64; 16] {
        let mut a = [0.0; 16];
        a[..8].copy_from_slice(&self.q);
        a[8..].copy_from_slice(&self.qd);
        a
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|v| v.is_finite())
    }
}

impl OdeState for FullState {
    #[inline(always)]
    fn add_scaled(&self, h: f64, d: &Self) -> Self {
        let mut out = *self;
        for i in 0..8 {
            out.q[i] += h * d.q[i];
            out.qd[i] += h * d.qd[i];
        }
        out
    }
}

/// Everything one evaluation of the equations of motion yields.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FullEval {
    /// d/dt of the state: (q̇, q̈).
    pub derivative: FullState,
    /// Cable tension T, N (negative means the taut model no longer holds: cable goes slack).
    pub tension_n: f64,
    /// Payload acceleration, inertial, m/s².
    pub payload_acceleration_m_s2: [f64; 3],
}

/// Unit vectors of the cable geometry at swing angles (θ_l, φ_l), eq. 2 and eq. 6:
/// `n` vehicle → payload, `e_theta` = ∂n/∂θ_l, `e_phi` = (∂n/∂φ_l)/cos θ_l.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableFrame {
    /// Unit vector from the vehicle to the payload.
    pub n: [f64; 3],
    /// Unit tangent along increasing θ_l.
    pub e_theta: [f64; 3],
    /// Unit tangent along increasing φ_l.
    pub e_phi: [f64; 3],
}

impl CableFrame {
    /// The frame at swing angles θ_l, φ_l (rad).
    #[inline(always)]
    pub fn new(theta_l: f64, phi_l: f64) -> Self {
        let (stl, ctl) = theta_l.sin_cos();
        let (spl, cpl) = phi_l.sin_cos();
        Self::from_trig(stl, ctl, spl, cpl)
    }

    #[inline(always)]
    fn from_trig(stl: f64, ctl: f64, spl: f64, cpl: f64) -> Self {
        Self {
            n: [-ctl * spl, stl, -ctl * cpl],
            e_theta: [stl * spl, ctl, stl * cpl],
            e_phi: [-cpl, 0.0, spl],
        }
    }
}

#[inline(always)]
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Third column of R = Rz(ψ)·Ry(θ)·Rx(φ): the thrust direction in the inertial frame (eq. 15).
#[inline(always)]
pub fn thrust_axis(euler: &[f64; 3]) -> [f64; 3] {
    let (sph, cph) = euler[0].sin_cos();
    let (sth, cth) = euler[1].sin_cos();
    let (sps, cps) = euler[2].sin_cos();
    [
        cps * sth * cph + sps * sph,
        sps * sth * cph - cps * sph,
        cth * cph,
    ]
}

/// Body rates ω = J2(φ, θ)·η̇ (eq. 7–8), rad/s.
#[inline(always)]
pub fn body_rates(euler: &[f64; 3], euler_rate: &[f64; 3]) -> [f64; 3] {
    body_rates_trig(euler[0].sin_cos(), euler[1].sin_cos(), euler_rate)
}

/// [`body_rates`] from (sin φ, cos φ) and (sin θ, cos θ) already computed (bit-identical).
#[inline(always)]
pub fn body_rates_trig(
    (sph, cph): (f64, f64),
    (sth, cth): (f64, f64),
    euler_rate: &[f64; 3],
) -> [f64; 3] {
    let [phd, thd, psd] = *euler_rate;
    [
        phd - sth * psd,
        cph * thd + cth * sph * psd,
        -sph * thd + cth * cph * psd,
    ]
}

/// Euler-angle accelerations η̈ from Euler's equations I ω̇ + ω × I ω = τ (ERRATA eq. 14)
/// and η̈ = J2⁻¹(ω̇ − J̇2 η̇), given the sines/cosines of roll and pitch.
#[inline(always)]
fn euler_accel_trig(
    inertia: &[f64; 3],
    (sph, cph): (f64, f64),
    (sth, cth): (f64, f64),
    euler_rate: &[f64; 3],
    torque: &[f64; 3],
) -> Result<[f64; 3], ModelError> {
    if cth.abs() < SINGULAR_COS {
        return Err(ModelError::GimbalLock);
    }
    let [phd, thd, psd] = *euler_rate;
    let [ixx, iyy, izz] = *inertia;
    // eq. 7
    let wx = phd - sth * psd;
    let wy = cph * thd + cth * sph * psd;
    let wz = -sph * thd + cth * cph * psd;
    // Euler's equations with diagonal inertia.
    let wdx = (torque[0] - (izz - iyy) * wy * wz) / ixx;
    let wdy = (torque[1] - (ixx - izz) * wz * wx) / iyy;
    let wdz = (torque[2] - (iyy - ixx) * wx * wy) / izz;
    // J̇2·η̇ (time derivative of eq. 8 applied to η̇).
    let c0 = -cth * thd * psd;
    let c1 = -sph * phd * thd - sth * sph * thd * psd + cth * cph * phd * psd;
    let c2 = -cph * phd * thd - sth * cph * thd * psd - cth * sph * phd * psd;
    let b0 = wdx - c0;
    let b1 = wdy - c1;
    let b2 = wdz - c2;
    // J2⁻¹ = [[1, sφ tθ, cφ tθ], [0, cφ, −sφ], [0, sφ/cθ, cφ/cθ]].
    let inv_c = 1.0 / cth;
    let tth = sth * inv_c;
    Ok([
        b0 + (sph * b1 + cph * b2) * tth,
        cph * b1 - sph * b2,
        (sph * b1 + cph * b2) * inv_c,
    ])
}

/// Euler-angle accelerations of the free rigid body (shared by the taut and slack models).
#[inline]
pub fn euler_accel(
    p: &PhysicalParams,
    euler: &[f64; 3],
    euler_rate: &[f64; 3],
    torque: &[f64; 3],
) -> Result<[f64; 3], ModelError> {
    euler_accel_trig(
        &p.inertia_kg_m2,
        euler[0].sin_cos(),
        euler[1].sin_cos(),
        euler_rate,
        torque,
    )
}

/// Sines and cosines of the five angles of a [`FullState`] (θ_l, φ_l, φ, θ, ψ): what one
/// evaluation of the equations needs. Computing them once per state and sharing them
/// between the equations of motion, the payload kinematics and the body rates gives
/// bit-identical results to recomputing them (same `sin_cos` of the same value).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FullTrig {
    /// (sin θ_l, cos θ_l).
    pub swing_lat: (f64, f64),
    /// (sin φ_l, cos φ_l).
    pub swing_lon: (f64, f64),
    /// (sin φ, cos φ), roll.
    pub roll: (f64, f64),
    /// (sin θ, cos θ), pitch.
    pub pitch: (f64, f64),
    /// (sin ψ, cos ψ), yaw.
    pub yaw: (f64, f64),
}

impl FullTrig {
    /// The sines and cosines of the angles of `s`.
    #[inline(always)]
    pub fn of(s: &FullState) -> Self {
        Self {
            swing_lat: s.q[idx::THETA_L].sin_cos(),
            swing_lon: s.q[idx::PHI_L].sin_cos(),
            roll: s.q[idx::ROLL].sin_cos(),
            pitch: s.q[idx::PITCH].sin_cos(),
            yaw: s.q[idx::YAW].sin_cos(),
        }
    }

    /// The sines and cosines at the angles of `to`, given `self` = those at the angles of
    /// `from`: by the angle-addition formulas with a Taylor series of the (small) increment
    /// Δ = to − from, which costs a few multiplications instead of a libm `sin_cos`. Used
    /// for the RK4 stages, whose angles differ from the step start by h·q̇. The result is
    /// within ~2 ulp of `FullTrig::of(to)` (round-off, not bit-identical); an increment
    /// larger than [`SHIFT_MAX_RAD`] falls back to `sin_cos`. `self` should be exact (from
    /// [`FullTrig::of`]), so that the error does not accumulate.
    #[inline(always)]
    pub fn shifted(&self, from: &FullState, to: &FullState) -> Self {
        let sh = |(s0, c0): (f64, f64), i: usize| shift_sin_cos(s0, c0, from.q[i], to.q[i]);
        Self {
            swing_lat: sh(self.swing_lat, idx::THETA_L),
            swing_lon: sh(self.swing_lon, idx::PHI_L),
            roll: sh(self.roll, idx::ROLL),
            pitch: sh(self.pitch, idx::PITCH),
            yaw: sh(self.yaw, idx::YAW),
        }
    }

    /// The cable frame (eq. 2, eq. 6) at these swing angles.
    #[inline(always)]
    pub fn cable_frame(&self) -> CableFrame {
        let (stl, ctl) = self.swing_lat;
        let (spl, cpl) = self.swing_lon;
        CableFrame::from_trig(stl, ctl, spl, cpl)
    }
}

/// Largest angle increment, rad, for which [`FullTrig::shifted`] uses the angle-addition
/// formulas (the Taylor series below is then exact to < 1e-19).
pub const SHIFT_MAX_RAD: f64 = 0.0625;

/// (sin b, cos b) from (sin a, cos a) = (`s0`, `c0`) for nearby angles a, b (rad).
#[inline(always)]
fn shift_sin_cos(s0: f64, c0: f64, a: f64, b: f64) -> (f64, f64) {
    let d = b - a;
    if d == 0.0 {
        return (s0, c0);
    }
    if d.abs() > SHIFT_MAX_RAD || d.is_nan() {
        return b.sin_cos();
    }
    // sin d and cos d − 1 by Taylor series to d⁹ and d⁸: for |d| ≤ 1/16 the first omitted
    // terms are below 2e-20 relative.
    let d2 = d * d;
    let sd = d + d * d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0 + d2 / 362880.0)));
    let cm = d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0 + d2 / 40320.0)));
    // sin(a + d) = sin a + (sin a·(cos d − 1) + cos a·sin d), and likewise for cos: the
    // small correction is added last to keep the rounding error at ~1 ulp.
    (s0 + (s0 * cm + c0 * sd), c0 + (c0 * cm - s0 * sd))
}

/// One RK4 step of the 8-DOF model of `dt` s from `s`, input `u` held, given the first
/// stage `k1` = [`derivative`]`(s)` (which the caller has anyway) and a nearby state with its
/// exact trig, `base` = (b, [`FullTrig::of`]`(b)`) (b = s is fine). The three later stages
/// get their sines and cosines from `base` by [`FullTrig::shifted`]; otherwise this is
/// [`crate::integrator::rk4_step`] with [`derivative`], equal to it up to round-off.
#[inline]
pub fn rk4_step_shared_trig(
    p: &PhysicalParams,
    s: &FullState,
    k1: &FullState,
    base: (&FullState, &FullTrig),
    dt: f64,
    u: &BodyInput,
) -> Result<FullState, ModelError> {
    let (b, tb) = base;
    // Inlined into one body so the parameter-only reciprocals are computed once per step.
    crate::integrator::rk4_step_with_k1(
        s,
        dt,
        k1,
        #[inline(always)]
        |x| evaluate_with_trig(p, x, &tb.shifted(b, x), u).map(|e| e.derivative),
    )
}

/// Evaluates the equations of motion: derivative, cable tension and payload acceleration.
#[inline]
pub fn evaluate(p: &PhysicalParams, s: &FullState, u: &BodyInput) -> Result<FullEval, ModelError> {
    evaluate_with_trig(p, s, &FullTrig::of(s), u)
}

/// [`evaluate`] with the sines and cosines of `s`'s angles already computed
/// (`trig` must be [`FullTrig::of`]`(s)`; the result is then bit-identical).
#[inline(always)]
pub fn evaluate_with_trig(
    p: &PhysicalParams,
    s: &FullState,
    trig: &FullTrig,
    u: &BodyInput,
) -> Result<FullEval, ModelError> {
    let [_, _, _, tld, pld, phd, thd, psd] = s.qd;
    let (stl, ctl) = trig.swing_lat;
    if ctl.abs() < SINGULAR_COS {
        return Err(ModelError::SwingSingular);
    }
    let (spl, cpl) = trig.swing_lon;
    let (sph, cph) = trig.roll;
    let (sth, cth) = trig.pitch;
    let (sps, cps) = trig.yaw;

    let mq = p.quad_mass_kg;
    let ml = p.payload_mass_kg;
    let l = p.cable_length_m;
    let g = p.gravity_m_s2;

    let cf = CableFrame::from_trig(stl, ctl, spl, cpl);
    // eq. 15: F = R·[0, 0, u1], plus the external (wind) force on the vehicle.
    let u1 = u.thrust_n;
    let fq = [
        u1 * (cps * sth * cph + sps * sph) + u.force_vehicle_n[0],
        u1 * (sps * sth * cph - cps * sph) + u.force_vehicle_n[1],
        u1 * (cth * cph) + u.force_vehicle_n[2],
    ];
    let fl = &u.force_payload_n;
    let inv_mq = 1.0 / mq;
    let inv_ml = 1.0 / ml;
    let mu = mq * ml / (mq + ml);

    // |ṙ|²/l² for r = X_l − X_Q = l·n.
    let w2 = tld * tld + ctl * ctl * pld * pld;
    // Closed-form constraint force (Schur complement of the translation+swing block).
    let tension = mu * (dot(&cf.n, fl) * inv_ml - dot(&cf.n, &fq) * inv_mq + l * w2);

    let aq = [
        (fq[0] + tension * cf.n[0]) * inv_mq,
        (fq[1] + tension * cf.n[1]) * inv_mq,
        (fq[2] + tension * cf.n[2]) * inv_mq - g,
    ];
    // Tangential relative accelerations (gravity and tension drop out).
    let rel_t = dot(&cf.e_theta, fl) * inv_ml - dot(&cf.e_theta, &fq) * inv_mq;
    let rel_p = dot(&cf.e_phi, fl) * inv_ml - dot(&cf.e_phi, &fq) * inv_mq;
    let inv_l = 1.0 / l;
    let tldd = rel_t * inv_l - pld * pld * stl * ctl;
    let pldd = (rel_p * inv_l + 2.0 * stl * tld * pld) / ctl;

    // Payload acceleration a_l = Ẍ_Q + r̈, r̈ = radial + tangential parts.
    let rn = -l * w2;
    let rt = rel_t;
    let rp = rel_p;
    let al = [
        aq[0] + rn * cf.n[0] + rt * cf.e_theta[0] + rp * cf.e_phi[0],
        aq[1] + rn * cf.n[1] + rt * cf.e_theta[1] + rp * cf.e_phi[1],
        aq[2] + rn * cf.n[2] + rt * cf.e_theta[2] + rp * cf.e_phi[2],
    ];

    let eta_dd = euler_accel_trig(
        &p.inertia_kg_m2,
        (sph, cph),
        (sth, cth),
        &[phd, thd, psd],
        &u.torque_body_nm,
    )?;

    Ok(FullEval {
        derivative: FullState {
            q: s.qd,
            qd: [
                aq[0], aq[1], aq[2], tldd, pldd, eta_dd[0], eta_dd[1], eta_dd[2],
            ],
        },
        tension_n: tension,
        payload_acceleration_m_s2: al,
    })
}

/// d/dt (q, q̇) of the 8-DOF model.
#[inline]
pub fn derivative(
    p: &PhysicalParams,
    s: &FullState,
    u: &BodyInput,
) -> Result<FullState, ModelError> {
    evaluate(p, s, u).map(|e| e.derivative)
}

/// Cable tension T, N, at state `s` under input `u` (from the payload's Newton equation).
pub fn tension(p: &PhysicalParams, s: &FullState, u: &BodyInput) -> Result<f64, ModelError> {
    evaluate(p, s, u).map(|e| e.tension_n)
}

/// Payload position X_l (eq. 2), inertial, m.
pub fn payload_position(p: &PhysicalParams, s: &FullState) -> [f64; 3] {
    payload_position_cf(p, s, &CableFrame::new(s.q[idx::THETA_L], s.q[idx::PHI_L]))
}

/// [`payload_position`] with the cable frame of `s` already computed (bit-identical).
#[inline(always)]
pub fn payload_position_cf(p: &PhysicalParams, s: &FullState, cf: &CableFrame) -> [f64; 3] {
    let n = cf.n;
    let l = p.cable_length_m;
    [s.q[0] + l * n[0], s.q[1] + l * n[1], s.q[2] + l * n[2]]
}

/// Payload velocity Ẋ_l = J1·[Ẋ_Q, θ̇_l, φ̇_l] (eq. 3–6), inertial, m/s.
pub fn payload_velocity(p: &PhysicalParams, s: &FullState) -> [f64; 3] {
    let tl = s.q[idx::THETA_L];
    let cf = CableFrame::new(tl, s.q[idx::PHI_L]);
    payload_velocity_cf(p, s, &cf, tl.cos())
}

/// [`payload_velocity`] with the cable frame and cos θ_l of `s` already computed
/// (bit-identical).
#[inline(always)]
pub fn payload_velocity_cf(
    p: &PhysicalParams,
    s: &FullState,
    cf: &CableFrame,
    ctl: f64,
) -> [f64; 3] {
    let l = p.cable_length_m;
    let a = l * s.qd[idx::THETA_L];
    let b = l * ctl * s.qd[idx::PHI_L];
    [
        s.qd[0] + a * cf.e_theta[0] + b * cf.e_phi[0],
        s.qd[1] + a * cf.e_theta[1] + b * cf.e_phi[1],
        s.qd[2] + a * cf.e_theta[2] + b * cf.e_phi[2],
    ]
}

/// Kinetic energy T (eq. 9) and potential energy V (eq. 13), J.
pub fn energy(p: &PhysicalParams, s: &FullState) -> (f64, f64) {
    let vq = [s.qd[0], s.qd[1], s.qd[2]];
    let vl = payload_velocity(p, s);
    let xl = payload_position(p, s);
    let w = body_rates(
        &[s.q[idx::ROLL], s.q[idx::PITCH], s.q[idx::YAW]],
        &[s.qd[idx::ROLL], s.qd[idx::PITCH], s.qd[idx::YAW]],
    );
    let i = &p.inertia_kg_m2;
    let t = 0.5 * p.quad_mass_kg * dot(&vq, &vq)
        + 0.5 * p.payload_mass_kg * dot(&vl, &vl)
        + 0.5 * (i[0] * w[0] * w[0] + i[1] * w[1] * w[1] + i[2] * w[2] * w[2]);
    let v = p.gravity_m_s2 * (p.quad_mass_kg * s.q[idx::Z] + p.payload_mass_kg * xl[2]);
    (t, v)
}

/// Total mechanical energy T + V, J.
pub fn total_energy(p: &PhysicalParams, s: &FullState) -> f64 {
    let (t, v) = energy(p, s);
    t + v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_is_an_equilibrium() {
        // Given the payload hanging straight down and u1 = (m_Q + m_l) g
        let p = PhysicalParams::default();
        let mut s = FullState::default();
        s.q[idx::Z] = 10.0;
        let u = BodyInput {
            thrust_n: (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2,
            ..Default::default()
        };
        // When the equations are evaluated
        let e = evaluate(&p, &s, &u).unwrap();
        // Then nothing accelerates and the cable carries the payload's weight
        for v in e.derivative.qd {
            assert!(v.abs() < 1e-14, "{v}");
        }
        assert!((e.tension_n - p.payload_mass_kg * p.gravity_m_s2).abs() < 1e-12);
    }

    #[test]
    fn shifted_trig_matches_libm_to_round_off() {
        // Given angles over several turns and increments up to beyond SHIFT_MAX_RAD
        let mut worst = 0.0_f64;
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for k in 0..20_000 {
            let a = 20.0 * uniform();
            let d = [1e-9, 1e-4, 1e-2, 0.06, 0.2][k % 5] * uniform();
            let mut from = FullState::default();
            from.q[idx::THETA_L..].fill(a);
            let mut to = from;
            to.q[idx::THETA_L..].iter_mut().for_each(|q| *q += d);
            // When the trig at `to` is shifted from the exact trig at `from`
            let t = FullTrig::of(&from).shifted(&from, &to);
            let exact = FullTrig::of(&to);
            // Then every sine and cosine agrees with libm to a few ulp
            for (got, want) in
                [t.swing_lat, t.pitch, t.yaw]
                    .iter()
                    .zip([exact.swing_lat, exact.pitch, exact.yaw])
            {
                worst = worst
                    .max((got.0 - want.0).abs())
                    .max((got.1 - want.1).abs());
            }
        }
        assert!(worst <= 4.0 * f64::EPSILON, "worst error {worst:e}");
    }

    #[test]
    fn gimbal_lock_is_an_error_not_nan() {
        let p = PhysicalParams::default();
        let mut s = FullState::default();
        s.q[idx::PITCH] = std::f64::consts::FRAC_PI_2;
        s.qd[idx::YAW] = 1.0;
        assert_eq!(
            derivative(&p, &s, &BodyInput::default()),
            Err(ModelError::GimbalLock)
        );
        let mut s = FullState::default();
        s.q[idx::THETA_L] = -std::f64::consts::FRAC_PI_2;
        assert_eq!(
            derivative(&p, &s, &BodyInput::default()),
            Err(ModelError::SwingSingular)
        );
    }

    #[test]
    fn payload_acceleration_matches_newton() {
        // m_l a_l = F_l − T n − m_l g e_z must hold for the returned tension.
        let p = PhysicalParams::default();
        let s = FullState {
            q: [0.1, -0.2, 5.0, 0.3, -0.4, 0.2, -0.1, 0.7],
            qd: [0.5, -0.3, 0.2, 1.1, -0.7, 0.4, 0.3, -0.2],
        };
        let u = BodyInput {
            thrust_n: 18.0,
            torque_body_nm: [0.1, -0.2, 0.05],
            force_vehicle_n: [0.3, -0.1, 0.2],
            force_payload_n: [-0.2, 0.4, 0.1],
        };
        let e = evaluate(&p, &s, &u).unwrap();
        let n = CableFrame::new(s.q[3], s.q[4]).n;
        for (k, nk) in n.iter().enumerate() {
            let g = if k == 2 { p.gravity_m_s2 } else { 0.0 };
            let lhs = p.payload_mass_kg * e.payload_acceleration_m_s2[k];
            let rhs = u.force_payload_n[k] - e.tension_n * nk - p.payload_mass_kg * g;
            assert!((lhs - rhs).abs() < 1e-12, "axis {k}: {lhs} vs {rhs}");
        }
    }
}
