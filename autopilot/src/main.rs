//! # `autopilot`: the flight stack, flying a simulated vehicle over MAVLink HIL (UDP), with
//! ground-station links (MAVLink UDP 14550 / 14540, TCP 5760)
//!
//! Connects to the simulator (`--sim 127.0.0.1:4560`) from `--hil-bind` (default an
//! ephemeral port on 127.0.0.1): sends HEARTBEAT (10 Hz while no simulator answers, then
//! 1 Hz) so the simulator learns where we are, then answers every sensor frame with exactly
//! one HIL_ACTUATOR_CONTROLS, stepping the vehicle ([`autopilot::vehicle`]: commander,
//! navigator, control core) once per new frame on the simulator's clock
//! ([`autopilot::link::hil_sync`]; wire protocol: the `hil_wire` crate). A repeated frame is
//! answered again without stepping; time going backwards (a restarted simulator) restarts
//! the control core and resynchronises.
//!
//! Ground stations ([`autopilot::link::gcs_socket`]): UDP endpoints sending to `--gcs-udp`
//! (default 127.0.0.1:14550 for QGroundControl / pymavlink and 127.0.0.1:14540 for MAVSDK,
//! bound on PX4's 18570 / 14580, or an ephemeral port when those are taken) and answering
//! every peer that talks to them; a TCP server on `--tcp` (default 127.0.0.1:5760; `--no-tcp`).
//! Telemetry rates run on the simulation clock; while the simulator is stalled the clock
//! given to the GCS services keeps advancing with the wall clock, so heartbeats continue.
//!
//! Setpoints: by default the vehicle starts disarmed on the ground and waits for a ground
//! station (arm, takeoff, modes, missions, offboard). `--hold-at-start` arms on the first
//! frame and holds the first measured position and yaw; `--scenario FILE` arms on the first
//! frame and tracks the scenario's `[setpoint]` profile (with its `[params]` and
//! `[scenario] controller`) — both as an external source (see `vehicle`), for tests.
//!
//! Parameters: loaded at start from `--params-file` (default `autopilot.params` in
//! `--data-dir`, default `$XDG_DATA_HOME/slung-sitl`, `$HOME/.local/share/slung-sitl`, or
//! `.`), then the scenario's `[params]`, `--controller`, `--param`. Every accepted PARAM_SET
//! is saved there atomically (write-then-rename, QGroundControl `.params` format).
//! `--scenario` runs do not read or write the file unless `--params-file` is given (a
//! scenario is reproducible from its file alone).
//!
//! Flight logs: `--log-dir DIR` writes one ULog (`.ulg`, PX4's format: [`autopilot::ulog`])
//! per arming into DIR (`--log-dir` without a value: `log/` in `--data-dir`), the topics at
//! every control tick (`--log-rate HZ` for fewer), by a writer thread that never holds up the
//! control loop. Off unless asked for (`mission fly` and `mission sitl` ask for it).
//!
//! No frame for more than `--sim-timeout-ms` of wall clock → "simulator not responding"
//! (once), motors off, a CRITICAL STATUSTEXT; keep waiting and heartbeating. Ctrl-C exits
//! cleanly, logging the counters (also every few seconds at `debug`). `RUST_LOG` selects the
//! log level (default `info`).

use autopilot::gcs::forward::{self, PendingForwards};
use autopilot::gcs::messages::GcsOutbound;
use autopilot::gcs::{persist, GcsConfig};
use autopilot::link::gcs_socket::{GcsLink, GcsLinkConfig, UdpEndpoint};
use autopilot::link::hil_socket::HilSocket;
use autopilot::link::hil_sync::{FrameAction, FrameSync};
use autopilot::navigator::GeoOrigin;
use autopilot::params::ParamRegistry;
use autopilot::profile::SetpointProfile;
use autopilot::ulog::{LogConfig, Recorder};
use autopilot::vehicle::{ExternalSource, Vehicle, VehicleConfig};
use clap::{Parser, ValueEnum};
use hil_wire::constants::{AUTOPILOT_SYSTEM_ID, SIM_COMPONENT_ID, SIM_SYSTEM_ID};
use hil_wire::{ActuatorEncoder, ActuatorFrame};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use tracing::{debug, error, info, warn};

