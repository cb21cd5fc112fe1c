//! Navigator: missions flown by a perfectly tracking vehicle reach every item in order,
//! the reference is continuous and within its limits, speeds and hold times are honoured,
//! and the residual swing of a slung pendulum after a leg is small (Given / When / Then).

use autopilot::commander::{mav_cmd, mav_frame};
use autopilot::mission::{mav_mission_type, MissionItem, MissionStore};
use autopilot::navigator::{
    mission_state, GeoOrigin, HoldTarget, NavInputs, NavOutputs, NavRequest, Navigator,
    NavigatorParams, SpeedRequest,
};
use autopilot::types::VehicleState;

const DT: f64 = 0.004; // 250 Hz control tick
const G: f64 = 9.81;
const OMEGA: f64 = 4.5; // pendulum ω of the slung load, rad/s

fn origin() -> GeoOrigin {
    GeoOrigin::default()
}

/// A mission item at a local (north, west) offset, z above home.
fn item(seq: u16, command: u16, north: f64, west: f64, z: f32) -> MissionItem {
    let o = origin();
    let (lat, lon) = o.to_global_e7(north, west);
    MissionItem {
        seq,
        frame: mav_frame::GLOBAL_RELATIVE_ALT_INT,
        command,
        current: 0,
        autocontinue: 1,
        param1: 0.0,
        param2: 0.0,
        param3: 0.0,
        param4: f32::NAN,
        x: lat,
        y: lon,
        z,
        mission_type: mav_mission_type::MISSION,
    }
}

/// A vehicle that tracks the reference perfectly, standing on flat ground at z = 0,
/// with a linear slung pendulum (φ̈ = −ω²φ − a_x/l) driven by the reference acceleration.
struct Sim {
    nav: Navigator,
    store: MissionStore,
    inp: NavInputs,
    t: f64,
    prev: Option<NavOutputs>,
    max_dp: f64,
    max_dv: f64,
    max_da: f64,
    max_acc: f64,
    max_speed_h: f64,
    max_swing: f64,
    swing: [f64; 2],
    reached: Vec<(u16, f64)>,
    current: Vec<(u16, f64)>,
    landed_for: f64,
}

impl Sim {
    fn new(items: &[MissionItem]) -> Self {
        let mut store = MissionStore::new(100);
        store.load(items).expect("valid mission");
        Self {
            nav: Navigator::new(NavigatorParams::default(), origin()),
            store,
            inp: NavInputs {
                armed: true,
                landed: true,
                ..NavInputs::default()
            },
            t: 0.0,
            prev: None,
            max_dp: 0.0,
            max_dv: 0.0,
            max_da: 0.0,
            max_acc: 0.0,
            max_speed_h: 0.0,
            max_swing: 0.0,
            swing: [0.0; 2],
            reached: Vec::new(),
            current: Vec::new(),
            landed_for: 0.0,
        }
    }

