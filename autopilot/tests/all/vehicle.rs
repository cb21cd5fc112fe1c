//! The joined vehicle (`autopilot::vehicle`) flying a small rigid quadcopter plant with
//! nothing but typed ground-station messages: pre-arm refusals, takeoff, a mission,
//! landing and auto-disarm, GCS-link and simulator-link failsafes, parameter sets reaching
//! the commander, and the external sources (`--hold-at-start`, `--scenario`).
//!
//! The plant: vehicle and payload as one rigid body (m_Q + m_l = 1.7 kg, the controllers'
//! model mass), inertia of Table 1, thrust along body +z from the rotor commands
//! (f_i = command_i · 10 N) with the mixer's forward map (u1 = Σf, τ_x = L(f4 − f2),
//! τ_y = L(f3 − f1), τ_z = k_Q(−f1 + f2 − f3 + f4)), R = Rz(ψ)Ry(θ)Rx(φ), ZYX Euler
//! kinematics, semi-implicit Euler at 1 kHz (4 substeps per 250 Hz frame), a flat ground at
//! z = 0 that holds the vehicle until the thrust exceeds its weight.

#![allow(clippy::needless_range_loop)] // index loops read like the vector equations

use autopilot::commander::command::{mav_cmd, mav_frame, mav_result, Command};
use autopilot::commander::status::severity;
use autopilot::gcs::messages::{Destination, GcsInbound, GcsOutbound, InboundFrame, ParamName};
use autopilot::mission::{mav_mission_type, MissionItem, MissionMsg, PeerId};
use autopilot::navigator::GeoOrigin;
use autopilot::params::ParamRegistry;
use autopilot::profile::SetpointProfile;
use autopilot::scheduler::{ControlInput, FlightControl};
use autopilot::types::VehicleState;
use autopilot::vehicle::{ActuatorDecision, ExternalSource, Vehicle, VehicleConfig};
use hil_wire::SensorFrame;

const DT: f64 = 0.004;

/// The HIL frame at simulation time `t` carrying `state` as the exact ODOMETRY (`ideal`).
fn sensors(t: f64, state: Option<VehicleState>) -> SensorFrame {
    let time_usec = (t * 1e6).round() as u64;
    SensorFrame {
        time_usec,
        odometry: state.map(|s| s.to_odometry(time_usec)),
        ..SensorFrame::default()
    }
}
const SUBSTEPS: usize = 4;
const MASS: f64 = 1.7;
const G: f64 = 9.81;
const INERTIA: [f64; 3] = [1.367e-2, 1.367e-2, 2.586e-2];
const ARM: f64 = 0.225;
const KQ: f64 = 0.016;
const F_MAX: f64 = 10.0;

/// Rigid quadcopter (paper frame: x north, y west, z up).
#[derive(Debug, Clone, Copy, Default)]
struct Plant {
    p: [f64; 3],
    v: [f64; 3],
    eul: [f64; 3],
    w: [f64; 3],
}

impl Plant {
    fn at(p: [f64; 3]) -> Self {
        Self {
            p,
            ..Self::default()
        }
    }

    fn state(&self) -> VehicleState {
        VehicleState {
            position_m: self.p,
            velocity_m_s: self.v,
            euler_rad: self.eul,
            body_rate_rad_s: self.w,
        }
    }

