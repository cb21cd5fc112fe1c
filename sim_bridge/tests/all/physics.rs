//! Physics checks of the taut models under fixed-step RK4 at 1 kHz: energy conservation
//! without input, the hanging equilibrium, and the x–z plane as an invariant manifold of the
//! full model (ERRATA: in-plane, the full and longitudinal models agree to round-off).

use sim_bridge::integrator::{rk4_step, Rk4};
use sim_bridge::model::full::{self, idx, FullState};
use sim_bridge::model::hybrid::HybridModel;
use sim_bridge::model::longitudinal::{self, lidx, LongitudinalState};
use sim_bridge::model::{BodyInput, ModelError, PhysicalParams};

const DT: f64 = 1e-3;
const STEPS_20S: usize = 20_000;

/// A ballistic start that comes back to its altitude after 20 s (keeps |v| and z moderate so
/// that round-off in T + V stays far below the tolerance), with a 3-D swing and a tumbling,
/// spinning body.
fn swinging_tumbling() -> FullState {
    let g = PhysicalParams::default().gravity_m_s2;
    FullState {
        q: [0.0, 0.0, 100.0, 0.3, 0.5, 0.1, 0.2, 0.0],
        qd: [0.2, -0.1, 10.0 * g, 1.0, -0.8, 0.5, 0.3, 3.0],
    }
}

#[test]
fn full_model_conserves_energy_without_input() {
    // Given u1 = 0, τ = 0, a swinging payload and a tumbling body
    let p = PhysicalParams::default();
    let u = BodyInput::default();
    let mut s = swinging_tumbling();
    let e0 = full::total_energy(&p, &s);
    let mut max_drift: f64 = 0.0;
    // When integrated for 20 s at 1 ms
    for _ in 0..STEPS_20S {
        s = rk4_step(&s, DT, |x| full::derivative(&p, x, &u)).unwrap();
        max_drift = max_drift.max((full::total_energy(&p, &s) - e0).abs());
    }
    // Then T + V drifts by less than 1e-8 J (and the body really tumbled and swung)
    eprintln!("max |ΔE| = {max_drift:e} J");
    assert!(max_drift < 1e-8, "drift {max_drift:e} J");
    assert!(s.q[idx::YAW].abs() > 10.0);
    assert!(s.q[idx::PHI_L].abs() > 1.0);
}

#[test]
fn longitudinal_model_conserves_energy_without_input() {
    let p = PhysicalParams::default();
    let u = BodyInput::default();
    let mut s = LongitudinalState {
        q: [0.0, 100.0, 0.6, 0.2],
        qd: [0.3, 10.0 * p.gravity_m_s2, 1.5, 2.0],
    };
    let e0 = longitudinal::total_energy(&p, &s);
    let mut max_drift: f64 = 0.0;
    for _ in 0..STEPS_20S {
        s = rk4_step(&s, DT, |x| {
            Ok::<_, ModelError>(longitudinal::derivative(&p, x, &u))
        })
        .unwrap();
        max_drift = max_drift.max((longitudinal::total_energy(&p, &s) - e0).abs());
    }
    eprintln!("max |ΔE| = {max_drift:e} J");
    assert!(max_drift < 1e-8, "drift {max_drift:e} J");
}

#[test]
fn hybrid_taut_model_conserves_energy_and_stays_taut_in_free_flight() {
    // Given the same ballistic swinging start through the hybrid plant
    let p = PhysicalParams::default();
    let mut m = HybridModel::taut_full(&p, swinging_tumbling()).unwrap();
    let e0 = m.total_energy();
    let mut max_drift: f64 = 0.0;
    for k in 0..STEPS_20S {
        m.step(&BodyInput::default(), DT, k as f64 * DT).unwrap();
        max_drift = max_drift.max((m.total_energy() - e0).abs());
    }
    // Then the centripetal tension keeps the cable taut and energy is conserved
    assert!(m.is_taut());
    assert_eq!(m.events().slack_events, 0);
    eprintln!("max |ΔE| = {max_drift:e} J");
    assert!(max_drift < 1e-8, "drift {max_drift:e} J");
}

