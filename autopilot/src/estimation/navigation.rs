//! # Navigation front-end: simulator frames in, the state the controllers fly out
//!
//! Input: one [`SensorFrame`] per lockstep exchange (paper frames, SI; `hil_wire`), the land
//! detector's in-air flag. Output: the [`VehicleState`] the flight control flies (position,
//! velocity inertial; Euler angles; body rates) and where it came from ([`StateSource`]),
//! with the EKF behind it for health and telemetry ([`Navigation::ekf`]).
//!
//! - **Exact odometry** (the `ideal` profile: ODOMETRY with velocity and rates, estimator
//!   type unknown) is passed through unchanged — bit for bit what `VehicleState::
//!   from_odometry` gives, so every `ideal` figure stays what it was — and the EKF is not
//!   run (nothing to estimate, no cost).
//! - Otherwise the sensors feed the EKF: IMU (every frame), magnetometer (gauss, body),
//!   barometer (static pressure → height with the ISA troposphere, h = 44 330.77 m ·
//!   (1 − (p/101 325 Pa)^0.190263); the EKF's baro bias absorbs the datum), GNSS (geodetic →
//!   local metres about the vehicle's home origin, `hil_wire::geo`), and a motion-capture
//!   pose (ODOMETRY from a mocap: position and attitude, its covariance as the reported
//!   accuracy). Measurements are pushed with the frame time as their arrival time; the EKF
//!   subtracts each source's delay parameter (`EKF2_GPS_DELAY`, `EKF2_EV_DELAY`, PX4's
//!   convention). The output is the EKF estimate at the newest IMU sample, once the filter
//!   runs (after its ground alignment), `None` before.
//!
//! A frame with `reset` (frame 0 of a simulator run) restarts the filter. Non-finite values
//! are rejected by the EKF and counted there; a GNSS fix outside the geodetic range or
//! without a 3-D fix is not pushed (counted here).

use hil_wire::{GeoOrigin, OdometrySource, SensorFrame};

use super::ekf::math;
use super::ekf::{
    BaroSample, Ekf, EkfParamError, EkfParams, GpsSample, ImuSample, MagSample, MocapSample,
};
use crate::types::VehicleState;

/// Where the state came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StateSource {
    /// No state yet (aligning, or no odometry).
    #[default]
    None,
    /// The simulator's exact state (`ideal`), passed through.
    Exact,
    /// The EKF estimate.
    Estimate,
}

/// Static pressure at sea level of the ISA, Pa.
pub const ISA_SEA_LEVEL_PA: f64 = 101_325.0;

/// Height of the ISA troposphere for a static pressure, m (`None` for a non-positive or
/// non-finite pressure).
pub fn isa_height_m(pressure_pa: f64) -> Option<f64> {
    (pressure_pa.is_finite() && pressure_pa > 0.0)
        .then(|| 44_330.77 * (1.0 - (pressure_pa / ISA_SEA_LEVEL_PA).powf(0.190_263)))
}

/// Frames the front-end could not use (beyond what the EKF counts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NavigationCounters {
    /// Frames received.
    pub frames: u64,
    /// Frames passed through as exact odometry.
    pub exact: u64,
    /// GNSS fixes not pushed: no 3-D fix or outside the geodetic range.
    pub gps_unusable: u64,
    /// Barometer samples with an unusable pressure.
    pub baro_unusable: u64,
    /// Filter restarts on a simulator reset.
    pub resets: u64,
}

/// The front-end (see the module header).
#[derive(Debug, Clone)]
pub struct Navigation {
    params: EkfParams,
    origin: GeoOrigin,
    ekf: Ekf,
    source: StateSource,
    exact: Option<VehicleState>,
    in_air: bool,
    counters: NavigationCounters,
}

impl Navigation {
    /// A front-end with EKF parameters `params` and the local origin `origin` (home).
    pub fn new(params: &EkfParams, origin: GeoOrigin) -> Result<Self, EkfParamError> {
        Ok(Self {
            params: *params,
            origin,
            ekf: Ekf::new(params)?,
            source: StateSource::None,
            exact: None,
            in_air: false,
            counters: NavigationCounters::default(),
        })
    }

    /// The EKF (health, ESTIMATOR_STATUS, readiness).
    pub fn ekf(&self) -> &Ekf {
        &self.ekf
    }

