//! A hostile UDP relay between the autopilot and the simulator, for the fault tests: drops,
//! duplicates and reorders HIL datagrams, seeded (the same seed, the same decisions).
//!
//! The autopilot is started with `--sim 127.0.0.1:<relay.port>`; the relay forwards to the
//! simulator's port and back to whichever address last talked to it from the autopilot
//! side. Reordering holds a datagram back and releases it after the next one in the same
//! direction (so it arrives late, after a newer one); a duplicate is sent twice.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// Per-mille rates of what the relay does to each datagram, per direction.
#[derive(Debug, Clone, Copy, Default)]
pub struct Faults {
    /// Dropped.
    pub loss: u64,
    /// Held back and sent after the next datagram.
    pub reorder: u64,
    /// Sent twice.
    pub duplicate: u64,
}

/// SplitMix64: small, seeded, good enough for fault decisions.
#[derive(Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn per_mille(&mut self, p: u64) -> bool {
        self.next() % 1000 < p
    }
}

/// What the relay did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RelayCounts {
    pub forwarded: u64,
    pub dropped: u64,
    pub reordered: u64,
    pub duplicated: u64,
}

pub struct Relay {
    pub port: u16,
    stop: Arc<AtomicBool>,
    counts: Arc<[AtomicU64; 4]>,
    threads: Vec<JoinHandle<()>>,
}

impl Relay {
    /// A relay in front of the simulator at `sim_port`.
    pub fn start(sim_port: u16, faults: Faults, seed: u64) -> Relay {
        let front = UdpSocket::bind("127.0.0.1:0").expect("bind front");
        let back = UdpSocket::bind("127.0.0.1:0").expect("bind back");
        let timeout = Some(Duration::from_millis(20));
        front.set_read_timeout(timeout).expect("timeout");
        back.set_read_timeout(timeout).expect("timeout");
        let port = front.local_addr().expect("addr").port();
        let sim: SocketAddr = format!("127.0.0.1:{sim_port}").parse().expect("addr");
        let autopilot: Arc<Mutex<Option<SocketAddr>>> = Arc::new(Mutex::new(None));
        let stop = Arc::new(AtomicBool::new(false));
        let counts: Arc<[AtomicU64; 4]> = Arc::new(Default::default());
        let mut threads = Vec::new();
        for dir in 0..2u64 {
            let (rx, tx) = if dir == 0 {
                (
                    front.try_clone().expect("clone"),
                    back.try_clone().expect("clone"),
                )
            } else {
                (
                    back.try_clone().expect("clone"),
                    front.try_clone().expect("clone"),
                )
            };
            let (stop, counts, autopilot) = (stop.clone(), counts.clone(), autopilot.clone());
            threads.push(std::thread::spawn(move || {
                let mut rng = SplitMix(seed.wrapping_mul(31).wrapping_add(dir));
                let mut buf = [0u8; 2048];
                let mut held: Option<Vec<u8>> = None;
                while !stop.load(Ordering::Relaxed) {
                    let Ok((n, src)) = rx.recv_from(&mut buf) else {
                        continue;
                    };
                    let to = if dir == 0 {
                        *autopilot.lock().expect("lock") = Some(src);
                        Some(sim)
                    } else {
                        *autopilot.lock().expect("lock")
                    };
                    let Some(to) = to else { continue };
                    if rng.per_mille(faults.loss) {
                        counts[1].fetch_add(1, Ordering::Relaxed);
                        continue;
                    }
                    let data = buf[..n].to_vec();
                    if held.is_none() && rng.per_mille(faults.reorder) {
                        counts[2].fetch_add(1, Ordering::Relaxed);
                        held = Some(data);
                        continue;
                    }
                    let copies = if rng.per_mille(faults.duplicate) {
                        counts[3].fetch_add(1, Ordering::Relaxed);
                        2
                    } else {
                        1
                    };
                    for _ in 0..copies {
                        let _ = tx.send_to(&data, to);
                        counts[0].fetch_add(1, Ordering::Relaxed);
                    }
                    if let Some(late) = held.take() {
                        let _ = tx.send_to(&late, to);
                        counts[0].fetch_add(1, Ordering::Relaxed);
                    }
                }
            }));
        }
        Relay {
            port,
            stop,
            counts,
            threads,
        }
    }

    pub fn counts(&self) -> RelayCounts {
        let c = |i: usize| self.counts[i].load(Ordering::Relaxed);
        RelayCounts {
            forwarded: c(0),
            dropped: c(1),
            reordered: c(2),
            duplicated: c(3),
        }
    }

    pub fn stop(mut self) -> RelayCounts {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        self.counts()
    }
}