/// Outer-loop controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ControllerArg {
    /// ESO-based ADRC (paper 3.2).
    Adrc,
    /// Passivity-based control with the CDKF (paper 3.1).
    Pbc,
}

impl ControllerArg {
    fn ctrl_outer(self) -> f64 {
        match self {
            ControllerArg::Adrc => 0.0,
            ControllerArg::Pbc => 1.0,
        }
    }
}

/// PX4's local ports of its SITL MAVLink instances (GCS link, offboard link).
const DEFAULT_GCS_BINDS: [&str; 2] = ["127.0.0.1:18570", "127.0.0.1:14580"];

/// Slung-load flight stack: flies the simulator over MAVLink HIL, serves ground stations.
#[derive(Debug, Parser)]
#[command(name = "autopilot", version, about)]
struct Cli {
    /// The simulator's HIL address.
    #[arg(long, default_value = "127.0.0.1:4560")]
    sim: SocketAddr,
    /// Local address of the HIL socket (port 0 = any free port).
    #[arg(long, default_value = "127.0.0.1:0")]
    hil_bind: SocketAddr,
    /// Arm on the first frame and hold the first measured position and yaw.
    #[arg(long)]
    hold_at_start: bool,
    /// Scenario file: fly its `[setpoint]` profile with its `[params]` and controller.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Outer-loop controller (overrides the scenario's and the parameter file's).
    #[arg(long, value_enum)]
    controller: Option<ControllerArg>,
    /// Set a parameter, NAME=VALUE (repeatable; applied last).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// Busy-poll for the next frame this long before sleeping, µs (0 = never spin).
    #[arg(long, default_value_t = 0)]
    spin_us: u64,
    /// Report the simulator lost (motors off) after this long without a frame, ms.
    #[arg(long, default_value_t = 1000)]
    sim_timeout_ms: u64,
    /// Pin to a CPU: `auto` = once frames come in lockstep, the CPU the simulator picks
    /// (from the `--sim` port, see `hil_wire::affinity`); `none` = never; N = CPU N.
    #[arg(long, value_name = "auto|none|N", default_value_t = hil_wire::affinity::CpuChoice::Auto)]
    cpu: hil_wire::affinity::CpuChoice,
    /// Ground-station UDP targets, comma-separated: the vehicle sends to each from the
    /// start and answers every peer that talks to it ("" = no UDP endpoint).
    #[arg(
        long,
        value_name = "ADDR,ADDR",
        default_value = "127.0.0.1:14550,127.0.0.1:14540"
    )]
    gcs_udp: String,
    /// Local addresses of the UDP endpoints, comma-separated, in `--gcs-udp` order (default
    /// PX4's 127.0.0.1:18570 and :14580, falling back to an ephemeral port when taken;
    /// endpoints beyond these bind an ephemeral port).
    #[arg(long, value_name = "ADDR,ADDR")]
    gcs_bind: Option<String>,
    /// TCP server for MAVProxy / pymavlink `tcp:` (default 127.0.0.1:5760; without this
    /// option a taken port only gives a warning).
    #[arg(long, value_name = "ADDR")]
    tcp: Option<SocketAddr>,
    /// No TCP server.
    #[arg(long, conflicts_with = "tcp")]
    no_tcp: bool,
    /// Directory of the parameter file (default `$XDG_DATA_HOME/slung-sitl`, else
    /// `$HOME/.local/share/slung-sitl`, else `.`).
    #[arg(long, value_name = "DIR")]
    data_dir: Option<PathBuf>,
    /// Parameter file (QGroundControl `.params`), loaded at start and saved on every
    /// accepted PARAM_SET (default `autopilot.params` in `--data-dir`).
    #[arg(long, value_name = "PATH")]
    params_file: Option<PathBuf>,
    /// Home (the local origin): latitude deg, longitude deg, altitude AMSL m.
    #[arg(
        long,
        value_name = "LAT,LON,ALT",
        default_value = "47.397742,8.545594,488",
        allow_hyphen_values = true
    )]
    home: String,
    /// Write a ULog flight log per arming into DIR (without a value: `log/` in the data
    /// directory).
    #[arg(long, value_name = "DIR")]
    log_dir: Option<Option<PathBuf>>,
    /// Rate of the control-rate ULog topics, Hz (default: every control tick).
    #[arg(long, value_name = "HZ")]
    log_rate: Option<f64>,
}

