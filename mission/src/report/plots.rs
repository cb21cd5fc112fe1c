//! # plots — which plots the report draws, from which trace columns
//!
//! Input: runs (trace columns by name, SI units, rad). Output: one [`Figure`] per plot id with
//! its SVG and notes about missing columns. One colour per run when several runs are overlaid
//! (solid = the quantity, dashed = its setpoint / truth / companion); one colour per line for a
//! single run. Angles are shown in degrees. The cable's angle from vertical is
//! `acos(cos θ_l · cos φ_l)` (from paper eq. 1–2: the payload hangs along
//! (−cos θ_l sin φ_l, sin θ_l, −cos θ_l cos φ_l)).

use super::decimate::min_max;
use super::svg::{self, PlotSpec, Series, PALETTE};
use super::{ReportError, RunData, MAX_POINTS};

const RAD2DEG: f64 = 180.0 / std::f64::consts::PI;

/// Other names a column may have in older traces: (name used here, alias).
const ALIASES: &[(&str, &str)] = &[("td_x_m_s2", "td_x"), ("td_z_m_s2", "td_z")];

/// A trace column by name or alias.
fn lookup<'a>(run: &'a RunData, name: &str) -> Option<&'a [f64]> {
    run.trace.column(name).or_else(|| {
        ALIASES
            .iter()
            .find(|(n, _)| *n == name)
            .and_then(|(_, a)| run.trace.column(a))
    })
}

/// How a plotted quantity is computed from trace columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Expr {
    /// A column times a scale factor.
    Col(&'static str, f64),
    /// The cable's angle from vertical in degrees, from `theta_l_rad` and `phi_l_rad`.
    SwingFromVertical,
    /// An estimation error: (first column − second column) × scale (estimate − truth).
    Diff(&'static str, &'static str, f64),
    /// An angle's estimation error wrapped into (−180°, 180°], degrees (estimate − truth).
    AngleDiff(&'static str, &'static str),
}

impl Expr {
    /// Columns this expression needs.
    pub fn columns(&self) -> Vec<&'static str> {
        match self {
            Expr::Col(c, _) => vec![c],
            Expr::SwingFromVertical => vec!["theta_l_rad", "phi_l_rad"],
            Expr::Diff(a, b, _) | Expr::AngleDiff(a, b) => vec![a, b],
        }
    }

    fn eval(&self, run: &RunData) -> Option<Vec<f64>> {
        match *self {
            Expr::Col(c, k) => Some(lookup(run, c)?.iter().map(|v| v * k).collect()),
            Expr::SwingFromVertical => {
                let th = lookup(run, "theta_l_rad")?;
                let ph = lookup(run, "phi_l_rad")?;
                Some(
                    th.iter()
                        .zip(ph)
                        .map(|(t, p)| (t.cos() * p.cos()).clamp(-1.0, 1.0).acos() * RAD2DEG)
                        .collect(),
                )
            }
            Expr::Diff(a, b, k) => {
                let (a, b) = (lookup(run, a)?, lookup(run, b)?);
                Some(a.iter().zip(b).map(|(a, b)| (a - b) * k).collect())
            }
            Expr::AngleDiff(a, b) => {
                let (a, b) = (lookup(run, a)?, lookup(run, b)?);
                let wrap = |d: f64| {
                    let d = d.rem_euclid(std::f64::consts::TAU);
                    if d > std::f64::consts::PI {
                        d - std::f64::consts::TAU
                    } else {
                        d
                    }
                };
                Some(
                    a.iter()
                        .zip(b)
                        .map(|(a, b)| wrap(a - b) * RAD2DEG)
                        .collect(),
                )
            }
        }
    }
}

/// One line of a plot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// Legend name, e.g. `x setpoint`.
    pub name: &'static str,
    /// The quantity.
    pub expr: Expr,
    /// Dashed line.
    pub dashed: bool,
    /// Usually the same for every run (a setpoint): drawn once when identical.
    pub shared: bool,
}

/// A plot definition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlotDef {
    /// Id (SVG id `plot-{id}`).
    pub id: &'static str,
    /// Title.
    pub title: &'static str,
    /// y-axis label with unit.
    pub y_label: &'static str,
    /// Lines per run.
    pub lines: &'static [Line],
    /// Draw one plot per run (`{id}_{run index}`) instead of overlaying runs.
    pub per_run: bool,
}

