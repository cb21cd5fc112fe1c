//! # Local sweep: the pending runs on N threads, rows written as they finish
//!
//! Input: a [`Campaign`], its [`Schema`], an open [`ResultsDir`] and [`LocalOptions`] (job
//! count, traces, progress bar, a stop flag). Output: the finished directory ([`Outcome`]).
//!
//! `jobs` worker threads (`sweep-<k>`) take the next pending run number from a shared
//! counter (a work queue: a slow run never holds others back), compute its row and send it
//! to this thread, which appends it to `results.csv` at once and advances the progress bar
//! (done/total, runs per minute, ETA; drawn only on a terminal). A row depends on its run
//! number only, so the job count changes the order rows are appended in, never their
//! content; the file is put in run order at the end. When the stop flag rises (Ctrl-C),
//! workers finish the run in hand and take no new one; the rows so far are kept (and the
//! summary written), and `--resume` continues.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};

use super::campaign::Campaign;
use super::execute;
use super::results::{Finished, ResultsDir};
use super::row::{Row, Schema};
use super::SweepError;

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct LocalOptions {
    /// Worker threads (≥ 1).
    pub jobs: usize,
    /// Write each run's trace, metrics and report under this directory.
    pub traces: Option<std::path::PathBuf>,
    /// Draw the progress bar (on a terminal).
    pub progress: bool,
}

/// What a local sweep did.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The directory's final state.
    pub finished: Finished,
    /// Runs computed by this invocation.
    pub ran: u64,
    /// Wall time of the runs, s.
    pub wall_s: f64,
    /// Stopped by the stop flag before every run was done.
    pub interrupted: bool,
}

fn progress_bar(total: u64, done: u64, show: bool) -> ProgressBar {
    let pb = ProgressBar::with_draw_target(
        Some(total),
        if show {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    let style = ProgressStyle::with_template(
        "{elapsed_precise} [{bar:36.cyan/blue}] {pos}/{len} runs · {rate} · ETA {eta}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
        let _ = write!(w, "{:.0} runs/min", s.per_sec() * 60.0);
    })
    .progress_chars("=> ");
    pb.set_style(style);
    pb.set_position(done);
    pb.reset_eta();
    pb
}

/// Runs the directory's pending runs (see the module header). `stop` is polled between
/// runs.
pub fn run(
    c: &Campaign,
    schema: &Schema,
    mut results: ResultsDir,
    opt: &LocalOptions,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Outcome, SweepError> {
    let pending = results.pending();
    let jobs = opt.jobs.max(1).min(pending.len().max(1));
    let pb = progress_bar(results.shard_runs(), results.done(), opt.progress);
    let next = AtomicUsize::new(0);
    let t0 = Instant::now();
    let mut ran = 0u64;
    let mut failure: Option<SweepError> = None;
    if let Some(d) = &opt.traces {
        std::fs::create_dir_all(d).map_err(|source| SweepError::Io {
            path: d.display().to_string(),
            source,
        })?;
    }
    std::thread::scope(|s| {
        let (tx, rx) = mpsc::sync_channel::<Row>(4 * jobs);
        for k in 0..jobs {
            let tx = tx.clone();
            let (pending, next, traces) = (&pending, &next, opt.traces.as_deref());
            let spawned = std::thread::Builder::new()
                .name(format!("sweep-{k}"))
                .spawn_scoped(s, move || loop {
                    if stop() {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&index) = pending.get(i) else { break };
                    let row = execute::run_row(c, schema, index, traces);
                    if tx.send(row).is_err() {
                        break;
                    }
                });
            if let Err(e) = spawned {
                failure = Some(SweepError::Io {
                    path: "(worker thread)".into(),
                    source: e,
                });
                break;
            }
        }
        drop(tx);
        for row in rx {
            if let Err(e) = results.append(&row) {
                failure = Some(e);
                // Dropping the receiver stops the workers at their next row.
                break;
            }
            ran += 1;
            pb.inc(1);
        }
    });
    pb.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    if let Some(e) = failure {
        return Err(e);
    }
    let interrupted = results.done() < results.shard_runs();
    let finished = results.finish(c)?;
    Ok(Outcome {
        finished,
        ran,
        wall_s,
        interrupted,
    })
}
