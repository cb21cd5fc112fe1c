//! # UDP shell of the ArduPilot JSON interface (`sim_bridge --protocol ardupilot`)
//!
//! Binds `--bind` (default 127.0.0.1:9002, the port ArduPilot's JSON backend sends to:
//! `control_port` in `libraries/SITL/SIM_JSON.h`; `--model JSON:ADDR` gives the address),
//! waits for servo packets and answers each one the [`ArduPilotSession`] accepts with one
//! state line (`ardupilot_json`) to the packet's source address. A (re)start rebuilds the
//! plant from the scenario's initial conditions at the session's physics rate (t = 0, a new
//! `--trace` session file); the simulator never exits on its own (Ctrl-C or `--duration`).
//! Reads block for at most 100 ms (`SO_RCVTIMEO`) so Ctrl-C is noticed; nothing is sent
//! unprompted: ArduPilot is the clock (lockstep on its frame count).
//!
//! Sensors: ArduPilot's SITL simulates its own IMU, barometer, GPS and compass from the
//! state we send (its `SIM_*` noise parameters apply), so our sensing profiles are not used
//! here (the plant configuration's sensors are switched off for this protocol).

use std::net::UdpSocket;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use tracing::{debug, error, info, warn};

use super::airframe::MotorMap;
use super::ardupilot_json::{json_state, write_json};
use super::ardupilot_session::{ArduPilotSession, PacketOutcome};
use super::telemetry_link::{TelemetryLink, TelemetryTarget};
use super::trace::{session_path, TraceFile};
use crate::params::PlantConfig;
use crate::plant::{InitialConditions, ModelKind, Plant};
use crate::sensors::SensorParams;

const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// Everything an ArduPilot run needs.
#[derive(Debug, Clone)]
pub struct ArduPilotRun {
    /// The plant configuration (rotor layout already the airframe's; its physics rate is the
    /// floor of each session's rate).
    pub config: PlantConfig,
    /// Model.
    pub model: ModelKind,
    /// Initial conditions of every (re)start.
    pub initial: InitialConditions,
    /// ArduPilot motor k → plant rotor.
    pub motor_map: MotorMap,
    /// Stop after this much simulated time in a session, s.
    pub duration_s: Option<f64>,
    /// `--trace` base path.
    pub trace: Option<PathBuf>,
    /// `--payload-telemetry`.
    pub telemetry: Option<TelemetryTarget>,
}

/// The plant configuration of a session at `physics_rate_hz`: sensors off (ArduPilot
/// simulates its own), validated.
pub fn session_config(config: &PlantConfig, physics_rate_hz: f64) -> Result<PlantConfig, String> {
    let mut c = config.clone();
    c.physics_rate_hz = physics_rate_hz;
    let mut s = SensorParams {
        home: config.sensors.home,
        ..SensorParams::default()
    };
    s.state.rate_hz = 0.0;
    s.imu.rate_hz = 0.0;
    s.mag.rate_hz = 0.0;
    s.baro.rate_hz = 0.0;
    s.gps.rate_hz = 0.0;
    s.mocap.rate_hz = 0.0;
    s.swing.rate_hz = 0.0;
    c.sensors = s;
    c.validate().map_err(|e| e.to_string())?;
    Ok(c)
}

struct Run {
    plant: Plant,
    trace: Option<TraceFile>,
    fault_reported: bool,
}

