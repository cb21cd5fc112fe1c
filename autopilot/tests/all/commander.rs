//! Commander state machine: arming and pre-arm checks, modes and their PX4 encoding,
//! command results, auto-disarm, failsafes (Given / When / Then).

use autopilot::commander::command::FORCE_ARM_MAGIC;
use autopilot::commander::modes::{base_mode, px4_auto, px4_main};
use autopilot::commander::offboard::OffboardSetpoint;
use autopilot::commander::{
    mav_cmd, mav_frame, mav_result, Command, CommandOutcome, Commander, CommanderInputs,
    CommanderOutputs, CommanderParams, Failsafe, FlightMode, GcsLossAction, Px4Mode,
};
use autopilot::navigator::{GeoOrigin, NavRequest, NavStatus, SpeedRequest};
use rand::{RngExt, SeedableRng};

const DT: f64 = 0.004;

struct Rig {
    c: Commander,
    inp: CommanderInputs,
    t: f64,
    last: Option<CommanderOutputs>,
    requests: Vec<NavRequest>,
    texts: Vec<String>,
}

impl Rig {
    /// Given a healthy vehicle on the ground at home, disarmed.
    fn new() -> Self {
        Self::with_params(CommanderParams::default())
    }

    fn with_params(p: CommanderParams) -> Self {
        let mut r = Self {
            c: Commander::new(p, GeoOrigin::default()),
            inp: CommanderInputs {
                state_valid: true,
                sim_link_alive: true,
                ..CommanderInputs::default()
            },
            t: 0.0,
            last: None,
            requests: Vec::new(),
            texts: Vec::new(),
        };
        r.run(0.6);
        r
    }

    fn step(&mut self) -> CommanderOutputs {
        self.t += DT;
        let out = self.c.step(self.t, &self.inp);
        if let Some(req) = out.nav_request {
            self.requests.push(req);
        }
        for s in out.status.iter() {
            self.texts.push(s.as_str().to_string());
        }
        assert_eq!(out.base_mode & base_mode::SAFETY_ARMED != 0, out.armed);
        assert_eq!(out.custom_mode, out.mode.custom_mode());
        self.last = Some(out);
        out
    }

    fn run(&mut self, secs: f64) -> CommanderOutputs {
        let n = (secs / DT).ceil() as usize;
        let mut out = self.step();
        for _ in 1..n {
            out = self.step();
        }
        out
    }

    fn cmd(&mut self, c: Command) -> CommandOutcome {
        let o = self.c.handle_command(self.t, &c);
        if let Some(t) = o.text() {
            self.texts.push(t.as_str().to_string());
        }
        o
    }

    fn arm(&mut self) -> CommandOutcome {
        self.cmd(Command::long(
            mav_cmd::COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ))
    }

    fn set_mode(&mut self, m: FlightMode) -> CommandOutcome {
        let (b, main, sub) = m.pymavlink_set_mode_params();
        self.cmd(Command::long(
            mav_cmd::DO_SET_MODE,
            [
                f32::from(b),
                f32::from(main),
                f32::from(sub),
                0.0,
                0.0,
                0.0,
                0.0,
            ],
        ))
    }

    /// Put the vehicle in the air at `z` m above home.
    fn fly_at(&mut self, z: f64) {
        self.inp.state.position_m = [0.0, 0.0, z];
        self.inp.state.velocity_m_s = [0.0; 3];
        self.step();
    }

    fn land_now(&mut self) {
        self.inp.state.position_m = [0.0, 0.0, 0.0];
        self.inp.state.velocity_m_s = [0.0; 3];
    }

    fn last_request(&self) -> Option<NavRequest> {
        self.requests.last().copied()
    }

    fn has_text(&self, needle: &str) -> bool {
        self.texts.iter().any(|t| t.contains(needle))
    }
}

fn accepted(o: &CommandOutcome) -> bool {
    o.result() == Some(mav_result::ACCEPTED)
}

#[test]
fn arming_on_ground_with_healthy_links_starts_hold_and_sets_home() {
    // Given a healthy vehicle on the ground, pre-arm checks pass.
    let mut r = Rig::new();
    assert!(r.last.unwrap().prearm_ok);
    assert!(r.last.unwrap().landed);
    // When it is armed.
    let o = r.arm();
    let out = r.step();
    // Then the command is accepted, motors enabled, the navigator told to hold, home set.
    assert!(accepted(&o), "{o:?}");
    assert!(out.armed && out.motors_enabled);
    assert_eq!(out.mode, FlightMode::Hold);
    assert_eq!(r.last_request(), Some(NavRequest::Hold { target: None }));
    assert_eq!(out.home_m, Some([0.0, 0.0, 0.0]));
    assert_eq!(out.system_status, 4); // MAV_STATE_ACTIVE
}