/// What a scenario file gives the autopilot.
struct ScenarioPart {
    profile: Option<SetpointProfile>,
    params: Vec<(String, f64)>,
    controller: Option<ControllerArg>,
}

/// Reads the autopilot's share of a scenario file: `[setpoint]`, `[params]` and
/// `[scenario] controller`; other tables belong to the simulator and the mission runner.
fn read_scenario(path: &Path) -> Result<ScenarioPart, String> {
    let origin = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{origin}: cannot read: {e}"))?;
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| format!("{origin}: {}", e.to_string().trim_end()))?;
    let profile = match table.get("setpoint") {
        Some(v) => {
            let p: SetpointProfile = v
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| format!("{origin}: [setpoint]: {e}"))?;
            p.validate()
                .map_err(|e| format!("{origin}: [setpoint]: {e}"))?;
            Some(p)
        }
        None => None,
    };
    let mut params = Vec::new();
    if let Some(v) = table.get("params") {
        let t = v
            .as_table()
            .ok_or_else(|| format!("{origin}: [params] must be a table"))?;
        for (name, value) in t {
            let x = match value {
                toml::Value::Integer(i) => *i as f64,
                toml::Value::Float(f) => *f,
                other => {
                    return Err(format!(
                        "{origin}: params.{name}: expected a number, got {other}"
                    ))
                }
            };
            params.push((name.clone(), x));
        }
    }
    let controller = match table
        .get("scenario")
        .and_then(|s| s.get("controller"))
        .map(|c| c.as_str())
    {
        None => None,
        Some(None) => return Err(format!("{origin}: scenario.controller must be a string")),
        Some(Some("adrc")) => Some(ControllerArg::Adrc),
        Some(Some("pbc")) => Some(ControllerArg::Pbc),
        Some(Some(other)) => {
            return Err(format!(
                "{origin}: scenario.controller must be \"adrc\" or \"pbc\", got {other:?}"
            ))
        }
    };
    Ok(ScenarioPart {
        profile,
        params,
        controller,
    })
}

/// `LAT,LON,ALT` → the geodetic origin.
fn parse_home(s: &str) -> Result<GeoOrigin, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [lat, lon, alt] = parts.as_slice() else {
        return Err(format!("--home {s}: expected LAT,LON,ALT"));
    };
    let num = |what: &str, v: &str| -> Result<f64, String> {
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("--home {s}: {what} {v:?} is not a number"))
    };
    let (lat, lon, alt) = (
        num("latitude", lat)?,
        num("longitude", lon)?,
        num("altitude", alt)?,
    );
    if lat.abs() > 90.0 || lon.abs() > 180.0 {
        return Err(format!(
            "--home {s}: latitude must be within ±90, longitude ±180"
        ));
    }
    Ok(GeoOrigin {
        lat_deg: lat,
        lon_deg: lon,
        alt_amsl_m: alt,
    })
}

/// `ADDR,ADDR` → addresses ("" = none).
fn parse_addrs(flag: &str, s: &str) -> Result<Vec<SocketAddr>, String> {
    s.split(',')
        .map(str::trim)
        .filter(|a| !a.is_empty())
        .map(|a| {
            a.parse::<SocketAddr>()
                .map_err(|e| format!("{flag} {a}: {e} (expected IP:PORT)"))
        })
        .collect()
}

