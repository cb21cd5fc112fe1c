//! How the observer structure, its bandwidths and the swing filter's process noise are
//! selected (`ESO_MODE`, `ESO_OMEGA*`, `ESO_TD_LPF`, `CDKF_QC_EST`, the state's
//! [`StateSource`]), and that switching the source in flight is bumpless.

use autopilot::estimation::eso::EsoStructure;
use autopilot::params::{ControlConfig, EsoMode, ParamError, ParamRegistry};
use autopilot::scheduler::{ControlInput, FlightControl};
use autopilot::types::{PositionSetpoint, StateSource, VehicleState};

#[test]
fn defaults_keep_the_paper_on_an_exact_state_and_select_the_reduced_eso_on_an_estimate() {
    // Given a fresh registry
    let cfg = ControlConfig::default();
    assert_eq!(cfg.eso_mode, EsoMode::Auto);
    // When the state is exact (sensing `ideal`)
    let exact = cfg.adrc_config(0.004, StateSource::Exact);
    // Then the ADRC runs the paper's full ESO at Ω = 1000 rad/s on every axis, no filter,
    // and the CDKF the paper's q_c = 0.25
    assert_eq!(exact.eso_structure, EsoStructure::Full);
    assert_eq!(exact.eso_bandwidth_rad_s, [1000.0; 3]);
    assert_eq!(exact.td_filter_hz, 0.0);
    assert_eq!(
        cfg.cdkf_params(StateSource::Exact).process_noise_density,
        0.25
    );
    // When the state is an estimate
    let est = cfg.adrc_config(0.004, StateSource::Estimate);
    // Then the reduced-order ESO at ESO_OMEGA_XY / ESO_OMEGA_Z = 20 rad/s, CDKF_QC_EST
    assert_eq!(est.eso_structure, EsoStructure::Reduced);
    assert_eq!(est.eso_bandwidth_rad_s, [20.0; 3]);
    assert_eq!(est.td_filter_hz, 0.0);
    assert_eq!(
        cfg.cdkf_params(StateSource::Estimate).process_noise_density,
        0.02
    );
}

#[test]
fn eso_mode_forces_a_structure_and_bandwidths_follow_the_source() {
    let mut reg = ParamRegistry::new();
    reg.set("ESO_OMEGA_XY", 35.0).unwrap();
    reg.set("ESO_OMEGA_Z", 12.0).unwrap();
    reg.set("ESO_TD_LPF", 8.0).unwrap();
    for (mode, exact_structure, est_structure) in [
        (0.0, EsoStructure::Full, EsoStructure::Reduced),
        (1.0, EsoStructure::Full, EsoStructure::Full),
        (2.0, EsoStructure::Reduced, EsoStructure::Reduced),
    ] {
        reg.set("ESO_MODE", mode).unwrap();
        let cfg = reg.control_config();
        let exact = cfg.adrc_config(0.002, StateSource::Exact);
        let est = cfg.adrc_config(0.002, StateSource::Estimate);
        assert_eq!(exact.eso_structure, exact_structure, "mode {mode}");
        assert_eq!(est.eso_structure, est_structure, "mode {mode}");
        // ESO_OMEGA (and no filter) on an exact state; the per-axis values on an estimate
        assert_eq!(exact.eso_bandwidth_rad_s, [1000.0; 3]);
        assert_eq!(exact.td_filter_hz, 0.0);
        assert_eq!(est.eso_bandwidth_rad_s, [35.0, 35.0, 12.0]);
        assert_eq!(est.td_filter_hz, 8.0);
        assert!(exact.validate().is_ok() && est.validate().is_ok());
        // and the typed config round-trips through the registry
        let mut back = ParamRegistry::new();
        cfg.write_to(&mut back).unwrap();
        assert_eq!(back.control_config(), cfg);
    }
}

