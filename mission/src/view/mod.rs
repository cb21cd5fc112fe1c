//! # The live view: the vehicle and its payload in a browser while the stack flies
//!
//! `mission sitl --view` and `mission fly --view` serve a page on `http://127.0.0.1:PORT/`
//! (`--view-port`, default [`DEFAULT_PORT`]) that draws the vehicle and the payload from the
//! simulator's truth — a side view (x–z) and a top view (x–y) with the cable, the trails and
//! the setpoint — with live plots of the swing angle, the position error and the rotor
//! commands, and the mode and armed state.
//!
//! Data flow (every step bounded, none able to slow the simulation):
//! `sim_bridge --truth-udp` (a side channel, 50 Hz of simulated time, non-blocking sends) →
//! [`feeds`] (UDP receiver thread) → [`model::ViewState`] (bounded history) → [`server`]
//! (HTTP + tungstenite WebSocket on threads of their own; per-client cursor, ≤ `budget`
//! samples per frame, `frame_hz` frames per second) → the page (`page.html`, plain canvas,
//! its own bounded buffers).
//! The mode, the armed flag and the setpoint come from the ground-station side: for
//! `mission sitl` a passive MAVLink tap (an extra `--gcs-udp` endpoint of the autopilot that
//! never sends), for `mission fly` its ground-station client; the setpoint of an airborne
//! scenario is its profile.

pub mod feeds;
pub mod model;
pub mod server;

use std::net::{SocketAddr, TcpListener, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

pub use model::{SetpointSource, Status, TruthSample, ViewState};

/// The view's default port (PX4 and ArduPilot use nothing near it).
pub const DEFAULT_PORT: u16 = 8765;

/// How to start the view.
#[derive(Debug, Clone)]
pub struct ViewConfig {
    /// HTTP port on 127.0.0.1 (0 = any free port).
    pub port: u16,
    /// Shown on the page (scenario, controller).
    pub title: String,
    /// Where the setpoint comes from.
    pub setpoint: SetpointSource,
    /// Open the passive MAVLink tap (for `mission sitl`).
    pub mavlink_tap: bool,
    /// Frames per second per client (30–60).
    pub frame_hz: f64,
    /// Samples per frame at most.
    pub budget: usize,
}

impl Default for ViewConfig {
    fn default() -> Self {
        Self {
            port: DEFAULT_PORT,
            title: String::new(),
            setpoint: SetpointSource::None,
            mavlink_tap: false,
            frame_hz: 30.0,
            budget: 20,
        }
    }
}

/// A view that cannot start.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The HTTP port is taken (or not allowed).
    #[error("--view-port {port}: cannot listen on 127.0.0.1:{port}: {source} (choose another with --view-port)")]
    Listen {
        /// The port.
        port: u16,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A socket or thread could not be made.
    #[error("live view: {0}")]
    Io(#[from] std::io::Error),
}

/// The running view (stops when dropped).
#[derive(Debug)]
pub struct LiveView {
    state: Arc<Mutex<ViewState>>,
    url: String,
    truth_addr: SocketAddr,
    tap_addr: Option<SocketAddr>,
    stop: Arc<AtomicBool>,
}

impl LiveView {
    /// Binds the page's port and the feeds' sockets and starts the threads.
    pub fn start(cfg: ViewConfig) -> Result<Self, ViewError> {
        let listener =
            TcpListener::bind(("127.0.0.1", cfg.port)).map_err(|source| ViewError::Listen {
                port: cfg.port,
                source,
            })?;
        let http = listener.local_addr()?;
        let state = Arc::new(Mutex::new(ViewState::new(&cfg.title, cfg.setpoint)));
        let stop = Arc::new(AtomicBool::new(false));
        let origin = Instant::now();
        let truth = UdpSocket::bind("127.0.0.1:0")?;
        let truth_addr = truth.local_addr()?;
        feeds::spawn_truth_receiver(truth, state.clone(), origin, stop.clone())?;
        let tap_addr = if cfg.mavlink_tap {
            let tap = UdpSocket::bind("127.0.0.1:0")?;
            let a = tap.local_addr()?;
            feeds::spawn_mavlink_tap(tap, state.clone(), stop.clone())?;
            Some(a)
        } else {
            None
        };
        let app = server::App {
            state: state.clone(),
            origin,
            frame_hz: cfg.frame_hz,
            budget: cfg.budget,
            clients: Arc::new(AtomicUsize::new(0)),
            stop: stop.clone(),
        };
        std::thread::Builder::new()
            .name("view-http".into())
            .spawn(move || {
                if let Err(e) = server::serve(listener, app) {
                    eprintln!("live view: server stopped: {e}");
                }
            })?;
        Ok(Self {
            state,
            url: format!("http://{http}/"),
            truth_addr,
            tap_addr,
            stop,
        })
    }

    /// The page's address.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Where the simulator sends its truth stream (`sim_bridge --truth-udp`).
    pub fn truth_addr(&self) -> SocketAddr {
        self.truth_addr
    }

    /// Where the autopilot sends telemetry for the tap (one more `--gcs-udp` target).
    pub fn tap_addr(&self) -> Option<SocketAddr> {
        self.tap_addr
    }

    /// The vehicle's status (for `mission fly`, from its ground-station client).
    pub fn set_status(&self, status: Status) {
        feeds::lock(&self.state).set_status(status);
    }

    /// The live setpoint, paper frame (with [`SetpointSource::Live`]).
    pub fn set_live_setpoint(&self, sp: Option<[f64; 3]>) {
        feeds::lock(&self.state).set_live_setpoint(sp);
    }

    /// A new run (`mission fly --controller both` flies twice into one view).
    pub fn reset(&self, title: &str, setpoint: SetpointSource) {
        feeds::lock(&self.state).reset(title, setpoint);
    }

    /// Truth samples held.
    pub fn samples(&self) -> usize {
        feeds::lock(&self.state).len()
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}