    fn step(&mut self, cmd: &[f64; 4], dt: f64) {
        let f = cmd.map(|c| c.clamp(0.0, 1.0) * F_MAX);
        let u1: f64 = f.iter().sum();
        let tau = [
            ARM * (f[3] - f[1]),
            ARM * (f[2] - f[0]),
            KQ * (-f[0] + f[1] - f[2] + f[3]),
        ];
        let (sf, cf) = self.eul[0].sin_cos();
        let (st, ct) = self.eul[1].sin_cos();
        let (sp, cp) = self.eul[2].sin_cos();
        let zb = [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct];
        let a = [u1 * zb[0] / MASS, u1 * zb[1] / MASS, u1 * zb[2] / MASS - G];
        let on_ground = self.p[2] <= 0.0 && a[2] <= 0.0;
        if on_ground {
            // The ground holds the vehicle level and still.
            self.p[2] = 0.0;
            self.v = [0.0; 3];
            self.eul[0] = 0.0;
            self.eul[1] = 0.0;
            self.w = [0.0; 3];
            return;
        }
        for i in 0..3 {
            self.v[i] += a[i] * dt;
            self.p[i] += self.v[i] * dt;
        }
        let iw = [
            INERTIA[0] * self.w[0],
            INERTIA[1] * self.w[1],
            INERTIA[2] * self.w[2],
        ];
        let wxiw = [
            self.w[1] * iw[2] - self.w[2] * iw[1],
            self.w[2] * iw[0] - self.w[0] * iw[2],
            self.w[0] * iw[1] - self.w[1] * iw[0],
        ];
        for i in 0..3 {
            self.w[i] += (tau[i] - wxiw[i]) / INERTIA[i] * dt;
        }
        let (p, q, r) = (self.w[0], self.w[1], self.w[2]);
        self.eul[0] += (p + (q * sf + r * cf) * st / ct) * dt;
        self.eul[1] += (q * cf - r * sf) * dt;
        self.eul[2] += ((q * sf + r * cf) / ct) * dt;
        if self.p[2] < 0.0 {
            self.p[2] = 0.0;
            self.v[2] = self.v[2].max(0.0);
        }
    }
}

fn gcs_peer() -> PeerId {
    PeerId {
        system: 255,
        component: 190,
        link: 1,
    }
}

fn frame(msg: GcsInbound) -> InboundFrame {
    InboundFrame {
        from: gcs_peer(),
        target: Some((1, 1)),
        msg,
    }
}

fn heartbeat() -> GcsInbound {
    GcsInbound::Heartbeat {
        mav_type: 6,
        autopilot: 8,
    }
}

fn long(command: u16, p: [f32; 7]) -> GcsInbound {
    GcsInbound::Command(Command::long(command, p))
}

/// The vehicle, the plant and what the vehicle sent.
struct Harness {
    v: Vehicle,
    plant: Plant,
    k: u64,
    gcs_alive: bool,
    sent: Vec<GcsOutbound>,
    texts: Vec<(u8, String)>,
    reached: Vec<u16>,
    last: ActuatorDecision,
    max_height: f64,
}

impl Harness {
    fn new(cfg: VehicleConfig, plant: Plant) -> Self {
        Self::with_registry(ParamRegistry::new(), cfg, plant)
    }

    fn with_registry(reg: ParamRegistry, cfg: VehicleConfig, plant: Plant) -> Self {
        Self {
            v: Vehicle::new(reg, &cfg).expect("valid defaults"),
            plant,
            k: 0,
            gcs_alive: true,
            sent: Vec::new(),
            texts: Vec::new(),
            reached: Vec::new(),
            last: ActuatorDecision::default(),
            max_height: 0.0,
        }
    }

    fn t(&self) -> f64 {
        self.k as f64 * DT
    }

    fn record(&mut self, out: Vec<(Destination, GcsOutbound)>) {
        for (_, m) in out {
            match &m {
                GcsOutbound::StatusText(s) => {
                    self.texts.push((s.severity, s.as_str().to_string()));
                }
                GcsOutbound::MissionItemReached { seq } => self.reached.push(*seq),
                _ => {}
            }
            self.sent.push(m);
        }
    }

    /// Send one message; returns the replies.
    fn send(&mut self, msg: GcsInbound) -> Vec<GcsOutbound> {
        let t = self.v.clock_s();
        let out: Vec<_> = self.v.on_gcs_message(t, &frame(msg)).collect();
        let replies = out.iter().map(|(_, m)| *m).collect();
        self.record(out);
        replies
    }

    fn ack(&mut self, msg: GcsInbound) -> u8 {
        let replies = self.send(msg);
        replies
            .iter()
            .find_map(|m| match m {
                GcsOutbound::CommandAck { result, .. } => Some(*result),
                _ => None,
            })
            .expect("every command is acknowledged")
    }

