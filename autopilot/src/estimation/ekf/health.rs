//! # Health: innovation statistics, control-mode and fault flags, ESTIMATOR_STATUS
//!
//! What the filter reports about itself, in the shape of PX4 EKF2's `estimator_status`:
//! - per aiding source ([`SourceStats`]): samples fused, rejected by the innovation gate,
//!   rejected as non-finite, failing the receiver-quality checks, late or stale, the last
//!   innovation, its variance and the **test ratio** innov² / (gate²·S) (> 1 ⇒ rejected);
//! - [`ControlFlags`] (EKF2 `control_status`): which alignments are done and which sources
//!   are being fused, dead-reckoning, constant-position mode;
//! - [`FaultFlags`]: what was rejected at the last attempt, numerical trouble;
//! - [`ResetCounters`]: position, velocity, height and yaw resets, covariance resets;
//! - [`EstimatorReport`]: the fields of MAVLink ESTIMATOR_STATUS (flags bitmask, test
//!   ratios, horizontal/vertical position accuracy).
//!
//! Test ratios use PX4's definition so a ground station reads them the same way.

/// Counters and the last innovation of one aiding source.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SourceStats {
    /// Samples pushed.
    pub received: u64,
    /// Measurement groups fused.
    pub fused: u64,
    /// Groups rejected by the innovation gate.
    pub rejected_gate: u64,
    /// Samples rejected because a value was NaN/inf (or degenerate).
    pub rejected_non_finite: u64,
    /// Samples not used because the receiver-quality checks failed (GNSS) or the source is
    /// disabled by its control parameter.
    pub rejected_quality: u64,
    /// Samples older than the filter horizon when they arrived (fused at the horizon).
    pub late: u64,
    /// Samples dropped: too old to fuse, or pushed out of a full buffer.
    pub dropped: u64,
    /// Groups refused because the update would have broken the covariance.
    pub numerical: u64,
    /// Time of validity of the last fused sample, s.
    pub last_fused_s: Option<f64>,
    /// Arrival time of the last sample, s.
    pub last_received_s: Option<f64>,
    /// Since when the gate has rejected every sample (None after a fusion), s.
    pub rejecting_since_s: Option<f64>,
    /// Last innovations (up to 3 components; unused ones 0).
    pub innovation: [f64; 3],
    /// Their variances S.
    pub innovation_var: [f64; 3],
    /// Largest test ratio of the last attempt.
    pub test_ratio: f64,
}

impl SourceStats {
    /// Record a gated attempt at time of validity `t`.
    pub(super) fn record(
        &mut self,
        t: f64,
        accepted: bool,
        ratio: f64,
        innov: [f64; 3],
        var: [f64; 3],
    ) {
        self.innovation = innov;
        self.innovation_var = var;
        self.test_ratio = ratio;
        if accepted {
            self.fused += 1;
            self.last_fused_s = Some(t);
            self.rejecting_since_s = None;
        } else {
            self.rejected_gate += 1;
            if self.rejecting_since_s.is_none() {
                self.rejecting_since_s = Some(t);
            }
        }
    }

    /// Seconds since the last fusion at time `now`, or None if never fused.
    pub fn since_fused(&self, now: f64) -> Option<f64> {
        self.last_fused_s.map(|t| (now - t).max(0.0))
    }
}

/// Statistics of every source, by name.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SourceSet {
    /// GNSS horizontal position.
    pub gps_pos: SourceStats,
    /// GNSS altitude.
    pub gps_hgt: SourceStats,
    /// GNSS velocity.
    pub gps_vel: SourceStats,
    /// Barometric height.
    pub baro: SourceStats,
    /// Magnetic heading.
    pub mag: SourceStats,
    /// Motion-capture horizontal position (its `received`/`rejected_non_finite` count whole
    /// poses).
    pub ev_pos: SourceStats,
    /// Motion-capture height.
    pub ev_hgt: SourceStats,
    /// Motion-capture attitude.
    pub ev_att: SourceStats,
    /// Constant-position ("fake") fusion while on the ground without aiding.
    pub const_pos: SourceStats,
    /// Gravity (levelling) fusion while on the ground and still.
    pub gravity: SourceStats,
}

/// What the filter is doing (EKF2 `control_status` subset).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ControlFlags {
    /// Roll and pitch aligned from gravity (or initialised).
    pub tilt_align: bool,
    /// Yaw aligned (magnetometer, mocap or initialisation).
    pub yaw_align: bool,
    /// Horizontal position known (aided once since alignment).
    pub pos_align: bool,
    /// GNSS horizontal position fused recently.
    pub gps_pos: bool,
    /// GNSS altitude fused recently.
    pub gps_hgt: bool,
    /// GNSS velocity fused recently.
    pub gps_vel: bool,
    /// Barometric height fused recently.
    pub baro_hgt: bool,
    /// Magnetic heading fused recently.
    pub mag_hdg: bool,
    /// Mocap position fused recently.
    pub ev_pos: bool,
    /// Mocap attitude fused recently.
    pub ev_att: bool,
    /// The wrapper says the vehicle is in the air.
    pub in_air: bool,
    /// No horizontal aiding is being fused: the horizontal solution is inertial only.
    pub dead_reckoning: bool,
    /// On the ground without aiding: a constant position is fused.
    pub const_pos: bool,
    /// GNSS receiver checks have passed for `EKF2_REQ_GPS_H`.
    pub gps_checks_passed: bool,
}

