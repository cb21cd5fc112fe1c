//! # Sensors: true state → measurements, each on its own rate with its own seeded noise
//!
//! Input: the true plant state [`Truth`] at each sampling call (paper frames: inertial x fwd /
//! north, y left / west, z up; body x fwd, y left, z up; SI units). Output:
//! [`SensorReadings`], one `Option` per sensor group, `Some` only when that sensor publishes
//! at `truth.time_s`:
//!
//! | field | sensor | module | unit / frame |
//! |---|---|---|---|
//! | `state` | exact vehicle state (the paper's assumption, `ideal`) | [`state`] | m, m/s, rad, rad/s |
//! | `imu` | specific force and angular rate | [`imu`] | m/s², rad/s, body |
//! | `mag` | magnetic field | [`mag`] | gauss, body |
//! | `baro` | static pressure, pressure altitude, temperature | [`baro`] | Pa, m MSL, °C |
//! | `gps` | position (local + geodetic), velocity, fix, accuracies | [`gps`] | m, °, m/s |
//! | `mocap` | pose (position, attitude) with its sample instant | [`mocap`] | m, rad |
//! | `swing` | payload swing angles | [`swing`] | rad |
//!
//! These map 1:1 onto the wire's `SensorFrame` (HIL_SENSOR imu/mag/baro, HIL_GPS, ODOMETRY
//! for `state` or `mocap`, DEBUG_VECT swing); conversions to NED/FRD happen in the wire
//! crate, never here. Which sensors exist, and how good they are, is a named
//! [`profile::SensingProfile`] overlaid by the plant configuration's `[sensors]` keys.
//!
//! ## Rates and time
//! Every sensor has its own rate on the simulation clock ([`schedule`]): sample instants
//! t_k = k / rate, taken at the first call at or after t_k (rate 0 = the sensor is off). The
//! suite is meant to be called once per physics step or once per control tick (the closed
//! loops call it every tick, 250 Hz); a sensor can publish at most once per call, so its
//! rate must not exceed the calling rate. Sensors with latency (GPS, motion capture) read
//! the state of t − latency from a delay buffer of the states the calls passed in
//! ([`history`]) and say which instant they describe (`sample_time_s`).
//!
//! ## Noise
//! Each sensor draws from its own [`NoiseStream`](crate::noise::NoiseStream) (ids
//! `noise::STREAM_*`; the IMU's white noise, bias walks and turn-on biases on three), so a
//! sensor's samples depend only on the seed and on its own settings: adding a GPS or
//! changing its settings never changes an IMU sample. A sensor is noisy when the global
//! `noise_enabled` **and** its own `noise_enabled` are true; otherwise it returns the exact
//! (delayed, for GPS and mocap) truth. The legacy global switch keeps its meaning in the
//! `ideal` profile (see [`profile`]).

pub mod attitude;
pub mod baro;
pub mod battery;
pub mod geodetic;
pub mod gps;
pub mod history;
pub mod imu;
pub mod mag;
pub mod mocap;
pub mod profile;
mod schedule;
pub mod state;
pub mod swing;

use serde::{Deserialize, Serialize};

use crate::disturbance::GpsDropout;
use crate::truth::Truth;

pub use attitude::inertial_to_body;
pub use baro::{BaroParams, BaroSample};
pub use battery::{BatterySample, BatterySensorParams};
pub use geodetic::HomeParams;
pub use gps::{GpsFixType, GpsParams, GpsSample};
pub use imu::{ImuBias, ImuParams, ImuSample};
pub use mag::{MagParams, MagSample};
pub use mocap::{MocapParams, MocapSample};
pub use profile::SensingProfile;
pub use state::{StateSample, StateSensorParams};
pub use swing::{SwingSample, SwingSensorParams};

/// Standard gravity used by [`SensorSuite::new`], m/s² (paper Table 1 value).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.81;

/// All sensor settings (`[sensors]` and its sub-tables). Unknown keys are rejected; missing
/// keys take the defaults, which are the `ideal` profile (exact state 250 Hz, legacy IMU
/// 250 Hz, swing 100 Hz; magnetometer, barometer, GPS and motion capture off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorParams {
    /// Global noise switch: false makes every sensor return the exact truth. Default true.
    pub noise_enabled: bool,
    /// The geodetic position of the local origin (GPS, barometer).
    pub home: HomeParams,
    /// The exact vehicle state sensor.
    pub state: StateSensorParams,
    /// The inertial measurement unit.
    pub imu: ImuParams,
    /// The magnetometer.
    pub mag: MagParams,
    /// The barometer.
    pub baro: BaroParams,
    /// The GPS receiver.
    pub gps: GpsParams,
    /// The motion-capture system.
    pub mocap: MocapParams,
    /// The payload swing-angle sensor.
    pub swing: SwingSensorParams,
    /// The power module (battery voltage and current, BATTERY_STATUS).
    pub battery: BatterySensorParams,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            noise_enabled: true,
            home: HomeParams::default(),
            state: StateSensorParams::default(),
            imu: ImuParams::default(),
            mag: MagParams::default(),
            baro: BaroParams::default(),
            gps: GpsParams::default(),
            mocap: MocapParams::default(),
            swing: SwingSensorParams::default(),
            battery: BatterySensorParams::default(),
        }
    }
}