    /// One 250 Hz frame: sense → vehicle → GCS poll → 4 plant substeps.
    fn frame(&mut self) {
        self.k += 1;
        let t = self.t();
        let d = self
            .v
            .on_sensor_frame(t, &sensors(t, Some(self.plant.state())));
        assert!(d
            .rotor_command
            .iter()
            .all(|c| c.is_finite() && (0.0..=1.0).contains(c)));
        if !d.armed {
            assert_eq!(
                d.rotor_command, [0.0; 4],
                "motors off means all-zero commands"
            );
        }
        self.last = d;
        let out: Vec<_> = self.v.poll_gcs(t).collect();
        self.record(out);
        if self.gcs_alive && self.k % 250 == 0 {
            self.send(heartbeat());
        }
        for _ in 0..SUBSTEPS {
            self.plant.step(&d.rotor_command, DT / SUBSTEPS as f64);
        }
        self.max_height = self.max_height.max(self.plant.p[2]);
    }

    /// The simulator stalls for `wall_s` of wall clock (as the shell sees it: no frame, its
    /// timeout reports the loss, the GCS services polled on the extrapolated clock); the
    /// simulation clock stops with it, as a stalled simulator's does.
    fn pause(&mut self, wall_s: f64) {
        let t = self.t();
        for i in 1..=(wall_s / 0.01) as u32 {
            let at = t + f64::from(i) * 0.01;
            self.v.on_sim_link_lost(at);
            let out: Vec<_> = self.v.poll_gcs_idle(at).collect();
            self.record(out);
        }
    }

    /// The base_mode of the last HEARTBEAT sent.
    fn last_base_mode(&self) -> u8 {
        self.sent
            .iter()
            .rev()
            .find_map(|m| match m {
                GcsOutbound::Heartbeat { base_mode, .. } => Some(*base_mode),
                _ => None,
            })
            .expect("a HEARTBEAT")
    }

    /// Run frames until `cond` or `max_s` simulated seconds; true if `cond` became true.
    fn run_until(&mut self, max_s: f64, mut cond: impl FnMut(&Harness) -> bool) -> bool {
        let end = self.t() + max_s;
        while self.t() < end {
            self.frame();
            if cond(self) {
                return true;
            }
        }
        false
    }

    fn run_for(&mut self, s: f64) {
        self.run_until(s, |_| false);
    }

    fn has_text(&self, part: &str) -> bool {
        self.texts.iter().any(|(_, s)| s.contains(part))
    }

    fn arm(&mut self) -> u8 {
        self.ack(long(
            mav_cmd::COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ))
    }

    fn takeoff(&mut self, alt: f32) -> u8 {
        self.ack(long(
            mav_cmd::NAV_TAKEOFF,
            [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, alt],
        ))
    }

    /// Arm on the ground and take off to `alt` m; returns the time the climb took.
    fn arm_and_climb(&mut self, alt: f64) -> f64 {
        self.run_for(1.0);
        assert_eq!(self.arm(), mav_result::ACCEPTED, "{:?}", self.texts);
        assert_eq!(self.takeoff(alt as f32), mav_result::ACCEPTED);
        let t0 = self.t();
        assert!(
            self.run_until(30.0, |h| h.plant.p[2] > alt - 0.1),
            "no climb to {alt} m: at {:?}",
            self.plant.p
        );
        self.t() - t0
    }
}

fn heartbeat_custom_mode(sent: &[GcsOutbound]) -> Option<(u8, u32)> {
    sent.iter().rev().find_map(|m| match m {
        GcsOutbound::Heartbeat {
            base_mode,
            custom_mode,
            ..
        } => Some((*base_mode, *custom_mode)),
        _ => None,
    })
}

#[test]
fn arming_without_a_state_is_refused_with_a_statustext() {
    // Given frames from the simulator that carry no state yet
    let mut h = Harness::new(VehicleConfig::default(), Plant::default());
    for k in 1..=50 {
        let d =
            h.v.on_sensor_frame(k as f64 * DT, &sensors(k as f64 * DT, None));
        assert_eq!(d, ActuatorDecision::default());
    }
    // When a ground station asks to arm
    let result = h.arm();
    // Then it is refused, temporarily, and told why
    assert_eq!(result, mav_result::TEMPORARILY_REJECTED);
    // (PX4's preflight wording, picked from the estimator's state: gcs/preflight.rs)
    assert!(h.has_text("Preflight Fail"), "{:?}", h.texts);
    assert!(!h.v.armed());
}

