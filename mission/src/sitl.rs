//! # The SITL stack: start `sim_bridge` and `autopilot`, watch them, stop them
//!
//! Inputs: a [`StackSpec`] (where the binaries are, speed, scenario, controller, model,
//! parameters, ports, where their output goes). Outputs: two running child processes, an
//! [`Exited`] report when one of them ends, and a clean stop (SIGINT first — both binaries
//! log their counters and flush their files on Ctrl-C — then SIGKILL after a grace period).
//!
//! Where the binaries are (or how they get built) is [`crate::binaries`]' job; the spec
//! carries the directory.
//!
//! Nothing is restarted silently: a child that exits is reported to the caller, who stops
//! the other one and says so. SIGINT is sent with the system's `kill -INT` (the workspace
//! forbids `unsafe`, so no direct `libc::kill`). [`StopSignal`] turns Ctrl-C and SIGTERM
//! into a flag (a tokio signal listener on its own thread), so the caller can stop the
//! stack in order and keep partial outputs.
//!
//! Signing (`mission sitl --sign`, [`signing_passphrase`]): a passphrase kept in the
//! autopilot's data directory (`sitl-signing-passphrase.txt`, mode 0600; made once, reused
//! by every later `--sign` run so ground stations keep working) is given to the autopilot
//! as `--signing-key`; the key is its SHA-256, as MAVProxy's `signing key` derives it.
//!
//! Ports (all configurable, so stacks can run side by side): the simulator's HIL port
//! (`sim_bridge --bind`, `autopilot --sim`) and the autopilot's ground-station endpoints,
//! passed as extra autopilot arguments ([`StackSpec::autopilot_args`]).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::scenario::{Controller, Model};
use sim_bridge::params::PlantConfig;
use sim_bridge::protocol::airframe::{ardupilot_parameters, px4_parameters, Frame};
use sim_bridge::protocol::Protocol;
use sim_bridge::sensors::SensingProfile;

/// The sensing profile of `mission sitl` and `mission fly` when neither `--sensing` nor the
/// scenario's `[scenario] sensing` names one: `gps` (raw IMU, magnetometer, barometer and a
/// consumer GNSS receiver; the autopilot's EKF estimates the state), what PX4 SITL users
/// get. `mission run` keeps `ideal` for the paper's cases.
pub const DEFAULT_SITL_SENSING: SensingProfile = SensingProfile::Gps;

/// The simulator's home (`[sensors.home]` of the scenario's plant under `sensing`), the
/// origin its GNSS, barometer and magnetic field are computed about. The autopilot must use
/// the same one (`--home`, [`StackSpec::home`]): its EKF turns the GNSS fixes into local
/// metres about its own home, so a different home would be a position offset.
pub fn sim_home(
    scn: &crate::scenario::Scenario,
    sensing: SensingProfile,
) -> Result<hil_wire::GeoOrigin, String> {
    let cfg = scn
        .plant
        .config_for(sensing, Some(scn.meta.noise))
        .map_err(|e| e.to_string())?;
    Ok(crate::inprocess::home_origin(&cfg))
}

/// `--home LAT,LON,ALT` for the autopilot (full precision: the text round-trips).
pub fn home_arg(home: &hil_wire::GeoOrigin) -> String {
    format!("{},{},{}", home.lat_deg, home.lon_deg, home.alt_amsl_m)
}

/// A `--home` the caller gave among the autopilot's arguments, if any.
fn user_home(args: &[String]) -> Option<&str> {
    args.iter().enumerate().find_map(|(i, a)| {
        if a == "--home" {
            args.get(i + 1).map(String::as_str)
        } else {
            a.strip_prefix("--home=")
        }
    })
}

/// Refuses a `--home` among the extra autopilot arguments that is not the simulator's
/// home (a mismatch would offset every GNSS fix in the autopilot's estimate; the home is
/// set in the scenario's `[plant.sensors.home]`). The same home is accepted (and kept).
pub fn check_user_home(args: &[String], home: &hil_wire::GeoOrigin) -> Result<(), String> {
    let Some(text) = user_home(args) else {
        return Ok(());
    };
    let parts: Vec<Option<f64>> = text.split(',').map(|v| v.trim().parse().ok()).collect();
    let same = match parts.as_slice() {
        [Some(lat), Some(lon), Some(alt)] => {
            (lat - home.lat_deg).abs() < 1e-7
                && (lon - home.lon_deg).abs() < 1e-7
                && (alt - home.alt_amsl_m).abs() < 1e-3
        }
        _ => false,
    };
    if same {
        Ok(())
    } else {
        Err(format!(
            "autopilot --home {text} differs from the simulator's home {} (the scenario's \
             [plant.sensors.home]); set the home there, the autopilot is given the same one",
            home_arg(home)
        ))
    }
}

