//! The `ideal` profile reproduces the simulator's readings from before the sensor suite bit
//! for bit. The reference below is a frozen copy of that earlier sampler (state, IMU and
//! swing on their own ChaCha8 streams 1, 2, 3; due times k / rate with a 1 µs tolerance):
//! if `ideal` ever drifts from it, earlier runs (the paper's figures) stop reproducing.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use sim_bridge::params::PlantConfig;
use sim_bridge::sensors::{SensingProfile, SensorParams, SensorReadings, SensorSuite};
use sim_bridge::truth::Truth;

/// The earlier sampler, frozen.
mod legacy {
    use super::*;

    pub struct Schedule {
        rate: f64,
        next: Option<u64>,
        last: f64,
    }

    impl Schedule {
        pub fn new(rate: f64) -> Self {
            Self {
                rate,
                next: None,
                last: f64::NEG_INFINITY,
            }
        }

        pub fn due(&mut self, t: f64) -> bool {
            const TOL: f64 = 1e-6;
            if !(self.rate > 0.0 && self.rate.is_finite() && t.is_finite()) {
                return false;
            }
            if t + TOL < self.last {
                self.next = None;
            }
            self.last = t;
            let k = match self.next {
                Some(k) => k,
                None => ((t - TOL) * self.rate).ceil().max(0.0) as u64,
            };
            self.next = Some(k);
            if t + TOL >= k as f64 / self.rate {
                let next = ((t + TOL) * self.rate).floor() as u64 + 1;
                self.next = Some(next.max(k + 1));
                true
            } else {
                false
            }
        }
    }

    pub struct Stream(ChaCha8Rng);

    impl Stream {
        pub fn new(seed: u64, id: u64) -> Self {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(id);
            Self(r)
        }

        pub fn perturb<const N: usize>(&mut self, v: [f64; N], std: f64) -> [f64; N] {
            let mut out = v;
            for x in &mut out {
                let n: f64 = StandardNormal.sample(&mut self.0);
                *x += std * n;
            }
            out
        }
    }

    fn to_body(e: [f64; 3], v: [f64; 3]) -> [f64; 3] {
        let (sf, cf) = e[0].sin_cos();
        let (st, ct) = e[1].sin_cos();
        let (sp, cp) = e[2].sin_cos();
        let r = [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ];
        let mut out = [0.0; 3];
        for (j, o) in out.iter_mut().enumerate() {
            *o = r[0][j] * v[0] + r[1][j] * v[1] + r[2][j] * v[2];
        }
        out
    }

    /// One reading: (state [pos, vel, euler, rates] or None, imu [f, ω] or None, swing).
    pub type Reading = (
        Option<[[f64; 3]; 4]>,
        Option<[[f64; 3]; 2]>,
        Option<[f64; 2]>,
    );

    pub struct Suite {
        p: SensorParams,
        g: f64,
        sched: [Schedule; 3],
        streams: [Stream; 3],
    }

    impl Suite {
        pub fn new(p: &SensorParams, seed: u64, g: f64) -> Self {
            Self {
                p: *p,
                g,
                sched: [
                    Schedule::new(p.state.rate_hz),
                    Schedule::new(p.imu.rate_hz),
                    Schedule::new(p.swing.rate_hz),
                ],
                streams: [
                    Stream::new(seed, 1),
                    Stream::new(seed, 2),
                    Stream::new(seed, 3),
                ],
            }
        }

        pub fn sample(&mut self, truth: &Truth) -> Reading {
            let t = truth.time_s;
            let p = self.p;
            let v = &truth.vehicle;
            let state = self.sched[0].due(t).then(|| {
                let mut s = [v.position_m, v.velocity_m_s, v.euler_rad, v.body_rate_rad_s];
                if p.noise_enabled && p.state.noise_enabled {
                    let n = &mut self.streams[0];
                    s[0] = n.perturb(s[0], p.state.position_std_m);
                    s[1] = n.perturb(s[1], p.state.velocity_std_m_s);
                    s[2] = n.perturb(s[2], p.state.attitude_std_rad);
                    s[3] = n.perturb(s[3], p.state.body_rate_std_rad_s);
                }
                s
            });
            let imu = self.sched[1].due(t).then(|| {
                let a = v.acceleration_m_s2;
                let mut f = to_body(v.euler_rad, [a[0], a[1], a[2] + self.g]);
                let mut w = v.body_rate_rad_s;
                if p.noise_enabled && p.imu.noise_enabled {
                    let n = &mut self.streams[1];
                    f = n.perturb(f, p.imu.accel_std_m_s2);
                    w = n.perturb(w, p.imu.gyro_std_rad_s);
                }
                [f, w]
            });
            let swing = self.sched[2].due(t).then(|| {
                let mut s = truth.payload.swing_rad;
                if p.noise_enabled && p.swing.noise_enabled {
                    let std = p.swing.angle_variance_rad2.max(0.0).sqrt();
                    s = self.streams[2].perturb(s, std);
                }
                s
            });
            (state, imu, swing)
        }
    }
}

