//! # `slung_fuzz`: the long fuzz run (`tools/fuzz.sh`)
//!
//! Runs each target (all, or those named) for `--inputs` inputs from `--seed` and prints one
//! line per target: inputs, wall time, inputs/s, slowest input, panics, hangs, invariant
//! violations; a failing target prints its minimal input. A watchdog thread ends the run
//! (exit 3) if no input completes for `--watchdog-s` seconds: an input that never returns
//! is a hang the per-input timer cannot see. Exit 1 when any target failed.

use clap::Parser;
use slung_fuzz::{Budget, Progress, TARGETS};
use std::sync::Arc;
use std::time::Duration;

#[derive(Parser, Debug)]
#[command(about = "Fuzz every outside input of slung-sitl (long run)")]
struct Args {
    /// Inputs per target.
    #[arg(long, default_value_t = 1_000_000)]
    inputs: u32,
    /// Seed of the input generators.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Only these targets (default: all).
    #[arg(long = "target")]
    targets: Vec<String>,
    /// An input taking longer than this is a hang, ms.
    #[arg(long, default_value_t = 2000)]
    hang_ms: u64,
    /// End the run if no input completes for this long, s.
    #[arg(long, default_value_t = 60)]
    watchdog_s: u64,
    /// List the targets and exit.
    #[arg(long)]
    list: bool,
}

fn main() {
    let args = Args::parse();
    if args.list {
        for t in TARGETS {
            println!("{:<20} {}", t.name, t.about);
        }
        return;
    }
    for name in &args.targets {
        if slung_fuzz::target(name).is_none() {
            eprintln!("unknown target {name} (--list shows them)");
            std::process::exit(2);
        }
    }
    let progress = Arc::new(Progress::default());
    let watch = Arc::clone(&progress);
    let limit = Duration::from_secs(args.watchdog_s.max(1));
    std::thread::spawn(move || {
        let mut last = watch.get();
        loop {
            std::thread::sleep(limit);
            let now = watch.get();
            if now == last {
                eprintln!("HANG: no input completed in {limit:?} (after {now} inputs in all)");
                std::process::exit(3);
            }
            last = now;
        }
    });
    let mut budget = Budget::new(args.inputs, args.seed);
    budget.hang_after = Duration::from_millis(args.hang_ms);
    println!(
        "{:<20} {:>9} {:>9} {:>9} {:>10} {:>6} {:>5} {:>9}",
        "target", "inputs", "time_s", "inputs/s", "slowest_ms", "panics", "hangs", "violation"
    );
    let mut failed = false;
    let (mut total_inputs, mut total_s) = (0u64, 0.0f64);
    for t in TARGETS
        .iter()
        .filter(|t| args.targets.is_empty() || args.targets.iter().any(|n| n == t.name))
    {
        let r = (t.run)(&budget, &progress);
        let s = r.elapsed.as_secs_f64();
        total_inputs += r.inputs;
        total_s += s;
        println!(
            "{:<20} {:>9} {:>9.1} {:>9.0} {:>10.2} {:>6} {:>5} {:>9}",
            r.target,
            r.inputs,
            s,
            r.inputs as f64 / s.max(1e-9),
            r.slowest.as_secs_f64() * 1e3,
            r.panics,
            r.hangs,
            r.violations
        );
        if let Some(f) = &r.failure {
            println!("  FAILED: {f}");
            failed = true;
        }
    }
    println!(
        "total: {total_inputs} inputs in {total_s:.1} s, {}",
        if failed {
            "FAILURES"
        } else {
            "0 panics, 0 hangs, 0 violations"
        }
    );
    std::process::exit(i32::from(failed));
}
