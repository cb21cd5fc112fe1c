//! # What physics allows: lower bounds on the time to remove a swing
//!
//! Inputs: the vehicle mass m_Q (kg), the cable length l (m), the largest collective thrust
//! U_max (N, 4·`MIX_THR_MAX`), the tilt limit θ_max (rad, `ATT_TILT_MAX`), the initial swing
//! A (rad, released at rest) and the band δ (rad, e.g. 2°). Output: [`SwingTimeBounds`],
//! times in s. Used by the physics sanity test: no controller can beat these.
//!
//! ## Derivation
//! The cable angle obeys, exactly in the x–z plane (ERRATA eq. 28),
//! φ̈_l = −u1 sin(φ_l − θ)/(m_Q l): only the thrust component across the cable turns it.
//! Linearised (sin x → x) with the thrust u1 ∈ [0, U_max] and the pitch |θ| ≤ θ_max as
//! inputs: φ̈ = (u1/(m_Q l))·(θ − φ). Ignoring every other limit (the attitude must also be
//! rotated there, the position must be held, the thrust must also hold the altitude) only
//! makes the problem easier, so its minimum time is a lower bound for the real one.
//! Pontryagin: with costate p, H = p1 φ̇ + p2 (u1/(m_Q l))(θ − φ) is minimised by
//! θ = −θ_max·sgn p2, and then the u1 coefficient p2(θ − φ) = −θ_max|p2| − p2 φ is negative
//! whenever |φ| < θ_max, so u1 = U_max. On such arcs the motion is harmonic at
//! Ω = √(U_max/(m_Q l)) about the centre (±θ_max, 0): in the plane (φ, φ̇/Ω) the state turns
//! clockwise on a circle around (±θ_max, 0) at rate Ω. The time-optimal control is
//! bang-bang between the two circles (the classical harmonic-oscillator problem).
//! - [`SwingTimeBounds::first_entry_s`]: the earliest |φ| can reach δ at all — full
//!   thrust, full tilt against the swing from the start: φ(t) = −θ_max + (A + θ_max) cos Ωt.
//!   A rigorous bound on any "swing stays below δ after T" metric (T ≥ the first entry).
//! - [`SwingTimeBounds::to_rest_s`]: the least time to bring the swing to rest within δ,
//!   i.e. into the disc φ² + (φ̇/Ω)² ≤ δ² (the swing "removed"), over bang-bang sequences
//!   of up to three arcs (one or two switches: enough for A < 4 θ_max, since each arc
//!   removes at most 2 θ_max of amplitude), by a fine search of the switching times.
//!   Valid while |φ| < θ_max on the optimal path, which holds for the cases here.

use std::f64::consts::PI;

/// The bounds, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTimeBounds {
    /// Ω = √(U_max/(m_Q l)), rad/s.
    pub omega_rad_s: f64,
    /// Earliest time |φ| can first reach δ, s.
    pub first_entry_s: f64,
    /// Least time to bring the swing to rest within δ, s.
    pub to_rest_s: f64,
}

/// The inputs of the bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingLimitInputs {
    /// m_Q, kg.
    pub quad_mass_kg: f64,
    /// l, m.
    pub cable_length_m: f64,
    /// U_max, N.
    pub max_thrust_n: f64,
    /// θ_max, rad.
    pub tilt_max_rad: f64,
    /// Initial swing A, rad (at rest).
    pub initial_swing_rad: f64,
    /// Band δ, rad.
    pub band_rad: f64,
}

/// State in the normalised phase plane (φ, φ̇/Ω).
type Point = (f64, f64);

/// Turn `p` clockwise by Ω·t around (c, 0).
fn arc(p: Point, c: f64, omega_t: f64) -> Point {
    let (x, y) = (p.0 - c, p.1);
    let (s, co) = omega_t.sin_cos();
    // Clockwise rotation: φ̈ = −Ω²(φ − c) ⇒ (x, y) → (x cos + y sin, −x sin + y cos).
    (c + x * co + y * s, -x * s + y * co)
}

