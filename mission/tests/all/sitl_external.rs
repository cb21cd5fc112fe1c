//! `mission sitl --autopilot px4|ardupilot` (issue 14): only `sim_bridge` is started, in that
//! protocol, and the exact command for the autopilot's own SITL binary is printed with the
//! parameters it needs (also written to the log directory).
//!
//! Two kinds of checks:
//! - the printed command lines for the default ports (PX4: TCP 4560 = instance 0, no `-i`;
//!   ArduPilot: UDP 9002, no `--sim-port-out`) and for other ports, from
//!   `mission::sitl::{px4_instructions, ardupilot_instructions}` (no process, no port);
//! - the real `mission` binary with `$SLUNG_BIN_DIR`'s `sim_bridge` on a free port: its
//!   output, the parameter files, and that what listens there speaks the protocol (a PX4
//!   stand-in gets HIL_SENSOR frame 0 after its HEARTBEAT over TCP; an ArduPilot servo
//!   packet over UDP is answered with a JSON state line). Ctrl-C (SIGINT) stops it cleanly.
//!
//! Without `$SLUNG_BIN_DIR` the binary tests print why and skip (as `fly_vs_run`). The
//! default ports themselves are not bound here: other stacks on this machine may hold them.

use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};

use mission::scenario::Scenario;
use sim_bridge::protocol::airframe::Frame;
use sim_bridge::sensors::SensingProfile;

/// Only a hung process takes this long.
const HUNG: Duration = Duration::from_secs(120);

fn config() -> sim_bridge::params::PlantConfig {
    let scn =
        Scenario::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/ground.toml"))
            .expect("ground scenario");
    scn.plant
        .config_for(SensingProfile::Gps, scn.plant.noise)
        .expect("config")
}

