//! # `mission fly`: a scenario or a mission plan flown over MAVLink against the real SITL
//!
//! Inputs: a [`FlyTarget`] (a scenario, or a plan file plus the scenario that sets up the
//! plant — by default `ground`: disarmed on the ground at home, payload resting on the
//! ground) and [`FlyOptions`] (controller, model, speed, output directory, ports). Outputs in
//! the directory: `flight.tlog` (every frame the ground station received, wall-clock
//! stamps), `sim_trace.csv` (the simulator's truth per exchange), `trace.csv` (the columns of
//! `mission run`, see [`crate::sitl_trace`]), `metrics.json` (same schema), `params.json`,
//! `report.html`, the two processes' logs `sim_bridge.log`, `autopilot.log`, and the
//! autopilot's ULog flight logs in `ulog/` (one per arming; `flight.ulg` links the last one,
//! and the report links them all).
//!
//! Sequence (both kinds): start the autopilot (ground-station UDP endpoint sending to our
//! client's port; its HIL link aimed at a free simulator port; a private parameter directory so
//! persisted parameters never leak between flights: `--data-dir`) → connect the client, wait for its
//! HEARTBEAT → raise the slung-load telemetry rates (DEBUG_VECT `TD_NED`/`SWING_E` every
//! control tick, NAMED_VALUE_FLOAT at 25 Hz, simulated time) → then:
//! - **scenario** (case1, case2: airborne starts): the autopilot runs with `--scenario FILE`,
//!   arming on the first frame and flying the profile itself; the client checks
//!   `CTRL_OUTER` and records. The simulator runs with `--duration` = the scenario's and
//!   ends the flight; scheduled payload kicks are the simulator's (`[plant.disturbance]`).
//! - **plan** (a plan file flown in a plant scenario, or a scenario with a `[mission] plan`
//!   whose `[plant]` — payload, swing kicks at simulated times, wind — and `[params]` apply;
//!   the kicks are the simulator's, timed from the start of simulated time, i.e. from the
//!   ground before takeoff): the client sets the scenario's `[params]` and `CTRL_OUTER` (PARAM_SET, echo
//!   checked), starts the simulator, waits for the simulator link, uploads the plan
//!   (MISSION_COUNT → MISSION_ITEM_INT per request → MISSION_ACK), arms, starts the mission
//!   (MISSION_START, else DO_SET_MODE AUTO.MISSION) and waits until the vehicle has flown,
//!   landed and disarmed (disarming it itself once landed after the last item).
//!
//! The autopilot starts before the simulator so that the client is connected and the
//! telemetry rates are set before simulated time starts (at `--speed 0` a 60 s case takes
//! well under a second of wall time). The GCS-loss failsafe stays on at every speed: the
//! autopilot counts `FS_GCS_TIMEOUT` in wall seconds (ground-station timeouts run on the
//! wall clock), and the client heartbeats at least once per wall second. Both processes are stopped (SIGINT, then SIGKILL) at
//! the end, on Ctrl-C / SIGTERM ([`StopSignal`]) and when either dies; the outputs written
//! from what was recorded are kept in every case, and the error says what happened.

use std::io::IsTerminal;
use std::io::Write;
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use autopilot::params::ParamRegistry;
use hil_wire::GeoOrigin;

use crate::gcs_client::{GcsClient, GcsClientConfig, GcsError, LANDED_ON_GROUND};
use crate::metrics::{self, MetricOptions, Metrics, RunLabel, Window};
use crate::plan::{self, Plan};
use crate::report;
use crate::scenario::{Controller, Model, Scenario};
use crate::sitl::{Stack, StackSpec, StopSignal, AUTOPILOT_BIN, SIM_BIN};
use crate::sitl_trace::{self, SetpointSource};
use crate::trace::TraceRow;
use crate::view::{model::px4_mode_name, LiveView, SetpointSource as ViewSetpoint, Status};

/// The scenario a plan is flown in unless another is given: on the ground at home.
pub const GROUND_SCENARIO: &str = "ground";

/// What to fly.
#[derive(Debug, Clone)]
pub enum FlyTarget {
    /// A scenario with its own setpoint profile (flown by the autopilot's `--scenario`).
    Scenario {
        /// The scenario.
        scenario: Scenario,
        /// Its file.
        path: PathBuf,
    },
    /// A mission plan flown from the ground in `scenario`'s plant.
    Plan {
        /// The plan.
        plan: Box<Plan>,
        /// Its file.
        plan_path: PathBuf,
        /// The plant set-up (initial conditions, disturbances, params).
        scenario: Scenario,
        /// Its file.
        scenario_path: PathBuf,
    },
}

impl FlyTarget {
    /// A short name for directories and labels: the scenario's, or for a plan flown in a
    /// plan-less scenario (e.g. `ground`) the plan file's stem.
    pub fn name(&self) -> String {
        match self {
            FlyTarget::Scenario { scenario, .. } => scenario.meta.name.clone(),
            FlyTarget::Plan {
                scenario,
                plan_path,
                ..
            } if scenario.plan.as_ref().is_some_and(|p| p.path == *plan_path) => {
                scenario.meta.name.clone()
            }
            FlyTarget::Plan { plan_path, .. } => plan_path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "plan".into()),
        }
    }

    /// The plant scenario.
    pub fn scenario(&self) -> &Scenario {
        match self {
            FlyTarget::Scenario { scenario, .. } | FlyTarget::Plan { scenario, .. } => scenario,
        }
    }
}

