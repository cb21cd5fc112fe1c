//! # In-process plan flights: plant, sensors and the whole vehicle stepped together
//!
//! Input: a [`Scenario`] with a `[mission] plan` and [`RunOptions`]. Output: a
//! [`RunOutput`] (one [`TraceRow`] per control tick, metrics, parameters), like
//! [`crate::inprocess::run`] for profile scenarios — no sockets, no processes, so sweeps over
//! plans are fast.
//!
//! The vehicle is [`autopilot::vehicle::Vehicle`], the pure application core the autopilot
//! binary runs: commander, navigator, mission protocol and store, flight control. This
//! module plays both the simulator shell and the ground station, with typed messages
//! instead of MAVLink frames, in the order `mission fly` uses over the wire:
//! 1. before simulated time starts (vehicle clock 0): a GCS HEARTBEAT and the plan uploaded
//!    through the mission protocol (MISSION_COUNT → MISSION_ITEM_INT per request →
//!    MISSION_ACK), as `mission fly` uploads before starting the simulator; then the plan's
//!    geofence and rally points, if it has any (mission types FENCE and RALLY,
//!    [`crate::plan::Plan::fence_items`] / [`crate::plan::Plan::rally_items`]);
//! 2. every control tick t_k = k / rate: sensors sampled from the plant's truth →
//!    [`Vehicle::on_sensor_frame`] → rotor commands held over `substeps` physics steps
//!    (zero-order hold), [`Vehicle::poll_gcs`] drained (mission-item-reached noted), a GCS
//!    HEARTBEAT every 0.5 s of simulated time (so the GCS-loss failsafe stays quiet);
//! 3. at [`ARM_AT_S`] (the state estimate valid, as `mission fly` waits for 0.5 s of
//!    simulated time): COMPONENT_ARM_DISARM(1), then MISSION_START(0, 0);
//! 4. stop once the vehicle has flown, landed and disarmed (it disarms itself after
//!    `COM_DISARM_LAND`; landed after the last item and still armed 5 s later, the ground
//!    station disarms it), or at the scenario's `duration_s` (then
//!    [`RunOutput::stopped_at_s`] is None and the metrics windows still open are marked
//!    incomplete; [`PlanRun::completed`] says which).
//!
//! Trace: truth at t_k and what the vehicle computed at t_k (zeros for thrusts and NaN for
//! estimates while the motors are off); the setpoint column is the local target of the
//! vehicle's current mission item (held through items without a position, the start
//! position before the first), as in `mission fly`'s trace. Windows: `flight` = the whole
//! run, `airborne` = payload lifted (see [`crate::fly::airborne_window`]), then the
//! scenario's own `[[metrics.window]]` tables.
//! Deterministic: same scenario and options → bit-identical trace (the over-MAVLink flight
//! differs by when the wall-clock ground station's arm lands in simulated time).

use autopilot::commander::command::{mav_cmd, mav_result, Command};
use autopilot::gcs::messages::{GcsInbound, GcsOutbound, InboundFrame};
use autopilot::mission::{mav_mission_type, MissionItem, MissionMsg, PeerId};
use autopilot::vehicle::{Vehicle, VehicleConfig};
use hil_wire::GeoOrigin;
use sim_bridge::link::frame::sensor_frame;
use sim_bridge::plant::Plant;

use crate::inprocess::{RunError, RunOptions, RunOutput, RunSpec, DEFAULT_RATE_HZ};
use crate::metrics::{self, MetricOptions, RunLabel, Window};
use crate::plan::{self, PlanItem};
use crate::scenario::{Controller, Scenario};
use crate::trace::TraceRow;

/// Simulated time at which the ground station arms and starts the mission, s.
pub const ARM_AT_S: f64 = 0.5;

/// Longest the ground station waits for an EKF-flown vehicle to pass its pre-flight checks,
/// s (alignment, `EKF2_REQ_GPS_H`, convergence).
pub const ARM_WAIT_MAX_S: f64 = 60.0;

/// Landed after the last item and still armed this long: the ground station disarms, s.
pub const DISARM_AFTER_S: f64 = 5.0;

/// Height above the ground at which the vehicle counts as flying, m.
const FLOWN_M: f64 = 0.3;