/// The two binaries' file names.
pub const SIM_BIN: &str = "sim_bridge";
/// The autopilot binary's file name.
pub const AUTOPILOT_BIN: &str = "autopilot";

/// A stack that cannot be started.
#[derive(Debug, thiserror::Error)]
pub enum SitlError {
    /// A binary is missing.
    #[error("{name} not found in {} (build with `{}`, or set SLUNG_BIN_DIR to the directory holding sim_bridge and autopilot)", .dir.display(), crate::binaries::build_command_hint())]
    BinaryMissing {
        /// Binary name.
        name: &'static str,
        /// Directory searched.
        dir: PathBuf,
    },
    /// A process could not be started.
    #[error("cannot start {name}: {source}")]
    Spawn {
        /// Binary name.
        name: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A log file could not be created.
    #[error("cannot create {}: {source}", .path.display())]
    Log {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
}

/// The directory holding `sim_bridge` and `autopilot`, found without building
/// ([`crate::binaries::search_dir`]; `mission sitl`/`fly` use
/// [`crate::binaries::find_or_build`]).
pub fn bin_dir() -> PathBuf {
    crate::binaries::search_dir()
}

/// The passphrase file `mission sitl --sign` keeps in the autopilot's data directory.
pub const SIGNING_PASSPHRASE_FILE: &str = "sitl-signing-passphrase.txt";

/// The signing passphrase of `data_dir`: read from [`SIGNING_PASSPHRASE_FILE`], or made
/// (32 hex digits from the system's random source) and written there with mode 0600.
/// Returns the file and the passphrase.
pub fn signing_passphrase(data_dir: &Path) -> Result<(PathBuf, String), String> {
    let path = data_dir.join(SIGNING_PASSPHRASE_FILE);
    match std::fs::read_to_string(&path) {
        Ok(t) if !t.trim().is_empty() => return Ok((path, t.trim().to_string())),
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(format!("{}: {e}", path.display())),
    }
    let mut random = [0u8; 16];
    std::io::Read::read_exact(
        &mut std::fs::File::open("/dev/urandom")
            .map_err(|e| format!("cannot read /dev/urandom for a signing key: {e}"))?,
        &mut random,
    )
    .map_err(|e| format!("cannot read /dev/urandom for a signing key: {e}"))?;
    let pass: String = random.iter().map(|b| format!("{b:02x}")).collect();
    std::fs::create_dir_all(data_dir).map_err(|e| format!("{}: {e}", data_dir.display()))?;
    autopilot::gcs::persist::write_atomic_private(&path, format!("{pass}\n").as_bytes())
        .map_err(|e| e.to_string())?;
    Ok((path, pass))
}

/// What to start.
#[derive(Debug, Clone, PartialEq)]
pub struct StackSpec {
    /// Directory of the binaries. Default [`bin_dir`].
    pub bin_dir: PathBuf,
    /// `sim_bridge --speed`: 0 = lockstep as fast as possible, N = N × real time. Default 1.
    pub speed: f64,
    /// The simulator's HIL address (`sim_bridge --bind`, `autopilot --sim`). Default
    /// 127.0.0.1:4560.
    pub sim_addr: SocketAddr,
    /// Scenario file for the simulator (plant, initial conditions, disturbances).
    pub sim_scenario: Option<PathBuf>,
    /// Model override.
    pub model: Option<Model>,
    /// `sim_bridge --sensing` (None = the simulator's own choice: the scenario's, else
    /// `ideal`).
    pub sensing: Option<SensingProfile>,
    /// `sim_bridge --duration`, simulated s (None = until stopped).
    pub sim_duration_s: Option<f64>,
    /// `sim_bridge --trace FILE`: the true state at every exchange.
    pub sim_trace: Option<PathBuf>,
    /// `sim_bridge --seed`.
    pub seed: Option<u64>,
    /// `sim_bridge --truth-udp`: the truth stream for the live view.
    pub sim_truth_udp: Option<SocketAddr>,
    /// Scenario file for the autopilot (`--scenario`: arms and flies its profile itself).
    pub autopilot_scenario: Option<PathBuf>,
    /// `autopilot --controller`.
    pub controller: Option<Controller>,
    /// `autopilot --param NAME=VALUE`, in order.
    pub params: Vec<(String, f64)>,
    /// `autopilot --home`: the simulator's home ([`sim_home`]; None = the autopilot's
    /// default, which is the simulator's default too). Not added when the further
    /// arguments carry their own `--home` (checked by [`check_user_home`]).
    pub home: Option<hil_wire::GeoOrigin>,
    /// Further autopilot arguments (ground-station ports, …).
    pub autopilot_args: Vec<String>,
    /// Directory for `sim_bridge.log` and `autopilot.log` (None = inherit our stdout/stderr).
    pub log_dir: Option<PathBuf>,
    /// Working directory of both processes (None = ours).
    pub work_dir: Option<PathBuf>,
    /// Extra environment of both processes (e.g. HOME for the autopilot's parameter file).
    pub env: Vec<(String, PathBuf)>,
    /// `RUST_LOG` of both processes (None = inherit).
    pub rust_log: Option<String>,
    /// `sim_bridge --protocol`: our autopilot (default), or PX4 / ArduPilot SITL, which
    /// the user starts (`mission sitl --autopilot`; only the simulator is started here).
    pub protocol: Protocol,
    /// `sim_bridge --frame` (PX4 / ArduPilot).
    pub frame: Option<Frame>,
    /// `sim_bridge --payload-telemetry ADDR` (PX4 / ArduPilot).
    pub payload_telemetry: Option<SocketAddr>,
}

impl Default for StackSpec {
    fn default() -> Self {
        Self {
            bin_dir: bin_dir(),
            speed: 1.0,
            sim_addr: SocketAddr::from(([127, 0, 0, 1], 4560)),
            sim_scenario: None,
            model: None,
            sensing: None,
            sim_duration_s: None,
            sim_trace: None,
            seed: None,
            sim_truth_udp: None,
            autopilot_scenario: None,
            controller: None,
            params: Vec::new(),
            home: None,
            autopilot_args: Vec::new(),
            log_dir: None,
            work_dir: None,
            env: Vec::new(),
            rust_log: None,
            protocol: Protocol::Ours,
            frame: None,
            payload_telemetry: None,
        }
    }
}

impl StackSpec {
    /// The simulator's command line (arguments after the program).
    pub fn sim_args(&self) -> Vec<String> {
        let mut a = vec![
            "--speed".to_string(),
            self.speed.to_string(),
            "--bind".to_string(),
            self.sim_addr.to_string(),
        ];
        if let Some(s) = &self.sim_scenario {
            a.push("--scenario".into());
            a.push(s.display().to_string());
        }
        if let Some(m) = self.model {
            a.push("--model".into());
            a.push(m.name().into());
        }
        if let Some(p) = self.sensing {
            a.push("--sensing".into());
            a.push(p.name().into());
        }
        if let Some(d) = self.sim_duration_s {
            a.push("--duration".into());
            a.push(d.to_string());
        }
        if let Some(t) = &self.sim_trace {
            a.push("--trace".into());
            a.push(t.display().to_string());
        }
        if let Some(s) = self.seed {
            a.push("--seed".into());
            a.push(s.to_string());
        }
        if let Some(t) = self.sim_truth_udp {
            a.push("--truth-udp".into());
            a.push(t.to_string());
        }
        if self.protocol != Protocol::Ours {
            a.push("--protocol".into());
            a.push(self.protocol.name().into());
            if let Some(f) = self.frame {
                a.push("--frame".into());
                a.push(f.name().into());
            }
            if let Some(t) = self.payload_telemetry {
                a.push("--payload-telemetry".into());
                a.push(t.to_string());
            }
        }
        a
    }

    /// The autopilot's command line (arguments after the program).
    pub fn autopilot_args(&self) -> Vec<String> {
        let mut a = vec!["--sim".to_string(), self.sim_addr.to_string()];
        if let Some(s) = &self.autopilot_scenario {
            a.push("--scenario".into());
            a.push(s.display().to_string());
        }
        if let Some(c) = self.controller {
            a.push("--controller".into());
            a.push(c.name().into());
        }
        for (k, v) in &self.params {
            a.push("--param".into());
            a.push(format!("{k}={v}"));
        }
        if let Some(h) = &self.home {
            if user_home(&self.autopilot_args).is_none() {
                a.push("--home".into());
                a.push(home_arg(h));
            }
        }
        a.extend(self.autopilot_args.iter().cloned());
        a
    }
}

/// The PX4 instance whose `simulator_mavlink` connects to `port` (PX4 connects to TCP
/// 4560 + its instance, `px4-rc.simulator`); `None` below 4560.
pub fn px4_instance_for_port(port: u16) -> Option<u16> {
    port.checked_sub(4560)
}

/// What the user runs to fly PX4 SITL on the simulator at `sim_addr` with `frame`, and the
/// parameters to set once (PX4 `ROMFS/px4fmu_common/init.d-posix/px4-rc.simulator`: any
/// airframe that is not SIH/Gazebo/jMAVSim starts `simulator_mavlink start -c 4560+instance`;
/// `airframes/10016_none_iris` is the quad-x airframe for an external simulator; `rcS` takes
/// `PX4_SYS_AUTOSTART` first, `PX4_SIM_MODEL=none_iris` names the same airframe, as
/// `make px4_sitl none_iris` sets it).
pub fn px4_instructions(sim_addr: SocketAddr, frame: Frame, config: &PlantConfig) -> String {
    use std::fmt::Write as _;
    let instance = px4_instance_for_port(sim_addr.port()).unwrap_or(0);
    let i_arg = if instance > 0 {
        format!(" -i {instance}")
    } else {
        String::new()
    };
    let remote = if sim_addr.ip().is_loopback() {
        String::new()
    } else {
        format!("; from another host: PX4_SIM_HOST_ADDR={}", sim_addr.ip())
    };
    let mut out = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(
        out,
        "start PX4 SITL yourself (PX4-Autopilot v1.14 or later, built with `make px4_sitl`), in its source tree:"
    );
    let _ = writeln!(
        out,
        "  PX4_SYS_AUTOSTART=10016 PX4_SIM_MODEL=none_iris ./build/px4_sitl_default/bin/px4{i_arg}"
    );
    if instance == 0 {
        let _ = writeln!(out, "  (or: make px4_sitl none_iris)");
    }
    let _ = writeln!(
        out,
        "  it connects to this simulator on tcp://{sim_addr} (4560 + instance){remote}"
    );
    let _ = writeln!(
        out,
        "once, in its pxh> shell, match the airframe to this plant ({} frame; kept in the SITL parameter file), then restart PX4:",
        frame.name()
    );
    for p in px4_parameters(frame, config) {
        let _ = writeln!(out, "  param set {} {}    # {}", p.name, p.value, p.why);
    }
    let _ = writeln!(
        out,
        "ground stations connect to PX4 as usual (QGroundControl: UDP 14550; MAVSDK: udp://:14540)"
    );
    out
}

/// The ArduCopter parameter file for `frame` on this plant (`NAME VALUE` lines, `#`
/// comments: the format of `--add-param-file` / `--defaults`).
pub fn ardupilot_param_file(frame: Frame, config: &PlantConfig) -> String {
    use std::fmt::Write as _;
    let mut out = format!(
        "# ArduCopter on the slung-sitl plant, {} frame (sim_bridge --protocol ardupilot --frame {})\n",
        frame.name(),
        frame.name()
    );
    for p in ardupilot_parameters(frame, config) {
        let _ = writeln!(out, "{} {}    # {}", p.name, p.value, p.why);
    }
    out
}

/// What the user runs to fly ArduCopter SITL's JSON backend on the simulator at `sim_addr`
/// (ArduPilot `libraries/SITL/examples/JSON/readme.md`: `--model JSON:<simulator IP>`, the
/// backend sends to UDP 9002 = `--sim-port-out`, `AP_HAL_SITL/SITL_cmdline.cpp`; `-f quad`
/// for `sim_vehicle.py`'s copter defaults, the model overridden), with the parameter file at
/// `param_file`; `home` = (lat, lon, alt MSL) of the simulator's origin.
pub fn ardupilot_instructions(
    sim_addr: SocketAddr,
    param_file: &Path,
    home: (f64, f64, f64),
) -> String {
    use std::fmt::Write as _;
    let ip = sim_addr.ip();
    let (lat, lon, alt) = home;
    let default_port = sim_addr.port() == 9002;
    let port_arg = if default_port {
        String::new()
    } else {
        format!(" -A \"--sim-port-out={}\"", sim_addr.port())
    };
    let bin_port_arg = if default_port {
        String::new()
    } else {
        format!(" --sim-port-out={}", sim_addr.port())
    };
    let file = param_file.display();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "start ArduCopter SITL yourself (ArduPilot 4.1 or later, JSON backend), in its source tree:"
    );
    let _ = writeln!(
        out,
        "  Tools/autotest/sim_vehicle.py -v ArduCopter -f quad --model JSON:{ip} --add-param-file={file} --custom-location={lat},{lon},{alt},0{port_arg} --console --map"
    );
    let _ = writeln!(
        out,
        "  or the binary (then connect a ground station to its TCP 5760, e.g. mavproxy.py --master tcp:127.0.0.1:5760):"
    );
    let _ = writeln!(
        out,
        "  ./build/sitl/bin/arducopter --model JSON:{ip}{bin_port_arg} --defaults Tools/autotest/default_params/copter.parm,{file} --home {lat},{lon},{alt},0 -I0"
    );
    let _ = writeln!(
        out,
        "  its servo packets come to udp://{sim_addr}; the simulator answers each one (lockstep; ArduPilot sets the pace: SIM_SPEEDUP / --speedup)"
    );
    out
}

/// One child process.
#[derive(Debug)]
struct Proc {
    name: &'static str,
    child: Child,
    status: Option<ExitStatus>,
    log: Option<PathBuf>,
}

/// A child that ended on its own.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Exited {
    /// `sim_bridge` or `autopilot`.
    pub name: &'static str,
    /// How it ended.
    pub status: ExitStatus,
    /// Its log file, if it had one.
    pub log: Option<PathBuf>,
}

