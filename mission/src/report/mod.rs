//! # report — the self-contained `report.html` of one run or a comparison of runs
//!
//! Inputs: one or more [`RunData`] (a label, the trace columns of `trace.csv`, the rows of
//! `metrics.json` in file order and the run's parameters). Output: one HTML file with inline
//! SVG plots and inline CSS — no scripts, fonts or links to fetch, so it opens offline.
//!
//! Plots (the analogues of the paper's Figs. 4–17; several runs are overlaid, one colour per
//! run, dashed = setpoint / truth / desired value), see [`plots::PLOTS`]: x and y position vs
//! setpoint (Figs. 4, 11), altitude z vs setpoint (Figs. 5, 12), swing angle (the cable's angle
//! from vertical `acos(cos θ_l cos φ_l)` and φ_l, deg; Figs. 6, 13), pitch and roll with their
//! desired values θ_d, φ_d (deg; Figs. 7, 14), ESO total disturbances TD_x and TD_z (m/s²;
//! Figs. 8–9, 15–16), CDKF swing-rate estimates vs truth (deg/s; Figs. 10, 17) and the four
//! rotor thrusts (N, one plot per run). Then the metrics table (every leaf of `metrics.json`,
//! one column per run, `null` shown as "—") and the parameters table.
//!
//! Trace columns are looked up by name (see [`table::Table`]); a plot whose columns a run lacks
//! says so under the figure (or draws a placeholder) instead of failing; only `time_s` is
//! required. Series are decimated to ≤ [`MAX_POINTS`] points, min/max preserving.
//!
//! Frames and units: as the trace (paper frame, x north, z up, SI); angles are converted from
//! rad to degrees for display only.

pub mod decimate;
pub(crate) mod html;
pub mod ordered;
pub mod plots;
pub mod svg;
pub mod table;

use std::path::Path;

pub use table::Table;

/// Largest number of points drawn per series.
pub const MAX_POINTS: usize = 2000;

/// Errors loading runs or writing a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The trace CSV is malformed.
    #[error("{file}: line {line}: {message}")]
    Csv {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A required trace column is missing.
    #[error("trace has no column `{column}` (columns: {available})")]
    MissingColumn {
        /// The column looked for.
        column: String,
        /// The columns present.
        available: String,
    },
    /// A JSON file (metrics, params) is malformed.
    #[error("{file}: {message}")]
    Json {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// Plot drawing failed.
    #[error("plot: {0}")]
    Plot(String),
    /// Bad input given in code (no runs, mismatched columns, ...).
    #[error("{0}")]
    Input(String),
}

/// One run's data for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    /// Label shown in legends and table headers (default: the run directory's name).
    pub label: String,
    /// Trace columns (`trace.csv`); must contain `time_s`.
    pub trace: Table,
    /// `metrics.json` flattened to (path, leaf) rows in file order (any shape; every leaf is
    /// shown; see [`flatten_json`] to build this from a `serde_json::Value`).
    pub metrics: Vec<(String, serde_json::Value)>,
    /// Parameters as (name, value) text pairs, in file order.
    pub params: Vec<(String, String)>,
}

fn read_text(path: &Path) -> Result<String, ReportError> {
    std::fs::read_to_string(path).map_err(|source| ReportError::Io {
        path: path.display().to_string(),
        source,
    })
}

fn parse_ordered(text: &str, file: &str) -> Result<ordered::Ordered, ReportError> {
    ordered::Ordered::parse(text).map_err(|e| ReportError::Json {
        file: file.to_string(),
        message: e.to_string(),
    })
}

/// Render a JSON leaf as table text: `null` → "—", numbers compactly.
pub fn format_value(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => "—".to_string(),
        serde_json::Value::Bool(b) => b.to_string(),
        serde_json::Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), format_number),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A number with about 4 significant digits (integers as integers).
