//! # The ULog file sink (shell): a writer thread behind a bounded queue
//!
//! Input: the [`FlightLog`]'s chunks and transitions, from the control loop. Output: one
//! `.ulg` file per arming in the log directory, named
//! `log_NNN_YYYY-MM-DD_HH-MM-SS.ulg` (NNN counts up from the highest number already in the
//! directory; the time is UTC at arming), written and fsync'd by the `ulog-writer` thread.
//!
//! The control loop never waits for the disk: chunks go into a bounded queue
//! ([`QUEUE_CHUNKS`] × ~32 KiB) with `try_send`; when it is full the chunk is dropped and
//! counted, and the next chunk that gets through starts with a ULog dropout message ('O')
//! giving the vehicle time lost (ms). Opening a file (with the log's header and definitions)
//! and closing it are never dropped: they wait in a small local queue until the writer
//! takes them (data for a file whose opening is still waiting counts as dropped). Buffers come back from the writer for reuse, so the
//! steady state allocates nothing. A file that cannot be created or written is reported
//! once (`warn`) and the flight goes on.
//!
//! [`Recorder`] joins the pure [`FlightLog`] and the sink: the three calls `main.rs` makes.

use std::collections::VecDeque;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

use tracing::{info, warn};

use super::encode;
use super::logger::{utc_fields, Chunk, FlightLog, LogConfig, Transition};
use super::topics::LogSample;
use crate::commander::status::StatusText;
use crate::vehicle::Vehicle;

/// Chunks the queue to the writer holds.
pub const QUEUE_CHUNKS: usize = 64;

enum Cmd {
    Open { unix_us: u64, first: Vec<u8> },
    Data(Vec<u8>),
    Close,
}

/// What the writer thread did (shared counters).
#[derive(Debug, Default)]
struct Shared {
    files: AtomicU64,
    bytes: AtomicU64,
    errors: AtomicU64,
}

/// The sink's counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SinkCounters {
    /// Files opened by the writer.
    pub files: u64,
    /// Bytes written to files.
    pub bytes_written: u64,
    /// File errors (create, write, sync).
    pub errors: u64,
    /// Chunks dropped because the queue was full.
    pub dropped_chunks: u64,
    /// Bytes in them.
    pub dropped_bytes: u64,
    /// Dropout messages written.
    pub dropouts: u64,
}

/// The front end of the writer thread, owned by the control loop.
#[derive(Debug)]
pub struct LogSink {
    tx: Option<SyncSender<Cmd>>,
    free: Receiver<Vec<u8>>,
    pending: VecDeque<Cmd>,
    dropped_us: u64,
    counters: SinkCounters,
    shared: Arc<Shared>,
    handle: Option<JoinHandle<()>>,
    dir: PathBuf,
}

impl std::fmt::Debug for Cmd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Cmd::Open { unix_us, first } => write!(f, "Open({unix_us}, {} B)", first.len()),
            Cmd::Data(b) => write!(f, "Data({} B)", b.len()),
            Cmd::Close => write!(f, "Close"),
        }
    }
}

/// The highest NNN of `log_NNN_*.ulg` in `dir` (0 if none).
fn highest_sequence(dir: &Path) -> u32 {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let rest = name.strip_prefix("log_")?;
            if !name.ends_with(".ulg") {
                return None;
            }
            rest.split('_').next()?.parse::<u32>().ok()
        })
        .max()
        .unwrap_or(0)
}

/// The file name of log number `seq` armed at `unix_us`.
pub fn file_name(seq: u32, unix_us: u64) -> String {
    let (y, mo, d, h, mi, s) = utc_fields(unix_us);
    format!("log_{seq:03}_{y:04}-{mo:02}-{d:02}_{h:02}-{mi:02}-{s:02}.ulg")
}

struct Writer {
    dir: PathBuf,
    seq: u32,
    file: Option<(PathBuf, std::fs::File, u64)>,
    failed: bool,
    shared: Arc<Shared>,
}

impl Writer {
    fn open(&mut self, unix_us: u64) {
        self.close();
        self.seq += 1;
        let path = self.dir.join(file_name(self.seq, unix_us));
        self.failed = false;
        match std::fs::File::create(&path) {
            Ok(f) => {
                info!("ULog: writing {}", path.display());
                self.shared.files.fetch_add(1, Ordering::Relaxed);
                self.file = Some((path, f, 0));
            }
            Err(e) => {
                warn!(
                    "ULog: cannot create {}: {e}; this flight is not logged",
                    path.display()
                );
                self.shared.errors.fetch_add(1, Ordering::Relaxed);
                self.failed = true;
            }
        }
    }

