//! # autopilot — the slung-load flight stack
//!
//! Pure core (no sockets, clocks, threads or logging; time comes in as an argument):
//! estimators ([`estimation`]: ESO, CDKF), controllers ([`control`]: ADRC, PBC, attitude,
//! rate, mixer), the fixed-rate [`scheduler`], [`params`], and [`vehicle`], which joins them
//! with the commander, navigator, mission protocol and GCS services. The HIL wire contract
//! (messages, the paper ↔ NED/FRD conversions, geodesy, codec) is the `hil_wire` crate,
//! shared with the simulator. The thin shell ([`link`], the ULog writer thread in
//! [`ulog::sink`], `main.rs`) wraps them with MAVLink, tokio, threads and tracing; the ULog
//! encoder and flight log ([`ulog`]) are pure.
//!
//! Frames inside (paper convention, see `DESIGN.md`): inertial x forward (north), y left
//! (west), z up; body x forward, y left, z up; R = Rz(ψ)·Ry(θ)·Rx(φ). Units SI.

pub mod commander;
pub mod control;
pub mod estimation;
pub mod gcs;
pub mod link;
pub mod mission;
pub mod navigator;
pub mod params;
pub mod profile;
pub mod scheduler;
pub mod types;
pub mod ulog;
pub mod vehicle;
