//! Closed-loop speed in-process: simulated seconds per wall-clock second, full model.
//!
//! (a) 250 Hz control + 4 physics substeps (1 kHz physics), the default;
//! (b) 1 kHz control + 1 kHz physics. Target for (b): ≥ 2000× real time on one core.
//! Each iteration flies 5 simulated seconds of Case 1 (ADRC) from a fresh runner, trace
//! recorded as in `mission run`. Criterion reports ticks/s ("elements"); the real-time
//! factor is ticks/s ÷ control rate and is printed at the end.
//!
//! Run: `cargo bench -p mission --bench closed_loop`.

use std::time::{Duration, Instant};

use criterion::{BatchSize, Criterion, Throughput};

use mission::inprocess::{RunOptions, Runner};
use mission::scenario::{Controller, Model, Scenario};

const SIM_SECONDS: f64 = 5.0;

fn options(rate_hz: f64) -> RunOptions {
    RunOptions {
        controller: Some(Controller::Adrc),
        model: Some(Model::Full),
        rate_hz: Some(rate_hz),
        noise: Some(false),
        duration_s: Some(SIM_SECONDS),
    }
}

fn fly(scn: &Scenario, rate_hz: f64) -> usize {
    let mut r = Runner::new(scn, &options(rate_hz)).expect("runner");
    let mut trace = Vec::with_capacity(r.spec().ticks as usize);
    r.run_into(&mut trace);
    trace.len()
}

fn main() {
    let scn = Scenario::find_and_load("case1").expect("case1 scenario");
    let mut c = Criterion::default()
        .configure_from_args()
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    let mut g = c.benchmark_group("closed_loop_full");
    for (label, rate) in [("250Hz_ctrl_4_substeps", 250.0), ("1kHz_ctrl_1kHz_phys", 1000.0)] {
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
    g.finish();
    c.final_summary();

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
