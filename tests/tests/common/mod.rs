//! Shared helpers of the SITL end-to-end tests: build and start the real `sim_bridge` and
//! `autopilot` binaries, stop them (SIGINT, so they log their counters), parse their
//! counters and the simulator's `--trace` CSV.
//!
//! The binaries are taken from `$SLUNG_BIN_DIR` when it is set (`tools/test.sh` builds them
//! and sets it); otherwise they are built once per test process in the test's own profile
//! (`mission::binaries`: `env!("CARGO_BIN_EXE_…")` only works inside the binaries' own
//! crates).

#![allow(dead_code)]

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The workspace root (parent of this crate).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

/// Paths of the two binaries: `$SLUNG_BIN_DIR`, else built (`cargo build` of this test's
/// own profile, once per test process) by `mission::binaries::find_or_build`. A failure
/// panics with the command to run: a test that needs the binaries never passes without them.
pub fn binaries() -> &'static (PathBuf, PathBuf) {
    static BINS: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    BINS.get_or_init(|| match mission::binaries::find_or_build() {
        Ok(dir) => (dir.join("sim_bridge"), dir.join("autopilot")),
        Err(e) => panic!("{e}"),
    })
}

/// A scenario file of `mission/scenarios`.
pub fn scenario(name: &str) -> PathBuf {
    workspace_root()
        .join("mission")
        .join("scenarios")
        .join(format!("{name}.toml"))
}

/// A free UDP port on 127.0.0.1 (bound and released; good enough for tests).
pub fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("free port")
        .port()
}

/// A scratch directory for one test.
pub fn scratch_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slung-sitl-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// A started binary; killed when dropped if still running.
///
/// Its stderr is read as it comes by a thread: a pipe read only at exit fills after 64 KiB
/// and then blocks the process in its next log write (a chatty run hung that way).
pub struct Proc {
    pub name: &'static str,
    child: Option<Child>,
    reader: Option<std::thread::JoinHandle<String>>,
    stderr: String,
}

impl Proc {
    /// Start `bin` with `args`, stderr captured (the logs), stdout discarded.
    pub fn start(name: &'static str, bin: &Path, args: &[String]) -> Proc {
        let child = Command::new(bin)
            .args(args)
            .env("RUST_LOG", "info")
            .env("NO_COLOR", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("start {}: {e}", bin.display()));
        let mut child = child;
        let reader = child.stderr.take().map(|mut e| {
            std::thread::spawn(move || {
                let mut bytes = Vec::new();
                let _ = e.read_to_end(&mut bytes);
                String::from_utf8_lossy(&bytes).into_owned()
            })
        });
        Proc {
            name,
            child: Some(child),
            reader,
            stderr: String::new(),
        }
    }

    /// Process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, |c| c.id())
    }

    /// Still running?
    pub fn running(&mut self) -> bool {
        matches!(self.child.as_mut().map(|c| c.try_wait()), Some(Ok(None)))
    }

    /// Wait up to `timeout` for it to exit by itself; returns its success, `None` on timeout.
    pub fn wait_exit(&mut self, timeout: Duration) -> Option<bool> {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(Ok(Some(status))) = self.child.as_mut().map(|c| c.try_wait()) {
                self.collect();
                return Some(status.success());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }

    /// SIGINT (Ctrl-C) this process only, then wait for it (kill after 10 s).
    pub fn interrupt(&mut self) -> bool {
        let pid = self.pid().to_string();
        let _ = Command::new("kill").args(["-INT", &pid]).status();
        match self.wait_exit(Duration::from_secs(10)) {
            Some(ok) => ok,
            None => {
                self.kill();
                false
            }
        }
    }

    /// SIGKILL this process only.
    pub fn kill(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
        self.collect();
    }

    fn collect(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.wait();
        }
        if let Some(r) = self.reader.take() {
            self.stderr = r.join().unwrap_or_default();
        }
    }

    /// Everything it logged (after it exited).
    pub fn log(&self) -> &str {
        &self.stderr
    }

    /// The last `counters:` line it logged, as key → value.
    pub fn counters(&self) -> HashMap<String, f64> {
        let line = self
            .stderr
            .lines()
            .rev()
            .find(|l| l.contains("counters:"))
            .unwrap_or_else(|| panic!("{}: no counters line in log:\n{}", self.name, self.stderr));
        line.split_whitespace()
            .filter_map(|kv| kv.split_once('='))
            .filter_map(|(k, v)| v.parse::<f64>().ok().map(|v| (k.to_string(), v)))
            .collect()
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.child.is_some() {
            self.kill();
        }
    }
}

