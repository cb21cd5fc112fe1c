//! # The SITL trace: the simulator's truth joined with the vehicle's telemetry
//!
//! Inputs: the simulator's `--trace` CSV (one row per HIL exchange: the plant's true state
//! when frame k is sampled, paper frames, SI, rad, f64 — and the rotor commands the
//! autopilot sent, f32 on the wire), the ground-station [`Telemetry`] (CDKF swing estimates
//! from DEBUG_VECT `SWING_E` — else NAMED_VALUE_FLOAT `SW_TH_E`/`SW_PH_E` — and rates from
//! `SW_THD_E`/`SW_PHD_E`, ESO total disturbances from DEBUG_VECT `TD_NED`, the current
//! mission item), the setpoint source,
//! and the autopilot's mixer geometry. Output: [`TraceRow`]s with the columns of
//! `mission run` (`trace.csv`), so metrics and reports are computed the same way.
//!
//! Column by column:
//! - truth (position, attitude, swing angles, cable tension and tautness): the simulator's
//!   rows, exact (f64).
//! - swing rates (truth): the simulator's `theta_l_rate_rad_s`/`phi_l_rate_rad_s` columns if
//!   it writes them, else central differences of the true angles (second order in the
//!   exchange period, 4 ms: error ≈ dt²/6·θ⃛, far below the plots' resolution) while the
//!   cable is taut; unknown (NaN) where it is slack.
//! - body rates: the simulator's `p_rad_s`/`q_rad_s`/`r_rad_s` columns if present, else
//!   unknown (NaN).
//! - setpoint: the scenario's profile sampled at the row's time (exact: the autopilot flies
//!   the same profile), or for missions the target of the current mission item (the
//!   waypoint being flown to; the navigator's smoothed setpoint is not on the wire), or the
//!   start position before the mission starts.
//! - estimates and total disturbances: the newest telemetry sample at or before the row's
//!   time (zero-order hold; float32 on the wire), converted from NED to the paper frame
//!   (x = N, y = −E, z = −D); NaN before the first sample.
//! - rotor thrusts f_i = command_i · f_max (the autopilot's mixer `MIX_` parameters), u1 and
//!   τ from them by eqs. 16–19 (τx = L(f4 − f2), τy = L(f3 − f1), τz = k_Q(−f1 + f2 − f3 + f4)).
//! - attitude setpoint: the newest ATTITUDE_TARGET quaternion (NED) at or before the row's
//!   time, as paper Euler angles (`hil_wire::frames`); NaN before the first (the autopilot
//!   streams it only while the motors run). `saturated`: a command at 0 or 1 while armed.

use std::path::Path;

use autopilot::control::mixer::MixerConfig;
use autopilot::profile::SetpointProfile;

use crate::gcs_client::Telemetry;
use crate::trace::TraceRow;

/// A simulator trace that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum SimTraceError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file.
        file: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A required column is missing from the header.
    #[error("{file}: missing column `{column}` in the header")]
    MissingColumn {
        /// The file.
        file: String,
        /// The column.
        column: &'static str,
    },
    /// A field is not a number.
    #[error("{file}:{line}: column `{column}`: {value:?} is not a number")]
    BadNumber {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// The column.
        column: String,
        /// The text found.
        value: String,
    },
}

/// One row of the simulator's `--trace`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SimRow {
    /// Simulation time, s.
    pub time_s: f64,
    /// Position [x, y, z], m.
    pub position_m: [f64; 3],
    /// Attitude [φ, θ, ψ], rad.
    pub euler_rad: [f64; 3],
    /// Swing [θ_l, φ_l], rad.
    pub swing_rad: [f64; 2],
    /// Swing rates, rad/s (NaN if the simulator does not write them).
    pub swing_rate_rad_s: [f64; 2],
    /// Body rates, rad/s (NaN if the simulator does not write them).
    pub body_rate_rad_s: [f64; 3],
    /// Cable taut.
    pub taut: bool,
    /// Cable tension, N.
    pub tension_n: f64,
    /// Normalised rotor commands applied over the interval that ended here.
    pub cmd: [f64; 4],
    /// Autopilot armed.
    pub armed: bool,
}

