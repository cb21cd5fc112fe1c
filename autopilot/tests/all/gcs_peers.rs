//! The UDP peer table: budgets in proportion to what a peer sent, probation, limits.

use autopilot::link::gcs_peers::{PeerLimits, PeerTable, Refused};
use std::net::SocketAddr;

fn addr(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}

/// Admit one datagram; returns the link id.
fn talk(
    t: &mut PeerTable,
    port: u16,
    len: usize,
    now: f64,
    next: &mut u16,
) -> Result<u16, Refused> {
    t.rate_check(0, addr(port), now)?;
    t.on_datagram(0, addr(port), len, now, || {
        *next += 1;
        *next
    })
}

/// Bytes of broadcast frames of `len` bytes that reach `port` when `n` are sent at `now`.
fn broadcast_to(t: &mut PeerTable, port: u16, len: usize, n: usize, now: f64) -> usize {
    let mut got = 0;
    for _ in 0..n {
        t.broadcast(
            len,
            now,
            |_, _| false,
            |_, a| {
                if a == addr(port) {
                    got += len;
                }
            },
        );
    }
    got
}

#[test]
fn a_new_peer_gets_at_most_the_bytes_it_sent_until_it_keeps_talking() {
    // Given a table and a peer that sent one 21-byte HEARTBEAT
    let mut t = PeerTable::new(PeerLimits::default());
    let mut next = 0;
    talk(&mut t, 1000, 21, 0.0, &mut next).expect("admitted");
    // When 100 broadcast frames of 21 bytes go out: Then it gets exactly one
    assert_eq!(broadcast_to(&mut t, 1000, 21, 100, 0.1), 21);
    assert!(!t.peers()[0].confirmed());
    // When it talks again 0.5 s after its first datagram: confirmed, ratio 512
    talk(&mut t, 1000, 21, 0.5, &mut next).expect("admitted");
    assert!(t.peers()[0].confirmed());
    assert_eq!(t.peers()[0].credit(), 512.0 * 21.0);
    assert_eq!(
        broadcast_to(&mut t, 1000, 40, 1000, 0.6),
        40 * (512 * 21 / 40)
    );
    // The credit is capped: a long silence after much talking buys ≤ 16 KiB.
    for k in 0..100 {
        talk(&mut t, 1000, 200, 1.0 + f64::from(k) * 0.01, &mut next).expect("admitted");
    }
    assert_eq!(t.peers()[0].credit(), 16384.0);
}

#[test]
fn silent_peers_are_forgotten_on_probation_sooner_than_confirmed_ones() {
    let mut t = PeerTable::new(PeerLimits::default());
    let mut next = 0;
    talk(&mut t, 1, 21, 0.0, &mut next).expect("probation peer");
    talk(&mut t, 2, 21, 0.0, &mut next).expect("peer");
    talk(&mut t, 2, 21, 1.0, &mut next).expect("confirmed");
    t.expire(4.5);
    let ports: Vec<u16> = t.peers().iter().map(|p| p.addr.port()).collect();
    assert_eq!(ports, vec![2], "probation peer gone after 3 s of silence");
    t.expire(11.5);
    assert!(
        t.peers().is_empty(),
        "confirmed peer gone after 10 s of silence"
    );
}

#[test]
fn a_flood_of_new_addresses_cannot_push_out_peers_that_keep_talking() {
    // Given a full table: 31 spoofed one-shot peers and one confirmed ground station
    let limits = PeerLimits::default();
    let mut t = PeerTable::new(limits);
    let mut next = 0;
    let gcs = talk(&mut t, 9999, 21, 0.0, &mut next).expect("gcs");
    talk(&mut t, 9999, 21, 1.0, &mut next).expect("gcs confirmed");
    for p in 0..31 {
        talk(&mut t, 2000 + p, 21, 1.0, &mut next).expect("room");
    }
    assert_eq!(t.peers().len(), limits.max_peers);
    // When 1000 more addresses arrive: they replace peers on probation, never the station
    for p in 0..1000 {
        talk(&mut t, 5000 + p, 21, 1.5, &mut next).expect("replaces a probation peer");
        assert!(t.by_link(gcs).is_some());
    }
    assert_eq!(t.peers().len(), limits.max_peers);
    assert_eq!(t.counters().evicted, 1000);
    // When every slot holds a confirmed peer that talks: a newcomer is refused
    let mut t = PeerTable::new(limits);
    for p in 0..limits.max_peers as u16 {
        talk(&mut t, 100 + p, 21, 0.0, &mut next).expect("room");
        talk(&mut t, 100 + p, 21, 1.0, &mut next).expect("confirmed");
    }
    assert_eq!(talk(&mut t, 7, 21, 1.5, &mut next), Err(Refused::TableFull));
    // And once one of them has been silent 3 s, the newcomer takes its slot
    for p in 1..limits.max_peers as u16 {
        talk(&mut t, 100 + p, 21, 4.1, &mut next).expect("still talking");
    }
    assert!(talk(&mut t, 7, 21, 4.2, &mut next).is_ok());
    assert!(t.peers().iter().all(|p| p.addr.port() != 100));
}

#[test]
fn a_peer_over_its_datagram_rate_is_dropped_before_decoding() {
    let mut t = PeerTable::new(PeerLimits::default());
    let mut next = 0;
    talk(&mut t, 1, 21, 0.0, &mut next).expect("admitted");
    // 2000 at once is the burst; the next ones at the same instant are refused
    let mut refused = 0;
    for _ in 0..2100 {
        if talk(&mut t, 1, 21, 0.0, &mut next).is_err() {
            refused += 1;
        }
    }
    assert_eq!(refused, 101);
    // and after 0.1 s, 100 more are allowed (1000 per second)
    let mut ok = 0;
    for _ in 0..200 {
        if talk(&mut t, 1, 21, 0.1, &mut next).is_ok() {
            ok += 1;
        }
    }
    assert_eq!(ok, 100);
    assert_eq!(t.counters().rate_limited, 201);
}
