//! Sampled-data closed-loop stability of each ESO structure and discretisation at 250, 500
//! and 1000 Hz (ERRATA, "Discretising the ESO": check the closed loop, controller + plant,
//! not the observer alone).
//!
//! The loop per axis, linearised about hover, with the product's observers
//! (`Eso`, `ReducedEso`) and the ADRC law of `control/adrc.rs`:
//! - x, with the payload and the nested pitch loop of paper 3.3 (kinematic feed-forward,
//!   as in `outer_loops.rs`). Plant: the ERRATA closed-form longitudinal model linearised
//!   at hover (u1 = (m_Q + m_l)g, r = m_l/m_Q): ẍ = g[(1 + r)θ − rφ_l],
//!   φ̈_l = −(1 + r)(g/l)(φ_l − θ), θ̈ = τ/I, with τ held over the tick (zero-order hold,
//!   discretised exactly by the matrix exponential). At t_k: observer `update` with x_k
//!   (full) or v_k (reduced); u_0 = −k_p x − k_d v; θ_d = (u_0 − d̂)/g;
//!   ω_d = −λθ(θ − θ_d), ω̇_d = −λθ ω, τ/I = −λω(ω − ω_d) + ω̇_d; observer `predict` with
//!   g·θ_k (measured pitch, ERRATA). The payload's pull g·r(θ − φ_l) is part of the total
//!   disturbance. Gains: Table 5 (k_p 2, k_d 1, λθ 10, λω 5); Table 1 masses, l = 0.7 m.
//! - z: plant ż = v, v̇ = u (deviation from hover; the −g is a constant disturbance the
//!   observer holds), u = u_0 − d̂ held; `predict` with the applied u.
//!
//! The state of the loop between ticks is (plant state, observer prediction); the tick map
//! is linear in it, so its matrix is built column by column from unit states (the observer
//! set with `reset`, read back with `prediction`). Stability ⇔ spectral radius ρ < 1,
//! computed by repeated squaring (ρ = lim ‖M^k‖^(1/k), k = 2⁴⁰).

use autopilot::estimation::eso::{Eso, EsoDiscretisation, EsoStructure};
use autopilot::estimation::eso_reduced::ReducedEso;

const G: f64 = 9.81;
const KP: f64 = 2.0;
const KD: f64 = 1.0;
const LAMBDA_THETA: f64 = 10.0;
const LAMBDA_OMEGA: f64 = 5.0;
const MASS_RATIO: f64 = 0.5 / 1.2;
const CABLE_M: f64 = 0.7;
const RATES_HZ: [f64; 3] = [250.0, 500.0, 1000.0];
const METHODS: [EsoDiscretisation; 3] = [
    EsoDiscretisation::Current,
    EsoDiscretisation::Tustin,
    EsoDiscretisation::ForwardEuler,
];

#[derive(Debug, Clone, Copy, PartialEq)]
enum Axis {
    /// Horizontal, through the pitch loop.
    X,
    /// Vertical, thrust acts directly.
    Z,
}

#[derive(Debug, Clone)]
enum Observer {
    /// No observer: d̂ = 0 (the PD loop alone, for the separation check).
    None,
    Full(Eso),
    Reduced(ReducedEso),
}

impl Observer {
    fn new(structure: Option<EsoStructure>, omega: f64, t: f64, m: EsoDiscretisation) -> Self {
        match structure {
            None => Observer::None,
            Some(EsoStructure::Full) => Observer::Full(Eso::new(omega, t, m)),
            Some(EsoStructure::Reduced) => Observer::Reduced(ReducedEso::new(omega, t, m)),
        }
    }

    fn dim(&self) -> usize {
        match self {
            Observer::None => 0,
            Observer::Full(_) => 3,
            Observer::Reduced(_) => 2,
        }
    }

    fn set(&mut self, x: &[f64]) {
        match self {
            Observer::None => {}
            Observer::Full(e) => e.reset(x[0], x[1], x[2]),
            Observer::Reduced(e) => e.reset(x[0], x[1]),
        }
    }

    fn get(&self) -> Vec<f64> {
        match self {
            Observer::None => vec![],
            Observer::Full(e) => e.prediction().to_vec(),
            Observer::Reduced(e) => e.prediction().to_vec(),
        }
    }

    /// Correct with the measured position and velocity; returns d̂.
    fn update(&mut self, position: f64, velocity: f64) -> f64 {
        match self {
            Observer::None => 0.0,
            Observer::Full(e) => e.update(position)[2],
            Observer::Reduced(e) => e.update(velocity)[1],
        }
    }

