//! Tests of `hil_wire::frames`: round trips, known attitudes, and sign conventions of the
//! paper (x fwd, y left, z up) ↔ NED/FRD conversions, the only ones both binaries use.

use hil_wire::frames::*;
use std::f64::consts::{FRAC_PI_2, PI};

const TOL: f64 = 1e-12;

fn close3(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    a.iter().zip(b.iter()).all(|(x, y)| (x - y).abs() <= tol)
}

/// Angle grid with |θ| < π/2 (Euler angles are unique there).
fn angle_grid() -> Vec<[f64; 3]> {
    let mut out = Vec::new();
    for i in 0..7 {
        for j in 0..7 {
            for k in 0..7 {
                let phi = -2.8 + 0.93 * i as f64;
                let theta = -1.4 + 0.466 * j as f64;
                let psi = -3.0 + 0.99 * k as f64;
                out.push([phi, theta, psi]);
            }
        }
    }
    out
}

fn wrap(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    } else if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

#[test]
fn vector_maps_are_n_eq_x_e_eq_minus_y_d_eq_minus_z() {
    // Given a paper vector 1 m north, 2 m west, 3 m up
    // Then NED is (1, −2, −3) and it converts back exactly.
    let v = [1.0, 2.0, 3.0];
    assert_eq!(ned_from_paper(v), [1.0, -2.0, -3.0]);
    assert_eq!(paper_from_ned(ned_from_paper(v)), v);
    assert_eq!(frd_from_paper_body(v), [1.0, -2.0, -3.0]);
    assert_eq!(paper_body_from_frd(frd_from_paper_body(v)), v);
}

#[test]
fn hover_specific_force_reads_minus_g_on_frd_z() {
    // Given a vehicle at rest, level: the accelerometer's specific force a − g points up,
    // +g along paper body +z.
    let g = 9.81;
    let f_paper = [0.0, 0.0, g];
    // Then in FRD it reads −g on z, as every MAVLink IMU at rest does.
    assert_eq!(frd_from_paper_body(f_paper), [0.0, 0.0, -g]);
}

#[test]
fn climbing_is_negative_down_velocity() {
    // Given a climb at 1 m/s (paper ż > 0) while flying west at 2 m/s (paper ẏ > 0)
    let v_ned = ned_from_paper([0.0, 2.0, 1.0]);
    // Then NED: east velocity −2, down velocity −1.
    assert_eq!(v_ned, [0.0, -2.0, -1.0]);
}

#[test]
fn body_rates_map_p_minus_q_minus_r() {
    // Given a positive paper yaw rate (counter-clockwise seen from above: nose to the left)
    let frd = frd_from_paper_body([0.1, 0.2, 0.3]);
    // Then FRD yaw rate is negative (FRD r > 0 turns the nose right).
    assert_eq!(frd, [0.1, -0.2, -0.3]);
}

#[test]
fn positive_paper_pitch_is_nose_down_and_tilts_thrust_north() {
    // Given a positive paper pitch θ = 0.3 rad (thrust tilted toward +x, eq. 25)
    let e = [0.0, 0.3, 0.0];
    let q = ned_quaternion_from_paper_euler(e);
    // Then the NED pitch is −0.3 (nose down) ...
    assert!((ned_euler_from_paper(e)[1] + 0.3).abs() < TOL);
    // ... and the thrust (FRD −z) rotated to NED points north and up (D < 0).
    let thrust_ned = mat_vec(quaternion_rotation(q), [0.0, 0.0, -1.0]);
    assert!(close3(
        thrust_ned,
        [0.3f64.sin(), 0.0, -(0.3f64.cos())],
        TOL
    ));
    // And in the paper frame thrust points to +x: consistent.
    let thrust_paper = mat_vec(paper_rotation(e), [0.0, 0.0, 1.0]);
    assert!(close3(paper_from_ned(thrust_ned), thrust_paper, TOL));
}

#[test]
fn positive_paper_roll_tilts_thrust_east() {
    // Given a positive paper roll φ (rotation about x fwd: body +z goes toward −y = east)
    let e = [0.2, 0.0, 0.0];
    let q = ned_quaternion_from_paper_euler(e);
    let thrust_ned = mat_vec(quaternion_rotation(q), [0.0, 0.0, -1.0]);
    // Then in NED the thrust tilts east: right wing down, NED roll +φ.
    assert!(thrust_ned[1] > 0.19);
    assert!((ned_euler_from_paper(e)[0] - 0.2).abs() < TOL);
}

#[test]
fn positive_paper_yaw_heads_west() {
    // Given paper ψ = +π/2 (nose turned left, toward +y = west)
    let q = ned_quaternion_from_paper_euler([0.0, 0.0, FRAC_PI_2]);
    let nose_ned = mat_vec(quaternion_rotation(q), [1.0, 0.0, 0.0]);
    // Then the nose points west: NED (0, −1, 0), NED yaw −π/2.
    assert!(close3(nose_ned, [0.0, -1.0, 0.0], TOL));
    let back = paper_euler_from_ned_quaternion(q).expect("valid quaternion");
    assert!((back[2] - FRAC_PI_2).abs() < 1e-12);
}

#[test]
fn quaternion_rotation_equals_t_r_t_for_all_attitudes() {
    // For every attitude: R_ned←frd(q) = T·R_paper·T with T = diag(1, −1, −1).
    for e in angle_grid() {
        let q = ned_quaternion_from_paper_euler(e);
        let rq = quaternion_rotation(q);
        let rp = paper_rotation(e);
        let t = [1.0, -1.0, -1.0];
        for (i, row) in rq.iter().enumerate() {
            for (j, val) in row.iter().enumerate() {
                let expected = t[i] * rp[i][j] * t[j];
                assert!((val - expected).abs() < 1e-12, "e={e:?} i={i} j={j}");
            }
        }
        // Unit norm.
        let n: f64 = q.iter().map(|c| c * c).sum();
        assert!((n - 1.0).abs() < 1e-12);
    }
}

