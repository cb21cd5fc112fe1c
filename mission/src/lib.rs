//! # mission — slung-load scenarios, runners, logs, metrics and reports
//!
//! - [`scenario`]: scenario files (TOML under `mission/scenarios/`).
//! - [`inprocess`]: steps the autopilot and plant libraries together, no sockets.
//! - [`trace`]: the per-tick trace (`trace.csv`).
//! - [`metrics`]: settling times, peaks, IAE, RMS (`metrics.json`).
//! - [`sitl`]: starts and stops the `sim_bridge` + `autopilot` stack; [`gcs_client`]: a
//!   MAVLink ground station over UDP; [`sitl_trace`]: the SITL trace (sim truth + telemetry);
//!   [`fly`]: `mission fly` (a scenario or plan flown over MAVLink); [`binaries`]: finds or
//!   builds `sim_bridge` and `autopilot` for them.
//! - [`sweep`]: `mission sweep` (parameter sweeps and Monte Carlo campaigns).

pub mod binaries;
pub mod fly;
pub mod gcs_client;
pub mod inprocess;
pub mod metrics;
pub mod plan;
pub mod plan_run;
pub mod report;
pub mod scenario;
pub mod sitl;
pub mod sitl_trace;
pub mod sweep;
pub mod tlog;
pub mod trace;
pub mod view;
