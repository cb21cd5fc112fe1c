//! # The ground-station I/O thread (shell)
//!
//! Runs the GCS link ([`super::gcs_socket`]: UDP endpoints, TCP server, decoding, encoding)
//! on a thread of its own with its own tokio runtime, so that nothing a ground station
//! sends — a flood, a burst of requests — runs on the control loop's thread, which only
//! steps the pure `Vehicle` and answers the simulator.
//!
//! Between the two threads, bounded queues:
//! - inbound decoded frames ([`GcsIo::try_recv`]): `GcsLinkConfig::inbound_capacity`
//!   (1024); when full the socket readers wait, the kernel's socket buffer fills and drops
//!   datagrams — a flood cannot grow memory or reach the control loop faster than it
//!   drains them;
//! - outbound typed messages ([`GcsIo::send`] collects them, [`GcsIo::flush`] hands them over
//!   as one batch: one wake-up of the I/O thread per control pass, not one per message):
//!   [`OUTBOUND_BATCHES`] batches; never blocks the control loop in real time: when full,
//!   the batch's broadcast telemetry is dropped and counted ([`GcsIo::dropped`]), its
//!   replies and one-shot events ([`GcsOutbound::is_event`]: STATUSTEXT,
//!   MISSION_ITEM_REACHED, ...) wait for the next flush. While the simulation races ahead of
//!   real time (lockstep) the shell lets a flush wait for room instead (bounded), so a fast
//!   run keeps every telemetry sample a ground station asked for. Encoding, per-peer budgets and
//!   the system calls happen on the I/O thread.
//!
//! Start-up: default ports that are taken fall back (an ephemeral UDP port, no TCP server)
//! with a warning, so several stacks can run side by side; explicitly given ones are an
//! error. The thread also turns SIGINT / SIGTERM into the `stop` flag the control loop
//! polls. STATUSTEXTs sent are logged here (`info`), not on the control thread.
//!
//! MAVLink 2 signing ([`GcsIoConfig::signing`], see [`super::signing`]) lives on this
//! thread too: the link checks and signs frames; key changes and the timestamp (every
//! [`signing_store::SAVE_PERIOD_S`] while it advances, and at shutdown) are written by the
//! saver thread to the key store. The control loop tells it whether the vehicle is armed
//! ([`GcsIo::set_armed`]: SETUP_SIGNING is refused while armed).

use std::io;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use tokio::sync::{mpsc, oneshot};
use tracing::{info, warn};

use super::gcs_socket::{GcsLink, GcsLinkConfig, GcsLinkStats, LinkSigning};
use super::signing::{KeyRecord, SigningState};
use super::signing_store;
use crate::gcs::messages::{Destination, GcsOutbound, InboundFrame};
use crate::gcs::saver::SaveSink;

/// Outbound queue length, batches (one per control pass: about a quarter of a second of
/// real-time passes).
pub const OUTBOUND_BATCHES: usize = 64;

/// Replies and STATUSTEXTs kept while the outbound queue is full, messages (the oldest go
/// first beyond it).
pub const MAX_HELD: usize = 4096;

type Batch = Vec<(Destination, GcsOutbound)>;

/// Signing on the ground-station links.
#[derive(Debug, Clone)]
pub struct SigningSetup {
    /// The key to start with (None: signing off until a SETUP_SIGNING sets one).
    pub record: Option<KeyRecord>,
    /// The key store (`<data-dir>/mavlink-signing-key.bin`).
    pub store: std::path::PathBuf,
    /// Trust TCP connections for SETUP_SIGNING (see `gcs_socket::LinkSigning`).
    pub trusted_tcp: bool,
    /// The saver thread's queue, for the key file.
    pub sink: SaveSink,
}

/// How to start the link.
#[derive(Debug, Clone)]
pub struct GcsIoConfig {
    /// Sockets.
    pub link: GcsLinkConfig,
    /// A UDP bind address that is taken falls back to an ephemeral port (else: error).
    pub udp_fallback: bool,
    /// A TCP address that is taken means no TCP server (else: error).
    pub tcp_fallback: bool,
    /// Our MAVLink system and component ids.
    pub system_id: u8,
    /// Component id.
    pub component_id: u8,
    /// MAVLink 2 signing (None: no signing support at all).
    pub signing: Option<SigningSetup>,
}