    /// Where the last state came from.
    pub fn source(&self) -> StateSource {
        self.source
    }

    /// Counters.
    pub fn counters(&self) -> &NavigationCounters {
        &self.counters
    }

    /// The local origin in use.
    pub fn origin(&self) -> &GeoOrigin {
        &self.origin
    }

    /// Apply new EKF parameters live (refused whole if invalid).
    pub fn set_params(&mut self, params: &EkfParams) -> Result<(), EkfParamError> {
        self.ekf.set_params(params)?;
        self.params = *params;
        Ok(())
    }

    /// The land detector's view.
    pub fn set_in_air(&mut self, in_air: bool) {
        self.in_air = in_air;
        self.ekf.set_in_air(in_air);
    }

    /// Restart the filter (a simulator restart): alignment starts again.
    pub fn restart(&mut self) {
        if let Ok(e) = Ekf::new(&self.params) {
            self.ekf = e;
            self.ekf.set_in_air(self.in_air);
        }
        self.exact = None;
        self.source = StateSource::None;
        self.counters.resets += 1;
    }

    /// Start the EKF at a known state (a vehicle that aligned on the ground before the
    /// scenario starts it in the air), with the uncertainties of a converged filter.
    pub fn initialise_at(&mut self, time_s: f64, state: &VehicleState) -> bool {
        let x = super::ekf::NominalState {
            position_m: state.position_m,
            velocity_m_s: state.velocity_m_s,
            attitude: math::quat_from_euler(state.euler_rad),
            ..super::ekf::NominalState::default()
        };
        let std = super::ekf::InitialStd {
            position_m: self.params.gps_p_noise.min(1.0),
            velocity_m_s: self.params.gps_v_noise.min(0.5),
            tilt_rad: 0.02,
            yaw_rad: self.params.head_noise.min(0.1),
            gyro_bias_rad_s: 0.01,
            accel_bias_m_s2: self.params.abias_init,
            baro_bias_m: 10.0,
        };
        self.ekf.initialise_at(time_s, &x, &std)
    }

