//! # Swing-damping outer loop: the design model and the LQR gains (configuration time)
//!
//! Inputs: the physical parameters ([`SwingPlant`]: m_Q, m_l, l, g — `VEH_MASS`,
//! `PAY_MASS`, `PAY_CABLE_LEN`, `VEH_GRAVITY`), the nested angle/rate loops
//! ([`InnerLoops`]: λθ, λω, the control period T) and the weights ([`SwingWeights`], Bryson
//! tolerances). Output: [`SwingDesign`], the state-feedback gain K of one horizontal axis
//! (the other axis is the same by symmetry) and the closed-loop poles it gives.
//! Pure: nalgebra only, no allocation after construction; run again whenever a parameter
//! changes, so a new payload or cable retunes the loop.
//!
//! ## Design model (one horizontal axis, linearised about hover, u1 = (m_Q + m_l) g)
//! State s = [e, ė, α, α̇, β, β̇]:
//! - e = x_Q − x_r: vehicle position error (m), ė its rate (m/s);
//! - α: swing angle seen along that axis — the payload sits l·α behind the vehicle
//!   (x axis: α = −c_x ≈ φ_l; y axis: α = −c_y ≈ −θ_l, with c the unit cable vector from
//!   the vehicle to the payload); α̇ its rate;
//! - β: thrust tilt along that axis, the horizontal thrust acceleration per unit g
//!   ([`crate::control::adrc::horizontal_from_tilt`]; x axis β = θ at ψ = 0), β̇ its rate.
//!
//! From the ERRATA closed-form longitudinal model with sin → identity, cos → 1:
//! - ë = g·(M/m_Q)·β − g·(m_l/m_Q)·α          (M = m_Q + m_l; centre of mass: M ẍ_c = M g β)
//! - α̈ = ω²·(β − α),  ω² = M g / (m_Q l)       (ERRATA eq. 28; 4.46 rad/s for Table 1)
//! - β̈ = τ / I: the nested loops of paper 3.3 with the kinematic feed-forward are modelled
//!   exactly as they run — the angular acceleration held over each period T is
//!   u_k = −(λθ + λω)·β̇_k − λθλω·(β_k − β_d,k) (continuous poles −λθ, −λω).
//!
//! The plant (e … β̇, input u) is discretised with a zero-order hold over T (matrix
//! exponential), the inner-loop law closes it, leaving x_{k+1} = Φ x_k + Γ β_d,k with the
//! outer loop's tilt command β_d as the input. So the outer loop is designed **knowing the
//! inner-loop bandwidth**: the tilt cannot follow faster than λθ, λω allow, and the gains
//! account for it.
//!
//! ## Gains: discrete LQR
//! β_d = −K s minimises Σ sᵀQs + r β_d² with Q = diag(1/e_tol², 1/ė_tol², 1/α_tol²,
//! 1/α̇_tol², 0, 0) and r = 1/β_tol² (Bryson's rule: each tolerance is the size of that
//! quantity one is willing to trade against the others).
//!
//! ## Weights that follow the payload ([`SwingWeights::scaled_for`])
//! The tolerances (`SWING_*_TOL`) are those of the reference payload of Table 1 (m_l = 0.5
//! kg on l = 0.7 m under m_Q = 1.2 kg: mass ratio μ_ref = m_l/M = 0.294, swing frequency
//! ω_ref = 4.46 rad/s). For another payload each is rescaled before the Riccati solution
//! by a power law in l/l_ref and μ/μ_ref ([`SCALING`]), the velocity tolerance also by
//! (ω/ω_ref)^2.33 and the swing rate by ω/ω_ref (the pendulum's own time scale). Pure time
//! scaling (every length ∝ l, every rate ∝ ω) would keep the closed loop identical in the
//! pendulum's units, but the Case 1 excursion then grows ∝ l (the payload starts l·sin 30°
//! out: 2.14 × the nominal at l = 1.5 m), beyond the 2 ×. The rule was fitted
//! (seeded random search, `mission/examples/swing_tune.rs`) on the 4 × 4 robustness grid of
//! the tests (0.25–1 kg × 0.5–1.5 m, the true payload changed with the assumed one),
//! together with the reference tolerances, the position weight's centre-of-mass share
//! (`SWING_POS_COM`) and the amplitude schedule of [`crate::control::swing`]
//! (`SWING_FINE_*`), scoring the worst grid figure over its nominal value (swing < 2° and
//! < 0.5°, x settle, Case 1 x peak, and the settle below 1.7°, so that no figure rests on a
//! rebound that stops just under 2°) while the nominal figures keep a margin to the issue's
//! targets. Measured (tests): every figure within 1.75 × nominal except the Case 1 x peak on
//! the l = 1.5 m column, 2.01–2.13 × (the swing times there ≤ 1.7 ×); before this rule
//! (lengths ∝ l^0.69, swing ∝ μ^1.09, no schedule) 2.28 × on that column, with pure time
//! scaling 2.57 ×. A free search of the weights at (1 kg, 1.5 m) alone reached 2.01 ×:
//! a linear law finds no way to spend the unused time budget there on a smaller excursion
//! (the energy a pivot excursion X removes per cycle is ∮ T_h dx ≤ 4 m_l g α X, so a
//! time-optimal, bang-bang-like pivot motion would do better; that needs a constrained
//! law such as MPC, not a weight).
//! The discrete algebraic Riccati
//! equation is solved with the structure-preserving doubling algorithm (quadratic
//! convergence, no eigen-decomposition), and the solution checked by its residual. LQR
//! full-state feedback has a guaranteed gain margin of [½, ∞) and 60° phase margin at the
//! tilt-command input (continuous-time result; the discrete design at T = 4 ms keeps most
//! of it — [`SwingDesign::gain_margin_low`] reports the measured lower margin).

