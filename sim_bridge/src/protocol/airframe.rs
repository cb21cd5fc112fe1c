//! # The autopilot's airframe on our plant: motor order, rotor layout, the parameters to set
//!
//! PX4 and ArduPilot mix for an airframe they are configured for; our plant is then built
//! in that geometry ([`plant_rotor_params`]: the rotor layout of `crate::rotor`), so each of
//! the autopilot's motor outputs drives one physical rotor with its own thrust limit and
//! lag, and the autopilot's mixer is exactly right — no re-mixing, no approximation (masses,
//! inertia, arm length L and k_Q are the plant's; an `x` frame has the lever arm L/√2).
//!
//! Motor numbers and spins, identical in both autopilots for these frames (angles clockwise
//! from the nose, seen from above):
//!
//! | `--frame` | motor 1 | motor 2 | motor 3 | motor 4 | ArduPilot | PX4 |
//! |---|---|---|---|---|---|---|
//! | `x` (default) | 45° FR, CCW | −135° BL, CCW | −45° FL, CW | 135° BR, CW | FRAME_TYPE 1 (X) | 10016 `none_iris` (CA_ROTOR0..3) |
//! | `plus` | 90° right, CCW | −90° left, CCW | 0° front, CW | 180° back, CW | FRAME_TYPE 0 (PLUS) | CA_ROTOR0..3 as [`px4_parameters`] |
//! | `plus-rev` | 90° right, CW | −90° left, CW | 0° front, CCW | 180° back, CCW | FRAME_TYPE 6 (PLUSREV) | same, KM signs flipped |
//!
//! Sources: ArduPilot `libraries/AP_Motors/AP_MotorsMatrix.cpp` `setup_quad_matrix` (the
//! `MotorDef` tables of MOTOR_FRAME_TYPE_X / _PLUS / _PLUSREV; enum values in
//! `AP_Motors_Class.h`); PX4 `ROMFS/px4fmu_common/init.d-posix/airframes/10016_none_iris`
//! (CA_ROTOR0 front-right KM +0.05, rotor 1 back-left +, rotor 2 front-left −, rotor 3
//! back-right −; control allocator `module.yaml`: KM > 0 = CCW), the order of PX4's
//! legacy `quad_+` mixer for "+". `plus-rev` is the paper's own plant unchanged (front and
//! back CCW).
//!
//! Plant rotors per frame (`crate::rotor` numbering: clockwise from front / front-right):
//! `x` → layout x, rotor 1 CCW; `plus` → layout plus, rotor 1 (front) CW; `plus-rev` → the
//! paper's layout. [`MotorMap`] takes the autopilot's motor k to that plant rotor.
//!
//! **Thrust.** Our rotor model is linear: command c ∈ [0, 1] gives c·f_max. PX4's output
//! 0..1 (THR_MDL_FAC = 0, linear: PX4's default) and ArduPilot's PWM 1000–2000 µs
//! (MOT_PWM_MIN/MAX) map onto c directly; with ArduPilot's MOT_THST_EXPO = 0, MOT_SPIN_MIN =
//! MOT_SPIN_ARM = 0 and MOT_SPIN_MAX = 1 its thrust demand *is* c. The hover command is
//! (m_Q + m_l)·g / (4·f_max) ([`hover_command`]: 0.417 for the paper's plant) —
//! MPC_THR_HOVER / MOT_THST_HOVER.

use crate::params::PlantConfig;
use crate::rotor::{RotorLayout, RotorParams, SpinDirection};

/// The airframe the autopilot is configured for (`sim_bridge --frame`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Frame {
    /// Quad X: PX4's quad x (10016 none_iris), ArduCopter FRAME_TYPE 1.
    #[default]
    X,
    /// Quad +: ArduCopter FRAME_TYPE 0, PX4 with the "+" CA_ROTOR geometry.
    Plus,
    /// Quad + with reversed spins (the paper's plant): ArduCopter FRAME_TYPE 6 (PLUSREV).
    PlusRev,
}

