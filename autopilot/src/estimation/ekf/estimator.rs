//! # The EKF: inputs in, estimate and health out
//!
//! Inputs (paper frames, SI, times on the simulation clock): [`Ekf::push_imu`] for every
//! IMU sample (250 Hz default, up to 1 kHz), [`Ekf::push_gps`], [`Ekf::push_baro`],
//! [`Ekf::push_mag`], [`Ekf::push_mocap`] whenever a measurement arrives (arrival time;
//! the source's delay parameter gives its time of validity), [`Ekf::set_in_air`] from the
//! land detector. Outputs: [`Ekf::estimate`] (the state at the newest IMU sample, with
//! standard deviations), [`Ekf::status`] (flags, counters, innovations), [`Ekf::report`]
//! (MAVLink ESTIMATOR_STATUS fields), [`Ekf::readiness`] (what a commander checks before
//! arming).
//!
//! Life cycle:
//! 1. **Aligning**: IMU samples are averaged until `EKF2_ALIGN_TIME` of still data is in
//!    (`align`); the latest magnetometer, GNSS, baro and mocap samples are kept. Then the
//!    filter starts at the coarse alignment (tilt from gravity, gyro bias from the mean
//!    rate, heading from the magnetometer or the mocap). [`Ekf::initialise_at`] starts it
//!    at a given state instead (a vehicle aligned before take-off, tests).
//! 2. **Running**: the core (`filter`) sits at the delayed horizon t_now − d, d = the
//!    largest delay of the enabled sources that have delivered data; the IMU intervals
//!    older than that are combined to ≈ 100 Hz filter updates (`downsample`), the core
//!    predicts through each and fuses the measurements whose time of validity it reaches
//!    (`delay`; innovations at the state carried to that time, `FilterCore::state_at`);
//!    the output predictor (`output`) runs at the IMU rate and tracks the core. On the
//!    ground and still the accelerometer is fused as gravity (`fusion::gravity`).
//! 3. **Resets** (counted in [`ResetCounters`](super::health::ResetCounters)): position
//!    and velocity to GNSS or mocap at first use and after `EKF2_NOAID_TOUT` without
//!    horizontal aiding; height to GNSS/mocap after the same time without height aiding;
//!    the baro bias when the baro has been rejected that long; yaw to the magnetometer or
//!    mocap at first use and after [`YAW_RESET_TIMEOUT_S`] of rejected headings.
//! 4. **Dead-reckoning**: with no horizontal aiding the inertial solution runs on (its
//!    covariance grows as the model says); `status().dead_reckoning_s` and `gps_lost_s`
//!    count; past `EKF2_NOAID_TOUT` the horizontal solution is reported invalid. On the
//!    ground a constant position is fused instead (EKF2 "fake position").
//!
//! Bad input never changes the estimate: a non-finite or out-of-range sample is rejected
//! and counted; a computation that would leave the state non-finite or the covariance
//! non-positive-definite is undone (covariance re-initialised if a prediction failed).
//! No allocation after construction; deterministic.

use super::align::{Alignment, CoarseAlignment};
use super::delay::{Ring, Timed};
use super::downsample::ImuDownSampler;
use super::filter::{FilterCore, StateLimits, PD_CHECK_PERIOD_S};
use super::fusion::{self, FusionStatus, GainMask, GroupOutcome};
use super::health::{estimator_flags, EkfStatus, EstimatorReport, SourceStats};
use super::math::{self, Quat, Vec3};
use super::measurements::{BaroSample, GpsSample, MagSample, MocapSample};
use super::output::OutputState;
use super::params::{ev_ctrl, gps_ctrl, EkfParamError, EkfParams};
use super::predict::{ImuSample, ImuStep, ProcessNoise, GRAVITY_M_S2};
use super::state::{idx, Covariance, NominalState, N};
use crate::types::VehicleState;

/// A source counts as "being fused" while it fused within this time, s.
pub const ACTIVE_TIMEOUT_S: f64 = 1.0;
/// Headings rejected this long trigger a yaw reset, s.
pub const YAW_RESET_TIMEOUT_S: f64 = 5.0;
/// Largest IMU interval integrated as is; longer gaps are clamped (and counted), s.
pub const IMU_DT_MAX_S: f64 = 0.05;
/// A measurement older than the horizon by more than this is dropped, s.
pub const STALE_S: f64 = 0.5;
/// Largest delay the buffers are sized for, s (the delay parameters' maximum).
pub const DELAY_MAX_S: f64 = 0.3;
/// Largest IMU rate the horizon buffer is sized for, Hz.
pub const IMU_RATE_MAX_HZ: f64 = 2000.0;
/// Tilt standard deviation at or below which the attitude counts as converged, rad (3°:
/// above the ≈1.2° ambiguity b_a/g that a still vehicle with PX4's 0.2 m/s² switch-on
/// accel-bias uncertainty cannot resolve).
pub const READY_TILT_STD_RAD: f64 = 0.052;
/// Yaw standard deviation at or below which the heading counts as converged, rad (5°).
pub const READY_YAW_STD_RAD: f64 = 0.087;
/// Initial horizontal position standard deviation before any position aiding, m.
pub const UNAIDED_POS_STD_M: f64 = 100.0;
/// Weight of one magnetometer sample in the running average of the field's inclination
/// (0.002: a 500-sample, 10 s memory at 50 Hz).
pub const INCLINATION_AVERAGING: f64 = 0.002;
/// Recent peak horizontal acceleration above which GNSS velocity makes yaw observable,
/// m/s² (PX4's `EKF2_MAG_ACCLIM` default; the peak decays over 5 s, `filter`).
pub const YAW_OBSERVABLE_ACCEL_M_S2: f64 = 0.5;
/// Initial velocity standard deviation after a still alignment, m/s.
pub const ALIGNED_VEL_STD_M_S: f64 = 0.5;

/// Standard deviations for [`Ekf::initialise_at`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialStd {
    /// Position, m.
    pub position_m: f64,
    /// Velocity, m/s.
    pub velocity_m_s: f64,
    /// Roll and pitch, rad.
    pub tilt_rad: f64,
    /// Yaw, rad.
    pub yaw_rad: f64,
    /// Gyro bias, rad/s.
    pub gyro_bias_rad_s: f64,
    /// Accel bias, m/s².
    pub accel_bias_m_s2: f64,
    /// Baro bias, m.
    pub baro_bias_m: f64,
}