const fn col(name: &'static str, column: &'static str, dashed: bool) -> Line {
    Line {
        name,
        expr: Expr::Col(column, 1.0),
        dashed,
        shared: false,
    }
}

const fn setpoint(name: &'static str, column: &'static str) -> Line {
    Line {
        name,
        expr: Expr::Col(column, 1.0),
        dashed: true,
        shared: true,
    }
}

const fn deg(name: &'static str, column: &'static str, dashed: bool) -> Line {
    Line {
        name,
        expr: Expr::Col(column, RAD2DEG),
        dashed,
        shared: false,
    }
}

/// Every plot of the report, in order.
pub const PLOTS: &[PlotDef] = &[
    PlotDef {
        id: "x_position",
        title: "Longitudinal position x vs setpoint",
        y_label: "x (m)",
        lines: &[col("x", "x_m", false), setpoint("x setpoint", "x_sp_m")],
        per_run: false,
    },
    PlotDef {
        id: "y_position",
        title: "Lateral position y vs setpoint",
        y_label: "y (m)",
        lines: &[col("y", "y_m", false), setpoint("y setpoint", "y_sp_m")],
        per_run: false,
    },
    PlotDef {
        id: "altitude",
        title: "Altitude z vs setpoint",
        y_label: "z (m)",
        lines: &[col("z", "z_m", false), setpoint("z setpoint", "z_sp_m")],
        per_run: false,
    },
    PlotDef {
        id: "swing_angle",
        title: "Payload swing: cable angle from vertical and φ_l",
        y_label: "angle (deg)",
        lines: &[
            Line {
                name: "from vertical",
                expr: Expr::SwingFromVertical,
                dashed: false,
                shared: false,
            },
            deg("φ_l", "phi_l_rad", true),
        ],
        per_run: false,
    },
    PlotDef {
        id: "pitch",
        title: "Pitch θ of the quadcopter vs desired pitch θ_d",
        y_label: "pitch (deg)",
        lines: &[
            deg("pitch θ", "pitch_rad", false),
            deg("θ_d", "pitch_sp_rad", true),
        ],
        per_run: false,
    },
    PlotDef {
        id: "roll",
        title: "Roll φ of the quadcopter vs desired roll φ_d",
        y_label: "roll (deg)",
        lines: &[
            deg("roll φ", "roll_rad", false),
            deg("φ_d", "roll_sp_rad", true),
        ],
        per_run: false,
    },
    PlotDef {
        id: "eso_td_x",
        title: "ESO total disturbance estimate TD_x",
        y_label: "TD_x (m/s²)",
        lines: &[col("TD_x", "td_x_m_s2", false)],
        per_run: false,
    },
    PlotDef {
        id: "eso_td_z",
        title: "ESO total disturbance estimate TD_z",
        y_label: "TD_z (m/s²)",
        lines: &[col("TD_z", "td_z_m_s2", false)],
        per_run: false,
    },
    PlotDef {
        id: "cdkf_phi_rate",
        title: "CDKF swing rate φ̇_l: estimate vs truth",
        y_label: "φ̇_l (deg/s)",
        lines: &[
            deg("φ̇_l estimate", "phi_l_rate_est_rad_s", false),
            deg("φ̇_l truth", "phi_l_rate_rad_s", true),
        ],
        per_run: false,
    },
    PlotDef {
        id: "cdkf_theta_rate",
        title: "CDKF swing rate θ̇_l: estimate vs truth",
        y_label: "θ̇_l (deg/s)",
        lines: &[
            deg("θ̇_l estimate", "theta_l_rate_est_rad_s", false),
            deg("θ̇_l truth", "theta_l_rate_rad_s", true),
        ],
        per_run: false,
    },
    PlotDef {
        id: "rotor_thrusts",
        title: "Rotor thrusts",
        y_label: "thrust (N)",
        lines: &[
            col("f1", "f1_n", false),
            col("f2", "f2_n", false),
            col("f3", "f3_n", false),
            col("f4", "f4_n", false),
        ],
        per_run: true,
    },
];

const fn error(name: &'static str, estimate: &'static str, truth: &'static str) -> Line {
    Line {
        name,
        expr: Expr::Diff(estimate, truth, 1.0),
        dashed: false,
        shared: false,
    }
}

