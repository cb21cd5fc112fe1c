//! # `summary.html`: a sweep's tables and plots in one self-contained page
//!
//! Input: the [`Campaign`], the [`Schema`] and the rows (read back from `results.csv`, so a
//! local sweep, a Ray sweep and a merge of shards give the same page). Output: one HTML5
//! document with inline CSS and inline SVG (the run reports' style; no scripts, fonts or
//! links to fetch).
//!
//! Sections:
//! - the campaign: base scenario, axes (key, values), controllers, sensing, seeds, samples,
//!   rows written of the runs expected, runs per status;
//! - controllers compared (`id="compare-table"`): per group (controller, and sensing profile
//!   when the campaign has several) the runs per status and the mean of each headline metric;
//! - per group, every metric column (`id="metrics-<group>"`): runs with a value, runs
//!   without (null: e.g. never settled), mean, standard deviation, min, median, max, over
//!   the runs with status `ok`;
//! - plots per headline metric (`[summary] metrics`, default the first window's swing
//!   settling time below 2°, swing IAE and peak x error): the metric against each axis
//!   (`plot-vs-<metric>-<axis>`: mean over every other coordinate as a line, min–max as a
//!   band, one colour per group; a random axis is binned into ≤ 10 equal-width bins; a text
//!   axis is plotted by value number, listed under the plot), a heat map over two axes per
//!   group (`plot-heat-<metric>-<group>`: `[summary] heatmap`, default the first two axes
//!   with several values; a random axis in ≤ 6 bins; mean per cell; one colour scale per
//!   metric), and the distribution over seeds and samples (`plot-dist-<metric>`: a
//!   histogram per group);
//! - the runs that are not `ok` (`id="failed-table"`, the first 200): run, group, status,
//!   error.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::campaign::{value_text, AxisValues, Campaign, ValueKind};
use super::charts::{self, Band};
use super::results::Manifest;
use super::row::{Row, Schema, Value};
use crate::report::format_number;
use crate::report::html::{escape, CSS};
use crate::report::svg::{self, PlotSpec, Series, PALETTE};

/// Most bins of a continuous (random) axis in a plot against it.
pub const MAX_BINS: usize = 10;
/// Most bins of a continuous (random) axis in a heat map (cells must hold several runs).
pub const MAX_HEAT_BINS: usize = 6;
/// Histogram bins.
pub const HIST_BINS: usize = 20;
/// Most failed runs listed.
pub const MAX_FAILED_LISTED: usize = 200;

/// Summary statistics of some values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    /// Values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub std: f64,
    /// Smallest.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// Largest.
    pub max: f64,
}

/// Statistics of `v` (finite values), `None` if empty.
pub fn stats(v: &[f64]) -> Option<Stats> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let mean = s.iter().sum::<f64>() / n as f64;
    let var = if n > 1 {
        s.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    let median = if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    };
    Some(Stats {
        n,
        mean,
        std: var.sqrt(),
        min: s[0],
        median,
        max: s[n - 1],
    })
}

/// An id fragment: ASCII letters and digits, the rest `_`.
fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect()
}

struct Cols {
    controller: usize,
    sensing: usize,
    status: usize,
    error: usize,
}

/// The rows' groups (controller, and sensing when the campaign has several), in order of
/// first appearance.
fn group_of(c: &Campaign, cols: &Cols, r: &Row) -> String {
    let ctrl = match &r.0[cols.controller] {
        Value::Null => "(unknown)".to_string(),
        v => v.as_text(),
    };
    if c.sensing.len() > 1 {
        format!("{ctrl} · {}", r.0[cols.sensing].as_text())
    } else {
        ctrl
    }
}

/// How an axis's values are placed on a plot's x axis.
enum Placement {
    /// Numbers, each value its own x (grid axes).
    Exact,
    /// Numbers binned into equal-width bins (random axes): (low, width, bins).
    Binned(f64, f64, usize),
    /// Text: value number in order of first appearance.
    Categories(Vec<String>),
}

