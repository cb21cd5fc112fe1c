//! EKF cost per second of simulated flight: 250 Hz IMU (predict on every sample) + GNSS
//! 10 Hz (100 ms latency: a 25-sample delayed horizon) + baro 50 Hz + magnetometer 50 Hz,
//! replayed from a recording of a seeded manoeuvring flight (the sensor simulation is not
//! timed). Also: the same second with the IMU alone (prediction and output only, no
//! aiding, no horizon), to give ns per predict. Criterion reports the time per simulated
//! second ("elements" = IMU samples); the closing lines print ns per IMU sample, best of 5.
//!
//! Run: `cargo bench -p autopilot --bench ekf`.

#[path = "../tests/ekf_common/mod.rs"]
mod ekf_common;

use std::time::{Duration, Instant};

use autopilot::estimation::ekf::{Ekf, EkfParams};
use criterion::{BatchSize, Criterion, Throughput};
use ekf_common::{
    initialise_near_truth, usual_initial_std, Input, Manoeuvre, Sensors, Trajectory, World,
};

const SECONDS: f64 = 10.0;
const IMU_HZ: f64 = 250.0;

/// A running EKF (10 s of flight already behind it, so every buffer is in steady state)
/// and the recorded inputs of the next `SECONDS`.
fn setup(with_aiding: bool) -> (Ekf, Vec<Input>) {
    let sensors = Sensors::gps_suite([0.0087, -0.006, 0.005], [0.2, -0.15, 0.1]);
    let mut params: EkfParams = sensors.matched_params();
    if !with_aiding {
        params.gps_ctrl = 0.0;
        params.baro_ctrl = 0.0;
        params.mag_type = 5.0;
        params.ev_ctrl = 0.0;
    }
    let mut ekf = Ekf::new(&params).expect("params");
    ekf.set_in_air(true);
    let mut world = World::new(Manoeuvre::figure_eight(), sensors, 7);
    initialise_near_truth(
        &mut ekf,
        &world.traj.truth(0.0),
        [0.0; 3],
        0.0,
        &usual_initial_std(),
    );
    for _ in 0..(10.0 * IMU_HZ) as usize {
        world.step(&mut ekf);
    }
    let mut rec: Vec<Input> = Vec::new();
    for _ in 0..(SECONDS * IMU_HZ) as usize {
        world.step(&mut rec);
    }
    (ekf, rec)
}

fn replay(mut ekf: Ekf, inputs: &[Input]) -> Ekf {
    for i in inputs {
        i.apply(&mut ekf);
    }
    ekf
}

/// Best of 5 wall times for replaying `inputs` into clones of `ekf`, s.
fn best_of_5(ekf: &Ekf, inputs: &[Input]) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let e = ekf.clone();
        let t0 = Instant::now();
        std::hint::black_box(replay(e, inputs));
        best = best.min(t0.elapsed().as_secs_f64());
    }
    best
}

fn main() {
    let full = setup(true);
    let imu_only = setup(false);
    // `EKF_BENCH_ONCE=full|imu`: one replay and nothing else (for an instruction count under
    // `valgrind --tool=callgrind`, which holds on a loaded machine where wall time does not).
    if let Ok(which) = std::env::var("EKF_BENCH_ONCE") {
        if which == "setup" {
            return;
        }
        let (ekf, inputs) = if which == "imu" { &imu_only } else { &full };
        std::hint::black_box(replay(ekf.clone(), inputs));
        return;
    }
    let mut c = Criterion::default()
        .configure_from_args()
        .sample_size(20)
        .measurement_time(Duration::from_secs(5));
    let mut g = c.benchmark_group("ekf_10s_flight");
    g.throughput(Throughput::Elements((SECONDS * IMU_HZ) as u64));
    for (label, (ekf, inputs)) in [
        ("imu250_gps10_baro50_mag50", &full),
        ("imu250_only", &imu_only),
    ] {
        g.bench_function(label, |b| {
            b.iter_batched(|| ekf.clone(), |e| replay(e, inputs), BatchSize::SmallInput)
        });
    }
    g.finish();
    c.final_summary();

    let n = SECONDS * IMU_HZ;
    let t_full = best_of_5(&full.0, &full.1);
    let t_imu = best_of_5(&imu_only.0, &imu_only.1);
    println!(
        "EKF, 250 Hz IMU + GNSS 10 Hz + baro 50 Hz + mag 50 Hz: {:.0} µs per simulated second \
         ({:.0} ns per IMU sample, {:.0}× real time on one core)",
        t_full / SECONDS * 1e6,
        t_full / n * 1e9,
        SECONDS / t_full
    );
    println!(
        "EKF, 250 Hz IMU alone (predict + output, no aiding): {:.0} ns per predict; aiding, \
         horizon and output re-integration add {:.0} ns per IMU sample",
        t_imu / n * 1e9,
        (t_full - t_imu) / n * 1e9
    );
}