/// A wandering, tumbling truth (not a closed form the sensors could special-case).
fn truth_at(k: u64, dt: f64) -> Truth {
    let t = k as f64 * dt;
    let mut tr = Truth {
        time_s: t,
        ..Truth::default()
    };
    let v = &mut tr.vehicle;
    v.position_m = [
        3.0 * (0.3 * t).sin(),
        -2.0 + 0.1 * t,
        10.0 + (1.7 * t).cos(),
    ];
    v.velocity_m_s = [0.9 * (0.3 * t).cos(), 0.1, -1.7 * (1.7 * t).sin()];
    v.acceleration_m_s2 = [
        -0.27 * (0.3 * t).sin(),
        0.05 * (5.0 * t).sin(),
        -2.89 * (1.7 * t).cos(),
    ];
    v.euler_rad = [0.2 * (2.0 * t).sin(), -0.15 * (1.3 * t).cos(), 0.4 * t];
    v.body_rate_rad_s = [0.4 * (2.0 * t).cos(), 0.2 * (1.3 * t).sin(), 0.4];
    tr.payload.swing_rad = [0.1 * (2.9 * t).sin(), 0.5 * (3.7 * t).cos()];
    tr
}

fn bits3(v: [f64; 3]) -> [u64; 3] {
    v.map(f64::to_bits)
}

/// Compares the suite with the frozen sampler over `steps` calls every `dt`.
fn assert_identical(p: &SensorParams, seed: u64, g: f64, steps: u64, dt: f64) -> usize {
    let mut new = SensorSuite::with_gravity(p, seed, g);
    let mut old = legacy::Suite::new(p, seed, g);
    let mut compared = 0;
    for k in 0..steps {
        let truth = truth_at(k, dt);
        let r: SensorReadings = new.sample(&truth);
        let (state, imu, swing) = old.sample(&truth);
        assert!(r.mag.is_none() && r.baro.is_none() && r.gps.is_none() && r.mocap.is_none());
        match (r.state, state) {
            (Some(a), Some(b)) => {
                assert_eq!(bits3(a.position_m), bits3(b[0]), "state pos at step {k}");
                assert_eq!(bits3(a.velocity_m_s), bits3(b[1]));
                assert_eq!(bits3(a.euler_rad), bits3(b[2]));
                assert_eq!(bits3(a.body_rate_rad_s), bits3(b[3]));
                assert_eq!(a.time_s.to_bits(), truth.time_s.to_bits());
                compared += 1;
            }
            (None, None) => {}
            other => panic!("state schedule differs at step {k}: {other:?}"),
        }
        match (r.imu, imu) {
            (Some(a), Some(b)) => {
                assert_eq!(bits3(a.specific_force_m_s2), bits3(b[0]), "imu at step {k}");
                assert_eq!(bits3(a.angular_rate_rad_s), bits3(b[1]));
                compared += 1;
            }
            (None, None) => {}
            other => panic!("imu schedule differs at step {k}: {other:?}"),
        }
        match (r.swing, swing) {
            (Some(a), Some(b)) => {
                assert_eq!(a.swing_rad.map(f64::to_bits), b.map(f64::to_bits));
                compared += 1;
            }
            (None, None) => {}
            other => panic!("swing schedule differs at step {k}: {other:?}"),
        }
    }
    compared
}

#[test]
fn ideal_profile_is_the_default_sensor_set() {
    // Given the embedded `ideal.toml`, When parsed, Then it is exactly SensorParams::default()
    let ideal = SensingProfile::Ideal.sensor_params().unwrap();
    assert_eq!(ideal, SensorParams::default());
    assert_eq!(PlantConfig::default().sensors, ideal);
}

#[test]
fn ideal_is_bit_identical_to_the_earlier_sampler() {
    let ideal = SensingProfile::Ideal.sensor_params().unwrap();
    // Legacy noise on (IMU and swing noisy, state exact), 20 s at 1 kHz physics.
    let n = assert_identical(&ideal, 7, 9.81, 20_000, 1e-3);
    assert_eq!(n, 5000 + 5000 + 2000);
    // Legacy noise off (the paper's cases): everything exact.
    let mut off = ideal;
    off.noise_enabled = false;
    assert_identical(&off, 7, 9.81, 5_000, 1e-3);
    // The state sensor's own noise on, another g, another seed, a 2 kHz physics step.
    let mut state_noisy = ideal;
    state_noisy.state.noise_enabled = true;
    assert_identical(&state_noisy, 123, 9.80665, 10_000, 5e-4);
    // Calls once per 4 ms control tick (the closed loops' pattern) at 500 Hz rates.
    let mut fast = ideal;
    fast.state.rate_hz = 500.0;
    fast.imu.rate_hz = 500.0;
    assert_identical(&fast, 1, 9.81, 5_000, 2e-3);
}

#[test]
fn ideal_through_the_plant_configuration_is_bit_identical_too() {
    // Given a scenario-like [plant] table with sensor overrides resolved on `ideal`
    let text = "seed = 5\n[sensors.imu]\naccel_std_m_s2 = 0.2\n[sensors.swing]\nrate_hz = 50.0\n";
    let cfg =
        PlantConfig::from_toml_str_with_sensing(text, "t.toml", SensingProfile::Ideal).unwrap();
    assert_eq!(cfg.sensors.imu.accel_std_m_s2, 0.2);
    // Then the suite is the earlier sampler with those settings
    assert_identical(&cfg.sensors, cfg.seed, 9.81, 4_000, 1e-3);
}