    fn step(&mut self, req: Option<NavRequest>) -> NavOutputs {
        self.inp.request = req;
        self.t += DT;
        let out = self.nav.step(self.t, &self.inp, &mut self.store);
        self.inp.speed = None;
        let sp = out.setpoint;
        for v in sp
            .position_m
            .iter()
            .chain(&sp.velocity_m_s)
            .chain(&sp.acceleration_m_s2)
        {
            assert!(v.is_finite());
        }
        if let Some(prev) = self.prev {
            let d = |a: [f64; 3], b: [f64; 3]| {
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
            };
            self.max_dp = self.max_dp.max(d(sp.position_m, prev.setpoint.position_m));
            self.max_dv = self
                .max_dv
                .max(d(sp.velocity_m_s, prev.setpoint.velocity_m_s));
            self.max_da = self
                .max_da
                .max(d(sp.acceleration_m_s2, prev.setpoint.acceleration_m_s2));
        }
        let a = sp.acceleration_m_s2;
        self.max_acc = self
            .max_acc
            .max((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt());
        self.max_speed_h = self
            .max_speed_h
            .max(sp.velocity_m_s[0].hypot(sp.velocity_m_s[1]));
        // Pendulum driven by the reference acceleration (semi-implicit Euler).
        let l = G / OMEGA / OMEGA;
        self.swing[1] += (-OMEGA * OMEGA * self.swing[0] - a[0] / l) * DT;
        self.swing[0] += self.swing[1] * DT;
        self.max_swing = self.max_swing.max(self.swing[0].abs());
        // Perfect tracking; the ground stops the vehicle at z = 0.
        let mut p = sp.position_m;
        let mut v = sp.velocity_m_s;
        if p[2] <= 0.0 {
            p[2] = 0.0;
            v[2] = v[2].max(0.0);
        }
        self.inp.state = VehicleState {
            position_m: p,
            velocity_m_s: v,
            ..VehicleState::default()
        };
        // Land detector stand-in: on the ground and still for 0.5 s.
        if p[2] < 0.05 && v[2].abs() < 0.1 {
            self.landed_for += DT;
        } else {
            self.landed_for = 0.0;
        }
        self.inp.landed = self.landed_for >= 0.5;
        if let Some(s) = out.item_reached {
            self.reached.push((s, self.t));
        }
        if let Some(s) = out.current_changed {
            self.current.push((s, self.t));
        }
        self.prev = Some(out);
        out
    }

    fn run_until(&mut self, limit_s: f64, mut done: impl FnMut(&NavOutputs) -> bool) -> bool {
        let end = self.t + limit_s;
        while self.t < end {
            let out = self.step(None);
            if done(&out) {
                return true;
            }
        }
        false
    }

    fn swing_amplitude(&self) -> f64 {
        (self.swing[0].powi(2) + (self.swing[1] / OMEGA).powi(2)).sqrt()
    }

    /// Continuity per tick: position moves at most v_max·dt, velocity at most a_max·dt,
    /// acceleration at most j_max·dt (with margin), and |a| ≤ NAV_ACC_MAX.
    fn assert_smooth(&self, v_max: f64) {
        let p = NavigatorParams::default();
        assert!(
            self.max_dp <= v_max * DT * 1.01 + 1e-9,
            "dp {}",
            self.max_dp
        );
        assert!(
            self.max_dv <= p.accel_max_m_s2 * DT * 1.05 + 1e-9,
            "dv {}",
            self.max_dv
        );
        assert!(
            self.max_da <= p.jerk_max_m_s3 * DT * 1.6 + 1e-9,
            "da {}",
            self.max_da
        );
        assert!(
            self.max_acc <= p.accel_max_m_s2 * 1.02,
            "a {}",
            self.max_acc
        );
    }
}

#[test]
fn mission_reaches_every_item_in_order_smoothly_with_speeds_and_holds_honoured() {
    // Given: take off to 5 m, a 30 m leg north, a corner with a 2 s hold, a 3 s loiter,
    // a speed change to 1.5 m/s, one more leg, then land.
    let mut wp2 = item(2, mav_cmd::NAV_WAYPOINT, 30.0, 10.0, 5.0);
    wp2.param1 = 2.0;
    wp2.param2 = 0.5;
    let mut loiter = item(3, mav_cmd::NAV_LOITER_TIME, 20.0, 10.0, 6.0);
    loiter.param1 = 3.0;
    let mut speed = item(4, mav_cmd::DO_CHANGE_SPEED, 0.0, 0.0, 0.0);
    speed.frame = mav_frame::MISSION;
    speed.param1 = 1.0;
    speed.param2 = 1.5;
    let items = [
        item(0, mav_cmd::NAV_TAKEOFF, 0.0, 0.0, 5.0),
        item(1, mav_cmd::NAV_WAYPOINT, 30.0, 0.0, 5.0),
        wp2,
        loiter,
        speed,
        item(5, mav_cmd::NAV_WAYPOINT, 5.0, 10.0, 5.0),
        item(6, mav_cmd::NAV_LAND, 0.0, 0.0, 0.0),
    ];
    let mut sim = Sim::new(&items);
    // When the mission is started from item 0 on the ground and flown.
    sim.step(Some(NavRequest::Mission { start_seq: Some(0) }));
    let mut after_speed_change = false;
    let mut max_speed_after: f64 = 0.0;
    let finished = sim.run_until(200.0, |out| {
        after_speed_change |= out.item_reached == Some(4);
        if after_speed_change {
            let v = out.setpoint.velocity_m_s;
            max_speed_after = max_speed_after.max(v[0].hypot(v[1]));
        }
        out.status.mission_complete
    });
    // Then every item is reached exactly once, in order, and the mission completes.
    assert!(finished, "reached {:?}", sim.reached);
    let seqs: Vec<u16> = sim.reached.iter().map(|r| r.0).collect();
    assert_eq!(seqs, vec![0, 1, 2, 3, 4, 5, 6]);
    let cur: Vec<u16> = sim.current.iter().map(|c| c.0).collect();
    assert_eq!(cur, vec![0, 1, 2, 3, 4, 5, 6]);
    assert_eq!(sim.store.current(), 6);
    assert!(sim.inp.landed);
    // Hold times: item 2 holds 2 s, item 3 loiters 3 s before the next item starts.
    let at = |v: &Vec<(u16, f64)>, s: u16| v.iter().find(|r| r.0 == s).unwrap().1;
    assert!(at(&sim.current, 3) - at(&sim.reached, 2) >= 2.0 - 1e-9);
    assert!(at(&sim.current, 3) - at(&sim.reached, 2) < 2.0 + 0.05);
    assert!(at(&sim.current, 4) - at(&sim.reached, 3) >= 3.0 - 1e-9);
    // Reference continuity and limits.
    sim.assert_smooth(3.0);
    assert!(sim.max_speed_h <= 3.0 + 1e-9 && sim.max_speed_h > 2.9);
    // After DO_CHANGE_SPEED 1.5 m/s the last leg (≈ 21 m) cruises at 1.5 m/s.
    assert!(
        max_speed_after <= 1.5 + 1e-9 && max_speed_after > 1.45,
        "{max_speed_after}"
    );
    let out = sim.prev.unwrap();
    assert_eq!(out.status.mission_state, mission_state::COMPLETE);
}

#[test]
fn change_speed_is_honoured_on_the_next_leg() {
    // Given a vehicle hovering at 5 m with DO_CHANGE_SPEED 1.5 m/s.
    let items = [item(0, mav_cmd::NAV_WAYPOINT, 40.0, 0.0, 5.0)];
    let mut sim = Sim::new(&items);
    sim.inp.speed = Some(SpeedRequest::Horizontal(Some(1.5)));
    sim.inp.state.position_m = [0.0, 0.0, 5.0];
    sim.inp.landed = false;
    sim.step(Some(NavRequest::Hold { target: None }));
    // When it flies the 40 m leg.
    sim.step(Some(NavRequest::Mission { start_seq: None }));
    assert!(sim.run_until(80.0, |o| o.item_reached == Some(0)));
    // Then it cruises at 1.5 m/s, never faster.
    assert!(
        sim.max_speed_h <= 1.5 + 1e-9 && sim.max_speed_h > 1.45,
        "{}",
        sim.max_speed_h
    );
    assert_eq!(sim.nav.cruise_speed_m_s(), 1.5);
    sim.assert_smooth(1.5);
}

#[test]
fn waypoint_from_the_ground_climbs_vertically_first() {
    // Given a vehicle on the ground and a mission whose first item is a waypoint 20 m away.
    let items = [item(0, mav_cmd::NAV_WAYPOINT, 20.0, 0.0, 4.0)];
    let mut sim = Sim::new(&items);
    sim.step(Some(NavRequest::Mission { start_seq: None }));
    // When flying: Then it leaves the ground straight up (no horizontal motion below 3.9 m).
    let mut max_x_low: f64 = 0.0;
    let ok = sim.run_until(60.0, |o| {
        if o.setpoint.position_m[2] < 3.9 {
            max_x_low = max_x_low.max(o.setpoint.position_m[0].abs());
        }
        o.item_reached == Some(0)
    });
    assert!(ok);
    assert!(max_x_low < 1e-6, "{max_x_low}");
    sim.assert_smooth(3.0);
}

#[test]
fn residual_swing_after_a_leg_is_small_for_the_slung_load() {
    // Given a vehicle hovering at 5 m with the payload at rest.
    let items = [item(0, mav_cmd::NAV_WAYPOINT, 30.0, 0.0, 5.0)];
    let mut sim = Sim::new(&items);
    sim.inp.state.position_m = [0.0, 0.0, 5.0];
    sim.inp.landed = false;
    sim.step(Some(NavRequest::Mission { start_seq: None }));
    // When it flies a 30 m leg at 3 m/s and stops.
    assert!(sim.run_until(60.0, |o| o.item_reached == Some(0)));
    sim.run_until(1.0, |_| false);
    // Then the pendulum's swing stayed below 7° and the residual swing is under 1°.
    let residual = sim.swing_amplitude().to_degrees();
    let peak = sim.max_swing.to_degrees();
    // A trapezoidal profile with the same limits (acceleration steps of 1 m/s² for 3 s,
    // cruise, −1 m/s² for 3 s) leaves the pendulum swinging much more.
    let l = G / OMEGA / OMEGA;
    let (mut phi, mut rate) = (0.0f64, 0.0f64);
    let mut t = 0.0;
    while t < 16.0 {
        let a = if t < 3.0 {
            1.0
        } else if (10.0..13.0).contains(&t) {
            -1.0
        } else {
            0.0
        };
        rate += (-OMEGA * OMEGA * phi - a / l) * DT;
        phi += rate * DT;
        t += DT;
    }
    let trapezoid = (phi * phi + (rate / OMEGA).powi(2)).sqrt().to_degrees();
    println!(
        "slung pendulum: peak swing {peak:.2}°, residual {residual:.3}° \
         (trapezoid at the same limits: residual {trapezoid:.2}°)"
    );
    assert!(peak < 7.0, "peak {peak}");
    assert!(residual < 1.0, "residual {residual}");
    assert!(residual < trapezoid / 5.0, "{residual} vs {trapezoid}");
}

#[test]
fn set_current_and_a_new_upload_redirect_a_running_mission() {
    // Given a mission of three far-apart waypoints, flying toward item 0.
    let items = [
        item(0, mav_cmd::NAV_WAYPOINT, 10.0, 0.0, 5.0),
        item(1, mav_cmd::NAV_WAYPOINT, 10.0, 10.0, 5.0),
        item(2, mav_cmd::NAV_WAYPOINT, 0.0, 10.0, 5.0),
    ];
    let mut sim = Sim::new(&items);
    sim.inp.state.position_m = [0.0, 0.0, 5.0];
    sim.inp.landed = false;
    sim.step(Some(NavRequest::Mission { start_seq: None }));
    sim.run_until(3.0, |_| false);
    // When a ground station sets item 2 as current (MISSION_SET_CURRENT).
    assert!(sim.store.set_current(2));
    // Then the navigator brakes smoothly and flies to item 2 without reaching 0 or 1.
    assert!(sim.run_until(60.0, |o| o.item_reached.is_some()));
    assert_eq!(sim.reached.iter().map(|r| r.0).collect::<Vec<_>>(), vec![2]);
    let p = sim.inp.state.position_m;
    assert!(
        (p[0] - 0.0).abs() < 1.0 && (p[1] - 10.0).abs() < 1.0,
        "{p:?}"
    );
    sim.assert_smooth(3.0);
    // When a new one-item mission is stored while flying: Then it restarts at its item 0.
    let mut last = item(0, mav_cmd::NAV_LOITER_UNLIM, 5.0, 5.0, 6.0);
    last.autocontinue = 0;
    sim.store.load(&[last]).unwrap();
    assert!(sim.run_until(60.0, |o| o.item_reached.is_some()));
    assert_eq!(sim.reached.last().map(|r| r.0), Some(0));
    // An unlimited loiter never completes.
    assert!(!sim.run_until(30.0, |o| o.status.mission_complete));
    assert_eq!(
        sim.prev.unwrap().status.mission_state,
        mission_state::ACTIVE
    );
}

#[test]
fn autocontinue_zero_pauses_after_the_item() {
    let mut first = item(0, mav_cmd::NAV_WAYPOINT, 5.0, 0.0, 5.0);
    first.autocontinue = 0;
    let items = [first, item(1, mav_cmd::NAV_WAYPOINT, 10.0, 0.0, 5.0)];
    let mut sim = Sim::new(&items);
    sim.inp.state.position_m = [0.0, 0.0, 5.0];
    sim.inp.landed = false;
    sim.step(Some(NavRequest::Mission { start_seq: None }));
    assert!(sim.run_until(30.0, |o| o.item_reached == Some(0)));
    // Then the mission waits at item 0 (PAUSED) and item 1 is never started.
    assert!(!sim.run_until(20.0, |o| o.current_changed.is_some()));
    assert_eq!(
        sim.prev.unwrap().status.mission_state,
        mission_state::PAUSED
    );
    assert!((sim.inp.state.position_m[0] - 5.0).abs() < 0.02); // 1e-7° ≈ 1 cm
}

#[test]
fn takeoff_hold_reposition_and_return_tasks() {
    // Given an armed vehicle on the ground, no mission.
    let mut sim = Sim::new(&[]);
    // When asked to take off to 3 m: Then it climbs at ≤ 1 m/s and reports completion.
    sim.step(Some(NavRequest::Takeoff { altitude_m: 3.0 }));
    let mut vz_max: f64 = 0.0;
    assert!(sim.run_until(30.0, |o| {
        vz_max = vz_max.max(o.setpoint.velocity_m_s[2]);
        o.status.takeoff_complete
    }));
    assert!((sim.inp.state.position_m[2] - 3.0).abs() < 0.5);
    assert!(vz_max <= 1.0 + 1e-9);
    // When repositioned 20 m north at 4 m: Then it flies there and settles.
    sim.step(Some(NavRequest::Hold {
        target: Some(HoldTarget {
            position_m: [20.0, 0.0, 4.0],
            yaw_rad: Some(0.5),
            speed_m_s: Some(2.0),
        }),
    }));
    // Interrupt half-way with a plain Hold: the reference brakes smoothly.
    sim.run_until(6.0, |_| false);
    let moving = sim.prev.unwrap().setpoint.velocity_m_s[0];
    assert!(moving > 0.5, "{moving}");
    sim.step(Some(NavRequest::Hold { target: None }));
    assert!(sim.run_until(20.0, |o| o.status.hold_settled));
    let stop_x = sim.inp.state.position_m[0];
    assert!(stop_x < 20.0);
    sim.assert_smooth(2.0);
    assert!((sim.prev.unwrap().setpoint.yaw_rad - 0.5).abs() < 1e-6);
    // When asked to return: Then it climbs to NAV_RTL_ALT (10 m), flies home, lands.
    sim.step(Some(NavRequest::Return));
    let mut z_max: f64 = 0.0;
    let mut landing_seen = false;
    // Touchdown: the landing reference sits NAV_LAND_LEAD (0.5 m) under the grounded vehicle.
    let touched_down = sim.run_until(120.0, |o| {
        z_max = z_max.max(o.setpoint.position_m[2]);
        landing_seen |= o.status.landing;
        o.status.landing && o.setpoint.position_m[2] <= -0.499
    });
    assert!(touched_down && landing_seen);
    sim.run_until(1.0, |_| false);
    assert!((z_max - 10.0).abs() < 0.01, "{z_max}");
    assert!(sim.inp.landed);
    let p = sim.inp.state.position_m;
    assert!(p[0].hypot(p[1]) < 1.0, "{p:?}");
    sim.assert_smooth(3.0);
}

#[test]
fn offboard_velocity_setpoints_are_integrated_and_leaving_offboard_is_smooth() {
    use autopilot::commander::OffboardSetpoint;
    let mut sim = Sim::new(&[]);
    sim.inp.state.position_m = [0.0, 0.0, 5.0];
    sim.inp.landed = false;
    sim.step(Some(NavRequest::Hold { target: None }));
    // Given a velocity-only stream of 1 m/s north.
    sim.inp.offboard = Some(OffboardSetpoint::from_type_mask(
        0b0000_1101_1100_0111,
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0; 3],
        0.0,
        0.0,
    ));
    sim.step(Some(NavRequest::Offboard));
    // When streamed for 2 s: Then the position reference advanced ≈ 2 m at z = 5.
    sim.run_until(2.0, |_| false);
    let sp = sim.prev.unwrap().setpoint;
    assert!((sp.position_m[0] - 2.0).abs() < 0.02, "{:?}", sp.position_m);
    assert!((sp.position_m[2] - 5.0).abs() < 1e-9);
    assert_eq!(sp.velocity_m_s[0], 1.0);
    // When the commander switches to Hold: Then the reference brakes without a jump.
    sim.max_dp = 0.0;
    sim.max_dv = 0.0;
    sim.step(Some(NavRequest::Hold { target: None }));
    assert!(sim.run_until(20.0, |o| o.status.hold_settled));
    assert!(sim.max_dp <= 1.0 * DT * 1.01 + 1e-9);
    assert!(sim.max_dv <= 1.0 * DT * 1.05 + 1e-9, "{}", sim.max_dv);
}

