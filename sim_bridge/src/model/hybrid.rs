//! # The hybrid plant: one-sided cable and ground contact
//!
//! Inputs per step: [`BodyInput`] (held over the step), dt (s), the step's start time (s).
//! State: either the taut model ([`full`] 8-DOF or [`longitudinal`]) or the two free bodies
//! ([`free`]), plus ground-contact flags. Outputs: the state, accelerations, cable tension
//! and the counted, time-stamped cable events ([`CableEvents`]). Frames: inertial x fwd,
//! y left, z up; the ground is the plane z = 0; gravity along −z.
//!
//! ## The cable (a one-sided constraint |X_l − X_Q| ≤ l)
//! - **Taut → slack** at a step boundary when the tension the taut model needs with this
//!   step's input is negative (T < 0, [`full::tension`]; T ≥ 0 holds in free fall, where the
//!   cable stays straight with T = μ|ṙ|²/l), or when a body of the taut system reaches the
//!   ground (z < 0 after a step). Each transition increments `slack_events` and stamps
//!   `last_slack_time_s`.
//! - **Slack → taut** when, after a step, |X_l − X_Q| ≥ l with separating velocity
//!   v_sep = n·(Ẋ_l − Ẋ_Q) > 0 (n = unit vector vehicle → payload): the snap is perfectly
//!   inelastic along the cable and conserves linear momentum: impulses +J n on the vehicle and
//!   −J n on the payload with J = μ v_sep, μ = m_Q m_l/(m_Q + m_l), so the relative velocity
//!   along the cable becomes zero. The distance overshoot of the step is removed along n
//!   keeping the centre of mass fixed, then the state is converted exactly to swing angles
//!   ([`FreeState::to_full`]). Counted in `snap_events`, stamped in `last_snap_time_s`.
//! - While slack, a body resting on the ground anchors the cable: with the **vehicle landed**
//!   an airborne payload reaching the cable length is stopped radially (the ground takes the
//!   impulse; the payload cannot lift the vehicle). With the **payload on the ground** and the
//!   vehicle pulling, the payload lifts off only if the impulse needed to hold the vehicle,
//!   J_hold = m_Q v_sep, projected on the vertical, exceeds what the payload's weight supplies
//!   over the step, (m_l g − F_lz)·dt: in the quasi-static limit that is "tension > weight".
//!   Then the two-body momentum-conserving snap is applied and the cable becomes taut;
//!   otherwise the vehicle is held on the sphere of radius l around the payload (tethered).
//!
//! ## Ground contact (deterministic, inelastic, no sliding)
//! - **Vehicle** reaching z < 0: put at z = 0 with zero velocity, levelled (φ = θ = 0, ψ
//!   kept) with zero rates, and held there (torques ignored, no sliding) until the vertical
//!   force u1 + F_Qz exceeds m_Q g (thrust is vertical while levelled): then it lifts off.
//! - **Payload** reaching z < 0: put at z = 0 with zero velocity and held (no bounce, no
//!   sliding) until the cable lifts it (above) or an upward external force exceeds m_l g.
//!
//! The longitudinal kind restricts inputs to the x–z plane (τ_x = τ_z = 0, no y forces) and
//! uses the free-body code while slack, which then stays exactly in the plane.

use super::free::{self, norm3, Contacts, FreeState};
use super::full::{self, CableFrame, FullEval, FullState, FullTrig};
use super::longitudinal::{self, lidx, LongitudinalState};
use super::{BodyInput, ModelError, ModelKind, PhysicalParams};
use crate::integrator::rk4_step;

/// Counters and time stamps of the cable's one-sided behaviour (never silent).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CableEvents {
    /// Number of taut → slack transitions.
    pub slack_events: u32,
    /// Number of slack → taut snaps.
    pub snap_events: u32,
    /// Time of the last taut → slack transition, s.
    pub last_slack_time_s: Option<f64>,
    /// Time of the last slack → taut snap, s.
    pub last_snap_time_s: Option<f64>,
    /// Impulse magnitude J of the last snap, N·s.
    pub last_snap_impulse_n_s: f64,
    /// Total simulated time spent slack, s.
    pub slack_duration_s: f64,
}

