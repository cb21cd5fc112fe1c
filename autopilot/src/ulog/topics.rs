//! # The logged topics: their ULog formats and how one tick of the vehicle fills them
//!
//! Input: a [`LogSample`] (one control tick: the measured state, the control core's output,
//! the setpoint, the commander's status; paper frames inside, SI). Output: each topic's
//! payload in its format's field order, written through [`Payload`].
//!
//! Topic and field names are PX4's where PX4 has the topic (so Flight Review, PlotJuggler and
//! pyulog users find what they expect), in PX4's frames: positions and velocities NED
//! (x north, y east, z down, m, m/s), attitude as the quaternion rotating FRD body into NED
//! (Hamilton, w x y z), body rates and torques FRD (rad/s, N·m), thrust normalised (−1..1)
//! as `thrust_body` FRD. Every format starts with `uint64_t timestamp` (µs on the vehicle
//! clock = simulation time, monotonic per topic); arrays are flat (`float[3]`), no nested
//! types (PlotJuggler's limits). Conversions go through `hil_wire::frames` only.
//!
//! | topic | fields | rate |
//! |---|---|---|
//! | `vehicle_local_position` | x y z, vx vy vz (NED), heading, validity flags, reference lat/lon/alt | control |
//! | `vehicle_attitude` | q[4] (FRD→NED) | control |
//! | `vehicle_angular_velocity` | xyz[3] (FRD) | control |
//! | `vehicle_local_position_setpoint` | x y z, vx vy vz, acceleration[3], thrust[3] (NED), yaw | control |
//! | `vehicle_attitude_setpoint` | q_d[4], thrust_body[3] | control |
//! | `vehicle_rates_setpoint` | roll pitch yaw (FRD), thrust_body[3] | control |
//! | `actuator_motors` | control[12]: rotors 1–4 (front, right, back, left) 0..1, NaN unused | control |
//! | `vehicle_status` | arming_state, nav_state (PX4 values), armed_time, ids, pre-flight checks | 5 Hz |
//! | `payload_swing` | measured θ_l φ_l (+ fresh flag), CDKF θ_l φ_l and rates | control |
//! | `eso_disturbance` | total_disturbance[3] (NED, m/s²) | control |
//! | `controller_outer` | controller, u1 and Euler setpoint, thrust and torques produced, flags | control |
//! | `estimator_states` | states[25], n_states, covariances[24] (PX4's layout) | when an estimator runs |
//!
//! Swing angles keep the paper's eq. 2 convention (θ_l lateral, φ_l longitudinal; φ_l > 0
//! puts the payload behind the vehicle), as the `SW_*` telemetry does. The setpoint topics
//! are written only on ticks where the control core ran (motors on).

use super::encode::{type_size, Payload};
use crate::commander::FlightMode;
use crate::params::OuterController;
use crate::scheduler::ControlOutput;
use crate::types::{PositionSetpoint, SwingMeasurement, VehicleState};
use hil_wire::frames;
use hil_wire::GeoOrigin;

/// A topic: its name and its fields as `(type, name)`, `uint64_t timestamp` first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic {
    /// Topic (format) name.
    pub name: &'static str,
    /// Fields in payload order.
    pub fields: &'static [(&'static str, &'static str)],
}

impl Topic {
    /// Payload size of one sample, bytes (every field is a basic type).
    pub fn payload_size(&self) -> usize {
        self.fields
            .iter()
            .map(|(ty, _)| type_size(ty).unwrap_or(0))
            .sum()
    }
}

/// `vehicle_local_position` (PX4 `VehicleLocalPosition.msg` names).
pub const VEHICLE_LOCAL_POSITION: Topic = Topic {
    name: "vehicle_local_position",
    fields: &[
        ("uint64_t", "timestamp"),
        ("uint64_t", "timestamp_sample"),
        ("bool", "xy_valid"),
        ("bool", "z_valid"),
        ("bool", "v_xy_valid"),
        ("bool", "v_z_valid"),
        ("float", "x"),
        ("float", "y"),
        ("float", "z"),
        ("float", "vx"),
        ("float", "vy"),
        ("float", "vz"),
        ("float", "heading"),
        ("bool", "xy_global"),
        ("bool", "z_global"),
        ("double", "ref_lat"),
        ("double", "ref_lon"),
        ("float", "ref_alt"),
    ],
};

/// `vehicle_attitude`.
pub const VEHICLE_ATTITUDE: Topic = Topic {
    name: "vehicle_attitude",
    fields: &[
        ("uint64_t", "timestamp"),
        ("uint64_t", "timestamp_sample"),
        ("float[4]", "q"),
    ],
};

