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
//! Threads: the control loop (this thread) owns the pure `Vehicle` and the HIL socket,
//! answers each sensor frame first, then handles at most a small budget of queued
//! ground-station frames (32, or 0.5 ms) before waiting for the next frame. GCS socket I/O,
//! decoding and encoding run on the `gcs-io` thread ([`autopilot::link::gcs_io`]), disk
//! writes on the `saver` thread ([`autopilot::gcs::saver`]); bounded queues in between, so
//! neither a ground-station flood nor a slow disk delays a reply to the simulator.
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
//! is saved there atomically (write-then-rename with fsyncs, QGroundControl `.params`
//! format, on the saver thread), and echoed (PARAM_VALUE) only once saved.
//! `--scenario` runs do not read or write the file unless `--params-file` is given (a
//! scenario is reproducible from its file alone).
//!
//! Flight logs: `--log-dir DIR` writes one ULog (`.ulg`, PX4's format: [`autopilot::ulog`])
//! per arming into DIR (`--log-dir` without a value: `log/` in `--data-dir`), the topics at
//! every control tick (`--log-rate HZ` for fewer), by a writer thread that never holds up the
//! control loop. Off unless asked for (`mission fly` and `mission sitl` ask for it).
//!
//! No frame for more than `--sim-timeout-ms` of wall clock → "simulator not responding"
//! (once), a CRITICAL STATUSTEXT, the vehicle paused (reported with the motors off, arming
//! refused; nothing of the flight changes: a stalled simulator's clock stops too, so the
//! next frame of the same run resumes the flight exactly and a lockstep run stays
//! bit-identical however long the wall-clock stalls); keep waiting and heartbeating. A
//! restarted simulator (a new run) finds the vehicle disarmed. Ctrl-C (or
//! SIGTERM) exits cleanly: pending parameter saves finish, the counters are logged (also
//! every few seconds at `debug`). `RUST_LOG` selects the
//! log level (default `info`).

use autopilot::gcs::forward::{self, PendingForwards};
use autopilot::gcs::messages::GcsOutbound;
use autopilot::gcs::persist::{self, default_data_dir};
use autopilot::gcs::saver::Saver;
use autopilot::gcs::GcsConfig;
use autopilot::link::gcs_io::{GcsIo, GcsIoConfig, SigningSetup};
use autopilot::link::gcs_socket::{GcsLinkConfig, UdpEndpoint};
use autopilot::link::hil_socket::HilSocket;
use autopilot::link::hil_sync::{FrameAction, FrameSync};
use autopilot::link::signing::KeyRecord;
use autopilot::link::signing_store;
use autopilot::navigator::GeoOrigin;
use autopilot::params::ParamRegistry;
use autopilot::profile::SetpointProfile;
use autopilot::types::VehicleState;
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
    /// Swing-damping LQR (`CTRL_OUTER = 2`).
    Swing,
}

