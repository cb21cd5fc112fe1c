//! Tests of the pure lockstep / real-time pacing state machine (`sim_bridge::lockstep`),
//! without sockets: wall time is passed in, replies are injected.

use sim_bridge::lockstep::*;

const MS: u64 = 1000;
const PERIOD: u64 = 4000;

fn lockstep() -> Lockstep {
    Lockstep::new(LockstepConfig::default())
}

fn real_time(speed: f64) -> Lockstep {
    Lockstep::new(LockstepConfig {
        pacing: Pacing::RealTime { speed },
        ..LockstepConfig::default()
    })
}

fn paced(speed: f64) -> Lockstep {
    Lockstep::new(LockstepConfig {
        pacing: Pacing::PacedLockstep { speed },
        ..LockstepConfig::default()
    })
}

fn send(frame: u64, advance: bool) -> Action {
    Action::SendFrame {
        frame,
        time_usec: frame * PERIOD,
        advance,
    }
}

fn resend(frame: u64) -> Action {
    Action::Resend {
        frame,
        time_usec: frame * PERIOD,
    }
}

/// Connected lockstep machine that has sent frame 0 at t = 0.
fn started_lockstep() -> Lockstep {
    let mut l = lockstep();
    l.on_autopilot_heard(0);
    assert_eq!(l.poll(0), send(0, false));
    l
}

// ---- start-up ----

#[test]
fn nothing_is_sent_before_the_autopilot_is_heard() {
    // Given a fresh machine
    let mut l = lockstep();
    // When polled for 10 s of wall time without contact
    for t in (0..10_000 * MS).step_by(100 * MS as usize) {
        // Then it only waits, and the wait ends in the future.
        match l.poll(t) {
            Action::Wait { until_us } => assert!(until_us > t),
            other => panic!("sent {other:?} before contact"),
        }
    }
    assert_eq!(l.state(), LinkState::WaitingForAutopilot);
    assert_eq!(l.counters().frames_sent, 0);
}

#[test]
fn first_frame_is_zero_without_a_plant_step() {
    let mut l = lockstep();
    l.on_autopilot_heard(5 * MS);
    assert_eq!(l.state(), LinkState::Running);
    assert_eq!(l.poll(5 * MS), send(0, false));
    assert_eq!(l.current_frame(), Some(0));
}

// ---- lockstep ----

#[test]
fn lockstep_advances_only_on_the_matching_reply() {
    // Given frame 0 sent
    let mut l = started_lockstep();
    // When polled before any reply, it waits
    assert!(matches!(l.poll(MS), Action::Wait { .. }));
    // When the reply for frame 0 arrives
    assert_eq!(l.on_reply(0, 2 * MS), ReplyOutcome::Accepted);
    // Then frame 1 is sent with a plant step, time_usec 4000
    assert_eq!(l.poll(2 * MS), send(1, true));
    // And frames follow one per reply, at any wall-clock speed.
    for k in 1..1000u64 {
        let t = 2 * MS + k;
        assert_eq!(l.on_reply(k * PERIOD, t), ReplyOutcome::Accepted);
        assert_eq!(l.poll(t), send(k + 1, true));
    }
    assert_eq!(l.counters().frames_sent, 1001);
    assert_eq!(l.counters().resent, 0);
}

#[test]
fn lockstep_resends_after_the_reply_timeout_not_before() {
    let mut l = started_lockstep();
    // Given no reply: at 19.999 ms it still waits, until exactly 20 ms
    assert_eq!(l.poll(20 * MS - 1), Action::Wait { until_us: 20 * MS });
    // When the timeout passes, the same frame is resent (counted)
    assert_eq!(l.poll(20 * MS), resend(0));
    assert_eq!(l.counters().resent, 1);
    // And the timer restarts from the resend
    assert_eq!(l.poll(30 * MS), Action::Wait { until_us: 40 * MS });
    assert_eq!(l.poll(40 * MS), resend(0));
    // Then the reply to the resent frame lets the run continue.
    assert_eq!(l.on_reply(0, 41 * MS), ReplyOutcome::Accepted);
    assert_eq!(l.poll(41 * MS), send(1, true));
}

