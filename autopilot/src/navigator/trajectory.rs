//! # Swing-friendly reference trajectories
//!
//! Inputs: the reference state to start from ([`RefState`]: position, velocity,
//! acceleration; paper frame x north, y west, z up; m, m/s, m/s²), a goal (a point to stop
//! at, "stop here", or "descend at v"), the [`Limits`] and the sim-clock start time.
//! Output: [`Trajectory::eval`] gives the reference (p, v, a) at any later time — continuous
//! in position, velocity AND acceleration by construction (C², jerk bounded).
//!
//! Why this shape (the slung load): the payload is a pendulum of ω = √(g/l) ≈ 4.5 rad/s
//! (period ≈ 1.4 s) driven by the vehicle's acceleration; the swing it ends up with after a
//! manoeuvre is the pendulum's response to the acceleration profile. So
//! - accelerations stay small: `NAV_ACC_MAX` = 1 m/s² (quasi-static swing a/g ≈ 6°);
//! - acceleration is never stepped: every speed change is a minimum-jerk (quintic) ramp
//!   v(τ) = v₀ + Δv·(10τ³ − 15τ⁴ + 6τ⁵), τ = t/T_a, whose acceleration rises and falls as a
//!   smooth bell (peak 1.875·Δv/T_a, peak jerk 5.77·Δv/T_a²);
//! - each ramp lasts at least `NAV_RAMP_MIN` = 2.8 s ≈ two pendulum periods, so the
//!   ramp's spectrum has little energy at ω and the residual swing after a stop is small
//!   (`tests/navigator.rs` checks it against a linear pendulum: < 1° after a 3 m/s leg).
//!
//! Segments: a rest-to-rest *leg* (ramp up, cruise, ramp down along a straight line, the
//! speed capped per axis by the horizontal / climb / descent limits), a *brake* from a moving
//! state (a quintic in time from (p₀, v₀, a₀) to rest, stretched until its peak acceleration
//! is within the limit), a *descent* (ramp to a constant sink rate, for landing) and *rest*.
//! A goal given while moving first brakes, then flies the leg: stopping before turning keeps
//! the cable quiet, and every waypoint is flown to a standstill.

/// A reference state, paper frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefState {
    /// Position, m.
    pub p: [f64; 3],
    /// Velocity, m/s.
    pub v: [f64; 3],
    /// Acceleration, m/s².
    pub a: [f64; 3],
}

/// Kinematic limits for planning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Horizontal speed, m/s.
    pub speed_h_m_s: f64,
    /// Climb speed, m/s.
    pub speed_up_m_s: f64,
    /// Descent speed, m/s.
    pub speed_down_m_s: f64,
    /// Acceleration magnitude, m/s².
    pub accel_m_s2: f64,
    /// Jerk magnitude, m/s³.
    pub jerk_m_s3: f64,
    /// Shortest speed ramp, s.
    pub ramp_min_s: f64,
}

impl Limits {
    fn sane(&self) -> Self {
        let pos = |v: f64, d: f64| if v.is_finite() && v > 1e-3 { v } else { d };
        Self {
            speed_h_m_s: pos(self.speed_h_m_s, 1.0),
            speed_up_m_s: pos(self.speed_up_m_s, 0.5),
            speed_down_m_s: pos(self.speed_down_m_s, 0.5),
            accel_m_s2: pos(self.accel_m_s2, 1.0),
            jerk_m_s3: pos(self.jerk_m_s3, 1.0),
            ramp_min_s: if self.ramp_min_s.is_finite() {
                self.ramp_min_s.clamp(0.0, 30.0)
            } else {
                0.0
            },
        }
    }

    /// Ramp time for a speed change of `dv` (≥ 0): the longest of the acceleration bound,
    /// the jerk bound and the minimum ramp.
    pub fn ramp_time(&self, dv: f64) -> f64 {
        let dv = dv.abs();
        (1.875 * dv / self.accel_m_s2)
            .max((5.773_502_7 * dv / self.jerk_m_s3).sqrt())
            .max(self.ramp_min_s)
            .max(1e-3)
    }
}

// Minimum-jerk ramp shape s(τ), its derivative and its integral on τ ∈ [0, 1].
fn s(t: f64) -> f64 {
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}
fn ds(t: f64) -> f64 {
    30.0 * t * t * (1.0 - t) * (1.0 - t)
}
fn int_s(t: f64) -> f64 {
    t * t * t * t * (2.5 - 3.0 * t + t * t)
}

/// A 1-D rest-to-rest profile: ramp up to `v`, cruise, ramp down; length `v·(ta + tc)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RampCruise {
    v: f64,
    ta: f64,
    tc: f64,
}

