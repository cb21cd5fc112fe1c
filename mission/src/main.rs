//! # `mission` command line
//!
//! `mission run <scenario> [--controller adrc|pbc] [--model full|longitudinal] [--rate HZ]
//! [--out DIR] [--noise]` flies a scenario in-process (plant + sensors + flight control, no
//! sockets) and writes `DIR/trace.csv`, `DIR/metrics.json` and `DIR/params.json` (every
//! autopilot parameter flown, `{NAME: value}`) (default DIR
//! `out/<scenario>-<controller>-<model>`, relative to the current directory), then prints a
//! summary table.
//!
//! With `--controller both` it flies the scenario once per controller into `DIR/adrc` and
//! `DIR/pbc` (default DIR `out/<scenario>-<model>`) and writes `DIR/report.html` comparing
//! them. Every run directory also gets its own `report.html`.
//!
//! `mission compare DIR... [--out FILE]` overlays several run directories (each with
//! `trace.csv` and `metrics.json`) in one report (default `report.html` in the current
//! directory).
//!
//! `<scenario>` is a path to a scenario file, or a bare name looked up as `<name>.toml` in
//! `$MISSION_SCENARIOS_DIR`, then in `mission/scenarios/` of the workspace the executable
//! was built in, then in the source tree it was compiled from (see
//! `mission::scenario::scenario_dirs`).
//!
//! Exit codes: 0 success; 2 bad command line, unknown scenario or bad scenario file (the
//! message names the file and the field); 1 anything else (e.g. cannot write the outputs).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use mission::inprocess::{self, RunOptions, RunOutput};
use mission::report;
use mission::scenario::{Controller, Model, Scenario};

#[derive(Debug, Parser)]
#[command(
    name = "mission",
    version,
    about = "Fly slung-load scenarios and compute metrics"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fly a scenario in-process and write trace.csv and metrics.json.
    Run {
        /// Scenario file path, or a name in mission/scenarios (e.g. case1, case2).
        scenario: String,
        /// Outer-loop controller (default: the scenario's); `both` flies ADRC and PBC and
        /// writes a comparison report.
        #[arg(long, value_enum)]
        controller: Option<ControllerChoice>,
        /// Plant model (default: the scenario's).
        #[arg(long, value_enum)]
        model: Option<Model>,
        /// Control rate, Hz; must divide the physics rate (1000 Hz by default).
        #[arg(long, default_value_t = inprocess::DEFAULT_RATE_HZ)]
        rate: f64,
        /// Output directory (default out/<scenario>-<controller>-<model>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Switch the sensor noise models on.
        #[arg(long)]
        noise: bool,
    },
    /// Overlay several run directories in one report.html.
    Compare {
        /// Run directories, each with trace.csv and metrics.json (params.json optional).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output HTML file.
        #[arg(long, default_value = "report.html")]
        out: PathBuf,
    },
}

/// `--controller`: one of the two, or both for a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ControllerChoice {
    Adrc,
    Pbc,
    Both,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            scenario,
            controller,
            model,
            rate,
            out,
            noise,
        } => {
            let scn = match Scenario::find_and_load(&scenario) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            let controllers: Vec<Option<Controller>> = match controller {
                None => vec![None],
                Some(ControllerChoice::Adrc) => vec![Some(Controller::Adrc)],
                Some(ControllerChoice::Pbc) => vec![Some(Controller::Pbc)],
                Some(ControllerChoice::Both) => vec![Some(Controller::Adrc), Some(Controller::Pbc)],
            };
            let comparing = controllers.len() > 1;
            let mut run_dirs = Vec::new();
            for ctrl in controllers {
                let opt = RunOptions {
                    controller: ctrl,
                    model,
                    rate_hz: Some(rate),
                    noise: noise.then_some(true),
                    duration_s: None,
                };
                let output = match inprocess::run(&scn, &opt) {
                    Ok(o) => o,
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::from(2);
                    }
                };
                let s = &output.spec;
                let dir = match (&out, comparing) {
                    (Some(d), false) => d.clone(),
                    (Some(d), true) => d.join(s.controller.name()),
                    (None, false) => PathBuf::from("out").join(format!(
                        "{}-{}-{}",
                        s.scenario,
                        s.controller.name(),
                        s.model.name()
                    )),
                    (None, true) => PathBuf::from("out")
                        .join(format!("{}-{}", s.scenario, s.model.name()))
                        .join(s.controller.name()),
                };
                if let Err(e) = write_outputs(&dir, &output) {
                    eprintln!("error: {}: {e}", dir.display());
                    return ExitCode::from(1);
                }
                print_summary(&dir, &output);
                run_dirs.push(dir);
            }
            if comparing {
                let parent = run_dirs[0]
                    .parent()
                    .map(PathBuf::from)
                    .unwrap_or_else(|| PathBuf::from("."));
                let report = parent.join("report.html");
                if let Err(code) = compare(&run_dirs, &report) {
                    return code;
                }
            }
            ExitCode::SUCCESS
        }
        Command::Compare { dirs, out } => match compare(&dirs, &out) {
            Ok(()) => ExitCode::SUCCESS,
            Err(code) => code,
        },
    }
}

