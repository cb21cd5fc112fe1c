//! # Fuzz targets for every input of slung-sitl that comes from outside
//!
//! One target per decoder or protocol state machine that takes outside bytes (see
//! [`TARGETS`]): the ground-station codec and router, the mission protocol, the parameter
//! service, the command handler, the HIL link's decoders and clock state machines, and the
//! file readers (scenario and plant TOML, QGC `.plan`, `QGC WPL 110`, `.params`).
//!
//! Harness: [proptest](https://docs.rs/proptest) on stable Rust, seeded (ChaCha, the seed
//! given), no failure-persistence files. Each target draws raw bytes *and* structure-aware
//! inputs (valid frames or files with mutated fields, valid protocol sequences with hostile
//! interleavings) and after every input checks the target's invariants against a model
//! (stored mission and parameters unchanged unless a valid request changed them, …). The
//! runner ([`run`]) adds the two invariants every target shares:
//! - **no panic**: a panic is caught, counted and reported as a failure with the (shrunk)
//!   input;
//! - **no hang**: every input is timed; one that takes longer than [`Budget::hang_after`]
//!   twice in a row (a loaded machine stalls processes for seconds now and then) is a
//!   failure ("hang"). The long-run binary adds a watchdog for inputs that never return.
//!
//! A failing input stops its target and is shrunk to a minimal one, printed in the
//! [`Report`]. Bounded runs are in `tests/all/fuzz_bounded.rs` (the test suite), long runs in
//! `tools/fuzz.sh` (the `slung_fuzz` binary).

pub mod frames;
pub mod targets;

use proptest::strategy::Strategy;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// How much to run and with which seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Inputs to run (proptest cases).
    pub inputs: u32,
    /// Seed of the input generator (same seed, same inputs).
    pub seed: u64,
    /// One input taking longer than this is a hang.
    pub hang_after: Duration,
}

impl Budget {
    /// `inputs` inputs from `seed`, hang bound 2 s (generous: a loaded 2-core machine).
    pub fn new(inputs: u32, seed: u64) -> Self {
        Self {
            inputs,
            seed,
            hang_after: Duration::from_secs(2),
        }
    }
}

/// What a target's run found.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Target name.
    pub target: &'static str,
    /// Inputs run (including the failing one and shrink steps are not counted).
    pub inputs: u64,
    /// Inputs that panicked (0 or 1: a failure stops the target).
    pub panics: u64,
    /// Inputs that took longer than the hang bound (0 or 1).
    pub hangs: u64,
    /// Inputs that broke an invariant other than panic/hang (0 or 1).
    pub violations: u64,
    /// The failure, with the minimal input, if any.
    pub failure: Option<String>,
    /// Wall time of the run.
    pub elapsed: Duration,
    /// Slowest single input.
    pub slowest: Duration,
}

impl Report {
    /// No panic, no hang, no broken invariant.
    pub fn clean(&self) -> bool {
        self.failure.is_none()
    }
}

/// A target: its name and its runner.
#[derive(Debug, Clone, Copy)]
pub struct Target {
    /// Name (`tools/fuzz.sh --target NAME`).
    pub name: &'static str,
    /// What it covers.
    pub about: &'static str,
    /// Run it.
    pub run: fn(&Budget, &Progress) -> Report,
}

/// Inputs done so far, for a watchdog in another thread.
#[derive(Debug, Default)]
pub struct Progress(pub AtomicU64);

impl Progress {
    /// Inputs run so far.
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// Every target, in the order the long run takes them.
pub const TARGETS: &[Target] = targets::ALL;

/// Look a target up by name.
pub fn target(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}

/// Why an input failed, before shrinking.
fn kind_of(msg: &str) -> (u64, u64, u64) {
    if msg.starts_with("panic") {
        (1, 0, 0)
    } else if msg.starts_with("hang") {
        (0, 1, 0)
    } else {
        (0, 0, 1)
    }
}

thread_local! {
    static QUIET_PANICS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    /// Where the last quiet panic happened (file:line:column), for the report.
    static PANIC_AT: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// A panic hook that stays silent while a target runs on this thread (the runner reports
/// the panic with its input), and prints as usual otherwise.
fn install_quiet_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if QUIET_PANICS.with(|q| q.get()) {
                let at = info.location().map(|l| l.to_string());
                PANIC_AT.with(|p| *p.borrow_mut() = at);
            } else {
                default(info);
            }
        }));
    });
}