/// Accelerations and tension at the end of the last step (evaluated with that step's input).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HybridOutputs {
    /// Vehicle acceleration, inertial, m/s² (0 while resting on the ground).
    pub vehicle_acceleration_m_s2: [f64; 3],
    /// Payload acceleration, inertial, m/s².
    pub payload_acceleration_m_s2: [f64; 3],
    /// Cable tension, N (0 while slack; a negative taut value is reported as 0 and makes the
    /// cable slack at the next step).
    pub tension_n: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Body {
    Full(FullState),
    Longitudinal(LongitudinalState),
    Slack(FreeState),
}

/// The hybrid taut/slack plant with ground contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridModel {
    p: PhysicalParams,
    kind: ModelKind,
    body: Body,
    contacts: Contacts,
    events: CableEvents,
    out: HybridOutputs,
    /// Sines and cosines of the angles of the taut 8-DOF state (meaningful while `body` is
    /// `Full`; default otherwise). Kept with `body` so each state's trig is computed once.
    trig: FullTrig,
    /// A recent 8-DOF state and its exact (libm) trig: every other state's trig, including
    /// the RK4 stages', is [`FullTrig::shifted`] from it, one addition-formula step from an
    /// exact value, so the round-off does not accumulate. Renewed when an angle has moved
    /// more than [`full::SHIFT_MAX_RAD`] from it.
    anchor: (FullState, FullTrig),
    /// The two bodies in Cartesian form, `free_of(&body)`, kept with `body`.
    free: FreeState,
    /// The last 8-DOF evaluation at the current state and the input it was for: the next
    /// step's k1 and tension when the input is bit-identical (a command held over several
    /// physics substeps). `None` when not taut-`Full` or after the state was changed.
    last_eval: Option<(BodyInput, FullEval)>,
    /// Sum of the vehicle's velocity jumps from impulses (ground touchdown, cable snap)
    /// since construction, inertial, m/s: what no instantaneous acceleration shows.
    vehicle_impulse_dv_m_s: [f64; 3],
}

/// Bitwise equality of two inputs (so a reused evaluation is bit-identical).
#[inline]
fn same_input(a: &BodyInput, b: &BodyInput) -> bool {
    let eq3 = |x: &[f64; 3], y: &[f64; 3]| {
        (x[0].to_bits() == y[0].to_bits())
            & (x[1].to_bits() == y[1].to_bits())
            & (x[2].to_bits() == y[2].to_bits())
    };
    (a.thrust_n.to_bits() == b.thrust_n.to_bits())
        & eq3(&a.torque_body_nm, &b.torque_body_nm)
        & eq3(&a.force_vehicle_n, &b.force_vehicle_n)
        & eq3(&a.force_payload_n, &b.force_payload_n)
}