impl RampCruise {
    fn plan(dist: f64, v_max: f64, lim: &Limits) -> Self {
        let ta = lim.ramp_time(v_max);
        if v_max * ta <= dist {
            return Self {
                v: v_max,
                ta,
                tc: dist / v_max - ta,
            };
        }
        // Too short to reach v_max: find v with v·T_a(v) = dist (monotone in v).
        let (mut lo, mut hi) = (0.0, v_max);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if mid * lim.ramp_time(mid) > dist {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let v = lo.max(1e-9);
        let ta = lim.ramp_time(v);
        Self {
            v,
            ta,
            tc: (dist / v - ta).max(0.0),
        }
    }

    fn duration(&self) -> f64 {
        2.0 * self.ta + self.tc
    }

    /// (distance, speed, acceleration) at t.
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        let (v, ta, tc) = (self.v, self.ta, self.tc);
        if t <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if t < ta {
            let u = t / ta;
            (v * ta * int_s(u), v * s(u), v * ds(u) / ta)
        } else if t < ta + tc {
            (v * ta * 0.5 + v * (t - ta), v, 0.0)
        } else if t < 2.0 * ta + tc {
            let w = t - ta - tc;
            let u = w / ta;
            (
                v * ta * 0.5 + v * tc + v * w - v * ta * int_s(u),
                v * (1.0 - s(u)),
                -v * ds(u) / ta,
            )
        } else {
            (v * (ta + tc), 0.0, 0.0)
        }
    }
}

/// Quintic p(t) = Σ cᵢ tⁱ per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Quintic {
    c: [[f64; 6]; 3],
    dur: f64,
}

impl Quintic {
    fn new(from: &RefState, to_p: [f64; 3], dur: f64) -> Self {
        let t = dur;
        let mut c = [[0.0; 6]; 3];
        for i in 0..3 {
            let (p0, v0, a0, p1) = (from.p[i], from.v[i], from.a[i], to_p[i]);
            // Boundary conditions p, v, a at 0 and (p1, 0, 0) at T.
            c[i][0] = p0;
            c[i][1] = v0;
            c[i][2] = 0.5 * a0;
            c[i][3] = (20.0 * (p1 - p0) - 12.0 * v0 * t - 3.0 * a0 * t * t) / (2.0 * t.powi(3));
            c[i][4] = (30.0 * (p0 - p1) + 16.0 * v0 * t + 3.0 * a0 * t * t) / (2.0 * t.powi(4));
            c[i][5] = (12.0 * (p1 - p0) - 6.0 * v0 * t - a0 * t * t) / (2.0 * t.powi(5));
        }
        Self { c, dur }
    }

    fn eval(&self, t: f64) -> RefState {
        let t = t.clamp(0.0, self.dur);
        let mut r = RefState::default();
        for i in 0..3 {
            let c = &self.c[i];
            r.p[i] = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
            r.v[i] = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
            r.a[i] = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
        }
        if t >= self.dur {
            r.v = [0.0; 3];
            r.a = [0.0; 3];
        }
        r
    }

    fn peak_accel(&self) -> f64 {
        (0..=32)
            .map(|k| norm(self.eval(self.dur * f64::from(k) / 32.0).a))
            .fold(0.0, f64::max)
    }

    fn jerk(&self, t: f64) -> [f64; 3] {
        let mut j = [0.0; 3];
        for (i, ji) in j.iter_mut().enumerate() {
            let c = &self.c[i];
            *ji = 6.0 * c[3] + t * (24.0 * c[4] + t * 60.0 * c[5]);
        }
        j
    }

    fn peak_jerk(&self) -> f64 {
        (0..=32)
            .map(|k| norm(self.jerk(self.dur * f64::from(k) / 32.0)))
            .fold(0.0, f64::max)
    }

    /// A brake from `from` to rest, stretched until the acceleration limit holds.
    fn brake(from: &RefState, lim: &Limits) -> Self {
        let v0 = norm(from.v);
        let a0 = norm(from.a);
        let mut dur = lim.ramp_time(v0).max((a0 / lim.jerk_m_s3) * 2.0);
        let bound = lim.accel_m_s2.max(a0) * 1.02;
        let jerk_bound = lim.jerk_m_s3 * 1.02;
        let mut q = Self::brake_with(from, dur);
        for _ in 0..24 {
            if q.peak_accel() <= bound && q.peak_jerk() <= jerk_bound {
                break;
            }
            dur *= 1.25;
            q = Self::brake_with(from, dur);
        }
        q
    }

    fn brake_with(from: &RefState, dur: f64) -> Self {
        // End where a symmetric deceleration would: p0 + v0·T/2 + a0·T²/12.
        let mut end = from.p;
        for (i, e) in end.iter_mut().enumerate() {
            *e += from.v[i] * dur / 2.0 + from.a[i] * dur * dur / 12.0;
        }
        Self::new(from, end, dur)
    }
}

