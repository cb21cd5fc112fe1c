//! Parameter protocol: list count/index and pacing, reads, sets and refusals.

use crate::gcs_common;

use autopilot::commander::status::{severity, StatusText};
use autopilot::gcs::messages::{param_type, Destination, GcsInbound, GcsOutbound, ParamName};
use autopilot::gcs::params_service::{decode_value, encode_value, ParamHost, ParamsService};
use autopilot::params::{ParamChange, ParamId, ParamRegistry};
use gcs_common::{count, frame, peer, Out, Vehicle};

fn param_values(out: &Out) -> Vec<(Destination, autopilot::gcs::messages::ParamValue)> {
    out.iter()
        .filter_map(|(d, m)| match m {
            GcsOutbound::ParamValue(p) => Some((*d, *p)),
            _ => None,
        })
        .collect()
}

fn texts(out: &Out) -> Vec<String> {
    out.iter()
        .filter_map(|(_, m)| match m {
            GcsOutbound::StatusText(t) => Some(t.as_str().to_owned()),
            _ => None,
        })
        .collect()
}

fn set(v: &mut Vehicle, name: &str, value: f32, ptype: u8) -> Out {
    v.handle(
        1.0,
        &frame(
            1,
            GcsInbound::ParamSet {
                name: ParamName::new(name),
                value,
                param_type: ptype,
            },
        ),
    )
}

#[test]
fn list_streams_every_parameter_once_with_index_and_count_paced_on_sim_clock() {
    // Given: a vehicle; When: a PARAM_REQUEST_LIST at t = 0, then polls every 4 ms.
    let mut v = Vehicle::new();
    let n = v.reg.len();
    v.handle(0.0, &frame(3, GcsInbound::ParamRequestList));
    let mut all = Vec::new();
    for k in 0..200 {
        let got = param_values(&v.poll(k as f64 * 0.004));
        // Then: paced at 250/s → one PARAM_VALUE per 4 ms poll.
        assert!(got.len() <= 1, "poll {k} sent {}", got.len());
        all.extend(got);
    }
    // Then: every parameter exactly once, in index order, to the requester only.
    assert_eq!(all.len(), n);
    for (i, (d, p)) in all.iter().enumerate() {
        assert_eq!(*d, Destination::Peer(peer(3)));
        assert_eq!(usize::from(p.index), i);
        assert_eq!(usize::from(p.count), n);
        let (def, val) = v.reg.by_index(i).expect("index");
        assert_eq!(p.name.as_str(), def.name);
        assert_eq!(encode_value(def, val), (p.value, p.param_type));
    }
}

#[test]
fn integer_parameters_are_bytewise_int32_and_reals_real32() {
    let reg = ParamRegistry::new();
    let (def, _) = reg.by_index(ParamId::SchedRateHz.index()).expect("row");
    let (value, t) = encode_value(def, 250.0);
    assert_eq!(t, param_type::INT32);
    assert_eq!(value.to_bits() as i32, 250);
    let (def, _) = reg.by_index(ParamId::AdrcKpX.index()).expect("row");
    assert_eq!(encode_value(def, 2.0), (2.0, param_type::REAL32));
    // PARAM_SET decoding: bytewise, and C-cast accepted when the bytewise value is not.
    let (def, _) = reg.by_index(ParamId::CtrlOuter.index()).expect("row");
    assert_eq!(
        decode_value(def, f32::from_bits(1), param_type::INT32),
        Ok(1.0)
    );
    assert_eq!(decode_value(def, 1.0, param_type::INT32), Ok(1.0));
    assert!(decode_value(def, 1.0, param_type::REAL32).is_err());
}

#[test]
fn two_links_can_download_at_once() {
    let mut v = Vehicle::new();
    v.handle(0.0, &frame(1, GcsInbound::ParamRequestList));
    v.handle(0.0, &frame(2, GcsInbound::ParamRequestList));
    let mut per_link = [0usize; 3];
    for k in 0..400 {
        for (d, _) in param_values(&v.poll(k as f64 * 0.004)) {
            if let Destination::Peer(p) = d {
                per_link[usize::from(p.link)] += 1;
            }
        }
    }
    assert_eq!(per_link[1], v.reg.len());
    assert_eq!(per_link[2], v.reg.len());
}

