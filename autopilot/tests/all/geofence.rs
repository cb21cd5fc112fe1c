//! Geofence: the breach test of the stored FENCE plan (zones, inclusion groups, distance
//! limits, boundaries), the breach monitor's edges, and the commander's `GF_ACTION` in
//! flight with PX4's numbering (Given / When / Then).

use autopilot::commander::geofence::{GeofenceEvent, GeofenceMonitor, CLEAR_AFTER_S};
use autopilot::commander::{
    mav_cmd, mav_frame, mav_result, Command, Commander, CommanderInputs, CommanderParams, Failsafe,
    FlightMode, GeofenceAction, GeofenceParams,
};
use autopilot::mission::fence::FenceZone;
use autopilot::mission::{
    mav_mission_type, FenceLimits, FenceViolation, Geofence, MissionItem, MissionStore,
};
use autopilot::navigator::{GeoOrigin, NavRequest};

const DT: f64 = 0.004;

/// A FENCE item at local (north, west) m.
fn fi(command: u16, north: f64, west: f64, p1: f32, p2: f32) -> MissionItem {
    let (x, y) = GeoOrigin::default().to_global_e7(north, west);
    MissionItem {
        frame: mav_frame::GLOBAL_INT,
        command,
        autocontinue: 1,
        param1: p1,
        param2: p2,
        x,
        y,
        mission_type: mav_mission_type::FENCE,
        ..MissionItem::default()
    }
}

fn polygon(command: u16, pts: &[(f64, f64)], group: f32) -> Vec<MissionItem> {
    pts.iter()
        .map(|&(n, w)| fi(command, n, w, pts.len() as f32, group))
        .collect()
}

fn fence(items: Vec<MissionItem>) -> Geofence {
    let mut items = items;
    for (i, it) in items.iter_mut().enumerate() {
        it.seq = i as u16;
    }
    // Through the store, as an upload would: the plan validates.
    let mut store = MissionStore::new(100);
    store.load(&items).expect("valid fence plan");
    Geofence::from_items(store.items(), &GeoOrigin::default()).expect("geometry")
}

const INC_POLY: u16 = mav_cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION;
const EXC_POLY: u16 = mav_cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION;
const INC_CIRCLE: u16 = mav_cmd::NAV_FENCE_CIRCLE_INCLUSION;
const EXC_CIRCLE: u16 = mav_cmd::NAV_FENCE_CIRCLE_EXCLUSION;

fn at(n: f64, w: f64, z: f64) -> [f64; 3] {
    [n, w, z]
}

#[test]
fn zones_exclusions_win_and_inclusions_hold_the_vehicle() {
    // Given: an inclusion square ±50 m, an exclusion L-shaped (concave) polygon, and an
    // exclusion circle of 5 m at (−30, 0).
    let mut items = polygon(
        INC_POLY,
        &[(-50.0, -50.0), (50.0, -50.0), (50.0, 50.0), (-50.0, 50.0)],
        0.0,
    );
    let l_shape = [
        (10.0, 0.0),
        (30.0, 0.0),
        (30.0, 20.0),
        (25.0, 20.0),
        (25.0, 5.0),
        (10.0, 5.0),
    ];
    items.extend(polygon(EXC_POLY, &l_shape, 0.0));
    items.push(fi(EXC_CIRCLE, -30.0, 0.0, 5.0, 0.0));
    let f = fence(items);
    assert_eq!(f.zones().len(), 3);
    let home = [0.0; 3];
    let none = FenceLimits::default();
    // Then: home is inside; the L's arms are excluded, its notch is not.
    assert_eq!(f.check(at(0.0, 0.0, 5.0), home, &none), None);
    assert_eq!(
        f.check(at(20.0, 2.0, 5.0), home, &none),
        Some(FenceViolation::InsideExclusion { seq: 4 })
    );
    assert_eq!(
        f.check(at(28.0, 15.0, 5.0), home, &none),
        Some(FenceViolation::InsideExclusion { seq: 4 })
    );
    assert_eq!(f.check(at(20.0, 15.0, 5.0), home, &none), None, "notch");
    // The circle (vertices and centres are int 1e7 degrees: ~1 cm).
    assert_eq!(
        f.check(at(-30.0, 4.9, 5.0), home, &none),
        Some(FenceViolation::InsideExclusion { seq: 10 })
    );
    assert_eq!(f.check(at(-30.0, 5.1, 5.0), home, &none), None);
    // Outside the inclusion square.
    assert_eq!(
        f.check(at(60.0, 0.0, 5.0), home, &none),
        Some(FenceViolation::OutsideInclusion)
    );
    // A non-finite position is not judged (the estimate-loss failsafe owns that).
    assert_eq!(f.check(at(f64::NAN, 0.0, 5.0), home, &none), None);
}

