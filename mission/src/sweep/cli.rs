//! # `mission sweep`: the command line of a sweep
//!
//! `mission sweep CAMPAIGN [--jobs N] [--out DIR] [--shard i/n] [--resume] [--keep-traces]
//! [--no-progress] [--check]` runs the campaign's runs (of shard i of n) in-process on N
//! threads (default: every core) and writes `DIR/results.csv`, `results.parquet` and
//! `summary.html` (default DIR `out/sweep-<name>`, or `out/sweep-<name>-shard<i>of<n>`).
//! `--keep-traces` also writes each run's trace, metrics and report to `DIR/traces/run-<n>/`.
//! `--check` validates the campaign and prints its size without running it.
//!
//! `mission sweep CAMPAIGN --merge DIR... [--out DIR]` merges results directories (shards)
//! of one campaign into one (default `out/sweep-<name>`).
//!
//! `mission sweep CAMPAIGN --ray ADDRESS [--out DIR] [--shard i/n] [--resume]` runs it on a
//! Ray cluster instead: it starts `tools/ray_sweep.py` (with `$SLUNG_PYTHON`, default
//! `python3`; the script is looked up in `$SLUNG_TOOLS_DIR`, then `tools/` of the workspace
//! this binary was built in), which needs the `pyslung` wheel and `ray` installed.
//!
//! Exit codes: 0 every run has its row (whatever the runs' statuses); 2 bad command line or
//! campaign (the message names the file and the key), or an output directory that holds
//! other results; 1 anything else (a file that cannot be written); 130 stopped by Ctrl-C or
//! SIGTERM (the rows written are kept: continue with `--resume`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::local::{self, LocalOptions};
use super::results::{self, Shard};
use super::{Loaded, SweepError};

/// `mission sweep`'s arguments.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Campaign file (TOML; format in mission/sweeps/README.md).
    pub campaign: PathBuf,
    /// Worker threads (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output directory (default out/sweep-<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only shard i of n (the runs whose number is i mod n), e.g. 0/4.
    #[arg(long, value_name = "i/n")]
    pub shard: Option<Shard>,
    /// Continue the sweep in --out: skip the runs already in its results.csv.
    #[arg(long)]
    pub resume: bool,
    /// Also write each run's trace.csv, metrics.json, params.json and report.html to
    /// DIR/traces/run-<n>/.
    #[arg(long)]
    pub keep_traces: bool,
    /// Run on the Ray cluster at ADDRESS (e.g. 10.0.0.5:6379 or auto) through
    /// tools/ray_sweep.py.
    #[arg(long, value_name = "ADDRESS")]
    pub ray: Option<String>,
    /// Merge these results directories (shards of this campaign) into --out.
    #[arg(long, value_name = "DIR", num_args = 1.., conflicts_with_all = ["ray", "resume", "shard", "keep_traces"])]
    pub merge: Vec<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Validate the campaign and print its size; run nothing.
    #[arg(long)]
    pub check: bool,
}

fn exit_for(e: &SweepError) -> ExitCode {
    match e {
        SweepError::Campaign(_) | SweepError::Exists { .. } | SweepError::Mismatch { .. } => {
            ExitCode::from(2)
        }
        _ => ExitCode::from(1),
    }
}

/// The default output directory.
pub fn default_out(name: &str, shard: Option<Shard>) -> PathBuf {
    let base = PathBuf::from("out");
    match shard {
        Some(s) if s.count > 1 => base.join(format!("sweep-{name}-shard{}of{}", s.index, s.count)),
        _ => base.join(format!("sweep-{name}")),
    }
}

/// Where `tools/ray_sweep.py` is.
pub fn ray_script() -> Option<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(d) = std::env::var_os("SLUNG_TOOLS_DIR") {
        dirs.push(PathBuf::from(d));
    }
    if let Ok(exe) = std::env::current_exe() {
        for up in exe.ancestors().skip(2).take(3) {
            dirs.push(up.join("tools"));
        }
    }
    dirs.push(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join("tools"),
    );
    dirs.into_iter()
        .map(|d| d.join("ray_sweep.py"))
        .find(|p| p.is_file())
}