impl ControllerArg {
    fn ctrl_outer(self) -> f64 {
        match self {
            ControllerArg::Adrc => 0.0,
            ControllerArg::Pbc => 1.0,
            ControllerArg::Swing => 2.0,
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
    /// Report the simulator lost (the vehicle paused, shown with the motors off) after this
    /// long without a frame, ms.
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
    /// MAVLink 2 signing key for the ground-station links: a PX4 key file (40 bytes), a raw
    /// 32-byte key, or a text file holding a passphrase (key = its SHA-256, as MAVProxy's
    /// `signing setup`). Stored in `--data-dir` (mavlink-signing-key.bin, mode 0600), where
    /// it stays (PX4-like) until a signed SETUP_SIGNING changes or disables it. Without this
    /// option the stored key is used, if any (signing off when there is none).
    #[arg(long, value_name = "FILE")]
    signing_key: Option<PathBuf>,
    /// Trust the TCP server's connections for signing: an unsigned SETUP_SIGNING is
    /// accepted there even once a key is set (as ArduPilot trusts its USB port).
    #[arg(long)]
    signing_trust_tcp: bool,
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
    /// An airborne start's `[initial]` state (None: on the ground, or not given).
    airborne_start: Option<VehicleState>,
}

/// `[initial]` of an airborne scenario (`on_ground` false) as the state the estimator
/// starts at: the vehicle aligned on the ground before the scenario puts it in the air, as
/// the in-process runner starts it (`mission::inprocess`). Position m, velocity m/s
/// (inertial, paper frame), yaw ψ from `yaw_deg`, level, no rotation. The simulator reads
/// the same table strictly; here a wrong type is an error too.
fn read_initial(origin: &str, table: &toml::Table) -> Result<Option<VehicleState>, String> {
    let Some(t) = table.get("initial") else {
        return Ok(None);
    };
    let t = t
        .as_table()
        .ok_or_else(|| format!("{origin}: [initial] must be a table"))?;
    let num = |key: &str, v: &toml::Value| -> Result<f64, String> {
        match v {
            toml::Value::Integer(i) => Ok(*i as f64),
            toml::Value::Float(f) if f.is_finite() => Ok(*f),
            other => Err(format!(
                "{origin}: initial.{key}: expected a finite number, got {other}"
            )),
        }
    };
    let vec3 = |key: &str| -> Result<[f64; 3], String> {
        match t.get(key) {
            None => Ok([0.0; 3]),
            Some(toml::Value::Array(a)) if a.len() == 3 => {
                Ok([num(key, &a[0])?, num(key, &a[1])?, num(key, &a[2])?])
            }
            Some(other) => Err(format!(
                "{origin}: initial.{key}: expected 3 numbers, got {other}"
            )),
        }
    };
    let on_ground = match t.get("on_ground") {
        None => false,
        Some(toml::Value::Boolean(b)) => *b,
        Some(other) => {
            return Err(format!(
                "{origin}: initial.on_ground: expected true or false, got {other}"
            ))
        }
    };
    if on_ground {
        return Ok(None);
    }
    let yaw_deg = match t.get("yaw_deg") {
        None => 0.0,
        Some(v) => num("yaw_deg", v)?,
    };
    Ok(Some(VehicleState {
        position_m: vec3("position_m")?,
        velocity_m_s: vec3("velocity_m_s")?,
        euler_rad: [0.0, 0.0, yaw_deg.to_radians()],
        body_rate_rad_s: [0.0; 3],
    }))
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
        Some(Some("swing")) => Some(ControllerArg::Swing),
        Some(Some(other)) => {
            return Err(format!(
            "{origin}: scenario.controller must be \"adrc\", \"pbc\" or \"swing\", got {other:?}"
        ))
        }
    };
    let airborne_start = read_initial(&origin.to_string(), &table)?;
    Ok(ScenarioPart {
        profile,
        params,
        controller,
        airborne_start,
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

/// Everything the command line asks for.
struct Setup {
    vehicle: Vehicle,
    params_path: Option<PathBuf>,
    /// The signing key store and the key to start with.
    signing_store: PathBuf,
    signing_record: Option<KeyRecord>,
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
    let data_dir = cli.data_dir.clone().unwrap_or_else(default_data_dir);
    let params_path = match (&cli.params_file, &cli.scenario) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(_)) => None,
        (None, None) => Some(data_dir.join("autopilot.params")),
    };
    let signing_store = signing_store::store_path(&data_dir);
    let stored = signing_store::load(&signing_store).map_err(|e| format!("signing key: {e}"))?;
    let provisioned = match &cli.signing_key {
        Some(f) => Some(signing_store::read_key_file(f)?),
        None => None,
    };
    let (signing_record, changed) =
        signing_store::start_record(stored, provisioned, signing_store::now_ticks());
    if changed {
        signing_store::save(&signing_store, signing_record)
            .map_err(|e| format!("signing key: {e}"))?;
    }
    match &signing_record {
        Some(_) => info!(
            "MAVLink signing ON: unsigned frames refused except HEARTBEAT/RADIO_STATUS (key {}{})",
            signing_store.display(),
            if changed { ", from --signing-key" } else { "" }
        ),
        None => info!("MAVLink signing off (no key; a SETUP_SIGNING or --signing-key sets one)"),
    }
    let mut reg = ParamRegistry::new();
    if let Some(path) = &params_path {
        match persist::load(path, &mut reg) {
            Ok(persist::LoadOutcome::NotFound) => {
                info!("parameters: defaults ({} not found yet)", path.display())
            }
            Ok(persist::LoadOutcome::Loaded(n)) => {
                info!("parameters: {n} loaded from {}", path.display())
            }
            Ok(persist::LoadOutcome::Partial { loaded, skipped }) => {
                for e in &skipped {
                    warn!(
                        "parameter file {}: {e}: skipped (default kept)",
                        path.display()
                    );
                }
                warn!(
                    "parameters: {loaded} loaded from {}, {} bad line(s) skipped; the next save rewrites the file",
                    path.display(),
                    skipped.len()
                );
            }
            // Unreadable (permissions, a directory): start on the defaults, say so.
            Err(e) => warn!("parameter file: {e}: starting with the defaults"),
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
    let mut vehicle = Vehicle::new(reg, &cfg).map_err(|e| e.to_string())?;
    // An airborne scenario start: without exact odometry the EKF starts at the scenario's
    // initial state (no effect in the `ideal` profile).
    vehicle.set_start_estimate(part.as_ref().and_then(|p| p.airborne_start));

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
        signing_store,
        signing_record,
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
    // The control loop runs on this thread; its socket calls never suspend, so a runtime
    // without drivers executes it (the GCS link has its own thread and runtime, `gcs_io`).
    let runtime = match tokio::runtime::Builder::new_current_thread().build() {
        Ok(r) => r,
        Err(e) => {
            error!("cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    match runtime.block_on(run(cli, setup, stop)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            error!("{e}");
            ExitCode::FAILURE
        }
    }
}

fn unix_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros().min(u128::from(u64::MAX)) as u64)
}

/// Whether the simulation runs ahead of real time: simulated seconds per wall second over
/// the last window (about 0.5 s of wall time).
struct Pace {
    window_start: Option<(f64, Instant)>,
    racing: bool,
}

impl Pace {
    /// Simulated/wall speed above which the run counts as racing (lockstep `--speed 0` or
    /// a speed-up); near real time the GCS queue never waits.
    const RACING_RATIO: f64 = 1.5;
    /// Longest wait for room in the GCS queue per pass while racing.
    const MAX_WAIT: Duration = Duration::from_millis(50);

    fn new() -> Self {
        Self {
            window_start: None,
            racing: false,
        }
    }

    /// The wait allowed for this pass's flush at simulated time `sim_s`, wall time `now`.
    fn flush_wait(&mut self, sim_s: f64, now: Instant) -> Duration {
        match self.window_start {
            Some((s0, w0)) => {
                let wall = now.duration_since(w0).as_secs_f64();
                if wall >= 0.5 {
                    let ratio = (sim_s - s0) / wall;
                    self.racing = ratio.is_finite() && ratio > Self::RACING_RATIO;
                    self.window_start = Some((sim_s, now));
                }
            }
            None => self.window_start = Some((sim_s, now)),
        }
        if self.racing {
            Self::MAX_WAIT
        } else {
            Duration::ZERO
        }
    }
}

/// Counters of the frame loop (HIL clock and control).
#[derive(Debug, Default)]
struct LoopCounters {
    sync: autopilot::link::hil_sync::SyncCounters,
    /// Ground-station frames handled by the control loop.
    gcs_handled: u64,
    /// Times the per-pass ground-station budget was used up with frames still queued.
    gcs_deferred: u64,
}

/// Ground-station frames the control loop handles per pass at most, and the wall time it
/// may spend on them: the rest waits in the bounded inbound queue for the next pass, so a
/// flood or a burst of PARAM_SETs never holds the loop away from the simulator's next frame.
const GCS_FRAMES_PER_PASS: usize = 32;
const GCS_TIME_PER_PASS: Duration = Duration::from_micros(500);

/// Send what the vehicle produced (queued for the GCS thread; never blocks).
fn send_gcs(
    gcs: &mut GcsIo,
    out: impl Iterator<Item = (autopilot::gcs::Destination, GcsOutbound)>,
    ulog: &mut Option<Recorder>,
    now_s: f64,
) {
    for (dest, msg) in out {
        if let GcsOutbound::StatusText(t) = &msg {
            if let Some(r) = ulog.as_mut() {
                r.on_status_text(now_s, t);
            }
        }
        gcs.send(dest, msg);
    }
}

/// The control loop's connections: the simulator socket, the GCS thread, the saver.
struct Shell {
    socket: HilSocket,
    gcs: GcsIo,
    saver: Saver,
    encoder: ActuatorEncoder,
    /// Ground-station commands forwarded to the simulator (1/51), waiting for its ACK.
    forwards: PendingForwards,
    counters: LoopCounters,
    /// Parameter generation of the newest save requested.
    save_requested: u64,
    /// Parameter generation of the newest save finished.
    save_done: u64,
    /// The ULog recorder (`--log-dir`), if logging.
    ulog: Option<Recorder>,
}

impl Shell {
    /// Handle queued ground-station frames within the per-pass budget.
    async fn handle_gcs(&mut self, vehicle: &mut Vehicle, gcs_now: f64, link_now: f64) {
        let began = Instant::now();
        for n in 0.. {
            if n >= GCS_FRAMES_PER_PASS || began.elapsed() >= GCS_TIME_PER_PASS {
                self.counters.gcs_deferred += 1;
                break;
            }
            let Some(f) = self.gcs.try_recv() else { break };
            self.counters.gcs_handled += 1;
            // A command for the simulator component goes out on the HIL link (gcs::forward).
            if let Some(cmd) = forward::sim_command(&f, AUTOPILOT_SYSTEM_ID) {
                // The wait for the simulator's ACK counts wall time (link clock).
                self.forwards.record(link_now, f.from, cmd.command);
                let wire = forward::hil_command(cmd, (SIM_SYSTEM_ID, SIM_COMPONENT_ID));
                let bytes = self.encoder.encode_command(&wire).to_vec();
                self.socket.send(&bytes).await;
                continue;
            }
            let out = vehicle.on_gcs_message(gcs_now, &f);
            send_gcs(&mut self.gcs, out, &mut self.ulog, gcs_now);
        }
    }

    /// Hand accepted parameter changes to the saver; release the echoes of finished saves.
    fn persist_params(&mut self, vehicle: &mut Vehicle) {
        while let Some(done) = self.saver.try_result() {
            self.save_done = self.save_done.max(done.generation);
            let now_s = vehicle.clock_s();
            let out = vehicle.params_saved(
                done.generation,
                done.result.as_ref().map(|_| ()).map_err(String::as_str),
            );
            send_gcs(&mut self.gcs, out, &mut self.ulog, now_s);
        }
        if vehicle.take_params_changed() {
            if let Some(r) = self.ulog.as_mut() {
                r.on_params_changed(vehicle);
            }
            self.save_requested = vehicle.params_generation();
            self.saver
                .save_params(self.save_requested, vehicle.registry().clone());
        }
    }
}

async fn run(cli: Cli, setup: Setup, stop: Arc<AtomicBool>) -> Result<(), String> {
    let mut socket = HilSocket::bind(cli.hil_bind, cli.sim)
        .map_err(|e| format!("cannot bind {}: {e}", cli.hil_bind))?;
    socket.set_cpu_policy(cli.cpu);
    let local = socket.local_addr().map_err(|e| e.to_string())?;
    info!(
        "autopilot HIL link on udp://{local} → simulator udp://{}",
        cli.sim
    );
    let saver = Saver::start(setup.params_path.clone(), AUTOPILOT_SYSTEM_ID, 1)
        .map_err(|e| format!("cannot start the saver thread: {e}"))?;
    let gcs = GcsIo::start(
        GcsIoConfig {
            link: setup.link.clone(),
            udp_fallback: !setup.binds_explicit,
            tcp_fallback: !setup.tcp_explicit,
            system_id: AUTOPILOT_SYSTEM_ID,
            component_id: 1,
            signing: Some(SigningSetup {
                record: setup.signing_record,
                store: setup.signing_store.clone(),
                trusted_tcp: cli.signing_trust_tcp,
                sink: saver.sink(),
            }),
        },
        stop.clone(),
    )?;
    for (ep, a) in setup.link.udp.iter().zip(gcs.udp_addrs()) {
        if let Some(r) = ep.default_remote {
            info!("GCS link udp://{a} → udp://{r}");
        }
    }
    if let Some(t) = gcs.tcp_addr() {
        info!("GCS link tcp://{t} (server)");
    }
    let mut vehicle = setup.vehicle;
    // With a parameter file, a PARAM_VALUE echo means "stored".
    vehicle.set_durable_param_echo(setup.params_path.is_some());
    let mut shell = Shell {
        socket,
        gcs,
        saver,
        encoder: ActuatorEncoder::default(),
        forwards: PendingForwards::new(),
        counters: LoopCounters::default(),
        save_requested: 0,
        save_done: 0,
        ulog: start_ulog(&cli)?,
    };

    let spin = Duration::from_micros(cli.spin_us);
    let sim_timeout = Duration::from_millis(cli.sim_timeout_ms.max(1));
    let period_us = (vehicle_period_s(&vehicle) * 1e6).round().max(1.0) as u64;
    let mut sync = FrameSync::new(period_us);
    let mut reply: Vec<u8> = Vec::with_capacity(128);
    let mut last_answer = ActuatorFrame::default();
    let mut armed = false;
    let started = Instant::now();
    let mut next_heartbeat = Instant::now();
    let mut next_stats = Instant::now() + Duration::from_secs(5);
    let mut next_idle_poll = Instant::now();
    let mut last_frame: Option<Instant> = None;
    let mut sim_lost = false;
    let mut pace = Pace::new();
    let mut intervals = IntervalHistogram::new();
    let mut last_step: Option<Instant> = None;

    loop {
        if stop.load(Ordering::Relaxed) {
            info!("stopping (signal)");
            break;
        }
        let now = Instant::now();
        // The link clock (wall time since start): ground-station timeouts count it.
        let link_now = now.duration_since(started).as_secs_f64();
        vehicle.set_link_clock_s(link_now);
        // The GCS clock: the vehicle's (sim) clock, advanced by the wall clock while no
        // frame arrives (before the first frame: wall time since start).
        let gcs_now = match last_frame {
            Some(t) if now.duration_since(t) < Duration::from_millis(50) => vehicle.clock_s(),
            Some(t) => vehicle.clock_s() + now.duration_since(t).as_secs_f64(),
            None => now.duration_since(started).as_secs_f64(),
        };
        shell.handle_gcs(&mut vehicle, gcs_now, link_now).await;
        shell.persist_params(&mut vehicle);
        if now >= next_heartbeat {
            let hb = shell.encoder.encode_heartbeat(armed).to_vec();
            shell.socket.send(&hb).await;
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
        // Hand this pass's messages to the GCS thread before waiting; while the simulation
        // races ahead of real time (lockstep, nobody waits in wall time) a full queue is
        // waited for instead of dropping telemetry a ground station asked for.
        shell.gcs.flush(pace.flush_wait(vehicle.clock_s(), now));
        let deadline = next_heartbeat.min(now + Duration::from_millis(20));
        // Frames off the simulator's timeline (reordered, duplicated, absurd time) are
        // dropped unanswered and counted (`hil_sync`).
        let frame = shell.socket.recv_frame(deadline, spin).await;
        let accepted = frame.and_then(|f| match sync.on_frame(f.time_usec, f.reset) {
            FrameAction::Drop(_) => None,
            action => Some((f, action)),
        });
        shell.counters.sync = *sync.counters();
        if let Some((frame, action)) = accepted {
            if action == FrameAction::Start && shell.counters.sync.stepped > 0 {
                vehicle.restart();
            }
            if let FrameAction::Step { skipped } = action {
                vehicle.note_hil_frames_lost(skipped);
            }
            if action != FrameAction::Repeat {
                vehicle.set_link_clock_s(started.elapsed().as_secs_f64());
                let d = vehicle.on_sensor_frame(frame.time_usec as f64 * 1e-6, &frame);
                last_answer = ActuatorFrame {
                    time_usec: frame.time_usec,
                    rotor_command: d.rotor_command,
                    armed: d.armed,
                    lockstep: true,
                };
            }
            shell.counters.sync = *sync.counters();
            // The reply first: everything below waits for it.
            reply.clear();
            reply.extend_from_slice(shell.encoder.encode_actuator(&last_answer));
            shell.socket.send(&reply).await;
            let received = Instant::now();
            last_frame = Some(received);
            if action != FrameAction::Repeat {
                if let Some(prev) = last_step {
                    intervals.record(received.duration_since(prev));
                }
                last_step = Some(received);
                let unix = unix_us();
                if let Some(r) = shell.ulog.as_mut() {
                    r.on_tick(&vehicle, frame.time_usec, unix);
                }
                vehicle.set_unix_time_us(unix);
                let errors = shell.gcs.stats().decode_errors();
                vehicle.set_comm_errors(errors.min(u64::from(u32::MAX)) as u32);
                let now_s = vehicle.clock_s();
                let out = vehicle.poll_gcs(now_s);
                send_gcs(&mut shell.gcs, out, &mut shell.ulog, now_s);
                shell.gcs.set_armed(vehicle.commander().armed());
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
        while let Some(ack) = shell.socket.take_command_ack() {
            match shell
                .forwards
                .resolve(started.elapsed().as_secs_f64(), &ack)
            {
                Some((dest, msg)) => shell.gcs.send(dest, msg),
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
                vehicle.set_link_clock_s(wall.duration_since(started).as_secs_f64());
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
            vehicle.set_link_clock_s(wall.duration_since(started).as_secs_f64());
            let out = vehicle.poll_gcs_idle(t);
            send_gcs(&mut shell.gcs, out, &mut shell.ulog, t);
            shell.gcs.set_armed(vehicle.commander().armed());
        }
        if wall >= next_stats {
            next_stats = wall + Duration::from_secs(5);
            debug!("{}", stats_line(&shell, &vehicle));
        }
    }
    // Pending parameter changes are saved before we exit; their echoes go out.
    shell.persist_params(&mut vehicle);
    if shell.save_requested > shell.save_done {
        match shell
            .saver
            .wait_for(shell.save_requested, Duration::from_secs(10))
        {
            Some(done) => {
                let now_s = vehicle.clock_s();
                let out = vehicle.params_saved(
                    done.generation,
                    done.result.as_ref().map(|_| ()).map_err(String::as_str),
                );
                send_gcs(&mut shell.gcs, out, &mut shell.ulog, now_s);
            }
            None => warn!("the last parameter save did not finish within 10 s"),
        }
    }
    info!("{}", stats_line(&shell, &vehicle));
    info!("{}", intervals.summary());
    let Shell {
        gcs, saver, ulog, ..
    } = shell;
    if let Err(e) = gcs.shutdown() {
        warn!("{e}");
    }
    saver.finish();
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

fn stats_line(shell: &Shell, v: &Vehicle) -> String {
    let c = &shell.counters;
    let vc = v.counters();
    let s = shell.socket.counters();
    let g = shell.gcs.stats();
    let sc = g.signing_counters().unwrap_or_default();
    format!(
        "counters: frames_stepped={} repeats={} resets={} skipped={} stale={} implausible={} ticks={} faults={} datagrams_sent={} datagrams_received={} malformed={} foreign={} send_errors={} gcs_peers={} gcs_decode_errors={} gcs_tcp_dropped={} gcs_handled={} gcs_deferred={} gcs_out_dropped={} gcs_rate_limited={} gcs_peers_refused={} signing={} signed_in={} unsigned_in={} rejected_unsigned={} rejected_bad_signature={} rejected_replayed={} rejected_too_old={} signed_out={}",
        c.sync.stepped,
        c.sync.repeats,
        c.sync.resets,
        c.sync.skipped,
        c.sync.stale,
        c.sync.implausible,
        vc.ticks,
        vc.faults,
        s.sent,
        s.received,
        s.malformed,
        s.foreign,
        s.send_errors,
        g.peer_count(),
        g.decode_errors(),
        g.tcp_dropped(),
        c.gcs_handled,
        c.gcs_deferred,
        shell.gcs.dropped(),
        g.peer_counters().rate_limited,
        g.peer_counters().refused,
        u8::from(g.signing_enabled()),
        sc.accepted_signed,
        sc.accepted_unsigned,
        sc.rejected_unsigned,
        sc.rejected_bad_signature,
        sc.rejected_replayed,
        sc.rejected_too_old,
        sc.signed_out,
    )
}