/// The default directory of the parameter file.
fn default_data_dir() -> PathBuf {
    let env_dir = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if let Some(d) = env_dir("XDG_DATA_HOME") {
        d.join("slung-sitl")
    } else if let Some(h) = env_dir("HOME") {
        h.join(".local").join("share").join("slung-sitl")
    } else {
        PathBuf::from(".")
    }
}

/// Everything the command line asks for.
struct Setup {
    vehicle: Vehicle,
    params_path: Option<PathBuf>,
    link: GcsLinkConfig,
    /// The TCP address was given explicitly (a bind failure is then an error).
    tcp_explicit: bool,
    /// The UDP binds were given explicitly.
    binds_explicit: bool,
}

fn build(cli: &Cli) -> Result<Setup, String> {
    let part = match &cli.scenario {
        Some(p) => Some(read_scenario(p)?),
        None => None,
    };
    let params_path = match (&cli.params_file, &cli.scenario) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(_)) => None,
        (None, None) => Some(
            cli.data_dir
                .clone()
                .unwrap_or_else(default_data_dir)
                .join("autopilot.params"),
        ),
    };
    let mut reg = ParamRegistry::new();
    if let Some(path) = &params_path {
        match persist::load(path, &mut reg) {
            Ok(persist::LoadOutcome::NotFound) => {
                info!("parameters: defaults ({} not found yet)", path.display())
            }
            Ok(outcome) => info!("parameters: {outcome:?} from {}", path.display()),
            Err(e) => return Err(format!("parameter file: {e}")),
        }
    }
    if let Some(part) = &part {
        for (name, value) in &part.params {
            reg.set(name, *value)
                .map_err(|e| format!("scenario params.{name}: {e}"))?;
        }
    }
    let controller = cli.controller.or(part.as_ref().and_then(|p| p.controller));
    if let Some(c) = controller {
        reg.set("CTRL_OUTER", c.ctrl_outer())
            .map_err(|e| format!("CTRL_OUTER: {e}"))?;
    }
    for kv in &cli.params {
        let (name, value) = kv
            .split_once('=')
            .ok_or_else(|| format!("--param {kv}: expected NAME=VALUE"))?;
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("--param {kv}: {value:?} is not a number"))?;
        reg.set(name.trim(), value)
            .map_err(|e| format!("--param {kv}: {e}"))?;
    }
    let external = if cli.hold_at_start {
        ExternalSource::HoldAtStart
    } else if let Some(profile) = part.as_ref().and_then(|p| p.profile) {
        ExternalSource::Profile(profile)
    } else {
        ExternalSource::None
    };
    let gcs = GcsConfig {
        origin: parse_home(&cli.home)?,
        ..GcsConfig::default()
    };
    let cfg = VehicleConfig {
        gcs,
        external,
        ..VehicleConfig::default()
    };
    let vehicle = Vehicle::new(reg, &cfg).map_err(|e| e.to_string())?;

    let remotes = parse_addrs("--gcs-udp", &cli.gcs_udp)?;
    let binds = match &cli.gcs_bind {
        Some(b) => parse_addrs("--gcs-bind", b)?,
        None => DEFAULT_GCS_BINDS
            .iter()
            .filter_map(|a| a.parse().ok())
            .collect(),
    };
    let any = SocketAddr::from(([127, 0, 0, 1], 0));
    let udp = remotes
        .iter()
        .enumerate()
        .map(|(i, r)| UdpEndpoint {
            bind: binds.get(i).copied().unwrap_or(any),
            default_remote: Some(*r),
        })
        .collect();
    let tcp_listen = if cli.no_tcp {
        None
    } else {
        Some(
            cli.tcp
                .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], 5760))),
        )
    };
    Ok(Setup {
        vehicle,
        params_path,
        link: GcsLinkConfig {
            udp,
            tcp_listen,
            ..GcsLinkConfig::default()
        },
        tcp_explicit: cli.tcp.is_some(),
        binds_explicit: cli.gcs_bind.is_some(),
    })
}

fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing();
    let setup = match build(&cli) {
        Ok(s) => s,
        Err(e) => {
            error!("{e}");
            return ExitCode::from(2);
        }
    };
    // `--cpu N`: pin before the runtime starts any thread (they inherit it); `auto` pins
    // later, once the HIL socket sees lockstep frames (`hil_wire::affinity`).
    match hil_wire::affinity::pin(cli.cpu.at_start(), cli.sim.port()) {
        Ok(Some(cpu)) => info!("pinned to CPU {cpu} (--cpu {})", cli.cpu),
        Ok(None) => {}
        Err(e) => {
            error!("--cpu {}: {e}", cli.cpu);
            return ExitCode::from(2);
        }
    }
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            error!("cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(run(cli, setup)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            error!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// Start the GCS link; default ports that are taken fall back (ephemeral UDP port, no TCP)
/// with a warning, so several stacks can run side by side.
async fn start_gcs_link(setup: &Setup) -> Result<GcsLink, String> {
    let mut cfg = setup.link.clone();
    loop {
        match GcsLink::start(&cfg, 1, 1).await {
            Ok(l) => return Ok(l),
            Err(e) => {
                // Find which socket failed by trying each one (cheap, start-up only).
                let mut fixed = false;
                for ep in cfg.udp.iter_mut() {
                    if ep.bind.port() != 0 && std::net::UdpSocket::bind(ep.bind).is_err() {
                        if setup.binds_explicit {
                            return Err(format!("cannot bind GCS UDP {}: {e}", ep.bind));
                        }
                        warn!("GCS UDP {} is taken: using an ephemeral port", ep.bind);
                        ep.bind.set_port(0);
                        fixed = true;
                    }
                }
                if let Some(t) = cfg.tcp_listen {
                    if std::net::TcpListener::bind(t).is_err() {
                        if setup.tcp_explicit {
                            return Err(format!("cannot listen on TCP {t}: {e}"));
                        }
                        warn!("TCP {t} is taken: no TCP server");
                        cfg.tcp_listen = None;
                        fixed = true;
                    }
                }
                if !fixed {
                    return Err(format!("cannot start the GCS link: {e}"));
                }
            }
        }
    }
}

fn unix_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros().min(u128::from(u64::MAX)) as u64)
}

/// Counters of the frame loop (HIL clock and control).
#[derive(Debug, Default)]
struct LoopCounters {
    sync: autopilot::link::hil_sync::SyncCounters,
}

fn send_gcs(
    link: &mut GcsLink,
    out: impl Iterator<Item = (autopilot::gcs::Destination, GcsOutbound)>,
    ulog: &mut Option<Recorder>,
    now_s: f64,
) {
    for (dest, msg) in out {
        if let GcsOutbound::StatusText(t) = &msg {
            info!("STATUSTEXT [{}] {}", t.severity, t.as_str());
            if let Some(r) = ulog.as_mut() {
                r.on_status_text(now_s, t);
            }
        }
        link.send(dest, &msg);
    }
}

fn save_params(vehicle: &Vehicle, path: Option<&Path>) {
    let Some(path) = path else { return };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if let Err(e) = std::fs::create_dir_all(dir) {
            warn!("cannot create {}: {e}", dir.display());
            return;
        }
    }
    match persist::save(path, vehicle.registry(), 1, 1) {
        Ok(()) => debug!("parameters saved to {}", path.display()),
        Err(e) => warn!("cannot save parameters: {e}"),
    }
}