const fn angle_error(name: &'static str, estimate: &'static str, truth: &'static str) -> Line {
    Line {
        name,
        expr: Expr::AngleDiff(estimate, truth),
        dashed: false,
        shared: false,
    }
}

/// The plots of a run that flew an estimate (its trace has the `est_*` columns of
/// `crate::trace::ESTIMATE_HEADER`), drawn after [`PLOTS`]: estimate vs truth, and the
/// estimation error (estimate − truth) of position, velocity and attitude.
pub const ESTIMATE_PLOTS: &[PlotDef] = &[
    PlotDef {
        id: "est_position",
        title: "Position: EKF estimate (dashed) vs truth",
        y_label: "position (m)",
        lines: &[
            col("x", "x_m", false),
            col("x estimate", "est_x_m", true),
            col("y", "y_m", false),
            col("y estimate", "est_y_m", true),
            col("z", "z_m", false),
            col("z estimate", "est_z_m", true),
        ],
        per_run: true,
    },
    PlotDef {
        id: "est_attitude",
        title: "Attitude: EKF estimate (dashed) vs truth",
        y_label: "angle (deg)",
        lines: &[
            deg("roll φ", "roll_rad", false),
            deg("roll estimate", "est_roll_rad", true),
            deg("pitch θ", "pitch_rad", false),
            deg("pitch estimate", "est_pitch_rad", true),
            deg("yaw ψ", "yaw_rad", false),
            deg("yaw estimate", "est_yaw_rad", true),
        ],
        per_run: true,
    },
    PlotDef {
        id: "est_error_position",
        title: "Position estimation error (estimate − truth)",
        y_label: "error (m)",
        lines: &[
            error("x error", "est_x_m", "x_m"),
            error("y error", "est_y_m", "y_m"),
            error("z error", "est_z_m", "z_m"),
        ],
        per_run: true,
    },
    PlotDef {
        id: "est_error_velocity",
        title: "Velocity estimation error (estimate − truth)",
        y_label: "error (m/s)",
        lines: &[
            error("vx error", "est_vx_m_s", "vx_m_s"),
            error("vy error", "est_vy_m_s", "vy_m_s"),
            error("vz error", "est_vz_m_s", "vz_m_s"),
        ],
        per_run: true,
    },
    PlotDef {
        id: "est_error_attitude",
        title: "Attitude estimation error (estimate − truth)",
        y_label: "error (deg)",
        lines: &[
            angle_error("roll error", "est_roll_rad", "roll_rad"),
            angle_error("pitch error", "est_pitch_rad", "pitch_rad"),
            angle_error("yaw error", "est_yaw_rad", "yaw_rad"),
        ],
        per_run: true,
    },
];

fn is_estimate_plot(def: &PlotDef) -> bool {
    ESTIMATE_PLOTS.iter().any(|p| p.id == def.id)
}

/// True when some run's trace carries the estimate columns.
fn any_estimate(runs: &[RunData]) -> bool {
    runs.iter().any(|r| r.trace.column("est_x_m").is_some())
}

/// The plot definitions drawn for `runs`: [`PLOTS`], then [`ESTIMATE_PLOTS`] when a run
/// flew an estimate.
fn plot_defs(runs: &[RunData]) -> impl Iterator<Item = &'static PlotDef> {
    let est: &'static [PlotDef] = if any_estimate(runs) {
        ESTIMATE_PLOTS
    } else {
        &[]
    };
    PLOTS.iter().chain(est)
}

/// One rendered plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Plot id (the SVG carries `id="plot-{id}"`).
    pub id: String,
    /// Title.
    pub title: String,
    /// The `<svg>` element.
    pub svg: String,
    /// Notes (missing columns), shown under the figure.
    pub notes: Vec<String>,
}

/// The plot ids a report for `n_runs` runs contains, in order.
pub fn expected_ids(n_runs: usize) -> Vec<String> {
    let mut ids = Vec::new();
    for p in PLOTS {
        if p.per_run {
            ids.extend((0..n_runs).map(|i| format!("{}_{i}", p.id)));
        } else {
            ids.push(p.id.to_string());
        }
    }
    ids
}

/// Colour of a setpoint that all overlaid runs share.
const SHARED_COLOR: (u8, u8, u8) = (60, 60, 60);