/// Serve ArduPilot on `socket` until Ctrl-C (`stop`) or `--duration`.
pub fn serve(run: &ArduPilotRun, socket: &UdpSocket, stop: &AtomicBool) -> Result<(), String> {
    socket
        .set_read_timeout(Some(READ_TIMEOUT))
        .map_err(|e| format!("socket: {e}"))?;
    let mut telemetry = match &run.telemetry {
        Some(t) => Some(TelemetryLink::open(t).map_err(|e| format!("--payload-telemetry: {e}"))?),
        None => None,
    };
    if let Some(t) = &run.telemetry {
        info!(
            "payload telemetry to udp://{} (system {}, component 51, {} Hz)",
            t.addr, t.system_id, t.rate_hz
        );
    }
    let local = socket.local_addr().map_err(|e| e.to_string())?;
    info!(
        "waiting for ArduPilot's servo packets on udp://{local} (arducopter --model JSON:{})",
        local.ip()
    );
    let mut session = ArduPilotSession::new(run.config.physics_rate_hz, run.motor_map);
    let mut current: Option<Run> = None;
    let mut sessions = 0u32;
    let mut rx = [0u8; 2048];
    let mut line = String::with_capacity(512);
    let mut last_error: Option<String> = None;
    let mut send_errors = 0u64;
    loop {
        if stop.load(Ordering::Relaxed) {
            info!("Ctrl-C: stopping");
            break;
        }
        let (n, src) = match socket.recv_from(&mut rx) {
            Ok(r) => r,
            Err(_) => continue, // timeout, or an ICMP error from an earlier send
        };
        let outcome = session.on_datagram(&rx[..n], src);
        match outcome {
            PacketOutcome::Start { physics_rate_hz } => {
                if let Some(r) = current.as_mut().and_then(|r| r.trace.as_mut()) {
                    r.flush()?;
                }
                sessions += 1;
                let cfg = session_config(&run.config, physics_rate_hz)?;
                let plant = Plant::new(&cfg, run.model, &run.initial).map_err(|e| e.to_string())?;
                let trace = match &run.trace {
                    Some(base) => Some(TraceFile::create(&session_path(base, sessions))?),
                    None => None,
                };
                if let Some(t) = telemetry.as_mut() {
                    t.restart();
                }
                info!(
                    "ArduPilot at udp://{src} (frame count {}, {} Hz frames): session {sessions}, plant at {physics_rate_hz} Hz, t = 0",
                    session.last_frame_count(),
                    session.frame_rate_hz()
                );
                current = Some(Run {
                    plant,
                    trace,
                    fault_reported: false,
                });
            }
            PacketOutcome::Step { steps } => {
                if let Some(r) = current.as_mut() {
                    let cmd = session.command();
                    for _ in 0..steps {
                        r.plant.step(&cmd);
                    }
                }
            }
            PacketOutcome::Repeat => {}
            PacketOutcome::Stale | PacketOutcome::Foreign => {
                debug!("datagram from udp://{src} dropped: {outcome:?}");
                continue;
            }
            PacketOutcome::Malformed(e) => {
                let msg = e.to_string();
                if last_error.as_deref() != Some(msg.as_str()) {
                    warn!("datagram from udp://{src} dropped: {msg}");
                    last_error = Some(msg);
                }
                continue;
            }
        }
        let Some(r) = current.as_mut() else {
            continue;
        };
        if let (Some(fault), false) = (r.plant.fault(), r.fault_reported) {
            error!("plant stopped: {fault} (frames continue, state frozen)");
            r.fault_reported = true;
        }
        let truth = *r.plant.truth();
        if matches!(
            outcome,
            PacketOutcome::Start { .. } | PacketOutcome::Step { .. }
        ) {
            let cmd = session.command();
            // ArduPilot does not say whether it is armed: a motor output above PWM 1000 is.
            let armed = cmd.iter().any(|&c| c > 0.0);
            if let Some(t) = r.trace.as_mut() {
                if let Err(e) = t.row(&truth, &cmd, armed) {
                    error!("{e}");
                }
            }
            if let Some(t) = telemetry.as_mut() {
                t.on_state(&truth);
            }
        }
        let state = json_state(&truth, run.config.physical.gravity_m_s2);
        match write_json(&state, &mut line) {
            Ok(()) => {
                if socket.send_to(line.as_bytes(), src).is_err() {
                    send_errors += 1;
                }
            }
            Err(e) => error!("{e}"),
        }
        if let Some(d) = run.duration_s {
            if r.plant.time_s() >= d - 1e-9 {
                info!("duration reached: t = {:.3} s", r.plant.time_s());
                break;
            }
        }
    }
    let c = session.counters();
    let (tm_sent, tm_err) = telemetry
        .as_ref()
        .map_or((0, 0), |t| (t.sent, t.send_errors));
    info!(
        "counters: packets={} starts={} frames={} repeats={} gaps={} stale={} foreign={} malformed={} rate_changes={} send_errors={send_errors} telemetry_sent={tm_sent} telemetry_send_errors={tm_err} sim_time_s={:.4}",
        c.packets,
        c.starts,
        c.frames,
        c.repeats,
        c.gaps,
        c.stale,
        c.foreign,
        c.malformed,
        c.rate_changes,
        current.as_ref().map_or(0.0, |r| r.plant.time_s()),
    );
    if let Some(t) = current.as_mut().and_then(|r| r.trace.as_mut()) {
        t.flush()?;
    }
    Ok(())
}
