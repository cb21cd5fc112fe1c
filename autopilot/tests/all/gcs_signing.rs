//! MAVLink 2 signing (link::signing): golden frames from pymavlink both ways, the
//! allow-list, replays, old recordings, SETUP_SIGNING rules, the key file layout.
//! Golden bytes: `tools/golden/make_signing_frames.py` (pymavlink 2.4.50).

use autopilot::gcs::messages::{GcsInbound, GcsOutbound};
use autopilot::link::gcs_codec::GcsCodec;
use autopilot::link::signing::{
    KeyChange, KeyRecord, Reject, RejectReport, SecretKey, SetupRefused, SetupSigning,
    SigningState, Verdict, MAX_STREAMS, REPLAY_WINDOW,
};

// PYMAVLINK_ARM (57 bytes)
const PYMAVLINK_ARM: &str = "fd20010007ffbe4c00000000803f00000000000000000000000000000000000000000000000090010101d22c03ab896745230107eda12d021c";
// PYMAVLINK_HEARTBEAT (34 bytes)
const PYMAVLINK_HEARTBEAT: &str =
    "fd09010000010100000000000304020c5103035fe503ac8967452301172199883723";
const TIMESTAMP: u64 = 0x0123_4567_89AB;
const LINK_ID: u8 = 3;

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}

fn key() -> SecretKey {
    let mut k = [0u8; 32];
    for (i, b) in k.iter_mut().enumerate() {
        *b = i as u8;
    }
    SecretKey(k)
}

/// A state with `key` whose timestamp is `ts` (the next frame it signs carries ts + 1)
/// and no floor.
fn state_at(key: SecretKey, ts: u64, link_id: u8) -> SigningState {
    SigningState::new(Some(KeyRecord { key, timestamp: 0 }), ts, link_id)
}