use nalgebra::{SMatrix, SVector};
use thiserror::Error;

/// Number of design states per axis.
pub const N_STATES: usize = 6;

type Mat6 = SMatrix<f64, N_STATES, N_STATES>;
type Vec6 = SVector<f64, N_STATES>;

/// The physical parameters the design uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingPlant {
    /// Vehicle mass m_Q, kg (`VEH_MASS`).
    pub quad_mass_kg: f64,
    /// Payload mass m_l, kg (`PAY_MASS`; 0 = no payload).
    pub payload_mass_kg: f64,
    /// Cable length l, m (`PAY_CABLE_LEN`).
    pub cable_length_m: f64,
    /// g, m/s² (`VEH_GRAVITY`).
    pub gravity_m_s2: f64,
}

impl Default for SwingPlant {
    fn default() -> Self {
        Self {
            quad_mass_kg: 1.2,
            payload_mass_kg: 0.5,
            cable_length_m: 0.7,
            gravity_m_s2: 9.81,
        }
    }
}

impl SwingPlant {
    /// m_Q + m_l, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.quad_mass_kg + self.payload_mass_kg
    }

    /// Small-swing frequency with the vehicle free, ω = √(M g / (m_Q l)), rad/s (ERRATA).
    pub fn swing_frequency_rad_s(&self) -> f64 {
        (self.total_mass_kg() * self.gravity_m_s2 / (self.quad_mass_kg * self.cable_length_m))
            .sqrt()
    }
}

/// The nested angle and rate loops the outer loop drives, and the period they run at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerLoops {
    /// Angle-loop decay λθ, 1/s.
    pub lambda_theta: f64,
    /// Rate-loop decay λω, 1/s.
    pub lambda_omega: f64,
    /// Control period T, s.
    pub period_s: f64,
}