/// `vehicle_angular_velocity`.
pub const VEHICLE_ANGULAR_VELOCITY: Topic = Topic {
    name: "vehicle_angular_velocity",
    fields: &[
        ("uint64_t", "timestamp"),
        ("uint64_t", "timestamp_sample"),
        ("float[3]", "xyz"),
    ],
};

/// `vehicle_local_position_setpoint`.
pub const VEHICLE_LOCAL_POSITION_SETPOINT: Topic = Topic {
    name: "vehicle_local_position_setpoint",
    fields: &[
        ("uint64_t", "timestamp"),
        ("float", "x"),
        ("float", "y"),
        ("float", "z"),
        ("float", "vx"),
        ("float", "vy"),
        ("float", "vz"),
        ("float[3]", "acceleration"),
        ("float[3]", "thrust"),
        ("float", "yaw"),
    ],
};

/// `vehicle_attitude_setpoint`.
pub const VEHICLE_ATTITUDE_SETPOINT: Topic = Topic {
    name: "vehicle_attitude_setpoint",
    fields: &[
        ("uint64_t", "timestamp"),
        ("float", "yaw_sp_move_rate"),
        ("float[4]", "q_d"),
        ("float[3]", "thrust_body"),
        ("bool", "reset_integral"),
    ],
};

/// `vehicle_rates_setpoint`.
pub const VEHICLE_RATES_SETPOINT: Topic = Topic {
    name: "vehicle_rates_setpoint",
    fields: &[
        ("uint64_t", "timestamp"),
        ("float", "roll"),
        ("float", "pitch"),
        ("float", "yaw"),
        ("float[3]", "thrust_body"),
        ("bool", "reset_integral"),
    ],
};

/// `actuator_motors` (12 controls as PX4; ours use the first four).
pub const ACTUATOR_MOTORS: Topic = Topic {
    name: "actuator_motors",
    fields: &[
        ("uint64_t", "timestamp"),
        ("uint64_t", "timestamp_sample"),
        ("uint16_t", "reversible_flags"),
        ("float[12]", "control"),
    ],
};

/// `vehicle_status`.
pub const VEHICLE_STATUS: Topic = Topic {
    name: "vehicle_status",
    fields: &[
        ("uint64_t", "timestamp"),
        ("uint64_t", "armed_time"),
        ("uint8_t", "arming_state"),
        ("uint8_t", "nav_state"),
        ("uint8_t", "nav_state_user_intention"),
        ("uint8_t", "hil_state"),
        ("uint8_t", "vehicle_type"),
        ("uint8_t", "system_type"),
        ("uint8_t", "system_id"),
        ("uint8_t", "component_id"),
        ("bool", "pre_flight_checks_pass"),
    ],
};

/// `payload_swing` (ours).
pub const PAYLOAD_SWING: Topic = Topic {
    name: "payload_swing",
    fields: &[
        ("uint64_t", "timestamp"),
        ("float", "theta_l_meas"),
        ("float", "phi_l_meas"),
        ("bool", "meas_updated"),
        ("float", "theta_l_est"),
        ("float", "phi_l_est"),
        ("float", "theta_l_rate_est"),
        ("float", "phi_l_rate_est"),
    ],
};

/// `eso_disturbance` (ours).
pub const ESO_DISTURBANCE: Topic = Topic {
    name: "eso_disturbance",
    fields: &[("uint64_t", "timestamp"), ("float[3]", "total_disturbance")],
};

/// `controller_outer` (ours).
pub const CONTROLLER_OUTER: Topic = Topic {
    name: "controller_outer",
    fields: &[
        ("uint64_t", "timestamp"),
        ("uint8_t", "controller"),
        ("float", "thrust_sp"),
        ("float[3]", "euler_sp"),
        ("float", "thrust"),
        ("float[3]", "torque"),
        ("float", "dt"),
        ("bool", "dt_clamped"),
        ("bool", "tilt_limited"),
        ("bool", "saturated"),
        ("bool", "fault"),
        ("bool", "estimator_reset"),
    ],
};

/// `estimator_states` (PX4 `EstimatorStates.msg`): written once an estimator supplies
/// [`EstimatorStates`].
pub const ESTIMATOR_STATES: Topic = Topic {
    name: "estimator_states",
    fields: &[
        ("uint64_t", "timestamp"),
        ("uint64_t", "timestamp_sample"),
        ("float[25]", "states"),
        ("uint8_t", "n_states"),
        ("float[24]", "covariances"),
    ],
};