#[test]
fn takeoff_climbs_to_the_commanded_height_then_holds() {
    // Given a vehicle on the ground at home
    let mut h = Harness::new(VehicleConfig::default(), Plant::default());
    // When armed and NAV_TAKEOFF param7 = 5 m is sent
    let climb_s = h.arm_and_climb(5.0);
    // Then it climbs at about NAV_CLIMB_SPD (1 m/s, minimum-jerk ramps) and settles at 5 m
    assert!((4.0..15.0).contains(&climb_s), "climb took {climb_s} s");
    h.run_for(8.0);
    assert!(
        (h.plant.p[2] - 5.0).abs() < 0.2 && h.plant.p[0].hypot(h.plant.p[1]) < 0.2,
        "{:?}",
        h.plant.p
    );
    assert!(h.max_height < 5.5, "overshoot to {}", h.max_height);
    // And the heartbeat says armed, AUTO.LOITER (takeoff completes into hold)
    let (base, custom) = heartbeat_custom_mode(&h.sent).expect("heartbeats");
    assert!(base & 128 != 0, "armed flag");
    assert_eq!(custom, (4 << 16) | (3 << 24), "AUTO.LOITER");
}

fn waypoint(seq: u16, command: u16, north_m: f64, east_m: f64, alt: f32) -> MissionItem {
    let origin = GeoOrigin::default();
    // Paper y is west: east = −y.
    let (x, y) = origin.to_global_e7(north_m, -east_m);
    MissionItem {
        seq,
        frame: mav_frame::GLOBAL_RELATIVE_ALT_INT,
        command,
        current: u8::from(seq == 0),
        autocontinue: 1,
        param4: f32::NAN,
        x,
        y,
        z: alt,
        mission_type: mav_mission_type::MISSION,
        ..MissionItem::default()
    }
}

/// Upload `items` through the protocol, answering each MISSION_REQUEST_INT.
fn upload(h: &mut Harness, items: &[MissionItem]) {
    let mut replies = h.send(GcsInbound::Mission(MissionMsg::Count {
        count: items.len() as u16,
        mission_type: mav_mission_type::MISSION,
    }));
    loop {
        let next = replies.iter().find_map(|m| match m {
            GcsOutbound::MissionRequestInt { seq, .. } => Some(*seq),
            GcsOutbound::MissionAck { result, .. } => {
                assert_eq!(*result, 0, "upload refused");
                None
            }
            _ => None,
        });
        match next {
            Some(seq) => {
                replies = h.send(GcsInbound::Mission(MissionMsg::Item(
                    items[usize::from(seq)],
                )))
            }
            None => break,
        }
    }
    assert_eq!(h.v.mission().store().count(), items.len() as u16);
}

#[test]
fn uploaded_mission_flies_every_item_in_order_and_lands_and_disarms() {
    // Given a hovering vehicle and a three-waypoint mission ending with a landing
    let mut h = Harness::new(VehicleConfig::default(), Plant::default());
    h.arm_and_climb(5.0);
    let items = [
        waypoint(0, mav_cmd::NAV_WAYPOINT, 8.0, 0.0, 5.0),
        waypoint(1, mav_cmd::NAV_WAYPOINT, 8.0, 6.0, 6.0),
        waypoint(2, mav_cmd::NAV_LAND, 0.0, 6.0, 0.0),
    ];
    upload(&mut h, &items);
    // When MISSION_START (0, 0) is sent
    let r = h.ack(long(mav_cmd::MISSION_START, [0.0; 7]));
    assert_eq!(r, mav_result::ACCEPTED);
    // Then every item is reached in order, and the landing ends in an auto-disarm
    let done = h.run_until(120.0, |h| h.k > 0 && !h.v.armed() && h.reached.len() == 3);
    assert!(
        done,
        "reached {:?}, at {:?}, texts {:?}",
        h.reached, h.plant.p, h.texts
    );
    assert_eq!(h.reached, vec![0, 1, 2]);
    let p = h.plant.p;
    assert!(
        (p[0] - 0.0).abs() < 1.0 && (-p[1] - 6.0).abs() < 1.0 && p[2] < 0.05,
        "landed at {p:?}"
    );
    assert!(h.has_text("Landed: disarmed"), "{:?}", h.texts);
}

