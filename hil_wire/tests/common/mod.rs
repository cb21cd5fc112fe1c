//! Shared by the wire crate's tests: the golden frames of `tools/golden/make_golden_frames.py`
//! (pymavlink 2.4.50, MAVLink 2, common dialect; regenerate with
//! `.venv/bin/python tools/golden/make_golden_frames.py`), the typed frames behind them, and
//! helpers.

#![allow(dead_code)]

use hil_wire::{Baro, CommandLocation, Mag, SimCommand};
use hil_wire::{Gps, Imu, Odometry, OdometrySource, PoseCovariance, SensorFrame, Swing};

// ---- golden frames (tools/golden/make_golden_frames.py) ----
pub const GOLDEN_ODOMETRY: &str = "fde600000a01334b0100804f1200000000000000c03f00001040000040c00000803f0000000000000000000000000000003f000040bf0000003e0000803e000000bf0000403f0000c07f00000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000c07f00000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000101a92c";
pub const GOLDEN_DEBUG_VECT_SWING: &str =
    "fd1900000b0133fa0000804f1200000000000000803d000040be000000005357494e47f99e";
pub const GOLDEN_HIL_SENSOR: &str = "fd3d00000c01336b0000804f1200000000000000003f0000803e00001cc10000003e0000803d000000bd000000000000000000000000000000000000000000000000000000003f7020";
/// BATTERY_STATUS from 1/51, seq 255: 15.832 V, 14.25 A, 1234 mAh, 648 hJ, 73 %.
pub const GOLDEN_BATTERY_STATUS_4S: &str = "fd240000ff0133930000d204000088020000ff7fd83dffffffffffffffffffffffffffffffffffff910500010149a031";
/// BATTERY_STATUS from 1/51, seq 7: 70 V over two slots, everything else unknown.
pub const GOLDEN_BATTERY_STATUS_70V: &str = "fd240000070133930000ffffffffffffffffff7ffeff7211ffffffffffffffffffffffffffffffffffff000101ff878d";
pub const GOLDEN_HIL_SENSOR_FRAME0_RESET: &str = "fd4000000001336b00000000000000000000000000000000000000001dc1000000000000000000000000000000000000000000000000000000000000000000000000000000003f000080bfb8";
pub const GOLDEN_ODOMETRY_MOCAP: &str = "fde800001401334b0100e03f1200000000000000c03f00001040000040c00000803f0000000000000000000000000000c07f0000c07f0000c07f0000c07f0000c07f0000c07f0000803600000000000000000000000000000000000000000000803600000000000000000000000000000000000080360000000000000000000000000000803700000000000000000000803700000000000080370000c07f0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000010100064d00";
pub const GOLDEN_HIL_GPS: &str = "fd270000150133710000e0c81000000000004c52401c44f417053a7307003200500087007d003200e7ff8408030a00b80b1425";
pub const GOLDEN_HIL_SENSOR_FULL: &str = "fd3e00001601336b0000804f1200000000000000003f0000803e00001cc10000003e0000803d000000bd0000803e0000803d0000003f00806d44000000000020074400003c41ff1b581e";
pub const GOLDEN_HIL_ACTUATOR_CONTROLS: &str = "fd5100000701015d0000804f12000000000001000000000000000000003f0000203f0000c03e0000403f000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000a039dd";
pub const GOLDEN_HEARTBEAT: &str = "fd09000008010100000000000000020c2103039ff2";
pub const GOLDEN_COMMAND_LONG_KICK: &str =
    "fd2000000901014c00000000803e000000bf000000000000000000000000000000000000000022790133f3d4";
pub const GOLDEN_COMMAND_INT: &str =
    "fd2100000a01014b0000cdcccc3d0000000000000000000000007b00000038feffff0000f04022790133066ba7";
pub const GOLDEN_COMMAND_ACK: &str = "fd0a00000301334d0000227904000000000001013dea";

// PX4's simulator interface and the payload telemetry (issue 14; px4_frames(),
// telemetry_frames() of the script).
pub const GOLDEN_HIL_STATE_QUATERNION: &str = "fd4000001e0133730000804f1200000000000000803f0000000000000000000000000000803e000000bf0000403f4c52401c44f417053a7307007d003200e7ff96009600f401fa0018fc6ddb";
pub const GOLDEN_PX4_HEARTBEAT: &str = "fd09000005020100000000000000000c800003e385";
pub const GOLDEN_PX4_HIL_ACTUATOR_CONTROLS_V1: &str = "fe510602015d804f12000000000001000000000000000000003f0000203f0000c03e0000403f000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000811cee";
pub const GOLDEN_PX4_SET_MESSAGE_INTERVAL: &str =
    "fd1e00000702014c00000000e64200409c450000000000000000000000000000000000000000ff0177c7";