impl Placement {
    fn x_of(&self, v: &Value) -> Option<f64> {
        match self {
            Placement::Exact => v.as_f64(),
            Placement::Binned(lo, w, n) => {
                let x = v.as_f64()?;
                let k = (((x - lo) / w).floor().max(0.0) as usize).min(n - 1);
                Some(lo + (k as f64 + 0.5) * w)
            }
            Placement::Categories(names) => {
                let t = v.as_text();
                names.iter().position(|n| *n == t).map(|i| i as f64)
            }
        }
    }

    fn label(&self, x: f64) -> String {
        match self {
            Placement::Categories(names) => names.get(x as usize).cloned().unwrap_or_default(),
            _ => {
                // Grid values as written (0.25, not 0.2500) unless that is long.
                let s = format!("{x}");
                if s.len() <= 7 {
                    s
                } else {
                    format_number(x)
                }
            }
        }
    }
}

fn placement(
    c: &Campaign,
    axis: usize,
    col: usize,
    kind: ValueKind,
    rows: &[Row],
    max_bins: usize,
) -> Placement {
    let random = matches!(c.axes[axis].values, AxisValues::Random(_));
    match kind {
        ValueKind::Int | ValueKind::Float => {
            let xs: Vec<f64> = rows.iter().filter_map(|r| r.0[col].as_f64()).collect();
            let mut distinct = xs.clone();
            distinct.sort_by(f64::total_cmp);
            distinct.dedup();
            if random && distinct.len() > max_bins {
                let (lo, hi) = (distinct[0], distinct[distinct.len() - 1]);
                let w = (hi - lo) / max_bins as f64;
                Placement::Binned(lo, w, max_bins)
            } else {
                Placement::Exact
            }
        }
        _ => {
            let mut names: Vec<String> = match &c.axes[axis].values {
                AxisValues::Grid(v) => v.iter().map(value_text).collect(),
                AxisValues::Random(super::random::Distribution::Choice(v)) => {
                    v.iter().map(value_text).collect()
                }
                AxisValues::Random(_) => Vec::new(),
            };
            for r in rows {
                let t = r.0[col].as_text();
                if !names.contains(&t) {
                    names.push(t);
                }
            }
            names.dedup();
            Placement::Categories(names)
        }
    }
}

fn label_of_metric(m: &str) -> String {
    let unit = if m.ends_with("_deg_s") {
        "deg·s"
    } else if m.ends_with("_deg") {
        "deg"
    } else if m.ends_with("_m") {
        "m"
    } else if m.ends_with("_s") {
        "s"
    } else if m.contains("td_") {
        "m/s²"
    } else {
        ""
    };
    if unit.is_empty() {
        m.to_string()
    } else {
        format!("{m} ({unit})")
    }
}

/// The headline metrics: `[summary] metrics`, or the default set of the first window.
pub fn headline_metrics(c: &Campaign, schema: &Schema) -> Vec<String> {
    if !c.summary.metrics.is_empty() {
        return c.summary.metrics.clone();
    }
    let Some(w) = schema.windows.first() else {
        return Vec::new();
    };
    ["swing_settle_2deg_s", "swing_iae_deg_s", "x_peak_err_m"]
        .iter()
        .map(|f| format!("{w}.{f}"))
        .filter(|n| schema.position(n).is_some())
        .collect()
}

