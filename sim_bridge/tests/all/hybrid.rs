//! The hybrid plant: ground contact and the one-sided cable (take-off, landing, snaps,
//! slack events), at the model level with explicit inputs.

use sim_bridge::model::free::{norm3, relative, Contacts, FreeState};
use sim_bridge::model::full::FullState;
use sim_bridge::model::hybrid::HybridModel;
use sim_bridge::model::longitudinal::LongitudinalState;
use sim_bridge::model::{BodyInput, ModelKind, PhysicalParams};

const DT: f64 = 1e-3;

fn thrust(u1: f64) -> BodyInput {
    BodyInput {
        thrust_n: u1,
        ..Default::default()
    }
}

/// Both bodies resting on the ground, the payload `offset_x` m from the vehicle.
fn on_ground(p: &PhysicalParams, kind: ModelKind, offset_x: f64) -> HybridModel {
    let s = FreeState {
        vehicle_position_m: [0.0, 0.0, 0.0],
        payload_position_m: [offset_x, 0.0, 0.0],
        ..Default::default()
    };
    let c = Contacts {
        vehicle_on_ground: true,
        payload_on_ground: true,
    };
    HybridModel::slack(p, kind, s, c).unwrap()
}

fn take_off(kind: ModelKind, offset_x: f64) {
    // Given both bodies on the ground and thrust 1.2 × total weight
    let p = PhysicalParams::default();
    let mut m = on_ground(&p, kind, offset_x);
    let u = thrust(1.2 * (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2);
    let mut t = 0.0;
    let mut max_payload_z_while_slack: f64 = 0.0;
    // When stepped for 2 s
    for _ in 0..2000 {
        m.step(&u, DT, t).unwrap();
        t += DT;
        if !m.is_taut() {
            max_payload_z_while_slack =
                max_payload_z_while_slack.max(m.free_state().payload_position_m[2]);
        }
    }
    // Then the vehicle lifted off, the cable snapped taut once and the payload left the ground
    let f = m.free_state();
    assert!(!m.contacts().vehicle_on_ground);
    assert!(!m.contacts().payload_on_ground);
    assert!(m.is_taut());
    assert_eq!(m.events().snap_events, 1, "{:?}", m.events());
    assert_eq!(m.events().slack_events, 0);
    assert_eq!(max_payload_z_while_slack, 0.0);
    assert!(
        f.payload_position_m[2] > 1.0,
        "payload at {:?}",
        f.payload_position_m
    );
    // The snap happened when the vehicle had climbed to the cable length: with the vehicle
    // alone accelerating at a = (u1 − m_Q g)/m_Q, at √((l² − offset²))·... = h, t = √(2h/a).
    let a = (u.thrust_n - p.quad_mass_kg * p.gravity_m_s2) / p.quad_mass_kg;
    let h = (p.cable_length_m.powi(2) - offset_x * offset_x).sqrt();
    let t_snap = (2.0 * h / a).sqrt();
    let got = m.events().last_snap_time_s.unwrap();
    assert!(
        (got - t_snap).abs() < 2.0 * DT,
        "snap at {got}, expected {t_snap}"
    );
    assert!(m.events().last_snap_impulse_n_s > 0.0);
    assert!(m.outputs().tension_n > 0.0);
}

#[test]
fn take_off_lifts_the_payload_full_model() {
    take_off(ModelKind::Full, 0.0);
    take_off(ModelKind::Full, 0.3);
}

#[test]
fn take_off_lifts_the_payload_longitudinal_model() {
    take_off(ModelKind::Longitudinal, 0.0);
    take_off(ModelKind::Longitudinal, -0.4);
}

#[test]
fn weak_thrust_holds_vehicle_on_a_tether_without_chattering() {
    // Given the vehicle hovering at rest at the cable length above its payload on the ground,
    // with thrust enough for the vehicle but not for vehicle + payload
    let p = PhysicalParams::default();
    let l = p.cable_length_m;
    let s = FreeState {
        vehicle_position_m: [0.0, 0.0, l],
        ..Default::default()
    };
    let c = Contacts {
        vehicle_on_ground: false,
        payload_on_ground: true,
    };
    let mut m = HybridModel::slack(&p, ModelKind::Full, s, c).unwrap();
    let u = thrust(p.quad_mass_kg * p.gravity_m_s2 + 0.5 * p.payload_mass_kg * p.gravity_m_s2);
    // When stepped for 3 s
    for k in 0..3000 {
        m.step(&u, DT, k as f64 * DT).unwrap();
    }
    // Then the vehicle hangs on the cable above the payload, which stays on the ground
    let f = m.free_state();
    assert!(m.contacts().payload_on_ground);
    assert!(!m.is_taut());
    assert_eq!(m.events().snap_events, 0);
    assert!((f.vehicle_position_m[2] - l).abs() < 1e-9);
    assert!(f.vehicle_velocity_m_s[2].abs() < 1e-9);
    // And with thrust above the total weight it lifts the payload smoothly
    let u = thrust(1.05 * (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2);
    for k in 3000..5000 {
        m.step(&u, DT, k as f64 * DT).unwrap();
    }
    assert!(m.is_taut());
    assert!(!m.contacts().payload_on_ground);
    assert_eq!(m.events().snap_events, 1);
    assert!(m.events().last_snap_impulse_n_s < 0.01, "{:?}", m.events());
    assert!(m.free_state().payload_position_m[2] > 0.05);
}

#[test]
fn landing_lays_the_payload_down() {
    // Given a taut hover at 3 m with the payload hanging below
    let p = PhysicalParams::default();
    let mut s = FullState::default();
    s.q[2] = 3.0;
    let mut m = HybridModel::taut_full(&p, s).unwrap();
    let mut t = 0.0;
    let mut first_slack = None;
    // When a vertical-speed controller descends at 0.5 m/s and cuts thrust on touchdown
    for _ in 0..12_000 {
        let f = m.free_state();
        let mass = if m.contacts().payload_on_ground {
            p.quad_mass_kg
        } else {
            p.quad_mass_kg + p.payload_mass_kg
        };
        let u1 = if m.contacts().vehicle_on_ground {
            0.0
        } else {
            mass * (p.gravity_m_s2 + 4.0 * (-0.5 - f.vehicle_velocity_m_s[2]))
        };
        m.step(&thrust(u1), DT, t).unwrap();
        t += DT;
        if first_slack.is_none() && !m.is_taut() {
            first_slack = Some((t, m.free_state()));
        }
    }
    // Then the cable went slack when the payload reached the ground (vehicle ≈ l up) ...
    let (ts, fs) = first_slack.expect("cable never went slack");
    assert_eq!(m.events().slack_events, 1);
    assert_eq!(m.events().last_slack_time_s, Some(ts));
    assert!((fs.vehicle_position_m[2] - p.cable_length_m).abs() < 2e-3);
    // ... and both ended on the ground, the payload laid straight below, at rest
    let f = m.free_state();
    assert!(m.contacts().vehicle_on_ground && m.contacts().payload_on_ground);
    assert!(!m.is_taut());
    assert_eq!(m.outputs().tension_n, 0.0);
    assert_eq!(f.payload_position_m, [0.0, 0.0, 0.0]);
    assert_eq!(f.vehicle_position_m, [0.0, 0.0, 0.0]);
    assert_eq!(f.payload_velocity_m_s, [0.0; 3]);
    assert_eq!(f.vehicle_velocity_m_s, [0.0; 3]);
    assert_eq!(m.outputs().vehicle_acceleration_m_s2, [0.0; 3]);
}

/// Two airborne bodies at distance just under l, flying apart obliquely.
fn separating_pair() -> FreeState {
    FreeState {
        vehicle_position_m: [0.0, 0.0, 10.0],
        vehicle_velocity_m_s: [0.5, -0.2, 1.0],
        euler_rad: [0.1, -0.05, 0.3],
        euler_rate_rad_s: [0.2, 0.1, -0.1],
        payload_position_m: [-0.2, 0.1, 10.0 - 0.66],
        payload_velocity_m_s: [-0.6, 0.4, -1.5],
    }
}

fn momentum_across_snap(kind: ModelKind, g: f64) {
    let p = PhysicalParams {
        gravity_m_s2: g,
        ..Default::default()
    };
    let mut s = separating_pair();
    if kind == ModelKind::Longitudinal {
        for v in [
            &mut s.vehicle_position_m,
            &mut s.vehicle_velocity_m_s,
            &mut s.payload_position_m,
            &mut s.payload_velocity_m_s,
        ] {
            v[1] = 0.0;
        }
        s.euler_rad = [0.0, -0.05, 0.0];
        s.euler_rate_rad_s = [0.0, 0.1, 0.0];
    }
    // Given two free bodies flying apart, no thrust
    let mut m = HybridModel::slack(&p, kind, s, Contacts::default()).unwrap();
    let total_mass = p.quad_mass_kg + p.payload_mass_kg;
    let (r, rd) = relative(&s);
    let mut t = 0.0;
    // When stepped until the cable snaps taut
    while !m.is_taut() {
        let before = m.linear_momentum();
        m.step(&BodyInput::default(), DT, t).unwrap();
        t += DT;
        let after = m.linear_momentum();
        // Then every step (the snap included) changes momentum only by gravity's impulse
        let expected = [before[0], before[1], before[2] - total_mass * g * DT];
        for k in 0..3 {
            assert!(
                (after[k] - expected[k]).abs() < 1e-9,
                "axis {k}: {after:?} vs {expected:?}"
            );
        }
        assert!(t < 1.0, "no snap");
    }
    // and after the snap the relative velocity along the cable is zero, length exactly l
    let f = m.free_state();
    let (r1, rd1) = relative(&f);
    let d = norm3(&r1);
    assert!((d - p.cable_length_m).abs() < 1e-12);
    let radial = (r1[0] * rd1[0] + r1[1] * rd1[1] + r1[2] * rd1[2]) / d;
    assert!(radial.abs() < 1e-12, "radial {radial}");
    assert_eq!(m.events().snap_events, 1);
    assert!(m.events().last_snap_impulse_n_s > 0.0);
    let _ = (r, rd);
}

#[test]
fn snap_conserves_momentum_full_model() {
    momentum_across_snap(ModelKind::Full, 9.81);
    momentum_across_snap(ModelKind::Full, 0.0);
}

#[test]
fn snap_conserves_momentum_longitudinal_model() {
    momentum_across_snap(ModelKind::Longitudinal, 9.81);
    momentum_across_snap(ModelKind::Longitudinal, 0.0);
}

#[test]
fn snap_dissipates_exactly_the_relative_radial_kinetic_energy() {
    // Given no gravity, two bodies with a known separating velocity reaching l during a step
    let p = PhysicalParams {
        gravity_m_s2: 0.0,
        ..Default::default()
    };
    let l = p.cable_length_m;
    let s = FreeState {
        vehicle_position_m: [0.0, 0.0, 5.0],
        vehicle_velocity_m_s: [0.0, 0.0, 0.5],
        payload_position_m: [0.0, 0.0, 5.0 - l + 1e-4],
        payload_velocity_m_s: [0.3, 0.0, -0.5],
        ..Default::default()
    };
    let mut m = HybridModel::slack(&p, ModelKind::Full, s, Contacts::default()).unwrap();
    let e0 = m.total_energy();
    // When the step that reaches the cable length is taken
    m.step(&BodyInput::default(), DT, 0.0).unwrap();
    // Then it is taut and has lost ½ μ v_sep² (v_sep = 1 m/s along the cable)
    assert!(m.is_taut());
    let mu = p.quad_mass_kg * p.payload_mass_kg / (p.quad_mass_kg + p.payload_mass_kg);
    // (J = μ v_sep with v_sep ≈ 1 m/s; the lateral drift tilts the cable by ~1e-4 rad)
    let lost = e0 - m.total_energy();
    let j = m.events().last_snap_impulse_n_s;
    assert!((j - mu).abs() < 1e-3 * mu, "J = {j}");
    assert!(
        (lost - j * j / (2.0 * mu)).abs() < 1e-12,
        "lost {lost}, J²/2μ = {}",
        j * j / (2.0 * mu)
    );
}

#[test]
fn thrust_cut_in_flight_goes_slack_at_ground_and_is_reported() {
    // Given a taut hover at 5 m
    let p = PhysicalParams::default();
    let mut s = FullState::default();
    s.q[2] = 5.0;
    let mut m = HybridModel::taut_full(&p, s).unwrap();
    let mut t = 0.0;
    let mut min_tension = f64::INFINITY;
    let mut slack_seen_at = None;
    // When the thrust is cut for 2 s
    for _ in 0..2000 {
        m.step(&thrust(0.0), DT, t).unwrap();
        t += DT;
        min_tension = min_tension.min(m.outputs().tension_n);
        if slack_seen_at.is_none() && !m.is_taut() {
            slack_seen_at = Some(t);
        }
    }
    // Then the tension drops to zero in free fall (never negative) ...
    assert_eq!(min_tension, 0.0);
    // ... the cable goes slack when the payload hits the ground, counted and time-stamped ...
    let t_hit = (2.0 * (5.0 - p.cable_length_m) / p.gravity_m_s2).sqrt();
    let ev = *m.events();
    assert_eq!(ev.slack_events, 1);
    let ts = ev.last_slack_time_s.unwrap();
    assert_eq!(Some(ts), slack_seen_at);
    assert!(
        (ts - t_hit).abs() < 2.0 * DT,
        "slack at {ts}, payload impact at {t_hit}"
    );
    // ... and the vehicle crashes onto the ground
    assert!(m.contacts().vehicle_on_ground);
    assert!(ev.slack_duration_s > 0.5);
}

#[test]
fn thrust_toward_the_payload_makes_the_cable_slack_in_the_air() {
    // Given the vehicle upside down (roll = 180°) above its hanging payload, thrust on
    let p = PhysicalParams::default();
    let mut s = FullState::default();
    s.q[2] = 20.0;
    s.q[5] = std::f64::consts::PI;
    let mut m = HybridModel::taut_full(&p, s).unwrap();
    // When one step is taken
    m.step(&thrust(5.0), DT, 0.0).unwrap();
    // Then the cable went slack in the air, at the step boundary t = 0, and it is reported
    assert!(!m.is_taut());
    assert_eq!(m.events().slack_events, 1);
    assert_eq!(m.events().last_slack_time_s, Some(0.0));
    assert_eq!(m.outputs().tension_n, 0.0);
    assert!(!m.contacts().vehicle_on_ground && !m.contacts().payload_on_ground);
    let (r, _) = relative(&m.free_state());
    assert!(norm3(&r) < p.cable_length_m);
}

#[test]
fn payload_thrown_over_the_top_goes_slack_then_snaps_back() {
    // Given a hover and a kick that sends the payload up but not round the loop
    let p = PhysicalParams::default();
    let mut s = FullState::default();
    s.q[2] = 30.0;
    let hover = thrust((p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2);
    let mut m = HybridModel::taut_full(&p, s).unwrap();
    m.add_swing_rate([0.0, 8.0]);
    let mut t = 0.0;
    for _ in 0..3000 {
        m.step(&hover, DT, t).unwrap();
        t += DT;
    }
    // Then the cable went slack near the top and snapped taut again, both reported in order
    let ev = m.events();
    assert!(ev.slack_events >= 1, "{ev:?}");
    assert!(ev.snap_events >= 1, "{ev:?}");
    assert!(ev.last_snap_time_s.unwrap() > ev.last_slack_time_s.unwrap() || !m.is_taut());
}

#[test]
fn longitudinal_slack_phases_stay_in_the_plane() {
    // Given a longitudinal hover with a large kick (payload goes slack) and a y-wind
    let p = PhysicalParams::default();
    let s = LongitudinalState {
        q: [0.0, 30.0, 0.0, 0.0],
        qd: [0.0; 4],
    };
    let mut m = HybridModel::taut_longitudinal(&p, s).unwrap();
    m.add_swing_rate([3.0, 8.0]);
    let u = BodyInput {
        thrust_n: (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2,
        torque_body_nm: [0.1, 0.001, 0.1],
        force_vehicle_n: [0.0, 1.0, 0.0],
        force_payload_n: [0.0, 1.0, 0.0],
    };
    let mut t = 0.0;
    for _ in 0..3000 {
        m.step(&u, DT, t).unwrap();
        t += DT;
        let f = m.free_state();
        // Then nothing ever leaves the x–z plane
        assert_eq!(f.vehicle_position_m[1], 0.0);
        assert_eq!(f.payload_position_m[1], 0.0);
        assert_eq!(f.euler_rad[0], 0.0);
        assert_eq!(f.euler_rad[2], 0.0);
    }
    assert!(m.events().slack_events >= 1);
}

#[test]
fn a_non_finite_input_is_rejected_and_leaves_the_state_unchanged() {
    // Given a taut hover
    let p = PhysicalParams::default();
    let mut s = FullState::default();
    s.q[2] = 10.0;
    let mut m = HybridModel::taut_full(&p, s).unwrap();
    let before = m;
    // When a step is asked with a NaN force
    let u = BodyInput {
        force_payload_n: [f64::NAN, 0.0, 0.0],
        ..thrust(10.0)
    };
    let r = m.step(&u, DT, 0.0);
    // Then it is an error and nothing changed
    assert_eq!(r, Err(sim_bridge::model::ModelError::NonFinite));
    assert_eq!(m, before);
}

#[test]
fn gimbal_lock_is_reported_not_integrated() {
    // Given a body at 90° pitch with yaw rate
    let p = PhysicalParams::default();
    let mut s = FullState::default();
    s.q[2] = 10.0;
    s.q[6] = std::f64::consts::FRAC_PI_2;
    s.qd[7] = 0.5;
    let r = HybridModel::taut_full(&p, s);
    assert_eq!(r.err(), Some(sim_bridge::model::ModelError::GimbalLock));
}
