//! PX4's simulator interface as a pure state machine (issue 14): HEARTBEAT first, the boot
//! phase paced on the wall clock, lockstep on PX4's `time_usec` (a frame not answered is
//! not stepped, repeated answers never step twice, older answers ignored), the motor map,
//! zero thrust while disarmed, SET_MESSAGE_INTERVAL for HIL_STATE_QUATERNION, free running
//! without the lockstep flag. Wall time is passed in: nothing here sleeps.

use hil_wire::constants::MAV_CMD_SET_MESSAGE_INTERVAL;
use hil_wire::{Px4Actuators, Px4Message, SimCommand};
use sim_bridge::protocol::airframe::{Frame, MotorMap};
use sim_bridge::protocol::px4_session::{
    px4_sensor_frame, ActuatorOutcome, Px4Action, Px4Phase, Px4Session, Px4SessionConfig,
};

const PERIOD: u64 = 4000;
const PX4: (u8, u8) = (1, 1);

fn config(max_speed: Option<f64>) -> Px4SessionConfig {
    Px4SessionConfig {
        exchange_period_us: PERIOD,
        boot_speed: 1.0,
        max_speed,
        lost_after_us: 1_000_000,
        motor_map: MotorMap::of(Frame::X),
    }
}

fn heartbeat() -> Px4Message {
    Px4Message::Heartbeat {
        sender: PX4,
        armed: false,
    }
}

fn actuators(time_usec: u64, motors: [f32; 4], armed: bool, lockstep: bool) -> Px4Message {
    let mut controls = [0.0f32; 16];
    controls[..4].copy_from_slice(&motors);
    Px4Message::Actuators {
        sender: PX4,
        actuators: Px4Actuators {
            time_usec,
            controls,
            armed,
            lockstep,
        },
    }
}

fn sent(a: Px4Action) -> Option<(u64, u64, bool)> {
    match a {
        Px4Action::SendFrame {
            frame,
            time_usec,
            advance,
        } => Some((frame, time_usec, advance)),
        Px4Action::Wait { .. } => None,
    }
}

/// A session in lockstep with frame `k` sent and unanswered (wall time advanced by 10 µs
/// per call).
fn lockstep_at_frame_1() -> (Px4Session, u64) {
    let mut s = Px4Session::new(config(None), 0);
    s.on_message(&heartbeat(), 10);
    assert_eq!(sent(s.poll(20)), Some((0, 0, false)));
    s.on_message(&actuators(0, [0.5; 4], true, true), 30);
    assert_eq!(sent(s.poll(40)), Some((1, PERIOD, true)));
    (s, 50)
}

#[test]
fn nothing_is_sent_before_the_heartbeat_and_frame_0_follows_it_at_once() {
    // Given a fresh connection
    let mut s = Px4Session::new(config(None), 0);
    // Then no frame goes out, however long it waits
    for now in [0, 1_000_000, 5_000_000] {
        assert_eq!(sent(s.poll(now)), None);
    }
    assert_eq!(s.phase(), Px4Phase::WaitingForHeartbeat);
    // When PX4's HEARTBEAT arrives
    s.on_message(&heartbeat(), 5_000_000);
    // Then frame 0 (time 0, not stepped) is sent at once, and the session boots
    assert_eq!(sent(s.poll(5_000_001)), Some((0, 0, false)));
    assert_eq!(s.phase(), Px4Phase::Booting);
}

#[test]
fn the_boot_phase_sends_frames_on_the_wall_clock_with_zero_thrust() {
    // Given a session that got PX4's heartbeat at t = 0
    let mut s = Px4Session::new(config(None), 0);
    s.on_message(&heartbeat(), 0);
    assert_eq!(sent(s.poll(0)), Some((0, 0, false)));
    // Then frame 1 is not due before 4 ms of wall time at 1× real time, frame 2 at 8 ms
    assert_eq!(s.poll(3_999), Px4Action::Wait { until_us: 4_000 });
    assert_eq!(sent(s.poll(4_000)), Some((1, 4_000, true)));
    assert_eq!(sent(s.poll(7_000)), None);
    assert_eq!(sent(s.poll(8_000)), Some((2, 8_000, true)));
    // And no thrust is applied while PX4 has not answered
    assert_eq!(s.command(), [0.0; 4]);
}