/// Bryson tolerances of the LQR weights (all > 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingWeights {
    /// Position error tolerance, m.
    pub position_m: f64,
    /// Velocity error tolerance, m/s.
    pub velocity_m_s: f64,
    /// Swing-angle tolerance, rad.
    pub swing_rad: f64,
    /// Swing-rate tolerance, rad/s.
    pub swing_rate_rad_s: f64,
    /// Tilt-command tolerance, rad.
    pub tilt_rad: f64,
    /// k: the position and velocity tolerances bound e − k·μ·l·α and ė − k·μ·l·α̇ (0: the
    /// vehicle, 1: the centre of mass of vehicle and payload; μ = m_l/M). Dimensionless,
    /// not rescaled.
    pub com_fraction: f64,
}

/// The reference payload of the tolerances: Table 1 (m_Q 1.2 kg, m_l 0.5 kg, l 0.7 m).
pub const REFERENCE_PAYLOAD: SwingPlant = SwingPlant {
    quad_mass_kg: 1.2,
    payload_mass_kg: 0.5,
    cable_length_m: 0.7,
    gravity_m_s2: 9.81,
};
/// Exponents of the payload rule of [`SwingWeights::scaled_for`] (module header): each
/// tolerance is its reference value × (l/l_ref)^a × (μ/μ_ref)^b (× (ω/ω_ref)^c for rates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalingExponents {
    /// Position and velocity tolerances: cable-length exponent.
    pub length: f64,
    /// Position tolerance: mass-ratio exponent.
    pub position_mass: f64,
    /// Velocity tolerance: swing-frequency exponent.
    pub velocity_rate: f64,
    /// Velocity tolerance: mass-ratio exponent.
    pub velocity_mass: f64,
    /// Swing angle and rate tolerances: mass-ratio exponent.
    pub swing_mass: f64,
    /// Swing angle and rate tolerances: cable-length exponent.
    pub swing_length: f64,
    /// Tilt tolerance: cable-length exponent.
    pub tilt_length: f64,
    /// Tilt tolerance: mass-ratio exponent.
    pub tilt_mass: f64,
}

/// The fitted payload rule (module header; `mission/examples/swing_tune.rs`).
pub const SCALING: ScalingExponents = ScalingExponents {
    length: -0.2028,
    position_mass: 0.3404,
    velocity_rate: 2.3321,
    velocity_mass: -0.669,
    swing_mass: 0.6435,
    swing_length: -0.8303,
    tilt_length: -0.9776,
    tilt_mass: 0.1389,
};
/// Smallest mass ratio used in the scaling (a massless payload keeps finite weights).
const MASS_RATIO_FLOOR: f64 = 0.02;

impl SwingWeights {
    /// The tolerances for `plant`, from these reference-payload tolerances (module header).
    pub fn scaled_for(&self, plant: &SwingPlant) -> Self {
        let reference = SwingPlant {
            gravity_m_s2: plant.gravity_m_s2,
            ..REFERENCE_PAYLOAD
        };
        let mu = |p: &SwingPlant| (p.payload_mass_kg / p.total_mass_kg()).max(MASS_RATIO_FLOOR);
        let e = &SCALING;
        let lr = plant.cable_length_m / reference.cable_length_m;
        let mr = mu(plant) / mu(&reference);
        let rate = plant.swing_frequency_rad_s() / reference.swing_frequency_rad_s();
        let length = lr.powf(e.length);
        let swing = mr.powf(e.swing_mass) * lr.powf(e.swing_length);
        Self {
            position_m: self.position_m * length * mr.powf(e.position_mass),
            velocity_m_s: self.velocity_m_s
                * length
                * rate.powf(e.velocity_rate)
                * mr.powf(e.velocity_mass),
            swing_rad: self.swing_rad * swing,
            swing_rate_rad_s: self.swing_rate_rad_s * rate * swing,
            tilt_rad: self.tilt_rad * lr.powf(e.tilt_length) * mr.powf(e.tilt_mass),
            com_fraction: self.com_fraction,
        }
    }