/// The topics subscribed at the start of every log, in `msg_id` order.
pub const ALWAYS: [Topic; 11] = [
    VEHICLE_LOCAL_POSITION,
    VEHICLE_ATTITUDE,
    VEHICLE_ANGULAR_VELOCITY,
    VEHICLE_LOCAL_POSITION_SETPOINT,
    VEHICLE_ATTITUDE_SETPOINT,
    VEHICLE_RATES_SETPOINT,
    ACTUATOR_MOTORS,
    VEHICLE_STATUS,
    PAYLOAD_SWING,
    ESO_DISTURBANCE,
    CONTROLLER_OUTER,
];

/// `msg_id`s of the [`ALWAYS`] topics.
pub mod id {
    /// `vehicle_local_position`.
    pub const LOCAL_POSITION: u16 = 0;
    /// `vehicle_attitude`.
    pub const ATTITUDE: u16 = 1;
    /// `vehicle_angular_velocity`.
    pub const ANGULAR_VELOCITY: u16 = 2;
    /// `vehicle_local_position_setpoint`.
    pub const LOCAL_POSITION_SETPOINT: u16 = 3;
    /// `vehicle_attitude_setpoint`.
    pub const ATTITUDE_SETPOINT: u16 = 4;
    /// `vehicle_rates_setpoint`.
    pub const RATES_SETPOINT: u16 = 5;
    /// `actuator_motors`.
    pub const ACTUATOR_MOTORS: u16 = 6;
    /// `vehicle_status`.
    pub const STATUS: u16 = 7;
    /// `payload_swing`.
    pub const PAYLOAD_SWING: u16 = 8;
    /// `eso_disturbance`.
    pub const ESO_DISTURBANCE: u16 = 9;
    /// `controller_outer`.
    pub const CONTROLLER_OUTER: u16 = 10;
    /// `estimator_states` (subscribed at its first sample).
    pub const ESTIMATOR_STATES: u16 = 11;
}

/// PX4 `vehicle_status.arming_state` values.
pub mod arming_state {
    /// Disarmed.
    pub const DISARMED: u8 = 1;
    /// Armed.
    pub const ARMED: u8 = 2;
}

/// PX4 `vehicle_status.nav_state` values of our modes.
pub mod nav_state {
    /// AUTO_MISSION.
    pub const AUTO_MISSION: u8 = 3;
    /// AUTO_LOITER (hold).
    pub const AUTO_LOITER: u8 = 4;
    /// AUTO_RTL.
    pub const AUTO_RTL: u8 = 5;
    /// OFFBOARD.
    pub const OFFBOARD: u8 = 14;
    /// AUTO_TAKEOFF.
    pub const AUTO_TAKEOFF: u8 = 17;
    /// AUTO_LAND.
    pub const AUTO_LAND: u8 = 18;
}

/// PX4's `nav_state` for a flight mode.
pub fn nav_state_of(mode: FlightMode) -> u8 {
    match mode {
        FlightMode::Hold => nav_state::AUTO_LOITER,
        FlightMode::Takeoff => nav_state::AUTO_TAKEOFF,
        FlightMode::Mission => nav_state::AUTO_MISSION,
        FlightMode::Return => nav_state::AUTO_RTL,
        FlightMode::Land => nav_state::AUTO_LAND,
        FlightMode::Offboard => nav_state::OFFBOARD,
    }
}

/// A state estimator's states and covariance diagonal, PX4's `estimator_states` layout
/// (unused entries NaN). The EKF fills it; nothing does yet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorStates {
    /// Time of the fused measurement, µs (vehicle clock).
    pub timestamp_sample_us: u64,
    /// States (PX4 order: quaternion, velocity NED, position NED, biases, …).
    pub states: [f64; 25],
    /// States in use.
    pub n_states: u8,
    /// Covariance diagonal.
    pub covariances: [f64; 24],
}

/// The commander's part of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StatusSample {
    /// Armed (commander armed, or an external source flying).
    pub armed: bool,
    /// PX4 `nav_state`.
    pub nav_state: u8,
    /// Pre-arm checks pass.
    pub prearm_ok: bool,
}

