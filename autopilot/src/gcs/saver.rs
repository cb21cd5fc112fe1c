//! # Background saver (shell): disk writes off the control thread
//!
//! Inputs: "save the registry as of generation g" requests ([`Saver::save_params`]) and
//! other small writes ([`SaveSink::run`], e.g. the signing key file). Outputs: one
//! [`ParamsSaved`] per completed parameter save ([`Saver::try_result`]), which the control
//! loop hands to `Vehicle::params_saved` to release the PARAM_VALUE echoes (an echo means
//! "stored": see `gcs::params_service`).
//!
//! One thread, one queue (unbounded: the control loop only sends a request when a
//! PARAM_SET was accepted, and requests coalesce): when it wakes it takes every queued
//! job, runs the other writes in order, and saves only the newest registry (a burst of
//! PARAM_SETs costs one `fsync`'d write, covering all of them). The save is
//! [`persist::save`]: write-then-rename with fsyncs. Nothing here blocks the control
//! loop; a save that blocks (a slow or stuck disk) only delays the echoes.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::persist;
use crate::params::ParamRegistry;

/// A completed parameter save.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamsSaved {
    /// The generation the saved registry was taken at (covers every set up to it).
    pub generation: u64,
    /// `Err(why)` when the file could not be written.
    pub result: Result<(), String>,
}

enum Job {
    Params {
        generation: u64,
        registry: ParamRegistry,
    },
    Run(Box<dyn FnOnce() + Send>),
}

/// Queue of other writes (cloneable, for the GCS thread).
#[derive(Debug, Clone)]
pub struct SaveSink {
    tx: mpsc::Sender<Job>,
}

impl std::fmt::Debug for Job {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Job::Params { generation, .. } => write!(f, "Params({generation})"),
            Job::Run(_) => write!(f, "Run"),
        }
    }
}

impl SaveSink {
    /// Run `write` on the saver thread, after the writes queued before it. `false` when the
    /// saver has stopped.
    pub fn run(&self, write: impl FnOnce() + Send + 'static) -> bool {
        self.tx.send(Job::Run(Box::new(write))).is_ok()
    }
}

/// The saver thread.
#[derive(Debug)]
pub struct Saver {
    tx: mpsc::Sender<Job>,
    results: mpsc::Receiver<ParamsSaved>,
    thread: Option<JoinHandle<()>>,
}

fn save_registry(
    path: &Path,
    reg: &ParamRegistry,
    system_id: u8,
    component_id: u8,
) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    persist::save(path, reg, system_id, component_id).map_err(|e| e.to_string())
}

impl Saver {
    /// Start the thread; parameter saves go to `params_path` (`None`: parameter requests
    /// are answered at once as saved, nothing is written) as `system_id`/`component_id`.
    pub fn start(
        params_path: Option<PathBuf>,
        system_id: u8,
        component_id: u8,
    ) -> std::io::Result<Self> {
        let (tx, rx) = mpsc::channel::<Job>();
        let (res_tx, results) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("saver".into())
            .spawn(move || {
                while let Ok(first) = rx.recv() {
                    let mut newest: Option<(u64, ParamRegistry)> = None;
                    let mut job = Some(first);
                    while let Some(j) = job.take().or_else(|| rx.try_recv().ok()) {
                        match j {
                            Job::Params {
                                generation,
                                registry,
                            } => {
                                if newest.as_ref().is_none_or(|(g, _)| generation >= *g) {
                                    newest = Some((generation, registry));
                                }
                            }
                            Job::Run(write) => write(),
                        }
                    }
                    if let Some((generation, reg)) = newest {
                        let result = match &params_path {
                            Some(p) => save_registry(p, &reg, system_id, component_id),
                            None => Ok(()),
                        };
                        match &result {
                            Ok(()) => tracing::debug!("parameters saved (generation {generation})"),
                            Err(e) => tracing::warn!("cannot save parameters: {e}"),
                        }
                        if res_tx.send(ParamsSaved { generation, result }).is_err() {
                            return;
                        }
                    }
                }
            })?;
        Ok(Self {
            tx,
            results,
            thread: Some(thread),
        })
    }

    /// Save `registry`, which holds every accepted set up to `generation`.
    pub fn save_params(&self, generation: u64, registry: ParamRegistry) {
        let _ = self.tx.send(Job::Params {
            generation,
            registry,
        });
    }

    /// A queue for other writes.
    pub fn sink(&self) -> SaveSink {
        SaveSink {
            tx: self.tx.clone(),
        }
    }

    /// A completed save, if one is waiting.
    pub fn try_result(&self) -> Option<ParamsSaved> {
        self.results.try_recv().ok()
    }

    /// Wait up to `timeout` for the save of `generation` (or a newer one).
    pub fn wait_for(&self, generation: u64, timeout: Duration) -> Option<ParamsSaved> {
        let end = Instant::now() + timeout;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.results.recv_timeout(left) {
                Ok(r) if r.generation >= generation => return Some(r),
                Ok(_) => {}
                Err(_) => return None,
            }
        }
    }

    /// Stop after the queued writes (waits for them; every [`SaveSink`] must be dropped or
    /// idle first, else this waits until they are).
    pub fn finish(mut self) {
        let (tx, _) = mpsc::channel();
        drop(std::mem::replace(&mut self.tx, tx));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