    /// The state weight Q and the input weight r for `plant`: Q = Tᵀ diag(1/tol²) T with T
    /// the map s ↦ [e − kμlα, ė − kμlα̇, α, α̇, β, β̇] (k = `com_fraction`).
    pub fn matrices(&self, plant: &SwingPlant) -> (Mat6, f64) {
        let w = |tol: f64| 1.0 / (tol * tol);
        let diag = Mat6::from_diagonal(&Vec6::from_column_slice(&[
            w(self.position_m),
            w(self.velocity_m_s),
            w(self.swing_rad),
            w(self.swing_rate_rad_s),
            0.0,
            0.0,
        ]));
        let mu = plant.payload_mass_kg / plant.total_mass_kg();
        let mut t = Mat6::identity();
        t[(0, 2)] = -self.com_fraction * mu * plant.cable_length_m;
        t[(1, 3)] = -self.com_fraction * mu * plant.cable_length_m;
        (t.transpose() * diag * t, w(self.tilt_rad))
    }
}

/// Why no gain could be designed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum DesignError {
    /// A model value, loop gain, period or weight is not finite and positive.
    #[error("swing design: {field} must be finite and > 0, got {value}")]
    NotPositive {
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A weight that may be of any sign is not finite.
    #[error("swing design: {field} must be finite, got {value}")]
    NotFinite {
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The amplitude schedule is not ordered (factor ≥ 1, 0 ≤ low < high).
    #[error("swing design: schedule needs fine factor >= 1 and 0 <= low < high amplitude, got {fine_factor}, {low_rad}, {high_rad}")]
    Schedule {
        /// Fine-gain factor.
        fine_factor: f64,
        /// Low amplitude, rad.
        low_rad: f64,
        /// High amplitude, rad.
        high_rad: f64,
    },
    /// The Riccati iteration did not converge (should not happen for valid inputs).
    #[error("swing design: the Riccati equation did not converge (residual {residual:e})")]
    Riccati {
        /// Relative residual reached.
        residual: f64,
    },
    /// The resulting closed loop is not stable (should not happen for valid inputs).
    #[error("swing design: closed loop not stable (spectral radius {radius})")]
    Unstable {
        /// Largest |eigenvalue| of Φ − ΓK.
        radius: f64,
    },
}

/// A designed gain and what it does on the design model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingDesign {
    /// β_d = −K·[e, ė, α, α̇, β, β̇].
    pub gain: [f64; N_STATES],
    /// Closed-loop poles as continuous-time equivalents ln(z)/T, (re, im) in 1/s, sorted
    /// by real part (slowest first).
    pub poles: [(f64, f64); N_STATES],
    /// Small-swing frequency ω of the model, rad/s.
    pub swing_frequency_rad_s: f64,
    /// The smallest loop-gain factor (< 1) at the tilt-command input that keeps the
    /// design model stable, found by bisection (LQR: ≤ 0.5 in continuous time).
    pub gain_margin_low: f64,
}

impl SwingDesign {
    /// The slowest decay rate of the closed loop, 1/s (−max Re of the poles).
    pub fn slowest_decay_1_s(&self) -> f64 {
        -self.poles[0].0
    }
}

fn check_positive(field: &'static str, value: f64) -> Result<(), DesignError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DesignError::NotPositive { field, value })
    }
}

/// The continuous plant (e … β̇) with the angular acceleration u as input.
pub fn continuous_model(p: &SwingPlant) -> (Mat6, Vec6) {
    let g = p.gravity_m_s2;
    let mq = p.quad_mass_kg;
    let m = p.total_mass_kg();
    let w2 = p.swing_frequency_rad_s().powi(2);
    let mut a = Mat6::zeros();
    a[(0, 1)] = 1.0;
    a[(1, 2)] = -g * p.payload_mass_kg / mq;
    a[(1, 4)] = g * m / mq;
    a[(2, 3)] = 1.0;
    a[(3, 2)] = -w2;
    a[(3, 4)] = w2;
    a[(4, 5)] = 1.0;
    let mut b = Vec6::zeros();
    b[5] = 1.0;
    (a, b)
}