#[test]
fn nav_land_lands_and_auto_disarms() {
    // Given a vehicle hovering at 5 m
    let mut h = Harness::new(VehicleConfig::default(), Plant::default());
    h.arm_and_climb(5.0);
    h.run_for(3.0);
    // When NAV_LAND is sent
    assert_eq!(
        h.ack(long(mav_cmd::NAV_LAND, [0.0; 7])),
        mav_result::ACCEPTED
    );
    // Then it descends, touches down and disarms itself (COM_DISARM_LAND = 2 s)
    assert!(
        h.run_until(40.0, |h| !h.v.armed()),
        "still armed at {:?}",
        h.plant.p
    );
    assert!(h.plant.p[2] < 0.05);
    assert!(h.has_text("Landed: disarmed"), "{:?}", h.texts);
    assert_eq!(h.last.rotor_command, [0.0; 4]);
}

#[test]
fn gcs_link_loss_holds_then_returns_home_and_lands() {
    // Given a vehicle 6 m north of home at 5 m, with FS_GCS_DELAY set to 2 s by PARAM_SET
    let mut h = Harness::new(VehicleConfig::default(), Plant::default());
    let echo = h.send(GcsInbound::ParamSet {
        name: ParamName::new("FS_GCS_DELAY"),
        value: 2.0,
        param_type: 9,
    });
    assert!(
        echo.iter()
            .any(|m| matches!(m, GcsOutbound::ParamValue(p) if p.value == 2.0)),
        "{echo:?}"
    );
    assert!(h.v.take_params_changed(), "the shell is told to persist");
    assert_eq!(h.v.commander().params().gcs_action_delay_s, 2.0);
    h.arm_and_climb(5.0);
    let (lat, lon) = GeoOrigin::default().to_global(6.0, 0.0);
    let r = h.ack(GcsInbound::Command(Command::int(
        mav_cmd::DO_REPOSITION,
        mav_frame::GLOBAL_RELATIVE_ALT_INT,
        [-1.0, 1.0, 0.0, f32::NAN],
        (lat * 1e7).round() as i32,
        (lon * 1e7).round() as i32,
        5.0,
    )));
    assert_eq!(r, mav_result::ACCEPTED);
    assert!(h.run_until(20.0, |h| (h.plant.p[0] - 6.0).abs() < 0.3));
    // When the ground station goes silent
    h.gcs_alive = false;
    let t_lost = h.t();
    // Then after FS_GCS_TIMEOUT (5 s) it holds, after FS_GCS_DELAY it returns home and lands
    assert!(h.run_until(10.0, |h| h.has_text("GCS link lost: holding")));
    assert!(h.t() - t_lost > 4.0, "lost after {} s", h.t() - t_lost);
    assert!(h.run_until(5.0, |h| h.has_text("GCS link lost: returning")));
    assert!(
        h.run_until(80.0, |h| !h.v.armed()),
        "still armed at {:?}",
        h.plant.p
    );
    let p = h.plant.p;
    assert!(p[0].hypot(p[1]) < 1.0 && p[2] < 0.05, "landed at {p:?}");
    assert!(h.texts.iter().any(|(s, _)| *s == severity::WARNING));
}

