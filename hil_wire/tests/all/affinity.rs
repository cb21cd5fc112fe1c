//! `hil_wire::affinity`: the `--cpu` option, the CPU `auto` picks, and the autopilot's pace
//! watcher (pinning itself is tested inside the module, on a thread of its own).

use hil_wire::affinity::*;
use std::time::Duration;

#[test]
fn parses_the_three_forms_and_rejects_others() {
    assert_eq!("auto".parse::<CpuChoice>(), Ok(CpuChoice::Auto));
    assert_eq!("none".parse::<CpuChoice>(), Ok(CpuChoice::None));
    assert_eq!(" 1 ".parse::<CpuChoice>(), Ok(CpuChoice::Cpu(1)));
    assert!(matches!(
        "-1".parse::<CpuChoice>(),
        Err(AffinityError::Parse(_))
    ));
    assert!(matches!(
        "fast".parse::<CpuChoice>(),
        Err(AffinityError::Parse(_))
    ));
    for c in [CpuChoice::Auto, CpuChoice::None, CpuChoice::Cpu(3)] {
        assert_eq!(c.to_string().parse::<CpuChoice>(), Ok(c));
    }
    assert_eq!(CpuChoice::Auto.at_start(), CpuChoice::None);
    assert_eq!(CpuChoice::Cpu(2).at_start(), CpuChoice::Cpu(2));
}

#[test]
fn auto_gives_both_ends_the_same_cpu_and_spreads_ports() {
    // Given the CPUs a process may use (possibly restricted by taskset)
    let allowed = [0, 1];
    // Then both ends of the link on one port agree, and neighbouring ports alternate
    assert_eq!(auto_cpu(&allowed, 4560), Some(0));
    assert_eq!(auto_cpu(&allowed, 4561), Some(1));
    assert_eq!(auto_cpu(&[2, 5, 7], 4561), Some(5)); // 4561 mod 3 = 1: the second
    assert_eq!(auto_cpu(&[3], 4561), Some(3));
    assert_eq!(auto_cpu(&[], 4560), None);
}

#[test]
fn none_never_pins() {
    assert_eq!(pin(CpuChoice::None, 4560), Ok(None));
}

#[test]
fn auto_pin_pins_in_lockstep_and_unpins_at_real_time_pace() {
    let ms = Duration::from_millis;
    let us = Duration::from_micros;
    // Given frames 4 ms of simulation apart arriving 12 µs apart (lockstep, ~330×)
    let mut a = AutoPin::new();
    let mut changes = Vec::new();
    for k in 0..200u64 {
        changes.extend(a.observe(k * 4000, us(12 * k)));
    }
    // Then exactly one Pin, after FAST_FRAMES intervals
    assert_eq!(changes, vec![PinChange::Pin]);
    assert!(a.pinned());
    // When the simulator restarts (time goes back) at real-time pace (4 ms apart)
    let base = ms(10);
    let mut changes = Vec::new();
    let mut at = None;
    for k in 0..600u64 {
        if let Some(c) = a.observe(k * 4000, base + ms(4 * k)) {
            changes.push(c);
            at = Some(k);
        }
    }
    // Then one Unpin, SLOW_FRAMES intervals after the restart frame
    assert_eq!(changes, vec![PinChange::Unpin]);
    assert_eq!(at, Some(u64::from(AutoPin::SLOW_FRAMES)));
    assert!(!a.pinned());
}

#[test]
fn auto_pin_never_pins_at_real_time_or_on_repeats() {
    let mut a = AutoPin::new();
    for k in 0..1000u64 {
        // 1.5× real time: not lockstep
        assert_eq!(a.observe(k * 4000, Duration::from_micros(k * 2667)), None);
    }
    // The same frame over and over (repeats) never counts as fast
    for k in 0..1000u64 {
        assert_eq!(a.observe(8000, Duration::from_micros(k)), None);
    }
    assert!(!a.pinned());
}