impl Frame {
    /// The `--frame` name.
    pub fn name(self) -> &'static str {
        match self {
            Frame::X => "x",
            Frame::Plus => "plus",
            Frame::PlusRev => "plus-rev",
        }
    }

    /// ArduCopter's FRAME_TYPE for it (FRAME_CLASS 1 = quad).
    pub fn ardupilot_frame_type(self) -> u8 {
        match self {
            Frame::Plus => 0,
            Frame::X => 1,
            Frame::PlusRev => 6,
        }
    }
}

impl std::fmt::Display for Frame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One of the autopilot's motors: where it is and how it spins.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutopilotMotor {
    /// Angle clockwise from the nose seen from above, degrees (ArduPilot's convention).
    pub angle_deg: f64,
    /// Spin seen from above.
    pub spin: SpinDirection,
}

const fn motor(angle_deg: f64, spin: SpinDirection) -> AutopilotMotor {
    AutopilotMotor { angle_deg, spin }
}

/// Motors 1..4 of `frame` as both autopilots define them (module table).
pub fn autopilot_motors(frame: Frame) -> [AutopilotMotor; 4] {
    use SpinDirection::{Ccw, Cw};
    match frame {
        Frame::X => [
            motor(45.0, Ccw),
            motor(-135.0, Ccw),
            motor(-45.0, Cw),
            motor(135.0, Cw),
        ],
        Frame::Plus => [
            motor(90.0, Ccw),
            motor(-90.0, Ccw),
            motor(0.0, Cw),
            motor(180.0, Cw),
        ],
        Frame::PlusRev => [
            motor(90.0, Cw),
            motor(-90.0, Cw),
            motor(0.0, Ccw),
            motor(180.0, Ccw),
        ],
    }
}

/// The plant's rotors for `frame`: `base` (arm, f_max, k_Q, lag) in the frame's layout.
pub fn plant_rotor_params(frame: Frame, base: &RotorParams) -> RotorParams {
    let (layout, rotor1_spin) = match frame {
        Frame::X => (RotorLayout::X, SpinDirection::Ccw),
        Frame::Plus => (RotorLayout::Plus, SpinDirection::Cw),
        Frame::PlusRev => (RotorLayout::Plus, SpinDirection::Ccw),
    };
    RotorParams {
        layout,
        rotor1_spin,
        ..*base
    }
}

/// Autopilot motor k (0-based) → plant rotor index (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MotorMap {
    /// `rotor_of_motor[k]` = the plant rotor motor k+1 drives.
    pub rotor_of_motor: [usize; 4],
}

impl MotorMap {
    /// The map of `frame` (module docs).
    pub fn of(frame: Frame) -> Self {
        let rotor_of_motor = match frame {
            // FR → 1, BL → 3, FL → 4, BR → 2 (plant x: 1 FR, 2 BR, 3 BL, 4 FL).
            Frame::X => [0, 2, 3, 1],
            // right → 2, left → 4, front → 1, back → 3 (plant plus: 1 F, 2 R, 3 B, 4 L).
            Frame::Plus | Frame::PlusRev => [1, 3, 0, 2],
        };
        Self { rotor_of_motor }
    }

    /// The plant's rotor commands (0..1) from the autopilot's motor commands 1..4.
    pub fn plant_commands(&self, motor_commands: [f64; 4]) -> [f64; 4] {
        let mut out = [0.0; 4];
        for (k, c) in motor_commands.into_iter().enumerate() {
            out[self.rotor_of_motor[k]] = c;
        }
        out
    }

    /// The autopilot's motor commands from the plant's rotor commands (the inverse).
    pub fn motor_commands(&self, plant_commands: [f64; 4]) -> [f64; 4] {
        let mut out = [0.0; 4];
        for (k, o) in out.iter_mut().enumerate() {
            *o = plant_commands[self.rotor_of_motor[k]];
        }
        out
    }
}

/// The rotor command (0..1 of f_max) at which the four rotors carry vehicle and payload:
/// (m_Q + m_l)·g / (4·f_max).
pub fn hover_command(config: &PlantConfig) -> f64 {
    let p = &config.physical;
    (p.quad_mass_kg + p.payload_mass_kg) * p.gravity_m_s2 / (4.0 * config.rotor.thrust_max_n)
}

