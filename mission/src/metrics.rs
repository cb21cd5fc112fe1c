//! # Run metrics (`metrics.json`): settling times, peaks, IAE, RMS per time window
//!
//! Input: the trace ([`TraceRow`]s, one per control tick, paper frames, SI units) and the
//! scenario's windows (`[[metrics.window]]`: name, start_s, end_s). Output: [`Metrics`],
//! serialised as `metrics.json`; angles in **degrees** there (the user-facing edge), lengths
//! in m, times in s, the total disturbance in m/s².
//!
//! Definitions (a window holds the samples with start_s ≤ t < end_s):
//! - swing angle = the cable's angle from vertical, acos(cos θ_l · cos φ_l) (eq. 2: the
//!   payload hangs at l·(−cos θ_l sin φ_l, sin θ_l, −cos θ_l cos φ_l) from the vehicle).
//! - a settle time is measured from the window start: the time of the first sample after
//!   the last sample that violates the bound (|value| ≥ bound), so that the value stays below
//!   the bound for the rest of the window. 0 if it is always below; `null` if the last
//!   sample of the window still violates it (never settles by the window end).
//! - `x_settle_2pct_s`, `z_settle_2pct_s`: |position error| below 2 % of its peak in the
//!   window (0 when the error is identically 0).
//! - `swing_iae_deg_s`: ∫|swing angle| dt by the trapezoid rule, deg·s.
//! - `td_z_final`: mean TD_z over the window's last 5 s (the whole window if shorter);
//!   `td_z_settle_1pct_s`: after which |TD_z + g| < 0.01·g. Both only for ADRC (`null` for
//!   PBC, whose loop does not use the ESO), as the issue specifies.
//!
//! Unknown values are `null` (Option), never 0 — e.g. an empty window, or a quantity that
//! contains NaN (a diverged run).

use serde::Serialize;

use crate::trace::TraceRow;

/// A named time window [start_s, end_s).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Window {
    /// Window name (e.g. `all`, `cruise`, `stop`).
    pub name: String,
    /// Start time (inclusive), s.
    pub start_s: f64,
    /// End time (exclusive), s.
    pub end_s: f64,
}

/// The metrics of one window. Angles in degrees.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowMetrics {
    pub name: String,
    pub start_s: f64,
    pub end_s: f64,
    /// Time from the window start after which the swing angle stays below 2°, s.
    pub swing_settle_2deg_s: Option<f64>,
    /// Time from the window start after which the swing angle stays below 0.5°, s.
    pub swing_settle_0p5deg_s: Option<f64>,
    /// Largest swing angle in the window, deg.
    pub swing_peak_deg: Option<f64>,
    /// Integral of the swing angle over the window, deg·s.
    pub swing_iae_deg_s: Option<f64>,
    /// Largest |x − x_d|, m.
    pub x_peak_err_m: Option<f64>,
    /// Largest |z − z_d|, m.
    pub z_peak_err_m: Option<f64>,
    /// Time after which |x − x_d| stays below 2 % of `x_peak_err_m`, s.
    pub x_settle_2pct_s: Option<f64>,
    /// Time after which |z − z_d| stays below 2 % of `z_peak_err_m`, s.
    pub z_settle_2pct_s: Option<f64>,
    /// RMS pitch θ, deg.
    pub pitch_rms_deg: Option<f64>,
    /// Largest |θ|, deg.
    pub pitch_peak_deg: Option<f64>,
    /// Mean TD_z over the window's last 5 s, m/s² (ADRC only).
    pub td_z_final: Option<f64>,
    /// Time after which |TD_z + g| < 0.01·g, s (ADRC only).
    pub td_z_settle_1pct_s: Option<f64>,
}

impl WindowMetrics {
    /// For a window the trace stops inside (the plant could not continue): settle times and
    /// the final TD_z are unknown (`null`); peaks, IAE and RMS cover the part that ran.
    pub fn mark_incomplete(&mut self) {
        self.swing_settle_2deg_s = None;
        self.swing_settle_0p5deg_s = None;
        self.x_settle_2pct_s = None;
        self.z_settle_2pct_s = None;
        self.td_z_final = None;
        self.td_z_settle_1pct_s = None;
    }
}

/// The whole `metrics.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Scenario name.
    pub scenario: String,
    /// `adrc` or `pbc`.
    pub controller: String,
    /// `full` or `longitudinal`.
    pub model: String,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// One entry per scenario window, in file order.
    pub windows: Vec<WindowMetrics>,
    /// Estimation errors over the run, when an estimator flew it (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimation: Option<EstimationMetrics>,
}