#[inline]
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl HybridModel {
    /// A taut 8-DOF start.
    pub fn taut_full(p: &PhysicalParams, s: FullState) -> Result<Self, ModelError> {
        Self::build(p, ModelKind::Full, Body::Full(s), Contacts::default())
    }

    /// A taut longitudinal start.
    pub fn taut_longitudinal(p: &PhysicalParams, s: LongitudinalState) -> Result<Self, ModelError> {
        Self::build(
            p,
            ModelKind::Longitudinal,
            Body::Longitudinal(s),
            Contacts::default(),
        )
    }

    /// A slack start (e.g. both bodies resting on the ground). For the longitudinal kind the
    /// state must lie in the x–z plane (y = 0, φ = ψ = 0).
    pub fn slack(
        p: &PhysicalParams,
        kind: ModelKind,
        s: FreeState,
        contacts: Contacts,
    ) -> Result<Self, ModelError> {
        Self::build(p, kind, Body::Slack(s), contacts)
    }

    fn build(
        p: &PhysicalParams,
        kind: ModelKind,
        body: Body,
        contacts: Contacts,
    ) -> Result<Self, ModelError> {
        let mut m = Self {
            p: *p,
            kind,
            body,
            contacts,
            events: CableEvents::default(),
            out: HybridOutputs::default(),
            trig: FullTrig::default(),
            anchor: (FullState::default(), FullTrig::of(&FullState::default())),
            free: FreeState::default(),
            last_eval: None,
            vehicle_impulse_dv_m_s: [0.0; 3],
        };
        let body = m.body;
        (m.trig, m.free) = m.caches_of(&body);
        m.refresh_outputs(&BodyInput::default())?;
        Ok(m)
    }

    /// Physical constants in use.
    pub fn params(&self) -> &PhysicalParams {
        &self.p
    }

    /// Which taut model runs.
    pub fn kind(&self) -> ModelKind {
        self.kind
    }

    /// True while the cable is taut (the 8-DOF or longitudinal model applies).
    pub fn is_taut(&self) -> bool {
        !matches!(self.body, Body::Slack(_))
    }

    /// Sum of the vehicle's velocity jumps from impulses (ground touchdown, cable snap)
    /// since construction, inertial, m/s (for an IMU's delta-velocity).
    pub fn vehicle_impulse_dv_m_s(&self) -> [f64; 3] {
        self.vehicle_impulse_dv_m_s
    }

    /// Ground contact flags.
    pub fn contacts(&self) -> Contacts {
        self.contacts
    }

    /// Cable event counters.
    pub fn events(&self) -> &CableEvents {
        &self.events
    }

    /// Accelerations and tension of the last step.
    pub fn outputs(&self) -> &HybridOutputs {
        &self.out
    }

    /// The taut 8-DOF state (the embedded one for the longitudinal kind), if taut.
    pub fn full_state(&self) -> Option<FullState> {
        match &self.body {
            Body::Full(s) => Some(*s),
            Body::Longitudinal(s) => Some(s.to_full()),
            Body::Slack(_) => None,
        }
    }

    /// The longitudinal state, if taut and of the longitudinal kind.
    pub fn longitudinal_state(&self) -> Option<LongitudinalState> {
        match &self.body {
            Body::Longitudinal(s) => Some(*s),
            _ => None,
        }
    }

    /// Both bodies in Cartesian form (always available, exact conversion when taut).
    pub fn free_state(&self) -> FreeState {
        self.free
    }

    /// Vehicle body rates ω = J2·η̇ (eq. 7–8) of the current state, rad/s.
    pub fn body_rates_rad_s(&self) -> [f64; 3] {
        match &self.body {
            Body::Full(s) => full::body_rates_trig(
                self.trig.roll,
                self.trig.pitch,
                &[s.qd[5], s.qd[6], s.qd[7]],
            ),
            _ => full::body_rates(&self.free.euler_rad, &self.free.euler_rate_rad_s),
        }
    }

    /// Swing angles [θ_l, φ_l] and rates; while slack, those of the vehicle → payload
    /// direction (zero when the two coincide).
    pub fn swing(&self) -> ([f64; 2], [f64; 2]) {
        match &self.body {
            Body::Full(s) => ([s.q[3], s.q[4]], [s.qd[3], s.qd[4]]),
            Body::Longitudinal(s) => ([0.0, s.q[lidx::PHI_L]], [0.0, s.qd[lidx::PHI_L]]),
            Body::Slack(f) => {
                let (r, rd) = free::relative(f);
                free::swing_of(&r, &rd)
            }
        }
    }

    /// Total linear momentum, kg·m/s.
    pub fn linear_momentum(&self) -> [f64; 3] {
        self.free_state().linear_momentum(&self.p)
    }

    /// Total mechanical energy, J.
    pub fn total_energy(&self) -> f64 {
        match &self.body {
            Body::Full(s) => full::total_energy(&self.p, s),
            Body::Longitudinal(s) => longitudinal::total_energy(&self.p, s),
            Body::Slack(f) => f.total_energy(&self.p),
        }
    }

    /// Adds Δ[θ̇_l, φ̇_l] to the swing rates (a kick on the payload). Taut: added to the swing
    /// coordinates' rates (the longitudinal kind ignores Δθ̇_l). Slack with the payload
    /// airborne: the equivalent payload velocity change d·(Δθ̇_l e_θ + Δφ̇_l cos θ_l e_φ) for
    /// the current direction and distance d. Payload on the ground: ignored.
    pub fn add_swing_rate(&mut self, delta: [f64; 2]) {
        let d_theta = if self.kind == ModelKind::Longitudinal {
            0.0
        } else {
            delta[0]
        };
        match &mut self.body {
            Body::Full(s) => {
                s.qd[3] += d_theta;
                s.qd[4] += delta[1];
            }
            Body::Longitudinal(s) => s.qd[lidx::PHI_L] += delta[1],
            Body::Slack(f) => {
                if self.contacts.payload_on_ground {
                    return;
                }
                let (r, _) = free::relative(f);
                let d = norm3(&r);
                if d < 1e-12 {
                    return;
                }
                let (tl, pl) = free::direction_angles(&r);
                let cf = CableFrame::new(tl, pl);
                let a = d * d_theta;
                let b = d * tl.cos() * delta[1];
                add_along(&mut f.payload_velocity_m_s, a, &cf.e_theta);
                add_along(&mut f.payload_velocity_m_s, b, &cf.e_phi);
            }
        }
        let body = self.body;
        (self.trig, self.free) = self.caches_of(&body);
        self.last_eval = None;
    }

    /// The cached trig and Cartesian form of `body` (may renew the anchor).
    #[inline]
    fn caches_of(&mut self, body: &Body) -> (FullTrig, FreeState) {
        match body {
            Body::Full(s) => {
                let t = self.trig_of(s);
                (t, FreeState::from_full_trig(&self.p, s, &t))
            }
            _ => (FullTrig::default(), self.free_of(body)),
        }
    }

    /// Trig of `s`: shifted from the anchor if every angle is near it, else exact (and `s`
    /// becomes the anchor).
    #[inline]
    fn trig_of(&mut self, s: &FullState) -> FullTrig {
        let (a, ta) = &self.anchor;
        let near = [
            full::idx::THETA_L,
            full::idx::PHI_L,
            full::idx::ROLL,
            full::idx::PITCH,
            full::idx::YAW,
        ]
        .iter()
        .all(|&i| (s.q[i] - a.q[i]).abs() <= full::SHIFT_MAX_RAD);
        if near {
            ta.shifted(a, s)
        } else {
            let t = FullTrig::of(s);
            self.anchor = (*s, t);
            t
        }
    }

    fn free_of(&self, b: &Body) -> FreeState {
        match b {
            Body::Full(s) => FreeState::from_full(&self.p, s),
            Body::Longitudinal(s) => FreeState::from_full(&self.p, &s.to_full()),
            Body::Slack(f) => *f,
        }
    }

    fn taut_of(&self, f: &FreeState) -> Result<Body, ModelError> {
        let s = f.to_full(&self.p)?;
        Ok(match self.kind {
            ModelKind::Full => Body::Full(s),
            ModelKind::Longitudinal => Body::Longitudinal(LongitudinalState::from_full(&s)),
        })
    }

    fn restrict(&self, u: &BodyInput) -> BodyInput {
        match self.kind {
            ModelKind::Full => *u,
            ModelKind::Longitudinal => BodyInput {
                thrust_n: u.thrust_n,
                torque_body_nm: [0.0, u.torque_body_nm[1], 0.0],
                force_vehicle_n: [u.force_vehicle_n[0], 0.0, u.force_vehicle_n[2]],
                force_payload_n: [u.force_payload_n[0], 0.0, u.force_payload_n[2]],
            },
        }
    }

    /// Re-evaluates the accelerations and tension at the current state for input `u` (e.g.
    /// the initial rotor wrench before the first step).
    pub fn refresh_outputs(&mut self, u: &BodyInput) -> Result<(), ModelError> {
        let u = self.restrict(u);
        let (out, eval) = self.outputs_for(&self.body, &self.trig, self.contacts, &u)?;
        self.out = out;
        self.last_eval = eval.map(|e| (u, e));
        Ok(())
    }

    /// Advances one step of `dt_s` from time `t0_s` with input `u` held over the step. On
    /// a [`ModelError`] the state is left unchanged.
    pub fn step(&mut self, u: &BodyInput, dt_s: f64, t0_s: f64) -> Result<(), ModelError> {
        if let (Body::Full(s), ModelKind::Full) = (self.body, self.kind) {
            if let Some(r) = self.step_taut_full(&s, u, dt_s) {
                return r;
            }
        }
        let p = self.p;
        let u = self.restrict(u);
        let t1 = t0_s + dt_s;
        let mut body = self.body;
        let mut contacts = self.contacts;
        let mut ev = self.events;

        // 1. Step-boundary decisions with this step's input. For the 8-DOF model the
        // evaluation that gives the tension also gives RK4's first stage k1 = f(s).
        let mut k1_full = FullState::default();
        let tension_now = match &body {
            Body::Full(s) => {
                let e = match &self.last_eval {
                    Some((u_last, e)) if same_input(u_last, &u) => *e,
                    _ => full::evaluate_with_trig(&p, s, &self.trig, &u)?,
                };
                k1_full = e.derivative;
                Some(e.tension_n)
            }
            Body::Longitudinal(s) => Some(longitudinal::tension(&p, s, &u)),
            Body::Slack(_) => None,
        };
        if matches!(tension_now, Some(t) if t < 0.0) {
            body = Body::Slack(self.free);
            ev.slack_events += 1;
            ev.last_slack_time_s = Some(t0_s);
        }
        if let Body::Slack(_) = body {
            let g = p.gravity_m_s2;
            if contacts.vehicle_on_ground && u.thrust_n + u.force_vehicle_n[2] > p.quad_mass_kg * g
            {
                contacts.vehicle_on_ground = false;
            }
            if contacts.payload_on_ground && u.force_payload_n[2] > p.payload_mass_kg * g {
                contacts.payload_on_ground = false;
            }
        }

        // 2. Integrate (RK4, input held).
        body = match body {
            Body::Full(s) => Body::Full(full::rk4_step_shared_trig(
                &p,
                &s,
                &k1_full,
                (&self.anchor.0, &self.anchor.1),
                dt_s,
                &u,
            )?),
            Body::Longitudinal(s) => Body::Longitudinal(rk4_step(&s, dt_s, |x| {
                Ok::<_, ModelError>(longitudinal::derivative(&p, x, &u))
            })?),
            Body::Slack(f) => {
                ev.slack_duration_s += dt_s;
                Body::Slack(rk4_step(&f, dt_s, |x| {
                    free::derivative(&p, x, &u, contacts)
                })?)
            }
        };

        let finite = match &body {
            Body::Full(s) => s.is_finite(),
            Body::Longitudinal(s) => s.is_finite(),
            Body::Slack(f) => f.is_finite(),
        };
        if !finite {
            return Err(ModelError::NonFinite);
        }

        // The end state's trig and Cartesian form, computed once (ground check, outputs,
        // the next step's k1, the truth).
        let mut caches = self.caches_of(&body);

        // 3. A taut system touching the ground goes slack.
        if !matches!(body, Body::Slack(_)) {
            let f = caches.1;
            if f.payload_position_m[2] < 0.0 || f.vehicle_position_m[2] < 0.0 {
                body = Body::Slack(f);
                ev.slack_events += 1;
                ev.last_slack_time_s = Some(t1);
            }
        }

        // 4. Slack: ground contact, then the cable's length limit.
        let mut impulse_dv = self.vehicle_impulse_dv_m_s;
        if let Body::Slack(mut f) = body {
            let v_before = f.vehicle_velocity_m_s;
            if !contacts.vehicle_on_ground && f.vehicle_position_m[2] < 0.0 {
                f.vehicle_position_m[2] = 0.0;
                f.vehicle_velocity_m_s = [0.0; 3];
                f.euler_rad = [0.0, 0.0, f.euler_rad[2]];
                f.euler_rate_rad_s = [0.0; 3];
                contacts.vehicle_on_ground = true;
            }
            if !contacts.payload_on_ground && f.payload_position_m[2] < 0.0 {
                f.payload_position_m[2] = 0.0;
                f.payload_velocity_m_s = [0.0; 3];
                contacts.payload_on_ground = true;
            }
            let snap = resolve_cable(&p, &mut f, &mut contacts, dt_s, &u);
            body = Body::Slack(f);
            if let Some(j) = snap {
                if !contacts.vehicle_on_ground && !contacts.payload_on_ground {
                    body = self.taut_of(&f)?;
                    ev.snap_events += 1;
                    ev.last_snap_time_s = Some(t1);
                    ev.last_snap_impulse_n_s = j;
                }
            }
            // The slack branch may have moved the bodies or made the cable taut again.
            caches = self.caches_of(&body);
            let v_after = caches.1.vehicle_velocity_m_s;
            for i in 0..3 {
                impulse_dv[i] += v_after[i] - v_before[i];
            }
        }

        // 5. Outputs at the end of the step, then commit.
        let (out, eval) = self.outputs_for(&body, &caches.0, contacts, &u)?;
        self.body = body;
        self.contacts = contacts;
        self.events = ev;
        self.vehicle_impulse_dv_m_s = impulse_dv;
        self.out = out;
        (self.trig, self.free) = caches;
        self.last_eval = eval.map(|e| (u, e));
        Ok(())
    }

    /// The common step, taut 8-DOF staying taut and in the air: the same computation as
    /// [`HybridModel::step`]'s general path for that case, without its bookkeeping. Returns
    /// `None`, having committed nothing, when the step needs the general path (the cable
    /// goes slack or a body reaches the ground).
    #[inline]
    fn step_taut_full(
        &mut self,
        s: &FullState,
        u: &BodyInput,
        dt_s: f64,
    ) -> Option<Result<(), ModelError>> {
        let p = self.p;
        // 1. Tension at the step start with this step's input; the same evaluation is k1.
        let e = match &self.last_eval {
            Some((u_last, e)) if same_input(u_last, u) => *e,
            _ => match full::evaluate_with_trig(&p, s, &self.trig, u) {
                Ok(e) => e,
                Err(err) => return Some(Err(err)),
            },
        };
        if e.tension_n < 0.0 {
            return None;
        }
        // 2. RK4.
        let anchor = (&self.anchor.0, &self.anchor.1);
        let s1 = match full::rk4_step_shared_trig(&p, s, &e.derivative, anchor, dt_s, u) {
            Ok(s1) => s1,
            Err(err) => return Some(Err(err)),
        };
        if !s1.is_finite() {
            return Some(Err(ModelError::NonFinite));
        }
        // 3. Still in the air?
        let trig = self.trig_of(&s1);
        let free = FreeState::from_full_trig(&p, &s1, &trig);
        if free.payload_position_m[2] < 0.0 || free.vehicle_position_m[2] < 0.0 {
            return None;
        }
        // 5. Outputs at the end of the step, then commit.
        let e1 = match full::evaluate_with_trig(&p, &s1, &trig, u) {
            Ok(e1) => e1,
            Err(err) => return Some(Err(err)),
        };
        let a = &e1.derivative.qd;
        self.out = HybridOutputs {
            vehicle_acceleration_m_s2: [a[0], a[1], a[2]],
            payload_acceleration_m_s2: e1.payload_acceleration_m_s2,
            tension_n: e1.tension_n.max(0.0),
        };
        self.body = Body::Full(s1);
        self.trig = trig;
        self.free = free;
        self.last_eval = Some((*u, e1));
        Some(Ok(()))
    }

    /// Accelerations and tension of `body` (`trig` = its cached trig when `Full`), and for
    /// the 8-DOF model the whole evaluation.
    fn outputs_for(
        &self,
        body: &Body,
        trig: &FullTrig,
        contacts: Contacts,
        u: &BodyInput,
    ) -> Result<(HybridOutputs, Option<FullEval>), ModelError> {
        let p = &self.p;
        Ok(match body {
            Body::Full(s) => {
                let e = full::evaluate_with_trig(p, s, trig, u)?;
                let a = &e.derivative.qd;
                let out = HybridOutputs {
                    vehicle_acceleration_m_s2: [a[0], a[1], a[2]],
                    payload_acceleration_m_s2: e.payload_acceleration_m_s2,
                    tension_n: e.tension_n.max(0.0),
                };
                (out, Some(e))
            }
            Body::Longitudinal(s) => {
                let e = longitudinal::evaluate(p, s, u);
                let a = &e.derivative.qd;
                let al = e.payload_acceleration_m_s2;
                let out = HybridOutputs {
                    vehicle_acceleration_m_s2: [a[lidx::X], 0.0, a[lidx::Z]],
                    payload_acceleration_m_s2: [al[0], 0.0, al[1]],
                    tension_n: e.tension_n.max(0.0),
                };
                (out, None)
            }
            Body::Slack(f) => {
                let d = free::derivative(p, f, u, contacts)?;
                let out = HybridOutputs {
                    vehicle_acceleration_m_s2: d.vehicle_velocity_m_s,
                    payload_acceleration_m_s2: d.payload_velocity_m_s,
                    tension_n: 0.0,
                };
                (out, None)
            }
        })
    }
}