const REQUIRED: [&str; 16] = [
    "time_s",
    "x_m",
    "y_m",
    "z_m",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "theta_l_rad",
    "phi_l_rad",
    "taut",
    "tension_n",
    "cmd1",
    "cmd2",
    "cmd3",
    "cmd4",
    "armed",
];

/// Parses the simulator's trace text (columns found by header name; extra columns are
/// ignored; a truncated last line, as a killed simulator may leave, is dropped).
pub fn parse_sim_trace(text: &str, file: &str) -> Result<Vec<SimRow>, SimTraceError> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let find = |c: &str| header.iter().position(|h| h.trim() == c);
    let mut idx = [0usize; 16];
    for (i, c) in REQUIRED.iter().enumerate() {
        idx[i] = find(c).ok_or(SimTraceError::MissingColumn {
            file: file.to_string(),
            column: c,
        })?;
    }
    let opt = [
        find("theta_l_rate_rad_s"),
        find("phi_l_rate_rad_s"),
        find("p_rad_s"),
        find("q_rad_s"),
        find("r_rad_s"),
    ];
    let complete_text = text.ends_with('\n');
    let all: Vec<&str> = lines.collect();
    let mut rows = Vec::with_capacity(all.len());
    for (n, line) in all.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let last = n + 1 == all.len();
        if f.len() < header.len() && last && !complete_text {
            break; // cut off mid-line
        }
        let num = |i: usize| -> Result<f64, SimTraceError> {
            let s = f.get(i).copied().unwrap_or("");
            s.trim()
                .parse::<f64>()
                .map_err(|_| SimTraceError::BadNumber {
                    file: file.to_string(),
                    line: n + 2,
                    column: header.get(i).unwrap_or(&"?").to_string(),
                    value: s.to_string(),
                })
        };
        let v = |k: usize| num(idx[k]);
        let o = |k: usize| -> Result<f64, SimTraceError> {
            match opt[k] {
                Some(i) => num(i),
                None => Ok(f64::NAN),
            }
        };
        let row = SimRow {
            time_s: v(0)?,
            position_m: [v(1)?, v(2)?, v(3)?],
            euler_rad: [v(4)?, v(5)?, v(6)?],
            swing_rad: [v(7)?, v(8)?],
            swing_rate_rad_s: [o(0)?, o(1)?],
            body_rate_rad_s: [o(2)?, o(3)?, o(4)?],
            taut: v(9)? != 0.0,
            tension_n: v(10)?,
            cmd: [v(11)?, v(12)?, v(13)?, v(14)?],
            armed: v(15)? != 0.0,
        };
        rows.push(row);
    }
    Ok(rows)
}

/// Reads the simulator's trace file.
pub fn read_sim_trace(path: &Path) -> Result<Vec<SimRow>, SimTraceError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SimTraceError::Io {
        file: file.clone(),
        source,
    })?;
    parse_sim_trace(&text, &file)
}

/// Where the trace's setpoint column comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum SetpointSource {
    /// The scenario's profile (sampled at each row's time).
    Profile(SetpointProfile),
    /// A mission: local targets of the items (paper frame, m; `None` for items that are
    /// not a position) and the start position (before the mission's first item).
    Mission {
        /// Per item.
        targets: Vec<Option<[f64; 3]>>,
        /// Before the mission starts.
        start_m: [f64; 3],
    },
}

/// A zero-order-hold cursor over a time-ordered series.
struct Hold<'a, T> {
    s: &'a [(f64, T)],
    i: usize,
}

impl<'a, T: Copy> Hold<'a, T> {
    fn new(s: &'a [(f64, T)]) -> Self {
        Self { s, i: 0 }
    }

