//! # TCP shell of the PX4 interface (`sim_bridge --protocol px4`)
//!
//! Listens on `--bind` (default 127.0.0.1:4560: PX4's `px4-rc.simulator` runs
//! `simulator_mavlink start -c $((4560 + instance))`, a TCP *client* to localhost, or to
//! `PX4_SIM_HOSTNAME` / `PX4_SIM_HOST_ADDR`), accepts PX4's connection and runs one
//! [`Px4Session`] per connection with a fresh plant, sensor suite and clock (frame 0 carries
//! the reset bit). The latest connection wins: a new one (a restarted PX4 whose old socket
//! has not been seen closing yet) ends the current session, as a closed or broken
//! connection does; the simulator then waits for the next PX4 and never exits on its own
//! (Ctrl-C or `--duration` end it). Sockets: `TCP_NODELAY` (as PX4 and Gazebo set), reads in
//! 2 ms slices (`SO_RCVTIMEO`) so Ctrl-C and new connections are noticed, a 5 s write
//! timeout so a PX4 that stops reading ends the session instead of hanging it.
//!
//! Per frame: step the plant `--substeps` times with the session's commands (not for frame
//! 0), write the `--trace` row, sample the sensors, send HIL_SENSOR (+ HIL_GPS, + mocap
//! ODOMETRY: [`px4_sensor_frame`]) and, when due, HIL_STATE_QUATERNION; then the payload
//! telemetry when due. Everything PX4 sends is decoded by `hil_wire`'s
//! [`Px4StreamDecoder`] (MAVLink 1 and 2) and handed to the session; undecodable bytes are
//! counted `malformed` and skipped.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hil_wire::{Px4StreamDecoder, SensorEncoder};
use tracing::{debug, error, info, warn};

use super::ground_truth::{geo_origin, ground_truth};
use super::px4_session::{px4_sensor_frame, Px4Action, Px4Phase, Px4Session, Px4SessionConfig};
use super::telemetry_link::{TelemetryLink, TelemetryTarget};
use super::trace::{session_path, TraceFile};
use crate::link::frame::sensor_frame;
use crate::params::PlantConfig;
use crate::plant::{InitialConditions, ModelKind, Plant};

const READ_SLICE: Duration = Duration::from_millis(2);
const WRITE_TIMEOUT: Duration = Duration::from_secs(5);
const ACCEPT_CHECK: Duration = Duration::from_millis(20);

/// Everything a PX4 run needs.
#[derive(Debug, Clone)]
pub struct Px4Run {
    /// The plant configuration (rotor layout already the airframe's).
    pub config: PlantConfig,
    /// Model.
    pub model: ModelKind,
    /// Initial conditions of every session.
    pub initial: InitialConditions,
    /// Physics steps per frame.
    pub substeps: u32,
    /// Session timing and motor map.
    pub session: Px4SessionConfig,
    /// Stop after this much simulated time in a session, s.
    pub duration_s: Option<f64>,
    /// `--trace` base path.
    pub trace: Option<PathBuf>,
    /// `--payload-telemetry`.
    pub telemetry: Option<TelemetryTarget>,
}

/// How a connection ended.
enum End {
    /// PX4 closed it, or it broke.
    Closed,
    /// A new PX4 connected: serve it next.
    Replaced(TcpStream, SocketAddr),
    /// Ctrl-C.
    Stop,
    /// `--duration` reached.
    Duration,
}

/// Serve PX4 on `listener` until Ctrl-C (`stop`) or `--duration`.
pub fn serve(run: &Px4Run, listener: &TcpListener, stop: &AtomicBool) -> Result<(), String> {
    listener
        .set_nonblocking(true)
        .map_err(|e| format!("listener: {e}"))?;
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
    let clock = Instant::now();
    let mut sessions = 0u32;
    let mut next: Option<(TcpStream, SocketAddr)> = None;
    loop {
        let (stream, addr) = match next.take() {
            Some(c) => c,
            None => {
                info!(
                    "waiting for PX4 on tcp://{} (PX4 connects: simulator_mavlink start -c)",
                    listener.local_addr().map_err(|e| e.to_string())?
                );
                match accept(listener, stop) {
                    Some(c) => c,
                    None => {
                        info!("Ctrl-C: stopping");
                        return Ok(());
                    }
                }
            }
        };
        sessions += 1;
        match connection(
            run,
            listener,
            stream,
            addr,
            sessions,
            &clock,
            &mut telemetry,
            stop,
        )? {
            End::Closed => {}
            End::Replaced(s, a) => next = Some((s, a)),
            End::Stop => {
                info!("Ctrl-C: stopping");
                return Ok(());
            }
            End::Duration => return Ok(()),
        }
    }
}

