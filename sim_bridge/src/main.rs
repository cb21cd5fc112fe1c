//! # `sim_bridge`: the plant simulator serving an autopilot over MAVLink HIL (UDP, lockstep)
//!
//! `--protocol` picks the autopilot it serves: `ours` (default: our `autopilot`, the wire
//! protocol of `hil_wire`, described below), `px4` (PX4 SITL's `simulator_mavlink`, TCP
//! 4560) or `ardupilot` (ArduPilot SITL's JSON backend, UDP 9002); for the last two
//! `--frame x|plus|plus-rev` is the airframe the autopilot is configured for (the plant's
//! rotors are laid out to match) and `--payload-telemetry ADDR` streams the payload's swing
//! and tension to a ground station: [`sim_bridge::protocol`].
//!
//! Loads the plant configuration (`--config plant.toml`, else the built-in defaults = paper
//! Table 1) and a scenario's model, initial conditions and disturbances (`--scenario FILE`,
//! read by [`sim_bridge::scenario`]; its `[plant]` table is used unless `--config` is given),
//! owns the simulation clock and serves the autopilot on `--bind` (127.0.0.1:4560).
//! The sensors are the sensing profile `--sensing ideal|mocap|gps|rtk` (else the scenario's
//! `[scenario] sensing`, else `ideal`), overlaid by the configuration's `[sensors]` keys
//! ([`sim_bridge::sensors::profile`]).
//!
//! Per exchange (wire protocol: the `hil_wire` crate, pacing: [`sim_bridge::lockstep`]):
//! step the plant `--substeps` times (default 4 × 1 ms) with the last command received,
//! sample the sensors at the new time (state and IMU every exchange, as the in-process
//! runner does; swing at its own 100 Hz schedule), send ODOMETRY / DEBUG_VECT "SWING" /
//! HIL_SENSOR, and — in lockstep (`--speed 0`, default) — wait for the autopilot's
//! HIL_ACTUATOR_CONTROLS for that frame; with `--speed N > 0` the exchange is also paced at
//! N × real time (a late reply delays the run, as PX4's lockstep SITL), and with
//! `--no-lockstep` too the plant steps on the wall clock holding the last command. The
//! autopilot speaks first (HEARTBEAT).
//!
//! Never exits on a lost autopilot: it logs "autopilot not responding, waiting" and keeps
//! resending. Exits on Ctrl-C or after `--duration` simulated seconds, logging one
//! `counters: key=value …` line (lockstep and socket counters, simulated and wall time, real-
//! time factor). `--trace FILE` writes the true state at every exchange as CSV (what the
//! end-to-end tests check). `RUST_LOG` selects the log level (default `info`; the counters
//! every 5 s at `debug`).
//!
//! Speed: the exchange loop is plain blocking `std::net` I/O (one `sendto` and one
//! `recvfrom` per exchange, [`sim_bridge::link::socket`]), nothing allocated per exchange,
//! nothing logged per exchange. `--cpu` (default `auto`) pins the process to one CPU
//! (`hil_wire::affinity`): in lockstep `auto` puts it on the same CPU as the
//! autopilot (both pick it from the HIL port), since a hand-over between two CPUs costs far
//! more than the exchange in this VM; `--cpu none` leaves placement to the scheduler. With
//! `--speed N > 0`, `auto` does not pin. Ctrl-C is caught by a tokio signal listener on a
//! thread of its own, which sets a flag the loop checks between exchanges.

use clap::{Parser, ValueEnum};
use hil_wire::affinity::{self, CpuChoice};
use hil_wire::constants::{AUTOPILOT_COMPONENT_ID, AUTOPILOT_SYSTEM_ID};
use hil_wire::{AutopilotMessage, CommandAck, SensorEncoder};
use sim_bridge::command as sim_command;
use sim_bridge::link::frame::sensor_frame;
use sim_bridge::link::socket::SimSocket;
use sim_bridge::link::truth_udp::TruthStream;
use sim_bridge::lockstep::{Action, LinkState, Lockstep, LockstepConfig, Pacing, ReplyOutcome};
use sim_bridge::params::PlantConfig;
use sim_bridge::plant::{InitialConditions, ModelKind, Plant};
use sim_bridge::protocol::airframe::{self, Frame, MotorMap};
use sim_bridge::protocol::ardupilot_shell::{self, ArduPilotRun};
use sim_bridge::protocol::px4_session::Px4SessionConfig;
use sim_bridge::protocol::px4_shell::{self, Px4Run};
use sim_bridge::protocol::telemetry_link::TelemetryTarget;
use sim_bridge::protocol::trace::{write_trace_row, TRACE_HEADER};
use sim_bridge::protocol::Protocol;
use sim_bridge::sensors::SensingProfile;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracing::{debug, error, info, warn};