pub fn format_number(v: f64) -> String {
    if !v.is_finite() {
        return "—".to_string();
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let a = v.abs();
    if v.fract() == 0.0 && a < 1e7 {
        return format!("{v:.0}");
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.3e}");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    format!("{v:.decimals$}")
}

/// Flatten a JSON value into (path, leaf) rows (see [`ordered`]; a `Value`'s object keys
/// come in `serde_json`'s order — parse text with [`ordered::Ordered::parse`] to keep the
/// file's order).
pub fn flatten_json(v: &serde_json::Value) -> Vec<(String, serde_json::Value)> {
    ordered::Ordered::from(v).flatten()
}

/// Parameters from `params.json`: an object (flattened, values as text), an array of
/// `[name, value]` pairs, or an array of `{ "name"|"id"|"key": ..., "value": ... }`.
pub fn parse_params(
    v: &serde_json::Value,
    file: &str,
) -> Result<Vec<(String, String)>, ReportError> {
    let bad = |m: String| ReportError::Json {
        file: file.to_string(),
        message: m,
    };
    match v {
        serde_json::Value::Object(_) => Ok(flatten_json(v)
            .into_iter()
            .map(|(k, x)| (k, format_param(&x)))
            .collect()),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .map(|(i, e)| match e {
                serde_json::Value::Array(p) if p.len() == 2 && p[0].is_string() => Ok((
                    p[0].as_str().unwrap_or_default().to_string(),
                    format_param(&p[1]),
                )),
                serde_json::Value::Object(m) => {
                    let name = ["name", "id", "key"]
                        .iter()
                        .find_map(|k| m.get(*k).and_then(|n| n.as_str()))
                        .ok_or_else(|| bad(format!("[{i}]: no \"name\" string")))?;
                    let value = m
                        .get("value")
                        .ok_or_else(|| bad(format!("[{i}]: no \"value\"")))?;
                    Ok((name.to_string(), format_param(value)))
                }
                _ => Err(bad(format!(
                    "[{i}]: expected [name, value] or {{\"name\", \"value\"}}"
                ))),
            })
            .collect(),
        _ => Err(bad("expected an object or an array of parameters".into())),
    }
}

/// Parameters from parsed `params.json` text, objects in file order.
fn parse_params_ordered(
    o: &ordered::Ordered,
    file: &str,
) -> Result<Vec<(String, String)>, ReportError> {
    match o {
        ordered::Ordered::Map(_) => Ok(o
            .flatten()
            .into_iter()
            .map(|(k, x)| (k, format_param(&x)))
            .collect()),
        other => parse_params(&other.to_value(), file),
    }
}

/// Parameter values are shown in full (they are inputs, not results).
fn format_param(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => "—".to_string(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl RunData {
    /// Build from file contents (`trace.csv`, `metrics.json`, optional `params.json` text).
    pub fn from_texts(
        label: &str,
        trace_csv: &str,
        metrics_json: &str,
        params_json: Option<&str>,
    ) -> Result<RunData, ReportError> {
        let trace = Table::parse(trace_csv, "trace.csv")?;
        trace.require("time_s")?;
        let metrics = parse_ordered(metrics_json, "metrics.json")?.flatten();
        let params = match params_json {
            Some(t) => parse_params_ordered(&parse_ordered(t, "params.json")?, "params.json")?,
            None => Vec::new(),
        };
        Ok(RunData {
            label: label.to_string(),
            trace,
            metrics,
            params,
        })
    }

    /// Load `DIR/trace.csv`, `DIR/metrics.json` and, if present, `DIR/params.json`. The label is
    /// the directory's name.
    pub fn load(dir: &Path) -> Result<RunData, ReportError> {
        let label = dir
            .canonicalize()
            .ok()
            .as_deref()
            .unwrap_or(dir)
            .file_name()
            .map_or_else(
                || dir.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
        let trace_path = dir.join("trace.csv");
        let metrics_path = dir.join("metrics.json");
        let params_path = dir.join("params.json");
        let trace = read_text(&trace_path)?;
        let metrics = read_text(&metrics_path)?;
        let params = if params_path.exists() {
            Some(read_text(&params_path)?)
        } else {
            None
        };
        let mut run =
            Self::from_texts(&label, &trace, &metrics, params.as_deref()).map_err(|e| match e {
                ReportError::Csv { line, message, .. } => ReportError::Csv {
                    file: trace_path.display().to_string(),
                    line,
                    message,
                },
                ReportError::Json { file, message } => ReportError::Json {
                    file: dir.join(file).display().to_string(),
                    message,
                },
                ReportError::MissingColumn { column, available } => ReportError::MissingColumn {
                    column: format!("{column}` in `{}", trace_path.display()),
                    available,
                },
                other => other,
            })?;
        run.label = label;
        Ok(run)
    }
}

/// Render the report HTML for `runs` (one run = a single-run report; several = overlaid).
pub fn render_html(runs: &[RunData]) -> Result<String, ReportError> {
    if runs.is_empty() {
        return Err(ReportError::Input("no runs to report".into()));
    }
    let figures = plots::render_all(runs)?;
    Ok(html::assemble(runs, &figures))
}

/// Write `report.html` (or any path `out`) comparing `runs` (overlaid in every plot).
pub fn write_comparison(runs: &[RunData], out: &Path) -> Result<(), ReportError> {
    let html = render_html(runs)?;
    std::fs::write(out, html).map_err(|source| ReportError::Io {
        path: out.display().to_string(),
        source,
    })
}

/// Write every plot as a standalone `{dir}/{id}.svg` (e.g. for a README picture); returns
/// the paths in report order.
pub fn write_svg_files(
    runs: &[RunData],
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>, ReportError> {
    if runs.is_empty() {
        return Err(ReportError::Input("no runs to plot".into()));
    }
    let mut paths = Vec::new();
    for f in plots::render_all(runs)? {
        let path = dir.join(format!("{}.svg", f.id));
        std::fs::write(&path, &f.svg).map_err(|source| ReportError::Io {
            path: path.display().to_string(),
            source,
        })?;
        paths.push(path);
    }
    Ok(paths)
}

/// Write the report of a single run.
pub fn write_report(run: &RunData, out: &Path) -> Result<(), ReportError> {
    write_comparison(std::slice::from_ref(run), out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn numbers_are_compact() {
        assert_eq!(format_number(12.3456), "12.35");
        assert_eq!(format_number(0.012345), "0.01235");
        assert_eq!(format_number(3.0), "3");
        assert_eq!(format_number(1.5e-6), "1.500e-6");
        assert_eq!(format_number(f64::NAN), "—");
    }

    #[test]
    fn metrics_flatten_uses_window_names_and_keeps_nulls() {
        let m = json!({"windows": [{"name": "step", "settling_s": 3.2, "peak": null}],
                       "rms": {"x_m": 0.1}});
        let rows = flatten_json(&m);
        assert!(rows.contains(&("windows.step.settling_s".into(), json!(3.2))));
        assert!(rows.contains(&("windows.step.peak".into(), json!(null))));
        assert!(rows.contains(&("rms.x_m".into(), json!(0.1))));
        assert_eq!(format_value(&json!(null)), "—");
    }

    #[test]
    fn params_in_three_shapes() {
        let a = parse_params(&json!({"ADRC_KP": 1.5}), "p").unwrap();
        let b = parse_params(&json!([["ADRC_KP", 1.5]]), "p").unwrap();
        let c = parse_params(&json!([{"name": "ADRC_KP", "value": 1.5}]), "p").unwrap();
        assert_eq!(a, b);
        assert_eq!(b, c);
        assert!(parse_params(&json!(3), "p").is_err());
    }
}