    fn write(&mut self, bytes: &[u8]) {
        let Some((path, f, n)) = self.file.as_mut() else {
            return;
        };
        match f.write_all(bytes) {
            Ok(()) => {
                *n += bytes.len() as u64;
                self.shared
                    .bytes
                    .fetch_add(bytes.len() as u64, Ordering::Relaxed);
            }
            Err(e) => {
                warn!(
                    "ULog: cannot write {}: {e}; the rest of this flight is not logged",
                    path.display()
                );
                self.shared.errors.fetch_add(1, Ordering::Relaxed);
                self.file = None;
                self.failed = true;
            }
        }
    }

    fn close(&mut self) {
        if let Some((path, f, n)) = self.file.take() {
            if let Err(e) = f.sync_all() {
                warn!("ULog: cannot sync {}: {e}", path.display());
                self.shared.errors.fetch_add(1, Ordering::Relaxed);
            }
            info!("ULog: closed {} ({n} bytes)", path.display());
        }
    }
}

impl LogSink {
    /// Creates `dir` (and its parents) and starts the writer thread.
    pub fn start(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let (tx, rx) = mpsc::sync_channel::<Cmd>(QUEUE_CHUNKS);
        let (free_tx, free) = mpsc::sync_channel::<Vec<u8>>(QUEUE_CHUNKS);
        let shared = Arc::new(Shared::default());
        let mut writer = Writer {
            dir: dir.to_path_buf(),
            seq: highest_sequence(dir),
            file: None,
            failed: false,
            shared: shared.clone(),
        };
        let handle = std::thread::Builder::new()
            .name("ulog-writer".into())
            .spawn(move || {
                for cmd in rx {
                    match cmd {
                        Cmd::Open { unix_us, first } => {
                            writer.open(unix_us);
                            writer.write(&first);
                        }
                        Cmd::Data(buf) => {
                            if !writer.failed {
                                writer.write(&buf);
                            }
                            // Back for reuse; a full pool drops it.
                            let _ = free_tx.try_send(buf);
                        }
                        Cmd::Close => writer.close(),
                    }
                }
                writer.close();
            })?;
        Ok(Self {
            tx: Some(tx),
            free,
            pending: VecDeque::new(),
            dropped_us: 0,
            counters: SinkCounters::default(),
            shared,
            handle: Some(handle),
            dir: dir.to_path_buf(),
        })
    }

