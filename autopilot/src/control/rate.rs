//! # Rate loop: body-rate error → body torques (paper 3.3)
//!
//! Inputs: measured body rates ω = [ω_x, ω_y, ω_z] (rad/s, body frame x fwd, y left, z up),
//! the setpoint ω_d and its feed-forward derivative ω̇_d from
//! [`crate::control::attitude`].
//! Output: body torques τ = [τ_x, τ_y, τ_z], N·m, for the mixer.
//!
//! Paper 3.3: e_ω = ω − ω_d, prescribed decay ė_ω = −λω e_ω, hence
//! τ = I (−λω e_ω + ω̇_d) per axis with the diagonal inertia of Table 1 (ERRATA eq. 24:
//! I_yy ω̇_y = τ_y). The gyroscopic term ω × Iω is not compensated, as in the paper; it is
//! zero in the x–z plane and second order in the rates elsewhere.
//! The loop is stateless, so it needs no dt and no reset.

use serde::{Deserialize, Serialize};

/// Rate-loop settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RateConfig {
    /// Rate-error decay rate λω, 1/s. Default 5 (Tables 4 and 5).
    pub lambda_omega: f64,
    /// Diagonal body inertia [I_xx, I_yy, I_zz], kg·m². Default [1.367e-2, 1.367e-2, 2.586e-2]
    /// (Table 1).
    pub inertia_kg_m2: [f64; 3],
}

impl Default for RateConfig {
    fn default() -> Self {
        Self {
            lambda_omega: 5.0,
            inertia_kg_m2: [1.367e-2, 1.367e-2, 2.586e-2],
        }
    }
}

/// The rate loop for the three body axes.
#[derive(Debug, Clone, PartialEq)]
pub struct RateController {
    cfg: RateConfig,
}

impl RateController {
    /// A rate loop with the given settings.
    pub fn new(cfg: &RateConfig) -> Self {
        Self { cfg: *cfg }
    }

    /// Current settings.
    pub fn config(&self) -> &RateConfig {
        &self.cfg
    }

    /// Replace the settings (live tuning).
    pub fn set_config(&mut self, cfg: &RateConfig) {
        self.cfg = *cfg;
    }

    /// Set only λω (the scheduler picks it per outer controller).
    pub fn set_lambda_omega(&mut self, lambda_omega: f64) {
        self.cfg.lambda_omega = lambda_omega;
    }

    /// τ = I(−λω (ω − ω_d) + ω̇_d), N·m.
    pub fn step(
        &self,
        body_rate_rad_s: [f64; 3],
        rate_sp_rad_s: [f64; 3],
        rate_sp_dot_rad_s2: [f64; 3],
    ) -> [f64; 3] {
        let lam = self.cfg.lambda_omega;
        let mut tau = [0.0; 3];
        for (i, t) in tau.iter_mut().enumerate() {
            let e_w = body_rate_rad_s[i] - rate_sp_rad_s[i];
            *t = self.cfg.inertia_kg_m2[i] * (-lam * e_w + rate_sp_dot_rad_s2[i]);
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_is_inertia_times_prescribed_acceleration() {
        // Given ω = ω_d, Then τ = I ω̇_d; given only a rate error, Then τ = −I λω e_ω.
        let r = RateController::new(&RateConfig::default());
        let t = r.step([1.0; 3], [1.0; 3], [2.0, 3.0, 4.0]);
        assert_eq!(t, [2.0 * 1.367e-2, 3.0 * 1.367e-2, 4.0 * 2.586e-2]);
        let t = r.step([0.0, 0.5, 0.0], [0.0; 3], [0.0; 3]);
        assert_eq!(t, [0.0, -5.0 * 0.5 * 1.367e-2, 0.0]);
    }
}
