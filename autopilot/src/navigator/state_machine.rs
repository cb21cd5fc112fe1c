//! # The navigator: flight tasks and missions → smooth position setpoints
//!
//! Inputs each control tick ([`NavInputs`]): armed / landed (from the commander), the state
//! estimate (paper frame x north, y west, z up; SI), home (local, m), the latest offboard
//! setpoint, and the commander's edges ([`NavRequest`], [`SpeedRequest`]); plus the
//! [`MissionStore`] (read, and its current item advanced here).
//! Outputs ([`NavOutputs`]): the [`PositionSetpoint`] (position, velocity, acceleration
//! feed-forward, yaw) for the outer loop, the [`NavStatus`] for the commander, and the
//! MISSION_ITEM_REACHED / MISSION_CURRENT events.
//!
//! Every new task is planned from the last reference output (not from the measured
//! position), so the setpoint stays continuous in position, velocity and acceleration across
//! mode changes; the reference itself comes from [`Trajectory`] (minimum-jerk ramps,
//! ≤ `NAV_ACC_MAX`, ≥ `NAV_RAMP_MIN`; see that module for the slung-load reasoning).
//! Offboard setpoints are passed through (velocity-only axes integrated to a position).
//!
//! Mission items (lat/lon int 1e7 deg, frames GLOBAL(_INT) = AMSL, GLOBAL_RELATIVE_ALT(_INT)
//! = above home) are converted with the flat-earth projection of [`GeoOrigin`]:
//! - NAV_TAKEOFF: climb vertically to z (lat/lon ignored, as PX4 does for multicopters);
//! - NAV_WAYPOINT: fly there (vertically first if still near the ground), reached inside
//!   param2 (or `NAV_ACC_RAD`) horizontally and `NAV_ACC_ALT` vertically, then hold param1 s;
//! - NAV_LOITER_TIME: the same with param1 as loiter time; NAV_LOITER_UNLIM: hold forever;
//! - NAV_LAND: fly over the point (if given) at the current height, descend at
//!   `NAV_LAND_SPD` until landed; the mission ends there;
//! - NAV_RETURN_TO_LAUNCH: climb to `NAV_RTL_ALT`, fly to the closest safe point, land;
//!   the mission ends there;
//! - DO_CHANGE_SPEED: new speed from the next leg on;
//! - DO_JUMP (param1 target, param2 repeat count): while the item has jumped fewer times
//!   than its repeat count, go on at the target (the counter is the store's, see
//!   [`MissionStore::jumps_done`]); then go on with the next item. A repeat count of N thus
//!   flies the leg it closes N + 1 times (PX4, ArduPilot). The counters restart when a
//!   mission is started from its beginning (MISSION_START, or mission mode after it
//!   completed) and on DO_SET_MISSION_CURRENT's reset.
//!
//! Return (the Return task and NAV_RETURN_TO_LAUNCH) flies to the closest safe point:
//! home or the nearest rally point ([`Navigator::set_rally_points`]), horizontally from
//! where the return starts, as PX4's default `RTL_TYPE` 0 does; the ground there is taken at
//! home's height (flat world).
//!
//! MISSION_ITEM_REACHED is emitted for every item each time it is done, in order: when its
//! position is reached (before any hold), for DO items when applied (a DO_JUMP each time it
//! is passed), for landing items (the final NAV_LAND included) on touchdown. An item with
//! autocontinue = 0 pauses the mission after it.

use super::params::NavigatorParams;
use super::request::{mission_state, HoldTarget, NavRequest, NavStatus, SpeedRequest};
use super::trajectory::{Limits, RefState, Trajectory};
use crate::commander::command::{mav_cmd, mav_frame};
use crate::commander::offboard::OffboardSetpoint;
use crate::mission::{MissionItem, MissionStore};
use crate::types::{PositionSetpoint, VehicleState};
use hil_wire::GeoOrigin;

