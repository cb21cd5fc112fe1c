//! Shared by the PX4 and ArduPilot end-to-end tests: start the real `sim_bridge` binary on
//! free ports, watch its log (stderr) line by line, stop it (SIGINT: it logs its counters),
//! parse a `counters:` line and a `--trace` CSV. No wall-clock bound is tight: the
//! simulator only moves when the test's client answers (lockstep); the generous timeouts
//! only catch a hung process.

#![allow(dead_code)]

pub mod ardupilot_parser;

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};

/// Only a hung process takes this long.
pub const HUNG: Duration = Duration::from_secs(120);

/// A free TCP port on 127.0.0.1 (bound and released).
pub fn free_tcp_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("free port")
        .port()
}

/// A free UDP port on 127.0.0.1 (bound and released).
pub fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("free port")
        .port()
}

/// A scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slung-protocol-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// The running simulator with its log.
pub struct Sim {
    child: Child,
    lines: Receiver<String>,
    pub log: Vec<String>,
}

impl Sim {
    /// Start `sim_bridge` with `args` (`--cpu none` added).
    pub fn start(args: &[&str]) -> Sim {
        let mut child = Command::new(env!("CARGO_BIN_EXE_sim_bridge"))
            .args(args)
            .args(["--cpu", "none"])
            .env("RUST_LOG", "info")
            .env("NO_COLOR", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start sim_bridge");
        let stderr = child.stderr.take().expect("stderr");
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Sim {
            child,
            lines: rx,
            log: Vec::new(),
        }
    }

    fn drain(&mut self) {
        while let Ok(l) = self.lines.try_recv() {
            self.log.push(l);
        }
    }

    /// Wait for a log line containing `needle` (the first one not seen before this call
    /// counts too); panics with the log if the process exits or hangs.
    pub fn wait_for(&mut self, needle: &str) -> String {
        self.drain();
        if let Some(l) = self.log.iter().find(|l| l.contains(needle)) {
            return l.clone();
        }
        let end = Instant::now() + HUNG;
        while Instant::now() < end {
            match self.lines.recv_timeout(Duration::from_millis(100)) {
                Ok(l) => {
                    let hit = l.contains(needle);
                    self.log.push(l.clone());
                    if hit {
                        return l;
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    panic!(
                        "sim_bridge exited before {needle:?}:\n{}",
                        self.log.join("\n")
                    )
                }
                Err(_) => {}
            }
        }
        panic!("no {needle:?} in the log:\n{}", self.log.join("\n"));
    }

    /// True when a log line so far contains `needle` (does not wait).
    pub fn saw(&mut self, needle: &str) -> bool {
        self.drain();
        self.log.iter().any(|l| l.contains(needle))
    }

    /// SIGINT (Ctrl-C) and wait for the exit; returns the whole log.
    pub fn stop(self) -> Vec<String> {
        let _ = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status();
        self.wait_exit()
    }

    /// Wait for the process to end by itself (`--duration`); returns the whole log.
    pub fn wait_exit(mut self) -> Vec<String> {
        let end = Instant::now() + HUNG;
        loop {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            if Instant::now() > end {
                let _ = self.child.kill();
                panic!("sim_bridge did not exit:\n{}", self.log.join("\n"));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        // The reader thread ends at EOF.
        for l in self.lines.iter() {
            self.log.push(l);
        }
        std::mem::take(&mut self.log)
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `key=value` pairs of the last `counters:` line of `log`.
pub fn counters(log: &[String]) -> HashMap<String, String> {
    let line = log
        .iter()
        .rev()
        .find(|l| l.contains("counters:"))
        .unwrap_or_else(|| panic!("no counters line:\n{}", log.join("\n")));
    line.split_whitespace()
        .filter_map(|w| w.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// A counter as a number.
pub fn counter(c: &HashMap<String, String>, key: &str) -> u64 {
    c.get(key)
        .unwrap_or_else(|| panic!("no counter {key} in {c:?}"))
        .parse()
        .expect("number")
}

/// The rows of a `--trace` CSV by column name.
pub fn read_trace(path: &Path) -> Vec<HashMap<String, f64>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(k, v)| (k.to_string(), v.parse().expect("number")))
                .collect()
        })
        .collect()
}