#[test]
fn inclusion_groups_and_distance_limits() {
    // Given group 0 = two overlapping circles (the lens between them), group 1 = a far
    // circle; no exclusion.
    let items = vec![
        fi(INC_CIRCLE, 0.0, 0.0, 10.0, 0.0),
        fi(INC_CIRCLE, 12.0, 0.0, 10.0, 0.0),
        fi(INC_CIRCLE, 100.0, 0.0, 5.0, 1.0),
    ];
    let f = fence(items);
    let home = [0.0, 0.0, 0.0];
    let none = FenceLimits::default();
    // Then inside every zone of group 0 (the lens), or inside group 1, is inside.
    assert_eq!(f.check(at(6.0, 0.0, 3.0), home, &none), None);
    assert_eq!(f.check(at(101.0, 0.0, 3.0), home, &none), None);
    // In one circle of group 0 only: outside.
    assert_eq!(
        f.check(at(-5.0, 0.0, 3.0), home, &none),
        Some(FenceViolation::OutsideInclusion)
    );
    // Distance limits (PX4 GF_MAX_HOR_DIST / GF_MAX_VER_DIST), without any zone too.
    let lim = FenceLimits {
        max_horizontal_m: 50.0,
        max_vertical_m: 20.0,
    };
    let empty = Geofence::empty();
    assert_eq!(empty.check(at(30.0, 40.0, 19.0), home, &lim), None);
    assert!(matches!(
        empty.check(at(30.0, 41.0, 5.0), home, &lim),
        Some(FenceViolation::MaxHorizontal { distance_m }) if (distance_m - 50.80).abs() < 0.01
    ));
    // Height above home, not above the origin.
    let high_home = [0.0, 0.0, 10.0];
    assert_eq!(empty.check(at(0.0, 0.0, 29.0), high_home, &lim), None);
    assert!(matches!(
        empty.check(at(0.0, 0.0, 31.0), high_home, &lim),
        Some(FenceViolation::MaxVertical { .. })
    ));
    // 0 disables a limit.
    assert_eq!(
        empty.check(at(1e4, 0.0, 1e3), home, &FenceLimits::default()),
        None
    );
    // The zone geometry is the projection of the items.
    let FenceZone::Circle {
        centre, radius_m, ..
    } = &f.zones()[1]
    else {
        panic!("circle")
    };
    assert!((centre[0] - 12.0).abs() < 0.02 && centre[1].abs() < 0.02);
    assert_eq!(*radius_m, 10.0);
}

#[test]
fn monitor_acts_once_per_breach_and_clears_after_a_second_inside() {
    let p = GeofenceParams::default();
    let v = FenceViolation::OutsideInclusion;
    let mut m = GeofenceMonitor::default();
    // On the ground a breach is no breach.
    assert_eq!(m.update(0.0, Some(v), false, &p), None);
    // Flying: the edge once, then quiet while it lasts.
    assert_eq!(
        m.update(0.1, Some(v), true, &p),
        Some(GeofenceEvent::Breached {
            violation: v,
            action: GeofenceAction::Hold
        })
    );
    assert_eq!(m.update(0.2, Some(v), true, &p), None);
    assert!(m.breached());
    // Back inside, out again within a second: no second action.
    assert_eq!(m.update(0.3, None, true, &p), None);
    assert_eq!(m.update(0.3 + CLEAR_AFTER_S / 2.0, Some(v), true, &p), None);
    // Inside for a second: cleared; the next breach acts again.
    assert_eq!(m.update(2.0, None, true, &p), None);
    assert_eq!(
        m.update(2.0 + CLEAR_AFTER_S, None, true, &p),
        Some(GeofenceEvent::Cleared)
    );
    assert!(matches!(
        m.update(4.0, Some(v), true, &p),
        Some(GeofenceEvent::Breached { .. })
    ));
    // GF_ACTION 0: nothing at all.
    let off = GeofenceParams {
        action: GeofenceAction::None,
        ..p
    };
    let mut m = GeofenceMonitor::default();
    assert_eq!(m.update(0.0, Some(v), true, &off), None);
}

/// A commander armed and flying at 5 m in `mode` with `GF_ACTION = action`.
struct Rig {
    c: Commander,
    inp: CommanderInputs,
    t: f64,
    texts: Vec<(u8, String)>,
    requests: Vec<NavRequest>,
}