/// What went wrong at the last attempt (EKF2 `innovation_check_flags`/`fault_status`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultFlags {
    /// GNSS horizontal position rejected by the gate.
    pub reject_gps_pos: bool,
    /// GNSS altitude rejected.
    pub reject_gps_hgt: bool,
    /// GNSS velocity rejected.
    pub reject_gps_vel: bool,
    /// Baro height rejected.
    pub reject_baro: bool,
    /// Magnetic heading rejected.
    pub reject_mag: bool,
    /// Mocap position rejected.
    pub reject_ev_pos: bool,
    /// Mocap attitude rejected.
    pub reject_ev_att: bool,
    /// The last IMU sample was rejected (non-finite, out of range, time not increasing).
    pub bad_imu: bool,
    /// A numerical problem forced a covariance reset since alignment.
    pub numerical: bool,
}

/// How often each reset happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ResetCounters {
    /// Horizontal position reset to a measurement.
    pub pos_horiz: u32,
    /// Vertical position reset.
    pub pos_vert: u32,
    /// Velocity reset.
    pub vel: u32,
    /// Yaw reset.
    pub yaw: u32,
    /// Baro bias reset.
    pub baro_bias: u32,
    /// Covariance re-initialised after a numerical fault.
    pub covariance: u32,
}

/// IMU input counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ImuStats {
    /// Samples used.
    pub used: u64,
    /// Rejected: non-finite or beyond the sensor range.
    pub rejected: u64,
    /// Rejected: time not increasing.
    pub time_not_increasing: u64,
    /// Intervals longer than the largest accepted step (clamped).
    pub gaps: u64,
    /// Samples the filter had to consume early because the horizon buffer was full.
    pub buffer_overruns: u64,
}

/// Everything the filter reports about itself.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EkfStatus {
    /// Control-mode flags.
    pub control: ControlFlags,
    /// Fault flags.
    pub faults: FaultFlags,
    /// Per-source statistics.
    pub sources: SourceSet,
    /// IMU statistics.
    pub imu: ImuStats,
    /// Reset counters.
    pub resets: ResetCounters,
    /// Seconds without horizontal aiding (0 while aided; counts while dead-reckoning).
    pub dead_reckoning_s: f64,
    /// Seconds since GNSS was last fused, once GNSS has been used (None before).
    pub gps_lost_s: Option<f64>,
    /// The delayed-horizon length in use, s.
    pub horizon_s: f64,
}

/// MAVLink ESTIMATOR_STATUS_FLAGS bit values (common.xml).
pub mod estimator_flags {
    /// Attitude estimate good.
    pub const ATTITUDE: u16 = 1;
    /// Horizontal velocity good.
    pub const VELOCITY_HORIZ: u16 = 2;
    /// Vertical velocity good.
    pub const VELOCITY_VERT: u16 = 4;
    /// Horizontal position (relative) good.
    pub const POS_HORIZ_REL: u16 = 8;
    /// Horizontal position (absolute) good.
    pub const POS_HORIZ_ABS: u16 = 16;
    /// Vertical position (absolute) good.
    pub const POS_VERT_ABS: u16 = 32;
    /// Vertical position above ground good.
    pub const POS_VERT_AGL: u16 = 64;
    /// Constant-position mode (no aiding).
    pub const CONST_POS_MODE: u16 = 128;
    /// Predicted horizontal position (relative) would be good.
    pub const PRED_POS_HORIZ_REL: u16 = 256;
    /// Predicted horizontal position (absolute) would be good.
    pub const PRED_POS_HORIZ_ABS: u16 = 512;
    /// GNSS glitch detected.
    pub const GPS_GLITCH: u16 = 1024;
    /// Accelerometer error (bad IMU data).
    pub const ACCEL_ERROR: u16 = 2048;
}

/// The fields of MAVLink ESTIMATOR_STATUS.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimatorReport {
    /// ESTIMATOR_STATUS_FLAGS bitmask.
    pub flags: u16,
    /// Velocity innovation test ratio (max of the GNSS velocity components).
    pub vel_ratio: f64,
    /// Horizontal position test ratio (GNSS or mocap).
    pub pos_horiz_ratio: f64,
    /// Vertical position test ratio (baro, GNSS or mocap height).
    pub pos_vert_ratio: f64,
    /// Heading test ratio (magnetometer or mocap yaw).
    pub mag_ratio: f64,
    /// Height-above-ground test ratio (no range finder: 0).
    pub hagl_ratio: f64,
    /// Airspeed test ratio (no airspeed sensor: 0).
    pub tas_ratio: f64,
    /// Horizontal position accuracy (1σ), m.
    pub pos_horiz_accuracy_m: f64,
    /// Vertical position accuracy (1σ), m.
    pub pos_vert_accuracy_m: f64,
}
