//! Parameter registry: table invariants, lookup, refused sets, typed config.

use autopilot::control::attitude::FeedForward;
use autopilot::estimation::eso::EsoDiscretisation;
use autopilot::params::{
    all_params, widen_f32, ControlConfig, OuterController, ParamError, ParamId, ParamKind,
    ParamRegistry, NAME_MAX_LEN, PARAMS,
};
use std::collections::HashSet;

const PREFIXES: &[&str] = &[
    "ADRC_", "PBC_", "ESO_", "CDKF_", "ATT_", "RATE_", "MIX_", "SCHED_", "VEH_", "PAY_", "CTRL_",
    "COM_", "FS_", "LND_", "MIS_", "NAV_", "HIL_", "BAT_", "SWING_", "SWE_", "GF_", "EKF2_",
];

#[test]
fn table_rows_are_well_formed() {
    // Given the static tables (control rows, then the EKF's), Then every name is a valid,
    // unique, prefixed MAVLink id and every default is acceptable for its own row.
    let mut seen = HashSet::new();
    for (i, d) in all_params().enumerate() {
        assert!(
            !d.name.is_empty() && d.name.len() <= NAME_MAX_LEN,
            "{}",
            d.name
        );
        assert!(
            d.name
                .chars()
                .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_'),
            "{}",
            d.name
        );
        assert!(PREFIXES.iter().any(|p| d.name.starts_with(p)), "{}", d.name);
        assert!(seen.insert(d.name), "duplicate {}", d.name);
        assert!(d.min <= d.default && d.default <= d.max, "{}", d.name);
        assert!(d.check(d.default).is_ok(), "{}", d.name);
        assert!(!d.description.is_empty());
        if d.kind == ParamKind::Int {
            assert_eq!(d.min.fract(), 0.0);
            assert_eq!(d.max.fract(), 0.0);
        }
        assert_eq!(ParamRegistry::index_of(d.name), Some(i));
    }
    assert_eq!(ParamId::ALL.len(), PARAMS.len());
    for (i, id) in ParamId::ALL.iter().enumerate() {
        assert_eq!(id.index(), i);
    }
}

#[test]
fn defaults_are_the_papers() {
    // Given a fresh registry, Then Tables 1–5 and the ERRATA choices are the defaults.
    let r = ParamRegistry::new();
    let expect = [
        ("ADRC_KP_X", 2.0),
        ("ADRC_KD_X", 1.0),
        ("ADRC_KP_Z", 2.0),
        ("ADRC_KD_Z", 1.0),
        ("PBC_KP_X", 1.0),
        ("PBC_KD_X", 0.6),
        ("PBC_KP_Z", 5.0),
        ("PBC_KD_Z", 1.7),
        ("ATT_LAM_ADRC", 10.0),
        ("ATT_LAM_PBC", 12.0),
        ("RATE_LAM_ADRC", 5.0),
        ("RATE_LAM_PBC", 5.0),
        ("ESO_OMEGA", 1000.0),
        ("ESO_METHOD", 0.0),
        ("ADRC_X_INPUT", 0.0),
        ("CDKF_R", 0.01),
        ("CDKF_QC", 0.25),
        ("ATT_FF", 0.0),
        ("MIX_ARM_LEN", 0.225),
        ("MIX_KQ", 0.016),
        ("MIX_THR_MAX", 10.0),
        ("SCHED_RATE_HZ", 250.0),
        ("VEH_MASS", 1.2),
        ("PAY_MASS", 0.5),
        ("PAY_CABLE_LEN", 0.7),
        ("VEH_IYY", 1.367e-2),
        ("VEH_IZZ", 2.586e-2),
        ("VEH_GRAVITY", 9.81),
    ];
    for (name, v) in expect {
        assert_eq!(r.value(name), Some(v), "{name}");
    }
    let c = ControlConfig::default();
    assert_eq!(c.outer, OuterController::Adrc);
    assert_eq!(c.eso_method, EsoDiscretisation::Current);
    assert_eq!(c.feed_forward, FeedForward::Kinematic);
    assert_eq!(c.rate_hz, 250);
    assert!((c.vehicle.hover_thrust_n() - 1.7 * 9.81).abs() < 1e-12);
}

