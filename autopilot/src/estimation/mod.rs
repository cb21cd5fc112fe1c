//! # State estimation
//!
//! - [`eso`]: linear extended state observers (paper 3.2), one per axis.
//! - [`cdkf`]: continuous–discrete Kalman filter for a swing angle and its rate (paper 3.1).

pub mod cdkf;
pub mod eso;
