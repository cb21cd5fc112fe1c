//! Rotor layouts other than the paper's (issue 14: PX4's and ArduPilot's "+" and "x"
//! airframes fly the plant motor for motor): positions, spins, and the wrench from first
//! principles; the paper's layout stays exactly eqs. 16–19.

use sim_bridge::rotor::{RotorLayout, RotorParams, RotorSet, SpinDirection, SPIN_DIRECTION};

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// τ = Σ r_i × (f_i ẑ) − k_Q Σ spin_i f_i ẑ, computed independently of `wrench`.
fn first_principles(p: &RotorParams, f: [f64; 4]) -> (f64, [f64; 3]) {
    let r = p.positions_m();
    let s = p.spin_signs();
    let mut tau = [0.0; 3];
    for i in 0..4 {
        let m = cross(r[i], [0.0, 0.0, f[i]]);
        for k in 0..3 {
            tau[k] += m[k];
        }
        tau[2] -= s[i] * p.torque_coefficient_m * f[i];
    }
    (f.iter().sum(), tau)
}

fn params(layout: RotorLayout, spin: SpinDirection) -> RotorParams {
    RotorParams {
        arm_length_m: 0.3,
        torque_coefficient_m: 0.02,
        layout,
        rotor1_spin: spin,
        ..RotorParams::default()
    }
}

#[test]
fn every_layout_has_the_wrench_of_its_geometry() {
    let f = [2.0, 0.5, 1.25, 3.0];
    for layout in [RotorLayout::Plus, RotorLayout::X] {
        for spin in [SpinDirection::Ccw, SpinDirection::Cw] {
            // Given a layout and a rotor-1 spin
            let p = params(layout, spin);
            // When the wrench is computed by the rotor set
            let (u1, tau) = RotorSet::new(&p).wrench(&f);
            // Then it is the first-principles one
            let (u1_ref, tau_ref) = first_principles(&p, f);
            assert!((u1 - u1_ref).abs() < 1e-12);
            for k in 0..3 {
                assert!(
                    (tau[k] - tau_ref[k]).abs() < 1e-12,
                    "{layout:?} {spin:?} axis {k}: {tau:?} vs {tau_ref:?}"
                );
            }
        }
    }
}

#[test]
fn the_x_layout_keeps_the_arm_length_and_numbers_clockwise_from_front_right() {
    // Given the x layout, rotor 1 counter-clockwise
    let p = params(RotorLayout::X, SpinDirection::Ccw);
    let r = p.positions_m();
    let a = 0.3 / 2f64.sqrt();
    // Then rotors are front-right, back-right, back-left, front-left (body y left), each L out
    let expected = [[a, -a, 0.0], [-a, -a, 0.0], [-a, a, 0.0], [a, a, 0.0]];
    for (got, want) in r.iter().zip(expected) {
        for k in 0..3 {
            assert!((got[k] - want[k]).abs() < 1e-15);
        }
        assert!(((got[0].powi(2) + got[1].powi(2)).sqrt() - 0.3).abs() < 1e-15);
    }
    // And spins alternate CCW, CW, CCW, CW (front-right CCW as PX4's and ArduPilot's quad x)
    assert_eq!(p.spin_signs(), [1.0, -1.0, 1.0, -1.0]);
    assert_eq!(
        params(RotorLayout::Plus, SpinDirection::Cw).spin_signs(),
        [-1.0, 1.0, -1.0, 1.0]
    );
}

#[test]
fn the_default_is_the_papers_layout_bit_for_bit() {
    // Given the defaults
    let p = RotorParams::default();
    assert!(p.is_paper_layout());
    assert_eq!(p.spin_signs(), SPIN_DIRECTION);
    // Then the wrench is eqs. 16–19 as written, to the last bit
    let f = [1.0, 2.0, 3.5, 4.25];
    let (u1, tau) = RotorSet::new(&p).wrench(&f);
    let (l, k) = (p.arm_length_m, p.torque_coefficient_m);
    assert_eq!(u1, 1.0 + 2.0 + 3.5 + 4.25);
    assert_eq!(
        tau,
        [
            l * (4.25 - 2.0),
            l * (3.5 - 1.0),
            k * (-1.0 + 2.0 - 3.5 + 4.25)
        ]
    );
}

#[test]
fn a_yaw_command_has_the_sign_the_spins_say() {
    // Given hover plus more thrust on the counter-clockwise rotors (1 and 3)
    let f = [3.0, 2.0, 3.0, 2.0];
    for layout in [RotorLayout::Plus, RotorLayout::X] {
        // Then the body yaws clockwise (−z) when rotor 1 is CCW, counter-clockwise when CW
        let ccw = RotorSet::new(&params(layout, SpinDirection::Ccw))
            .wrench(&f)
            .1;
        let cw = RotorSet::new(&params(layout, SpinDirection::Cw))
            .wrench(&f)
            .1;
        assert!(ccw[2] < 0.0 && cw[2] > 0.0, "{layout:?}");
        // And roll and pitch stay zero (symmetric thrusts)
        assert!(ccw[0].abs() < 1e-12 && ccw[1].abs() < 1e-12);
    }
}

#[test]
fn the_layout_keys_parse_from_toml_and_reject_unknown_values() {
    use sim_bridge::params::PlantConfig;
    let cfg = PlantConfig::from_toml_str("[rotor]\nlayout = \"x\"\nrotor1_spin = \"cw\"\n", "test")
        .expect("parses");
    assert_eq!(cfg.rotor.layout, RotorLayout::X);
    assert_eq!(cfg.rotor.rotor1_spin, SpinDirection::Cw);
    let bad = PlantConfig::from_toml_str("[rotor]\nlayout = \"hexa\"\n", "test").unwrap_err();
    assert!(bad.to_string().contains("layout"), "{bad}");
}