#[test]
fn lookup_by_name_and_index_agree() {
    let r = ParamRegistry::new();
    assert_eq!(r.len(), all_params().count());
    for (i, def, v) in r.iter() {
        let (j, d2, v2) = r.by_name(def.name).unwrap();
        assert_eq!((i, def.name, v), (j, d2.name, v2));
        let (d3, v3) = r.by_index(i).unwrap();
        assert_eq!((d3.name, v3), (def.name, v));
    }
    assert!(r.by_index(all_params().count()).is_none());
    assert!(r.by_name("NOPE").is_none());
    // MAVLink ids are case-sensitive.
    assert!(r.by_name("adrc_kp_x").is_none());
}

#[test]
fn accepted_set_reports_old_and_new() {
    let mut r = ParamRegistry::new();
    let ch = r.set("ADRC_KP_X", 3.5).unwrap();
    assert_eq!(ch.old, 2.0);
    assert_eq!(ch.new, 3.5);
    assert_eq!(ch.index, ParamId::AdrcKpX.index());
    assert_eq!(r.value("ADRC_KP_X"), Some(3.5));
    assert_eq!(r.control_config().adrc_gains.kp[0], 3.5);
    // Bounds are inclusive.
    assert!(r.set("SCHED_RATE_HZ", 2000.0).is_ok());
    assert!(r.set("SCHED_RATE_HZ", 50.0).is_ok());
    assert_eq!(r.control_config().rate_hz, 50);
}

#[test]
fn refused_sets_change_nothing() {
    // Given a registry, When sets are refused for each reason, Then nothing changes.
    let mut r = ParamRegistry::new();
    let before = r.clone();
    assert!(matches!(
        r.set("NO_SUCH", 1.0),
        Err(ParamError::UnknownName(_))
    ));
    assert!(matches!(
        r.set("ADRC_KP_X", f64::NAN),
        Err(ParamError::NotFinite { .. })
    ));
    assert!(matches!(
        r.set("ADRC_KP_X", f64::INFINITY),
        Err(ParamError::NotFinite { .. })
    ));
    assert!(matches!(
        r.set("SCHED_RATE_HZ", 2001.0),
        Err(ParamError::OutOfRange { .. })
    ));
    assert!(matches!(
        r.set("SCHED_RATE_HZ", 49.0),
        Err(ParamError::OutOfRange { .. })
    ));
    assert!(matches!(
        r.set("SCHED_RATE_HZ", 250.5),
        Err(ParamError::NotInteger { .. })
    ));
    assert!(matches!(
        r.set("CTRL_OUTER", 3.0),
        Err(ParamError::OutOfRange { .. })
    ));
    assert!(matches!(
        r.set("ESO_METHOD", 0.5),
        Err(ParamError::NotInteger { .. })
    ));
    assert!(matches!(
        r.set("ADRC_KP_X", -1.0),
        Err(ParamError::OutOfRange { .. })
    ));
    assert!(matches!(
        r.set_index(all_params().count(), 1.0),
        Err(ParamError::UnknownIndex(_))
    ));
    assert_eq!(r, before);
    // All-or-nothing batch: one bad pair refuses the lot.
    let batch = [("ADRC_KP_X", 4.0), ("ATT_FF", 7.0)];
    assert!(r.set_all(batch.iter().copied()).is_err());
    assert_eq!(r, before);
    assert_eq!(r.set_all([("ADRC_KP_X", 4.0), ("ATT_FF", 2.0)]).unwrap(), 2);
    assert_eq!(r.control_config().feed_forward, FeedForward::CommandFilter);
}

