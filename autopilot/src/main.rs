//! # `autopilot`: the flight stack, flying a simulated vehicle over MAVLink HIL (UDP)
//!
//! Connects to the simulator (`--sim 127.0.0.1:4560`) from `--hil-bind` (default an
//! ephemeral port on 127.0.0.1): sends HEARTBEAT (10 Hz while no simulator answers, then
//! 1 Hz) so the simulator learns where we are, then answers every sensor frame with exactly one HIL_ACTUATOR_CONTROLS, ticking the
//! control core once per new frame on the simulator's clock ([`autopilot::link::hil_session`];
//! wire protocol: `sim_bridge::link`). A repeated frame is answered again without ticking;
//! time going backwards (a restarted simulator) resets the core and resynchronises.
//!
//! Setpoints until the ground-station issue adds a commander: `--hold-at-start` arms on the
//! first frame and holds the first measured position and yaw; `--scenario FILE` arms on the
//! first frame and tracks the scenario's `[setpoint]` profile (with its `[params]` and
//! `[scenario] controller`); otherwise the vehicle stays disarmed (rotor commands 0).
//!
//! No frame for more than 1 s of wall clock → "simulator not responding" (once), keep
//! waiting and heartbeating. Ctrl-C exits cleanly, logging the counters (also every few
//! seconds at `debug`). `RUST_LOG` selects the log level (default `info`).

use autopilot::link::hil::ActuatorEncoder;
use autopilot::link::hil_session::{HilSession, SetpointSource};
use autopilot::link::hil_socket::HilSocket;
use autopilot::link::hil_sync::FrameAction;
use autopilot::params::ParamRegistry;
use autopilot::profile::SetpointProfile;
use clap::{Parser, ValueEnum};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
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

/// Slung-load flight stack: flies the simulator over MAVLink HIL.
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
    /// Outer-loop controller (overrides the scenario's).
    #[arg(long, value_enum)]
    controller: Option<ControllerArg>,
    /// Set a parameter, NAME=VALUE (repeatable; applied after the scenario's `[params]`).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// Busy-poll for the next frame this long before sleeping, µs (0 = never spin).
    #[arg(long, default_value_t = 0)]
    spin_us: u64,
    /// Report the simulator lost after this long without a frame, ms.
    #[arg(long, default_value_t = 1000)]
    sim_timeout_ms: u64,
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
        Some(Some("adrc")) => Some(ControllerArg::Adrc),
        Some(Some("pbc")) => Some(ControllerArg::Pbc),
        Some(other) => {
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

/// The session the command line asks for.
fn build_session(cli: &Cli) -> Result<HilSession, String> {
    let part = match &cli.scenario {
        Some(p) => Some(read_scenario(p)?),
        None => None,
    };
    let mut reg = ParamRegistry::new();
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
    let source = if cli.hold_at_start {
        SetpointSource::HoldAtStart
    } else if let Some(profile) = part.as_ref().and_then(|p| p.profile) {
        SetpointSource::Profile(profile)
    } else {
        SetpointSource::None
    };
    HilSession::new(&reg.control_config(), source).map_err(|e| e.to_string())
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
    let session = match build_session(&cli) {
        Ok(s) => s,
        Err(e) => {
            error!("{e}");
            return ExitCode::from(2);
        }
    };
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
    match runtime.block_on(run(cli, session)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            error!("{e}");
            ExitCode::FAILURE
        }
    }
}

async fn run(cli: Cli, mut session: HilSession) -> Result<(), String> {
    let mut socket = HilSocket::bind(cli.hil_bind, cli.sim)
        .map_err(|e| format!("cannot bind {}: {e}", cli.hil_bind))?;
    let local = socket.local_addr().map_err(|e| e.to_string())?;
    info!(
        "autopilot HIL link on udp://{local} → simulator udp://{}",
        cli.sim
    );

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
    let mut encoder = ActuatorEncoder::default();
    let mut reply: Vec<u8> = Vec::with_capacity(128);
    let mut armed = false;
    let mut next_heartbeat = Instant::now();
    let mut next_stats = Instant::now() + Duration::from_secs(5);
    let mut next_yield = Instant::now() + Duration::from_millis(50);
    let mut last_frame: Option<Instant> = None;
    let mut sim_lost = false;
    let mut resets_seen = 0;
    let mut intervals = IntervalHistogram::new();
    let mut last_step: Option<Instant> = None;

    loop {
        if stop.load(Ordering::Relaxed) {
            info!("Ctrl-C: stopping");
            break;
        }
        let now = Instant::now();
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
        let deadline = next_heartbeat.min(now + Duration::from_millis(100));
        if let Some(frame) = socket.recv_frame(deadline, spin).await {
            let (action, answer) = session.on_frame(&frame);
            reply.clear();
            reply.extend_from_slice(encoder.encode_actuator(&answer));
            socket.send(&reply).await;
            let received = Instant::now();
            last_frame = Some(received);
            if action != FrameAction::Repeat {
                if let Some(prev) = last_step {
                    intervals.record(received.duration_since(prev));
                }
                last_step = Some(received);
            }
            if sim_lost {
                info!(
                    "simulator back at t = {:.3} s",
                    frame.time_usec as f64 * 1e-6
                );
                sim_lost = false;
            }
            if action == FrameAction::Start {
                let resets = session.counters().sync.resets;
                if resets > resets_seen {
                    resets_seen = resets;
                    warn!(
                        "simulator time went back to {:.3} s: restarted, control reset",
                        frame.time_usec as f64 * 1e-6
                    );
                } else {
                    info!(
                        "first frame at t = {:.3} s{}",
                        frame.time_usec as f64 * 1e-6,
                        if answer.armed {
                            ", armed"
                        } else {
                            ", disarmed"
                        }
                    );
                }
            }
            if answer.armed != armed {
                armed = answer.armed;
                info!("{}", if armed { "armed" } else { "disarmed" });
            }
        }
        let wall = Instant::now();
        if let Some(t) = last_frame {
            if !sim_lost && wall.duration_since(t) > sim_timeout {
                sim_lost = true;
                warn!(
                    "simulator not responding for {:.1} s, waiting",
                    sim_timeout.as_secs_f64()
                );
            }
        }
        if wall >= next_stats {
            next_stats = wall + Duration::from_secs(5);
            debug!("{}", stats_line(&session, &socket));
        }
        if wall >= next_yield {
            // Let the runtime poll its drivers (Ctrl-C) even when frames never make us wait.
            next_yield = wall + Duration::from_millis(50);
            tokio::task::yield_now().await;
        }
    }
    info!("{}", stats_line(&session, &socket));
    info!("{}", intervals.summary());
    Ok(())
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

fn stats_line(session: &HilSession, socket: &HilSocket) -> String {
    let c = session.counters();
    let s = socket.counters();
    format!(
        "counters: frames_stepped={} repeats={} resets={} skipped={} ticks={} faults={} datagrams_sent={} datagrams_received={} malformed={} foreign={} send_errors={}",
        c.sync.stepped,
        c.sync.repeats,
        c.sync.resets,
        c.sync.skipped,
        c.ticks,
        c.faults,
        s.sent,
        s.received,
        s.malformed,
        s.foreign,
        s.send_errors,
    )
}