/// Loads each run directory and writes one comparison report.
fn compare(dirs: &[PathBuf], out: &std::path::Path) -> Result<(), ExitCode> {
    let mut runs = Vec::with_capacity(dirs.len());
    for d in dirs {
        match report::RunData::load(d) {
            Ok(r) => runs.push(r),
            Err(e) => {
                eprintln!("error: {}: {e}", d.display());
                return Err(ExitCode::from(2));
            }
        }
    }
    match report::write_comparison(&runs, out) {
        Ok(()) => {
            println!("wrote {}", out.display());
            Ok(())
        }
        Err(e) => {
            eprintln!("error: {e}");
            Err(ExitCode::from(1))
        }
    }
}

fn write_outputs(dir: &std::path::Path, o: &RunOutput) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    mission::trace::write_csv_file(&dir.join("trace.csv"), &o.trace)?;
    let json = serde_json::to_string_pretty(&o.metrics).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("metrics.json"), json + "\n")?;
    // The autopilot parameters flown, {NAME: value}, for the report.
    let params: serde_json::Map<String, serde_json::Value> = o
        .params
        .iter()
        .map(|(k, v)| (k.clone(), serde_json::json!(v)))
        .collect();
    let json = serde_json::to_string_pretty(&params).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("params.json"), json + "\n")?;
    let run = report::RunData::load(dir).map_err(std::io::Error::other)?;
    report::write_report(&run, &dir.join("report.html")).map_err(std::io::Error::other)
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.abs() >= 1e6 => format!("{x:.2e}"),
        Some(x) => format!("{x:.digits$}"),
        None => "—".to_string(),
    }
}

fn print_summary(dir: &std::path::Path, o: &RunOutput) {
    let s = &o.spec;
    println!(
        "{}: {} on the {} model, {} Hz control, {} physics substeps, noise {}",
        s.scenario,
        s.controller.name(),
        s.model.name(),
        s.rate_hz,
        s.substeps,
        if s.noise { "on" } else { "off" }
    );
    if let Some(t) = o.stopped_at_s {
        println!("plant stopped at t = {t:.3} s (non-finite or singular state)");
    }
    println!(
        "{:<8} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "window",
        "swing<2°",
        "swing<.5°",
        "swing pk°",
        "x pk m",
        "x 2% s",
        "z pk m",
        "z 2% s",
        "pitch pk°",
        "TD_z"
    );
    for w in &o.metrics.windows {
        println!(
            "{:<8} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
            w.name,
            fmt(w.swing_settle_2deg_s, 2),
            fmt(w.swing_settle_0p5deg_s, 2),
            fmt(w.swing_peak_deg, 2),
            fmt(w.x_peak_err_m, 3),
            fmt(w.x_settle_2pct_s, 2),
            fmt(w.z_peak_err_m, 3),
            fmt(w.z_settle_2pct_s, 2),
            fmt(w.pitch_peak_deg, 2),
            fmt(w.td_z_final, 3),
        );
    }
    println!(
        "wrote {}, {}, {} and {}",
        dir.join("trace.csv").display(),
        dir.join("metrics.json").display(),
        dir.join("params.json").display(),
        dir.join("report.html").display()
    );
}