#[test]
fn read_by_name_answers_the_real_index_and_by_index_the_name() {
    let mut v = Vehicle::new();
    let want = ParamRegistry::index_of("PBC_KD_Z").expect("exists");
    let out = v.handle(
        0.5,
        &frame(
            4,
            GcsInbound::ParamRequestRead {
                name: ParamName::new("PBC_KD_Z"),
                index: -1,
            },
        ),
    );
    let got = param_values(&out);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].0, Destination::Peer(peer(4)));
    assert_eq!(usize::from(got[0].1.index), want);
    assert_ne!(got[0].1.index, 65535);
    let out = v.handle(
        0.5,
        &frame(
            4,
            GcsInbound::ParamRequestRead {
                name: ParamName::new(""),
                index: want as i16,
            },
        ),
    );
    assert_eq!(param_values(&out)[0].1.name.as_str(), "PBC_KD_Z");
    // Unknown name / index: a STATUSTEXT, no PARAM_VALUE.
    for (name, index) in [("NOPE", -1), ("", 999)] {
        let out = v.handle(
            0.5,
            &frame(
                4,
                GcsInbound::ParamRequestRead {
                    name: ParamName::new(name),
                    index,
                },
            ),
        );
        assert!(param_values(&out).is_empty());
        assert_eq!(texts(&out).len(), 1);
    }
}

#[test]
fn accepted_set_is_echoed_to_all_applied_and_flagged_for_persistence() {
    let mut v = Vehicle::new();
    let out = set(&mut v, "ADRC_KP_X", 2.25, param_type::REAL32);
    let got = param_values(&out);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].0, Destination::All);
    assert_eq!(got[0].1.value, 2.25);
    assert_eq!(v.reg.value("ADRC_KP_X"), Some(2.25));
    assert_eq!(v.flight.config(), &v.reg.control_config(), "applied live");
    assert!(texts(&out).is_empty());
    assert!(v.gcs.take_params_changed());
    assert!(!v.gcs.take_params_changed(), "flag is taken once");
    // The outer controller switches live (bumpless: both outer loops always run).
    let out = set(&mut v, "CTRL_OUTER", f32::from_bits(1), param_type::INT32);
    assert_eq!(param_values(&out)[0].1.value.to_bits(), 1);
    assert_eq!(v.reg.value("CTRL_OUTER"), Some(1.0));
}

#[test]
fn refused_sets_echo_the_old_value_with_a_statustext() {
    // Given: a vehicle with the default ADRC_KP_X = 2 and CTRL_OUTER = 0.
    let cases: [(&str, f32, u8); 5] = [
        ("ADRC_KP_X", f32::NAN, param_type::REAL32),
        ("ADRC_KP_X", 1000.0, param_type::REAL32),
        ("ADRC_KP_X", f32::INFINITY, param_type::REAL32),
        ("ADRC_KP_X", f32::from_bits(2), param_type::INT32),
        ("CTRL_OUTER", 1.0, param_type::REAL32),
    ];
    for (name, value, t) in cases {
        let mut v = Vehicle::new();
        let old = v.reg.value(name).expect("exists");
        // When: the bad set arrives.
        let out = set(&mut v, name, value, t);
        // Then: nothing changed, the old value is echoed, and a STATUSTEXT says why.
        assert_eq!(v.reg.value(name), Some(old), "{name} {value} {t}");
        let got = param_values(&out);
        assert_eq!(got.len(), 1, "{name} {value}");
        let (def, _) = v.reg.by_index(usize::from(got[0].1.index)).expect("row");
        assert_eq!(got[0].1.value, encode_value(def, old).0);
        let tx = texts(&out);
        assert_eq!(tx.len(), 1, "{tx:?}");
        assert!(tx[0].contains(name), "{tx:?}");
        assert!(!v.gcs.take_params_changed());
    }
    // Unknown name: a STATUSTEXT only.
    let mut v = Vehicle::new();
    let out = set(&mut v, "NO_SUCH", 1.0, param_type::REAL32);
    assert!(param_values(&out).is_empty());
    assert_eq!(texts(&out).len(), 1);
}

struct Refusing(ParamRegistry);

impl ParamHost for Refusing {
    fn registry(&self) -> &ParamRegistry {
        &self.0
    }
    fn registry_mut(&mut self) -> &mut ParamRegistry {
        &mut self.0
    }
    fn apply_param_change(&mut self, _c: &ParamChange) -> Result<(), StatusText> {
        Err(StatusText::new(severity::WARNING, "not while flying"))
    }
}

#[test]
fn a_set_the_running_stack_rejects_is_rolled_back() {
    let mut host = Refusing(ParamRegistry::new());
    let mut svc = ParamsService::new(250.0, 8);
    let mut out = Vec::new();
    svc.set(
        &mut host,
        &ParamName::new("PBC_KP_X"),
        3.0,
        param_type::REAL32,
        |d, m| out.push((d, m)),
    );
    assert_eq!(host.0.value("PBC_KP_X"), Some(1.0));
    assert_eq!(
        count(
            &out,
            |m| matches!(m, GcsOutbound::ParamValue(p) if p.value == 1.0)
        ),
        1
    );
    assert_eq!(texts(&out), vec!["not while flying".to_owned()]);
    assert!(!svc.take_changed());
}