#[test]
fn px4_is_told_its_airframe_instance_and_the_parameters_of_this_plant() {
    let cfg = config();
    // Given the simulator on PX4's default port: instance 0, no -i
    let text =
        mission::sitl::px4_instructions(SocketAddr::from(([127, 0, 0, 1], 4560)), Frame::X, &cfg);
    assert!(
        text.contains(
            "\n  PX4_SYS_AUTOSTART=10016 PX4_SIM_MODEL=none_iris ./build/px4_sitl_default/bin/px4\n"
        ),
        "{text}"
    );
    assert!(text.contains("make px4_sitl none_iris"), "{text}");
    assert!(text.contains("tcp://127.0.0.1:4560"), "{text}");
    // And the x frame's geometry: motor 1 front-right CCW (KM > 0), hover thrust, linear model
    for line in [
        "param set CA_ROTOR_COUNT 4",
        "param set CA_ROTOR0_KM 0.016",
        "param set CA_ROTOR2_KM -0.016",
        "param set MPC_THR_HOVER 0.4169",
        "param set THR_MDL_FAC 0",
    ] {
        assert!(text.contains(line), "{line:?} in\n{text}");
    }
    let px = |k: usize, axis: &str| -> f64 {
        let key = format!("param set CA_ROTOR{k}_{axis} ");
        let rest = &text[text.find(&key).unwrap_or_else(|| panic!("{key}")) + key.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    assert!(
        px(0, "PX") > 0.0 && px(0, "PY") > 0.0,
        "motor 1 front right"
    );
    assert!(px(1, "PX") < 0.0 && px(1, "PY") < 0.0, "motor 2 back left");
    // Given another port: PX4 connects to 4560 + its instance
    let text =
        mission::sitl::px4_instructions(SocketAddr::from(([127, 0, 0, 1], 4563)), Frame::X, &cfg);
    assert!(
        text.contains("PX4_SIM_MODEL=none_iris ./build/px4_sitl_default/bin/px4 -i 3\n"),
        "{text}"
    );
    assert_eq!(mission::sitl::px4_instance_for_port(4559), None);
}

#[test]
fn ardupilot_is_told_the_json_model_its_port_and_the_parameter_file() {
    let file = PathBuf::from("/tmp/slung-x.parm");
    let home = (47.397742, 8.545594, 488.0);
    // Given the simulator on ArduPilot's default JSON port 9002
    let text = mission::sitl::ardupilot_instructions(
        SocketAddr::from(([127, 0, 0, 1], 9002)),
        &file,
        home,
    );
    assert!(
        text.contains(
            "\n  Tools/autotest/sim_vehicle.py -v ArduCopter -f quad --model JSON:127.0.0.1 \
             --add-param-file=/tmp/slung-x.parm --custom-location=47.397742,8.545594,488,0 \
             --console --map\n"
        ),
        "{text}"
    );
    assert!(
        text.contains(
            "\n  ./build/sitl/bin/arducopter --model JSON:127.0.0.1 --defaults \
             Tools/autotest/default_params/copter.parm,/tmp/slung-x.parm \
             --home 47.397742,8.545594,488,0 -I0\n"
        ),
        "{text}"
    );
    assert!(!text.contains("--sim-port-out"), "{text}");
    // Given another port: ArduPilot's --sim-port-out names it
    let text = mission::sitl::ardupilot_instructions(
        SocketAddr::from(([127, 0, 0, 1], 9702)),
        &file,
        home,
    );
    assert!(text.contains("-A \"--sim-port-out=9702\""), "{text}");
    assert!(
        text.contains("--model JSON:127.0.0.1 --sim-port-out=9702 --defaults"),
        "{text}"
    );
    // And the parameter file sets the frame and a linear thrust curve from zero
    let parm = mission::sitl::ardupilot_param_file(Frame::Plus, &config());
    for line in [
        "FRAME_CLASS 1 ",
        "FRAME_TYPE 0 ",
        "MOT_THST_EXPO 0 ",
        "MOT_SPIN_MIN 0 ",
        "MOT_THST_HOVER 0.4169 ",
    ] {
        assert!(
            parm.lines().any(|l| l.starts_with(line)),
            "{line:?} in\n{parm}"
        );
    }
}

/// `$SLUNG_BIN_DIR` (it must hold `sim_bridge`), else the binaries found or built by
/// `mission::binaries` (a failure to find or build them fails the test, never skips it).
fn bin_dir(_test: &str) -> Option<PathBuf> {
    match std::env::var_os("SLUNG_BIN_DIR") {
        Some(d) => {
            let d = PathBuf::from(d);
            assert!(
                d.join("sim_bridge").is_file(),
                "SLUNG_BIN_DIR={} has no sim_bridge",
                d.display()
            );
            Some(d)
        }
        None => Some(mission::binaries::find_or_build().unwrap_or_else(|e| panic!("{e}"))),
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mission-sitl-ext-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The running `mission sitl` and its stdout lines.
struct MissionSitl {
    child: Child,
    lines: Receiver<String>,
    out: Vec<String>,
}

impl MissionSitl {
    fn start(bins: &PathBuf, args: &[&str]) -> MissionSitl {
        let mut child = Command::new(env!("CARGO_BIN_EXE_mission"))
            .arg("sitl")
            .args(args)
            .env("SLUNG_BIN_DIR", bins)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start mission sitl");
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            for l in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        MissionSitl {
            child,
            lines: rx,
            out: Vec::new(),
        }
    }

    /// Everything printed up to and including the line containing `needle`.
    fn wait_for(&mut self, needle: &str) -> String {
        let end = Instant::now() + HUNG;
        while Instant::now() < end {
            match self.lines.recv_timeout(Duration::from_millis(100)) {
                Ok(l) => {
                    let hit = l.contains(needle);
                    self.out.push(l);
                    if hit {
                        return self.out.join("\n");
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    panic!("mission exited before {needle:?}:\n{}", self.out.join("\n"))
                }
                Err(_) => {}
            }
        }
        panic!("no {needle:?}:\n{}", self.out.join("\n"));
    }

    /// Ctrl-C; the exit status and the rest of stdout.
    fn stop(mut self) -> (std::process::ExitStatus, String) {
        let _ = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status();
        let end = Instant::now() + HUNG;
        let status = loop {
            if let Ok(Some(s)) = self.child.try_wait() {
                break s;
            }
            if Instant::now() > end {
                let _ = self.child.kill();
                panic!("mission sitl did not stop:\n{}", self.out.join("\n"));
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        self.out.extend(self.lines.iter());
        (status, self.out.join("\n"))
    }
}

impl Drop for MissionSitl {
    fn drop(&mut self) {
        // Only on a failed test: the child is still ours to end (SIGINT stops its sim_bridge).
        if let Ok(None) = self.child.try_wait() {
            let _ = Command::new("kill")
                .args(["-INT", &self.child.id().to_string()])
                .status();
            std::thread::sleep(Duration::from_secs(2));
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn free_tcp_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .unwrap()
        .port()
}

fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .unwrap()
        .port()
}

#[test]
fn mission_sitl_autopilot_px4_starts_only_sim_bridge_for_px4_and_prints_the_command() {
    let Some(bins) = bin_dir("mission_sitl_autopilot_px4") else {
        return;
    };
    use mavlink::dialects::common::*;
    let dir = scratch("px4");
    let port = free_tcp_port();
    let telemetry = free_udp_port();
    let port_s = port.to_string();
    let telemetry_s = format!("127.0.0.1:{telemetry}");
    // Given `mission sitl --autopilot px4` on a free port
    let mut m = MissionSitl::start(
        &bins,
        &[
            "--autopilot",
            "px4",
            "--sim-port",
            &port_s,
            "--payload-telemetry",
            &telemetry_s,
            "--log-dir",
            dir.to_str().unwrap(),
        ],
    );
    let out = m.wait_for("press Ctrl-C");
    // Then it says what runs, and the exact PX4 command for the instance of that port
    assert!(
        out.contains(&format!(
            "sim_bridge running for px4: TCP on 127.0.0.1:{port}, x frame"
        )),
        "{out}"
    );
    assert!(
        out.contains(&format!(
            "\n  PX4_SYS_AUTOSTART=10016 PX4_SIM_MODEL=none_iris ./build/px4_sitl_default/bin/px4 -i {}\n",
            port - 4560
        )),
        "{out}"
    );
    assert!(out.contains(&format!("udp://{telemetry_s}")), "{out}");
    // And only sim_bridge was started (no autopilot log), its parameters written down
    assert!(dir.join("sim_bridge.log").is_file());
    assert!(!dir.join("autopilot.log").exists());
    let params = std::fs::read_to_string(dir.join("px4-params.txt")).unwrap();
    assert!(
        params.lines().all(|l| l.starts_with("param set ")),
        "{params}"
    );
    assert!(
        params.contains("param set MPC_THR_HOVER 0.4169"),
        "{params}"
    );
    // When a PX4 stand-in connects over TCP and says hello
    let end = Instant::now() + HUNG;
    let stream = loop {
        match TcpStream::connect(("127.0.0.1", port)) {
            Ok(s) => break s,
            Err(e) if Instant::now() > end => panic!("nothing listens on TCP {port}: {e}"),
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    };
    stream.set_read_timeout(Some(HUNG)).unwrap();
    let mut out_stream = stream.try_clone().unwrap();
    let mut buf = Vec::new();
    mavlink::write_v2_msg(
        &mut buf,
        mavlink::MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        },
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GENERIC,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_UNINIT,
            mavlink_version: 3,
        }),
    )
    .unwrap();
    out_stream.write_all(&buf).unwrap();
    // Then PX4's simulator interface answers: HIL_SENSOR frame 0 with the reset bit
    let mut reader = mavlink::MavlinkReader::new(stream);
    let frame0 = loop {
        match reader.read_any_message::<MavMessage>() {
            Ok((_, MavMessage::HIL_SENSOR(s))) => break s,
            Ok(_) => {}
            Err(e) => panic!("read: {e}"),
        }
    };
    assert_eq!(frame0.time_usec, 0);
    assert_ne!(frame0.fields_updated.bits() & (1 << 31), 0);
    drop(reader);
    drop(out_stream);
    // And Ctrl-C stops it cleanly
    let (status, out) = m.stop();
    assert!(status.success(), "{status:?}\n{out}");
    assert!(out.contains("stopping sim_bridge"), "{out}");
}

#[test]
fn mission_sitl_autopilot_ardupilot_starts_only_sim_bridge_for_ardupilot() {
    let Some(bins) = bin_dir("mission_sitl_autopilot_ardupilot") else {
        return;
    };
    let dir = scratch("ardupilot");
    let port = free_udp_port();
    let port_s = port.to_string();
    // Given `mission sitl --autopilot ardupilot --frame plus` on a free port
    let mut m = MissionSitl::start(
        &bins,
        &[
            "--autopilot",
            "ardupilot",
            "--frame",
            "plus",
            "--sim-port",
            &port_s,
            "--no-payload-telemetry",
            "--log-dir",
            dir.to_str().unwrap(),
        ],
    );
    let out = m.wait_for("press Ctrl-C");
    // Then the ArduCopter commands name the JSON model, the port and the parameter file
    let parm = dir.canonicalize().unwrap().join("slung-plus.parm");
    assert!(
        out.contains(&format!(
            "sim_bridge running for ardupilot: UDP on 127.0.0.1:{port}, plus frame"
        )),
        "{out}"
    );
    assert!(
        out.contains(&format!(
            "Tools/autotest/sim_vehicle.py -v ArduCopter -f quad --model JSON:127.0.0.1 --add-param-file={} ",
            parm.display()
        )),
        "{out}"
    );
    assert!(
        out.contains(&format!(
            "./build/sitl/bin/arducopter --model JSON:127.0.0.1 --sim-port-out={port} --defaults Tools/autotest/default_params/copter.parm,{} ",
            parm.display()
        )),
        "{out}"
    );
    assert!(!out.contains("payload telemetry"), "{out}");
    let text = std::fs::read_to_string(&parm).unwrap();
    assert!(
        text.lines().any(|l| l.starts_with("FRAME_TYPE 0 ")),
        "{text}"
    );
    assert!(!dir.join("autopilot.log").exists());
    // When an ArduPilot stand-in sends its first servo packet (magic 18458, 1200 Hz, count 0)
    let ap = UdpSocket::bind("127.0.0.1:0").unwrap();
    ap.set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let mut pkt = Vec::new();
    pkt.extend_from_slice(&18458u16.to_le_bytes());
    pkt.extend_from_slice(&1200u16.to_le_bytes());
    pkt.extend_from_slice(&0u32.to_le_bytes());
    for _ in 0..16 {
        pkt.extend_from_slice(&1000u16.to_le_bytes());
    }
    let end = Instant::now() + HUNG;
    let mut reply = [0u8; 4096];
    let n = loop {
        // (resent until sim_bridge has bound its port, as ArduPilot resends)
        ap.send_to(&pkt, ("127.0.0.1", port)).unwrap();
        match ap.recv_from(&mut reply) {
            Ok((n, _)) => break n,
            Err(_) if Instant::now() < end => {}
            Err(e) => panic!("no answer: {e}"),
        }
    };
    // Then the JSON state line comes back to the sender: time 0, landed at the origin
    let text = std::str::from_utf8(&reply[..n]).unwrap();
    assert!(text.starts_with("\n{") && text.ends_with("}\n"), "{text:?}");
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(v["timestamp"].as_f64(), Some(0.0));
    let position: Vec<f64> = (0..3).filter_map(|i| v["position"][i].as_f64()).collect();
    assert_eq!(position, vec![0.0; 3]);
    // And Ctrl-C stops it cleanly
    let (status, out) = m.stop();
    assert!(status.success(), "{status:?}\n{out}");
    assert!(out.contains("stopping sim_bridge"), "{out}");
}