pub const GOLDEN_TELEMETRY_HEARTBEAT: &str = "fd0900000033330000000000000000080004032569";
pub const GOLDEN_TELEMETRY_SWING: &str =
    "fd190000013333fa0000804f1200000000000000803d000040be000000005357494e47f305";
pub const GOLDEN_TELEMETRY_TENSION: &str = "fd0f0000023333fb0000b00400000000064154454e53494f4e79d5";

pub fn hex(s: &str) -> Vec<u8> {
    assert!(s.len() % 2 == 0);
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}

/// The `ideal` datagram of frame 300: ODOMETRY + DEBUG_VECT "SWING" + HIL_SENSOR (IMU).
pub fn golden_ideal_datagram() -> Vec<u8> {
    [
        hex(GOLDEN_ODOMETRY),
        hex(GOLDEN_DEBUG_VECT_SWING),
        hex(GOLDEN_HIL_SENSOR),
    ]
    .concat()
}

/// The sensing datagram of frame 300: mocap ODOMETRY + HIL_GPS + full HIL_SENSOR.
pub fn golden_sensing_datagram() -> Vec<u8> {
    [
        hex(GOLDEN_ODOMETRY_MOCAP),
        hex(GOLDEN_HIL_GPS),
        hex(GOLDEN_HIL_SENSOR_FULL),
    ]
    .concat()
}

pub const FRAME_300_USEC: u64 = 1_200_000;

/// The COMMAND_INT of the golden frames (31010, frame 6, param1 0.1, x 123, y −456, z 7.5).
pub fn command_int() -> SimCommand {
    SimCommand {
        command: 31010,
        params: [0.1, 0.0, 0.0, 0.0],
        location: CommandLocation::Int {
            x: 123,
            y: -456,
            frame: 6,
        },
        param7: 7.5,
        target_system: 1,
        target_component: 51,
    }
}

pub fn imu_300() -> Imu {
    Imu {
        specific_force_m_s2: [0.5, -0.25, 9.75],
        gyro_rad_s: [0.125, -0.0625, 0.03125],
    }
}

/// The typed frame behind the `ideal` golden datagram (see the script's docstring).
pub fn ideal_frame_300() -> SensorFrame {
    SensorFrame {
        time_usec: FRAME_300_USEC,
        reset: false,
        imu: Some(imu_300()),
        odometry: Some(Odometry::exact(
            FRAME_300_USEC,
            [1.5, -2.25, 3.0],
            [0.5, 0.75, -0.125],
            [0.0, 0.0, 0.0],
            [0.25, 0.5, -0.75],
        )),
        swing: Some(Swing {
            theta_l_rad: 0.0625,
            phi_l_rad: -0.1875,
        }),
        ..Default::default()
    }
}

pub fn mocap_300() -> Odometry {
    Odometry::mocap(
        FRAME_300_USEC - 4000,
        [1.5, -2.25, 3.0],
        [0.0, 0.0, 0.0],
        PoseCovariance {
            position_m2: [2f64.powi(-18); 3],
            attitude_rad2: [2f64.powi(-16); 3],
        },
    )
}

pub fn gps_300() -> Gps {
    Gps {
        time_usec: FRAME_300_USEC - 100_000,
        fix_type: hil_wire::constants::GPS_FIX_TYPE_3D_FIX,
        lat_deg: 47.397742,
        lon_deg: 8.545594,
        alt_amsl_m: 488.25,
        eph_m: Some(0.5),
        epv_m: Some(0.8),
        velocity_m_s: [1.25, -0.5, 0.25],
        satellites_visible: Some(10),
        id: 0,
        yaw_rad: Some((-30f64).to_radians()),
    }
}

/// The typed frame behind the sensing golden datagram (see the script's docstring).
pub fn sensing_frame_300() -> SensorFrame {
    SensorFrame {
        battery: None,
        time_usec: FRAME_300_USEC,
        reset: false,
        imu: Some(imu_300()),
        mag: Some(Mag {
            field_gauss: [0.25, -0.0625, -0.5],
        }),
        baro: Some(Baro {
            pressure_pa: 95_000.0,
            pressure_altitude_m: 540.5,
            temperature_degc: 11.75,
        }),
        gps: Some(gps_300()),
        odometry: Some(mocap_300()),
        swing: None,
    }
}

/// Check the source field: only what the constructor says.
pub fn is_mocap(o: &Odometry) -> bool {
    o.source == OdometrySource::Mocap
}

/// Deterministic pseudo-random numbers (SplitMix64), so failures reproduce.
pub struct SplitMix(pub u64);
impl SplitMix {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }

    pub fn vec3(&mut self, r: f64) -> [f64; 3] {
        [
            self.uniform(-r, r),
            self.uniform(-r, r),
            self.uniform(-r, r),
        ]
    }

    pub fn coin(&mut self) -> bool {
        self.next() & 1 == 1
    }
}