#[test]
fn prearm_checks_refuse_with_text_and_force_overrides_all_but_the_sim_link() {
    // Given no valid state estimate.
    let mut r = Rig::new();
    r.inp.state_valid = false;
    r.step();
    // When arming normally: Then refused with a reason.
    let o = r.arm();
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    assert!(o.text().unwrap().as_str().contains("estimate"));
    assert!(!r.step().armed);
    // When forced with 21196: Then armed.
    let o = r.cmd(Command::long(
        mav_cmd::COMPONENT_ARM_DISARM,
        [1.0, FORCE_ARM_MAGIC, 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert!(accepted(&o));
    assert!(r.step().armed);

    // Given the simulator link down, even a forced arm is refused.
    let mut r = Rig::new();
    r.inp.sim_link_alive = false;
    r.step();
    let o = r.cmd(Command::long(
        mav_cmd::COMPONENT_ARM_DISARM,
        [1.0, FORCE_ARM_MAGIC, 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    assert!(o.text().unwrap().as_str().contains("simulator"));
    assert!(!r.step().prearm_ok);
}

#[test]
fn arming_in_the_air_is_refused_unless_forced_and_bad_param1_is_denied() {
    let mut r = Rig::new();
    r.fly_at(5.0);
    let o = r.arm();
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    assert!(o.text().unwrap().as_str().contains("not landed"));
    let o = r.cmd(Command::long(
        mav_cmd::COMPONENT_ARM_DISARM,
        [0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert_eq!(o.result(), Some(mav_result::DENIED));
}

#[test]
fn disarm_in_flight_refused_unless_forced() {
    // Given an armed vehicle flying at 5 m.
    let mut r = Rig::new();
    assert!(accepted(&r.arm()));
    r.fly_at(5.0);
    // When disarm is requested without force: Then DENIED, still armed.
    let o = r.cmd(Command::long(mav_cmd::COMPONENT_ARM_DISARM, [0.0; 7]));
    assert_eq!(o.result(), Some(mav_result::DENIED));
    assert!(r.step().armed);
    // When forced: Then disarmed, motors off, navigator idle.
    let o = r.cmd(Command::long(
        mav_cmd::COMPONENT_ARM_DISARM,
        [0.0, FORCE_ARM_MAGIC, 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert!(accepted(&o));
    let out = r.step();
    assert!(!out.armed && !out.motors_enabled);
    assert_eq!(r.last_request(), Some(NavRequest::Idle));
}

#[test]
fn takeoff_uses_param7_or_the_default_and_completes_into_hold() {
    // Given disarmed: takeoff refused.
    let mut r = Rig::new();
    let o = r.cmd(Command::long(mav_cmd::NAV_TAKEOFF, [f32::NAN; 7]));
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    // Given armed: NaN param7 → the MIS_TAKEOFF_ALT default (as MAVSDK sends it).
    assert!(accepted(&r.arm()));
    let o = r.cmd(Command::long(mav_cmd::NAV_TAKEOFF, [f32::NAN; 7]));
    assert!(accepted(&o));
    assert_eq!(r.step().mode, FlightMode::Takeoff);
    assert_eq!(
        r.last_request(),
        Some(NavRequest::Takeoff { altitude_m: 2.5 })
    );
    // param7 = 4 m above home.
    let o = r.cmd(Command::long(
        mav_cmd::NAV_TAKEOFF,
        [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 4.0],
    ));
    assert!(accepted(&o));
    r.step();
    assert_eq!(
        r.last_request(),
        Some(NavRequest::Takeoff { altitude_m: 4.0 })
    );
    // COMMAND_INT in GLOBAL_INT frame: AMSL altitude 493 m over a 488 m origin → 5 m.
    let o = r.cmd(Command::int(
        mav_cmd::NAV_TAKEOFF,
        mav_frame::GLOBAL_INT,
        [0.0; 4],
        i32::MAX,
        i32::MAX,
        493.0,
    ));
    assert!(accepted(&o));
    r.step();
    match r.last_request() {
        Some(NavRequest::Takeoff { altitude_m }) => assert!((altitude_m - 5.0).abs() < 1e-6),
        other => panic!("{other:?}"),
    }
    // Absurd altitude → DENIED with text.
    let o = r.cmd(Command::long(
        mav_cmd::NAV_TAKEOFF,
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5000.0],
    ));
    assert_eq!(o.result(), Some(mav_result::DENIED));
    // When the navigator reports the takeoff complete: Then Hold.
    r.fly_at(4.0);
    r.inp.nav = NavStatus {
        takeoff_complete: true,
        ..NavStatus::default()
    };
    let out = r.step();
    assert_eq!(out.mode, FlightMode::Hold);
    assert_eq!(r.last_request(), Some(NavRequest::Hold { target: None }));
}

#[test]
fn set_mode_accepts_px4_encoding_for_every_mode_we_fly() {
    // Given an armed, flying vehicle with a mission and a fresh offboard stream.
    let mut r = Rig::new();
    r.inp.mission_count = 3;
    assert!(accepted(&r.arm()));
    r.fly_at(5.0);
    for m in FlightMode::ALL {
        let sp = OffboardSetpoint::from_type_mask(0, [0.0; 3], [0.0; 3], [0.0; 3], 0.0, 0.0);
        r.c.handle_offboard_setpoint(r.t, sp);
        // When the mode is set the way pymavlink's set_mode_px4 does it.
        let o = r.set_mode(m);
        let out = r.step();
        // Then it is accepted and the heartbeat encodes it the PX4 way.
        assert!(accepted(&o), "{m:?}: {o:?}");
        assert_eq!(out.mode, m);
        let px4 = Px4Mode::from_custom_mode(out.custom_mode);
        assert_eq!(FlightMode::from_px4(px4), Some(m));
        assert_eq!(FlightMode::decode(out.base_mode, out.custom_mode), Some(m));
        assert_eq!(FlightMode::from_pymavlink_name(m.pymavlink_name()), Some(m));
    }
    // The custom_mode bytes are exactly PX4's.
    assert_eq!(
        FlightMode::Return.custom_mode(),
        (u32::from(px4_main::AUTO) << 16) | (u32::from(px4_auto::RTL) << 24)
    );
    assert_eq!(FlightMode::Hold.pymavlink_name(), "LOITER");
    assert_eq!(FlightMode::Hold.pymavlink_set_mode_params(), (29, 4, 3));
}

#[test]
fn set_mode_refuses_manual_modes_and_non_custom_requests() {
    let mut r = Rig::new();
    // POSCTL: no RC in this stack → DENIED with the mode's name.
    let o = r.cmd(Command::long(
        mav_cmd::DO_SET_MODE,
        [1.0, f32::from(px4_main::POSCTL), 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert_eq!(o.result(), Some(mav_result::DENIED));
    assert!(o.text().unwrap().as_str().contains("POSCTL"));
    // base_mode without CUSTOM_MODE_ENABLED → UNSUPPORTED.
    let o = r.cmd(Command::long(
        mav_cmd::DO_SET_MODE,
        [4.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert_eq!(o.result(), Some(mav_result::UNSUPPORTED));
    // Return while on the ground → TEMPORARILY_REJECTED.
    assert!(accepted(&r.arm()));
    let o = r.set_mode(FlightMode::Return);
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    // Mission with no mission stored → TEMPORARILY_REJECTED.
    let o = r.set_mode(FlightMode::Mission);
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    // Standard modes: POSITION_HOLD accepted, ORBIT (2) → FAILED per the spec.
    let o = r.cmd(Command::long(
        mav_cmd::DO_SET_STANDARD_MODE,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert!(accepted(&o));
    let o = r.cmd(Command::long(
        mav_cmd::DO_SET_STANDARD_MODE,
        [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert_eq!(o.result(), Some(mav_result::FAILED));
}

#[test]
fn mission_start_zero_zero_runs_the_whole_mission_and_mode_can_be_chosen_before_arming() {
    // Given no mission: refused.
    let mut r = Rig::new();
    let o = r.cmd(Command::long(mav_cmd::MISSION_START, [0.0; 7]));
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    // Given a 4-item mission and a disarmed vehicle: MISSION_START(0,0) selects mission.
    r.inp.mission_count = 4;
    r.step();
    let o = r.cmd(Command::long(mav_cmd::MISSION_START, [0.0; 7]));
    assert!(accepted(&o));
    assert_eq!(r.step().mode, FlightMode::Mission);
    assert!(r.requests.is_empty());
    // When armed: Then the navigator starts the whole mission from item 0.
    assert!(accepted(&r.arm()));
    r.step();
    assert_eq!(
        r.last_request(),
        Some(NavRequest::Mission { start_seq: Some(0) })
    );
    // A first item beyond the mission → DENIED.
    let o = r.cmd(Command::long(
        mav_cmd::MISSION_START,
        [7.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert_eq!(o.result(), Some(mav_result::DENIED));
    // MAVSDK style (DO_SET_MODE to mission while in Hold) resumes: start_seq None.
    assert!(accepted(&r.set_mode(FlightMode::Hold)));
    assert!(accepted(&r.set_mode(FlightMode::Mission)));
    r.step();
    assert_eq!(
        r.last_request(),
        Some(NavRequest::Mission { start_seq: None })
    );
}

#[test]
fn unknown_commands_are_unsupported_and_shell_commands_delegated() {
    let mut r = Rig::new();
    for id in [183u16, 177, 0, 65535, 519] {
        let o = r.cmd(Command::long(id, [0.0; 7]));
        assert_eq!(o.result(), Some(mav_result::UNSUPPORTED), "{id}");
    }
    for id in [
        mav_cmd::SET_MESSAGE_INTERVAL,
        mav_cmd::REQUEST_MESSAGE,
        mav_cmd::REQUEST_AUTOPILOT_CAPABILITIES,
    ] {
        assert_eq!(r.cmd(Command::long(id, [0.0; 7])), CommandOutcome::Delegate);
    }
}

#[test]
fn auto_disarm_after_landing_only_once_flown_and_preflight_timeout() {
    // Given armed and flying.
    let mut r = Rig::new();
    assert!(accepted(&r.arm()));
    r.fly_at(3.0);
    r.run(1.0);
    assert!(r.last.unwrap().armed);
    // When it lands: Then disarmed after COM_DISARM_LAND (2 s) plus the trigger (0.5 s).
    r.land_now();
    let out = r.run(2.0);
    assert!(out.armed, "too early");
    let out = r.run(0.8);
    assert!(!out.armed);
    assert!(r.has_text("Landed: disarmed"));

    // Given armed on the ground and never taking off: disarmed after 10 s, not 2 s.
    let mut r = Rig::new();
    assert!(accepted(&r.arm()));
    assert!(r.run(9.0).armed);
    assert!(!r.run(1.5).armed);
    assert!(r.has_text("No takeoff"));
}

#[test]
fn the_preflight_disarm_counts_the_link_clock_the_operator_lives_in() {
    // Given a SITL link clock (wall time) standing still while simulated time races (full
    // lockstep speed: the ground station has not had time to send its takeoff yet)
    let mut r = Rig::new();
    r.inp.link_now_s = Some(100.0);
    r.step();
    assert!(accepted(&r.arm()));
    // Then 30 simulated seconds on the ground do not disarm it
    assert!(r.run(30.0).armed, "disarmed on the simulation clock");
    // When 10 s pass on the link clock, Then COM_DISARM_PRFLT disarms it
    r.inp.link_now_s = Some(110.5);
    assert!(!r.run(0.1).armed);
    assert!(r.has_text("No takeoff"));
}

#[test]
fn gcs_loss_holds_then_returns_and_regain_is_reported() {
    // Given a vehicle flying a mission with a ground station heard at t0.
    let mut r = Rig::new();
    r.inp.mission_count = 3;
    r.step();
    assert!(accepted(&r.arm()));
    assert!(accepted(&r.set_mode(FlightMode::Mission)));
    r.fly_at(10.0);
    r.inp.gcs_last_seen_s = Some(r.t);
    let t0 = r.t;
    // When the link stays silent past FS_GCS_TIMEOUT (5 s): Then Hold + warning.
    let out = r.run(4.9);
    assert_eq!(out.mode, FlightMode::Mission);
    let out = r.run(0.2);
    assert_eq!(out.mode, FlightMode::Hold);
    assert_eq!(out.failsafe, Some(Failsafe::GcsLoss));
    assert_eq!(out.system_status, 5); // MAV_STATE_CRITICAL
    assert!(r.has_text("GCS link lost: holding"));
    // When still silent after FS_GCS_DELAY (10 s): Then Return.
    let out = r.run(9.5);
    assert_eq!(out.mode, FlightMode::Hold);
    let out = r.run(0.6);
    assert_eq!(out.mode, FlightMode::Return);
    assert_eq!(r.last_request(), Some(NavRequest::Return));
    assert!(r.t - t0 > 15.0);
    // When the link comes back: Then reported, failsafe cleared, Return kept.
    r.inp.gcs_last_seen_s = Some(r.t);
    let out = r.step();
    assert_eq!(out.failsafe, None);
    assert_eq!(out.mode, FlightMode::Return);
    assert!(r.has_text("GCS link regained"));
}

#[test]
fn gcs_loss_land_action_and_never_connected_means_no_failsafe() {
    let p = CommanderParams {
        gcs_action: GcsLossAction::Land,
        gcs_action_delay_s: 1.0,
        ..CommanderParams::default()
    };
    let mut r = Rig::with_params(p);
    assert!(accepted(&r.arm()));
    r.fly_at(10.0);
    // Never heard a ground station: no failsafe however long.
    assert_eq!(r.run(30.0).failsafe, None);
    // Heard once, then lost: hold, then land after 1 s.
    r.inp.gcs_last_seen_s = Some(r.t);
    assert_eq!(r.run(5.2).mode, FlightMode::Hold);
    assert_eq!(r.run(1.1).mode, FlightMode::Land);
    assert!(r.has_text("GCS link lost: landing"));
}

#[test]
fn sim_link_loss_cuts_motors_with_a_critical_text_and_blocks_arming() {
    // Given armed and flying.
    let mut r = Rig::new();
    assert!(accepted(&r.arm()));
    r.fly_at(8.0);
    // When the simulator link is lost.
    r.inp.sim_link_alive = false;
    let out = r.step();
    // Then motors off at once, disarmed, CRITICAL text, failsafe reported.
    assert!(!out.armed && !out.motors_enabled);
    assert_eq!(out.failsafe, Some(Failsafe::SimLinkLoss));
    let crit = out
        .status
        .iter()
        .find(|s| s.as_str().contains("Simulator link lost"));
    assert_eq!(crit.map(|s| s.severity), Some(2)); // MAV_SEVERITY_CRITICAL
                                                   // And arming is refused until the link is back.
    r.land_now();
    r.run(1.0);
    assert_eq!(r.arm().result(), Some(mav_result::TEMPORARILY_REJECTED));
    r.inp.sim_link_alive = true;
    r.run(0.1);
    assert!(r.has_text("Simulator link restored"));
    assert!(accepted(&r.arm()));
}

#[test]
fn offboard_needs_a_stream_and_falls_back_to_hold_when_it_stops() {
    // Given armed and flying, no setpoints yet: offboard refused.
    let mut r = Rig::new();
    assert!(accepted(&r.arm()));
    r.fly_at(5.0);
    let o = r.set_mode(FlightMode::Offboard);
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    assert!(o.text().unwrap().as_str().contains("setpoint"));
    // Unusable setpoints (velocity ignored on z, no position) do not count.
    let partial = OffboardSetpoint::from_type_mask(
        0b0000_1111_1100_0111 | 32,
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0; 3],
        0.0,
        0.0,
    );
    r.c.handle_offboard_setpoint(r.t, partial);
    assert_eq!(
        r.set_mode(FlightMode::Offboard).result(),
        Some(mav_result::TEMPORARILY_REJECTED)
    );
    // When velocity setpoints stream at 20 Hz: Then offboard accepted.
    let vel = OffboardSetpoint::from_type_mask(
        0b0000_1101_1100_0111,
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0; 3],
        0.0,
        0.0,
    );
    assert!(vel.is_usable());
    for _ in 0..10 {
        r.c.handle_offboard_setpoint(r.t, vel);
        r.run(0.05);
    }
    assert!(accepted(&r.set_mode(FlightMode::Offboard)));
    assert_eq!(r.step().mode, FlightMode::Offboard);
    assert_eq!(r.last_request(), Some(NavRequest::Offboard));
    assert!(r.c.offboard_setpoint().is_some());
    // When the stream stops for more than COM_OF_LOSS_T: Then Hold + failsafe text.
    let out = r.run(1.2);
    assert_eq!(out.mode, FlightMode::Hold);
    assert_eq!(out.failsafe, Some(Failsafe::OffboardLoss));
    assert!(r.has_text("Offboard setpoints lost"));
}

#[test]
fn reposition_flies_to_the_global_target_and_change_speed_is_forwarded() {
    let mut r = Rig::new();
    // On the ground: refused.
    let o = r.cmd(Command::long(mav_cmd::DO_REPOSITION, [f32::NAN; 7]));
    assert_eq!(o.result(), Some(mav_result::TEMPORARILY_REJECTED));
    assert!(accepted(&r.arm()));
    r.fly_at(5.0);
    // When repositioning 0.0001° north (≈ 11.1 m) at 8 m relative, via COMMAND_INT.
    let o = GeoOrigin::default();
    let lat = ((o.lat_deg + 1e-4) * 1e7).round() as i32;
    let lon = (o.lon_deg * 1e7).round() as i32;
    let res = r.cmd(Command::int(
        mav_cmd::DO_REPOSITION,
        mav_frame::GLOBAL_RELATIVE_ALT_INT,
        [2.0, 1.0, 0.0, f32::NAN],
        lat,
        lon,
        8.0,
    ));
    assert!(accepted(&res));
    r.step();
    match r.last_request() {
        Some(NavRequest::Hold { target: Some(t) }) => {
            assert!((t.position_m[0] - 11.12).abs() < 0.05, "{:?}", t.position_m);
            assert!(t.position_m[1].abs() < 0.05);
            assert!((t.position_m[2] - 8.0).abs() < 1e-9);
            assert_eq!(t.speed_m_s, Some(2.0));
            assert_eq!(t.yaw_rad, None);
        }
        other => panic!("{other:?}"),
    }
    // DO_CHANGE_SPEED ground speed 1.5 → forwarded; -1 no change; 0 denied.
    let o = r.cmd(Command::long(
        mav_cmd::DO_CHANGE_SPEED,
        [1.0, 1.5, -1.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert!(accepted(&o));
    assert_eq!(
        r.step().speed_request,
        Some(SpeedRequest::Horizontal(Some(1.5)))
    );
    let o = r.cmd(Command::long(
        mav_cmd::DO_CHANGE_SPEED,
        [1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0],
    ));
    assert_eq!(o.result(), Some(mav_result::DENIED));
}

#[test]
fn any_command_values_give_a_valid_result_without_panicking() {
    // Given random commands with random (often NaN / huge) params in random states.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut r = Rig::new();
    r.inp.mission_count = 2;
    let specials = [
        f32::NAN,
        f32::INFINITY,
        -1.0,
        0.0,
        1.0,
        21196.0,
        1e30,
        -2.0,
        4.0,
    ];
    let ids = [
        16u16, 20, 21, 22, 176, 178, 192, 262, 300, 400, 511, 512, 9999,
    ];
    for i in 0..3000 {
        let id = ids[rng.random_range(0..ids.len())];
        let mut p = [0.0f32; 7];
        for v in &mut p {
            *v = if rng.random_bool(0.5) {
                specials[rng.random_range(0..specials.len())]
            } else {
                rng.random_range(-1000.0..1000.0)
            };
        }
        let c = if rng.random_bool(0.5) {
            Command::long(id, p)
        } else {
            Command::int(
                id,
                rng.random_range(0..12),
                [p[0], p[1], p[2], p[3]],
                rng.random(),
                rng.random(),
                p[6],
            )
        };
        let o = r.cmd(c);
        if let Some(res) = o.result() {
            assert!(res <= mav_result::FAILED);
        }
        if i % 7 == 0 {
            r.inp.state.position_m[2] = rng.random_range(-1.0..20.0);
        }
        let out = r.step();
        if let Some(NavRequest::Hold { target: Some(t) }) = out.nav_request {
            assert!(t.position_m.iter().all(|v| v.is_finite()));
        }
        if let Some(NavRequest::Takeoff { altitude_m }) = out.nav_request {
            assert!(altitude_m.is_finite() && altitude_m > 0.0);
        }
    }
}

#[test]
fn full_flight_upload_arm_mission_return_land_and_auto_disarm() {
    use autopilot::mission::{
        mav_mission_type, MissionItem, MissionMsg, MissionProtocol, MissionProtocolParams,
        MissionReply, PeerId,
    };
    use autopilot::navigator::{NavInputs, Navigator, NavigatorParams};
    use autopilot::types::VehicleState;

    // Given the commander, navigator and mission protocol wired as the shell wires them,
    // a vehicle that tracks its reference perfectly, and a ground station heard every tick.
    let origin = GeoOrigin::default();
    let mut com = Commander::new(CommanderParams::default(), origin);
    let mut nav = Navigator::new(NavigatorParams::default(), origin);
    let mut proto = MissionProtocol::new(MissionProtocolParams::default());
    let gcs = PeerId {
        system: 245,
        component: 190,
        link: 0,
    };
    let (lat, lon) = origin.to_global_e7(15.0, -5.0);
    let mk = |seq: u16, command: u16, x: i32, y: i32, z: f32| MissionItem {
        seq,
        frame: mav_frame::GLOBAL_RELATIVE_ALT_INT,
        command,
        current: u8::from(seq == 0),
        autocontinue: 1,
        param4: f32::NAN,
        x,
        y,
        z,
        mission_type: mav_mission_type::MISSION,
        ..MissionItem::default()
    };
    let items = [
        mk(0, mav_cmd::NAV_TAKEOFF, 0, 0, 4.0),
        mk(1, mav_cmd::NAV_WAYPOINT, lat, lon, 4.0),
        mk(2, mav_cmd::NAV_RETURN_TO_LAUNCH, 0, 0, 0.0),
    ];
    // When the mission is uploaded through the protocol.
    let mut r = proto.on_message(
        0.0,
        gcs,
        &MissionMsg::Count {
            count: 3,
            mission_type: mav_mission_type::MISSION,
        },
    );
    while let Some(MissionReply::RequestInt { seq, .. }) = r.get(0).copied() {
        r = proto.on_message(0.0, gcs, &MissionMsg::Item(items[usize::from(seq)]));
    }
    assert_eq!(proto.store().count(), 3);

    let mut state = VehicleState::default();
    let mut nav_status = NavStatus::default();
    let mut reached = Vec::new();
    let mut texts = Vec::new();
    let mut armed_seen = false;
    let mut t = 0.0;
    let mut max_x: f64 = 0.0;
    while t < 200.0 {
        t += DT;
        let ci = CommanderInputs {
            state,
            state_valid: true,
            sim_link_alive: true,
            gcs_last_seen_s: Some(t),
            link_now_s: None,
            mission_count: proto.store().count(),
            nav: nav_status,
            battery_remaining: None,
            thrust_fraction: None,
        };
        let co = com.step(t, &ci);
        texts.extend(co.status.iter().map(|s| s.as_str().to_string()));
        let ni = NavInputs {
            armed: co.armed,
            landed: co.landed,
            state,
            home_m: co.home_m.unwrap_or(state.position_m),
            offboard: com.offboard_setpoint().copied(),
            request: co.nav_request,
            speed: co.speed_request,
        };
        let no = nav.step(t, &ni, proto.store_mut());
        nav_status = no.status;
        if let Some(s) = no.item_reached {
            reached.push(s);
        }
        let mut p = no.setpoint.position_m;
        let mut v = no.setpoint.velocity_m_s;
        if p[2] <= 0.0 {
            p[2] = 0.0;
            v[2] = v[2].max(0.0);
        }
        state.position_m = p;
        state.velocity_m_s = v;
        max_x = max_x.max(p[0]);
        // At 1 s: arm, then start the mission the MAVSDK way (DO_SET_MODE AUTO.MISSION).
        if (t - 1.0).abs() < DT / 2.0 {
            let arm = Command::long(
                mav_cmd::COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            );
            assert!(accepted(&com.handle_command(t, &arm)));
            let (b, m, s) = FlightMode::Mission.pymavlink_set_mode_params();
            let set = Command::long(
                mav_cmd::DO_SET_MODE,
                [f32::from(b), f32::from(m), f32::from(s), 0.0, 0.0, 0.0, 0.0],
            );
            assert!(accepted(&com.handle_command(t, &set)));
        }
        armed_seen |= co.armed;
        if armed_seen && !co.armed {
            break;
        }
    }
    // Then every item was reached in order, the vehicle flew out and came home, landed
    // and disarmed itself.
    assert_eq!(reached, vec![0, 1, 2]);
    assert!(max_x > 14.0, "{max_x}");
    assert!(!com.armed(), "still armed at {t}");
    assert!(state.position_m[0].hypot(state.position_m[1]) < 1.0);
    assert!(
        texts.iter().any(|s| s.contains("Landed: disarmed")),
        "{texts:?}"
    );
    assert_eq!(com.mode(), FlightMode::Mission);
}
