//! Ground-station timeouts count the link clock (the wall clock in SITL), not simulated
//! time: the pure parts with both clocks passed in.

use autopilot::commander::failsafe::{GcsLossEvent, GcsLossMonitor};
use autopilot::commander::params::{CommanderParams, GcsLossAction};
use autopilot::gcs::messages::{GcsInbound, GcsOutbound, InboundFrame};
use autopilot::mission::{MissionItem, MissionMsg, PeerId};
use autopilot::params::ParamRegistry;
use autopilot::vehicle::{Vehicle, VehicleConfig};

#[test]
fn gcs_loss_is_judged_on_the_link_clock_and_the_hold_lasts_vehicle_time() {
    let p = CommanderParams {
        gcs_action: GcsLossAction::Land,
        ..CommanderParams::default()
    };
    let mut m = GcsLossMonitor::default();
    // Given a ground station last heard at link time 0.5 s, the simulation 300 s ahead
    // When the link clock reads 4 s: Then not lost, however far the vehicle clock raced
    assert_eq!(m.update(300.0, 4.0, Some(0.5), true, &p), None);
    // When it reads 5.6 s (> FS_GCS_TIMEOUT = 5 s of silence): Then lost
    assert_eq!(
        m.update(301.0, 5.6, Some(0.5), true, &p),
        Some(GcsLossEvent::Lost)
    );
    // And the action waits FS_GCS_DELAY (10 s) of vehicle time, not of link time
    assert_eq!(m.update(310.9, 5.7, Some(0.5), true, &p), None);
    assert_eq!(
        m.update(311.1, 5.8, Some(0.5), true, &p),
        Some(GcsLossEvent::Act(GcsLossAction::Land))
    );
    // When the station is heard again on the link clock: Then regained
    assert_eq!(
        m.update(312.0, 6.0, Some(5.9), true, &p),
        Some(GcsLossEvent::Regained)
    );
}

fn frame(msg: GcsInbound) -> InboundFrame {
    InboundFrame {
        from: PeerId {
            system: 255,
            component: 190,
            link: 1,
        },
        target: Some((1, 1)),
        msg,
    }
}

fn waypoint(seq: u16) -> MissionItem {
    MissionItem {
        seq,
        frame: 6,
        command: 16,
        current: 0,
        autocontinue: 1,
        param1: 0.0,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        x: 473_977_420 + i32::from(seq) * 100,
        y: 85_455_940,
        z: 10.0,
        mission_type: 0,
    }
}

#[test]
fn a_mission_upload_at_link_clock_pace_survives_a_racing_simulation() {
    // Given a vehicle whose simulation advances 30 s between the client's items while the
    // link clock advances 0.2 s (lockstep at 150x)
    let mut v = Vehicle::new(ParamRegistry::new(), &VehicleConfig::default()).expect("defaults");
    let mut sim = 0.0;
    let mut link = 0.0;
    let mut results = Vec::new();
    let mut requests = 0;
    let take = |out: Vec<GcsOutbound>, results: &mut Vec<u8>, requests: &mut u32| {
        for m in out {
            match m {
                GcsOutbound::MissionAck { result, .. } => results.push(result),
                GcsOutbound::MissionRequestInt { .. } => *requests += 1,
                _ => {}
            }
        }
    };
    v.set_link_clock_s(link);
    let out = v
        .on_gcs_message(
            sim,
            &frame(GcsInbound::Mission(MissionMsg::Count {
                count: 3,
                mission_type: 0,
            })),
        )
        .map(|(_, m)| m)
        .collect();
    take(out, &mut results, &mut requests);
    for seq in 0..3 {
        // the simulation polls the GCS services every 4 ms of its time: 7500 polls
        for _ in 0..7500 {
            sim += 0.004;
            link += 0.2 / 7500.0;
            v.set_link_clock_s(link);
            let out = v.poll_gcs(sim).map(|(_, m)| m).collect();
            take(out, &mut results, &mut requests);
        }
        let out = v
            .on_gcs_message(
                sim,
                &frame(GcsInbound::Mission(MissionMsg::Item(waypoint(seq)))),
            )
            .map(|(_, m)| m)
            .collect();
        take(out, &mut results, &mut requests);
    }
    // Then it completed, one request per item and no retry (0.2 s < MIS_RETRY_T = 0.25 s)
    assert_eq!(results, vec![0], "MISSION_ACK results");
    assert_eq!(requests, 3);
    assert_eq!(v.mission().store().count(), 3);
}