#[test]
fn a_frame_not_answered_is_not_stepped() {
    let (mut s, now) = lockstep_at_frame_1();
    // Given frame 1 sent and not answered: however long the wall clock runs
    for t in [now, now + 50_000, now + 999_000, now + 10_000_000] {
        // Then no frame is sent
        assert_eq!(sent(s.poll(t)), None, "at {t}");
    }
    // And after a second without PX4 the session says so, once
    assert!(s.lost());
    assert_eq!(s.counters().lost_events, 1);
    assert_eq!(s.current_frame(), Some(1));
    // When PX4 answers frame 1 at last
    assert_eq!(
        s.on_actuators(
            &match actuators(PERIOD, [0.5; 4], true, true) {
                Px4Message::Actuators { actuators, .. } => actuators,
                _ => unreachable!(),
            },
            now + 10_000_001
        ),
        ActuatorOutcome::Accepted
    );
    // Then it is no longer lost and frame 2 follows
    assert!(!s.lost());
    assert_eq!(sent(s.poll(now + 10_000_002)), Some((2, 2 * PERIOD, true)));
}

#[test]
fn repeated_answers_refresh_the_commands_but_never_step_twice() {
    let (mut s, now) = lockstep_at_frame_1();
    // Given two answers to frame 1 arriving before the next poll
    s.on_message(&actuators(PERIOD, [0.4; 4], true, true), now);
    s.on_message(&actuators(PERIOD, [0.6; 4], true, true), now + 1);
    // Then exactly one frame is released, with the newest commands
    assert_eq!(sent(s.poll(now + 2)), Some((2, 2 * PERIOD, true)));
    assert_eq!(sent(s.poll(now + 3)), None);
    assert_eq!(s.command(), [f64::from(0.6f32); 4]);
    assert_eq!((s.counters().accepted, s.counters().duplicates), (2, 1));
    // And a third copy of the answer to frame 1 (now stale) changes nothing
    s.on_message(&actuators(PERIOD, [0.9; 4], true, true), now + 4);
    assert_eq!(sent(s.poll(now + 5)), None);
    assert_eq!(s.command(), [f64::from(0.6f32); 4]);
    assert_eq!(s.counters().stale, 1);
}

#[test]
fn answers_to_older_frames_after_the_boot_backlog_are_ignored() {
    // Given a session that booted through frames 0..=5 before PX4's first answer
    let mut s = Px4Session::new(config(None), 0);
    s.on_message(&heartbeat(), 0);
    for k in 0..=5u64 {
        assert_eq!(sent(s.poll(k * 4_000)).map(|f| f.0), Some(k));
    }
    // When PX4 works through the backlog, answering frames 2, 3, 4 then 5
    for k in 2..=4u64 {
        s.on_message(&actuators(k * PERIOD, [0.5; 4], true, true), 30_000 + k);
        // Then the old answers release nothing
        assert_eq!(sent(s.poll(30_000 + k)), None, "answer to frame {k}");
    }
    assert_eq!(s.phase(), Px4Phase::Lockstep);
    s.on_message(&actuators(5 * PERIOD, [0.5; 4], true, true), 30_010);
    // And the answer to the current frame releases exactly the next one
    assert_eq!(sent(s.poll(30_011)), Some((6, 6 * PERIOD, true)));
    assert_eq!(sent(s.poll(30_012)), None);
    assert_eq!(s.counters().stale, 3);
}

#[test]
fn motor_outputs_go_to_the_frames_rotors_and_disarmed_means_zero_thrust() {
    let (mut s, now) = lockstep_at_frame_1();
    // Given PX4's motors 1..4 = 0.1, 0.2, 0.3, 0.4 on the x frame, armed
    s.on_message(&actuators(PERIOD, [0.1, 0.2, 0.3, 0.4], true, true), now);
    // Then plant rotors 1 FR, 2 BR, 3 BL, 4 FL get motors 1 (FR), 4 (BR), 2 (BL), 3 (FL)
    let c = s.command();
    let expect = [0.1, 0.4, 0.2, 0.3];
    for k in 0..4 {
        assert!((c[k] - expect[k]).abs() < 1e-7, "{c:?}");
    }
    // When PX4 disarms, even with non-zero outputs
    s.poll(now + 1);
    s.on_message(&actuators(2 * PERIOD, [0.7; 4], false, true), now + 2);
    // Then the plant gets no thrust
    assert_eq!(s.command(), [0.0; 4]);
    assert!(!s.armed());
    // And out-of-range outputs are clamped, a non-finite one rejects the message
    s.poll(now + 3);
    s.on_message(
        &actuators(3 * PERIOD, [1.5, -0.2, 0.5, 0.5], true, true),
        now + 4,
    );
    assert_eq!(s.command()[0], 1.0);
    assert_eq!(s.command()[2], 0.0);
    s.poll(now + 5);
    s.on_message(
        &actuators(4 * PERIOD, [f32::NAN, 0.5, 0.5, 0.5], true, true),
        now + 6,
    );
    assert_eq!(s.counters().rejected, 1);
    assert_eq!(
        sent(s.poll(now + 7)),
        None,
        "a rejected answer does not release a frame"
    );
}