/// The ground station's identity (QGroundControl's defaults).
const GCS: PeerId = PeerId {
    system: 255,
    component: 190,
    link: 0,
};

/// How a plan flight ended, besides its [`RunOutput`].
#[derive(Debug, Clone)]
pub struct PlanRun {
    /// Trace, metrics, parameters.
    pub output: RunOutput,
    /// Flown, landed and disarmed before the duration ran out.
    pub completed: bool,
    /// Mission items reached (MISSION_ITEM_REACHED), in order.
    pub items_reached: Vec<u16>,
    /// Status texts the vehicle sent (severity, text).
    pub texts: Vec<(u8, String)>,
}

/// A plan item as the mission protocol carries it (MISSION_ITEM_INT fields, mission type
/// MISSION; see [`typed_item`] for the others).
pub fn mission_item(seq: u16, it: &PlanItem) -> MissionItem {
    typed_item(seq, it, mav_mission_type::MISSION)
}

/// A plan item of `mission_type` as MISSION_ITEM_INT carries it.
pub fn typed_item(seq: u16, it: &PlanItem, mission_type: u8) -> MissionItem {
    let (x, y) = if plan::is_global_frame(it.frame) {
        (it.x_e7(), it.y_e7())
    } else {
        // Local frames carry metres ×1e4 in MISSION_ITEM_INT.
        (
            (it.x_lat_deg * 1e4).round() as i32,
            (it.y_lon_deg * 1e4).round() as i32,
        )
    };
    MissionItem {
        seq,
        frame: it.frame,
        command: it.command,
        current: u8::from(seq == 0 && mission_type == mav_mission_type::MISSION),
        autocontinue: u8::from(it.autocontinue),
        param1: it.param1,
        param2: it.param2,
        param3: it.param3,
        param4: it.param4,
        x,
        y,
        z: it.z_m,
        mission_type,
    }
}

/// The simulator shell and the ground station around a [`Vehicle`].
struct Shell {
    vehicle: Vehicle,
    reached: Vec<u16>,
    texts: Vec<(u8, String)>,
}

impl Shell {
    fn note(&mut self, m: &GcsOutbound) {
        match m {
            GcsOutbound::MissionItemReached { seq } => self.reached.push(*seq),
            GcsOutbound::StatusText(s) => self.texts.push((s.severity, s.as_str().to_string())),
            _ => {}
        }
    }

    /// One ground-station message; the replies.
    fn send(&mut self, msg: GcsInbound) -> Vec<GcsOutbound> {
        let t = self.vehicle.clock_s();
        let frame = InboundFrame {
            from: GCS,
            target: Some((1, 1)),
            msg,
        };
        let out: Vec<GcsOutbound> = self
            .vehicle
            .on_gcs_message(t, &frame)
            .map(|(_, m)| m)
            .collect();
        for m in &out {
            self.note(m);
        }
        out
    }

    /// A COMMAND_LONG; its ACK result.
    fn command(&mut self, command: u16, p: [f32; 7]) -> Option<u8> {
        self.send(GcsInbound::Command(Command::long(command, p)))
            .iter()
            .find_map(|m| match m {
                GcsOutbound::CommandAck { result, .. } => Some(*result),
                _ => None,
            })
    }

    fn poll(&mut self, t: f64) {
        let out: Vec<GcsOutbound> = self.vehicle.poll_gcs(t).map(|(_, m)| m).collect();
        for m in &out {
            self.note(m);
        }
    }