/// The estimate at the newest IMU sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EkfEstimate {
    /// Time of the estimate (newest IMU sample), s.
    pub time_s: f64,
    /// Position, inertial, m.
    pub position_m: Vec3,
    /// Velocity, inertial, m/s.
    pub velocity_m_s: Vec3,
    /// Attitude body → inertial.
    pub attitude: Quat,
    /// Euler angles [φ, θ, ψ], rad.
    pub euler_rad: Vec3,
    /// Bias-corrected body rate, rad/s.
    pub body_rate_rad_s: Vec3,
    /// Gyro bias, rad/s.
    pub gyro_bias_rad_s: Vec3,
    /// Accel bias, m/s².
    pub accel_bias_m_s2: Vec3,
    /// Baro bias, m.
    pub baro_bias_m: f64,
    /// Position standard deviations, m.
    pub position_std_m: Vec3,
    /// Velocity standard deviations, m/s.
    pub velocity_std_m_s: Vec3,
    /// Attitude error standard deviations about the inertial x, y, z axes, rad (z: yaw).
    pub attitude_std_rad: Vec3,
    /// Gyro-bias standard deviations, rad/s.
    pub gyro_bias_std_rad_s: Vec3,
    /// Accel-bias standard deviations, m/s².
    pub accel_bias_std_m_s2: Vec3,
    /// True once the filter runs (aligned or initialised).
    pub valid: bool,
}

impl EkfEstimate {
    /// The state the controllers fly.
    pub fn vehicle_state(&self) -> VehicleState {
        VehicleState {
            position_m: self.position_m,
            velocity_m_s: self.velocity_m_s,
            euler_rad: self.euler_rad,
            body_rate_rad_s: self.body_rate_rad_s,
        }
    }
}

/// What a commander checks before arming.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Readiness {
    /// Tilt and yaw aligned.
    pub aligned: bool,
    /// Attitude uncertainty within [`READY_TILT_STD_RAD`], [`READY_YAW_STD_RAD`].
    pub attitude_ok: bool,
    /// Horizontal velocity aided with σ ≤ `EKF2_REQ_SACC`.
    pub velocity_ok: bool,
    /// Horizontal position aided with σ ≤ `EKF2_REQ_EPH`.
    pub horizontal_position_ok: bool,
    /// Height aided with σ ≤ `EKF2_REQ_EPV`.
    pub vertical_position_ok: bool,
    /// No innovation test ratio above 1 among the sources fused recently.
    pub innovations_ok: bool,
    /// Everything above.
    pub converged: bool,
}

/// Which sources have delivered data (the horizon covers the delays of these).
#[derive(Debug, Clone, Copy, Default)]
struct Seen {
    gps: bool,
    baro: bool,
    mag: bool,
    ev: bool,
}

/// The error-state EKF (see the module header).
#[derive(Debug, Clone)]
pub struct Ekf {
    params: EkfParams,
    core: Option<FilterCore>,
    align: Alignment,
    imu: Ring<ImuStep>,
    /// Leading entries of `imu` already accumulated in `down` (dropped once it completes).
    imu_pending: usize,
    down: ImuDownSampler,
    /// Mean filter-update interval, s.
    filter_dt_avg_s: f64,
    /// `FilterCore::resets` the output last followed.
    output_resets: u64,
    /// Filter time of the next full positive-definiteness check of P, s.
    next_pd_check_s: f64,
    gps_q: Ring<Timed<GpsSample>>,
    baro_q: Ring<Timed<BaroSample>>,
    mag_q: Ring<Timed<MagSample>>,
    ev_q: Ring<Timed<MocapSample>>,
    output: OutputState,
    last_imu: Option<ImuStep>,
    last_imu_time_s: Option<f64>,
    dt_avg_s: f64,
    status: EkfStatus,
    seen: Seen,
    latest_mag: Option<(f64, MagSample)>,
    latest_gps: Option<(f64, GpsSample)>,
    latest_ev: Option<(f64, MocapSample)>,
    gps_checks_since_s: Option<f64>,
    gps_used_once: bool,
    baro_bias_set: bool,
    height_aligned: bool,
    last_horizontal_aid_s: Option<f64>,
    last_height_aid_s: Option<f64>,
    const_pos_held: Option<Vec3>,
    const_pos_next_s: f64,
    mag_sin_inclination: Option<f64>,
}

fn process_noise(p: &EkfParams) -> ProcessNoise {
    ProcessNoise {
        gyro: p.gyr_noise * p.gyr_noise,
        accel: p.acc_noise * p.acc_noise,
        gyro_bias: p.gyr_b_noise * p.gyr_b_noise,
        accel_bias: p.acc_b_noise * p.acc_b_noise,
        baro_bias: p.baro_b_noise * p.baro_b_noise,
    }
}

fn limits(p: &EkfParams) -> StateLimits {
    StateLimits {
        gyro_bias: p.gyr_b_lim,
        accel_bias: p.abl_lim,
        velocity: p.vel_lim,
    }
}

fn recent(s: &SourceStats, now: f64) -> bool {
    s.since_fused(now).is_some_and(|d| d <= ACTIVE_TIMEOUT_S)
}