/// The first normalised time (Ω t, within one turn) at which the circle arc from `p` about
/// (c, 0) enters the disc of radius δ about the origin, if it does. On the circle
/// u = p − (c, 0) = r(cos ψ, sin ψ), |u + (c, 0)|² = r² + c² + 2cr cos ψ, and ψ decreases at
/// unit rate (clockwise), so the entry is found in closed form.
fn entry_on_arc(p: Point, c: f64, delta: f64) -> Option<f64> {
    let (ux, uy) = (p.0 - c, p.1);
    let r = ux.hypot(uy);
    if (p.0 * p.0 + p.1 * p.1) <= delta * delta {
        return Some(0.0);
    }
    if r == 0.0 || c == 0.0 {
        return None;
    }
    // Inside iff c·cos ψ ≤ m; with c < 0 use ψ' = ψ + π so that the test is cos ψ' ≤ k.
    let m = (delta * delta - r * r - c * c) / (2.0 * r);
    let (mut psi, k) = if c > 0.0 {
        (uy.atan2(ux), m / c)
    } else {
        (uy.atan2(ux) + PI, -m / c)
    };
    if k < -1.0 {
        return None;
    }
    if k >= 1.0 {
        return Some(0.0);
    }
    psi = psi.rem_euclid(2.0 * PI);
    let alpha = k.acos(); // inside for ψ ∈ [α, 2π − α]
    Some(if psi >= alpha && psi <= 2.0 * PI - alpha {
        0.0
    } else if psi < alpha {
        psi + alpha
    } else {
        psi - (2.0 * PI - alpha)
    })
}

/// Computes the bounds (see the module header).
pub fn swing_time_bounds(i: &SwingLimitInputs) -> SwingTimeBounds {
    let omega = (i.max_thrust_n / (i.quad_mass_kg * i.cable_length_m)).sqrt();
    let a = i.initial_swing_rad.abs();
    let tm = i.tilt_max_rad;
    let delta = i.band_rad;
    let first_entry = if a <= delta {
        0.0
    } else {
        ((delta + tm) / (a + tm)).clamp(-1.0, 1.0).acos() / omega
    };
    // Bang-bang sequences with centres alternating ±θ_max, first arc either sign, up to
    // three arcs; each non-final arc lasts at most half a turn (π).
    let start: Point = (a, 0.0);
    let mut best = f64::INFINITY;
    let coarse = 1200;
    let h = PI / f64::from(coarse);
    for first in [-tm, tm] {
        if let Some(t) = entry_on_arc(start, first, delta) {
            best = best.min(t);
        }
        for k1 in 0..=coarse {
            let t1 = f64::from(k1) * h;
            if t1 >= best {
                break;
            }
            let p1 = arc(start, first, t1);
            if let Some(t2) = entry_on_arc(p1, -first, delta) {
                best = best.min(t1 + t2);
            }
            for k2 in 0..=coarse {
                let t2 = f64::from(k2) * h;
                if t1 + t2 >= best {
                    break;
                }
                let p2 = arc(p1, -first, t2);
                if let Some(t3) = entry_on_arc(p2, first, delta) {
                    best = best.min(t1 + t2 + t3);
                }
            }
        }
    }
    // The coarse grid can only overestimate the minimum by less than one grid step per
    // switch (the entry time is continuous in the switching time); subtract that margin
    // so the value stays a lower bound.
    let to_rest = ((best - 2.0 * h) / omega).max(first_entry);
    SwingTimeBounds {
        omega_rad_s: omega,
        first_entry_s: first_entry,
        to_rest_s: to_rest,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper(tilt: f64, thrust: f64) -> SwingLimitInputs {
        SwingLimitInputs {
            quad_mass_kg: 1.2,
            cable_length_m: 0.7,
            max_thrust_n: thrust,
            tilt_max_rad: tilt,
            initial_swing_rad: 30f64.to_radians(),
            band_rad: 2f64.to_radians(),
        }
    }

    #[test]
    fn the_classical_two_arc_solution_at_hover_thrust() {
        // Given hover thrust (Ω = ω_h = √(M g/(m_Q l)) = 4.456) and θ_max = 35°, the
        // two-circle construction from (30°, 0) to the origin turns 1.692 rad in all
        // (0.519 on the first circle, 1.173 on the second): 0.380 s to rest at δ → 0.
        let mut i = paper(0.6109, 1.7 * 9.81);
        i.band_rad = 0.2f64.to_radians();
        let b = swing_time_bounds(&i);
        assert!((b.omega_rad_s - 4.4557).abs() < 1e-3);
        assert!(b.to_rest_s < 0.380 && b.to_rest_s > 0.36, "{b:?}");
    }

    #[test]
    fn more_thrust_and_tilt_only_shorten_the_bound() {
        let slow = swing_time_bounds(&paper(0.4, 20.0));
        let fast = swing_time_bounds(&paper(0.6109, 40.0));
        assert!(fast.to_rest_s < slow.to_rest_s);
        assert!(fast.first_entry_s < slow.first_entry_s);
        assert!(fast.first_entry_s <= fast.to_rest_s);
    }
}
