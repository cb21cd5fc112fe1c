//! Closed-loop speed in-process: simulated seconds per wall-clock second, full model.
//!
//! (a) 250 Hz control + 4 physics substeps (1 kHz physics), the default;
//! (b) 1 kHz control + 1 kHz physics. Target for (b): ≥ 2000× real time on one core.
//! Each iteration flies 5 simulated seconds of Case 1 (ADRC) from a fresh runner, trace
//! recorded as in `mission run`. Criterion reports ticks/s ("elements"); the real-time
//! factor is ticks/s ÷ control rate and is printed at the end.
//!
//! (c) side by side in one run, interleaved rounds: 250 Hz Case 1 with `ideal` sensing (the
//! exact state) vs `gps` (raw IMU/baro/mag/GNSS → quantised HIL frames → navigation
//! front-end → EKF → the controller flies the estimate) and `mocap`; issue 9's target is
//! gps ≥ 0.5× ideal. Printed as ratio and absolute real-time factors.
//!
//! Run: `cargo bench -p mission --bench closed_loop` (criterion filter, e.g. `-- ekf`,
//! limits the criterion part; the headline figures always print).

use std::time::{Duration, Instant};

use criterion::{BatchSize, Criterion, Throughput};

use mission::inprocess::{RunOptions, Runner};
use mission::scenario::{Controller, Model, Scenario};
use sim_bridge::sensors::SensingProfile;

const SIM_SECONDS: f64 = 5.0;

fn options(rate_hz: f64) -> RunOptions {
    sensing_options(rate_hz, SensingProfile::Ideal)
}

fn sensing_options(rate_hz: f64, sensing: SensingProfile) -> RunOptions {
    RunOptions {
        controller: Some(Controller::Adrc),
        model: Some(Model::Full),
        rate_hz: Some(rate_hz),
        noise: Some(false),
        sensing: Some(sensing),
        duration_s: Some(SIM_SECONDS),
    }
}

fn fly(scn: &Scenario, rate_hz: f64) -> usize {
    fly_sensing(scn, rate_hz, SensingProfile::Ideal)
}

fn fly_sensing(scn: &Scenario, rate_hz: f64, sensing: SensingProfile) -> usize {
    let mut r = Runner::new(scn, &sensing_options(rate_hz, sensing)).expect("runner");
    let mut trace = Vec::with_capacity(r.spec().ticks as usize);
    r.run_into(&mut trace);
    trace.len()
}

/// Wall time per call of `f`, best of 5 rounds of `n` calls, s.
fn per_call(n: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t0 = Instant::now();
        for i in 0..n {
            f(i);
        }
        best = best.min(t0.elapsed().as_secs_f64() / n as f64);
    }
    best
}

/// Where a 1 kHz tick's time goes: the plant step, the sensor sample and the control tick
/// measured alone on a hovering vehicle (printed in ns per call).
fn components(scn: &Scenario) {
    use autopilot::params::ParamRegistry;
    use autopilot::scheduler::{ControlInput, FlightControl};
    use autopilot::types::{PositionSetpoint, VehicleState};
    use sim_bridge::plant::Plant;

    let n = 20_000;
    let cfg = &scn.plant.config;
    let mut plant = Plant::new(cfg, Model::Full.kind(), &scn.plant.initial).expect("plant");
    let hover = [(1.7 * 9.81 / 4.0) / cfg.rotor.thrust_max_n; 4];
    let t_plant = per_call(n, |_| plant.step(std::hint::black_box(&hover)));

    let mut sensors = cfg.sensor_suite();
    let mut truth = *plant.truth();
    let t_sensors = per_call(n, |i| {
        truth.time_s = i as f64 * 1e-3;
        std::hint::black_box(sensors.sample(&truth));
    });

    let mut reg = ParamRegistry::new();
    reg.set("SCHED_RATE_HZ", 1000.0).expect("rate");
    let mut fc = FlightControl::new(&reg.control_config()).expect("control");
    let state = VehicleState {
        position_m: [0.0, 0.0, 10.0],
        ..Default::default()
    };
    let sp = PositionSetpoint {
        position_m: [0.0, 0.0, 10.0],
        ..Default::default()
    };
    let mut k = 0u64;
    let t_control = per_call(n, |_| {
        k += 1;
        let input = ControlInput {
            time_s: k as f64 * 1e-3,
            state,
            swing: None,
            setpoint: sp,
            imu: None,
        };
        std::hint::black_box(fc.tick(&input));
    });
    println!(
        "per call (best of 5 × {n}): plant step (full model, RK4) {:.0} ns, sensor sample {:.0} ns, \
         control tick {:.0} ns",
        t_plant * 1e9,
        t_sensors * 1e9,
        t_control * 1e9
    );
}

