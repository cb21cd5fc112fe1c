//! FlightControl: dt handling, resets, hover equilibrium, determinism, live tuning, and the
//! closed loop against the ERRATA's longitudinal (x–z) model of quadcopter + slung payload.

use autopilot::params::{ControlConfig, OuterController, ParamRegistry};
use autopilot::scheduler::{ControlInput, ControlOutput, FlightControl};
use autopilot::types::{PositionSetpoint, SwingMeasurement, VehicleState};

const MQ: f64 = 1.2;
const ML: f64 = 0.5;
const L: f64 = 0.7;
const G: f64 = 9.81;
const IYY: f64 = 1.367e-2;

/// The ERRATA's closed-form longitudinal model, state [x, z, φ_l, θ, ẋ, ż, φ̇_l, θ̇].
fn deriv(s: &[f64; 8], u1: f64, tau_y: f64) -> [f64; 8] {
    let (th, pl, plr) = (s[3], s[2], s[6]);
    let m = MQ + ML;
    let xdd = (u1 * th.sin() + ML / MQ * u1 * (th - pl).sin() * pl.cos()
        - ML * L * plr * plr * pl.sin())
        / m;
    let zdd =
        (u1 * th.cos() - ML / MQ * u1 * (th - pl).sin() * pl.sin() - ML * L * plr * plr * pl.cos())
            / m
            - G;
    let pdd = -u1 * (pl - th).sin() / (MQ * L);
    [s[4], s[5], s[6], s[7], xdd, zdd, pdd, tau_y / IYY]
}

