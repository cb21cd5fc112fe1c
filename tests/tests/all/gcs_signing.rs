//! MAVLink 2 signing end to end with the real `autopilot` binary (no simulator needed: the
//! ground-station links run on their own): provisioning on first use, persistence across
//! restarts, replays from a previous run, disabling. The ground station signs with the
//! autopilot crate's own state machine (checked against pymavlink's bytes in
//! `autopilot/tests/gcs_signing.rs`); `tests/python/test_signing.py` does it with pymavlink.

use crate::common;
use crate::gcs_wire;

use autopilot::link::signing::{
    ticks_from_unix_us, KeyRecord, SecretKey, SetupSigning, SigningState, SETUP_SIGNING_ID,
};
use common::*;
use gcs_wire::{command_long, frame_v2, Gcs};
use std::path::Path;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

const REQUEST_MESSAGE: u16 = 512;
const AUTOPILOT_VERSION: f32 = 148.0;

fn now_ticks() -> u64 {
    let us = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .expect("clock")
        .as_micros() as u64;
    ticks_from_unix_us(us)
}

/// A ground station's signer (its own stream: link id 5), at the wall clock.
fn gcs_signer(key: SecretKey) -> SigningState {
    let mut s = SigningState::new(None, now_ticks(), 5);
    s.provision(KeyRecord {
        key,
        timestamp: now_ticks(),
    });
    s
}

fn signed(signer: &mut SigningState, mut frame: Vec<u8>) -> Vec<u8> {
    signer.sign(&mut frame, now_ticks());
    frame
}

