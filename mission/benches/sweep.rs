//! Sweep throughput: case-1 runs per minute of `mission sweep --jobs 2` against the ideal.
//!
//! Measured side by side in one process, in this order:
//! 1. T1 = the closed-loop bench's time for one 60 s case-1 run (full model, 250 Hz
//!    control, 4 physics substeps, ADRC, trace recorded as `closed_loop`'s `fly` does):
//!    best and median of 5, wall and this thread's CPU time;
//! 2. the bare floor: the same loop on `jobs` threads for as many runs as the campaign
//!    (no campaign, no rows, no files) — what this machine gives right now;
//! 3. `mission sweep mission/sweeps/bench_case1.toml --jobs N` (the binary, 960 runs of
//!    60 s), timed from process start to exit: campaign validation, runs, rows, parquet and
//!    summary included; its CPU time from getrusage;
//! 4. T1 again (the load of a shared machine drifts).
//!
//! Ideal = jobs × 60 s ÷ T1 runs per minute (the definition; T1 best of before and
//! after). Printed with the absolute figures: runs/min, ratio to the ideal, ratio to the
//! bare floor, and CPU per run against T1's CPU (the per-run overhead whatever the load).
//! Inside one run: stepping without keeping the trace vs keeping it vs trace + metrics
//! (`inprocess::run`, what a sweep run does) — whether a no-trace runner would pay.
//!
//! Run: `cargo bench -p mission --bench sweep` (or `bash tools/bench_sweep.sh`, which adds
//! the Ray figure). `SWEEP_BENCH_JOBS` sets the job count (default 2).

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use mission::inprocess::{self, RunOptions, Runner};
use mission::scenario::{Controller, Model, Scenario};

fn options() -> RunOptions {
    RunOptions {
        controller: Some(Controller::Adrc),
        model: Some(Model::Full),
        rate_hz: Some(250.0),
        duration_s: Some(60.0),
        // Sensor noise (and whatever else): the scenario's (case1: ideal sensors).
        ..RunOptions::default()
    }
}

/// This thread's CPU time so far, s (`/proc/thread-self/schedstat`: ns on a CPU).
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// Timings of `f`: (wall best, wall median, CPU best) of 5, s.
fn time5(mut f: impl FnMut()) -> (f64, f64, f64) {
    let mut wall = Vec::new();
    let mut cpu = Vec::new();
    for _ in 0..5 {
        let (t0, c0) = (Instant::now(), thread_cpu_s());
        f();
        wall.push(t0.elapsed().as_secs_f64());
        cpu.push(thread_cpu_s() - c0);
    }
    wall.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    (wall[0], wall[2], cpu[0])
}

/// CPU time (user + system) of the waited-for children so far, s.
fn children_cpu_s() -> f64 {
    use nix::sys::resource::{getrusage, UsageWho};
    getrusage(UsageWho::RUSAGE_CHILDREN).map_or(f64::NAN, |u| {
        let tv = |t: nix::sys::time::TimeVal| t.tv_sec() as f64 + t.tv_usec() as f64 * 1e-6;
        tv(u.user_time()) + tv(u.system_time())
    })
}

/// One 60 s run as the closed-loop bench flies it.
fn fly(scn: &Scenario) {
    let mut r = Runner::new(scn, &options()).expect("runner");
    let mut trace = Vec::with_capacity(r.spec().ticks as usize);
    r.run_into(&mut trace);
    assert_eq!(trace.len(), 15_000);
    std::hint::black_box(trace);
}