impl Ekf {
    /// A filter waiting for alignment.
    pub fn new(params: &EkfParams) -> Result<Self, EkfParamError> {
        params.validate()?;
        let imu_cap = (DELAY_MAX_S * IMU_RATE_MAX_HZ).ceil() as usize + 16;
        Ok(Self {
            params: *params,
            core: None,
            align: Alignment::default(),
            imu: Ring::with_capacity(imu_cap),
            imu_pending: 0,
            down: ImuDownSampler::default(),
            filter_dt_avg_s: 0.0,
            output_resets: 0,
            next_pd_check_s: f64::NEG_INFINITY,
            gps_q: Ring::with_capacity(16),
            baro_q: Ring::with_capacity(96),
            mag_q: Ring::with_capacity(96),
            ev_q: Ring::with_capacity(128),
            output: OutputState::new(NominalState::default(), 0.0, imu_cap),
            last_imu: None,
            last_imu_time_s: None,
            dt_avg_s: 0.0,
            status: EkfStatus::default(),
            seen: Seen::default(),
            latest_mag: None,
            latest_gps: None,
            latest_ev: None,
            gps_checks_since_s: None,
            gps_used_once: false,
            baro_bias_set: false,
            height_aligned: false,
            last_horizontal_aid_s: None,
            last_height_aid_s: None,
            const_pos_held: None,
            const_pos_next_s: f64::NEG_INFINITY,
            mag_sin_inclination: None,
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &EkfParams {
        &self.params
    }

    /// Apply new parameters live (noise, gates, delays, limits); refused whole if any value
    /// is invalid.
    pub fn set_params(&mut self, params: &EkfParams) -> Result<(), EkfParamError> {
        params.validate()?;
        self.params = *params;
        if let Some(core) = &mut self.core {
            core.set_tuning(process_noise(params), limits(params));
        }
        Ok(())
    }

    /// Back to aligning (statistics are kept).
    pub fn reset(&mut self) {
        let keep = *self.status();
        let params = self.params;
        if let Ok(fresh) = Self::new(&params) {
            *self = fresh;
            self.status.sources = keep.sources;
            self.status.imu = keep.imu;
            self.status.resets = keep.resets;
        }
    }

    /// Start the filter at a known state (tilt, yaw and position aligned), as for a vehicle
    /// aligned on the ground before it took off. Refused (false) for a non-finite input.
    pub fn initialise_at(&mut self, time_s: f64, state: &NominalState, std: &InitialStd) -> bool {
        let stds = [
            std.position_m,
            std.velocity_m_s,
            std.tilt_rad,
            std.yaw_rad,
            std.gyro_bias_rad_s,
            std.accel_bias_m_s2,
            std.baro_bias_m,
        ];
        if !time_s.is_finite()
            || !state.is_finite()
            || !stds.iter().all(|s| s.is_finite() && *s >= 0.0)
        {
            return false;
        }
        let mut x = *state;
        x.attitude = math::quat_normalise(x.attitude);
        let mut sd = [0.0; N];
        for k in 0..3 {
            sd[idx::POS + k] = std.position_m;
            sd[idx::VEL + k] = std.velocity_m_s;
            sd[idx::GYRO_BIAS + k] = std.gyro_bias_rad_s;
            sd[idx::ACCEL_BIAS + k] = std.accel_bias_m_s2;
        }
        sd[idx::BARO_BIAS] = std.baro_bias_m;
        let mut p = Covariance::from_std(&sd);
        // Attitude: tilt and yaw variances given in the inertial frame, P_θ = Rᵀ·diag·R.
        set_attitude_cov(&mut p, &x.rotation(), std.tilt_rad, std.yaw_rad);
        self.start(time_s, x, p);
        // The first IMU sample after this integrates from `time_s` (with the previous
        // sample, if any, as the interval's start value).
        self.last_imu_time_s = Some(self.last_imu_time_s.map_or(time_s, |t| t.max(time_s)));
        let c = &mut self.status.control;
        c.tilt_align = true;
        c.yaw_align = true;
        c.pos_align = true;
        self.height_aligned = true;
        self.last_horizontal_aid_s = Some(time_s);
        self.last_height_aid_s = Some(time_s);
        // A vehicle aligned before: its receiver checks passed then (`EKF2_REQ_GPS_H` is a
        // start-up wait, not an in-flight one).
        self.gps_checks_since_s = Some(f64::NEG_INFINITY);
        true
    }

    fn start(&mut self, time_s: f64, x: NominalState, p: Covariance) {
        self.core = Some(FilterCore::new(
            x,
            p,
            time_s,
            process_noise(&self.params),
            limits(&self.params),
        ));
        self.imu.clear();
        self.imu_pending = 0;
        self.down.clear();
        self.output_resets = 0;
        self.next_pd_check_s = f64::NEG_INFINITY;
        self.output.restart(x, time_s);
        if let Some(s) = &self.last_imu {
            self.output.body_rate_rad_s = math::sub(s.sample.gyro_rad_s, x.gyro_bias_rad_s);
            self.output.specific_force_m_s2 = math::sub(s.sample.accel_m_s2, x.accel_bias_m_s2);
        }
    }

    fn start_from_alignment(&mut self, c: CoarseAlignment) {
        let prm = self.params;
        let mut x = NominalState {
            attitude: c.tilt,
            gyro_bias_rad_s: c.gyro_bias_rad_s,
            ..NominalState::default()
        };
        let mut yaw_std = std::f64::consts::PI;
        let mut yaw_aligned = false;
        if prm.mag_init_enabled() {
            if let Some((_, m)) = self.latest_mag {
                if let Some(h) = fusion::mag::heading(&x, m.field_body, prm.mag_decl_rad(), 0.0) {
                    x.attitude = math::quat_mul(math::quat_about_z(h.yaw_rad), x.attitude);
                    yaw_std = prm.head_noise;
                    yaw_aligned = true;
                }
            }
        }
        let mut sd = [0.0; N];
        for k in 0..3 {
            sd[idx::POS + k] = UNAIDED_POS_STD_M;
            sd[idx::VEL + k] = ALIGNED_VEL_STD_M_S;
            sd[idx::GYRO_BIAS + k] = c.gyro_bias_std_rad_s;
            sd[idx::ACCEL_BIAS + k] = prm.abias_init;
        }
        sd[idx::POS + 2] = prm.baro_noise.max(1.0);
        sd[idx::BARO_BIAS] = prm.baro_noise;
        let mut p = Covariance::from_std(&sd);
        set_attitude_cov(&mut p, &x.rotation(), prm.angerr_init, yaw_std);
        self.start(c.time_s, x, p);
        self.status.control.tilt_align = true;
        self.status.control.yaw_align = yaw_aligned;
        if yaw_aligned {
            self.status.resets.yaw += 1;
        }
        // Measurements that came while aligning: the freshest of each seeds the resets.
        if let Some((t, ev)) = self.latest_ev.take() {
            self.seen.ev = true;
            let (core_time, half) = self.horizon_clock();
            let tv = t - prm.ev_delay_s();
            enqueue(
                &mut self.ev_q,
                &mut self.status.sources.ev_pos,
                core_time,
                half,
                tv,
                ev,
            );
        }
        if let Some((t, g)) = self.latest_gps.take() {
            self.enqueue_gps(t, g);
        }
        self.fuse_due_and_refresh();
    }

    /// True once the filter runs.
    pub fn is_running(&self) -> bool {
        self.core.is_some()
    }

    /// The delayed-horizon state, once running.
    pub fn delayed_state(&self) -> Option<&NominalState> {
        self.core.as_ref().map(|c| &c.x)
    }

    /// The delayed-horizon covariance, once running.
    pub fn covariance(&self) -> Option<&Covariance> {
        self.core.as_ref().map(|c| &c.p)
    }

    /// The delayed-horizon time, once running.
    pub fn delayed_time_s(&self) -> Option<f64> {
        self.core.as_ref().map(|c| c.time_s)
    }

    /// Status, flags and counters.
    pub fn status(&self) -> &EkfStatus {
        &self.status
    }

    /// The wrapper's land detector.
    pub fn set_in_air(&mut self, in_air: bool) {
        self.status.control.in_air = in_air;
        if in_air {
            self.const_pos_held = None;
        }
    }

    /// The delay horizon d in use, s.
    pub fn horizon_s(&self) -> f64 {
        let p = &self.params;
        let mut d: f64 = 0.0;
        if self.seen.gps && p.gps_bits() != 0 {
            d = d.max(p.gps_delay_s());
        }
        if self.seen.baro && p.baro_enabled() {
            d = d.max(p.baro_delay_s());
        }
        if self.seen.mag && p.mag_init_enabled() {
            d = d.max(p.mag_delay_s());
        }
        if self.seen.ev && p.ev_bits() != 0 {
            d = d.max(p.ev_delay_s());
        }
        d.min(DELAY_MAX_S)
    }

    // ------------------------------------------------------------------ IMU

    /// One IMU sample. Returns false (and changes nothing but the counters) if it was
    /// rejected: non-finite, beyond the sensor range, or not later than the previous one.
    pub fn push_imu(&mut self, imu: &ImuSample) -> bool {
        self.status.faults.bad_imu = false;
        if !imu.is_valid() {
            self.status.imu.rejected += 1;
            self.status.faults.bad_imu = true;
            return false;
        }
        let dt = match self.last_imu_time_s {
            Some(last) if imu.time_s <= last => {
                self.status.imu.time_not_increasing += 1;
                self.status.faults.bad_imu = true;
                return false;
            }
            Some(last) => imu.time_s - last,
            None => 0.0,
        };
        let dt = if dt > IMU_DT_MAX_S {
            self.status.imu.gaps += 1;
            IMU_DT_MAX_S
        } else {
            dt
        };
        if dt > 0.0 {
            self.dt_avg_s = if self.dt_avg_s > 0.0 {
                0.9 * self.dt_avg_s + 0.1 * dt
            } else {
                dt
            };
        }
        let step = ImuStep::between(self.last_imu.as_ref().map(|s| &s.sample), imu, dt);
        self.last_imu = Some(step);
        self.last_imu_time_s = Some(imu.time_s);
        self.status.imu.used += 1;
        if self.core.is_none() {
            let window = self.params.align_time;
            let gyro_nd = self.params.gyr_noise;
            if let Some(c) = self.align.accumulate(imu, window, gyro_nd) {
                self.start_from_alignment(c);
            }
            return true;
        }
        if dt <= 0.0 {
            return true;
        }
        if let Some(oldest) = self.imu.push(step) {
            // Buffer full (an IMU far faster than sized for): consume the oldest now.
            self.status.imu.buffer_overruns += 1;
            if self.imu_pending > 0 {
                self.imu_pending -= 1;
            } else if let Some(group) = self.down.push(&oldest) {
                self.predict_one(&group);
            }
        }
        self.output.advance(&step);
        self.advance_horizon(imu.time_s);
        true
    }

    /// The state the controllers fly, at the newest IMU sample (None before alignment): the
    /// cheap part of [`Ekf::estimate`], without the standard deviations.
    pub fn vehicle_state(&self) -> Option<VehicleState> {
        self.core.as_ref()?;
        let x = &self.output.x;
        Some(VehicleState {
            position_m: x.position_m,
            velocity_m_s: x.velocity_m_s,
            euler_rad: x.euler_rad(),
            body_rate_rad_s: self.output.body_rate_rad_s,
        })
    }

    fn predict_one(&mut self, step: &ImuStep) -> bool {
        let Some(core) = &mut self.core else {
            return false;
        };
        if let Some(last) = Some(core.time_s).filter(|t| t.is_finite()) {
            let dt = step.sample.time_s - last;
            if dt > 0.0 {
                self.filter_dt_avg_s = if self.filter_dt_avg_s > 0.0 {
                    0.8 * self.filter_dt_avg_s + 0.2 * dt
                } else {
                    dt
                };
            }
        }
        if core.predict(step) {
            return true;
        }
        // A prediction that would not be finite: keep the state, restart the covariance.
        core.time_s = step.sample.time_s;
        let p = recovery_covariance(&self.params, &core.x);
        core.reset_covariance(p);
        self.status.resets.covariance += 1;
        self.status.faults.numerical = true;
        false
    }

    /// Accumulate every buffered IMU interval older than now − d into filter-update
    /// intervals (`downsample`); predict the core through each completed one, fuse what
    /// comes due, and let the output predictor follow.
    fn advance_horizon(&mut self, now: f64) {
        let horizon = self.horizon_s();
        self.status.horizon_s = horizon;
        let half = 0.5 * self.dt_avg_s;
        while let Some(next) = self.imu.get(self.imu_pending).copied() {
            if next.sample.time_s > now - horizon + half {
                break;
            }
            self.imu_pending += 1;
            let Some(group) = self.down.push(&next) else {
                continue;
            };
            self.imu.drop_front(self.imu_pending);
            self.imu_pending = 0;
            let predicted = self.predict_one(&group);
            self.levelling(&group);
            self.fuse_due();
            self.constant_position();
            self.check_covariance();
            self.follow_core(!predicted);
        }
        self.update_health();
    }

    /// Every [`PD_CHECK_PERIOD_S`]: the Cholesky test of P; a failure (numerical trouble
    /// the per-group checks missed) restarts the covariance as a failed prediction does.
    /// True when it did.
    fn check_covariance(&mut self) -> bool {
        let Some(core) = &mut self.core else {
            return false;
        };
        if core.time_s < self.next_pd_check_s {
            return false;
        }
        self.next_pd_check_s = core.time_s + PD_CHECK_PERIOD_S;
        if core.p.is_finite() && core.p.is_positive_definite() {
            return false;
        }
        let p = recovery_covariance(&self.params, &core.x);
        core.reset_covariance(p);
        self.status.resets.covariance += 1;
        self.status.faults.numerical = true;
        true
    }

    /// The output predictor after a change of the core: rebuilt exactly after a reset (or
    /// when `force`d), else pulled toward the core (at filter updates only).
    fn follow_core(&mut self, force: bool) {
        let Some(core) = &self.core else {
            return;
        };
        if force || core.resets() != self.output_resets {
            self.output_resets = core.resets();
            self.output.rebuild(core, &self.imu, self.last_imu.as_ref());
        } else {
            self.output.correct(core);
        }
    }

    /// After a fusion between filter updates: only a reset needs the output now (a
    /// correction is taken up at the next filter update).
    fn fuse_due_and_refresh(&mut self) {
        self.fuse_due();
        if let Some(core) = &self.core {
            if core.resets() != self.output_resets {
                self.output_resets = core.resets();
                self.output.rebuild(core, &self.imu, self.last_imu.as_ref());
            }
        }
        self.update_health();
    }

    /// Half the mean filter-update interval: the tolerance of "due" and "late".
    fn half_update_s(&self) -> f64 {
        0.5 * if self.filter_dt_avg_s > 0.0 {
            self.filter_dt_avg_s
        } else {
            self.dt_avg_s
        }
    }

    /// Fuse every queued measurement whose time of validity the core has reached.
    fn fuse_due(&mut self) -> bool {
        let Some(t) = self.core.as_ref().map(|c| c.time_s) else {
            return false;
        };
        let due = t + self.half_update_s();
        let mut changed = false;
        while self.baro_q.front().is_some_and(|m| m.valid_time_s <= due) {
            if let Some(m) = self.baro_q.pop_front() {
                changed |= self.fuse_baro(m.valid_time_s, &m.value);
            }
        }
        while self.mag_q.front().is_some_and(|m| m.valid_time_s <= due) {
            if let Some(m) = self.mag_q.pop_front() {
                changed |= self.fuse_mag(m.valid_time_s, &m.value);
            }
        }
        while self.gps_q.front().is_some_and(|m| m.valid_time_s <= due) {
            if let Some(m) = self.gps_q.pop_front() {
                changed |= self.fuse_gps(m.valid_time_s, &m.value);
            }
        }
        while self.ev_q.front().is_some_and(|m| m.valid_time_s <= due) {
            if let Some(m) = self.ev_q.pop_front() {
                changed |= self.fuse_mocap(m.valid_time_s, &m.value);
            }
        }
        changed
    }

    /// The core's time and half the mean IMU interval (the fusion-time tolerance).
    fn horizon_clock(&self) -> (f64, f64) {
        (
            self.core.as_ref().map_or(f64::NEG_INFINITY, |c| c.time_s),
            self.half_update_s(),
        )
    }

    /// The gain restriction for position, velocity and height fusions: no yaw correction
    /// while no heading source is fused and the vehicle does not accelerate horizontally.
    fn aiding_mask(&self) -> GainMask {
        let Some(core) = &self.core else {
            return GainMask::All;
        };
        let t = core.time_s;
        let s = &self.status.sources;
        let heading_aided = recent(&s.mag, t) || recent(&s.ev_att, t);
        if heading_aided || core.horizontal_accel_m_s2() >= YAW_OBSERVABLE_ACCEL_M_S2 {
            GainMask::All
        } else {
            GainMask::NoYaw {
                rotation: core.x.rotation(),
            }
        }
    }

    // ------------------------------------------------------------------ GNSS

    /// A GNSS solution that arrived at `time_s`.
    pub fn push_gps(&mut self, time_s: f64, s: &GpsSample) -> bool {
        self.status.sources.gps_pos.received += 1;
        self.status.sources.gps_pos.last_received_s = Some(time_s);
        if !time_s.is_finite() || !s.is_finite() {
            self.status.sources.gps_pos.rejected_non_finite += 1;
            return false;
        }
        let prm = self.params;
        if prm.gps_bits() == 0 {
            self.status.sources.gps_pos.rejected_quality += 1;
            return false;
        }
        let vel_ok = s.velocity_m_s.iter().all(|v| v.abs() <= prm.vel_lim);
        if !fusion::gps::quality_ok(s, &prm) || !vel_ok {
            self.status.sources.gps_pos.rejected_quality += 1;
            if !self.gps_used_once {
                self.gps_checks_since_s = None;
            }
            self.status.control.gps_checks_passed = self.gps_used_once;
            return false;
        }
        let since = *self.gps_checks_since_s.get_or_insert(time_s);
        let passed = self.gps_used_once || time_s - since >= prm.req_gps_h;
        self.status.control.gps_checks_passed = passed;
        if !passed {
            return false;
        }
        if self.core.is_none() {
            self.latest_gps = Some((time_s, *s));
            return true;
        }
        self.enqueue_gps(time_s, *s);
        self.fuse_due_and_refresh();
        true
    }

    fn enqueue_gps(&mut self, time_s: f64, s: GpsSample) {
        self.seen.gps = true;
        let t = time_s - self.params.gps_delay_s();
        let (core_time, half) = self.horizon_clock();
        enqueue(
            &mut self.gps_q,
            &mut self.status.sources.gps_pos,
            core_time,
            half,
            t,
            s,
        );
    }

    fn fuse_gps(&mut self, t: f64, s: &GpsSample) -> bool {
        let prm = self.params;
        let bits = prm.gps_bits();
        let n = fusion::gps::noise(s, &prm);
        let timeout = prm.noaid_timeout_s();
        let mask = self.aiding_mask();
        let Some(core) = &mut self.core else {
            return false;
        };
        let mut changed = false;
        let horizontal_lost = self.last_horizontal_aid_s.is_none_or(|l| t - l > timeout);
        let need_reset = if bits & gps_ctrl::HPOS != 0 {
            !self.status.control.pos_align || horizontal_lost
        } else {
            bits & gps_ctrl::VEL != 0 && horizontal_lost
        };
        if need_reset {
            // First use, or back after the dead-reckoning limit: reset to GNSS.
            if bits & gps_ctrl::HPOS != 0 {
                core.reset_horizontal_position(
                    [s.position_m[0], s.position_m[1]],
                    n.horizontal_var,
                );
                self.status.resets.pos_horiz += 1;
                self.status.control.pos_align = true;
                self.status.sources.gps_pos.last_fused_s = Some(t);
            }
            if bits & gps_ctrl::VEL != 0 {
                core.reset_velocity(s.velocity_m_s, n.velocity_var);
                self.status.resets.vel += 1;
                self.status.sources.gps_vel.last_fused_s = Some(t);
            }
            self.last_horizontal_aid_s = Some(t);
            self.gps_used_once = true;
            changed = true;
        } else {
            if bits & gps_ctrl::HPOS != 0 {
                let o = core.fuse_masked(
                    &fusion::gps::horizontal(&core.state_at(t), s, &n),
                    prm.gps_p_gate,
                    &mask,
                );
                changed |= record(&mut self.status.sources.gps_pos, t, &o);
                self.status.faults.reject_gps_pos = o.status == FusionStatus::Rejected;
                if o.status == FusionStatus::Accepted {
                    self.last_horizontal_aid_s = Some(t);
                }
            }
            if bits & gps_ctrl::VEL != 0 {
                let o = core.fuse_masked(
                    &fusion::gps::velocity(&core.state_at(t), s, &n),
                    prm.gps_v_gate,
                    &mask,
                );
                changed |= record(&mut self.status.sources.gps_vel, t, &o);
                self.status.faults.reject_gps_vel = o.status == FusionStatus::Rejected;
                if o.status == FusionStatus::Accepted {
                    self.last_horizontal_aid_s = Some(t);
                }
            }
            self.gps_used_once = true;
        }
        if bits & gps_ctrl::ALT != 0 {
            let height_lost = self.last_height_aid_s.is_none_or(|l| t - l > timeout);
            if !self.height_aligned || height_lost {
                core.reset_height(s.position_m[2], n.vertical_var);
                self.status.resets.pos_vert += 1;
                self.status.sources.gps_hgt.last_fused_s = Some(t);
                self.height_aligned = true;
                self.last_height_aid_s = Some(t);
                changed = true;
            } else {
                let o = core.fuse_masked(
                    &fusion::gps::altitude(&core.state_at(t), s, &n),
                    prm.gps_p_gate,
                    &mask,
                );
                changed |= record(&mut self.status.sources.gps_hgt, t, &o);
                self.status.faults.reject_gps_hgt = o.status == FusionStatus::Rejected;
                if o.status == FusionStatus::Accepted {
                    self.last_height_aid_s = Some(t);
                }
            }
        }
        changed
    }

    // ------------------------------------------------------------------ baro

    /// A barometric height that arrived at `time_s`.
    pub fn push_baro(&mut self, time_s: f64, s: &BaroSample) -> bool {
        let st = &mut self.status.sources.baro;
        st.received += 1;
        st.last_received_s = Some(time_s);
        if !time_s.is_finite() || !s.height_m.is_finite() {
            st.rejected_non_finite += 1;
            return false;
        }
        if !self.params.baro_enabled() {
            st.rejected_quality += 1;
            return false;
        }
        if self.core.is_none() {
            return true;
        }
        self.seen.baro = true;
        let t = time_s - self.params.baro_delay_s();
        let (core_time, half) = self.horizon_clock();
        enqueue(
            &mut self.baro_q,
            &mut self.status.sources.baro,
            core_time,
            half,
            t,
            *s,
        );
        self.fuse_due_and_refresh();
        true
    }

    fn fuse_baro(&mut self, t: f64, s: &BaroSample) -> bool {
        let prm = self.params;
        let var = prm.baro_noise * prm.baro_noise;
        let timeout = prm.noaid_timeout_s();
        let mask = self.aiding_mask();
        let Some(core) = &mut self.core else {
            return false;
        };
        let baro = &mut self.status.sources.baro;
        let rejected_long = baro.rejecting_since_s.is_some_and(|r| t - r > timeout);
        if !self.baro_bias_set || rejected_long {
            // The datum: bias = reading − current height (the height keeps its source).
            let b = s.height_m - core.x.position_m[2];
            core.reset_baro_bias(b, var + core.p.var(idx::POS + 2));
            self.status.resets.baro_bias += u32::from(self.baro_bias_set);
            self.baro_bias_set = true;
            baro.last_fused_s = Some(t);
            baro.rejecting_since_s = None;
            if !self.height_aligned {
                self.height_aligned = true;
            }
            self.last_height_aid_s = Some(t);
            return true;
        }
        let obs = fusion::baro::height(&core.state_at(t), s.height_m, var);
        let o = core.fuse_masked(&obs, prm.baro_gate, &mask);
        self.status.faults.reject_baro = o.status == FusionStatus::Rejected;
        if o.status == FusionStatus::Accepted {
            self.last_height_aid_s = Some(t);
        }
        record(baro, t, &o)
    }

    // ------------------------------------------------------------------ magnetometer

    /// A magnetometer reading that arrived at `time_s`.
    pub fn push_mag(&mut self, time_s: f64, s: &MagSample) -> bool {
        let st = &mut self.status.sources.mag;
        st.received += 1;
        st.last_received_s = Some(time_s);
        if !time_s.is_finite() || !s.is_usable() {
            st.rejected_non_finite += 1;
            return false;
        }
        if !self.params.mag_init_enabled() {
            st.rejected_quality += 1;
            return false;
        }
        if self.core.is_none() {
            self.latest_mag = Some((time_s, *s));
            return true;
        }
        if !self.params.mag_heading_enabled() && self.status.control.yaw_align {
            return false;
        }
        self.seen.mag = true;
        let t = time_s - self.params.mag_delay_s();
        let (core_time, half) = self.horizon_clock();
        enqueue(
            &mut self.mag_q,
            &mut self.status.sources.mag,
            core_time,
            half,
            t,
            *s,
        );
        self.fuse_due_and_refresh();
        true
    }

    fn fuse_mag(&mut self, t: f64, s: &MagSample) -> bool {
        let prm = self.params;
        let var = prm.head_noise * prm.head_noise;
        let Some(core) = &mut self.core else {
            return false;
        };
        // The field's inclination, averaged (see `fusion::mag`: the tilt coupling must use
        // a fixed field direction).
        let sample =
            fusion::mag::sin_inclination(s.field_body, core.specific_force_m_s2(), GRAVITY_M_S2);
        let sin_avg = match (self.mag_sin_inclination, sample) {
            (Some(avg), Some(v)) => avg + INCLINATION_AVERAGING * (v - avg),
            (avg, v) => avg.or(v).unwrap_or(0.0),
        };
        self.mag_sin_inclination = Some(sin_avg);
        let tan_avg = sin_avg / (1.0 - sin_avg * sin_avg).sqrt();
        let Some(heading) =
            fusion::mag::heading(&core.state_at(t), s.field_body, prm.mag_decl_rad(), tan_avg)
        else {
            self.status.sources.mag.rejected_quality += 1;
            return false;
        };
        let st = &mut self.status.sources.mag;
        let rejected_long = st
            .rejecting_since_s
            .is_some_and(|r| t - r > YAW_RESET_TIMEOUT_S);
        if !self.status.control.yaw_align || rejected_long {
            core.reset_yaw(heading.yaw_rad, var);
            self.status.resets.yaw += 1;
            self.status.control.yaw_align = true;
            st.last_fused_s = Some(t);
            st.rejecting_since_s = None;
            return true;
        }
        if !prm.mag_heading_enabled() {
            return false;
        }
        let (obs, mask) = fusion::mag::yaw(&core.state_at(t), &heading, var);
        let o = core.fuse_masked(&obs, prm.hdg_gate, &mask);
        self.status.faults.reject_mag = o.status == FusionStatus::Rejected;
        record(st, t, &o)
    }

    // ------------------------------------------------------------------ mocap

    /// A motion-capture pose that arrived at `time_s`.
    pub fn push_mocap(&mut self, time_s: f64, s: &MocapSample) -> bool {
        let st = &mut self.status.sources.ev_pos;
        st.received += 1;
        st.last_received_s = Some(time_s);
        if !time_s.is_finite() || !s.is_finite() {
            st.rejected_non_finite += 1;
            return false;
        }
        if self.params.ev_bits() == 0 {
            st.rejected_quality += 1;
            return false;
        }
        if self.core.is_none() {
            self.latest_ev = Some((time_s, *s));
            return true;
        }
        self.seen.ev = true;
        let t = time_s - self.params.ev_delay_s();
        let (core_time, half) = self.horizon_clock();
        enqueue(
            &mut self.ev_q,
            &mut self.status.sources.ev_pos,
            core_time,
            half,
            t,
            *s,
        );
        self.fuse_due_and_refresh();
        true
    }

    fn fuse_mocap(&mut self, t: f64, s: &MocapSample) -> bool {
        let prm = self.params;
        let bits = prm.ev_bits();
        let sp = s
            .position_std_m
            .map_or(prm.evp_noise, |v| v.max(prm.evp_noise));
        let sa = s
            .angle_std_rad
            .map_or(prm.eva_noise, |v| v.max(prm.eva_noise));
        let (pvar, avar) = (sp * sp, sa * sa);
        let timeout = prm.noaid_timeout_s();
        let mask = self.aiding_mask();
        let Some(core) = &mut self.core else {
            return false;
        };
        let mut changed = false;
        let q_m = math::quat_normalise(s.attitude);
        // Attitude first: position innovations are then computed on the corrected state.
        let tilt = bits & ev_ctrl::TILT != 0;
        let yaw = bits & ev_ctrl::YAW != 0;
        if tilt || yaw {
            let st = &mut self.status.sources.ev_att;
            let rejected_long = st
                .rejecting_since_s
                .is_some_and(|r| t - r > YAW_RESET_TIMEOUT_S);
            if (yaw && !self.status.control.yaw_align) || rejected_long {
                let measured_yaw = math::yaw_of(&math::quat_to_rotation(q_m));
                if tilt {
                    core.reset_attitude(q_m, avar);
                } else {
                    core.reset_yaw(measured_yaw, avar);
                }
                self.status.resets.yaw += 1;
                self.status.control.yaw_align = true;
                st.last_fused_s = Some(t);
                st.rejecting_since_s = None;
                changed = true;
            } else {
                let (obs, n, mask) = fusion::mocap::attitude(&core.state_at(t), s, avar, tilt, yaw);
                let o = core.fuse_masked(&obs[..n], prm.eva_gate, &mask);
                self.status.faults.reject_ev_att = o.status == FusionStatus::Rejected;
                changed |= record(st, t, &o);
            }
        }
        if bits & ev_ctrl::HPOS != 0 {
            let lost = self.last_horizontal_aid_s.is_none_or(|l| t - l > timeout);
            let st = &mut self.status.sources.ev_pos;
            if !self.status.control.pos_align || lost {
                core.reset_horizontal_position([s.position_m[0], s.position_m[1]], pvar);
                self.status.resets.pos_horiz += 1;
                self.status.control.pos_align = true;
                st.last_fused_s = Some(t);
                self.last_horizontal_aid_s = Some(t);
                changed = true;
            } else {
                let obs = fusion::mocap::horizontal(&core.state_at(t), s, pvar);
                let o = core.fuse_masked(&obs, prm.evp_gate, &mask);
                self.status.faults.reject_ev_pos = o.status == FusionStatus::Rejected;
                if o.status == FusionStatus::Accepted {
                    self.last_horizontal_aid_s = Some(t);
                }
                changed |= record(st, t, &o);
            }
        }
        if bits & ev_ctrl::VPOS != 0 {
            let lost = self.last_height_aid_s.is_none_or(|l| t - l > timeout);
            let st = &mut self.status.sources.ev_hgt;
            if !self.height_aligned || lost {
                core.reset_height(s.position_m[2], pvar);
                self.status.resets.pos_vert += 1;
                self.height_aligned = true;
                st.last_fused_s = Some(t);
                self.last_height_aid_s = Some(t);
                changed = true;
            } else {
                let obs = fusion::mocap::vertical(&core.state_at(t), s, pvar);
                let o = core.fuse_masked(&obs, prm.evp_gate, &mask);
                self.status.faults.reject_ev_pos |= o.status == FusionStatus::Rejected;
                if o.status == FusionStatus::Accepted {
                    self.last_height_aid_s = Some(t);
                }
                changed |= record(st, t, &o);
            }
        }
        changed
    }

    // ------------------------------------------------------------------ constant position

    /// On the ground without horizontal aiding: fuse the held position at a low rate.
    fn constant_position(&mut self) -> bool {
        let mask = self.aiding_mask();
        let Some(core) = &mut self.core else {
            return false;
        };
        let t = core.time_s;
        let c = &self.status.control;
        let aided = self
            .last_horizontal_aid_s
            .is_some_and(|l| t - l <= ACTIVE_TIMEOUT_S);
        if c.in_air || aided {
            self.const_pos_held = None;
            self.status.control.const_pos = false;
            return false;
        }
        let held = *self.const_pos_held.get_or_insert(core.x.position_m);
        self.status.control.const_pos = true;
        if t < self.const_pos_next_s {
            return false;
        }
        self.const_pos_next_s = t + 1.0 / fusion::const_pos::RATE_HZ;
        let o = core.fuse_masked(&fusion::const_pos::horizontal(&core.x, held), 5.0, &mask);
        record(&mut self.status.sources.const_pos, t, &o)
    }

    /// On the ground and still: fuse the mean specific force of the filter interval `step`
    /// as gravity (`fusion::gravity`).
    fn levelling(&mut self, step: &ImuStep) -> bool {
        if self.status.control.in_air {
            return false;
        }
        let mask = self.aiding_mask();
        let Some(core) = &mut self.core else {
            return false;
        };
        let f = core.specific_force_m_s2();
        let w = math::sub(step.gyro_rad_s, core.x.gyro_bias_rad_s);
        if !fusion::gravity::still(f, w, GRAVITY_M_S2) {
            return false;
        }
        let t = core.time_s;
        let obs = fusion::gravity::observations(&core.x, f, GRAVITY_M_S2);
        let o = core.fuse_masked(&obs, fusion::gravity::GATE_SD, &mask);
        record(&mut self.status.sources.gravity, t, &o)
    }

    // ------------------------------------------------------------------ health

    fn update_health(&mut self) {
        let Some(core) = &self.core else {
            return;
        };
        let t = core.time_s;
        let s = &self.status.sources;
        let c = &mut self.status.control;
        c.gps_pos = recent(&s.gps_pos, t);
        c.gps_hgt = recent(&s.gps_hgt, t);
        c.gps_vel = recent(&s.gps_vel, t);
        c.baro_hgt = recent(&s.baro, t);
        c.mag_hdg = recent(&s.mag, t);
        c.ev_pos = recent(&s.ev_pos, t) || recent(&s.ev_hgt, t);
        c.ev_att = recent(&s.ev_att, t);
        let aided = self
            .last_horizontal_aid_s
            .is_some_and(|l| t - l <= ACTIVE_TIMEOUT_S);
        c.dead_reckoning = c.pos_align && !aided && !c.const_pos;
        self.status.dead_reckoning_s = match self.last_horizontal_aid_s {
            Some(l) if c.dead_reckoning => (t - l).max(0.0),
            _ => 0.0,
        };
        let last_gps = match (s.gps_pos.last_fused_s, s.gps_vel.last_fused_s) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        };
        self.status.gps_lost_s = last_gps.map(|l| (t - l).max(0.0));
    }

    /// True while the horizontal solution is valid: aligned to a position source and
    /// dead-reckoning (if at all) for at most `EKF2_NOAID_TOUT`.
    pub fn horizontal_valid(&self) -> bool {
        self.status.control.pos_align
            && self.status.dead_reckoning_s <= self.params.noaid_timeout_s()
    }

    // ------------------------------------------------------------------ outputs

    /// The estimate at the newest IMU sample (all zero, `valid` false, before alignment).
    pub fn estimate(&self) -> EkfEstimate {
        let Some(core) = &self.core else {
            return EkfEstimate {
                attitude: math::QUAT_IDENTITY,
                ..EkfEstimate::default()
            };
        };
        let x = &self.output.x;
        let p = &core.p;
        let r = x.rotation();
        let pm = p.matrix();
        let a = idx::ATT;
        let mut att_std = [0.0; 3];
        for (i, s) in att_std.iter_mut().enumerate() {
            let mut v = 0.0;
            for j in 0..3 {
                for k in 0..3 {
                    v += r[i][j] * pm[a + j][a + k] * r[i][k];
                }
            }
            *s = v.max(0.0).sqrt();
        }
        EkfEstimate {
            time_s: self.output.time_s,
            position_m: x.position_m,
            velocity_m_s: x.velocity_m_s,
            attitude: x.attitude,
            euler_rad: x.euler_rad(),
            body_rate_rad_s: self.output.body_rate_rad_s,
            gyro_bias_rad_s: x.gyro_bias_rad_s,
            accel_bias_m_s2: x.accel_bias_m_s2,
            baro_bias_m: x.baro_bias_m,
            position_std_m: p.std3(idx::POS),
            velocity_std_m_s: p.std3(idx::VEL),
            attitude_std_rad: att_std,
            gyro_bias_std_rad_s: p.std3(idx::GYRO_BIAS),
            accel_bias_std_m_s2: p.std3(idx::ACCEL_BIAS),
            valid: true,
        }
    }

    /// The fields of MAVLink ESTIMATOR_STATUS.
    pub fn report(&self) -> EstimatorReport {
        let mut r = EstimatorReport::default();
        let Some(core) = &self.core else {
            return r;
        };
        let t = core.time_s;
        let st = &self.status;
        let c = &st.control;
        let s = &st.sources;
        let ratio = |x: &SourceStats| {
            if x.last_fused_s.is_some_and(|l| t - l <= ACTIVE_TIMEOUT_S)
                || x.rejecting_since_s.is_some()
            {
                x.test_ratio
            } else {
                0.0
            }
        };
        r.vel_ratio = ratio(&s.gps_vel);
        r.pos_horiz_ratio = ratio(&s.gps_pos).max(ratio(&s.ev_pos));
        r.pos_vert_ratio = ratio(&s.baro).max(ratio(&s.gps_hgt)).max(ratio(&s.ev_hgt));
        r.mag_ratio = ratio(&s.mag).max(ratio(&s.ev_att));
        let pm = core.p.matrix();
        r.pos_horiz_accuracy_m = pm[idx::POS][idx::POS]
            .max(pm[idx::POS + 1][idx::POS + 1])
            .max(0.0)
            .sqrt();
        r.pos_vert_accuracy_m = pm[idx::POS + 2][idx::POS + 2].max(0.0).sqrt();
        let horizontal_ok = self.horizontal_valid() && !c.const_pos;
        let height_ok = self
            .last_height_aid_s
            .is_some_and(|l| t - l <= self.params.noaid_timeout_s());
        let mut f = 0u16;
        if c.tilt_align && c.yaw_align {
            f |= estimator_flags::ATTITUDE;
        }
        if horizontal_ok {
            f |= estimator_flags::VELOCITY_HORIZ
                | estimator_flags::POS_HORIZ_REL
                | estimator_flags::POS_HORIZ_ABS
                | estimator_flags::PRED_POS_HORIZ_REL
                | estimator_flags::PRED_POS_HORIZ_ABS;
        }
        if c.tilt_align && height_ok {
            f |= estimator_flags::VELOCITY_VERT | estimator_flags::POS_VERT_ABS;
        }
        if c.const_pos {
            f |= estimator_flags::CONST_POS_MODE;
        }
        if st.faults.reject_gps_pos && s.gps_pos.rejecting_since_s.is_some() {
            f |= estimator_flags::GPS_GLITCH;
        }
        if st.faults.bad_imu {
            f |= estimator_flags::ACCEL_ERROR;
        }
        r.flags = f;
        r
    }

    /// Pre-arm view: alignment, uncertainties and innovations.
    pub fn readiness(&self) -> Readiness {
        let mut out = Readiness::default();
        let Some(core) = &self.core else {
            return out;
        };
        let c = &self.status.control;
        let e = self.estimate();
        let t = core.time_s;
        out.aligned = c.tilt_align && c.yaw_align;
        out.attitude_ok = out.aligned
            && e.attitude_std_rad[0].max(e.attitude_std_rad[1]) <= READY_TILT_STD_RAD
            && e.attitude_std_rad[2] <= READY_YAW_STD_RAD;
        let aided = self
            .last_horizontal_aid_s
            .is_some_and(|l| t - l <= ACTIVE_TIMEOUT_S);
        let rep = self.report();
        out.velocity_ok =
            aided && e.velocity_std_m_s[0].max(e.velocity_std_m_s[1]) <= self.params.req_sacc;
        out.horizontal_position_ok =
            aided && c.pos_align && rep.pos_horiz_accuracy_m <= self.params.req_eph;
        out.vertical_position_ok = self
            .last_height_aid_s
            .is_some_and(|l| t - l <= ACTIVE_TIMEOUT_S)
            && rep.pos_vert_accuracy_m <= self.params.req_epv;
        out.innovations_ok = rep.vel_ratio <= 1.0
            && rep.pos_horiz_ratio <= 1.0
            && rep.pos_vert_ratio <= 1.0
            && rep.mag_ratio <= 1.0;
        out.converged = out.attitude_ok
            && out.velocity_ok
            && out.horizontal_position_ok
            && out.vertical_position_ok
            && out.innovations_ok;
        out
    }
}

/// Record a gated attempt; true when it changed the state.
fn record(stats: &mut SourceStats, t: f64, o: &GroupOutcome) -> bool {
    match o.status {
        FusionStatus::Numerical => {
            stats.numerical += 1;
            false
        }
        s => {
            stats.record(
                t,
                s == FusionStatus::Accepted,
                o.test_ratio,
                o.innovation,
                o.innovation_var,
            );
            s == FusionStatus::Accepted
        }
    }
}

/// Set the attitude block of `p` to tilt/yaw standard deviations given about the inertial
/// axes: P_θ = Rᵀ·diag(σ_t², σ_t², σ_ψ²)·R (body-frame error δθ = Rᵀ·ε).
fn set_attitude_cov(p: &mut Covariance, r: &math::Mat3, tilt_std: f64, yaw_std: f64) {
    let d = [tilt_std * tilt_std, tilt_std * tilt_std, yaw_std * yaw_std];
    let a = idx::ATT;
    let m = p.matrix_mut();
    for i in 0..3 {
        for j in 0..N {
            m[a + i][j] = 0.0;
            m[j][a + i] = 0.0;
        }
    }
    for i in 0..3 {
        for j in 0..3 {
            m[a + i][a + j] = (0..3).map(|k| r[k][i] * d[k] * r[k][j]).sum();
        }
    }
    p.symmetrise();
    p.constrain();
}

/// The covariance a numerical recovery restarts from: the state is kept, its uncertainty is
/// that of a fresh alignment with aiding.
fn recovery_covariance(prm: &EkfParams, x: &NominalState) -> Covariance {
    let mut sd = [0.0; N];
    for k in 0..3 {
        sd[idx::POS + k] = prm.gps_p_noise;
        sd[idx::VEL + k] = prm.gps_v_noise;
        sd[idx::GYRO_BIAS + k] = prm.gbias_init;
        sd[idx::ACCEL_BIAS + k] = prm.abias_init;
    }
    sd[idx::BARO_BIAS] = prm.baro_noise;
    let mut p = Covariance::from_std(&sd);
    set_attitude_cov(&mut p, &x.rotation(), prm.angerr_init, prm.head_noise);
    p
}

/// Queue a measurement stamped `valid_time_s`. One older than the core (late) is fused at
/// the core's time; one older by more than [`STALE_S`] is dropped; the queue stays in time
/// order (a sample older than the newest queued one is held at that one's time).
fn enqueue<T: Copy + Default>(
    queue: &mut Ring<Timed<T>>,
    stats: &mut SourceStats,
    core_time: f64,
    half_dt: f64,
    valid_time_s: f64,
    value: T,
) {
    let mut t = valid_time_s;
    if t < core_time - half_dt {
        if core_time - t > STALE_S {
            stats.dropped += 1;
            return;
        }
        stats.late += 1;
        t = core_time;
    }
    if let Some(back) = queue.back() {
        t = t.max(back.valid_time_s);
    }
    if queue
        .push(Timed {
            valid_time_s: t,
            value,
        })
        .is_some()
    {
        stats.dropped += 1;
    }
}