fn rk4(s: &mut [f64; 8], u1: f64, tau_y: f64, h: f64) {
    let add = |a: &[f64; 8], k: &[f64; 8], c: f64| {
        let mut r = *a;
        for i in 0..8 {
            r[i] += c * k[i];
        }
        r
    };
    let k1 = deriv(s, u1, tau_y);
    let k2 = deriv(&add(s, &k1, 0.5 * h), u1, tau_y);
    let k3 = deriv(&add(s, &k2, 0.5 * h), u1, tau_y);
    let k4 = deriv(&add(s, &k3, h), u1, tau_y);
    for i in 0..8 {
        s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

fn vehicle_state(s: &[f64; 8]) -> VehicleState {
    VehicleState {
        position_m: [s[0], 0.0, s[1]],
        velocity_m_s: [s[4], 0.0, s[5]],
        euler_rad: [0.0, s[3], 0.0],
        body_rate_rad_s: [0.0, s[7], 0.0],
    }
}

fn hover_setpoint() -> PositionSetpoint {
    PositionSetpoint {
        position_m: [0.0, 0.0, 10.0],
        ..PositionSetpoint::default()
    }
}

fn config(outer: OuterController, rate_hz: u32) -> ControlConfig {
    let mut r = ParamRegistry::new();
    r.set(
        "CTRL_OUTER",
        if outer == OuterController::Pbc {
            1.0
        } else {
            0.0
        },
    )
    .unwrap();
    r.set("SCHED_RATE_HZ", f64::from(rate_hz)).unwrap();
    r.control_config()
}

/// Case 1 of the paper: hover at z = 10 m, payload released from φ_l = `phi0` at rest.
/// Returns the per-tick outputs and the plant states.
fn fly_case1(
    fc: &mut FlightControl,
    rate_hz: u32,
    phi0: f64,
    t_end: f64,
) -> (Vec<ControlOutput>, Vec<[f64; 8]>) {
    fly_case1_noisy(fc, rate_hz, phi0, t_end, 0.0)
}

/// Deterministic standard normal numbers (LCG + Box–Muller).
fn gauss(state: &mut u64) -> f64 {
    let mut uniform = || {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((*state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let (u1, u2) = (uniform(), uniform());
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// As [`fly_case1`], with white measurement noise of standard deviation `noise_rad`.
fn fly_case1_noisy(
    fc: &mut FlightControl,
    rate_hz: u32,
    phi0: f64,
    t_end: f64,
    noise_rad: f64,
) -> (Vec<ControlOutput>, Vec<[f64; 8]>) {
    let mut rng = 42u64;
    let mut s = [0.0, 10.0, phi0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let ticks = (t_end * f64::from(rate_hz)).round() as usize;
    // Physics at ≥ 1 kHz: an integral number of RK4 substeps per tick.
    let sub = (1000 / rate_hz).max(1) as usize;
    let dt = 1.0 / f64::from(rate_hz);
    let h = dt / sub as f64;
    let mut outs = Vec::with_capacity(ticks);
    let mut states = Vec::with_capacity(ticks);
    let mut last_meas = -1i64;
    for k in 0..ticks {
        let t = k as f64 * dt;
        // A swing measurement every 10 ms (100 Hz).
        let slot = (t * 100.0 + 1e-9).floor() as i64;
        let swing = (slot != last_meas).then(|| {
            last_meas = slot;
            SwingMeasurement {
                theta_l_rad: noise_rad * gauss(&mut rng),
                phi_l_rad: s[2] + noise_rad * gauss(&mut rng),
            }
        });
        let out = fc.tick(&ControlInput {
            time_s: t,
            state: vehicle_state(&s),
            swing,
            setpoint: hover_setpoint(),
            imu: None,
        });
        for _ in 0..sub {
            rk4(&mut s, out.thrust_n, out.torque_nm[1], h);
        }
        outs.push(out);
        states.push(s);
    }
    (outs, states)
}

#[test]
fn hover_tick_at_equilibrium_gives_weight_and_no_torque() {
    // Given the vehicle hovering at the setpoint with the payload hanging still, Then both
    // controllers command u1 = (m_Q + m_l) g, zero torques and four equal rotor thrusts —
    // also after many ticks (the ESO's TD_z stays at −g).
    for outer in [OuterController::Adrc, OuterController::Pbc] {
        let mut fc = FlightControl::new(&config(outer, 250)).unwrap();
        let s = [0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for k in 0..500 {
            let out = fc.tick(&ControlInput {
                time_s: k as f64 * 0.004,
                state: vehicle_state(&s),
                swing: (k % 5 == 0).then_some(SwingMeasurement::default()),
                setpoint: hover_setpoint(),
                imu: None,
            });
            assert!(
                (out.thrust_n - 1.7 * G).abs() < 1e-9,
                "{outer:?} {}",
                out.thrust_n
            );
            assert!(out.torque_nm.iter().all(|t| t.abs() < 1e-12));
            assert!(out
                .rotor_thrust_n
                .iter()
                .all(|f| (f - 1.7 * G / 4.0).abs() < 1e-9));
            assert!((out.telemetry.total_disturbance[2] + G).abs() < 1e-9);
            assert!(!out.saturated && !out.telemetry.fault);
            assert_eq!(out.telemetry.controller, outer);
        }
    }
}

#[test]
fn dt_is_measured_clamped_and_time_backwards_resets() {
    let mut fc = FlightControl::new(&ControlConfig::default()).unwrap();
    let s = vehicle_state(&[0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let mut tick = |t: f64| {
        fc.tick(&ControlInput {
            time_s: t,
            state: s,
            swing: None,
            setpoint: hover_setpoint(),
            imu: None,
        })
        .telemetry
    };
    // Given the first tick, Then it resets and uses the nominal period.
    let t = tick(1.0);
    assert!(t.reset && (t.dt_s - 0.004).abs() < 1e-15);
    // A regular step is used as measured (here 2 ms at a 250 Hz nominal rate).
    let t = tick(1.002);
    assert!(!t.reset && !t.dt_clamped && (t.dt_s - 0.002).abs() < 1e-12);
    // A repeated time stamp: nominal, flagged.
    let t = tick(1.002);
    assert!(t.dt_clamped && t.dt_s == 0.004);
    // A huge gap: nominal, flagged, and the clock moves on.
    let t = tick(11.0);
    assert!(t.dt_clamped && t.dt_s == 0.004);
    let t = tick(11.004);
    assert!(!t.dt_clamped && (t.dt_s - 0.004).abs() < 1e-12);
    // Non-finite time: nominal, flagged, clock kept.
    let t = tick(f64::NAN);
    assert!(t.dt_clamped && !t.reset);
    let t = tick(11.008);
    assert!(!t.dt_clamped && (t.dt_s - 0.004).abs() < 1e-12);
    // Time going backwards: reset.
    let t = tick(5.0);
    assert!(t.reset && t.dt_s == 0.004);
    let t = tick(5.004);
    assert!(!t.reset && !t.dt_clamped);
}

#[test]
fn time_backwards_restarts_the_estimators() {
    // Given ESOs that have learnt a disturbance (payload swinging), When time goes
    // backwards, Then the observers restart at the hover disturbance (TD = [0, 0, −g]).
    let mut fc = FlightControl::new(&ControlConfig::default()).unwrap();
    let (outs, states) = fly_case1(&mut fc, 250, 0.5, 1.0);
    let td = outs.last().unwrap().telemetry.total_disturbance;
    assert!(td[0].abs() > 0.1, "{td:?}");
    let out = fc.tick(&ControlInput {
        time_s: 0.0,
        state: vehicle_state(states.last().unwrap()),
        swing: None,
        setpoint: hover_setpoint(),
        imu: None,
    });
    assert!(out.telemetry.reset);
    // The tick after the reset has run one ESO step from the hover values.
    let td = fc.total_disturbance();
    assert!(td[0].abs() < 0.5 && (td[2] + G).abs() < 0.5, "{td:?}");
}

#[test]
fn closed_loop_case1_is_stable_at_250_500_1000_hz() {
    // Given Case 1 (payload released from 30° at hover) and each control rate, Then with
    // both outer loops the vehicle stays near its setpoint, the swing decays and every
    // output is finite and within the rotor limits.
    for outer in [OuterController::Adrc, OuterController::Pbc] {
        for rate in [250, 500, 1000] {
            let mut fc = FlightControl::new(&config(outer, rate)).unwrap();
            let (outs, states) = fly_case1(&mut fc, rate, 30f64.to_radians(), 30.0);
            let n = states.len();
            let max_dev = states
                .iter()
                .map(|s| s[0].abs().max((s[1] - 10.0).abs()))
                .fold(0.0, f64::max);
            let late = &states[n - n / 6..];
            let swing_late = late.iter().map(|s| s[2].abs()).fold(0.0, f64::max);
            let pos_late = late
                .iter()
                .map(|s| s[0].abs().max((s[1] - 10.0).abs()))
                .fold(0.0, f64::max);
            let settle = states
                .iter()
                .rposition(|s| s[2].abs() > 2f64.to_radians())
                .map_or(0.0, |i| (i + 1) as f64 / f64::from(rate));
            eprintln!(
                "{outer:?} {rate} Hz: max dev {max_dev:.3} m, swing < 2 deg after {settle:.2} s, \
                 last 5 s swing {:.3} deg, pos {pos_late:.4} m",
                swing_late.to_degrees()
            );
            assert!(max_dev < 0.3, "{outer:?} {rate}: {max_dev}");
            assert!(
                swing_late < 0.5f64.to_radians(),
                "{outer:?} {rate}: {swing_late}"
            );
            assert!(pos_late < 0.02, "{outer:?} {rate}: {pos_late}");
            for o in &outs {
                assert!(!o.telemetry.fault);
                assert!(o
                    .rotor_thrust_n
                    .iter()
                    .all(|f| f.is_finite() && (0.0..=10.0).contains(f)));
            }
        }
    }
}

#[test]
fn runs_are_deterministic() {
    // Given two controllers built from the same parameters, When they fly the same case,
    // Then every output is bit-identical.
    let cfg = config(OuterController::Pbc, 250);
    let mut a = FlightControl::new(&cfg).unwrap();
    let mut b = FlightControl::new(&cfg).unwrap();
    let (oa, sa) = fly_case1(&mut a, 250, 0.4, 5.0);
    let (ob, sb) = fly_case1(&mut b, 250, 0.4, 5.0);
    assert_eq!(oa, ob);
    assert_eq!(sa, sb);
}

#[test]
fn live_gain_change_applies_without_a_jump() {
    // Given two identical flights, When ADRC_KP_Z is raised 2 → 2.2 in one of them at a
    // tick where z − z_d = −0.5 m, Then the estimator states are untouched (same TD) and
    // the demanded thrust differs by exactly Δk_pz·0.5·(m_Q + m_l).
    let cfg = ControlConfig::default();
    let mut a = FlightControl::new(&cfg).unwrap();
    let mut b = FlightControl::new(&cfg).unwrap();
    let s = vehicle_state(&[0.0, 9.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let input = |k: usize| ControlInput {
        time_s: k as f64 * 0.004,
        state: s,
        swing: None,
        setpoint: hover_setpoint(),
        imu: None,
    };
    // (A few ticks only: the state is frozen, so the ESO soon attributes the missing climb
    // to a disturbance and the thrust would saturate.)
    for k in 0..3 {
        assert_eq!(a.tick(&input(k)), b.tick(&input(k)));
    }
    let mut reg = ParamRegistry::new();
    reg.set("ADRC_KP_Z", 2.2).unwrap();
    b.apply_registry(&reg).unwrap();
    let td_before = b.total_disturbance();
    assert_eq!(td_before, a.total_disturbance());
    let oa = a.tick(&input(3));
    let ob = b.tick(&input(3));
    let d = ob.attitude_setpoint.thrust_n - oa.attitude_setpoint.thrust_n;
    assert!((d - 0.2 * 0.5 * 1.7).abs() < 1e-9, "{d}");
    assert_eq!(oa.torque_nm, ob.torque_nm);
}

#[test]
fn switching_controller_in_flight_is_bumpless() {
    // Given a hover with the payload swinging under ADRC, When CTRL_OUTER switches to PBC,
    // Then the collective thrust does not jump by more than a few per cent of hover and the
    // flight continues stably.
    let cfg = ControlConfig::default();
    let mut fc = FlightControl::new(&cfg).unwrap();
    let (outs, states) = fly_case1(&mut fc, 250, 0.2, 10.0);
    let mut s = *states.last().unwrap();
    let before = outs.last().unwrap().thrust_n;
    let mut reg = ParamRegistry::new();
    reg.set("CTRL_OUTER", 1.0).unwrap();
    fc.apply_registry(&reg).unwrap();
    let mut prev = before;
    for k in 0..1000 {
        let out = fc.tick(&ControlInput {
            time_s: 10.0 + k as f64 * 0.004,
            state: vehicle_state(&s),
            swing: (k % 5 == 0).then_some(SwingMeasurement {
                theta_l_rad: 0.0,
                phi_l_rad: s[2],
            }),
            setpoint: hover_setpoint(),
            imu: None,
        });
        assert_eq!(out.telemetry.controller, OuterController::Pbc);
        assert!((out.thrust_n - prev).abs() < 0.05 * 1.7 * G, "tick {k}");
        prev = out.thrust_n;
        for _ in 0..4 {
            rk4(&mut s, out.thrust_n, out.torque_nm[1], 0.001);
        }
    }
    assert!(s[0].abs() < 1.0 && (s[1] - 10.0).abs() < 1.0, "{s:?}");
}

#[test]
fn non_finite_state_gives_zero_thrust_and_recovers() {
    let mut fc = FlightControl::new(&ControlConfig::default()).unwrap();
    let good = vehicle_state(&[0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let mut bad = good;
    bad.euler_rad[1] = f64::NAN;
    let mk = |t: f64, state| ControlInput {
        time_s: t,
        state,
        swing: Some(SwingMeasurement {
            theta_l_rad: f64::NAN,
            phi_l_rad: 0.0,
        }),
        setpoint: hover_setpoint(),
        imu: None,
    };
    fc.tick(&mk(0.0, good));
    let out = fc.tick(&mk(0.004, bad));
    assert!(out.telemetry.fault);
    assert_eq!(out.rotor_thrust_n, [0.0; 4]);
    assert_eq!(out.thrust_n, 0.0);
    // A NaN swing measurement is ignored, not fed to the CDKF.
    assert!(!out.telemetry.swing_updated);
    assert!(out.telemetry.swing.phi_l_rad.is_finite());
    let out = fc.tick(&mk(0.008, good));
    assert!(!out.telemetry.fault);
    assert!((out.thrust_n - 1.7 * G).abs() < 1e-6);
    // A NaN setpoint is a fault too.
    let mut input = mk(0.012, good);
    input.setpoint.position_m[2] = f64::INFINITY;
    assert!(fc.tick(&input).telemetry.fault);
}

#[test]
fn refuses_invalid_configuration() {
    let cfg = ControlConfig {
        rate_hz: 10,
        ..ControlConfig::default()
    };
    assert!(FlightControl::new(&cfg).is_err());
    let mut fc = FlightControl::new(&ControlConfig::default()).unwrap();
    let bad = ControlConfig {
        eso_omega_rad_s: f64::NAN,
        ..ControlConfig::default()
    };
    assert!(fc.apply_params(&bad).is_err());
    assert_eq!(fc.config(), &ControlConfig::default());
}

#[test]
fn closed_loop_with_paper_noise_and_every_feed_forward_mode() {
    // Given the paper's swing-measurement noise (variance 0.01 rad² at 100 Hz) and each
    // ATT_FF mode, Then both controllers keep Case 1 stable and the swing decays.
    for outer in [OuterController::Adrc, OuterController::Pbc] {
        for ff in [0.0, 1.0, 2.0] {
            let mut r = ParamRegistry::new();
            r.set(
                "CTRL_OUTER",
                if outer == OuterController::Pbc {
                    1.0
                } else {
                    0.0
                },
            )
            .unwrap();
            r.set("ATT_FF", ff).unwrap();
            let mut fc = FlightControl::from_registry(&r).unwrap();
            let (outs, states) = fly_case1_noisy(&mut fc, 250, 30f64.to_radians(), 30.0, 0.1);
            let n = states.len();
            let late = &states[n - n / 6..];
            let swing_late = late.iter().map(|s| s[2].abs()).fold(0.0, f64::max);
            let pos_late = late
                .iter()
                .map(|s| s[0].abs().max((s[1] - 10.0).abs()))
                .fold(0.0, f64::max);
            let max_torque = outs
                .iter()
                .map(|o| o.torque_nm[1].abs())
                .fold(0.0, f64::max);
            eprintln!(
                "{outer:?} ATT_FF {ff}: last 5 s swing {:.2} deg, pos {pos_late:.3} m, \
                 max |tau_y| {max_torque:.3} N m",
                swing_late.to_degrees()
            );
            assert!(
                swing_late < 5f64.to_radians(),
                "{outer:?} {ff}: {swing_late}"
            );
            assert!(pos_late < 0.3, "{outer:?} {ff}: {pos_late}");
            assert!(outs.iter().all(|o| !o.telemetry.fault));
        }
    }
}