    /// One simulator frame → the state to fly (None until there is one).
    pub fn on_frame(&mut self, frame: &SensorFrame) -> Option<VehicleState> {
        self.counters.frames += 1;
        if frame.reset && self.counters.frames > 1 {
            self.restart();
        }
        if let Some(o) = &frame.odometry {
            if o.source == OdometrySource::Unknown {
                if let Some(s) = VehicleState::from_odometry(o) {
                    self.counters.exact += 1;
                    self.exact = Some(s);
                    self.source = StateSource::Exact;
                    return Some(s);
                }
            }
        }
        if self.source == StateSource::Exact {
            // Exact odometry stopped coming: keep the last one (as before the EKF existed).
            return self.exact;
        }
        let t = frame.time_usec as f64 * 1e-6;
        if let Some(imu) = &frame.imu {
            self.ekf.push_imu(&ImuSample {
                time_s: t,
                gyro_rad_s: imu.gyro_rad_s,
                accel_m_s2: imu.specific_force_m_s2,
            });
        }
        if let Some(m) = &frame.mag {
            self.ekf.push_mag(
                t,
                &MagSample {
                    field_body: m.field_gauss,
                },
            );
        }
        if let Some(b) = &frame.baro {
            match isa_height_m(b.pressure_pa) {
                Some(h) => {
                    self.ekf.push_baro(t, &BaroSample { height_m: h });
                }
                None => self.counters.baro_unusable += 1,
            }
        }
        if let Some(g) = &frame.gps {
            match self.origin.to_local(g.lat_deg, g.lon_deg, g.alt_amsl_m) {
                Some(p) if g.fix_type >= super::ekf::measurements::GPS_FIX_3D => {
                    let s = GpsSample {
                        position_m: p,
                        velocity_m_s: g.velocity_m_s,
                        fix_type: g.fix_type,
                        satellites: g.satellites_visible.unwrap_or(0),
                        eph_m: g.eph_m,
                        epv_m: g.epv_m,
                        sacc_m_s: None,
                    };
                    self.ekf.push_gps(t, &s);
                }
                _ => self.counters.gps_unusable += 1,
            }
        }
        if let Some(o) = &frame.odometry {
            if o.source == OdometrySource::Mocap || o.velocity_m_s.is_none() {
                let cov = o.pose_covariance;
                let s = MocapSample {
                    position_m: o.position_m,
                    attitude: math::quat_from_euler(o.euler_rad),
                    position_std_m: cov
                        .map(|c| c.position_m2.iter().fold(0.0, |a: f64, v| a.max(*v)).sqrt()),
                    angle_std_rad: cov.map(|c| {
                        c.attitude_rad2
                            .iter()
                            .fold(0.0, |a: f64, v| a.max(*v))
                            .sqrt()
                    }),
                };
                self.ekf.push_mocap(t, &s);
            }
        }
        let state = self.ekf.vehicle_state();
        self.source = if state.is_some() {
            StateSource::Estimate
        } else {
            StateSource::None
        };
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_wire::{Baro, Gps, Imu, Mag, Odometry};

    #[test]
    fn given_isa_pressures_when_converted_then_heights_match_the_standard_atmosphere() {
        assert_eq!(isa_height_m(ISA_SEA_LEVEL_PA), Some(0.0));
        // ISA: 89 874.6 Pa at 1000 m.
        let h = isa_height_m(89_874.6).expect("height");
        assert!((h - 1000.0).abs() < 0.5, "{h}");
        assert_eq!(isa_height_m(0.0), None);
        assert_eq!(isa_height_m(f64::NAN), None);
    }

    #[test]
    fn given_exact_odometry_when_framed_then_state_passes_through_bit_identical() {
        let mut nav = Navigation::new(&EkfParams::default(), GeoOrigin::default()).expect("nav");
        let o = Odometry::exact(
            4000,
            [1.0, -2.0, 10.0],
            [0.1, 0.2, -0.3],
            [0.01, -0.02, 0.5],
            [0.3, 0.2, 0.1],
        );
        let frame = SensorFrame {
            time_usec: 4000,
            odometry: Some(o),
            imu: Some(Imu::default()),
            ..SensorFrame::default()
        };
        let s = nav.on_frame(&frame).expect("state");
        assert_eq!(Some(s), VehicleState::from_odometry(&o));
        assert_eq!(nav.source(), StateSource::Exact);
        assert!(!nav.ekf().is_running(), "no EKF work in the ideal profile");
    }

    #[test]
    fn given_still_raw_sensors_when_framed_then_filter_aligns_and_reports_home() {
        let origin = GeoOrigin::default();
        let mut nav = Navigation::new(
            &EkfParams {
                req_gps_h: 0.5,
                ..EkfParams::default()
            },
            origin,
        )
        .expect("nav");
        let mut last = None;
        for k in 0..(5 * 250) {
            let t_us = k as u64 * 4000;
            let mut f = SensorFrame {
                time_usec: t_us,
                reset: k == 0,
                imu: Some(Imu {
                    specific_force_m_s2: [0.0, 0.0, 9.81],
                    gyro_rad_s: [0.0; 3],
                }),
                ..SensorFrame::default()
            };
            if k % 5 == 0 {
                f.mag = Some(Mag {
                    field_gauss: [0.2, 0.0, -0.4],
                });
                f.baro = Some(Baro {
                    pressure_pa: 95_000.0,
                    pressure_altitude_m: 0.0,
                    temperature_degc: 15.0,
                });
            }
            if k % 25 == 0 {
                f.gps = Some(Gps {
                    time_usec: t_us,
                    fix_type: 3,
                    lat_deg: origin.lat_deg,
                    lon_deg: origin.lon_deg,
                    alt_amsl_m: origin.alt_amsl_m,
                    eph_m: Some(0.5),
                    epv_m: Some(0.8),
                    satellites_visible: Some(12),
                    ..Gps::default()
                });
            }
            last = nav.on_frame(&f);
        }
        let s = last.expect("aligned");
        assert_eq!(nav.source(), StateSource::Estimate);
        assert!(s.position_m.iter().all(|v| v.abs() < 0.5), "{s:?}");
        assert!(s.euler_rad[0].abs() < 1e-3 && s.euler_rad[1].abs() < 1e-3);
        // The field points to magnetic north: the true heading is −declination.
        let decl = EkfParams::default().mag_decl_rad();
        assert!((s.euler_rad[2] + decl).abs() < 0.01, "heading: {s:?}");
        assert!(
            nav.ekf().readiness().converged,
            "{:?}",
            nav.ekf().readiness()
        );
    }
}
