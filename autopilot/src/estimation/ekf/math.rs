//! # Small fixed-size vector, rotation and quaternion helpers for the EKF
//!
//! Plain `[f64; 3]` vectors, row-major `[[f64; 3]; 3]` matrices and unit quaternions
//! `[w, x, y, z]` (Hamilton convention, `q ⊗ p`, rotating body → inertial as in
//! `hil_wire::frames::quaternion_rotation`). No allocation; every function is total (a zero
//! rotation vector gives the identity, a zero quaternion normalises to the identity), so the
//! filter cannot produce NaN from a degenerate but finite input.

/// A 3-vector.
pub type Vec3 = [f64; 3];
/// A row-major 3×3 matrix.
pub type Mat3 = [[f64; 3]; 3];
/// A unit quaternion [w, x, y, z].
pub type Quat = [f64; 4];

/// The identity quaternion.
pub const QUAT_IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// a + b
#[inline]
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// a − b
#[inline]
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// s·a
#[inline]
pub fn scale(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// a · b
#[inline]
pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a × b
#[inline]
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// |a|
#[inline]
pub fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

/// True when every component is finite.
#[inline]
pub fn finite3(a: Vec3) -> bool {
    a.iter().all(|x| x.is_finite())
}

/// M·v
#[inline]
pub fn mat_vec(m: &Mat3, v: Vec3) -> Vec3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// Mᵀ·v
#[inline]
pub fn mat_t_vec(m: &Mat3, v: Vec3) -> Vec3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// A·B
pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, cij) in row.iter_mut().enumerate() {
            *cij = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

/// Mᵀ
pub fn transpose(m: &Mat3) -> Mat3 {
    [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ]
}

/// The skew-symmetric matrix `[a]×` with `[a]×·b = a × b`.
pub fn skew(a: Vec3) -> Mat3 {
    [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
}

/// Hamilton product p ⊗ q.
#[inline]
pub fn quat_mul(p: Quat, q: Quat) -> Quat {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}

/// The conjugate (inverse of a unit quaternion).
#[inline]
pub fn quat_conj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

/// q / |q|, with w ≥ 0 (one of the two equivalent signs, so comparisons are stable).
/// A zero or non-finite quaternion gives the identity.
pub fn quat_normalise(q: Quat) -> Quat {
    let n2 = q.iter().map(|c| c * c).sum::<f64>();
    if !n2.is_finite() || n2 < 1e-24 {
        return QUAT_IDENTITY;
    }
    let s = if q[0] < 0.0 { -1.0 } else { 1.0 } / n2.sqrt();
    [q[0] * s, q[1] * s, q[2] * s, q[3] * s]
}

/// Exp: the unit quaternion of the rotation vector `theta` (axis·angle, rad).
///
/// Below 0.1 rad (every IMU step: 25 rad/s at 250 Hz) the half-angle sine and cosine come
/// from their Taylor series to the θ⁶ term — relative error < 1e-13, far below a double's
/// use here — instead of `sin_cos` and a square root: a strapdown step (and the output
/// re-integration that repeats it) is dominated by this function.
pub fn quat_from_rotation_vector(theta: Vec3) -> Quat {
    let a2 = dot(theta, theta);
    if a2 < 0.01 {
        // cos(a/2) and sin(a/2)/a as series in a².
        let c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0 - a2 * a2 * a2 / 46080.0;
        let k = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0 - a2 * a2 * a2 / 645120.0;
        return [c, k * theta[0], k * theta[1], k * theta[2]];
    }
    let angle = a2.sqrt();
    let (s, c) = (0.5 * angle).sin_cos();
    let k = s / angle;
    [c, k * theta[0], k * theta[1], k * theta[2]]
}

/// Log: the rotation vector (rad) of a unit quaternion, angle in [0, π].
pub fn rotation_vector_from_quat(q: Quat) -> Vec3 {
    let q = quat_normalise(q);
    let v = [q[1], q[2], q[3]];
    let s = norm(v);
    if s < 1e-9 {
        return scale(v, 2.0);
    }
    let angle = 2.0 * s.atan2(q[0]);
    scale(v, angle / s)
}

/// Rotation matrix body → inertial of a unit quaternion (row-major).
pub fn quat_to_rotation(q: Quat) -> Mat3 {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Unit quaternion of the paper's Euler angles [φ, θ, ψ], R = Rz(ψ)·Ry(θ)·Rx(φ).
pub fn quat_from_euler(e: Vec3) -> Quat {
    let (sr, cr) = (0.5 * e[0]).sin_cos();
    let (sp, cp) = (0.5 * e[1]).sin_cos();
    let (sy, cy) = (0.5 * e[2]).sin_cos();
    quat_normalise([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])
}

/// Paper Euler angles [φ, θ, ψ] (ZYX) of a unit quaternion; pitch clamped at ±π/2.
pub fn euler_from_quat(q: Quat) -> Vec3 {
    let [w, x, y, z] = quat_normalise(q);
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [roll, pitch, yaw]
}

/// Yaw ψ of a rotation matrix (ZYX), rad in (−π, π].
#[inline]
pub fn yaw_of(r: &Mat3) -> f64 {
    r[1][0].atan2(r[0][0])
}

/// Quaternion of a rotation by `angle` about the inertial z axis.
pub fn quat_about_z(angle: f64) -> Quat {
    let (s, c) = (0.5 * angle).sin_cos();
    [c, 0.0, 0.0, s]
}

/// An angle wrapped into [−π, π).
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    if !a.is_finite() {
        return a;
    }
    let two_pi = std::f64::consts::TAU;
    let w = (a + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    // rem_euclid can return TAU for tiny negative inputs through rounding.
    if w >= std::f64::consts::PI {
        w - two_pi
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn given_euler_angles_when_round_tripped_through_quaternion_then_equal() {
        let e = [0.3, -0.4, 2.5];
        let back = euler_from_quat(quat_from_euler(e));
        for i in 0..3 {
            assert!(close(e[i], back[i], 1e-12), "{e:?} -> {back:?}");
        }
    }

    #[test]
    fn given_quaternion_when_rotation_matrix_then_matches_frames_module() {
        let e = [0.2, 0.5, -1.0];
        let r = quat_to_rotation(quat_from_euler(e));
        let r_ref = hil_wire::frames::paper_rotation(e);
        for i in 0..3 {
            for j in 0..3 {
                assert!(close(r[i][j], r_ref[i][j], 1e-12));
            }
        }
    }

    #[test]
    fn given_rotation_vector_when_exp_then_log_then_same_vector() {
        for v in [
            [0.0, 0.0, 0.0],
            [1e-9, -2e-9, 0.0],
            [0.3, -0.2, 0.9],
            [3.0, 0.0, 0.0],
        ] {
            let back = rotation_vector_from_quat(quat_from_rotation_vector(v));
            for i in 0..3 {
                assert!(close(v[i], back[i], 1e-12), "{v:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn given_small_and_large_angles_when_exp_then_series_matches_trigonometry() {
        for a in [1e-8, 1e-3, 0.05, 0.0999, 0.1001, 0.5] {
            let v = [a * 0.6, -a * 0.8, 0.0];
            let q = quat_from_rotation_vector(v);
            let (s, c) = (0.5 * a).sin_cos();
            let want = [c, s * 0.6, -s * 0.8, 0.0];
            for i in 0..4 {
                assert!((q[i] - want[i]).abs() < 1e-15, "{a}: {q:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn given_angles_when_wrapped_then_in_half_open_range() {
        for a in [-10.0, -3.2, -std::f64::consts::PI, 0.0, 3.2, 100.0] {
            let w = wrap_pi(a);
            assert!(
                (-std::f64::consts::PI..std::f64::consts::PI).contains(&w),
                "{a} -> {w}"
            );
            assert!(close(
                (a - w) / std::f64::consts::TAU,
                ((a - w) / std::f64::consts::TAU).round(),
                1e-9
            ));
        }
    }
}