    fn predict(&mut self, b_u: f64) {
        match self {
            Observer::None => {}
            Observer::Full(e) => e.predict(b_u),
            Observer::Reduced(e) => e.predict(b_u),
        }
    }
}

/// Zero-order-hold discretisation of the x plant [x, v, φ_l, φ̇_l, θ, ω] with input τ/I:
/// (Φ, Γ) from the exponential of the augmented matrix [[A, B], [0, 0]]·T (Taylor series;
/// ‖A·T‖ < 0.1 at the rates used, so 20 terms are exact to round-off).
fn x_plant_zoh(t: f64) -> (Matrix, Vec<f64>) {
    let (r, w2) = (MASS_RATIO, (1.0 + MASS_RATIO) * G / CABLE_M);
    let n = 7;
    let mut a = vec![vec![0.0; n]; n];
    a[0][1] = 1.0;
    a[1][2] = -G * r;
    a[1][4] = G * (1.0 + r);
    a[2][3] = 1.0;
    a[3][2] = -w2;
    a[3][4] = w2;
    a[4][5] = 1.0;
    a[5][6] = 1.0; // input τ/I, held (row 6 stays zero)
    for v in a.iter_mut().flatten() {
        *v *= t;
    }
    let mut e = vec![vec![0.0; n]; n];
    let mut term = vec![vec![0.0; n]; n];
    for i in 0..n {
        e[i][i] = 1.0;
        term[i][i] = 1.0;
    }
    for k in 1..20 {
        term = mat_mul(&term, &a);
        for v in term.iter_mut().flatten() {
            *v /= k as f64;
        }
        for i in 0..n {
            for j in 0..n {
                e[i][j] += term[i][j];
            }
        }
    }
    let phi = (0..6).map(|i| e[i][..6].to_vec()).collect();
    let gamma = (0..6).map(|i| e[i][6]).collect();
    (phi, gamma)
}

/// One control tick of the linearised loop: `plant` is [x, v, φ_l, φ̇_l, θ, ω] (X) or
/// [z, v] (Z); `zoh` the x plant's discretisation.
fn tick(axis: Axis, plant: &mut [f64], obs: &mut Observer, t: f64, zoh: &(Matrix, Vec<f64>)) {
    let (p, v) = (plant[0], plant[1]);
    let d_hat = obs.update(p, v);
    let u0 = -KP * p - KD * v;
    match axis {
        Axis::X => {
            let (th, w) = (plant[4], plant[5]);
            let th_d = (u0 - d_hat) / G;
            let w_d = -LAMBDA_THETA * (th - th_d);
            let wdot_d = -LAMBDA_THETA * w;
            let a = -LAMBDA_OMEGA * (w - w_d) + wdot_d; // τ/I, held
            obs.predict(G * th);
            let (phi, gamma) = zoh;
            let old = plant.to_vec();
            for i in 0..6 {
                plant[i] = (0..6).map(|j| phi[i][j] * old[j]).sum::<f64>() + gamma[i] * a;
            }
        }
        Axis::Z => {
            let u = u0 - d_hat;
            obs.predict(u);
            plant[0] = p + v * t + u * t * t / 2.0;
            plant[1] = v + u * t;
        }
    }
}

type Matrix = Vec<Vec<f64>>;

/// The closed-loop transition matrix of one tick.
fn closed_loop_matrix(axis: Axis, obs: &Observer, t: f64) -> Matrix {
    let np = match axis {
        Axis::X => 6,
        Axis::Z => 2,
    };
    let zoh = x_plant_zoh(t);
    let n = np + obs.dim();
    let mut m = vec![vec![0.0; n]; n];
    for j in 0..n {
        let mut x = vec![0.0; n];
        x[j] = 1.0;
        let mut plant = x[..np].to_vec();
        let mut o = obs.clone();
        o.set(&x[np..]);
        tick(axis, &mut plant, &mut o, t, &zoh);
        let next: Vec<f64> = plant.into_iter().chain(o.get()).collect();
        for i in 0..n {
            m[i][j] = next[i];
        }
    }
    m
}

fn mat_mul(a: &Matrix, b: &Matrix) -> Matrix {
    let n = a.len();
    let mut c = vec![vec![0.0; n]; n];
    for i in 0..n {
        for k in 0..n {
            if a[i][k] != 0.0 {
                for j in 0..n {
                    c[i][j] += a[i][k] * b[k][j];
                }
            }
        }
    }
    c
}

