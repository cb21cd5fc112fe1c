//! # `sim_bridge`: the plant simulator serving an autopilot over MAVLink HIL (UDP, lockstep)
//!
//! Loads the plant configuration (`--config plant.toml`, else the built-in defaults = paper
//! Table 1) and a scenario's model, initial conditions and disturbances (`--scenario FILE`,
//! read by [`sim_bridge::scenario`]; its `[plant]` table is used unless `--config` is given),
//! owns the simulation clock and serves the autopilot on `--bind` (127.0.0.1:4560).
//!
//! Per exchange (wire protocol: the `hil_wire` crate, pacing: [`sim_bridge::lockstep`]):
//! step the plant `--substeps` times (default 4 × 1 ms) with the last command received,
//! sample the sensors at the new time (state and IMU every exchange, as the in-process
//! runner does; swing at its own 100 Hz schedule), send ODOMETRY / DEBUG_VECT "SWING" /
//! HIL_SENSOR, and — in lockstep (`--speed 0`, default) — wait for the autopilot's
//! HIL_ACTUATOR_CONTROLS for that frame; with `--speed N > 0` the exchange is paced at N ×
//! real time and the last command is held. The autopilot speaks first (HEARTBEAT).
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
    /// Speed: 0 = lockstep as fast as possible; N > 0 = paced at N × real time.
    #[arg(long, default_value_t = 0.0)]
    speed: f64,
    /// UDP address to serve the autopilot on.
    #[arg(long, default_value = "127.0.0.1:4560")]
    bind: SocketAddr,
    /// Physics steps per exchange (exchange rate = physics rate / substeps).
    #[arg(long, default_value_t = 4)]
    substeps: u32,
    /// Stop after this many simulated seconds (default: run until Ctrl-C).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Seed of every noise stream (overrides the configuration's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Initial altitude z, m (overrides the scenario's `[initial] position_m[2]`).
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

/// Columns of `--trace`: the plant's truth when frame k is sampled (paper frames, SI,
/// radians), and the command the autopilot sent for the interval that ended there.
const TRACE_HEADER: &str = "time_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,roll_rad,pitch_rad,yaw_rad,theta_l_rad,phi_l_rad,taut,tension_n,cmd1,cmd2,cmd3,cmd4,armed";

fn write_trace_row(
    w: &mut impl Write,
    truth: &sim_bridge::truth::Truth,
    cmd: &[f64; 4],
    armed: bool,
) -> std::io::Result<()> {
    let v = &truth.vehicle;
    let p = &truth.payload;
    writeln!(
        w,
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        truth.time_s,
        v.position_m[0],
        v.position_m[1],
        v.position_m[2],
        v.velocity_m_s[0],
        v.velocity_m_s[1],
        v.velocity_m_s[2],
        v.euler_rad[0],
        v.euler_rad[1],
        v.euler_rad[2],
        p.swing_rad[0],
        p.swing_rad[1],
        u8::from(truth.cable.taut),
        truth.cable.tension_n,
        cmd[0],
        cmd[1],
        cmd[2],
        cmd[3],
        u8::from(armed),
    )
}

/// Everything the run needs, resolved from the command line.
struct Setup {
    config: PlantConfig,
    model: ModelKind,
    initial: InitialConditions,
    period_us: u64,
}

fn resolve(cli: &Cli) -> Result<Setup, String> {
    let (mut config, mut model, mut initial) = match &cli.scenario {
        Some(path) => {
            let s = sim_bridge::scenario::load_plant_setup(path).map_err(|e| e.to_string())?;
            (s.config, s.model, s.initial)
        }
        None => (
            PlantConfig::default(),
            ModelKind::Full,
            InitialConditions::default(),
        ),
    };
    if let Some(path) = &cli.config {
        config = PlantConfig::load(path).map_err(|e| e.to_string())?;
    }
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
    // As the in-process runner: the state and the IMU are measured every exchange.
    let exchange_hz = 1.0 / exchange_period_s;
    config.sensors.state.rate_hz = exchange_hz;
    config.sensors.imu.rate_hz = exchange_hz;
    config.validate().map_err(|e| e.to_string())?;
    Ok(Setup {
        config,
        model,
        initial,
        period_us,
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
    let socket = match SimSocket::bind(cli.bind) {
        Ok(s) => s,
        Err(e) => {
            error!("cannot bind {}: {e}", cli.bind);
            return ExitCode::FAILURE;
        }
    };
    // Pin before any other thread starts (they inherit the affinity).
    let port = socket.local_addr().map_or(cli.bind.port(), |a| a.port());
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
    } = setup;
    let mut plant = Plant::new(&config, model, &initial).map_err(|e| e.to_string())?;
    let mut sensors = config.sensor_suite();
    let pacing = if cli.speed > 0.0 {
        Pacing::RealTime { speed: cli.speed }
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
        Pacing::RealTime { .. } => Duration::ZERO,
    };
    let local = socket.local_addr().map_err(|e| e.to_string())?;
    info!(
        "sim_bridge serving on udp://{local}: {model:?} model, {} Hz physics, {} substeps, exchange {} µs, {}",
        config.physics_rate_hz,
        cli.substeps,
        period_us,
        match pacing {
            Pacing::Lockstep => "lockstep (--speed 0)".to_string(),
            Pacing::RealTime { speed } => format!("real time × {speed}"),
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
                let precise = matches!(pacing, Pacing::RealTime { .. });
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
        "counters: frames_sent={} resent={} accepted={} late_applied={} duplicates={} unexpected={} missed={} lost_events={} overruns={} datagrams_sent={} datagrams_received={} malformed={} foreign={} seq_gaps={} send_errors={} sim_time_s={sim_s:.3} wall_s={wall_s:.3} real_time_factor={rtf:.1}",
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
        s.seq_gaps,
        s.send_errors,
    )
}
