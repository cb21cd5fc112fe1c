//! # Error-state EKF: position, velocity, attitude and sensor biases from raw sensors
//!
//! The autopilot's navigation filter (issue 9, part 3), shaped after PX4 EKF2 (delayed
//! fusion horizon, gated sequential fusion, resets, health flags) but written for this
//! stack: a pure struct, paper frames (inertial x north, y west, z up; body x fwd, y left,
//! z up), SI units, f64, no allocation after construction, deterministic.
//!
//! - [`params`]: the typed configuration ([`EkfParams`], PX4 `EKF2_*` names, table rows);
//! - [`math`]: vectors, rotations, quaternions;
//! - [`state`]: nominal state, 16-dimensional error state, covariance upkeep;
//! - [`predict`]: strapdown integration and the covariance prediction per filter update;
//! - [`fusion`]: measurement models (GNSS, baro, magnetic heading, mocap, constant
//!   position);
//! - [`filter`]: the core at the delayed horizon — gating, Joseph-form sequential fusion,
//!   resets;
//! - [`delay`]: the IMU and measurement rings of the delayed horizon;
//! - [`downsample`]: IMU intervals combined to the filter update rate (≈ 100 Hz, coning
//!   and sculling kept);
//! - [`output`]: the output predictor, the state at the IMU rate tracking the delayed core;
//! - [`align`]: the still ground alignment;
//! - [`health`]: statistics, flags, ESTIMATOR_STATUS;
//! - [`estimator`]: [`Ekf`], which joins them.

// Index loops read like the matrix equations they implement (P[i][j] += …).
#![allow(clippy::needless_range_loop)]

pub mod align;
pub mod delay;
pub mod downsample;
pub mod estimator;
pub mod filter;
pub mod fusion;
pub mod health;
pub mod math;
pub mod measurements;
pub mod output;
pub mod params;
pub mod predict;
pub mod state;

pub use estimator::{Ekf, EkfEstimate, InitialStd, Readiness};
pub use health::{EkfStatus, EstimatorReport};
pub use measurements::{BaroSample, GpsSample, MagSample, MocapSample};
pub use params::{EkfParamError, EkfParams, EKF_PARAMS};
pub use predict::ImuSample;
pub use state::NominalState;