fn max_norm(a: &Matrix) -> f64 {
    a.iter()
        .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Spectral radius by repeated squaring with normalisation: log ρ = lim log‖M^k‖ / k.
fn spectral_radius(m: &Matrix) -> f64 {
    let mut b = m.clone();
    let mut log_norm = 0.0; // log ‖M^(2^s)‖
    let s0 = max_norm(&b);
    for v in b.iter_mut().flatten() {
        *v /= s0;
    }
    log_norm += s0.ln();
    let mut k = 1.0_f64;
    for _ in 0..40 {
        let sq = mat_mul(&b, &b);
        let s = max_norm(&sq);
        if s == 0.0 {
            return 0.0; // nilpotent
        }
        b = sq;
        for v in b.iter_mut().flatten() {
            *v /= s;
        }
        log_norm = 2.0 * log_norm + s.ln();
        k *= 2.0;
    }
    (log_norm / k).exp()
}

fn rho(axis: Axis, s: Option<EsoStructure>, m: EsoDiscretisation, omega: f64, rate: f64) -> f64 {
    let t = 1.0 / rate;
    spectral_radius(&closed_loop_matrix(axis, &Observer::new(s, omega, t, m), t))
}

#[test]
fn spectral_radius_matches_known_matrices() {
    // A rotation scaled by 0.9, a Jordan block at 0.999, and an unstable 1.01 pole.
    let c = (0.3f64).cos() * 0.9;
    let s = (0.3f64).sin() * 0.9;
    let rot = vec![vec![c, -s], vec![s, c]];
    assert!((spectral_radius(&rot) - 0.9).abs() < 1e-9);
    let jordan = vec![
        vec![0.999, 1.0, 0.0],
        vec![0.0, 0.999, 1.0],
        vec![0.0, 0.0, 0.999],
    ];
    assert!((spectral_radius(&jordan) - 0.999).abs() < 1e-9);
    let unstable = vec![vec![1.01, 5.0], vec![0.0, 0.2]];
    assert!((spectral_radius(&unstable) - 1.01).abs() < 1e-9);
}

#[test]
fn paper_full_eso_at_1000_rad_s_is_stable_with_current_and_tustin_only() {
    // Given the paper's observer (full, Ω = 1000 rad/s) in the sampled closed loop
    for rate in RATES_HZ {
        for axis in [Axis::X, Axis::Z] {
            let full = Some(EsoStructure::Full);
            let cur = rho(axis, full, EsoDiscretisation::Current, 1000.0, rate);
            let tus = rho(axis, full, EsoDiscretisation::Tustin, 1000.0, rate);
            let eul = rho(axis, full, EsoDiscretisation::ForwardEuler, 1000.0, rate);
            println!("full Ω=1000 {axis:?} {rate} Hz: ρ current {cur:.6}, Tustin {tus:.6}, Euler {eul:.6}");
            // Then the current and Tustin forms are stable at every rate
            assert!(cur < 1.0 && tus < 1.0, "{axis:?} {rate} Hz: {cur} {tus}");
            // and forward Euler only at 1 kHz (ERRATA: closed loop stable above ≈ 954 Hz)
            assert_eq!(
                eul < 1.0,
                rate >= 1000.0,
                "{axis:?} {rate} Hz Euler ρ {eul}"
            );
        }
    }
}

#[test]
fn forward_euler_threshold_lies_between_500_hz_and_1_khz() {
    // Given the full ESO at Ω = 1000 rad/s with forward Euler on the x loop
    let stable = |rate: f64| {
        rho(
            Axis::X,
            Some(EsoStructure::Full),
            EsoDiscretisation::ForwardEuler,
            1000.0,
            rate,
        ) < 1.0
    };
    // When the lowest stable rate is bisected between 500 Hz and 1 kHz
    let (mut lo, mut hi) = (500.0, 1000.0);
    assert!(!stable(lo) && stable(hi));
    while hi - lo > 0.5 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    println!("forward-Euler full ESO, Ω = 1000 rad/s: closed loop stable above {hi:.1} Hz");
    // Then it lies between the ERRATA's unstable 500 Hz and stable 1 kHz. (On this
    // linearised x–z loop the threshold is ≈ 503 Hz, just above the observer's own ΩT < 2;
    // the ERRATA quotes ≈ 954 Hz, from a loop we do not reproduce here.)
    assert!(hi > 500.0 && hi < 1000.0, "threshold {hi} Hz");
}

#[test]
fn both_structures_are_stable_over_the_whole_bandwidth_range_with_current_and_tustin() {
    // Given either structure anywhere in ESO_OMEGA_XY's range [10, 1000] rad/s (x) and
    // ESO_OMEGA_Z's [1, 1000] rad/s (z)
    for rate in RATES_HZ {
        for s in [EsoStructure::Full, EsoStructure::Reduced] {
            for m in [EsoDiscretisation::Current, EsoDiscretisation::Tustin] {
                for omega in [10.0, 20.0, 50.0, 100.0, 300.0, 1000.0] {
                    let r = rho(Axis::X, Some(s), m, omega, rate);
                    // Then the sampled closed loop is stable
                    assert!(r < 1.0, "X {s:?} {m:?} Ω {omega} {rate} Hz: ρ {r}");
                }
                for omega in [1.0, 5.0, 20.0, 100.0, 1000.0] {
                    let r = rho(Axis::Z, Some(s), m, omega, rate);
                    assert!(r < 1.0, "Z {s:?} {m:?} Ω {omega} {rate} Hz: ρ {r}");
                }
            }
        }
    }
}

#[test]
fn horizontal_bandwidth_below_the_swing_frequency_destabilises_the_loop() {
    // Given an x observer slower than the payload's swing (4.46 rad/s): its estimate of the
    // payload's pull lags so much that the swing mode loses its damping (ADRC damps the
    // swing only through the fast rejection of that pull and the pitch loop's lag).
    // This is why ESO_OMEGA_XY starts at 10 rad/s.
    for rate in RATES_HZ {
        for s in [EsoStructure::Full, EsoStructure::Reduced] {
            let r = rho(Axis::X, Some(s), EsoDiscretisation::Current, 2.0, rate);
            assert!(r > 1.0, "{s:?} Ω 2 rad/s {rate} Hz: ρ {r}");
        }
    }
}

#[test]
fn reduced_eso_forward_euler_is_stable_at_the_default_and_fails_at_high_bandwidth() {
    let reduced = Some(EsoStructure::Reduced);
    for rate in RATES_HZ {
        for axis in [Axis::X, Axis::Z] {
            // Given the default bandwidth 20 rad/s (ΩT ≤ 0.08), Then Euler is stable too
            let r = rho(axis, reduced, EsoDiscretisation::ForwardEuler, 20.0, rate);
            assert!(r < 1.0, "{axis:?} {rate} Hz: ρ {r}");
        }
    }
    // Given Ω = 1000 rad/s at 250 Hz (ΩT = 4 > 2), Then the Euler observer, and the loop,
    // diverge
    let r = rho(
        Axis::X,
        reduced,
        EsoDiscretisation::ForwardEuler,
        1000.0,
        250.0,
    );
    assert!(r > 1.0, "ρ {r}");
}

#[test]
fn current_form_separates_exactly_on_the_vertical_axis() {
    // Given the z loop (input held, plant exactly a double integrator under ZOH), the
    // current form gives exact separation: closed-loop poles = PD poles ∪ e^(−ΩT).
    for rate in RATES_HZ {
        let t = 1.0 / rate;
        let pd = rho(Axis::Z, None, EsoDiscretisation::Current, 1.0, rate);
        for s in [EsoStructure::Full, EsoStructure::Reduced] {
            for omega in [2.0, 20.0, 1000.0] {
                let r = rho(Axis::Z, Some(s), EsoDiscretisation::Current, omega, rate);
                let expect = pd.max((-omega * t).exp());
                assert!(
                    (r - expect).abs() < 1e-6,
                    "{s:?} Ω {omega} {rate} Hz: ρ {r}, PD {pd}, e^(−ΩT) {}",
                    (-omega * t).exp()
                );
            }
        }
    }
}

#[test]
fn stability_table() {
    // The figures for the notes: for each structure, bandwidth, discretisation and rate, the
    // slowest mode's decay rate σ = −ln(ρ)·f_s (1/s; < 0 means it grows) of the x and z
    // loops. Asserts what the tests above establish: the defaults (full Ω = 1000 on an exact
    // state, reduced Ω = 20 on an estimate, current form) are stable at every rate.
    println!("structure  Ω rad/s  method        axis  σ at 250 Hz  500 Hz    1000 Hz  (1/s)");
    for (s, omega) in [
        (EsoStructure::Full, 1000.0),
        (EsoStructure::Full, 30.0),
        (EsoStructure::Reduced, 20.0),
        (EsoStructure::Reduced, 1000.0),
    ] {
        for m in METHODS {
            for axis in [Axis::X, Axis::Z] {
                let sigma: Vec<f64> = RATES_HZ
                    .iter()
                    .map(|&rate| -rho(axis, Some(s), m, omega, rate).ln() * rate)
                    .collect();
                println!(
                    "{s:9?} {omega:7.0}  {m:13?} {axis:?}   {:9.3} {:9.3} {:9.3}",
                    sigma[0], sigma[1], sigma[2]
                );
                if m == EsoDiscretisation::Current {
                    assert!(
                        sigma.iter().all(|&v| v > 0.0),
                        "{s:?} {omega} {axis:?}: {sigma:?}"
                    );
                }
            }
        }
    }
}