/// What the navigator reads each tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NavInputs {
    /// Armed (disarmed → idle, the setpoint follows the vehicle).
    pub armed: bool,
    /// Landed (commander's land detector).
    pub landed: bool,
    /// State estimate, paper frame.
    pub state: VehicleState,
    /// Home, local frame, m.
    pub home_m: [f64; 3],
    /// Latest fresh offboard setpoint.
    pub offboard: Option<OffboardSetpoint>,
    /// New task from the commander (edge).
    pub request: Option<NavRequest>,
    /// Speed change from the commander (edge).
    pub speed: Option<SpeedRequest>,
}

/// What the navigator produces each tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NavOutputs {
    /// The reference for the outer loop.
    pub setpoint: PositionSetpoint,
    /// False while idle (disarmed): the setpoint then just mirrors the vehicle.
    pub active: bool,
    /// Status for the commander and MISSION_CURRENT.
    pub status: NavStatus,
    /// MISSION_ITEM_REACHED(seq) to send.
    pub item_reached: Option<u16>,
    /// The current mission item changed: send MISSION_CURRENT.
    pub current_changed: Option<u16>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Route {
    pts: [[f64; 3]; 3],
    n: u8,
    idx: u8,
    descend: bool,
    radius_m: f64,
    speed_m_s: Option<f64>,
    started: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RouteState {
    Running,
    Arrived,
    Landed,
}

impl Route {
    fn new(pts: &[[f64; 3]], descend: bool, radius_m: f64, speed_m_s: Option<f64>) -> Self {
        let mut r = Self {
            pts: [[0.0; 3]; 3],
            n: 0,
            idx: 0,
            descend,
            radius_m,
            speed_m_s,
            started: false,
        };
        for p in pts.iter().take(3) {
            r.pts[usize::from(r.n)] = *p;
            r.n += 1;
        }
        r
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Start,
    Route { route: Route, hold_s: f64 },
    Holding { until_s: f64 },
    Paused,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct MissionExec {
    seq: u16,
    generation: u32,
    revision: u32,
    reset_revision: u32,
    phase: Phase,
    finished: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Task {
    Idle,
    Hold,
    HoldAt(Route),
    Takeoff(Route),
    Land(Route),
    Return(Route),
    Mission(MissionExec),
    Offboard,
}

/// The navigator.
#[derive(Debug, Clone)]
pub struct Navigator {
    params: NavigatorParams,
    origin: GeoOrigin,
    task: Task,
    traj: Trajectory,
    last_ref: RefState,
    last_t: f64,
    yaw_ref: f64,
    yaw_target: f64,
    speed_h: Option<f64>,
    speed_up: Option<f64>,
    speed_down: Option<f64>,
    mission_done_gen: Option<u32>,
    mission_started_gen: Option<u32>,
    /// Rally points, local frame, m (closest safe point for Return).
    rally_m: Vec<[f64; 3]>,
}

fn wrap_pi(a: f64) -> f64 {
    let two_pi = 2.0 * core::f64::consts::PI;
    let mut w = (a + core::f64::consts::PI) % two_pi;
    if w < 0.0 {
        w += two_pi;
    }
    w - core::f64::consts::PI
}

fn finite3(v: [f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Navigator {
    /// An idle navigator; `origin` is the geodetic position of the local origin.
    pub fn new(params: NavigatorParams, origin: GeoOrigin) -> Self {
        Self {
            params,
            origin,
            task: Task::Idle,
            traj: Trajectory::rest(0.0, [0.0; 3]),
            last_ref: RefState::default(),
            last_t: 0.0,
            yaw_ref: 0.0,
            yaw_target: 0.0,
            speed_h: None,
            speed_up: None,
            speed_down: None,
            mission_done_gen: None,
            mission_started_gen: None,
            rally_m: Vec::new(),
        }
    }

    /// The rally points (local frame, m) a return may fly to instead of home: the closest
    /// of home and these is chosen when the return starts. Non-finite points are ignored.
    pub fn set_rally_points(&mut self, points: &[[f64; 3]]) {
        self.rally_m.clear();
        self.rally_m
            .extend(points.iter().filter(|p| finite3(**p)).copied());
    }

    /// The point a return flies to from the last reference: home or the closest rally
    /// point (horizontal distance), at home's height.
    pub fn return_destination(&self, home: [f64; 3]) -> [f64; 3] {
        let r = self.last_ref.p;
        let d = |p: &[f64; 3]| (p[0] - r[0]).hypot(p[1] - r[1]);
        let mut best = home;
        for p in &self.rally_m {
            if d(p) < d(&best) {
                best = [p[0], p[1], home[2]];
            }
        }
        best
    }

    /// Replace the parameters (live tuning; applies from the next planned segment).
    pub fn set_params(&mut self, params: NavigatorParams) {
        self.params = params;
    }

    /// The parameters.
    pub fn params(&self) -> &NavigatorParams {
        &self.params
    }

    /// The geodetic origin used for mission items.
    pub fn origin(&self) -> &GeoOrigin {
        &self.origin
    }

    /// Where the reference would come to rest if a stop were planned now (None while
    /// idle), local frame, m: the geofence checks it too (`GF_PREDICT`), so a breach is
    /// acted on while the slung load can still be stopped outside the zone.
    pub fn stopping_point(&self) -> Option<[f64; 3]> {
        if self.task == Task::Idle {
            return None;
        }
        Some(super::trajectory::stopping_point(
            &self.last_ref,
            &self.limits(None),
        ))
    }

    /// The current horizontal cruise speed, m/s.
    pub fn cruise_speed_m_s(&self) -> f64 {
        self.limits(None).speed_h_m_s
    }

    fn limits(&self, speed_override: Option<f64>) -> Limits {
        self.params.limits(
            speed_override.or(self.speed_h).unwrap_or(f64::NAN),
            self.speed_up.unwrap_or(f64::NAN),
            self.speed_down.unwrap_or(f64::NAN),
        )
    }

    fn reset_to_vehicle(&mut self, now: f64, state: &VehicleState) {
        let p = if finite3(state.position_m) {
            state.position_m
        } else {
            self.last_ref.p
        };
        self.last_ref = RefState {
            p,
            ..RefState::default()
        };
        self.last_t = now;
        self.traj = Trajectory::rest(now, p);
        if state.euler_rad[2].is_finite() {
            self.yaw_ref = state.euler_rad[2];
            self.yaw_target = self.yaw_ref;
        }
    }

    fn apply_speed(&mut self, req: SpeedRequest) {
        let cap = |v: Option<f64>, max: f64| v.map(|v| v.min(max));
        match req {
            SpeedRequest::Horizontal(v) => self.speed_h = cap(v, self.params.max_speed_m_s),
            SpeedRequest::Climb(v) => self.speed_up = cap(v, self.params.max_speed_m_s),
            SpeedRequest::Descent(v) => self.speed_down = cap(v, self.params.max_speed_m_s),
        }
    }

    fn start_task(
        &mut self,
        req: NavRequest,
        inp: &NavInputs,
        store: &mut MissionStore,
        out: &mut NavOutputs,
    ) {
        let r = self.last_ref.p;
        let home = inp.home_m;
        let radius = self.params.accept_radius_m;
        self.task = match req {
            NavRequest::Idle => Task::Idle,
            NavRequest::Hold { target: None } => {
                let lim = self.limits(None);
                self.traj.stop(self.last_t, &self.last_ref, &lim);
                Task::Hold
            }
            NavRequest::Hold {
                target:
                    Some(HoldTarget {
                        position_m,
                        yaw_rad,
                        speed_m_s,
                    }),
            } => {
                if let Some(y) = yaw_rad.filter(|y| y.is_finite()) {
                    self.yaw_target = y;
                }
                if finite3(position_m) {
                    Task::HoldAt(Route::new(&[position_m], false, radius, speed_m_s))
                } else {
                    let lim = self.limits(None);
                    self.traj.stop(self.last_t, &self.last_ref, &lim);
                    Task::Hold
                }
            }
            NavRequest::Takeoff { altitude_m } => {
                let z = home[2]
                    + if altitude_m.is_finite() {
                        altitude_m
                    } else {
                        0.0
                    };
                Task::Takeoff(Route::new(&[[r[0], r[1], z]], false, radius, None))
            }
            NavRequest::Land => Task::Land(Route::new(&[], true, radius, None)),
            NavRequest::Return => Task::Return(self.return_route(home)),
            NavRequest::Offboard => Task::Offboard,
            NavRequest::Mission { start_seq } => {
                let gen = store.generation();
                let seq = match start_seq {
                    Some(s) => s,
                    None if self.mission_done_gen == Some(gen) => 0,
                    None => store.current(),
                };
                if start_seq.is_some() || self.mission_done_gen == Some(gen) {
                    // Started from the beginning (or again after completing): fresh
                    // DO_JUMP counters.
                    store.reset_jumps();
                }
                store.advance_to(seq);
                let seq = store.current();
                out.current_changed = Some(seq);
                self.mission_done_gen = None;
                self.mission_started_gen = Some(gen);
                Task::Mission(MissionExec {
                    seq,
                    generation: gen,
                    revision: store.current_revision(),
                    reset_revision: store.reset_revision(),
                    phase: Phase::Start,
                    finished: false,
                })
            }
        };
    }

    fn return_route(&self, home: [f64; 3]) -> Route {
        let r = self.last_ref.p;
        let radius = self.params.accept_radius_m;
        let dest = self.return_destination(home);
        let far = (r[0] - dest[0]).hypot(r[1] - dest[1]) > radius;
        if far {
            let z = r[2].max(home[2] + self.params.rtl_alt_m);
            Route::new(
                &[[r[0], r[1], z], [dest[0], dest[1], z]],
                true,
                radius,
                None,
            )
        } else {
            Route::new(&[], true, radius, None)
        }
    }

    /// Advance a route; plans its legs from the last reference.
    fn step_route(&mut self, route: &mut Route, now: f64, inp: &NavInputs) -> RouteState {
        let lim = self.limits(route.speed_m_s);
        if !route.started {
            route.started = true;
            if route.n > 0 {
                self.traj
                    .goto(self.last_t, &self.last_ref, route.pts[0], &lim);
            } else if route.descend {
                self.traj.descend(
                    self.last_t,
                    &self.last_ref,
                    self.params.land_speed_m_s,
                    &lim,
                );
            }
        }
        if self.traj.descending() {
            return if inp.landed {
                RouteState::Landed
            } else {
                RouteState::Running
            };
        }
        if route.idx >= route.n {
            return RouteState::Arrived;
        }
        if !self.traj.finished(now) {
            return RouteState::Running;
        }
        let pt = route.pts[usize::from(route.idx)];
        let v = inp.state.position_m;
        let horiz = (v[0] - pt[0]).hypot(v[1] - pt[1]);
        let vert = (v[2] - pt[2]).abs();
        if !(horiz <= route.radius_m && vert <= self.params.accept_alt_m) {
            return RouteState::Running;
        }
        route.idx += 1;
        let at_rest = RefState {
            p: self.traj.eval(now).p,
            ..RefState::default()
        };
        if route.idx < route.n {
            self.traj
                .goto(now, &at_rest, route.pts[usize::from(route.idx)], &lim);
            RouteState::Running
        } else if route.descend {
            self.traj
                .descend(now, &at_rest, self.params.land_speed_m_s, &lim);
            RouteState::Running
        } else {
            RouteState::Arrived
        }
    }

    fn item_target(&self, item: &MissionItem, home: [f64; 3], fallback: [f64; 3]) -> [f64; 3] {
        let xy = item
            .lat_lon_e7()
            .and_then(|(x, y)| self.origin.to_local_xy_e7(x, y))
            .unwrap_or([fallback[0], fallback[1]]);
        let z = f64::from(item.z);
        let z = if !z.is_finite() {
            fallback[2]
        } else if mav_frame::is_relative_alt(item.frame) {
            home[2] + z
        } else if mav_frame::is_amsl(item.frame) {
            self.origin.z_from_amsl(z)
        } else {
            fallback[2]
        };
        [xy[0], xy[1], z.max(home[2])]
    }

    /// Build the phase for the item at `ex.seq`.
    fn start_item(
        &mut self,
        ex: &mut MissionExec,
        item: &MissionItem,
        now: f64,
        inp: &NavInputs,
        out: &mut NavOutputs,
    ) {
        let home = inp.home_m;
        let r = self.last_ref.p;
        let p = &self.params;
        let radius = if item.command == mav_cmd::NAV_WAYPOINT
            && item.param2.is_finite()
            && item.param2 > 0.0
        {
            f64::from(item.param2)
        } else {
            p.accept_radius_m
        };
        let yaw_deg = f64::from(item.param4);
        match item.command {
            mav_cmd::NAV_WAYPOINT | mav_cmd::NAV_LOITER_TIME | mav_cmd::NAV_LOITER_UNLIM => {
                let tgt = self.item_target(item, home, r);
                let hold_s = match item.command {
                    mav_cmd::NAV_LOITER_UNLIM => f64::INFINITY,
                    _ if item.param1.is_finite() && item.param1 > 0.0 => f64::from(item.param1),
                    _ => 0.0,
                };
                if item.command == mav_cmd::NAV_WAYPOINT && yaw_deg.is_finite() {
                    // NED heading (deg) → paper yaw ψ, through the frames module.
                    self.yaw_target =
                        hil_wire::frames::paper_euler_from_ned([0.0, 0.0, yaw_deg.to_radians()])[2];
                }
                let low = r[2] - home[2] < p.mission_climb_first_m;
                let far = (tgt[0] - r[0]).hypot(tgt[1] - r[1]) > radius;
                let route = if low && far {
                    Route::new(&[[r[0], r[1], tgt[2]], tgt], false, radius, None)
                } else {
                    Route::new(&[tgt], false, radius, None)
                };
                ex.phase = Phase::Route { route, hold_s };
            }
            mav_cmd::NAV_TAKEOFF => {
                let tgt = self.item_target(item, home, r);
                let z = tgt[2].max(r[2]);
                ex.phase = Phase::Route {
                    route: Route::new(&[[r[0], r[1], z]], false, radius, None),
                    hold_s: 0.0,
                };
            }
            mav_cmd::NAV_LAND => {
                let route = match item.lat_lon_e7() {
                    Some(_) => {
                        let tgt = self.item_target(item, home, r);
                        Route::new(&[[tgt[0], tgt[1], r[2]]], true, radius, None)
                    }
                    None => Route::new(&[], true, radius, None),
                };
                ex.phase = Phase::Route { route, hold_s: 0.0 };
            }
            mav_cmd::NAV_RETURN_TO_LAUNCH => {
                ex.phase = Phase::Route {
                    route: self.return_route(home),
                    hold_s: 0.0,
                };
            }
            mav_cmd::DO_CHANGE_SPEED => {
                let v = item.param2;
                let value = if v == -2.0 {
                    Some(None)
                } else if v.is_finite() && v > 0.0 {
                    Some(Some(f64::from(v)))
                } else {
                    None
                };
                if let Some(value) = value {
                    let req = match item.param1 {
                        2.0 => SpeedRequest::Climb(value),
                        3.0 => SpeedRequest::Descent(value),
                        _ => SpeedRequest::Horizontal(value),
                    };
                    self.apply_speed(req);
                }
                out.item_reached = Some(ex.seq);
                ex.phase = Phase::Holding { until_s: now };
            }
            _ => {
                // Not flyable (validation keeps these out): skip it.
                ex.phase = Phase::Holding { until_s: now };
            }
        }
    }

    fn advance_item(
        &mut self,
        ex: &mut MissionExec,
        store: &mut MissionStore,
        out: &mut NavOutputs,
    ) {
        if ex.seq.saturating_add(1) < store.count() {
            ex.seq += 1;
            store.advance_to(ex.seq);
            out.current_changed = Some(ex.seq);
            ex.phase = Phase::Start;
        } else {
            ex.finished = true;
            self.mission_done_gen = Some(ex.generation);
        }
    }

    fn step_mission(
        &mut self,
        ex: &mut MissionExec,
        now: f64,
        inp: &NavInputs,
        store: &mut MissionStore,
        out: &mut NavOutputs,
    ) {
        // DO_SET_MISSION_CURRENT with reset: a completed mission becomes active again (at
        // the store's current item) while in mission mode.
        let reset = store.reset_revision() != ex.reset_revision;
        ex.reset_revision = store.reset_revision();
        let resume_completed = reset && ex.finished;
        if resume_completed
            || store.generation() != ex.generation
            || store.current_revision() != ex.revision
        {
            // New mission or a ground station set the current item: restart there.
            ex.generation = store.generation();
            ex.revision = store.current_revision();
            ex.seq = store.current();
            ex.phase = Phase::Start;
            ex.finished = false;
            self.mission_started_gen = Some(ex.generation);
            out.current_changed = Some(ex.seq);
            let lim = self.limits(None);
            self.traj.stop(self.last_t, &self.last_ref, &lim);
        }
        if store.count() == 0 {
            if !ex.finished {
                ex.finished = true;
                let lim = self.limits(None);
                self.traj.stop(self.last_t, &self.last_ref, &lim);
            }
            return;
        }
        if ex.finished {
            return;
        }
        match ex.phase {
            Phase::Start => match store.item(ex.seq).copied() {
                Some(item) if item.command == mav_cmd::DO_JUMP => {
                    out.item_reached = Some(ex.seq);
                    match item.jump() {
                        Some((target, repeat))
                            if store.jumps_done(ex.seq) < repeat && target < store.count() =>
                        {
                            store.note_jump(ex.seq);
                            ex.seq = target;
                            store.advance_to(target);
                            out.current_changed = Some(target);
                            ex.phase = Phase::Start;
                        }
                        _ => self.advance_item(ex, store, out),
                    }
                }
                Some(item) => {
                    self.start_item(ex, &item, now, inp, out);
                    if let Phase::Route { mut route, hold_s } = ex.phase {
                        // Plan the first leg now, from the last reference.
                        self.step_route(&mut route, now, inp);
                        ex.phase = Phase::Route { route, hold_s };
                    }
                }
                None => {
                    ex.finished = true;
                    self.mission_done_gen = Some(ex.generation);
                }
            },
            Phase::Route { mut route, hold_s } => match self.step_route(&mut route, now, inp) {
                RouteState::Running => ex.phase = Phase::Route { route, hold_s },
                RouteState::Arrived => {
                    out.item_reached = Some(ex.seq);
                    ex.phase = Phase::Holding {
                        until_s: now + hold_s,
                    };
                }
                RouteState::Landed => {
                    // Landing items end the mission.
                    out.item_reached = Some(ex.seq);
                    ex.finished = true;
                    self.mission_done_gen = Some(ex.generation);
                }
            },
            Phase::Holding { until_s } => {
                if now >= until_s {
                    let autocontinue = store.item(ex.seq).is_none_or(|i| i.autocontinue != 0);
                    if autocontinue {
                        self.advance_item(ex, store, out);
                    } else {
                        ex.phase = Phase::Paused;
                    }
                }
            }
            Phase::Paused => {}
        }
    }

    fn mission_state(&self, store: &MissionStore) -> u8 {
        let gen = store.generation();
        if store.count() == 0 {
            return mission_state::NO_MISSION;
        }
        match self.task {
            Task::Mission(ex) if ex.finished => mission_state::COMPLETE,
            Task::Mission(MissionExec {
                phase: Phase::Paused,
                ..
            }) => mission_state::PAUSED,
            Task::Mission(_) => mission_state::ACTIVE,
            _ if self.mission_done_gen == Some(gen) => mission_state::COMPLETE,
            _ if self.mission_started_gen == Some(gen) => mission_state::PAUSED,
            _ => mission_state::NOT_STARTED,
        }
    }

    fn offboard_ref(&mut self, dt: f64, sp: &OffboardSetpoint) -> RefState {
        let mut r = self.last_ref;
        for i in 0..3 {
            match (sp.position_m[i], sp.velocity_m_s[i]) {
                (Some(p), v) => {
                    r.p[i] = p;
                    r.v[i] = v.unwrap_or(0.0);
                }
                (None, Some(v)) => {
                    r.p[i] = self.last_ref.p[i] + v * dt;
                    r.v[i] = v;
                }
                (None, None) => r.v[i] = 0.0,
            }
            r.a[i] = sp.acceleration_m_s2[i].unwrap_or(0.0);
        }
        if let Some(y) = sp.yaw_rad {
            self.yaw_target = y;
        } else if let Some(rate) = sp.yaw_rate_rad_s {
            self.yaw_target = wrap_pi(self.yaw_ref + rate * dt);
        }
        r
    }

    /// One control tick at sim time `now_s`.
    pub fn step(&mut self, now_s: f64, inp: &NavInputs, store: &mut MissionStore) -> NavOutputs {
        let now = if now_s.is_finite() && now_s >= self.last_t {
            now_s
        } else {
            self.last_t
        };
        let dt = (now - self.last_t).clamp(0.0, 0.1);
        let mut out = NavOutputs::default();
        if let Some(s) = inp.speed {
            self.apply_speed(s);
        }
        if !inp.armed {
            self.task = Task::Idle;
        } else if let Some(req) = inp.request {
            if self.task == Task::Idle {
                self.reset_to_vehicle(self.last_t, &inp.state);
            }
            self.start_task(req, inp, store, &mut out);
        } else if self.task == Task::Idle {
            // Armed without a request: hold where we are.
            self.reset_to_vehicle(self.last_t, &inp.state);
            self.start_task(NavRequest::Hold { target: None }, inp, store, &mut out);
        }

        let mut status = NavStatus::default();
        let mut reference = None;
        match self.task {
            Task::Idle => {}
            Task::Hold => status.hold_settled = self.traj.finished(now),
            Task::HoldAt(mut route) => {
                status.hold_settled = self.step_route(&mut route, now, inp) == RouteState::Arrived;
                self.task = Task::HoldAt(route);
            }
            Task::Takeoff(mut route) => {
                status.takeoff_complete =
                    self.step_route(&mut route, now, inp) == RouteState::Arrived;
                self.task = Task::Takeoff(route);
            }
            Task::Land(mut route) => {
                self.step_route(&mut route, now, inp);
                self.task = Task::Land(route);
            }
            Task::Return(mut route) => {
                self.step_route(&mut route, now, inp);
                self.task = Task::Return(route);
            }
            Task::Mission(mut ex) => {
                self.step_mission(&mut ex, now, inp, store, &mut out);
                status.mission_complete = ex.finished;
                self.task = Task::Mission(ex);
            }
            Task::Offboard => {
                if let Some(sp) = inp.offboard {
                    reference = Some(self.offboard_ref(dt, &sp));
                } else {
                    // The commander leaves offboard when the stream stops; until then hold.
                    let lim = self.limits(None);
                    self.traj.stop(self.last_t, &self.last_ref, &lim);
                    self.task = Task::Hold;
                }
            }
        }

        let mut r = match (self.task, reference) {
            (Task::Idle, _) => {
                self.reset_to_vehicle(now, &inp.state);
                self.last_ref
            }
            (_, Some(r)) => {
                self.traj = Trajectory::rest(now, r.p);
                r
            }
            _ => self.traj.eval_mut(now),
        };
        status.landing =
            self.task != Task::Idle && self.task != Task::Offboard && self.traj.descending();
        if status.landing && inp.state.position_m[2].is_finite() {
            // Keep the landing reference from running away below a vehicle on the ground.
            r.p[2] = r.p[2].max(inp.state.position_m[2] - self.params.land_lead_m);
        }
        if !(finite3(r.p) && finite3(r.v) && finite3(r.a)) {
            r = RefState {
                p: self.last_ref.p,
                ..RefState::default()
            };
            self.traj = Trajectory::rest(now, r.p);
        }
        // Yaw: rate-limited toward the target.
        if self.task != Task::Idle && self.yaw_target.is_finite() {
            let err = wrap_pi(self.yaw_target - self.yaw_ref);
            let step = self.params.yaw_rate_max_rad_s * dt;
            self.yaw_ref = wrap_pi(self.yaw_ref + err.clamp(-step, step));
        }
        if !self.yaw_ref.is_finite() {
            self.yaw_ref = 0.0;
        }
        self.last_ref = r;
        self.last_t = now;
        status.mission_state = self.mission_state(store);
        out.setpoint = PositionSetpoint {
            position_m: r.p,
            velocity_m_s: r.v,
            acceleration_m_s2: r.a,
            yaw_rad: self.yaw_ref,
        };
        out.active = self.task != Task::Idle;
        out.status = status;
        out
    }
}
