//! # Other autopilots' simulator interfaces: PX4 (`--protocol px4`) and ArduPilot
//! (`--protocol ardupilot`)
//!
//! `sim_bridge` speaks three simulator interfaces over the same plant (the 8-DOF quadcopter
//! with its cable-slung payload, rotors, sensors, disturbances):
//!
//! | `--protocol` | peer | transport | wire | pacing |
//! |---|---|---|---|---|
//! | `ours` (default) | our `autopilot` | UDP 4560 | `hil_wire` (its crate docs) | [`crate::lockstep`] |
//! | `px4` | PX4 SITL's `simulator_mavlink` | TCP 4560, PX4 connects | HIL_SENSOR, HIL_GPS, HIL_STATE_QUATERNION ↔ HEARTBEAT, HIL_ACTUATOR_CONTROLS, SET_MESSAGE_INTERVAL | [`px4_session`] |
//! | `ardupilot` | ArduPilot SITL's JSON backend | UDP 9002, ArduPilot sends first | binary servo packets ↔ JSON state lines | [`ardupilot_session`] |
//!
//! Pure parts (state machines, codecs, PWM mapping, the JSON writer, the airframe tables)
//! are plain structs with tests; the sockets are the thin [`px4_shell`] and
//! [`ardupilot_shell`]. The in-house path does not use this module except [`trace`].
//!
//! - [`airframe`]: `--frame x|plus|plus-rev`, motor order per autopilot, the plant's rotor
//!   layout for it, and the parameters each autopilot needs to fly this plant.
//! - [`px4_session`], [`px4_shell`], [`ground_truth`]: PX4.
//! - [`ardupilot_servo`], [`ardupilot_json`], [`ardupilot_session`], [`ardupilot_shell`]:
//!   ArduPilot.
//! - [`payload_telemetry`], [`telemetry_link`]: `--payload-telemetry ADDR`, the payload's
//!   swing and tension as MAVLink for a ground station (neither autopilot knows the cable).
//! - [`trace`]: `--trace FILE` for every protocol (per session for PX4 and ArduPilot).
//!
//! What cannot be checked without the real binaries is listed in the README ("Flying PX4 or
//! ArduPilot on the slung-load plant").

pub mod airframe;
pub mod ardupilot_json;
pub mod ardupilot_servo;
pub mod ardupilot_session;
pub mod ardupilot_shell;
pub mod ground_truth;
pub mod payload_telemetry;
pub mod px4_session;
pub mod px4_shell;
pub mod telemetry_link;
pub mod trace;

/// Which simulator interface `sim_bridge` serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Protocol {
    /// Our `autopilot` over `hil_wire` (UDP 4560).
    #[default]
    Ours,
    /// PX4 SITL's `simulator_mavlink` (TCP 4560).
    Px4,
    /// ArduPilot SITL's JSON backend (UDP 9002).
    Ardupilot,
}

impl Protocol {
    /// The `--protocol` name.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Ours => "ours",
            Protocol::Px4 => "px4",
            Protocol::Ardupilot => "ardupilot",
        }
    }

    /// The default `--bind` address.
    pub fn default_bind(self) -> std::net::SocketAddr {
        let port = match self {
            Protocol::Ours | Protocol::Px4 => 4560,
            Protocol::Ardupilot => 9002,
        };
        std::net::SocketAddr::from(([127, 0, 0, 1], port))
    }
}

impl std::fmt::Display for Protocol {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