#[test]
fn hanging_at_rest_stays_put() {
    // Given the payload hanging at rest and u1 = (m_Q + m_l) g
    let p = PhysicalParams::default();
    let u = BodyInput {
        thrust_n: (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2,
        ..Default::default()
    };
    let start = FullState {
        q: [1.0, -2.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.4],
        qd: [0.0; 8],
    };
    let mut s = start;
    let mut m = HybridModel::taut_full(&p, start).unwrap();
    let lstart = LongitudinalState {
        q: [1.0, 10.0, 0.0, 0.0],
        qd: [0.0; 4],
    };
    let mut ls = lstart;
    let integ = Rk4::default();
    let mut worst: f64 = 0.0;
    // When integrated for 20 s (both models, and through the hybrid plant)
    for k in 0..STEPS_20S {
        s = integ.step(&s, |x| full::derivative(&p, x, &u)).unwrap();
        ls = integ
            .step(&ls, |x| {
                Ok::<_, ModelError>(longitudinal::derivative(&p, x, &u))
            })
            .unwrap();
        m.step(&u, DT, k as f64 * DT).unwrap();
        let h = m.free_state();
        let xl = full::payload_position(&p, &s);
        let xl0 = full::payload_position(&p, &start);
        for i in 0..3 {
            worst = worst.max((s.q[i] - start.q[i]).abs());
            worst = worst.max((xl[i] - xl0[i]).abs());
            worst = worst.max((h.vehicle_position_m[i] - start.q[i]).abs());
            worst = worst.max((h.payload_position_m[i] - xl0[i]).abs());
        }
        worst = worst.max((ls.q[lidx::X] - 1.0).abs());
        worst = worst.max((ls.q[lidx::Z] - 10.0).abs());
    }
    // Then nothing moves by more than 1e-9 m and the tension carries the payload's weight
    eprintln!("max displacement {worst:e} m");
    assert!(worst < 1e-9, "moved {worst:e} m");
    assert!((m.outputs().tension_n - p.payload_mass_kg * p.gravity_m_s2).abs() < 1e-9);
}

/// In-plane input at time t: thrust near hover, an oscillating pitch torque, optional wind.
fn planar_input(p: &PhysicalParams, t: f64, wind: bool) -> BodyInput {
    let (fv, fp) = if wind {
        (
            [0.4 * (0.7 * t).sin(), 0.0, -0.2],
            [-0.1, 0.0, 0.05 * t.cos()],
        )
    } else {
        ([0.0; 3], [0.0; 3])
    };
    BodyInput {
        thrust_n: (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2 + 1.5 * (1.3 * t).sin(),
        torque_body_nm: [0.0, 0.003 * (2.0 * t).sin() + 0.001, 0.0],
        force_vehicle_n: fv,
        force_payload_n: fp,
    }
}

fn in_plane_agreement(wind: bool) {
    // Given the same in-plane start for both models (swinging payload, pitching body)
    let p = PhysicalParams::default();
    let mut ls = LongitudinalState {
        q: [0.5, 10.0, 0.5, -0.05],
        qd: [0.8, -0.3, -1.2, 0.1],
    };
    let mut fs = ls.to_full();
    let mut worst: f64 = 0.0;
    let mut out_of_plane: f64 = 0.0;
    // When both are integrated for 10 s with nonzero thrust and pitch torque
    for k in 0..10_000 {
        let u = planar_input(&p, k as f64 * DT, wind);
        fs = rk4_step(&fs, DT, |x| full::derivative(&p, x, &u)).unwrap();
        ls = rk4_step(&ls, DT, |x| {
            Ok::<_, ModelError>(longitudinal::derivative(&p, x, &u))
        })
        .unwrap();
        let proj = LongitudinalState::from_full(&fs).to_array();
        for (a, b) in proj.iter().zip(ls.to_array().iter()) {
            worst = worst.max((a - b).abs());
        }
        for i in [idx::Y, idx::THETA_L, idx::ROLL, idx::YAW] {
            out_of_plane = out_of_plane.max(fs.q[i].abs()).max(fs.qd[i].abs());
        }
    }
    // Then the trajectories agree to < 1e-9 and the full model never leaves the plane
    eprintln!("full vs longitudinal: max difference {worst:e}");
    assert!(worst < 1e-9, "full vs longitudinal differ by {worst:e}");
    assert_eq!(out_of_plane, 0.0);
    // and the run did move: the payload swung and the vehicle pitched
    assert!(ls.qd[lidx::PHI_L].abs() > 0.1 || ls.q[lidx::PHI_L].abs() > 0.1);
}

#[test]
fn full_model_in_plane_matches_longitudinal_model() {
    in_plane_agreement(false);
}

#[test]
fn full_model_in_plane_matches_longitudinal_model_with_wind() {
    in_plane_agreement(true);
}