/// Estimation errors (estimate − truth) over every tick the filter ran.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EstimationMetrics {
    /// Ticks evaluated.
    pub samples: usize,
    /// Horizontal position error RMS, m.
    pub horizontal_position_rms_m: f64,
    /// Vertical position error RMS, m.
    pub vertical_position_rms_m: f64,
    /// Velocity error RMS (3-D), m/s.
    pub velocity_rms_m_s: f64,
    /// Tilt error RMS (angle between the estimated and true vertical in the body), deg.
    pub tilt_rms_deg: f64,
    /// Yaw error RMS, deg.
    pub yaw_rms_deg: f64,
    /// Largest horizontal position error, m.
    pub horizontal_position_max_m: f64,
}

/// The tilt error between two attitudes [φ, θ, ψ]: the angle between their body-frame
/// verticals (third row of R = Rz·Ry·Rx: [−sin θ, cos θ sin φ, cos θ cos φ]), rad — a
/// heading error does not enter it.
pub fn tilt_error_rad(est: [f64; 3], truth: [f64; 3]) -> f64 {
    let up = |e: [f64; 3]| {
        let (sf, cf) = e[0].sin_cos();
        let (st, ct) = e[1].sin_cos();
        [-st, ct * sf, ct * cf]
    };
    let (a, b) = (up(est), up(truth));
    (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
        .clamp(-1.0, 1.0)
        .acos()
}

/// An angle wrapped into (−π, π].
fn wrap_angle(a: f64) -> f64 {
    let d = a.rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// Estimation errors of the rows with a finite estimate (None when there are none).
pub fn estimation_metrics(rows: &[TraceRow]) -> Option<EstimationMetrics> {
    let mut n = 0usize;
    let (mut h2, mut v2, mut vel2, mut t2, mut y2, mut hmax) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0f64);
    for r in rows {
        let Some(e) = &r.estimate else { continue };
        let finite = e
            .position_m
            .iter()
            .chain(&e.velocity_m_s)
            .chain(&e.euler_rad)
            .all(|v| v.is_finite());
        if !finite {
            continue;
        }
        let h = (e.position_m[0] - r.position_m[0]).hypot(e.position_m[1] - r.position_m[1]);
        let dz = e.position_m[2] - r.position_m[2];
        let dv: f64 = (0..3)
            .map(|i| (e.velocity_m_s[i] - e.true_velocity_m_s[i]).powi(2))
            .sum();
        let tilt = tilt_error_rad(e.euler_rad, r.euler_rad);
        let yaw = wrap_angle(e.euler_rad[2] - r.euler_rad[2]);
        n += 1;
        h2 += h * h;
        v2 += dz * dz;
        vel2 += dv;
        t2 += tilt * tilt;
        y2 += yaw * yaw;
        hmax = hmax.max(h);
    }
    (n > 0).then(|| {
        let k = n as f64;
        EstimationMetrics {
            samples: n,
            horizontal_position_rms_m: (h2 / k).sqrt(),
            vertical_position_rms_m: (v2 / k).sqrt(),
            velocity_rms_m_s: (vel2 / k).sqrt(),
            tilt_rms_deg: (t2 / k).sqrt().to_degrees(),
            yaw_rms_deg: (y2 / k).sqrt().to_degrees(),
            horizontal_position_max_m: hmax,
        }
    })
}

/// What [`compute`] needs besides the trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricOptions {
    /// Emit the TD_z fields (ADRC runs).
    pub include_td: bool,
    /// Gravitational acceleration g, m/s² (for the TD_z bound).
    pub gravity_m_s2: f64,
}

/// Length of the `td_z_final` averaging interval, s.
pub const TD_FINAL_SPAN_S: f64 = 5.0;

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The swing angle from vertical, rad: acos(cos θ_l · cos φ_l).
pub fn swing_angle_rad(theta_l: f64, phi_l: f64) -> f64 {
    (theta_l.cos() * phi_l.cos()).clamp(-1.0, 1.0).acos()
}

/// Settle time of `values` (sampled at `times`, ascending) against `bound`, measured from
/// `start_s`: the time of the first sample after the last one with |v| ≥ bound. `Some(0)` if
/// none violates, `None` if the last sample violates, the slices are empty, or a value is NaN.
pub fn settle_time(times: &[f64], values: &[f64], bound: f64, start_s: f64) -> Option<f64> {
    if times.is_empty() || times.len() != values.len() || values.iter().any(|v| v.is_nan()) {
        return None;
    }
    match values.iter().rposition(|v| v.abs() >= bound) {
        None => Some(0.0),
        Some(i) if i + 1 == values.len() => None,
        Some(i) => Some(times[i + 1] - start_s),
    }
}