fn main() {
    let scn = Scenario::find_and_load("case1").expect("case1 scenario");
    let mut c = Criterion::default()
        .configure_from_args()
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    let mut g = c.benchmark_group("closed_loop_full");
    for (label, rate) in [
        ("250Hz_ctrl_4_substeps", 250.0),
        ("1kHz_ctrl_1kHz_phys", 1000.0),
    ] {
        g.throughput(Throughput::Elements((SIM_SECONDS * rate) as u64));
        g.bench_function(label, |b| {
            b.iter_batched(
                || Runner::new(&scn, &options(rate)).expect("runner"),
                |mut r| {
                    let mut trace = Vec::with_capacity(r.spec().ticks as usize);
                    r.run_into(&mut trace);
                    trace
                },
                BatchSize::LargeInput,
            )
        });
    }
    g.throughput(Throughput::Elements((SIM_SECONDS * 250.0) as u64));
    g.bench_function("250Hz_ctrl_4_substeps_ekf_gps", |b| {
        b.iter_batched(
            || Runner::new(&scn, &sensing_options(250.0, SensingProfile::Gps)).expect("runner"),
            |mut r| {
                let mut trace = Vec::with_capacity(r.spec().ticks as usize);
                r.run_into(&mut trace);
                trace
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
    c.final_summary();

    ekf_side_by_side(&scn);

    components(&scn);

    // The headline figure, measured directly over a few repetitions (best of 5).
    for rate in [250.0, 1000.0] {
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t0 = Instant::now();
            let n = fly(&scn, rate);
            let dt = t0.elapsed().as_secs_f64();
            assert_eq!(n as f64, SIM_SECONDS * rate);
            best = best.min(dt);
        }
        println!(
            "closed loop, full model, {rate} Hz control: {:.0}× real time ({:.0} ticks/s)",
            SIM_SECONDS / best,
            SIM_SECONDS * rate / best
        );
    }
}

/// Issue 9's speed figure: the 250 Hz closed loop with the EKF (`gps`, and `mocap`) against
/// the same loop on the exact state (`ideal`), in interleaved rounds (a load change hits all
/// alike), best of 7 per configuration.
fn ekf_side_by_side(scn: &Scenario) {
    let profiles = [
        SensingProfile::Ideal,
        SensingProfile::Gps,
        SensingProfile::Mocap,
    ];
    let mut best = [f64::INFINITY; 3];
    for _ in 0..7 {
        for (b, &p) in best.iter_mut().zip(&profiles) {
            let t0 = Instant::now();
            let n = fly_sensing(scn, 250.0, p);
            let dt = t0.elapsed().as_secs_f64();
            assert_eq!(n as f64, SIM_SECONDS * 250.0);
            *b = b.min(dt);
        }
    }
    let rt = |dt: f64| SIM_SECONDS / dt;
    for (p, b) in profiles.iter().zip(best) {
        println!(
            "side by side, case1 ADRC 250 Hz, sensing {:<5}: {:>6.0}× real time ({:.1} µs per tick), {:.2}× ideal",
            p.name(),
            rt(b),
            b / (SIM_SECONDS * 250.0) * 1e6,
            best[0] / b
        );
    }
}
