//! # Controllers
//!
//! - [`adrc`]: ESO-based active disturbance rejection outer loop (paper 3.2.1, 3.2.2).
//! - [`pbc`]: passivity-based outer loop (paper eqs. 34–35, corrected per ERRATA).
//! - [`attitude`]: angle loop (λθ) → body-rate setpoint (paper 3.3).
//! - [`rate`]: rate loop (λω) → body torques τ = I(−λω e_ω + ω̇_d) (paper 3.3).
//! - [`mixer`]: inverse of eqs. 16–19 → four rotor thrusts, with saturation.
//! - [`swing`]: swing-damping LQR outer loop (`CTRL_OUTER = 2`); [`swing_design`] its
//!   design model and Riccati solution (gains from m_Q, m_l, l, g, λθ, λω, T);
//!   [`swing_limits`] the physical lower bound on the time to remove a swing;
//!   [`swing_transfer`] the bumpless transfer at a switch to or from it.

pub mod adrc;
pub mod attitude;
pub mod mixer;
pub mod pbc;
pub mod rate;
pub mod swing;
pub mod swing_design;
pub mod swing_limits;
pub mod swing_transfer;