    /// The log directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// A cleared buffer for the next chunk (reused when the writer returned one).
    pub fn spare(&mut self) -> Vec<u8> {
        self.free
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(super::logger::CHUNK_BYTES * 2))
    }

    /// Sends what waits in the local queue, in order, as far as the writer takes it.
    fn drain_pending(&mut self) {
        let Some(tx) = &self.tx else { return };
        while let Some(cmd) = self.pending.pop_front() {
            match tx.try_send(cmd) {
                Ok(()) => {}
                Err(TrySendError::Full(cmd)) => {
                    self.pending.push_front(cmd);
                    return;
                }
                Err(TrySendError::Disconnected(_)) => {
                    self.pending.clear();
                    return;
                }
            }
        }
    }

    /// A new file starting with `first` (the log's header and definitions; never dropped).
    pub fn open(&mut self, unix_us: u64, first: Chunk) {
        self.pending.push_back(Cmd::Open {
            unix_us,
            first: first.bytes,
        });
        // A loss before this file belongs to the previous one.
        self.dropped_us = 0;
        self.drain_pending();
    }

    /// Closes the file (never dropped).
    pub fn close(&mut self) {
        self.pending.push_back(Cmd::Close);
        self.drain_pending();
    }

    /// Queues a chunk, or drops and counts it if the writer is behind.
    pub fn write(&mut self, mut chunk: Chunk) {
        if chunk.bytes.is_empty() {
            return;
        }
        self.drain_pending();
        let lost_before = self.dropped_us;
        if lost_before > 0 {
            // The first chunk after a loss says how long the loss was.
            let mut mark = Vec::with_capacity(5);
            encode::dropout(
                &mut mark,
                lost_before.div_ceil(1000).min(u64::from(u16::MAX)) as u16,
            );
            chunk.bytes.splice(0..0, mark);
        }
        let sent = match (&self.tx, self.pending.is_empty()) {
            (Some(tx), true) => match tx.try_send(Cmd::Data(chunk.bytes)) {
                Ok(()) => Ok(()),
                Err(TrySendError::Full(Cmd::Data(b)))
                | Err(TrySendError::Disconnected(Cmd::Data(b))) => Err(b),
                Err(_) => Err(Vec::new()),
            },
            _ => Err(chunk.bytes),
        };
        match sent {
            Ok(()) => {
                if lost_before > 0 {
                    self.counters.dropouts += 1;
                    self.dropped_us = 0;
                }
            }
            Err(bytes) => {
                self.counters.dropped_chunks += 1;
                self.counters.dropped_bytes += bytes.len() as u64;
                let (a, b) = chunk.span_us;
                self.dropped_us += b.saturating_sub(a).max(1);
            }
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> SinkCounters {
        SinkCounters {
            files: self.shared.files.load(Ordering::Relaxed),
            bytes_written: self.shared.bytes.load(Ordering::Relaxed),
            errors: self.shared.errors.load(Ordering::Relaxed),
            ..self.counters
        }
    }

    /// Hands everything still waiting to the writer (waiting for room this time), closes
    /// the channel and waits for the writer to finish its file.
    pub fn finish(mut self) -> SinkCounters {
        if let Some(tx) = self.tx.take() {
            for cmd in self.pending.drain(..) {
                if tx.send(cmd).is_err() {
                    break;
                }
            }
        }
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
        self.counters()
    }
}

/// The flight log and its file sink: what the shell calls.
#[derive(Debug)]
pub struct Recorder {
    log: FlightLog,
    sink: LogSink,
}

impl Recorder {
    /// Starts the writer for `dir`.
    pub fn start(dir: &Path, cfg: LogConfig) -> std::io::Result<Self> {
        Ok(Self {
            log: FlightLog::new(cfg),
            sink: LogSink::start(dir)?,
        })
    }

    /// The log directory.
    pub fn dir(&self) -> &Path {
        self.sink.dir()
    }

    fn flush(&mut self) {
        let spare = self.sink.spare();
        let chunk = self.log.take_chunk(spare);
        self.sink.write(chunk);
    }

    /// After each stepped frame (`frame_time_us`: the simulator frame's time; `unix_us`:
    /// the wall clock, for the file name).
    pub fn on_tick(&mut self, vehicle: &Vehicle, frame_time_us: u64, unix_us: u64) {
        let s = LogSample::from_vehicle(vehicle, frame_time_us);
        match self.log.step(&s, vehicle.registry(), unix_us) {
            Transition::Opened => {
                // The header, definitions and first samples open the file together.
                let spare = self.sink.spare();
                let first = self.log.take_chunk(spare);
                self.sink.open(unix_us, first);
                return;
            }
            Transition::Closed => {
                self.flush();
                self.sink.close();
                return;
            }
            Transition::None => {}
        }
        if self.log.should_flush(s.timestamp_us) {
            self.flush();
        }
    }

    /// After an accepted PARAM_SET.
    pub fn on_params_changed(&mut self, vehicle: &Vehicle) {
        let now = crate::gcs::telemetry::boot_us(vehicle.clock_s());
        self.log.params_changed(now, vehicle.registry());
    }

    /// For every STATUSTEXT sent (`now_s`: the vehicle clock).
    pub fn on_status_text(&mut self, now_s: f64, text: &StatusText) {
        self.log
            .status_text(crate::gcs::telemetry::boot_us(now_s), text);
    }

    /// Process exit: ends an open log, writes it out and waits for the writer.
    pub fn finish(mut self) -> String {
        if self.log.close_now() || self.log.buffered() > 0 {
            self.flush();
            self.sink.close();
        }
        let lc = self.log.counters();
        let sc = self.sink.finish();
        format!(
            "ULog: logs={} files={} bytes_written={} data_messages={} param_changes={} strings={} dropped_chunks={} dropped_bytes={} dropouts={} errors={}",
            lc.logs,
            sc.files,
            sc.bytes_written,
            lc.data_messages,
            lc.param_changes,
            lc.strings,
            sc.dropped_chunks,
            sc.dropped_bytes,
            sc.dropouts,
            sc.errors
        )
    }
}