/// Which equations of motion to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ModelArg {
    /// The 8-DOF model.
    Full,
    /// The x–z plane model.
    Longitudinal,
}

/// Plant simulator for a quadcopter with a slung payload, serving MAVLink HIL over UDP.
#[derive(Debug, Parser)]
#[command(name = "sim_bridge", version, about)]
struct Cli {
    /// Plant configuration (TOML, schema of `PlantConfig`). Default: built-in defaults, or
    /// the scenario's `[plant]` table when `--scenario` is given.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Scenario file (TOML): `[scenario]` model, `[initial]` conditions, `[plant]` overrides.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Model override.
    #[arg(long, value_enum)]
    model: Option<ModelArg>,
    /// Sensing profile (default: the scenario's `[scenario] sensing`, else `ideal`).
    #[arg(long, value_enum, value_name = "PROFILE")]
    sensing: Option<SensingProfile>,
    /// Speed: 0 = lockstep as fast as possible; N > 0 = lockstep paced at N × real time (a
    /// late reply delays the run, as PX4's lockstep SITL; see `--no-lockstep`).
    #[arg(long, default_value_t = 0.0)]
    speed: f64,
    /// With `--speed N > 0`: real-time hardware-in-the-loop pacing instead of lockstep — the
    /// plant steps on the wall clock whatever the autopilot does, holding the last command
    /// when a reply is late or lost (for frame-loss and latency tests).
    #[arg(long)]
    no_lockstep: bool,
    /// The simulator interface to serve: our autopilot, PX4 SITL or ArduPilot SITL.
    #[arg(long, value_enum, default_value_t = Protocol::Ours)]
    protocol: Protocol,
    /// PX4 / ArduPilot: the airframe the autopilot is configured for (motor order); the
    /// plant's rotors are laid out to match.
    /// (Default `x`.)
    #[arg(long, value_enum)]
    frame: Option<Frame>,
    /// Address to serve on: UDP 127.0.0.1:4560 (ours), TCP 127.0.0.1:4560 (px4), UDP
    /// 127.0.0.1:9002 (ardupilot).
    #[arg(long)]
    bind: Option<SocketAddr>,
    /// PX4 / ArduPilot: stream the payload's swing and tension as MAVLink (DEBUG_VECT,
    /// NAMED_VALUE_FLOAT) to this UDP address (a ground station's port).
    #[arg(long, value_name = "ADDR")]
    payload_telemetry: Option<SocketAddr>,
    /// Rate of `--payload-telemetry`, Hz of simulated time.
    #[arg(long, value_name = "HZ", default_value_t = sim_bridge::protocol::payload_telemetry::DEFAULT_RATE_HZ)]
    payload_telemetry_rate: f64,
    /// MAVLink system id of `--payload-telemetry` (component 51); not the vehicle's.
    #[arg(long, value_name = "ID", default_value_t = hil_wire::telemetry::TELEMETRY_SYSTEM_ID)]
    payload_telemetry_sysid: u8,
    /// Physics steps per exchange (exchange rate = physics rate / substeps).
    #[arg(long, default_value_t = 4)]
    substeps: u32,
    /// Stop after this many simulated seconds (default: run until Ctrl-C).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Seed of every noise stream (overrides the configuration's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Initial altitude z, m (overrides the scenario's `[initial] position_m[2]`; with
    /// `--protocol px4|ardupilot` and no scenario the vehicle starts landed unless given).
    #[arg(long, value_name = "M")]
    altitude: Option<f64>,
    /// Initial swing angles θ_l φ_l, degrees (overrides the scenario's `swing_deg`).
    #[arg(long, num_args = 2, value_names = ["THETA_L", "PHI_L"], allow_negative_numbers = true)]
    initial_swing_deg: Option<Vec<f64>>,
    /// Start landed, the payload resting on the ground.
    #[arg(long)]
    on_ground: bool,
    /// Busy-poll for a reply this long before sleeping, µs (lockstep only; 0 = never spin).
    #[arg(long, default_value_t = 0)]
    spin_us: u64,
    /// Lockstep: resend a frame after this long without its reply, ms.
    #[arg(long, default_value_t = 20)]
    reply_timeout_ms: u64,
    /// Write the true state at every exchange to this CSV file (see `TRACE_HEADER`).
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    /// Send the true state as JSON datagrams to this UDP address, for a live viewer
    /// (`mission sitl --view`; see `sim_bridge::link::truth_udp`). Never blocks.
    #[arg(long, value_name = "ADDR")]
    truth_udp: Option<SocketAddr>,
    /// Rate of the truth stream, Hz of simulated time (rounded to whole exchanges).
    #[arg(long, value_name = "HZ", default_value_t = 50.0)]
    truth_rate: f64,
    /// Pin to a CPU: `auto` = in lockstep (`--speed 0`) the CPU the autopilot picks too
    /// (chosen from the HIL port), not pinned otherwise; `none` = never; N = CPU N.
    #[arg(long, value_name = "auto|none|N", default_value_t = CpuChoice::Auto)]
    cpu: CpuChoice,
}

