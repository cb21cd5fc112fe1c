//! # ULog flight logs (PX4's format), one file per arming
//!
//! - [`encode`]: the pure ULog encoder (header, flag bits, formats, info, parameters,
//!   subscriptions, data, logged strings, dropouts, sync), byte for byte as the PX4 spec.
//! - [`topics`]: the logged topics (PX4's names, NED/FRD frames; ours: `payload_swing`,
//!   `eso_disturbance`, `controller_outer`) and how one control tick fills them.
//! - [`logger`]: the pure flight log: opens at arming, writes the topics at their rates,
//!   parameter changes and STATUSTEXTs, closes after disarming; hands out byte chunks.
//! - [`sink`] (shell): the `ulog-writer` thread behind a bounded queue (drop-and-count with
//!   a dropout mark, never blocking the control loop) and the [`sink::Recorder`] `main.rs`
//!   drives.
//!
//! Read the files with pyulog (`ulog_info`, `ulog_params`), PlotJuggler or Flight Review.

pub mod encode;
pub mod logger;
pub mod sink;
pub mod topics;

pub use logger::{FlightLog, LogConfig, Transition};
pub use sink::Recorder;