#[test]
fn garbage_inputs_never_produce_non_finite_setpoints() {
    // Given NaN positions, NaN targets and odd requests.
    let mut sim = Sim::new(&[item(0, mav_cmd::NAV_WAYPOINT, 1e6, -1e6, 5.0)]);
    let reqs = [
        NavRequest::Takeoff {
            altitude_m: f64::NAN,
        },
        NavRequest::Hold {
            target: Some(HoldTarget {
                position_m: [f64::NAN, 1.0, f64::INFINITY],
                yaw_rad: Some(f64::NAN),
                speed_m_s: Some(f64::NAN),
            }),
        },
        NavRequest::Mission {
            start_seq: Some(60_000),
        },
        NavRequest::Land,
        NavRequest::Return,
        NavRequest::Offboard,
        NavRequest::Idle,
    ];
    for (i, r) in reqs.iter().cycle().take(40).enumerate() {
        if i % 3 == 0 {
            sim.inp.state.position_m = [f64::NAN, 0.0, f64::INFINITY];
        }
        sim.inp.speed = Some(SpeedRequest::Horizontal(Some(f64::NAN)));
        let out = sim.step(Some(*r));
        assert!(out.setpoint.yaw_rad.is_finite());
        for _ in 0..50 {
            sim.step(None);
        }
    }
}

