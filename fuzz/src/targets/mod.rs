//! # The fuzz targets (see the crate docs); one module per input.

pub mod commander;
pub mod files;
pub mod gcs_codec;
pub mod gcs_router;
pub mod hil;
pub mod mission_protocol;
pub mod params_service;

use crate::Target;

/// Every target.
pub const ALL: &[Target] = &[
    Target {
        name: "gcs_codec_datagram",
        about: "GCS codec, UDP datagrams",
        run: gcs_codec::datagram,
    },
    Target {
        name: "gcs_codec_stream",
        about: "GCS codec, TCP byte streams",
        run: gcs_codec::stream,
    },
    Target {
        name: "gcs_router",
        about: "codec + router + services of the vehicle, multi-GCS sessions",
        run: gcs_router::router,
    },
    Target {
        name: "mission_protocol",
        about: "mission protocol state machine",
        run: mission_protocol::protocol,
    },
    Target {
        name: "params_service",
        about: "parameter service",
        run: params_service::service,
    },
    Target {
        name: "commander_command",
        about: "command handler of the commander",
        run: commander::handler,
    },
    Target {
        name: "scenario_toml",
        about: "scenario TOML reader",
        run: files::scenario,
    },
    Target {
        name: "plant_toml",
        about: "plant TOML reader",
        run: files::plant,
    },
    Target {
        name: "plan_json",
        about: "QGC .plan reader",
        run: files::plan_json,
    },
    Target {
        name: "plan_wpl",
        about: "QGC WPL 110 reader",
        run: files::plan_wpl,
    },
    Target {
        name: "params_file",
        about: ".params reader",
        run: files::params_file,
    },
    Target {
        name: "hil_sensor_decode",
        about: "autopilot's HIL decoder (simulator datagrams)",
        run: hil::sensor_decode,
    },
    Target {
        name: "hil_actuator_decode",
        about: "simulator's HIL decoder (autopilot datagrams)",
        run: hil::actuator_decode,
    },
    Target {
        name: "hil_frame_sync",
        about: "autopilot's frame clock (reordering, restarts, absurd times)",
        run: hil::frame_sync,
    },
    Target {
        name: "hil_lockstep",
        about: "simulator's pacing state machine (both pacings)",
        run: hil::lockstep,
    },
];