#[test]
fn a_stalled_simulator_pauses_the_vehicle_and_the_same_run_resumes_the_flight_exactly() {
    // Given two vehicles hovering at 3 m, the same flight
    let mut clean = Harness::new(VehicleConfig::default(), Plant::default());
    let mut h = Harness::new(VehicleConfig::default(), Plant::default());
    clean.arm_and_climb(3.0);
    h.arm_and_climb(3.0);
    assert!(h.v.armed());
    // When one simulator stalls for 2 s of wall clock (the shell reports it lost)
    h.pause(2.0);
    // Then it is reported: a CRITICAL STATUSTEXT, HEARTBEATs with the motors off
    assert!(
        h.texts
            .iter()
            .any(|(s, t)| *s == severity::CRITICAL && t.contains("Simulator link lost")),
        "{:?}",
        h.texts
    );
    assert_eq!(h.last_base_mode() & 128, 0, "paused: reported disarmed");
    // And when the same run goes on, the flight resumes where it was, bit for bit (no
    // simulated time passed: before, the motors were cut for good)
    clean.run_for(3.0);
    h.run_for(3.0);
    assert!(h.has_text("Simulator link restored"), "{:?}", h.texts);
    assert!(h.v.armed() && h.last.armed);
    assert_eq!(h.last_base_mode() & 128, 128);
    assert_eq!(h.plant.p, clean.plant.p);
    assert_eq!(h.last.rotor_command, clean.last.rotor_command);
    // And the telemetry's time never went back: during the stall the shell's extrapolated
    // clock ran 2 s ahead of the resumed simulator; the stamps hold until it catches up
    let stamps: Vec<u32> = h
        .sent
        .iter()
        .filter_map(|m| match m {
            GcsOutbound::Attitude(a) => Some(a.time_boot_ms),
            _ => None,
        })
        .collect();
    assert!(stamps.len() > 100, "{} ATTITUDE", stamps.len());
    assert!(
        stamps.windows(2).all(|w| w[0] <= w[1]),
        "ATTITUDE time_boot_ms went back: {:?}",
        stamps.windows(2).find(|w| w[0] > w[1])
    );
}

#[test]
fn arming_is_refused_while_the_simulator_is_lost_and_a_restarted_one_finds_the_vehicle_disarmed() {
    // Given a vehicle on the ground, its simulator stalled
    let mut h = Harness::new(VehicleConfig::default(), Plant::default());
    h.run_for(1.0);
    h.pause(1.5);
    // Then arming is refused with the reason
    assert_eq!(h.arm(), mav_result::TEMPORARILY_REJECTED);
    assert!(
        h.has_text("Arming denied: simulator link down"),
        "{:?}",
        h.texts
    );
    // When frames come back, it arms and climbs
    h.arm_and_climb(3.0);
    // And when the simulator restarts (a new run) mid-flight
    h.v.restart();
    h.run_for(0.5);
    // Then the vehicle is disarmed: motors off, the commander's CRITICAL text
    assert!(!h.v.armed() && !h.v.commander().armed());
    assert!(!h.last.armed);
    assert_eq!(h.last.rotor_command, [0.0; 4]);
    assert!(
        h.texts
            .iter()
            .any(|(s, t)| *s == severity::CRITICAL && t.contains("Simulator link lost")),
        "{:?}",
        h.texts
    );
}

#[test]
fn hold_at_start_arms_at_the_first_frame_and_holds_there() {
    // Given an external hold source and a vehicle released in the air at 4 m
    let cfg = VehicleConfig {
        external: ExternalSource::HoldAtStart,
        ..VehicleConfig::default()
    };
    let mut h = Harness::new(cfg, Plant::at([1.0, -2.0, 4.0]));
    // When it flies for 10 s without any ground station
    h.gcs_alive = false;
    h.run_for(10.0);
    // Then it was armed from the first frame and holds the first position
    assert!(h.v.armed() && h.v.external_active());
    assert_eq!(h.v.counters().ticks, h.k);
    let p = h.plant.p;
    assert!(
        (p[0] - 1.0).abs() < 0.1 && (p[1] + 2.0).abs() < 0.1 && (p[2] - 4.0).abs() < 0.1,
        "{p:?}"
    );
    // And telemetry reports armed OFFBOARD
    let (base, custom) = heartbeat_custom_mode(&h.sent).expect("heartbeats");
    assert!(base & 128 != 0);
    assert_eq!(custom, 6 << 16);
    // And a ground-station disarm stops it: motors off
    assert_eq!(
        h.ack(long(
            mav_cmd::COMPONENT_ARM_DISARM,
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        )),
        mav_result::ACCEPTED
    );
    h.run_for(0.1);
    assert!(!h.v.armed());
    assert_eq!(h.last.rotor_command, [0.0; 4]);
}