fn do_jump(seq: u16, target: u16, repeat: u16) -> MissionItem {
    let mut j = item(seq, mav_cmd::DO_JUMP, 0.0, 0.0, 0.0);
    j.frame = mav_frame::MISSION;
    j.param1 = f32::from(target);
    j.param2 = f32::from(repeat);
    j
}

#[test]
fn do_jump_repeats_its_leg_the_stated_times_then_lands() {
    // Given: take off, a two-waypoint leg (items 1, 2), DO_JUMP back to 1 with repeat
    // count 2, then land.
    let items = [
        item(0, mav_cmd::NAV_TAKEOFF, 0.0, 0.0, 4.0),
        item(1, mav_cmd::NAV_WAYPOINT, 8.0, 0.0, 4.0),
        item(2, mav_cmd::NAV_WAYPOINT, 8.0, 6.0, 4.0),
        do_jump(3, 1, 2),
        item(4, mav_cmd::NAV_LAND, 0.0, 0.0, 0.0),
    ];
    let mut sim = Sim::new(&items);
    // When the mission is flown from the start.
    sim.step(Some(NavRequest::Mission { start_seq: Some(0) }));
    assert!(sim.run_until(400.0, |o| o.status.mission_complete));
    // Then the leg is flown 1 + 2 = 3 times (PX4/ArduPilot: the jump is taken `repeat`
    // times), every pass reported, the final NAV_LAND reached on touchdown.
    let seqs: Vec<u16> = sim.reached.iter().map(|r| r.0).collect();
    assert_eq!(seqs, vec![0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4]);
    let cur: Vec<u16> = sim.current.iter().map(|c| c.0).collect();
    assert_eq!(cur, vec![0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4]);
    assert_eq!(sim.store.jumps_done(3), 2);
    assert!(sim.inp.landed);
    sim.assert_smooth(3.0);

    // When it is started again from the beginning: Then the counters start afresh (the
    // leg is flown three times again).
    sim.reached.clear();
    sim.inp.landed = true;
    sim.step(Some(NavRequest::Mission { start_seq: Some(0) }));
    assert_eq!(sim.store.jumps_done(3), 0);
    assert!(sim.run_until(400.0, |o| o.status.mission_complete));
    let passes = sim.reached.iter().filter(|r| r.0 == 2).count();
    assert_eq!(passes, 3);
}