async fn run(cli: Cli, setup: Setup) -> Result<(), String> {
    let mut socket = HilSocket::bind(cli.hil_bind, cli.sim)
        .map_err(|e| format!("cannot bind {}: {e}", cli.hil_bind))?;
    socket.set_cpu_policy(cli.cpu);
    let local = socket.local_addr().map_err(|e| e.to_string())?;
    info!(
        "autopilot HIL link on udp://{local} → simulator udp://{}",
        cli.sim
    );
    let mut link = start_gcs_link(&setup).await?;
    for (ep, a) in setup.link.udp.iter().zip(link.udp_addrs()) {
        if let Some(r) = ep.default_remote {
            info!("GCS link udp://{a} → udp://{r}");
        }
    }
    if let Some(t) = link.tcp_addr() {
        info!("GCS link tcp://{t} (server)");
    }
    let params_path = setup.params_path.clone();
    let mut vehicle = setup.vehicle;
    let mut ulog = start_ulog(&cli)?;

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                stop.store(true, Ordering::Relaxed);
            }
        });
    }

    let spin = Duration::from_micros(cli.spin_us);
    let sim_timeout = Duration::from_millis(cli.sim_timeout_ms.max(1));
    let period_us = (vehicle_period_s(&vehicle) * 1e6).round().max(1.0) as u64;
    let mut sync = FrameSync::new(period_us);
    let mut encoder = ActuatorEncoder::default();
    // Ground-station commands forwarded to the simulator (1/51), waiting for its ACK.
    let mut forwards = PendingForwards::new();
    let mut reply: Vec<u8> = Vec::with_capacity(128);
    let mut last_answer = ActuatorFrame::default();
    let mut armed = false;
    let started = Instant::now();
    let mut next_heartbeat = Instant::now();
    let mut next_stats = Instant::now() + Duration::from_secs(5);
    // Yield on the first pass: the HIL socket never suspends, and the Ctrl-C task must be
    // polled once (installing the SIGINT handler) before a short lockstep run ends.
    let mut next_yield = Instant::now();
    let mut next_idle_poll = Instant::now();
    let mut last_frame: Option<Instant> = None;
    let mut sim_lost = false;
    let mut intervals = IntervalHistogram::new();
    let mut last_step: Option<Instant> = None;
    let mut counters = LoopCounters::default();

    loop {
        if stop.load(Ordering::Relaxed) {
            info!("Ctrl-C: stopping");
            break;
        }
        let now = Instant::now();
        // The GCS clock: the vehicle's (sim) clock, advanced by the wall clock while no
        // frame arrives (before the first frame: wall time since start).
        let gcs_now = match last_frame {
            Some(t) if now.duration_since(t) < Duration::from_millis(50) => vehicle.clock_s(),
            Some(t) => vehicle.clock_s() + now.duration_since(t).as_secs_f64(),
            None => now.duration_since(started).as_secs_f64(),
        };
        while let Some(f) = link.try_recv() {
            // A command for the simulator component goes out on the HIL link (gcs::forward).
            if let Some(cmd) = forward::sim_command(&f, AUTOPILOT_SYSTEM_ID) {
                forwards.record(gcs_now, f.from, cmd.command);
                let wire = forward::hil_command(cmd, (SIM_SYSTEM_ID, SIM_COMPONENT_ID));
                let bytes = encoder.encode_command(&wire).to_vec();
                socket.send(&bytes).await;
                continue;
            }
            let out = vehicle.on_gcs_message(gcs_now, &f);
            send_gcs(&mut link, out, &mut ulog, gcs_now);
        }
        if vehicle.take_params_changed() {
            save_params(&vehicle, params_path.as_deref());
            if let Some(r) = ulog.as_mut() {
                r.on_params_changed(&vehicle);
            }
        }
        if now >= next_heartbeat {
            let hb = encoder.encode_heartbeat(armed).to_vec();
            socket.send(&hb).await;
            // 1 Hz while frames flow; 10 Hz while waiting for a simulator, so that one that
            // starts (or restarts) after us is found within 0.1 s.
            let waiting = last_frame.is_none() || sim_lost;
            next_heartbeat = now
                + if waiting {
                    Duration::from_millis(100)
                } else {
                    Duration::from_secs(1)
                };
        }
        let deadline = next_heartbeat.min(now + Duration::from_millis(20));
        if let Some(frame) = socket.recv_frame(deadline, spin).await {
            let action = sync.on_frame(frame.time_usec, frame.reset);
            if action == FrameAction::Start && counters.sync.stepped > 0 {
                vehicle.restart();
            }
            if action != FrameAction::Repeat {
                let d = vehicle.on_sensor_frame(frame.time_usec as f64 * 1e-6, &frame);
                last_answer = ActuatorFrame {
                    time_usec: frame.time_usec,
                    rotor_command: d.rotor_command,
                    armed: d.armed,
                    lockstep: true,
                };
            }
            counters.sync = *sync.counters();
            reply.clear();
            reply.extend_from_slice(encoder.encode_actuator(&last_answer));
            socket.send(&reply).await;
            let received = Instant::now();
            last_frame = Some(received);
            if action != FrameAction::Repeat {
                if let Some(prev) = last_step {
                    intervals.record(received.duration_since(prev));
                }
                last_step = Some(received);
                let unix = unix_us();
                if let Some(r) = ulog.as_mut() {
                    r.on_tick(&vehicle, frame.time_usec, unix);
                }
                vehicle.set_unix_time_us(unix);
                vehicle.set_comm_errors(link.decode_errors().min(u64::from(u32::MAX)) as u32);
                let now_s = vehicle.clock_s();
                let out = vehicle.poll_gcs(now_s);
                send_gcs(&mut link, out, &mut ulog, now_s);
            }
            if sim_lost {
                info!(
                    "simulator back at t = {:.3} s",
                    frame.time_usec as f64 * 1e-6
                );
                sim_lost = false;
            }
            if action == FrameAction::Start {
                if sync.counters().resets > 0 {
                    warn!(
                        "simulator time went back to {:.3} s: restarted, control reset",
                        frame.time_usec as f64 * 1e-6
                    );
                } else {
                    info!(
                        "first frame at t = {:.3} s{}",
                        frame.time_usec as f64 * 1e-6,
                        if last_answer.armed {
                            ", armed"
                        } else {
                            ", disarmed"
                        }
                    );
                }
            }
            if last_answer.armed != armed {
                armed = last_answer.armed;
                info!("{}", if armed { "armed" } else { "disarmed" });
            }
        }
        // The simulator's answers to forwarded commands go back to the peer that asked.
        while let Some(ack) = socket.take_command_ack() {
            match forwards.resolve(gcs_now, &ack) {
                Some((dest, msg)) => link.send(dest, &msg),
                None => debug!(
                    "COMMAND_ACK {} from the simulator: nobody waiting",
                    ack.command
                ),
            }
        }
        let wall = Instant::now();
        let stalled =
            last_frame.is_none_or(|t| wall.duration_since(t) >= Duration::from_millis(50));
        if let Some(t) = last_frame {
            if !sim_lost && wall.duration_since(t) > sim_timeout {
                sim_lost = true;
                warn!(
                    "simulator not responding for {:.1} s, waiting",
                    sim_timeout.as_secs_f64()
                );
                let lost_at = vehicle.clock_s() + wall.duration_since(t).as_secs_f64();
                vehicle.on_sim_link_lost(lost_at);
                if armed {
                    armed = false;
                    info!("disarmed");
                }
            }
        }
        if stalled && wall >= next_idle_poll {
            // No frames: keep the GCS services going on the extrapolated clock.
            next_idle_poll = wall + Duration::from_millis(10);
            let t = match last_frame {
                Some(t) => vehicle.clock_s() + wall.duration_since(t).as_secs_f64(),
                None => wall.duration_since(started).as_secs_f64(),
            };
            vehicle.set_unix_time_us(unix_us());
            let out = vehicle.poll_gcs(t);
            send_gcs(&mut link, out, &mut ulog, t);
        }
        if wall >= next_stats {
            next_stats = wall + Duration::from_secs(5);
            debug!("{}", stats_line(&counters, &vehicle, &socket, &link));
        }
        if wall >= next_yield {
            // Let the runtime poll its drivers (Ctrl-C, GCS sockets) even when frames never
            // make us wait.
            next_yield = wall + Duration::from_millis(5);
            tokio::task::yield_now().await;
        }
    }
    if vehicle.take_params_changed() {
        save_params(&vehicle, params_path.as_deref());
    }
    info!("{}", stats_line(&counters, &vehicle, &socket, &link));
    info!("{}", intervals.summary());
    if let Some(r) = ulog {
        info!("{}", r.finish());
    }
    Ok(())
}