/// Where a stop planned now from `from` comes to rest (the brake [`Trajectory::stop`]
/// would fly), m: the geofence's prediction (PX4 `GF_PREDICT`).
pub fn stopping_point(from: &RefState, lim: &Limits) -> [f64; 3] {
    if !(finite3(from.p) && finite3(from.v) && finite3(from.a)) {
        return from.p;
    }
    if norm(from.v) <= 1e-4 && norm(from.a) <= 1e-4 {
        return from.p;
    }
    let q = Quintic::brake(from, &lim.sane());
    q.eval(q.dur).p
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn finite3(v: [f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Segment {
    Rest {
        p: [f64; 3],
    },
    Leg {
        p0: [f64; 3],
        dir: [f64; 3],
        prof: RampCruise,
    },
    Brake(Quintic),
    Descend {
        p0: [f64; 3],
        v: f64,
        ta: f64,
    },
}

impl Segment {
    fn duration(&self) -> f64 {
        match self {
            Segment::Rest { .. } => 0.0,
            Segment::Leg { prof, .. } => prof.duration(),
            Segment::Brake(q) => q.dur,
            Segment::Descend { .. } => f64::INFINITY,
        }
    }

    fn eval(&self, t: f64) -> RefState {
        match *self {
            Segment::Rest { p } => RefState {
                p,
                ..RefState::default()
            },
            Segment::Leg { p0, dir, prof } => {
                let (d, v, a) = prof.eval(t);
                let mut r = RefState::default();
                for i in 0..3 {
                    r.p[i] = p0[i] + dir[i] * d;
                    r.v[i] = dir[i] * v;
                    r.a[i] = dir[i] * a;
                }
                r
            }
            Segment::Brake(q) => q.eval(t),
            Segment::Descend { p0, v, ta } => {
                let t = t.max(0.0);
                let (dz, vz, az) = if t < ta {
                    let u = t / ta;
                    (v * ta * int_s(u), v * s(u), v * ds(u) / ta)
                } else {
                    (v * ta * 0.5 + v * (t - ta), v, 0.0)
                };
                RefState {
                    p: [p0[0], p0[1], p0[2] - dz],
                    v: [0.0, 0.0, -vz],
                    a: [0.0, 0.0, -az],
                }
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Goal {
    Point([f64; 3], Limits),
    Descend(f64, Limits),
}

/// A planned reference: the running segment and, after a brake, the goal to fly next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory {
    seg: Segment,
    t0: f64,
    next: Option<Goal>,
}

impl Trajectory {
    /// At rest at `p` from time `t0`.
    pub fn rest(t0: f64, p: [f64; 3]) -> Self {
        Self {
            seg: Segment::Rest { p },
            t0,
            next: None,
        }
    }

    fn start_goal(&mut self, t0: f64, from: &RefState, goal: Goal) {
        self.t0 = t0;
        self.next = None;
        let moving = norm(from.v) > 1e-4 || norm(from.a) > 1e-4;
        if moving {
            let lim = match goal {
                Goal::Point(_, l) | Goal::Descend(_, l) => l.sane(),
            };
            self.seg = Segment::Brake(Quintic::brake(from, &lim));
            self.next = Some(goal);
            return;
        }
        self.seg = match goal {
            Goal::Point(target, lim) => Self::leg(from.p, target, &lim.sane()),
            Goal::Descend(v, lim) => {
                let lim = lim.sane();
                let v = if v.is_finite() && v > 1e-3 { v } else { 0.5 };
                Segment::Descend {
                    p0: from.p,
                    v,
                    ta: lim.ramp_time(v),
                }
            }
        };
    }

    fn leg(p0: [f64; 3], target: [f64; 3], lim: &Limits) -> Segment {
        let d = [target[0] - p0[0], target[1] - p0[1], target[2] - p0[2]];
        let dist = norm(d);
        if dist < 1e-6 || !dist.is_finite() {
            return Segment::Rest { p: target };
        }
        let dir = [d[0] / dist, d[1] / dist, d[2] / dist];
        let h = dir[0].hypot(dir[1]);
        let mut v = f64::INFINITY;
        if h > 1e-9 {
            v = v.min(lim.speed_h_m_s / h);
        }
        if dir[2] > 1e-9 {
            v = v.min(lim.speed_up_m_s / dir[2]);
        } else if dir[2] < -1e-9 {
            v = v.min(lim.speed_down_m_s / -dir[2]);
        }
        Segment::Leg {
            p0,
            dir,
            prof: RampCruise::plan(dist, v.min(1e3), lim),
        }
    }

    /// Fly from `from` (the reference at time `t0`) to `target` and stop there.
    /// A non-finite target or start is ignored (stop instead).
    pub fn goto(&mut self, t0: f64, from: &RefState, target: [f64; 3], lim: &Limits) {
        if !(finite3(from.p) && finite3(from.v) && finite3(from.a)) {
            *self = Self::rest(t0, self.eval(t0).p);
            return;
        }
        let target = if finite3(target) { target } else { from.p };
        self.start_goal(t0, from, Goal::Point(target, *lim));
    }

    /// Come to rest smoothly from `from`; hold where the stop ends.
    pub fn stop(&mut self, t0: f64, from: &RefState, lim: &Limits) {
        let moving = norm(from.v) > 1e-4 || norm(from.a) > 1e-4;
        if !(finite3(from.p) && finite3(from.v) && finite3(from.a)) {
            *self = Self::rest(t0, self.eval(t0).p);
        } else if moving {
            self.t0 = t0;
            self.seg = Segment::Brake(Quintic::brake(from, &lim.sane()));
            self.next = None;
        } else {
            *self = Self::rest(t0, from.p);
        }
    }

    /// Stop if moving, then sink at `speed_m_s` (positive down) indefinitely.
    pub fn descend(&mut self, t0: f64, from: &RefState, speed_m_s: f64, lim: &Limits) {
        if !(finite3(from.p) && finite3(from.v) && finite3(from.a)) {
            *self = Self::rest(t0, self.eval(t0).p);
            return;
        }
        self.start_goal(t0, from, Goal::Descend(speed_m_s, *lim));
    }

    /// Start the pending goal once the brake is over (keeps C² continuity: the goal starts
    /// exactly where and when the brake ends, at rest).
    fn advance(&mut self, t: f64) {
        if let Some(goal) = self.next {
            let end_t = self.t0 + self.seg.duration();
            if t >= end_t {
                let end = self.seg.eval(self.seg.duration());
                let at_rest = RefState {
                    p: end.p,
                    ..RefState::default()
                };
                self.start_goal(end_t, &at_rest, goal);
            }
        }
    }

    /// The reference at time `t` (advances past a finished brake).
    pub fn eval_mut(&mut self, t: f64) -> RefState {
        self.advance(t);
        self.eval(t)
    }

    /// The reference at time `t` without advancing.
    pub fn eval(&self, t: f64) -> RefState {
        self.seg.eval(t - self.t0)
    }

    /// True when the plan is over and the reference is at rest (never for a descent).
    pub fn finished(&self, t: f64) -> bool {
        self.next.is_none() && t - self.t0 >= self.seg.duration()
    }

    /// True while descending (or braking before a descent).
    pub fn descending(&self) -> bool {
        matches!(self.seg, Segment::Descend { .. }) || matches!(self.next, Some(Goal::Descend(..)))
    }

    /// Time at which the current segment ends (∞ for a descent), s.
    pub fn segment_end_s(&self) -> f64 {
        self.t0 + self.seg.duration()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> Limits {
        Limits {
            speed_h_m_s: 3.0,
            speed_up_m_s: 1.0,
            speed_down_m_s: 0.8,
            accel_m_s2: 1.0,
            jerk_m_s3: 1.0,
            ramp_min_s: 2.8,
        }
    }

    #[test]
    fn leg_ends_at_target_and_respects_speed() {
        let mut tr = Trajectory::rest(0.0, [0.0; 3]);
        tr.goto(0.0, &RefState::default(), [30.0, -4.0, 0.0], &lim());
        let mut vmax: f64 = 0.0;
        let mut t = 0.0;
        while !tr.finished(t) {
            let r = tr.eval_mut(t);
            vmax = vmax.max(norm(r.v));
            t += 0.01;
        }
        let end = tr.eval(t).p;
        assert!((end[0] - 30.0).abs() < 1e-9 && (end[1] + 4.0).abs() < 1e-9);
        assert!(vmax <= 3.0 + 1e-9 && vmax > 2.9, "{vmax}");
    }

    #[test]
    fn brake_is_continuous() {
        let from = RefState {
            p: [1.0, 2.0, 3.0],
            v: [2.0, -1.0, 0.5],
            a: [0.3, 0.0, -0.2],
        };
        let q = Quintic::brake(&from, &lim());
        let r0 = q.eval(0.0);
        for i in 0..3 {
            assert!((r0.p[i] - from.p[i]).abs() < 1e-12);
            assert!((r0.v[i] - from.v[i]).abs() < 1e-12);
            assert!((r0.a[i] - from.a[i]).abs() < 1e-12);
        }
        let r1 = q.eval(q.dur - 1e-9);
        assert!(norm(r1.v) < 1e-6 && norm(r1.a) < 1e-6);
        assert!(q.peak_accel() <= 1.02);
    }
}
