//! EKF accuracy on real flights (issue 9, "Done when"): the estimator run open-loop on the
//! truth of in-process flights — the controller flies the exact state (`ideal`) while a
//! second sensor suite of the `gps` (or `mocap`) profile, sampled from the same plant
//! truth with its own seed, feeds the autopilot's navigation front-end with the frames SITL
//! would carry (quantised as on the wire). 20 seeds per case; case2 (velocity step at
//! 10 m) and the survey plan (take-off, four legs with turns and a payload kick, landing).
//!
//! Why open-loop: the controllers' behaviour on the noisy estimate (ESO structure, gains)
//! is another part of issue 9; the estimation error of a flight does not depend on who
//! flies it as long as the flight is the same kind, and open-loop it is measured on the
//! paper's own trajectories.
//!
//! Figures are printed with `--nocapture` (mean and worst over seeds).

use autopilot::estimation::ekf::math;
use autopilot::estimation::ekf::EkfParams;
use autopilot::estimation::navigation::Navigation;
use autopilot::types::VehicleState;
use mission::inprocess::{home_origin, RunOptions, Runner};
use mission::scenario::Scenario;
use sim_bridge::link::frame::sensor_frame;
use sim_bridge::sensors::{SensingProfile, SensorSuite};
use sim_bridge::truth::Truth;

/// Accumulated errors of one run.
#[derive(Debug, Default, Clone, Copy)]
struct Errors {
    n: usize,
    h2: f64,
    v2: f64,
    vel2: f64,
    tilt2: f64,
    yaw2: f64,
    nan: bool,
}

impl Errors {
    fn rms(&self) -> [f64; 5] {
        let k = self.n.max(1) as f64;
        [
            (self.h2 / k).sqrt(),
            (self.v2 / k).sqrt(),
            (self.vel2 / k).sqrt(),
            (self.tilt2 / k).sqrt().to_degrees(),
            (self.yaw2 / k).sqrt().to_degrees(),
        ]
    }
}

/// The shadow estimator of one flight.
struct Shadow {
    suite: SensorSuite,
    nav: Navigation,
    tick: u64,
    settle_s: f64,
    err: Errors,
}

/// Still time on the ground before a ground-start flight, s.
const PREROLL_S: f64 = 15.0;

impl Shadow {
    /// One frame of the shadow suite into the front-end; the state it gives.
    fn push(&mut self, truth: &Truth) -> Option<VehicleState> {
        let readings = self.suite.sample(truth);
        let frame = sensor_frame((truth.time_s * 1e6).round() as u64, self.tick == 0, &readings);
        self.tick += 1;
        let q = frame.quantised().ok()?;
        self.nav.on_frame(&q)
    }

    fn new(scn: &Scenario, profile: SensingProfile, seed: u64, settle_s: f64) -> Self {
        let mut cfg = scn.plant.config_for(profile, None).expect("profile config");
        cfg.seed = seed;
        cfg.sensors.imu.rate_hz = 250.0;
        let nav = Navigation::new(&EkfParams::default(), home_origin(&cfg)).expect("nav");
        Self {
            suite: cfg.sensor_suite(),
            nav,
            tick: 0,
            settle_s,
            err: Errors::default(),
        }
    }

    fn observe(&mut self, truth_in: &Truth, airborne_start: bool) {
        if self.tick == 0 && !airborne_start {
            // A ground start: the vehicle sat still on the ground for PREROLL_S before the
            // flight (as a real one waits for "ready to arm": alignment, EKF2_REQ_GPS_H,
            // convergence); the flight's clock follows it.
            let mut still = *truth_in;
            let n = (PREROLL_S * 250.0) as u64;
            for k in 0..n {
                still.time_s = k as f64 * 0.004;
                self.push(&still);
            }
            assert!(self.nav.ekf().readiness().converged, "ready before take-off");
        }
        let mut truth = *truth_in;
        if !airborne_start {
            truth.time_s += PREROLL_S;
        }
        let truth = &truth;
        let v = &truth.vehicle;
        if self.tick == 0 && airborne_start {
            self.nav.set_in_air(true);
            self.nav.initialise_at(
                truth.time_s,
                &VehicleState {
                    position_m: v.position_m,
                    velocity_m_s: v.velocity_m_s,
                    euler_rad: v.euler_rad,
                    body_rate_rad_s: v.body_rate_rad_s,
                },
            );
        }
        let Some(s) = self.push(truth) else { return };
        if !airborne_start {
            self.nav.set_in_air(v.position_m[2] > 0.2);
        }
        if truth_in.time_s < self.settle_s {
            return;
        }
        let e = &mut self.err;
        let finite = s.position_m.iter().chain(&s.velocity_m_s).chain(&s.euler_rad).all(|x| x.is_finite());
        e.nan |= !finite;
        let dx = s.position_m[0] - v.position_m[0];
        let dy = s.position_m[1] - v.position_m[1];
        e.h2 += dx * dx + dy * dy;
        e.v2 += (s.position_m[2] - v.position_m[2]).powi(2);
        e.vel2 += (0..3).map(|i| (s.velocity_m_s[i] - v.velocity_m_s[i]).powi(2)).sum::<f64>();
        e.tilt2 += mission::metrics::tilt_error_rad(s.euler_rad, v.euler_rad).powi(2);
        e.yaw2 += math::wrap_pi(s.euler_rad[2] - v.euler_rad[2]).powi(2);
        e.n += 1;
    }
}