/// A parameter the user sets in the autopilot, with why.
#[derive(Debug, Clone, PartialEq)]
pub struct AutopilotParam {
    /// Parameter name.
    pub name: String,
    /// Value.
    pub value: f64,
    /// Why (shown as a comment).
    pub why: &'static str,
}

fn param(name: impl Into<String>, value: f64, why: &'static str) -> AutopilotParam {
    AutopilotParam {
        name: name.into(),
        value,
        why,
    }
}

/// Round to 4 decimals for printing (parameters are float32 anyway).
fn r4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// PX4 parameters that make its control allocation match the plant for `frame`
/// (`param set` in the `pxh>` shell; SITL keeps them in `parameters.bson`): the rotor
/// geometry (CA_ROTORn_PX/PY in body FRD metres, KM = ±k_Q, + for CCW), the hover thrust,
/// the linear thrust model and the GPS delay of the sensing profile.
pub fn px4_parameters(frame: Frame, config: &PlantConfig) -> Vec<AutopilotParam> {
    let rotors = plant_rotor_params(frame, &config.rotor);
    let positions = rotors.positions_m();
    let spins = rotors.spin_signs();
    let map = MotorMap::of(frame);
    let k_q = config.rotor.torque_coefficient_m;
    let mut v = vec![param("CA_ROTOR_COUNT", 4.0, "quadrotor")];
    for k in 0..4 {
        let r = map.rotor_of_motor[k];
        // Paper body (x fwd, y left) → FRD (x fwd, y right).
        v.push(param(
            format!("CA_ROTOR{k}_PX"),
            r4(positions[r][0]) + 0.0,
            "rotor position forward, m",
        ));
        v.push(param(
            format!("CA_ROTOR{k}_PY"),
            r4(-positions[r][1]) + 0.0,
            "rotor position right, m",
        ));
        v.push(param(
            format!("CA_ROTOR{k}_KM"),
            r4(spins[r] * k_q),
            "moment/thrust k_Q, + = CCW",
        ));
    }
    v.push(param(
        "MPC_THR_HOVER",
        r4(hover_command(config)),
        "(m_Q + m_l) g / (4 f_max)",
    ));
    v.push(param("THR_MDL_FAC", 0.0, "thrust linear in the command"));
    v.push(param(
        "EKF2_GPS_DELAY",
        (config.sensors.gps.latency_s * 1000.0).round(),
        "the sensing profile's GPS latency, ms",
    ));
    v
}

/// ArduCopter parameters for `frame` on this plant (a `--add-param-file` / `--defaults`
/// file): frame class and type, PWM range, a linear thrust curve from zero (so ArduPilot's
/// thrust demand is our rotor command) and the hover throttle.
pub fn ardupilot_parameters(frame: Frame, config: &PlantConfig) -> Vec<AutopilotParam> {
    vec![
        param("FRAME_CLASS", 1.0, "quad"),
        param(
            "FRAME_TYPE",
            f64::from(frame.ardupilot_frame_type()),
            "0 plus, 1 x, 6 plus-rev",
        ),
        param("MOT_PWM_MIN", 1000.0, "PWM 1000 us = rotor command 0"),
        param(
            "MOT_PWM_MAX",
            2000.0,
            "PWM 2000 us = rotor command 1 (f_max)",
        ),
        param(
            "MOT_THST_EXPO",
            0.0,
            "our rotor thrust is linear in the command",
        ),
        param("MOT_SPIN_ARM", 0.0, "no idle thrust: command 0 = no thrust"),
        param("MOT_SPIN_MIN", 0.0, "thrust demand 0 = command 0"),
        param("MOT_SPIN_MAX", 1.0, "thrust demand 1 = command 1"),
        param(
            "MOT_THST_HOVER",
            r4(hover_command(config)),
            "(m_Q + m_l) g / (4 f_max)",
        ),
    ]
}