#[test]
fn scenario_profile_flies_exactly_as_the_bare_control_core() {
    // Given a ramp profile, flown by the vehicle and by a bare FlightControl on twin plants
    let profile = SetpointProfile::Ramp {
        start_m: [0.0, 0.0, 3.0],
        velocity_m_s: [1.0, 0.0, 0.0],
        until_s: 3.0,
        yaw_rad: 0.0,
    };
    let cfg = VehicleConfig {
        external: ExternalSource::Profile(profile),
        ..VehicleConfig::default()
    };
    let mut v = Vehicle::new(ParamRegistry::new(), &cfg).expect("defaults");
    let mut fc = FlightControl::from_registry(&ParamRegistry::new()).expect("defaults");
    let mut a = Plant::at([0.0, 0.0, 3.0]);
    let mut b = a;
    // When both fly 6 s on the same clock (from t = 0, as the simulator's frame 0)
    for k in 0..1500u32 {
        let t = f64::from(k) * DT;
        let d = v.on_sensor_frame(t, &sensors(t, Some(a.state())));
        let out = fc.tick(&ControlInput {
            time_s: t,
            state: b.state(),
            swing: None,
            setpoint: profile.sample(t),
            imu: None,
        });
        // Then every command is bit-for-bit the same
        assert!(d.armed);
        assert_eq!(d.rotor_command, out.rotor_command, "t = {t}");
        for _ in 0..SUBSTEPS {
            a.step(&d.rotor_command, DT / SUBSTEPS as f64);
            b.step(&out.rotor_command, DT / SUBSTEPS as f64);
        }
    }
    // And the flight followed the ramp toward x = 3 m (a ramp profile has no acceleration
    // feed-forward: its velocity steps are tracking errors the PD closes, slowly)
    assert!(
        (2.0..3.3).contains(&a.p[0]) && (a.p[2] - 3.0).abs() < 0.2,
        "{:?}",
        a.p
    );
}

#[test]
fn a_simulator_restart_restarts_the_core_and_keeps_the_clock_monotonic() {
    // Given a hold-at-start vehicle that has flown 2 s
    let cfg = VehicleConfig {
        external: ExternalSource::HoldAtStart,
        ..VehicleConfig::default()
    };
    let mut h = Harness::new(cfg, Plant::at([0.0, 0.0, 2.0]));
    h.run_for(2.0);
    let clock = h.v.clock_s();
    // When the simulator restarts at t = 0 with the vehicle elsewhere
    h.plant = Plant::at([3.0, 0.0, 4.0]);
    h.k = 0;
    h.run_for(4.0);
    // Then the vehicle clock kept going forward, and the new start is held
    assert!(
        h.v.clock_s() > clock + 3.9,
        "{} after {clock}",
        h.v.clock_s()
    );
    assert_eq!(h.v.counters().restarts, 1);
    let p = h.plant.p;
    assert!(
        (p[0] - 3.0).abs() < 0.1 && (p[2] - 4.0).abs() < 0.1,
        "{p:?}"
    );
}

#[test]
fn non_finite_state_never_gives_non_finite_commands() {
    // Given an armed, hovering vehicle
    let mut h = Harness::new(VehicleConfig::default(), Plant::default());
    h.arm_and_climb(2.0);
    // When the state turns NaN
    let mut bad = h.plant.state();
    bad.position_m[2] = f64::NAN;
    for i in 0..20 {
        let t = h.t() + f64::from(i) * DT;
        let d = h.v.on_sensor_frame(t, &sensors(t, Some(bad)));
        // Then the commands stay finite (zero)
        assert!(d.rotor_command.iter().all(|c| c.is_finite()));
        assert_eq!(d.rotor_command, [0.0; 4]);
    }
}

#[test]
fn registry_defaults_match_the_commander_and_navigator_defaults() {
    let reg = ParamRegistry::new();
    assert_eq!(
        reg.commander_params(),
        autopilot::commander::CommanderParams::default()
    );
    assert_eq!(
        reg.navigator_params(),
        autopilot::navigator::NavigatorParams::default()
    );
}