/// Is `arg` a plan file (by extension, or by content for an existing file)?
pub fn looks_like_plan(arg: &str) -> bool {
    let p = Path::new(arg);
    let ext = p
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("plan" | "waypoints" | "wpl") => true,
        Some("toml") => false,
        _ => std::fs::read_to_string(p)
            .map(|t| {
                let t = t.trim_start_matches('\u{feff}').trim_start();
                t.starts_with("QGC WPL") || t.starts_with('{')
            })
            .unwrap_or(false),
    }
}

/// Resolves the command line's target: a plan file (flown in `scenario`, default
/// [`GROUND_SCENARIO`]; a plan given here replaces the scenario's own `[mission] plan`), a
/// scenario with a `[mission] plan` (its plan flown in its plant), or a scenario name/file
/// (`scenario` must then be None).
pub fn resolve_target(arg: &str, scenario: Option<&str>) -> Result<FlyTarget, FlyError> {
    if looks_like_plan(arg) {
        let plan_path = PathBuf::from(arg);
        let plan = Plan::read_file(&plan_path).map_err(|e| FlyError::Plan {
            file: arg.to_string(),
            source: e,
        })?;
        plan.validate().map_err(|e| FlyError::Plan {
            file: arg.to_string(),
            source: e,
        })?;
        let name = scenario.unwrap_or(GROUND_SCENARIO);
        let scenario_path = crate::scenario::resolve(name)?;
        let scenario = Scenario::load(&scenario_path)?;
        Ok(FlyTarget::Plan {
            plan: Box::new(plan),
            plan_path,
            scenario,
            scenario_path,
        })
    } else {
        let path = crate::scenario::resolve(arg)?;
        let scenario = Scenario::load(&path)?;
        match scenario.plan.clone() {
            Some(p) => Ok(FlyTarget::Plan {
                plan: Box::new(p.plan),
                plan_path: p.path,
                scenario,
                scenario_path: path,
            }),
            None => Ok(FlyTarget::Scenario { scenario, path }),
        }
    }
}

/// How to fly it.
#[derive(Debug, Clone)]
pub struct FlyOptions {
    /// Controller; None = the scenario's.
    pub controller: Option<Controller>,
    /// Plant model; None = the scenario's.
    pub model: Option<Model>,
    /// Sensing profile; None = the scenario's, else [`crate::sitl::DEFAULT_SITL_SENSING`].
    pub sensing: Option<sim_bridge::sensors::SensingProfile>,
    /// `sim_bridge --speed` (0 = lockstep as fast as possible). Default 0.
    pub speed: f64,
    /// Output directory.
    pub out: PathBuf,
    /// Simulator HIL port; None = a free one.
    pub sim_port: Option<u16>,
    /// Our client's UDP port (the autopilot's ground-station remote); None = a free one.
    pub gcs_port: Option<u16>,
    /// Plans: give up after this much simulated time, s. Default 900. A scenario with a
    /// `[mission] plan` also limits it to its `duration_s` (the smaller one applies).
    pub max_sim_s: f64,
    /// Give up after this much wall time (covers a hung stack). Default 600 s.
    pub wall_timeout: Duration,
    /// Directory of the binaries.
    pub bin_dir: PathBuf,
    /// Show a progress line (when stdout is a terminal).
    pub progress: bool,
    /// Ctrl-C / SIGTERM.
    pub stop: StopSignal,
    /// A live view to feed (`--view`): the simulator's truth stream goes to it, and the
    /// ground-station client's mode, armed state and setpoint.
    pub view: Option<std::sync::Arc<LiveView>>,
}

impl Default for FlyOptions {
    fn default() -> Self {
        Self {
            controller: None,
            model: None,
            sensing: None,
            speed: 0.0,
            out: PathBuf::from("out/fly"),
            sim_port: None,
            gcs_port: None,
            max_sim_s: 900.0,
            wall_timeout: Duration::from_secs(600),
            bin_dir: crate::sitl::bin_dir(),
            progress: true,
            stop: StopSignal::manual(),
            view: None,
        }
    }
}