impl std::fmt::Display for Exited {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} exited ({})", self.name, self.status)?;
        if let Some(l) = &self.log {
            write!(f, "; its log: {}", l.display())?;
            if let Some(tail) = log_tail(l, 5) {
                write!(f, "\n{tail}")?;
            }
        }
        Ok(())
    }
}

/// The last `n` lines of a log file, indented.
pub fn log_tail(path: &Path, n: usize) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let lines: Vec<&str> = text.lines().collect();
    let from = lines.len().saturating_sub(n);
    Some(
        lines[from..]
            .iter()
            .map(|l| format!("    {l}"))
            .collect::<Vec<_>>()
            .join("\n"),
    )
}

/// The running simulator and autopilot.
#[derive(Debug)]
pub struct Stack {
    procs: Vec<Proc>,
}

impl Stack {
    /// Starts the simulator, then the autopilot.
    pub fn start(spec: &StackSpec) -> Result<Self, SitlError> {
        let mut stack = Stack { procs: Vec::new() };
        for name in [SIM_BIN, AUTOPILOT_BIN] {
            if let Err(e) = stack.start_more(spec, name) {
                stack.stop(Duration::from_secs(2));
                return Err(e);
            }
        }
        Ok(stack)
    }

    /// Starts only `name` ([`SIM_BIN`] or [`AUTOPILOT_BIN`]); add the other with
    /// [`Stack::start_more`].
    pub fn start_only(spec: &StackSpec, name: &'static str) -> Result<Self, SitlError> {
        let mut stack = Stack { procs: Vec::new() };
        stack.start_more(spec, name)?;
        Ok(stack)
    }

