//! Tests of `autopilot::link::hil_session`: one control tick per new simulator frame, the
//! same answer to a repeated frame, a fresh core after a simulator restart, and the setpoint
//! sources (disarmed, hold at start, profile).

use autopilot::link::hil_session::{HilSession, SetpointSource};
use autopilot::link::hil_sync::{DropReason, FrameAction};
use autopilot::params::ParamRegistry;
use autopilot::profile::SetpointProfile;
use autopilot::scheduler::{ControlInput, FlightControl};
use autopilot::types::{PositionSetpoint, SwingMeasurement, VehicleState};
use hil_wire::{ActuatorFrame, SensorFrame, Swing};

const P: u64 = 4000;

fn config() -> autopilot::params::ControlConfig {
    ParamRegistry::new().control_config()
}

/// A slowly drifting measured state, so consecutive ticks differ.
fn state_at(k: u64) -> VehicleState {
    let t = k as f64 * 0.004;
    VehicleState {
        position_m: [1.0 + 0.01 * t, -2.0, 10.0 - 0.02 * t],
        velocity_m_s: [0.01, 0.0, -0.02],
        euler_rad: [0.0, 0.01 * (t * 3.0).sin(), 0.3],
        body_rate_rad_s: [0.0, 0.03 * (t * 3.0).cos(), 0.0],
    }
}

fn frame(k: u64) -> SensorFrame {
    SensorFrame {
        time_usec: k * P,
        reset: k == 0,
        odometry: Some(state_at(k).to_odometry(k * P)),
        swing: (k % 5 == 0).then_some(Swing {
            theta_l_rad: 0.0,
            phi_l_rad: 0.2 * (k as f64 * 0.01).cos(),
        }),
        ..SensorFrame::default()
    }
}

fn run(session: &mut HilSession, frames: impl Iterator<Item = u64>) -> Vec<ActuatorFrame> {
    frames.map(|k| session.on_frame(&frame(k)).1).collect()
}

#[test]
fn without_a_setpoint_source_the_vehicle_stays_disarmed() {
    let mut s = HilSession::new(&config(), SetpointSource::None).unwrap();
    for a in run(&mut s, 0..50) {
        assert!(!a.armed);
        assert_eq!(a.rotor_command, [0.0; 4]);
    }
    assert_eq!(s.counters().ticks, 0);
}

#[test]
fn hold_at_start_latches_the_first_measured_position_and_yaw() {
    let mut s = HilSession::new(&config(), SetpointSource::HoldAtStart).unwrap();
    let answers = run(&mut s, 0..100);
    let hold = *s.hold_setpoint().expect("latched");
    assert_eq!(hold.position_m, state_at(0).position_m);
    assert_eq!(hold.yaw_rad, state_at(0).euler_rad[2]);
    for (k, a) in answers.iter().enumerate() {
        assert!(a.armed);
        assert_eq!(a.time_usec, k as u64 * P);
        assert!(a.rotor_command.iter().all(|c| (0.0..=1.0).contains(c)));
    }
    assert_eq!(s.counters().ticks, 100);
}

#[test]
fn the_core_ticks_exactly_once_per_frame_whatever_the_repeats() {
    // Given a session that sees every frame twice or three times (simulator resends)
    let mut s = HilSession::new(&config(), SetpointSource::HoldAtStart).unwrap();
    let mut answers = Vec::new();
    for k in 0..200u64 {
        let (a0, first) = s.on_frame(&frame(k));
        assert_ne!(a0, FrameAction::Repeat);
        for _ in 0..(1 + k % 2) {
            let (a, again) = s.on_frame(&frame(k));
            // Then a repeat gets the same answer without a tick
            assert_eq!(a, FrameAction::Repeat);
            assert_eq!(again, first);
        }
        answers.push(first);
    }
    assert_eq!(s.counters().ticks, 200);
    assert_eq!(s.counters().sync.repeats, 300);
    // And the answers equal a FlightControl ticked once per frame directly.
    let mut fc = FlightControl::new(&config()).unwrap();
    let hold = PositionSetpoint {
        position_m: state_at(0).position_m,
        yaw_rad: state_at(0).euler_rad[2],
        ..PositionSetpoint::default()
    };
    for (k, a) in answers.iter().enumerate() {
        let f = frame(k as u64);
        let out = fc.tick(&ControlInput {
            time_s: f.time_usec as f64 * 1e-6,
            state: VehicleState::from_odometry(&f.odometry.unwrap()).unwrap(),
            swing: f.swing.map(SwingMeasurement::from),
            setpoint: hold,
            imu: None,
        });
        assert_eq!(
            a.rotor_command,
            out.rotor_command.map(|c| c.clamp(0.0, 1.0)),
            "frame {k}"
        );
    }
}

#[test]
fn a_restarted_simulator_gets_a_fresh_core_and_the_same_flight() {
    let profile = SetpointProfile::Hold {
        position_m: [0.0, 0.0, 10.0],
        yaw_rad: 0.0,
    };
    let mut s = HilSession::new(&config(), SetpointSource::Profile(profile)).unwrap();
    // Given a first run of 300 frames
    let first = run(&mut s, 0..300);
    // When the simulator restarts at frame 0 — resent until answered, as the lockstep
    // simulator does (one old frame alone is not a restart: `hil_sync`) — and replays the
    // same frames
    let mut resends = 0;
    let answer0 = loop {
        let (action, a) = s.on_frame(&frame(0));
        if action != FrameAction::Drop(DropReason::Stale) {
            assert_eq!(action, FrameAction::Start);
            break a;
        }
        resends += 1;
    };
    assert_eq!(resends, 2, "adopted at the third copy of frame 0");
    let mut second = vec![answer0];
    second.extend(run(&mut s, 1..300));
    // Then the flight repeats exactly (fresh core, not a warm reset)
    assert_eq!(first, second);
    assert_eq!(s.counters().sync.resets, 1);
}

#[test]
fn no_state_yet_means_zero_thrust_and_the_state_is_held_between_measurements() {
    let mut s = HilSession::new(&config(), SetpointSource::HoldAtStart).unwrap();
    let mut f = frame(0);
    f.odometry = None;
    let (_, a) = s.on_frame(&f);
    assert!(!a.armed);
    assert_eq!(a.rotor_command, [0.0; 4]);
    // The first state arms; a later frame without a state uses the held one.
    let (_, a) = s.on_frame(&frame(1));
    assert!(a.armed);
    let mut f2 = frame(2);
    f2.odometry = None;
    let (_, a) = s.on_frame(&f2);
    assert!(a.armed);
    assert_eq!(s.state(), Some(&state_at(1)));
}

#[test]
fn a_pose_without_velocity_is_no_state_for_the_bare_core() {
    // Given a motion-capture pose (velocity and rates unknown): the commander-less core
    // cannot fly it (an estimator must), so the session stays disarmed.
    let mut s = HilSession::new(&config(), SetpointSource::HoldAtStart).unwrap();
    let st = state_at(0);
    let f = SensorFrame {
        time_usec: 0,
        reset: true,
        odometry: Some(hil_wire::Odometry::mocap(
            0,
            st.position_m,
            st.euler_rad,
            hil_wire::PoseCovariance::from_std(0.002, 0.001),
        )),
        ..SensorFrame::default()
    };
    let (_, a) = s.on_frame(&f);
    assert!(!a.armed);
    assert_eq!(s.state(), None);
}