/// A flight that failed or was cut short (outputs written so far are kept).
#[derive(Debug, thiserror::Error)]
pub enum FlyError {
    /// Bad scenario.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// Bad plan.
    #[error("{file}: {source}")]
    Plan {
        /// The file.
        file: String,
        /// The reader's error.
        #[source]
        source: plan::PlanError,
    },
    /// A parameter the scenario sets is refused locally.
    #[error("{0}")]
    Param(String),
    /// The stack could not be started.
    #[error(transparent)]
    Sitl(#[from] crate::sitl::SitlError),
    /// The ground-station exchange failed.
    #[error("ground station: {0}")]
    Gcs(#[from] GcsError),
    /// A process ended before the flight did.
    #[error("{0}; the other process was stopped")]
    ChildDied(String),
    /// Ctrl-C or SIGTERM.
    #[error("interrupted (Ctrl-C): both processes stopped, partial outputs kept in {0}")]
    Interrupted(String),
    /// The flight did not finish in time.
    #[error("{0}")]
    Timeout(String),
    /// The simulator's trace could not be read.
    #[error(transparent)]
    Trace(#[from] sitl_trace::SimTraceError),
    /// Outputs could not be written.
    #[error("{what}: {source}")]
    Io {
        /// What.
        what: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The report could not be written.
    #[error("report: {0}")]
    Report(String),
}

/// What a flight produced.
#[derive(Debug, Clone)]
pub struct FlyOutput {
    /// Output directory.
    pub dir: PathBuf,
    /// Metrics (also in `metrics.json`).
    pub metrics: Metrics,
    /// Trace rows written.
    pub rows: usize,
    /// Frames in `flight.tlog`.
    pub tlog_frames: u64,
    /// Simulated time flown, s.
    pub sim_time_s: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Mission items reached (plans).
    pub items_reached: Vec<u16>,
    /// Things worth telling (refused rate requests, lost telemetry, …).
    pub notes: Vec<String>,
    /// The autopilot's ULog flight logs of this flight (`ulog/`, one per arming), in order.
    pub ulogs: Vec<PathBuf>,
}

/// The directory of a flight's ULog files in its output directory.
pub const ULOG_DIR: &str = "ulog";
/// The link to the flight's (last) ULog in its output directory.
pub const FLIGHT_ULOG: &str = "flight.ulg";

/// The `.ulg` files in `dir`, sorted by name (= by sequence number).
pub fn ulog_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "ulg"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Points `<out>/flight.ulg` at the last log (a relative symbolic link; a copy where links
/// are not available).
fn link_flight_ulog(out: &Path, logs: &[PathBuf]) -> std::io::Result<()> {
    let link = out.join(FLIGHT_ULOG);
    let _ = std::fs::remove_file(&link);
    let Some(last) = logs.last() else {
        return Ok(());
    };
    let name = last.file_name().unwrap_or_default();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(Path::new(ULOG_DIR).join(name), &link)
    }
    #[cfg(not(unix))]
    {
        let _ = name;
        std::fs::copy(last, &link).map(|_| ())
    }
}

/// Adds a "Flight logs" line with a link per ULog to the report (after the runs line).
fn link_ulogs_in_report(report: &Path, logs: &[PathBuf]) -> std::io::Result<()> {
    if logs.is_empty() || !report.is_file() {
        return Ok(());
    }
    let html = std::fs::read_to_string(report)?;
    let mut line = String::from(
        "<p id=\"flight-logs\">Flight logs (ULog, one per arming; pyulog, PlotJuggler, \
         Flight Review): ",
    );
    for (i, l) in logs.iter().enumerate() {
        let name = l
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let name = name
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('"', "&quot;");
        if i > 0 {
            line.push_str(", ");
        }
        line.push_str(&format!("<a href=\"{ULOG_DIR}/{name}\">{name}</a>"));
    }
    line.push_str("</p>\n");
    let html = match html.find("<nav>") {
        Some(at) => format!("{}{line}{}", &html[..at], &html[at..]),
        None => html.replacen("</body>", &format!("{line}</body>"), 1),
    };
    std::fs::write(report, html)
}

/// A free UDP port on 127.0.0.1 (bound, then released).
pub fn free_udp_port() -> std::io::Result<u16> {
    Ok(UdpSocket::bind("127.0.0.1:0")?.local_addr()?.port())
}

/// The autopilot arguments that aim its one ground-station UDP endpoint at our client on
/// `gcs_port` (bound on an ephemeral port), switch the TCP server off, and keep its
/// parameter file in `data_dir` — so a flight uses no default port (it runs beside another
/// stack) and never touches the user's persisted parameters.
pub fn autopilot_gcs_args(gcs_port: u16, data_dir: &Path) -> Vec<String> {
    vec![
        "--gcs-udp".into(),
        format!("127.0.0.1:{gcs_port}"),
        "--gcs-bind".into(),
        "127.0.0.1:0".into(),
        "--no-tcp".into(),
        "--data-dir".into(),
        data_dir.display().to_string(),
    ]
}

const T_CONNECT: Duration = Duration::from_secs(15);
const T_CMD: Duration = Duration::from_secs(5);

struct Progress {
    on: bool,
    last: Instant,
    shown: bool,
}

impl Progress {
    fn new(on: bool) -> Self {
        Self {
            on: on && std::io::stdout().is_terminal(),
            last: Instant::now() - Duration::from_secs(1),
            shown: false,
        }
    }

    fn show(&mut self, sim_s: f64, total_s: Option<f64>, item: Option<(u16, u16)>, state: &str) {
        if !self.on || self.last.elapsed() < Duration::from_millis(100) {
            return;
        }
        self.last = Instant::now();
        let mut line = match total_s {
            Some(d) => {
                let frac = (sim_s / d).clamp(0.0, 1.0);
                let n = (frac * 30.0).round() as usize;
                format!(
                    "[{}{}] {:6.1}/{:.1} s sim",
                    "#".repeat(n),
                    "-".repeat(30 - n),
                    sim_s,
                    d
                )
            }
            None => format!("{sim_s:7.1} s sim"),
        };
        if let Some((k, n)) = item {
            line.push_str(&format!("  item {k}/{n}"));
        }
        line.push_str("  ");
        line.push_str(state);
        print!("\r{line:<78}");
        let _ = std::io::stdout().flush();
        self.shown = true;
    }

    fn done(&mut self) {
        if self.shown {
            println!();
            self.shown = false;
        }
    }
}

/// The parameters a flight flies: defaults, the scenario's `[params]`, the controller.
fn flight_params(scn: &Scenario, controller: Controller) -> Result<Vec<(String, f64)>, FlyError> {
    let mut reg = ParamRegistry::new();
    for (k, v) in &scn.params {
        reg.set(k, *v)
            .map_err(|e| FlyError::Param(format!("{}: params.{k}: {e}", scn.origin)))?;
    }
    reg.set("CTRL_OUTER", controller.ctrl_outer())
        .map_err(|e| FlyError::Param(format!("CTRL_OUTER: {e}")))?;
    Ok(reg
        .iter()
        .map(|(_, def, v)| (def.name.to_string(), v))
        .collect())
}

/// Local targets (paper frame) of the plan's items, about `origin` (the vehicle's home).
pub(crate) fn mission_targets(plan: &Plan, origin: &GeoOrigin) -> Vec<Option<[f64; 3]>> {
    plan.items
        .iter()
        .map(|it| {
            let nav = matches!(
                it.command,
                plan::MAV_CMD_NAV_WAYPOINT
                    | plan::MAV_CMD_NAV_LOITER_TIME
                    | plan::MAV_CMD_NAV_TAKEOFF
                    | plan::MAV_CMD_NAV_LAND
            );
            if !nav {
                return None;
            }
            let xy =
                if plan::is_global_frame(it.frame) && (it.x_lat_deg, it.y_lon_deg) != (0.0, 0.0) {
                    origin.to_local_xy(it.x_lat_deg, it.y_lon_deg)
                } else {
                    None
                };
            let [x, y] = xy.unwrap_or([f64::NAN, f64::NAN]);
            let z = if it.command == plan::MAV_CMD_NAV_LAND {
                0.0
            } else if it.frame == plan::MAV_FRAME_GLOBAL {
                origin.z_from_amsl(f64::from(it.z_m))
            } else {
                f64::from(it.z_m)
            };
            Some([x, y, z])
        })
        .collect()
}

/// Simulated time a plan flight waits for the pre-arm checks (the EKF's alignment and
/// convergence on the ground takes a few seconds; PX4 SITL's "Ready for takeoff" about 10 s).
const T_READY_SIM_S: f64 = 60.0;

/// Flies `target` and writes the outputs.
pub fn fly(target: &FlyTarget, opt: &FlyOptions) -> Result<FlyOutput, FlyError> {
    let scn = target.scenario();
    let controller = opt.controller.unwrap_or(scn.meta.controller);
    let model = opt.model.unwrap_or(scn.meta.model);
    // No parameter overrides at any speed: the GCS-loss failsafe counts wall time in the
    // autopilot, so a lockstep flight keeps it on like a real-time one.
    let cli_params: Vec<(String, f64)> = Vec::new();
    let mut params = flight_params(scn, controller)?;
    for (k, v) in &cli_params {
        if let Some(p) = params.iter_mut().find(|(n, _)| n == k) {
            p.1 = *v;
        }
    }
    let dir = opt.out.clone();
    let io = |what: String| move |source| FlyError::Io { what, source };
    std::fs::create_dir_all(&dir).map_err(io(format!("create {}", dir.display())))?;
    let home = dir.join(".autopilot-home");
    std::fs::create_dir_all(&home).map_err(io(format!("create {}", home.display())))?;
    let sim_trace = dir.join("sim_trace.csv");
    let _ = std::fs::remove_file(&sim_trace);
    let tlog = crate::gcs_client::tlog_path(&dir);
    // This flight's ULogs only (the directory is ours, like trace.csv).
    let ulog_dir = dir.join(ULOG_DIR);
    for old in ulog_files(&ulog_dir) {
        let _ = std::fs::remove_file(old);
    }

    let sim_port = match opt.sim_port {
        Some(p) => p,
        None => free_udp_port().map_err(io("pick a simulator port".into()))?,
    };
    let gcs_bind = SocketAddr::from(([127, 0, 0, 1], opt.gcs_port.unwrap_or(0)));
    let client = GcsClient::connect(&GcsClientConfig {
        bind: gcs_bind,
        tlog: Some(tlog.clone()),
        heartbeat_sim_period_s: 0.5,
        ..GcsClientConfig::default()
    })?;
    let gcs_port = client.local_addr().port();

    let (scenario_path, is_plan) = match target {
        FlyTarget::Scenario { path, .. } => (path.clone(), false),
        FlyTarget::Plan { scenario_path, .. } => (scenario_path.clone(), true),
    };
    let sensing = opt
        .sensing
        .or(scn.meta.sensing)
        .unwrap_or(crate::sitl::DEFAULT_SITL_SENSING);
    // The autopilot's home is the simulator's (its EKF places the GNSS fixes about it).
    let geo_home = crate::sitl::sim_home(scn, sensing).map_err(FlyError::Param)?;
    let spec = StackSpec {
        bin_dir: opt.bin_dir.clone(),
        speed: opt.speed,
        sim_addr: SocketAddr::from(([127, 0, 0, 1], sim_port)),
        sim_scenario: Some(scenario_path.clone()),
        model: Some(model),
        sensing: Some(sensing),
        home: Some(geo_home),
        sim_duration_s: (!is_plan).then_some(scn.meta.duration_s),
        sim_trace: Some(sim_trace.clone()),
        sim_truth_udp: opt.view.as_ref().map(|v| v.truth_addr()),
        autopilot_scenario: (!is_plan).then(|| scenario_path.clone()),
        controller: Some(controller),
        params: cli_params.clone(),
        autopilot_args: {
            let mut a = autopilot_gcs_args(gcs_port, &home);
            a.extend(["--log-dir".into(), ulog_dir.display().to_string()]);
            a
        },
        log_dir: Some(dir.clone()),
        work_dir: None,
        rust_log: Some(std::env::var("RUST_LOG").unwrap_or_else(|_| "info".into())),
        ..StackSpec::default()
    };
    // The autopilot only: the simulator starts once the client is set up.
    let sim_spec = spec.clone();
    let mut stack = Stack::start_only(&spec, AUTOPILOT_BIN)?;

    let wall0 = Instant::now();
    let mut notes: Vec<String> = Vec::new();
    let mut progress = Progress::new(opt.progress);
    let mut feed = opt
        .view
        .as_ref()
        .map(|v| ViewFeed::new(v.clone(), target, controller));
    let flown = run_flight(
        target,
        opt,
        &client,
        &mut stack,
        &sim_spec,
        controller,
        &mut notes,
        &mut progress,
        &mut feed,
        wall0,
    );
    progress.done();
    // Stop the autopilot first (the simulator, if still running, then waits harmlessly).
    stack.stop(Duration::from_secs(5));
    // Let the last datagrams in, then close the log.
    std::thread::sleep(Duration::from_millis(100));
    let view = client.view();
    let telemetry = client.telemetry();
    let stats = client.close()?;
    let wall_s = wall0.elapsed().as_secs_f64();
    if stats.undecoded > 0 {
        notes.push(format!("{} frames could not be decoded", stats.undecoded));
    }

    // Outputs from whatever was recorded.
    let outputs = write_outputs(
        target, &dir, &sim_trace, &telemetry, controller, model, &params,
    );
    let ulogs = ulog_files(&ulog_dir);
    if let Err(e) = link_flight_ulog(&dir, &ulogs) {
        notes.push(format!("cannot link {FLIGHT_ULOG}: {e}"));
    }
    if let Err(e) = link_ulogs_in_report(&dir.join("report.html"), &ulogs) {
        notes.push(format!("cannot link the ULogs in report.html: {e}"));
    }
    if ulogs.is_empty() {
        notes.push("the autopilot wrote no ULog (it never armed?)".into());
    }
    let flight_end = match &flown {
        Ok(t) => Some(*t),
        Err(_) => None,
    };
    match (flown, outputs) {
        (Err(e), _) => Err(e),
        (Ok(_), Err(e)) => Err(e),
        (Ok(_), Ok((metrics, rows, sim_t))) => {
            // Telemetry coverage: TD_NED is asked for every control tick.
            let td = telemetry.vects.get("TD_NED").map_or(0, Vec::len);
            if rows > 0 && (td as f64) < 0.99 * rows as f64 {
                notes.push(format!(
                    "TD_NED telemetry for {td} of {rows} control ticks (lost datagrams or a \
                     refused rate; gaps are held from the previous sample)"
                ));
            }
            Ok(FlyOutput {
                dir,
                metrics,
                rows,
                tlog_frames: stats.recorded,
                sim_time_s: flight_end.unwrap_or(sim_t).max(sim_t),
                wall_s,
                items_reached: view.items_reached,
                notes,
                ulogs,
            })
        }
    }
}

/// Why the watch loop stopped.
fn check_stack(stack: &mut Stack, opt: &FlyOptions, wall0: Instant) -> Result<(), FlyError> {
    if opt.stop.raised() {
        return Err(FlyError::Interrupted(opt.out.display().to_string()));
    }
    if let Some(x) = stack.poll() {
        return Err(FlyError::ChildDied(x.to_string()));
    }
    if wall0.elapsed() > opt.wall_timeout {
        return Err(FlyError::Timeout(format!(
            "the flight did not finish within {:.0} s of wall time",
            opt.wall_timeout.as_secs_f64()
        )));
    }
    Ok(())
}

fn mode_name(custom_mode: u32) -> &'static str {
    let main = (custom_mode >> 16) & 0xFF;
    let sub = (custom_mode >> 24) & 0xFF;
    match (main, sub) {
        (4, 2) => "takeoff",
        (4, 3) => "hold",
        (4, 4) => "mission",
        (4, 5) => "return",
        (4, 6) => "land",
        (6, _) => "offboard",
        _ => "other",
    }
}

fn state_text(v: &crate::gcs_client::VehicleView) -> String {
    let landed = match v.landed_state {
        Some(1) => "on ground",
        Some(2) => "in air",
        Some(3) => "taking off",
        Some(4) => "landing",
        _ => "?",
    };
    format!(
        "{} {} {}",
        if v.armed { "armed" } else { "disarmed" },
        mode_name(v.custom_mode),
        landed
    )
}

/// Runs the flight; returns the simulated time at its end.
#[allow(clippy::too_many_arguments)]
fn run_flight(
    target: &FlyTarget,
    opt: &FlyOptions,
    client: &GcsClient,
    stack: &mut Stack,
    sim_spec: &StackSpec,
    controller: Controller,
    notes: &mut Vec<String>,
    progress: &mut Progress,
    feed: &mut Option<ViewFeed>,
    wall0: Instant,
) -> Result<f64, FlyError> {
    // The vehicle's heartbeat (the autopilot's GCS link is up).
    let end = Instant::now() + T_CONNECT;
    loop {
        check_stack(stack, opt, wall0)?;
        if client.view().heartbeats > 0 {
            break;
        }
        if Instant::now() >= end {
            return Err(FlyError::Gcs(GcsError::Timeout {
                what: "the autopilot's HEARTBEAT".into(),
                timeout_s: T_CONNECT.as_secs_f64(),
            }));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // Telemetry rates: TD and swing estimates and the attitude setpoint (ATTITUDE_TARGET,
    // 83) every control tick, the named set at 25 Hz.
    let tick_us = 1e6 / 250.0;
    for (id, us) in [(250u32, tick_us), (83, tick_us), (251, 40_000.0)] {
        if let Err(e) = client.set_message_interval(id, us as f32, T_CMD) {
            notes.push(format!("telemetry rate of message {id} not changed: {e}"));
        }
    }
    let mut client_params = ParamsClient { client, notes };
    match target {
        FlyTarget::Scenario { scenario, .. } => {
            client_params.check("CTRL_OUTER", controller.ctrl_outer());
            stack.start_more(sim_spec, SIM_BIN)?;
            let total = scenario.meta.duration_s;
            loop {
                if opt.stop.raised() {
                    return Err(FlyError::Interrupted(opt.out.display().to_string()));
                }
                if let Some(x) = stack.poll() {
                    if x.name == SIM_BIN && x.status.success() {
                        // --duration reached.
                        return Ok(total);
                    }
                    return Err(FlyError::ChildDied(x.to_string()));
                }
                check_stack(stack, opt, wall0)?;
                let v = client.view();
                if let Some(f) = feed.as_mut() {
                    f.update(&v);
                }
                progress.show(v.sim_time_s, Some(total), None, &state_text(&v));
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        FlyTarget::Plan { plan, scenario, .. } => {
            // Parameters over MAVLink, as a ground station sets them.
            let mut set: Vec<(String, f64)> = scenario.params.clone();
            set.push(("CTRL_OUTER".into(), controller.ctrl_outer()));
            for (k, v) in &set {
                client_params.set(k, *v)?;
            }
            // Upload before simulated time runs: the vehicle's mission-protocol timeouts
            // (250 ms per item) count on the simulation clock once it runs, which at
            // `--speed 0` leaves a loaded client a millisecond or two per answer; before the
            // first frame the vehicle's clock follows the wall clock.
            client.upload_mission(&plan.items, Duration::from_secs(20))?;
            // The plan's geofence and rally points, when it has them (QGC `.plan`).
            for (mission_type, items) in [(1u8, plan.fence_items()), (2, plan.rally_items())] {
                if !items.is_empty() {
                    client.upload_plan(&items, mission_type, Duration::from_secs(20))?;
                }
            }
            let pre = client.view();
            stack.start_more(sim_spec, SIM_BIN)?;
            // Simulator link up: telemetry on the simulation clock (a clock reset after
            // pre-simulation telemetry), with a landed state.
            let end = Instant::now() + T_CONNECT;
            loop {
                check_stack(stack, opt, wall0)?;
                let v = client.view();
                let sim_clock = pre.stamped == 0 || v.clock_resets > pre.clock_resets;
                if sim_clock && v.sim_time_s > 0.5 && v.landed_state.is_some() {
                    break;
                }
                if Instant::now() >= end {
                    return Err(FlyError::Timeout(
                        "no telemetry from a running simulation (is sim_bridge serving?)".into(),
                    ));
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            let start = |notes: &mut Vec<String>| -> Result<(), FlyError> {
                client.arm(true, T_CMD)?;
                if let Err(e) = client.mission_start(T_CMD) {
                    notes.push(format!(
                        "MISSION_START refused ({e}); used DO_SET_MODE AUTO.MISSION"
                    ));
                    client.set_px4_mode(4, 4, T_CMD)?;
                }
                Ok(())
            };
            // Ready to arm (the pre-arm checks: with raw sensors the EKF aligns and converges
            // on the ground first, as PX4's preflight checks wait for EKF2), bounded on the
            // simulation clock.
            let t_ready = client.view().sim_time_s + T_READY_SIM_S;
            loop {
                check_stack(stack, opt, wall0)?;
                let v = client.view();
                if v.prearm_ok == Some(true) {
                    break;
                }
                if v.sim_time_s >= t_ready {
                    let why = v
                        .status_texts
                        .iter()
                        .rev()
                        .find(|t| t.contains("Preflight") || t.contains("Arming denied"))
                        .cloned()
                        .unwrap_or_else(|| "no pre-arm failure reported".into());
                    return Err(FlyError::Timeout(format!(
                        "not ready to arm after {T_READY_SIM_S} s of simulated time ({why})"
                    )));
                }
                progress.show(v.sim_time_s, None, None, "waiting for the pre-arm checks");
                std::thread::sleep(Duration::from_millis(5));
            }
            start(client_params.notes)?;
            let mut starts = 1;
            let mut started_at = Instant::now();
            let n = u16::try_from(plan.items.len()).unwrap_or(u16::MAX);
            let last = n.saturating_sub(1);
            let t_start = client.view().sim_time_s;
            let max_sim_s = if scenario.plan.is_some() {
                opt.max_sim_s.min(scenario.meta.duration_s)
            } else {
                opt.max_sim_s
            };
            let mut disarm_sent = false;
            loop {
                check_stack(stack, opt, wall0)?;
                let v = client.view();
                if let Some(f) = feed.as_mut() {
                    f.update(&v);
                }
                let seq = v.mission_current.map_or(0, |m| m.0);
                progress.show(
                    v.sim_time_s,
                    None,
                    Some(((seq + 1).min(n), n)),
                    &state_text(&v),
                );
                let landed = v.landed_state == Some(LANDED_ON_GROUND);
                if v.has_flown && landed && !v.armed {
                    return Ok(v.sim_time_s);
                }
                if !v.has_flown && !v.armed && started_at.elapsed() > Duration::from_secs(1) {
                    // Disarmed before taking off (COM_DISARM_PRFLT ran out between the arm
                    // and the start on a slow client): arm and start again, a few times.
                    if starts >= 3 {
                        return Err(FlyError::Timeout(format!(
                            "the vehicle disarmed before taking off {starts} times ({})",
                            state_text(&v)
                        )));
                    }
                    client_params
                        .notes
                        .push("disarmed before takeoff: armed and started again".into());
                    start(client_params.notes)?;
                    starts += 1;
                    started_at = Instant::now();
                }
                if v.has_flown && landed && v.items_reached.contains(&last) && !disarm_sent {
                    // Landed after the last item and still armed: disarm as a pilot would.
                    disarm_sent = true;
                    if let Err(e) = client.arm(false, T_CMD) {
                        client_params
                            .notes
                            .push(format!("disarm after landing refused: {e}"));
                    }
                }
                if v.sim_time_s - t_start > max_sim_s {
                    return Err(FlyError::Timeout(format!(
                        "mission not finished after {:.0} s of simulated time ({})",
                        max_sim_s,
                        state_text(&v)
                    )));
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    }
}

/// Feeds the live view from the ground-station client: mode, armed state and, for plans,
/// the current mission item's target as the setpoint (as the trace does).
struct ViewFeed {
    view: std::sync::Arc<LiveView>,
    /// Plans: the local target of each mission item.
    targets: Option<Vec<Option<[f64; 3]>>>,
    current: [f64; 3],
    last: Option<Instant>,
}

impl ViewFeed {
    fn new(view: std::sync::Arc<LiveView>, target: &FlyTarget, controller: Controller) -> Self {
        let title = format!("{} ({}, mission fly)", target.name(), controller.name());
        let (setpoint, targets, current) = match target {
            FlyTarget::Scenario { scenario, .. } => (
                ViewSetpoint::Profile(scenario.setpoint),
                None,
                [f64::NAN; 3],
            ),
            FlyTarget::Plan { plan, scenario, .. } => {
                let start = scenario.plant.initial.position_m;
                (
                    ViewSetpoint::Live(Some(start)),
                    Some(mission_targets(
                        plan,
                        &crate::inprocess::home_origin(&scenario.plant.config),
                    )),
                    start,
                )
            }
        };
        view.reset(&title, setpoint);
        Self {
            view,
            targets,
            current,
            last: None,
        }
    }

    /// At most 20 updates per second of wall time.
    fn update(&mut self, v: &crate::gcs_client::VehicleView) {
        if self
            .last
            .is_some_and(|t| t.elapsed() < Duration::from_millis(50))
        {
            return;
        }
        self.last = Some(Instant::now());
        if v.heartbeats > 0 {
            self.view.set_status(Status {
                armed: Some(v.armed),
                mode: px4_mode_name(v.custom_mode).to_string(),
                source: "ground station".into(),
            });
        }
        if let Some(targets) = &self.targets {
            if let Some((seq, _, _)) = v.mission_current {
                if let Some(Some(tg)) = targets.get(usize::from(seq)) {
                    // Items without a horizontal target keep the previous one (as the trace).
                    for (c, t) in self.current.iter_mut().zip(tg) {
                        if t.is_finite() {
                            *c = *t;
                        }
                    }
                }
            }
            self.view.set_live_setpoint(Some(self.current));
        }
    }
}

/// Parameter exchanges that note (not fail) what is only a check.
struct ParamsClient<'a> {
    client: &'a GcsClient,
    notes: &'a mut Vec<String>,
}

impl ParamsClient<'_> {
    fn set(&mut self, name: &str, value: f64) -> Result<(), FlyError> {
        self.client.param_set(name, value, T_CMD)?;
        Ok(())
    }

    fn check(&mut self, name: &str, want: f64) {
        match self.client.param_read(name, T_CMD) {
            Ok((v, _)) if v == want => {}
            Ok((v, _)) => self
                .notes
                .push(format!("vehicle reports {name} = {v}, expected {want}")),
            Err(e) => self.notes.push(format!("could not read {name}: {e}")),
        }
    }
}

/// Height above the ground at which the payload counts as lifted, m.
pub const PAYLOAD_LIFTED_M: f64 = 0.05;

/// The `airborne` window of a flight from the ground: from the first to the last sample
/// with the payload lifted (z_l = z − l·cos θ_l·cos φ_l > [`PAYLOAD_LIFTED_M`], eq. 2), so
/// that swing metrics are not those of a payload lying on the ground beside a slack cable.
pub fn airborne_window(sim: &[sitl_trace::SimRow], cable_m: f64) -> Option<Window> {
    let lifted = |r: &sitl_trace::SimRow| {
        r.position_m[2] - cable_m * r.swing_rad[0].cos() * r.swing_rad[1].cos() > PAYLOAD_LIFTED_M
    };
    let first = sim.iter().position(lifted)?;
    let last = sim.iter().rposition(lifted)?;
    let end = sim.get(last + 1).map_or(sim[last].time_s, |r| r.time_s);
    (end > sim[first].time_s).then(|| Window {
        name: "airborne".into(),
        start_s: sim[first].time_s,
        end_s: end,
    })
}

/// Builds and writes trace.csv, metrics.json, params.json and report.html.
#[allow(clippy::too_many_arguments)]
fn write_outputs(
    target: &FlyTarget,
    dir: &Path,
    sim_trace: &Path,
    telemetry: &crate::gcs_client::Telemetry,
    controller: Controller,
    model: Model,
    params: &[(String, f64)],
) -> Result<(Metrics, usize, f64), FlyError> {
    let scn = target.scenario();
    let sim = if sim_trace.is_file() {
        sitl_trace::read_sim_trace(sim_trace)?
    } else {
        Vec::new()
    };
    let reg = {
        let mut r = ParamRegistry::new();
        for (k, v) in params {
            let _ = r.set(k, *v);
        }
        r
    };
    let mixer = reg.control_config().mixer;
    let (setpoint, windows) = match target {
        FlyTarget::Scenario { scenario, .. } => (
            SetpointSource::Profile(scenario.setpoint),
            scenario.windows.clone(),
        ),
        FlyTarget::Plan { plan, .. } => {
            // The simulator's home (the profiles do not move it): the local frame of the
            // trace.
            let origin = crate::inprocess::home_origin(&scn.plant.config);
            let t_end = sim.last().map_or(0.0, |r| r.time_s);
            let mut w = Vec::new();
            if t_end > 0.0 {
                w.push(Window {
                    name: "flight".into(),
                    start_s: 0.0,
                    end_s: t_end,
                });
            }
            if let Some(a) = airborne_window(&sim, scn.plant.config.physical.cable_length_m) {
                w.push(a);
            }
            // A plan scenario's own [[metrics.window]] tables (none by default).
            if scn.plan.is_some() {
                w.extend(scn.windows.iter().cloned());
            }
            (
                SetpointSource::Mission {
                    targets: mission_targets(plan, &origin),
                    start_m: scn.plant.initial.position_m,
                },
                w,
            )
        }
    };
    let rows: Vec<TraceRow> = sitl_trace::build_trace(&sim, telemetry, &setpoint, &mixer);
    let io = |what: String| move |source| FlyError::Io { what, source };
    crate::trace::write_csv_file(&dir.join("trace.csv"), &rows)
        .map_err(io("write trace.csv".into()))?;
    let physics_hz = scn.plant.config.physics_rate_hz;
    let label = RunLabel {
        scenario: target.name(),
        controller: controller.name().to_string(),
        model: model.name().to_string(),
        // The simulator's default exchange: 4 physics substeps per control tick.
        rate_hz: physics_hz / 4.0,
    };
    let mopt = MetricOptions {
        include_td: controller == Controller::Adrc,
        gravity_m_s2: scn.plant.config.physical.gravity_m_s2,
    };
    let mut metrics = metrics::compute(&rows, &windows, &label, &mopt);
    let t_last = rows.last().map_or(0.0, |r| r.time_s);
    for w in metrics
        .windows
        .iter_mut()
        .filter(|w| w.end_s > t_last + 1e-9)
    {
        // The flight stopped inside this window (interrupted or a process died).
        w.mark_incomplete();
    }
    let json = serde_json::to_string_pretty(&metrics).map_err(|e| FlyError::Io {
        what: "metrics.json".into(),
        source: std::io::Error::other(e),
    })?;
    std::fs::write(dir.join("metrics.json"), json + "\n")
        .map_err(io("write metrics.json".into()))?;
    let pmap: serde_json::Map<String, serde_json::Value> = params
        .iter()
        .map(|(k, v)| (k.clone(), serde_json::json!(v)))
        .collect();
    let json = serde_json::to_string_pretty(&pmap).map_err(|e| FlyError::Io {
        what: "params.json".into(),
        source: std::io::Error::other(e),
    })?;
    std::fs::write(dir.join("params.json"), json + "\n").map_err(io("write params.json".into()))?;
    if rows.len() >= 2 {
        let run = report::RunData::load(dir).map_err(|e| FlyError::Report(e.to_string()))?;
        report::write_report(&run, &dir.join("report.html"))
            .map_err(|e| FlyError::Report(e.to_string()))?;
    }
    Ok((metrics, rows.len(), t_last))
}
