//! Test utility (not in the product) for the EKF-in-the-loop tests (`ekf_accuracy`,
//! `ekf_closed_loop`): seeded scenarios, estimation-error sums pooled over runs, and a
//! small two-thread map for seed sweeps.
//!
//! Inputs: a scenario name (`case1`, `case2`, `survey`), a seed (the plant's noise seed,
//! `[plant] seed`), optional TOML appended to the scenario. Outputs: [`Scenario`]s and
//! [`ErrorSums`] (estimate − truth, SI units; angles rad inside, degrees in the figures).

#![allow(dead_code)] // each test binary uses a part of it

use mission::metrics::tilt_error_rad;
use mission::scenario::{self, Scenario};
use mission::trace::TraceRow;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// `name`'s scenario file with `[plant] seed = seed` and `extra` appended (e.g. a
/// `[[plant.disturbance.gps_dropouts]]` table).
pub fn seeded(name: &str, seed: u64, extra: &str) -> Scenario {
    let path = scenario::resolve(name).expect("scenario path");
    let text = std::fs::read_to_string(&path).expect("scenario text");
    assert!(text.contains("\n[plant]"), "{name}: no [plant] table");
    let text = text.replacen("\n[plant]", &format!("\n[plant]\nseed = {seed}"), 1) + extra;
    Scenario::from_toml_str(&text, path.to_str().expect("utf-8 path")).expect("scenario")
}

/// An angle wrapped into (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let d = a.rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// Sums of squared estimation errors (estimate − truth) over the samples of one or more
/// runs; pooled RMS = √(Σ e² / n) over every sample of every run.
#[derive(Debug, Clone, Copy, Default)]
pub struct ErrorSums {
    /// Samples with a finite estimate.
    pub n: usize,
    /// Rows with an estimate that had a non-finite value.
    pub non_finite: usize,
    /// Σ (x̂ − x)², Σ (ŷ − y)², Σ (ẑ − z)², m².
    pub pos2: [f64; 3],
    /// Σ |v̂ − v|² (3-D), m²/s².
    pub vel2: f64,
    /// Σ tilt², rad² (angle between the estimated and true body verticals).
    pub tilt2: f64,
    /// Σ (ψ̂ − ψ)², rad².
    pub yaw2: f64,
    /// Σ (φ̂ − φ)² + (θ̂ − θ)², rad².
    pub roll_pitch2: f64,
    /// Largest horizontal error, m.
    pub horizontal_max_m: f64,
}

impl ErrorSums {
    /// Adds the rows with `keep(row)` true.
    pub fn add(&mut self, rows: &[TraceRow], keep: impl Fn(&TraceRow) -> bool) {
        for r in rows.iter().filter(|r| keep(r)) {
            let Some(e) = &r.estimate else { continue };
            let values = e
                .position_m
                .iter()
                .chain(&e.velocity_m_s)
                .chain(&e.euler_rad);
            if !values.clone().all(|v| v.is_finite()) {
                self.non_finite += 1;
                continue;
            }
            let d: [f64; 3] = std::array::from_fn(|i| e.position_m[i] - r.position_m[i]);
            for (s, d) in self.pos2.iter_mut().zip(d) {
                *s += d * d;
            }
            self.vel2 += (0..3)
                .map(|i| (e.velocity_m_s[i] - e.true_velocity_m_s[i]).powi(2))
                .sum::<f64>();
            self.tilt2 += tilt_error_rad(e.euler_rad, r.euler_rad).powi(2);
            self.yaw2 += wrap_pi(e.euler_rad[2] - r.euler_rad[2]).powi(2);
            self.roll_pitch2 += wrap_pi(e.euler_rad[0] - r.euler_rad[0]).powi(2)
                + wrap_pi(e.euler_rad[1] - r.euler_rad[1]).powi(2);
            self.horizontal_max_m = self.horizontal_max_m.max(d[0].hypot(d[1]));
            self.n += 1;
        }
    }

    /// Pools `other` into `self`.
    pub fn merge(&mut self, other: &ErrorSums) {
        self.n += other.n;
        self.non_finite += other.non_finite;
        for i in 0..3 {
            self.pos2[i] += other.pos2[i];
        }
        self.vel2 += other.vel2;
        self.tilt2 += other.tilt2;
        self.yaw2 += other.yaw2;
        self.roll_pitch2 += other.roll_pitch2;
        self.horizontal_max_m = self.horizontal_max_m.max(other.horizontal_max_m);
    }

    fn k(&self) -> f64 {
        self.n.max(1) as f64
    }

    /// Horizontal position RMS per axis, √(Σ (dx² + dy²) / 2n), m: the quantity a per-axis
    /// σ (the simulator's `horizontal_std_m`) describes.
    pub fn horizontal_per_axis_rms_m(&self) -> f64 {
        ((self.pos2[0] + self.pos2[1]) / (2.0 * self.k())).sqrt()
    }

    /// Horizontal (radial) position RMS, √(Σ (dx² + dy²) / n), m.
    pub fn horizontal_radial_rms_m(&self) -> f64 {
        ((self.pos2[0] + self.pos2[1]) / self.k()).sqrt()
    }

    /// Per-axis position RMS [x, y, z], m.
    pub fn axis_rms_m(&self) -> [f64; 3] {
        self.pos2.map(|s| (s / self.k()).sqrt())
    }

    /// Velocity RMS (3-D norm), m/s.
    pub fn velocity_rms_m_s(&self) -> f64 {
        (self.vel2 / self.k()).sqrt()
    }

    /// Tilt RMS, deg.
    pub fn tilt_rms_deg(&self) -> f64 {
        (self.tilt2 / self.k()).sqrt().to_degrees()
    }

    /// Yaw RMS, deg.
    pub fn yaw_rms_deg(&self) -> f64 {
        (self.yaw2 / self.k()).sqrt().to_degrees()
    }

    /// Roll/pitch RMS per axis, deg.
    pub fn roll_pitch_rms_deg(&self) -> f64 {
        (self.roll_pitch2 / (2.0 * self.k())).sqrt().to_degrees()
    }

    /// One line of figures.
    pub fn line(&self) -> String {
        let a = self.axis_rms_m();
        format!(
            "n {:>7}  horiz/axis {:.3} m  horiz radial {:.3} m (max {:.2})  x {:.3} y {:.3} z {:.3} m  \
             vel {:.3} m/s  tilt {:.3}°  roll/pitch {:.3}°  yaw {:.3}°",
            self.n,
            self.horizontal_per_axis_rms_m(),
            self.horizontal_radial_rms_m(),
            self.horizontal_max_m,
            a[0],
            a[1],
            a[2],
            self.velocity_rms_m_s(),
            self.tilt_rms_deg(),
            self.roll_pitch_rms_deg(),
            self.yaw_rms_deg()
        )
    }
}

/// Worker threads for seed sweeps: `SLUNG_TEST_THREADS`, else 2 (the CI machine's cores).
pub fn threads() -> usize {
    std::env::var("SLUNG_TEST_THREADS")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(2)
}

/// `f` over `items` on [`threads`] threads; results in the items' order.
pub fn par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads().min(items.len().max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(i) else { break };
                let r = f(item);
                out.lock().expect("results")[i] = Some(r);
            });
        }
    });
    out.into_inner()
        .expect("results")
        .into_iter()
        .map(|r| r.expect("every item ran"))
        .collect()
}