#[test]
fn lockstep_drops_duplicate_and_late_replies() {
    let mut l = started_lockstep();
    assert_eq!(l.on_reply(0, MS), ReplyOutcome::Accepted);
    // Given the autopilot answered frame 0 twice (it saw a resend)
    assert_eq!(l.on_reply(0, MS), ReplyOutcome::Duplicate);
    assert_eq!(l.poll(MS), send(1, true));
    // When an old reply to frame 0 arrives while frame 1 is outstanding
    assert_eq!(l.on_reply(0, 2 * MS), ReplyOutcome::Duplicate);
    // Then it does not advance the run
    assert!(matches!(l.poll(2 * MS), Action::Wait { .. }));
    assert_eq!(l.counters().duplicates, 2);
    assert_eq!(l.counters().accepted, 1);
}

#[test]
fn replies_for_frames_never_sent_are_unexpected() {
    let mut l = lockstep();
    // Before any frame
    assert_eq!(l.on_reply(0, 0), ReplyOutcome::Unexpected);
    l.on_autopilot_heard(0);
    l.poll(0);
    // A reply from a previous run of the simulator, far in the future of this one
    assert_eq!(l.on_reply(400 * PERIOD, MS), ReplyOutcome::Unexpected);
    assert!(matches!(l.poll(MS), Action::Wait { .. }));
    assert_eq!(l.counters().unexpected, 2);
}