/// An unsigned MAVLink 2 frame from 255/190 (payload zero-trimmed).
fn unsigned_v2(msg_id: u32, payload: &[u8]) -> Vec<u8> {
    let mut len = payload.len();
    while len > 1 && payload[len - 1] == 0 {
        len -= 1;
    }
    let id = msg_id.to_le_bytes();
    let mut b = vec![0xFD, len as u8, 0, 0, 0, 255, 190, id[0], id[1], id[2]];
    b.extend_from_slice(&payload[..len]);
    let crc = mavlink::calculate_crc(
        &b[1..],
        <mavlink::dialects::common::MavMessage as mavlink::Message>::extra_crc(msg_id),
    );
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// Sign an unsigned frame as a ground station would (our signer, another stream).
fn sign_as_gcs(frame: &[u8], key: SecretKey, ts: u64) -> Vec<u8> {
    let mut s = state_at(key, ts - 1, 7);
    let mut f = frame.to_vec();
    s.sign(&mut f, 0);
    f
}

fn arm_payload() -> Vec<u8> {
    let mut p = vec![0u8; 33];
    p[0..4].copy_from_slice(&1.0f32.to_le_bytes());
    p[28..30].copy_from_slice(&400u16.to_le_bytes());
    p[30] = 1;
    p[31] = 1;
    p
}

#[test]
fn a_frame_signed_by_pymavlink_is_accepted_once_and_decodes() {
    // Given our key and a clock at the frame's time
    let mut s = state_at(key(), TIMESTAMP, 0);
    let arm = hex(PYMAVLINK_ARM);
    // When pymavlink's signed COMMAND_LONG arrives: Then it is accepted as signed
    assert_eq!(s.check(&arm, 0), Verdict::Accept { signed: true });
    // and the codec frames it (the 13-byte trailer) into the arm command
    let mut got = Vec::new();
    GcsCodec::new(1, 1).decode_datagram(&arm, |r| got.push(r));
    assert!(
        matches!(got.as_slice(), [Ok(f)] if matches!(f.msg, GcsInbound::Command(c) if c.command == 400))
    );
    // When the very same bytes come again: Then refused as a replay
    assert_eq!(s.check(&arm, 0), Verdict::Reject(Reject::Replayed));
    assert_eq!(s.counters().rejected_replayed, 1);
}

#[test]
fn a_tampered_frame_or_a_wrong_key_is_refused() {
    let arm = hex(PYMAVLINK_ARM);
    // A flipped payload byte (CRC fixed up, so only the signature can tell)
    let mut tampered = arm.clone();
    tampered[10] ^= 0x01;
    let len = usize::from(tampered[1]);
    let crc = mavlink::calculate_crc(
        &tampered[1..10 + len],
        <mavlink::dialects::common::MavMessage as mavlink::Message>::extra_crc(76),
    );
    tampered[10 + len..12 + len].copy_from_slice(&crc.to_le_bytes());
    let mut s = state_at(key(), TIMESTAMP, 0);
    assert_eq!(s.check(&tampered, 0), Verdict::Reject(Reject::BadSignature));
    // Another key
    let mut other = state_at(SecretKey([9; 32]), TIMESTAMP, 0);
    assert_eq!(other.check(&arm, 0), Verdict::Reject(Reject::BadSignature));
    // A refused frame does not advance its stream: the genuine one still passes
    assert_eq!(s.check(&arm, 0), Verdict::Accept { signed: true });
}

#[test]
fn our_signer_produces_pymavlinks_bytes() {
    // Given the vehicle's HEARTBEAT from our codec (1/1, sequence 0) and pymavlink's
    // signed encoding of it (same key, link id 3, timestamp T + 1)
    let mut codec = GcsCodec::new(1, 1);
    let mut frame = codec
        .encode(&GcsOutbound::Heartbeat {
            base_mode: 81,
            custom_mode: 0x0403_0000,
            system_status: 3,
        })
        .to_vec();
    // When we sign it with our timestamp at T
    let mut s = state_at(key(), TIMESTAMP, LINK_ID);
    s.sign(&mut frame, 0);
    // Then the bytes are pymavlink's, flag, CRC and trailer included
    assert_eq!(frame, hex(PYMAVLINK_HEARTBEAT));
    assert_eq!(s.timestamp(), TIMESTAMP + 1);
    assert_eq!(s.counters().signed_out, 1);
}

#[test]
fn with_a_key_only_allow_listed_messages_pass_unsigned_and_without_one_everything_passes() {
    let hb = unsigned_v2(0, &[0, 0, 0, 0, 6, 8, 0, 4, 3]);
    let radio = unsigned_v2(109, &[1, 2, 3, 4, 5, 6, 7, 8, 9]);
    let arm = unsigned_v2(76, &arm_payload());
    let mut v1_arm = vec![0xFE, 33, 0, 255, 190, 76];
    v1_arm.extend_from_slice(&arm_payload());
    v1_arm.extend_from_slice(&[0, 0]);
    // No key: signing off, everything accepted (signed frames are not checked)
    let mut off = SigningState::new(None, TIMESTAMP, 0);
    for f in [&hb, &radio, &arm, &v1_arm, &hex(PYMAVLINK_ARM)] {
        assert_eq!(off.check(f, TIMESTAMP), Verdict::Accept { signed: false });
    }
    // Key set: HEARTBEAT and RADIO_STATUS pass unsigned; a command does not (v1 or v2)
    let mut on = state_at(key(), TIMESTAMP, 0);
    assert_eq!(on.check(&hb, 0), Verdict::Accept { signed: false });
    assert_eq!(on.check(&radio, 0), Verdict::Accept { signed: false });
    assert_eq!(on.check(&arm, 0), Verdict::Reject(Reject::Unsigned));
    assert_eq!(on.check(&v1_arm, 0), Verdict::Reject(Reject::Unsigned));
    // and the same command signed with the key passes
    let signed = sign_as_gcs(&arm, key(), TIMESTAMP + 10);
    assert_eq!(on.check(&signed, 0), Verdict::Accept { signed: true });
    // Our outgoing frames are signed only once a key is set
    let mut plain = hb.clone();
    off.sign(&mut plain, TIMESTAMP);
    assert_eq!(plain, hb);
}

#[test]
fn a_new_stream_older_than_the_window_is_refused_so_a_previous_runs_frames_fail() {
    let arm = unsigned_v2(76, &arm_payload());
    // A frame signed at T, seen by a vehicle whose clock is T + 59 s: a new stream, fine
    let frame = sign_as_gcs(&arm, key(), TIMESTAMP);
    let mut s = state_at(key(), TIMESTAMP + REPLAY_WINDOW - 100_000, 0);
    assert_eq!(s.check(&frame, 0), Verdict::Accept { signed: true });
    // at T + 60 s it is too old
    let mut s = state_at(key(), TIMESTAMP + REPLAY_WINDOW, 0);
    assert_eq!(s.check(&frame, 0), Verdict::Reject(Reject::TooOld));
    // A restart on a stored timestamp T (saved at shutdown, or ahead while running): a
    // frame of the earlier run (timestamp ≤ T) fails, although our wall clock is earlier
    let restarted = SigningState::new(
        Some(KeyRecord {
            key: key(),
            timestamp: TIMESTAMP,
        }),
        TIMESTAMP - 1_000_000,
        0,
    );
    assert_eq!(
        restarted.timestamp(),
        TIMESTAMP + 1,
        "resumes just past the floor"
    );
    let mut restarted = restarted;
    assert_eq!(restarted.check(&frame, 0), Verdict::Reject(Reject::TooOld));
    // while the ground station's next frame (its clock moved on) is accepted at once
    let next = sign_as_gcs(&arm, key(), TIMESTAMP + 100);
    assert_eq!(restarted.check(&next, 0), Verdict::Accept { signed: true });
    // The wall clock wins when it is later than the floor
    let late = SigningState::new(
        Some(KeyRecord {
            key: key(),
            timestamp: 5,
        }),
        TIMESTAMP,
        0,
    );
    assert_eq!(late.timestamp(), TIMESTAMP);
    // While running, the saved floor is ahead (a crash loses no protection); at shutdown
    // it is exact (a restart refuses nothing fresh)
    assert_eq!(late.record().map(|r| r.timestamp), Some(TIMESTAMP));
    assert_eq!(
        late.record_ahead(2_000_000).map(|r| r.timestamp),
        Some(TIMESTAMP + 2_000_000)
    );
}

#[test]
fn timestamps_are_per_stream_and_the_stream_table_is_bounded() {
    let mut s = state_at(key(), TIMESTAMP, 0);
    // Two systems interleaved: each stream's own order counts
    let frame_from = |sys: u8, ts: u64| {
        let mut f = unsigned_v2(76, &arm_payload());
        f[5] = sys;
        let len = usize::from(f[1]);
        let crc = mavlink::calculate_crc(
            &f[1..10 + len],
            <mavlink::dialects::common::MavMessage as mavlink::Message>::extra_crc(76),
        );
        f[10 + len..12 + len].copy_from_slice(&crc.to_le_bytes());
        sign_as_gcs(&f, key(), ts)
    };
    assert_eq!(
        s.check(&frame_from(200, TIMESTAMP + 5), 0),
        Verdict::Accept { signed: true }
    );
    assert_eq!(
        s.check(&frame_from(201, TIMESTAMP + 3), 0),
        Verdict::Accept { signed: true }
    );
    assert_eq!(
        s.check(&frame_from(200, TIMESTAMP + 4), 0),
        Verdict::Reject(Reject::Replayed)
    );
    assert_eq!(
        s.check(&frame_from(201, TIMESTAMP + 4), 0),
        Verdict::Accept { signed: true }
    );
    // 100 more systems: memory stays bounded, the newest streams are remembered
    for sys in 0..100u8 {
        assert_eq!(
            s.check(&frame_from(sys, TIMESTAMP + 10), 0),
            Verdict::Accept { signed: true }
        );
    }
    assert_eq!(
        s.check(&frame_from(99, TIMESTAMP + 10), 0),
        Verdict::Reject(Reject::Replayed)
    );
    const { assert!(MAX_STREAMS < 102) };
}

fn setup(key: SecretKey, ts: u64) -> SetupSigning {
    SetupSigning {
        target_system: 1,
        target_component: 1,
        key,
        initial_timestamp: ts,
    }
}

#[test]
fn setup_signing_rules() {
    let ours = (1, 1);
    let k2 = SecretKey([7; 32]);
    // No key: accepted unsigned (trust on first use), from any link
    let mut s = SigningState::new(None, TIMESTAMP, 0);
    assert!(matches!(
        s.setup(&setup(key(), TIMESTAMP + 50), false, false, false, ours),
        Ok(KeyChange::Set(r)) if r.key == key() && r.timestamp == TIMESTAMP + 50
    ));
    assert!(s.enabled());
    // Key set: unsigned refused, unless the link is trusted
    assert_eq!(
        s.setup(&setup(k2, 0), false, false, false, ours),
        Err(SetupRefused::NotSigned)
    );
    assert!(matches!(
        s.setup(&setup(k2, 0), false, true, false, ours),
        Ok(KeyChange::Set(_))
    ));
    // Signed with the current key: accepted; never while armed, even signed
    assert_eq!(
        s.setup(&setup(key(), 0), true, false, true, ours),
        Err(SetupRefused::Armed)
    );
    assert!(matches!(
        s.setup(&setup(key(), 0), true, false, false, ours),
        Ok(KeyChange::Set(_))
    ));
    // Addressed elsewhere: ignored
    let mut other = setup(k2, 0);
    other.target_system = 42;
    assert_eq!(
        s.setup(&other, true, false, false, ours),
        Err(SetupRefused::NotForUs)
    );
    // All-zero key and timestamp: signing off
    assert_eq!(
        s.setup(&setup(SecretKey([0; 32]), 0), true, false, false, ours),
        Ok(KeyChange::Disabled)
    );
    assert!(!s.enabled());
    assert_eq!(s.record(), None);
    // The payload round-trips (common.xml layout, trailing zeros trimmed on the wire)
    let req = setup(k2, 0x0102_0304_0506);
    assert_eq!(SetupSigning::from_payload(&req.to_payload()), req);
    assert_eq!(
        SetupSigning::from_payload(&req.to_payload()[..20]).key.0[..10],
        k2.0[..10]
    );
}

#[test]
fn the_key_file_is_px4s_40_byte_layout_and_the_passphrase_is_mavproxys() {
    let r = KeyRecord {
        key: key(),
        timestamp: TIMESTAMP,
    };
    let b = r.to_bytes();
    assert_eq!(&b[..32], &key().0);
    assert_eq!(&b[32..], &TIMESTAMP.to_le_bytes());
    assert_eq!(KeyRecord::from_bytes(&b), Ok(r));
    assert!(KeyRecord::from_bytes(&b[..39]).is_err());
    // MAVProxy: key = SHA-256(passphrase); sha256("abc") is the FIPS 180-2 vector
    assert_eq!(
        SecretKey::from_passphrase("abc").to_hex(),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
    // The key never shows in Debug output
    assert!(format!("{r:?}").contains("SecretKey(..)"));
    assert!(!format!("{r:?}").contains("[0, 1, 2"));
}

#[test]
fn refusals_are_reported_at_most_once_per_period_with_a_count() {
    let mut r = RejectReport::new(5.0);
    let t = r
        .on_reject(0.0, Reject::Unsigned, 76, 255, 190)
        .expect("first");
    assert_eq!(t, "Signing refused 1: unsigned msg 76 255/190");
    for i in 0..99 {
        assert!(r
            .on_reject(0.01 * f64::from(i), Reject::Unsigned, 76, 255, 190)
            .is_none());
    }
    let t = r
        .on_reject(5.0, Reject::BadSignature, 76, 255, 190)
        .expect("after 5 s");
    assert_eq!(t, "Signing refused 100: bad signature msg 76 255/190");
    assert!(t.len() <= 50, "fits a STATUSTEXT");
}