#[test]
fn config_round_trips_through_the_registry() {
    // Given every control-core parameter moved off its default (to a valid value), When
    // the typed config is built and written back to a fresh registry, Then both registries
    // are identical — so the config covers every control parameter. (The commander and
    // navigator rows, from MIS_TAKEOFF_ALT on, have their own typed views; see below.)
    let mut r = ParamRegistry::new();
    let control_rows = ParamId::MisTakeoffAlt.index();
    for (i, def, _) in ParamRegistry::new().iter().take(control_rows) {
        let v = if def.max > def.default {
            if def.kind == ParamKind::Int {
                def.default + 1.0
            } else {
                def.default + 0.5 * (def.max - def.default).min(1.0)
            }
        } else {
            def.min
        };
        r.set_index(i, v).unwrap();
    }
    let c = r.control_config();
    assert_eq!(c.outer, OuterController::Pbc);
    let mut back = ParamRegistry::new();
    c.write_to(&mut back).unwrap();
    assert_eq!(back, r);
    assert!(c.validate().is_ok());
    // A hand-built bad config is refused.
    let mut bad = ControlConfig::default();
    bad.mixer.max_thrust_n = -1.0;
    assert!(bad.validate().is_err());
}

#[test]
fn per_controller_lambdas_are_selected() {
    let c = ControlConfig::default();
    assert_eq!(c.attitude_config(OuterController::Adrc).lambda_theta, 10.0);
    assert_eq!(c.attitude_config(OuterController::Pbc).lambda_theta, 12.0);
    assert_eq!(c.rate_config(OuterController::Pbc).lambda_omega, 5.0);
    assert_eq!(
        c.rate_config(OuterController::Adrc).inertia_kg_m2[1],
        1.367e-2
    );
    assert!((c.control_period_s() - 0.004).abs() < 1e-15);
}

#[test]
fn wire_floats_widen_to_their_decimal_value() {
    // Given values as a ground station sends them (f32), Then they are stored as the decimal
    // the user typed: the default echoed back is unchanged, and a 0.01 bound is reachable.
    assert_eq!(widen_f32(0.225), 0.225);
    assert_eq!(widen_f32(1.367e-2), 1.367e-2);
    let mut r = ParamRegistry::new();
    let before = r.clone();
    for (i, def, v) in before.iter() {
        r.set_f32(def.name, v as f32).unwrap();
        assert_eq!(r.by_index(i).unwrap().1, v, "{}", def.name);
    }
    assert_eq!(r, before);
    assert!(r.set_f32("ADRC_KP_X", 0.01).is_ok());
    assert_eq!(r.value("ADRC_KP_X"), Some(0.01));
    assert!(matches!(
        r.set_f32("ADRC_KP_X", f32::NAN),
        Err(ParamError::NotFinite { .. })
    ));
}

#[test]
fn commander_and_navigator_rows_feed_their_typed_views() {
    // Given every commander/navigator row moved off its default (to a valid value)
    let mut r = ParamRegistry::new();
    let first = ParamId::MisTakeoffAlt.index();
    for (i, def, _) in ParamRegistry::new().iter().skip(first) {
        let v = if def.kind == ParamKind::Int {
            if def.max > def.default {
                def.default + 1.0
            } else {
                def.min
            }
        } else {
            def.default + 0.5 * (def.max - def.default).min(1.0)
        };
        r.set_index(i, v).unwrap();
    }
    // Then the typed views carry the new values
    let c = r.commander_params();
    let n = r.navigator_params();
    assert_eq!(c.takeoff_alt_m, r.get(ParamId::MisTakeoffAlt));
    assert_eq!(c.land_trigger_s, r.get(ParamId::LndTrigTime));
    assert_eq!(
        c.gcs_action,
        autopilot::commander::GcsLossAction::Land,
        "FS_GCS_ACTION 3"
    );
    assert_eq!(n.cruise_speed_m_s, r.get(ParamId::NavSpeed));
    assert_eq!(n.land_lead_m, r.get(ParamId::NavLandLead));
    assert_ne!(c, autopilot::commander::CommanderParams::default());
    assert_ne!(n, autopilot::navigator::NavigatorParams::default());
}