    /// Newest sample with time ≤ t (+ 0.5 ms for the ms-resolution stamps).
    fn at(&mut self, t: f64) -> Option<T> {
        while self.i < self.s.len() && self.s[self.i].0 <= t + 5e-4 {
            self.i += 1;
        }
        (self.i > 0).then(|| self.s[self.i - 1].1)
    }
}

/// Sorts a series by time (UDP may reorder; stable for equal stamps).
fn sorted<T: Copy>(s: Option<&Vec<(f64, T)>>) -> Vec<(f64, T)> {
    let mut v = s.cloned().unwrap_or_default();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// Joins the simulator's rows with the telemetry into `mission run`'s trace rows.
pub fn build_trace(
    sim: &[SimRow],
    tel: &Telemetry,
    setpoint: &SetpointSource,
    mixer: &MixerConfig,
) -> Vec<TraceRow> {
    // Swing-angle estimates from DEBUG_VECT `SWING_E` (θ̂_l, φ̂_l, |rate|; streamed every
    // control tick by `mission fly`) when present, else NAMED_VALUE_FLOAT.
    let swing_e = sorted(tel.vects.get("SWING_E"));
    let (th_e, ph_e) = if swing_e.is_empty() {
        (
            sorted(tel.named.get("SW_TH_E")),
            sorted(tel.named.get("SW_PH_E")),
        )
    } else {
        (
            swing_e.iter().map(|&(t, v)| (t, v[0])).collect(),
            swing_e.iter().map(|&(t, v)| (t, v[1])).collect(),
        )
    };
    let thd_e = sorted(tel.named.get("SW_THD_E"));
    let phd_e = sorted(tel.named.get("SW_PHD_E"));
    let td = sorted(tel.vects.get("TD_NED"));
    let att_sp = sorted(Some(&tel.attitude_target));
    let mut h_att = Hold::new(&att_sp);
    let mut seq = tel.mission_seq.clone();
    seq.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut h_th, mut h_ph, mut h_thd, mut h_phd, mut h_td, mut h_seq) = (
        Hold::new(&th_e),
        Hold::new(&ph_e),
        Hold::new(&thd_e),
        Hold::new(&phd_e),
        Hold::new(&td),
        Hold::new(&seq),
    );
    let f = |v: Option<f32>| v.map_or(f64::NAN, f64::from);
    let fmax = mixer.max_thrust_n;
    let l = mixer.arm_length_m;
    let kq = mixer.yaw_moment_coeff_m;
    let mut mission_target = match setpoint {
        SetpointSource::Mission { start_m, .. } => *start_m,
        SetpointSource::Profile(_) => [f64::NAN; 3],
    };

    let n = sim.len();
    let mut out = Vec::with_capacity(n);
    for (k, r) in sim.iter().enumerate() {
        let t = r.time_s;
        let swing_rate = if r.swing_rate_rad_s.iter().all(|v| v.is_finite()) {
            r.swing_rate_rad_s
        } else if n >= 2 {
            // Central differences inside, one-sided at the ends.
            // Only along a taut cable: a slack cable's angle jumps (the payload lands beside
            // the vehicle), and a difference across the jump is no rate.
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let dt = sim[b].time_s - sim[a].time_s;
            if dt > 0.0 && sim[a].taut && r.taut && sim[b].taut {
                [
                    (sim[b].swing_rad[0] - sim[a].swing_rad[0]) / dt,
                    (sim[b].swing_rad[1] - sim[a].swing_rad[1]) / dt,
                ]
            } else {
                [f64::NAN; 2]
            }
        } else {
            [f64::NAN; 2]
        };
        let sp = match setpoint {
            SetpointSource::Profile(p) => p.sample(t).position_m,
            SetpointSource::Mission { targets, .. } => {
                if let Some(s) = h_seq.at(t) {
                    if let Some(Some(tg)) = targets.get(usize::from(s)) {
                        // Items without a horizontal target (NaN) keep the previous one.
                        for i in 0..3 {
                            if tg[i].is_finite() {
                                mission_target[i] = tg[i];
                            }
                        }
                    }
                }
                mission_target
            }
        };
        let tdv = h_td.at(t);
        let td_paper = tdv.map_or([f64::NAN; 3], |v| {
            [f64::from(v[0]), -f64::from(v[1]), -f64::from(v[2])]
        });
        // The command in row k is the one applied over the interval that ended at t_k; the
        // controller's output at t_k is the command in row k + 1.
        let cmd = sim.get(k + 1).map_or([f64::NAN; 4], |nx| nx.cmd);
        let thrust = cmd.map(|c| c * fmax);
        let armed = sim.get(k + 1).is_some_and(|nx| nx.armed);
        let saturated = armed && cmd.iter().any(|&c| c <= 0.0 || c >= 1.0);
        out.push(TraceRow {
            time_s: t,
            position_m: r.position_m,
            setpoint_m: sp,
            swing_rad: r.swing_rad,
            swing_est_rad: [f(h_th.at(t)), f(h_ph.at(t))],
            swing_rate_rad_s: swing_rate,
            swing_rate_est_rad_s: [f(h_thd.at(t)), f(h_phd.at(t))],
            euler_rad: r.euler_rad,
            body_rate_rad_s: r.body_rate_rad_s,
            attitude_sp_rad: h_att
                .at(t)
                .and_then(|q| hil_wire::frames::paper_euler_from_ned_quaternion(q.map(f64::from)))
                .unwrap_or([f64::NAN; 3]),
            total_disturbance_m_s2: td_paper,
            thrust_n: thrust.iter().sum(),
            // eqs. 17–19 (rotor 1 front, 2 right, 3 back, 4 left).
            torque_nm: [
                l * (thrust[3] - thrust[1]),
                l * (thrust[2] - thrust[0]),
                kq * (-thrust[0] + thrust[1] - thrust[2] + thrust[3]),
            ],
            rotor_thrust_n: thrust,
            tension_n: r.tension_n,
            taut: r.taut,
            saturated,
            estimate: None,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "time_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,roll_rad,pitch_rad,yaw_rad,theta_l_rad,phi_l_rad,taut,tension_n,cmd1,cmd2,cmd3,cmd4,armed";

    fn text(rows: usize) -> String {
        let mut s = format!("{HEADER}\n");
        for k in 0..rows {
            let t = k as f64 * 0.004;
            // φ_l = 0.5 t (rate 0.5 rad/s), commands 0.3 front, 0.5 elsewhere.
            s.push_str(&format!(
                "{t},0,0,10,0,0,0,0,0.01,0,0,{},1,4.9,0.3,0.5,0.5,0.5,1\n",
                0.5 * t
            ));
        }
        s
    }

    #[test]
    fn parses_by_header_and_drops_a_cut_last_line() {
        let mut s = text(3);
        s.push_str("0.012,0,0,1"); // killed mid-write
        let rows = parse_sim_trace(&s, "t.csv").unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[2].time_s, 0.008);
        assert_eq!(rows[1].position_m, [0.0, 0.0, 10.0]);
        assert!(rows[0].taut && rows[0].armed);
        assert!(rows[0].swing_rate_rad_s[0].is_nan());
    }

    #[test]
    fn bad_files_give_errors_naming_the_line_or_column() {
        let e = parse_sim_trace("time_s,x_m\n0,1\n", "t.csv").unwrap_err();
        assert!(e.to_string().contains("missing column `y_m`"), "{e}");
        let mut s = text(2);
        s = s.replacen("0,0,10", "0,zz,10", 1);
        let e = parse_sim_trace(&s, "t.csv").unwrap_err();
        assert!(e.to_string().contains("t.csv:2"), "{e}");
        assert!(e.to_string().contains("y_m"), "{e}");
    }

    #[test]
    fn rows_join_truth_telemetry_profile_and_mixer() {
        // Given a trace with φ_l = 0.5 t, TD_NED telemetry at 0 and 0.004 s, and a hold
        // profile at 10 m, When joined, Then the swing rate is 0.5, TD is in the paper
        // frame and held, thrusts are cmd × f_max, and the torques follow eqs. 16–19.
        let rows = parse_sim_trace(&text(4), "t.csv").unwrap();
        let mut tel = Telemetry::default();
        tel.vects.insert(
            "TD_NED".into(),
            vec![(0.0, [0.1, 0.2, 9.0]), (0.004, [0.3, 0.4, 9.5])],
        );
        let profile: SetpointProfile =
            toml::from_str("kind = \"hold\"\nposition_m = [0.0, 0.0, 10.0]\nyaw_deg = 0.0\n")
                .unwrap();
        let mixer = MixerConfig::default();
        let tr = build_trace(&rows, &tel, &SetpointSource::Profile(profile), &mixer);
        assert_eq!(tr.len(), 4);
        for r in &tr {
            assert!((r.swing_rate_rad_s[1] - 0.5).abs() < 1e-9, "{r:?}");
            assert_eq!(r.setpoint_m, [0.0, 0.0, 10.0]);
        }
        assert_eq!(
            tr[0].total_disturbance_m_s2,
            [0.1f32 as f64, -(0.2f32 as f64), -9.0]
        );
        assert_eq!(tr[3].total_disturbance_m_s2[2], -9.5);
        let fmax = mixer.max_thrust_n;
        assert!((tr[0].rotor_thrust_n[0] - 0.3 * fmax).abs() < 1e-12);
        assert!((tr[0].thrust_n - 1.8 * fmax).abs() < 1e-12);
        let tau_y = mixer.arm_length_m * (0.5 - 0.3) * fmax;
        assert!((tr[0].torque_nm[1] - tau_y).abs() < 1e-12);
        assert!(tr[0].torque_nm[0].abs() < 1e-12);
        // The last row has no next command.
        assert!(tr[3].thrust_n.is_nan());
        assert!(tr[0].attitude_sp_rad[1].is_nan());
    }

    #[test]
    fn mission_setpoint_follows_the_current_item() {
        let rows = parse_sim_trace(&text(4), "t.csv").unwrap();
        let tel = Telemetry {
            mission_seq: vec![(0.004, 0), (0.008, 1)],
            ..Telemetry::default()
        };
        let sp = SetpointSource::Mission {
            targets: vec![Some([f64::NAN, f64::NAN, 15.0]), Some([20.0, 0.0, 15.0])],
            start_m: [0.0, 0.0, 0.0],
        };
        let tr = build_trace(&rows, &tel, &sp, &MixerConfig::default());
        assert_eq!(tr[0].setpoint_m, [0.0, 0.0, 0.0]);
        assert_eq!(tr[1].setpoint_m, [0.0, 0.0, 15.0]);
        assert_eq!(tr[2].setpoint_m, [20.0, 0.0, 15.0]);
    }

    #[test]
    fn attitude_setpoint_from_attitude_target() {
        // Given ATTITUDE_TARGET (NED quaternion of paper Euler (0.1, −0.2, 0.3)) at 4 ms.
        let rows = parse_sim_trace(&text(4), "t.csv").unwrap();
        let euler = [0.1, -0.2, 0.3];
        let q = hil_wire::frames::ned_quaternion_from_paper_euler(euler).map(|c| c as f32);
        let tel = Telemetry {
            attitude_target: vec![(0.004, q)],
            ..Telemetry::default()
        };
        let sp = SetpointSource::Mission {
            targets: vec![],
            start_m: [0.0; 3],
        };
        let tr = build_trace(&rows, &tel, &sp, &MixerConfig::default());
        // Then NaN before it, the paper Euler angles (f32 on the wire) from then on.
        assert!(tr[0].attitude_sp_rad.iter().all(|v| v.is_nan()));
        for r in &tr[1..] {
            for (a, b) in r.attitude_sp_rad.iter().zip(euler) {
                assert!((a - b).abs() < 1e-6, "{:?}", r.attitude_sp_rad);
            }
        }
    }
}
