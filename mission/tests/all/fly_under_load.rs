//! A flight over MAVLink completes under CPU load (issue 12, item 4): `mission fly` in
//! lockstep (`--speed 0`) beside CPU-bound processes (one busy loop per CPU, at the same
//! priority) gives the whole trace and exactly the numbers of the in-process run. Before the
//! fix a loaded machine could end it early with an incomplete trace.
//!
//! The binaries come from `$SLUNG_BIN_DIR`; without it the test prints why and skips.

use std::process::{Child, Command, Stdio};

use mission::inprocess::{self, RunOptions};
use mission::scenario::{Controller, Scenario};

/// Busy loops (`sh -c 'while :; do :; done'`), killed (by pid) when dropped.
struct CpuHogs(Vec<Child>);

impl CpuHogs {
    fn start(n: usize) -> Self {
        Self(
            (0..n)
                .map(|_| {
                    Command::new("sh")
                        .args(["-c", "while :; do :; done"])
                        .stdin(Stdio::null())
                        .stdout(Stdio::null())
                        .stderr(Stdio::null())
                        .spawn()
                        .expect("start a busy loop")
                })
                .collect(),
        )
    }
}

impl Drop for CpuHogs {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

#[test]
fn a_lockstep_flight_over_mavlink_completes_beside_cpu_bound_processes() {
    // The binaries from SLUNG_BIN_DIR, else found or built (never a silent skip).
    let bins = mission::binaries::find_or_build().unwrap_or_else(|e| panic!("{e}"));
    let out = std::env::temp_dir().join(format!("mission-fly-load-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    // Given one busy loop per CPU
    let cpus = std::thread::available_parallelism().map_or(2, usize::from);
    let hogs = CpuHogs::start(cpus);
    // When case 1 is flown over MAVLink in lockstep
    let o = Command::new(env!("CARGO_BIN_EXE_mission"))
        .args([
            "fly",
            "case1",
            "--controller",
            "adrc",
            "--speed",
            "0",
            "--no-progress",
        ])
        .arg("--out")
        .arg(&out)
        .env("SLUNG_BIN_DIR", &bins)
        .output()
        .expect("run mission fly");
    drop(hogs);
    let log = |name: &str| std::fs::read_to_string(out.join(name)).unwrap_or_default();
    let text = format!(
        "{}\n{}\n--- autopilot.log\n{}\n--- sim_bridge.log\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
        log("autopilot.log"),
        log("sim_bridge.log")
    );
    // Then it succeeds with the whole trace: as many rows as the in-process run, the last
    // at the scenario's end, the same positions
    assert!(o.status.success(), "mission fly failed:\n{text}");
    let scn = Scenario::find_and_load("case1").unwrap();
    let run = inprocess::run(
        &scn,
        &RunOptions {
            controller: Some(Controller::Adrc),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let trace = std::fs::read_to_string(out.join("trace.csv")).expect("trace.csv");
    let rows: Vec<Vec<f64>> = trace
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(4).map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(
        rows.len() + 1 >= run.trace.len(),
        "only {} of {} rows:\n{text}",
        rows.len(),
        run.trace.len()
    );
    let end = run.trace.last().unwrap().time_s;
    assert!(
        (rows.last().unwrap()[0] - end).abs() < 0.01,
        "the trace ends at {} s, not {end} s",
        rows.last().unwrap()[0]
    );
    let max_dx = rows
        .iter()
        .zip(&run.trace)
        .flat_map(|(f, r)| (0..3).map(move |i| (f[1 + i] - r.position_m[i]).abs()))
        .fold(0.0, f64::max);
    assert!(max_dx < 1e-3, "positions differ by {max_dx} m under load");
    let _ = std::fs::remove_dir_all(&out);
}
