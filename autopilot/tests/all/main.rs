//! # autopilot's integration tests, one test binary
//!
//! One binary instead of one per file: each separately linked test binary repeats the link and
//! the code generation of everything it uses from the dependencies (issue 13: the test command's
//! time). One module per former `tests/NAME.rs` (`cargo test -p autopilot --test all NAME::`
//! runs one); a new test file goes here and gets its `mod` line below (a file left in
//! `tests/` still runs, as its own binary).

#[path = "../ekf_common/mod.rs"]
mod ekf_common;
#[path = "../gcs_common/mod.rs"]
mod gcs_common;

mod commander;
mod ekf;
mod ekf_alignment;
mod ekf_consistency;
mod eso_selection;
mod eso_stability;
mod estimation;
mod gcs_codec;
mod gcs_params;
mod gcs_peers;
mod gcs_persist;
mod gcs_services;
mod gcs_signing;
mod gcs_socket;
mod gcs_trust;
mod geofence;
mod hil_session;
mod hil_sync;
mod inner_loops;
mod link_clock;
mod mission_protocol;
mod navigator;
mod outer_loops;
mod params;
mod scheduler;
mod ulog;
mod vehicle;