#[test]
fn set_message_interval_schedules_hil_state_quaternion_and_is_acknowledged() {
    let mut s = Px4Session::new(config(None), 0);
    let interval = |us: f32| Px4Message::Command {
        sender: (2, 1),
        command: SimCommand::long(
            MAV_CMD_SET_MESSAGE_INTERVAL,
            [115.0, us, 0.0, 0.0, 0.0, 0.0, 0.0],
            (0, 0),
        ),
    };
    // Before any request nothing is due
    assert!(!s.ground_truth_due(0));
    // When PX4 asks for 5000 µs (as request_hil_state_quaternion does)
    let ack = s.on_message(&interval(5000.0), 0).expect("acknowledged");
    assert_eq!((ack.command, ack.result), (MAV_CMD_SET_MESSAGE_INTERVAL, 0));
    assert_eq!((ack.target_system, ack.target_component), (2, 1));
    // Then with 4 ms frames it goes with frames 0, 2, 4, … (never closer than 5 ms)
    let due: Vec<bool> = (0..6).map(|k| s.ground_truth_due(k * PERIOD)).collect();
    assert_eq!(due, [true, false, true, false, true, false]);
    // And 0 = every frame, −1 = stop, anything else negative denied
    s.on_message(&interval(0.0), 0);
    assert!((6..9).all(|k| s.ground_truth_due(k * PERIOD)));
    s.on_message(&interval(-1.0), 0);
    assert!(!s.ground_truth_due(100 * PERIOD));
    assert_eq!(s.on_message(&interval(-7.0), 0).unwrap().result, 2);
    // And another message id or command is unsupported
    let other = Px4Message::Command {
        sender: (2, 1),
        command: SimCommand::long(
            MAV_CMD_SET_MESSAGE_INTERVAL,
            [30.0, 1e4, 0.0, 0.0, 0.0, 0.0, 0.0],
            (0, 0),
        ),
    };
    assert_eq!(s.on_message(&other, 0).unwrap().result, 3);
    let arm = Px4Message::Command {
        sender: (2, 1),
        command: SimCommand::long(400, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], (1, 1)),
    };
    assert_eq!(s.on_message(&arm, 0).unwrap().result, 3);
}

#[test]
fn a_speed_limit_holds_the_lockstep_back_to_wall_time() {
    // Given lockstep at most at 2× real time
    let mut s = Px4Session::new(config(Some(2.0)), 0);
    s.on_message(&heartbeat(), 0);
    assert_eq!(sent(s.poll(0)), Some((0, 0, false)));
    s.on_message(&actuators(0, [0.5; 4], true, true), 100);
    // Then the answered frame 0 releases frame 1 only 2 ms (4 ms / 2) after the anchor
    assert_eq!(sent(s.poll(1_000)), None);
    assert_eq!(sent(s.poll(2_100)), Some((1, PERIOD, true)));
}

#[test]
fn without_the_lockstep_flag_frames_run_on_the_wall_clock_with_the_newest_commands() {
    let mut s = Px4Session::new(config(None), 0);
    s.on_message(&heartbeat(), 0);
    s.poll(0);
    s.on_message(&actuators(0, [0.3; 4], true, false), 100);
    assert_eq!(s.phase(), Px4Phase::FreeRunning);
    // Frames keep coming on the wall clock whether PX4 answers or not
    assert_eq!(sent(s.poll(4_100)).map(|f| f.0), Some(1));
    assert_eq!(sent(s.poll(8_100)).map(|f| f.0), Some(2));
    assert_eq!(s.command(), [f64::from(0.3f32); 4]);
}

#[test]
fn px4_gets_no_swing_and_no_exact_state_odometry() {
    use hil_wire::{Imu, Odometry, PoseCovariance, SensorFrame, Swing};
    let base = SensorFrame {
        time_usec: 8000,
        imu: Some(Imu::default()),
        swing: Some(Swing::default()),
        odometry: Some(Odometry::exact(
            8000, [0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3],
        )),
        ..SensorFrame::default()
    };
    let f = px4_sensor_frame(base);
    assert!(f.swing.is_none() && f.odometry.is_none() && f.imu.is_some());
    let mocap = SensorFrame {
        odometry: Some(Odometry::mocap(
            4000,
            [0.0; 3],
            [0.0; 3],
            PoseCovariance::from_std(0.01, 0.01),
        )),
        ..base
    };
    assert!(px4_sensor_frame(mocap).odometry.is_some());
}