/// Largest |v|; `None` if empty or any value is NaN.
pub fn peak_abs(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    finite(values.iter().fold(0.0_f64, |m, v| {
        if v.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(v.abs())
        }
    }))
}

/// Root mean square; `None` if empty or non-finite.
pub fn rms(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    finite((values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt())
}

/// Arithmetic mean; `None` if empty or non-finite.
pub fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    finite(values.iter().sum::<f64>() / values.len() as f64)
}

/// ∫|v| dt by the trapezoid rule over the samples; `None` if fewer than 2 or non-finite.
pub fn integral_abs(times: &[f64], values: &[f64]) -> Option<f64> {
    if times.len() < 2 || times.len() != values.len() {
        return None;
    }
    let s: f64 = times
        .windows(2)
        .zip(values.windows(2))
        .map(|(t, v)| 0.5 * (v[0].abs() + v[1].abs()) * (t[1] - t[0]))
        .sum();
    finite(s)
}

/// Settle time of an error against 2 % of its own peak (0 when the error is identically 0).
pub fn settle_pct_of_peak(times: &[f64], err: &[f64], pct: f64, start_s: f64) -> Option<f64> {
    let peak = peak_abs(err)?;
    if peak == 0.0 {
        return Some(0.0);
    }
    settle_time(times, err, pct * peak, start_s)
}

/// The metrics of one window of `rows`.
pub fn window_metrics(rows: &[TraceRow], w: &Window, opt: &MetricOptions) -> WindowMetrics {
    let sel: Vec<&TraceRow> = rows
        .iter()
        .filter(|r| r.time_s >= w.start_s && r.time_s < w.end_s)
        .collect();
    let t: Vec<f64> = sel.iter().map(|r| r.time_s).collect();
    let swing_deg: Vec<f64> = sel
        .iter()
        .map(|r| swing_angle_rad(r.swing_rad[0], r.swing_rad[1]).to_degrees())
        .collect();
    let ex: Vec<f64> = sel
        .iter()
        .map(|r| r.position_m[0] - r.setpoint_m[0])
        .collect();
    let ez: Vec<f64> = sel
        .iter()
        .map(|r| r.position_m[2] - r.setpoint_m[2])
        .collect();
    let pitch_deg: Vec<f64> = sel.iter().map(|r| r.euler_rad[1].to_degrees()).collect();

    let (td_z_final, td_z_settle_1pct_s) = if opt.include_td {
        let g = opt.gravity_m_s2;
        // Over MAVLink the first ticks can precede the first TD sample (the stream's rate
        // is raised while the run starts): an unknown disturbance before the first sample
        // counts as not settled (out of band), a NaN later still makes the figure null.
        let first_known = sel
            .iter()
            .position(|r| !r.total_disturbance_m_s2[2].is_nan())
            .unwrap_or(sel.len());
        let td_err: Vec<f64> = sel
            .iter()
            .enumerate()
            .map(|(i, r)| {
                if i < first_known {
                    f64::INFINITY
                } else {
                    r.total_disturbance_m_s2[2] + g
                }
            })
            .collect();
        let settle = settle_time(&t, &td_err, 0.01 * g, w.start_s);
        // The last TD_FINAL_SPAN_S of the window (or all of it when shorter).
        let from = (w.end_s - TD_FINAL_SPAN_S).max(w.start_s);
        let tail: Vec<f64> = sel
            .iter()
            .filter(|r| r.time_s >= from)
            .map(|r| r.total_disturbance_m_s2[2])
            .collect();
        (mean(&tail), settle)
    } else {
        (None, None)
    };

    WindowMetrics {
        name: w.name.clone(),
        start_s: w.start_s,
        end_s: w.end_s,
        swing_settle_2deg_s: settle_time(&t, &swing_deg, 2.0, w.start_s),
        swing_settle_0p5deg_s: settle_time(&t, &swing_deg, 0.5, w.start_s),
        swing_peak_deg: peak_abs(&swing_deg),
        swing_iae_deg_s: integral_abs(&t, &swing_deg),
        x_peak_err_m: peak_abs(&ex),
        z_peak_err_m: peak_abs(&ez),
        x_settle_2pct_s: settle_pct_of_peak(&t, &ex, 0.02, w.start_s),
        z_settle_2pct_s: settle_pct_of_peak(&t, &ez, 0.02, w.start_s),
        pitch_rms_deg: rms(&pitch_deg),
        pitch_peak_deg: peak_abs(&pitch_deg),
        td_z_final,
        td_z_settle_1pct_s,
    }
}

