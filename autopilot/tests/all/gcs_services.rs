//! Streams on the sim clock, identity content, command routing.

use crate::gcs_common;

use autopilot::commander::command::{mav_cmd, mav_result, Command};
use autopilot::commander::modes::{base_mode, FlightMode};
use autopilot::gcs::identity::{capability, sensor, CAPABILITIES};
use autopilot::gcs::messages::{msg_id, Destination, GcsInbound, GcsOutbound, InboundFrame};
use autopilot::gcs::{GcsConfig, StreamRates};
use autopilot::link::gcs_codec::GcsCodec;
use gcs_common::{count, frame, peer, Out, Vehicle};
use mavlink::dialects::common::{MavAutopilot, MavMessage, MavType};
use mavlink::MavlinkReader;

fn cmd(v: &mut Vehicle, now: f64, id: u16, p: [f32; 7]) -> Out {
    let mut c = Command::long(id, p);
    c.source_system = 255;
    c.source_component = 190;
    v.handle(now, &frame(2, GcsInbound::Command(c)))
}

fn acks(out: &Out) -> Vec<(Destination, u16, u8)> {
    out.iter()
        .filter_map(|(d, m)| match m {
            GcsOutbound::CommandAck {
                command, result, ..
            } => Some((*d, *command, *result)),
            _ => None,
        })
        .collect()
}

fn is_attitude(m: &GcsOutbound) -> bool {
    matches!(m, GcsOutbound::Attitude(_))
}

/// Poll every `step_s` over [t0, t1) and count messages matching `pred`.
fn count_over(
    v: &mut Vehicle,
    t0: f64,
    t1: f64,
    step_s: f64,
    pred: fn(&GcsOutbound) -> bool,
) -> usize {
    let mut n = 0;
    let steps = ((t1 - t0) / step_s).round() as usize;
    for k in 0..steps {
        n += count(&v.poll(t0 + k as f64 * step_s), pred);
    }
    n
}

