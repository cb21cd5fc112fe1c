//! # The per-tick trace and its CSV form (`trace.csv`)
//!
//! Input: one [`TraceRow`] per control tick from the runner ([`crate::inprocess`]).
//! Output: `trace.csv` — a header line naming every column with its unit, then one line per
//! tick. Paper frames (inertial x forward, y left, z up; body x forward, y left, z up) and
//! paper units (m, m/s, rad, rad/s, m/s², N, N·m); no degrees here.
//!
//! A row is the state of the loop at the start of a tick: the plant's true state at
//! `time_s`, the setpoint the controller was given, and what the controller computed from
//! its measurements at that instant (estimates, total disturbances, u1, τ, commanded rotor
//! thrusts), which the plant then applies until the next tick. Values the controller does
//! not produce (e.g. no CDKF estimate yet) are NaN in the row and an empty field in the CSV.
//!
//! Written with `std` only (buffered); numbers use Rust's shortest round-trip formatting,
//! so a CSV reader gets back the exact f64.

use std::io::{self, Write};

/// One control tick: truth, setpoint, estimates and controller outputs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TraceRow {
    /// Simulation time at the start of the tick, s.
    pub time_s: f64,
    /// True vehicle position [x, y, z], inertial, m.
    pub position_m: [f64; 3],
    /// Setpoint position [x_d, y_d, z_d], inertial, m.
    pub setpoint_m: [f64; 3],
    /// True swing angles [θ_l, φ_l], rad (eq. 2).
    pub swing_rad: [f64; 2],
    /// CDKF swing-angle estimates [θ_l, φ_l], rad (NaN when not available).
    pub swing_est_rad: [f64; 2],
    /// True swing rates [θ̇_l, φ̇_l], rad/s.
    pub swing_rate_rad_s: [f64; 2],
    /// CDKF swing-rate estimates [θ̇_l, φ̇_l], rad/s (NaN when not available).
    pub swing_rate_est_rad_s: [f64; 2],
    /// True attitude [φ, θ, ψ], rad.
    pub euler_rad: [f64; 3],
    /// True body rates [ω_x, ω_y, ω_z], rad/s.
    pub body_rate_rad_s: [f64; 3],
    /// The outer loop's attitude setpoint [φ_d, θ_d, ψ_d], rad.
    pub attitude_sp_rad: [f64; 3],
    /// ESO total-disturbance estimates [TD_x, TD_y, TD_z], m/s² (NaN when not available).
    pub total_disturbance_m_s2: [f64; 3],
    /// Commanded collective thrust u1, N.
    pub thrust_n: f64,
    /// Commanded body torques [τx, τy, τz], N·m.
    pub torque_nm: [f64; 3],
    /// Commanded rotor thrusts [f1, f2, f3, f4], N (after the mixer's saturation).
    pub rotor_thrust_n: [f64; 4],
    /// Cable tension, N.
    pub tension_n: f64,
    /// True while the cable is taut.
    pub taut: bool,
    /// True when the mixer saturated this tick.
    pub saturated: bool,
    /// What the estimator reported, for runs that fly an estimate (None: the exact state
    /// was flown).
    pub estimate: Option<EstimateRow>,
}

/// The estimator's view at a tick, beside the truth of the row.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EstimateRow {
    /// True velocity, inertial, m/s (for the velocity error; not otherwise in the row).
    pub true_velocity_m_s: [f64; 3],
    /// Estimated position, inertial, m (NaN before the filter runs).
    pub position_m: [f64; 3],
    /// Estimated velocity, inertial, m/s.
    pub velocity_m_s: [f64; 3],
    /// Estimated attitude [φ, θ, ψ], rad.
    pub euler_rad: [f64; 3],
    /// Estimated gyro bias, body, rad/s.
    pub gyro_bias_rad_s: [f64; 3],
    /// Estimated accelerometer bias, body, m/s².
    pub accel_bias_m_s2: [f64; 3],
    /// Estimated baro bias, m.
    pub baro_bias_m: f64,
    /// Horizontal position accuracy (1σ), m.
    pub pos_horiz_std_m: f64,
    /// Vertical position accuracy (1σ), m.
    pub pos_vert_std_m: f64,
    /// ESTIMATOR_STATUS flags.
    pub flags: u16,
}

/// The columns appended to [`HEADER`] when a run flies an estimate.
pub const ESTIMATE_HEADER: &str = "vx_m_s,vy_m_s,vz_m_s,\
est_x_m,est_y_m,est_z_m,est_vx_m_s,est_vy_m_s,est_vz_m_s,est_roll_rad,est_pitch_rad,est_yaw_rad,\
est_gyro_bias_x_rad_s,est_gyro_bias_y_rad_s,est_gyro_bias_z_rad_s,\
est_accel_bias_x_m_s2,est_accel_bias_y_m_s2,est_accel_bias_z_m_s2,est_baro_bias_m,\
est_pos_h_std_m,est_pos_v_std_m,est_flags";

/// Number of columns in [`ESTIMATE_HEADER`].
pub const ESTIMATE_COLUMNS: usize = 22;

