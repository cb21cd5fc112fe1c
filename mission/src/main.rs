//! # `mission` command line
//!
//! `mission run <scenario> [--controller adrc|pbc|swing|both|all] [--model full|longitudinal] [--rate HZ]
//! [--out DIR] [--noise] [--sensing ideal|mocap|gps|rtk]` flies a scenario in-process (plant + sensors + flight control, no
//! sockets) and writes `DIR/trace.csv`, `DIR/metrics.json` and `DIR/params.json` (every
//! autopilot parameter flown, `{NAME: value}`) (default DIR
//! `out/<scenario>-<controller>-<model>`, relative to the current directory), then prints a
//! summary table.
//!
//! With `--controller both` it flies the scenario once per controller into `DIR/adrc` and
//! `DIR/pbc` (default DIR `out/<scenario>-<model>`) and writes `DIR/report.html` comparing
//! them; `--controller all` adds the swing-damping controller (`DIR/swing`) for the
//! three-way comparison. Every run directory also gets its own `report.html`.
//!
//! `mission sitl [--speed N] [--controller adrc|pbc|swing] [--scenario NAME|FILE] [--model M]
//! [--sensing P] [--sim-port P] [--log-dir DIR] [-- AUTOPILOT_ARGS...]` starts `sim_bridge` and
//! `autopilot` (`$SLUNG_BIN_DIR`, else built or found: `mission::binaries`) and keeps them running
//! until Ctrl-C, printing where ground stations connect (default scenario `ground`: disarmed
//! on the ground at home, payload on the ground; default speed 1 = real time). If either
//! process dies, the other is stopped and the exit code is 1 (nothing restarts silently).
//! The autopilot writes a ULog flight log per arming (`--ulog-dir DIR`, default the
//! `--log-dir` directory or `log/` in its data directory; `--no-ulog`).
//!
//! `--sensing` picks the sensing profile the simulator measures with (default: the
//! scenario's `[scenario] sensing`, else `ideal` for `run` and
//! `gps` (`mission::sitl::DEFAULT_SITL_SENSING`) for `sitl` and `fly`; the simulator's
//! `[sensors.home]` is given to the autopilot as its `--home`); `--noise` is the legacy
//! switch of the `ideal` profile (the other profiles are noisy by definition).
//!
//! `mission fly <scenario | plan file> [--controller] [--model] [--sensing] [--speed N] [--out DIR]
//! [--scenario NAME] [--sim-port P] [--gcs-port P] [--max-sim-time S] [--no-progress]` flies
//! it over MAVLink against both binaries as a ground station (see `mission::fly`) and
//! writes `flight.tlog`, `trace.csv`, `metrics.json`, `params.json`, `report.html`, the
//! autopilot's ULogs in `ulog/` with `flight.ulg` linking the last (default
//! DIR `out/fly-<name>-<controller>-<model>`). Exit 130 on Ctrl-C (partial outputs kept).
//! A scenario with a `[mission] plan` flies its plan from the ground in its plant (payload,
//! swing kicks, wind) with its parameters, over MAVLink with `mission fly` or in-process
//! with `mission run` (the whole vehicle core: commander, navigator, mission store; see
//! `mission::plan_run`). With `--controller both` it flies once per controller into `DIR/adrc` and
//! `DIR/pbc` (default DIR `out/fly-<name>-<model>`) and writes `DIR/report.html` comparing
//! them, as `mission run --controller both` does; `--controller all` adds `DIR/swing`.
//!
//! `mission sweep CAMPAIGN [--jobs N] [--out DIR] [--shard i/n] [--resume] [--keep-traces]
//! [--ray ADDRESS] [--merge DIR...]` runs a campaign of runs (see `mission::sweep::cli`).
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
use mission::sitl::{Stack, StackSpec, StopSignal, DEFAULT_SITL_SENSING, SIM_BIN};
use sim_bridge::sensors::SensingProfile;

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
        /// Outer-loop controller (default: the scenario's); `both` flies ADRC and PBC,
        /// `all` ADRC, PBC and swing, and writes a comparison report.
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
        /// Switch the sensor noise models on (the `ideal` profile's legacy switch).
        #[arg(long)]
        noise: bool,
        /// Sensing profile (default: the scenario's `[scenario] sensing`, else `ideal`).
        #[arg(long, value_enum, value_name = "PROFILE")]
        sensing: Option<SensingProfile>,
    },
    /// Start sim_bridge + autopilot and keep them running until Ctrl-C, for ground
    /// stations (QGroundControl, MAVProxy, MAVSDK, pymavlink) to connect to.
    Sitl {
        /// Simulation speed: 1 = real time, N = N × real time, 0 = lockstep as fast as
        /// possible.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Outer-loop controller (default: the scenario's).
        #[arg(long, value_enum)]
        controller: Option<Controller>,
        /// Scenario name or file: plant, initial conditions, disturbances, parameters.
        /// Default `ground`: disarmed on the ground at home, payload resting on the ground.
        /// An airborne scenario (case1, case2) is flown by the autopilot itself.
        #[arg(long, default_value = mission::fly::GROUND_SCENARIO)]
        scenario: String,
        /// Plant model (default: the scenario's).
        #[arg(long, value_enum)]
        model: Option<Model>,
        /// Sensing profile (default: the scenario's `[scenario] sensing`, else `gps`, the
        /// EKF on raw sensors as in PX4 SITL).
        #[arg(long, value_enum, value_name = "PROFILE")]
        sensing: Option<SensingProfile>,
        /// Which autopilot flies: ours (started here), or PX4 / ArduPilot SITL, which you
        /// start yourself (only sim_bridge is started; the exact command is printed).
        #[arg(long, value_enum, default_value_t = AutopilotChoice::Ours)]
        autopilot: AutopilotChoice,
        /// PX4 / ArduPilot: the airframe it is configured for (default x).
        #[arg(long, value_enum)]
        frame: Option<sim_bridge::protocol::airframe::Frame>,
        /// PX4 / ArduPilot: where the payload telemetry (swing, tension) goes, UDP.
        #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:14551")]
        payload_telemetry: std::net::SocketAddr,
        /// PX4 / ArduPilot: no payload telemetry.
        #[arg(long)]
        no_payload_telemetry: bool,
        /// The simulator's port on 127.0.0.1 (default 4560: HIL UDP for ours, TCP for PX4;
        /// 9002 UDP for ArduPilot).
        #[arg(long)]
        sim_port: Option<u16>,
        /// Ground-station UDP targets the autopilot sends to (and answers on),
        /// comma-separated (autopilot `--gcs-udp`).
        #[arg(
            long,
            value_name = "ADDR,ADDR",
            default_value = "127.0.0.1:14550,127.0.0.1:14540"
        )]
        gcs_udp: String,
        /// The autopilot's TCP server for MAVProxy / pymavlink (autopilot `--tcp`).
        #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:5760")]
        tcp: std::net::SocketAddr,
        /// No TCP server.
        #[arg(long)]
        no_tcp: bool,
        /// Write the processes' output to DIR/sim_bridge.log and DIR/autopilot.log instead
        /// of this terminal.
        #[arg(long, value_name = "DIR")]
        log_dir: Option<PathBuf>,
        /// MAVLink 2 signing on: a passphrase is made once (kept in the autopilot's data
        /// directory), the autopilot gets its key, and how to connect pymavlink, MAVProxy
        /// and MAVSDK is printed. Unsigned commands are then refused.
        #[arg(long)]
        sign: bool,
        /// Where the autopilot writes its ULog flight logs, one per arming (default: the
        /// --log-dir directory if given, else `log/` in the autopilot's data directory,
        /// `$XDG_DATA_HOME/slung-sitl/log` or `~/.local/share/slung-sitl/log`).
        #[arg(long, value_name = "DIR", conflicts_with = "no_ulog")]
        ulog_dir: Option<PathBuf>,
        /// No ULog flight logs.
        #[arg(long)]
        no_ulog: bool,
        /// Serve a live view of the vehicle and its payload on http://127.0.0.1:PORT/.
        #[arg(long)]
        view: bool,
        /// The live view's port on 127.0.0.1.
        #[arg(long, value_name = "PORT", default_value_t = mission::view::DEFAULT_PORT)]
        view_port: u16,
        /// Further autopilot arguments, after `--` (e.g. `-- --param FS_GCS_ACTION=0`).
        #[arg(last = true, value_name = "AUTOPILOT_ARGS")]
        autopilot_args: Vec<String>,
    },
    /// Fly a scenario or a mission plan over MAVLink against sim_bridge + autopilot and
    /// write flight.tlog, trace.csv, metrics.json and report.html.
    Fly(FlyArgs),
    /// Run a campaign (parameter sweep, Monte Carlo) in-process on every core, or on a
    /// Ray cluster; write results.csv, results.parquet and summary.html.
    Sweep(mission::sweep::cli::SweepArgs),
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