    /// Starts `name` ([`SIM_BIN`] or [`AUTOPILOT_BIN`]) with its arguments from `spec`.
    pub fn start_more(&mut self, spec: &StackSpec, name: &'static str) -> Result<(), SitlError> {
        let (name, args) = if name == SIM_BIN {
            (SIM_BIN, spec.sim_args())
        } else {
            (AUTOPILOT_BIN, spec.autopilot_args())
        };
        let exe = spec.bin_dir.join(name);
        if !exe.is_file() {
            return Err(SitlError::BinaryMissing {
                name,
                dir: spec.bin_dir.clone(),
            });
        }
        let mut cmd = Command::new(&exe);
        cmd.args(&args).stdin(Stdio::null());
        if let Some(d) = &spec.work_dir {
            cmd.current_dir(d);
        }
        for (k, v) in &spec.env {
            cmd.env(k, v);
        }
        if let Some(l) = &spec.rust_log {
            cmd.env("RUST_LOG", l);
        }
        let log = match &spec.log_dir {
            Some(dir) => {
                let path = dir.join(format!("{name}.log"));
                let f = std::fs::File::create(&path).map_err(|source| SitlError::Log {
                    path: path.clone(),
                    source,
                })?;
                let f2 = f.try_clone().map_err(|source| SitlError::Log {
                    path: path.clone(),
                    source,
                })?;
                cmd.stdout(f).stderr(f2);
                Some(path)
            }
            None => None,
        };
        let child = cmd
            .spawn()
            .map_err(|source| SitlError::Spawn { name, source })?;
        self.procs.push(Proc {
            name,
            child,
            status: None,
            log,
        });
        Ok(())
    }