/// The CSV header, in the column order [`write_row`] uses.
pub const HEADER: &str = "time_s,x_m,y_m,z_m,x_sp_m,y_sp_m,z_sp_m,\
theta_l_rad,phi_l_rad,theta_l_est_rad,phi_l_est_rad,\
theta_l_rate_rad_s,phi_l_rate_rad_s,theta_l_rate_est_rad_s,phi_l_rate_est_rad_s,\
roll_rad,pitch_rad,yaw_rad,p_rad_s,q_rad_s,r_rad_s,roll_sp_rad,pitch_sp_rad,yaw_sp_rad,\
td_x_m_s2,td_y_m_s2,td_z_m_s2,u1_n,tau_x_nm,tau_y_nm,tau_z_nm,\
f1_n,f2_n,f3_n,f4_n,tension_n,taut,saturated";

/// Number of columns in [`HEADER`].
pub const COLUMNS: usize = 38;

fn put<W: Write>(w: &mut W, v: f64) -> io::Result<()> {
    if v.is_finite() {
        write!(w, ",{v}")
    } else {
        // Unknown (NaN) or broken (±inf) values: an empty field, read back as NaN.
        w.write_all(b",")
    }
}

/// Writes one row (no trailing comma, newline-terminated).
pub fn write_row<W: Write>(w: &mut W, r: &TraceRow) -> io::Result<()> {
    write!(w, "{}", r.time_s)?;
    let groups: [&[f64]; 13] = [
        &r.position_m,
        &r.setpoint_m,
        &r.swing_rad,
        &r.swing_est_rad,
        &r.swing_rate_rad_s,
        &r.swing_rate_est_rad_s,
        &r.euler_rad,
        &r.body_rate_rad_s,
        &r.attitude_sp_rad,
        &r.total_disturbance_m_s2,
        std::slice::from_ref(&r.thrust_n),
        &r.torque_nm,
        &r.rotor_thrust_n,
    ];
    for g in groups {
        for &v in g {
            put(w, v)?;
        }
    }
    put(w, r.tension_n)?;
    write!(w, ",{},{}", u8::from(r.taut), u8::from(r.saturated))?;
    writeln!(w)
}

/// The estimate columns of a row (empty fields when it has none).
fn write_estimate<W: Write>(w: &mut W, e: Option<&EstimateRow>) -> io::Result<()> {
    let Some(e) = e else {
        return w.write_all(&[b','; ESTIMATE_COLUMNS]);
    };
    let groups: [&[f64]; 6] = [
        &e.true_velocity_m_s,
        &e.position_m,
        &e.velocity_m_s,
        &e.euler_rad,
        &e.gyro_bias_rad_s,
        &e.accel_bias_m_s2,
    ];
    for g in groups {
        for &v in g {
            put(w, v)?;
        }
    }
    put(w, e.baro_bias_m)?;
    put(w, e.pos_horiz_std_m)?;
    put(w, e.pos_vert_std_m)?;
    write!(w, ",{}", e.flags)
}

/// Writes the header and every row to `w` (wrap files in a `BufWriter`). A run that flew an
/// estimate (any row with one) gets the [`ESTIMATE_HEADER`] columns appended; the others'
/// files are unchanged.
pub fn write_csv<W: Write>(w: &mut W, rows: &[TraceRow]) -> io::Result<()> {
    let with_estimate = rows.iter().any(|r| r.estimate.is_some());
    if with_estimate {
        writeln!(w, "{HEADER},{ESTIMATE_HEADER}")?;
    } else {
        writeln!(w, "{HEADER}")?;
    }
    let mut line = Vec::with_capacity(1024);
    for r in rows {
        line.clear();
        write_row(&mut line, r)?;
        if with_estimate {
            line.pop(); // the newline
            write_estimate(&mut line, r.estimate.as_ref())?;
            line.push(b'\n');
        }
        w.write_all(&line)?;
    }
    w.flush()
}

/// Writes `rows` to the file at `path` (buffered), creating or truncating it.
pub fn write_csv_file(path: &std::path::Path, rows: &[TraceRow]) -> io::Result<()> {
    let f = std::fs::File::create(path)?;
    let mut w = io::BufWriter::with_capacity(1 << 16, f);
    write_csv(&mut w, rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_rows_have_the_same_column_count() {
        // Given a row with an unknown estimate, When written, Then every line has
        // COLUMNS fields and the unknown one is empty.
        let row = TraceRow {
            time_s: 0.004,
            position_m: [1.0, -2.5, 10.0],
            swing_est_rad: [f64::NAN, 0.1],
            taut: true,
            ..Default::default()
        };
        let mut buf = Vec::new();
        write_csv(&mut buf, &[row, row]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        for l in &lines {
            assert_eq!(l.split(',').count(), COLUMNS, "{l}");
        }
        let fields: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(fields[0], "0.004");
        assert_eq!(fields[2], "-2.5");
        assert_eq!(fields[9], "");
        assert_eq!(fields[10], "0.1");
        assert_eq!(fields[COLUMNS - 2], "1");
        assert_eq!(fields[COLUMNS - 1], "0");
    }

    #[test]
    fn numbers_round_trip_exactly() {
        let v = 0.1 + 0.2;
        let row = TraceRow {
            thrust_n: v,
            ..Default::default()
        };
        let mut buf = Vec::new();
        write_row(&mut buf, &row).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let u1: f64 = text.trim_end().split(',').nth(27).unwrap().parse().unwrap();
        assert_eq!(u1.to_bits(), v.to_bits());
    }
}