fn request(gcs: &Gcs) -> Vec<u8> {
    let seq = gcs.seq();
    command_long(
        seq,
        REQUEST_MESSAGE,
        [AUTOPILOT_VERSION, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// Whether `bytes` (a REQUEST_MESSAGE) gets its COMMAND_ACK within 1.5 s.
fn answered(gcs: &Gcs, bytes: &[u8]) -> bool {
    gcs.send(bytes);
    gcs.wait_for(Duration::from_millis(1500), |f| {
        f.command_ack()
            .filter(|(c, _)| *c == REQUEST_MESSAGE)
            .map(|_| ())
    })
    .is_some()
}

fn setup_signing(gcs: &Gcs, key: SecretKey, ts: u64) -> Vec<u8> {
    let p = SetupSigning {
        target_system: 1,
        target_component: 1,
        key,
        initial_timestamp: ts,
    }
    .to_payload();
    let seq = gcs.seq();
    frame_v2(255, 190, seq, SETUP_SIGNING_ID, &p)
}

fn autopilot(gcs: &Gcs, dir: &Path, extra: &[&str]) -> Proc {
    let remote = gcs.addr().to_string();
    let mut args = vec![
        "--gcs-udp",
        remote.as_str(),
        "--gcs-bind",
        "127.0.0.1:0",
        "--no-tcp",
        "--data-dir",
        dir.to_str().expect("utf-8"),
    ];
    args.extend_from_slice(extra);
    start_autopilot(free_udp_port(), &args)
}

fn key_file(dir: &Path) -> Option<(KeyRecord, u32)> {
    let p = dir.join("mavlink-signing-key.bin");
    let b = std::fs::read(&p).ok()?;
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(&p).ok()?.permissions().mode() & 0o777;
    Some((KeyRecord::from_bytes(&b).expect("40 bytes"), mode))
}

fn texts(gcs: &Gcs, d: Duration) -> Vec<String> {
    gcs.collect(d)
        .iter()
        .filter_map(|f| f.statustext())
        .collect()
}

#[test]
fn a_signed_frame_recorded_in_a_previous_run_is_refused_after_a_restart() {
    // Given an autopilot started with a passphrase file (--signing-key)
    let dir = scratch_dir("signing-restart");
    let pass = dir.join("pass.txt");
    std::fs::write(&pass, "correct horse battery staple\n").expect("write");
    let key = SecretKey::from_passphrase("correct horse battery staple");
    let mut gcs = Gcs::bind();
    let mut ap = autopilot(
        &gcs,
        &dir,
        &["--signing-key", pass.to_str().expect("utf-8")],
    );
    gcs.wait_vehicle(Duration::from_secs(20));
    let mut signer = gcs_signer(key);

    // When a signed request is sent: answered; an unsigned one: not; the vehicle signs
    let recorded = signed(&mut signer, request(&gcs));
    assert!(answered(&gcs, &recorded), "signed request; {}", ap.log());
    assert!(!answered(&gcs, &request(&gcs)), "unsigned request answered");
    let frames = gcs.collect(Duration::from_millis(1500));
    assert!(
        !frames.is_empty() && frames.iter().all(|f| f.signed),
        "vehicle frames unsigned"
    );
    // and the recorded bytes sent again are a replay
    assert!(!answered(&gcs, &recorded), "replay answered");

    // When the autopilot stops (saving its timestamp) and starts again on the same key store
    assert!(ap.interrupt(), "{}", ap.log());
    let (rec, mode) = key_file(&dir).expect("key file");
    assert_eq!(mode, 0o600);
    assert_eq!(rec.key, key);
    assert!(
        rec.timestamp >= now_ticks() - 6_000_000,
        "timestamp saved at shutdown"
    );
    let mut ap = autopilot(&gcs, &dir, &[]);
    gcs.wait_vehicle(Duration::from_secs(20));

    // Then the frame recorded in the previous run is refused, a fresh signed one answered,
    // an unsigned one still refused (the key persisted without --signing-key)
    assert!(
        !answered(&gcs, &recorded),
        "a frame of the previous run was accepted"
    );
    assert!(
        answered(&gcs, &signed(&mut signer, request(&gcs))),
        "{}",
        ap.log()
    );
    assert!(!answered(&gcs, &request(&gcs)));
    assert!(ap.interrupt(), "{}", ap.log());
    let counters = ap.counters();
    assert!(counters["rejected_too_old"] >= 1.0, "{counters:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn setup_signing_sets_the_first_key_unsigned_then_only_signed_and_zero_disables() {
    // Given an autopilot without a key: signing off
    let dir = scratch_dir("signing-setup");
    let mut gcs = Gcs::bind();
    let mut ap = autopilot(&gcs, &dir, &[]);
    gcs.wait_vehicle(Duration::from_secs(20));
    assert!(
        answered(&gcs, &request(&gcs)),
        "signing off: unsigned answered"
    );
    assert!(key_file(&dir).is_none());

    // When an unsigned SETUP_SIGNING sets a key (trust on first use)
    let key = SecretKey([0x5A; 32]);
    let bytes = setup_signing(&gcs, key, now_ticks());
    gcs.send(&bytes);
    let t = texts(&gcs, Duration::from_millis(1500));
    assert!(t.iter().any(|t| t.contains("Signing: key set")), "{t:?}");
    // Then it is stored (0600), unsigned requests are refused, signed ones answered
    let mut ok = false;
    for _ in 0..20 {
        if key_file(&dir).is_some_and(|(r, m)| r.key == key && m == 0o600) {
            ok = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(ok, "key file {:?}", key_file(&dir).map(|(_, m)| m));
    let mut signer = gcs_signer(key);
    assert!(!answered(&gcs, &request(&gcs)));
    assert!(answered(&gcs, &signed(&mut signer, request(&gcs))));
    // and another unsigned SETUP_SIGNING cannot change it
    gcs.send(&setup_signing(&gcs, SecretKey([0x11; 32]), 0));
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(key_file(&dir).map(|(r, _)| r.key), Some(key));
    assert!(answered(&gcs, &signed(&mut signer, request(&gcs))));

    // When a signed all-zero SETUP_SIGNING arrives: Then signing is off, the file removed
    let off = signed(&mut signer, setup_signing(&gcs, SecretKey([0; 32]), 0));
    gcs.send(&off);
    let t = texts(&gcs, Duration::from_millis(1500));
    assert!(t.iter().any(|t| t.contains("Signing: disabled")), "{t:?}");
    assert!(answered(&gcs, &request(&gcs)), "signing off again");
    assert!(ap.interrupt(), "{}", ap.log());
    assert!(key_file(&dir).is_none(), "key file removed");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn after_a_crash_a_frame_recorded_before_the_last_periodic_save_is_refused() {
    // Given a signing autopilot that accepted a signed frame, then saved its timestamp
    // (every 10 s, ahead by 20 s) and was killed (SIGKILL: no shutdown save)
    let dir = scratch_dir("signing-crash");
    let pass = dir.join("pass.txt");
    std::fs::write(&pass, "crash test passphrase").expect("write");
    let key = SecretKey::from_passphrase("crash test passphrase");
    let mut gcs = Gcs::bind();
    let mut ap = autopilot(
        &gcs,
        &dir,
        &["--signing-key", pass.to_str().expect("utf-8")],
    );
    gcs.wait_vehicle(Duration::from_secs(20));
    let mut signer = gcs_signer(key);
    let recorded = signed(&mut signer, request(&gcs));
    assert!(answered(&gcs, &recorded), "{}", ap.log());
    let first = key_file(&dir).expect("key file").0.timestamp;
    let mut saved = first;
    for _ in 0..300 {
        std::thread::sleep(Duration::from_millis(100));
        saved = key_file(&dir).expect("key file").0.timestamp;
        if saved != first {
            break;
        }
    }
    assert!(saved > first, "no periodic save within 30 s");
    ap.kill();
    // When it restarts on that store
    let mut ap = autopilot(&gcs, &dir, &[]);
    gcs.wait_vehicle(Duration::from_secs(20));
    // Then the recorded frame is refused
    assert!(
        !answered(&gcs, &recorded),
        "a frame of the crashed run was accepted"
    );
    assert!(ap.interrupt(), "{}", ap.log());
    let c = ap.counters();
    assert!(c["rejected_too_old"] >= 1.0, "{c:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