#[test]
fn lockstep_declares_the_autopilot_lost_after_one_second_and_keeps_resending_slowly() {
    let mut l = started_lockstep();
    // Given silence: resends every 20 ms until 1 s
    let mut t = 0;
    let mut resends = 0;
    while l.state() == LinkState::Running {
        t += MS;
        match l.poll(t) {
            Action::Resend { frame: 0, .. } => resends += 1,
            Action::Wait { until_us } => assert!(until_us > t),
            other => panic!("unexpected {other:?}"),
        }
        assert!(t <= 1000 * MS, "not lost after {t} µs");
    }
    // Then it is lost at exactly 1 s, after ~49 fast resends plus the one that marks it lost
    assert_eq!(t, 1000 * MS);
    assert_eq!(resends, 50);
    assert_eq!(l.counters().lost_events, 1);
    // And from then on it resends every 500 ms, never sends a new frame, never stops.
    let mut slow = 0;
    for _ in 0..60_000 {
        t += MS;
        match l.poll(t) {
            Action::Resend { frame: 0, .. } => slow += 1,
            Action::Wait { until_us } => assert!(until_us > t),
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_eq!(slow, 120); // 60 s / 0.5 s
    assert_eq!(l.state(), LinkState::AutopilotLost);
    // When the autopilot answers, the run resumes.
    assert_eq!(l.on_reply(0, t), ReplyOutcome::Accepted);
    assert_eq!(l.state(), LinkState::Running);
    assert_eq!(l.poll(t), send(1, true));
}

#[test]
fn a_restarted_autopilot_gets_the_frame_at_once() {
    let mut l = started_lockstep();
    // Given the autopilot lost
    assert_eq!(l.poll(1000 * MS), resend(0));
    assert_eq!(l.state(), LinkState::AutopilotLost);
    assert!(matches!(l.poll(1100 * MS), Action::Wait { .. }));
    // When a new autopilot announces itself (heartbeat)
    l.on_autopilot_heard(1100 * MS);
    // Then the frame is resent now, not at the next slow tick
    assert_eq!(l.poll(1100 * MS), resend(0));
    assert!(matches!(l.poll(1101 * MS), Action::Wait { .. }));
}

#[test]
fn late_replies_keep_the_link_alive_in_lockstep() {
    // Given frame 1 outstanding and the autopilot only answering stale frames
    let mut l = started_lockstep();
    l.on_reply(0, 0);
    l.poll(0);
    for t in (10 * MS..3000 * MS).step_by(10 * MS as usize) {
        assert_eq!(l.on_reply(0, t), ReplyOutcome::Duplicate);
        let _ = l.poll(t);
    }
    // Then the link is not declared lost (the autopilot is alive), frames are resent.
    assert_eq!(l.state(), LinkState::Running);
    assert!(l.counters().resent > 100);
}

// ---- real time ----

#[test]
fn real_time_sends_on_the_wall_clock_and_holds_the_last_command() {
    // Given real time at speed 1
    let mut l = real_time(1.0);
    prompt_replies_go_out_on_the_wall_clock(&mut l);
}

/// From frame 0 at t0 = 1 s, the autopilot answering every frame within 1 ms: nothing is
/// sent before the next due time, the next frame goes out exactly when due, none missed.
fn prompt_replies_go_out_on_the_wall_clock(l: &mut Lockstep) {
    let t0 = 1000 * MS;
    l.on_autopilot_heard(t0);
    assert_eq!(l.poll(t0), send(0, false));
    for k in 0..250u64 {
        let due = t0 + k * PERIOD;
        assert_eq!(l.on_reply(k * PERIOD, due + MS), ReplyOutcome::Accepted);
        assert_eq!(
            l.poll(due + MS),
            Action::Wait {
                until_us: due + PERIOD
            }
        );
        assert_eq!(l.poll(due + PERIOD), send(k + 1, true));
    }
    assert_eq!(l.counters().missed, 0);
}

#[test]
fn real_time_keeps_stepping_when_replies_are_missing_and_counts_them() {
    let mut l = real_time(1.0);
    l.on_autopilot_heard(0);
    l.poll(0);
    // Given the autopilot answers only even frames
    for k in 0..100u64 {
        if k % 2 == 0 {
            assert_eq!(
                l.on_reply(k * PERIOD, k * PERIOD + 100),
                ReplyOutcome::Accepted
            );
        }
        // Then the sim still sends frame k+1 on time
        assert_eq!(l.poll((k + 1) * PERIOD), send(k + 1, true));
    }
    // And the 50 unanswered frames are counted as missed.
    assert_eq!(l.counters().missed, 50);
    assert_eq!(l.state(), LinkState::Running);
}

#[test]
fn real_time_applies_a_late_reply_if_it_is_newer_than_the_command_in_use() {
    let mut l = real_time(1.0);
    l.on_autopilot_heard(0);
    l.poll(0);
    assert_eq!(l.on_reply(0, 100), ReplyOutcome::Accepted);
    assert_eq!(l.poll(PERIOD), send(1, true));
    assert_eq!(l.poll(2 * PERIOD), send(2, true)); // frame 1 missed
                                                   // Given the reply to frame 1 arrives while frame 2 is outstanding
    assert_eq!(
        l.on_reply(PERIOD, 2 * PERIOD + 10),
        ReplyOutcome::AcceptedLate
    );
    // Then it is used (newest command) but a second copy is a duplicate
    assert_eq!(l.on_reply(PERIOD, 2 * PERIOD + 20), ReplyOutcome::Duplicate);
    // And an even older one too.
    assert_eq!(l.on_reply(0, 2 * PERIOD + 30), ReplyOutcome::Duplicate);
    assert_eq!(l.counters().late_applied, 1);
    assert_eq!(l.counters().missed, 1);
}

#[test]
fn real_time_speed_scales_the_period() {
    // Given speed 4: frames every 1 ms of wall time
    let mut l = real_time(4.0);
    l.on_autopilot_heard(0);
    l.poll(0);
    for k in 0..100u64 {
        l.on_reply(k * PERIOD, k * MS + 10);
        assert_eq!(
            l.poll((k + 1) * MS - 1),
            Action::Wait {
                until_us: (k + 1) * MS
            }
        );
        assert_eq!(l.poll((k + 1) * MS), send(k + 1, true));
    }
}

#[test]
fn real_time_reanchors_instead_of_bursting_when_far_behind() {
    let mut l = real_time(1.0);
    l.on_autopilot_heard(0);
    l.poll(0);
    l.on_reply(0, 10);
    // Given the process was stalled for 500 ms (frames 1..125 are overdue)
    assert_eq!(l.poll(500 * MS), send(1, true));
    assert_eq!(l.counters().overruns, 1);
    l.on_reply(PERIOD, 500 * MS + 10);
    // Then the schedule restarts from there: one frame per period, no burst.
    assert!(matches!(l.poll(500 * MS + 20), Action::Wait { .. }));
    assert_eq!(l.poll(500 * MS + PERIOD), send(2, true));
}

#[test]
fn real_time_pauses_when_the_autopilot_is_lost_and_resumes_on_its_reply() {
    let mut l = real_time(1.0);
    l.on_autopilot_heard(0);
    l.poll(0);
    // Given no reply ever: frames go out on time for 1 s (held command), counted as missed
    let mut t = 0;
    let mut last_frame = 0;
    while l.state() == LinkState::Running {
        t += 500;
        if let Action::SendFrame { frame, .. } = l.poll(t) {
            last_frame = frame;
        }
    }
    // Then at 1 s the clock stops: lost, frame 250 is the last one sent (or 249)
    assert_eq!(t, 1000 * MS);
    assert!((249..=250).contains(&last_frame), "{last_frame}");
    // While lost, only resends of the same frame, every 500 ms.
    for _ in 0..10_000 {
        t += 500;
        match l.poll(t) {
            Action::Resend { frame, .. } => assert_eq!(frame, last_frame),
            Action::Wait { .. } => {}
            other => panic!("unexpected {other:?}"),
        }
    }
    // When the reply for the current frame comes, the run resumes one period later.
    assert_eq!(l.on_reply(last_frame * PERIOD, t), ReplyOutcome::Accepted);
    assert_eq!(l.state(), LinkState::Running);
    assert_eq!(
        l.poll(t + 10),
        Action::Wait {
            until_us: t + PERIOD
        }
    );
    assert_eq!(l.poll(t + PERIOD), send(last_frame + 1, true));
}

#[test]
fn paced_lockstep_sends_on_the_wall_clock_while_replies_are_prompt() {
    // Given paced lockstep at speed 1
    let mut l = paced(1.0);
    prompt_replies_go_out_on_the_wall_clock(&mut l);
}

#[test]
fn paced_lockstep_waits_for_a_late_reply_instead_of_holding_the_command() {
    let mut l = paced(1.0);
    l.on_autopilot_heard(0);
    assert_eq!(l.poll(0), send(0, false));
    // Given no reply to frame 0 when frame 1 is due (a loaded machine)
    // Then frame 1 is not sent: the simulator waits, resending after the reply timeout
    assert!(matches!(l.poll(PERIOD), Action::Wait { .. }));
    assert_eq!(l.poll(20 * MS), resend(0));
    // When the reply comes 30 ms late, the next frame goes out at once (it is overdue), and
    // the plant never stepped on a held command
    assert_eq!(l.on_reply(0, 30 * MS), ReplyOutcome::Accepted);
    assert_eq!(l.poll(30 * MS), send(1, true));
    assert_eq!(l.counters().missed, 0);
    // A reply to an older frame is a duplicate, as in lockstep
    assert_eq!(l.on_reply(0, 31 * MS), ReplyOutcome::Duplicate);
    assert_eq!(l.counters().late_applied, 0);
}

#[test]
fn paced_lockstep_reanchors_after_a_long_stall_and_goes_lost_like_lockstep() {
    let mut l = paced(1.0);
    l.on_autopilot_heard(0);
    l.poll(0);
    // Given a reply 500 ms late
    l.on_reply(0, 500 * MS);
    // Then the schedule restarts from there: one frame per period, no burst
    assert_eq!(l.poll(500 * MS), send(1, true));
    assert_eq!(l.counters().overruns, 1);
    l.on_reply(PERIOD, 500 * MS + 10);
    assert!(matches!(l.poll(500 * MS + 20), Action::Wait { .. }));
    assert_eq!(l.poll(500 * MS + PERIOD), send(2, true));
    // And no reply for a second: the autopilot is lost, as in lockstep
    let lost = 500 * MS + 10 + 1000 * MS;
    assert_eq!(l.poll(lost), resend(2));
    assert_eq!(l.state(), LinkState::AutopilotLost);
}

#[test]
fn invalid_speed_falls_back_to_lockstep() {
    for speed in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let l = real_time(speed);
        assert_eq!(l.config().pacing, Pacing::Lockstep, "speed {speed}");
    }
}

// ---- invariants under a random event stream ----

struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

#[test]
fn random_event_streams_keep_the_invariants() {
    // For both pacings and many seeds: frames are sent in order 0, 1, 2, … with no gap or
    // repeat; a resend always repeats the current frame; no new frame while lost; a lockstep
    // frame only follows an accepted reply; every wait ends in the future.
    for seed in 0..40u64 {
        let mut rng = SplitMix(seed);
        let mut l = if seed % 2 == 0 {
            lockstep()
        } else {
            real_time(1.0 + (seed % 5) as f64)
        };
        let is_lockstep = seed % 2 == 0;
        let mut t = 0u64;
        let mut expected_next = 0u64;
        let mut current: Option<u64> = None;
        let mut accepted_current = false;
        l.on_autopilot_heard(0);
        for _ in 0..20_000 {
            t += rng.next() % (3 * MS);
            // Random replies: current frame, old frames, future frames, or silence bursts.
            if let Some(k) = current {
                match rng.next() % 10 {
                    0..=4 => {
                        let o = l.on_reply(k * PERIOD, t);
                        if o == ReplyOutcome::Accepted {
                            accepted_current = true;
                        }
                    }
                    5 => {
                        let old = k.saturating_sub(rng.next() % 5);
                        if l.on_reply(old * PERIOD, t) == ReplyOutcome::Accepted {
                            assert_eq!(old, k, "an old frame was accepted");
                            accepted_current = true;
                        }
                    }
                    6 => {
                        assert_eq!(
                            l.on_reply((k + 1 + rng.next() % 9) * PERIOD, t),
                            ReplyOutcome::Unexpected
                        );
                    }
                    7 => t += rng.next() % (1500 * MS), // silence
                    _ => {}
                }
            }
            if rng.next() % 50 == 0 {
                l.on_autopilot_heard(t);
            }
            let lost_before = l.state() == LinkState::AutopilotLost;
            match l.poll(t) {
                Action::SendFrame {
                    frame,
                    time_usec,
                    advance,
                } => {
                    assert!(!lost_before, "new frame while lost");
                    assert_eq!(frame, expected_next);
                    assert_eq!(time_usec, frame * PERIOD);
                    assert_eq!(advance, frame > 0);
                    if is_lockstep && frame > 0 {
                        assert!(accepted_current, "lockstep advanced without a reply");
                    }
                    expected_next += 1;
                    current = Some(frame);
                    accepted_current = false;
                }
                Action::Resend { frame, .. } => assert_eq!(Some(frame), current),
                Action::Wait { until_us } => assert!(until_us > t),
            }
        }
        assert!(
            expected_next > 10,
            "seed {seed}: only {expected_next} frames"
        );
    }
}

#[test]
fn real_time_recovers_from_a_stall_even_if_the_current_frame_was_answered() {
    // Given real time, frame 0 answered, then the simulator itself stalls for 2 s
    let mut l = real_time(1.0);
    l.on_autopilot_heard(0);
    l.poll(0);
    assert_eq!(l.on_reply(0, 100), ReplyOutcome::Accepted);
    // When it wakes up it finds no reply for > 1 s: lost, resends frame 0
    assert_eq!(l.poll(2000 * MS), resend(0));
    assert_eq!(l.state(), LinkState::AutopilotLost);
    // Then the autopilot's repeated answer to frame 0 (a duplicate) ends the loss
    assert_eq!(l.on_reply(0, 2000 * MS + 50), ReplyOutcome::Duplicate);
    assert_eq!(l.state(), LinkState::Running);
    assert_eq!(l.poll(2000 * MS + 50 + PERIOD), send(1, true));
}