/// Zero-order-hold discretisation of ẋ = A x + B u over `t`: (Φ, Γ) from the exponential of
/// the augmented matrix [[A, B], [0, 0]]·t.
pub fn zero_order_hold(a: &Mat6, b: &Vec6, t: f64) -> (Mat6, Vec6) {
    let mut aug = SMatrix::<f64, 7, 7>::zeros();
    aug.fixed_view_mut::<6, 6>(0, 0).copy_from(&(a * t));
    aug.fixed_view_mut::<6, 1>(0, 6).copy_from(&(b * t));
    let e = aug.exp();
    (
        e.fixed_view::<6, 6>(0, 0).into_owned(),
        e.fixed_view::<6, 1>(0, 6).into_owned(),
    )
}

/// The sampled-data outer-loop model x_{k+1} = Φ x_k + Γ β_d,k: the plant held over T with
/// the inner-loop law u_k = −(λθ + λω) β̇_k − λθλω (β_k − β_d,k).
pub fn outer_loop_model(p: &SwingPlant, inner: &InnerLoops) -> (Mat6, Vec6) {
    let (a, b) = continuous_model(p);
    let (ad, bd) = zero_order_hold(&a, &b, inner.period_s);
    let lt = inner.lambda_theta;
    let lw = inner.lambda_omega;
    let mut f = SMatrix::<f64, 1, N_STATES>::zeros();
    f[4] = -lt * lw;
    f[5] = -(lt + lw);
    (ad + bd * f, bd * (lt * lw))
}

/// Solves the discrete algebraic Riccati equation P = AᵀPA − AᵀPB(r + BᵀPB)⁻¹BᵀPA + Q by
/// the structure-preserving doubling algorithm (Chu et al. 2004): A₀ = A, G₀ = B r⁻¹ Bᵀ,
/// H₀ = Q; W = I + G H; A⁺ = A W⁻¹ A, G⁺ = G + A W⁻¹ G Aᵀ, H⁺ = H + Aᵀ H W⁻¹ A; H → P.
/// Returns P and the relative residual of the equation.
pub fn solve_dare(a: &Mat6, b: &Vec6, q: &Mat6, r: f64) -> Option<(Mat6, f64)> {
    let mut ak = *a;
    let mut gk = b * b.transpose() / r;
    let mut hk = *q;
    for _ in 0..60 {
        let w = Mat6::identity() + gk * hk;
        let w_inv = w.try_inverse()?;
        let a_next = ak * w_inv * ak;
        let g_next = gk + ak * w_inv * gk * ak.transpose();
        let h_next = hk + ak.transpose() * hk * w_inv * ak;
        let change = (h_next - hk).norm() / h_next.norm().max(1e-300);
        ak = a_next;
        gk = g_next;
        hk = 0.5 * (h_next + h_next.transpose());
        if change < 1e-13 {
            break;
        }
    }
    let p = hk;
    let bp = b.transpose() * p;
    let s = r + (bp * b)[0];
    let k = (bp * a) / s;
    let res = a.transpose() * p * a - a.transpose() * p * b * k + q - p;
    let rel = res.norm() / p.norm().max(1e-300);
    Some((p, rel))
}