fn main() {
    let scn = Scenario::find_and_load("case1").expect("case1 scenario");
    let jobs: usize = std::env::var("SWEEP_BENCH_JOBS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let campaign = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/bench_case1.toml");
    let runs = mission::sweep::load(&campaign)
        .expect("bench campaign")
        .campaign
        .total() as usize;

    // 1. T1, and the trace's share of a run.
    let (before_best, before_med, before_cpu) = time5(|| fly(&scn));
    let (_, _, steps_cpu) = time5(|| {
        let mut r = Runner::new(&scn, &options()).expect("runner");
        let mut n = 0;
        while r.step().is_some() {
            n += 1;
        }
        assert_eq!(n, 15_000);
    });
    let (_, _, run_cpu) = time5(|| {
        std::hint::black_box(inprocess::run(&scn, &options()).expect("run"));
    });

    // 2. The bare floor: the bench loop on `jobs` threads.
    let next = AtomicUsize::new(0);
    let t0 = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                while next.fetch_add(1, Ordering::Relaxed) < runs {
                    fly(&scn);
                }
            });
        }
    });
    let floor_wall = t0.elapsed().as_secs_f64();

    // 3. The sweep.
    let out = std::env::temp_dir().join(format!("slung-sweep-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let (t0, c0) = (Instant::now(), children_cpu_s());
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_mission"))
        .arg("sweep")
        .arg(&campaign)
        .args(["--jobs", &jobs.to_string(), "--no-progress", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .status()
        .expect("mission sweep");
    let wall = t0.elapsed().as_secs_f64();
    let sweep_cpu = children_cpu_s() - c0;
    assert!(st.success(), "mission sweep failed: {st}");
    let rows = std::fs::read_to_string(out.join("results.csv"))
        .expect("results.csv")
        .lines()
        .count()
        - 1;
    assert_eq!(rows, runs);
    let _ = std::fs::remove_dir_all(&out);

    // 4. T1 again.
    let (after_best, after_med, after_cpu) = time5(|| fly(&scn));
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();

    let best = before_best.min(after_best);
    let med = 0.5 * (before_med + after_med);
    let cpu1 = before_cpu.min(after_cpu);
    let per_min = rows as f64 / wall * 60.0;
    let floor_per_min = runs as f64 / floor_wall * 60.0;
    let ideal = jobs as f64 * 60.0 / best;
    let ideal_med = jobs as f64 * 60.0 / med;
    println!(
        "load average: {} (on a shared machine the wall figures move with it; the floor and \
         the CPU ratio do not)",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "T1 (one 60 s case-1 run, closed-loop bench loop): wall best {:.1} ms, median {:.1} ms \
         (before {:.1}/{:.1}, after {:.1}/{:.1}); CPU best {:.1} ms",
        best * 1e3,
        med * 1e3,
        before_best * 1e3,
        before_med * 1e3,
        after_best * 1e3,
        after_med * 1e3,
        cpu1 * 1e3
    );
    println!(
        "inside one run (CPU, best of 5): stepping only {:.1} ms, trace kept {:.1} ms \
         ({:+.1} %), trace + metrics (inprocess::run, a sweep run) {:.1} ms ({:+.1} %)",
        steps_cpu * 1e3,
        cpu1 * 1e3,
        (cpu1 / steps_cpu - 1.0) * 100.0,
        run_cpu * 1e3,
        (run_cpu / steps_cpu - 1.0) * 100.0
    );
    println!("ideal {jobs} × 60 s / T1: {ideal:.0} runs/min (T1 best), {ideal_med:.0} (T1 median)");
    println!(
        "bare floor, {jobs} threads × the bench loop: {runs} runs in {floor_wall:.2} s = \
         {floor_per_min:.0} runs/min = {:.3} × ideal",
        floor_per_min / ideal
    );
    println!(
        "mission sweep --jobs {jobs}: {rows} runs in {wall:.2} s = {per_min:.0} runs/min = \
         {:.3} × ideal (T1 best), {:.3} × ideal (T1 median), {:.3} × bare floor",
        per_min / ideal,
        per_min / ideal_med,
        per_min / floor_per_min
    );
    println!(
        "mission sweep CPU: {sweep_cpu:.2} s = {:.1} ms per run = {:.3} × T1's CPU",
        sweep_cpu / rows as f64 * 1e3,
        sweep_cpu / rows as f64 / cpu1
    );
    println!(
        "SWEEP_BENCH jobs={jobs} runs={runs} t1_best_s={best:.6} t1_median_s={med:.6} \
         ideal_per_min={ideal:.1} floor_per_min={floor_per_min:.1} sweep_per_min={per_min:.1}"
    );
}
