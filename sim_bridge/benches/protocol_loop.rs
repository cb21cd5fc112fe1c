//! The lockstep loop of each simulator interface, side by side in one run: the real
//! `sim_bridge` binary serving our HIL link (`--protocol ours`, UDP), PX4's
//! `simulator_mavlink` interface (`--protocol px4`, TCP) and ArduPilot's JSON interface
//! (`--protocol ardupilot`, UDP), each against a minimal stand-in client that answers every
//! frame at once with the hover command (so the loop, not a controller, is measured), plus
//! the bare transport floor (a UDP and a TCP ping-pong of 64-byte messages between two
//! threads, no simulator, measured in every round).
//!
//! Same plant and work per frame for the three: the paper's full model in the air at 10 m,
//! 1 kHz physics, 4 physics steps per frame (ours and PX4: 4000 µs frames; ArduPilot:
//! `frame_rate` 250 Hz → 1000 Hz physics), the `gps` sensing profile for ours and PX4
//! (ArduPilot simulates its own sensors: it gets the state as a JSON line instead).
//! Clients: ours = `hil_wire` (as our autopilot speaks it); PX4 = rust-mavlink over a
//! buffered TCP stream (as a MAVLink library in PX4's place); ArduPilot = the 40-byte servo
//! packet and serde_json. Rounds are interleaved (ours, px4, ardupilot, ours, …) so a load
//! change on the machine hits all three; medians are printed with the per-frame cost, the
//! real-time factor and the ratios to ours, and the fastest round of each (the least
//! disturbed by other load).
//!
//! `cargo bench -p sim_bridge --bench protocol_loop [-- ROUNDS SIM_SECONDS]` (default 3
//! rounds of 20 simulated seconds). Prints `uptime` before and after: on a shared 2-core
//! machine the absolute figures move with the load, the ratios much less.

use std::io::{BufReader, Read, Write};
use std::net::{TcpListener, TcpStream, UdpSocket};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hil_wire::{ActuatorEncoder, ActuatorFrame, SensorDecoder};
use mavlink::dialects::common::*;
use mavlink::{MavHeader, MavlinkReader};

/// Hover command of the paper's plant: (m_Q + m_l) g / (4 f_max).
const HOVER: f64 = 1.7 * 9.81 / 40.0;
/// Silence after which a run is over (the simulator reached `--duration` and exited).
const END_SILENCE: Duration = Duration::from_secs(3);

/// One run's figures.
#[derive(Debug, Clone, Copy)]
struct Run {
    frames: u64,
    sim_s: f64,
    wall_s: f64,
}

impl Run {
    fn us_per_frame(&self) -> f64 {
        self.wall_s * 1e6 / self.frames as f64
    }
    fn real_time_factor(&self) -> f64 {
        self.sim_s / self.wall_s
    }
}

fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("free port")
        .port()
}

fn free_tcp_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("free port")
        .port()
}

fn start_sim(protocol: &str, port: u16, sim_s: f64, extra: &[&str]) -> Child {
    let bind = format!("127.0.0.1:{port}");
    let duration = sim_s.to_string();
    Command::new(env!("CARGO_BIN_EXE_sim_bridge"))
        .args([
            "--protocol",
            protocol,
            "--bind",
            &bind,
            "--duration",
            &duration,
        ])
        .args(["--altitude", "10", "--cpu", "none"])
        .args(extra)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start sim_bridge")
}