fn case2(seed: u64, profile: SensingProfile) -> Errors {
    let scn = Scenario::find_and_load("case2").expect("case2");
    let mut runner = Runner::new(&scn, &RunOptions::default()).expect("runner");
    let mut shadow = Shadow::new(&scn, profile, seed, 5.0);
    while !runner.finished() {
        shadow.observe(runner.truth(), true);
        runner.step();
    }
    shadow.err
}

fn survey(seed: u64, profile: SensingProfile) -> Errors {
    let scn = Scenario::find_and_load("survey").expect("survey");
    let mut shadow = Shadow::new(&scn, profile, seed, 15.0);
    mission::plan_run::run_plan_observed(&scn, &RunOptions::default(), &mut |t| shadow.observe(t, false))
        .expect("survey flight");
    shadow.err
}

fn table(label: &str, runs: &[Errors]) -> ([f64; 5], [f64; 5]) {
    let mut mean = [0.0; 5];
    let mut worst = [0.0f64; 5];
    for r in runs {
        assert!(!r.nan, "{label}: NaN estimate");
        let m = r.rms();
        for i in 0..5 {
            mean[i] += m[i] / runs.len() as f64;
            worst[i] = worst[i].max(m[i]);
        }
    }
    println!(
        "{label}: RMS mean (worst) over {} seeds: horizontal {:.3} ({:.3}) m, vertical {:.3} ({:.3}) m, \
         velocity {:.3} ({:.3}) m/s, tilt {:.3} ({:.3})°, yaw {:.3} ({:.3})°",
        runs.len(), mean[0], worst[0], mean[1], worst[1], mean[2], worst[2], mean[3], worst[3], mean[4], worst[4]
    );
    (mean, worst)
}

#[test]
fn explore() {
    let n = std::env::var("SEEDS").ok().and_then(|s| s.parse().ok()).unwrap_or(4u64);
    let c: Vec<Errors> = (0..n).map(|s| case2(s, SensingProfile::Gps)).collect();
    table("case2 gps", &c);
    let s: Vec<Errors> = (0..n).map(|s| survey(s, SensingProfile::Gps)).collect();
    table("survey gps", &s);
    let m: Vec<Errors> = (0..n).map(|s| case2(s, SensingProfile::Mocap)).collect();
    table("case2 mocap", &m);
}

#[test]
fn debug_case2() {
    let scn = Scenario::find_and_load("case2").expect("case2");
    let mut runner = Runner::new(&scn, &RunOptions::default()).expect("runner");
    let mut shadow = Shadow::new(&scn, SensingProfile::Gps, 0, 0.0);
    let mut k = 0;
    while !runner.finished() {
        let t = runner.truth().clone();
        shadow.observe(&t, true);
        if k % 250 == 0 && k < 250 * 40 {
            let e = shadow.nav.ekf().estimate();
            let st = shadow.nav.ekf().status();
            println!("t {:.0} pos err {:?} vel err {:?} vel rej {} pos rej {} ba {:?} horizon {}", t.time_s,
                [0,1,2].map(|i| ((e.position_m[i]-t.vehicle.position_m[i])*100.0).round()/100.0),
                [0,1,2].map(|i| ((e.velocity_m_s[i]-t.vehicle.velocity_m_s[i])*100.0).round()/100.0),
                st.sources.gps_vel.rejected_gate, st.sources.gps_pos.rejected_gate, e.accel_bias_m_s2.map(|v| (v*1000.0).round()/1000.0), st.horizon_s);
        }
        k += 1;
        runner.step();
    }
}

#[test]
fn debug_survey() {
    let scn = Scenario::find_and_load("survey").expect("survey");
    let mut shadow = Shadow::new(&scn, SensingProfile::Gps, 0, 0.0);
    let mut k = 0u64;
    mission::plan_run::run_plan_observed(&scn, &RunOptions::default(), &mut |t| {
        shadow.observe(t, false);
        if k % 1250 == 0 {
            let e = shadow.nav.ekf().estimate();
            println!("t {:.0} z {:.1} tilt {:.2} yaw {:.2} yawtrue {:.1} ba {:?} truth-ba? sd {:?}", t.time_s, t.vehicle.position_m[2],
                mission::metrics::tilt_error_rad(e.euler_rad, t.vehicle.euler_rad).to_degrees(),
                math::wrap_pi(e.euler_rad[2]-t.vehicle.euler_rad[2]).to_degrees(), t.vehicle.euler_rad[2].to_degrees(),
                e.accel_bias_m_s2.map(|v| (v*1000.0).round()/1000.0), e.accel_bias_std_m_s2.map(|v| (v*1000.0).round()/1000.0));
        }
        k += 1;
    }).expect("flight");
}