    /// The first child found to have ended since the last call, if any.
    pub fn poll(&mut self) -> Option<Exited> {
        for p in &mut self.procs {
            if p.status.is_none() {
                if let Ok(Some(s)) = p.child.try_wait() {
                    p.status = Some(s);
                    return Some(Exited {
                        name: p.name,
                        status: s,
                        log: p.log.clone(),
                    });
                }
            }
        }
        None
    }

    /// Waits up to `timeout` for `name` to end by itself.
    pub fn wait_exit(&mut self, name: &str, timeout: Duration) -> Option<ExitStatus> {
        let end = Instant::now() + timeout;
        let p = self.procs.iter_mut().find(|p| p.name == name)?;
        loop {
            if let Some(s) = p.status {
                return Some(s);
            }
            if let Ok(Some(s)) = p.child.try_wait() {
                p.status = Some(s);
                return Some(s);
            }
            if Instant::now() >= end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Process id of `name`, while it runs.
    pub fn pid(&self, name: &str) -> Option<u32> {
        self.procs
            .iter()
            .find(|p| p.name == name && p.status.is_none())
            .map(|p| p.child.id())
    }

    /// Log file of `name`.
    pub fn log(&self, name: &str) -> Option<&Path> {
        self.procs
            .iter()
            .find(|p| p.name == name)
            .and_then(|p| p.log.as_deref())
    }

    /// Stops one child: SIGINT, then SIGKILL after `grace`. Returns its exit status.
    pub fn stop_one(&mut self, name: &str, grace: Duration) -> Option<ExitStatus> {
        let p = self.procs.iter_mut().find(|p| p.name == name)?;
        stop_proc(p, grace)
    }

    /// Stops every child still running (autopilot first, then the simulator).
    pub fn stop(&mut self, grace: Duration) {
        for p in self.procs.iter_mut().rev() {
            stop_proc(p, grace);
        }
    }
}

fn stop_proc(p: &mut Proc, grace: Duration) -> Option<ExitStatus> {
    if let Some(s) = p.status {
        return Some(s);
    }
    if let Ok(Some(s)) = p.child.try_wait() {
        p.status = Some(s);
        return Some(s);
    }
    let _ = Command::new("kill")
        .args(["-INT", &p.child.id().to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
    let end = Instant::now() + grace;
    while Instant::now() < end {
        if let Ok(Some(s)) = p.child.try_wait() {
            p.status = Some(s);
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = p.child.kill();
    let s = p.child.wait().ok();
    p.status = s;
    s
}

impl Drop for Stack {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(3));
    }
}

/// Ctrl-C (SIGINT) and SIGTERM as a flag.
#[derive(Debug, Clone)]
pub struct StopSignal {
    flag: Arc<AtomicBool>,
}

impl StopSignal {
    /// Starts listening (a thread with a small tokio runtime). If signals cannot be
    /// listened to, the flag simply never rises (the default action then ends the process).
    pub fn install() -> Self {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        let _ = std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                let Ok(rt) = tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                else {
                    return;
                };
                rt.block_on(async move {
                    #[cfg(unix)]
                    {
                        use tokio::signal::unix::{signal, SignalKind};
                        let (Ok(mut int), Ok(mut term)) = (
                            signal(SignalKind::interrupt()),
                            signal(SignalKind::terminate()),
                        ) else {
                            return;
                        };
                        loop {
                            tokio::select! {
                                _ = int.recv() => {}
                                _ = term.recv() => {}
                            }
                            f.store(true, Ordering::SeqCst);
                        }
                    }
                    #[cfg(not(unix))]
                    loop {
                        if tokio::signal::ctrl_c().await.is_err() {
                            return;
                        }
                        f.store(true, Ordering::SeqCst);
                    }
                });
            });
        Self { flag }
    }

    /// A flag that only rises when [`StopSignal::raise`] is called (tests, embedding).
    pub fn manual() -> Self {
        Self {
            flag: Arc::new(AtomicBool::new(false)),
        }
    }

    /// True once Ctrl-C or SIGTERM arrived.
    pub fn raised(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }

    /// Raises the flag.
    pub fn raise(&self) {
        self.flag.store(true, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_lines_carry_every_choice() {
        // Given a spec with a scenario, model, duration, trace and parameters, When the
        // command lines are built, Then each flag appears with its value.
        let spec = StackSpec {
            bin_dir: PathBuf::from("/nonexistent"),
            speed: 0.0,
            sim_addr: "127.0.0.1:4999".parse().unwrap(),
            sim_scenario: Some(PathBuf::from("case1.toml")),
            model: Some(Model::Longitudinal),
            sim_duration_s: Some(60.0),
            sim_trace: Some(PathBuf::from("t.csv")),
            autopilot_scenario: Some(PathBuf::from("case1.toml")),
            controller: Some(Controller::Pbc),
            params: vec![("ESO_METHOD".into(), 2.0)],
            autopilot_args: vec!["--x".into()],
            sim_truth_udp: Some("127.0.0.1:5000".parse().unwrap()),
            ..StackSpec::default()
        };
        let s = spec.sim_args().join(" ");
        assert_eq!(
            s,
            "--speed 0 --bind 127.0.0.1:4999 --scenario case1.toml --model longitudinal \
             --duration 60 --trace t.csv --truth-udp 127.0.0.1:5000"
        );
        let a = spec.autopilot_args().join(" ");
        assert_eq!(
            a,
            "--sim 127.0.0.1:4999 --scenario case1.toml --controller pbc --param ESO_METHOD=2 --x"
        );
    }

    #[test]
    fn the_signing_passphrase_is_made_once_private_and_reused() {
        let dir = std::env::temp_dir().join(format!("slung-sitl-sign-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (path, a) = signing_passphrase(&dir).expect("made");
        assert_eq!(a.len(), 32);
        assert!(a.chars().all(|c| c.is_ascii_hexdigit()));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).expect("file").permissions().mode();
            assert_eq!(mode & 0o777, 0o600);
        }
        let (_, b) = signing_passphrase(&dir).expect("read");
        assert_eq!(a, b, "reused");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_simulators_home_is_given_to_the_autopilot_and_a_different_one_refused() {
        // Given a scenario whose plant moves the home, When the stack's command line is
        // built for the gps default, Then the autopilot gets exactly the simulator's home.
        let text = format!(
            "{}\n[plant.sensors.home]\nlatitude_deg = -33.5\nlongitude_deg = 151.25\n\
             altitude_msl_m = 12.5\n",
            include_str!("../scenarios/ground.toml")
        );
        let scn = crate::scenario::Scenario::from_toml_str(&text, "t.toml").expect("scenario");
        let home = sim_home(&scn, DEFAULT_SITL_SENSING).expect("home");
        assert_eq!(
            (home.lat_deg, home.lon_deg, home.alt_amsl_m),
            (-33.5, 151.25, 12.5)
        );
        let spec = StackSpec {
            home: Some(home),
            ..StackSpec::default()
        };
        let a = spec.autopilot_args().join(" ");
        assert!(a.ends_with("--home -33.5,151.25,12.5"), "{a}");
        // The same home given by the user is accepted (and not doubled); another is refused.
        let same = vec!["--home".to_string(), "-33.5,151.25,12.5".to_string()];
        assert!(check_user_home(&same, &home).is_ok());
        let spec = StackSpec {
            home: Some(home),
            autopilot_args: same,
            ..StackSpec::default()
        };
        assert_eq!(
            spec.autopilot_args()
                .iter()
                .filter(|a| *a == "--home")
                .count(),
            1
        );
        let other = vec!["--home=47.0,8.0,400".to_string()];
        let e = check_user_home(&other, &home).unwrap_err();
        assert!(e.contains("[plant.sensors.home]"), "{e}");
    }

    #[test]
    fn a_missing_binary_is_a_clear_error() {
        let spec = StackSpec {
            bin_dir: PathBuf::from("/nonexistent-slung-bin"),
            ..StackSpec::default()
        };
        let e = Stack::start(&spec).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("sim_bridge not found"), "{msg}");
        assert!(msg.contains("SLUNG_BIN_DIR"), "{msg}");
    }
}