/// Start the simulator on `port` with extra `args`.
pub fn start_sim(port: u16, args: &[&str]) -> Proc {
    let (sim, _) = binaries();
    let mut a = vec!["--bind".to_string(), format!("127.0.0.1:{port}")];
    a.extend(args.iter().map(|s| s.to_string()));
    Proc::start("sim_bridge", sim, &a)
}

/// Start the autopilot talking to the simulator on `sim_port`, with extra `args`.
pub fn start_autopilot(sim_port: u16, args: &[&str]) -> Proc {
    let (_, ap) = binaries();
    let mut a = vec!["--sim".to_string(), format!("127.0.0.1:{sim_port}")];
    a.extend(args.iter().map(|s| s.to_string()));
    Proc::start("autopilot", ap, &a)
}

/// One row of the simulator's `--trace` CSV.
#[derive(Debug, Clone, Copy)]
pub struct TraceRow {
    pub time_s: f64,
    pub position_m: [f64; 3],
    pub velocity_m_s: [f64; 3],
    pub euler_rad: [f64; 3],
    pub swing_rad: [f64; 2],
    pub taut: bool,
    pub command: [f64; 4],
    pub armed: bool,
}

/// Read a `--trace` CSV.
pub fn read_trace(path: &Path) -> Vec<TraceRow> {
    let text = std::fs::read_to_string(path).expect("read trace");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(
        header.starts_with("time_s,x_m"),
        "unexpected header {header}"
    );
    let lines: Vec<&str> = lines.collect();
    let n = lines.len();
    lines
        .iter()
        .enumerate()
        // A killed simulator may leave a partial last line.
        .filter(|(i, l)| *i + 1 < n || (l.split(',').count() == 19 && text.ends_with('\n')))
        .map(|(_, l)| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
            assert_eq!(v.len(), 19, "row {l}");
            TraceRow {
                time_s: v[0],
                position_m: [v[1], v[2], v[3]],
                velocity_m_s: [v[4], v[5], v[6]],
                euler_rad: [v[7], v[8], v[9]],
                swing_rad: [v[10], v[11]],
                taut: v[12] != 0.0,
                command: [v[14], v[15], v[16], v[17]],
                armed: v[18] != 0.0,
            }
        })
        .collect()
}

/// Wait until the trace file at `path` has more than `lines` lines (the simulator writes it
/// buffered), or `timeout` passes; returns whether it did.
pub fn wait_for_trace(path: &Path, lines: usize, timeout: Duration) -> bool {
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        if std::fs::read_to_string(path).is_ok_and(|t| t.lines().count() > lines) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

/// Angle of the cable from the vertical, rad: cos α = cos θ_l · cos φ_l (eq. 2).
pub fn swing_angle_rad(swing: [f64; 2]) -> f64 {
    (swing[0].cos() * swing[1].cos()).clamp(-1.0, 1.0).acos()
}

/// Largest swing (deg) and position error from `target` (m) over [from, to).
pub fn worst_in(rows: &[TraceRow], target: [f64; 3], from: f64, to: f64) -> (f64, f64) {
    let mut swing: f64 = 0.0;
    let mut err: f64 = 0.0;
    for r in rows.iter().filter(|r| r.time_s >= from && r.time_s < to) {
        swing = swing.max(swing_angle_rad(r.swing_rad).to_degrees());
        let e = (0..3)
            .map(|i| (r.position_m[i] - target[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        err = err.max(e);
    }
    (swing, err)
}
