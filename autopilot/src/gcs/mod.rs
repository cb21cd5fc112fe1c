//! # Ground-station services (pure): identity, telemetry streams, parameters, battery
//!
//! Inputs: decoded ground-station messages ([`InboundFrame`]) and one
//! [`VehicleSnapshot`] per control tick, with the simulation time. Outputs:
//! `(Destination, GcsOutbound)` pairs that `link::gcs_codec` encodes and
//! `link::gcs_socket` sends. No sockets, clocks or files here except [`persist`], which
//! the shell calls to load and save parameters, and [`saver`], the shell's thread that
//! runs those saves off the control loop.
//!
//! Files: [`messages`] (typed messages), [`identity`] (HEARTBEAT, AUTOPILOT_VERSION,
//! SYS_STATUS, EXTENDED_SYS_STATE, HOME_POSITION), [`telemetry`] (the snapshot and the
//! telemetry builders, the slung-load channel names), [`streams`] (rates on the sim
//! clock), [`params_service`] (the parameter protocol), [`persist`] (atomic parameter
//! file, QGC `.params`), [`battery`] (simulated battery), [`router`] ([`GcsServices`], the
//! one place messages are routed), [`forward`] (commands for the simulator component).
//!
//! Wiring in `main.rs` (sketch):
//! ```text
//! let mut gcs = GcsServices::new(&cfg.gcs);
//! let link = GcsLink::start(&cfg.link, GcsCodec::new(1, 1)).await?;      // link::gcs_socket
//! persist::load(&path, &mut registry)?;                                   // at start
//! // on every inbound frame:
//! let mut ctx = CoreContext { registry: &mut reg, commander: &mut cmdr,
//!                             mission: &mut mission, flight: Some(&mut flight) };
//! for (dest, msg) in gcs.on_message(now_sim_s, &frame, &mut ctx) { link.send(dest, &msg); }
//! if gcs.take_params_changed() { persist::save(&path, &reg, 1, 1)?; }
//! // every control tick:
//! gcs.forward_mission(&mission.poll(now)); for t in cmd_out.status.iter() { gcs.push_status(*t) }
//! for (dest, msg) in gcs.poll(now_sim_s, &snapshot, &reg) { link.send(dest, &msg); }
//! ```

pub mod battery;
pub mod forward;
pub mod identity;
pub mod messages;
pub mod params_service;
pub mod persist;
pub mod preflight;
pub mod router;
pub mod saver;
pub mod streams;
pub mod telemetry;

pub use battery::{Battery, BatteryParams};
pub use messages::{Destination, GcsInbound, GcsOutbound, InboundFrame};
pub use params_service::{ParamHost, ParamsService};
pub use router::{CoreContext, GcsServices, VehicleContext};
pub use streams::{StreamRates, Streams};
pub use telemetry::{SensorBits, VehicleSnapshot};

use hil_wire::GeoOrigin;
use serde::{Deserialize, Serialize};

/// Configuration of the GCS services.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GcsConfig {
    /// Our MAVLink system id. Default 1.
    pub system_id: u8,
    /// Our MAVLink component id. Default 1 (MAV_COMP_ID_AUTOPILOT1).
    pub component_id: u8,
    /// Geodetic position of the local origin (GLOBAL_POSITION_INT, GPS_RAW_INT,
    /// HOME_POSITION). Default PX4 SITL's home, 47.397742 N 8.545594 E 488 m.
    pub origin: GeoOrigin,
    /// Satellites reported in GPS_RAW_INT. Default 12.
    pub satellites: u8,
    /// Default stream rates, Hz.
    pub streams: StreamRates,
    /// PARAM_VALUE pace during a PARAM_REQUEST_LIST, per simulated second. Default 250.
    pub param_rate_hz: f64,
    /// At most this many PARAM_VALUEs per poll per list. Default 8.
    pub param_max_per_poll: usize,
    /// Simulated battery.
    pub battery: BatteryParams,
}

impl Default for GcsConfig {
    fn default() -> Self {
        Self {
            system_id: 1,
            component_id: 1,
            origin: GeoOrigin::default(),
            satellites: 12,
            streams: StreamRates::default(),
            param_rate_hz: 250.0,
            param_max_per_poll: 8,
            battery: BatteryParams::default(),
        }
    }
}