#[test]
fn zero_repeat_jump_is_passed_and_reset_resumes_a_completed_mission() {
    // Given a jump with repeat count 0: it is reported and passed, never taken.
    let items = [
        item(0, mav_cmd::NAV_TAKEOFF, 0.0, 0.0, 3.0),
        do_jump(1, 0, 0),
        item(2, mav_cmd::NAV_WAYPOINT, 5.0, 0.0, 3.0),
    ];
    let mut sim = Sim::new(&items);
    sim.step(Some(NavRequest::Mission { start_seq: Some(0) }));
    assert!(sim.run_until(120.0, |o| o.status.mission_complete));
    let seqs: Vec<u16> = sim.reached.iter().map(|r| r.0).collect();
    assert_eq!(seqs, vec![0, 1, 2]);
    assert_eq!(
        sim.prev.unwrap().status.mission_state,
        mission_state::COMPLETE
    );
    // When a ground station resets the mission without moving the current item
    // (DO_SET_MISSION_CURRENT −1, reset 1) while in mission mode: Then the completed
    // mission is active again at its current item.
    sim.reached.clear();
    sim.store.reset_jumps();
    let out = sim.step(None);
    assert_eq!(out.status.mission_state, mission_state::ACTIVE);
    assert!(sim.run_until(120.0, |o| o.status.mission_complete));
    let seqs: Vec<u16> = sim.reached.iter().map(|r| r.0).collect();
    assert_eq!(seqs, vec![2]);
    // When it sets item 0 current: Then it flies from item 0 again.
    sim.reached.clear();
    assert!(sim.store.set_current(0));
    assert!(sim.run_until(120.0, |o| o.status.mission_complete));
    let seqs: Vec<u16> = sim.reached.iter().map(|r| r.0).collect();
    assert_eq!(seqs, vec![0, 1, 2]);
}

