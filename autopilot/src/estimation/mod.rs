//! # State estimation
//!
//! - [`eso`]: linear extended state observers (paper 3.2), one per axis.
//! - [`eso_reduced`]: the reduced-order ESO on a measured (estimated) velocity, used when the
//!   controllers fly on a state estimate instead of the exact state.
//! - [`cdkf`]: continuous–discrete Kalman filter for a swing angle and its rate (paper 3.1).
//! - [`swing_estimator`]: cable direction and rate from the accelerometer (no swing sensor
//!   needed), fused with the swing sensor when present (`SWING_SRC`).
//! - [`ekf`]: the error-state navigation EKF (position, velocity, attitude, IMU and baro
//!   biases from IMU, GNSS, baro, magnetometer and motion capture).
//! - [`navigation`]: the front-end that turns simulator frames into the state the
//!   controllers fly (exact odometry passed through, raw sensors through the EKF).

pub mod cdkf;
pub mod ekf;
pub mod eso;
pub mod eso_reduced;
pub mod navigation;
pub mod swing_estimator;