/// Everything the run needs, resolved from the command line.
struct Setup {
    config: PlantConfig,
    model: ModelKind,
    initial: InitialConditions,
    period_us: u64,
    sensing: SensingProfile,
    /// PX4 / ArduPilot: the airframe.
    frame: Frame,
    /// PX4 / ArduPilot: `--payload-telemetry`.
    telemetry: Option<TelemetryTarget>,
}

/// The sensing profile PX4 flies on when neither `--sensing` nor the scenario names one: a
/// GNSS receiver, barometer and magnetometer, as PX4's EKF2 expects.
const PX4_DEFAULT_SENSING: SensingProfile = SensingProfile::Gps;
/// ArduPilot's physics rate used to validate the configuration at start (ArduCopter's
/// default SIM_RATE_HZ); each session then picks its own.
const ARDUPILOT_CHECK_RATE_HZ: u16 = 1200;

fn resolve(cli: &Cli) -> Result<Setup, String> {
    let setup = match &cli.scenario {
        Some(path) => {
            Some(sim_bridge::scenario::load_plant_setup(path).map_err(|e| e.to_string())?)
        }
        None => None,
    };
    // --sensing, else the scenario's `[scenario] sensing`, else ideal (PX4: gps).
    let default_sensing = match cli.protocol {
        Protocol::Px4 => PX4_DEFAULT_SENSING,
        Protocol::Ours | Protocol::Ardupilot => SensingProfile::default(),
    };
    let sensing = cli
        .sensing
        .or(setup.as_ref().and_then(|s| s.sensing))
        .unwrap_or(default_sensing);
    let mut config = match (&cli.config, &setup) {
        (Some(path), _) => {
            PlantConfig::load_with_sensing(path, sensing).map_err(|e| e.to_string())?
        }
        (None, Some(s)) => s.config_for(sensing, s.noise).map_err(|e| e.to_string())?,
        (None, None) => PlantConfig::from_toml_str_with_sensing("", "<defaults>", sensing)
            .map_err(|e| e.to_string())?,
    };
    let (mut model, mut initial) = match &setup {
        Some(s) => (s.model, s.initial),
        // PX4 and ArduPilot boot disarmed and take off themselves: without a scenario the
        // vehicle starts landed at home, the payload on the ground (the `ground` scenario),
        // unless --altitude asks for an airborne start.
        None if cli.protocol != Protocol::Ours && cli.altitude.is_none() => (
            ModelKind::Full,
            InitialConditions {
                on_ground: true,
                position_m: [0.0; 3],
                ..InitialConditions::default()
            },
        ),
        None => (ModelKind::Full, InitialConditions::default()),
    };
    if let Some(m) = cli.model {
        model = match m {
            ModelArg::Full => ModelKind::Full,
            ModelArg::Longitudinal => ModelKind::Longitudinal,
        };
    }
    if let Some(seed) = cli.seed {
        config.seed = seed;
    }
    if let Some(z) = cli.altitude {
        initial.position_m[2] = z;
    }
    if let Some(sw) = &cli.initial_swing_deg {
        initial.swing_rad = [sw[0].to_radians(), sw[1].to_radians()];
    }
    if cli.on_ground {
        initial.on_ground = true;
        initial.position_m[2] = 0.0;
    }
    let frame = match (cli.protocol, cli.frame) {
        (Protocol::Ours, Some(f)) => {
            return Err(format!(
                "--frame {f} applies to --protocol px4|ardupilot (the in-house autopilot mixes for the paper's \"+\")"
            ))
        }
        (_, f) => f.unwrap_or_default(),
    };
    match cli.protocol {
        Protocol::Ours => {
            if !config.rotor.is_paper_layout() {
                return Err(format!(
                    "[rotor] layout = {:?}, rotor1_spin = {:?}: the in-house autopilot mixes for the paper's layout (\"plus\", \"ccw\") only; use --protocol px4|ardupilot --frame for other airframes",
                    config.rotor.layout, config.rotor.rotor1_spin
                ));
            }
            if cli.payload_telemetry.is_some() {
                return Err("--payload-telemetry applies to --protocol px4|ardupilot (our autopilot streams the slung-load telemetry itself)".into());
            }
        }
        Protocol::Px4 | Protocol::Ardupilot => {
            // The plant becomes the autopilot's airframe (protocol::airframe).
            config.rotor = airframe::plant_rotor_params(frame, &config.rotor);
        }
    }
    let telemetry = cli.payload_telemetry.map(|addr| TelemetryTarget {
        addr,
        rate_hz: cli.payload_telemetry_rate,
        system_id: cli.payload_telemetry_sysid,
    });
    if telemetry.is_some()
        && !(cli.payload_telemetry_rate.is_finite() && cli.payload_telemetry_rate > 0.0)
    {
        return Err(format!(
            "--payload-telemetry-rate must be > 0, got {}",
            cli.payload_telemetry_rate
        ));
    }
    if cli.substeps == 0 {
        return Err("--substeps must be at least 1".into());
    }
    if !(cli.speed.is_finite() && cli.speed >= 0.0) {
        return Err(format!("--speed must be ≥ 0, got {}", cli.speed));
    }
    if let Some(d) = cli.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(format!("--duration must be > 0, got {d}"));
        }
    }
    let exchange_period_s = f64::from(cli.substeps) * config.physics_dt_s();
    let period_us = (exchange_period_s * 1e6).round() as u64;
    if period_us == 0 || ((period_us as f64) * 1e-6 - exchange_period_s).abs() > 1e-9 {
        return Err(format!(
            "exchange period {exchange_period_s} s is not a whole number of µs"
        ));
    }
    if cli.protocol == Protocol::Ardupilot {
        // ArduPilot simulates its own sensors from the state; the physics rate follows its
        // frame rate per session. Validate with its default frame rate now.
        if cli.sensing.is_some() {
            warn!("--sensing is not used with --protocol ardupilot: ArduPilot's SITL simulates its own sensors (SIM_* parameters)");
        }
        if cli.speed != 0.0 {
            warn!("--speed is not used with --protocol ardupilot: ArduPilot sets the pace (SIM_SPEEDUP)");
        }
        let rate = sim_bridge::protocol::ardupilot_session::physics_rate_for(
            ARDUPILOT_CHECK_RATE_HZ,
            config.physics_rate_hz,
        )
        .unwrap_or(config.physics_rate_hz);
        ardupilot_shell::session_config(&config, rate)?;
        return Ok(Setup {
            config,
            model,
            initial,
            period_us,
            sensing,
            frame,
            telemetry,
        });
    }
    // As the in-process runner: the state and the IMU (when the profile has them) are
    // measured every exchange (HIL_SENSOR carries one IMU sample per exchange).
    let exchange_hz = 1.0 / exchange_period_s;
    if config.sensors.state.rate_hz > 0.0 {
        config.sensors.state.rate_hz = exchange_hz;
    }
    if config.sensors.imu.rate_hz > 0.0 {
        config.sensors.imu.rate_hz = exchange_hz;
    }
    config.validate().map_err(|e| e.to_string())?;
    if cli.protocol == Protocol::Px4 {
        let s = &config.sensors;
        if s.baro.rate_hz == 0.0 || s.mag.rate_hz == 0.0 || s.gps.rate_hz == 0.0 {
            warn!("sensing {sensing} has no barometer, magnetometer or GPS: PX4's EKF2 needs them (the gps or rtk profile), or an external-vision setup for mocap (EKF2_EV_CTRL)");
        }
        if period_us != 4000 {
            warn!("exchange period {period_us} µs: PX4 SITL expects HIL_SENSOR at 250 Hz (4000 µs, IMU_INTEG_RATE 250); it answers one HIL_ACTUATOR_CONTROLS per gyro update");
        }
    }
    Ok(Setup {
        config,
        model,
        initial,
        period_us,
        sensing,
        frame,
        telemetry,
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
    let setup = match resolve(&cli) {
        Ok(s) => s,
        Err(e) => {
            error!("{e}");
            return ExitCode::from(2);
        }
    };
    let bind = cli.bind.unwrap_or(cli.protocol.default_bind());
    match cli.protocol {
        Protocol::Ours => {}
        Protocol::Px4 => return serve_px4(&cli, setup, bind),
        Protocol::Ardupilot => return serve_ardupilot(&cli, setup, bind),
    }
    let socket = match SimSocket::bind(bind) {
        Ok(s) => s,
        Err(e) => {
            error!("cannot bind {bind}: {e}");
            return ExitCode::FAILURE;
        }
    };
    // Pin before any other thread starts (they inherit the affinity).
    let port = socket.local_addr().map_or(bind.port(), |a| a.port());
    let choice = match cli.cpu {
        CpuChoice::Auto if cli.speed > 0.0 => CpuChoice::None,
        c => c,
    };
    match affinity::pin(choice, port) {
        Ok(Some(cpu)) => info!("pinned to CPU {cpu} (--cpu {})", cli.cpu),
        Ok(None) => {}
        Err(e) => {
            error!("--cpu {}: {e}", cli.cpu);
            return ExitCode::from(2);
        }
    }
    let stop = match watch_ctrl_c() {
        Ok(s) => s,
        Err(e) => {
            error!("cannot watch for Ctrl-C: {e}");
            return ExitCode::FAILURE;
        }
    };
    match run(cli, setup, socket, &stop) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            error!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// `--cpu` for PX4 / ArduPilot: `auto` pins nothing (it co-locates with our autopilot by
/// the HIL port); a CPU number is honoured.
fn pin_for_peer(cli: &Cli, port: u16) -> Result<(), ExitCode> {
    let choice = match cli.cpu {
        CpuChoice::Auto => CpuChoice::None,
        c => c,
    };
    match affinity::pin(choice, port) {
        Ok(Some(cpu)) => info!("pinned to CPU {cpu} (--cpu {})", cli.cpu),
        Ok(None) => {}
        Err(e) => {
            error!("--cpu {}: {e}", cli.cpu);
            return Err(ExitCode::from(2));
        }
    }
    Ok(())
}

/// `--protocol px4`: PX4 SITL connects over TCP ([`sim_bridge::protocol::px4_shell`]).
fn serve_px4(cli: &Cli, setup: Setup, bind: SocketAddr) -> ExitCode {
    let listener = match std::net::TcpListener::bind(bind) {
        Ok(l) => l,
        Err(e) => {
            error!("cannot listen on tcp {bind}: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(code) = pin_for_peer(cli, bind.port()) {
        return code;
    }
    let stop = match watch_ctrl_c() {
        Ok(s) => s,
        Err(e) => {
            error!("cannot watch for Ctrl-C: {e}");
            return ExitCode::FAILURE;
        }
    };
    let max_speed = (cli.speed > 0.0).then_some(cli.speed);
    info!(
        "sim_bridge for PX4: {:?} model, {} Hz physics, {} substeps, frames of {} µs, sensing {}, airframe {} ({}), {}",
        setup.model,
        setup.config.physics_rate_hz,
        cli.substeps,
        setup.period_us,
        setup.sensing,
        setup.frame,
        rotor_summary(&setup.config),
        match max_speed {
            None => "lockstep as fast as PX4 answers (--speed 0)".to_string(),
            Some(s) => format!("lockstep, at most {s} × real time"),
        }
    );
    let run = Px4Run {
        config: setup.config,
        model: setup.model,
        initial: setup.initial,
        substeps: cli.substeps,
        session: Px4SessionConfig {
            exchange_period_us: setup.period_us,
            boot_speed: max_speed.unwrap_or(1.0),
            max_speed,
            lost_after_us: 1_000_000,
            motor_map: MotorMap::of(setup.frame),
        },
        duration_s: cli.duration,
        trace: cli.trace.clone(),
        telemetry: setup.telemetry,
    };
    match px4_shell::serve(&run, &listener, &stop) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            error!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// `--protocol ardupilot`: ArduPilot's JSON backend sends servo packets over UDP
/// ([`sim_bridge::protocol::ardupilot_shell`]).
fn serve_ardupilot(cli: &Cli, setup: Setup, bind: SocketAddr) -> ExitCode {
    let socket = match std::net::UdpSocket::bind(bind) {
        Ok(s) => s,
        Err(e) => {
            error!("cannot bind udp {bind}: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(code) = pin_for_peer(cli, bind.port()) {
        return code;
    }
    let stop = match watch_ctrl_c() {
        Ok(s) => s,
        Err(e) => {
            error!("cannot watch for Ctrl-C: {e}");
            return ExitCode::FAILURE;
        }
    };
    info!(
        "sim_bridge for ArduPilot (JSON): {:?} model, physics at a multiple of ArduPilot's frame rate ≥ {} Hz, airframe {} (FRAME_TYPE {}, {}), lockstep on ArduPilot's frame count",
        setup.model,
        setup.config.physics_rate_hz,
        setup.frame,
        setup.frame.ardupilot_frame_type(),
        rotor_summary(&setup.config),
    );
    let run = ArduPilotRun {
        config: setup.config,
        model: setup.model,
        initial: setup.initial,
        motor_map: MotorMap::of(setup.frame),
        duration_s: cli.duration,
        trace: cli.trace.clone(),
        telemetry: setup.telemetry,
    };
    match ardupilot_shell::serve(&run, &socket, &stop) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            error!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// "rotors x/ccw, hover command 0.417" for the start-up log.
fn rotor_summary(config: &PlantConfig) -> String {
    format!(
        "rotors {:?}, rotor 1 {:?}, hover command {:.3}",
        config.rotor.layout,
        config.rotor.rotor1_spin,
        airframe::hover_command(config)
    )
}

/// Install the SIGINT listener now (so a Ctrl-C from here on is never fatal) and serve it
/// on a thread of its own with a one-thread tokio runtime; the flag it sets is checked by
/// the exchange loop, which never touches the runtime.
fn watch_ctrl_c() -> std::io::Result<Arc<AtomicBool>> {
    use tokio::signal::unix::{signal, SignalKind};
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let mut sigint = {
        let _guard = runtime.enter();
        signal(SignalKind::interrupt())?
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    std::thread::Builder::new()
        .name("ctrl-c".into())
        .spawn(move || {
            runtime.block_on(async {
                if sigint.recv().await.is_some() {
                    flag.store(true, Ordering::Relaxed);
                }
            });
        })?;
    Ok(stop)
}

fn run(cli: Cli, setup: Setup, mut socket: SimSocket, stop: &AtomicBool) -> Result<(), String> {
    let Setup {
        config,
        model,
        initial,
        period_us,
        sensing,
        ..
    } = setup;
    let mut plant = Plant::new(&config, model, &initial).map_err(|e| e.to_string())?;
    let mut sensors = config.sensor_suite();
    let pacing = if cli.speed > 0.0 && cli.no_lockstep {
        Pacing::RealTime { speed: cli.speed }
    } else if cli.speed > 0.0 {
        Pacing::PacedLockstep { speed: cli.speed }
    } else {
        Pacing::Lockstep
    };
    let mut lockstep = Lockstep::new(LockstepConfig {
        exchange_period_us: period_us,
        pacing,
        reply_timeout_us: cli.reply_timeout_ms.max(1) * 1000,
        ..LockstepConfig::default()
    });
    let spin = match pacing {
        Pacing::Lockstep => Duration::from_micros(cli.spin_us),
        Pacing::RealTime { .. } | Pacing::PacedLockstep { .. } => Duration::ZERO,
    };
    let local = socket.local_addr().map_err(|e| e.to_string())?;
    info!(
        "sim_bridge serving on udp://{local}: {model:?} model, {} Hz physics, {} substeps, exchange {} µs, sensing {sensing}, {}",
        config.physics_rate_hz,
        cli.substeps,
        period_us,
        match pacing {
            Pacing::Lockstep => "lockstep (--speed 0)".to_string(),
            Pacing::RealTime { speed } => format!("real time × {speed} (no lockstep)"),
            Pacing::PacedLockstep { speed } => format!("real time × {speed}"),
        }
    );
    info!("waiting for the autopilot's HEARTBEAT");

    let end_frame = cli
        .duration
        .map(|d| (d * 1e6 / period_us as f64).round() as u64);
    let mut trace = match &cli.trace {
        Some(path) => {
            let f = std::fs::File::create(path)
                .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "{TRACE_HEADER}").map_err(|e| e.to_string())?;
            Some(w)
        }
        None => None,
    };
    let mut truth_stream = match cli.truth_udp {
        Some(to) => {
            if !(cli.truth_rate.is_finite() && cli.truth_rate > 0.0) {
                return Err(format!(
                    "--truth-rate must be > 0 Hz, got {}",
                    cli.truth_rate
                ));
            }
            let every = (1e6 / (cli.truth_rate * period_us as f64)).round().max(1.0) as u64;
            let s = TruthStream::new(to, every).map_err(|e| format!("--truth-udp {to}: {e}"))?;
            info!(
                "truth stream to udp://{to} every {every} exchanges ({:.1} Hz simulated)",
                1e6 / (every * period_us) as f64
            );
            Some(s)
        }
        None => None,
    };
    let mut encoder = SensorEncoder::default();
    // COMMAND_ACKs to send after a receive (forwarded ground-station commands).
    let mut acks: Vec<CommandAck> = Vec::with_capacity(4);
    let mut datagram: Vec<u8> = Vec::with_capacity(512);
    let mut command = [0.0f64; 4];
    let mut autopilot_armed = false;
    let mut reported_state = LinkState::WaitingForAutopilot;
    let mut plant_fault_reported = false;
    let origin = Instant::now();
    let now_us = |origin: Instant| origin.elapsed().as_micros() as u64;
    let mut first_frame_wall: Option<Instant> = None;
    let mut next_stats = Instant::now() + Duration::from_secs(5);
    let mut claims_reported = 0u64;
    let mut next_claim_report = Instant::now();

    loop {
        if stop.load(Ordering::Relaxed) {
            info!("Ctrl-C: stopping");
            break;
        }
        if let (Some(end), Some(cur)) = (end_frame, lockstep.current_frame()) {
            if cur >= end && lockstep.current_frame_answered() {
                info!("duration reached: t = {:.3} s", plant.time_s());
                break;
            }
        }
        let now = now_us(origin);
        match lockstep.poll(now) {
            Action::SendFrame {
                frame,
                time_usec,
                advance,
            } => {
                if end_frame.is_some_and(|end| frame > end) {
                    info!("duration reached: t = {:.3} s", plant.time_s());
                    break;
                }
                if advance {
                    let cmd = if autopilot_armed { command } else { [0.0; 4] };
                    for _ in 0..cli.substeps {
                        plant.step(&cmd);
                    }
                }
                if let Some(fault) = plant.fault() {
                    if !plant_fault_reported {
                        error!("plant stopped: {fault} (frames continue, state frozen)");
                        plant_fault_reported = true;
                    }
                }
                if let Some(w) = trace.as_mut() {
                    let cmd = if autopilot_armed { command } else { [0.0; 4] };
                    if let Err(e) = write_trace_row(w, plant.truth(), &cmd, autopilot_armed) {
                        error!("trace: {e}; tracing stops");
                        trace = None;
                    }
                }
                if let Some(ts) = truth_stream.as_mut() {
                    let cmd = if autopilot_armed { command } else { [0.0; 4] };
                    ts.on_exchange(plant.truth(), &cmd, autopilot_armed);
                }
                let readings = sensors.sample(plant.truth());
                let frame_data = sensor_frame(time_usec, frame == 0, &readings);
                datagram.clear();
                datagram.extend_from_slice(encoder.encode(&frame_data));
                socket.send(&datagram);
                if frame == 0 {
                    first_frame_wall = Some(Instant::now());
                }
            }
            Action::Resend { .. } => {
                socket.send(&datagram);
            }
            Action::Wait { until_us } => {
                let deadline = origin + Duration::from_micros(until_us);
                let deadline = deadline.min(Instant::now() + Duration::from_millis(100));
                let mut heard = false;
                let precise = pacing.speed().is_some();
                socket.recv_until(deadline, spin, precise, &mut |msg, _src| match msg {
                    AutopilotMessage::Actuator { frame: a, .. } => {
                        heard = true;
                        match lockstep.on_reply(a.time_usec, now_us(origin)) {
                            ReplyOutcome::Accepted | ReplyOutcome::AcceptedLate => {
                                command = a.rotor_command;
                                autopilot_armed = a.armed;
                            }
                            ReplyOutcome::Duplicate | ReplyOutcome::Unexpected => {}
                        }
                    }
                    AutopilotMessage::Heartbeat { .. } => heard = true,
                    AutopilotMessage::Command { command: c, .. } => {
                        heard = true;
                        // Applied now, before the next physics step (sim_bridge::command).
                        let from = (AUTOPILOT_SYSTEM_ID, AUTOPILOT_COMPONENT_ID);
                        if let Some(ack) = sim_command::reply(&mut plant, &c, from) {
                            info!(
                                "command {} {:?} at t = {:.3} s: result {}",
                                c.command,
                                &c.params[..2],
                                plant.time_s(),
                                ack.result
                            );
                            acks.push(ack);
                        }
                    }
                });
                if heard {
                    lockstep.on_autopilot_heard(now_us(origin));
                }
                for ack in acks.drain(..) {
                    socket.send(encoder.encode_command_ack(&ack));
                }
            }
        }
        let state = lockstep.state();
        if state != reported_state {
            match state {
                LinkState::Running => {
                    if let Some(peer) = socket.peer() {
                        info!("autopilot at udp://{peer}: running");
                    }
                }
                LinkState::AutopilotLost => warn!(
                    "autopilot not responding, waiting (resending frame {} every 0.5 s)",
                    lockstep.current_frame().unwrap_or(0)
                ),
                LinkState::WaitingForAutopilot => {}
            }
            reported_state = state;
        }
        let wall = Instant::now();
        // Another process claiming to be the autopilot: refused (link::socket), reported
        // at most once per 5 s.
        let refused = socket.counters().claims_refused;
        if refused > claims_reported && wall >= next_claim_report {
            warn!(
                "refused {} HEARTBEAT(s) claiming to be the autopilot from udp://{}: the link stays with udp://{}",
                refused - claims_reported,
                socket.last_refused().map_or("?".to_string(), |a| a.to_string()),
                socket.peer().map_or("?".to_string(), |a| a.to_string()),
            );
            claims_reported = refused;
            next_claim_report = wall + Duration::from_secs(5);
        }
        if wall >= next_stats {
            next_stats = wall + Duration::from_secs(5);
            debug!(
                "{}",
                stats_line(&lockstep, &socket, &plant, first_frame_wall)
            );
        }
    }
    info!(
        "{}",
        stats_line(&lockstep, &socket, &plant, first_frame_wall)
    );
    if let Some(ts) = &truth_stream {
        let c = ts.counters();
        info!("truth stream: sent={} failed={}", c.sent, c.failed);
    }
    if let Some(mut w) = trace {
        w.flush().map_err(|e| format!("trace: {e}"))?;
    }
    Ok(())
}

fn stats_line(
    lockstep: &Lockstep,
    socket: &SimSocket,
    plant: &Plant,
    first_frame_wall: Option<Instant>,
) -> String {
    let c = lockstep.counters();
    let s = socket.counters();
    let sim_s = plant.time_s();
    let wall_s = first_frame_wall.map_or(0.0, |t| t.elapsed().as_secs_f64());
    let rtf = if wall_s > 0.0 { sim_s / wall_s } else { 0.0 };
    format!(
        "counters: frames_sent={} resent={} accepted={} late_applied={} duplicates={} unexpected={} missed={} lost_events={} overruns={} datagrams_sent={} datagrams_received={} malformed={} foreign={} claims_refused={} seq_gaps={} send_errors={} sim_time_s={sim_s:.3} wall_s={wall_s:.3} real_time_factor={rtf:.1}",
        c.frames_sent,
        c.resent,
        c.accepted,
        c.late_applied,
        c.duplicates,
        c.unexpected,
        c.missed,
        c.lost_events,
        c.overruns,
        s.sent,
        s.received,
        s.malformed,
        s.foreign,
        s.claims_refused,
        s.seq_gaps,
        s.send_errors,
    )
}
