//! The autopilots' airframes on our plant (issue 14): each autopilot motor drives the plant
//! rotor at its position with its spin (checked from the geometry, not from the map's
//! table), the map round-trips, the hover command and the parameters users set.

use sim_bridge::params::PlantConfig;
use sim_bridge::protocol::airframe::{
    ardupilot_parameters, autopilot_motors, hover_command, plant_rotor_params, px4_parameters,
    Frame, MotorMap,
};
use sim_bridge::rotor::{RotorParams, RotorSet, SpinDirection};

const FRAMES: [Frame; 3] = [Frame::X, Frame::Plus, Frame::PlusRev];

/// Angle of a body position (paper body: x fwd, y left) clockwise from the nose, degrees,
/// in (−180, 180].
fn clockwise_angle_deg(p: [f64; 3]) -> f64 {
    // Clockwise seen from above = toward the right = −y.
    (-p[1]).atan2(p[0]).to_degrees()
}

fn same_angle(a: f64, b: f64) -> bool {
    let d = (a - b).rem_euclid(360.0);
    !(1e-9..=360.0 - 1e-9).contains(&d)
}

#[test]
fn every_motor_drives_the_plant_rotor_at_its_position_with_its_spin() {
    for frame in FRAMES {
        // Given the frame's plant rotors and the autopilots' motor table
        let rotors = plant_rotor_params(frame, &RotorParams::default());
        let (pos, spins) = (rotors.positions_m(), rotors.spin_signs());
        let map = MotorMap::of(frame);
        for (k, m) in autopilot_motors(frame).iter().enumerate() {
            // Then motor k's rotor sits at the motor's angle and spins its way
            let r = map.rotor_of_motor[k];
            assert!(
                same_angle(clockwise_angle_deg(pos[r]), m.angle_deg),
                "{frame}: motor {} at {}°, rotor {} at {}°",
                k + 1,
                m.angle_deg,
                r + 1,
                clockwise_angle_deg(pos[r])
            );
            assert_eq!(spins[r], m.spin.sign(), "{frame}: motor {} spin", k + 1);
        }
        // And the map is a permutation that round-trips
        let mut seen = map.rotor_of_motor;
        seen.sort_unstable();
        assert_eq!(seen, [0, 1, 2, 3]);
        let motors = [0.1, 0.2, 0.3, 0.4];
        assert_eq!(map.motor_commands(map.plant_commands(motors)), motors);
    }
}

#[test]
fn plus_rev_is_the_papers_plant_and_the_others_are_not() {
    assert!(plant_rotor_params(Frame::PlusRev, &RotorParams::default()).is_paper_layout());
    assert!(!plant_rotor_params(Frame::Plus, &RotorParams::default()).is_paper_layout());
    assert!(!plant_rotor_params(Frame::X, &RotorParams::default()).is_paper_layout());
    assert_eq!(
        plant_rotor_params(Frame::Plus, &RotorParams::default()).rotor1_spin,
        SpinDirection::Cw
    );
}

#[test]
fn the_autopilots_roll_pitch_yaw_mixing_gives_the_torque_it_expects() {
    // Given each frame and a command that adds thrust on motor 1 only
    for frame in FRAMES {
        let p = plant_rotor_params(frame, &RotorParams::default());
        let rotors = RotorSet::new(&p);
        let m1 = autopilot_motors(frame)[0];
        let map = MotorMap::of(frame);
        let f = map.plant_commands([1.0, 0.0, 0.0, 0.0]);
        let (_, tau) = rotors.wrench(&f);
        // Then the torque is that of a thrust at motor 1's angle: roll toward the far side
        // (body x: τx = y·f, y left = −sin(angle)·L), pitch per cos(angle), yaw against its
        // spin
        let a = m1.angle_deg.to_radians();
        let l = p.arm_length_m;
        let expect = [
            -a.sin() * l,
            -a.cos() * l,
            -m1.spin.sign() * p.torque_coefficient_m,
        ];
        for k in 0..3 {
            assert!(
                (tau[k] - expect[k]).abs() < 1e-12,
                "{frame} axis {k}: {tau:?} vs {expect:?}"
            );
        }
    }
}

#[test]
fn the_hover_command_carries_vehicle_and_payload() {
    let c = PlantConfig::default();
    let h = hover_command(&c);
    // (1.2 + 0.5) · 9.81 / (4 · 10) = 0.416925
    assert!((h - 0.416_925).abs() < 1e-12, "{h}");
    assert!((4.0 * h * c.rotor.thrust_max_n - 1.7 * 9.81).abs() < 1e-12);
}

#[test]
fn px4_parameters_describe_the_plants_geometry_for_the_frame() {
    let c = PlantConfig::default();
    let get = |frame, name: &str| {
        px4_parameters(frame, &c)
            .into_iter()
            .find(|p| p.name == name)
            .unwrap_or_else(|| panic!("{name}"))
            .value
    };
    // x: rotor 0 (motor 1) front-right, CCW (KM > 0); L/√2 = 0.1591
    assert_eq!(get(Frame::X, "CA_ROTOR0_PX"), 0.1591);
    assert_eq!(get(Frame::X, "CA_ROTOR0_PY"), 0.1591);
    assert_eq!(get(Frame::X, "CA_ROTOR0_KM"), 0.016);
    // motor 2 back-left CCW, motor 3 front-left CW, motor 4 back-right CW (10016 none_iris)
    assert_eq!(get(Frame::X, "CA_ROTOR1_PX"), -0.1591);
    assert_eq!(get(Frame::X, "CA_ROTOR1_PY"), -0.1591);
    assert_eq!(get(Frame::X, "CA_ROTOR2_KM"), -0.016);
    assert_eq!(get(Frame::X, "CA_ROTOR3_PY"), 0.1591);
    // plus: motor 1 right CCW, motor 3 front CW
    assert_eq!(get(Frame::Plus, "CA_ROTOR0_PX"), 0.0);
    assert_eq!(get(Frame::Plus, "CA_ROTOR0_PY"), 0.225);
    assert_eq!(get(Frame::Plus, "CA_ROTOR0_KM"), 0.016);
    assert_eq!(get(Frame::Plus, "CA_ROTOR2_PX"), 0.225);
    assert_eq!(get(Frame::Plus, "CA_ROTOR2_KM"), -0.016);
    assert_eq!(get(Frame::PlusRev, "CA_ROTOR0_KM"), -0.016);
    assert_eq!(get(Frame::X, "MPC_THR_HOVER"), 0.4169);
    assert_eq!(get(Frame::X, "THR_MDL_FAC"), 0.0);
}

#[test]
fn ardupilot_parameters_set_the_frame_and_a_linear_thrust_curve() {
    let c = PlantConfig::default();
    for (frame, ty) in [(Frame::Plus, 0.0), (Frame::X, 1.0), (Frame::PlusRev, 6.0)] {
        let p = ardupilot_parameters(frame, &c);
        let get = |name: &str| p.iter().find(|q| q.name == name).unwrap().value;
        assert_eq!(get("FRAME_CLASS"), 1.0);
        assert_eq!(get("FRAME_TYPE"), ty);
        assert_eq!(get("MOT_THST_EXPO"), 0.0);
        assert_eq!((get("MOT_SPIN_MIN"), get("MOT_SPIN_MAX")), (0.0, 1.0));
        assert_eq!(get("MOT_THST_HOVER"), 0.4169);
    }
}