#[test]
fn out_of_range_eso_parameters_are_refused_and_change_nothing() {
    let mut reg = ParamRegistry::new();
    let before = reg.clone();
    for (name, v) in [
        ("ESO_MODE", 3.0),
        ("ESO_MODE", 0.5),
        // below the swing frequency the x/y loop is unstable (tests/eso_stability.rs)
        ("ESO_OMEGA_XY", 5.0),
        ("ESO_OMEGA_XY", 2000.0),
        ("ESO_OMEGA_Z", 0.5),
        ("ESO_TD_LPF", -1.0),
        ("ESO_TD_LPF", f64::NAN),
        ("CDKF_QC_EST", 0.0),
    ] {
        let err = reg.set(name, v).unwrap_err();
        assert!(
            matches!(
                err,
                ParamError::OutOfRange { .. }
                    | ParamError::NotInteger { .. }
                    | ParamError::NotFinite { .. }
            ),
            "{name} = {v}: {err}"
        );
    }
    assert_eq!(reg, before);
}

/// A vehicle held still off its setpoint (a consistent state: position constant, velocity
/// zero), so the observers converge to the disturbance that balances the command.
fn hover() -> (VehicleState, PositionSetpoint) {
    let state = VehicleState {
        position_m: [1.2, -2.1, 10.3],
        ..VehicleState::default()
    };
    let sp = PositionSetpoint {
        position_m: [1.0, -2.0, 10.0],
        ..PositionSetpoint::default()
    };
    (state, sp)
}

#[test]
fn switching_the_state_source_in_flight_is_bumpless() {
    // Given a flight control that has run on the exact state for a while
    let mut fc = FlightControl::new(&ControlConfig::default()).unwrap();
    let (state, sp) = hover();
    let mut t = 0.0;
    let mut last = None;
    for _ in 0..500 {
        let out = fc.tick(&ControlInput {
            time_s: t,
            state,
            swing: None,
            imu: None,
            setpoint: sp,
        });
        t += 0.004;
        last = Some(out);
    }
    let before = last.unwrap();
    let td_before = fc.total_disturbance();
    // When the source becomes an estimate (reduced ESO, other bandwidths, CDKF restart)
    fc.set_state_source(StateSource::Estimate);
    assert_eq!(fc.state_source(), StateSource::Estimate);
    let after = fc.tick(&ControlInput {
        time_s: t,
        state,
        swing: None,
        imu: None,
        setpoint: sp,
    });
    // Then the disturbance estimates carry over and the command does not jump
    let td_after = fc.total_disturbance();
    for i in 0..3 {
        assert!(
            (td_after[i] - td_before[i]).abs() < 1e-3,
            "TD {td_before:?} → {td_after:?}"
        );
    }
    assert!(
        (after.thrust_n - before.thrust_n).abs() < 1e-2,
        "{} → {}",
        before.thrust_n,
        after.thrust_n
    );
    for i in 0..2 {
        let (a, b) = (
            before.attitude_setpoint.euler_rad[i],
            after.attitude_setpoint.euler_rad[i],
        );
        assert!((a - b).abs() < 1e-3, "{a} → {b}");
    }
    // and back again
    fc.set_state_source(StateSource::Exact);
    let back = fc.tick(&ControlInput {
        time_s: t + 0.004,
        state,
        swing: None,
        imu: None,
        setpoint: sp,
    });
    assert!((back.thrust_n - after.thrust_n).abs() < 1e-2);
}

#[test]
fn an_exact_source_keeps_the_flight_control_bit_identical() {
    // Given two flight controls, one told explicitly that its state is exact
    let cfg = ControlConfig::default();
    let mut a = FlightControl::new(&cfg).unwrap();
    let mut b = FlightControl::new(&cfg).unwrap();
    b.set_state_source(StateSource::Exact);
    let (mut state, sp) = hover();
    for k in 0..1000 {
        state.position_m[0] = 1.0 + 0.1 * (k as f64 * 0.01).sin();
        let input = ControlInput {
            time_s: k as f64 * 0.004,
            state,
            swing: None,
            imu: None,
            setpoint: sp,
        };
        // Then every output is the same, bit for bit (the default is the paper's loop)
        assert_eq!(a.tick(&input), b.tick(&input), "tick {k}");
    }
}