fn spectral_radius(m: &Mat6) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// Designs the gain of one horizontal axis; `weights` are the reference-payload tolerances
/// ([`SwingWeights::scaled_for`] adapts them to `plant`).
pub fn design(
    plant: &SwingPlant,
    inner: &InnerLoops,
    weights: &SwingWeights,
) -> Result<SwingDesign, DesignError> {
    check_positive("quad_mass_kg", plant.quad_mass_kg)?;
    check_positive("cable_length_m", plant.cable_length_m)?;
    check_positive("gravity_m_s2", plant.gravity_m_s2)?;
    if !(plant.payload_mass_kg.is_finite() && plant.payload_mass_kg >= 0.0) {
        return Err(DesignError::NotPositive {
            field: "payload_mass_kg",
            value: plant.payload_mass_kg,
        });
    }
    check_positive("lambda_theta", inner.lambda_theta)?;
    check_positive("lambda_omega", inner.lambda_omega)?;
    check_positive("period_s", inner.period_s)?;
    check_positive("position_m", weights.position_m)?;
    check_positive("velocity_m_s", weights.velocity_m_s)?;
    check_positive("swing_rad", weights.swing_rad)?;
    check_positive("swing_rate_rad_s", weights.swing_rate_rad_s)?;
    check_positive("tilt_rad", weights.tilt_rad)?;
    if !weights.com_fraction.is_finite() {
        return Err(DesignError::NotFinite {
            field: "com_fraction",
            value: weights.com_fraction,
        });
    }

    let (phi, gamma) = outer_loop_model(plant, inner);
    let (q, r) = weights.scaled_for(plant).matrices(plant);
    let (p, residual) = solve_dare(&phi, &gamma, &q, r).ok_or(DesignError::Riccati {
        residual: f64::INFINITY,
    })?;
    if residual.is_nan() || residual >= 1e-8 {
        return Err(DesignError::Riccati { residual });
    }
    let gp = gamma.transpose() * p;
    let k = (gp * phi) / (r + (gp * gamma)[0]);
    let closed = phi - gamma * k;
    let radius = spectral_radius(&closed);
    if radius.is_nan() || radius >= 1.0 {
        return Err(DesignError::Unstable { radius });
    }
    let t = inner.period_s;
    let mut poles = [(0.0, 0.0); N_STATES];
    for (slot, z) in poles.iter_mut().zip(closed.complex_eigenvalues().iter()) {
        let s = z.ln() / t;
        *slot = (s.re, s.im);
    }
    poles.sort_by(|a, b| b.0.total_cmp(&a.0).then(b.1.total_cmp(&a.1)));
    // Lower gain margin: the smallest factor κ ∈ (0, 1] with Φ − κΓK stable (bisection on
    // the boundary between κ = 1, stable, and κ → 0, the open loop, marginal at best).
    let stable = |kappa: f64| spectral_radius(&(phi - gamma * k * kappa)) < 1.0;
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let mut gain = [0.0; N_STATES];
    gain.copy_from_slice(k.as_slice());
    Ok(SwingDesign {
        gain,
        poles,
        swing_frequency_rad_s: plant.swing_frequency_rad_s(),
        gain_margin_low: hi,
    })
}

