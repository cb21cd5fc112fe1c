//! # mission's integration tests, one test binary
//!
//! One binary instead of one per file: each separately linked test binary repeats the link and
//! the code generation of everything it uses from the dependencies (issue 13: the test command's
//! time). One module per former `tests/NAME.rs` (`cargo test -p mission --test all NAME::`
//! runs one); a new test file goes here and gets its `mod` line below (a file left in
//! `tests/` still runs, as its own binary). The shared test utilities stay in their own
//! directories (`tests/ekf_support/`, `tests/noisy_closed_loop_support/`).

#[path = "../ekf_support/mod.rs"]
mod ekf_support;
#[path = "../noisy_closed_loop_support/mod.rs"]
mod noisy_closed_loop_support;

mod closed_loop;
mod ekf_accuracy;
mod ekf_closed_loop;
mod fly_under_load;
mod fly_vs_run;
mod geofence_flight;
mod noisy_closed_loop_eso_choice;
mod noisy_closed_loop_injected;
mod plan_scenarios;
mod plans;
mod report;
mod scenario_files;
mod sensing;
mod sitl_external;
mod sweep;
mod swing_controller;
mod tlog;
