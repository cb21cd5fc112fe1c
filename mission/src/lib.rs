//! # mission — slung-load scenarios, runners, logs, metrics and reports
//!
//! - [`scenario`]: scenario files (TOML under `mission/scenarios/`).
//! - [`inprocess`]: steps the autopilot and plant libraries together, no sockets.
//! - [`trace`]: the per-tick trace (`trace.csv`).
//! - [`metrics`]: settling times, peaks, IAE, RMS (`metrics.json`).

pub mod inprocess;
pub mod metrics;
pub mod plan;
pub mod report;
pub mod tlog;
pub mod scenario;
pub mod trace;