/// Checks that every blend c·K_coarse + (1 − c)·K_fine, c ∈ [0, 1] in steps of 1/16,
/// stabilises the design model (a frozen-gain check of the amplitude schedule; the two ends
/// are LQR gains, stable by construction).
pub fn check_blends(
    plant: &SwingPlant,
    inner: &InnerLoops,
    coarse: &[f64; N_STATES],
    fine: &[f64; N_STATES],
) -> Result<(), DesignError> {
    let (phi, gamma) = outer_loop_model(plant, inner);
    for j in 0..=16 {
        let c = j as f64 / 16.0;
        let k = SMatrix::<f64, 1, N_STATES>::from_fn(|_, i| c * coarse[i] + (1.0 - c) * fine[i]);
        let radius = spectral_radius(&(phi - gamma * k));
        if radius.is_nan() || radius >= 1.0 {
            return Err(DesignError::Unstable { radius });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inner() -> InnerLoops {
        InnerLoops {
            lambda_theta: 10.0,
            lambda_omega: 5.0,
            period_s: 0.004,
        }
    }

    fn weights() -> SwingWeights {
        SwingWeights {
            position_m: 0.4,
            velocity_m_s: 0.9,
            swing_rad: 0.23,
            swing_rate_rad_s: 8.0,
            tilt_rad: 1.0,
            com_fraction: 0.0,
        }
    }

    #[test]
    fn model_has_the_free_vehicle_swing_frequency() {
        // Given Table 1, Then ω = √(1.7·9.81/(1.2·0.7)) = 4.4557 rad/s (ERRATA: 4.46).
        let w = SwingPlant::default().swing_frequency_rad_s();
        assert!((w - 4.4557).abs() < 1e-3, "{w}");
        // And the open loop has the poles 0, 0, ±jω and, sampled at 4 ms with the torque
        // held, the inner-loop pair near −λθ, −λω (−10.41, −4.95: the hold shifts them).
        let (phi, _) = outer_loop_model(&SwingPlant::default(), &inner());
        let mut re: Vec<f64> = phi
            .complex_eigenvalues()
            .iter()
            .map(|z| (z.ln() / 0.004).re)
            .collect();
        re.sort_by(f64::total_cmp);
        assert!(
            (re[0] + 10.0).abs() < 0.5 && (re[1] + 5.0).abs() < 0.1,
            "{re:?}"
        );
        assert!(re[2..].iter().all(|r| r.abs() < 1e-6), "{re:?}");
    }

    #[test]
    fn zoh_of_a_double_integrator_is_exact() {
        let mut a = Mat6::zeros();
        a[(0, 1)] = 1.0;
        let mut b = Vec6::zeros();
        b[1] = 1.0;
        let (ad, bd) = zero_order_hold(&a, &b, 0.1);
        assert!((ad[(0, 1)] - 0.1).abs() < 1e-15);
        assert!((bd[0] - 0.005).abs() < 1e-15 && (bd[1] - 0.1).abs() < 1e-15);
    }

    #[test]
    fn riccati_solution_satisfies_the_equation_and_stabilises() {
        let d = design(&SwingPlant::default(), &inner(), &weights()).unwrap();
        assert!(d.poles.iter().all(|p| p.0 < 0.0), "{:?}", d.poles);
        // LQR's lower gain margin is ≤ 1/2 (continuous); sampled at 4 ms it stays close.
        assert!(d.gain_margin_low < 0.55, "{}", d.gain_margin_low);
        let (phi, gamma) = outer_loop_model(&SwingPlant::default(), &inner());
        let (q, r) = weights()
            .scaled_for(&SwingPlant::default())
            .matrices(&SwingPlant::default());
        let (_, res) = solve_dare(&phi, &gamma, &q, r).unwrap();
        assert!(res < 1e-10, "{res}");
    }

    #[test]
    fn gains_follow_the_payload_and_cable() {
        // Given a longer cable, Then the swing is slower and the gains change.
        let base = design(&SwingPlant::default(), &inner(), &weights()).unwrap();
        let long = SwingPlant {
            cable_length_m: 1.5,
            ..SwingPlant::default()
        };
        let d = design(&long, &inner(), &weights()).unwrap();
        assert!(d.swing_frequency_rad_s < base.swing_frequency_rad_s);
        assert_ne!(d.gain, base.gain);
        assert!(d.poles.iter().all(|p| p.0 < 0.0));
    }

    #[test]
    fn invalid_inputs_are_refused() {
        let bad = SwingPlant {
            cable_length_m: 0.0,
            ..SwingPlant::default()
        };
        assert!(matches!(
            design(&bad, &inner(), &weights()),
            Err(DesignError::NotPositive { .. })
        ));
        let w = SwingWeights {
            tilt_rad: f64::NAN,
            ..weights()
        };
        assert!(design(&SwingPlant::default(), &inner(), &w).is_err());
    }

    #[test]
    fn a_centre_of_mass_position_weight_changes_the_gain_and_stays_stable() {
        // Given SWING_POS_COM = 1 (the weight on the centre of mass e − μlα), Then the
        // design is stable and differs from the vehicle-position weight in the swing gain.
        let base = design(&SwingPlant::default(), &inner(), &weights()).unwrap();
        let w = SwingWeights {
            com_fraction: 1.0,
            ..weights()
        };
        let d = design(&SwingPlant::default(), &inner(), &w).unwrap();
        assert!(d.poles.iter().all(|p| p.0 < 0.0), "{:?}", d.poles);
        assert!((d.gain[2] - base.gain[2]).abs() > 1e-6);
        assert!(design(
            &SwingPlant::default(),
            &inner(),
            &SwingWeights {
                com_fraction: f64::NAN,
                ..weights()
            }
        )
        .is_err());
    }
}