/// Everything one control tick gives the flight log (paper frames, SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LogSample {
    /// Vehicle clock of the tick, µs (the `timestamp` of every topic).
    pub timestamp_us: u64,
    /// The simulator frame's time, µs (`timestamp_sample`).
    pub sample_us: u64,
    /// Measured state (None before the first complete state).
    pub state: Option<VehicleState>,
    /// Latest swing measurement.
    pub swing_measured: Option<SwingMeasurement>,
    /// The control core's output (None while the motors are off).
    pub output: Option<ControlOutput>,
    /// The setpoint it tracked.
    pub setpoint: Option<PositionSetpoint>,
    /// Rotor commands sent, 0..1.
    pub rotor_command: [f64; 4],
    /// Commander status.
    pub status: StatusSample,
    /// State-estimator states, when an estimator runs.
    pub estimator: Option<EstimatorStates>,
}

impl LogSample {
    /// The sample of the vehicle's last frame (`frame_time_us`: the simulator frame's time).
    pub fn from_vehicle(v: &crate::vehicle::Vehicle, frame_time_us: u64) -> Self {
        let output = v.last_output().copied();
        let commander = v.commander();
        let external = v.external_active();
        Self {
            timestamp_us: crate::gcs::telemetry::boot_us(v.clock_s()),
            sample_us: frame_time_us,
            state: v.state().copied(),
            swing_measured: v.swing_measured().copied(),
            output,
            setpoint: v.setpoint().copied(),
            rotor_command: output.map_or([0.0; 4], |o| o.rotor_command),
            status: StatusSample {
                armed: commander.armed() || (external && v.armed()),
                nav_state: if external {
                    nav_state::OFFBOARD
                } else {
                    nav_state_of(commander.mode())
                },
                prearm_ok: v.prearm_ok(),
            },
            estimator: None,
        }
    }
}

fn nan3() -> [f64; 3] {
    [f64::NAN; 3]
}

/// `vehicle_local_position`.
pub fn write_local_position(p: &mut Payload<'_>, s: &LogSample, origin: &GeoOrigin) {
    let (pos, vel, heading, valid) = match &s.state {
        Some(st) => (
            frames::ned_from_paper(st.position_m),
            frames::ned_from_paper(st.velocity_m_s),
            frames::ned_euler_from_paper(st.euler_rad)[2],
            true,
        ),
        None => (nan3(), nan3(), f64::NAN, false),
    };
    p.u64(s.timestamp_us).u64(s.sample_us);
    p.bool(valid).bool(valid).bool(valid).bool(valid);
    p.f32s(&pos).f32s(&vel).f32(heading);
    p.bool(true).bool(true);
    p.f64(origin.lat_deg)
        .f64(origin.lon_deg)
        .f32(origin.alt_amsl_m);
}

/// `vehicle_attitude`.
pub fn write_attitude(p: &mut Payload<'_>, s: &LogSample) {
    let q = s.state.map_or([f64::NAN; 4], |st| {
        frames::ned_quaternion_from_paper_euler(st.euler_rad)
    });
    p.u64(s.timestamp_us).u64(s.sample_us).f32s(&q);
}

/// `vehicle_angular_velocity`.
pub fn write_angular_velocity(p: &mut Payload<'_>, s: &LogSample) {
    let w = s
        .state
        .map_or(nan3(), |st| frames::frd_from_paper_body(st.body_rate_rad_s));
    p.u64(s.timestamp_us).u64(s.sample_us).f32s(&w);
}

/// The collective thrust `u1` along the body z axis of the attitude `euler`, normalised by
/// `max_collective_n`, as an NED vector.
fn thrust_ned(euler: [f64; 3], u1: f64, max_collective_n: f64) -> [f64; 3] {
    let r = frames::paper_rotation(euler);
    let t = u1 / max_collective_n;
    frames::ned_from_paper(frames::mat_vec(r, [0.0, 0.0, t]))
}

/// `vehicle_local_position_setpoint` (needs the output and the setpoint).
pub fn write_local_position_setpoint(
    p: &mut Payload<'_>,
    s: &LogSample,
    sp: &PositionSetpoint,
    o: &ControlOutput,
    max_collective_n: f64,
) {
    let a = &o.attitude_setpoint;
    p.u64(s.timestamp_us)
        .f32s(&frames::ned_from_paper(sp.position_m))
        .f32s(&frames::ned_from_paper(sp.velocity_m_s))
        .f32s(&frames::ned_from_paper(sp.acceleration_m_s2))
        .f32s(&thrust_ned(a.euler_rad, a.thrust_n, max_collective_n))
        .f32(frames::ned_euler_from_paper([0.0, 0.0, sp.yaw_rad])[2]);
}