#[test]
fn return_flies_to_the_closest_of_home_and_the_rally_points() {
    // Given a vehicle hovering 40 m north at 5 m, home at the origin, rally points 30 m
    // north and 100 m south.
    let items = [item(0, mav_cmd::NAV_WAYPOINT, 40.0, 0.0, 5.0)];
    let mut sim = Sim::new(&items);
    sim.nav
        .set_rally_points(&[[30.0, 0.0, 8.0], [-100.0, 0.0, 8.0], [f64::NAN, 0.0, 0.0]]);
    sim.step(Some(NavRequest::Mission { start_seq: Some(0) }));
    assert!(sim.run_until(80.0, |o| o.item_reached == Some(0)));
    assert_eq!(sim.nav.return_destination([0.0; 3]), [30.0, 0.0, 0.0]);
    // When it returns: Then it lands at the 30 m rally point, not at home.
    sim.step(Some(NavRequest::Return));
    let mut min_x = f64::INFINITY;
    let landed = sim.run_until(120.0, |o| {
        min_x = min_x.min(o.setpoint.position_m[0]);
        o.status.landing && o.setpoint.position_m[2] < 0.05
    });
    assert!(landed);
    let p = sim.inp.state.position_m;
    assert!((p[0] - 30.0).abs() < 1.0 && p[1].abs() < 1.0, "{p:?}");
    assert!(min_x > 29.0, "{min_x}");
    // And with no rally points it goes home.
    sim.nav.set_rally_points(&[]);
    assert_eq!(sim.nav.return_destination([0.0; 3]), [0.0; 3]);
}
