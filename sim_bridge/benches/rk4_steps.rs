//! RK4 steps per second of the taut models (full 8-DOF, longitudinal) and of the hybrid
//! plant step, from a hovering-ish state with some swing. Each iteration runs
//! `STEPS` RK4 steps at 1 kHz; criterion reports the throughput in elements (= steps) per
//! second. Target: ≥ 1,000,000 full-model steps/s on one core.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sim_bridge::integrator::rk4_step;
use sim_bridge::model::full::{self, FullState, FullTrig};
use sim_bridge::model::hybrid::HybridModel;
use sim_bridge::model::longitudinal::{self, LongitudinalState};
use sim_bridge::model::{BodyInput, ModelError, PhysicalParams};
use std::hint::black_box;

const STEPS: u64 = 1000;
const DT: f64 = 1e-3;

fn hover_input(p: &PhysicalParams) -> BodyInput {
    BodyInput {
        thrust_n: (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2,
        torque_body_nm: [1e-4, -2e-4, 5e-5],
        force_vehicle_n: [0.05, -0.02, 0.0],
        force_payload_n: [0.01, 0.0, 0.0],
    }
}

fn full_start() -> FullState {
    FullState {
        q: [0.0, 0.0, 10.0, 0.1, 0.3, 0.02, -0.03, 0.1],
        qd: [0.1, 0.0, 0.0, 0.2, -0.5, 0.01, 0.02, 0.0],
    }
}

fn bench(c: &mut Criterion) {
    let p = PhysicalParams::default();
    let u = hover_input(&p);
    let mut g = c.benchmark_group("rk4_steps");
    g.throughput(Throughput::Elements(STEPS));

    g.bench_function("full_8dof", |b| {
        b.iter(|| {
            let mut s = black_box(full_start());
            for _ in 0..STEPS {
                s = rk4_step(&s, DT, |x| full::derivative(&p, x, &u)).unwrap();
            }
            s
        })
    });

    // The same steps with the trig shared: exact sin_cos at each step start only, the
    // RK4 stages' by angle addition (what the hybrid plant does, up to its anchor reuse).
    g.bench_function("full_8dof_shared_trig", |b| {
        b.iter(|| {
            let mut s = black_box(full_start());
            for _ in 0..STEPS {
                let t = FullTrig::of(&s);
                let k1 = full::evaluate_with_trig(&p, &s, &t, &u).unwrap().derivative;
                s = full::rk4_step_shared_trig(&p, &s, &k1, (&s, &t), DT, &u).unwrap();
            }
            s
        })
    });

    g.bench_function("longitudinal", |b| {
        b.iter(|| {
            let mut s = black_box(LongitudinalState {
                q: [0.0, 10.0, 0.3, -0.03],
                qd: [0.1, 0.0, -0.5, 0.02],
            });
            for _ in 0..STEPS {
                s = rk4_step(&s, DT, |x| {
                    Ok::<_, ModelError>(longitudinal::derivative(&p, x, &u))
                })
                .unwrap();
            }
            s
        })
    });

    g.bench_function("hybrid_full_taut", |b| {
        b.iter(|| {
            let mut m = HybridModel::taut_full(&p, black_box(full_start())).unwrap();
            for k in 0..STEPS {
                m.step(&u, DT, k as f64 * DT).unwrap();
            }
            m.free_state()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
