//! Tests of `autopilot::link::hil_sync`: stepping once per simulator frame, answering
//! repeats without stepping, resynchronising when the simulator restarts (and only then:
//! reordered frames are dropped).

use autopilot::link::hil_sync::{DropReason, FrameAction, FrameSync};

const P: u64 = 4000;

#[test]
fn first_frame_starts_and_each_new_frame_steps_once() {
    let mut s = FrameSync::new(P);
    assert_eq!(s.on_frame(0, true), FrameAction::Start);
    for k in 1..100 {
        assert_eq!(s.on_frame(k * P, false), FrameAction::Step { skipped: 0 });
    }
    assert_eq!(s.counters().stepped, 100);
    assert_eq!(s.counters().resets, 0);
}

#[test]
fn a_repeated_frame_is_answered_again_without_stepping() {
    // Given frame 5 stepped, and the simulator resends it (our reply was lost)
    let mut s = FrameSync::new(P);
    s.on_frame(0, true);
    for k in 1..=5 {
        s.on_frame(k * P, false);
    }
    // Then each copy is a Repeat, the core does not step again
    assert_eq!(s.on_frame(5 * P, false), FrameAction::Repeat);
    assert_eq!(s.on_frame(5 * P, false), FrameAction::Repeat);
    assert_eq!(s.counters().stepped, 6);
    assert_eq!(s.counters().repeats, 2);
    // And a resend of frame 0 (reset flag set on it) is a repeat too, not a restart.
    let mut s = FrameSync::new(P);
    s.on_frame(0, true);
    assert_eq!(s.on_frame(0, true), FrameAction::Repeat);
}

#[test]
fn a_restarted_simulator_is_followed_but_a_reordered_frame_is_not_a_restart() {
    let mut s = FrameSync::new(P);
    s.on_frame(0, true);
    s.on_frame(P, false);
    s.on_frame(2 * P, false);
    // Given a reordered datagram (frame 1 after frame 2): dropped, no restart
    assert_eq!(s.on_frame(P, false), FrameAction::Drop(DropReason::Stale));
    assert_eq!(s.on_frame(3 * P, false), FrameAction::Step { skipped: 0 });
    assert_eq!(s.counters().resets, 0);
    // When the simulator restarted: frame 0 with the reset flag, resent until answered
    assert_eq!(s.on_frame(0, true), FrameAction::Drop(DropReason::Stale));
    assert_eq!(s.on_frame(0, true), FrameAction::Drop(DropReason::Stale));
    assert_eq!(s.on_frame(0, true), FrameAction::Start);
    assert_eq!(s.counters().resets, 1);
    // Then it follows the new run
    assert_eq!(s.on_frame(P, false), FrameAction::Step { skipped: 0 });
}

#[test]
fn forward_jumps_step_once_and_count_the_lost_frames() {
    let mut s = FrameSync::new(P);
    s.on_frame(0, true);
    assert_eq!(s.on_frame(4 * P, false), FrameAction::Step { skipped: 3 });
    assert_eq!(s.on_frame(5 * P, false), FrameAction::Step { skipped: 0 });
    assert_eq!(s.counters().skipped, 3);
    // A frame not on the period grid still steps (time is what it is).
    assert_eq!(
        s.on_frame(5 * P + 10, false),
        FrameAction::Step { skipped: 0 }
    );
}