    /// MISSION_COUNT, then each requested item, until MISSION_ACK (the items' type).
    fn upload(&mut self, items: &[MissionItem], origin: &str) -> Result<(), RunError> {
        let mission_type = items
            .first()
            .map_or(mav_mission_type::MISSION, |i| i.mission_type);
        let refused = |reason: String| RunError::Plan {
            origin: origin.to_string(),
            reason,
        };
        let count = u16::try_from(items.len())
            .map_err(|_| refused(format!("{} items is too many", items.len())))?;
        let mut replies = self.send(GcsInbound::Mission(MissionMsg::Count {
            count,
            mission_type,
        }));
        // Each reply asks for one item or ends the upload: at most count + 1 rounds.
        for _ in 0..=items.len() {
            let mut next = None;
            for m in &replies {
                match m {
                    GcsOutbound::MissionRequestInt { seq, .. } => next = Some(*seq),
                    GcsOutbound::MissionAck { result, .. } if *result == 0 => return Ok(()),
                    GcsOutbound::MissionAck { result, .. } => {
                        return Err(refused(format!(
                            "the vehicle refused the upload of mission type {mission_type} \
                             (MAV_MISSION_RESULT {result})"
                        )))
                    }
                    _ => {}
                }
            }
            let seq = next.ok_or_else(|| refused("the upload stalled".into()))?;
            let item = items
                .get(usize::from(seq))
                .ok_or_else(|| refused(format!("the vehicle asked for item {seq}")))?;
            replies = self.send(GcsInbound::Mission(MissionMsg::Item(*item)));
        }
        Err(refused("the upload did not end".into()))
    }
}

/// Flies `scn`'s plan in-process (see the module header).
pub fn run(scn: &Scenario, opt: &RunOptions) -> Result<RunOutput, RunError> {
    run_plan(scn, opt).map(|r| r.output)
}

/// Flies `scn`'s plan in-process and says how it ended.
pub fn run_plan(scn: &Scenario, opt: &RunOptions) -> Result<PlanRun, RunError> {
    run_plan_observed(scn, opt, &mut |_| {})
}

