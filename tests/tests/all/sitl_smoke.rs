//! Smoke test of the SITL pair: the real `sim_bridge` and `autopilot` binaries fly a
//! Case-1-like hover over UDP in lockstep (`--speed 0`) for 8 simulated seconds, and the
//! vehicle stays up.

use crate::common;

use common::*;
use std::time::Duration;

#[test]
fn lockstep_hover_over_udp_stays_up() {
    // Given both binaries, Case 1 (hover at 10 m, payload released from φ_l = 30°)
    let port = free_udp_port();
    let dir = scratch_dir("smoke");
    let trace = dir.join("trace.csv");
    let case1 = scenario("case1");
    let case1 = case1.to_str().expect("utf-8 path");
    let mut sim = start_sim(
        port,
        &[
            "--scenario",
            case1,
            "--duration",
            "8",
            "--trace",
            trace.to_str().expect("utf-8 path"),
        ],
    );
    let mut ap = start_autopilot(port, &["--scenario", case1]);
    // When the simulator runs its 8 s (lockstep: as fast as the pair goes)
    let sim_ok = sim.wait_exit(Duration::from_secs(120));
    let ap_ok = ap.interrupt();
    assert_eq!(sim_ok, Some(true), "sim_bridge log:\n{}", sim.log());
    assert!(ap_ok, "autopilot log:\n{}", ap.log());

    // Then every frame was answered exactly once, nothing was malformed or resent
    let s = sim.counters();
    let a = ap.counters();
    assert_eq!(s["accepted"], 2001.0, "sim: {s:?}");
    assert_eq!(s["malformed"], 0.0);
    assert_eq!(s["duplicates"], 0.0);
    assert_eq!(a["frames_stepped"], 2001.0, "autopilot: {a:?}");
    assert_eq!(a["ticks"], 2001.0);
    assert_eq!(a["malformed"], 0.0);
    assert_eq!(a["faults"], 0.0);
    // And the vehicle stayed up near 10 m, armed, with finite commands in 0..1.
    let rows = read_trace(&trace);
    assert_eq!(rows.len(), 2001);
    for r in &rows[1..] {
        assert!(r.armed, "disarmed at t = {}", r.time_s);
        assert!(
            (r.position_m[2] - 10.0).abs() < 1.0 && r.position_m[0].abs() < 2.0,
            "left the hover at t = {}: {:?}",
            r.time_s,
            r.position_m
        );
        assert!(r
            .command
            .iter()
            .all(|c| c.is_finite() && (0.0..=1.0).contains(c)));
    }
    // The swing is being damped: smaller in the last second than the initial 30°.
    let (late_swing, _) = worst_in(&rows, [0.0, 0.0, 10.0], 7.0, 8.1);
    assert!(late_swing < 25.0, "swing still {late_swing:.1}° after 7 s");
    let _ = std::fs::remove_dir_all(&dir);
}