/// Renders the page.
pub fn render(c: &Campaign, schema: &Schema, rows: &[Row], manifest: &Manifest) -> String {
    let pos = |n: &str| schema.position(n).expect("fixed column");
    let cols = Cols {
        controller: pos("controller"),
        sensing: pos("sensing"),
        status: pos("status"),
        error: pos("error"),
    };
    let mut groups: Vec<String> = Vec::new();
    let mut by_group: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        let g = group_of(c, &cols, r);
        if !groups.contains(&g) {
            groups.push(g.clone());
        }
        by_group.entry(g).or_default().push(r);
    }
    let ok = |r: &Row| r.0[cols.status].as_text() == super::execute::status::OK;
    let headline = headline_metrics(c, schema);
    let mut statuses: Vec<String> = Vec::new();
    for r in rows {
        let s = r.0[cols.status].as_text();
        if !statuses.contains(&s) {
            statuses.push(s);
        }
    }

    let mut h = String::with_capacity(256 * 1024);
    let title = format!("Sweep summary — {}", escape(&c.name));
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{title}</title>\n<style>{CSS}\n.fig-note{{color:#555;font-size:.85em;margin:4px}}</style>\n</head>\n<body>\n<h1>{title}</h1>\n"
    );
    if !c.description.is_empty() {
        let _ = writeln!(h, "<p>{}</p>", escape(&c.description));
    }

    // The campaign.
    h.push_str(
        "<section id=\"campaign\">\n<h2>Campaign</h2>\n<table id=\"campaign-table\"><tbody>\n",
    );
    let mut kv = |k: &str, v: String| {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td style=\"text-align:left\">{}</td></tr>",
            escape(k),
            escape(&v)
        );
    };
    kv("campaign file", c.sources.campaign_origin.clone());
    kv(
        "base scenario",
        format!(
            "{} ({})",
            c.base_scenario().meta.name,
            c.sources.scenario_origin
        ),
    );
    kv(
        "runs",
        format!(
            "{} written of {} expected{} (campaign: {} runs, {} points)",
            rows.len(),
            manifest.shard_runs,
            if manifest.shard[1] > 1 {
                format!(" in shard {}/{}", manifest.shard[0], manifest.shard[1])
            } else {
                String::new()
            },
            c.total(),
            c.points()
        ),
    );
    for s in &statuses {
        let n = rows
            .iter()
            .filter(|r| r.0[cols.status].as_text() == *s)
            .count();
        kv(&format!("status {s}"), n.to_string());
    }
    kv(
        "controllers",
        if c.controllers.is_empty() {
            format!(
                "{} (the scenario's)",
                c.base_scenario().meta.controller.name()
            )
        } else {
            c.controllers.join(", ")
        },
    );
    if !c.sensing.is_empty() {
        kv("sensing", c.sensing.join(", "));
    }
    kv(
        "seeds per point",
        match &c.seed_list {
            Some(l) => format!(
                "{} ({})",
                l.len(),
                l.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
            ),
            None => format!("{} (derived from campaign seed {})", c.replicates, c.seed),
        },
    );
    if c.samples > 1 {
        kv("Monte Carlo samples per grid point", c.samples.to_string());
    }
    for (k, v) in &c.fixed {
        kv(&format!("set {k}"), value_text(v));
    }
    for a in &c.axes {
        let desc = match &a.values {
            AxisValues::Grid(v) => {
                let shown: Vec<String> = v.iter().take(12).map(value_text).collect();
                format!(
                    "grid, {} value{}: {}{}",
                    v.len(),
                    if v.len() == 1 { "" } else { "s" },
                    shown.join(", "),
                    if v.len() > 12 { ", …" } else { "" }
                )
            }
            AxisValues::Random(d) => format!("random, a draw per sample: {d}"),
        };
        kv(&format!("axis {}", a.key), desc);
    }
    h.push_str("</tbody></table>\n</section>\n");

    // Controllers compared.
    h.push_str("<section id=\"compare\">\n<h2>Controllers compared</h2>\n");
    h.push_str("<table id=\"compare-table\"><thead><tr><th>group</th><th>runs</th>");
    for s in &statuses {
        let _ = write!(h, "<th>{}</th>", escape(s));
    }
    for m in &headline {
        let _ = write!(h, "<th>mean {}</th>", escape(m));
    }
    h.push_str("</tr></thead><tbody>\n");
    for g in &groups {
        let rs = &by_group[g];
        let _ = write!(h, "<tr><td>{}</td><td>{}</td>", escape(g), rs.len());
        for s in &statuses {
            let n = rs
                .iter()
                .filter(|r| r.0[cols.status].as_text() == *s)
                .count();
            let _ = write!(h, "<td>{n}</td>");
        }
        for m in &headline {
            let i = pos(m);
            let v: Vec<f64> = rs
                .iter()
                .filter(|r| ok(r))
                .filter_map(|r| r.0[i].as_f64())
                .collect();
            let cell = stats(&v).map_or("—".to_string(), |s| format_number(s.mean));
            let _ = write!(h, "<td>{cell}</td>");
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n</section>\n");

    // Per group, every metric.
    h.push_str("<section id=\"metrics\">\n<h2>Metrics per controller (runs with status ok)</h2>\n");
    for g in &groups {
        let rs = &by_group[g];
        let _ = write!(
            h,
            "<h3>{}</h3>\n<table id=\"metrics-{}\"><thead><tr><th>metric</th><th>n</th><th>null</th>\
             <th>mean</th><th>std</th><th>min</th><th>median</th><th>max</th></tr></thead><tbody>\n",
            escape(g),
            slug(g)
        );
        let oks: Vec<&&Row> = rs.iter().filter(|r| ok(r)).collect();
        for m in schema.metric_columns() {
            let i = pos(m);
            let v: Vec<f64> = oks.iter().filter_map(|r| r.0[i].as_f64()).collect();
            let nulls = oks.len() - v.len();
            if v.is_empty() && nulls == oks.len() && m.contains("td_") && !oks.is_empty() {
                // TD_z fields exist for ADRC only: skip the all-null rows of other controllers.
                continue;
            }
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td>",
                escape(m),
                v.len(),
                nulls
            );
            match stats(&v) {
                Some(s) => {
                    for x in [s.mean, s.std, s.min, s.median, s.max] {
                        let _ = write!(h, "<td>{}</td>", format_number(x));
                    }
                }
                None => h.push_str("<td>—</td><td>—</td><td>—</td><td>—</td><td>—</td>"),
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</tbody></table>\n");
    }
    h.push_str("</section>\n");

    // Plots.
    h.push_str("<section id=\"plots\">\n<h2>Plots</h2>\n");
    let axis_cols: Vec<(usize, usize, ValueKind, String)> = schema
        .axis_columns()
        .iter()
        .enumerate()
        .map(|(ai, col)| (ai, pos(&col.name), col.kind, col.name.clone()))
        .collect();
    let placements: Vec<Placement> = axis_cols
        .iter()
        .map(|(ai, ci, k, _)| placement(c, *ai, *ci, *k, rows, MAX_BINS))
        .collect();
    let heat_placements: Vec<Placement> = axis_cols
        .iter()
        .map(|(ai, ci, k, _)| placement(c, *ai, *ci, *k, rows, MAX_HEAT_BINS))
        .collect();
    let heat_axes: Option<(usize, usize)> = match &c.summary.heatmap {
        Some([a, b]) => {
            let find = |k: &str| axis_cols.iter().position(|x| x.3 == k);
            find(a).zip(find(b))
        }
        None => {
            let several: Vec<usize> = axis_cols
                .iter()
                .enumerate()
                .filter(|(_, (_, ci, _, _))| {
                    let mut d: Vec<String> = rows.iter().map(|r| r.0[*ci].as_text()).collect();
                    d.sort();
                    d.dedup();
                    d.len() > 1
                })
                .map(|(i, _)| i)
                .collect();
            (several.len() >= 2).then(|| (several[0], several[1]))
        }
    };
    if rows.is_empty() {
        h.push_str("<p>No rows yet.</p>\n");
    }
    for m in &headline {
        let mi = pos(m);
        let _ = writeln!(h, "<h3>{}</h3>", escape(m));
        let figure = |h: &mut String,
                      id: &str,
                      svg: Result<String, crate::report::ReportError>,
                      note: String| {
            let svg = svg.unwrap_or_else(|e| {
                format!(
                    "<p class=\"note\">plot {id}: {}</p>",
                    escape(&e.to_string())
                )
            });
            let _ = write!(h, "<figure id=\"fig-{id}\">\n{svg}\n");
            if !note.is_empty() {
                let _ = writeln!(h, "<p class=\"fig-note\">{}</p>", escape(&note));
            }
            h.push_str("</figure>\n");
        };
        // Against each axis.
        for ((_, ci, _, key), place) in axis_cols.iter().zip(&placements) {
            let mut bands = Vec::new();
            for g in &groups {
                let mut at: BTreeMap<u64, (f64, Vec<f64>)> = BTreeMap::new();
                for r in by_group[g].iter().filter(|r| ok(r)) {
                    let (Some(x), Some(y)) = (place.x_of(&r.0[*ci]), r.0[mi].as_f64()) else {
                        continue;
                    };
                    at.entry(ordered_key(x))
                        .or_insert((x, Vec::new()))
                        .1
                        .push(y);
                }
                let points: Vec<(f64, f64, f64, f64)> = at
                    .values()
                    .filter_map(|(x, ys)| stats(ys).map(|s| (*x, s.mean, s.min, s.max)))
                    .collect();
                if !points.is_empty() {
                    bands.push(Band {
                        label: g.clone(),
                        points,
                    });
                }
            }
            let id = format!("vs-{}-{}", slug(m), slug(key));
            let spec = PlotSpec {
                id: id.clone(),
                title: format!("{m} vs {key}"),
                x_label: match place {
                    Placement::Binned(..) => format!("{key} (binned)"),
                    Placement::Categories(_) => format!("{key} (value number)"),
                    Placement::Exact => key.clone(),
                },
                y_label: label_of_metric(m),
            };
            let note = match place {
                Placement::Categories(names) => format!(
                    "mean (line) and min–max (band) over every other coordinate; {}",
                    names
                        .iter()
                        .enumerate()
                        .map(|(i, n)| format!("{i} = {n}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                _ => "mean (line) and min–max (band) over every other coordinate (runs with status ok and a value)".into(),
            };
            figure(&mut h, &id, charts::band_plot(&spec, &bands), note);
        }
        // Heat maps.
        if let Some((ax, ay)) = heat_axes {
            let (px, py) = (&heat_placements[ax], &heat_placements[ay]);
            let (cx, cy) = (axis_cols[ax].1, axis_cols[ay].1);
            let xs = distinct_xs(rows, cx, px);
            let ys = distinct_xs(rows, cy, py);
            let mut maps = Vec::new();
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for g in &groups {
                let mut acc = vec![vec![Vec::new(); xs.len()]; ys.len()];
                for r in by_group[g].iter().filter(|r| ok(r)) {
                    let (Some(x), Some(y), Some(v)) =
                        (px.x_of(&r.0[cx]), py.x_of(&r.0[cy]), r.0[mi].as_f64())
                    else {
                        continue;
                    };
                    let ix = xs.iter().position(|&a| ordered_key(a) == ordered_key(x));
                    let iy = ys.iter().position(|&a| ordered_key(a) == ordered_key(y));
                    if let (Some(ix), Some(iy)) = (ix, iy) {
                        acc[iy][ix].push(v);
                    }
                }
                let cells: Vec<Vec<Option<f64>>> = acc
                    .iter()
                    .map(|row| row.iter().map(|v| stats(v).map(|s| s.mean)).collect())
                    .collect();
                for v in cells.iter().flatten().flatten() {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
                maps.push((g.clone(), cells));
            }
            let xl: Vec<String> = xs.iter().map(|&x| px.label(x)).collect();
            let yl: Vec<String> = ys.iter().map(|&y| py.label(y)).collect();
            for (g, cells) in maps {
                let id = format!("heat-{}-{}", slug(m), slug(&g));
                let spec = PlotSpec {
                    id: id.clone(),
                    title: format!("{g}: mean {m}"),
                    x_label: axis_cols[ax].3.clone(),
                    y_label: axis_cols[ay].3.clone(),
                };
                figure(
                    &mut h,
                    &id,
                    charts::heat_map(&spec, &xl, &yl, &cells, (lo, hi)),
                    "mean over every other coordinate; one colour scale for all groups of this metric".into(),
                );
            }
        }
        // Distribution.
        let all: Vec<f64> = rows
            .iter()
            .filter(|r| ok(r))
            .filter_map(|r| r.0[mi].as_f64())
            .collect();
        let id = format!("dist-{}", slug(m));
        let spec = PlotSpec {
            id: id.clone(),
            title: format!(
                "{m}: distribution over {}",
                if c.replicates * c.samples > 1 {
                    "seeds and samples (all points)"
                } else {
                    "all runs"
                }
            ),
            x_label: label_of_metric(m),
            y_label: "runs".into(),
        };
        let mut series = Vec::new();
        let mut notes = Vec::new();
        if let Some(s) = stats(&all) {
            let (lo, hi) = if s.max > s.min {
                (s.min, s.max)
            } else {
                (s.min - 0.5, s.max + 0.5)
            };
            let w = (hi - lo) / HIST_BINS as f64;
            for (gi, g) in groups.iter().enumerate() {
                let oks: Vec<&&Row> = by_group[g].iter().filter(|r| ok(r)).collect();
                let vals: Vec<f64> = oks.iter().filter_map(|r| r.0[mi].as_f64()).collect();
                if oks.len() > vals.len() {
                    notes.push(format!(
                        "{g}: {} run(s) without a value (null)",
                        oks.len() - vals.len()
                    ));
                }
                let mut counts = [0usize; HIST_BINS];
                for v in &vals {
                    let k = (((v - lo) / w).floor().max(0.0) as usize).min(HIST_BINS - 1);
                    counts[k] += 1;
                }
                let mut pts = Vec::with_capacity(2 * HIST_BINS + 2);
                pts.push((lo, 0.0));
                for (k, n) in counts.iter().enumerate() {
                    let a = lo + k as f64 * w;
                    pts.push((a, *n as f64));
                    pts.push((a + w, *n as f64));
                }
                pts.push((hi, 0.0));
                series.push(Series {
                    label: g.clone(),
                    color: PALETTE[gi % PALETTE.len()],
                    dashed: false,
                    points: pts,
                });
            }
        }
        let svg = if series.is_empty() {
            svg::placeholder(&spec, "no run with status ok has a value")
        } else {
            svg::line_plot(&spec, &series)
        };
        figure(&mut h, &id, svg, notes.join("; "));
    }
    h.push_str("</section>\n");

    // Failed runs.
    let failed: Vec<&Row> = rows.iter().filter(|r| !ok(r)).collect();
    h.push_str("<section id=\"failed\">\n<h2>Runs not ok</h2>\n");
    if failed.is_empty() {
        h.push_str("<p>None: every run has status ok.</p>\n");
    } else {
        let _ = writeln!(
            h,
            "<p>{} run(s){}.</p>",
            failed.len(),
            if failed.len() > MAX_FAILED_LISTED {
                format!(", the first {MAX_FAILED_LISTED} listed")
            } else {
                String::new()
            }
        );
        h.push_str("<table id=\"failed-table\"><thead><tr><th>run</th><th>group</th><th>status</th><th>error</th></tr></thead><tbody>\n");
        for r in failed.iter().take(MAX_FAILED_LISTED) {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td style=\"text-align:left\">{}</td></tr>",
                r.index(),
                escape(&group_of(c, &cols, r)),
                escape(&r.0[cols.status].as_text()),
                escape(&r.0[cols.error].as_text())
            );
        }
        h.push_str("</tbody></table>\n");
    }
    h.push_str("</section>\n");
    let _ = write!(
        h,
        "<footer>Generated by slung-sitl <code>mission sweep</code> {}; rows in results.csv / \
         results.parquet; plots drawn in Rust (plotters, SVG); self-contained, no external \
         resources.</footer>\n</body>\n</html>\n",
        env!("CARGO_PKG_VERSION")
    );
    h
}

/// A map key for an x value (bitwise; −0 and 0 are one key).
fn ordered_key(x: f64) -> u64 {
    let x = if x == 0.0 { 0.0 } else { x };
    // Order-preserving map of f64 bits (for BTreeMap iteration in increasing x).
    let b = x.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | (1 << 63)
    }
}

fn distinct_xs(rows: &[Row], col: usize, place: &Placement) -> Vec<f64> {
    let mut xs: Vec<f64> = rows.iter().filter_map(|r| place.x_of(&r.0[col])).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|a, b| ordered_key(*a) == ordered_key(*b));
    xs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_known_values() {
        let s = stats(&[3.0, 1.0, 2.0, 4.0]).unwrap();
        assert_eq!(
            (s.n, s.min, s.max, s.median, s.mean),
            (4, 1.0, 4.0, 2.5, 2.5)
        );
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(stats(&[]), None);
        let mut keys: Vec<u64> = [2.0, -1.0, 0.5, -3.0]
            .iter()
            .map(|&x| ordered_key(x))
            .collect();
        keys.sort();
        assert_eq!(
            keys,
            [-3.0, -1.0, 0.5, 2.0]
                .iter()
                .map(|&x| ordered_key(x))
                .collect::<Vec<_>>()
        );
    }
}