fn finish(mut sim: Child) {
    // The simulator ends at --duration by itself; a hung one is ours to end.
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end {
        if let Ok(Some(_)) = sim.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = sim.kill();
    let _ = sim.wait();
}

/// Our HIL link: heartbeat until frames come, then answer each with the hover command.
fn run_ours(sim_s: f64) -> Run {
    let port = free_udp_port();
    let sim = start_sim("ours", port, sim_s, &["--sensing", "gps"]);
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.connect(("127.0.0.1", port)).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let mut encoder = ActuatorEncoder::new(0);
    let mut decoder = SensorDecoder::new();
    let mut buf = [0u8; 2048];
    let (mut frames, mut first, mut last, mut last_t) = (0u64, None, Instant::now(), 0u64);
    let mut silent_since = Instant::now();
    let mut heartbeat_at = Instant::now();
    loop {
        // As our autopilot: a HEARTBEAT every second while frames flow.
        if first.is_some() && heartbeat_at.elapsed() > Duration::from_secs(1) {
            heartbeat_at = Instant::now();
            let _ = socket.send(encoder.encode_heartbeat(true));
        }
        match socket.recv(&mut buf) {
            Ok(n) => {
                silent_since = Instant::now();
                let Ok(Some(f)) = decoder.decode(&buf[..n]) else {
                    continue;
                };
                let now = Instant::now();
                first.get_or_insert(now);
                last = now;
                frames += 1;
                last_t = f.time_usec;
                let reply = encoder.encode_actuator(&ActuatorFrame {
                    time_usec: f.time_usec,
                    rotor_command: [HOVER; 4],
                    armed: true,
                    lockstep: true,
                });
                let _ = socket.send(reply);
            }
            Err(_) => {
                if first.is_some() && silent_since.elapsed() > END_SILENCE {
                    break;
                }
                if first.is_none() {
                    // Not found yet (or the simulator is still binding): say hello.
                    let _ = socket.send(encoder.encode_heartbeat(true));
                }
                // An error may come at once (ICMP port unreachable): do not spin.
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
    finish(sim);
    measured(frames, last_t, first, last)
}

/// PX4's interface: connect, HEARTBEAT, answer every HIL_SENSOR in lockstep.
fn run_px4(sim_s: f64) -> Run {
    let port = free_tcp_port();
    let sim = start_sim("px4", port, sim_s, &["--sensing", "gps"]);
    let stream = loop {
        match TcpStream::connect(("127.0.0.1", port)) {
            Ok(s) => break s,
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    stream.set_nodelay(true).unwrap();
    stream.set_read_timeout(Some(END_SILENCE)).unwrap();
    let mut out = stream.try_clone().unwrap();
    let mut reader = MavlinkReader::new(BufReader::new(stream));
    let mut seq = 0u8;
    let mut send = |out: &mut TcpStream, msg: &MavMessage| {
        seq = seq.wrapping_add(1);
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: seq,
        };
        let mut b = Vec::with_capacity(64);
        mavlink::write_v2_msg(&mut b, h, msg).unwrap();
        out.write_all(&b).unwrap();
    };
    send(
        &mut out,
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GENERIC,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_UNINIT,
            mavlink_version: 3,
        }),
    );
    let mut controls = [0.0f32; 16];
    controls[..4].fill(HOVER as f32);
    let (mut frames, mut first, mut last, mut last_t) = (0u64, None, Instant::now(), 0u64);
    while let Ok((_, m)) = reader.read_any_message::<MavMessage>() {
        let MavMessage::HIL_SENSOR(s) = m else {
            continue;
        };
        let now = Instant::now();
        first.get_or_insert(now);
        last = now;
        frames += 1;
        last_t = s.time_usec;
        send(
            &mut out,
            &MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
                time_usec: s.time_usec,
                controls,
                mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
                flags: HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP,
            }),
        );
    }
    finish(sim);
    measured(frames, last_t, first, last)
}

/// ArduPilot's JSON interface: a servo packet per frame, the JSON line back.
fn run_ardupilot(sim_s: f64) -> Run {
    const RATE: u16 = 250;
    let port = free_udp_port();
    let sim = start_sim("ardupilot", port, sim_s, &[]);
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.connect(("127.0.0.1", port)).unwrap();
    let pwm = (1000.0 + 1000.0 * HOVER).round() as u16;
    let packet = |count: u32| {
        let mut v = Vec::with_capacity(40);
        v.extend_from_slice(&18458u16.to_le_bytes());
        v.extend_from_slice(&RATE.to_le_bytes());
        v.extend_from_slice(&count.to_le_bytes());
        for k in 0..16 {
            v.extend_from_slice(&(if k < 4 { pwm } else { 1000 }).to_le_bytes());
        }
        v
    };
    let mut buf = [0u8; 4096];
    let (mut frames, mut first, mut last, mut last_s) = (0u64, None, Instant::now(), 0.0f64);
    let mut count = 0u32;
    // Before the simulator has bound its port ArduPilot's packets are lost: it resends.
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    loop {
        let _ = socket.send(&packet(count));
        match socket.recv(&mut buf) {
            Ok(n) => {
                let v: serde_json::Value = match serde_json::from_slice(&buf[..n]) {
                    Ok(v) => v,
                    Err(_) => continue,
                };
                let now = Instant::now();
                if first.is_none() {
                    first = Some(now);
                    socket.set_read_timeout(Some(END_SILENCE)).unwrap();
                }
                last = now;
                frames += 1;
                last_s = v["timestamp"].as_f64().unwrap_or(last_s);
                count += 1;
            }
            Err(_) if first.is_some() => break,
            // Not bound yet (an error may come at once: ICMP port unreachable).
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
    finish(sim);
    measured(frames, (last_s * 1e6).round() as u64, first, last)
}

fn measured(frames: u64, last_t_us: u64, first: Option<Instant>, last: Instant) -> Run {
    let first = first.expect("no frame at all");
    // From the first frame received to the last: frames − 1 exchanges.
    Run {
        frames: frames.saturating_sub(1).max(1),
        sim_s: last_t_us as f64 * 1e-6,
        wall_s: (last - first).as_secs_f64(),
    }
}

/// Round trips/s of 64-byte datagrams between two threads (no simulator).
fn floor_udp(n: u32) -> f64 {
    let a = UdpSocket::bind("127.0.0.1:0").unwrap();
    let b = UdpSocket::bind("127.0.0.1:0").unwrap();
    a.connect(b.local_addr().unwrap()).unwrap();
    b.connect(a.local_addr().unwrap()).unwrap();
    let echo = std::thread::spawn(move || {
        let mut buf = [0u8; 64];
        for _ in 0..n {
            let k = b.recv(&mut buf).unwrap();
            b.send(&buf[..k]).unwrap();
        }
    });
    let msg = [7u8; 64];
    let mut buf = [0u8; 64];
    let t = Instant::now();
    for _ in 0..n {
        a.send(&msg).unwrap();
        a.recv(&mut buf).unwrap();
    }
    let dt = t.elapsed().as_secs_f64();
    echo.join().unwrap();
    f64::from(n) / dt
}

/// Round trips/s of 64-byte messages over a TCP_NODELAY connection (no simulator).
fn floor_tcp(n: u32) -> f64 {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap();
    let echo = std::thread::spawn(move || {
        let (mut s, _) = l.accept().unwrap();
        s.set_nodelay(true).unwrap();
        let mut buf = [0u8; 64];
        for _ in 0..n {
            s.read_exact(&mut buf).unwrap();
            s.write_all(&buf).unwrap();
        }
    });
    let mut c = TcpStream::connect(addr).unwrap();
    c.set_nodelay(true).unwrap();
    let msg = [7u8; 64];
    let mut buf = [0u8; 64];
    let t = Instant::now();
    for _ in 0..n {
        c.write_all(&msg).unwrap();
        c.read_exact(&mut buf).unwrap();
    }
    let dt = t.elapsed().as_secs_f64();
    echo.join().unwrap();
    f64::from(n) / dt
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn uptime() -> String {
    Command::new("uptime")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

fn main() {
    // `cargo bench` passes `--bench`; positional numbers are ours.
    let nums: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let rounds = nums.first().map_or(3, |&r| r.max(1.0) as usize);
    let sim_s = nums.get(1).copied().unwrap_or(20.0).max(1.0);
    println!("uptime before: {}", uptime());
    println!("protocol_loop: {rounds} interleaved rounds of {sim_s} simulated s each");
    let names = [
        "ours (UDP, hil_wire)",
        "px4 (TCP, MAVLink)",
        "ardupilot (UDP, JSON)",
    ];
    let mut runs: [Vec<Run>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    let (mut udp, mut tcp) = (Vec::new(), Vec::new());
    for round in 1..=rounds {
        udp.push(floor_udp(5_000));
        tcp.push(floor_tcp(5_000));
        let r = [run_ours(sim_s), run_px4(sim_s), run_ardupilot(sim_s)];
        for (k, run) in r.into_iter().enumerate() {
            println!(
                "  round {round} {:<22} {:>7} frames {:>8.1} µs/frame  real-time factor {:>6.1}",
                names[k],
                run.frames,
                run.us_per_frame(),
                run.real_time_factor()
            );
            runs[k].push(run);
        }
    }
    let udp = median(udp);
    let tcp = median(tcp);
    let us: Vec<f64> = runs
        .iter()
        .map(|r| median(r.iter().map(Run::us_per_frame).collect()))
        .collect();
    let rtf: Vec<f64> = runs
        .iter()
        .map(|r| median(r.iter().map(Run::real_time_factor).collect()))
        .collect();
    // The fastest round: the least disturbed by other load on the machine.
    let best: Vec<f64> = runs
        .iter()
        .map(|r| {
            r.iter()
                .map(Run::us_per_frame)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    println!("medians (4 physics steps of 1 ms per frame), and the fastest round:");
    for k in 0..3 {
        println!(
            "  {:<22} {:>8.1} µs/frame  {:>8.0} frames/s  real-time factor {:>6.1}  vs ours {:.2}×  | fastest {:>6.1} µs/frame, vs ours {:.2}×",
            names[k],
            us[k],
            1e6 / us[k],
            rtf[k],
            us[k] / us[0],
            best[k],
            best[k] / best[0]
        );
    }
    println!(
        "  transport floor (no simulator): UDP round trip {:.1} µs ({:.0}/s), TCP round trip {:.1} µs ({:.0}/s)",
        1e6 / udp,
        udp,
        1e6 / tcp,
        tcp
    );
    println!("uptime after: {}", uptime());
}