/// `thrust_body` of a multicopter: (0, 0, −u1 / u1_max), FRD.
fn thrust_body(u1: f64, max_collective_n: f64) -> [f64; 3] {
    [0.0, 0.0, -u1 / max_collective_n]
}

/// `vehicle_attitude_setpoint`.
pub fn write_attitude_setpoint(
    p: &mut Payload<'_>,
    s: &LogSample,
    o: &ControlOutput,
    max_collective_n: f64,
) {
    let a = &o.attitude_setpoint;
    p.u64(s.timestamp_us)
        .f32(0.0)
        .f32s(&frames::ned_quaternion_from_paper_euler(a.euler_rad))
        .f32s(&thrust_body(a.thrust_n, max_collective_n))
        .bool(o.telemetry.reset);
}

/// `vehicle_rates_setpoint`.
pub fn write_rates_setpoint(
    p: &mut Payload<'_>,
    s: &LogSample,
    o: &ControlOutput,
    max_collective_n: f64,
) {
    let w = frames::frd_from_paper_body(o.rate_setpoint_rad_s);
    p.u64(s.timestamp_us)
        .f32s(&w)
        .f32s(&thrust_body(o.attitude_setpoint.thrust_n, max_collective_n))
        .bool(o.telemetry.reset);
}

/// `actuator_motors`.
pub fn write_actuator_motors(p: &mut Payload<'_>, s: &LogSample) {
    p.u64(s.timestamp_us).u64(s.sample_us).u16(0);
    p.f32s(&s.rotor_command);
    p.f32s(&[f64::NAN; 8]);
}

/// `vehicle_status`; `armed_time_us` is the log's arming time, `ids` our MAVLink system and
/// component ids.
pub fn write_status(p: &mut Payload<'_>, s: &LogSample, armed_time_us: u64, ids: (u8, u8)) {
    let st = &s.status;
    p.u64(s.timestamp_us)
        .u64(if st.armed { armed_time_us } else { 0 });
    p.u8(if st.armed {
        arming_state::ARMED
    } else {
        arming_state::DISARMED
    });
    p.u8(st.nav_state).u8(st.nav_state);
    // hil_state ON; vehicle_type ROTARY_WING; system_type MAV_TYPE_QUADROTOR.
    p.u8(1).u8(1).u8(2);
    p.u8(ids.0).u8(ids.1).bool(st.prearm_ok);
}

/// `payload_swing`.
pub fn write_payload_swing(p: &mut Payload<'_>, s: &LogSample) {
    let m = s
        .swing_measured
        .map_or([f64::NAN; 2], |m| [m.theta_l_rad, m.phi_l_rad]);
    p.u64(s.timestamp_us).f32s(&m);
    match &s.output {
        Some(o) => {
            let e = o.telemetry.swing;
            p.bool(o.telemetry.swing_updated).f32s(&[
                e.theta_l_rad,
                e.phi_l_rad,
                e.theta_l_rate_rad_s,
                e.phi_l_rate_rad_s,
            ]);
        }
        None => {
            p.bool(false).f32s(&[f64::NAN; 4]);
        }
    }
}

/// `eso_disturbance`.
pub fn write_eso_disturbance(p: &mut Payload<'_>, s: &LogSample) {
    let td = s.output.map_or(nan3(), |o| {
        frames::ned_from_paper(o.telemetry.total_disturbance)
    });
    p.u64(s.timestamp_us).f32s(&td);
}

/// `controller_outer` (needs the output).
pub fn write_controller_outer(p: &mut Payload<'_>, s: &LogSample, o: &ControlOutput) {
    let t = &o.telemetry;
    p.u64(s.timestamp_us).u8(match t.controller {
        OuterController::Adrc => 0,
        OuterController::Pbc => 1,
        OuterController::Swing => 2,
    });
    p.f32(o.attitude_setpoint.thrust_n)
        .f32s(&frames::ned_euler_from_paper(o.attitude_setpoint.euler_rad))
        .f32(o.thrust_n)
        .f32s(&frames::frd_from_paper_body(o.torque_nm))
        .f32(t.dt_s);
    p.bool(t.dt_clamped)
        .bool(t.tilt_limited)
        .bool(o.saturated)
        .bool(t.fault)
        .bool(t.reset);
}

/// `estimator_states`.
pub fn write_estimator_states(p: &mut Payload<'_>, s: &LogSample, e: &EstimatorStates) {
    p.u64(s.timestamp_us).u64(e.timestamp_sample_us);
    p.f32s(&e.states).u8(e.n_states).f32s(&e.covariances);
}