/// The running I/O thread, seen from the control loop.
#[derive(Debug)]
pub struct GcsIo {
    inbound: mpsc::Receiver<InboundFrame>,
    outbound: mpsc::Sender<Batch>,
    batch: Batch,
    stats: GcsLinkStats,
    dropped: Arc<AtomicU64>,
    udp_addrs: Vec<SocketAddr>,
    tcp_addr: Option<SocketAddr>,
    armed: Arc<AtomicBool>,
    shutdown: Option<oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

struct Ready {
    inbound: mpsc::Receiver<InboundFrame>,
    stats: GcsLinkStats,
    udp_addrs: Vec<SocketAddr>,
    tcp_addr: Option<SocketAddr>,
}

fn save_key(sink: &SaveSink, store: &std::path::Path, record: Option<KeyRecord>) {
    let store = store.to_path_buf();
    sink.run(move || match signing_store::save(&store, record) {
        Ok(()) => tracing::debug!("signing key store {} written", store.display()),
        Err(e) => warn!("cannot write the signing key store: {e}"),
    });
}

fn link_signing(setup: &SigningSetup, armed: &Arc<AtomicBool>) -> LinkSigning {
    let (sink, store) = (setup.sink.clone(), setup.store.clone());
    LinkSigning {
        state: SigningState::new(setup.record, signing_store::now_ticks(), 0),
        trusted_tcp: setup.trusted_tcp,
        armed: armed.clone(),
        on_key_change: Box::new(move |r| save_key(&sink, &store, r)),
    }
}

/// Start the link; default ports that are taken fall back (see the module docs).
async fn start_link(cfg: &GcsIoConfig, armed: &Arc<AtomicBool>) -> Result<GcsLink, String> {
    let mut link_cfg = cfg.link.clone();
    loop {
        let signing = cfg.signing.as_ref().map(|s| link_signing(s, armed));
        match GcsLink::start_signed(&link_cfg, cfg.system_id, cfg.component_id, signing).await {
            Ok(l) => return Ok(l),
            Err(e) => {
                // Find which socket failed by trying each one (cheap, start-up only).
                let mut fixed = false;
                for ep in link_cfg.udp.iter_mut() {
                    if ep.bind.port() != 0 && std::net::UdpSocket::bind(ep.bind).is_err() {
                        if !cfg.udp_fallback {
                            return Err(format!("cannot bind GCS UDP {}: {e}", ep.bind));
                        }
                        warn!("GCS UDP {} is taken: using an ephemeral port", ep.bind);
                        ep.bind.set_port(0);
                        fixed = true;
                    }
                }
                if let Some(t) = link_cfg.tcp_listen {
                    if std::net::TcpListener::bind(t).is_err() {
                        if !cfg.tcp_fallback {
                            return Err(format!("cannot listen on TCP {t}: {e}"));
                        }
                        warn!("TCP {t} is taken: no TCP server");
                        link_cfg.tcp_listen = None;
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

fn send_batch(link: &mut GcsLink, batch: &Batch) {
    for (dest, msg) in batch {
        if let GcsOutbound::StatusText(t) = msg {
            info!("STATUSTEXT [{}] {}", t.severity, t.as_str());
        }
        link.send(*dest, msg);
    }
}

impl GcsIo {
    /// Bind every socket on a new thread and start serving; `stop` is raised on SIGINT or
    /// SIGTERM. Returns once the sockets are bound (or failed to).
    pub fn start(cfg: GcsIoConfig, stop: Arc<AtomicBool>) -> Result<Self, String> {
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<Ready, String>>();
        let (out_tx, mut out_rx) = mpsc::channel::<Batch>(OUTBOUND_BATCHES);
        let (shutdown_tx, mut shutdown_rx) = oneshot::channel::<()>();
        let armed = Arc::new(AtomicBool::new(false));
        let armed_io = armed.clone();
        let thread = std::thread::Builder::new()
            .name("gcs-io".into())
            .spawn(move || {
                let runtime = match tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                {
                    Ok(r) => r,
                    Err(e) => {
                        let _ = ready_tx.send(Err(format!("cannot start the GCS runtime: {e}")));
                        return;
                    }
                };
                runtime.block_on(async move {
                    let mut link = match start_link(&cfg, &armed_io).await {
                        Ok(l) => l,
                        Err(e) => {
                            let _ = ready_tx.send(Err(e));
                            return;
                        }
                    };
                    #[cfg(unix)]
                    let signals = {
                        use tokio::signal::unix::{signal, SignalKind};
                        (
                            signal(SignalKind::interrupt()),
                            signal(SignalKind::terminate()),
                        )
                    };
                    #[cfg(unix)]
                    let (mut sigint, mut sigterm) = match signals {
                        (Ok(i), Ok(t)) => (i, t),
                        (Err(e), _) | (_, Err(e)) => {
                            let _ = ready_tx.send(Err(format!("cannot listen for signals: {e}")));
                            return;
                        }
                    };
                    let ready = Ready {
                        inbound: link.take_inbound(),
                        stats: link.stats(),
                        udp_addrs: link.udp_addrs().to_vec(),
                        tcp_addr: link.tcp_addr(),
                    };
                    if ready_tx.send(Ok(ready)).is_err() {
                        return;
                    }
                    let mut tick = tokio::time::interval(std::time::Duration::from_millis(100));
                    let save_period =
                        std::time::Duration::from_secs_f64(signing_store::SAVE_PERIOD_S);
                    let mut next_save = std::time::Instant::now() + save_period;
                    let mut saved = link.signing_record();
                    loop {
                        #[cfg(unix)]
                        tokio::select! {
                            b = out_rx.recv() => match b {
                                Some(batch) => send_batch(&mut link, &batch),
                                None => break,
                            },
                            _ = &mut shutdown_rx => break,
                            _ = sigint.recv() => stop.store(true, Ordering::Relaxed),
                            _ = sigterm.recv() => stop.store(true, Ordering::Relaxed),
                            _ = tick.tick() => {}
                        }
                        #[cfg(not(unix))]
                        tokio::select! {
                            b = out_rx.recv() => match b {
                                Some(batch) => send_batch(&mut link, &batch),
                                None => break,
                            },
                            _ = &mut shutdown_rx => break,
                            r = tokio::signal::ctrl_c() => if r.is_ok() {
                                stop.store(true, Ordering::Relaxed)
                            },
                            _ = tick.tick() => {}
                        }
                        link.send_signing_texts();
                        if std::time::Instant::now() >= next_save {
                            next_save += save_period;
                            if let Some(s) = &cfg.signing {
                                let now = link.signing_record();
                                if now.is_some() && now != saved {
                                    // Ahead by two periods: a floor covering a crash.
                                    let ahead = (2.0 * signing_store::SAVE_PERIOD_S * 1e5) as u64;
                                    save_key(&s.sink, &s.store, link.signing_record_ahead(ahead));
                                    saved = now;
                                }
                            }
                        }
                    }
                    // Whatever the control loop queued before stopping still goes out.
                    while let Ok(batch) = out_rx.try_recv() {
                        send_batch(&mut link, &batch);
                    }
                    link.send_signing_texts();
                    // The timestamp at shutdown: the next run resumes ahead of it.
                    if let (Some(s), Some(r)) = (&cfg.signing, link.signing_record()) {
                        save_key(&s.sink, &s.store, Some(r));
                    }
                });
            })
            .map_err(|e| format!("cannot start the GCS thread: {e}"))?;
        let ready = ready_rx
            .recv()
            .map_err(|_| "the GCS thread ended during start-up".to_string())??;
        Ok(Self {
            inbound: ready.inbound,
            outbound: out_tx,
            batch: Vec::with_capacity(64),
            stats: ready.stats,
            dropped: Arc::new(AtomicU64::new(0)),
            udp_addrs: ready.udp_addrs,
            tcp_addr: ready.tcp_addr,
            armed,
            shutdown: Some(shutdown_tx),
            thread: Some(thread),
        })
    }

    /// The next decoded inbound frame, if one is waiting. Never blocks.
    pub fn try_recv(&mut self) -> Option<InboundFrame> {
        self.inbound.try_recv().ok()
    }

    /// Add `msg` for `dest` to the batch [`Self::flush`] hands over.
    pub fn send(&mut self, dest: Destination, msg: GcsOutbound) {
        self.batch.push((dest, msg));
    }

    /// Hand the collected messages to the I/O thread. With `may_wait` zero it never
    /// blocks. When the queue is full it waits up to `may_wait` for room (the shell passes
    /// a wait only while the simulation races ahead of real time in lockstep: then no peer
    /// in wall time is delayed, and a ground station that asked for a rate gets every
    /// sample instead of losing them to the I/O thread's slower pace). Still full: the
    /// batch's broadcast telemetry is dropped (counted) and its replies and one-shot events
    /// are held for the next flush (at most [`MAX_HELD`], the oldest dropped first).
    pub fn flush(&mut self, may_wait: std::time::Duration) {
        if self.batch.is_empty() {
            return;
        }
        let mut batch = std::mem::replace(&mut self.batch, Vec::with_capacity(64));
        let waited_since = std::time::Instant::now();
        loop {
            match self.outbound.try_send(batch) {
                Ok(()) => return,
                Err(mpsc::error::TrySendError::Closed(b)) => {
                    self.dropped.fetch_add(b.len() as u64, Ordering::Relaxed);
                    return;
                }
                Err(mpsc::error::TrySendError::Full(b)) => {
                    batch = b;
                    if waited_since.elapsed() >= may_wait {
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_micros(100));
                }
            }
        }
        let shed = shed_stream_samples(&mut batch);
        self.dropped.fetch_add(shed as u64, Ordering::Relaxed);
        self.batch = batch;
    }

    /// Tell the I/O thread whether the vehicle is armed (SETUP_SIGNING is refused then).
    pub fn set_armed(&self, armed: bool) {
        self.armed.store(armed, Ordering::Relaxed);
    }

    /// Messages dropped because the outbound queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// The link's counters.
    pub fn stats(&self) -> &GcsLinkStats {
        &self.stats
    }

    /// Local addresses of the UDP endpoints (in configuration order).
    pub fn udp_addrs(&self) -> &[SocketAddr] {
        &self.udp_addrs
    }

    /// Local address of the TCP server.
    pub fn tcp_addr(&self) -> Option<SocketAddr> {
        self.tcp_addr
    }

    /// Send what is queued, close the sockets and join the thread.
    pub fn shutdown(mut self) -> io::Result<()> {
        self.stop_thread()
    }

    fn stop_thread(&mut self) -> io::Result<()> {
        self.flush(std::time::Duration::from_millis(200));
        if let Some(s) = self.shutdown.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            t.join()
                .map_err(|_| io::Error::other("the GCS thread panicked"))?;
        }
        Ok(())
    }
}

/// What a flush that found the queue full keeps for the next one: replies to one peer and
/// one-shot events ([`GcsOutbound::is_event`]), at most [`MAX_HELD`] (the oldest go first);
/// broadcast stream samples are dropped, as the next period repeats them. Returns how many
/// messages were dropped.
fn shed_stream_samples(batch: &mut Batch) -> usize {
    let before = batch.len();
    batch.retain(|(dest, msg)| matches!(dest, Destination::Peer(_)) || msg.is_event());
    if batch.len() > MAX_HELD {
        batch.drain(..batch.len() - MAX_HELD);
    }
    before - batch.len()
}

impl Drop for GcsIo {
    fn drop(&mut self) {
        let _ = self.stop_thread();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commander::status::StatusText;

    #[test]
    fn a_full_queue_sheds_stream_samples_but_keeps_events_and_replies() {
        let peer = Destination::Peer(Default::default());
        let mut batch: Batch = vec![
            (
                Destination::All,
                GcsOutbound::MissionCurrent {
                    seq: 1,
                    total: 7,
                    mission_state: 0,
                },
            ),
            (Destination::All, GcsOutbound::MissionItemReached { seq: 1 }),
            (
                Destination::All,
                GcsOutbound::StatusText(StatusText::fmt(6, format_args!("hi"))),
            ),
            (
                Destination::All,
                GcsOutbound::SystemTime {
                    time_unix_usec: 0,
                    time_boot_ms: 0,
                },
            ),
            (
                peer,
                GcsOutbound::SystemTime {
                    time_unix_usec: 0,
                    time_boot_ms: 0,
                },
            ),
        ];
        assert_eq!(shed_stream_samples(&mut batch), 2);
        assert_eq!(batch.len(), 3);
        assert_eq!(batch[0].1, GcsOutbound::MissionItemReached { seq: 1 });
        assert!(matches!(batch[1].1, GcsOutbound::StatusText(_)));
        assert_eq!(batch[2].0, peer);
    }

    #[test]
    fn held_messages_are_capped_oldest_first() {
        let mut batch: Batch = (0..MAX_HELD as u16 + 10)
            .map(|seq| (Destination::All, GcsOutbound::MissionItemReached { seq }))
            .collect();
        assert_eq!(shed_stream_samples(&mut batch), 10);
        assert_eq!(batch[0].1, GcsOutbound::MissionItemReached { seq: 10 });
    }
}
