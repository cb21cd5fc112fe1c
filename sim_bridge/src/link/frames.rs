//! # Frame conversions at the simulator's MAVLink boundary (its only conversion point)
//!
//! Mirror of `autopilot::frames` (the two crates share no Rust types, `DESIGN.md`), tested
//! against the same known values in `sim_bridge/tests/hil_codec.rs`.
//!
//! Inside: the paper's frames, inertial x forward (north), y left (west), z up; body x
//! forward, y left, z up; Euler [φ, θ, ψ] with R = Rz(ψ)·Ry(θ)·Rx(φ) body → inertial.
//! On the wire: NED / FRD. Both are the paper's frames turned by π about x, T = diag(1,−1,−1):
//!
//! - inertial vectors: N = x, E = −y, D = −z; body vectors (rates, specific force): F = x,
//!   R = −y, D = −z (so body rates are p, −q, −r);
//! - ZYX Euler angles: roll = φ, pitch = −θ, yaw = −ψ (T·Rz(ψ)·T = Rz(−ψ), T·Ry(θ)·T = Ry(−θ));
//! - attitude quaternion [w, x, y, z] (FRD → NED): the paper quaternion's (w, x, −y, −z).
//!
//! A positive paper pitch tilts thrust toward +x = north: a nose-down, negative NED pitch.
//! Units m, m/s, m/s², rad, rad/s. Pure functions.

/// −x without producing −0.0: `0.0 − x` equals −x for every x ≠ 0 and gives +0.0 for ±0.0,
/// so a zero stays the same bit pattern on the wire as other implementations send it
/// (the golden frames from pymavlink carry +0.0).
#[inline]
fn neg(x: f64) -> f64 {
    0.0 - x
}

/// Paper inertial vector → NED (N = x, E = −y, D = −z).
#[inline]
pub fn ned_from_paper(v: [f64; 3]) -> [f64; 3] {
    [v[0], neg(v[1]), neg(v[2])]
}

/// NED vector → paper inertial vector.
#[inline]
pub fn paper_from_ned(v: [f64; 3]) -> [f64; 3] {
    [v[0], neg(v[1]), neg(v[2])]
}

/// Paper body vector (x fwd, y left, z up) → FRD.
#[inline]
pub fn frd_from_paper_body(v: [f64; 3]) -> [f64; 3] {
    [v[0], neg(v[1]), neg(v[2])]
}

/// FRD body vector → paper body vector.
#[inline]
pub fn paper_body_from_frd(v: [f64; 3]) -> [f64; 3] {
    [v[0], neg(v[1]), neg(v[2])]
}

/// Paper Euler [φ, θ, ψ] → NED ZYX Euler [roll, pitch, yaw] = [φ, −θ, −ψ].
#[inline]
pub fn ned_euler_from_paper(e: [f64; 3]) -> [f64; 3] {
    [e[0], neg(e[1]), neg(e[2])]
}

/// NED ZYX Euler [roll, pitch, yaw] → paper Euler [φ, θ, ψ].
#[inline]
pub fn paper_euler_from_ned(e: [f64; 3]) -> [f64; 3] {
    [e[0], neg(e[1]), neg(e[2])]
}

/// Unit quaternion [w, x, y, z] (FRD → NED, MAVLink's attitude quaternion) of the paper's
/// Euler angles [φ, θ, ψ].
pub fn ned_quaternion_from_paper_euler(e: [f64; 3]) -> [f64; 4] {
    let [roll, pitch, yaw] = ned_euler_from_paper(e);
    let (sr, cr) = (0.5 * roll).sin_cos();
    let (sp, cp) = (0.5 * pitch).sin_cos();
    let (sy, cy) = (0.5 * yaw).sin_cos();
    // q = qz(yaw)·qy(pitch)·qx(roll), the aerospace ZYX sequence.
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// Paper Euler angles of a FRD → NED quaternion; `None` if it is not finite or ~zero.
pub fn paper_euler_from_ned_quaternion(q: [f64; 4]) -> Option<[f64; 3]> {
    let n2 = q.iter().map(|c| c * c).sum::<f64>();
    if !n2.is_finite() || n2 < 1e-12 {
        return None;
    }
    let inv = 1.0 / n2.sqrt();
    let [w, x, y, z] = [q[0] * inv, q[1] * inv, q[2] * inv, q[3] * inv];
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    Some(paper_euler_from_ned([roll, pitch, yaw]))
}

/// Rotate a vector by a unit quaternion [w, x, y, z] (body → world).
pub fn rotate_by_quaternion(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // v' = v + 2w(u×v) + 2u×(u×v), u = (x, y, z).
    let t = [
        2.0 * (y * v[2] - z * v[1]),
        2.0 * (z * v[0] - x * v[2]),
        2.0 * (x * v[1] - y * v[0]),
    ];
    [
        v[0] + w * t[0] + (y * t[2] - z * t[1]),
        v[1] + w * t[1] + (z * t[0] - x * t[2]),
        v[2] + w * t[2] + (x * t[1] - y * t[0]),
    ]
}
