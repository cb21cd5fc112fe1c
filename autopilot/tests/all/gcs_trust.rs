//! Ground-station findings of issue 12 at the level of the pure parts (codec, vehicle):
//! regression tests written before their fixes.
//!
//! - A PARAM_SET with `param_type` 0 or 255 (not a `MAV_PARAM_TYPE`) was dropped by the codec
//!   with no answer; it must reach the parameter service, which refuses it with a STATUSTEXT
//!   and echoes the current value (PX4 answers a type mismatch the same way).

use autopilot::gcs::messages::{GcsInbound, GcsOutbound};
use autopilot::link::gcs_codec::GcsCodec;
use autopilot::params::ParamRegistry;
use autopilot::vehicle::{Vehicle, VehicleConfig};
use mavlink::dialects::common::{MavMessage, PARAM_SET_DATA};
use mavlink::MessageData;

/// A MAVLink 2 PARAM_SET frame from 255/190 built from its byte layout (common.xml:
/// param_value f32, target_system, target_component, param_id[16], param_type u8), so any
/// `param_type` byte can be sent.
fn param_set_frame(name: &str, value: f32, param_type: u8) -> Vec<u8> {
    let mut p = Vec::with_capacity(23);
    p.extend_from_slice(&value.to_le_bytes());
    p.push(1);
    p.push(1);
    let mut id = [0u8; 16];
    id[..name.len()].copy_from_slice(name.as_bytes());
    p.extend_from_slice(&id);
    p.push(param_type);
    while p.len() > 1 && p[p.len() - 1] == 0 {
        p.pop();
    }
    let msg_id = PARAM_SET_DATA::ID.to_le_bytes();
    let mut b = vec![
        0xFD,
        p.len() as u8,
        0,
        0,
        3,
        255,
        190,
        msg_id[0],
        msg_id[1],
        msg_id[2],
    ];
    b.extend_from_slice(&p);
    let crc = mavlink::calculate_crc(
        &b[1..],
        <MavMessage as mavlink::Message>::extra_crc(PARAM_SET_DATA::ID),
    );
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn a_param_set_with_type_0_or_255_is_answered_with_the_current_value_and_a_refusal() {
    for bad_type in [0u8, 255] {
        // Given a vehicle with its default ADRC_KP_X, and the bytes of a PARAM_SET of
        // ADRC_KP_X = 3.5 whose param_type is not a MAV_PARAM_TYPE
        let mut vehicle =
            Vehicle::new(ParamRegistry::new(), &VehicleConfig::default()).expect("defaults");
        let old = vehicle.registry().value("ADRC_KP_X").expect("exists");
        let bytes = param_set_frame("ADRC_KP_X", 3.5, bad_type);

        // When the codec decodes it and the vehicle handles it
        let mut codec = GcsCodec::new(1, 1);
        let mut frames = Vec::new();
        codec.decode_datagram(&bytes, |r| frames.push(r));
        assert_eq!(frames.len(), 1, "type {bad_type}");
        let decoded = frames[0]
            .as_ref()
            .unwrap_or_else(|e| panic!("type {bad_type}: dropped by the codec: {e}"));
        assert!(
            matches!(decoded.msg, GcsInbound::ParamSet { param_type, .. } if param_type == bad_type),
            "{:?}",
            decoded.msg
        );
        let out: Vec<_> = vehicle
            .on_gcs_message(1.0, &decoded.on_link(1))
            .map(|(_, m)| m)
            .collect();

        // Then nothing changed, the current value is echoed and a STATUSTEXT says why
        assert_eq!(vehicle.registry().value("ADRC_KP_X"), Some(old));
        let echoed: Vec<f32> = out
            .iter()
            .filter_map(|m| match m {
                GcsOutbound::ParamValue(p) if p.name.as_str() == "ADRC_KP_X" => Some(p.value),
                _ => None,
            })
            .collect();
        assert_eq!(echoed, vec![old as f32], "type {bad_type}: {out:?}");
        let texts: Vec<String> = out
            .iter()
            .filter_map(|m| match m {
                GcsOutbound::StatusText(t) => Some(t.as_str().to_owned()),
                _ => None,
            })
            .collect();
        assert!(
            texts
                .iter()
                .any(|t| t.contains("ADRC_KP_X") && t.contains("type")),
            "type {bad_type}: {texts:?}"
        );
        assert!(!vehicle.take_params_changed());
    }
}

fn set_frame(name: &str, value: f32) -> autopilot::gcs::messages::InboundFrame {
    let mut codec = GcsCodec::new(1, 1);
    let mut frames = Vec::new();
    codec.decode_datagram(&param_set_frame(name, value, 9), |r| frames.push(r));
    frames.remove(0).expect("decodes").on_link(1)
}

fn echoes(out: &[GcsOutbound]) -> Vec<(String, f32)> {
    out.iter()
        .filter_map(|m| match m {
            GcsOutbound::ParamValue(p) => Some((p.name.as_str().to_owned(), p.value)),
            _ => None,
        })
        .collect()
}

#[test]
fn with_a_parameter_file_the_echo_waits_for_the_save_that_covers_it() {
    // Given a vehicle whose PARAM_SET echoes mean "stored"
    let mut v = Vehicle::new(ParamRegistry::new(), &VehicleConfig::default()).expect("defaults");
    v.set_durable_param_echo(true);

    // When ADRC_KP_X is set twice and ADRC_KP_Z once before any save finished
    let mut out: Vec<GcsOutbound> = Vec::new();
    for (name, value) in [("ADRC_KP_X", 2.5), ("ADRC_KP_X", 2.75), ("ADRC_KP_Z", 3.0)] {
        out.extend(
            v.on_gcs_message(1.0, &set_frame(name, value))
                .map(|(_, m)| m),
        );
    }
    // Then the values are live but nothing is acknowledged yet
    assert!(echoes(&out).is_empty(), "{out:?}");
    assert_eq!(v.registry().value("ADRC_KP_X"), Some(2.75));
    assert!(v.take_params_changed());
    assert_eq!(v.params_generation(), 3);

    // When a save taken before the last set finishes: only what it covers is echoed
    let early: Vec<_> = v.params_saved(2, Ok(())).map(|(_, m)| m).collect();
    assert_eq!(echoes(&early), vec![("ADRC_KP_X".to_owned(), 2.75)]);
    // When the save covering the rest fails: the rest is echoed with a CRITICAL warning
    let late: Vec<_> = v
        .params_saved(3, Err("disk full"))
        .map(|(_, m)| m)
        .collect();
    assert_eq!(echoes(&late), vec![("ADRC_KP_Z".to_owned(), 3.0)]);
    assert!(late.iter().any(|m| matches!(m,
        GcsOutbound::StatusText(t) if t.severity == 2 && t.as_str().contains("not saved: disk full"))));
    // And nothing is left to release
    assert_eq!(v.params_saved(3, Ok(())).count(), 0);

    // A refused set is answered at once (nothing to store)
    let refused: Vec<_> = v
        .on_gcs_message(1.0, &set_frame("ADRC_KP_X", f32::NAN))
        .map(|(_, m)| m)
        .collect();
    assert_eq!(echoes(&refused), vec![("ADRC_KP_X".to_owned(), 2.75)]);
}
