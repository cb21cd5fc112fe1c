//! # The end-to-end tests (real binaries over UDP), one test binary
//!
//! One binary instead of one per file: each separately linked test binary repeats the link and
//! the code generation of everything it uses from the dependencies (issue 13: the test command's
//! time). One module per former `tests/NAME.rs` (`cargo test -p e2e_tests --test all NAME::`
//! runs one); a new test file goes here and gets its `mod` line below (a file left in
//! `tests/` still runs, as its own binary).

#[path = "../common/mod.rs"]
mod common;
#[path = "../faults/mod.rs"]
mod faults;
#[path = "../gcs_wire/mod.rs"]
mod gcs_wire;

mod fault_failsafes;
mod fault_hil_link;
mod gcs_signing;
mod gcs_trust;
mod link_clock;
mod payload_kick;
mod sitl_e2e;
mod sitl_gps;
mod sitl_smoke;