#[test]
fn euler_quaternion_round_trip() {
    for e in angle_grid() {
        let back = paper_euler_from_ned_quaternion(ned_quaternion_from_paper_euler(e))
            .expect("valid quaternion");
        assert!((back[0] - wrap(e[0])).abs() < 1e-9, "{e:?} -> {back:?}");
        assert!((back[1] - e[1]).abs() < 1e-9, "{e:?} -> {back:?}");
        assert!(wrap(back[2] - e[2]).abs() < 1e-9, "{e:?} -> {back:?}");
    }
}

#[test]
fn quaternion_is_w_x_minus_y_minus_z_of_the_paper_quaternion() {
    // The paper's own quaternion for R = Rz(ψ)Ry(θ)Rx(φ) is the same ZYX formula applied to
    // (φ, θ, ψ); conjugating by T flips its y and z parts.
    let e: [f64; 3] = [0.3, -0.4, 1.1];
    let (sr, cr) = (0.5 * e[0]).sin_cos();
    let (sp, cp) = (0.5 * e[1]).sin_cos();
    let (sy, cy) = (0.5 * e[2]).sin_cos();
    let paper_q = [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ];
    let q = ned_quaternion_from_paper_euler(e);
    assert!((q[0] - paper_q[0]).abs() < TOL);
    assert!((q[1] - paper_q[1]).abs() < TOL);
    assert!((q[2] + paper_q[2]).abs() < TOL);
    assert!((q[3] + paper_q[3]).abs() < TOL);
}

#[test]
fn non_unit_quaternion_is_normalised_and_corrupt_one_rejected() {
    let e = [0.1, 0.2, -0.3];
    let q = ned_quaternion_from_paper_euler(e);
    let scaled = q.map(|c| c * 3.0);
    let back = paper_euler_from_ned_quaternion(scaled).expect("valid");
    assert!(close3(back, e, 1e-12));
    assert!(paper_euler_from_ned_quaternion([0.0; 4]).is_none());
    assert!(paper_euler_from_ned_quaternion([f64::NAN, 0.0, 0.0, 1.0]).is_none());
    assert!(paper_euler_from_ned_quaternion([f64::INFINITY, 0.0, 0.0, 0.0]).is_none());
}

#[test]
fn gimbal_lock_pitch_is_finite() {
    // Given a quaternion at NED pitch exactly −90° with rounding pushing |2(wy−zx)| above 1
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let q = [h, 0.0, -h * (1.0 + 1e-15), 0.0];
    let e = paper_euler_from_ned_quaternion(q).expect("valid");
    // Then the result is finite and pitch is +π/2 in the paper frame.
    assert!(e.iter().all(|a| a.is_finite()));
    assert!((e[1] - FRAC_PI_2).abs() < 1e-6);
}

#[test]
fn rotate_by_quaternion_agrees_with_the_rotation_matrix() {
    // The simulator's vector rotation and the matrix form are the same rotation.
    for e in angle_grid() {
        let q = ned_quaternion_from_paper_euler(e);
        for v in [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.3, -0.7, 2.0]] {
            assert!(close3(
                rotate_by_quaternion(q, v),
                mat_vec(quaternion_rotation(q), v),
                1e-12
            ));
        }
    }
    // Known values: pitch tilts thrust north, roll east, yaw heads west.
    let q = ned_quaternion_from_paper_euler([0.0, 0.3, 0.0]);
    let thrust = rotate_by_quaternion(q, [0.0, 0.0, -1.0]);
    assert!(close3(thrust, [0.3f64.sin(), 0.0, -(0.3f64.cos())], 1e-12));
    let q = ned_quaternion_from_paper_euler([0.2, 0.0, 0.0]);
    assert!(rotate_by_quaternion(q, [0.0, 0.0, -1.0])[1] > 0.19);
    let q = ned_quaternion_from_paper_euler([0.0, 0.0, FRAC_PI_2]);
    assert!(close3(
        rotate_by_quaternion(q, [1.0, 0.0, 0.0]),
        [0.0, -1.0, 0.0],
        1e-12
    ));
}

#[test]
fn euler_maps_are_phi_minus_theta_minus_psi_and_zeros_stay_positive() {
    assert_eq!(ned_euler_from_paper([0.1, 0.2, 0.3]), [0.1, -0.2, -0.3]);
    assert_eq!(paper_euler_from_ned([0.1, -0.2, -0.3]), [0.1, 0.2, 0.3]);
    assert_eq!(frd_from_paper_body([0.0, 0.0, 9.81]), [0.0, 0.0, -9.81]);
    assert_eq!(paper_body_from_frd([0.1, -0.2, -0.3]), [0.1, 0.2, 0.3]);
    // +0.0 stays +0.0 (pymavlink's golden frames carry +0.0, not −0.0).
    let z = ned_from_paper([0.0, 0.0, 0.0]);
    assert!(z.iter().all(|c| c.to_bits() == 0));
    let z = paper_body_from_frd([-0.0, -0.0, -0.0]);
    assert!(z[1].to_bits() == 0 && z[2].to_bits() == 0);
}

#[test]
fn normalised_quaternion_rejects_what_is_not_a_rotation() {
    let q = normalised_quaternion([2.0, 0.0, 0.0, 0.0]).expect("scaled");
    assert_eq!(q, [1.0, 0.0, 0.0, 0.0]);
    assert!(normalised_quaternion([0.0; 4]).is_none());
    assert!(normalised_quaternion([f64::NAN, 1.0, 0.0, 0.0]).is_none());
}