fn statuses_text(f: &results::Finished) -> String {
    f.statuses
        .iter()
        .map(|(s, n)| format!("{s} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn print_written(dir: &Path) {
    println!(
        "wrote {}, {} and {}",
        dir.join(results::RESULTS_CSV).display(),
        dir.join(results::RESULTS_PARQUET).display(),
        dir.join(results::SUMMARY_HTML).display()
    );
}

/// `mission sweep`.
pub fn main(a: SweepArgs) -> ExitCode {
    let loaded = match super::load(&a.campaign) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return exit_for(&e);
        }
    };
    let c = &loaded.campaign;
    if a.check {
        println!(
            "campaign {}: {} runs ({} points × {} controller(s) × {} sensing × {} seed(s)), {} columns; valid",
            c.name,
            c.total(),
            c.points(),
            c.controllers.len().max(1),
            c.sensing.len().max(1),
            c.replicates,
            loaded.schema.columns.len()
        );
        return ExitCode::SUCCESS;
    }
    if !a.merge.is_empty() {
        let out = a.out.clone().unwrap_or_else(|| default_out(&c.name, None));
        return match results::merge(&a.merge, &out, c, &loaded.schema) {
            Ok(f) => {
                println!(
                    "merged {} directories: {} of {} runs ({})",
                    a.merge.len(),
                    f.rows,
                    f.expected,
                    statuses_text(&f)
                );
                if f.rows < f.expected {
                    println!(
                        "warning: {} runs missing (shards not run or not finished)",
                        f.expected - f.rows
                    );
                }
                print_written(&out);
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                exit_for(&e)
            }
        };
    }
    let shard = a.shard.unwrap_or_default();
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| default_out(&c.name, a.shard));
    if let Some(addr) = &a.ray {
        if a.keep_traces || a.jobs.is_some() {
            eprintln!(
                "error: --keep-traces and --jobs are local options (on Ray the cluster's CPUs set the parallelism)"
            );
            return ExitCode::from(2);
        }
        return ray(&a, addr, &out, shard);
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        eprintln!("error: --jobs must be at least 1");
        return ExitCode::from(2);
    }
    run_local(&loaded, &a, &out, shard, jobs)
}

fn run_local(loaded: &Loaded, a: &SweepArgs, out: &Path, shard: Shard, jobs: usize) -> ExitCode {
    let c = &loaded.campaign;
    let dir = match results::ResultsDir::open(out, c, &loaded.schema, shard, a.resume) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return exit_for(&e);
        }
    };
    if a.resume {
        println!(
            "resuming {}: {} of {} rows already written{}",
            out.display(),
            dir.resumed_rows(),
            dir.shard_runs(),
            if dir.dropped_partial() {
                " (a last line cut short was dropped: that run runs again)"
            } else {
                ""
            }
        );
    }
    let todo = dir.shard_runs() - dir.done();
    println!(
        "sweep {}: {todo} runs to go of {}{} on {jobs} thread(s) → {}",
        c.name,
        dir.shard_runs(),
        if shard.count > 1 {
            format!(" (shard {shard} of {} runs)", c.total())
        } else {
            String::new()
        },
        out.display()
    );
    let stop = crate::sitl::StopSignal::install();
    let opt = LocalOptions {
        jobs,
        traces: a.keep_traces.then(|| out.join("traces")),
        progress: !a.no_progress,
    };
    match local::run(c, &loaded.schema, dir, &opt, &|| stop.raised()) {
        Ok(o) => {
            let rate = if o.wall_s > 0.0 {
                o.ran as f64 / o.wall_s * 60.0
            } else {
                0.0
            };
            println!(
                "{} of {} rows ({}); {} runs in {:.2} s: {:.0} runs/min",
                o.finished.rows,
                o.finished.expected,
                statuses_text(&o.finished),
                o.ran,
                o.wall_s,
                rate
            );
            print_written(out);
            if o.interrupted {
                eprintln!(
                    "interrupted: {} runs not done; continue with --resume --out {}",
                    o.finished.expected - o.finished.rows,
                    out.display()
                );
                return ExitCode::from(130);
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            exit_for(&e)
        }
    }
}

fn ray(a: &SweepArgs, addr: &str, out: &Path, shard: Shard) -> ExitCode {
    let Some(script) = ray_script() else {
        eprintln!(
            "error: tools/ray_sweep.py not found (set SLUNG_TOOLS_DIR to the directory holding it)"
        );
        return ExitCode::from(1);
    };
    let python = std::env::var_os("SLUNG_PYTHON").unwrap_or_else(|| "python3".into());
    let mut cmd = std::process::Command::new(&python);
    cmd.arg(&script)
        .arg(&a.campaign)
        .arg("--address")
        .arg(addr)
        .arg("--out")
        .arg(out)
        .arg("--shard")
        .arg(shard.to_string());
    if a.resume {
        cmd.arg("--resume");
    }
    if a.no_progress {
        cmd.arg("--no-progress");
    }
    match cmd.status() {
        Ok(s) => match s.code() {
            Some(0) => ExitCode::SUCCESS,
            Some(c) => ExitCode::from(u8::try_from(c).unwrap_or(1)),
            None => ExitCode::from(1),
        },
        Err(e) => {
            eprintln!(
                "error: cannot start {} {}: {e} (set SLUNG_PYTHON to a Python with ray and pyslung)",
                python.to_string_lossy(),
                script.display()
            );
            ExitCode::from(1)
        }
    }
}