/// `mission sitl --autopilot`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum AutopilotChoice {
    /// Our autopilot (both binaries started).
    Ours,
    /// PX4 SITL (sim_bridge --protocol px4; start PX4 yourself).
    Px4,
    /// ArduPilot SITL, JSON backend (sim_bridge --protocol ardupilot; start it yourself).
    Ardupilot,
}

/// `--controller`: one controller, or several for a comparison report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ControllerChoice {
    /// ADRC (paper 3.2).
    Adrc,
    /// PBC (paper 3.1).
    Pbc,
    /// Swing-damping LQR.
    Swing,
    /// ADRC and PBC (the paper's two-way comparison).
    Both,
    /// ADRC, PBC and swing (three-way comparison).
    All,
}

impl ControllerChoice {
    /// The controllers flown, in report order.
    fn controllers(self) -> Vec<Controller> {
        match self {
            ControllerChoice::Adrc => vec![Controller::Adrc],
            ControllerChoice::Pbc => vec![Controller::Pbc],
            ControllerChoice::Swing => vec![Controller::Swing],
            ControllerChoice::Both => vec![Controller::Adrc, Controller::Pbc],
            ControllerChoice::All => vec![Controller::Adrc, Controller::Pbc, Controller::Swing],
        }
    }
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
            sensing,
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
                Some(c) => c.controllers().into_iter().map(Some).collect(),
            };
            let comparing = controllers.len() > 1;
            let mut run_dirs = Vec::new();
            for ctrl in controllers {
                let opt = RunOptions {
                    controller: ctrl,
                    model,
                    rate_hz: Some(rate),
                    noise: noise.then_some(true),
                    sensing,
                    duration_s: None,
                };
                let (output, plan_end) = if scn.plan.is_some() {
                    match mission::plan_run::run_plan(&scn, &opt) {
                        Ok(r) => (r.output, Some((r.completed, r.items_reached))),
                        Err(e) => {
                            eprintln!("error: {e}");
                            return ExitCode::from(2);
                        }
                    }
                } else {
                    match inprocess::run(&scn, &opt) {
                        Ok(o) => (o, None),
                        Err(e) => {
                            eprintln!("error: {e}");
                            return ExitCode::from(2);
                        }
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
                if let Some((completed, reached)) = plan_end {
                    let t = output.trace.last().map_or(0.0, |r| r.time_s);
                    if completed {
                        println!(
                            "plan flown in-process: landed and disarmed at t = {t:.1} s, mission items reached {reached:?}"
                        );
                    } else {
                        println!(
                            "plan NOT finished within {:.0} s of simulated time (items reached {reached:?})",
                            scn.meta.duration_s
                        );
                    }
                }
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
        Command::Sitl {
            speed,
            controller,
            scenario,
            model,
            sensing,
            autopilot,
            frame,
            payload_telemetry,
            no_payload_telemetry,
            sim_port,
            gcs_udp,
            tcp,
            no_tcp,
            log_dir,
            sign,
            ulog_dir,
            no_ulog,
            view,
            view_port,
            autopilot_args,
        } => sitl(SitlArgs {
            speed,
            controller,
            scenario,
            model,
            sensing,
            autopilot,
            frame,
            payload_telemetry: (!no_payload_telemetry).then_some(payload_telemetry),
            sim_port,
            gcs_udp,
            tcp: (!no_tcp).then_some(tcp),
            ulog: if no_ulog {
                UlogChoice::Off
            } else {
                match ulog_dir.or_else(|| log_dir.clone()) {
                    Some(d) => UlogChoice::Dir(d),
                    None => UlogChoice::DataDir,
                }
            },
            log_dir,
            sign,
            view: view.then_some(view_port),
            autopilot_args,
        }),
        Command::Fly(args) => fly_cmd(args),
        Command::Sweep(args) => mission::sweep::cli::main(args),
        Command::Compare { dirs, out } => match compare(&dirs, &out) {
            Ok(()) => ExitCode::SUCCESS,
            Err(code) => code,
        },
    }
}

/// `mission fly`'s choices.
#[derive(Debug, clap::Args)]
struct FlyArgs {
    /// A scenario (name or .toml file: case1, case2, …) or a plan file (QGroundControl
    /// `.plan`, or `QGC WPL 110` `.waypoints`).
    target: String,
    /// Outer-loop controller (default: the scenario's); `both` flies ADRC and PBC,
    /// `all` ADRC, PBC and swing, and writes a comparison report.
    #[arg(long, value_enum)]
    controller: Option<ControllerChoice>,
    /// Plant model (default: the scenario's).
    #[arg(long, value_enum)]
    model: Option<Model>,
    /// Sensing profile (default: the scenario's `[scenario] sensing`, else `gps`, the EKF
    /// on raw sensors as in PX4 SITL).
    #[arg(long, value_enum, value_name = "PROFILE")]
    sensing: Option<SensingProfile>,
    /// Simulation speed: 0 = lockstep as fast as possible (default), N = N × real time.
    #[arg(long, default_value_t = 0.0)]
    speed: f64,
    /// Output directory (default out/fly-<name>-<controller>-<model>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// For plans: the scenario that sets up the plant (default `ground`).
    #[arg(long)]
    scenario: Option<String>,
    /// The simulator's HIL UDP port (default: a free one).
    #[arg(long)]
    sim_port: Option<u16>,
    /// Our ground-station UDP port, the autopilot's GCS remote (default: a free one).
    #[arg(long)]
    gcs_port: Option<u16>,
    /// For plans: give up after this much simulated time, s (a scenario with a plan
    /// also limits it to its duration_s).
    #[arg(long, default_value_t = 900.0)]
    max_sim_time: f64,
    /// No progress line.
    #[arg(long)]
    no_progress: bool,
    /// Serve a live view of the vehicle and its payload on http://127.0.0.1:PORT/.
    #[arg(long)]
    view: bool,
    /// The live view's port on 127.0.0.1.
    #[arg(long, value_name = "PORT", default_value_t = mission::view::DEFAULT_PORT)]
    view_port: u16,
}

/// `mission fly`: one flight, or one per controller plus a comparison report.
fn fly_cmd(a: FlyArgs) -> ExitCode {
    let tgt = match mission::fly::resolve_target(&a.target, a.scenario.as_deref()) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let scn = tgt.scenario();
    let mdl = a.model.unwrap_or(scn.meta.model);
    let controllers: Vec<Controller> = match a.controller {
        None => vec![scn.meta.controller],
        Some(c) => c.controllers(),
    };
    let comparing = controllers.len() > 1;
    let stop = mission::sitl::StopSignal::install();
    let view = if a.view {
        let cfg = mission::view::ViewConfig {
            port: a.view_port,
            title: tgt.name(),
            ..Default::default()
        };
        match mission::view::LiveView::start(cfg) {
            Ok(v) => {
                println!("live view: {}   (open it in a browser)", v.url());
                Some(std::sync::Arc::new(v))
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    } else {
        None
    };
    let bin_dir = match mission::binaries::find_or_build() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let mut run_dirs = Vec::new();
    for ctrl in controllers {
        let out = match (&a.out, comparing) {
            (Some(d), false) => d.clone(),
            (Some(d), true) => d.join(ctrl.name()),
            (None, false) => PathBuf::from("out").join(format!(
                "fly-{}-{}-{}",
                tgt.name(),
                ctrl.name(),
                mdl.name()
            )),
            (None, true) => PathBuf::from("out")
                .join(format!("fly-{}-{}", tgt.name(), mdl.name()))
                .join(ctrl.name()),
        };
        let opt = mission::fly::FlyOptions {
            controller: Some(ctrl),
            model: Some(mdl),
            sensing: a.sensing,
            speed: a.speed,
            out: out.clone(),
            sim_port: a.sim_port,
            gcs_port: a.gcs_port,
            max_sim_s: a.max_sim_time,
            progress: !a.no_progress,
            stop: stop.clone(),
            view: view.clone(),
            bin_dir: bin_dir.clone(),
            ..Default::default()
        };
        println!(
            "flying {} over MAVLink: {} on the {} model, speed {}",
            tgt.name(),
            ctrl.name(),
            mdl.name(),
            if a.speed == 0.0 {
                "as fast as possible (lockstep)".to_string()
            } else {
                format!("{}× real time", a.speed)
            }
        );
        match mission::fly::fly(&tgt, &opt) {
            Ok(o) => {
                println!(
                    "flew {:.1} s of simulated time in {:.2} s ({} telemetry frames logged{})",
                    o.sim_time_s,
                    o.wall_s,
                    o.tlog_frames,
                    if o.items_reached.is_empty() {
                        String::new()
                    } else {
                        format!(", mission items reached {:?}", o.items_reached)
                    }
                );
                for n in &o.notes {
                    println!("note: {n}");
                }
                print_metrics_table(&o.metrics);
                println!(
                    "wrote {} (flight.tlog, trace.csv, metrics.json, params.json, report.html, sim_trace.csv, sim_bridge.log, autopilot.log{})",
                    o.dir.display(),
                    if o.ulogs.is_empty() { "" } else { ", flight.ulg" }
                );
                for u in &o.ulogs {
                    println!("ULog flight log: {}", u.display());
                }
                run_dirs.push(o.dir);
            }
            Err(e) => {
                eprintln!("error: {e}");
                if !matches!(e, mission::fly::FlyError::Interrupted(_)) {
                    eprintln!("outputs so far kept in {}", out.display());
                }
                return match e {
                    mission::fly::FlyError::Interrupted(_) => ExitCode::from(130),
                    mission::fly::FlyError::Scenario(_)
                    | mission::fly::FlyError::Plan { .. }
                    | mission::fly::FlyError::Param(_) => ExitCode::from(2),
                    _ => ExitCode::from(1),
                };
            }
        }
    }
    if comparing {
        let parent = run_dirs[0]
            .parent()
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from("."));
        if let Err(code) = compare(&run_dirs, &parent.join("report.html")) {
            return code;
        }
    }
    ExitCode::SUCCESS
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
    o.write_dir(dir)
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
        "{}: {} on the {} model, {} Hz control, {} physics substeps, sensing {}, noise {}",
        s.scenario,
        s.controller.name(),
        s.model.name(),
        s.rate_hz,
        s.substeps,
        s.sensing,
        if s.noise { "on" } else { "off" }
    );
    if let Some(t) = o.stopped_at_s {
        println!("plant stopped at t = {t:.3} s (non-finite or singular state)");
    }
    print_metrics_table(&o.metrics);
    println!(
        "wrote {}, {}, {} and {}",
        dir.join("trace.csv").display(),
        dir.join("metrics.json").display(),
        dir.join("params.json").display(),
        dir.join("report.html").display()
    );
}

/// The per-window metrics as a table.
fn print_metrics_table(m: &mission::metrics::Metrics) {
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
    for w in &m.windows {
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
}

/// `mission sitl`'s choices.
struct SitlArgs {
    speed: f64,
    controller: Option<Controller>,
    scenario: String,
    model: Option<Model>,
    sensing: Option<SensingProfile>,
    autopilot: AutopilotChoice,
    frame: Option<sim_bridge::protocol::airframe::Frame>,
    payload_telemetry: Option<std::net::SocketAddr>,
    sim_port: Option<u16>,
    gcs_udp: String,
    tcp: Option<std::net::SocketAddr>,
    log_dir: Option<PathBuf>,
    sign: bool,
    ulog: UlogChoice,
    /// The live view's port, if asked for.
    view: Option<u16>,
    autopilot_args: Vec<String>,
}

/// Where `mission sitl`'s autopilot writes its ULogs.
enum UlogChoice {
    /// Nowhere.
    Off,
    /// `log/` in the autopilot's data directory (`autopilot --log-dir` without a value).
    DataDir,
    /// This directory.
    Dir(PathBuf),
}

/// `--sign`: the passphrase (made once in the autopilot's data directory: `--data-dir` among
/// the autopilot arguments, else its default) and the `--signing-key` argument.
fn sitl_signing(autopilot_args: &[String]) -> Result<(PathBuf, String), String> {
    let data_dir = autopilot_args
        .iter()
        .position(|a| a == "--data-dir")
        .and_then(|i| autopilot_args.get(i + 1))
        .map(PathBuf::from)
        .or_else(|| {
            autopilot_args
                .iter()
                .find_map(|a| a.strip_prefix("--data-dir=").map(PathBuf::from))
        })
        .unwrap_or_else(autopilot::gcs::persist::default_data_dir);
    mission::sitl::signing_passphrase(&data_dir)
}

/// `mission sitl`: start both binaries, print where ground stations connect, run until
/// Ctrl-C; a process that dies stops the other and exits non-zero.
fn sitl(a: SitlArgs) -> ExitCode {
    let path = match mission::scenario::resolve(&a.scenario) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let scn = match Scenario::load(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if !(a.speed.is_finite() && a.speed >= 0.0) {
        eprintln!("error: --speed must be >= 0, got {}", a.speed);
        return ExitCode::from(2);
    }
    if a.autopilot != AutopilotChoice::Ours {
        return sitl_external(a, &path, &scn);
    }
    if a.frame.is_some() {
        eprintln!(
            "error: --frame applies to --autopilot px4|ardupilot (ours flies the paper's \"+\")"
        );
        return ExitCode::from(2);
    }
    let sim_port = a.sim_port.unwrap_or(4560);
    let airborne = !scn.plant.initial.on_ground;
    let controller = a.controller.unwrap_or(scn.meta.controller);
    let model = a.model.unwrap_or(scn.meta.model);
    let sensing = a
        .sensing
        .or(scn.meta.sensing)
        .unwrap_or(DEFAULT_SITL_SENSING);
    // The autopilot's home is the simulator's (its EKF places the GNSS fixes about it).
    let home = match mission::sitl::sim_home(&scn, sensing)
        .and_then(|h| mission::sitl::check_user_home(&a.autopilot_args, &h).map(|()| h))
    {
        Ok(h) => h,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(d) = &a.log_dir {
        if let Err(e) = std::fs::create_dir_all(d) {
            eprintln!("error: {}: {e}", d.display());
            return ExitCode::from(1);
        }
    }
    let signing = if a.sign {
        match sitl_signing(&a.autopilot_args) {
            Ok(s) => Some(s),
            Err(e) => {
                eprintln!("error: --sign: {e}");
                return ExitCode::from(1);
            }
        }
    } else {
        None
    };
    let view = match a.view {
        Some(port) => {
            let cfg = mission::view::ViewConfig {
                port,
                title: format!("{} ({})", scn.meta.name, controller.name()),
                setpoint: if airborne {
                    mission::view::SetpointSource::Profile(scn.setpoint)
                } else {
                    mission::view::SetpointSource::Live(None)
                },
                mavlink_tap: true,
                ..Default::default()
            };
            match mission::view::LiveView::start(cfg) {
                Ok(v) => Some(v),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            }
        }
        None => None,
    };
    // The view's MAVLink tap is one more ground-station target of the autopilot.
    let gcs_udp = match view.as_ref().and_then(|v| v.tap_addr()) {
        Some(tap) if a.gcs_udp.trim().is_empty() => tap.to_string(),
        Some(tap) => format!("{},{tap}", a.gcs_udp),
        None => a.gcs_udp.clone(),
    };
    let bin_dir = match mission::binaries::find_or_build() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let spec = StackSpec {
        bin_dir,
        speed: a.speed,
        sim_addr: std::net::SocketAddr::from(([127, 0, 0, 1], sim_port)),
        sim_truth_udp: view.as_ref().map(|v| v.truth_addr()),
        sim_scenario: Some(path.clone()),
        model: Some(model),
        sensing: Some(sensing),
        // An airborne start needs a controller from t = 0: the autopilot flies the
        // scenario's profile itself.
        autopilot_scenario: airborne.then(|| path.clone()),
        controller: Some(controller),
        home: Some(home),
        params: if airborne {
            Vec::new()
        } else {
            scn.params.clone()
        },
        autopilot_args: {
            let mut v = vec!["--gcs-udp".to_string(), gcs_udp.clone()];
            match a.tcp {
                Some(t) => v.extend(["--tcp".to_string(), t.to_string()]),
                None => v.push("--no-tcp".to_string()),
            }
            if let Some((file, _)) = &signing {
                v.extend(["--signing-key".to_string(), file.display().to_string()]);
            }
            match &a.ulog {
                UlogChoice::Off => {}
                UlogChoice::DataDir => v.push("--log-dir".to_string()),
                UlogChoice::Dir(d) => v.extend(["--log-dir".to_string(), d.display().to_string()]),
            }
            v.extend(a.autopilot_args.iter().cloned());
            v
        },
        log_dir: a.log_dir.clone(),
        ..StackSpec::default()
    };
    let stop = StopSignal::install();
    let mut stack = match Stack::start(&spec) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let speed = if a.speed == 0.0 {
        "lockstep, as fast as possible".to_string()
    } else {
        format!("{}x real time", a.speed)
    };
    println!(
        "SITL running: sim_bridge (HIL on udp 127.0.0.1:{}, {speed}, sensing {sensing}) + autopilot ({} controller, {} model)",
        sim_port,
        controller.name(),
        model.name()
    );
    println!("scenario {}: {}", scn.meta.name, scn.meta.description);
    if airborne {
        println!(
            "  airborne start: the autopilot arms and flies the scenario's setpoint profile itself"
        );
    } else {
        println!(
            "  the vehicle is disarmed on the ground at home, the payload resting on the ground"
        );
    }
    if let Some(p) = &scn.plan {
        println!(
            "  its plan {} is not uploaded here: upload it from the ground station, or use `mission fly`",
            p.path.display()
        );
    }
    println!("connect a ground station (the autopilot speaks MAVLink 2 as PX4, system 1):");
    let udp: Vec<&str> = a
        .gcs_udp
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    let port_of = |addr: &str| addr.rsplit(':').next().unwrap_or(addr).to_string();
    for (i, addr) in udp.iter().enumerate() {
        let p = port_of(addr);
        if i == 0 {
            println!("  QGroundControl  listens on UDP {p}; the vehicle sends to {addr} and appears by itself");
            println!("  pymavlink       mavutil.mavlink_connection(\"udpin:{addr}\")");
            println!("  MAVProxy        mavproxy.py --master=udpin:{addr}");
        } else {
            println!(
                "  MAVSDK          udp://:{p}   (Python: await System().connect(\"udp://:{p}\"))"
            );
        }
    }
    if let Some(t) = a.tcp {
        println!("  over TCP        mavproxy.py --master=tcp:{t}   /   mavutil.mavlink_connection(\"tcp:{t}\")");
    }
    println!(
        "  scripts         tools/fly_mission.py, tools/record_telemetry.py, tools/tune_live.py"
    );
    if let Some((file, pass)) = &signing {
        let key = autopilot::link::signing::SecretKey::from_passphrase(pass).to_hex();
        println!("MAVLink 2 signing is ON: unsigned commands are refused (HEARTBEAT and RADIO_STATUS pass)");
        println!(
            "  passphrase      {pass}   (in {}, kept for the next --sign run)",
            file.display()
        );
        println!("  key             {key}   (SHA-256 of the passphrase)");
        println!("  pymavlink       m.setup_signing(bytes.fromhex(\"{key}\"), sign_outgoing=True)");
        println!("  MAVProxy        module load signing   then   signing key {pass}");
        println!("  MAVSDK          the mavsdk 4.1 Python package cannot sign: it sees the vehicle but its commands are refused (run without --sign)");
        println!("  signing off     a signed SETUP_SIGNING with an all-zero key, or remove mavlink-signing-key.bin from the data directory");
    }
    if let Some(v) = &view {
        println!("live view       {}   (open it in a browser)", v.url());
    }
    match &a.ulog {
        UlogChoice::Off => println!("no ULog flight logs (--no-ulog)"),
        UlogChoice::DataDir => println!(
            "ULog flight logs (one per arming): log/ in the autopilot's data directory (its output says where)"
        ),
        UlogChoice::Dir(d) => println!("ULog flight logs (one per arming): {}", d.display()),
    }
    println!("press Ctrl-C to stop");
    let _ = std::io::Write::flush(&mut std::io::stdout());
    loop {
        if stop.raised() {
            println!("stopping sim_bridge and autopilot");
            stack.stop(std::time::Duration::from_secs(5));
            return ExitCode::SUCCESS;
        }
        if let Some(x) = stack.poll() {
            // A terminal Ctrl-C reaches the children too; that is a stop, not a death.
            std::thread::sleep(std::time::Duration::from_millis(300));
            if stop.raised() {
                continue;
            }
            eprintln!("error: {x}");
            let other = if x.name == SIM_BIN {
                "autopilot"
            } else {
                "sim_bridge"
            };
            eprintln!("stopping {other}; nothing is restarted");
            stack.stop(std::time::Duration::from_secs(5));
            return ExitCode::from(1);
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

/// `mission sitl --autopilot px4|ardupilot`: start only `sim_bridge` in that protocol, print
/// the exact command for the autopilot's own SITL binary and the parameters it needs, write
/// them to DIR (`--log-dir`, else `out/sitl-<autopilot>`), run until Ctrl-C.
fn sitl_external(a: SitlArgs, path: &std::path::Path, scn: &Scenario) -> ExitCode {
    use sim_bridge::protocol::Protocol;
    let (protocol, name) = match a.autopilot {
        AutopilotChoice::Px4 => (Protocol::Px4, "px4"),
        AutopilotChoice::Ardupilot => (Protocol::Ardupilot, "ardupilot"),
        AutopilotChoice::Ours => unreachable!("handled by sitl()"),
    };
    let frame = a.frame.unwrap_or_default();
    let port = a.sim_port.unwrap_or(match protocol {
        Protocol::Ardupilot => 9002,
        _ => 4560,
    });
    if protocol == Protocol::Px4 && mission::sitl::px4_instance_for_port(port).is_none() {
        eprintln!(
            "error: PX4 connects to TCP 4560 + its instance: --sim-port must be ≥ 4560, got {port}"
        );
        return ExitCode::from(2);
    }
    if a.controller.is_some() || !a.autopilot_args.is_empty() {
        eprintln!("error: --controller and autopilot arguments are for --autopilot ours");
        return ExitCode::from(2);
    }
    let sim_addr = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    // PX4 flies on raw sensors: the gps profile unless the command line or the scenario says
    // otherwise. ArduPilot simulates its own sensors.
    let sensing = match protocol {
        Protocol::Px4 => Some(
            a.sensing
                .or(scn.meta.sensing)
                .unwrap_or(SensingProfile::Gps),
        ),
        _ => None,
    };
    let config = match scn
        .plant
        .config_for(sensing.unwrap_or_default(), scn.plant.noise)
    {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let dir = a
        .log_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("sitl-{name}")));
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("error: {}: {e}", dir.display());
        return ExitCode::from(1);
    }
    let dir = dir.canonicalize().unwrap_or(dir);
    let instructions = match protocol {
        Protocol::Px4 => {
            let text = mission::sitl::px4_instructions(sim_addr, frame, &config);
            let file = dir.join("px4-params.txt");
            let lines: String = text
                .lines()
                .filter(|l| l.trim_start().starts_with("param set"))
                .map(|l| format!("{}\n", l.trim_start()))
                .collect();
            if let Err(e) = std::fs::write(&file, lines) {
                eprintln!("error: {}: {e}", file.display());
                return ExitCode::from(1);
            }
            text
        }
        _ => {
            let file = dir.join(format!("slung-{}.parm", frame.name()));
            if let Err(e) =
                std::fs::write(&file, mission::sitl::ardupilot_param_file(frame, &config))
            {
                eprintln!("error: {}: {e}", file.display());
                return ExitCode::from(1);
            }
            let h = &config.sensors.home;
            mission::sitl::ardupilot_instructions(
                sim_addr,
                &file,
                (h.latitude_deg, h.longitude_deg, h.altitude_msl_m),
            )
        }
    };
    let model = a.model.unwrap_or(scn.meta.model);
    let spec = StackSpec {
        // ArduPilot sets the pace; PX4 in lockstep at most --speed × real time.
        speed: if protocol == Protocol::Ardupilot {
            0.0
        } else {
            a.speed
        },
        sim_addr,
        sim_scenario: Some(path.to_path_buf()),
        model: Some(model),
        sensing,
        protocol,
        frame: Some(frame),
        payload_telemetry: a.payload_telemetry,
        log_dir: a.log_dir.clone(),
        ..StackSpec::default()
    };
    let stop = StopSignal::install();
    let mut stack = match Stack::start_only(&spec, SIM_BIN) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    println!(
        "sim_bridge running for {name}: {} on 127.0.0.1:{port}, {} frame, {} model, scenario {}{}",
        if protocol == Protocol::Px4 {
            "TCP"
        } else {
            "UDP"
        },
        frame.name(),
        model.name(),
        scn.meta.name,
        sensing.map_or(String::new(), |s| format!(", sensing {s}"))
    );
    if !scn.plant.initial.on_ground {
        println!("  note: the scenario starts in the air; the plant falls until {name} is armed and flying");
    }
    print!("{instructions}");
    println!("  (written to {})", dir.display());
    if let Some(t) = a.payload_telemetry {
        println!(
            "payload telemetry (swing, tension; DEBUG_VECT / NAMED_VALUE_FLOAT from system 51, component 51) to udp://{t}: add it as a second UDP link in your ground station (QGroundControl: Comm Links, UDP, port {}; MAVProxy: --master=udpin:{t})",
            t.port()
        );
    }
    println!("press Ctrl-C to stop");
    let _ = std::io::Write::flush(&mut std::io::stdout());
    loop {
        if stop.raised() {
            println!("stopping sim_bridge");
            stack.stop(std::time::Duration::from_secs(5));
            return ExitCode::SUCCESS;
        }
        if let Some(x) = stack.poll() {
            std::thread::sleep(std::time::Duration::from_millis(300));
            if stop.raised() {
                continue;
            }
            eprintln!("error: {x}");
            return ExitCode::from(1);
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}
