//! # sim_bridge — the plant simulator
//!
//! Pure core (no sockets, clocks, threads or logging): the quadcopter + slung-payload
//! dynamics ([`model`]), the fixed-step integrator ([`integrator`]), rotors ([`rotor`]),
//! sensors with seeded noise ([`sensors`]), disturbances ([`disturbance`]), plant
//! parameters from TOML ([`params`]) and the assembled, steppable [`plant`].
//! The thin shell ([`link`], `main.rs`) speaks lockstep MAVLink HIL to the autopilot;
//! [`protocol`] serves PX4's and ArduPilot's own simulator interfaces on the same plant.
//!
//! Frames inside (paper convention, see `DESIGN.md`): inertial x forward (north), y left
//! (west), z up; body x forward, y left, z up; R = Rz(ψ)·Ry(θ)·Rx(φ) body → inertial.
//! Units SI.

pub mod battery;
pub mod command;
pub mod disturbance;
pub mod integrator;
pub mod link;
pub mod lockstep;
pub mod model;
pub mod noise;
pub mod params;
pub mod plant;
pub mod protocol;
pub mod rotor;
pub mod scenario;
pub mod sensors;
pub mod truth;