/// The ULog recorder `--log-dir` asks for (its writer thread started, the directory made).
fn start_ulog(cli: &Cli) -> Result<Option<Recorder>, String> {
    let Some(dir) = &cli.log_dir else {
        return Ok(None);
    };
    let dir = match dir {
        Some(d) => d.clone(),
        None => cli
            .data_dir
            .clone()
            .unwrap_or_else(default_data_dir)
            .join("log"),
    };
    let interval_us = match cli.log_rate {
        None => 0,
        Some(hz) if hz.is_finite() && hz > 0.0 => (1e6 / hz).round() as u64,
        Some(hz) => return Err(format!("--log-rate {hz}: must be a positive rate in Hz")),
    };
    let cfg = LogConfig {
        interval_us,
        origin: parse_home(&cli.home)?,
        ..LogConfig::default()
    };
    let r = Recorder::start(&dir, cfg).map_err(|e| format!("--log-dir {}: {e}", dir.display()))?;
    info!("ULog flight logs (one per arming) in {}", r.dir().display());
    Ok(Some(r))
}

fn vehicle_period_s(v: &Vehicle) -> f64 {
    1.0 / f64::from(v.registry().control_config().rate_hz.max(1))
}

/// Wall-clock intervals between consecutive stepped frames, in 1 µs bins up to 100 ms
/// (one allocation at start-up): the control period's jitter in real-time mode.
struct IntervalHistogram {
    bins: Vec<u32>,
    count: u64,
    max_us: u64,
}