/// v ← v + h·n.
#[inline]
fn add_along(v: &mut [f64; 3], h: f64, n: &[f64; 3]) {
    for (vi, ni) in v.iter_mut().zip(n) {
        *vi += h * ni;
    }
}

/// base + h·n.
#[inline]
fn offset(base: &[f64; 3], h: f64, n: &[f64; 3]) -> [f64; 3] {
    [base[0] + h * n[0], base[1] + h * n[1], base[2] + h * n[2]]
}

/// Enforces |X_l − X_Q| ≤ l on the free bodies after a step. Returns the impulse J of a
/// momentum-conserving two-body snap (the cable may become taut), or None.
fn resolve_cable(
    p: &PhysicalParams,
    f: &mut FreeState,
    c: &mut Contacts,
    dt_s: f64,
    u: &BodyInput,
) -> Option<f64> {
    let (r, rd) = free::relative(f);
    let d = norm3(&r);
    let l = p.cable_length_m;
    if d < l || d == 0.0 {
        return None;
    }
    let n = [r[0] / d, r[1] / d, r[2] / d];
    let v_sep = dot(&n, &rd);
    let (mq, ml) = (p.quad_mass_kg, p.payload_mass_kg);
    let mu = mq * ml / (mq + ml);
    match (c.vehicle_on_ground, c.payload_on_ground) {
        // Both held by the ground: nothing moves.
        (true, true) => None,
        // Vehicle anchored: the payload is stopped radially and put back on the sphere.
        (true, false) => {
            if v_sep > 0.0 {
                add_along(&mut f.payload_velocity_m_s, -v_sep, &n);
            }
            f.payload_position_m = offset(&f.vehicle_position_m, l, &n);
            None
        }
        // Payload on the ground, vehicle pulling.
        (false, true) => {
            let j_hold = mq * v_sep.max(0.0);
            let weight_impulse = (ml * p.gravity_m_s2 - u.force_payload_n[2]) * dt_s;
            let lift = v_sep > 0.0 && j_hold * (-n[2]) > weight_impulse;
            let out = if lift {
                let j = mu * v_sep;
                add_along(&mut f.vehicle_velocity_m_s, j / mq, &n);
                add_along(&mut f.payload_velocity_m_s, -j / ml, &n);
                c.payload_on_ground = false;
                Some(j)
            } else {
                if v_sep > 0.0 {
                    add_along(&mut f.vehicle_velocity_m_s, v_sep, &n);
                }
                None
            };
            // The payload sits at the ground: remove the overshoot on the vehicle's side.
            f.vehicle_position_m = offset(&f.payload_position_m, -l, &n);
            out
        }
        // Both airborne: the momentum-conserving inelastic snap; the overshoot is removed
        // along the cable keeping the centre of mass where it is.
        (false, false) => {
            let e = d - l;
            add_along(&mut f.vehicle_position_m, ml / (mq + ml) * e, &n);
            add_along(&mut f.payload_position_m, -mq / (mq + ml) * e, &n);
            if v_sep > 0.0 {
                let j = mu * v_sep;
                add_along(&mut f.vehicle_velocity_m_s, j / mq, &n);
                add_along(&mut f.payload_velocity_m_s, -j / ml, &n);
                Some(j)
            } else {
                None
            }
        }
    }
}