/// Wait for a connection; `None` on Ctrl-C.
fn accept(listener: &TcpListener, stop: &AtomicBool) -> Option<(TcpStream, SocketAddr)> {
    loop {
        if stop.load(Ordering::Relaxed) {
            return None;
        }
        match listener.accept() {
            Ok(c) => return Some(c),
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn connection(
    run: &Px4Run,
    listener: &TcpListener,
    mut stream: TcpStream,
    addr: SocketAddr,
    session_no: u32,
    clock: &Instant,
    telemetry: &mut Option<TelemetryLink>,
    stop: &AtomicBool,
) -> Result<End, String> {
    let now_us = || clock.elapsed().as_micros() as u64;
    let setup = |s: &TcpStream| -> std::io::Result<()> {
        s.set_nonblocking(false)?;
        s.set_nodelay(true)?;
        s.set_read_timeout(Some(READ_SLICE))?;
        s.set_write_timeout(Some(WRITE_TIMEOUT))
    };
    if let Err(e) = setup(&stream) {
        warn!("PX4 connection from {addr}: {e}; dropped");
        return Ok(End::Closed);
    }
    let mut plant = Plant::new(&run.config, run.model, &run.initial).map_err(|e| e.to_string())?;
    let mut sensors = run.config.sensor_suite();
    let origin = geo_origin(&run.config.sensors.home);
    let mut encoder = SensorEncoder::default();
    let mut decoder = Px4StreamDecoder::new();
    let mut session = Px4Session::new(run.session, now_us());
    let mut trace = match &run.trace {
        Some(base) => Some(TraceFile::create(&session_path(base, session_no))?),
        None => None,
    };
    if let Some(t) = telemetry.as_mut() {
        t.restart();
    }
    let period_us = run.session.exchange_period_us;
    let end_frame = run
        .duration_s
        .map(|d| (d * 1e6 / period_us as f64).round() as u64);
    info!("PX4 connected from tcp://{addr} (session {session_no}): waiting for its HEARTBEAT");
    let mut out: Vec<u8> = Vec::with_capacity(512);
    let mut rx = vec![0u8; 65_536];
    let mut malformed = 0u64;
    let mut reported_phase = session.phase();
    let mut reported_lost = false;
    let mut fault_reported = false;
    let mut next_accept_check = Instant::now() + ACCEPT_CHECK;
    let end = loop {
        if stop.load(Ordering::Relaxed) {
            break End::Stop;
        }
        if let (Some(end), Some(cur)) = (end_frame, session.current_frame()) {
            let done = session.current_frame_answered() || session.phase() != Px4Phase::Lockstep;
            if cur >= end && done {
                info!("duration reached: t = {:.3} s", plant.time_s());
                break End::Duration;
            }
        }
        if Instant::now() >= next_accept_check {
            next_accept_check = Instant::now() + ACCEPT_CHECK;
            if let Ok((s, a)) = listener.accept() {
                warn!("a new PX4 connected from tcp://{a}: ending the session with tcp://{addr}");
                break End::Replaced(s, a);
            }
        }
        match session.poll(now_us()) {
            Px4Action::SendFrame {
                frame,
                time_usec,
                advance,
            } => {
                if advance {
                    let cmd = session.command();
                    for _ in 0..run.substeps {
                        plant.step(&cmd);
                    }
                }
                if let (Some(fault), false) = (plant.fault(), fault_reported) {
                    error!("plant stopped: {fault} (frames continue, state frozen)");
                    fault_reported = true;
                }
                let truth = *plant.truth();
                if let Some(t) = trace.as_mut() {
                    if let Err(e) = t.row(&truth, &session.command(), session.armed()) {
                        error!("{e}");
                    }
                }
                let readings = sensors.sample(&truth);
                let frame_data = px4_sensor_frame(sensor_frame(time_usec, frame == 0, &readings));
                out.clear();
                out.extend_from_slice(encoder.encode(&frame_data));
                if session.ground_truth_due(time_usec) {
                    let g = ground_truth(&truth, time_usec, &origin);
                    out.extend_from_slice(encoder.encode_ground_truth(&g));
                }
                if let Err(e) = stream.write_all(&out) {
                    warn!("PX4 at tcp://{addr}: {e}; connection closed");
                    break End::Closed;
                }
                if let Some(t) = telemetry.as_mut() {
                    t.on_state(&truth);
                }
            }
            Px4Action::Wait { until_us } => {
                let wait = until_us.saturating_sub(now_us()).min(20_000);
                let deadline = Instant::now() + Duration::from_micros(wait);
                let mut closed = false;
                loop {
                    match stream.read(&mut rx) {
                        Ok(0) => {
                            closed = true;
                            break;
                        }
                        Ok(n) => {
                            decoder.push(&rx[..n]);
                            while let Some(item) = decoder.next() {
                                match item {
                                    Ok(msg) => {
                                        if let Some(ack) = session.on_message(&msg, now_us()) {
                                            let _ =
                                                stream.write_all(encoder.encode_command_ack(&ack));
                                        }
                                    }
                                    Err(e) => {
                                        malformed += 1;
                                        debug!("PX4 at tcp://{addr}: skipped bytes: {e}");
                                    }
                                }
                            }
                            break;
                        }
                        Err(e)
                            if matches!(
                                e.kind(),
                                ErrorKind::WouldBlock
                                    | ErrorKind::TimedOut
                                    | ErrorKind::Interrupted
                            ) =>
                        {
                            if Instant::now() >= deadline {
                                break;
                            }
                        }
                        Err(e) => {
                            warn!("PX4 at tcp://{addr}: {e}");
                            closed = true;
                            break;
                        }
                    }
                }
                if closed {
                    info!("PX4 at tcp://{addr} closed the connection");
                    break End::Closed;
                }
            }
        }
        let phase = session.phase();
        if phase != reported_phase {
            match phase {
                Px4Phase::Booting => info!("PX4 HEARTBEAT: sending HIL_SENSOR in real time until its first HIL_ACTUATOR_CONTROLS"),
                Px4Phase::Lockstep => info!("PX4 answers in lockstep: one step per HIL_ACTUATOR_CONTROLS (t = {:.3} s)", plant.time_s()),
                Px4Phase::FreeRunning => warn!("PX4 sends HIL_ACTUATOR_CONTROLS without the lockstep flag: frames paced on the wall clock, newest commands held"),
                Px4Phase::WaitingForHeartbeat => {}
            }
            reported_phase = phase;
        }
        if session.lost() != reported_lost {
            reported_lost = session.lost();
            if reported_lost {
                warn!(
                    "PX4 has not answered frame {} for {} s: waiting (no frame is stepped without its answer)",
                    session.current_frame().unwrap_or(0),
                    run.session.lost_after_us as f64 / 1e6
                );
            } else {
                info!("PX4 answers again");
            }
        }
    };
    let c = session.counters();
    let (tm_sent, tm_err) = telemetry
        .as_ref()
        .map_or((0, 0), |t| (t.sent, t.send_errors));
    info!(
        "counters: session={session_no} frames_sent={} accepted={} duplicates={} stale={} clock_ahead={} rejected={} malformed={malformed} heartbeats={} commands={} other={} lost_events={} ground_truth_sent={} telemetry_sent={tm_sent} telemetry_send_errors={tm_err} sim_time_s={:.3}",
        c.frames_sent,
        c.accepted,
        c.duplicates,
        c.stale,
        c.clock_ahead,
        c.rejected,
        c.heartbeats,
        c.commands,
        c.other,
        c.lost_events,
        c.ground_truth_sent,
        plant.time_s(),
    );
    if let Some(t) = trace.as_mut() {
        t.flush()?;
    }
    Ok(end)
}