impl IntervalHistogram {
    const BINS: usize = 100_000;

    fn new() -> Self {
        Self {
            bins: vec![0; Self::BINS + 1],
            count: 0,
            max_us: 0,
        }
    }

    fn record(&mut self, interval: Duration) {
        let us = interval.as_micros().min(u128::from(u64::MAX)) as u64;
        self.bins[(us as usize).min(Self::BINS)] += 1;
        self.count += 1;
        self.max_us = self.max_us.max(us);
    }

    /// The `q`-quantile (0..1) in µs (the overflow bin reads as 100 ms).
    fn quantile_us(&self, q: f64) -> u64 {
        let target = ((self.count as f64) * q).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (us, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= target {
                return us as u64;
            }
        }
        self.max_us
    }

    fn summary(&self) -> String {
        if self.count == 0 {
            return "frame interval: no frames".into();
        }
        format!(
            "frame interval (wall clock, between stepped frames): n={} p50_us={} p99_us={} max_us={}",
            self.count,
            self.quantile_us(0.5),
            self.quantile_us(0.99),
            self.max_us
        )
    }
}

fn stats_line(c: &LoopCounters, v: &Vehicle, socket: &HilSocket, link: &GcsLink) -> String {
    let vc = v.counters();
    let s = socket.counters();
    format!(
        "counters: frames_stepped={} repeats={} resets={} skipped={} ticks={} faults={} datagrams_sent={} datagrams_received={} malformed={} foreign={} send_errors={} gcs_peers={} gcs_decode_errors={} gcs_tcp_dropped={}",
        c.sync.stepped,
        c.sync.repeats,
        c.sync.resets,
        c.sync.skipped,
        vc.ticks,
        vc.faults,
        s.sent,
        s.received,
        s.malformed,
        s.foreign,
        s.send_errors,
        link.peer_count(),
        link.decode_errors(),
        link.tcp_dropped(),
    )
}