fn panic_message(e: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = e.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = e.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic".to_string()
    }
}

/// Whether `value` is still slower than the hang bound when run once more.
fn slow_again<V, F: Fn(&V) -> Result<(), String>>(check: &F, value: &V, budget: &Budget) -> bool {
    let t0 = Instant::now();
    let again = catch_unwind(AssertUnwindSafe(|| check(value)));
    again.is_err() || t0.elapsed() > budget.hang_after
}

/// Run `check` on `budget.inputs` inputs drawn from `strategy`. `check` returns `Err(why)`
/// when an invariant breaks; panics and slow inputs are caught here.
pub fn run<S, F>(
    target: &'static str,
    budget: &Budget,
    progress: &Progress,
    strategy: S,
    check: F,
) -> Report
where
    S: Strategy,
    S::Value: std::fmt::Debug,
    F: Fn(&S::Value) -> Result<(), String>,
{
    install_quiet_hook();
    let mut seed = [0u8; 32];
    seed[..8].copy_from_slice(&budget.seed.to_le_bytes());
    seed[8..16].copy_from_slice(&(target.len() as u64).to_le_bytes());
    for (i, b) in target.bytes().enumerate() {
        seed[16 + i % 16] ^= b;
    }
    let config = Config {
        cases: budget.inputs,
        failure_persistence: None,
        max_shrink_iters: 2000,
        max_shrink_time: 60_000,
        max_global_rejects: u32::MAX,
        verbose: 0,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed));
    let inputs = std::cell::Cell::new(0u64);
    let slowest = std::cell::Cell::new(Duration::ZERO);
    let shrinking = std::cell::Cell::new(false);
    let started = Instant::now();
    QUIET_PANICS.with(|q| q.set(true));
    let result = runner.run(&strategy, |value| {
        let t0 = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| check(&value)));
        let took = t0.elapsed();
        if !shrinking.get() {
            inputs.set(inputs.get() + 1);
            progress.0.fetch_add(1, Ordering::Relaxed);
            slowest.set(slowest.get().max(took));
        }
        let failure = match outcome {
            Err(p) => {
                let at = PANIC_AT.with(|a| a.borrow_mut().take()).unwrap_or_default();
                Some(format!("panic: {} (at {at})", panic_message(p.as_ref())))
            }
            Ok(Err(why)) => Some(format!("invariant: {why}")),
            // A slow input is timed again: a loaded machine can stall a process for
            // seconds, a real hang is slow every time.
            Ok(Ok(())) if took > budget.hang_after && slow_again(&check, &value, budget) => {
                Some(format!(
                    "hang: one input took {took:?}, and again over {:?}",
                    budget.hang_after
                ))
            }
            Ok(Ok(())) => None,
        };
        match failure {
            Some(f) => {
                shrinking.set(true);
                Err(TestCaseError::fail(f))
            }
            None => Ok(()),
        }
    });
    QUIET_PANICS.with(|q| q.set(false));
    let elapsed = started.elapsed();
    let (failure, (panics, hangs, violations)) = match result {
        Ok(()) => (None, (0, 0, 0)),
        Err(TestError::Fail(why, value)) => {
            let why = why.message().to_string();
            let counts = kind_of(&why);
            (Some(format!("{why}\n  minimal input: {value:?}")), counts)
        }
        Err(TestError::Abort(why)) => (Some(format!("aborted: {}", why.message())), (0, 0, 1)),
    };
    Report {
        target,
        inputs: inputs.get(),
        panics,
        hangs,
        violations,
        failure,
        elapsed,
        slowest: slowest.get(),
    }
}