impl Rig {
    fn flying(action: GeofenceAction) -> Self {
        let mut p = CommanderParams::default();
        p.geofence.action = action;
        let mut r = Self {
            c: Commander::new(p, GeoOrigin::default()),
            inp: CommanderInputs {
                state_valid: true,
                sim_link_alive: true,
                ..CommanderInputs::default()
            },
            t: 0.0,
            texts: Vec::new(),
            requests: Vec::new(),
        };
        r.run(0.6);
        let arm = Command::long(
            mav_cmd::COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        assert_eq!(
            r.c.handle_command(r.t, &arm).result(),
            Some(mav_result::ACCEPTED)
        );
        r.inp.state.position_m = [0.0, 0.0, 5.0];
        r.run(1.0);
        assert!(r.c.armed());
        r
    }

    fn run(&mut self, secs: f64) {
        for _ in 0..(secs / DT).ceil() as usize {
            self.t += DT;
            let out = self.c.step(self.t, &self.inp);
            self.texts.extend(
                out.status
                    .iter()
                    .map(|s| (s.severity, s.as_str().to_string())),
            );
            self.requests.extend(out.nav_request);
        }
    }

    fn breach(&mut self, v: Option<FenceViolation>, secs: f64) {
        self.c.note_geofence(v);
        self.run(secs);
    }
}

#[test]
fn gf_action_in_flight_as_px4_numbers_them() {
    let v = FenceViolation::InsideExclusion { seq: 4 };
    let cases = [
        (GeofenceAction::Warn, FlightMode::Hold, None, true),
        (
            GeofenceAction::Hold,
            FlightMode::Hold,
            Some(NavRequest::Hold { target: None }),
            true,
        ),
        (
            GeofenceAction::Return,
            FlightMode::Return,
            Some(NavRequest::Return),
            true,
        ),
        (
            GeofenceAction::Land,
            FlightMode::Land,
            Some(NavRequest::Land),
            true,
        ),
        (
            GeofenceAction::Terminate,
            FlightMode::Hold,
            Some(NavRequest::Idle),
            false,
        ),
    ];
    for (action, mode, request, armed) in cases {
        // Given a vehicle flying in Hold.
        let mut r = Rig::flying(action);
        r.requests.clear();
        // When it enters an exclusion zone.
        r.breach(Some(v), 0.2);
        // Then the action (once), a CRITICAL STATUSTEXT naming the zone.
        assert_eq!(r.c.mode(), mode, "{action:?}");
        assert_eq!(r.c.armed(), armed, "{action:?}");
        assert_eq!(r.requests.first().copied(), request, "{action:?}");
        let crit: Vec<&String> = r
            .texts
            .iter()
            .filter(|(s, t)| *s <= 2 && t.starts_with("Geofence breached"))
            .map(|(_, t)| t)
            .collect();
        assert_eq!(crit.len(), 1, "{action:?}: {:?}", r.texts);
        assert!(crit[0].contains("exclusion zone 4"), "{}", crit[0]);
        if matches!(action, GeofenceAction::Hold | GeofenceAction::Return) {
            let out = r.c.step(r.t + DT, &r.inp);
            assert_eq!(out.failsafe, Some(Failsafe::Geofence));
            assert_eq!(out.system_status, 5, "MAV_STATE_CRITICAL");
        }
    }
}

#[test]
fn breach_while_returning_does_not_interrupt_and_arming_outside_is_refused() {
    // Given a vehicle returning (battery, user) when it breaches with GF_ACTION hold.
    let mut r = Rig::flying(GeofenceAction::Hold);
    let rtl = Command::long(mav_cmd::NAV_RETURN_TO_LAUNCH, [0.0; 7]);
    assert_eq!(
        r.c.handle_command(r.t, &rtl).result(),
        Some(mav_result::ACCEPTED)
    );
    r.run(0.1);
    r.requests.clear();
    r.breach(Some(FenceViolation::OutsideInclusion), 0.5);
    // Then it keeps returning; the breach is reported.
    assert_eq!(r.c.mode(), FlightMode::Return);
    assert!(r.requests.is_empty(), "{:?}", r.requests);
    assert!(r
        .texts
        .iter()
        .any(|(_, t)| t == "Geofence breached: outside inclusion zone"));

    // Given a vehicle on the ground outside the fence: arming is refused (PX4).
    let mut g = Rig {
        c: Commander::new(CommanderParams::default(), GeoOrigin::default()),
        inp: CommanderInputs {
            state_valid: true,
            sim_link_alive: true,
            ..CommanderInputs::default()
        },
        t: 0.0,
        texts: Vec::new(),
        requests: Vec::new(),
    };
    g.breach(Some(FenceViolation::OutsideInclusion), 0.6);
    let arm = Command::long(
        mav_cmd::COMPONENT_ARM_DISARM,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    let o = g.c.handle_command(g.t, &arm);
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    assert_eq!(
        o.text().map(|t| t.as_str()),
        Some("Arming denied: outside geofence")
    );
    // Inside again: it arms.
    g.breach(None, 0.1);
    assert_eq!(
        g.c.handle_command(g.t, &arm).result(),
        Some(mav_result::ACCEPTED)
    );
}
