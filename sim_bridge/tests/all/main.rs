//! # sim_bridge's integration tests, one test binary
//!
//! One binary instead of one per file: each separately linked test binary repeats the link and
//! the code generation of everything it uses from the dependencies (issue 13: the test command's
//! time). One module per former `tests/NAME.rs` (`cargo test -p sim_bridge --test all NAME::`
//! runs one); a new test file goes here and gets its `mod` line below (a file left in
//! `tests/` still runs, as its own binary).

#[path = "../protocol_common/mod.rs"]
mod protocol_common;

mod disturbance;
mod hybrid;
mod lockstep;
mod params;
mod physics;
mod plant;
mod protocol_airframe;
mod protocol_ardupilot;
mod protocol_ardupilot_e2e;
mod protocol_px4_e2e;
mod protocol_px4_session;
mod reference_vectors;
mod rotor;
mod rotor_layouts;
mod sensors;
mod sensors_baro;
mod sensors_gps;
mod sensors_ideal;
mod sensors_imu;
mod sensors_mag;
mod sensors_mocap;
mod sensors_profiles;
mod sensors_wire;