/// Identification of a run, copied into `metrics.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLabel {
    pub scenario: String,
    pub controller: String,
    pub model: String,
    pub rate_hz: f64,
}

/// All windows of a run.
pub fn compute(
    rows: &[TraceRow],
    windows: &[Window],
    label: &RunLabel,
    opt: &MetricOptions,
) -> Metrics {
    Metrics {
        scenario: label.scenario.clone(),
        controller: label.controller.clone(),
        model: label.model.clone(),
        rate_hz: label.rate_hz,
        windows: windows
            .iter()
            .map(|w| window_metrics(rows, w, opt))
            .collect(),
        estimation: estimation_metrics(rows),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 * dt).collect()
    }

    #[test]
    fn settle_time_of_an_exponential_is_its_log() {
        // Given v = 10·e^(−t) sampled at 1 kHz for 10 s, When settling to 1,
        // Then t_s = ln 10 within one sample.
        let t = grid(10_000, 1e-3);
        let v: Vec<f64> = t.iter().map(|t| 10.0 * (-t).exp()).collect();
        let ts = settle_time(&t, &v, 1.0, 0.0).unwrap();
        assert!((ts - 10f64.ln()).abs() <= 1e-3, "{ts}");
        // Measured from a later window start the time shifts.
        let ts2 = settle_time(&t[1000..], &v[1000..], 1.0, 1.0).unwrap();
        assert!((ts2 - (10f64.ln() - 1.0)).abs() <= 1e-3, "{ts2}");
    }

    #[test]
    fn settle_time_of_a_decaying_oscillation_uses_the_last_excursion() {
        // Given v = e^(−t/2)·cos(2πt): its crests are at t = k/2 with height e^(−k/4), and
        // e^(−k/4) ≥ 0.1 → k ≤ 9.21, so the last crest above 0.1 is k = 9 at t = 4.5 s.
        // When settling to 0.1, Then the answer is where |v| falls through 0.1 after that
        // crest: the root of e^(−t/2)·|cos 2πt| = 0.1 in (4.5, 4.75), found by bisection.
        let f = |t: f64| (-t / 2.0).exp() * (2.0 * std::f64::consts::PI * t).cos().abs() - 0.1;
        let (mut lo, mut hi) = (4.5, 4.75);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let t = grid(20_000, 1e-3);
        let v: Vec<f64> = t.iter().map(|&t| f(t) + 0.1).collect();
        let ts = settle_time(&t, &v, 0.1, 0.0).unwrap();
        assert!(ts >= lo && ts - lo <= 1e-3, "{ts} vs root {lo}");
    }

    #[test]
    fn settle_time_edge_cases() {
        let t = [0.0, 1.0, 2.0];
        assert_eq!(settle_time(&t, &[0.1, 0.2, 0.1], 1.0, 0.0), Some(0.0));
        assert_eq!(settle_time(&t, &[0.1, 0.2, 5.0], 1.0, 0.0), None);
        assert_eq!(settle_time(&t, &[5.0, 0.2, 0.1], 1.0, 0.0), Some(1.0));
        assert_eq!(settle_time(&t, &[5.0, f64::NAN, 0.1], 1.0, 0.0), None);
        assert_eq!(settle_time(&[], &[], 1.0, 0.0), None);
    }

    #[test]
    fn peak_rms_mean_iae_of_a_sine() {
        // Given v = A sin(2π f t) over whole periods: peak A, RMS A/√2, mean 0,
        // ∫|v| = 2A/π per unit time.
        let a = 3.0;
        let t = grid(100_001, 1e-4); // 10 s, 10 periods at 1 Hz
        let v: Vec<f64> = t
            .iter()
            .map(|t| a * (2.0 * std::f64::consts::PI * t).sin())
            .collect();
        assert!((peak_abs(&v).unwrap() - a).abs() < 1e-6);
        assert!((rms(&v).unwrap() - a / 2f64.sqrt()).abs() < 1e-4);
        assert!(mean(&v).unwrap().abs() < 1e-4);
        let iae = integral_abs(&t, &v).unwrap();
        assert!(
            (iae - 10.0 * 2.0 * a / std::f64::consts::PI).abs() < 1e-4,
            "{iae}"
        );
        assert_eq!(peak_abs(&[]), None);
        assert_eq!(rms(&[1.0, f64::INFINITY]), None);
    }

    #[test]
    fn swing_angle_is_the_angle_from_vertical() {
        // Pure longitudinal or pure lateral swing: the angle itself.
        let d = 30f64.to_radians();
        assert!((swing_angle_rad(0.0, d) - d).abs() < 1e-12);
        assert!((swing_angle_rad(-d, 0.0) - d).abs() < 1e-12);
        // Both at 45°: cos = 1/2 → 60°.
        let q = 45f64.to_radians();
        assert!((swing_angle_rad(q, q).to_degrees() - 60.0).abs() < 1e-9);
    }

    fn synthetic_rows() -> Vec<TraceRow> {
        // 20 s at 100 Hz: swing φ_l = 10°·e^(−t), x error 0.5·e^(−t/2), z error 0,
        // pitch 1° constant, TD_z = −g·(1 + e^(−t)).
        let g = 9.81;
        (0..2000)
            .map(|i| {
                let t = i as f64 * 0.01;
                TraceRow {
                    time_s: t,
                    position_m: [0.5 * (-t / 2.0).exp(), 0.0, 10.0],
                    setpoint_m: [0.0, 0.0, 10.0],
                    swing_rad: [0.0, 10f64.to_radians() * (-t).exp()],
                    euler_rad: [0.0, 1f64.to_radians(), 0.0],
                    total_disturbance_m_s2: [0.0, 0.0, -g * (1.0 + (-t).exp())],
                    ..Default::default()
                }
            })
            .collect()
    }

    #[test]
    fn window_metrics_on_known_signals() {
        let rows = synthetic_rows();
        let w = Window {
            name: "all".into(),
            start_s: 0.0,
            end_s: 20.0,
        };
        let opt = MetricOptions {
            include_td: true,
            gravity_m_s2: 9.81,
        };
        let m = window_metrics(&rows, &w, &opt);
        let close = |a: Option<f64>, b: f64, tol: f64| {
            let a = a.expect("value");
            assert!((a - b).abs() <= tol, "{a} vs {b}");
        };
        // 10 e^(−t) < 2 after ln 5; < 0.5 after ln 20; peak 10; IAE 10(1 − e^(−20)).
        close(m.swing_settle_2deg_s, 5f64.ln(), 0.011);
        close(m.swing_settle_0p5deg_s, 20f64.ln(), 0.011);
        close(m.swing_peak_deg, 10.0, 1e-9);
        close(m.swing_iae_deg_s, 10.0, 1e-3);
        // x error below 2 % of its peak 0.5 after 2 ln 50.
        close(m.x_peak_err_m, 0.5, 1e-12);
        close(m.x_settle_2pct_s, 2.0 * 50f64.ln(), 0.011);
        // z error identically zero: settled at once.
        close(m.z_peak_err_m, 0.0, 0.0);
        close(m.z_settle_2pct_s, 0.0, 0.0);
        close(m.pitch_rms_deg, 1.0, 1e-9);
        close(m.pitch_peak_deg, 1.0, 1e-9);
        // |TD_z + g| = g e^(−t) < 0.01 g after ln 100; tail mean ≈ −g.
        close(m.td_z_settle_1pct_s, 100f64.ln(), 0.011);
        close(m.td_z_final, -9.81, 1e-4);
    }

    #[test]
    fn later_window_is_measured_from_its_start_and_pbc_has_no_td() {
        let rows = synthetic_rows();
        let w = Window {
            name: "late".into(),
            start_s: 1.0,
            end_s: 20.0,
        };
        let opt = MetricOptions {
            include_td: false,
            gravity_m_s2: 9.81,
        };
        let m = window_metrics(&rows, &w, &opt);
        let ts = m.swing_settle_2deg_s.unwrap();
        assert!((ts - (5f64.ln() - 1.0)).abs() <= 0.011, "{ts}");
        assert_eq!(m.td_z_final, None);
        assert_eq!(m.td_z_settle_1pct_s, None);
        // And JSON shows null for them, not 0.
        let json = serde_json::to_string(&m).unwrap();
        assert!(json.contains("\"td_z_final\":null"), "{json}");
    }

    #[test]
    fn empty_window_gives_nulls() {
        let rows = synthetic_rows();
        let w = Window {
            name: "none".into(),
            start_s: 100.0,
            end_s: 200.0,
        };
        let opt = MetricOptions {
            include_td: true,
            gravity_m_s2: 9.81,
        };
        let m = window_metrics(&rows, &w, &opt);
        assert_eq!(m.swing_peak_deg, None);
        assert_eq!(m.swing_settle_2deg_s, None);
        assert_eq!(m.td_z_final, None);
    }
}