/// What the sensors produced at one call; `None` = that sensor did not publish.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorReadings {
    /// Exact vehicle state (ODOMETRY in `ideal`).
    pub state: Option<StateSample>,
    /// IMU sample (HIL_SENSOR accel + gyro).
    pub imu: Option<ImuSample>,
    /// Magnetometer sample (HIL_SENSOR mag).
    pub mag: Option<MagSample>,
    /// Barometer sample (HIL_SENSOR abs_pressure, pressure_alt, temperature).
    pub baro: Option<BaroSample>,
    /// GPS reading (HIL_GPS).
    pub gps: Option<GpsSample>,
    /// Motion-capture pose (ODOMETRY in `mocap`).
    pub mocap: Option<MocapSample>,
    /// Swing-angle sample (DEBUG_VECT "SWING").
    pub swing: Option<SwingSample>,
    /// Power-module reading (BATTERY_STATUS).
    pub battery: Option<BatterySample>,
}

/// The sensors' current error states (truth, never sent to the autopilot): for estimator
/// tests (bias convergence, consistency) and logs. Zero for sensors whose noise is off.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorErrors {
    /// IMU biases (turn-on + walk), body frame.
    pub imu_bias: ImuBias,
    /// GPS position error of the last reading, paper frame, m.
    pub gps_position_m: [f64; 3],
    /// Barometer offset + drift of the last sample, Pa.
    pub baro_pa: f64,
}

/// The sensor set of one run: schedules, noise streams, error states and the delay buffer.
#[derive(Debug, Clone)]
pub struct SensorSuite {
    params: SensorParams,
    history: history::TruthHistory,
    state: state::StateSensor,
    imu: imu::Imu,
    mag: mag::Magnetometer,
    baro: baro::Barometer,
    gps: gps::Gps,
    mocap: mocap::Mocap,
    swing: swing::SwingSensor,
    battery: battery::BatterySensor,
}

impl SensorSuite {
    /// Sensors for a run seeded with `seed`, with g = [`STANDARD_GRAVITY_M_S2`] for the IMU.
    /// Use [`SensorSuite::with_gravity`] (or `PlantConfig::sensor_suite`) when the plant's g
    /// differs.
    pub fn new(p: &SensorParams, seed: u64) -> Self {
        Self::with_gravity(p, seed, STANDARD_GRAVITY_M_S2)
    }

    /// Sensors whose IMU uses gravity `gravity_m_s2` (m/s², the plant's g); no GPS dropouts.
    pub fn with_gravity(p: &SensorParams, seed: u64, gravity_m_s2: f64) -> Self {
        Self::with_dropouts(p, seed, gravity_m_s2, &[])
    }

    /// Sensors with the GPS dropout schedule `dropouts` (`[[disturbance.gps_dropouts]]`).
    pub fn with_dropouts(
        p: &SensorParams,
        seed: u64,
        gravity_m_s2: f64,
        dropouts: &[GpsDropout],
    ) -> Self {
        let global = p.noise_enabled;
        let gps = gps::Gps::new(&p.gps, &p.home, dropouts, global, seed);
        let mocap = mocap::Mocap::new(&p.mocap, global, seed);
        let keep = gps.latency_needed_s().max(mocap.latency_needed_s());
        Self {
            params: *p,
            history: history::TruthHistory::new(keep),
            state: state::StateSensor::new(&p.state, global, seed),
            imu: imu::Imu::new(&p.imu, global, seed, gravity_m_s2),
            mag: mag::Magnetometer::new(&p.mag, global, seed),
            baro: baro::Barometer::new(&p.baro, p.home.altitude_msl_m, global, seed),
            gps,
            mocap,
            swing: swing::SwingSensor::new(&p.swing, global, seed),
            battery: battery::BatterySensor::new(&p.battery),
        }
    }

    /// The settings in use.
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// Restarts every schedule (the next call samples every sensor whose instant it is).
    /// The noise streams, error states and the delay buffer continue.
    pub fn reset_schedules(&mut self) {
        self.state.reset_schedule();
        self.imu.reset_schedule();
        self.mag.reset_schedule();
        self.baro.reset_schedule();
        self.gps.reset_schedule();
        self.mocap.reset_schedule();
        self.swing.reset_schedule();
        self.battery.reset_schedule();
    }

    /// The sensors' current error states (truth).
    pub fn errors(&self) -> SensorErrors {
        SensorErrors {
            imu_bias: self.imu.bias(),
            gps_position_m: self.gps.error_m(),
            baro_pa: self.baro.error_pa(),
        }
    }

    /// Measures `truth`; each field is `Some` only when that sensor publishes at
    /// `truth.time_s`. Call with non-decreasing time (a jump back starts a new run).
    pub fn sample(&mut self, truth: &Truth) -> SensorReadings {
        self.history.record(truth);
        SensorReadings {
            state: self.state.sample(truth),
            imu: self.imu.sample(truth),
            mag: self.mag.sample(truth),
            baro: self.baro.sample(truth),
            gps: self.gps.sample(truth, &self.history),
            mocap: self.mocap.sample(truth, &self.history),
            swing: self.swing.sample(truth),
            battery: self.battery.sample(truth),
        }
    }
}
