//! The assembled plant: rotors + disturbances + hybrid dynamics, driven by rotor commands.

use sim_bridge::disturbance::SwingKick;
use sim_bridge::params::PlantConfig;
use sim_bridge::plant::{InitialConditions, ModelKind, Plant, PlantError};

fn hover_command(cfg: &PlantConfig) -> [f64; 4] {
    let p = &cfg.physical;
    let per_rotor = (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2 / 4.0;
    [per_rotor / cfg.rotor.thrust_max_n; 4]
}

#[test]
fn hover_command_holds_a_hanging_hover_with_truth_filled() {
    for kind in [ModelKind::Full, ModelKind::Longitudinal] {
        // Given a hover start at 10 m and the trim command
        let cfg = PlantConfig::default();
        let mut plant = Plant::new(&cfg, kind, &InitialConditions::default()).unwrap();
        let cmd = hover_command(&cfg);
        // When stepped for 5 s
        for _ in 0..5000 {
            plant.step(&cmd);
        }
        // Then it stays put, taut, with the payload's weight on the cable
        let t = plant.truth();
        let p = &cfg.physical;
        assert!((plant.time_s() - 5.0).abs() < 1e-12);
        assert_eq!(t.time_s, plant.time_s());
        assert_eq!(plant.physics_dt_s(), 1e-3);
        assert!(
            (t.vehicle.position_m[2] - 10.0).abs() < 1e-9,
            "{:?}",
            t.vehicle
        );
        assert!((t.payload.position_m[2] - (10.0 - p.cable_length_m)).abs() < 1e-9);
        assert!(t.cable.taut && !t.vehicle.on_ground && !t.payload.on_ground);
        assert!((t.cable.tension_n - p.payload_mass_kg * p.gravity_m_s2).abs() < 1e-9);
        assert!(t.vehicle.acceleration_m_s2.iter().all(|a| a.abs() < 1e-9));
        let expected = (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2 / 4.0;
        assert!(t
            .rotor_thrust_n
            .iter()
            .all(|f| (f - expected).abs() < 1e-12));
        assert!(!t.fault && plant.fault().is_none());
    }
}

#[test]
fn take_off_from_the_ground_lifts_the_payload() {
    // Given both on the ground, payload lying 0.3 m behind (φ_l > 0 → −x)
    let cfg = PlantConfig::default();
    let ic = InitialConditions {
        position_m: [2.0, 1.0, 0.0],
        swing_rad: [0.0, (0.3_f64 / 0.7).asin()],
        on_ground: true,
        ..Default::default()
    };
    let mut plant = Plant::new(&cfg, ModelKind::Full, &ic).unwrap();
    let t0 = *plant.truth();
    assert!(t0.vehicle.on_ground && t0.payload.on_ground && !t0.cable.taut);
    assert!((t0.payload.position_m[0] - 1.7).abs() < 1e-12);
    assert_eq!(t0.payload.position_m[2], 0.0);
    // Vehicle on the ground: zero acceleration, so the IMU sees +g specific force
    assert_eq!(t0.vehicle.acceleration_m_s2, [0.0; 3]);
    // When the rotors run at 1.3 × the hover command for 2 s
    let cmd = hover_command(&cfg).map(|c| 1.3 * c);
    for _ in 0..2000 {
        plant.step(&cmd);
    }
    // Then the vehicle took off and the cable pulled the payload off the ground
    let t = plant.truth();
    assert!(!t.vehicle.on_ground && !t.payload.on_ground && t.cable.taut);
    assert_eq!(t.cable.snap_events, 1);
    assert!(t.cable.last_snap_time_s.unwrap() > 0.0);
    assert!(t.payload.position_m[2] > 1.0);
    assert!(t.cable.tension_n > 0.0);
}

#[test]
fn commands_are_clamped_and_nan_means_zero() {
    let cfg = PlantConfig::default();
    let mut plant = Plant::new(&cfg, ModelKind::Full, &InitialConditions::default()).unwrap();
    plant.step(&[f64::NAN, 2.0, -1.0, 0.5]);
    let f = plant.truth().rotor_thrust_n;
    let fmax = cfg.rotor.thrust_max_n;
    assert_eq!(f, [0.0, fmax, 0.0, 0.5 * fmax]);
    let t = plant.truth();
    assert!(t.vehicle.position_m.iter().all(|v| v.is_finite()));
}

#[test]
fn scheduled_and_direct_swing_kicks_reach_the_swing_rates() {
    // Given a kick of Δφ̇_l = 0.5 rad/s scheduled at 0.1005 s
    let mut cfg = PlantConfig::default();
    cfg.disturbance.swing_kicks = vec![SwingKick {
        time_s: 0.1005,
        delta_rate_rad_s: [0.0, 0.5],
    }];
    let mut plant = Plant::new(&cfg, ModelKind::Full, &InitialConditions::default()).unwrap();
    let cmd = hover_command(&cfg);
    for _ in 0..100 {
        plant.step(&cmd);
    }
    assert_eq!(plant.truth().payload.swing_rate_rad_s, [0.0, 0.0]);
    // When the step covering it is taken
    plant.step(&cmd);
    // Then the swing rate jumped by the kick
    assert!((plant.truth().payload.swing_rate_rad_s[1] - 0.5).abs() < 1e-12);
    // And a direct kick adds on top
    plant.apply_swing_kick([0.2, 0.0]);
    assert!((plant.truth().payload.swing_rate_rad_s[0] - 0.2).abs() < 1e-12);
}

#[test]
fn impossible_initial_conditions_are_clear_errors() {
    let cfg = PlantConfig::default();
    let low = InitialConditions {
        position_m: [0.0, 0.0, 0.5],
        ..Default::default()
    };
    let e = Plant::new(&cfg, ModelKind::Full, &low).unwrap_err();
    assert!(
        matches!(e, PlantError::InitialConditions(ref m) if m.contains("payload")),
        "{e}"
    );
    let lateral = InitialConditions {
        position_m: [0.0, 1.0, 10.0],
        ..Default::default()
    };
    let e = Plant::new(&cfg, ModelKind::Longitudinal, &lateral).unwrap_err();
    assert!(
        matches!(e, PlantError::InitialConditions(ref m) if m.contains("longitudinal")),
        "{e}"
    );
    let floating = InitialConditions {
        position_m: [0.0, 0.0, 5.0],
        on_ground: true,
        ..Default::default()
    };
    assert!(Plant::new(&cfg, ModelKind::Full, &floating).is_err());
    let nan = InitialConditions {
        yaw_rad: f64::NAN,
        ..Default::default()
    };
    assert!(Plant::new(&cfg, ModelKind::Full, &nan).is_err());
    let bad_cfg = PlantConfig {
        physics_rate_hz: 0.0,
        ..Default::default()
    };
    assert!(matches!(
        Plant::new(&bad_cfg, ModelKind::Full, &InitialConditions::default()),
        Err(PlantError::Config(_))
    ));
}

#[test]
fn longitudinal_kind_takes_off_and_lands_in_the_plane() {
    // Given a longitudinal start on the ground
    let cfg = PlantConfig::default();
    let ic = InitialConditions {
        position_m: [0.0, 0.0, 0.0],
        on_ground: true,
        ..Default::default()
    };
    let mut plant = Plant::new(&cfg, ModelKind::Longitudinal, &ic).unwrap();
    let hover = hover_command(&cfg);
    // When it climbs for 1.5 s then cuts the rotors
    for _ in 0..1500 {
        plant.step(&hover.map(|c| 1.3 * c));
    }
    assert!(plant.truth().cable.taut);
    for _ in 0..3000 {
        plant.step(&[0.0; 4]);
    }
    // Then it fell back: the cable went slack when the payload hit the ground, both landed
    let t = plant.truth();
    assert!(t.vehicle.on_ground && t.payload.on_ground && !t.cable.taut);
    assert!(t.cable.slack_events >= 1);
    assert!(t.cable.last_slack_time_s.unwrap() > 1.5);
    assert_eq!(t.vehicle.position_m[1], 0.0);
    assert_eq!(t.payload.position_m[1], 0.0);
}