fn build_series(
    def: &PlotDef,
    runs: &[(usize, &RunData)],
    color_by_run: bool,
    notes: &mut Vec<String>,
) -> Vec<Series> {
    let mut out: Vec<Series> = Vec::new();
    let label_runs = runs.len() > 1 || color_by_run;
    // For shared lines (setpoints): (line index, index in `out` of the first copy, copies).
    let mut shared: Vec<(usize, usize, usize)> = Vec::new();
    for &(ri, run) in runs {
        // time_s is checked when a run is built; a hand-made RunData may still lack it.
        let Some(t) = run.trace.column("time_s") else {
            notes.push(format!("{}: missing column time_s", run.label));
            continue;
        };
        let mut missing: Vec<&str> = Vec::new();
        for (li, line) in def.lines.iter().enumerate() {
            let Some(y) = line.expr.eval(run) else {
                for c in line.expr.columns() {
                    if lookup(run, c).is_none() && !missing.contains(&c) {
                        missing.push(c);
                    }
                }
                continue;
            };
            let points = min_max(t, &y, MAX_POINTS);
            if line.shared && label_runs {
                // A setpoint identical to one already drawn is drawn once.
                if let Some(entry) = shared
                    .iter_mut()
                    .find(|(l, first, _)| *l == li && out[*first].points == points)
                {
                    entry.2 += 1;
                    continue;
                }
                shared.push((li, out.len(), 1));
            }
            let color = if color_by_run {
                PALETTE[ri % PALETTE.len()]
            } else {
                PALETTE[li % PALETTE.len()]
            };
            let label = if label_runs {
                format!("{}: {}", run.label, line.name)
            } else {
                line.name.to_string()
            };
            out.push(Series {
                label,
                color,
                dashed: line.dashed,
                points,
            });
        }
        if !missing.is_empty() {
            notes.push(format!(
                "{}: missing column{} {}",
                run.label,
                if missing.len() > 1 { "s" } else { "" },
                missing.join(", ")
            ));
        }
    }
    // A setpoint every run shared: neutral colour, no run prefix.
    let with_line = runs.len();
    for &(li, first, copies) in &shared {
        if copies == with_line && with_line > 1 {
            out[first].label = def.lines[li].name.to_string();
            out[first].color = SHARED_COLOR;
        }
    }
    out
}

fn figure(
    id: String,
    title: String,
    y_label: &str,
    series: &[Series],
    notes: Vec<String>,
) -> Result<Figure, ReportError> {
    let spec = PlotSpec {
        id: id.clone(),
        title: title.clone(),
        x_label: "time (s)".into(),
        y_label: y_label.to_string(),
    };
    let svg = if series.iter().any(|s| !s.points.is_empty()) {
        svg::line_plot(&spec, series)?
    } else {
        let reason = if notes.is_empty() {
            "no finite samples".to_string()
        } else {
            notes.join("; ")
        };
        svg::placeholder(&spec, &reason)?
    };
    Ok(Figure {
        id,
        title,
        svg,
        notes,
    })
}

/// Render every plot for `runs`.
pub fn render_all(runs: &[RunData]) -> Result<Vec<Figure>, ReportError> {
    let indexed: Vec<(usize, &RunData)> = runs.iter().enumerate().collect();
    let mut figs = Vec::new();
    for def in plot_defs(runs) {
        if def.per_run {
            // Per-run plots of the estimate only for the runs that have it.
            for &(ri, run) in indexed
                .iter()
                .filter(|(_, r)| !is_estimate_plot(def) || r.trace.column("est_x_m").is_some())
            {
                let mut notes = Vec::new();
                let series = build_series(def, &[(ri, run)], false, &mut notes);
                let title = if runs.len() > 1 {
                    format!("{} — {}", def.title, run.label)
                } else {
                    def.title.to_string()
                };
                figs.push(figure(
                    format!("{}_{ri}", def.id),
                    title,
                    def.y_label,
                    &series,
                    notes,
                )?);
            }
        } else {
            let mut notes = Vec::new();
            let series = build_series(def, &indexed, runs.len() > 1, &mut notes);
            figs.push(figure(
                def.id.to_string(),
                def.title.to_string(),
                def.y_label,
                &series,
                notes,
            )?);
        }
    }
    Ok(figs)
}
