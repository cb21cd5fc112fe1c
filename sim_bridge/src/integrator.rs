//! # Fixed-step classical Runge–Kutta (RK4) integrator
//!
//! Inputs: a state implementing [`OdeState`] (plain `Copy` data, no heap), a step dt in s, and
//! a derivative function `f(&state) -> Result<state, E>` (a fallible model, e.g. one that
//! reports the Euler-angle singularity instead of returning NaN). Output: the state after one
//! step. The physics rate is a parameter ([`Rk4::from_rate_hz`], default 1 kHz: DESIGN.md
//! "Rates"). Inputs are held constant over the step (zero-order hold), as the plant applies
//! one rotor/wind wrench per physics step.

use thiserror::Error;

/// Default physics rate, Hz (DESIGN.md: physics RK4 at 1 kHz).
pub const DEFAULT_PHYSICS_RATE_HZ: f64 = 1000.0;

/// A state vector RK4 can combine: `self + h·d` without allocation.
pub trait OdeState: Copy {
    /// Returns `self + h·d` (d has the same layout: the time derivative).
    fn add_scaled(&self, h: f64, d: &Self) -> Self;
}

impl<const N: usize> OdeState for [f64; N] {
    #[inline(always)]
    fn add_scaled(&self, h: f64, d: &Self) -> Self {
        let mut out = *self;
        for (o, di) in out.iter_mut().zip(d.iter()) {
            *o += h * di;
        }
        out
    }
}

/// Errors from building an integrator with a bad rate.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum IntegratorError {
    /// The physics rate must be finite and positive.
    #[error("physics rate must be finite and > 0 Hz, got {0}")]
    BadRate(f64),
}

/// One RK4 step of size `dt` from `s` with derivative `f`.
#[inline(always)]
pub fn rk4_step<S: OdeState, E>(
    s: &S,
    dt: f64,
    mut f: impl FnMut(&S) -> Result<S, E>,
) -> Result<S, E> {
    let k1 = f(s)?;
    rk4_step_with_k1(s, dt, &k1, f)
}

/// [`rk4_step`] with the first stage k1 = f(s) already evaluated (e.g. by a caller that
/// needed the derivative at the step start anyway); bit-identical to [`rk4_step`].
#[inline(always)]
pub fn rk4_step_with_k1<S: OdeState, E>(
    s: &S,
    dt: f64,
    k1: &S,
    mut f: impl FnMut(&S) -> Result<S, E>,
) -> Result<S, E> {
    let h2 = 0.5 * dt;
    let k1 = *k1;
    let k2 = f(&s.add_scaled(h2, &k1))?;
    let k3 = f(&s.add_scaled(h2, &k2))?;
    let k4 = f(&s.add_scaled(dt, &k3))?;
    let h6 = dt / 6.0;
    let h3 = dt / 3.0;
    Ok(s.add_scaled(h6, &k1)
        .add_scaled(h3, &k2)
        .add_scaled(h3, &k3)
        .add_scaled(h6, &k4))
}

/// A fixed-step RK4 integrator at a given physics rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4 {
    dt_s: f64,
}

impl Default for Rk4 {
    /// 1 kHz.
    fn default() -> Self {
        Self {
            dt_s: 1.0 / DEFAULT_PHYSICS_RATE_HZ,
        }
    }
}

impl Rk4 {
    /// An integrator stepping at `rate_hz` (dt = 1/rate).
    pub fn from_rate_hz(rate_hz: f64) -> Result<Self, IntegratorError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(IntegratorError::BadRate(rate_hz));
        }
        Ok(Self {
            dt_s: 1.0 / rate_hz,
        })
    }

    /// Step size, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// One step of size dt.
    #[inline(always)]
    pub fn step<S: OdeState, E>(&self, s: &S, f: impl FnMut(&S) -> Result<S, E>) -> Result<S, E> {
        rk4_step(s, self.dt_s, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_oscillator_has_fourth_order_error() {
        // Given ẍ = −x from x = 1, ẋ = 0, integrated to t = 1 with h and h/2
        let f = |s: &[f64; 2]| -> Result<[f64; 2], ()> { Ok([s[1], -s[0]]) };
        let run = |n: usize| {
            let dt = 1.0 / n as f64;
            let mut s = [1.0, 0.0];
            for _ in 0..n {
                s = rk4_step(&s, dt, f).unwrap();
            }
            (s[0] - 1.0_f64.cos()).abs()
        };
        // Then halving the step cuts the error by ~2⁴
        let ratio = run(20) / run(40);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }

    #[test]
    fn bad_rate_is_rejected() {
        assert!(Rk4::from_rate_hz(0.0).is_err());
        assert!(Rk4::from_rate_hz(f64::NAN).is_err());
        assert!((Rk4::from_rate_hz(250.0).unwrap().dt_s() - 0.004).abs() < 1e-15);
        assert_eq!(Rk4::default().dt_s(), 1e-3);
    }

    #[test]
    fn derivative_errors_propagate() {
        let r = rk4_step(&[0.0_f64], 0.1, |_| Err::<[f64; 1], _>("singular"));
        assert_eq!(r, Err("singular"));
    }
}