#[test]
fn set_message_interval_gives_exact_counts_per_simulated_second() {
    // Given: a vehicle polled at 250 Hz of simulated time.
    let mut v = Vehicle::new();
    // When: ATTITUDE is set to 10 Hz (100 000 µs).
    let out = cmd(
        &mut v,
        0.0,
        mav_cmd::SET_MESSAGE_INTERVAL,
        [30.0, 100_000.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(
        acks(&out),
        vec![(Destination::Peer(peer(2)), 511, mav_result::ACCEPTED)]
    );
    // Then: exactly 10 per simulated second, 100 in 10 s — also with a 3 ms poll period.
    assert_eq!(count_over(&mut v, 0.0, 10.0, 0.004, is_attitude), 100);
    let mut w = Vehicle::new();
    cmd(
        &mut w,
        0.0,
        mav_cmd::SET_MESSAGE_INTERVAL,
        [30.0, 100_000.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(count_over(&mut w, 0.0, 10.0, 0.003, is_attitude), 100);
}

#[test]
fn disable_and_reenable_a_stream() {
    let mut v = Vehicle::new();
    cmd(
        &mut v,
        0.0,
        mav_cmd::SET_MESSAGE_INTERVAL,
        [30.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(count_over(&mut v, 0.0, 2.0, 0.004, is_attitude), 0);
    // param2 = 0: back to the default (20 Hz).
    cmd(
        &mut v,
        2.0,
        mav_cmd::SET_MESSAGE_INTERVAL,
        [30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    let want = StreamRates::default().attitude as usize * 3;
    assert_eq!(count_over(&mut v, 2.0, 5.0, 0.004, is_attitude), want);
    // GET_MESSAGE_INTERVAL reports it.
    let out = cmd(&mut v, 5.0, 510, [30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(out.iter().any(|(_, m)| matches!(
        m,
        GcsOutbound::MessageInterval {
            message_id: 30,
            interval_us: 50_000
        }
    )));
    // Unknown message id: DENIED with a reason.
    let out = cmd(
        &mut v,
        5.0,
        mav_cmd::SET_MESSAGE_INTERVAL,
        [9999.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&out)[0].2, mav_result::DENIED);
    assert_eq!(count(&out, |m| matches!(m, GcsOutbound::StatusText(_))), 1);
}

#[test]
fn default_rates_on_the_sim_clock() {
    let mut v = Vehicle::new();
    let hb = count_over(&mut v, 0.0, 10.0, 0.004, |m| {
        matches!(m, GcsOutbound::Heartbeat { .. })
    });
    assert_eq!(hb, 10, "1 Hz heartbeat");
    let mut v = Vehicle::new();
    let swing = count_over(
        &mut v,
        0.0,
        1.0,
        0.004,
        |m| matches!(m, GcsOutbound::NamedValueFloat { name, .. } if name.as_str() == "TD_D"),
    );
    assert_eq!(swing, 10, "slung-load channel at 10 Hz");
}

#[test]
fn request_message_sends_exactly_once() {
    let mut v = Vehicle::new();
    let out = cmd(
        &mut v,
        0.0,
        mav_cmd::REQUEST_MESSAGE,
        [148.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&out)[0].2, mav_result::ACCEPTED);
    let n = count_over(&mut v, 0.0, 3.0, 0.004, |m| {
        matches!(m, GcsOutbound::AutopilotVersion { .. })
    });
    assert_eq!(n, 1);
    // The deprecated REQUEST_AUTOPILOT_CAPABILITIES does the same.
    let out = cmd(
        &mut v,
        3.0,
        mav_cmd::REQUEST_AUTOPILOT_CAPABILITIES,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&out)[0].2, mav_result::ACCEPTED);
    let n = count_over(&mut v, 3.0, 4.0, 0.004, |m| {
        matches!(m, GcsOutbound::AutopilotVersion { .. })
    });
    assert_eq!(n, 1);
    let out = cmd(
        &mut v,
        4.0,
        mav_cmd::REQUEST_MESSAGE,
        [12345.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&out)[0].2, mav_result::DENIED);
}

#[test]
fn autopilot_version_capabilities() {
    assert_eq!(
        CAPABILITIES,
        capability::MAVLINK2
            | capability::MISSION_INT
            | capability::COMMAND_INT
            | capability::PARAM_ENCODE_BYTEWISE
            | capability::SET_POSITION_TARGET_LOCAL_NED
            | capability::MISSION_FENCE
            | capability::MISSION_RALLY
    );
    assert_eq!(CAPABILITIES, 8192 + 4 + 8 + 16 + 128 + 16384 + 32768);
}

fn heartbeat_on_wire(v: &mut Vehicle, now: f64) -> mavlink::dialects::common::HEARTBEAT_DATA {
    let out = v.poll(now);
    let hb = out
        .iter()
        .find(|(_, m)| matches!(m, GcsOutbound::Heartbeat { .. }))
        .expect("heartbeat due")
        .1;
    let bytes = GcsCodec::new(1, 1).encode(&hb).to_vec();
    match MavlinkReader::new(&bytes[..]).read_any_message::<MavMessage>() {
        Ok((h, MavMessage::HEARTBEAT(d))) => {
            assert_eq!((h.system_id, h.component_id), (1, 1));
            d
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn heartbeat_is_px4_quadrotor_with_px4_modes_and_armed_flag() {
    // Given: a vehicle standing disarmed in Hold.
    let mut v = Vehicle::new();
    v.tick(0.0);
    let hb = heartbeat_on_wire(&mut v, 0.01);
    assert_eq!(hb.mavtype, MavType::MAV_TYPE_QUADROTOR);
    assert_eq!(hb.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);
    assert_eq!(hb.custom_mode, FlightMode::Hold.custom_mode());
    assert_eq!(
        hb.custom_mode, 0x0304_0000,
        "AUTO (4) in byte 2, LOITER (3) in byte 3"
    );
    assert_eq!(hb.base_mode.bits() & base_mode::SAFETY_ARMED, 0);
    assert_ne!(hb.base_mode.bits() & base_mode::CUSTOM_MODE_ENABLED, 0);
    // When: armed through COMPONENT_ARM_DISARM.
    let out = cmd(
        &mut v,
        0.5,
        mav_cmd::COMPONENT_ARM_DISARM,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(acks(&out)[0].2, mav_result::ACCEPTED, "{out:?}");
    // Then: the next heartbeat carries the armed flag.
    let hb = heartbeat_on_wire(&mut v, 1.5);
    assert_ne!(hb.base_mode.bits() & base_mode::SAFETY_ARMED, 0);
}

#[test]
fn sys_status_reports_honest_bits_and_prearm() {
    let mut v = Vehicle::new();
    let out = v.poll(0.0);
    let s = out
        .iter()
        .find_map(|(_, m)| match m {
            GcsOutbound::SysStatus(s) => Some(*s),
            _ => None,
        })
        .expect("sys status");
    for bit in [
        sensor::GYRO,
        sensor::ACCEL,
        sensor::GPS,
        sensor::AHRS,
        sensor::PREARM_CHECK,
        sensor::BATTERY,
    ] {
        assert_ne!(s.present & bit, 0, "{bit:#x} present");
        assert_ne!(s.enabled & bit, 0, "{bit:#x} enabled");
        assert_ne!(s.health & bit, 0, "{bit:#x} healthy");
    }
    // No barometer, airspeed or RC in this SITL.
    assert_eq!(s.present & (8 | 16 | 65536), 0);
    // Disarmed: motors not enabled.
    assert_eq!(s.enabled & sensor::MOTOR_OUTPUTS, 0);
    assert!(s.voltage_mv > 16_000 && s.battery_remaining == 100);
    // Without the simulator link the pre-arm bit is unhealthy and GPS too.
    v.snap.sim_link_alive = false;
    v.snap.prearm_ok = false;
    let out = v.gcs.poll(1.0, &v.snap, &v.reg).collect::<Vec<_>>();
    let s = out
        .iter()
        .find_map(|(_, m)| match m {
            GcsOutbound::SysStatus(s) => Some(*s),
            _ => None,
        })
        .expect("sys status");
    assert_eq!(s.health & (sensor::PREARM_CHECK | sensor::GPS), 0);
}

#[test]
fn home_position_sent_when_home_is_set_and_extended_state_landed() {
    let mut v = Vehicle::new();
    let out = v.poll(0.0);
    assert_eq!(
        count(
            &out,
            |m| matches!(m, GcsOutbound::HomePosition(h) if h.alt_mm == 488_000)
        ),
        1
    );
    assert!(out
        .iter()
        .any(|(_, m)| matches!(m, GcsOutbound::ExtendedSysState { landed_state: 1 })));
    // GET_HOME_POSITION answers once more.
    let out = cmd(&mut v, 0.1, mav_cmd::GET_HOME_POSITION, [0.0; 7]);
    assert_eq!(acks(&out)[0].2, mav_result::ACCEPTED);
    assert_eq!(
        count(&v.poll(0.104), |m| matches!(
            m,
            GcsOutbound::HomePosition(_)
        )),
        1
    );
}

#[test]
fn every_command_is_acked_unknown_ones_unsupported() {
    let mut v = Vehicle::new();
    v.tick(0.0);
    for id in [31999u16, 42, mav_cmd::DO_JUMP] {
        let out = cmd(&mut v, 0.1, id, [0.0; 7]);
        assert_eq!(
            acks(&out),
            vec![(Destination::Peer(peer(2)), id, mav_result::UNSUPPORTED)]
        );
    }
    // A refused command: one ACK to the sender and its reason to all.
    let out = cmd(&mut v, 0.2, mav_cmd::NAV_LAND, [0.0; 7]);
    let a = acks(&out);
    assert_eq!(a.len(), 1);
    assert_ne!(a[0].2, mav_result::ACCEPTED);
    assert!(out
        .iter()
        .any(|(d, m)| *d == Destination::All && matches!(m, GcsOutbound::StatusText(_))));
}

#[test]
fn messages_for_other_systems_or_components_are_ignored() {
    let mut v = Vehicle::new();
    for target in [(2, 1), (1, 50)] {
        let f = InboundFrame {
            target: Some(target),
            ..frame(1, GcsInbound::ParamRequestList)
        };
        assert!(v.handle(0.0, &f).is_empty());
    }
    assert!(v.gcs.gcs_last_seen_s().is_none(), "not counted as our GCS");
    let n = count(&v.poll(0.0), |m| matches!(m, GcsOutbound::ParamValue(_)));
    assert_eq!(n, 0);
    // Broadcast (0, 0) is ours.
    let f = InboundFrame {
        target: Some((0, 0)),
        ..frame(1, GcsInbound::ParamRequestList)
    };
    v.handle(0.5, &f);
    assert_eq!(v.gcs.gcs_last_seen_s(), Some(0.5));
    assert_eq!(
        count(&v.poll(0.5), |m| matches!(m, GcsOutbound::ParamValue(_))),
        1
    );
}

#[test]
fn timesync_requests_are_answered_with_sim_time() {
    let mut v = Vehicle::new();
    let out = v.handle(2.5, &frame(7, GcsInbound::Timesync { tc1: 0, ts1: 99 }));
    assert_eq!(
        out,
        vec![(
            Destination::Peer(peer(7)),
            GcsOutbound::Timesync {
                tc1: 2_500_000_000,
                ts1: 99
            }
        )]
    );
    // A reply to someone else's request is not answered.
    assert!(v
        .handle(2.5, &frame(7, GcsInbound::Timesync { tc1: 5, ts1: 99 }))
        .is_empty());
}

#[test]
fn mission_messages_reach_the_protocol_and_replies_are_addressed() {
    use autopilot::mission::MissionMsg;
    let mut v = Vehicle::new();
    let out = v.handle(
        0.0,
        &frame(
            3,
            GcsInbound::Mission(MissionMsg::Count {
                count: 2,
                mission_type: 0,
            }),
        ),
    );
    assert!(
        matches!(out[..], [(Destination::Peer(p), GcsOutbound::MissionRequestInt { seq: 0, mission_type: 0, target: (255, 190) })] if p == peer(3))
    );
    // A fence download is answered in its type (an empty fence: count 0); an unknown
    // type is refused with UNSUPPORTED for that type.
    let out = v.handle(
        0.1,
        &frame(
            3,
            GcsInbound::Mission(MissionMsg::RequestList { mission_type: 1 }),
        ),
    );
    assert!(out.iter().any(|(_, m)| matches!(
        m,
        GcsOutbound::MissionCount {
            count: 0,
            mission_type: 1,
            ..
        }
    )));
    let out = v.handle(
        0.1,
        &frame(
            3,
            GcsInbound::Mission(MissionMsg::RequestList { mission_type: 9 }),
        ),
    );
    assert!(out.iter().any(|(_, m)| matches!(
        m,
        GcsOutbound::MissionAck {
            result: 3,
            mission_type: 9,
            ..
        }
    )));
    let _ = msg_id::MISSION_CURRENT;
}

#[test]
fn battery_drains_with_thrust_on_the_sim_clock() {
    let cfg = GcsConfig::default();
    let mut v = Vehicle::with_config(&cfg);
    // Hover thrust for 1.7 kg: 4.17 N per rotor, for 60 simulated seconds.
    v.snap.rotor_thrust_n = [1.7 * 9.81 / 4.0; 4];
    for k in 0..=15_000 {
        let _ = v.poll(k as f64 * 0.004);
    }
    let b = v.gcs.battery();
    assert!(
        b.current_a() > 8.0 && b.current_a() < 25.0,
        "hover current {}",
        b.current_a()
    );
    let expect_mah = b.current_a() * 60.0 / 3.6;
    assert!((b.consumed_mah() - expect_mah).abs() < 0.05 * expect_mah);
    assert!(
        b.voltage_v() < 16.8 && b.voltage_v() > 14.0,
        "sag {}",
        b.voltage_v()
    );
    assert!(b.remaining_pct() < 100.0 && b.remaining_pct() > 90.0);
}

#[test]
fn time_jumps_do_not_burst_and_a_new_run_restarts_the_schedule() {
    use autopilot::gcs::Streams;
    let mut s = Streams::new(&StreamRates::default());
    let hb = |s: &mut Streams, t_us: i64| {
        let mut n = 0;
        s.due(t_us, |id| n += usize::from(id == msg_id::HEARTBEAT));
        n
    };
    assert_eq!(hb(&mut s, 0), 1);
    assert_eq!(hb(&mut s, 500_000), 0);
    // A jump of 100 s forward gives one heartbeat, not 100.
    assert_eq!(hb(&mut s, 100_000_000), 1);
    assert_eq!(hb(&mut s, 100_500_000), 0);
    assert_eq!(hb(&mut s, 101_000_000), 1);
    // Time going backwards (a new simulation run) restarts at once.
    assert_eq!(hb(&mut s, 0), 1);
    assert_eq!(hb(&mut s, 1_000_000), 1);
}