/// [`run_plan`], calling `observer` with the plant's true state at the start of every tick
/// (before the vehicle's frame is made): for an observer that samples its own sensors from
/// the same flight, e.g. an estimator run open-loop on it.
pub fn run_plan_observed(
    scn: &Scenario,
    opt: &RunOptions,
    observer: &mut dyn FnMut(&sim_bridge::truth::Truth),
) -> Result<PlanRun, RunError> {
    let origin = scn.origin.clone();
    let sp = scn.plan.as_ref().ok_or_else(|| RunError::Plan {
        origin: origin.clone(),
        reason: "the scenario has no `[mission] plan`".into(),
    })?;
    let controller = opt.controller.unwrap_or(scn.meta.controller);
    let model = opt.model.unwrap_or(scn.meta.model);
    let rate_hz = opt.rate_hz.unwrap_or(DEFAULT_RATE_HZ);
    let duration_s = opt.duration_s.unwrap_or(scn.meta.duration_s);
    if !(duration_s.is_finite() && duration_s > 0.0) {
        return Err(RunError::Duration(duration_s));
    }
    let reg = crate::inprocess::registry_for(scn, controller, rate_hz)?;
    let crate::inprocess::RunPlant {
        config: cfg,
        sensing,
        substeps: n_sub,
    } = crate::inprocess::plant_config(scn, opt, rate_hz)?;
    let estimated = cfg.sensors.state.rate_hz <= 0.0;
    let noise = cfg.sensors.noise_enabled;
    let mut plant =
        Plant::new(&cfg, model.kind(), &scn.plant.initial).map_err(|e| RunError::Plant {
            origin: origin.clone(),
            reason: e.to_string(),
        })?;
    let mut sensors = cfg.sensor_suite();
    let params: Vec<(String, f64)> = reg
        .iter()
        .map(|(_, def, v)| (def.name.to_string(), v))
        .collect();
    let mut vcfg = VehicleConfig::default();
    vcfg.gcs.origin = crate::inprocess::home_origin(&cfg);
    let vehicle = Vehicle::new(reg, &vcfg).map_err(|e| RunError::Param {
        origin: origin.clone(),
        name: "(control configuration)".into(),
        reason: e.to_string(),
    })?;
    let mut shell = Shell {
        vehicle,
        reached: Vec::new(),
        texts: Vec::new(),
    };

    // 1. Before simulated time: the ground station appears and uploads the plan.
    shell.send(GcsInbound::Heartbeat {
        mav_type: 6,
        autopilot: 8,
    });
    let items: Vec<MissionItem> = sp
        .plan
        .items
        .iter()
        .enumerate()
        .map(|(i, it)| mission_item(u16::try_from(i).unwrap_or(u16::MAX), it))
        .collect();
    shell.upload(&items, &origin)?;
    for (kind, plan_items) in [
        (mav_mission_type::FENCE, sp.plan.fence_items()),
        (mav_mission_type::RALLY, sp.plan.rally_items()),
    ] {
        if plan_items.is_empty() {
            continue;
        }
        let typed: Vec<MissionItem> = plan_items
            .iter()
            .enumerate()
            .map(|(i, it)| typed_item(u16::try_from(i).unwrap_or(u16::MAX), it, kind))
            .collect();
        shell.upload(&typed, &origin)?;
    }

    let targets = crate::fly::mission_targets(&sp.plan, &GeoOrigin::default());
    let last_item = u16::try_from(items.len().saturating_sub(1)).unwrap_or(u16::MAX);
    let ticks = (duration_s * rate_hz - 1e-9).ceil().max(0.0) as u64;
    let mut trace = Vec::with_capacity(ticks as usize);
    let mut target = scn.plant.initial.position_m;
    let mut armed_sent = false;
    let mut next_arm_s = ARM_AT_S;
    let mut flown = false;
    let mut landed_since: Option<f64> = None;
    let mut disarm_sent = false;
    let mut completed = false;
    let mut stopped_at_s = None;
    let heartbeat_every = (0.5 * rate_hz).round().max(1.0) as u64;

    for k in 0..ticks {
        let truth = plant.truth();
        observer(truth);
        let t = truth.time_s;
        let readings = sensors.sample(truth);
        // The frame SITL would send: at full f64 precision with the exact state (`ideal`,
        // the figures of record), rounded as the wire rounds it when the EKF flies (so
        // `mission run` ≈ `mission fly`). The vehicle's clock is `t`.
        let raw = sensor_frame((t * 1e6).round() as u64, k == 0, &readings);
        let frame = if estimated {
            raw.quantised().unwrap_or(hil_wire::SensorFrame {
                time_usec: raw.time_usec,
                reset: raw.reset,
                ..hil_wire::SensorFrame::default()
            })
        } else {
            raw
        };
        let decision = shell.vehicle.on_sensor_frame(t, &frame);
        shell.poll(shell.vehicle.clock_s());
        if k % heartbeat_every == 0 {
            shell.send(GcsInbound::Heartbeat {
                mav_type: 6,
                autopilot: 8,
            });
        }

        // The setpoint column: the current item's target (held through items without one).
        if flown || decision.armed {
            let cur = shell.vehicle.mission().store().current();
            if let Some(Some(tg)) = targets.get(usize::from(cur)) {
                for i in 0..3 {
                    if tg[i].is_finite() {
                        target[i] = tg[i];
                    }
                }
            }
        }
        let out = shell.vehicle.last_output().copied();
        let nan2 = [f64::NAN; 2];
        let row = TraceRow {
            time_s: t,
            position_m: truth.vehicle.position_m,
            setpoint_m: target,
            swing_rad: truth.payload.swing_rad,
            swing_est_rad: out.map_or(nan2, |o| {
                [o.telemetry.swing.theta_l_rad, o.telemetry.swing.phi_l_rad]
            }),
            swing_rate_rad_s: truth.payload.swing_rate_rad_s,
            swing_rate_est_rad_s: out.map_or(nan2, |o| {
                [
                    o.telemetry.swing.theta_l_rate_rad_s,
                    o.telemetry.swing.phi_l_rate_rad_s,
                ]
            }),
            euler_rad: truth.vehicle.euler_rad,
            body_rate_rad_s: truth.vehicle.body_rate_rad_s,
            attitude_sp_rad: out.map_or([0.0; 3], |o| o.attitude_setpoint.euler_rad),
            total_disturbance_m_s2: out.map_or([f64::NAN; 3], |o| o.telemetry.total_disturbance),
            thrust_n: out.map_or(0.0, |o| o.thrust_n),
            torque_nm: out.map_or([0.0; 3], |o| o.torque_nm),
            rotor_thrust_n: out.map_or([0.0; 4], |o| o.rotor_thrust_n),
            tension_n: truth.cable.tension_n,
            taut: truth.cable.taut,
            saturated: out.is_some_and(|o| o.saturated),
            estimate: estimated.then(|| {
                crate::inprocess::estimate_row(
                    shell.vehicle.navigation(),
                    truth.vehicle.velocity_m_s,
                )
            }),
        };
        let z = truth.vehicle.position_m[2];
        trace.push(row);

        for _ in 0..n_sub {
            plant.step(&decision.rotor_command);
        }
        let after = plant.truth();
        if after.fault || plant.fault().is_some() || !crate::inprocess::truth_is_finite(after) {
            stopped_at_s = Some(after.time_s);
            break;
        }

        // The ground station: arm and start, then watch for the landing. With the EKF it
        // asks again every second until the pre-flight checks pass (as a pilot waiting for
        // "ready to arm"), up to ARM_WAIT_MAX_S.
        if !armed_sent && t >= next_arm_s {
            let arm = shell.command(
                mav_cmd::COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            );
            let retry =
                estimated && arm != Some(mav_result::ACCEPTED) && t < ARM_AT_S + ARM_WAIT_MAX_S;
            armed_sent = !retry;
            next_arm_s = t + 1.0;
            if retry {
                continue;
            }
            if arm != Some(mav_result::ACCEPTED) {
                return Err(RunError::Plan {
                    origin,
                    reason: format!(
                        "arming refused at t = {t:.2} s (result {arm:?}; {:?})",
                        shell.texts
                    ),
                });
            }
            let start = shell.command(mav_cmd::MISSION_START, [0.0; 7]);
            if start != Some(mav_result::ACCEPTED) {
                return Err(RunError::Plan {
                    origin,
                    reason: format!(
                        "MISSION_START refused (result {start:?}; {:?})",
                        shell.texts
                    ),
                });
            }
        }
        flown |= decision.armed && z > FLOWN_M;
        let on_ground = z < 0.05;
        if flown && on_ground {
            let since = *landed_since.get_or_insert(t);
            if !shell.vehicle.armed() && !decision.armed {
                completed = true;
                break;
            }
            if !disarm_sent && shell.reached.contains(&last_item) && t - since > DISARM_AFTER_S {
                disarm_sent = true;
                shell.command(mav_cmd::COMPONENT_ARM_DISARM, [0.0; 7]);
            }
        } else {
            landed_since = None;
        }
    }

    // Windows: the whole flight, the payload lifted, the scenario's own.
    let t_end = trace.last().map_or(0.0, |r| r.time_s);
    let mut windows = Vec::new();
    if t_end > 0.0 {
        windows.push(Window {
            name: "flight".into(),
            start_s: 0.0,
            end_s: t_end,
        });
    }
    let l = cfg.physical.cable_length_m;
    let lifted = |r: &TraceRow| {
        r.position_m[2] - l * r.swing_rad[0].cos() * r.swing_rad[1].cos()
            > crate::fly::PAYLOAD_LIFTED_M
    };
    if let (Some(a), Some(b)) = (
        trace.iter().position(lifted),
        trace.iter().rposition(lifted),
    ) {
        let end = trace.get(b + 1).map_or(trace[b].time_s, |r| r.time_s);
        if end > trace[a].time_s {
            windows.push(Window {
                name: "airborne".into(),
                start_s: trace[a].time_s,
                end_s: end,
            });
        }
    }
    windows.extend(scn.windows.iter().cloned());

    let spec = RunSpec {
        scenario: scn.meta.name.clone(),
        controller,
        model,
        rate_hz,
        substeps: n_sub,
        ticks: trace.len() as u64,
        noise,
        sensing,
    };
    let label = RunLabel {
        scenario: spec.scenario.clone(),
        controller: controller.name().to_string(),
        model: model.name().to_string(),
        rate_hz,
    };
    let mopt = MetricOptions {
        include_td: controller == Controller::Adrc,
        gravity_m_s2: cfg.physical.gravity_m_s2,
    };
    let mut metrics = metrics::compute(&trace, &windows, &label, &mopt);
    for w in metrics
        .windows
        .iter_mut()
        .filter(|w| w.end_s > t_end + 1e-9)
    {
        // The run stopped inside this window.
        w.mark_incomplete();
    }
    Ok(PlanRun {
        output: RunOutput {
            spec,
            trace,
            metrics,
            stopped_at_s,
            params,
        },
        completed,
        items_reached: shell.reached,
        texts: shell.texts,
    })
}
